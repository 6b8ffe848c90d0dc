"""Bad runtime input to a generated controller: documented status, finite and safe qdot.

The reference spec (specs/pinch_grasp.itasc) is compiled once for the module. Every case
feeds the step function something a real system can produce (NaN/Inf/huge joint
readings, a broken object pose, joints outside their range, a clock that goes backwards
or is NaN or huge) and checks

- the status against docs/abi.md ("Status codes"): inputs the ABI says are rejected
  (NaN/Inf in t, q or p; a joint reading outside its accepted window; t before the last
  accepted t) must get exactly that status;
  for inputs it accepts, the case names the statuses its reasoning allows;
- qdot against the rule the ABI gives for that status, computed here independently from
  the manifest's joint limits, velocity limits and limit gain (docs/formulation.md: the
  hard bounds ``max(-v, K (qmin - q)) <= qdot <= min(v, K (qmax - q))``, collapsed to the
  one nearer zero where they cross): REJECTED_INPUT / TIME_BACKWARDS / NONFINITE_DATA give
  the *safe qdot* (0 clipped to those bounds; zeros when q is not usable), every other
  status a qdot inside the bounds. Either way qdot is finite, within the velocity limits,
  and never drives a joint that is outside its range further out.

``python tests/test_runtime_input.py`` prints the table of docs/robustness.md (input ->
status -> qdot) from the same cases.
"""

from __future__ import annotations

import ctypes
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rebuild import rebuilt  # noqa: E402

from itasc_dsl import runtime  # noqa: E402
from itasc_dsl.pipeline import Pipeline, check_file  # noqa: E402

# the reference controller built and fed bad input: the slow lane
pytestmark = pytest.mark.slow

SPEC = ROOT / "specs" / "pinch_grasp.itasc"

OK, RELAXED, REJECTED, BACKWARDS, ITERLIMIT, FAILED, NONFINITE, NOT_INIT = range(8)
SOLVED = frozenset({OK, RELAXED})
CASCADE = frozenset({OK, RELAXED, ITERLIMIT, FAILED})  # qdot from the cascade (or safe)
SAFE = frozenset({REJECTED, BACKWARDS, NONFINITE})  # qdot: the safe qdot
NAMES = {OK: "OK", RELAXED: "RELAXED", REJECTED: "REJECTED_INPUT",
         BACKWARDS: "TIME_BACKWARDS", ITERLIMIT: "SOLVER_ITERLIMIT",
         FAILED: "SOLVER_FAILED", NONFINITE: "NONFINITE_DATA", NOT_INIT: "NOT_INITIALIZED"}
# parameters of the reference spec: glass.pose = x y z qw qx qy qz
PX, PY, PZ, QW, QX, QY, QZ = range(7)
J_ARM1, J_ARM2, J_ARM7, J_F3_DISTAL = 0, 1, 6, 14


def compile_reference(out: Path):
    program, _ = check_file(SPEC)
    Pipeline().compile_program(program, out)
    return runtime.load_controller(out)


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return compile_reference(tmp_path_factory.mktemp("pinch_rt"))


def limits_of(ctl):
    jl = ctl.manifest["extra"]["joint_limits"]
    lo = np.array([j["lower"] for j in jl], dtype=float)
    hi = np.array([j["upper"] for j in jl], dtype=float)
    v = np.array([j["velocity"] for j in jl], dtype=float)
    return lo, hi, v, float(ctl.manifest["extra"]["limit_gain"])


@pytest.fixture(scope="module")
def limits(ctl):
    return limits_of(ctl)


@pytest.fixture
def fresh(ctl):
    ctl.reset()
    return ctl


def q0(ctl) -> np.ndarray:
    return np.array(ctl.manifest["extra"]["initial_configuration"], dtype=float)


def p0(ctl) -> np.ndarray:
    return np.array(ctl.manifest["parameter_defaults"], dtype=float)


def hard_bounds(q, limits):
    """docs/formulation.md: max(-v, K (qmin - q)) <= qdot <= min(v, K (qmax - q));
    docs/abi.md: where lo > hi (outside the range) both collapse to the one nearer zero."""
    qmin, qmax, v, k = limits
    with np.errstate(over="ignore", invalid="ignore"):
        lo = np.maximum(-v, k * (qmin - q))
        hi = np.minimum(v, k * (qmax - q))
    bad = lo > hi
    near = np.where(np.abs(lo) < np.abs(hi), lo, hi)
    return np.where(bad, near, lo), np.where(bad, near, hi)


def usable(q, limits) -> bool:
    """docs/abi.md: every reading inside its joint's range widened on each side by the
    range's width, at least 2 pi (every joint of the reference spec is revolute), and
    within +-1e9; NaN and Inf are not."""
    qmin, qmax = limits[0], limits[1]
    margin = np.maximum(qmax - qmin, 2 * np.pi)
    with np.errstate(invalid="ignore"):
        return bool(np.all((q >= np.maximum(qmin - margin, -1e9))
                           & (q <= np.minimum(qmax + margin, 1e9))))


def safe_qdot(q, limits):
    """docs/abi.md "Safe qdot": 0 clipped to the hard bounds at q; zeros if q is not usable."""
    if not usable(q, limits):
        return np.zeros_like(q)
    lo, hi = hard_bounds(q, limits)
    return np.clip(0.0, lo, hi)


def assert_documented_qdot(status, q, qdot, limits):
    """The qdot rule of docs/abi.md for this status, and the safety properties."""
    qmin, qmax, v, _ = limits
    assert np.all(np.isfinite(qdot)), qdot
    assert np.all(np.abs(qdot) <= v * (1 + 1e-9) + 1e-12), (qdot, v)
    if status == NOT_INIT:
        np.testing.assert_array_equal(qdot, 0.0)
        return
    if status in SAFE:
        np.testing.assert_allclose(qdot, safe_qdot(q, limits), rtol=0, atol=1e-12)
    if usable(q, limits):
        lo, hi = hard_bounds(q, limits)
        assert np.all(qdot >= lo - 1e-9) and np.all(qdot <= hi + 1e-9), (qdot, lo, hi)
        # a joint outside its range is never driven further out
        assert np.all(qdot[q > qmax] < 0) and np.all(qdot[q < qmin] > 0)
    else:
        np.testing.assert_array_equal(qdot, 0.0)


# ---- the table ------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One bad input: ``make(q0, p0, limits) -> (q, p, t)``, an optional step before it
    (``pre_t``: a good step at that time first), the statuses docs/abi.md allows, and an
    extra check ``extra(ctl, q, result, limits)``."""

    id: str
    text: str  # for the doc's table
    make: Callable
    allowed: frozenset
    pre_t: float | None = None
    phase: int | None = None
    extra: Callable | None = field(default=None, compare=False)


def _q(j, v):
    def make(q, p, lim):
        q = q.copy()
        q[j] = v
        return q, p, 0.0
    return make


def _at_window(q, p, lim, j, side, beyond):
    """q with joint j at its accepted window's upper (side +1) or lower (-1) edge, moved
    `beyond` further out (negative: inside)."""
    q = q.copy()
    margin = max(lim[1][j] - lim[0][j], 2 * np.pi)
    q[j] = (lim[1][j] + margin + beyond) if side > 0 else (lim[0][j] - margin - beyond)
    return q, p, 0.0


def _p(sl, v):
    def make(q, p, lim):
        p = p.copy()
        p[sl] = v
        return q, p, 0.0
    return make


def _t(t):
    return lambda q, p, lim: (q, p, t)


def _collapsed(ctl, q, r, limits):
    """Joints so far outside their range that K * excess > v: the bounds cross and
    collapse to the velocity limit pointing back; qdot is fixed there exactly."""
    lo, hi = hard_bounds(q, limits)
    outside = (q > limits[1]) | (q < limits[0])
    fixed = outside & (limits[3] * np.maximum(q - limits[1], limits[0] - q) > limits[2])
    assert fixed.any()
    np.testing.assert_allclose(r.qdot[fixed], lo[fixed], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r.qdot[fixed]), limits[2][fixed], rtol=1e-12)


def _same_as(quat):
    """The step equals the step with this quaternion (a rotation is scale-invariant)."""
    def extra(ctl, q, r, limits):
        p = p0(ctl)
        p[QW:QZ + 1] = quat
        ctl.reset()
        ref = ctl.step(q, 0.0, p)
        np.testing.assert_allclose(r.qdot, ref.qdot, rtol=0, atol=1e-10)
        np.testing.assert_allclose(r.y, ref.y, rtol=0, atol=1e-10)
    return extra


def _clock_not_started(ctl, q, r, limits):
    """Rejected: the clock did not start, so any finite t is accepted next."""
    assert ctl.step(q, -5.0, p0(ctl)).status in SOLVED


IDENTITY = [1.0, 0.0, 0.0, 0.0]
CASES = [
    *[Case(f"q{j}_{v}", f"`q[{j}]` = {v}", _q(j, v), frozenset({REJECTED}))
      for j in (J_ARM1, J_ARM7, J_F3_DISTAL) for v in (np.nan, np.inf, -np.inf)],
    *[Case(f"q1_{v:g}", f"`q[1]` = {v:g} (finite, far outside the range)", _q(J_ARM2, v),
           frozenset({REJECTED})) for v in (1e300, -1e300, 1e20, 1e6)],
    Case("q_all_1e300", "every `q` = 1e300", lambda q, p, lim: (np.full(q.size, 1e300), p, 0),
         frozenset({REJECTED})),
    # the edges of the accepted window: the range widened by its width (>= 2 pi) each side
    Case("q1_window_in", "`q[1]` 1e-9 rad inside its accepted window (above the range)",
         lambda q, p, lim: _at_window(q, p, lim, J_ARM2, +1, -1e-9), SOLVED, extra=_collapsed),
    Case("q1_window_out", "`q[1]` 1e-9 rad beyond its accepted window (above the range)",
         lambda q, p, lim: _at_window(q, p, lim, J_ARM2, +1, 1e-9), frozenset({REJECTED})),
    Case("q14_window_in", "`q[14]` 1e-9 rad inside its accepted window (below the range)",
         lambda q, p, lim: _at_window(q, p, lim, J_F3_DISTAL, -1, -1e-9), SOLVED,
         extra=_collapsed),
    Case("q14_window_out", "`q[14]` 1e-9 rad beyond its accepted window (below the range)",
         lambda q, p, lim: _at_window(q, p, lim, J_F3_DISTAL, -1, 1e-9), frozenset({REJECTED})),
    Case("q_above", "every joint 0.3 rad above its upper limit",
         lambda q, p, lim: (lim[1] + 0.3, p, 0.0), SOLVED, extra=_collapsed),
    Case("q_below", "every joint 1 rad below its lower limit",
         lambda q, p, lim: (lim[0] - 1.0, p, 0.0), SOLVED, extra=_collapsed),
    Case("q_one_out", "`q[0]` 0.05 rad above, `q[9]` 0.02 rad below the range",
         lambda q, p, lim: (np.where(np.arange(q.size) == 0, lim[1] + 0.05,
                                     np.where(np.arange(q.size) == 9, lim[0] - 0.02, q)),
                            p, 0.0), SOLVED),
    Case("q_one_far", "`q[0]` 1 rad above its range, the others nominal",
         lambda q, p, lim: (np.where(np.arange(q.size) == 0, lim[1] + 1.0, q), p, 0.0),
         SOLVED, extra=_collapsed),
    *[Case(f"p{k}_{v}", f"glass `{name}` = {v}", _p(k, v), frozenset({REJECTED}))
      for k, name in ((PX, "x"), (QW, "qw"), (QZ, "qz")) for v in (np.nan, np.inf)],
    Case("p_out_nan", "`q[0]` above its range and glass `qx` = NaN",
         lambda q, p, lim: (np.where(np.arange(q.size) == 0, lim[1] + 0.05, q),
                            np.where(np.arange(p.size) == QX, np.nan, p), 0.0),
         frozenset({REJECTED})),
    # 1e300^2 overflows: the chain's r and its Jacobian are not finite
    Case("px_1e300", "glass `x` = 1e300", _p(PX, 1e300), frozenset({NONFINITE})),
    Case("px_1e20", "glass `x` = 1e20", _p(PX, 1e20), CASCADE),
    Case("glass_1e6", "glass at (1e6, -1e6, 1e6) m", _p(slice(PX, PZ + 1), [1e6, -1e6, 1e6]),
         CASCADE),
    Case("quat_zero", "glass quaternion (0, 0, 0, 0)", _p(slice(QW, QZ + 1), 0.0), SOLVED,
         extra=_same_as(IDENTITY)),
    Case("quat_tiny", "glass quaternion (1e-300, 0, 0, 0)",
         _p(slice(QW, QZ + 1), [1e-300, 0, 0, 0]), SOLVED, extra=_same_as(IDENTITY)),
    Case("quat_neg", "glass quaternion (-1, 0, 0, 0)", _p(slice(QW, QZ + 1), [-1, 0, 0, 0]),
         SOLVED, extra=_same_as(IDENTITY)),
    Case("quat_scaled", "glass quaternion (0, 0, 0, 3)", _p(slice(QW, QZ + 1), [0, 0, 0, 3]),
         SOLVED, extra=_same_as([0, 0, 0, 1])),
    Case("quat_1e300", "glass quaternion (1e300, 0, 0, 0)",
         _p(slice(QW, QZ + 1), [1e300, 0, 0, 0]), SOLVED, extra=_same_as(IDENTITY)),
    # |quat|^2 would overflow; the kinematics divides by the largest component first
    Case("quat_1e200", "glass quaternion (1e200, 1e200, 1e200, 1e200)",
         _p(slice(QW, QZ + 1), 1e200), SOLVED, extra=_same_as([1, 1, 1, 1])),
    Case("quat_max", "glass quaternion (-1.7e308, 0, 1e308, 0)",
         _p(slice(QW, QZ + 1), [-1.7e308, 0, 1e308, 0]), SOLVED,
         extra=_same_as([-1.7, 0, 1, 0])),
    *[Case(f"t_{t}", f"`t` = {t}", _t(t), frozenset({REJECTED}), extra=_clock_not_started)
      for t in (np.nan, np.inf, -np.inf)],
    Case("t_back", "`t` = 1 after an accepted step at `t` = 2", _t(1.0),
         frozenset({BACKWARDS}), pre_t=2.0),
    Case("t_back_eps", "`t` = 2 - 1e-12 after an accepted step at `t` = 2", _t(2.0 - 1e-12),
         frozenset({BACKWARDS}), pre_t=2.0),
    Case("t_same", "`t` = 2 again after an accepted step at `t` = 2", _t(2.0), SOLVED,
         pre_t=2.0),
    Case("t_back_out", "`t` backwards with `q[5]` 0.2 rad above its range",
         lambda q, p, lim: (np.where(np.arange(q.size) == 5, lim[1] + 0.2, q), p, 0.5),
         frozenset({BACKWARDS}), pre_t=1.0),
    *[Case(f"t_first_{t:g}", f"first step at `t` = {t:g}", _t(t), SOLVED)
      for t in (1e300, -1e300, 1e15)],
    *[Case(f"tau_phase{ph}", f"phase {ph} entered at 0, step at `t` = 1e300", _t(1e300),
           SOLVED, phase=ph) for ph in range(4)],
]


def run_case(ctl, case: Case, limits):
    ctl.reset()
    q, p, t = case.make(q0(ctl), p0(ctl), limits)
    if case.phase is not None:
        ctl.set_phase(case.phase, 0.0)
    if case.pre_t is not None:
        assert ctl.step(q0(ctl), case.pre_t, p0(ctl)).status in SOLVED
    return q, ctl.step(q, t, p)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_bad_input(fresh, limits, case):
    q, r = run_case(fresh, case, limits)
    assert r.status in case.allowed, (NAMES[r.status], sorted(NAMES[s] for s in case.allowed))
    assert_documented_qdot(r.status, q, r.qdot, limits)
    if r.status in SAFE:  # rejected and non-finite steps leave phase and clock alone
        assert fresh.phase == (case.phase or 0)
    if case.extra is not None:
        case.extra(fresh, q, r, limits)


# ---- state after bad input ------------------------------------------------------------


def test_status_codes_match_the_abi(ctl):
    codes = {k: v["value"] for k, v in ctl.manifest["status_codes"].items()}
    assert codes == {"ok": OK, "relaxed": RELAXED, "rejected_input": REJECTED,
                     "time_backwards": BACKWARDS, "solver_iterlimit": ITERLIMIT,
                     "solver_failed": FAILED, "nonfinite_data": NONFINITE,
                     "not_initialized": NOT_INIT,
                     # measure() only (docs/uncertainty.md)
                     "measurement_gated": 8, "measurement_late": 9,
                     "measurement_unusable": 10, "done": 11}


def test_rejected_input_leaves_the_clock_unchanged(fresh):
    q = q0(fresh)
    assert fresh.step(q, 5.0, p0(fresh)).status in SOLVED
    bad = q.copy()
    bad[3] = np.nan
    assert fresh.step(bad, 6.0, p0(fresh)).status == REJECTED
    # the rejected t = 6 was not accepted: t = 5.5 is not "backwards"
    assert fresh.step(q, 5.5, p0(fresh)).status in SOLVED


def test_time_backwards_leaves_phase_and_clock(fresh):
    q = q0(fresh)
    fresh.set_phase(1, 0.0)  # close: 10 s before its transition
    assert fresh.step(q, 3.0, p0(fresh)).status in SOLVED
    assert fresh.step(q, 1.0, p0(fresh)).status == BACKWARDS
    phase_start = getattr(fresh._lib, f"{fresh.manifest['name']}_phase_start")
    phase_start.restype, phase_start.argtypes = ctypes.c_double, [ctypes.c_void_p]
    assert fresh.phase == 1 and phase_start(fresh._work) == 0.0
    assert fresh.step(q, 3.0, p0(fresh)).status in SOLVED


@pytest.mark.parametrize("bad", ["q_nan", "q_huge", "t_nan", "px_1e300"])
def test_a_bad_first_step_of_a_phase_does_not_latch(fresh, limits, bad):
    """`hold` / `by` targets latch their start value on the first step of a phase
    (docs/language.md): a rejected or non-finite step must not be that step. The lift
    phase (3) holds place.x/y and raises place.z by 0.1 m from where it starts."""
    q, p = q0(fresh), p0(fresh)
    fresh.set_phase(3, 0.0)
    ref = fresh.step(q, 0.1, p)
    assert ref.status in SOLVED
    fresh.reset()
    fresh.set_phase(3, 0.0)
    qb, pb, tb = q.copy(), p.copy(), 0.05
    if bad == "q_nan":
        qb[1] = np.nan
    elif bad == "q_huge":
        qb[1] = 1e300  # finite, far outside the range: rejected before it can latch
    elif bad == "t_nan":
        tb = np.nan
    else:
        pb[PX] = 1e300  # the distances overflow: NONFINITE_DATA
    assert fresh.step(qb, tb, pb).status in SAFE
    r = fresh.step(q, 0.1, p)
    np.testing.assert_allclose(r.qdot, ref.qdot, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.y, ref.y, rtol=0, atol=1e-12)


TOY_MODEL = """<mujoco model="toy">
  <compiler angle="radian"/>
  <worldbody>
    <body name="b1">
      <joint name="rail" type="slide" axis="1 0 0" range="-0.2 0.3" limited="true"/>
      <geom type="sphere" size="0.05" mass="1"/>
      <body name="b2" pos="0 0 0.3">
        <joint name="turn" type="hinge" axis="0 0 1"/>
        <geom type="sphere" size="0.05" mass="1"/>
        <body name="b3" pos="0.3 0 0">
          <joint name="free_rail" type="slide" axis="0 1 0"/>
          <geom type="sphere" size="0.05" mass="1"/>
          <body name="b4" pos="0.3 0 0">
            <joint name="wrist" type="hinge" axis="0 1 0" range="-1 1" limited="true"/>
            <geom type="sphere" size="0.05" mass="1"/>
            <site name="tip" pos="0.2 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
TOY_SPEC = """task toy
robot r from "toy.xml"
limits {
    velocity rail <= 1 m/s
    velocity free_rail <= 1 m/s
    velocity turn <= 1 rad/s
    velocity wrist <= 1 rad/s
}
frame tip on r site tip
chain c: cartesian world -> tip
constraint x: c.x -> 0.5 m
"""


def test_reading_window_of_prismatic_and_unlimited_joints(tmp_path):
    """docs/abi.md's window on the joint kinds the reference spec lacks: a prismatic joint
    widened by max(width, 1 m), a hinge by max(width, 2 pi), and a joint without limits
    accepted up to +-1e9; readings 1e-9 (1e3 at 1e9) either side of each edge."""
    (tmp_path / "toy.xml").write_text(TOY_MODEL)
    (tmp_path / "toy.itasc").write_text(TOY_SPEC)
    program, _ = check_file(tmp_path / "toy.itasc")
    Pipeline().compile_program(program, tmp_path / "out")
    toy = runtime.load_controller(tmp_path / "out")
    names = list(toy.joint_names)
    windows = {"rail": (-0.2 - 1.0, 0.3 + 1.0), "turn": (-1e9, 1e9),
               "free_rail": (-1e9, 1e9), "wrist": (-1 - 2 * np.pi, 1 + 2 * np.pi)}
    np.testing.assert_array_equal(toy.manifest["solver"]["accepted_q"],
                                  [list(windows[n]) for n in names])
    for name, (lo, hi) in windows.items():
        j = names.index(name)
        step = 1e3 if hi == 1e9 else 1e-9
        for value, ok in ((hi - step, True), (hi + step, False), (lo + step, True),
                          (lo - step, False)):
            q = np.zeros(len(names))
            q[j] = value
            toy.reset()
            r = toy.step(q, 0.0)
            assert (r.status in SOLVED) == ok and (r.status == REJECTED) != ok, \
                (name, value, NAMES[r.status])
            assert np.all(np.isfinite(r.qdot))


def test_null_pointers(ctl, limits):
    """q NULL: rejected, qdot zeros; work NULL: not initialized, zeros."""
    ctl.reset()
    qdot = np.full(ctl.nq, 7.0)
    dp = ctypes.POINTER(ctypes.c_double)
    st = ctl._step(ctl._work, 0.0, None, None, qdot.ctypes.data_as(dp), None)
    assert st == REJECTED
    np.testing.assert_array_equal(qdot, 0.0)
    qdot[:] = 7.0
    q = q0(ctl)
    st = ctl._step(None, 0.0, q.ctypes.data_as(dp), None, qdot.ctypes.data_as(dp), None)
    assert st == NOT_INIT
    np.testing.assert_array_equal(qdot, 0.0)


def test_default_p_when_null(fresh):
    r_null = fresh.step(q0(fresh), 0.0, None)
    fresh.reset()
    r_def = fresh.step(q0(fresh), 0.0, p0(fresh))
    assert r_null.status == r_def.status
    np.testing.assert_array_equal(r_null.qdot, r_def.qdot)


def test_random_garbage_never_gives_an_undocumented_qdot(fresh, limits):
    """A stream of random steps mixing every kind of bad input."""
    rng = np.random.default_rng(11)
    qmin, qmax, v, k = limits
    t = 0.0
    seen = set()
    for i in range(400):
        q = rng.uniform(qmin - 0.5, qmax + 0.5)
        p = p0(fresh) + rng.normal(0, 0.05, fresh.np)
        kind = rng.integers(10)
        if kind == 0:
            q[rng.integers(fresh.nq)] = rng.choice([np.nan, np.inf, -np.inf, 1e300])
        elif kind == 1:
            p[rng.integers(fresh.np)] = rng.choice([np.nan, np.inf, 1e300, 0.0])
        elif kind == 2:
            p[3:7] = 0.0
        t_step = t - 1.0 if kind == 3 else (np.nan if kind == 4 else t + rng.uniform(0, 0.1))
        if kind not in (3, 4):
            t = t_step
        r = fresh.step(q, t_step, p)
        seen.add(r.status)
        assert r.status in range(7), (i, r.status)
        assert_documented_qdot(r.status, q, r.qdot, limits)
    assert {REJECTED, BACKWARDS} <= seen


# ---- the doc's table --------------------------------------------------------------------


def _describe_qdot(q, qdot, limits) -> str:
    if not np.any(qdot):
        return "0"
    safe = safe_qdot(q, limits)
    if np.allclose(qdot, safe, rtol=0, atol=1e-12):
        n = int(np.count_nonzero(qdot))
        return (f"= the safe qdot: {n} joint{'s' if n > 1 else ''} outside the range moved back at "
                "the bound nearest zero, the others 0")
    return f"cascade, inside the hard bounds (max abs {np.abs(qdot).max():.2f} rad/s)"


def main() -> int:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        ctl = compile_reference(Path(tmp))
        lim = limits_of(ctl)
        print("| input | status | qdot |")
        print("| --- | --- | --- |")
        for case in CASES:
            q, r = run_case(ctl, case, lim)
            print(f"| {case.text} | {NAMES[r.status]} | {_describe_qdot(q, r.qdot, lim)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


# ---- an iteration cap that binds ------------------------------------------------------


def test_iteration_cap_gives_iterlimit_and_a_documented_qdot(ctl, limits, tmp_path):
    """The reference controller rebuilt with its QP iteration cap lowered from the
    manifest's value to 1 and without the fast path (which solves this level without
    iterating, where no hard bound binds): the first level cannot be solved within the
    cap, by DAQP or by the primal fallback, so the step says SOLVER_ITERLIMIT at level 1
    and gives the safe qdot (no level solved); with the cap restored the same step is
    solved."""
    name = ctl.name
    src = (ctl.directory / f"{name}.c").read_text(encoding="utf-8")
    define = f"#define {name.upper()}_ITER_CAP "
    assert src.count(define) == 1
    start = src.index(define) + len(define)
    end = src.index("\n", start)
    assert int(src[start:end]) == ctl.manifest["solver"]["iteration_cap"]
    capped = rebuilt(ctl, tmp_path / "capped", defines=["ITASC_NO_FAST_PATH"],
                     edit=lambda s: s[:start] + "1" + s[end:])
    q = q0(capped)
    r = capped.step(q, 0.0, p0(capped))
    assert r.status == ITERLIMIT, NAMES[r.status]
    assert capped.last_level == 1
    assert_documented_qdot(r.status, q, r.qdot, limits)
    np.testing.assert_allclose(r.qdot, safe_qdot(q, limits), rtol=0, atol=1e-12)
    ctl.reset()
    assert ctl.step(q, 0.0, p0(ctl)).status in SOLVED
