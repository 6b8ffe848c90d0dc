"""Tunable values: the numbers of a checked program that the generated C reads from a
table instead of folding them into the CasADi code.

    split = split_program(program)
    split.program      # the program with every tunable constraint value a TunableRef
    split.values       # (NT,) their values, SI units, in table order
    split.velocity     # joint index -> table index of its velocity limit
    split.limit_gain   # table index of `limits { gain ... }`'s value, or None
    structure_plain(split)  # the program as plain data, tunable values and spans blanked

Tunable (one table entry each, in program order): the gains of equality and band
constraints (per output, `gain [..]`), the start and end of equality targets with a
constant, ramp or smooth profile, the finite bounds of bands, the velocity limit of every
joint of q when qdot is q's rate, and the position-limit gain. Everything else stays
folded: a value of 0 (a zero gain or a zero target would let CasADi drop terms, and a
value that becomes 0 must be a different build), infinite bounds (one-sided bands),
durations, speeds, waypoints, weights, dampings, conditions, rate constraints, and
expressions of runtime parameters.

``structure_plain`` is what the structure-keyed build cache hashes (backend/retune.py):
two programs with the same plain structure lower to the same CasADi functions of the
table, so a build of one serves the other with only the table changed. It is taken from
the checked IR, not from the text, so whatever the checker folds or decides from a value
(a unit, a constant expression, a one-sided band) is part of the structure.

Plain Python: decided after the checker and before CasADi is imported.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from . import ir
from .irdump import to_plain

__all__ = ["TUNABLE", "TunableSplit", "split_program", "structure_plain", "is_tunable_ref"]

#: the parameter name of a table entry (no spec can write it: not an identifier)
TUNABLE = "%tunable"


def is_tunable_ref(e: object) -> bool:
    """Whether ``e`` is a reference to entry ``e.index`` of the table."""
    return isinstance(e, ir.ParamRef) and e.name == TUNABLE


@dataclass(frozen=True)
class TunableSplit:
    """A program with its tunable values taken out (see the module docstring)."""

    program: ir.TaskProgram
    values: tuple[float, ...]
    velocity: tuple[tuple[int, int], ...] = ()  # (joint index, table index)
    limit_gain: int | None = None

    @property
    def velocity_of(self) -> dict[int, int]:
        return dict(self.velocity)

    def __len__(self) -> int:
        return len(self.values)


def _foldable(e: ir.Expr) -> float | None:
    """The value of a literal that may become a table entry, else None."""
    if not isinstance(e, ir.Num):
        return None
    v = float(e.value)
    return v if math.isfinite(v) and v != 0.0 else None


class _Table:
    def __init__(self) -> None:
        self.values: list[float] = []

    def take(self, e: ir.Expr) -> ir.Expr:
        v = _foldable(e)
        if v is None:
            return e
        self.values.append(v)
        return ir.ParamRef(TUNABLE, len(self.values) - 1)

    def number(self, v: float) -> int | None:
        if not (math.isfinite(v) and v != 0.0):
            return None
        self.values.append(float(v))
        return len(self.values) - 1


def _constraint(c: ir.Constraint, t: _Table) -> ir.Constraint:
    if c.rate is not None or not c.enabled:
        return c
    changes: dict[str, Any] = {"gain": t.take(c.gain)}
    if c.gains is not None:
        changes["gains"] = tuple(t.take(g) for g in c.gains)
    if c.kind == "equality" and c.target is not None and c.target.profile in (
            "constant", "ramp", "smooth"):
        start = tuple(t.take(e) for e in c.target.start)
        # a constant's end is its start: the same entry
        end = start if c.target.profile == "constant" else tuple(
            t.take(e) for e in c.target.end)
        changes["target"] = dataclasses.replace(c.target, start=start, end=end)
    if c.kind == "band" and c.lower is not None and c.upper is not None:
        changes["lower"] = tuple(t.take(e) for e in c.lower)
        changes["upper"] = tuple(t.take(e) for e in c.upper)
    return dataclasses.replace(c, **changes)


def split_program(program: ir.TaskProgram) -> TunableSplit:
    """Take the tunable values out of a checked program (module docstring)."""
    t = _Table()
    constraints = tuple(_constraint(c, t) for c in program.constraints)
    velocity = []
    if program.trivial_velocities:  # qdot is q's rate: joint j's limit bounds qdot_j
        for i, j in enumerate(program.joints):
            k = t.number(j.velocity) if not j.locked else None
            if k is not None:
                velocity.append((i, k))
    limit_gain = t.number(program.limit_gain)
    return TunableSplit(dataclasses.replace(program, constraints=constraints),
                        tuple(t.values), tuple(velocity), limit_gain)


def _strip_spans(x: Any) -> Any:
    """to_plain's output without source positions (an edit moves the columns after it)."""
    if isinstance(x, dict):
        return {k: _strip_spans(v) for k, v in x.items() if k != "at"}
    if isinstance(x, list):
        return [_strip_spans(v) for v in x]
    return x


def structure_plain(split: TunableSplit) -> Any:
    """The split program as plain data with the table's values and every span left out:
    what lowering and synthesis make of it, except the table. The robot models are
    not in it (their files are hashed by the cache)."""
    pr = split.program
    blank = split.velocity_of
    joints = tuple(dataclasses.replace(j, velocity=f"{TUNABLE}[{blank[i]}]") if i in blank
                   else j for i, j in enumerate(pr.joints))
    gain: object = (pr.limit_gain if split.limit_gain is None
                    else f"{TUNABLE}[{split.limit_gain}]")
    plain = to_plain(dataclasses.replace(pr, joints=joints, limit_gain=gain))
    return _strip_spans(plain)
