"""Large robots (docs/robots.md, "Limits"): `itascc check` grows linearly with the number
of links, under an address-space limit so that a regression cannot take the machine
down; beyond the documented limit the robot is refused by name. The full table is
benchmarks/robot_scaling.py's."""

from __future__ import annotations

import pytest

from benchmarks.robot_scaling import check, urdf_chain
from itasc_dsl.model.robot import MAX_JOINTS, RobotLoadError, load_robot

LIMIT = 3 * 2**30  # bytes of address space for each check


@pytest.mark.slow
def test_check_grows_linearly_with_the_links(tmp_path):
    small = {k: check(tmp_path, k, 100, LIMIT) for k in ("urdf", "mjcf")}
    large = {k: check(tmp_path, k, 5000, LIMIT) for k in ("urdf", "mjcf")}
    for k in ("urdf", "mjcf"):
        assert small[k]["exit"] == 0 and large[k]["exit"] == 0, large[k]["stderr"]
        # measured: +25 MB and +0.5 s from 100 to 5,000 joints (300 joints were 1.8 GB)
        assert large[k]["max_rss_mb"] - small[k]["max_rss_mb"] < 150
        assert large[k]["seconds"] < small[k]["seconds"] + 6.0


@pytest.mark.slow
def test_beyond_the_joint_limit_the_robot_is_refused(tmp_path):
    path = tmp_path / "huge.urdf"
    path.write_text(urdf_chain(MAX_JOINTS + 1))
    with pytest.raises(RobotLoadError, match=f"more than the limit of {MAX_JOINTS}"):
        load_robot(path)
