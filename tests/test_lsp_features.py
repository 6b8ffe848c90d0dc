"""The language server's pure feature functions, called directly (no server process).

Oracles: Python's own UTF-16/UTF-8 codecs for the position conversions, the parser's
syntax tree for the tolerant lexer and the symbol index (every unit and every name the
parser sees must be found there too), and hand-computed values for hover.
"""

from __future__ import annotations

import dataclasses
import random
from pathlib import Path

import pytest

from itasc_dsl.front import syntax
from itasc_dsl.front.source import Span
from itasc_dsl.tools.lsp.analysis import check_document, parse_document
from itasc_dsl.tools.lsp.complete import complete
from itasc_dsl.tools.lsp.document import make_snapshot
from itasc_dsl.tools.lsp.formatting import format_text
from itasc_dsl.tools.lsp.hover import hover
from itasc_dsl.tools.lsp.lexer import lex
from itasc_dsl.tools.lsp.navigate import RenameError, definition, prepare_rename, rename
from itasc_dsl.tools.lsp.positions import (
    UTF8,
    UTF16,
    Lines,
    chars_to_units,
    position_to_point,
    span_to_range,
    units_to_chars,
)

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "specs" / "pinch_grasp.itasc"
GOOD = sorted(p for d in ("specs", "examples/specs", "tests/specs")
              for p in (ROOT / d).glob("*.itasc"))


@pytest.fixture(scope="module")
def reference():
    text = REFERENCE.read_text()
    checked = check_document(text, REFERENCE)
    assert checked.program is not None
    return text, checked


def _point(text: str, context: str) -> tuple[int, int]:
    before, _, after = context.partition("|")
    i = text.index(before + after) + len(before)
    return text.count("\n", 0, i) + 1, i - (text.rfind("\n", 0, i) + 1) + 1


# ---- positions --------------------------------------------------------------------------------


def test_code_units_agree_with_the_codecs():
    rng = random.Random(7)
    alphabet = ["a", "Z", "_", " ", "é", "中", "\U0001F916", "\U00010348", "\t"]
    for _ in range(300):
        line = "".join(rng.choice(alphabet) for _ in range(rng.randrange(12)))
        for col in range(len(line) + 1):
            u16 = len(line[:col].encode("utf-16-le")) // 2
            u8 = len(line[:col].encode("utf-8"))
            assert chars_to_units(line, col, UTF16) == u16
            assert chars_to_units(line, col, UTF8) == u8
            assert units_to_chars(line, u16, UTF16) == col
            assert units_to_chars(line, u8, UTF8) == col


def test_spans_become_zero_based_exclusive_ranges():
    lines = Lines.of("task t\nconst \U0001F916x = 1\n")
    # `= 1` is at characters 10..11 (1-based) on line 2; the emoji counts twice in UTF-16
    assert span_to_range(Span(2, 10, 2, 11), lines) == (1, 10, 1, 11)
    assert span_to_range(Span(2, 10, 2, 11), lines, UTF8) == (1, 12, 1, 13)
    assert position_to_point(1, 10, lines) == (2, 10)
    # a byte order mark stays in the editor's text but not in the compiler's columns
    bom = Lines.of("\ufefftask t\n")
    assert span_to_range(Span(1, 6, 1, 7), bom) == (0, 6, 0, 7)
    assert position_to_point(0, 6, bom) == (1, 6)
    # past the end of the file: clamped to just after the last character
    assert span_to_range(Span(9, 1, 9, 2), lines) == (1, 13, 1, 13)


# ---- the lexer and the index against the parser -----------------------------------------------


def _nodes(node):
    """Every dataclass node below ``node`` (iteratively: specs nest up to 100 levels)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if dataclasses.is_dataclass(n):
            yield n
            stack.extend(getattr(n, f.name) for f in dataclasses.fields(n))
        elif isinstance(n, tuple):
            stack.extend(n)


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.stem)
def test_lexer_and_index_see_what_the_parser_sees(path: Path):
    text = path.read_text()
    checked = check_document(text, path)
    spec = checked.parsed.spec
    assert spec is not None
    toks = {(t.line, t.column): t for t in lex(text)}
    units = {(t.line, t.column) for t in toks.values() if t.kind == "unit"}
    tree_units = {(n.unit_span.line, n.unit_span.column) for n in _nodes(spec)
                  if isinstance(n, syntax.WithUnit)}
    assert units == tree_units
    snap = make_snapshot(text, path, checked)
    if any(m is None for m in snap.index.models.values()):
        # joint and site names resolve through the robot model: a spec whose model needs
        # an optional extra (example-robot-data) cannot be indexed without it
        pytest.skip("a robot model of this spec is not installed (the `robots` extra)")
    task = {(i.name.span.line, i.name.span.column) for i in spec.items
            if isinstance(i, syntax.Task)}
    for n in _nodes(spec):
        if isinstance(n, (syntax.Ident, syntax.Name)) and (n.span.line, n.span.column) not in task:
            tok = toks[(n.span.line, n.span.column)]
            # an imported name (`arm.spare`) is several tokens: its span starts at the first
            assert tok.text == n.name.split(".")[0] and tok.kind in ("name", "keyword"), n
            occ = snap.index.at(n.span.line, n.span.column)
            assert occ is not None and occ.span == n.span, n
            # a declared name resolves to a declaration the index knows
            if occ.key[0] in ("name", "constraint", "phase", "coord"):
                assert occ.key in snap.index.symbols, occ


# ---- hover, completion, navigation on texts that do not parse ---------------------------------


def test_hover_value_and_joint_while_the_text_has_a_syntax_error(reference):
    text, checked = reference
    broken = text + "\nconstraint oops: grasp.r ->\n"
    assert parse_document(broken, REFERENCE).spec is None
    snap = make_snapshot(broken, REFERENCE, checked, checked.parsed)
    assert snap.stale
    h = hover(snap, *_point(broken, "const k_w|rist"))
    assert h is not None and "`1 1/s`" in h.markdown
    h = hover(snap, *_point(broken, "initial ar|m ="))
    assert h is not None and "group" in h.markdown and "`arm_j7`" in h.markdown
    assert definition(snap, *_point(broken, "gain k_w|rist")) == [
        (None, checked.parsed.spec.items[2].name.span)]
    with pytest.raises(RenameError, match="syntax error"):
        prepare_rename(snap, *_point(broken, "gain k_w|rist"))


def test_units_of_the_expected_dimension_come_first(reference):
    text, checked = reference
    for tail, first in (("constraint c: grasp.r -> 0 m gain 2 ", "1/s"),
                        ("constraint c: grasp.r -> ramp 0 to 1 over 3 ", "s"),
                        ("frame f on glass at [0, 0, 1] ", "m")):
        new = text + "\n" + tail
        snap = make_snapshot(new, REFERENCE, checked, checked.parsed)
        lines = new.split("\n")
        got = [e for e in complete(snap, len(lines), len(lines[-1]) + 1) if e.kind == "unit"]
        assert got and got[0].label == first, (tail, [e.label for e in got[:3]])


def test_completion_right_after_a_number_glues_the_unit(reference):
    text, checked = reference
    new = text + "\nconst c = 2.5"
    snap = make_snapshot(new, REFERENCE, checked, checked.parsed)
    lines = new.split("\n")
    got = complete(snap, len(lines), len(lines[-1]) + 1)
    assert got and all(e.kind == "unit" and e.glued for e in got)


def test_rename_refuses_what_the_spec_does_not_declare(reference):
    text, checked = reference
    snap = make_snapshot(text, REFERENCE, checked)
    extra = text + "\nchain extra: cartesian world -> pinch\noutput ez = extra.z\n"
    with pytest.raises(RenameError, match="default coordinate"):
        prepare_rename(make_snapshot(extra, REFERENCE, checked), *_point(extra, "extra.|z"))
    with pytest.raises(RenameError, match="keyword"):
        rename(snap, *_point(text, "const k_w|rist"), "gain")
    with pytest.raises(RenameError, match="not a name"):
        rename(snap, *_point(text, "const k_w|rist"), "2x")
    spans = rename(snap, *_point(text, "chain gr|asp"), "hand_pose")
    assert len(spans) == text.count("grasp.") + 1


def test_formatting_leaves_canonical_and_broken_specs_alone():
    text = REFERENCE.read_text()
    assert format_text(text, REFERENCE) == text  # the reference spec is formatted
    assert format_text(text.replace("chain grasp:", "chain grasp"), REFERENCE) is None
    assert format_text("\ufeff" + text, REFERENCE) == "\ufeff" + text
    assert format_text("task t\n\x00", None) is None


AVOID_SPEC = ROOT / "examples" / "specs" / "avoid_glass.itasc"


def test_avoid_completion_offers_what_the_grammar_takes():
    """After `avoid`: `self` and the sets it may name; after the sets, each option not yet
    given, and each offered option, written with a value, parses (the parser is the
    oracle); a value of margin/allowance/activation ranks metres first."""
    from itasc_dsl.front.parser import parse, source_from_bytes

    text = AVOID_SPEC.read_text()
    checked = check_document(text, AVOID_SPEC)
    assert checked.program is not None

    def labels(tail: str, kind: str | None = None) -> list[str]:
        new = text + "\n" + tail
        snap = make_snapshot(new, AVOID_SPEC, checked, checked.parsed)
        lines = new.split("\n")
        return [e.label for e in complete(snap, len(lines), len(lines[-1]) + 1)
                if kind is None or e.kind == kind]

    first = set(labels("avoid "))
    assert {"self", "arm", "hand", "lwr", "obstacle", "world", "arm_link4"} <= first, first
    assert {"arm", "obstacle", "world"} <= set(labels("avoid hand with "))
    assert "with" in labels("avoid hand ")
    values = {"margin": "1 cm", "allowance": "0.1 mm", "activation": "5 cm",
              "gain": "5 1/s", "if": "avoidance", "except": "in reach"}
    head = "avoid hand with obstacle"
    offered = [w for w in labels(head + " ") if w in values or w == "with"]
    assert sorted(offered) == sorted(values), offered
    for word in offered:
        stmt = f"{head} {word} {values[word]}\n"
        parse(source_from_bytes((text + "\n" + stmt).encode(), str(AVOID_SPEC), AVOID_SPEC))
    rest = labels(head + " margin 2 cm ")
    assert "margin" not in rest and {"allowance", "activation", "gain", "if"} <= set(rest)
    assert labels(head + " allowance 1 ", "unit")[0] == "m"
    assert "avoidance" in labels(head + " if ")
    assert {"k_go", "d_go"} <= set(labels(head + " margin "))
    assert "reach" in labels("phase reach {\n    activate go_x\n}\n" + head + " except in ")
    assert "with" in labels("clearance c2: hand ")
    assert "obstacle" in labels("clearance c2: hand with ")
