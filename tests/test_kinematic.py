"""The ideal kinematic simulation (itasc_dsl/sim/kinematic.py).

Fast tests drive the integrator with a stand-in controller whose qdot is a known linear
law, so the integrated joints have a closed form (explicit Euler of a linear system:
``q_k = q* + (1 - k h)^k (q_0 - q*)``); slow ones run a compiled controller and check the
trace contract, the duration rule and Euler's step against the written trace.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from itasc_dsl.sim.defaults import HOLD_TIME_S, MAX_DURATION_S
from itasc_dsl.sim.kinematic import integrate, parameter_vector, simulate_kinematic
from itasc_dsl.sim.trace import load_state, load_trace

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


class LinearController:
    """A stand-in for a loaded controller: ``qdot = -gain (q - target)`` in phase 0, the
    same with ``target2`` from ``switch_s`` on (phase 1); outputs ``y = q``; status 0."""

    def __init__(self, q0, target, gain=2.0, target2=None, switch_s=None, params=None):
        n = len(q0)
        self.joint_names = [f"j{i}" for i in range(n)]
        self.output_names = [f"out{i}" for i in range(n)]
        self.status_names = {0: "ok", 1: "relaxed"}
        phases = [{"name": "first"}] + ([{"name": "second"}] if switch_s is not None else [])
        self.manifest = {
            "joints": self.joint_names, "phases": phases,
            "parameters": params or [],
            "parameter_names": [f"p{i}" for i in range(sum(p["length"] for p in params or []))],
            "parameter_defaults": [0.0] * sum(p["length"] for p in params or []),
            "extra": {"initial_configuration": list(q0),
                      "joint_limits": [{"joint": j, "lower": -10.0, "upper": 10.0}
                                       for j in self.joint_names]}}
        self.target = np.asarray(target, float)
        self.target2 = None if target2 is None else np.asarray(target2, float)
        self.gain, self.switch_s = gain, switch_s
        self.p_seen = []
        self.reset()

    def reset(self):
        self._phase, self._t0 = 0, None

    @property
    def phase(self):
        return self._phase

    def step(self, q, t, p=None):
        self.p_seen.append(None if p is None else np.array(p))
        tgt = self.target if self._phase == 0 else self.target2
        qdot = -self.gain * (np.asarray(q) - tgt)
        if self.switch_s is not None and self._phase == 0 and t > self.switch_s:
            self._phase = 1  # a transition takes effect from the next step
        return SimpleNamespace(qdot=qdot, y=np.array(q, float), status=0, phase=self._phase)


def test_integrates_explicit_euler_exactly():
    q0, target, k, rate = [0.3, -0.2], [1.0, 0.5], 2.0, 500.0
    ctl = LinearController(q0, target, gain=k)
    kt = integrate(ctl, duration=1.0, rate_hz=rate)
    h = 1.0 / rate
    steps = np.arange(len(kt.t))
    exact = np.array(target) + np.outer((1 - k * h) ** steps, np.subtract(q0, target))
    assert len(kt.t) == 501 and kt.t[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(kt.q, exact, rtol=0, atol=1e-13)
    # the trace's qdot is the command of its row's q; the next row is q + h qdot
    np.testing.assert_allclose(kt.q[1:], kt.q[:-1] + h * kt.qdot[:-1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(kt.y, kt.q)


def test_starts_at_the_manifest_configuration_or_q0():
    ctl = LinearController([0.1, 0.2], [0, 0])
    assert np.array_equal(integrate(ctl, duration=0.01).q[0], [0.1, 0.2])
    assert np.array_equal(integrate(ctl, duration=0.01, q0=[0.5, -0.5]).q[0], [0.5, -0.5])


def test_default_duration_holds_the_last_phase():
    """Until the last phase has run HOLD_TIME_S (sim/defaults.py, as the MuJoCo loop)."""
    ctl = LinearController([0.0], [1.0], target2=[0.0], switch_s=0.25)
    kt = integrate(ctl, rate_hz=100.0)
    start = kt.t[kt.rows("second")[0]]
    # the step at t = 0.26 s (the first with t > 0.25) fires; the phase runs from the next
    assert start == pytest.approx(0.27)
    assert kt.t[-1] == pytest.approx(start + HOLD_TIME_S)
    assert kt.rows("first").size == 27


def test_never_reaching_the_last_phase_stops_at_the_cap():
    ctl = LinearController([0.0], [1.0], target2=[0.0], switch_s=1e9)
    kt = integrate(ctl, rate_hz=20.0)
    assert kt.t[-1] == pytest.approx(MAX_DURATION_S)
    assert set(kt.phase.tolist()) == {0}


def test_until_phase_stops_before_it():
    ctl = LinearController([0.0], [1.0], target2=[0.0], switch_s=0.25)
    kt = integrate(ctl, rate_hz=100.0, until_phase="second")
    assert kt.rows("second").size == 0 and kt.t[-1] == pytest.approx(0.26)
    with pytest.raises(ValueError, match="no phase `third`; phases: first, second"):
        integrate(ctl, until_phase="third")


def test_parameters_by_name_entry_or_vector():
    man = {"parameters": [{"name": "box.pose", "start": 0, "length": 7},
                          {"name": "k", "start": 7, "length": 1}],
           "parameter_names": ["box.x", "box.y", "box.z", "box.qw", "box.qx", "box.qy",
                               "box.qz", "k"],
           "parameter_defaults": [0.5, 0, 0.3, 1, 0, 0, 0, 2.0]}
    assert parameter_vector(man).tolist() == man["parameter_defaults"]
    p = parameter_vector(man, {"box.pose": [1, 2, 3, 1, 0, 0, 0], "k": 4.0})
    assert p.tolist() == [1, 2, 3, 1, 0, 0, 0, 4.0]
    assert parameter_vector(man, {"box.y": -1})[1] == -1
    assert parameter_vector(man, list(range(8))).tolist() == list(range(8))
    with pytest.raises(ValueError, match="no parameter `glass.pose`; available: box.pose, k"):
        parameter_vector(man, {"glass.pose": [0] * 7})
    with pytest.raises(ValueError, match="`box.pose` has 7 entries, got 3"):
        parameter_vector(man, {"box.pose": [0, 0, 0]})
    with pytest.raises(ValueError, match="must have 8 entries"):
        parameter_vector(man, [0, 1])


def test_bad_start_is_a_clear_error():
    ctl = LinearController([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="q0 must have 2 entries"):
        integrate(ctl, q0=[0.0])
    with pytest.raises(ValueError, match="q0 must be finite"):
        integrate(ctl, q0=[0.0, float("nan")])
    with pytest.raises(ValueError, match="rate_hz must be > 0"):
        integrate(ctl, rate_hz=0)


def test_writes_the_trace_contract_and_summary(tmp_path):
    ctl = LinearController([0.0, 0.0], [1.0, -1.0], target2=[0, 0], switch_s=0.05)
    res = simulate_kinematic(ctl, tmp_path, duration=0.2, rate_hz=100.0, progress=False)
    tr = load_trace(res.trace_path)
    assert tr.columns == ["t", "phase", "out0", "out1", "q.j0", "q.j1", "qdot.j0", "qdot.j1",
                          "status"]
    assert np.allclose(np.diff(tr.t), 0.01) and tr.t[-1] == pytest.approx(0.2)
    assert list(dict.fromkeys(tr.phase.tolist())) == ["first", "second"]
    assert set(tr.status.tolist()) == {"ok"}
    st = load_state(res.state_path)
    assert st["simulation"] == "kinematic" and st["free_bodies"] == []
    assert st["steps"] == 21 and st["phase_start_s"] == {"first": 0.0, "second": 0.07}
    assert st["status_counts"] == {"ok": 21} and st["joint_limit_violations"] == 0
    assert st["final_q"]["j0"] == pytest.approx(tr["q.j0"][-1])


def test_does_not_import_mujoco():
    code = ("import sys, itasc_dsl.sim.kinematic, itasc_dsl.sim.defaults, itasc_dsl.sim.trace;"
            "assert 'mujoco' not in sys.modules, 'mujoco imported'")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT)
    assert p.returncode == 0, p.stderr


# ---- a compiled controller ---------------------------------------------------------------

TINY = f"""task tiny_kinematic
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    group hand = f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot
    initial arm = [0, 30, 0, -90, 0, 60, 0] deg
}}
object box param at [0.5, 0, 0.3] m
frame goal on box
frame tool on lwr site flange
chain reach: cartesian goal -> tool (x, y, z, roll, pitch, yaw)
constraint turn: q.arm_j1 -> 0.5 rad gain 2 1/s
constraint rest: q.hand -> hold gain 2 1/s
constraint bend: q.arm_j4 -> -1.2 rad gain 1 1/s
phase first {{
    activate turn, rest
    next second when elapsed > 0.5 s
}}
phase second {{
    activate turn, rest, bend
}}
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    from itasc_dsl.sim.kinematic import run_kinematic

    d = tmp_path_factory.mktemp("tiny")
    spec = d / "tiny.itasc"
    spec.write_text(TINY)
    res = run_kinematic(spec, d / "run", params={"box.x": 0.6}, progress=False)
    return res, load_trace(res.trace_path)


@pytest.mark.slow
def test_compiled_run_follows_its_constraints(tiny):
    """q.arm_j1 -> 0.5 rad at 2 1/s: Euler's closed form, to the controller's accuracy
    (its QP is regularised: measured 2e-6 relative on qdot, 1.8e-7 rad on q)."""
    res, tr = tiny
    h = 1e-3
    k = np.arange(len(tr.t))
    q1 = 0.5 + (1 - 2 * h) ** k * (0.0 - 0.5)
    np.testing.assert_allclose(tr["q.arm_j1"], q1, rtol=0, atol=1e-6)
    # Euler's step, read back from the written trace (repr round-trips the floats)
    for j in ("arm_j1", "arm_j4", "f1_base"):
        np.testing.assert_allclose(tr[f"q.{j}"][1:], tr[f"q.{j}"][:-1]
                                   + h * tr[f"qdot.{j}"][:-1], rtol=0, atol=1e-15)
    # `hold` on the hand: it does not move
    assert np.max(np.abs(tr["q.f1_base"] - tr["q.f1_base"][0])) < 1e-12


@pytest.mark.slow
def test_compiled_run_duration_phases_and_summary(tiny):
    res, tr = tiny
    st = res.summary
    start = st["phase_start_s"]["second"]
    assert start == pytest.approx(0.502)  # `elapsed > 0.5 s` fires at 0.501 s
    assert tr.t[-1] == pytest.approx(start + HOLD_TIME_S)
    assert st["parameters"]["box.x"] == 0.6 and st["parameters"]["box.y"] == 0.0
    assert st["spec"].endswith("tiny.itasc") and st["compile_s"] > 0
    assert (res.out_dir / "outputs.png").is_file() and (res.out_dir / "joints.png").is_file()
    man_outputs = [o for o in ("reach.x", "reach.y", "reach.z") if o in tr.columns]
    assert len(man_outputs) == 3 and "box.x" not in tr.columns  # no free bodies


@pytest.mark.slow
def test_compiled_outputs_against_pinocchio(tiny):
    """The chain's outputs in the trace are the flange in the box frame (Pinocchio's FK
    of the same model): the trace carries the controller's measurement of the sim's q."""
    pin = pytest.importorskip("pinocchio")
    res, tr = tiny
    model = pin.buildModelFromMJCF(str(MODEL))
    data = model.createData()
    joints = [c[2:] for c in tr.columns if c.startswith("q.")]
    i = len(tr.t) - 1
    q = pin.neutral(model)
    for j in joints:
        q[model.idx_qs[model.getJointId(j)]] = tr[f"q.{j}"][i]
    pin.framesForwardKinematics(model, data, q)
    flange = data.oMf[model.getFrameId("flange")].translation
    np.testing.assert_allclose([tr[f"reach.{c}"][i] for c in "xyz"],
                               flange - np.array([0.6, 0.0, 0.3]), atol=1e-9)
