"""Claim 2 of the paper, mapped (scenarios/claim2_map.py, docs/scenario.md), and the
paper-geometry variant (examples/specs/paper_geometry.itasc) where it holds in MuJoCo.

Fast: the map's classification, and that the variant spec differs from the reference
only in the geometry the paper leaves open (nothing tuned). Slow: points of the committed
map (docs/claim2_map.csv) recomputed, the map's mechanism (h ends where the pinch point
is level with the shoulder, clipped to the band) against the committed height sweep, and
the variant in MuJoCo with physics on, where the paper's four claims hold.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl.pipeline import check_file
from scenarios import claim2_map as cm

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "specs" / "pinch_grasp.itasc"
VARIANT = ROOT / "examples" / "specs" / "paper_geometry.itasc"
MAP_CSV = ROOT / "docs" / "claim2_map.csv"
HEIGHT_CSV = ROOT / "docs" / "claim2_height.csv"


# ---- the classification ------------------------------------------------------------------


@pytest.mark.parametrize("h,expected", [(-0.1, "lower"), (-0.0951, "lower"), (-0.0949, "inside"),
                                        (0.0, "inside"), (0.0999, "upper"), (0.105, "upper"),
                                        (0.1051, "outside"), (-0.2, "outside"),
                                        (float("nan"), "not reached")])
def test_classify(h, expected):
    assert cm.classify(h) == expected


def test_fig6b_needs_a_start_above_the_band_and_both_limits():
    assert cm.is_fig6b(0.2, "lower", "upper")
    assert not cm.is_fig6b(0.04, "lower", "upper")  # started inside the band
    assert not cm.is_fig6b(0.2, "lower", "inside")
    assert not cm.is_fig6b(0.2, "upper", "upper")


def test_csv_round_trip(tmp_path):
    pts = [cm.MapPoint(0.15, "spec", 0.5, 0.2, 0.34, 0.1001, 0.1, 0.1001, 7e-5, "upper",
                       "upper", False, 4.5, 5.1),
           cm.MapPoint(0.45, "relative", 0.45, 0.2, float("nan"), float("nan"), float("nan"),
                       float("nan"), float("nan"), "no start", "no start", False,
                       float("nan"), float("nan"))]
    back = cm.read_csv(cm.write_csv(pts, tmp_path / "m.csv"))
    assert [p.class_a for p in back] == ["upper", "no start"]
    assert back[0].h_a == pytest.approx(0.1001) and np.isnan(back[1].h_a)
    assert cm.counts(back) == {(0.15, "spec"): {"upper": 1, "fig6b": 0},
                               (0.45, "relative"): {"no start": 1, "fig6b": 0}}


def test_committed_map_covers_the_grid():
    """docs/claim2_map.csv: every (height, pose, x, y) of the grid once."""
    pts = cm.read_csv(MAP_CSV)
    keys = {(p.height, p.pose, p.x, p.y) for p in pts}
    assert len(keys) == len(pts) == len(cm.HEIGHTS) * len(cm.POSES) * len(cm.XS) * len(cm.YS)
    # the reference scene: the spec's start, table level with the base -> the upper limit
    ref = next(p for p in pts if (p.height, p.pose, p.x, p.y) == (0.15, "spec", 0.55, 0.2))
    assert ref.class_a == "upper" and ref.class_b == "upper"


# ---- nothing tuned: the variant is the reference in another geometry --------------------


def _strip(x):
    """A dataclass tree as plain values, without source spans."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _strip(getattr(x, f.name)) for f in dataclasses.fields(x)
                if f.name != "span"}
    if isinstance(x, (list, tuple)):
        return [_strip(v) for v in x]
    return x


def test_paper_geometry_changes_only_the_geometry():
    ref, _ = check_file(REFERENCE)
    var, _ = check_file(VARIANT)
    for part in ("flags", "frames", "chains", "indices", "synergies", "outputs", "aliases",
                 "constraints", "levels", "limit_gain", "phases"):
        assert _strip(getattr(var, part)) == _strip(getattr(ref, part)), part
    assert [(p.name, p.size) for p in var.parameters] == [(p.name, p.size)
                                                          for p in ref.parameters]
    # the joints: limits, velocities and weights the same; only the start differs
    for a, b in zip(ref.joints, var.joints, strict=True):
        sa, sb = _strip(a), _strip(b)
        sa.pop("initial"), sb.pop("initial")
        assert sa == sb
    # the glass: only its (default) pose differs
    (ga,), (gb,) = ref.objects, var.objects
    assert ga.name == gb.name == "glass" and ga.parameter == gb.parameter
    assert ga.position != gb.position and gb.quaternion == ga.quaternion


# ---- the committed map, recomputed -------------------------------------------------------


@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    pytest.importorskip("mujoco")
    return cm.build_controllers(tmp_path_factory.mktemp("claim2"))


@pytest.fixture(scope="module")
def starts(controllers):
    return cm.StartPoses(controllers["with"], ROOT / "specs" / "models" / "pinch_scene.xml")


@pytest.mark.slow
@pytest.mark.parametrize("height,pose,x,y", [(0.15, "spec", 0.55, 0.2),
                                             (0.30, "spec", 0.55, 0.2),
                                             (0.45, "spec", 0.55, 0.2),
                                             (0.45, "relative", 0.45, 0.2)])
def test_map_points_recomputed(controllers, starts, height, pose, x, y):
    """Four points of docs/claim2_map.csv recomputed: the same class and h to 0.1 mm."""
    (row,) = [p for p in cm.read_csv(MAP_CSV) if (p.height, p.pose, p.x, p.y)
              == (height, pose, x, y)]
    # the map's IK started from a neighbour's solution; the spec's start needs none, and
    # the one relative point is the variant spec's start, solved from the spec's posture
    pt = cm.map_point(controllers, x, y, height, starts.start(pose, (x, y, height)),
                      pose=pose)
    assert (pt.class_a, pt.class_b, pt.fig6b) == (row.class_a, row.class_b, row.fig6b)
    assert pt.h_a == pytest.approx(row.h_a, abs=1e-4)
    assert pt.h_b == pytest.approx(row.h_b, abs=1e-4)


@pytest.mark.slow
def test_h_ends_where_the_pinch_point_is_level_with_the_shoulder():
    """The map's mechanism, from the committed height sweep: wherever run A's h ends
    inside the band (after `close`), the pinch point is within 1 cm of the height of
    arm_j2's axis (0.31 m above the base, read from the model by Pinocchio); where that
    height is above or below the band, h ends at the nearer limit."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromMJCF(str(ROOT / "specs" / "models" / "lwr_sdh.xml"))
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    shoulder = data.oMi[model.getJointId("arm_j2")].translation[2]
    assert shoulder == pytest.approx(0.31)
    for p in cm.read_csv(HEIGHT_CSV):
        if not np.isfinite(p.h_a_close):
            continue
        level = shoulder - p.height  # h at which the pinch point is level with the shoulder
        expected = float(np.clip(level, *cm.BAND))
        assert p.h_a_close == pytest.approx(expected, abs=0.01), (p.height, p.h_a_close)


# ---- the variant in MuJoCo ---------------------------------------------------------------


@pytest.fixture(scope="module")
def variant_runs(tmp_path_factory):
    pytest.importorskip("mujoco")
    from itasc_dsl.sim.loop import run_spec
    from scenarios import paper

    out = tmp_path_factory.mktemp("paper_geometry")
    dirs = {}
    for key, (sub, overrides) in paper.RUNS.items():
        dirs[key] = out / sub
        run_spec(VARIANT, dirs[key], overrides=overrides, progress=False, figures=False)
    return paper.evaluate(dirs, paper.spec_facts(VARIANT))


@pytest.mark.slow
def test_paper_geometry_reproduces_fig6b_in_mujoco(variant_runs):
    """Claim 2 with physics on: h starts above the band, run B stops at the upper limit,
    run A goes on to the lower one (measured: +0.200 m -> A -0.0989 m, B +0.1000 m)."""
    res = variant_runs
    (c2,) = [c for c in res["claims"] if c["n"] == 2]
    assert c2["status"] == "PASS", c2["measured"]
    ra, rb = res["runs"]["with"], res["runs"]["without"]
    assert ra["h_start"] > 0.1 and rb["h_start"] > 0.1
    assert ra["h_end"] == pytest.approx(-0.1, abs=0.005)
    assert rb["h_end"] == pytest.approx(0.1, abs=0.005)


@pytest.mark.slow
def test_paper_geometry_other_claims_in_mujoco(variant_runs):
    """The other three claims there too, and the lift (measured: max |r_A - r_B| 0.50 mm,
    m_z 0.439 against 0.339, the ramp within 0.006 rad, the glass lifted 9.9 cm)."""
    res = variant_runs
    status = {c["n"]: c["status"] for c in res["claims"]}
    assert status[1] == "PASS" and status[3] == "PASS" and status[4] == "PASS", res["claims"]
    for r in res["runs"].values():
        assert r["limit_violations"] == 0
        assert r["glass_end"][2] - r["glass_start"][2] > 0.08
