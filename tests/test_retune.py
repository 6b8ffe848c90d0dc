"""Tunable values and the structure-keyed cache (front/tunable.py, backend/retune.py,
backend/values.py): a recompile after changing only a gain, a target, a band bound or a
limit takes the previous build's objects and compiles the values part alone, and gives
what a cold compile of the edited spec gives (the oracle): the same NAME.c, NAME.h and
NAME.yaml byte for byte and a library whose steps agree bit for bit. A change of
structure, or a value that becomes 0 (folded), is a different structure."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from itasc_dsl.front.parser import parse, read_source
from itasc_dsl.front.tunable import split_program, structure_plain
from itasc_dsl.pipeline import Pipeline

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"

BASE = f"""task tune
const k = 2.0 1/s
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    initial arm = [-55, 50, 50, 65, 50, 100, -10] deg
}}
frame tip on lwr site flange
chain place: cartesian world -> tip (x, y, z, roll, pitch, yaw)
constraint up: place.z -> 0.6 m gain k
constraint side: place.y in [-0.2, 0.3] m gain 1.5 1/s
constraint elbow: q.arm_j4 -> -30 deg gain k
limits {{
    velocity arm <= 60 deg/s
}}
"""

#: value-only edits: the same structure
EDITS = {
    "gain": ("const k = 2.0 1/s", "const k = 3.5 1/s"),
    "target": ("place.z -> 0.6 m", "place.z -> 0.65 m"),
    "band bound": ("[-0.2, 0.3] m", "[-0.25, 0.3] m"),
    "limit": ("velocity arm <= 60 deg/s", "velocity arm <= 45 deg/s"),
}
#: edits that change the structure (a new build)
STRUCTURAL = {
    "a constraint more": ("limits {", "constraint wrist: q.arm_j6 -> 10 deg\nlimits {"),
    "a target becomes 0": ("place.z -> 0.6 m", "place.z -> 0 m"),
    "a two-sided band becomes one-sided": ("in [-0.2, 0.3] m", "<= 0.3 m"),
    "a profile": ("-> -30 deg", "-> ramp -30 deg to -20 deg over 2 s"),
}


def _write(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tune.itasc"
    path.write_text(text, encoding="utf-8")
    return path


def _structure(text: str, tmp: Path):
    from itasc_dsl.front.check import check

    source = read_source(_write(tmp, text))
    program, _ = check(parse(source), source, {})
    split = split_program(program)
    return structure_plain(split), split.values


def test_a_value_edit_keeps_the_structure_and_changes_the_table(tmp_path):
    base, values = _structure(BASE, tmp_path / "base")
    for what, (old, new) in EDITS.items():
        plain, edited = _structure(BASE.replace(old, new), tmp_path / what.replace(" ", "_"))
        assert plain == base, what
        assert len(edited) == len(values) and edited != values, what


def test_a_structural_edit_or_a_zero_is_another_structure(tmp_path):
    base, _ = _structure(BASE, tmp_path / "base")
    for what, (old, new) in STRUCTURAL.items():
        assert old in BASE, what
        plain, _ = _structure(BASE.replace(old, new), tmp_path / what.replace(" ", "_"))
        assert plain != base, what


@pytest.fixture(scope="module")
def cache_root(tmp_path_factory):
    """A cache holding the session's kernel object (conftest.py) and nothing else."""
    from itasc_dsl.backend.build import kernel_object
    from itasc_dsl.backend.cache import BuildCache

    root = tmp_path_factory.mktemp("retune") / "cache"
    (root / "objects").mkdir(parents=True)
    session = BuildCache(Path(os.environ["ITASC_CACHE_DIR"]))
    kernel = kernel_object(session)
    if kernel.exists():
        shutil.copyfile(kernel, root / "objects" / kernel.name)
    return root


def _files(folder: Path, name: str = "tune") -> dict[str, bytes]:
    return {s: (folder / f"{name}.{s}").read_bytes() for s in ("c", "h", "yaml")}


def _steps(folder: Path, seed: int, copy: Path) -> list[np.ndarray]:
    """qdot and y of one step at each of six random q in the joints' ranges (fresh
    controllers, so the phase clock starts at every step). The build is loaded from a
    copy in the new folder ``copy``: a process that loaded a library keeps the one it
    loaded first under that path."""
    from itasc_dsl.runtime import load_controller

    shutil.copytree(folder, copy)
    folder = copy
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(6):
        ctl = load_controller(folder)
        lo = np.maximum(np.array([j["lower"] for j in ctl.manifest["extra"]["joint_limits"]]),
                        -3.0)
        hi = np.minimum(np.array([j["upper"] for j in ctl.manifest["extra"]["joint_limits"]]),
                        3.0)
        r = ctl.step(lo + (hi - lo) * rng.random(ctl.nq), 0.0)
        out += [r.qdot, r.y, np.array([r.status])]
    return out


@pytest.mark.slow
def test_a_retuned_build_is_the_cold_build(cache_root, tmp_path, monkeypatch):
    """The oracle: for each edit, the retuned build against a cold one of the edited spec
    (a cache of its own, holding only the kernel's object: every other part compiled)."""
    from itasc_dsl.backend.cache import BuildCache

    monkeypatch.delenv("ITASC_NO_CACHE", raising=False)
    cache = BuildCache(cache_root)
    spec = _write(tmp_path / "work", BASE)
    first = Pipeline(cache=cache).compile_file(spec, tmp_path / "out")
    assert not first.retuned and not first.cached
    for k, (what, (old, new)) in enumerate(EDITS.items()):
        spec.write_text(spec.read_text().replace(old, new))
        hit = Pipeline(cache=cache).compile_file(spec, tmp_path / "out")
        assert hit.retuned, what
        assert hit.parts["values"] == "compiled" and hit.parts["data"] == "cached", what
        cold_cache = tmp_path / f"cold{k}"
        shutil.copytree(cache_root / "objects", cold_cache / "objects",
                        ignore=lambda d, names: [n for n in names if n != _kernel_name()])
        cold = Pipeline(cache=BuildCache(cold_cache)).compile_file(spec, tmp_path / f"c{k}")
        assert not cold.retuned and cold.parts["data"] == "compiled", what
        assert _files(tmp_path / "out") == _files(tmp_path / f"c{k}"), what
        for a, b in zip(_steps(tmp_path / "out", k, tmp_path / f"load{k}"),
                        _steps(tmp_path / f"c{k}", k, tmp_path / f"load_cold{k}"),
                        strict=True):
            assert np.array_equal(a, b), what
    # the manifest's values were filled into its text: what dumping it gives
    text = (tmp_path / "out" / "tune.yaml").read_text()
    assert yaml.safe_dump(yaml.safe_load(text), sort_keys=False, default_flow_style=False,
                          width=100, allow_unicode=True) == text
    assert yaml.safe_load(text)["extra"]["joint_limits"][0]["velocity"] == 45 * np.pi / 180
    # the last build of all the edits against a compile without any cache
    Pipeline(cache=False).compile_file(spec, tmp_path / "nocache")
    assert _files(tmp_path / "out") == _files(tmp_path / "nocache")
    # an edit of the structure is not a retune
    spec.write_text(spec.read_text().replace(*STRUCTURAL["a target becomes 0"]))
    assert not Pipeline(cache=cache).compile_file(spec, tmp_path / "out").retuned


def _kernel_name() -> str:
    from itasc_dsl.backend.build import kernel_object
    from itasc_dsl.backend.cache import BuildCache

    return kernel_object(BuildCache(Path(os.environ["ITASC_CACHE_DIR"]))).name


@pytest.mark.slow
def test_a_retune_imports_no_casadi(cache_root, tmp_path):
    """`itascc compile` after a gain edit in a fresh interpreter: a retune from the cache
    that loads neither CasADi nor Pinocchio (nor PyYAML: the manifest's text is filled
    in, not dumped)."""
    from itasc_dsl.backend.cache import BuildCache

    spec = _write(tmp_path / "work", BASE)
    Pipeline(cache=BuildCache(cache_root)).compile_file(spec, tmp_path / "out")
    # a value no other test of this module's cache compiled (that would be a whole hit)
    spec.write_text(spec.read_text().replace("const k = 2.0 1/s", "const k = 2.75 1/s"))
    code = ("import sys\nfrom itasc_dsl.cli import main\n"
            f"rc = main(['compile', {str(spec)!r}, '-o', {str(tmp_path / 'out')!r}])\n"
            "print(rc, ' '.join(m for m in ('casadi', 'pinocchio', 'mujoco', 'yaml')"
            " if m in sys.modules))\n")
    env = {**os.environ, "ITASC_CACHE_DIR": str(cache_root)}
    env.pop("ITASC_NO_CACHE", None)
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    rc, *loaded = run.stdout.split()
    assert rc == "0" and loaded == [], run.stdout
    assert "only its values part compiled" in run.stderr
    assert b"2.75" in (tmp_path / "out" / "tune.c").read_bytes()


def test_the_build_key_reads_imported_specs(tmp_path):
    """An edit of an imported spec (or of a robot file it names) is a new text key: the
    build cache, decided before the checker, must not hand back the build made with the
    old import (front/imports.py)."""
    from itasc_dsl.backend.cache import build_key

    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "setup.itasc").write_text(f'robot lwr from "{MODEL}"\nconst k = 2 1/s\n')
    main = _write(tmp_path, 'task imp\nimport "lib/setup.itasc" as s\n'
                  "constraint c: q.arm_j4 -> -30 deg gain s.k\n")

    def key() -> str | None:
        source = read_source(main)
        return build_key(source, parse(source), {}, (), ["gcc"], ("-O2",))

    before = key()
    (lib / "setup.itasc").write_text(f'robot lwr from "{MODEL}"\nconst k = 3 1/s\n')
    assert key() != before


def _with_values(split, values):
    """The split program with the table's entries written back as literals ``values``:
    the program the checker makes of a spec edited to those values."""
    import dataclasses

    from itasc_dsl.front import ir
    from itasc_dsl.front.tunable import is_tunable_ref

    def put(e):
        return ir.Num(values[e.index]) if is_tunable_ref(e) else e

    def many(es):
        return None if es is None else tuple(put(e) for e in es)

    constraints = []
    for c in split.program.constraints:
        target = c.target if c.target is None else dataclasses.replace(
            c.target, start=many(c.target.start), end=many(c.target.end))
        constraints.append(dataclasses.replace(c, gain=put(c.gain), gains=many(c.gains),
                                               target=target, lower=many(c.lower),
                                               upper=many(c.upper)))
    at = dict(split.velocity)
    joints = tuple(dataclasses.replace(j, velocity=values[at[i]]) if i in at else j
                   for i, j in enumerate(split.program.joints))
    gain = (split.program.limit_gain if split.limit_gain is None
            else values[split.limit_gain])
    return dataclasses.replace(split.program, constraints=tuple(constraints), joints=joints,
                               limit_gain=gain)


@pytest.mark.slow
def test_a_retune_of_every_kind_of_value_is_the_cold_build(cache_root, tmp_path):
    """tests/specs/coverage_vocab.itasc (per-output gains, profiles, bands, rates,
    monitors, `while`): every entry of its table scaled by 1.0625, retuned from the cached
    build, against a cold compile of the program with those values written in."""
    from itasc_dsl.backend import retune
    from itasc_dsl.backend.cache import BuildCache
    from itasc_dsl.backend.toolchain import CFLAGS, cc_command
    from itasc_dsl.front.check import check

    spec = ROOT / "tests" / "specs" / "coverage_vocab.itasc"
    cache = BuildCache(cache_root)
    source = read_source(spec)
    program, _ = check(parse(source), source, {})
    split = split_program(program)
    assert len(split) > 30
    built = Pipeline(cache=cache).compile_file(spec, tmp_path / "first")
    entry = retune.lookup(cache, retune.structure_key(split, source, parse(source), {}, (),
                                                      cc_command(), CFLAGS))
    values = tuple(v * 1.0625 for v in split.values)
    edited = _with_values(split, values)
    assert split_program(edited).values == values
    Pipeline(cache=False).compile_program(edited, tmp_path / "cold")
    assert retune.install_retuned(cache, entry, values, tmp_path / "hot").retuned
    assert _files(tmp_path / "hot", built.name) == _files(tmp_path / "cold", built.name)
    for a, b in zip(_steps(tmp_path / "hot", 3, tmp_path / "load_hot"),
                    _steps(tmp_path / "cold", 3, tmp_path / "load_cold"), strict=True):
        assert np.array_equal(a, b)
