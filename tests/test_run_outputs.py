"""What `itascc run` leaves behind (docs/robustness.md, "Runs"): the trace is streamed,
row by row; an interrupted run keeps its rows and says so in run.json; a write that
fails (a full disk) is a clean error with the rows before it intact; a previous run's
files never look current; trace columns are unique; the simulator refuses rates and
durations MuJoCo cannot take; a scene without the controller's joints is named."""

from __future__ import annotations

import errno
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl.errors import SceneError, UsageError
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.runtime import load_controller
from itasc_dsl.sim import trace as trace_mod
from itasc_dsl.sim.loop import simulate
from itasc_dsl.sim.scene import generate_scene
from itasc_dsl.sim.trace import RunOutputError, load_trace, trace_header

ROOT = Path(__file__).resolve().parent.parent
ROVER = ROOT / "examples" / "specs" / "models" / "rover_arm.urdf"
SPEC = """task runs
robot r from "rover_arm.urdf" {
    initial shoulder = 30 deg
}
object target at [0.5, 0.2, 0.6] m
frame goal on target
frame tool on r link tool
chain reach: cartesian goal -> tool (x, y, z, roll, pitch, yaw)
constraint px: reach.x -> 0 m gain 1 1/s
"""


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runs")
    shutil.copy(ROVER, tmp / ROVER.name)
    (tmp / "s.itasc").write_text(SPEC)
    pipe = Pipeline({})
    program = pipe.check_file(tmp / "s.itasc").program
    pipe.compile_program(program, tmp / "build")
    scene = generate_scene(program, tmp / "scene")
    return load_controller(tmp / "build"), scene


class _Stops:
    """The controller, raising KeyboardInterrupt at step `at` (a Ctrl-C mid-run)."""

    def __init__(self, ctl, at: int) -> None:
        self._ctl, self._at, self._n = ctl, at, 0

    def __getattr__(self, name):
        return getattr(self._ctl, name)

    def step(self, q, t, p=None):
        self._n += 1
        if self._n > self._at:
            raise KeyboardInterrupt
        return self._ctl.step(q, t, p)


@pytest.mark.slow
def test_interrupted_run_keeps_its_rows_and_says_so(built, tmp_path):
    ctl, scene = built
    (tmp_path / "trace.csv").write_text("t,phase\n0,old\n")  # a previous run's files
    (tmp_path / "run.json").write_text('{"status": "complete", "steps": 99}')
    (tmp_path / "outputs.png").write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        simulate(_Stops(ctl, 25), scene, tmp_path, duration=1.0, progress=False, settle=0)
    state = json.loads((tmp_path / "run.json").read_text())
    assert state["status"] == "interrupted" and state["steps"] == 25
    assert state["trace_rows"] == 25
    tr = load_trace(tmp_path / "trace.csv")
    assert len(tr.t) == 25 and tr.t[-1] == pytest.approx(0.024)
    assert not (tmp_path / "outputs.png").exists()


@pytest.mark.slow
def test_a_full_disk_is_a_clean_error(built, tmp_path, monkeypatch):
    ctl, scene = built
    real = trace_mod.TraceWriter._write
    calls = {"n": 0}

    def write(self, row):
        calls["n"] += 1
        if calls["n"] > 11:  # the header and 10 rows fit
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, row)

    monkeypatch.setattr(trace_mod.TraceWriter, "_write", write)
    with pytest.raises(RunOutputError, match="No space left on device; the rows before it"):
        simulate(ctl, scene, tmp_path, duration=1.0, progress=False, settle=0)
    state = json.loads((tmp_path / "run.json").read_text())
    assert state["status"] == "failed" and state["trace_rows"] == 10
    assert len(load_trace(tmp_path / "trace.csv").t) == 10


@pytest.mark.slow
def test_the_trace_is_written_as_the_run_goes(built, tmp_path):
    ctl, scene = built
    seen = []

    class _Peek(_Stops):
        def step(self, q, t, p=None):
            if self._n == 30:  # the rows of the first 30 steps are in the file already
                seen.append(len((tmp_path / "trace.csv").read_text().splitlines()) - 1)
            self._n += 1
            return self._ctl.step(q, t, p)

    res = simulate(_Peek(ctl, 0), scene, tmp_path, duration=0.05, progress=False, settle=0)
    assert seen == [30]
    state = json.loads(res.state_path.read_text())
    assert state["status"] == "complete" and state["steps"] == 51


@pytest.mark.slow
@pytest.mark.parametrize("kw, message", [
    ({"rate_hz": 0.0}, "control rate must be in"),
    ({"rate_hz": float("nan")}, "control rate must be in"),
    ({"rate_hz": 5e6}, "control rate must be in"),
    ({"duration": -1.0}, "duration must be a finite time"),
    ({"duration": float("inf")}, "duration must be a finite time"),
    ({"duration": 1e9}, "more than 100000000 control steps"),
])
def test_the_simulator_refuses_what_mujoco_cannot_take(built, tmp_path, kw, message):
    ctl, scene = built
    with pytest.raises(UsageError, match=message):
        simulate(ctl, scene, tmp_path, progress=False, **kw)


@pytest.mark.slow
def test_a_scene_without_the_robot_is_named(built, tmp_path):
    ctl, _ = built
    other = tmp_path / "other.xml"
    other.write_text('<mujoco><worldbody><body name="b"><joint name="shoulder"/>'
                     '<geom size=".1"/></body></worldbody></mujoco>')
    with pytest.raises(SceneError, match=r"lacks 4 of the controller's 5 joint coordinates "
                                         r"\(`arm_yaw`, `elbow`, `wrist`, `finger`\)"):
        simulate(ctl, other, tmp_path / "out", progress=False)


def test_trace_columns_are_unique():
    header, kept = trace_header(["glass.x", "qdot.j1", "q.j1", "status", "c.r"], ["j1"],
                                bodies=["glass"])
    assert len(set(header)) == len(header)
    assert header[:2] == ["t", "phase"]
    assert "glass.x" in header and "body.glass.x" in header  # the output keeps its name
    assert "output.qdot.j1" in header and "output.status" in header
    assert kept == [0, 1, 3, 4]  # q.j1 is the joint column itself


def test_load_trace_refuses_duplicate_columns_and_drops_a_cut_row(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("t,phase,a,a\n0,p,1,2\n")
    with pytest.raises(ValueError, match="columns named twice: a"):
        load_trace(path)
    path.write_text("t,phase,a,status\n0.0,p,1.0,ok\n0.001,p,1.")
    tr = load_trace(path)
    np.testing.assert_array_equal(tr.t, [0.0])


def test_a_urdf_as_scene_is_named(tmp_path):
    """`itascc run --scene robot.urdf` (what a user tried for a URDF robot): exit 1 saying
    to leave --scene out, not an internal error about package:// paths."""
    from cli_helpers import itascc

    shutil.copy(ROVER, tmp_path / ROVER.name)
    (tmp_path / "s.itasc").write_text(SPEC)
    run = itascc("run", str(tmp_path / "s.itasc"), "--scene", str(tmp_path / ROVER.name),
                 "--out", str(tmp_path / "out"), "--no-progress")
    assert run.code == 1, run.err
    assert "is a URDF robot, not a MuJoCo scene: leave out --scene" in run.err
