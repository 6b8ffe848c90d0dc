"""Issue 13, the front end's and the command line's part: every hostile or mistaken
input class is refused with a located message and exit 1, never a hang, a traceback,
a MemoryError or a raw terminal escape (docs/robustness.md, section 7)."""

from __future__ import annotations

import contextlib
import os
import signal
from pathlib import Path

import pytest
from cli_helpers import itascc


@contextlib.contextmanager
def deadline(seconds: int):
    """Fail instead of hanging (a FIFO that blocks, a device read without end)."""
    def expired(signum, frame):  # noqa: ARG001
        raise AssertionError(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# ---- 13.4: unbounded reads -------------------------------------------------------------


@pytest.mark.parametrize("device", ["/dev/urandom", "/dev/zero", "/dev/null"])
def test_devices_are_refused_at_once(device):
    if not Path(device).exists():
        pytest.skip(f"no {device}")
    with deadline(10):
        run = itascc("check", device)
    assert run.code == 1, run.err
    assert f"{device}:1:1: error: `{device}` is a device, not a spec file" in run.err


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.itasc"
    os.mkfifo(fifo)
    with deadline(10):
        for command in (("check",), ("fmt",), ("dump", "--ast")):
            run = itascc(*command, str(fifo))
            assert run.code == 1, run.err
            assert "is a FIFO (named pipe), not a spec file" in run.err


def test_a_large_file_is_read_only_up_to_the_limit(tmp_path, monkeypatch):
    from itasc_dsl.front import parser, source

    big = tmp_path / "big.itasc"
    big.write_bytes(b"# x\n" * 400_000)  # 1.6 MB
    reads = []
    real = os.read
    monkeypatch.setattr(source.os, "read", lambda fd, n: reads.append(n) or real(fd, n))
    run = itascc("check", str(big))
    assert run.code == 1 and "too large (over 1 MB, the limit)" in run.err
    assert sum(reads) <= parser.MAX_SPEC_BYTES + 1


# ---- 13.13: terminal escapes -----------------------------------------------------------


def test_control_characters_from_the_spec_are_escaped(tmp_path):
    spec = tmp_path / "s.itasc"
    # an OSC sequence that retitles the terminal, a clear screen and a right-to-left override
    spec.write_bytes(b'task t\nrobot r from "\x1b]0;owned\x07m\x1b[2J.xml"  # \xe2\x80\xae x\n')
    run = itascc("check", str(spec))
    assert run.code == 1
    assert not any(ch in run.err for ch in "\x1b\x07\u202e"), repr(run.err)
    assert r"cannot load robot model `\x1b]0;owned\x07m\x1b[2J.xml`" in run.err
    lines = run.err.splitlines()
    source, caret = lines[1], lines[2]
    assert r'"\x1b]0;owned\x07m\x1b[2J.xml"  # \u202e x' in source
    # the caret stays under the (escaped) path
    assert caret.index("^") == source.index('"') and caret.count("~") == len(
        r'"\x1b]0;owned\x07m\x1b[2J.xml"') - 1


def test_escapes_in_command_line_values_are_escaped():
    run = itascc("check", "/nonexistent/\x1b[31mred.itasc")
    assert run.code == 1 and "\x1b" not in run.err and r"\x1b[31mred" in run.err


# ---- 13.12: fmt --in-place ---------------------------------------------------------------

UNFORMATTED = "task   t\nconst k=1\n"
FORMATTED = "task t\nconst k = 1\n"


def test_fmt_in_place_writes_through_a_symlink_and_keeps_permissions(tmp_path):
    real = tmp_path / "real.itasc"
    real.write_text(UNFORMATTED)
    real.chmod(0o600)
    link = tmp_path / "link.itasc"
    link.symlink_to(real)
    run = itascc("fmt", "--in-place", str(link))
    assert run.code == 0, run.err
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == FORMATTED
    assert (real.stat().st_mode & 0o777) == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.itasc", "real.itasc"]


def test_fmt_in_place_does_not_follow_a_planted_temporary_path(tmp_path):
    spec = tmp_path / "s.itasc"
    spec.write_text(UNFORMATTED)
    spec.chmod(0o644)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    # the temporary path the old implementation used, planted as a symlink to the victim
    (tmp_path / "s.itasc.itascc-tmp").symlink_to(victim)
    run = itascc("fmt", "-i", str(spec))
    assert run.code == 0, run.err
    assert victim.read_text() == "precious\n"
    assert spec.read_text() == FORMATTED and not spec.is_symlink()
    assert (spec.stat().st_mode & 0o777) == 0o644


def test_fmt_in_place_into_a_folder_it_cannot_write_is_a_user_error(tmp_path):
    spec = tmp_path / "s.itasc"
    spec.write_text(UNFORMATTED)
    folder = tmp_path
    folder.chmod(0o555)
    try:
        if os.access(folder, os.W_OK):
            pytest.skip("running as root: permissions are not enforced")
        run = itascc("fmt", "-i", str(spec))
    finally:
        folder.chmod(0o755)
    assert run.code == 1 and "cannot rewrite" in run.err and "Permission denied" in run.err
    assert spec.read_text() == UNFORMATTED


# ---- 13.14: the command line's user errors ---------------------------------------------

ARM = Path(__file__).resolve().parent.parent / "benchmarks" / "models" / "lwr_arm.xml"
SMALL = f"""task small
robot lwr from "{ARM}"
frame tip on lwr site flange
chain c: cartesian world -> tip
constraint up: c.z -> 0.5 m
"""


def test_cc_with_a_launcher_is_split_into_a_command(tmp_path, monkeypatch):
    from itasc_dsl.backend import build

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    launcher = bin_dir / "mylauncher"
    log = tmp_path / "launched"
    launcher.write_text(f'#!/bin/sh\necho "$@" >> "{log}"\nexec "$@"\n')
    launcher.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("CC", "mylauncher gcc")
    assert build.cc_command()[1:] == ["gcc"] and build.cc_command()[0] == str(launcher)
    c = tmp_path / "x.c"
    c.write_text("int x_answer(void) { return 42; }\n")
    build.compile_c(c, tmp_path / "libx.so")
    # the build compiles, then links: both through the launcher
    runs = log.read_text().splitlines()
    assert (tmp_path / "libx.so").is_file() and runs[0].startswith("gcc -std=c99")
    assert runs[-1].startswith("gcc -shared")
    monkeypatch.setenv("CC", "'unbalanced gcc")
    with pytest.raises(build.BuildError, match="cannot be split"):
        build.cc_command()


def test_a_full_disk_during_compile_is_a_user_error(tmp_path, monkeypatch):
    """The sources are written in a staging folder and renamed into place (a symlink to
    /dev/full there would just be replaced), so the disk fills up through the file-size
    limit: every write past 64 kB fails (EFBIG; Python ignores SIGXFSZ), as on a full
    disk, and the output folder is left as it was."""
    import resource

    spec = tmp_path / "small.itasc"
    spec.write_text(SMALL)
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setenv("ITASC_NO_CACHE", "1")  # --no-cache sets it; restored after the test
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (64_000, hard))
    try:
        run = itascc("compile", str(spec), "-o", str(out), "--no-cache")
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert run.code == 1, run.err
    assert "cannot write `" in run.err and "small.c`: File too large" in run.err, run.err
    assert list(out.iterdir()) == []  # no staging folder, no half-written sources


def test_an_output_folder_that_is_a_file_is_a_user_error(tmp_path):
    spec = tmp_path / "small.itasc"
    spec.write_text(SMALL)
    (tmp_path / "taken").write_text("a file\n")
    run = itascc("compile", str(spec), "-o", str(tmp_path / "taken" / "out"))
    assert run.code == 1 and "cannot create" in run.err, run.err


@pytest.mark.parametrize("option,value,message", [
    ("--rate", "0", "--rate must be a rate in (0, 1e+06] Hz, got 0"),
    ("--rate", "-5", "--rate must be a rate in (0, 1e+06] Hz, got -5"),
    ("--rate", "nan", "--rate must be a rate in (0, 1e+06] Hz, got nan"),
    ("--rate", "inf", "--rate must be a rate in (0, 1e+06] Hz, got inf"),
    ("--duration", "-1", "--duration must be a time >= 0 s, got -1"),
    ("--duration", "nan", "--duration must be a time >= 0 s, got nan"),
    ("--duration", "inf", "--duration must be a time >= 0 s, got inf"),
    ("--duration", "1e12", "--duration 1e+12 s at 1000 Hz is 1e+15 control steps; "
                           "the limit is 1e+07"),
])
def test_run_timing_options_are_checked(tmp_path, option, value, message):
    spec = tmp_path / "small.itasc"
    spec.write_text(SMALL)
    run = itascc("run", str(spec), option, value, "--out", str(tmp_path / "o"))
    assert run.code == 1, run.err
    assert message in run.err
    assert not (tmp_path / "o").exists()  # refused before anything was built


def test_run_into_an_output_folder_that_cannot_be_made_is_a_user_error(tmp_path):
    spec = tmp_path / "small.itasc"
    spec.write_text(SMALL)
    (tmp_path / "taken").write_text("a file\n")
    run = itascc("run", str(spec), "--out", str(tmp_path / "taken" / "o"), "--no-progress")
    assert run.code == 1, run.err
    assert f"cannot write or read `{tmp_path / 'taken' / 'o'}`: Not a directory" in run.err


def test_a_missing_compiler_is_a_user_error(tmp_path, monkeypatch):
    spec = tmp_path / "small.itasc"
    spec.write_text(SMALL)
    monkeypatch.setenv("CC", "/nonexistent/gcc")
    run = itascc("compile", str(spec), "-o", str(tmp_path / "out"))
    assert run.code == 1, run.err
    assert ("C compiler `/nonexistent/gcc` (from the CC environment variable) not found"
            in run.err)


# ---- 13.15: --set with units, --q twice, a cylindrical chain starting on its axis -------


def test_set_accepts_a_unit_checked_against_the_constant(tmp_path):
    spec = tmp_path / "s.itasc"
    spec.write_text("task t\nconst k = 1 1/s\nconst a = 10 deg\n")
    run = itascc("dump", "--ir", str(spec), "--set", "k=2 1/s", "--set", "a=0.5")
    assert run.code == 0, run.err
    run = itascc("check", str(spec), "--set", "k=2 deg")
    assert run.code == 1
    assert "--set k=2 deg: an angle (rad, deg) where the spec has a rate (1/s)" in run.err


def test_q_naming_a_joint_twice_is_refused():
    from itasc_dsl.pipeline import check_file
    from itasc_dsl.tools.configuration import BadConfiguration, parse_configuration

    program, _ = check_file(Path(__file__).resolve().parent.parent / "specs"
                            / "reach_cartesian.itasc")
    with pytest.raises(BadConfiguration, match="joint `arm_j1` is given twice"):
        parse_configuration("arm_j1=30deg,arm_j1=40deg", program)
    run = itascc("analyze", "specs/reach_cartesian.itasc", "--q", "arm_j2=0.1,arm_j2=0.2")
    assert run.code == 1 and "joint `arm_j2` is given twice" in run.err


def _tip_position(tmp_path) -> list[float]:
    """The flange's world position at the spec's initial configuration (CasADi, no C)."""
    import numpy as np

    from itasc_dsl.pipeline import Pipeline
    from itasc_dsl.symbolic.numeric import evaluate

    probe = tmp_path / "probe.itasc"
    probe.write_text(SMALL.replace("task small", "task probe"))
    pipe = Pipeline()
    program = pipe.check_file(probe).program
    values = evaluate(pipe.lower(program), np.array([j.initial for j in program.joints]), 0.0)
    return [float(values.y[k]) for k in range(3)]


@pytest.mark.slow
def test_a_cylindrical_chain_starting_on_its_axis_moves_off_it(tmp_path):
    import numpy as np

    from itasc_dsl import runtime
    from itasc_dsl.pipeline import Pipeline

    x, y, z = _tip_position(tmp_path)
    spec = tmp_path / "axis.itasc"
    spec.write_text(f"""task axis
robot lwr from "{ARM}"
frame centre on world at [{x!r}, {y!r}, {z - 0.2!r}] m
frame tip on lwr site flange
chain c: cylindrical centre -> tip
constraint leave: c.r -> 5 cm gain 2
""")
    Pipeline().compile_file(spec, tmp_path / "out")
    ctl = runtime.load_controller(tmp_path / "out")
    r_at = ctl.output_names.index("c.r")
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    assert abs(ctl.outputs(q)[0][r_at]) < 1e-15  # exactly on the axis
    h, K, goal = 1e-3, 2.0, 0.05
    rs = []
    for k in range(3000):
        step = ctl.step(q, k * h)
        assert step.status == 0, ctl.status_names[step.status]
        rs.append(step.y[r_at])
        q = q + h * step.qdot
    rs = np.array(rs)
    # it leaves the axis at the first step and then approaches 5 cm first order:
    # r_k = goal (1 - (1 - K h)^k) to the second order of the arc's curvature
    expected = goal * (1 - (1 - K * h) ** np.arange(3000))
    assert rs[1] > 0.9 * K * h * goal
    assert np.max(np.abs(rs - expected)) < 1e-4, np.max(np.abs(rs - expected))


# ---- 13.10: phase conditions wrap angles as targets do ------------------------------------


@pytest.mark.slow
def test_within_wraps_feature_angles_in_the_generated_controller(tmp_path):
    import numpy as np

    from itasc_dsl import runtime
    from itasc_dsl.pipeline import Pipeline

    # two chains whose gamma is fixed by construction: -179.5 deg and 178.5 deg
    spec = tmp_path / "wrap.itasc"
    spec.write_text(f"""task wrap
robot lwr from "{ARM}"
frame a on lwr site flange
frame b on lwr site flange rpy [0, 0, -179.5] deg
frame d on lwr site flange rpy [0, 0, 178.5] deg
chain c: cartesian a -> b
chain e: cartesian a -> d
constraint still: q.arm_j1 -> 0 deg
phase start {{
    activate still
    next wrong when e.gamma within 1 deg of -180 deg
    next turned when c.gamma within 1 deg of 180 deg
}}
phase wrong {{
    activate still
}}
phase turned {{
    activate still
}}
""")
    Pipeline().compile_file(spec, tmp_path / "out")
    ctl = runtime.load_controller(tmp_path / "out")
    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    y, _ = ctl.outputs(q)
    gamma = {n: y[ctl.output_names.index(n)] for n in ("c.gamma", "e.gamma")}
    assert gamma["c.gamma"] == pytest.approx(np.radians(-179.5), abs=1e-12)
    assert gamma["e.gamma"] == pytest.approx(np.radians(178.5), abs=1e-12)
    step = ctl.step(q, 0.0)
    # e.gamma is 1.5 deg from -180 deg (not within 1 deg); c.gamma 0.5 deg from 180 deg
    assert [ph["name"] for ph in ctl.manifest["phases"]][step.phase] == "turned"


# ---- 13.8: manipulability with fewer than six joints ----------------------------------------

SHORT_GROUP = f"""task short_group
robot lwr from "{ARM}" {{
    group fore = arm_j4, arm_j5, arm_j6, arm_j7
    initial arm_j2 = 30 deg
    initial arm_j4 = -70 deg
    initial arm_j6 = 40 deg
}}
frame tip on lwr site flange
index m: manipulability of tip along [0, 0, 1, 0, 0, 0] using fore damping 1e-9
constraint manip: m -> 0 gain 0.1 damping 1
"""


@pytest.mark.slow
def test_manipulability_of_a_short_group_is_finite_and_falls(tmp_path):
    import mujoco
    import numpy as np

    from itasc_dsl import runtime
    from itasc_dsl.pipeline import Pipeline

    spec = tmp_path / "short_group.itasc"
    spec.write_text(SHORT_GROUP)
    Pipeline().compile_file(spec, tmp_path / "out")
    ctl = runtime.load_controller(tmp_path / "out")
    names = ctl.joint_names
    fore = [names.index(f"arm_j{k}") for k in (4, 5, 6, 7)]
    vmax = np.array([j["velocity"] for j in ctl.manifest["extra"]["joint_limits"]])
    model = mujoco.MjModel.from_xml_path(str(ARM))
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "flange")
    qadr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in names]

    def oracle(q):
        """1/m^2 along the part of z the four joints produce (MuJoCo's Jacobian, SVD)."""
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jp, jr, site)
        dof = [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                  names[k])] for k in fore]
        U, S, _ = np.linalg.svd(np.vstack([jp, jr])[:, dof], full_matrices=False)
        xr = U.T @ np.eye(6)[2]
        xr /= np.linalg.norm(xr)
        return float(xr @ (xr / S**2))

    q = np.array(ctl.manifest["extra"]["initial_configuration"])
    at = ctl.output_names.index("m")
    h, values, saturated = 2e-3, [], 0
    for k in range(1500):
        step = ctl.step(q, k * h)
        assert step.status in (0, 1), ctl.status_names[step.status]
        if k in (0, 1499):
            assert step.y[at] == pytest.approx(oracle(q), rel=1e-6)
        values.append(step.y[at])
        saturated += int(np.any(np.abs(step.qdot) >= 0.999 * vmax))
        q = q + h * step.qdot
    # before the fix: NaN data at every step (1/damping^2 = 1e18 in J J' + damping^2 I);
    # now the index of the directions the four joints span, which the gradient flow
    # lowers at every step, inside the velocity limits
    assert values[0] < 100 and np.all(np.diff(values) < 0), values[:3]
    assert saturated == 0
