"""Latency of the language server (issue 20), over a real stdio connection.

    python benchmarks/lsp_latency.py [--repeat N] [--server CMD ...] [--json PATH]

Starts the server as an editor does (``python -m itasc_dsl.tools.lsp`` by default; pass
``--server itascc lsp`` once the command is wired), opens ``specs/pinch_grasp.itasc`` and
measures, from the client's side (request sent -> response read):

- ``first_check_s``: didOpen -> the first publishDiagnostics (cold: robot model loaded
  through Pinocchio, Lark grammar built);
- ``hover_ms`` and ``completion_ms``: after that first check, ``--repeat`` requests each at
  a const, a chain, a joint and a unit (hover), and after `site `, `q.`, a constraint's
  target and a line start (completion, each on an edited text): median, p95 and max;
- ``diagnostics_after_edit_s``: didChange (an unknown name typed into a constraint) -> its
  publishDiagnostics, which includes the server's debounce (``debounce_s``).

Prints the numbers and returns them as a dict (``measure()``); ``--json`` also writes them.
The goal for hover and completion is 100 ms (docs/editors.md).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from lsprotocol import types as lsp
from pygls.lsp.client import LanguageClient

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "pinch_grasp.itasc"
DEFAULT_SERVER = [sys.executable, "-m", "itasc_dsl.tools.lsp"]


def _pos(text: str, context: str) -> lsp.Position:
    before, _, after = context.partition("|")
    i = text.index(before + after) + len(before)
    return lsp.Position(text.count("\n", 0, i), i - (text.rfind("\n", 0, i) + 1))


def _stats(samples: list[float]) -> dict[str, float]:
    ordered = sorted(samples)
    p95 = ordered[min(len(ordered) - 1, int(round(0.95 * (len(ordered) - 1))))]
    return {"median": round(statistics.median(ordered), 3), "p95": round(p95, 3),
            "max": round(ordered[-1], 3), "n": len(ordered)}


async def _run(server: list[str], repeat: int) -> dict[str, Any]:
    client = LanguageClient("lsp-latency", "1")
    published: dict[int | None, float] = {}

    @client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def _diagnostics(params: lsp.PublishDiagnosticsParams) -> None:
        published.setdefault(params.version, time.perf_counter())

    t0 = time.perf_counter()
    await client.start_io(*server)
    await client.initialize_async(lsp.InitializeParams(capabilities=lsp.ClientCapabilities()))
    client.initialized(lsp.InitializedParams())
    startup = time.perf_counter() - t0

    text = SPEC.read_text(encoding="utf-8")
    uri = SPEC.resolve().as_uri()
    doc = lsp.TextDocumentIdentifier(uri)
    t_open = time.perf_counter()
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        lsp.TextDocumentItem(uri, "itasc", 1, text)))
    while 1 not in published:
        await asyncio.sleep(0.001)
    first_check = published[1] - t_open

    hovers = [_pos(text, c) for c in ("const k_w|rist", "chain gr|asp", "arm_j|3,",
                                      "[-90, 90, 0] d|eg")]
    hover_ms = []
    for _ in range(repeat):
        for pos in hovers:
            t = time.perf_counter()
            h = await client.text_document_hover_async(lsp.HoverParams(doc, pos))
            hover_ms.append((time.perf_counter() - t) * 1e3)
            assert h is not None

    version = 1
    edits = ("\nframe f on lwr_sdh site ", "\nconstraint c: q.", "\nconstraint c: grasp.r -> 3 ",
             "\n")
    completion_ms = []
    for _ in range(repeat):
        for tail in edits:
            version += 1
            new = text + tail
            client.text_document_did_change(lsp.DidChangeTextDocumentParams(
                lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
                [lsp.TextDocumentContentChangeWholeDocument(text=new)]))
            lines = new.split("\n")
            t = time.perf_counter()
            r = await client.text_document_completion_async(lsp.CompletionParams(
                doc, lsp.Position(len(lines) - 1, len(lines[-1]))))
            completion_ms.append((time.perf_counter() - t) * 1e3)
            assert r is not None and r.items

    # back to the spec, let the debounced checks of the edits above settle, then one edit
    version += 1
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
        [lsp.TextDocumentContentChangeWholeDocument(text=text)]))
    while version not in published:
        await asyncio.sleep(0.001)
    status = await client.protocol.send_request_async("itasc/status", {})
    after_edit = []
    for _ in range(max(3, repeat // 10)):
        version += 1
        broken = text.replace("gain k_hand\n", "gain k_hadn\n", 1) if version % 2 else text
        t = time.perf_counter()
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [lsp.TextDocumentContentChangeWholeDocument(text=broken)]))
        while version not in published:
            await asyncio.sleep(0.001)
        after_edit.append(published[version] - t)

    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    debounce = float(getattr(status, "debounce_s", 0.0))
    return {
        "server": " ".join(Path(server[0]).name if i == 0 else a for i, a in enumerate(server)),
        "startup_s": round(startup, 3),
        "first_check_s": round(first_check, 3),
        "hover_ms": _stats(hover_ms),
        "completion_ms": _stats(completion_ms),
        "diagnostics_after_edit_s": _stats(after_edit),
        "debounce_s": debounce,
        "heavy_modules_loaded": list(getattr(status, "modules", [])),
    }


def measure(server: list[str] | None = None, repeat: int = 25) -> dict[str, Any]:
    """The latencies (see the module docstring) as a dict."""
    return asyncio.run(_run(server or DEFAULT_SERVER, repeat))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=25, help="requests per kind and position")
    p.add_argument("--server", nargs="+", default=None, help="the server command")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = p.parse_args(argv)
    result = measure(args.server, args.repeat)
    for key, value in result.items():
        print(f"{key:28s} {value}")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


if __name__ == "__main__":
    main()
