"""The catalogue of configuration index kinds (``index NAME: KIND ...``), in plain Python.

The checker reads the names and options from here; ``symbolic/indices.py`` attaches the
CasADi expression of each kind.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["IndexKind", "INDEX_KINDS", "DEFAULT_DAMPING"]

#: damping of J J' (lambda in J J' + lambda^2 I) when the spec gives none
DEFAULT_DAMPING = 1e-3


@dataclass(frozen=True)
class IndexKind:
    name: str
    description: str
    requires: tuple[str, ...] = ("of", "along")  # options the statement must give
    allows: tuple[str, ...] = ("of", "in", "along", "using", "weights", "damping")


INDEX_KINDS: dict[str, IndexKind] = {
    "manipulability": IndexKind(
        "manipulability",
        "directional manipulability 1/m_x^2 = x' (J^+)' J^+ x (paper eq. 16)"),
    "yoshikawa": IndexKind(
        "yoshikawa",
        "Yoshikawa's manipulability measure sqrt(det(J W^-1 J' + lambda^2 I)), the volume "
        "of the velocity ellipsoid (with fewer than six joints sqrt(det(W^-1/2 J' J W^-1/2 "
        "+ lambda^2 I))); larger is better",
        requires=("of",), allows=("of", "in", "using", "weights", "damping")),
}
