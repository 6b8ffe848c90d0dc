"""Traces of runs: ``trace.csv`` (one row per control step) and ``run.json`` (summary).

The column contract is in docs/architecture.md ("Trace CSV"). Nothing here imports
MuJoCo, so figures and analyses of finished runs load fast.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Trace", "load_trace", "load_state", "write_state"]


def write_state(path: Path, summary: dict) -> None:
    """Write a run's summary numbers (``run.json``)."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=1)


@dataclass
class Trace:
    """A trace CSV loaded as columns: ``tr["grasp.r"]`` (float array), ``tr.phase``,
    ``tr.status`` (lists of str)."""

    columns: list[str]
    data: dict[str, np.ndarray]
    phase: np.ndarray
    status: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    @property
    def t(self) -> np.ndarray:
        return self.data["t"]

    def phase_start(self, name: str) -> float | None:
        idx = np.nonzero(self.phase == name)[0]
        return float(self.t[idx[0]]) if idx.size else None


def load_trace(path) -> Trace:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = list(zip(*body, strict=True)) if body else [[] for _ in header]
    data = {}
    phase = status = np.array([], dtype=object)
    for name, col in zip(header, cols, strict=True):
        if name == "phase":
            phase = np.array(col, dtype=object)
        elif name == "status":
            status = np.array(col, dtype=object)
        else:
            data[name] = np.array(col, dtype=float)
    return Trace(header, data, phase, status)


def load_state(path) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.load(f)
