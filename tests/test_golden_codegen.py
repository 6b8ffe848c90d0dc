"""Golden files of the generated controller's own parts: the header, the manifest, and the
wrapper (tables, phase machine, QP cascade) of the reference spec. CasADi's generated
body in between is not pinned here (casadi itself is pinned in pyproject.toml, and the
numbers it computes are tested against independent oracles); its version line is
normalised. Regenerate with `make golden` and read the diff."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from itasc_dsl.pipeline import Pipeline, check_file

ROOT = Path(__file__).resolve().parent.parent
WRAPPER_START = "/* ---- problem constants and tables ---- */"


def _normalise(text: str) -> str:
    return re.sub(r"CasADi \d+\.\d+\.\d+", "CasADi X.Y.Z", text)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden_codegen")
    program, _ = check_file(ROOT / "specs" / "pinch_grasp.itasc")
    Pipeline().compile_program(program, out)
    return out


def test_header(built, golden):
    golden("codegen/pinch_grasp.h", _normalise((built / "pinch_grasp.h").read_text()))


def test_manifest(built, golden):
    text = (built / "pinch_grasp.yaml").read_text()
    text = re.sub(r"(casadi: |casadi )\d+\.\d+\.\d+", r"\g<1>X.Y.Z", text)
    golden("codegen/pinch_grasp.yaml", text)


def test_wrapper_code(built, golden):
    text = (built / "pinch_grasp.c").read_text()
    assert WRAPPER_START in text, "marker of the wrapper part missing"
    golden("codegen/pinch_grasp_wrapper.c", _normalise(text[text.index(WRAPPER_START):]))
