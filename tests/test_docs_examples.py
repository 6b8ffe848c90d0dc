"""Every ```itasc example of docs/language.md and docs/coming-from.md passes `itascc check`
(saved beside a copy of specs/models and examples/specs/models, where their robot paths
resolve), and is in canonical layout."""

from __future__ import annotations

import re
import shutil

import pytest
from cli_helpers import ROOT, itascc

DOCS = [ROOT / "docs" / "language.md", ROOT / "docs" / "coming-from.md"]


def _examples():
    for doc in DOCS:
        if not doc.is_file():
            continue
        text = doc.read_text(encoding="utf-8")
        for k, m in enumerate(re.finditer(r"```itasc\n(.*?)```", text, re.S)):
            yield pytest.param(m.group(1), id=f"{doc.stem}-{k}")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("docs_examples")
    shutil.copytree(ROOT / "specs" / "models", d / "models")
    for extra in (ROOT / "examples" / "specs" / "models").iterdir():  # rover_arm.urdf, ...
        if not (d / "models" / extra.name).exists():
            shutil.copy(extra, d / "models" / extra.name)
    return d


@pytest.mark.slow
@pytest.mark.parametrize("text", list(_examples()))
def test_example_checks_and_is_canonical(text, folder, request):
    spec = folder / f"{request.node.callspec.id}.itasc"
    spec.write_text(text, encoding="utf-8")
    run = itascc("check", str(spec))
    assert run.code == 0, run.err
    assert itascc("fmt", "--check", str(spec)).code == 0, itascc("fmt", str(spec)).out
