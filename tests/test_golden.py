"""Golden files: the IR dump of every spec in specs/ and the diagnostics of every broken
spec in tests/ui/ (NAME.itasc beside its expected NAME.stderr). Regenerate with `make golden`
and read the diff."""

from __future__ import annotations

import pytest
from cli_helpers import ROOT, itascc

SPEC_FILES = sorted((ROOT / "specs").glob("*.itasc"))
BROKEN_FILES = sorted((ROOT / "tests" / "ui").glob("*.itasc"))


@pytest.mark.parametrize("spec", SPEC_FILES, ids=lambda p: p.stem)
def test_ir_dump(spec, golden):
    run = itascc("dump", "--ir", str(spec.relative_to(ROOT)))
    assert run.code == 0, run.err
    golden(f"ir/{spec.stem}.yaml", run.out)


def test_broken_corpus_is_large_enough():
    assert len(BROKEN_FILES) >= 30


@pytest.mark.parametrize("spec", BROKEN_FILES, ids=lambda p: p.stem)
def test_diagnostics(spec, golden):
    run = itascc("check", str(spec.relative_to(ROOT)))
    assert run.code == 1, f"exit {run.code}: {run.err}"
    assert "Traceback" not in run.err and "internal error" not in run.err
    first = run.err.splitlines()[0]
    # (an error in a file the spec imports sorts by its own position, maybe first)
    assert first.startswith(f"{spec.relative_to(ROOT)}:") or first.startswith(
        "tests/ui/fragments/"), first
    golden(spec.with_suffix(".stderr"), run.err)
