"""Shared test fixtures: the repository root and golden-file comparison.

Golden files are compared byte for byte and rewritten only with ``--update-golden``
(or ``make golden``); read the diff before committing it. They live in tests/golden/
(IR dumps, generated code) and, for the ui cases, beside their spec: tests/ui/NAME.itasc
and its expected stderr tests/ui/NAME.stderr (rustc's tests/ui layout).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

# MuJoCo picks its OpenGL back end when first imported; a plain `pytest` (no display)
# renders only offscreen through EGL, as make test and CI do.
os.environ.setdefault("MUJOCO_GL", "egl")

# Builds share one cache per test session (itasc_dsl/backend/cache.py): the QP kernel is
# compiled once, and no test sees the user's cache or another session's.
if "ITASC_CACHE_DIR" not in os.environ:
    os.environ["ITASC_CACHE_DIR"] = tempfile.mkdtemp(prefix="itasc-test-cache-")
    atexit.register(shutil.rmtree, os.environ["ITASC_CACHE_DIR"], True)

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
GOLDEN = ROOT / "tests" / "golden"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite golden files from the current output")


@pytest.fixture
def golden(request: pytest.FixtureRequest):
    update = request.config.getoption("--update-golden")

    def compare(relative: str | Path, text: str) -> None:
        """``relative`` to tests/golden/, or a path (a ui case's expected output)."""
        path = relative if isinstance(relative, Path) else GOLDEN / relative
        if update:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            return
        assert path.is_file(), f"missing golden file {path}; run `make golden`"
        expected = path.read_text(encoding="utf-8")
        assert text == expected, f"output differs from {path} (run `make golden` to update)"

    return compare
