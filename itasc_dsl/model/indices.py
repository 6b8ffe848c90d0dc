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


INDEX_KINDS: dict[str, IndexKind] = {
    "manipulability": IndexKind(
        "manipulability",
        "directional manipulability 1/m_x^2 = x' (J^+)' J^+ x (paper eq. 16)"),
}
