"""reach.py: the ball that holds every position a robot frame reaches, against MuJoCo.

For random kinematic trees (hinges, slides, fixed bodies, several roots) and the LWR +
SDH model, MuJoCo's forward kinematics at random configurations never puts a site outside
the ball; on the LWR the ball is tight (the sampled maximum is within 1 % of its radius).
The checker's warning built on it is tested in test_infeasible.py (the warning corpus).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from randomtrees import mujoco_qpos, random_tree, to_mjcf

from itasc_dsl.front import ir, reach
from itasc_dsl.model.robot import load_robot

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


def _robot(base_position=(0.0, 0.0, 0.0), base_quaternion=(1.0, 0.0, 0.0, 0.0)):
    return ir.Robot("r", "model.xml", (), (), base_position, base_quaternion, None)


def _site_frame(name, offset=(0.0, 0.0, 0.0)):
    return ir.Frame(f"f_{name}", "robot", "r", "site", name, offset, (1.0, 0.0, 0.0, 0.0),
                    None)


def _sampled_distances(mjcf_path, model, balls, n, rng, base_R, base_t, offsets):
    """Largest |site position - centre| over n random configurations (MuJoCo), per site."""
    m = mujoco.MjModel.from_xml_path(str(mjcf_path))
    d = mujoco.MjData(m)
    names = model.joint_names
    lo = np.array([j.lower if math.isfinite(j.lower) else -math.pi for j in model.joints])
    hi = np.array([j.upper if math.isfinite(j.upper) else math.pi for j in model.joints])
    worst = {s: 0.0 for s in balls}
    for _ in range(n):
        q = rng.uniform(lo, hi)
        d.qpos[:] = mujoco_qpos(m, names, q)
        mujoco.mj_kinematics(m, d)
        for s, ball in balls.items():
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
            p_site = d.site_xpos[sid] + d.site_xmat[sid].reshape(3, 3) @ np.array(offsets[s])
            p = base_R @ p_site + base_t
            worst[s] = max(worst[s], float(np.linalg.norm(p - np.array(ball.centre))))
    return worst


@pytest.mark.parametrize("seed", range(12))
def test_random_trees_stay_inside_the_ball(seed, tmp_path):
    tree = random_tree(seed, max_joints=8, roots=1 + seed % 2)
    path = tmp_path / "tree.xml"
    path.write_text(to_mjcf(tree))
    model = load_robot(path, name="r")
    rng = np.random.default_rng(seed)
    base_t = rng.normal(0.0, 0.5, 3)
    base_q = rng.normal(size=4)
    base_q /= np.linalg.norm(base_q)
    robot = _robot(tuple(base_t), tuple(base_q))
    base_R = np.array(reach.rotation(base_q))
    offsets = {s: tuple(rng.normal(0.0, 0.1, 3)) for s in model.site_names}
    balls = {s: reach.robot_frame_reach(robot, model, _site_frame(s, offsets[s]))
             for s in model.site_names}
    finite = {s: b for s, b in balls.items() if math.isfinite(b.radius)}
    worst = _sampled_distances(path, model, finite, 300, rng, base_R, base_t, offsets)
    for s, ball in finite.items():
        assert worst[s] <= ball.radius + 1e-9, (s, worst[s], ball.radius)


def test_lwr_ball_is_tight():
    model = load_robot(MODEL, name="r")
    robot = _robot()
    balls = {s: reach.robot_frame_reach(robot, model, _site_frame(s))
             for s in ("pinch", "flange")}
    worst = _sampled_distances(MODEL, model, balls, 3000, np.random.default_rng(1),
                               np.eye(3), np.zeros(3), {s: (0.0, 0.0, 0.0) for s in balls})
    for s, ball in balls.items():
        assert 0.99 * ball.radius <= worst[s] <= ball.radius + 1e-9, (s, worst[s], ball)


def test_unknown_part_has_no_ball():
    model = load_robot(MODEL, name="r")
    assert reach.robot_frame_reach(_robot(), model, _site_frame("nowhere")) is None


SLIDER = """<mujoco model="slider">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base">
      <body name="l1" pos="0 0 0.1">
        <joint name="j1" type="hinge" axis="0 0 1" range="-3 3"/>
        <body name="l2" pos="0.1 0 0">
          <joint name="s1" type="slide" axis="1 0 0" range="0 0.1"/>
          <site name="tip" pos="0.05 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("target, warned", [(0.5, False), (0.7, True)])
def test_the_specs_limits_widen_a_slide(tmp_path, target, warned):
    """The model lets the slide travel 0.1 m, the spec's `limits` block 0.5 m (and the
    controller enforces the spec's): the reach is 0.1 + 0.5 + 0.05 = 0.65 m, so a target
    at x = 0.5 m is reachable (no warning), one at 0.7 m is not."""
    from itasc_dsl.pipeline import check_file

    (tmp_path / "model.xml").write_text(SLIDER)
    spec = tmp_path / "slide.itasc"
    spec.write_text(f"""task slide
robot r from "model.xml"
frame tool on r site tip
chain reach: cartesian world -> tool
constraint px: reach.x -> {target} m
limits {{
    position s1 in [0, 0.5] m
}}
""")
    _program, warnings = check_file(spec)
    texts = [w.message for w in warnings if "reach of" in w.message]
    assert bool(texts) == warned, texts
    if warned:
        assert "within 0.65 m" in texts[0]
