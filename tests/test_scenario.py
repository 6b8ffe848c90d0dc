"""End-to-end acceptance test: the paper's pinch grasp in MuJoCo, physics on (scenario.md).

Two real simulations of ``specs/pinch_grasp.itasc`` (compile, load, simulate; ~10 s each,
the whole file ~30 s), shared by every test (module-scoped fixtures):

- run A: with the manipulability index (the spec as written);
- run B: ``manipulability=off``.

Two of the paper's statements do not hold here and are marked ``xfail(strict=True)``
with the measured reason (docs/scenario.md shows the figures): r of the two runs differs
by up to ~2 mm during the servos' start-up transient (the paper's simulation had no
physics), and in this geometry the index's optimum lies at the band's upper limit, where
run B stops too. Should either start to hold, the XPASS fails the suite: remove the mark.
"""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from itasc_dsl.runtime import load_controller  # noqa: E402
from itasc_dsl.sim.kinematic import integrate  # noqa: E402
from itasc_dsl.sim.loop import load_trace, run_spec  # noqa: E402
from scenarios import paper as demo  # noqa: E402
from scenarios.common import fit_rate  # noqa: E402

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "pinch_grasp.itasc"

STARTUP = ("physics: the servos start from rest under a velocity step; the two runs' "
           "different null-space motions make them lag differently for ~0.5 s (measured "
           "max |r_A - r_B| 1.8 mm at t = 0.2 s, 0.15 mm after 1 s); in the kinematic "
           "simulation they agree (test_r_identical_kinematic)")
GEOMETRY = ("geometry: with this robot and glass pose, i_z is smallest at the band's upper "
            "limit h = 0.1 m, where run B also stops (paper: run A goes to h = -0.1)")


@pytest.fixture(scope="module")
def facts():
    return demo.spec_facts(SPEC)


def _run(tmp_path_factory, key):
    sub, overrides = demo.RUNS[key]
    out = tmp_path_factory.mktemp(sub)
    res = run_spec(SPEC, out, overrides=overrides, progress=False, figures=False)
    return res, load_trace(res.trace_path)


@pytest.fixture(scope="module")
def run_a(tmp_path_factory):
    return _run(tmp_path_factory, "with")


@pytest.fixture(scope="module")
def run_b(tmp_path_factory):
    return _run(tmp_path_factory, "without")


@pytest.fixture(scope="module")
def runs(run_a, run_b):
    return {"with": run_a, "without": run_b}


def _load_manifest(res):
    import yaml

    (m,) = res.build_dir.glob("*.yaml")
    return yaml.safe_load(m.read_text())


# ---- the trace contract (architecture.md) ----------------------------------------------


@pytest.mark.parametrize("key", ["with", "without"])
def test_trace_has_exactly_the_contract_columns(runs, key):
    res, tr = runs[key]
    man = _load_manifest(res)
    joints = man["joints"]
    jcols = [f"q.{j}" for j in joints]
    # outputs by spec name; an output that is a joint (`q.f1_base`) is the joint column
    outputs = [o for o in man["outputs"] if o not in jcols]
    expected = (["t", "phase"] + outputs + jcols + [f"qdot.{j}" for j in joints]
                + ["status", "glass.x", "glass.y", "glass.z"])
    assert tr.columns == expected
    assert len(set(tr.columns)) == len(tr.columns)
    # one row per control step at 1 kHz, phase and status by name
    assert np.allclose(np.diff(tr.t), 1e-3, atol=1e-9)
    assert len(tr.t) == res.summary["steps"]
    assert set(tr.phase) <= {p["name"] for p in man["phases"]}
    assert set(tr.status) <= set(man["status_codes"])


# ---- claim 1: r first order, identical in both runs ------------------------------------


def test_r_decays_first_order_without_index(run_b, facts):
    rate, resid = demo.fit_decay(run_b[1])
    assert abs(rate - facts.gain_r) <= 0.05 * facts.gain_r, rate
    assert resid < 0.1  # log r is a straight line: first order


def test_r_decays_first_order_with_index(run_a, facts):
    rate, resid = demo.fit_decay(run_a[1])
    assert abs(rate - facts.gain_r) <= 0.05 * facts.gain_r, rate
    assert resid < 0.1


@pytest.mark.xfail(strict=True, reason=STARTUP)
def test_r_identical_in_both_runs(run_a, run_b, facts):
    ta, tb = run_a[1], run_b[1]
    t_max = min(ta.t[demo.approach_end(ta, facts)], tb.t[demo.approach_end(tb, facts)])
    assert demo.r_difference(ta, tb, t_max) <= 1e-3


def test_r_identical_in_both_runs_after_startup(run_a, run_b, facts):
    """The priority claim proper: once the servos track, level 1 is untouched by level 2."""
    ta, tb = run_a[1], run_b[1]
    t_max = min(ta.t[demo.approach_end(ta, facts)], tb.t[demo.approach_end(tb, facts)])
    assert demo.r_difference(ta, tb, t_max, demo.STARTUP_S) <= 1e-3


# ---- claim 1 in the kinematic simulation (the paper's) ----------------------------------


def _kinematic_r(run, rate_hz):
    """r over the approach of a run's controller in the kinematic simulation (the
    controller the MuJoCo run built, so no extra compile)."""
    kt = integrate(load_controller(run[0].build_dir), rate_hz=rate_hz, until_phase="close",
                   duration=30.0)
    return kt.t, kt.column("grasp.r")


@pytest.fixture(scope="module")
def kinematic(run_a, run_b):
    return {rate: (_kinematic_r(run_a, rate), _kinematic_r(run_b, rate))
            for rate in (1000.0, 4000.0)}


def test_r_first_order_kinematic(kinematic, facts):
    """Both runs' r follow Euler's discrete first-order law at the gain: the fitted rate
    of log r is Euler's exact rate -log(1 - k h) / h to 0.1 % (measured: 0.02 %, 0.01 %),
    and run B (no null-space motion) is r(0) (1 - k h)^n to 0.1 % (measured 0.02 %)."""
    (ta, ra), (tb, rb) = kinematic[1000.0]
    k, h = facts.gain_r, 1e-3
    euler = -np.log(1 - k * h) / h
    for t, r in ((ta, ra), (tb, rb)):
        m = t <= 3.0
        rate, resid = fit_rate(t[m], r[m])
        assert abs(rate / euler - 1) < 1e-3, rate
        assert resid < 2e-3
    law = rb[0] * (1 - k * h) ** np.arange(rb.size)
    assert np.max(np.abs(rb / law - 1)) < 1e-3


def test_r_identical_kinematic(kinematic):
    """Claim 1 as the paper states it: in the kinematic simulation the two runs' r differ
    only by Euler's O(h) term: < 5e-4 of r(0) at 1 kHz (measured 2.3e-4, 0.049 mm) and
    at least 3x less at 4 kHz (measured 4.00x: first order), so r_A = r_B as h -> 0."""
    d = {}
    for rate, ((_, ra), (_, rb)) in kinematic.items():
        n = min(ra.size, rb.size)
        d[rate] = float(np.max(np.abs(ra[:n] - rb[:n])))
    r0 = kinematic[1000.0][0][1][0]
    assert d[1000.0] < 5e-4 * r0, d
    assert d[4000.0] < d[1000.0] / 3.0, d


def test_kinematic_and_physics_start_identical(run_a, kinematic):
    """Both simulations start from the spec's state: same r(0) to the settle sag."""
    assert kinematic[1000.0][0][1][0] == pytest.approx(run_a[1]["grasp.r"][0], abs=2e-3)


# ---- claims 2 and 3: h and m_z (depend on the level-2 solve) ---------------------------


@pytest.mark.xfail(strict=True, reason=GEOMETRY)
def test_h_ends_at_a_band_limit_with_index_and_elsewhere_without(run_a, run_b, facts):
    ha = run_a[1]["grasp.h"][demo.approach_end(run_a[1], facts)]
    hb = run_b[1]["grasp.h"][demo.approach_end(run_b[1], facts)]
    lo, hi = facts.band
    assert min(abs(ha - lo), abs(ha - hi)) <= demo.LIMIT_TOL, ha
    assert abs(ha - hb) > 2 * demo.LIMIT_TOL, (ha, hb)


def test_h_without_index_stops_at_the_band_it_meets(run_b, facts):
    tr = run_b[1]
    assert tr["grasp.h"][0] > facts.band[1]  # starts above the band (scenario)
    h_end = tr["grasp.h"][demo.approach_end(tr, facts)]
    assert abs(h_end - facts.band[1]) <= demo.LIMIT_TOL, h_end


def test_m_z_larger_with_index(run_a, run_b, facts):
    iz_a = run_a[1]["i_z"][demo.approach_end(run_a[1], facts)]
    iz_b = run_b[1]["i_z"][demo.approach_end(run_b[1], facts)]
    assert 1 / np.sqrt(iz_a) > 1 / np.sqrt(iz_b), (iz_a, iz_b)


# ---- claim 4: the hand closes along the synergy ramp -----------------------------------


@pytest.mark.parametrize("key", ["with", "without"])
def test_closing_follows_the_synergy_ramp(runs, key, facts):
    err = demo.closing_errors(runs[key][1], facts)
    assert err is not None, "the closing phase was never reached"
    assert err["duration"] >= facts.ramp_s - 0.01  # the ramp ran to its end
    assert err["base"] <= 0.02, err
    assert err["other"] <= 0.01, err


def test_closing_identical_in_both_runs(run_a, run_b, facts):
    assert demo.closing_difference(run_a[1], run_b[1], facts) <= 0.02


# ---- safety ------------------------------------------------------------------------------


@pytest.mark.parametrize("key", ["with", "without"])
def test_no_joint_limit_exceeded(runs, key):
    res, tr = runs[key]
    for lim in _load_manifest(res)["extra"]["joint_limits"]:
        q = tr[f"q.{lim['joint']}"]
        assert q.min() >= lim["lower"] and q.max() <= lim["upper"], lim["joint"]
        qd = tr[f"qdot.{lim['joint']}"]
        assert np.abs(qd).max() <= lim["velocity"] * (1 + 1e-6), lim["joint"]


def _phase_rows(tr, name):
    return np.array([p == name for p in tr.phase])


@pytest.mark.parametrize("key", ["with", "without"])
def test_glass_stays_put_until_the_lift(runs, key):
    tr = runs[key][1]
    before = ~_phase_rows(tr, "lift")
    for c in "xyz":
        g = tr[f"glass.{c}"][before]
        assert np.abs(g - g[0]).max() < 0.01, c


@pytest.mark.parametrize("key", ["with", "without"])
def test_lift_raises_the_glass_and_holds_it(runs, key):
    """Beyond the paper: the lift phase raises the glass at least 8 cm with the hand, and
    the glass stays in the hand (fixed relative to the pinch point) for the last 2 s."""
    tr = runs[key][1]
    lift = _phase_rows(tr, "lift")
    assert lift.any(), "the lift phase was never reached"
    z0 = tr["glass.z"][~lift][-1]
    assert tr["glass.z"][-1] - z0 >= 0.08, tr["glass.z"][-1] - z0
    last = tr.t >= tr.t[-1] - 2.0
    assert (tr.t[lift][-1] - tr.t[lift][0]) >= 5.0  # 4 s move + the 2 s hold checked
    rel = tr["glass.z"][last] - tr["place.z"][last]
    assert np.abs(rel - rel[0]).max() < 0.005, np.abs(rel - rel[0]).max()
