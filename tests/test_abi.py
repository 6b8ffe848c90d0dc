"""The ABI table (itasc_dsl/backend/abi.py) is the one source of status codes and entry
points: the built header, the library's status_name, the manifest, the ctypes bindings
and docs/abi.md all agree with it; a library that does not belong to its manifest is
refused."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from itasc_dsl import runtime
from itasc_dsl.backend import abi
from itasc_dsl.backend.build import find_cc
from itasc_dsl.errors import ControllerLoadError
from itasc_dsl.pipeline import Pipeline

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "specs" / "models" / "lwr_sdh.xml"


def _spec(tmp: Path, name: str, target: str) -> Path:
    path = tmp / f"{name}.itasc"
    path.write_text(f'task abi_probe\nrobot lwr from "{MODEL}"\n'
                    f"constraint c: q.arm_j4 -> {target} deg\n")
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("abi")
    Pipeline().compile_file(_spec(tmp, "a", "-30"), tmp / "a")
    return tmp / "a"


def test_header_and_library_agree_with_the_table(built, tmp_path):
    """A C program includes the built header and prints every enum value and every
    status_name() string: both must be the table's."""
    lines = [f'printf("%d %s\\n", ABI_PROBE_{s.name}, abi_probe_status_name(ABI_PROBE_{s.name}));'
             for s in abi.STATUS]
    src = tmp_path / "probe.c"
    src.write_text('#include <stdio.h>\n#include "abi_probe.h"\nint main(void) {\n'
                   + "\n".join(lines)
                   + '\nprintf("%d %s\\n", abi_probe_abi_version(), abi_probe_build_id());'
                   + "\nreturn 0;\n}\n")
    exe = tmp_path / "probe"
    subprocess.run([find_cc(), "-std=c99", "-Wall", "-Werror", "-I", str(built), str(src),
                    "-L", str(built), "-labi_probe", f"-Wl,-rpath,{built}", "-o", str(exe)],
                   check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")
    for s, line in zip(abi.STATUS, out, strict=False):
        assert line == f"{s.value} {s.name.lower()}"
    manifest = yaml.safe_load((built / "abi_probe.yaml").read_text())
    assert out[len(abi.STATUS)] == f"{abi.ABI_VERSION} {manifest['build_id']}"
    header = (built / "abi_probe.h").read_text()
    for e in abi.ENTRY_POINTS:
        assert re.search(rf"\babi_probe_{e.suffix}\(", header), e.suffix


def test_manifest_and_bindings_agree_with_the_table(built):
    manifest = yaml.safe_load((built / "abi_probe.yaml").read_text())
    assert manifest["abi_version"] == abi.ABI_VERSION
    assert manifest["status_codes"] == {s.name.lower(): {"value": s.value, "meaning": s.meaning}
                                        for s in abi.STATUS}
    ctl = runtime.load_controller(built)
    assert ctl.status_names == {s.value: s.name.lower() for s in abi.STATUS}
    for e in abi.ENTRY_POINTS:
        fn = getattr(ctl, f"_{e.suffix}")
        assert fn.restype == abi.ctypes_type(e.returns)


def test_docs_list_every_status_and_entry_point():
    text = (ROOT / "docs" / "abi.md").read_text()
    for s in abi.STATUS:
        assert re.search(rf"^\| {s.value} \| {s.name}\b", text, re.M), s.name
    for e in abi.ENTRY_POINTS:
        assert f"<name>_{e.suffix}(" in text, e.suffix


def test_a_library_from_another_build_is_refused(built, tmp_path):
    """The library of one build beside the manifest of another (what an interrupted
    rebuild leaves): load_controller refuses it instead of stepping it."""
    other = tmp_path / "b"
    Pipeline().compile_file(_spec(tmp_path, "b", "-40"), other)
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(built / "abi_probe.yaml", mixed / "abi_probe.yaml")
    shutil.copy(other / "libabi_probe.so", mixed / "libabi_probe.so")
    with pytest.raises(ControllerLoadError, match="different builds"):
        runtime.load_controller(mixed)
