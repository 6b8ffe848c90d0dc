"""One-sided bands: `y >= b` and `y <= b` (a band with one bound).

The closed loop (explicit Euler at 1 kHz, no physics) is checked against the band's
first-order approach written out by hand: while the bound binds, the row
`A qdot <= K (b - y)` holds with equality, so each step moves y to
`b + (y - b) (1 - K h)`, i.e. `y_k = b + (y_0 - b) (1 - K h)^k`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl import runtime
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.parser import parse, source_from_bytes
from itasc_dsl.pipeline import Pipeline

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"

SPEC = f"""task one_sided
robot lwr from "{MODEL}" {{
    initial arm_j4 = -60 deg
    initial arm_j2 = 30 deg
}}
constraint keep_bent: q.arm_j4 <= -30 deg gain 2
constraint lifted: q.arm_j2 >= 20 deg gain 3
constraint straighten: q.arm_j4 -> 0 deg gain 1 priority 2
constraint lower: q.arm_j2 -> 0 deg gain 1 priority 2
"""


def test_format_keeps_the_side():
    src = source_from_bytes(SPEC.encode(), "t.itasc")
    text = format_spec(parse(src), src)
    assert "constraint keep_bent: q.arm_j4 <= -30 deg gain 2" in text
    assert "constraint lifted: q.arm_j2 >= 20 deg gain 3" in text
    again = source_from_bytes(text.encode(), "t.itasc")
    assert format_spec(parse(again), again) == text


def test_the_band_is_open_on_one_side(tmp_path):
    spec = tmp_path / "s.itasc"
    spec.write_text(SPEC)
    program = Pipeline().check_file(spec).program
    keep = program.constraint("keep_bent")
    assert keep.kind == "band" and math.isinf(keep.lower[0].value) and keep.lower[0].value < 0
    assert keep.upper[0].value == pytest.approx(math.radians(-30))
    lifted = program.constraint("lifted")
    assert lifted.lower[0].value == pytest.approx(math.radians(20))
    assert math.isinf(lifted.upper[0].value) and lifted.upper[0].value > 0


def test_closed_loop_approaches_the_bound_first_order_and_never_crosses(tmp_path):
    spec = tmp_path / "s.itasc"
    spec.write_text(SPEC)
    Pipeline().compile_file(spec, tmp_path / "out")
    ctl = runtime.load_controller(tmp_path / "out")
    j2, j4 = ctl.joint_names.index("arm_j2"), ctl.joint_names.index("arm_j4")
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    h, steps = 1e-3, 3000
    b4, b2 = math.radians(-30), math.radians(20)
    q4_0, q2_0 = q[j4], q[j2]
    worst4 = worst2 = 0.0
    for k in range(steps):
        r = ctl.step(q, k * h)
        assert r.status in (0, 1), ctl.status_names[r.status]
        q = q + h * r.qdot
        # the straightening (level 2) asks for more than the band allows from the start,
        # so the band binds all along: y_k = b + (y_0 - b) (1 - K h)^k
        worst4 = max(worst4, abs(q[j4] - (b4 + (q4_0 - b4) * (1 - 2 * h) ** (k + 1))))
        worst2 = max(worst2, abs(q[j2] - (b2 + (q2_0 - b2) * (1 - 3 * h) ** (k + 1))))
        assert q[j4] <= b4 + 1e-9 and q[j2] >= b2 - 1e-9  # never beyond the bound
    assert worst4 < 1e-8 and worst2 < 1e-8, (worst4, worst2)
    # after 3 s the distance to the bound is e^(-K t) of the start's, to first order
    assert abs(q[j4] - b4) <= abs(q4_0 - b4) * math.exp(-2 * 3.0) * 1.01
    assert abs(q[j2] - b2) <= abs(q2_0 - b2) * math.exp(-3 * 3.0) * 1.01
