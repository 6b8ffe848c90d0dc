"""Property test: whatever the text, `check` reports located errors and never crashes.

2,000 mutants of the specs in specs/ (and of the broken corpus) go through the parser
and the checker in-process; every outcome must be success or SpecErrors whose
diagnostics all carry a line and a column inside the text, and no input may take
longer than a second.
"""

from __future__ import annotations

import random
import time
import traceback
from pathlib import Path

import pytest
from mutate import mutate

from itasc_dsl.errors import SpecErrors
from itasc_dsl.front.check import check
from itasc_dsl.front.parser import parse, source_from_bytes

# 2,000 mutants through the checker: the slow lane (test_fuzz keeps a short campaign fast)
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
N_MUTANTS = 2000


def _seeds(folder: Path) -> list[tuple[Path, str]]:
    files = sorted(folder.glob("*.itasc"))
    out = []
    for f in files:
        try:
            out.append((f, f.read_text(encoding="utf-8")))
        except UnicodeDecodeError:
            continue
    return out


def run_one(path: Path, text: str) -> str | None:
    """None when the outcome is acceptable, else a description of the failure."""
    name = str(path.relative_to(ROOT))
    try:
        source = source_from_bytes(text.encode("utf-8", "surrogatepass"), name, path)
        check(parse(source), source)
    except SpecErrors as e:
        n_lines = text.count("\n") + 1
        for d in e.diagnostics:
            if not (1 <= d.span.line <= n_lines + 1 and d.span.column >= 1):
                return f"diagnostic outside the text: {d.span} {d.message}"
            if not d.message:
                return f"empty diagnostic at {d.span}"
    except Exception:  # noqa: BLE001 - this is what the test looks for
        return traceback.format_exc(limit=6)
    return None


def test_mutants_never_crash_the_checker():
    rng = random.Random(20261212)
    # Half the mutants come from the valid specs, which reach deeper into the checker.
    valid, broken = _seeds(ROOT / "specs"), _seeds(ROOT / "tests" / "ui")
    failures: list[str] = []
    slow: list[tuple[float, str]] = []
    for i in range(N_MUTANTS):
        seeds = valid if i % 2 == 0 else broken
        path, text = seeds[(i // 2) % len(seeds)]
        mutant = mutate(text, rng)
        t0 = time.perf_counter()
        problem = run_one(path, mutant)
        dt = time.perf_counter() - t0
        if dt > 1.0:
            slow.append((dt, mutant[:200]))
        if problem is not None:
            failures.append(f"--- mutant {i} of {path.name}:\n{mutant[:400]}\n{problem}")
    assert not failures, f"{len(failures)} crashes; first:\n" + "\n".join(failures[:3])
    assert not slow, f"{len(slow)} slow inputs; first: {slow[0]}"
