"""The language server: pygls handlers that translate between LSP and the pure features.

Each handler turns LSP positions into the compiler's 1-based points, calls one function
of ``hover``/``complete``/``navigate``/``tokens``/``formatting`` on a :class:`Snapshot`,
and turns the result back into LSP types. No handler may take the server down: every
one is wrapped (:func:`_safe`), so a bug answers "nothing here" and is logged.

Checks (parse + check, robot models loaded through Pinocchio) run on one worker thread,
never on the event loop, so a slow model load does not hold up hover or completion.
Edits are debounced (``DEBOUNCE_S``): a check starts once the text has been still that
long; open and save check at once. A result for a text that has changed since is dropped.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import os
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException
from pygls.lsp.server import LanguageServer
from pygls.uris import to_fs_path

from ...front.diagnostics import Diagnostic
from ...front.source import Span
from ...version import __version__
from .analysis import Checked, Parsed, check_document, display_name
from .complete import Entry, complete
from .document import Snapshot, make_snapshot
from .formatting import format_text
from .hover import hover
from .navigate import Location, RenameError, definition, outline, prepare_rename, references
from .navigate import rename as rename_spans
from .positions import UTF16, Lines, chars_to_units, position_to_point, span_to_range
from .tokens import TOKEN_MODIFIERS, TOKEN_TYPES, encode, semantic_tokens

log = logging.getLogger("itasc_dsl.lsp")

DEBOUNCE_S = float(os.environ.get("ITASC_LSP_DEBOUNCE", "0.3"))
REQUEST_FAILED = -32803  # LSP's RequestFailed


@dataclass
class _Doc:
    """What the server keeps per open document."""

    path: Path | None
    checked: Checked | None = None
    last_good: Parsed | None = None
    pending: asyncio.Task | None = None
    snap: Snapshot | None = None
    snap_version: int | None = None


class ItascLanguageServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("itascc", __version__,
                         text_document_sync_kind=lsp.TextDocumentSyncKind.Incremental)
        self.docs: dict[str, _Doc] = {}
        self.checks = ThreadPoolExecutor(max_workers=1, thread_name_prefix="itasc-check")
        self.debounce = DEBOUNCE_S
        self.checks_done = 0

    # -- state

    def doc(self, uri: str) -> _Doc:
        d = self.docs.get(uri)
        if d is None:
            path = None
            try:
                fs = to_fs_path(uri)
                path = Path(fs).resolve() if fs else None
            except Exception:  # noqa: BLE001 - an odd URI: a document without a folder
                path = None
            d = self.docs[uri] = _Doc(path)
        return d

    @property
    def encoding(self) -> str:
        enc = getattr(self.workspace, "position_encoding", None)
        return str(getattr(enc, "value", enc) or UTF16)

    def snapshot(self, uri: str) -> Snapshot:
        text_doc = self.workspace.get_text_document(uri)
        d = self.doc(uri)
        text = text_doc.source
        if d.snap is not None and d.snap_version == text_doc.version and d.snap.text == text:
            return d.snap
        snap = make_snapshot(text, d.path, d.checked, d.last_good)
        if snap.parsed.spec is not None:
            d.last_good = snap.parsed
        d.snap, d.snap_version = snap, text_doc.version
        return snap

    def point(self, snap: Snapshot, pos: lsp.Position) -> tuple[int, int]:
        return position_to_point(pos.line, pos.character, snap.lines, self.encoding)

    def range(self, span: Any, lines: Lines) -> lsp.Range:
        sl, sc, el, ec = span_to_range(span, lines, self.encoding)
        return lsp.Range(lsp.Position(sl, sc), lsp.Position(el, ec))

    # -- checking

    def schedule(self, uri: str, delay: float) -> None:
        d = self.doc(uri)
        if d.pending is not None and not d.pending.done():
            d.pending.cancel()
        d.pending = asyncio.get_running_loop().create_task(self._check(uri, delay))

    async def _check(self, uri: str, delay: float) -> None:
        try:
            if delay > 0:
                await asyncio.sleep(delay)
            text_doc = self.workspace.get_text_document(uri)
            text, version = text_doc.source, text_doc.version
            d = self.doc(uri)
            loop = asyncio.get_running_loop()
            checked = await loop.run_in_executor(self.checks, check_document, text, d.path)
            now = self.workspace.get_text_document(uri)
            if now.source != text or uri not in self.docs:
                return  # edited meanwhile: the next check publishes
            d.checked = checked
            if checked.parsed.spec is not None:
                d.last_good = checked.parsed
            d.snap = None  # hover and completion pick up the models and the program
            self.checks_done += 1
            lines = Lines.of(text)
            diags = [self.diagnostic(x, lines, uri, d.path) for x in checked.diagnostics]
            self.text_document_publish_diagnostics(
                lsp.PublishDiagnosticsParams(uri=uri, diagnostics=diags, version=version))
        except asyncio.CancelledError:
            raise
        except Exception as e:  # noqa: BLE001 - a check must never end the server
            log.exception("check of %s failed", uri)
            self._log(f"itascc lsp: check of {uri} failed: {type(e).__name__}: {e}")

    def diagnostic(self, d: Diagnostic, lines: Lines, uri: str, path: Path | None,
                   ) -> lsp.Diagnostic:
        """The compiler's diagnostic as LSP's: same message, same span. One in another file
        (an imported spec) is shown at the document's first line, its place named."""
        if d.span.file != display_name(path):
            d = Diagnostic(d.kind, f"in {d.span}: {d.message}",
                           Span(1, 1, 1, 2, display_name(path)), d.severity)
        related = [lsp.DiagnosticRelatedInformation(
            lsp.Location(uri, self.range(n.span, lines)), n.message) for n in d.notes
            if n.span.file == d.span.file]
        return lsp.Diagnostic(
            range=self.range(d.span, lines), message=d.message,
            severity=(lsp.DiagnosticSeverity.Warning if d.severity == "warning"
                      else lsp.DiagnosticSeverity.Error),
            code=d.kind, source="itascc", related_information=related or None)

    def _log(self, message: str) -> None:
        try:
            self.window_log_message(lsp.LogMessageParams(lsp.MessageType.Log, message))
        except Exception:  # noqa: BLE001 - logging is best effort
            print(message, file=sys.stderr)

    def locations(self, locs: list[Location], uri: str, snap: Snapshot) -> list[lsp.Location]:
        out = []
        for path, span in locs:
            if path is None:
                out.append(lsp.Location(uri, self.range(span, snap.lines)))
            else:
                try:
                    other = Lines.of(path.read_text(encoding="utf-8", errors="replace"))
                except OSError:
                    continue
                out.append(lsp.Location(path.as_uri(), self.range(span, other)))
        return out


SERVER = ItascLanguageServer()


def _safe(default: Any = None) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Wrap a handler: any exception but a deliberate LSP error becomes ``default``."""

    def wrap(fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def handler(ls: ItascLanguageServer, params: Any) -> Any:
            try:
                return fn(ls, params)
            except JsonRpcException:
                raise
            except Exception as e:  # noqa: BLE001 - the server stays up
                log.exception("%s failed", fn.__name__)
                ls._log(f"itascc lsp: {fn.__name__} failed: {type(e).__name__}: {e}")
                return default() if callable(default) else default

        return handler

    return wrap


# ---- document sync -----------------------------------------------------------------------


@SERVER.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
@_safe()
def did_open(ls: ItascLanguageServer, params: lsp.DidOpenTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri, 0.0)


@SERVER.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
@_safe()
def did_change(ls: ItascLanguageServer, params: lsp.DidChangeTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri, ls.debounce)


@SERVER.feature(lsp.TEXT_DOCUMENT_DID_SAVE)
@_safe()
def did_save(ls: ItascLanguageServer, params: lsp.DidSaveTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri, 0.0)


@SERVER.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
@_safe()
def did_close(ls: ItascLanguageServer, params: lsp.DidCloseTextDocumentParams) -> None:
    uri = params.text_document.uri
    d = ls.docs.pop(uri, None)
    if d is not None and d.pending is not None:
        d.pending.cancel()
    ls.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=[]))


# ---- features ------------------------------------------------------------------------------


@SERVER.feature(lsp.TEXT_DOCUMENT_HOVER)
@_safe()
def on_hover(ls: ItascLanguageServer, params: lsp.HoverParams) -> lsp.Hover | None:
    snap = ls.snapshot(params.text_document.uri)
    info = hover(snap, *ls.point(snap, params.position))
    if info is None:
        return None
    return lsp.Hover(lsp.MarkupContent(lsp.MarkupKind.Markdown, info.markdown),
                     ls.range(info.span, snap.lines))


_ITEM_KINDS = {
    "keyword": lsp.CompletionItemKind.Keyword, "operator": lsp.CompletionItemKind.Operator,
    "unit": lsp.CompletionItemKind.Unit, "const": lsp.CompletionItemKind.Constant,
    "param": lsp.CompletionItemKind.Variable, "flag": lsp.CompletionItemKind.EnumMember,
    "robot": lsp.CompletionItemKind.Class, "object": lsp.CompletionItemKind.Variable,
    "frame": lsp.CompletionItemKind.Interface, "chain": lsp.CompletionItemKind.Struct,
    "coord": lsp.CompletionItemKind.Field, "index": lsp.CompletionItemKind.Function,
    "synergy": lsp.CompletionItemKind.Function, "output": lsp.CompletionItemKind.Variable,
    "group": lsp.CompletionItemKind.Enum, "joint": lsp.CompletionItemKind.Field,
    "site": lsp.CompletionItemKind.Field, "link": lsp.CompletionItemKind.Field,
    "shape": lsp.CompletionItemKind.Field, "constraint": lsp.CompletionItemKind.Event,
    "phase": lsp.CompletionItemKind.Module, "builtin": lsp.CompletionItemKind.Constant,
    "function": lsp.CompletionItemKind.Function, "chain-type": lsp.CompletionItemKind.TypeParameter,
    "index-kind": lsp.CompletionItemKind.TypeParameter, "motion": lsp.CompletionItemKind.Keyword,
}


def _item(e: Entry, cursor: lsp.Position) -> lsp.CompletionItem:
    item = lsp.CompletionItem(label=e.label, kind=_ITEM_KINDS.get(e.kind),
                              detail=e.detail or e.kind, sort_text=f"{e.rank}{e.label}")
    if e.glued:  # right after a number: insert with a space, nothing to filter against
        item.text_edit = lsp.TextEdit(lsp.Range(cursor, cursor), " " + e.label)
        item.filter_text = e.label
    return item


@SERVER.feature(lsp.TEXT_DOCUMENT_COMPLETION,
                lsp.CompletionOptions(trigger_characters=[".", ":"]))
@_safe(default=lambda: lsp.CompletionList(is_incomplete=False, items=[]))
def on_completion(ls: ItascLanguageServer, params: lsp.CompletionParams,
                  ) -> lsp.CompletionList:
    snap = ls.snapshot(params.text_document.uri)
    entries = complete(snap, *ls.point(snap, params.position))
    return lsp.CompletionList(is_incomplete=False,
                              items=[_item(e, params.position) for e in entries])


@SERVER.feature(lsp.TEXT_DOCUMENT_DEFINITION)
@_safe(default=list)
def on_definition(ls: ItascLanguageServer, params: lsp.DefinitionParams,
                  ) -> list[lsp.Location]:
    uri = params.text_document.uri
    snap = ls.snapshot(uri)
    return ls.locations(definition(snap, *ls.point(snap, params.position)), uri, snap)


@SERVER.feature(lsp.TEXT_DOCUMENT_REFERENCES)
@_safe(default=list)
def on_references(ls: ItascLanguageServer, params: lsp.ReferenceParams,
                  ) -> list[lsp.Location]:
    uri = params.text_document.uri
    snap = ls.snapshot(uri)
    locs = references(snap, *ls.point(snap, params.position),
                      include_declaration=params.context.include_declaration)
    return ls.locations(locs, uri, snap)


@SERVER.feature(lsp.TEXT_DOCUMENT_PREPARE_RENAME)
@_safe()
def on_prepare_rename(ls: ItascLanguageServer, params: lsp.PrepareRenameParams,
                      ) -> lsp.Range | None:
    snap = ls.snapshot(params.text_document.uri)
    try:
        return ls.range(prepare_rename(snap, *ls.point(snap, params.position)), snap.lines)
    except RenameError as e:
        raise JsonRpcException(str(e), code=REQUEST_FAILED) from None


@SERVER.feature(lsp.TEXT_DOCUMENT_RENAME)
@_safe()
def on_rename(ls: ItascLanguageServer, params: lsp.RenameParams) -> lsp.WorkspaceEdit | None:
    uri = params.text_document.uri
    snap = ls.snapshot(uri)
    try:
        spans = rename_spans(snap, *ls.point(snap, params.position), params.new_name)
    except RenameError as e:
        raise JsonRpcException(str(e), code=REQUEST_FAILED) from None
    edits = [lsp.TextEdit(ls.range(s, snap.lines), params.new_name) for s in spans]
    return lsp.WorkspaceEdit(changes={uri: edits})


_SYMBOL_KINDS = {
    "task": lsp.SymbolKind.Module, "flag": lsp.SymbolKind.Boolean,
    "const": lsp.SymbolKind.Constant, "param": lsp.SymbolKind.Variable,
    "robot": lsp.SymbolKind.Class, "group": lsp.SymbolKind.Array,
    "scene": lsp.SymbolKind.File, "object": lsp.SymbolKind.Object,
    "frame": lsp.SymbolKind.Interface, "chain": lsp.SymbolKind.Struct,
    "coordinate": lsp.SymbolKind.Field, "index": lsp.SymbolKind.Function,
    "synergy": lsp.SymbolKind.Function, "output": lsp.SymbolKind.Property,
    "constraint": lsp.SymbolKind.Event, "limits": lsp.SymbolKind.Namespace,
    "phase": lsp.SymbolKind.Enum,
}


@SERVER.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
@_safe(default=list)
def on_document_symbol(ls: ItascLanguageServer, params: lsp.DocumentSymbolParams,
                       ) -> list[lsp.DocumentSymbol]:
    snap = ls.snapshot(params.text_document.uri)
    if snap.spec is None:
        return []

    def convert(item: Any) -> lsp.DocumentSymbol:
        return lsp.DocumentSymbol(
            name=item.name, kind=_SYMBOL_KINDS.get(item.kind, lsp.SymbolKind.Variable),
            detail=item.detail, range=ls.range(item.span, snap.lines),
            selection_range=ls.range(item.selection, snap.lines),
            children=[convert(c) for c in item.children] or None)

    return [convert(i) for i in outline(snap.spec)]


@SERVER.feature(lsp.TEXT_DOCUMENT_FORMATTING)
@_safe(default=list)
def on_formatting(ls: ItascLanguageServer, params: lsp.DocumentFormattingParams,
                  ) -> list[lsp.TextEdit]:
    uri = params.text_document.uri
    text = ls.workspace.get_text_document(uri).source
    out = format_text(text, ls.doc(uri).path)
    if out is None or out == text:
        return []
    lines = text.split("\n")
    end = lsp.Position(len(lines) - 1, chars_to_units(lines[-1], len(lines[-1]),
                                                      ls.encoding))
    return [lsp.TextEdit(lsp.Range(lsp.Position(0, 0), end), out)]


@SERVER.feature(lsp.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL,
                lsp.SemanticTokensLegend(token_types=list(TOKEN_TYPES),
                                         token_modifiers=list(TOKEN_MODIFIERS)))
@_safe(default=lambda: lsp.SemanticTokens(data=[]))
def on_semantic_tokens(ls: ItascLanguageServer, params: lsp.SemanticTokensParams,
                       ) -> lsp.SemanticTokens:
    snap = ls.snapshot(params.text_document.uri)
    return lsp.SemanticTokens(data=encode(semantic_tokens(snap), snap.lines, ls.encoding))


@SERVER.feature("itasc/status")
@_safe(default=dict)
def on_status(ls: ItascLanguageServer, params: Any) -> dict[str, Any]:
    """For tests and benchmarks: which heavy modules the server process has loaded, and
    how many checks have published."""
    return {"modules": sorted(m for m in ("casadi", "mujoco", "pinocchio", "lark")
                              if m in sys.modules),
            "checks": ls.checks_done, "debounce_s": ls.debounce}
