"""`rotcal lsp` end to end: a real LSP client (pytest-lsp) drives the server over stdio."""

from __future__ import annotations

import asyncio
import sys
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
import pytest_lsp
from lsprotocol import types as lsp
from pygls.uris import from_fs_path
from pytest_lsp import ClientServerConfig, LanguageClient

from rotcal.cli.common import load_and_check

pytestmark = pytest.mark.asyncio(loop_scope="module")

MAIN = """program "main"
include "lib.mprog"

param L = 20 mm "block length along X" within (0 mm, 200 mm)

procedure measure(d)
    move X to d
    capture
    e = edge vertical
    return e.offset
end

o = measure(helper(L))
report o
"""
LIB = """procedure helper(a)
    return a / 2
end
"""


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("workspace")
    (folder / "main.mprog").write_text(MAIN, encoding="utf-8")
    (folder / "lib.mprog").write_text(LIB, encoding="utf-8")
    return folder


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(  # type: ignore[untyped-decorator]
    server_command=[sys.executable, "-m", "rotcal", "lsp"]))
async def client(lsp_client: LanguageClient) -> AsyncIterator[None]:
    await lsp_client.initialize_session(lsp.InitializeParams(
        capabilities=pytest_lsp.client_capabilities("visual-studio-code")))
    yield
    await lsp_client.shutdown_session()


def _uri(path: Path) -> str:
    uri = from_fs_path(str(path))
    assert isinstance(uri, str)
    return uri


async def _published(client: LanguageClient, *uris: str) -> dict[str, list[lsp.Diagnostic]]:
    """The next diagnostics published for each of `uris` (call before the notification
    that makes them is sent)."""
    for uri in uris:
        client.diagnostics.pop(uri, None)
    async with asyncio.timeout(20):
        while not all(uri in client.diagnostics for uri in uris):
            await client.wait_for_notification(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    return {uri: list(client.diagnostics[uri]) for uri in uris}


async def _open(client: LanguageClient, path: Path, text: str) -> list[lsp.Diagnostic]:
    uri = _uri(path)
    waiting = asyncio.ensure_future(_published(client, uri))
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        text_document=lsp.TextDocumentItem(uri=uri, language_id="mprog", version=1,
                                           text=text)))
    return (await waiting)[uri]


async def _change(client: LanguageClient, path: Path, text: str, version: int,
                  *also: Path) -> list[list[lsp.Diagnostic]]:
    """Change the document at `path`; the diagnostics then published for it and `also`."""
    uris = [_uri(p) for p in (path, *also)]
    waiting = asyncio.ensure_future(_published(client, *uris))
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        text_document=lsp.VersionedTextDocumentIdentifier(uri=_uri(path), version=version),
        content_changes=[lsp.TextDocumentContentChangeWholeDocument(text=text)]))
    published = await waiting
    return [published[uri] for uri in uris]


def _at(path: Path, line: int, character: int) -> dict[str, Any]:
    """A place in a document, as the requests' parameters name it (0-based)."""
    return {"text_document": lsp.TextDocumentIdentifier(uri=_uri(path)),
            "position": lsp.Position(line=line, character=character)}


async def test_diagnostics_across_an_include(client: LanguageClient,
                                             workspace: Path) -> None:
    main, lib = workspace / "main.mprog", workspace / "lib.mprog"
    assert await _open(client, main, MAIN) == []
    broken = LIB.replace("a / 2", "b / 2")
    await _open(client, lib, LIB)
    # the included file as a program, and main re-checked, as it includes lib
    in_lib, on_main = await _change(client, lib, broken, 2, main)
    on_disk = workspace / "broken" / "lib.mprog"
    on_disk.parent.mkdir()
    on_disk.write_text(broken, encoding="utf-8")
    checked = load_and_check(on_disk).diagnostics  # what `rotcal check` says of it
    assert [d.message for d in in_lib] == [d.message for d in checked] != []
    (include_line,) = [d for d in on_main if d.range.start.line == 1]
    assert include_line.message.startswith(f"lib.mprog:2:12: {in_lib[0].message}")
    assert in_lib[0].range == lsp.Range(start=lsp.Position(line=1, character=11),
                                        end=lsp.Position(line=1, character=12))
    assert await _change(client, lib, LIB, 3, main) == [[], []]


async def test_hover(client: LanguageClient, workspace: Path) -> None:
    main = workspace / "main.mprog"
    assert await _open(client, main, MAIN) == []  # each test stands alone (xdist)
    statement = await client.text_document_hover_async(lsp.HoverParams(**_at(main, 6, 5)))  # move
    param = await client.text_document_hover_async(lsp.HoverParams(**_at(main, 12, 20)))  # L
    unit = await client.text_document_hover_async(lsp.HoverParams(**_at(main, 3, 14)))  # mm
    procedure = await client.text_document_hover_async(lsp.HoverParams(**_at(main, 12, 6)))
    variable = await client.text_document_hover_async(lsp.HoverParams(**_at(main, 12, 0)))
    assert statement is not None and param is not None and unit is not None
    assert isinstance(statement.contents, lsp.MarkupContent)
    assert statement.contents.value.startswith("`move AXIS to VALUE|by VALUE")
    assert isinstance(param.contents, lsp.MarkupContent)
    assert param.contents.value == "`param L` (mm)\n\nblock length along X"
    assert isinstance(unit.contents, lsp.MarkupContent)
    assert unit.contents.value == "`mm`: millimetre (length)"
    assert procedure is not None and isinstance(procedure.contents, lsp.MarkupContent)
    assert procedure.contents.value == "`procedure measure(d)`"
    assert variable is not None and isinstance(variable.contents, lsp.MarkupContent)
    assert variable.contents.value == "`o`: a quantity in px"  # an edge's offset, in pixels


async def test_completion_in_a_procedure_and_after_a_dot(client: LanguageClient,
                                                         workspace: Path) -> None:
    main = workspace / "main.mprog"
    assert await _open(client, main, MAIN) == []  # each test stands alone (xdist)
    inside = await client.text_document_completion_async(lsp.CompletionParams(
        **_at(main, 7, 4)))
    assert isinstance(inside, lsp.CompletionList)
    labels = {i.label for i in inside.items}
    assert {"move", "helper", "measure", "L", "sqrt", "X"} <= labels
    typing = MAIN.replace("    return e.offset", "    v = e.\n    return e.offset")
    (error,) = (await _change(client, main, typing, 10))[0]
    assert error.message.startswith("unexpected end of the line")  # the last analysis serves
    after_dot = await client.text_document_completion_async(lsp.CompletionParams(
        **_at(main, 9, 10)))
    assert isinstance(after_dot, lsp.CompletionList)
    assert [i.label for i in after_dot.items] == ["offset", "angle", "contrast", "residual",
                                                  "points", "polarity"]
    await _change(client, main, MAIN, 11)


async def test_definition_across_an_include(client: LanguageClient, workspace: Path) -> None:
    main, lib = workspace / "main.mprog", workspace / "lib.mprog"
    assert await _open(client, main, MAIN) == []  # each test stands alone (xdist)
    procedure = await client.text_document_definition_async(
        lsp.DefinitionParams(**_at(main, 12, 14)))  # helper
    included = await client.text_document_definition_async(
        lsp.DefinitionParams(**_at(main, 1, 12)))  # the include line
    assert isinstance(procedure, lsp.Location) and isinstance(included, lsp.Location)
    assert procedure.uri == _uri(lib) and procedure.range.start == lsp.Position(line=0,
                                                                                character=0)
    assert included.uri == _uri(lib)


async def test_symbols_and_formatting(client: LanguageClient, workspace: Path) -> None:
    main = workspace / "main.mprog"
    assert await _open(client, main, MAIN) == []  # each test stands alone (xdist)
    symbols = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(
        text_document=lsp.TextDocumentIdentifier(uri=_uri(main))))
    assert symbols is not None
    assert [s.name for s in symbols] == ["main", "L", "measure"]
    await _change(client, main, MAIN.replace("o = measure", "o   =measure"), 20)
    edits = await client.text_document_formatting_async(lsp.DocumentFormattingParams(
        text_document=lsp.TextDocumentIdentifier(uri=_uri(main)),
        options=lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert edits is not None and [e.new_text for e in edits] == [MAIN]
