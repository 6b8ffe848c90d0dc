"""The Python binding's step and the rollout entry point (ABI 3): ``Controller.rollout``
runs the same loop as stepping from Python, bit for bit; bad arguments are refused with a
clear error, never truncated by ctypes (issue 13, item 15)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl import runtime
from itasc_dsl.errors import UsageError
from itasc_dsl.pipeline import Pipeline

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"
SPEC = f"""task roll_probe
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
}}
constraint bend: q.arm_j4 -> -30 deg gain 2 1/s
constraint hold: q.arm_j2 in [10, 20] deg gain 1 1/s priority 2
phase first {{
    activate bend, hold
    next second when elapsed > 0.05 s
}}
phase second {{
    activate bend
}}
"""
H = 1e-3


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("rollout")
    spec = tmp / "roll_probe.itasc"
    spec.write_text(SPEC)
    Pipeline().compile_file(spec, tmp / "out")
    return tmp / "out"


def _q0(ctl) -> np.ndarray:
    return np.array(ctl.manifest["extra"]["initial_configuration"], float)


def test_rollout_is_the_loop_stepped_from_python(built):
    """q, qdot, y and the statuses of 200 rollout steps are those of ``step`` called 200
    times with q += h qdot between them, to the bit, through the phase change at 50 ms."""
    a, b = runtime.load_controller(built), runtime.load_controller(built)
    q = _q0(a)
    qs, qdots, ys, statuses, phases = [], [], [], [], []
    for k in range(200):
        r = a.step(q, k * H)
        qs.append(q.copy())
        qdots.append(r.qdot)
        ys.append(r.y)
        statuses.append(r.status)
        phases.append(r.phase)
        assert r.phase == a.phase  # the phase read from the work buffer is the library's
        q = q + H * r.qdot
    run = b.rollout(_q0(b), 200, H)
    assert run.q.tobytes() == np.array(qs).tobytes()
    assert run.qdot.tobytes() == np.array(qdots).tobytes()
    assert run.y.tobytes() == np.array(ys).tobytes()
    assert run.status.tolist() == statuses
    assert run.q_final.tobytes() == q.tobytes()
    assert run.last_status == statuses[-1]
    assert phases[0] == 0 and phases[-1] == 1 and b.phase == 1


def test_rollout_records_only_what_is_asked(built):
    ctl = runtime.load_controller(built)
    run = ctl.rollout(_q0(ctl), 10, H, record=("qdot",))
    assert run.q is None and run.y is None and run.status is None
    assert run.qdot.shape == (10, ctl.nq)
    assert ctl.rollout(_q0(ctl), 0, H).q.shape == (0, ctl.nq)


@pytest.mark.parametrize("kwargs", [{"steps": -1}, {"steps": 2**40}, {"steps": 1.5},
                                    {"h": float("nan")}, {"h": -1e-3},
                                    {"t0": float("inf")}, {"record": ("qd",)}])
def test_rollout_refuses_bad_arguments(built, kwargs):
    ctl = runtime.load_controller(built)
    args = {"steps": 3, "h": H, **kwargs}
    with pytest.raises(UsageError):
        ctl.rollout(_q0(ctl), **args)


def test_rollout_entry_point_refuses_bad_arguments(built):
    """The C entry point itself: NULL q, negative steps and a non-finite h give
    REJECTED_INPUT; a NULL work, NOT_INITIALIZED."""
    ctl = runtime.load_controller(built)
    q = _q0(ctl)
    qp = q.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    codes = {v: k for k, v in ctl.status_names.items()}
    assert ctl._rollout(ctl._work, 0.0, H, 1, None, None, None, None, None, None) == codes[
        "rejected_input"]
    assert ctl._rollout(ctl._work, 0.0, H, -1, qp, None, None, None, None, None) == codes[
        "rejected_input"]
    assert ctl._rollout(ctl._work, 0.0, float("nan"), 1, qp, None, None, None, None,
                        None) == codes["rejected_input"]
    assert ctl._rollout(None, 0.0, H, 1, qp, None, None, None, None, None) == codes[
        "not_initialized"]
    assert q.tolist() == _q0(ctl).tolist()  # nothing was stepped


@pytest.mark.parametrize("phase", [2**32 + 1, -1, 2, True, 1.0, "third"])
def test_set_phase_refuses_what_is_not_a_phase(built, phase):
    """2**32 + 1 would reach C as 1 through ctypes' c_int: it is refused, not truncated."""
    ctl = runtime.load_controller(built)
    with pytest.raises(UsageError):
        ctl.set_phase(phase)
    assert ctl.phase == 0


@pytest.mark.parametrize("level", [0, 3, 2**32 + 1, True])
def test_level_slack_refuses_what_is_not_a_level(built, level):
    ctl = runtime.load_controller(built)
    with pytest.raises(UsageError):
        ctl.level_slack(level)


@pytest.mark.parametrize("q", [0.5, [0.0] * 6, np.zeros((2, 7)), "abcdefg",
                               np.zeros(7, dtype=complex)])
def test_step_refuses_a_malformed_q(built, q):
    ctl = runtime.load_controller(built)
    with pytest.raises(UsageError):
        ctl.step(q, 0.0)


def test_step_takes_lists_columns_and_int_arrays(built):
    ctl = runtime.load_controller(built)
    q = _q0(ctl)
    want = ctl.step(q, 0.0).qdot
    for given in (q.tolist(), q.reshape(-1, 1), q.astype(np.float32).astype(float)):
        ctl.reset()
        assert np.array_equal(ctl.step(given, 0.0).qdot, want)
    ctl.reset()
    r = ctl.step(np.round(q).astype(int), 0.0)
    assert r.ok and np.all(np.isfinite(r.qdot))


@pytest.mark.slow  # one more build
def test_rollout_moves_a_floating_base_as_integrate_does(tmp_path):
    """examples/specs/floating_reach.itasc (NQ 12, NV 10: a quaternion in q, an angular
    velocity in qdot): the rollout is the loop of step and Controller.integrate (the
    Python one, which tests/test_robot_specs.py holds against MuJoCo), to rounding."""
    spec = ROOT / "examples" / "specs" / "floating_reach.itasc"
    Pipeline().compile_file(spec, tmp_path / "out")
    a, b = runtime.load_controller(tmp_path / "out"), runtime.load_controller(tmp_path / "out")
    assert (a.nq, a.nv) == (12, 10)
    q = _q0(a)
    qs, qdots = [], []
    for k in range(100):
        r = a.step(q, k * H)
        qs.append(q.copy())
        qdots.append(r.qdot)
        q = a.integrate(q, r.qdot, H)
    run = b.rollout(_q0(b), 100, H)
    assert run.qdot.shape == (100, 10) and run.q.shape == (100, 12)
    np.testing.assert_allclose(run.q, np.array(qs), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.qdot, np.array(qdots), rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.q_final, q, rtol=0, atol=1e-12)
