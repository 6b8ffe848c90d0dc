"""Run functions for tests/test_sweep.py that fail the way a real run can fail: the local
backend runs them in its worker processes in place of ``runner.execute``."""

from __future__ import annotations

import ctypes

from itasc_dsl.tools.sweep.runner import execute


def segfault_on_run_1(task, settings):
    """Run 1 dies of a segfault (a read at address 0), as a broken controller would; the
    others are ordinary runs."""
    if task.run.index == 1:
        ctypes.string_at(0)
    return execute(task, settings)
