"""Front end: parser, checker, fmt and the command line on valid and invalid input."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from cli_helpers import ROOT, itascc

from itasc_dsl.errors import SpecErrors
from itasc_dsl.front import ir
from itasc_dsl.front.check import check
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.irdump import to_plain
from itasc_dsl.front.parser import parse, read_source, source_from_bytes

SPEC_FILES = sorted((ROOT / "specs").glob("*.itasc"))
REF = ROOT / "specs" / "pinch_grasp.itasc"


def check_text(text: str, name: str = "specs/t.itasc") -> tuple[ir.TaskProgram, list]:
    """Check spec text as if it were a file in specs/ (model paths resolve there)."""
    source = source_from_bytes(text.encode(), name, ROOT / name)
    return check(parse(source), source)


def errors_of(text: str) -> list[str]:
    with pytest.raises(SpecErrors) as e:
        check_text(text)
    return [f"{d.span.line}:{d.span.column}: {d.message}" for d in e.value.diagnostics
            if d.severity == "error"]


ROBOT = 'robot r from "models/lwr_sdh.xml" { group arm = arm_j1, arm_j2, arm_j3 }\n'


# ---- command line -------------------------------------------------------------------------


def test_version_and_help():
    run = itascc("--version")
    assert run.code == 0 and "itascc" in run.out
    for cmd in ([], ["check"], ["fmt"], ["dump"], ["compile"]):
        run = itascc(*cmd, "--help")
        assert run.code == 0 and "usage:" in run.out


def test_check_reference_spec():
    run = itascc("check", "specs/pinch_grasp.itasc")
    assert run.code == 0, run.err


def test_errors_are_gcc_style_with_caret(tmp_path):
    spec = tmp_path / "bad.itasc"
    spec.write_text("task t\nconst a = 1 m\nconst b = a + 2 s\n")
    run = itascc("check", str(spec))
    assert run.code == 1
    lines = run.err.splitlines()
    assert lines[0] == f"{spec}:3:11: error: cannot add a length (m) and a time (s)"
    assert lines[1] == "    const b = a + 2 s"
    assert lines[2] == "              ^~~~~~~"


def test_all_errors_reported_in_source_order():
    errs = errors_of(ROBOT + "frame f on r site pinc\nconst k = -1\n"
                     "chain c: cylindrical f -> nowhere\nconstraint x: c.r -> 0 gain k\n"
                     "constraint y: q.arm_j9 -> 0\n")
    assert len(errs) >= 3
    assert errs[0].startswith("2:19: robot `r` has no site `pinc`; did you mean `pinch`?")
    lines = [int(e.split(":")[0]) for e in errs]
    assert lines == sorted(lines)
    assert any("arm_j9" in e and "did you mean `arm_j7`" in e for e in errs)


def test_unknown_file_binary_large_and_directory(tmp_path):
    run = itascc("check", str(tmp_path / "missing.itasc"))
    assert run.code == 1 and "no such file" in run.err and ":1:1: error:" in run.err
    garbage = tmp_path / "garbage.itasc"
    garbage.write_bytes(bytes(range(256)) * 10)
    run = itascc("check", str(garbage))
    assert run.code == 1 and "Traceback" not in run.err and ":1:1: error:" in run.err
    big = tmp_path / "big.itasc"
    big.write_text("# x\n" * 2_600_000)  # ~10 MB
    run = itascc("check", str(big))
    assert run.code == 1 and "too large" in run.err
    run = itascc("check", str(tmp_path))
    assert run.code == 1 and "directory" in run.err


def test_broken_model_file_is_located(tmp_path):
    shutil.copytree(ROOT / "specs" / "models", tmp_path / "models")
    (tmp_path / "models" / "broken.xml").write_text("<mujoco><worldbody><body>")
    spec = tmp_path / "s.itasc"
    spec.write_text('task t\nrobot r from "models/broken.xml"\nrobot s from "models/none.xml"\n')
    run = itascc("check", str(spec))
    assert run.code == 1
    assert f"{spec}:2:14: error: cannot load robot model `models/broken.xml`" in run.err
    assert f"{spec}:3:14: error: cannot load robot model `models/none.xml`" in run.err


def test_set_overrides_flags_and_constants():
    program, _ = check_text(open(REF).read())
    assert program.constraint("manip").enabled
    source = read_source(REF)
    off, _ = check(parse(source), source, {"manipulability": "off"})
    assert not off.constraint("manip").enabled
    assert all("manip" not in p.active for p in off.phases)
    assert off.levels == 1
    run = itascc("check", "specs/pinch_grasp.itasc", "--set", "manipulabilty=off")
    assert run.code == 1 and "did you mean `manipulability`" in run.err


def test_units_convert_to_si():
    program, _ = check_text(ROBOT + "const a = 90 deg\nconst d = 5 mm\n"
                            "frame f on world at [d, 2 * d, 0] rpy [0, 0, a]\n"
                            "frame g on r site pinch\nchain c: cartesian f -> g\n"
                            "constraint z: c.z in [-10 mm, 1 cm] gain 2 1/s\n"
                            "constraint y: c.alpha -> ramp 0 to a over 500 ms\n")
    f = next(fr for fr in program.frames if fr.name == "f")
    assert f.position == pytest.approx((0.005, 0.01, 0.0))
    z = program.constraint("z")
    assert (z.lower[0].value, z.upper[0].value) == pytest.approx((-0.01, 0.01))
    assert z.gain.value == 2.0
    y = program.constraint("y")
    assert y.target.end[0].value == pytest.approx(3.141592653589793 / 2)
    assert y.target.duration == pytest.approx(0.5)


@pytest.mark.parametrize("text, message", [
    ("constraint c: q.arm_j1 -> 0.1 m", "a target must be an angle (rad, deg), not a length (m)"),
    ("constraint c: q.arm_j1 in [1, 0]", "lower bound (1) must be below its upper bound (0)"),
    ("constraint c: q.arm_j1 -> 0 gain 0", "a gain must be positive, got 0"),
    ("constraint c: q.arm_j1 -> 0 gain 2 s", "a gain must be a rate (1/s), not a time (s)"),
    ("constraint c: q.arm_j1 -> 0 priority 1.5", "a priority is a whole number"),
    ("constraint c: q.arm -> [0, 0]", "a target must have 3 values, got 2"),
    ("synergy s on arm { column [1, 2] }", "must be a vector of 3, got a vector of 2"),
    ("frame f on world at [0, 0]", "a position must be a vector of 3"),
    ("frame f on world quat [0, 0, 0, 0]", "a quaternion must not be zero"),
    ("constraint c: q.arm_j1 -> ramp 0 to 1 over 0 s", "duration must be positive"),
    ("const a = 1 m m", "unexpected"),
    ("const a = (1 m) deg", "already has a unit"),
])
def test_checks(text, message):
    errs = errors_of(ROBOT + text + "\n")
    assert any(message in e for e in errs), errs


def test_unreachable_phase_and_unknown_references():
    errs = errors_of(ROBOT + "constraint c: q.arm_j1 -> 0\n"
                     "phase a { activate c\n next b when elapsed > 1 s }\n"
                     "phase b { activate cc }\nphase z { activate c }\n")
    assert any("unknown constraint `cc`; did you mean `c`?" in e for e in errs)
    assert any("phase `z` is never reached" in e for e in errs)


def test_every_error_is_located_in_the_spec():
    errs = errors_of(ROBOT + "frame f on nobody site x\nindex i: manipulabillity of f\n")
    assert errs and all(int(e.split(":")[0]) >= 1 and int(e.split(":")[1]) >= 1
                        for e in errs)
    assert any("did you mean `manipulability`" in e for e in errs)


# ---- fmt -------------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPEC_FILES, ids=lambda p: p.stem)
def test_fmt_is_idempotent_and_keeps_meaning(spec, tmp_path):
    source = read_source(spec)
    once = format_spec(parse(source), source)
    again_source = source_from_bytes(once.encode(), str(spec), spec)
    twice = format_spec(parse(again_source), again_source)
    assert once == twice
    assert once == source.text, "specs/ are kept in canonical layout (make fmt)"
    # Round trip: the formatted text means the same program (spans aside).
    a, _ = check(parse(source), source)
    b, _ = check(parse(again_source), again_source)
    assert _without_spans(to_plain(a)) == _without_spans(to_plain(b))
    comments = [line.split("#", 1)[1] for line in source.text.splitlines() if "#" in line]
    assert all(c in once for c in comments)


def test_fmt_canonical_layout_and_in_place(tmp_path):
    spec = tmp_path / "messy.itasc"
    messy = ("# head\ntask   t   # the task\n\n\n\nconst a=1+2*  3 # c\n"
             "phase p {activate x\n# inside\nnext q when elapsed>1 s and (not elapsed > 2 s or "
             "elapsed<3)}\n")
    spec.write_text(messy)
    run = itascc("fmt", str(spec))
    assert run.code == 0
    assert run.out == ("# head\ntask t  # the task\n\nconst a = 1 + 2 * 3  # c\n"
                       "phase p {\n    activate x\n    # inside\n    next q when elapsed > 1 s and "
                       "(not elapsed > 2 s or elapsed < 3)\n}\n")
    assert itascc("fmt", "--check", str(spec)).code == 1
    assert itascc("fmt", "--in-place", str(spec)).code == 0
    assert spec.read_text() == run.out
    assert itascc("fmt", "--check", str(spec)).code == 0


def test_fmt_keeps_needed_parentheses():
    source = source_from_bytes(b"const a = (1 - 2) - (3 - 4) / (5 * -(6 + 7))\n"
                               b"const b = (pi / 2) rad\n", "x.itasc")
    text = format_spec(parse(source), source)
    assert text == ("const a = 1 - 2 - (3 - 4) / (5 * -(6 + 7))\n"
                    "const b = (pi / 2) rad\n")


def test_fmt_refuses_broken_spec(tmp_path):
    spec = tmp_path / "b.itasc"
    spec.write_text("task t\nconst = 1\n")
    before = spec.read_text()
    run = itascc("fmt", "--in-place", str(spec))
    assert run.code == 1 and ":2:7: error:" in run.err
    assert spec.read_text() == before


# ---- dump --------------------------------------------------------------------------------


def test_dump_ast_and_ir_are_stable():
    a = itascc("dump", "--ast", "specs/pinch_grasp.itasc")
    b = itascc("dump", "--ast", "specs/pinch_grasp.itasc")
    assert a.code == 0 and a.out == b.out and "node: Spec" in a.out
    c = itascc("dump", "--ir", "specs/pinch_grasp.itasc")
    assert c.code == 0 and "glass pose: x y z qw qx qy qz" in c.out
    assert str(ROOT) not in c.out  # no absolute paths in dumps


def test_installed_package_finds_grammar_and_codegen(tmp_path):
    """A non-editable install carries grammar/ and codegen/ as package data."""
    import subprocess
    import sys

    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(ROOT)], check=True,
                   capture_output=True)
    code = ("import itasc_dsl.resources as r, itasc_dsl;"
            "assert 'site' in itasc_dsl.__file__, itasc_dsl.__file__;"
            "assert (r.grammar_dir() / 'itasc.lark').is_file();"
            "assert any(r.codegen_dir().iterdir()); print('ok')")
    env = dict(os.environ, PYTHONPATH=str(target))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path,
                         capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def _without_spans(x):
    if isinstance(x, dict):
        return {k: _without_spans(v) for k, v in x.items() if k != "at"}
    if isinstance(x, list):
        return [_without_spans(v) for v in x]
    return x


def test_path_of_robot_is_relative_to_spec(tmp_path):
    # The same spec checked from another working directory finds its models.
    run = itascc("check", str(REF), cwd=Path("/"))
    assert run.code == 0, run.err


def test_damping_zero_is_the_default_written_out():
    """`damping 0` means no damping (docs/language.md: `D >= 0`, default 0), for a
    constraint and for a rate limit; a negative damping is an error."""
    def spec(a: str, b: str) -> str:
        return (ROBOT + f"constraint x: q.arm_j1 -> 0 deg{a}\n"
                f"constraint v: rate q.arm_j2 <= 1 rad/s{b}\n")

    plain, _ = check_text(spec("", ""))
    zero, _ = check_text(spec(" damping 0", " damping 0"))
    assert [c.damping for c in zero.constraints] == [0.0, 0.0]
    assert _without_spans(to_plain(zero)) == _without_spans(to_plain(plain))
    errs = errors_of(spec(" damping -0.1", ""))
    assert errs and "a damping must be non-negative" in errs[0], errs
