"""The geometric-uncertainty scenarios in MuJoCo, physics on, in short versions
(docs/uncertainty.md; the full runs are `make uncertainty`, their numbers in
docs/uncertainty_summary.md): the glass on the conveyor tracked from the camera's
estimate through the steady window of the summary, and the glass located by the range
finder through the end of its scan. Measured in MuJoCo's terms (the glass body)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from itasc_dsl.sim.trace import load_state, load_trace  # noqa: E402
from scenarios import uncertainty as sc  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def conveyor(tmp_path_factory):
    spec, options = sc.CONVEYOR["estimated"]
    d = sc.run(spec, tmp_path_factory.mktemp("conveyor"), {**options, "figures": False}, 9.5)
    return load_trace(d / "trace.csv"), load_state(d / "run.json")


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
