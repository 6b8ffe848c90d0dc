"""Issue 14, item 11: reusable spec fragments (examples/specs/imports.itasc).

Oracles: the same task written as one file by hand (the fragments' text pasted in, their
names renamed): its lowered problem takes the same values at random configurations, so an
import is exactly a textual inclusion with names kept apart; and the closed loop of the
imported spec follows the first-order law of an imported gain. Diagnostics in an imported
file point into it, with the caret drawn from its own text."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, build, closed_loop

SPEC = EXAMPLES / "imports.itasc"

INLINED = f"""task inlined
robot arm_lwr from "{ARM}" {{
    group arm_arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    initial arm_arm = [0, 60, 0, -90, 0, 30, 0] deg
}}
const arm_k = 2 1/s
frame arm_tool on arm_lwr site flange
chain arm_place: cartesian world -> arm_tool
constraint arm_spare: q.arm_arm away from limits by 10 % priority 2
const table_above = 5 cm
frame table_goal on world at [0.35, 0.2, 0.75] m
frame goal on world at [0.3, -0.2, 0.8] m
chain to_table: cartesian table_goal -> arm_tool
chain to_mine: cartesian goal -> arm_tool
constraint over_table: to_table.(x, y, z) -> [0, 0, table_above] gain arm_k
constraint over_mine: to_mine.(x, y, z) -> 0 gain arm_k
phase first {{
    activate over_table, arm_spare
    next second when to_table.z within 1 mm of 5 cm and elapsed > 1 s
}}
phase second {{
    activate over_mine, arm_spare
}}
"""


@pytest.mark.slow
def test_an_import_is_the_inlined_text_with_names_kept_apart(tmp_path):
    from itasc_dsl.pipeline import Pipeline
    from itasc_dsl.symbolic.numeric import evaluate

    pipe = Pipeline()
    imported = pipe.check_file(SPEC).program
    names = {f.name for f in imported.frames}
    assert {"arm.tool", "table.goal", "goal"} <= names  # the two goals kept apart
    inlined_spec = tmp_path / "inlined.itasc"
    inlined_spec.write_text(INLINED)
    inlined = pipe.check_file(inlined_spec).program
    a, b = pipe.lower(imported), pipe.lower(inlined)
    assert [n.replace(".", "_", 1) if n.startswith(("arm.", "table.")) else n
            for n in a.output_names] == list(b.output_names)
    rng = np.random.default_rng(0)
    q0 = np.array([j.initial for j in imported.joints])
    for _ in range(3):
        q = q0 + rng.uniform(-0.3, 0.3, q0.size)
        va, vb = evaluate(a, q, 0.5), evaluate(b, q, 0.5)
        np.testing.assert_array_equal(va.y, vb.y)
        for (Aa, la, ua), (Ab, lb, ub) in zip(va.rows, vb.rows, strict=True):
            np.testing.assert_array_equal(Aa, Ab)
            np.testing.assert_array_equal(la, lb)
            np.testing.assert_array_equal(ua, ub)


@pytest.mark.slow
def test_the_imported_spec_runs_in_closed_loop(tmp_path):
    ctl = build(SPEC, tmp_path)
    h = 1e-3
    r = closed_loop(ctl, 1500, h)
    assert set(r.status) <= {0, 1}
    at = [ctl.output_names.index(f"to_table.{c}") for c in "xyz"]
    e = r.y[:, at] - [0, 0, 0.05]
    k = np.arange(1500)[:, None]
    # the imported gain arm.k = 2 1/s: e_k = e_0 (1 - 2 h)^k, up to the step's second order
    assert np.max(np.abs(e - e[0] * (1 - 2 * h) ** k)) < 1e-3 * np.abs(e[0]).max()


def test_diagnostics_point_into_the_imported_file(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "setup.itasc").write_text(
        f'robot lwr from "{ARM}"\nframe tool on lwr site flang\n')
    (lib / "phases.itasc").write_text("const k = 1\nphase p {\n}\n")
    (tmp_path / "main.itasc").write_text(
        'task main\nimport "lib/setup.itasc" as arm\nimport "lib/phases.itasc" as ph\n'
        'import "lib/none.itasc" as none\nconst arm = 1\n')
    run = itascc("check", "main.itasc", cwd=tmp_path)
    assert run.code == 1  # what cannot be imported is reported first, at once
    assert ("lib/phases.itasc:2:1: error: an imported spec holds declarations and "
            "constraints; its `phase` belongs to the importing spec") in run.err
    assert ("main.itasc:4:8: error: cannot import `lib/none.itasc`: cannot read "
            "`lib/none.itasc`: no such file") in run.err
    (tmp_path / "main.itasc").write_text('task main\nimport "lib/setup.itasc" as arm\n')
    run = itascc("check", "main.itasc", cwd=tmp_path)
    err = run.err.splitlines()
    i = err.index("lib/setup.itasc:2:24: error: robot `arm.lwr` has no site `flang`; did "
                  "you mean `flange`?")
    assert err[i + 1] == "    frame tool on lwr site flang"  # the imported file's line
    assert err[i + 2] == "                           ^~~~~"
    (lib / "phases.itasc").write_text("const k = 1\n")
    (tmp_path / "main.itasc").write_text(
        'task main\nimport "lib/phases.itasc" as ph\nconst ph = 1\n'
        'import "main.itasc" as me\n')
    run = itascc("check", "main.itasc", cwd=tmp_path)
    assert "`main.itasc` imports itself (a cycle)" in run.err
    (tmp_path / "main.itasc").write_text('task main\nimport "lib/phases.itasc" as ph\n'
                                         'const ph = 1\n')
    run = itascc("check", "main.itasc", cwd=tmp_path)
    assert "`ph` is defined twice (as an imported spec and as a constant)" in run.err
