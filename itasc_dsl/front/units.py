"""Units and dimensions of the spec language.

A number may carry `m`, `mm`, `cm`, `deg`, `rad`, `s`, `ms`, `X/s`, `X/s^2`, `X/s^3`, `1/s`
or `Hz`. Plain numbers
are taken as SI (metres, radians, seconds), so units are only ever *checked* when written;
writing metres where an angle is due is an error. Dimensions are exponents of
(metre, radian, second).
"""

from __future__ import annotations

import math

Dims = tuple[int, int, int]  # exponents of (metre, radian, second)
PLAIN: Dims = (0, 0, 0)
LENGTH: Dims = (1, 0, 0)
ANGLE: Dims = (0, 1, 0)
TIME: Dims = (0, 0, 1)
RATE: Dims = (0, 0, -1)
ANGULAR_VELOCITY: Dims = (0, 1, -1)
VELOCITY: Dims = (1, 0, -1)
ANGULAR_ACCELERATION: Dims = (0, 1, -2)
ACCELERATION: Dims = (1, 0, -2)

_BASE_UNITS: dict[str, tuple[float, Dims]] = {
    "m": (1.0, LENGTH),
    "cm": (1e-2, LENGTH),
    "mm": (1e-3, LENGTH),
    "rad": (1.0, ANGLE),
    "deg": (math.pi / 180.0, ANGLE),
    "s": (1.0, TIME),
    "ms": (1e-3, TIME),
}

_DIM_NAMES: dict[Dims, str] = {
    PLAIN: "a plain number",
    LENGTH: "a length (m)",
    ANGLE: "an angle (rad, deg)",
    TIME: "a time (s)",
    RATE: "a rate (1/s)",
    ANGULAR_VELOCITY: "an angular velocity (rad/s)",
    VELOCITY: "a velocity (m/s)",
    ANGULAR_ACCELERATION: "an angular acceleration (rad/s^2)",
    ACCELERATION: "an acceleration (m/s^2)",
    (0, 1, -3): "an angular jerk (rad/s^3)",
    (1, 0, -3): "a jerk (m/s^3)",
}

QUANTITY_DIMS: dict[str, Dims] = {"length": LENGTH, "angle": ANGLE, "plain": PLAIN}

FUNCTIONS = ("sin", "cos", "tan", "sqrt", "abs", "atan2")
# Functions of vectors and of frames. Not reserved as names (a frame may be called
# `origin`): a call is told apart from a name by its parentheses.
VECTOR_FUNCTIONS = ("dot", "cross", "norm", "angle")
FRAME_FUNCTIONS = ("origin", "xaxis", "yaxis", "zaxis")

def show(x: float) -> str:
    """A number for a message: 6 significant digits (SI units)."""
    return f"{x:.6g}"


def unit(text: str) -> tuple[float, Dims]:
    """Scale to SI and dimensions of a unit as the grammar lexes it."""
    if text in ("1/s", "Hz"):
        return 1.0, RATE
    if text == "%":
        return 0.01, PLAIN
    base, _, per = text.partition("/")
    scale, dims = _BASE_UNITS[base]
    if per:  # "s", "s^2" or "s^3"
        power = int(per[2:]) if per.startswith("s^") else 1
        scale /= _BASE_UNITS["s"][0] ** power
        dims = (dims[0], dims[1], dims[2] - power)
    return scale, dims


def dims_name(d: Dims) -> str:
    if d in _DIM_NAMES:
        return _DIM_NAMES[d]
    parts = [f"{u}^{e}" if e != 1 else u for u, e in zip(("m", "rad", "s"), d, strict=True)
             if e]
    return "a quantity in " + " ".join(parts)


def compatible(have: Dims, want: Dims) -> bool:
    # Plain numbers are SI in any context, and radians are plain numbers: an angle may
    # stand where a plain number is due (and the other way round).
    if have == want or have == PLAIN:
        return True
    strip = (have[0], 0, have[2]), (want[0], 0, want[2])
    return strip[0] == strip[1] and (have[1] == 0 or want[1] == 0)
