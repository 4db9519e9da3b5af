"""`rotcal lsp`: the time from a change notification to the published diagnostics, for a
1,000-line program with includes (target: under 100 ms), over stdio as an editor sees it."""

from __future__ import annotations

import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path

from lsprotocol import types as lsp
from pygls.lsp.client import LanguageClient
from pygls.uris import from_fs_path

from bench.bench_language import generate
from bench.common import Row, Section

LINES = 1_000
CHANGES = 20
TARGET_MS = 100.0
LIB = "procedure quarter(a)\n    return a / 4\nend\n"


async def _measure(folder: Path) -> list[float]:
    main = folder / "main.mprog"
    body = generate(LINES - 3).splitlines()
    text = "\n".join([body[0], 'include "lib.mprog"', 'include "rotcal:lib/edges.mprog"',
                      *body[1:]]) + "\n"
    main.write_text(text, encoding="utf-8")
    (folder / "lib.mprog").write_text(LIB, encoding="utf-8")
    uri = from_fs_path(str(main))
    published = asyncio.Event()
    client = LanguageClient("bench", "1")

    @client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def diagnostics(params: lsp.PublishDiagnosticsParams) -> None:
        if params.uri == uri:
            published.set()

    await client.start_io(sys.executable, "-m", "rotcal", "lsp")
    await client.initialize_async(lsp.InitializeParams(capabilities=lsp.ClientCapabilities()))
    client.initialized(lsp.InitializedParams())
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        text_document=lsp.TextDocumentItem(uri=uri, language_id="mprog", version=1,
                                           text=text)))
    await published.wait()
    times: list[float] = []
    for version in range(2, CHANGES + 2):
        published.clear()
        changed = text.replace("total = 0 mm", f"total = {version} mm")
        t0 = time.perf_counter()
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            text_document=lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
            content_changes=[lsp.TextDocumentContentChangeWholeDocument(text=changed)]))
        await published.wait()
        times.append((time.perf_counter() - t0) * 1000)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()  # type: ignore[no-untyped-call]
    return times


def run() -> list[Section]:
    with tempfile.TemporaryDirectory() as tmp:
        times = asyncio.run(_measure(Path(tmp)))
    median = statistics.median(times)
    return [Section("Language server (rotcal lsp)", [
        Row(f"change → diagnostics, {LINES}-line program with 2 includes (median of "
            f"{CHANGES})", median, "ms", target=f"< {TARGET_MS:g} ms", met=median < TARGET_MS),
        Row("slowest of the changes", max(times), "ms"),
    ], notes=["a real client over stdio (pygls), the whole text sent on each change; the "
              "server parses, loads the includes and checks"])]


if __name__ == "__main__":
    for section in run():
        for row in section.rows:
            print(f"{row.metric}: {row.ours:.1f} {row.unit}")
