"""The sweep's progress line on stderr: runs done, successes so far, rate and ETA."""

from __future__ import annotations

import sys
import time

__all__ = ["SweepProgress"]


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class SweepProgress:
    """``[#######-------] 57/200 runs  success 55/57 (96.5 %)  errors 1  24.1 runs/min
    ETA 5m56s`` on stderr: redrawn in place on a terminal, a line per 10 % otherwise.
    ``done`` and ``success`` start at the rows a resumed sweep already has; the rate and
    the ETA count only the runs of this session."""

    def __init__(self, total: int, done: int = 0, success: int = 0, enabled: bool = True,
                 width: int = 24):
        self.total, self.done, self.success = total, done, success
        self.problems = 0
        self.enabled, self.width = enabled, width
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.start_done = done
        self.last_decile = -1
        self.next_draw = 0.0

    def row(self, row: dict) -> None:
        self.done += 1
        self.success += row.get("outcome") == "success"
        self.problems += row.get("outcome") in ("error", "timeout", "crash")
        self.draw(force=not self.tty)

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        fill = int(self.width * frac)
        now = self.done - self.start_done
        dt = time.perf_counter() - self.t0
        rate = 60.0 * now / dt if dt > 0 and now else 0.0
        eta = _clock((self.total - self.done) / rate * 60.0) if rate else "-"
        pct = f" ({100.0 * self.success / self.done:.1f} %)" if self.done else ""
        return (f"[{'#' * fill}{'-' * (self.width - fill)}] {self.done}/{self.total} runs  "
                f"success {self.success}/{self.done}{pct}  errors {self.problems}  "
                f"{rate:.1f} runs/min  elapsed {_clock(dt)}  ETA {eta}")

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            if now < self.next_draw and not force:
                return
            self.next_draw = now + 0.5
            sys.stderr.write("\r" + self.line() + "\033[K")
        else:
            decile = int(10 * self.done / self.total) if self.total else 10
            if decile == self.last_decile:
                return
            self.last_decile = decile
            sys.stderr.write(self.line() + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            sys.stderr.write("\r" + self.line() + "\033[K\n")
            sys.stderr.flush()
