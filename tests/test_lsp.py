"""The language server end to end: a real LSP client (pytest-lsp) talks to it over stdio.

One server process for the whole module (started once: about a second). Oracles are
independent of the server's code: ``itascc check`` and ``itascc fmt`` (the command line,
whose output the diagnostics and formatting must equal), the robot's MJCF file read as
XML (joint limits, site and joint names), and the spec text itself searched with regular
expressions (declarations and references).
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import pytest_lsp
from lsprotocol import types as lsp
from pytest_lsp import ClientServerConfig, LanguageClient

from itasc_dsl import cli

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "specs" / "pinch_grasp.itasc"
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"
BROKEN = sorted((ROOT / "tests" / "ui").glob("*.itasc"))
WARNINGS = sorted((ROOT / "tests" / "ui" / "warnings").glob("*.itasc"))
GOOD = sorted((ROOT / "specs").glob("*.itasc")) + sorted((ROOT / "tests" / "specs").glob(
    "*.itasc"))

# The server as the editor starts it. Once `itascc lsp` is wired into the command line,
# this becomes [str(Path(sys.executable).with_name("itascc")), "lsp"].
SERVER_COMMAND = [str(Path(sys.executable).with_name("itascc")), "lsp"]

pytestmark = pytest.mark.asyncio(loop_scope="module")


def _make_client() -> LanguageClient:
    """pytest-lsp's test client, also recording the version of each publication (a
    document's closing publishes an empty list without one, which must not be taken for
    the check of a document opened again)."""
    from pygls.protocol import default_converter
    from pytest_lsp.client import DEFAULT_CLIENT_FEATURES, register_lsp_features

    def publish(client: LanguageClient, params: lsp.PublishDiagnosticsParams) -> None:
        client.diagnostics[params.uri] = params.diagnostics
        client.published[params.uri] = params.version

    c = LanguageClient(converter_factory=default_converter)
    c.published = {}
    register_lsp_features(c, {**DEFAULT_CLIENT_FEATURES,
                              lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS: publish})
    return c


@pytest_lsp.fixture(scope="module",
                    config=ClientServerConfig(server_command=SERVER_COMMAND,
                                              client_factory=_make_client,
                                              server_env={"ITASC_LSP_DEBOUNCE": "0.3"}))
async def client(lsp_client: LanguageClient):
    lsp_client.initialize_result = await lsp_client.initialize_session(lsp.InitializeParams(
        capabilities=lsp.ClientCapabilities(), root_uri=ROOT.as_uri()))
    yield
    await lsp_client.shutdown_session()


# ---- helpers --------------------------------------------------------------------------------


def uri_of(path: Path) -> str:
    return path.resolve().as_uri()


def open_doc(client: LanguageClient, path: Path, text: str | None = None, version: int = 1,
             ) -> str:
    uri = uri_of(path)
    client.diagnostics.pop(uri, None)
    client.published.pop(uri, None)
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(
        uri=uri, language_id="itasc", version=version,
        text=text if text is not None else path.read_text(encoding="utf-8", errors="replace"))))
    return uri


async def diagnostics_of(client: LanguageClient, uris: list[str], timeout: float = 20.0,
                         ) -> dict[str, list[lsp.Diagnostic]]:
    """Wait until every uri has had the diagnostics of a check published (with a
    version: not the empty list that closing a document publishes)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while any(client.published.get(u) is None for u in uris):
        assert loop.time() < end, [u for u in uris if client.published.get(u) is None][:3]
        await asyncio.sleep(0.01)
    return {u: list(client.diagnostics[u]) for u in uris}


def close_doc(client: LanguageClient, uri: str) -> None:
    client.text_document_did_close(lsp.DidCloseTextDocumentParams(
        lsp.TextDocumentIdentifier(uri)))


def position_of(text: str, context: str) -> lsp.Position:
    """The position of the `|` in ``context`` (``"const k_|wrist"``), found in ``text``."""
    before, _, after = context.partition("|")
    i = text.index(before + after) + len(before)
    line = text.count("\n", 0, i)
    return lsp.Position(line, i - (text.rfind("\n", 0, i) + 1))


def cli_check(path: Path) -> list[tuple[str, int, int, str, int]]:
    """``itascc check`` run as the command line does: (severity, line, column, message,
    caret width) per diagnostic, read back from its gcc-style text."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        cli.main(["check", str(path)])
    out = []
    lines = err.getvalue().split("\n")  # not splitlines: a spec line may hold \x0c, \x1c...
    head = re.compile(r"^(.*):(\d+):(\d+): (error|warning): (.*)$")
    for i, ln in enumerate(lines):
        m = head.match(ln)
        if m is None or not m.group(1).endswith(path.name):
            continue
        caret = lines[i + 2] if i + 2 < len(lines) and "^" in lines[i + 2] else ""
        width = caret.count("^") + caret.count("~")
        out.append((m.group(4), int(m.group(2)), int(m.group(3)), m.group(5), width))
    return out


def _is_utf8(path: Path) -> bool:
    try:
        path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


def lsp_as_cli(d: lsp.Diagnostic, text: str) -> tuple[str, int, int, str, int]:
    """An LSP diagnostic in the CLI's terms (ASCII text: units are characters)."""
    severity = "warning" if d.severity == lsp.DiagnosticSeverity.Warning else "error"
    lines = text.split("\n")
    line = lines[d.range.start.line] if d.range.start.line < len(lines) else ""
    line = line.rstrip("\r")
    start = d.range.start.character
    end = d.range.end.character if d.range.end.line == d.range.start.line else len(line)
    width = max(1, min(end, len(line)) - start) if line else 0
    return (severity, d.range.start.line + 1, start + 1, d.message, width)


# ---- diagnostics ------------------------------------------------------------------------------


async def test_diagnostics_equal_itascc_check_for_every_spec(client: LanguageClient):
    """Every broken spec, every warning spec and every good spec: the same messages at
    the same places with the same extent as `itascc check` prints them."""
    # An editor holds text, not bytes: a file that is not UTF-8 never reaches a server
    # as it is on disk (the editor decodes it first), so that one check is the CLI's alone.
    paths = [p for p in BROKEN + WARNINGS + GOOD if _is_utf8(p)]
    assert len(paths) == len(BROKEN + WARNINGS + GOOD) - 2  # binary_garbage, non_utf8
    uris = [open_doc(client, p) for p in paths]
    got = await diagnostics_of(client, uris, timeout=60)
    mismatches = []
    for p, u in zip(paths, uris, strict=True):
        text = p.read_bytes().decode("utf-8", "replace")
        want = cli_check(p)
        # (an error inside an imported file is the CLI's there; the server shows it on the
        # importing document's first line, naming its place)
        have = [lsp_as_cli(d, text) for d in got[u]
                if not d.message.startswith(f"in {p.parent / 'fragments'}")]
        if not text.isascii() or any(w[4] == 0 for w in want):
            # widths in characters are not units of non-ASCII text, and the CLI draws
            # no caret for a file it could not read as text (a NUL byte)
            want = [w[:4] for w in want]
            have = [h[:4] for h in have]
        if have != want:
            mismatches.append((p.name, have, want))
        close_doc(client, u)
    assert not mismatches, mismatches[:3]
    assert sum(1 for p in paths if cli_check(p)) > 120  # the broken specs did report


async def test_missing_or_broken_robot_file_is_reported_on_the_robot_line(client):
    for name in ("missing_robot_file", "robot_not_xml", "robot_empty_file",
                 "robot_no_joints", "robot_is_directory"):
        path = ROOT / "tests" / "ui" / f"{name}.itasc"
        text = path.read_text()
        robot_line = next(i for i, ln in enumerate(text.split("\n")) if ln.startswith("robot"))
        uri = open_doc(client, path)
        diags = (await diagnostics_of(client, [uri]))[uri]
        on_robot = [d for d in diags if d.range.start.line == robot_line]
        assert on_robot and on_robot[0].code == "model", (name, diags)
        assert "robot model" in on_robot[0].message
        # and the server still answers on that document
        h = await client.text_document_hover_async(lsp.HoverParams(
            lsp.TextDocumentIdentifier(uri), lsp.Position(robot_line, 7)))
        assert h is not None and "robot" in h.contents.value
        close_doc(client, uri)


async def test_changes_are_debounced_and_the_last_text_wins(client: LanguageClient):
    text = (ROOT / "tests" / "specs" / "coverage_arm.itasc").read_text()
    path = ROOT / "tests" / "specs" / "debounce_probe.itasc"  # never written to disk
    uri = open_doc(client, path, text)
    assert (await diagnostics_of(client, [uri]))[uri] == []
    published = []
    loop = asyncio.get_running_loop()
    t_last = 0.0
    for v in range(2, 7):  # five quick edits, the last one introducing an unknown name
        client.published.pop(uri, None)
        new = text.replace("gain k\n", f"gain k{'x' * (v - 1)}\n", 1)
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=v),
            [lsp.TextDocumentContentChangeWholeDocument(text=new)]))
        t_last = loop.time()
        await asyncio.sleep(0.02)
        published.append(client.published.get(uri) is not None)
    assert not any(published)  # nothing published while the text kept changing
    diags = (await diagnostics_of(client, [uri]))[uri]
    assert loop.time() - t_last >= 0.25  # not before the debounce delay
    assert len(diags) == 1 and diags[0].message.startswith("unknown constant `kxxxxx`")
    assert diags[0].range.start == position_of(new, "gain |kxxxxx")
    close_doc(client, uri)


async def test_unicode_columns_are_utf16(client: LanguageClient):
    """A character outside the BMP counts two UTF-16 units: the range of an error after
    one on the same line starts one unit later than its character column."""
    text = 'task t\nrobot r from "\U0001F916.xml" junk\n'
    path = ROOT / "tests" / "specs" / "unicode_lsp_probe.itasc"  # never written to disk
    uri = open_doc(client, path, text)
    diags = (await diagnostics_of(client, [uri]))[uri]
    assert len(diags) == 1 and diags[0].range.start.line == 1
    line = text.split("\n")[1]
    assert diags[0].range.start.character == line.index("junk") + 1
    close_doc(client, uri)


# ---- hover ---------------------------------------------------------------------------------------


def _model_joint(name: str) -> tuple[float, float]:
    root = ET.parse(MODEL).getroot()
    j = next(e for e in root.iter("joint") if e.get("name") == name)
    lo, hi = (float(x) for x in j.get("range", "").split())
    return lo, hi  # radians: the file says <compiler angle="radian">


async def _hover(client, uri: str, text: str, context: str) -> str:
    h = await client.text_document_hover_async(lsp.HoverParams(
        lsp.TextDocumentIdentifier(uri), position_of(text, context)))
    assert h is not None, context
    return h.contents.value


async def test_hover(client: LanguageClient):
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    await diagnostics_of(client, [uri])
    k = await _hover(client, uri, text, "const k_w|rist")
    assert "const" in k and "`1 1/s`" in k and "a rate" in k
    chain = await _hover(client, uri, text, "chain gr|asp")
    assert "cylindrical" in chain and "`pinched`" in chain and "`pinch`" in chain
    for c, q in (("h", "length"), ("theta", "angle"), ("r", "length"), ("alpha", "angle")):
        assert re.search(rf"`grasp\.{c}` \| {q}", chain), (c, chain)
    assert "translation along z" in chain and "r = 0" in chain  # meaning, singularity
    joint = await _hover(client, uri, text, "arm_j|3, arm_j4")
    lo, hi = _model_joint("arm_j3")
    nums = [float(x) for x in re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", joint.split("[", 1)[1])[:2]]
    assert math.isclose(nums[0], lo, rel_tol=1e-5) and math.isclose(nums[1], hi, rel_tol=1e-5)
    assert "velocity" in joint
    con = await _hover(client, uri, text, "constraint ma|nip")
    assert "level 2" in con and "gain 0.2 1/s" in con and "equality" in con
    unit = await _hover(client, uri, text, "[-90, 90, 0] d|eg")
    assert "an angle" in unit and "0.0174533 rad" in unit
    close_doc(client, uri)


async def test_hover_values_are_si(client: LanguageClient):
    path = ROOT / "tests" / "specs" / "coverage_arm.itasc"
    text = path.read_text()
    uri = open_doc(client, path, text)
    await diagnostics_of(client, [uri])
    # side = reach * sin(30 deg) - 0.1 m with reach = 0.4 m + 5 cm: 0.45 * 0.5 - 0.1
    side = await _hover(client, uri, text, "const si|de")
    assert "`0.125 m`" in side and "a length" in side
    k = await _hover(client, uri, text, "param |k")
    assert "`1.5 1/s`" in k  # 2 * 0.75 1/s
    close_doc(client, uri)


# ---- completion ----------------------------------------------------------------------------------


async def _complete(client, uri: str, text: str, version: int) -> list[str]:
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
        [lsp.TextDocumentContentChangeWholeDocument(text=text)]))
    lines = text.split("\n")
    result = await client.text_document_completion_async(lsp.CompletionParams(
        lsp.TextDocumentIdentifier(uri), lsp.Position(len(lines) - 1, len(lines[-1]))))
    items = result.items if isinstance(result, lsp.CompletionList) else result
    return [i.label for i in sorted(items, key=lambda i: i.sort_text or i.label)]


async def test_completion_reads_the_robot_model(client: LanguageClient):
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    await diagnostics_of(client, [uri])  # the first check loaded the model
    root = ET.parse(MODEL).getroot()
    sites = {e.get("name") for e in root.iter("site") if e.get("name")}
    joints = {e.get("name") for e in root.iter("joint") if e.get("name")}
    got = await _complete(client, uri, text + "\nframe f on lwr_sdh site ", 2)
    assert set(got) == sites
    got = await _complete(client, uri, text + "\nconstraint c: q.", 3)
    assert joints <= set(got) and {"arm", "hand"} <= set(got)
    got = await _complete(client, uri, text + "\nconstraint c: grasp.", 4)
    assert got[:6] and set(got[:6]) == {"h", "theta", "r", "alpha", "beta", "gamma"}
    got = await _complete(client, uri, text + "\nconstraint c: grasp.r -> 3 ", 5)
    assert {"m", "mm", "deg", "gain", "priority"} <= set(got)
    got = await _complete(client, uri, text + "\n", 6)
    assert {"constraint", "chain", "phase", "robot"} <= set(got)
    got = await _complete(client, uri, text + "\nphase p {\n    activate ", 7)
    assert {"reach", "manip", "grip"} <= set(got) and "approach" not in got
    got = await _complete(client, uri, text + "\nconst c = 2 * ", 8)
    assert {"k_wrist", "k_hand", "pi", "sin"} <= set(got)
    close_doc(client, uri)


# ---- navigation --------------------------------------------------------------------------------


def _code_positions(text: str, name: str) -> list[tuple[int, int]]:
    """(line, character) of every whole-word `name` outside comments and strings (but the index
    kind `manipulability` of `index NAME: manipulability`, which is not the flag)."""
    out = []
    for i, ln in enumerate(text.split("\n")):
        code = re.sub(r'"[^"]*"', lambda m: " " * len(m.group()), ln.split("#", 1)[0])
        out += [(i, m.start()) for m in re.finditer(rf"(?<![\w.]){name}\b", code)
                if not re.search(r"index\s+\w+\s*:\s*$", code[:m.start()])]
    return out


DECLS = {  # name -> the declaring text (its name at the `|`)
    "manipulability": "flag |manipulability", "k_wrist": "const |k_wrist",
    "lwr_sdh": "robot |lwr_sdh", "arm": "group |arm", "glass": "object |glass",
    "pinched": "frame |pinched", "grasp": "chain |grasp", "i_z": "index |i_z",
    "pinch_synergy": "synergy |pinch_synergy", "reach": "constraint |reach",
    "lift": "phase |lift", "place": "chain |place",
}


async def test_definition_and_references_of_every_kind_of_name(client: LanguageClient):
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    await diagnostics_of(client, [uri])
    for name, decl in DECLS.items():
        want_decl = position_of(text, decl)
        uses = _code_positions(text, name)
        assert len(uses) >= 2, name
        for line, ch in uses:
            pos = lsp.Position(line, ch + 1)
            locs = await client.text_document_definition_async(lsp.DefinitionParams(
                lsp.TextDocumentIdentifier(uri), pos))
            assert [(x.range.start.line, x.range.start.character) for x in locs] == [
                (want_decl.line, want_decl.character)], (name, line)
        refs = await client.text_document_references_async(lsp.ReferenceParams(
            text_document=lsp.TextDocumentIdentifier(uri), position=lsp.Position(*uses[-1]),
            context=lsp.ReferenceContext(include_declaration=True)))
        got = sorted((r.range.start.line, r.range.start.character) for r in refs)
        assert got == sorted(uses), name
    # a chain coordinate: `grasp.r` in two constraints and one condition
    pos = position_of(text, "grasp.|r <")
    refs = await client.text_document_references_async(lsp.ReferenceParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=pos,
        context=lsp.ReferenceContext(include_declaration=True)))
    got = sorted((r.range.start.line, r.range.start.character) for r in refs)
    declared = position_of(text, "(h, theta, |r, alpha")  # its name in the chain's list
    assert got == sorted([(declared.line, declared.character)] + [
        (i, ln.index("grasp.r ") + 6) for i, ln in enumerate(text.split("\n"))
        if "grasp.r " in ln.split("#")[0]])
    # a joint is defined in the robot's model file
    locs = await client.text_document_definition_async(lsp.DefinitionParams(
        lsp.TextDocumentIdentifier(uri), position_of(text, "arm_|j2,")))
    assert len(locs) == 1 and locs[0].uri == MODEL.resolve().as_uri()
    model_line = MODEL.read_text().split("\n")[locs[0].range.start.line]
    assert '<joint name="arm_j2"' in model_line
    close_doc(client, uri)


async def test_rename(client: LanguageClient):
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    await diagnostics_of(client, [uri])
    edit = await client.text_document_rename_async(lsp.RenameParams(
        lsp.TextDocumentIdentifier(uri), position_of(text, "gain k_w|rist"), "k_arm"))
    edits = edit.changes[uri]
    assert len(edits) == len(_code_positions(text, "k_wrist"))
    renamed = _apply(text, edits)
    expected = "\n".join(re.sub(r"\bk_wrist\b", "k_arm", ln.split("#", 1)[0])
                         + ("#" + ln.split("#", 1)[1] if "#" in ln else "")
                         for ln in text.split("\n"))
    assert renamed == expected
    # the renamed spec still checks: the same `itascc check` result (no errors)
    probe = REFERENCE.with_name("_renamed_probe.itasc")
    try:
        probe.write_text(renamed)
        assert cli_check(probe) == []
    finally:
        probe.unlink()
    # names from the robot model cannot be renamed here
    with pytest.raises(Exception, match="robot model"):
        await client.text_document_prepare_rename_async(lsp.PrepareRenameParams(
            lsp.TextDocumentIdentifier(uri), position_of(text, "arm_|j2,")))
    with pytest.raises(Exception, match="already declared"):
        await client.text_document_rename_async(lsp.RenameParams(
            lsp.TextDocumentIdentifier(uri), position_of(text, "gain k_w|rist"), "k_hand"))
    close_doc(client, uri)


def _apply(text: str, edits: list[lsp.TextEdit]) -> str:
    lines = text.split("\n")
    for e in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character),
                    reverse=True):
        assert e.range.start.line == e.range.end.line
        ln = lines[e.range.start.line]
        lines[e.range.start.line] = (ln[:e.range.start.character] + e.new_text
                                     + ln[e.range.end.character:])
    return "\n".join(lines)


async def test_document_symbols_list_every_declaration(client: LanguageClient):
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    syms = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(
        lsp.TextDocumentIdentifier(uri)))
    decl = re.compile(r"^(task|flag|const|param|robot|object|frame|chain|index|synergy|output"
                      r"|constraint|phase) (\w+)", re.M)
    assert [s.name for s in syms if s.name != "models/pinch_scene.xml"] == [
        m.group(2) for m in decl.finditer(text)]
    robot = next(s for s in syms if s.name == "lwr_sdh")
    assert [c.name for c in robot.children] == ["arm", "hand"]
    close_doc(client, uri)


async def test_formatting_is_itascc_fmt(client: LanguageClient):
    messy = REFERENCE.read_text().replace("const k_wrist = 1.0 1/s", "const   k_wrist=1.0  1/s")
    messy = messy.replace("    group arm", "  group   arm")
    path = REFERENCE.with_name("_fmt_probe.itasc")
    try:
        path.write_text(messy)
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert cli.main(["fmt", str(path)]) == 0
    finally:
        path.unlink()
    uri = open_doc(client, path, messy)
    edits = await client.text_document_formatting_async(lsp.DocumentFormattingParams(
        lsp.TextDocumentIdentifier(uri), lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert len(edits) == 1 and edits[0].range.start == lsp.Position(0, 0)
    assert edits[0].new_text == out.getvalue() != messy
    # a spec with a syntax error: no edit
    broken = messy.replace("chain grasp:", "chain grasp")
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=uri, version=2),
        [lsp.TextDocumentContentChangeWholeDocument(text=broken)]))
    edits = await client.text_document_formatting_async(lsp.DocumentFormattingParams(
        lsp.TextDocumentIdentifier(uri), lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert not edits
    close_doc(client, uri)


async def test_semantic_tokens(client: LanguageClient):
    legend = client.initialize_result.capabilities.semantic_tokens_provider.legend
    text = REFERENCE.read_text()
    uri = open_doc(client, REFERENCE, text)
    await diagnostics_of(client, [uri])
    toks = await client.text_document_semantic_tokens_full_async(lsp.SemanticTokensParams(
        lsp.TextDocumentIdentifier(uri)))
    lines = text.split("\n")
    decoded, line, start = {}, 0, 0
    data = toks.data
    for i in range(0, len(data), 5):
        dl, ds, length, typ, mods = data[i:i + 5]
        line, start = line + dl, (start + ds if dl == 0 else ds)
        word = lines[line][start:start + length]
        names = [m for b, m in enumerate(legend.token_modifiers) if mods >> b & 1]
        decoded.setdefault(word, set()).add((legend.token_types[typ], tuple(names)))
    assert ("keyword", ()) in decoded["constraint"]
    assert ("variable", ("declaration", "readonly")) in decoded["k_wrist"]
    assert ("variable", ("readonly",)) in decoded["k_wrist"]
    assert ("number", ()) in decoded["1.0"] and ("type", ()) in decoded["1/s"]
    assert ("property", ()) in decoded["arm_j1"]  # a joint
    assert ("type", ("defaultLibrary",)) in decoded["cylindrical"]
    assert any(w.startswith("# Pinch grasp") for w in decoded)  # comments
    close_doc(client, uri)


# ---- robustness ---------------------------------------------------------------------------------


async def test_the_fuzz_corpus_does_not_kill_the_server(client: LanguageClient):
    """Saved fuzz findings, the broken specs and seeded mutations of the specs through
    open, change, hover, completion, symbols, formatting and semantic tokens; every
    request must be answered (no error response) and the server stays up."""
    import random

    sys.path.insert(0, str(ROOT / "tests"))
    from mutate import mutate

    texts = [p.read_bytes().decode("utf-8", "surrogateescape").encode(
        "utf-8", "surrogatepass").decode("utf-8", "replace")
        for p in sorted((ROOT / "tests" / "fuzz_regressions").glob("*.itasc")) + BROKEN]
    rng = random.Random(20260117)
    seeds = [p.read_text() for p in GOOD]
    for _ in range(40):
        texts.append(mutate(rng.choice(seeds), rng))
    path = ROOT / "tests" / "specs" / "fuzz_lsp_probe.itasc"  # never written to disk
    uri = uri_of(path)
    doc = lsp.TextDocumentIdentifier(uri)
    open_doc(client, path, texts[0])
    for v, text in enumerate(texts[1:], start=2):
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=v),
            [lsp.TextDocumentContentChangeWholeDocument(text=text)]))
        lines = text.split("\n")
        spots = [lsp.Position(0, 0), lsp.Position(len(lines) - 1, len(lines[-1]))]
        for _ in range(2):
            i = rng.randrange(len(lines))
            spots.append(lsp.Position(i, rng.randrange(len(lines[i]) + 1)))
        for pos in spots:
            await client.text_document_hover_async(lsp.HoverParams(doc, pos))
            await client.text_document_completion_async(lsp.CompletionParams(doc, pos))
            await client.text_document_definition_async(lsp.DefinitionParams(doc, pos))
        await client.text_document_semantic_tokens_full_async(lsp.SemanticTokensParams(doc))
        await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(doc))
        await client.text_document_formatting_async(lsp.DocumentFormattingParams(
            doc, lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    # the debounced check of the last text publishes, and the server still answers
    client.published.pop(uri, None)
    await diagnostics_of(client, [uri])
    status = await client.protocol.send_request_async("itasc/status", {})
    assert status.checks > 0
    # a handler that failed answers "nothing" but logs it: none may have
    failures = [m.message for m in client.log_messages if "failed" in m.message]
    assert not failures, failures[:3]
    assert not [d for d in client.diagnostics[uri] if d.code == "internal"]
    close_doc(client, uri)


async def test_the_server_loads_neither_casadi_nor_mujoco(client: LanguageClient):
    uri = open_doc(client, REFERENCE)
    await diagnostics_of(client, [uri])
    status = await client.protocol.send_request_async("itasc/status", {})
    # the robot model was read (the spec's frames on its sites resolve: no error) by the
    # model stage's own readers: none of the heavy libraries is loaded
    assert status.checks > 0 and not [d for d in client.diagnostics[uri] if d.severity == 1]
    assert not {"casadi", "mujoco", "pinocchio"} & set(status.modules)
    close_doc(client, uri)
