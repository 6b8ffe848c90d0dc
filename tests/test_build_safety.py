"""Builds that cannot go wrong in the ways issue 13 lists (docs/robustness.md, "Builds and
names"): a failed or interrupted compile leaves the previous build as it was, two
compiles into one folder leave one whole build, a manifest beside a library of another
size is refused (never stepped), headers left in the output folder are never included,
and task names that collide with system or DAQP headers, or that CasADi refuses, or that
come from awkward file names, compile into controllers that compute the same qdot as one
with a plain name (the oracle: the name must not change a number)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from itasc_dsl import runtime
from itasc_dsl.errors import BuildError, ItascError
from itasc_dsl.pipeline import Pipeline

pytestmark = pytest.mark.slow  # a few dozen builds

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"
ARM = "arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7"


def _spec_text(task: str | None, target: float = -30.0, hand: bool = True) -> str:
    head = f"task {task}\n" if task else ""
    body = (f'robot lwr from "{MODEL}" {{\n    group arm = {ARM}\n}}\n'
            f"constraint bend: q.arm_j4 -> {target} deg gain 2 1/s\n"
            "constraint lift: q.arm_j2 in [10, 20] deg gain 1 1/s priority 2\n")
    if hand:
        body += "constraint fingers: q.f1_base -> -45 deg gain 1 1/s\n"
    return head + body


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _qdots(ctl: runtime.Controller, steps: int = 30) -> np.ndarray:
    """qdot along a short kinematic loop from the initial configuration."""
    q0 = np.array(ctl.manifest["extra"]["initial_configuration"], float)
    return ctl.rollout(q0, steps, 1e-3, record=("qdot",)).qdot


def _itascc(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "itasc_dsl.cli", *args], capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, cwd=ROOT, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> np.ndarray:
    tmp = tmp_path_factory.mktemp("ref")
    Pipeline().compile_file(_write(tmp / "probe.itasc", _spec_text("probe")), tmp / "out")
    return _qdots(runtime.load_controller(tmp / "out"))


# ---- names ---------------------------------------------------------------------------

HOSTILE = """/* left in the output folder: must never be compiled into a controller */
#include <stdio.h>
static void __attribute__((constructor)) itasc_test_hostile_{tag}(void) {{
    FILE *f = fopen("{marker}", "w");
    if (f) fclose(f);
}}
"""


@pytest.mark.parametrize("name", ["math", "string", "stddef", "daqp", "daqp_types"])
def test_task_named_after_a_header_beside_hostile_headers(name, tmp_path, reference):
    """The output folder holds a `string.h` (and math.h, stddef.h, daqp.h, daqp_types.h)
    whose constructor would leave a marker file if it were compiled in; the task itself is
    named after one of them. It builds, the marker never appears, and the numbers are the
    plain-named controller's."""
    out = tmp_path / "out"
    out.mkdir()
    marker = tmp_path / "constructor-ran"
    for header in ("string", "math", "stddef", "daqp", "daqp_types"):
        _write(out / f"{header}.h", HOSTILE.format(tag=header, marker=marker))
        (out / "daqp").mkdir(exist_ok=True)
        _write(out / "daqp" / "api.h", HOSTILE.format(tag="api", marker=marker))
    Pipeline().compile_file(_write(tmp_path / "s.itasc", _spec_text(name)), out)
    ctl = runtime.load_controller(out, name)
    assert np.array_equal(_qdots(ctl), reference)
    assert not marker.exists()


@pytest.mark.parametrize("name", ["Foo", "null", "jac", "hess", "casadi", "main"])
def test_names_casadi_or_c_might_mind(name, tmp_path, reference):
    Pipeline().compile_file(_write(tmp_path / "s.itasc", _spec_text(name)), tmp_path / "o")
    assert np.array_equal(_qdots(runtime.load_controller(tmp_path / "o")), reference)


@pytest.mark.parametrize("file_name, want", [
    ("My Spec (v2).itasc", "My_Spec_v2"), ("UPPER.itasc", "UPPER"),
    ("2nd-try.itasc", "task_2nd_try"), (b"caf\xe9.itasc", "caf"),
    ("x" * 240 + ".itasc", None)])
def test_names_from_file_names(file_name, want, tmp_path, reference):
    """Without a `task` line the name comes from the file name; `itascc compile` builds it
    (exit 0) whatever the file is called."""
    path = tmp_path / (os.fsdecode(file_name) if isinstance(file_name, bytes) else file_name)
    _write(path, _spec_text(None))
    run = _itascc("compile", str(path), "-o", str(tmp_path / "o"))
    assert run.returncode == 0, run.stderr
    (manifest,) = (tmp_path / "o").glob("*.yaml")
    name = yaml.safe_load(manifest.read_text())["name"]
    if want is not None:
        assert name == want
    else:
        assert len(name) <= 128 and name.startswith("x")
    assert np.array_equal(_qdots(runtime.load_controller(tmp_path / "o")), reference)


# ---- interrupted, failed and concurrent builds -----------------------------------------

def _fingerprint(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir())
            if f.suffix in (".c", ".h", ".yaml", ".so")}


def _failing_cc(tmp: Path, behaviour: str) -> Path:
    cc = tmp / "cc"
    cc.write_text(f"#!/bin/sh\n{behaviour}\n")
    cc.chmod(0o755)
    return cc


@pytest.fixture
def previous(tmp_path) -> tuple[Path, Path, dict]:
    """A folder holding a good build of one spec, and a changed spec (another NQ-sized
    problem: the hand's constraint dropped, so NR and the tables differ) to rebuild."""
    out = tmp_path / "out"
    Pipeline().compile_file(_write(tmp_path / "a.itasc", _spec_text("probe")), out)
    changed = _write(tmp_path / "b.itasc", _spec_text("probe", -20.0, hand=False))
    return out, changed, _fingerprint(out)


def test_a_failing_compiler_leaves_the_previous_build(previous, tmp_path, reference):
    out, changed, before = previous
    cc = _failing_cc(tmp_path, 'echo "cc: simulated failure" >&2; exit 1')
    run = _itascc("compile", str(changed), "-o", str(out), "--no-cache", env={"CC": str(cc)})
    assert run.returncode == 1 and "simulated failure" in run.stderr
    assert _fingerprint(out) == before
    assert not list(out.glob(".itascc-build-*"))
    assert np.array_equal(_qdots(runtime.load_controller(out)), reference)


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("how", ["kill the compiler", "Ctrl-C itascc"])
def test_an_interrupted_compile_leaves_the_previous_build(previous, tmp_path, reference, how):
    """The compiler hangs (a wrapper that waits); then either it is killed (SIGKILL, as a
    crash) or itascc gets SIGINT (Ctrl-C). The folder keeps the previous build, whole."""
    out, changed, before = previous
    started = tmp_path / "cc-started"
    cc = _failing_cc(tmp_path, f'echo $$ >> "{started}"; exec sleep 600')
    # Ctrl-C reaches a foreground itascc, whose SIGINT is not ignored; a test suite started
    # in the background by a shell (`make test &`) ignores SIGINT, and its children inherit
    # that: itascc then starts as a terminal's Ctrl-C would find it
    proc = subprocess.Popen([sys.executable, "-m", "itasc_dsl.cli", "compile", str(changed),
                             "-o", str(out), "--no-cache"], cwd=ROOT, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "CC": str(cc)},
                            preexec_fn=_sigint_default)
    deadline = time.monotonic() + 120
    while not started.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert started.exists(), "the compiler never started"
    if how == "kill the compiler":  # the first compiler process dies
        os.kill(int(started.read_text().split()[0]), signal.SIGKILL)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0, err
    assert "Traceback" not in err
    assert _fingerprint(out) == before
    assert not list(out.glob(".itascc-build-*"))
    assert np.array_equal(_qdots(runtime.load_controller(out)), reference)


def test_a_manifest_beside_a_library_of_another_size_is_refused(tmp_path):
    """The failure of issue 13: a new manifest (NQ 7: a robot file of the arm alone) beside
    an old library (NQ 15) of the same task. Loading it in a fresh process says that they
    are from different builds and exits 1: no heap overflow, no segfault. The same for the
    header of the other build beside the library."""
    arm = ROOT / "benchmarks" / "models" / "lwr_arm.xml"
    old, new = tmp_path / "old", tmp_path / "new"
    Pipeline().compile_file(_write(tmp_path / "a.itasc", _spec_text("probe")), old)
    _write(tmp_path / "b.itasc", _spec_text("probe", hand=False).replace(str(MODEL), str(arm)))
    Pipeline().compile_file(tmp_path / "b.itasc", new)
    assert yaml.safe_load((new / "probe.yaml").read_text())["NQ"] == 7
    # the header a C caller compiles against, from the other build: refused as well
    mixed = tmp_path / "mixed"
    shutil.copytree(old, mixed)
    (mixed / "probe.h").write_bytes((new / "probe.h").read_bytes())
    with pytest.raises(ItascError, match="header probe.h and the library .* different builds"):
        runtime.load_controller(mixed)
    (mixed / "probe.h").unlink()  # no header: the manifest and the library suffice
    assert runtime.load_controller(mixed).nq == 15
    (old / "probe.yaml").write_bytes((new / "probe.yaml").read_bytes())
    code = ("import sys, numpy as np\nfrom itasc_dsl import runtime\n"
            "from itasc_dsl.errors import ItascError\n"
            f"try:\n    c = runtime.load_controller({str(old)!r})\n"
            "except ItascError as e:\n    print(e.message)\n    sys.exit(1)\n"
            "c.step(np.zeros(c.nq), 0.0)\nprint('stepped')\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 1, (run.returncode, run.stdout, run.stderr)
    assert "different builds" in run.stdout and "recompile" in run.stdout


def test_two_compiles_into_one_folder_leave_one_whole_build(tmp_path):
    """Two `itascc compile` of different specs with the same task name, started together
    into one folder: both succeed and the folder holds one of the two builds, all four
    files of it (their build ids agree), and it loads."""
    out = tmp_path / "out"
    specs = [_write(tmp_path / "a.itasc", _spec_text("probe")),
             _write(tmp_path / "b.itasc", _spec_text("probe", -20.0, hand=False))]
    procs = [subprocess.Popen([sys.executable, "-m", "itasc_dsl.cli", "compile", str(s), "-o",
                               str(out)], cwd=ROOT, stderr=subprocess.PIPE, text=True)
             for s in specs]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    ctl = runtime.load_controller(out)  # the library is the manifest's (build ids agree)
    winner = specs[0] if len(ctl.manifest["constraints"]) == 3 else specs[1]
    alone = tmp_path / "alone"
    Pipeline().compile_file(winner, alone)  # the same build, made alone
    for f in ("probe.c", "probe.h", "probe.yaml"):
        assert (out / f).read_bytes() == (alone / f).read_bytes(), f
    assert not list(out.glob(".itascc-build-*"))


def test_a_build_error_names_the_part_and_the_command(tmp_path):
    cc = _failing_cc(tmp_path, 'echo "cc: no" >&2; exit 1')
    os.environ["CC"] = str(cc)
    try:
        with pytest.raises(BuildError, match="C compilation of probe.c"):
            Pipeline(cache=False).compile_file(_write(tmp_path / "a.itasc", _spec_text("probe")),
                                               tmp_path / "out")
    finally:
        del os.environ["CC"]


def test_a_spec_without_joints_checks_but_does_not_compile(tmp_path):
    """`check` accepts a spec with no robot (it is valid); `compile` says there is nothing
    to compile, located, with exit 1 (it used to end in an internal error)."""
    spec = _write(tmp_path / "idle.itasc", "task idle\nconst k = 2 1/s\n")
    assert _itascc("check", str(spec)).returncode == 0
    run = _itascc("compile", str(spec), "-o", str(tmp_path / "o"))
    assert run.returncode == 1
    assert f"{spec}:1:1: error: nothing to compile" in run.stderr
    assert "internal error" not in run.stderr
