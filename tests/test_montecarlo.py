"""The Monte Carlo study on the sweep (tests/montecarlo.yaml, tests/montecarlo.py), without
simulating.

The long runs are not part of the suite. Checked here: the sweep's scene copy puts the
glass where the run says (MuJoCo's own body pose and free-joint state, independent of the
XML editing that writes it); the description draws the very poses of the four studies in
docs/montecarlo_results.csv (written by the harness the sweep replaced), on the table as
MuJoCo places its geoms; and a failed run gets the cause its numbers imply.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from montecarlo import LIFT_M, NOMINAL, SCENE, failure_cause

from itasc_dsl.tools.sweep.description import expand as expand_runs
from itasc_dsl.tools.sweep.description import load_description, merge, parse_cli_law
from itasc_dsl.tools.sweep.scene import edited_scene

ROOT = Path(__file__).resolve().parent.parent
DESCRIPTION = ROOT / "tests" / "montecarlo.yaml"
# the four studies of docs/robustness.md: label in the CSV, seed, runs, half-widths (m)
STUDIES = [("box_0.10x0.10", 1, 200, 0.10, 0.10), ("box_0.25x0.25", 2, 100, 0.25, 0.25),
           ("box_0.40x0.35", 3, 60, 0.40, 0.35), ("box_0.45x0.40", 4, 100, 0.45, 0.40)]


def _table(mujoco):
    """Table top centre, half-sizes and the glass radius, from MuJoCo's compiled scene."""
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    top = model.geom("table_top").id
    return (data.geom_xpos[top][:2], model.geom_size[top][:2],
            model.geom_size[model.geom("glass_geom").id][0])


def _draws(seed: int, runs: int, dx: float, dy: float) -> np.ndarray:
    """(runs, 3) x, y, yaw of a study, drawn as `itascc sweep` draws them."""
    from itasc_dsl.sim.placement import scene_facts

    desc = load_description(DESCRIPTION)
    desc = merge(desc, seed=seed, runs=runs, variables=[
        _var(f"pose.glass.x={NOMINAL[0]}+uniform({-dx},{dx})"),
        _var(f"pose.glass.y={NOMINAL[1]}+uniform({-dy},{dy})")])
    facts = scene_facts(SCENE, bodies=["glass"], boxes=["table_top"])
    top, radius = facts.boxes["table_top"], facts.bodies["glass"].footprint_m

    def on_table(values):
        return top.holds(values["pose.glass.x"], values["pose.glass.y"], radius)

    runs_ = expand_runs(desc, on_table)
    return np.array([[dict(r.values)[f"pose.glass.{c}"] for c in ("x", "y", "yaw")]
                     for r in runs_])


def _var(text: str):
    from itasc_dsl.tools.sweep.description import Variable

    name, law = parse_cli_law(text)
    return Variable(name, law)


@pytest.mark.parametrize("pose", [(0.62, 0.13, 0.15, 2.5), (0.48, 0.29, 0.15, -1.0)])
def test_scene_copy_moves_the_glass(tmp_path, pose):
    mujoco = pytest.importorskip("mujoco")
    x, y, z, yaw = pose
    for f in SCENE.parent.glob("*.xml"):  # the copy sits beside the files it includes
        (tmp_path / f.name).write_bytes(f.read_bytes())
    path = edited_scene(tmp_path / SCENE.name, tmp_path / "moved.xml",
                        {"glass": {"x": x, "y": y, "z": z, "yaw": yaw}}, {})
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body("glass").id
    np.testing.assert_allclose(data.xpos[body], [x, y, z], atol=1e-12)
    quat = data.xquat[body]  # w x y z, a rotation about the world z axis by yaw
    np.testing.assert_allclose(abs(quat @ [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]), 1,
                               atol=1e-12)
    jnt = model.joint("glass_free")
    np.testing.assert_allclose(data.qpos[jnt.qposadr[0]:jnt.qposadr[0] + 3], [x, y, z],
                               atol=1e-12)


def test_the_sweep_draws_the_studies_poses():
    """Every pose of the four studies (460 runs), as the old harness drew and recorded them
    (6 significant digits), from the description, the seed and the placement rule."""
    pytest.importorskip("mujoco")
    with open(ROOT / "docs" / "montecarlo_results.csv", newline="", encoding="utf-8") as f:
        recorded = list(csv.DictReader(f))
    for label, seed, runs, dx, dy in STUDIES:
        old = np.array([[float(r["x"]), float(r["y"]), float(r["yaw_deg"])]
                        for r in recorded if r["run"] == label])
        assert len(old) == runs
        new = _draws(seed, runs, dx, dy)
        new[:, 2] = np.degrees(new[:, 2])
        np.testing.assert_allclose(new, old, rtol=5e-6, atol=1e-6)


def test_draws_keep_the_glass_on_the_table():
    """A box wider than the table: every pose's glass footprint (its geom's radius) lies on
    the table top as MuJoCo places it (the geoms' world poses and sizes), and inside the
    box; the box is filled up to the table's edges, not only its middle."""
    mujoco = pytest.importorskip("mujoco")
    centre, half, radius = _table(mujoco)
    poses = _draws(5, 300, 0.9, 0.9)
    assert len(poses) == 300
    assert np.all(np.abs(poses[:, 0] - centre[0]) + radius <= half[0] + 1e-12)
    assert np.all(np.abs(poses[:, 1] - centre[1]) + radius <= half[1] + 1e-12)
    assert np.all(np.abs(poses[:, :2] - NOMINAL[:2]) <= 0.9)
    assert np.all(np.abs(poses[:, 2]) <= math.pi)
    assert poses[:, 1].max() > centre[1] + half[1] - radius - 0.05


def _run(**kw):
    r = {"success": False, "final_phase": "lift", "glass_min_z_m": NOMINAL[2] - 1e-4,
         "glass_moved_m": 1e-3, "lift_max_m": 0.0995, "lift_end_m": 0.0994}
    r.update(kw)
    return r


@pytest.mark.parametrize("kw, cause", [
    ({"success": True}, None),
    ({"glass_min_z_m": 0.05}, "glass tipped over before the lift"),
    ({"glass_moved_m": 0.05}, "glass pushed > 2 cm before the lift"),
    ({"final_phase": "close", "lift_max_m": None}, "lift not reached (stopped in close)"),
    ({"lift_max_m": LIFT_M / 2}, "glass not lifted (slipped from the grip)"),
    ({"lift_end_m": 0.01}, "glass dropped during the lift"),
    ({}, "hand off the glass axis at the end"),
    ({"outcome": "crash", "reason": "the worker process died (SIGSEGV)"},
     "crash: the worker process died (SIGSEGV)"),
])
def test_failure_cause(kw, cause):
    assert failure_cause(_run(**kw)) == cause
