"""The geometric-uncertainty scenarios in MuJoCo, physics on, in short versions
(docs/uncertainty.md; the full runs are `make uncertainty`, their numbers in
docs/uncertainty_summary.md): the glass on the conveyor tracked from the camera's
estimate through the steady window of the summary, and the glass located by the range
finder through the end of its scan. Measured in MuJoCo's terms (the glass body). And the
same controllers in the ideal kinematic loop (q += h qdot), where a glass moving at v is
tracked as if it stood still with the feed-forward, with the lag v / K without it, and
within the camera's noise from the estimate."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from itasc_dsl.pipeline import Pipeline  # noqa: E402
from itasc_dsl.runtime import load_controller  # noqa: E402
from itasc_dsl.sim.trace import load_state, load_trace  # noqa: E402
from scenarios import uncertainty as sc  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def conveyor_dir(tmp_path_factory) -> Path:
    spec, options = sc.CONVEYOR["estimated"]
    return sc.run(spec, tmp_path_factory.mktemp("conveyor"), {**options, "figures": False},
                  9.5)


@pytest.fixture(scope="module")
def conveyor(conveyor_dir):
    return load_trace(conveyor_dir / "trace.csv"), load_state(conveyor_dir / "run.json")


@pytest.fixture(scope="module")
def located(tmp_path_factory):
    spec, options = sc.RANGE["located"]
    d = sc.run(spec, tmp_path_factory.mktemp("range"), {**options, "figures": False}, 9.2)
    return load_trace(d / "trace.csv"), load_state(d / "run.json")


def test_trace_has_the_estimate_columns(conveyor):
    tr, _ = conveyor
    est = [c for c in tr.columns if c.startswith(("est.", "sd."))]
    assert est == ["est.glass.x", "est.glass.y", "est.glass.vx", "est.glass.vy",
                   "sd.glass.x", "sd.glass.y", "sd.glass.vx", "sd.glass.vy"]


def test_conveyor_tracked_from_the_estimate(conveyor):
    """In the steady window the pinch point stays within 3 mm of the moving glass's axis
    (a pure feedback law would lag 20 mm), the estimate within 2 mm of the glass and its
    velocity within 3 mm/s of the conveyor's; the camera's readings are used."""
    tr, state = conveyor
    m = sc.conveyor_metrics(tr)
    assert m["window_s"] is not None and m["window_s"][1] > 9.0
    assert 0.018 < m["speed_m_s"] < 0.022
    assert m["r_mean_m"] < 3e-3, m
    assert m["estimate_error_mean_m"] < 2e-3, m
    assert abs(m["velocity_estimate_m_s"] + m["speed_m_s"]) < 3e-3, m
    counts = state["measurements"]["camera"]
    assert counts.get("ok", 0) > 0.9 * sum(counts.values()) and counts["ok"] > 250


def test_range_finder_locates_the_glass(located):
    """The prior is 39 mm off; at the end of the scan the estimate is within 3 mm, its
    standard deviations shrunk from 30 mm to under 3 mm."""
    tr, _ = located
    m = sc.range_metrics(tr)
    assert m["prior"]["error_m"] > 0.035 and m["prior"]["sd_x_m"] == pytest.approx(0.03)
    a = m["after_scan"]
    assert a["error_m"] < 3e-3, a
    assert a["sd_x_m"] < 3e-3 and a["sd_y_m"] < 3e-3, a
    sd = np.hypot(tr["sd.glass.x"], tr["sd.glass.y"])
    assert sd[-1] < 0.1 * sd[0]


# ---- closed loops (ideal kinematics) ---------------------------------------------------


@pytest.fixture(scope="module")
def built(tmp_path_factory, conveyor_dir):
    """The conveyor's two controllers: the MuJoCo run's build of the estimated one, and
    conveyor_grasp.itasc (pose and twist as parameters)."""
    d = tmp_path_factory.mktemp("known")
    Pipeline().compile_file(ROOT / "examples" / "specs" / "conveyor_grasp.itasc", d)
    return {"known": load_controller(d), "estimated": load_controller(conveyor_dir / "build")}


V = np.array([0.0, -0.02, 0.0])  # the conveyor's velocity (m/s)
DT = 1e-3


def _loop(ctl, seconds: float, feed: bool, camera: bool = False, seed: int = 0,
          v: np.ndarray = V):
    """q += h qdot against a glass moving at v from its spec position; returns (t, r),
    r the true distance of the pinch point from the axis (the `place` chain's x, y)."""
    rng = np.random.default_rng(seed)
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    start = np.array([0.55, 0.30, 0.16])
    names = ctl.output_names
    ix, iy = names.index("place.x"), names.index("place.y")
    cam_at, cam_R = np.array([0.55, 0.20, 1.2]), np.diag([1.0, -1.0, -1.0])
    pending = []
    ts, rs = [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        c = start + v * t
        if camera:
            if k % 33 == 0:  # 30 Hz, 2 mm, delivered 50 ms later
                z = cam_R.T @ (c - cam_at) + 0.002 * rng.standard_normal(3)
                pending.append((t + 0.05, t, list(z) + [1, 0, 0, 0]))
            while pending and pending[0][0] <= t + 1e-12:
                _, stamp, z = pending.pop(0)
                ctl.measure("camera", stamp, z)
            r = ctl.step(q, t)
        else:
            p = np.concatenate([c, [1, 0, 0, 0], v if feed else np.zeros(3), np.zeros(3)])
            r = ctl.step(q, t, p)
        assert r.status in (0, 1), r.status
        ts.append(t)
        rs.append(math.hypot(r.y[ix] - c[0], r.y[iy] - c[1]))
        q = q + DT * r.qdot
    return np.array(ts), np.array(rs)


def test_closed_loop_tracks_a_moving_glass(built):
    """r(t) of a glass moving at 2 cm/s against r(t) of the same glass standing still
    (which decays as r0 exp(-K t)): with the true twist fed forward the two agree to
    0.1 mm over the whole approach, align and the first seconds of close (9 s); without
    it r settles at the lag of a first-order law, |v| / K = 20 mm (within 5 %, 7-9 s);
    with the motion estimated from the camera it stays within 3 mm of the still glass's
    from 4 s on, and the estimate of the velocity is the conveyor's within 3 mm/s."""
    ctl = built["known"]
    ctl.reset()
    t, still = _loop(ctl, 9.0, feed=True, v=np.zeros(3))
    ctl.reset()
    _, fed = _loop(ctl, 9.0, feed=True)
    assert np.max(np.abs(fed - still)) < 1e-4, np.max(np.abs(fed - still))
    ctl.reset()
    _, lagging = _loop(ctl, 9.0, feed=False)
    late = (t >= 7.0) & (t <= 9.0)
    lag = np.linalg.norm(V) / 1.0
    assert abs(np.mean(lagging[late]) - lag) < 0.05 * lag, np.mean(lagging[late])
    est = built["estimated"]
    est.reset()
    _, estimated = _loop(est, 9.0, feed=True, camera=True)
    after = t >= 4.0
    assert np.max(np.abs(estimated[after] - still[after])) < 3e-3
    x, _P = est.estimate()
    np.testing.assert_allclose(x[2:], V[:2], atol=3e-3)  # the conveyor's velocity
