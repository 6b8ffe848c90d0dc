"""Issue 14, item 6: trapezoidal and waypoint motion profiles
(examples/specs/profiles.itasc).

Oracles: the trapezoid written out independently here (numpy) against the outputs the
closed loop reaches, and, for the waypoint tour, the waypoints themselves (the path passes
through them) and the speed at the corners (it does not stop there)."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import itascc
from vocab_helpers import ARM, EXAMPLES, build, closed_loop

SPEC = EXAMPLES / "profiles.itasc"
H = 1e-3
WAYPOINTS = np.array([[0.3, 0.1, 0.83], [0.4, 0.1, 0.8], [0.4, -0.1, 0.8], [0.3, -0.1, 0.85]])
pytestmark = pytest.mark.slow


def trapezoid(t: np.ndarray, D: float, v: float, a: float) -> np.ndarray:
    """Distance covered at t by a rest-to-rest trapezoid (or triangle) over D."""
    ta = min(v / a, np.sqrt(D / a))
    vp, T = a * ta, D / (a * ta) + ta
    return np.where(t <= ta, 0.5 * a * t**2, np.where(
        t <= T - ta, 0.5 * a * ta**2 + vp * (t - ta),
        np.where(t < T, D - 0.5 * a * (T - t) ** 2, D)))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    ctl = build(SPEC, tmp_path_factory.mktemp("profiles"))
    r = closed_loop(ctl, 8000, H)
    return ctl, r, r.y[:, [ctl.output_names.index(f"place.{a}") for a in "xyz"]]


def test_the_trapezoid_moves_all_coordinates_together(run):
    ctl, r, Y = run
    assert set(r.status) <= {0, 1}
    first = r.phase == 0
    first[int(np.argmax(r.phase == 1))] = True  # the step whose transition fired
    t = r.t[first]
    delta = np.array([0.15, 0.1, -0.1])
    s = trapezoid(t, 0.15, 0.1, 0.4) / 0.15  # the farthest coordinate leads
    expected = Y[0] + s[:, None] * delta
    # tracked with exact feed-forward: the error is the explicit step's, bounded by
    # h a / K = 1e-3 * 0.4 / 5 = 8e-5 where the acceleration changes
    assert np.max(np.abs(Y[first] - expected)) < 8e-5
    speed = np.abs(np.diff(Y[first], axis=0)) / H
    assert speed[:, 0].max() <= 0.1 * (1 + 2e-3)  # 1.5 s at v, 0.25 s of ramps
    assert speed[:, 1].max() == pytest.approx(0.1 * 0.1 / 0.15, rel=3e-3)  # in proportion


def test_the_waypoint_tour_passes_its_corners_without_stopping(run):
    ctl, r, Y = run
    tour = r.phase == 1
    Yt, t = Y[tour], r.t[tour]
    for p in WAYPOINTS[1:]:
        k = int(np.argmin(np.abs(Yt - p).max(axis=1)))
        assert np.abs(Yt[k] - p).max() < 1e-4  # the path goes through it
        if (p != WAYPOINTS[-1]).any():
            corner = np.abs(Yt[k + 1] - Yt[k - 1]).max() / (2 * H)
            assert corner > 0.05  # and does not stop there (0.0667 m/s planned)
    speed = np.abs(np.diff(Yt, axis=0)).max(axis=1) / H
    # the progress runs at 0.1 m/s along the chords; the spline's coordinates exceed it
    # by its parametric speed: 22 % on this tour's right-angled corners
    assert speed.max() < 0.1 * 1.25
    assert np.abs(Yt[-1] - WAYPOINTS[-1]).max() < 1e-6 and t[-1] - t[0] > 5


def test_misuse_is_located(tmp_path):
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("constraint slow: place.x -> trapezoid 0 to 1 m speed 0 m/s acceleration 1 m/s^2\n"
             "constraint units: place.x -> trapezoid by 1 m speed 1 m/s acceleration 1 m/s\n"
             "constraint sizes: place.(x, y) -> waypoints [0, 0], [1, 1, 1] speed 1 "
             "acceleration 1\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a profile's speed must be positive, got 0" in run.err
    assert ("a profile's acceleration must be an acceleration (m/s^2), not a velocity (m/s)"
            in run.err)
    assert "a waypoint must have 2 values, got 3" in run.err
