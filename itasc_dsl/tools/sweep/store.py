"""The results file: one CSV row per run, appended and flushed as each run finishes.

Only the sweep's own process writes it (never a worker), one whole line per row, so a
kill leaves at most a last line cut short, which :func:`open_results` drops. Resuming
reads the rows back: a row counts for its run when its ``key`` (a hash of everything the
run's result depends on) is the key the run has now; a file whose rows belong to another
sweep is refused rather than mixed. A run with several rows (redone with ``--redo``)
takes its last one.

Columns, in order: ``run``, ``key``, ``spec_hash``, ``seed``, the inputs by name
(``pose.glass.x`` ...), ``outcome``, ``reason``, the summary numbers (``final_phase``,
``steps``, ``duration_s``, ``joint_limit_violations``, ``joint_limit_max_excess_rad``,
``violating_joints``, ``phase_starts``, ``status_counts``, ``status_by_phase``), the
metrics by name, and ``wall_s``, the only column that depends on the machine. Numbers
are written with ``repr`` (every bit kept), missing values as empty cells.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from ...errors import UsageError

__all__ = ["SUMMARY_COLUMNS", "WALL_COLUMNS", "columns", "run_key", "format_cell",
           "ResultsFile", "open_results", "read_rows"]

SUMMARY_COLUMNS = ("final_phase", "steps", "duration_s", "joint_limit_violations",
                   "joint_limit_max_excess_rad", "violating_joints", "phase_starts",
                   "status_counts", "status_by_phase")
WALL_COLUMNS = ("wall_s",)


def columns(inputs: Sequence[str], metrics: Sequence[str]) -> list[str]:
    return (["run", "key", "spec_hash", "seed", *inputs, "outcome", "reason",
             *SUMMARY_COLUMNS, *metrics, *WALL_COLUMNS])


def run_key(parts: Mapping) -> str:
    """A short hash of what a run's result depends on (a JSON-able mapping)."""
    text = json.dumps(parts, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def format_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the complete rows of a results file (a cut last line ignored)."""
    text = Path(path).read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(text))
    rows = list(reader)
    if not rows:
        return [], []
    header = rows[0]
    return header, [dict(zip(header, r, strict=True)) for r in rows[1:] if len(r) == len(header)]


class ResultsFile:
    """An open results file to append rows to (see the module docstring)."""

    def __init__(self, path: Path, header: list[str]):
        self.path = Path(path)
        self.header = header
        self._f = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115
        self._w = csv.writer(self._f, lineterminator="\n")

    def append(self, row: Mapping) -> None:
        self._w.writerow([format_cell(row.get(c)) for c in self.header])
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_results(path: Path, header: list[str], keys: Mapping[int, str], *,
                 fresh: bool = False) -> tuple[ResultsFile, dict[int, dict[str, str]]]:
    """Open ``path`` for appending; returns it and the rows already there, by run index.

    ``keys``: run index -> the key it has now. Raises ``UsageError`` when the file holds
    rows of another sweep (another header, or a run whose key differs), unless ``fresh``
    (start over: the file is replaced)."""
    path = Path(path)
    done: dict[int, dict[str, str]] = {}
    new = fresh or not path.exists()
    if not new:
        old_header, rows = read_rows(path)
        new = not old_header  # empty, or killed while its header was written
    if not new:
        if old_header != header:
            raise UsageError(f"{path} holds the results of another sweep (its columns "
                             "differ); give another --out, or --fresh to start over")
        for row in rows:
            try:
                i = int(row["run"])
            except ValueError:
                continue
            if keys.get(i) != row["key"]:
                raise UsageError(f"{path}: run {i} was recorded with other inputs (the spec, "
                                 "its models, the generated controller, the scene or the "
                                 "description changed); give another --out, or --fresh to "
                                 "start over")
            done[i] = row
        # drop a cut last line so that appended rows start on a line of their own
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(path, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
    if new:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="", encoding="utf-8") as f:
            csv.writer(f, lineterminator="\n").writerow(header)
    return ResultsFile(path, header), done
