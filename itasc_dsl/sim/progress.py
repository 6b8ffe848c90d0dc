"""A text progress bar for long runs, on stderr (a line every 10 % when not a terminal)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``[#####-----]  42%  t 10.5/25.0 s  wall 3.2 s  phase close`` on stderr."""

    def __init__(self, total: float, enabled: bool = True, width: int = 30):
        self.total, self.enabled, self.width = total, enabled, width
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.next = 0.0
        self.last_pct = -1

    def update(self, t: float, phase: str) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        pct = int(100 * min(1.0, t / self.total)) if self.total > 0 else 100
        if self.tty:
            if now < self.next:
                return
            self.next = now + 0.1
        elif pct // 10 == self.last_pct // 10:
            return
        self.last_pct = pct
        self._show(t, pct, now - self.t0, phase)

    def _show(self, t, pct, wall, phase, end=""):
        fill = int(self.width * pct / 100)
        line = (f"[{'#' * fill}{'-' * (self.width - fill)}] {pct:3d}%  "
                f"t {t:6.2f}/{self.total:.2f} s  wall {wall:5.1f} s  phase {phase}")
        if self.tty:
            sys.stderr.write("\r" + line + "\033[K" + end)
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def done(self, t: float, wall: float) -> None:
        if not self.enabled:
            return
        self.total = t if t > 0 else self.total
        self._show(t, 100, wall, "done", end="\n" if self.tty else "")
        sys.stderr.write(f"itascc run: {t:.2f} s simulated in {wall:.1f} s "
                         f"({t / wall if wall else 0:.1f}x real time)\n")
