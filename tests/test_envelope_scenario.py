"""End-to-end test of the second scenario: the envelope grasp of a ball (docs/envelope.md).

One real run of ``specs/envelope_grasp.itasc`` through the command line (``itascc run``:
compile, load, MuJoCo with physics on, trace and figures; ~15 s), shared by every test.
The numbers are checked against what the spec asks for (gains, targets) and against
MuJoCo's own view of the scene (site and body positions, contacts), not against the
controller's outputs alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytestmark = pytest.mark.slow

import mujoco  # noqa: E402
import yaml  # noqa: E402

from itasc_dsl.front.ir import constant_value  # noqa: E402
from itasc_dsl.pipeline import check_file  # noqa: E402
from itasc_dsl.sim.trace import load_state, load_trace  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "envelope_grasp.itasc"
PHASES = ["approach", "seat", "close", "secure", "lift"]
FINGERS = ("f1", "f2", "f3")


@pytest.fixture(scope="module")
def program():
    prog, _ = check_file(SPEC)
    return prog


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope")
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    p = subprocess.run([sys.executable, "-m", "itasc_dsl.cli", "run", str(SPEC), "--out",
                        str(out), "--no-progress"], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    (man,) = (out / "build").glob("*.yaml")
    return out, load_trace(out / "trace.csv"), load_state(out / "run.json"), \
        yaml.safe_load(man.read_text())


def _gain(program, name):
    return constant_value(program.constraint(name).gain)


def _rows(tr, phase):
    idx = np.nonzero(tr.phase == phase)[0]
    assert idx.size, f"phase `{phase}` never ran"
    return idx


def _fit_rate(t, err):
    """Least-squares slope of log |err| against t (the decay rate, 1/s)."""
    A = np.vstack([np.ones_like(t), -t]).T
    (_, rate), *_ = np.linalg.lstsq(A, np.log(np.abs(err)), rcond=None)
    return float(rate)


def _scene_at(state, qpos):
    model = mujoco.MjModel.from_xml_path(state["scene"])
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return model, data


# ---- the command line and the run ------------------------------------------------------


def test_itascc_run_writes_trace_and_figures(run):
    out, tr, state, _ = run
    for f in ("trace.csv", "run.json", "outputs.png", "joints.png", "final_pose.png"):
        assert (out / f).is_file(), f
    assert state["free_bodies"] == ["ball"]


def test_phases_run_in_order_and_the_first_level_is_always_met(run):
    _, tr, state, _ = run
    assert list(dict.fromkeys(tr.phase.tolist())) == PHASES
    # the lift ran its 4 s move and then held (sim: the last phase runs 6 s)
    assert tr.t[-1] - state["phase_start_s"]["lift"] > 5.9
    assert set(tr.status.tolist()) == {"ok"}, state["status_counts"]


# ---- the approach: spherical chain ----------------------------------------------------


def test_distance_decays_first_order_at_its_gain(run, program):
    _, tr, _, _ = run
    k = _gain(program, "reach")
    i = _rows(tr, "approach")
    assert tr["wrap.rho"][i[0]] > 0.15  # it starts well away: 17 cm
    rate = _fit_rate(tr.t[i], tr["wrap.rho"][i])
    assert abs(rate - k) <= 0.05 * k, rate
    # and it keeps decaying at that rate through `seat` (the direction let go)
    j = _rows(tr, "seat")
    rate = _fit_rate(tr.t[j], tr["wrap.rho"][j])
    assert abs(rate - k) <= 0.05 * k, rate


@pytest.mark.parametrize("name,output,target_deg", [("above", "wrap.polar", 90.0),
                                                     ("in_plane", "wrap.azimuth", 0.0)])
def test_direction_converges_first_order_at_its_gain(run, program, name, output, target_deg):
    _, tr, _, _ = run
    k = _gain(program, name)
    assert constant_value(program.constraint(name).target.start[0]) == pytest.approx(
        np.radians(target_deg))
    i = _rows(tr, "approach")
    err = tr[output][i] - np.radians(target_deg)
    assert abs(err[0]) > np.radians(15)  # starts 17 deg off the vertical
    rate = _fit_rate(tr.t[i], err)
    assert abs(rate - k) <= 0.05 * k, rate


def test_envelope_point_on_the_ball_centre_when_the_hand_closes(run):
    """MuJoCo's own site and body positions at the first step of `close`."""
    _, _, state, _ = run
    model, data = _scene_at(state, state["phase_start_qpos"]["close"])
    site = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "envelope")]
    ball = data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")]
    assert np.linalg.norm(site - ball) < 1.5e-3
    # palm down: the approach axis (site z) points straight down
    z = data.site_xmat[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "envelope")]
    assert z.reshape(3, 3)[:, 2] @ [0, 0, -1] > np.cos(np.radians(1.0))


def test_ball_untouched_until_the_hand_closes(run):
    _, tr, _, _ = run
    i = _rows(tr, "close")[0]
    b = np.array([tr[f"ball.{c}"][:i] for c in "xyz"]).T
    assert np.max(np.linalg.norm(b - b[0], axis=1)) < 1e-4


# ---- the grasp: the synergy closes all fingers -----------------------------------------


def test_synergy_closes_the_fingers_along_its_ramp(run, program):
    _, tr, _, _ = run
    c = program.constraint("close")
    start = [constant_value(x) for x in c.target.start]
    end = [constant_value(x) for x in c.target.end]
    i = _rows(tr, "close")
    tau = tr.t[i] - tr.t[i[0]]
    u = np.clip(tau / c.target.duration, 0, 1)
    before_contact = tau < 0.9 * c.target.duration  # the fingers meet the ball at ~0.96
    for name, a, b in zip(c.outputs, start, end, strict=True):
        err = np.abs(tr[name][i] - (a + (b - a) * u))
        assert np.max(err[before_contact]) < 0.02, name
    # the distal segments curl under the ball without meeting it: on target
    for j in ("f1_distal", "f2_distal", "f3_distal"):
        b = end[c.outputs.index(f"q.{j}")]
        assert abs(tr[f"q.{j}"][i[-1]] - b) < 0.01, j
    # the squeeze twists fingers 1 and 2 about their rotation axes a little (0.6 deg
    # measured); the servos bring them back to 0 while the grip holds
    for j in ("f1_rot", "f2_rot"):
        assert np.max(np.abs(tr[f"q.{j}"][i])) < 0.02, j
        assert abs(tr[f"q.{j}"][-1]) < 0.002, j
    # every base joint swung through at least 80 deg
    for f in FINGERS:
        assert tr[f"q.{f}_base"][i[-1]] - tr[f"q.{f}_base"][i[0]] > np.radians(80)


def test_all_three_fingers_hold_the_ball(run):
    """At the end (after the lift) the ball touches a segment of every finger, and
    nothing else: it is held by the hand alone."""
    _, _, state, _ = run
    contacts = state["final_contacts"]
    others = {c["geom2"] if c["geom1"] == "ball_geom" else c["geom1"] for c in contacts}
    for f in FINGERS:
        held = [c for c in contacts if f"{f}_" in c["geom1"] + c["geom2"]]
        assert held and max(c["normal_force_n"] for c in held) > 1.0, (f, contacts)
    assert all(o.startswith(FINGERS) for o in others), others


# ---- the lift: cartesian chain, relative targets ----------------------------------------


def test_ball_lifted_and_stays_in_the_hand(run, program):
    _, tr, _, _ = run
    lift = _rows(tr, "lift")
    by = constant_value(program.constraint("raise").target.end[0])
    z0 = tr["ball.z"][lift[0] - 1]
    assert by == pytest.approx(0.10)
    assert tr["ball.z"][-1] - z0 > 0.09  # lifted 9 cm at least (target 10 cm)
    assert tr["ball.z"][-1] - z0 < 0.11
    # the ball moves with the envelope point: its position relative to it drifts < 1 mm
    rel = np.array([tr[f"ball.{c}"][lift] - tr[f"box.{c}"][lift] for c in "xyz"]).T
    assert np.max(np.linalg.norm(rel - rel[0], axis=1)) < 1e-3
    assert np.max(tr["wrap.rho"][lift]) < 2e-3


def test_cartesian_targets_are_tracked(run, program):
    _, tr, _, _ = run
    lift = _rows(tr, "lift")
    i0 = lift[0] - 1  # the step that fired the transition latches the relative targets
    T = program.constraint("raise").target.duration
    u = np.clip((tr.t[lift] - tr.t[lift[0]]) / T, 0, 1)
    ref = tr["box.z"][i0] + 0.10 * u**3 * (10 - 15 * u + 6 * u**2)
    assert np.max(np.abs(tr["box.z"][lift] - ref)) < 2e-3
    assert abs(tr["box.z"][-1] - ref[-1]) < 5e-4
    for c in ("box.x", "box.y"):  # `-> hold`
        assert np.max(np.abs(tr[c][lift] - tr[c][i0])) < 1e-3, c
    # the hand stays level (palm down) all along, after the servos' start-up
    m = tr.t > 0.5
    for c in ("box.roll", "box.pitch"):
        assert np.max(np.abs(tr[c][m])) < np.radians(0.5), c
    # the workspace box (bands) holds throughout
    for c, lo, hi in (("box.x", 0.45, 0.65), ("box.y", -0.1, 0.1), ("box.z", 0.22, 0.45)):
        assert np.all((tr[c] >= lo - 1e-4) & (tr[c] <= hi + 1e-4)), c


def test_no_joint_limit_exceeded(run):
    _, tr, state, man = run
    assert state["joint_limit_violations"] == 0
    for lim in man["extra"]["joint_limits"]:
        q = tr[f"q.{lim['joint']}"]
        assert np.all(q >= lim["lower"]) and np.all(q <= lim["upper"]), lim["joint"]
        # the commanded velocities respect the velocity limits
        assert np.all(np.abs(tr[f"qdot.{lim['joint']}"]) <= lim["velocity"] * (1 + 1e-9))


# ---- the documented figures -------------------------------------------------------------


def test_demo_redraws_the_figures_and_summary_from_the_run(run, tmp_path):
    """`python -m scenarios.demo --scenario envelope --skip-runs` (docs/envelope.md)."""
    from scenarios import demo

    out, _, _, _ = run
    assert demo.main(["--scenario", "envelope", "--spec", str(SPEC), "--out", str(out),
                      "--skip-runs", "--no-progress"]) == 0
    for f in ("approach.png", "fingers.png", "lift.png", "snapshots.png", "summary.md"):
        assert (out / f).is_file(), f
    text = (out / "summary.md").read_text()
    assert "lifted" in text and "joint-limit violations (rows x joints) | 0 " in text, text
