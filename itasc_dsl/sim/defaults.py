"""Defaults shared by the simulations (the MuJoCo loop and the kinematic one).

Kept apart from ``sim/loop.py`` so that a simulation without MuJoCo
(``sim/kinematic.py``) can use the same duration rule without importing it.
"""

from __future__ import annotations

__all__ = ["HOLD_TIME_S", "MAX_DURATION_S", "CONTROL_RATE_HZ", "run_end"]

# time the last phase runs before the default duration ends
HOLD_TIME_S = 6.0  # the last phase (lift: a 4 s move, then holding) runs this long
# default duration if the last phase is never reached (a stalled controller)
MAX_DURATION_S = 40.0
# the default control rate (Hz) of both simulations
CONTROL_RATE_HZ = 1000.0


def run_end(last_phase_start: float) -> float:
    """End time (s) of a run with the default duration, once the last phase has started
    at ``last_phase_start`` (s): it runs ``HOLD_TIME_S``, but the run never exceeds
    ``MAX_DURATION_S``."""
    return min(MAX_DURATION_S, last_phase_start + HOLD_TIME_S)
