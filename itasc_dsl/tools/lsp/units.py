"""The checker's units, seen from the language server (the one place that imports them).

``unit()`` (a unit's SI scale and dimensions) and ``dims_name()`` (words for dimensions)
are the checker's own, from ``itasc_dsl/front/units.py``, imported lazily in ``_impl``:
should they move again, that import is the one line to change.
"""

from __future__ import annotations

import functools
from types import ModuleType

Dims = tuple[int, int, int]  # exponents of (metre, radian, second)

#: every unit the grammar's UNIT terminal accepts, as written
UNIT_WORDS = ("m", "cm", "mm", "rad", "deg", "s", "ms", "1/s", "m/s", "cm/s", "mm/s",
              "rad/s", "deg/s", "m/s^2", "rad/s^2", "deg/s^2", "m/s^3", "rad/s^3",
              "deg/s^3", "%")


@functools.cache
def _impl() -> ModuleType:
    from ...front import units as module

    return module


def unit(text: str) -> tuple[float, Dims]:
    """SI scale and dimensions of a unit as written (``deg`` -> (pi/180, (0, 1, 0)))."""
    scale, dims = _impl().unit(text)
    return float(scale), tuple(dims)  # type: ignore[return-value]


def dims_name(dims: Dims) -> str:
    """Words for dimensions: ``a length (m)``, ``a rate (1/s)``."""
    return str(_impl().dims_name(dims))


def si_symbol(dims: Dims) -> str:
    """The SI unit of dimensions, as a value is shown next to it: ``m``, ``rad/s``, ``1/s``;
    "" for a plain number."""
    num = [u if e == 1 else f"{u}^{e}" for u, e in zip(("m", "rad"), dims[:2], strict=True)
           if e > 0]
    den = [u if e == -1 else f"{u}^{-e}" for u, e in zip(("m", "rad"), dims[:2], strict=True)
           if e < 0]
    s = dims[2]
    if s > 0:
        num.append("s" if s == 1 else f"s^{s}")
    elif s < 0:
        den.append("s" if s == -1 else f"s^{-s}")
    top = " ".join(num) or ("1" if den else "")
    return top + ("/" + " ".join(den) if den else "")
