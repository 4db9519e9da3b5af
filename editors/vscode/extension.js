// Starts `rotcal lsp` (the command in the setting rotcal.command) for .mprog files.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("rotcal").get("command");
  client = new LanguageClient(
    "rotcal", "rotcal",
    { command, args },
    { documentSelector: [{ scheme: "file", language: "mprog" }] });
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
