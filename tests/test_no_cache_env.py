"""`itascc compile --no-cache` run in-process leaves the caller's environment as it was:
the option turns the cache off through ITASC_NO_CACHE for the one command (the parser's
cache reads it too) and must not turn it off for everything the caller does afterwards."""

from __future__ import annotations

import os

import pytest

from tests.cli_helpers import itascc


@pytest.mark.parametrize("before", [None, "0"])
def test_no_cache_restores_the_environment(tmp_path, monkeypatch, before):
    if before is None:
        monkeypatch.delenv("ITASC_NO_CACHE", raising=False)
    else:
        monkeypatch.setenv("ITASC_NO_CACHE", before)
    # a missing spec: the command fails after setting the variable, quickly
    run = itascc("compile", str(tmp_path / "missing.itasc"), "-o", str(tmp_path / "out"),
                 "--no-cache")
    assert run.code == 1 and "missing.itasc" in run.err
    assert os.environ.get("ITASC_NO_CACHE") == before
