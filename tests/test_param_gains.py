"""Gains, weights and speed caps read from runtime parameters (docs/abi.md, "Parameters
that must be positive"): where p makes one zero, negative or not finite, the step is
REJECTED_INPUT with the safe qdot and nothing changed; where p is good, it is the step of
the same spec with those values compiled in.

Oracles: the behaviour itself. A second spec, the same text with `const` for `param` and
the values of p written in, compiled on its own, gives the qdot every good step must give
(to 1e-12); the same loop without the bad steps gives what every good step after a bad one
must give (bit for bit: qdot, y, phase, status and the estimator's estimate); the safe
qdot is worked out here from the joints' limits as docs/abi.md defines it. Each is run
through the library's own entry point (ctypes, a workspace of the test's), Controller.step
on the extension's path and on its ctypes path.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl import runtime
from itasc_dsl.pipeline import Pipeline

pytestmark = pytest.mark.slow  # two builds

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "tests" / "specs" / "models" / "pan_tilt.xml"
H = 2e-3
STEPS = 80
REJECTED = 2

# a pan-tilt aiming at an estimated cup: a gain (and twice it), a weight, one gain per
# joint of a `hold`, a speed cap; a ramp and a phase change on the clock, an acceleration
# limit (the previous step's command) and the estimator (the cup's position)
SPEC = """\
task pgain
{decl} k = {k} 1/s
{decl} kv = [{kv0}, {kv1}] 1/s
{decl} w = {w}
{decl} v = {v} rad/s
robot pt from "{model}" {{
    group both = pan, tilt
    initial pan = 0.165 rad
}}
limits {{
    velocity pan <= 2 rad/s
    velocity tilt <= 2 rad/s
    acceleration pan <= 20 rad/s^2
}}
object cup at [0.6, 0.1, 0.2] m
uncertain cup: x, y {{
    prior [0.61, 0.09] m sigma 2 cm
    motion constant_velocity drift 5 mm/s
    velocity [0, 0] m/s sigma 3 cm/s
}}
frame camera_frame on world at [0.5, 0.0, 1.0] m rpy [180, 0, 0] deg
frame beam on pt site laser
sensor camera: pose of cup in camera_frame noise [2, 3, 5] mm rate 30 Hz latency 80 ms
frame aim on cup
chain look: cartesian beam -> aim (x, y, z, roll, pitch, yaw)
constraint point: look.y -> 0 m gain k
constraint tilt_to: q.tilt -> ramp 0.1 rad to 0.3 rad over 1 s gain 2 * k weight w priority 2
constraint still: q.both -> hold gain kv priority 3
constraint slow: speed q.tilt <= v
phase first {{
    activate point, tilt_to, slow
    next second when elapsed > 0.05 s
}}
phase second {{
    activate point, still, slow
}}
"""
DEFAULTS = {"k": 2.0, "kv0": 3.0, "kv1": 1.5, "w": 2.0, "v": 1.5}
GOOD = {"k": 0.7, "kv0": 0.4, "kv1": 2.5, "w": 5.0, "v": 0.8}  # p = [k, kv0, kv1, w, v]
P_GOOD = np.array([GOOD[n] for n in ("k", "kv0", "kv1", "w", "v")])
# (entry of p, value, the constraint last_constraint names: None for NaN, which the
# NaN/Inf check refuses before)
BAD = [(0, 0.0, "point"), (0, -2.0, "point"), (0, -0.0, "point"), (0, math.nan, None),
       (2, -1.0, "still"), (3, 0.0, "tilt_to"), (3, -5.0, "tilt_to"), (4, 0.0, "slow"),
       (4, -1e-300, "slow")]


def _write(folder: Path, decl: str, values: dict) -> Path:
    path = folder / f"pgain_{decl}.itasc"
    path.write_text(SPEC.format(decl=decl, model=MODEL, **{k: repr(v) for k, v in
                                                            values.items()}))
    return path


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """The spec with parameters, and the same with GOOD's values as constants."""
    tmp = tmp_path_factory.mktemp("pgain")
    Pipeline().compile_file(_write(tmp, "param", DEFAULTS), tmp / "param")
    Pipeline().compile_file(_write(tmp, "const", GOOD), tmp / "const")
    return runtime.load_controller(tmp / "param"), runtime.load_controller(tmp / "const")


class _Raw:
    """The library's step through ctypes with a workspace and buffers of its own: what a
    C caller of the ABI sees (no Controller in between)."""

    def __init__(self, ctl: runtime.Controller):
        self.ctl = ctl
        self.work = (ctypes.c_double * len(ctl._work))()
        self.qdot, self.y = np.zeros(ctl.nv), np.zeros(ctl.ny)
        ctl._init(self.work)

    def step(self, q, t, p):
        q = np.ascontiguousarray(q, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        status = self.ctl._fast_step(ctypes.addressof(self.work), t, q.ctypes.data,
                                     p.ctypes.data, self.qdot.ctypes.data, self.y.ctypes.data)
        return runtime.StepResult(self.qdot.copy(), self.y.copy(), int(status),
                                  int(self.ctl._phase(self.work)))

    def last_constraint(self):
        i = int(self.ctl._last_constraint(self.work))
        return self.ctl.manifest["constraints"][i]["name"] if i >= 0 else None

    def estimate(self):
        nx = len(self.ctl.state_names)
        x, P = np.zeros(nx), np.zeros(nx * nx)
        self.ctl._estimate(self.work, x.ctypes.data_as(runtime._DP),
                           P.ctypes.data_as(runtime._DP))
        return np.concatenate([x, P])


class _Wrapped:
    """Controller.step on the extension's path or on its ctypes path."""

    def __init__(self, ctl: runtime.Controller, path: str):
        if path == "extension" and ctl._stepper is None:
            pytest.skip("the extension is not available here")
        self.ctl = ctl
        self.step = ctl.step if path == "extension" else (
            lambda q, t, p: runtime.Controller.step(ctl, q, t, p))
        ctl.reset()

    def last_constraint(self):
        return self.ctl.last_constraint

    def estimate(self):
        return np.concatenate([a.ravel() for a in self.ctl.estimate()])


def _stepper(ctl, path: str):
    return _Raw(ctl) if path == "c" else _Wrapped(ctl, path)


def _loop(s, p, bad_at=()):
    """STEPS good steps of the kinematic loop at p; before step k in ``bad_at`` a bad one
    (bad_at[k]: (p, the constraint to be named), later in time than the next good step and
    at a q outside the tilt's range). Returns every good step's (qdot, y, status, phase,
    estimate) and checks every bad step."""
    q = np.array(s.ctl.manifest["extra"]["initial_configuration"])
    out, prev_y = [], None
    for k in range(STEPS):
        t = k * H
        if k in bad_at:
            p_bad, named = bad_at[k]
            phase = s.ctl.phase if isinstance(s, _Wrapped) else int(s.ctl._phase(s.work))
            before = s.estimate()
            q_bad = np.array([q[0], 1.1])
            r = s.step(q_bad, t + 0.37, p_bad)
            assert r.status == REJECTED, (k, p_bad, r.status)
            np.testing.assert_allclose(r.qdot, _safe_qdot(q_bad), rtol=0, atol=1e-12)
            assert s.last_constraint() == named
            assert r.phase == phase
            np.testing.assert_array_equal(s.estimate(), before)
            if prev_y is not None:  # y is left as the last good step wrote it
                np.testing.assert_array_equal(r.y, prev_y)
        r = s.step(q, t, p)
        out.append((r.qdot, r.y, r.status, r.phase, s.estimate()))
        prev_y = r.y
        q = q + H * r.qdot
    return out


def _safe_qdot(q: np.ndarray) -> np.ndarray:
    """docs/abi.md: 0 clipped to the hard bounds at q without the acceleration limit,
    max(-v, K (lo - q)) <= qdot <= min(v, K (hi - q)): the pan-tilt's ranges [-1.5, 1.5]
    and [-1, 1] rad, 2 rad/s, the default limit gain K = 10 1/s."""
    lo, hi, v, K = np.array([-1.5, -1.0]), np.array([1.5, 1.0]), 2.0, 10.0
    return np.clip(0.0, np.maximum(-v, K * (lo - q)), np.minimum(v, K * (hi - q)))


PATHS = ("c", "extension", "ctypes")


@pytest.mark.parametrize("path", PATHS)
def test_good_parameters_step_as_the_same_values_compiled_in(builds, path):
    param, const = builds
    assert [c["constraint"] for c in param.manifest["extra"]["parameter_checks"]] == [
        "point", "tilt_to", "tilt_to", "still", "still", "slow"]
    assert "parameter_checks" not in const.manifest["extra"]
    got = _loop(_stepper(param, path), P_GOOD)
    want = _loop(_stepper(const, path), np.zeros(0))
    assert {o[3] for o in got} == {0, 1}  # both phases ran
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-12, err_msg=f"step {k}")
        assert a[2:4] == b[2:4], k
        assert a[2] in (0, 1), (k, a[2])


@pytest.mark.parametrize("path", PATHS)
def test_a_bad_value_is_rejected_and_changes_nothing(builds, path):
    """A bad p before the first step (the clock not started), in the middle of phase 0,
    right before and after the transition and later: REJECTED_INPUT, the safe qdot, its
    constraint named, and the good steps after it are those of the loop without it."""
    param, _ = builds
    want = _loop(_stepper(param, path), P_GOOD)
    at = [0, 1, 12, 25, 26, 40, 55, 66, 79]
    bad_at = {}
    for k, (entry, value, named) in zip(at, BAD, strict=True):
        p = P_GOOD.copy()
        p[entry] = value
        bad_at[k] = (p, named)
    got = _loop(_stepper(param, path), P_GOOD, bad_at)
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {k}")


def test_a_rollout_with_a_bad_value_stands_still(builds):
    param, _ = builds
    param.reset()
    p = P_GOOD.copy()
    p[0] = -1.0
    q0 = np.array(param.manifest["extra"]["initial_configuration"])
    run = param.rollout(q0, 5, H, p=p)
    assert run.last_status == REJECTED and list(run.status) == [REJECTED] * 5
    np.testing.assert_array_equal(run.q_final, q0)  # the safe qdot is 0 inside the ranges
    assert param.rollout(q0, 5, H, p=P_GOOD).last_status in (0, 1)


def test_parameter_fault_names_the_value_and_leaves_the_controller_alone(builds):
    param, _ = builds
    q0 = np.array(param.manifest["extra"]["initial_configuration"])
    param.reset()
    first = param.step(q0, 0.0, P_GOOD)
    cases = {0: (-2.0, "constraint `point`: its gain `k` must be positive (k = -2)"),
             2: (0.0, "constraint `still`: its gain `kv[1]` must be positive (kv[1] = 0)"),
             3: (-1.0, "constraint `tilt_to`: its weight `w` must be positive (w = -1)"),
             4: (0.0, "constraint `slow`: its speed cap `v` must be positive (v = 0)")}
    for entry, (value, message) in cases.items():
        p = P_GOOD.copy()
        p[entry] = value
        assert param.parameter_fault(p) == message
    assert param.parameter_fault(P_GOOD) is None
    assert param.parameter_fault(np.full(5, np.nan)) is None  # not a gain's fault
    # the controller's own state did not move: its next step is the loop's second
    again = param.step(q0 + H * first.qdot, H, P_GOOD)
    param.reset()
    param.step(q0, 0.0, P_GOOD)
    np.testing.assert_array_equal(again.qdot, param.step(q0 + H * first.qdot, H, P_GOOD).qdot)


def test_a_sweep_says_which_parameter_is_wrong(builds):
    """`itascc sweep` with `param.k = -2`: the run is an error whose reason names the
    gain, instead of a run that stands still (every step rejected)."""
    from itasc_dsl.tools.sweep.description import RunInput
    from itasc_dsl.tools.sweep.runner import RunSettings, _kinematic

    param, _ = builds
    settings = RunSettings("kinematic", 0.01, 1000.0, 10.0, (), (), "")
    with pytest.raises(ValueError, match=r"constraint `point`: its gain `k` must be "
                       r"positive \(k = -2\): the controller rejects every step"):
        _kinematic(param, RunInput(0, (("param.k", -2.0),), 0, ()), settings)
    summary, _ = _kinematic(param, RunInput(0, (("param.k", 0.5),), 0, ()), settings)
    assert summary["steps"] == 11
