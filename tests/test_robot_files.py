"""Robot files that are not what they claim (docs/robustness.md, "Robot files"): FIFOs,
devices and huge files as robot files or includes are refused without blocking or
filling the memory; includes are bounded by nesting depth, not by how many siblings
there are; the cache sees edits of included files."""

from __future__ import annotations

import os
import time

import pytest

from itasc_dsl.model.robot import RobotLoadError, load_robot
from itasc_dsl.model.xmlfiles import MAX_FILE_BYTES, MAX_INCLUDE_DEPTH

ARM = ('<mujoco><body name="a{i}" pos="{i} 0 0"><joint name="j{i}" axis="0 0 1"/>'
       '<geom size="0.1"/></body></mujoco>')


def _main(tmp_path, body: str) -> str:
    path = tmp_path / "main.xml"
    path.write_text(f"<mujoco><worldbody>{body}</worldbody></mujoco>")
    return str(path)


def test_fifo_robot_file_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "robot.xml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(RobotLoadError, match="not a regular file .a FIFO."):
        load_robot(fifo)
    assert time.perf_counter() - t0 < 1.0


def test_fifo_and_device_includes_are_refused(tmp_path):
    os.mkfifo(tmp_path / "pipe.xml")
    with pytest.raises(RobotLoadError, match="included file 'pipe.xml'.*a FIFO"):
        load_robot(_main(tmp_path, '<include file="pipe.xml"/>'))
    with pytest.raises(RobotLoadError, match="included file '/dev/zero'.*a device"):
        load_robot(_main(tmp_path, '<include file="/dev/zero"/>'))


def test_huge_files_are_refused_by_size(tmp_path):
    big = tmp_path / "big.xml"
    with open(big, "wb") as fh:  # sparse: takes no disk space
        fh.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(RobotLoadError, match="more than the limit"):
        load_robot(big)
    with pytest.raises(RobotLoadError, match="included file 'big.xml'.*more than the limit"):
        load_robot(_main(tmp_path, '<include file="big.xml"/>'))


def test_many_sibling_includes_load(tmp_path):
    """21 sibling includes are not 21 levels of nesting (MuJoCo loads them)."""
    for i in range(25):
        (tmp_path / f"arm{i}.xml").write_text(ARM.format(i=i))
    r = load_robot(_main(tmp_path, "".join(f'<include file="arm{i}.xml"/>' for i in range(25))))
    assert r.joint_names == tuple(f"j{i}" for i in range(25))


def test_include_cycle_and_depth_are_named(tmp_path):
    (tmp_path / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "b.xml").write_text('<mujoco><include file="a.xml"/></mujoco>')
    with pytest.raises(RobotLoadError, match="<include> cycle: .*a.xml -> .*b.xml -> .*a.xml"):
        load_robot(_main(tmp_path, '<include file="a.xml"/>'))
    n = MAX_INCLUDE_DEPTH + 1
    for i in range(n):
        (tmp_path / f"d{i}.xml").write_text(f'<mujoco><include file="d{i + 1}.xml"/></mujoco>')
    (tmp_path / f"d{n}.xml").write_text(ARM.format(i=0))
    with pytest.raises(RobotLoadError, match=f"nested more than {MAX_INCLUDE_DEPTH} levels"):
        load_robot(_main(tmp_path, '<include file="d0.xml"/>'))
    (tmp_path / f"d{n - 2}.xml").write_text(ARM.format(i=0))  # 20 levels: fine
    assert load_robot(_main(tmp_path, '<include file="d0.xml"/>')).joint_names == ("j0",)


def test_cache_sees_edits_of_included_files(tmp_path):
    inc = tmp_path / "arm.xml"
    inc.write_text(ARM.format(i=1))
    main = _main(tmp_path, '<include file="arm.xml"/>')
    assert load_robot(main).joint_names == ("j1",)
    inc.write_text(ARM.format(i=22))  # the size changes even when mtime does not
    assert load_robot(main).joint_names == ("j22",)


def test_deep_mjcf_nesting_loads(tmp_path):
    n = 1500
    body = "".join(f'<body name="b{i}" pos="0 0 0.01"><joint name="j{i}"/><geom size="0.01"/>'
                   for i in range(n)) + "</body>" * n
    r = load_robot(_main(tmp_path, body))
    assert r.nq == n and r.joints[-1].parent == n - 2
