"""The build cache (itasc_dsl/backend/cache.py): a recompile of unchanged inputs is the
same build, taken before the checker (CasADi and Pinocchio stay unimported); a change to
the spec, a file it reads, an override or the flags is a new build; a damaged or
unwritable cache is no cache; --no-cache and ITASC_NO_CACHE write nothing."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from itasc_dsl.backend.build import kernel_object
from itasc_dsl.backend.cache import BuildCache
from itasc_dsl.pipeline import Pipeline

pytestmark = pytest.mark.slow  # builds

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


def _spec(tmp: Path, model: Path = MODEL, target: str = "-30") -> Path:
    path = tmp / "cached.itasc"
    path.write_text(f'task cached\nflag wide = off\nrobot lwr from "{model}"\n'
                    f"constraint c: q.arm_j4 -> {target} deg\n")
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch) -> BuildCache:
    """A cache of its own for each test, holding the session's kernel object (compiled once
    per session, conftest.py) so that no test pays for the kernel again."""
    session = BuildCache(Path(os.environ["ITASC_CACHE_DIR"]))
    kernel = kernel_object(session)
    if not kernel.exists():
        Pipeline().compile_file(_spec(tmp_path), tmp_path / "warm")
    root = tmp_path / "cache"
    (root / "objects").mkdir(parents=True)
    shutil.copyfile(kernel, root / "objects" / kernel.name)
    monkeypatch.setenv("ITASC_CACHE_DIR", str(root))
    monkeypatch.delenv("ITASC_NO_CACHE", raising=False)
    return BuildCache(root)


def _files(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir()) if not f.name.startswith(".")}


def test_an_unchanged_recompile_is_the_same_build(cache, tmp_path):
    spec = _spec(tmp_path)
    first = Pipeline().compile_file(spec, tmp_path / "a")
    again = Pipeline().compile_file(spec, tmp_path / "b")
    assert not first.cached and again.cached
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
    Pipeline(cache=False).compile_file(spec, tmp_path / "c")
    a, c = _files(tmp_path / "a"), _files(tmp_path / "c")
    assert {k: v for k, v in a.items() if k.endswith((".c", ".h", ".yaml"))} == {
        k: v for k, v in c.items() if k.endswith((".c", ".h", ".yaml"))}


@pytest.mark.parametrize("change", ["spec", "model", "override", "define"])
def test_a_changed_input_is_a_new_build(cache, tmp_path, change):
    model = tmp_path / "model.xml"
    model.write_text(MODEL.read_text())
    spec = _spec(tmp_path, model)
    Pipeline().compile_file(spec, tmp_path / "a")
    overrides, defines = {}, ()
    if change == "spec":
        _spec(tmp_path, model, "-20")
    elif change == "model":  # a joint limit of the robot file
        text = model.read_text()
        assert 'name="arm_j4"' in text
        model.write_text(text.replace('range="-120 120"', 'range="-110 110"', 1)
                         if 'range="-120 120"' in text else text + "\n<!-- changed -->\n")
    elif change == "override":
        overrides = {"wide": "on"}
    else:
        defines = ("ITASC_NO_FAST_PATH",)
    built = Pipeline(overrides).compile_file(spec, tmp_path / "b", defines)
    assert not built.cached


def test_a_cache_hit_imports_neither_casadi_nor_pinocchio(cache, tmp_path):
    spec = _spec(tmp_path)
    Pipeline().compile_file(spec, tmp_path / "a")
    code = ("import sys\nfrom itasc_dsl.cli import main\n"
            f"code = main(['compile', {str(spec)!r}, '-o', {str(tmp_path / 'b')!r}])\n"
            "print(code, 'casadi' in sys.modules, 'pinocchio' in sys.modules)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "ITASC_CACHE_DIR": str(cache.root)})
    assert run.stdout.split() == ["0", "False", "False"], run.stderr
    assert "from the build cache" in run.stderr


def test_warnings_are_printed_on_a_cache_hit_too(cache, tmp_path):
    warned = sorted((ROOT / "tests" / "ui" / "warnings").glob("*.itasc"))[0]
    runs = [subprocess.run([sys.executable, "-m", "itasc_dsl.cli", "compile", str(warned),
                            "-o", str(tmp_path / "o")], capture_output=True, text=True,
                           cwd=ROOT, env={**os.environ, "ITASC_CACHE_DIR": str(cache.root)})
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    assert "warning:" in runs[0].stderr
    assert "from the build cache" in runs[1].stderr
    strip = [r.stderr.split("itascc: wrote")[0] for r in runs]
    assert strip[0] == strip[1]


def test_no_cache_writes_nothing(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    spec = _spec(tmp_path)
    run = subprocess.run([sys.executable, "-m", "itasc_dsl.cli", "compile", str(spec), "-o",
                          str(tmp_path / "a"), "--no-cache"], capture_output=True, text=True,
                         env={**os.environ, "ITASC_CACHE_DIR": str(root)})
    assert run.returncode == 0, run.stderr
    assert not root.exists()
    monkeypatch.setenv("ITASC_CACHE_DIR", str(root))
    monkeypatch.setenv("ITASC_NO_CACHE", "1")
    assert BuildCache.default() is None and Pipeline().build_cache() is None


@pytest.mark.parametrize("damage", ["truncate the entry", "drop the library", "garbage"])
def test_a_damaged_entry_is_a_miss(cache, tmp_path, damage):
    spec = _spec(tmp_path)
    Pipeline().compile_file(spec, tmp_path / "a")
    (entry,) = (cache.root / "builds").iterdir()
    if damage == "truncate the entry":
        (entry / "entry.pickle").write_bytes(b"\x80")
    elif damage == "drop the library":
        (entry / "libcached.so").unlink()
    else:
        (entry / "entry.pickle").write_bytes(b"not a pickle at all")
    built = Pipeline().compile_file(spec, tmp_path / "b")
    assert not built.cached
    assert _files(tmp_path / "a")["cached.yaml"] == _files(tmp_path / "b")["cached.yaml"]


def test_an_unwritable_cache_is_no_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("ITASC_CACHE_DIR", str(blocker / "cache"))
    built = Pipeline().compile_file(_spec(tmp_path), tmp_path / "a")
    assert not built.cached and built.library.is_file()
