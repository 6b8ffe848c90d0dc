"""`itascc sweep` (itasc_dsl/tools/sweep): descriptions, draws, expressions, the results
file, and (slow lane) whole sweeps: errors, time-outs and crashes recorded as rows, the
same rows on the local pool and on Ray, a resume after a kill.

Oracles: Newcombe's published Wilson intervals; numpy computing the metrics directly;
MuJoCo's own Euler-to-quaternion conversion and compiled scene; the local backend's rows
for Ray's and for a resumed sweep's.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl.cli import main
from itasc_dsl.errors import UsageError
from itasc_dsl.tools.sweep.description import (
    Description,
    Law,
    Variable,
    expand,
    load_description,
    parse_cli_law,
    run_seed,
)
from itasc_dsl.tools.sweep.expr import RunData, compile_expression, evaluate, holds, worst_side
from itasc_dsl.tools.sweep.store import open_results, read_rows
from itasc_dsl.tools.sweep.summary import wilson

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "pinch_grasp.itasc"


# ---- fast lane -------------------------------------------------------------------------


@pytest.mark.parametrize("k, n, lo, hi", [  # Newcombe (1998), Stat. Med. 17, Table II
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718)])
def test_wilson_interval_is_newcombes(k, n, lo, hi):
    a, b = wilson(k, n)
    assert a == pytest.approx(lo, abs=6e-5) and b == pytest.approx(hi, abs=6e-5)


def test_wilson_interval_holds_the_proportion():
    """[lo, hi] contains k/n for every k and n, also where rounding would put the upper
    end of 1 just below it (found by the 200-pose sweep's figure: 20 successes in 20)."""
    for n in range(1, 300):
        for k in (0, 1, n // 2, n - 1, n):
            lo, hi = wilson(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0
        assert wilson(n, n)[1] == 1.0 and wilson(0, n)[0] == 0.0


def _desc(*variables, **kw) -> Description:
    return Description(variables=tuple(Variable(*parse_cli_law(v)) for v in variables), **kw)


def test_runs_are_the_grid_times_the_draws_with_common_random_numbers():
    d = _desc("set.manipulability=on,off", "pose.glass.x=0.4:0.6:3",
              "pose.glass.yaw=uniform(-180deg,180deg)", runs=4, seed=7)
    runs = expand(d)
    assert len(runs) == 2 * 3 * 4 and [r.index for r in runs] == list(range(24))
    vals = [dict(r.values) for r in runs]
    # the last list varies fastest, the draws fastest of all
    assert [v["pose.glass.x"] for v in vals[:12:4]] == pytest.approx([0.4, 0.5, 0.6])
    assert [v["set.manipulability"] for v in vals[::12]] == ["on", "off"]
    # every grid point gets the same draws, drawn from default_rng(seed) in order
    draws = np.random.default_rng(7).uniform(-math.pi, math.pi, 4)
    for g in range(6):
        assert [v["pose.glass.yaw"] for v in vals[4 * g: 4 * g + 4]] == list(draws)
    assert {r.overrides for r in runs} == {(("manipulability", "on"),),
                                           (("manipulability", "off"),)}
    # a run's seed depends on the sweep's seed and its index only
    assert [r.seed for r in runs] == [run_seed(7, i) for i in range(24)]
    assert [r.seed for r in expand(_desc("pose.glass.x=0.1,0.2", seed=7))] == \
        [run_seed(7, 0), run_seed(7, 1)]
    assert len({r.seed for r in runs}) == 24


def test_draws_redrawn_by_the_placement_rule_keep_the_stream():
    """A refused draw is drawn again, all its values together, from the same stream."""
    d = _desc("pose.b.x=uniform(0,1)", "pose.b.y=normal(0,1)", runs=5, seed=3)
    got = [dict(r.values) for r in expand(d, lambda v: v["pose.b.x"] < 0.5)]
    rng, want = np.random.default_rng(3), []
    while len(want) < 5:
        x, y = rng.uniform(0, 1), rng.normal(0, 1)
        if x < 0.5:
            want.append((x, y))
    assert [(v["pose.b.x"], v["pose.b.y"]) for v in got] == want


@pytest.mark.parametrize("text, law", [
    ("param.k=1:2:3", Law("choices", (1.0, 1.5, 2.0))),
    ("pose.g.yaw=0deg,90deg", Law("choices", (0.0, math.pi / 2))),
    ("pose.g.x=0.55+uniform(-0.1,0.1)", Law("uniform", (), -0.1, 0.1, 0.55)),
    ("pose.g.z=normal(15cm,5mm)", Law("normal", (), 0.15, 0.005, None)),
    ("set.k_wrist=2 1/s", Law("fixed", ("2 1/s",))),
    ("scene.glass_geom.friction=1 0.02 0.001,0.5 0.02 0.001",
     Law("choices", ("1 0.02 0.001", "0.5 0.02 0.001"))),
])
def test_command_line_ranges(text, law):
    name, got = parse_cli_law(text)
    assert name == text.split("=")[0]
    assert got.kind == law.kind and got.around == law.around
    assert got.values == pytest.approx(law.values) if law.kind != "fixed" or \
        not isinstance(law.values[0], str) else got.values == law.values
    assert (got.a, got.b) == pytest.approx((law.a, law.b))


@pytest.mark.parametrize("text, message, line", [
    ("seed: 1\nruns: 5\nvray:\n  pose.g.x: 1\n", "unknown key `vray`; did you mean `vary`?", 3),
    ("vary:\n  pose.g.x: {uniform: [1, 0]}\n", "uniform needs low < high", 2),
    ("vary:\n  pose.g.x: {uniform: [0, 1 parsec]}\n", "unknown unit `parsec`", 2),
    ("vary:\n  pose.g.w: 1\n", "COORD one of x, y, z, roll, pitch, yaw", 2),
    ("vary:\n  weight: 1\n", "SECTION one of pose, param, set, scene", 2),
    ("vary:\n  pose.g.x: {grid: [0, 1]}\n", "a grid needs `n`", 2),
    ("vary:\n  pose.g.x: [1, 2\n", "not valid YAML", 3),
    ("runs: 0\n", "`runs` must be a whole number >= 1", 1),
])
def test_description_mistakes_are_located(tmp_path, text, message, line):
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UsageError) as e:
        load_description(path)
    assert message in e.value.message
    assert e.value.span is not None and e.value.span.line == line
    assert e.value.span.file == str(path)


def test_the_key_on_reads_as_written(tmp_path):
    """YAML 1.1 reads `on` as true; the description's keys are taken as text."""
    path = tmp_path / "d.yaml"
    path.write_text("on: {glass: table_top}\nset: {manipulability: off}\n", encoding="utf-8")
    d = load_description(path)
    assert d.on == (("glass", "table_top"),)
    assert d.variable("set.manipulability").law.values == ("off",)


def _run_data() -> RunData:
    t = np.arange(8) * 0.5
    phase = np.array(["approach"] * 3 + ["close"] * 2 + ["lift"] * 3, dtype=object)
    z = np.array([0.15, 0.15, 0.149, 0.15, 0.15, 0.16, 0.2, 0.25])
    r = np.array([0.2, 0.1, -0.01, 0.0, 0.0, 0.003, -0.004, 0.005])
    status = np.array(["relaxed"] * 5 + ["ok", "relaxed", "ok"], dtype=object)
    return RunData({"t": t, "glass.z": z, "grasp.r": r}, phase, status,
                   ["approach", "close", "hold", "lift"],
                   {"final_phase": "lift", "steps": 8, "pose.glass.x": 0.5})


@pytest.mark.parametrize("text, want", [
    ("max(glass.z[lift] - first(glass.z[lift]))", 0.25 - 0.16),
    ("last(glass.z) - first(glass.z[lift])", 0.25 - 0.16),
    ("abs(last(grasp.r[approach]))", 0.01),
    ("min(glass.z[~lift])", 0.149),
    ("mean(grasp.r[approach | close])", np.mean([0.2, 0.1, -0.01, 0.0, 0.0])),
    ("max(hypot(grasp.r, glass.z - 0.15))", np.max(np.hypot(
        [0.2, 0.1, -0.01, 0.0, 0.0, 0.003, -0.004, 0.005],
        np.array([0.15, 0.15, 0.149, 0.15, 0.15, 0.16, 0.2, 0.25]) - 0.15))),
    ("count(status[lift] == 'ok')", 2.0),
    ("start(close)", 1.5),
    ("start(hold)", math.nan),
    ("first(glass.z[hold])", math.nan),
    ("sum(grasp.r[hold])", 0.0),
    ("pose.glass.x * 2 + steps", 9.0),
])
def test_metrics_against_numpy(text, want):
    got = evaluate(compile_expression(text, "metric"), _run_data())
    if math.isnan(want):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("text, want", [
    ("reached(lift) and final_phase == 'lift'", True), ("reached(hold)", False),
    ("first(glass.z[hold]) < 1", False),  # NaN: does not hold
    ("not first(glass.z[hold]) >= 1", True), ("0.1 < last(glass.z) <= 0.25", True),
    ("all(glass.z[lift] > 0.15) or steps > 100", True),
])
def test_conditions(text, want):
    assert holds(compile_expression(text, "success"), _run_data()) is want


@pytest.mark.parametrize("text, message", [
    ("__import__('os')", "unknown function `__import__`"),
    ("glass.z.__class__", "no column, summary number or metric `glass.z.__class__`"),
    ("max(glass.zz)", "did you mean `glass.z`?"),
    ("glass.z[lfit]", "no phase `lfit`; did you mean `lift`?"),
    ("glass.z[0]", "is not a phase"),
    ("lambda: 1", "is not allowed"),
    ("maxx(glass.z)", "did you mean `max`?"),
    ("glass.z +", "cannot read"),
])
def test_expression_mistakes(text, message):
    with pytest.raises(UsageError) as e:
        evaluate(compile_expression(text, "metric `m`"), _run_data())
    assert message in e.value.message and e.value.message.startswith("metric `m`")


def test_worst_side_from_the_conditions():
    conds = [compile_expression(c, "s") for c in ("lift_max_m >= 0.08", "r_end_m < 0.02",
                                                  "0.1 > glass_z", "reached(lift)")]
    assert worst_side(conds) == {"lift_max_m": "low", "r_end_m": "high", "glass_z": "high"}


def test_results_file_resumes_and_refuses_another_sweep(tmp_path):
    path = tmp_path / "results.csv"
    header = ["run", "key", "outcome", "reason", "x", "wall_s"]
    keys = {0: "k0", 1: "k1", 2: "k2"}
    store, done = open_results(path, header, keys)
    assert done == {}
    with store:
        store.append({"run": 0, "key": "k0", "outcome": "success", "x": 0.1 + 0.2,
                      "wall_s": 1.0})
        store.append({"run": 2, "key": "k2", "outcome": "crash", "reason": "died", "x": None,
                      "wall_s": 2.0})
    with open(path, "a", encoding="utf-8") as f:
        f.write("1,k1,succ")  # a row cut short by a kill
    store, done = open_results(path, header, keys)
    store.close()
    assert sorted(done) == [0, 2] and done[0]["x"] == repr(0.1 + 0.2) and done[2]["x"] == ""
    assert path.read_text(encoding="utf-8").endswith("died,,2.0\n")  # the cut line is gone
    with pytest.raises(UsageError, match="run 2 was recorded with other inputs"):
        open_results(path, header, {0: "k0", 1: "k1", 2: "changed"})
    with pytest.raises(UsageError, match="another sweep"):
        open_results(path, header[:-1] + ["y", "wall_s"], keys)
    store, done = open_results(path, header, keys, fresh=True)
    store.close()
    assert done == {} and read_rows(path) == (header, [])


def test_quaternion_of_roll_pitch_yaw_is_mujocos():
    mujoco = pytest.importorskip("mujoco")
    from itasc_dsl.tools.sweep.scene import quat_from_rpy

    rng = np.random.default_rng(0)
    for rpy in rng.uniform(-math.pi, math.pi, (20, 3)):
        want = np.zeros(4)
        mujoco.mju_euler2Quat(want, rpy, "XYZ")  # extrinsic x, then y, then z
        np.testing.assert_allclose(quat_from_rpy(*rpy), want, atol=1e-15)


@pytest.mark.parametrize("scene, files", [
    ("specs/models/pinch_scene.xml", ["lwr_sdh.xml", "pinch_scene.xml"]),
    # its robot is included from another folder (../../../specs/models/lwr_sdh.xml)
    ("examples/specs/models/conveyor_scene.xml",
     ["examples/specs/models/conveyor_scene.xml", "specs/models/lwr_sdh.xml"])])
def test_scene_bundle_loads_elsewhere(tmp_path, scene, files):
    """The shipped files of a scene (the scene, the files it includes and their assets,
    in their places relative to each other) are a scene MuJoCo loads in another folder,
    with every body and geom of the original."""
    mujoco = pytest.importorskip("mujoco")
    from itasc_dsl.tools.sweep.scene import bundle_scene, write_bundle

    bundle = bundle_scene(ROOT / scene)
    assert sorted(n for n, _ in bundle.files) == files
    a = mujoco.MjModel.from_xml_path(str(ROOT / scene))
    b = mujoco.MjModel.from_xml_path(str(write_bundle(bundle, tmp_path)))
    assert (a.nbody, a.ngeom, a.njnt, a.nu) == (b.nbody, b.ngeom, b.njnt, b.nu)
    np.testing.assert_array_equal(a.geom_size, b.geom_size)


def test_a_runs_parameter_vector():
    """Scalar parameters and pose entries over the spec's defaults; in a kinematic run the
    posed object's pose parameter (its orientation from roll, pitch, yaw)."""
    from itasc_dsl.tools.sweep.description import RunInput
    from itasc_dsl.tools.sweep.runner import RunSettings, _parameters

    man = {"parameter_defaults": [2.0, 0.55, 0.2, 0.15, 1.0, 0.0, 0.0, 0.0],
           "parameter_names": ["k", "glass.x", "glass.y", "glass.z", "glass.qw", "glass.qx",
                               "glass.qy", "glass.qz"],
           "parameters": [{"name": "k", "start": 0, "length": 1},
                          {"name": "glass.pose", "start": 1, "length": 7}]}
    run = RunInput(0, (("param.k", 3.0), ("pose.glass.y", 0.3), ("pose.glass.yaw", 1.0)),
                   0, ())
    kin = RunSettings("kinematic", None, 1000.0, 10.0, (), (), "", {},
                      {"glass": "glass.pose"})
    p = _parameters(man, run, kin)
    np.testing.assert_array_equal(p[:4], [3.0, 0.55, 0.3, 0.15])
    np.testing.assert_allclose(p[4:], [math.cos(0.5), 0, 0, math.sin(0.5)], atol=1e-16)
    physics = RunSettings("physics", None, 1000.0, 10.0, (), (), "", {"glass.pose": "glass"},
                          {"glass": "glass.pose"})  # the scene moves the glass: p keeps it
    np.testing.assert_array_equal(_parameters(man, run, physics),
                                  [3.0, 0.55, 0.2, 0.15, 1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="no scalar parameter or entry `glass.pose`"):
        _parameters(man, RunInput(0, (("param.glass.pose", 1.0),), 0, ()), kin)


def test_an_address_nobody_answers_is_a_usage_error():
    import socket

    from itasc_dsl.tools.sweep.ray_backend import check_address

    with socket.socket() as sock:  # a port that was free a moment ago: nothing listens
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}"):
        with pytest.raises(UsageError, match="no Ray cluster answers there"):
            check_address(address, timeout=2.0)
    check_address("auto")  # Ray finds that one itself


def test_ray_missing_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    rc = main(["sweep", str(SPEC), "--backend", "ray", "--vary", "pose.glass.x=0.5,0.6"])
    err = capsys.readouterr().err
    assert rc == 1 and "--backend ray needs Ray, which is not installed" in err
    assert "itasc-dsl[cluster]" in err and "Traceback" not in err


# ---- slow lane: whole sweeps -------------------------------------------------------------


@pytest.fixture(scope="module")
def build_root(tmp_path_factory):
    """One build folder for the module's sweeps (a build is reused when its code is)."""
    return tmp_path_factory.mktemp("sweep_builds")


def _rows(path: Path) -> dict[int, dict]:
    """The last row of each run, without the wall-time column."""
    with open(path, newline="", encoding="utf-8") as f:
        return {int(r["run"]): {k: v for k, v in r.items() if k != "wall_s"}
                for r in csv.DictReader(f)}


@pytest.mark.slow
def test_errors_timeouts_and_crashes_are_rows(tmp_path, build_root):
    """Four short physics runs: an ordinary one, one whose worker segfaults, one whose
    physics timestep makes it overrun the time limit, one whose scene MuJoCo rejects.
    Each is a row with its outcome and reason, and the sweep finishes; a rerun with
    `--redo crash` does run 1 again, and only it."""
    import sweep_faults

    from itasc_dsl.tools.sweep import plan_sweep, run_sweep

    desc = Description(variables=(Variable("scene.option.timestep", Law(
        "choices", ("0.002", "0.002", "1e-7", "bogus"))),), simulation="physics",
        duration=0.2, timeout_s=2.0, success=("steps > 0",))
    plan = plan_sweep(SPEC, desc, build_root)
    report = run_sweep(plan, tmp_path, jobs=2, progress=False, figures=False,
                       target=sweep_faults.segfault_on_run_1)
    rows = _rows(tmp_path / "results.csv")
    assert report.ran == 4 and sorted(rows) == [0, 1, 2, 3]
    assert [rows[i]["outcome"] for i in range(4)] == ["success", "crash", "timeout", "error"]
    assert rows[0]["steps"] == "201" and rows[0]["final_phase"] == "approach"
    assert rows[1]["reason"] == "the worker process died (SIGSEGV)"
    assert rows[2]["reason"] == "the run exceeded its time limit of 2 s"
    assert rows[3]["reason"].startswith("SceneError: MuJoCo cannot load scene")
    assert report.summary["outcomes"] == {"crash": 1, "error": 1, "success": 1, "timeout": 1}
    again = run_sweep(plan, tmp_path, jobs=2, progress=False, figures=False, redo=["crash"])
    assert again.resumed == 3 and again.ran == 1
    redone = _rows(tmp_path / "results.csv")
    assert redone[1] == {**rows[0], "run": "1", "key": redone[1]["key"],
                         "seed": redone[1]["seed"]}
    assert all(redone[i] == rows[i] for i in (0, 2, 3))


KINEMATIC = """\
simulation: kinematic
duration: 10 s
seed: 5
vary:
  set.manipulability: [on, off]
  pose.glass.y: [0.15, 0.25]
  pose.glass.x: {around: 0.55, uniform: [-0.05, 0.05]}
metrics:
  r_end: abs(last(grasp.r))
  iz_end: last(i_z)
success:
  - reached(close)
  - r_end < 0.001
"""


@pytest.fixture(scope="module")
def kinematic_local(tmp_path_factory, build_root):
    """A small kinematic sweep (two compile groups x two glass heights x one draw) on the
    local pool: its description file and its rows."""
    from itasc_dsl.tools.sweep import plan_sweep, run_sweep

    folder = tmp_path_factory.mktemp("kinematic_local")
    path = folder / "kinematic.yaml"
    path.write_text(KINEMATIC, encoding="utf-8")
    plan = plan_sweep(SPEC, load_description(path), build_root)
    assert len(plan.builds) == 2  # one build per --set group, shared by its runs
    report = run_sweep(plan, folder / "out", jobs=2, progress=False, figures=True)
    assert report.ran == 4 and report.summary["successes"] == 4
    assert (folder / "out" / "success_pose_glass_y.png").is_file()
    return path, _rows(folder / "out" / "results.csv")


@pytest.mark.slow
def test_kinematic_sweep_rows(kinematic_local):
    """The rows are the runs the description asks for, and the set value took effect:
    the manipulability level (priority 2, `i_z -> 0`) lowers the index, and without it
    the index ends higher; r converges either way."""
    _, rows = kinematic_local
    assert [rows[i]["set.manipulability"] for i in range(4)] == ["on", "on", "off", "off"]
    assert [float(rows[i]["pose.glass.y"]) for i in range(4)] == [0.15, 0.25, 0.15, 0.25]
    assert len({rows[i]["pose.glass.x"] for i in range(4)}) == 1  # one draw, shared
    assert all(rows[i]["final_phase"] == "close" and rows[i]["steps"] == "10001"
               for i in range(4))
    for on, off in ((0, 2), (1, 3)):
        assert float(rows[on]["iz_end"]) < 0.95 * float(rows[off]["iz_end"])


@pytest.mark.slow
def test_the_same_rows_on_ray(kinematic_local, tmp_path, build_root):
    """The same sweep on a local Ray (2 CPUs): the same rows, wall time aside."""
    pytest.importorskip("ray")
    from itasc_dsl.tools.sweep import plan_sweep, run_sweep

    path, rows = kinematic_local
    plan = plan_sweep(SPEC, load_description(path), build_root)
    report = run_sweep(plan, tmp_path, backend="ray", jobs=2, progress=False, figures=False)
    assert report.ran == 4
    assert _rows(tmp_path / "results.csv") == rows


@pytest.mark.slow
def test_resume_after_a_kill(kinematic_local, tmp_path, build_root):
    """`itascc sweep` killed (SIGKILL, the whole process group) after its first row;
    rerunning the same command does the other runs only, and the rows are those of an
    uninterrupted sweep."""
    path, rows = kinematic_local
    out = tmp_path / "out"
    cmd = [str(Path(sys.executable).with_name("itascc")), "sweep", str(SPEC), "-d", str(path),
           "--jobs", "1", "--out", str(out), "--build-dir", str(build_root), "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if results.is_file() and len(read_rows(results)[1]) >= 1:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(30)
    proc.stderr.close()
    before = len(read_rows(results)[1])
    assert 1 <= before < 4, f"the kill came too late ({before} rows)"
    with open(results, "a", encoding="utf-8") as f:
        f.write("3,0123")  # as if the kill had cut a row in the middle
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"resuming: {before} of 4 runs already in" in again.stderr
    assert f"({before} resumed, {4 - before} run now" in again.stderr
    with open(results, newline="", encoding="utf-8") as f:
        runs = [int(r["run"]) for r in csv.DictReader(f)]
    assert sorted(runs) == [0, 1, 2, 3]  # nothing done twice, nothing lost
    assert _rows(results) == rows


@pytest.mark.slow
def test_a_parameter_reaches_the_controller_with_physics(tmp_path, build_root):
    """The reference spec with its wrist gain made a runtime `param`, swept with physics
    over 0.5 and 2 1/s: the first-order constraint `grasp.r -> 0` makes ln(r(T) / r(0))
    close to -k T, so the logs are in the ratio of the gains (the servos' lag and the
    controller's damping keep it from being exact)."""
    from itasc_dsl.tools.sweep import plan_sweep, run_sweep

    text = SPEC.read_text(encoding="utf-8").replace(
        "const k_wrist = 1.0 1/s", "param k_wrist = 1.0 1/s").replace(
        'scene "models/', f'scene "{SPEC.parent}/models/').replace(
        'from "models/', f'from "{SPEC.parent}/models/')
    spec = tmp_path / "param_gain.itasc"
    spec.write_text(text, encoding="utf-8")
    desc = Description(variables=(Variable("param.k_wrist", Law("choices", (0.5, 2.0))),),
                       simulation="physics", duration=1.0, success=("steps > 0",),
                       metrics=(("r0", "abs(first(grasp.r))"), ("r1", "abs(last(grasp.r))")))
    plan = plan_sweep(spec, desc, build_root)
    run_sweep(plan, tmp_path / "out", jobs=1, progress=False, figures=False)
    rows = _rows(tmp_path / "out" / "results.csv")
    logs = [math.log(float(rows[i]["r1"]) / float(rows[i]["r0"])) for i in (0, 1)]
    assert logs[0] == pytest.approx(-0.5 * 1.0, rel=0.3)
    assert logs[1] / logs[0] == pytest.approx(4.0, rel=0.25)
