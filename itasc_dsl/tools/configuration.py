"""A joint configuration written on the command line (``itascc analyze --q ...``).

Either N comma-separated values in joint order, or JOINT=VALUE items changing the spec's
initial configuration; a value is SI (rad, m) or carries a unit (``30deg``, ``5mm``).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UsageError
from ..front import ir


class BadConfiguration(UsageError):
    """A ``--q`` that does not name a configuration of the spec; the message says why."""


# ---- the report -----------------------------------------------------------------------------


_UNITS = {"rad": (1.0, "angle"), "deg": (math.pi / 180.0, "angle"), "m": (1.0, "length"),
          "cm": (0.01, "length"), "mm": (0.001, "length")}


def parse_configuration(text: str, program: ir.TaskProgram) -> np.ndarray:
    """``--q`` text -> q (n,) in SI units.

    Forms: ``initial`` (the spec's initial configuration); n comma-separated values in
    joint order (rad or m, or with a unit: ``30deg``, ``5 mm``); ``JOINT=VALUE`` items that
    change single joints of the initial configuration (``arm_j2=40deg,arm_j4=-1.2``), also
    after ``initial`` or after the n values.
    """
    from ..front.diagnostics import did_you_mean

    joints = program.joints
    names = [j.name for j in joints]
    q = np.array([j.initial for j in joints], dtype=float)
    items = [s.strip() for s in text.split(",")]
    if not text.strip() or any(not s for s in items):
        raise BadConfiguration(f"--q: empty value in `{text}`; give `initial`, "
                               f"{len(joints)} comma-separated values, or JOINT=VALUE items")
    positional = [s for s in items if "=" not in s and s != "initial"]
    for s in positional:
        number = _split_unit(s)[0]
        try:
            ok = math.isfinite(float(number))
        except ValueError:
            raise BadConfiguration(f"--q: `{s}` is not a number (nor `initial`, `solved` or "
                                   "JOINT=VALUE)") from None
        if not ok:
            raise BadConfiguration(f"--q: `{s}` is not a finite number")
    if positional and len(positional) != len(joints):
        shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
        raise BadConfiguration(f"--q: expected {len(joints)} joint values ({shown}) in "
                               f"joint order, got {len(positional)}")
    if positional and any(s == "initial" for s in items):
        raise BadConfiguration("--q: `initial` and a full list of values exclude each other")
    k = 0
    named: set[str] = set()
    for item in items:
        if item == "initial":
            continue
        if "=" in item:
            name, _, value = (s.strip() for s in item.partition("="))
            if name not in names:
                raise BadConfiguration(f"--q: no joint `{name}`" + did_you_mean(name, names))
            if name in named:
                raise BadConfiguration(f"--q: joint `{name}` is given twice")
            named.add(name)
            at = names.index(name)
        else:
            at, value = k, item
            k += 1
        q[at] = _joint_value(value, joints[at])
    return q


def _split_unit(text: str) -> tuple[str, str | None]:
    """``"30 deg"`` -> ``("30", "deg")``; no (known) unit: ``(text, None)``."""
    body = text.strip()
    for unit in sorted(_UNITS, key=len, reverse=True):
        head = body[: -len(unit)].rstrip()
        if body.endswith(unit) and head and head[-1] in "0123456789.":
            return head, unit
    return body, None


def _joint_value(text: str, joint: ir.Joint) -> float:
    number, unit = _split_unit(text)
    scale = 1.0
    if unit is not None:
        factor, quantity = _UNITS[unit]
        if quantity != joint.quantity:
            kind = "an angle" if joint.quantity == "angle" else "a length"
            raise BadConfiguration(f"--q: joint `{joint.name}` is {kind}, not `{unit}` "
                                   f"(`{text}`)")
        scale = factor
    try:
        v = float(number)
    except ValueError:
        raise BadConfiguration(f"--q: `{text}` is not a number (joint `{joint.name}`)") from None
    if not math.isfinite(v):
        raise BadConfiguration(f"--q: `{text}` is not a finite number (joint `{joint.name}`)")
    return v * scale


# ---- the analysis ---------------------------------------------------------------------------
