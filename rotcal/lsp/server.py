"""`rotcal lsp`: the language server, on pygls, over stdio.

Each open document is analysed (rotcal.lsp.analysis: the loader with the editor's unsaved
texts, then the checker) when it is opened and on every change, and its diagnostics and
its included files' are published; the last analysis of a document that parsed is kept, so
that completion after `name.` works while the line being typed does not parse yet.
Positions: the parser counts characters; they are sent as they are (the same as UTF-16
for every character of the Basic Multilingual Plane, µ, σ and ± among them).
"""

from __future__ import annotations

from pathlib import Path

from lsprotocol import types as lsp
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path

from rotcal import __version__, ast
from rotcal.diagnostics import Diagnostic, RotcalSyntaxError
from rotcal.formatting import FormattingError, format_text
from rotcal.lsp import analysis as an
from rotcal.syntax import parse

_KINDS = {
    "keyword": lsp.CompletionItemKind.Keyword, "function": lsp.CompletionItemKind.Function,
    "procedure": lsp.CompletionItemKind.Method, "param": lsp.CompletionItemKind.Constant,
    "variable": lsp.CompletionItemKind.Variable, "unit": lsp.CompletionItemKind.Unit,
    "axis": lsp.CompletionItemKind.EnumMember, "field": lsp.CompletionItemKind.Field,
}
_SYMBOLS = {
    "program": lsp.SymbolKind.Module, "param": lsp.SymbolKind.Constant,
    "procedure": lsp.SymbolKind.Function, "budget": lsp.SymbolKind.Struct,
}


class RotcalServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("rotcal", __version__)
        self.analyses: dict[str, an.Analysis] = {}  # by document URI: the latest
        self.parsed: dict[str, an.Analysis] = {}  # by URI: the latest whose text parsed
        self.published: dict[str, set[str]] = {}  # by URI: the files it published for

    def texts(self) -> dict[Path, str]:
        """The editor's open documents, by path."""
        return {Path(doc.path): doc.source for doc in self.workspace.text_documents.values()}

    def refresh(self, uri: str) -> None:
        """Analyse the document at `uri` and publish its diagnostics and its includes'."""
        path = _path(uri)
        result = an.analyse(path, self.texts())
        self.analyses[uri] = result
        if result.unit is not None:
            self.parsed[uri] = result
        shown: set[str] = set()
        for file in result.files:
            file_uri = from_fs_path(str(file)) or uri
            shown.add(file_uri)
            found = result.diagnostics.get(file, [])
            self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(
                uri=file_uri, diagnostics=[_diagnostic(d) for d in found]))
        for stale in self.published.get(uri, set()) - shown:
            self.text_document_publish_diagnostics(
                lsp.PublishDiagnosticsParams(uri=stale, diagnostics=[]))
        self.published[uri] = shown

    def dependants(self, uri: str) -> list[str]:
        """The open documents whose last analysis read the file at `uri`."""
        path = _path(uri).resolve()
        return [other for other, result in self.analyses.items()
                if other != uri and path in result.files]

    def analysis(self, uri: str) -> an.Analysis:
        if uri not in self.analyses:
            self.refresh(uri)
        return self.analyses[uri]

    def last_parsed(self, uri: str) -> an.Analysis:
        return self.parsed.get(uri) or self.analysis(uri)


def _path(uri: str) -> Path:
    return Path(to_fs_path(uri) or uri)


def _position(line: int, column: int) -> lsp.Position:
    return lsp.Position(line=max(line - 1, 0), character=max(column - 1, 0))


def _range(span: ast.Span) -> lsp.Range:
    start = _position(span.line, span.column)
    if span.end_line < span.line or (span.end_line == span.line
                                     and span.end_column <= span.column):
        return lsp.Range(start=start, end=_position(span.line, span.column + 1))
    return lsp.Range(start=start, end=_position(span.end_line, span.end_column))


def _diagnostic(d: Diagnostic) -> lsp.Diagnostic:
    severity = lsp.DiagnosticSeverity.Error if d.is_error else lsp.DiagnosticSeverity.Warning
    return lsp.Diagnostic(range=_range(d.span), message=d.message, severity=severity,
                          source="rotcal")


def _place(position: lsp.Position) -> tuple[int, int]:
    return position.line + 1, position.character + 1


def build() -> RotcalServer:
    server = RotcalServer()

    @server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: RotcalServer, params: lsp.DidOpenTextDocumentParams) -> None:
        ls.refresh(params.text_document.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls: RotcalServer, params: lsp.DidChangeTextDocumentParams) -> None:
        uri = params.text_document.uri
        ls.refresh(uri)
        for other in ls.dependants(uri):
            ls.refresh(other)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: RotcalServer, params: lsp.DidCloseTextDocumentParams) -> None:
        uri = params.text_document.uri
        for file_uri in ls.published.pop(uri, set()):
            ls.text_document_publish_diagnostics(
                lsp.PublishDiagnosticsParams(uri=file_uri, diagnostics=[]))
        ls.analyses.pop(uri, None)
        ls.parsed.pop(uri, None)

    @server.feature(lsp.TEXT_DOCUMENT_HOVER)
    def hover(ls: RotcalServer, params: lsp.HoverParams) -> lsp.Hover | None:
        uri = params.text_document.uri
        text = ls.workspace.get_text_document(uri).source
        shown = an.hover(ls.last_parsed(uri), text, *_place(params.position))
        if shown is None:
            return None
        return lsp.Hover(contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown,
                                                    value=shown))

    @server.feature(lsp.TEXT_DOCUMENT_COMPLETION,
                    lsp.CompletionOptions(trigger_characters=["."]))
    def completion(ls: RotcalServer, params: lsp.CompletionParams) -> lsp.CompletionList:
        uri = params.text_document.uri
        text = ls.workspace.get_text_document(uri).source
        items = an.completions(ls.last_parsed(uri), text, *_place(params.position))
        return lsp.CompletionList(is_incomplete=False, items=[
            lsp.CompletionItem(label=i.label, kind=_KINDS[i.kind], detail=i.detail)
            for i in items])

    @server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
    def definition(ls: RotcalServer, params: lsp.DefinitionParams) -> lsp.Location | None:
        uri = params.text_document.uri
        text = ls.workspace.get_text_document(uri).source
        place = an.definition(ls.last_parsed(uri), text, *_place(params.position))
        if place is None:
            return None
        return lsp.Location(uri=from_fs_path(str(place.path)) or str(place.path),
                            range=_range(place.span))

    @server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbol(ls: RotcalServer,
                        params: lsp.DocumentSymbolParams) -> list[lsp.DocumentSymbol]:
        document = ls.workspace.get_text_document(params.text_document.uri)
        try:
            program = parse(document.source, document.path)
        except RotcalSyntaxError:
            return []
        return [lsp.DocumentSymbol(name=s.name, kind=_SYMBOLS[s.kind], detail=s.detail,
                                   range=_range(s.span), selection_range=_range(s.span))
                for s in an.symbols(program)]

    @server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
    def formatting(ls: RotcalServer,
                   params: lsp.DocumentFormattingParams) -> list[lsp.TextEdit] | None:
        document = ls.workspace.get_text_document(params.text_document.uri)
        try:
            formatted = format_text(document.source, document.path)
        except (RotcalSyntaxError, FormattingError):
            return None  # the diagnostics already say why
        if formatted == document.source:
            return []
        lines = document.source.split("\n")
        whole = lsp.Range(start=lsp.Position(line=0, character=0),
                          end=lsp.Position(line=len(lines), character=0))
        return [lsp.TextEdit(range=whole, new_text=formatted)]

    return server


def serve() -> None:
    build().start_io()
