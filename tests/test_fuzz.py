"""The front-end fuzzer in the test suite: a short campaign and the saved findings.

``tests/fuzz_front.py`` is the fuzzer (``make fuzz``: 50,000 inputs). Here:

- a short seeded campaign (``FUZZ_INPUTS``, default 200 inputs) must have no finding: no
  exception other than ``SpecErrors`` escapes parse + check, every diagnostic lies inside
  the text, and no input under 10 kB takes over 1 s of CPU;
- every input saved in ``tests/fuzz_regressions/`` (earlier findings) is replayed: it
  must now be reported as a located error whose message contains the note's ``expect:``
  line (so the fix, not just the absence of a crash, is checked);
- the nesting limit that fixed the RecursionError findings: a statement just under
  ``MAX_NESTING`` still checks, formats and evaluates to the right number; one far over
  it is one located error, not a crash.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from fuzz_front import REGRESSIONS, campaign, check_input, regression_seed_path

from itasc_dsl.errors import SpecErrors
from itasc_dsl.front import ir
from itasc_dsl.front.check import check
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.parser import MAX_NESTING, parse, source_from_bytes

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "pinch_grasp.itasc"
N_INPUTS = int(os.environ.get("FUZZ_INPUTS", "200"))
CASES = sorted(REGRESSIONS.glob("*.itasc"))


def test_short_campaign_has_no_finding():
    res = campaign(N_INPUTS, seed=20261216, save=False, log=None)
    assert res["inputs"] == N_INPUTS
    problems = [p for _, p, _ in res["findings"]]
    assert not problems, f"{len(problems)} findings; first:\n{problems[0]}"
    assert res["small_inputs"] > N_INPUTS // 2  # most inputs are under the 10 kB bound
    assert res["small_cpu_s"]["max"] <= 1.0


def _note(case: Path) -> dict[str, str]:
    lines = case.with_suffix(".txt").read_text(encoding="utf-8").splitlines()
    return dict(line.split(": ", 1) for line in lines[:3] if ": " in line)


def test_every_regression_case_has_a_note():
    assert CASES, "tests/fuzz_regressions/ is empty"
    for case in CASES:
        note = _note(case)
        assert "seed spec" in note and ("expect" in note or "expect-fmt" in note), case


@pytest.mark.parametrize("case", CASES, ids=lambda p: p.stem)
def test_regression_case(case):
    """``expect: MESSAGE``: now one of the located errors; ``expect-fmt: unchanged``: the
    input is already canonical (a mutant of a formatted spec that only touched a
    comment), so fmt must give it back byte for byte."""
    text = case.read_bytes().decode("utf-8", "surrogateescape")
    seed = regression_seed_path(case)
    problem, _, cpu = check_input(seed, text)
    assert problem is None, problem
    note = _note(case)
    source = source_from_bytes(case.read_bytes(), str(seed.relative_to(ROOT)), seed)
    if "expect-fmt" in note:
        assert note["expect-fmt"] == "unchanged"
        assert format_spec(parse(source), source) == text
        return
    with pytest.raises(SpecErrors) as err:
        check(parse(source), source)
    messages = [d.message for d in err.value.diagnostics]
    assert any(note["expect"] in m for m in messages), messages


@pytest.mark.parametrize("sep", ["\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x85",
                                 "\u2028", "\u2029"])
def test_unicode_line_breaks_in_a_comment_do_not_shift_lines(sep):
    """Only "\n" ends a line for the parser; str.splitlines also breaks at these, which
    shifted fmt's blank lines and the caret line of every later diagnostic."""
    text = SPEC.read_text(encoding="utf-8")
    text = text.replace("# Pinch grasp", f"# Pinch{sep}grasp", 1)
    text = text.replace("frame pinched on glass", "frame pinched on glas", 1)
    source = source_from_bytes(text.encode("utf-8"), "specs/pinch_grasp.itasc", SPEC)
    spec = parse(source)
    assert format_spec(spec, source) == text  # the spec is canonical: fmt changes nothing
    with pytest.raises(SpecErrors) as err:
        check(spec, source)
    (d,) = [d for d in err.value.diagnostics if "glas" in d.message]
    assert d.span.line == 1 + text[:text.index("on glas ")].count("\n")
    assert source.line_text(d.span.line).startswith("frame pinched on glas ")


def _with(statement: str) -> tuple:
    text = SPEC.read_text(encoding="utf-8") + "\n" + statement + "\n"
    source = source_from_bytes(text.encode("utf-8"), "specs/pinch_grasp.itasc", SPEC)
    return text, source


# depth below the statement: constraint -> target -> with_unit -> the operators
DEEP = MAX_NESTING - 10


@pytest.mark.parametrize("op", ["+", "*"])
def test_deep_but_allowed_expression_checks_and_evaluates(op):
    terms = [str(1 + (i == 0)) for i in range(DEEP)]  # 2 + 1 + 1 ... or 2 * 1 * 1 ...
    expr = f" {op} ".join(terms)
    expect_mm = DEEP + 1 if op == "+" else 2
    _, source = _with(f"constraint deep: grasp.h -> ({expr}) mm gain k_wrist")
    spec = parse(source)
    program, _ = check(spec, source)
    target = program.constraint("deep").target
    assert ir.constant_value(target.end[0]) == pytest.approx(expect_mm * 1e-3)
    # fmt keeps the expression and its output parses to the same layout
    out = format_spec(spec, source)
    again = source_from_bytes(out.encode("utf-8"), "specs/pinch_grasp.itasc", SPEC)
    assert format_spec(parse(again), again) == out


@pytest.mark.parametrize("make", [
    lambda d: "const c = " + " + ".join(["1"] * d) + " m",
    lambda d: "const c = " + "-" * d + "1 m",
    lambda d: "const c = " + "[" * d + "1" + "]" * d,
    lambda d: "phase p2 {\n    next approach when " + "not " * d + "elapsed > 1 s\n}",
], ids=["sum", "neg", "vector", "not"])
def test_too_deep_is_one_located_error(make):
    text, source = _with(make(3000))
    with pytest.raises(SpecErrors) as err:
        parse(source)
    (d,) = err.value.diagnostics
    assert "nested too deeply" in d.message
    first_line = SPEC.read_text(encoding="utf-8").count("\n") + 2
    assert d.span.line in (first_line, first_line + 1)
    assert d.span.column > 1
