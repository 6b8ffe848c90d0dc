"""The catalogue of virtual kinematic chain types: what every stage knows about a chain.

A chain links object frame o1 to object frame o2 through six elementary transforms
(``tx ty tz rx ry rz``) with feature coordinates chi (6,). This module says, in plain
Python, which chains exist and what their coordinates mean: names, quantities, the
elementary transforms, which closed-form inverse resolves them (``geometry``), the ranges
a coordinate cannot leave, and where they are singular. The checker, the feasibility
warnings, the position check and ``analyze`` read it from here; the symbolic stage
(``symbolic/features.py``) attaches the CasADi forward and inverse maps to each
``geometry``. A new chain type is one entry here and one inverse there.

Conventions (docs/kinematics.md has the derivations):

- cartesian   ``Tx(x) Ty(y) Tz(z) Rx(alpha) Ry(beta) Rz(gamma)``
- cylindrical ``Tz(h) Rz(theta) Tx(r) Rx(alpha) Ry(beta) Rz(gamma)`` (paper Fig. 4)
- spherical   ``Rz(azimuth) Ry(polar) Tz(rho) Rx(alpha) Ry(beta) Rz(gamma)``
- pose        ``Tx(x) Ty(y) Tz(z) Exp([rx, ry, rz])``: the orientation as a rotation vector
  (log map; the motions ``lx ly lz`` are its components), without gimbal lock
- custom: any six motions that are one of the above Euler chains, or three translations
  (any order) followed by three distinct rotations (any Tait-Bryan order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..errors import UnsupportedChain

__all__ = ["MOTIONS", "ChainKind", "CHAIN_KINDS", "UnsupportedChain", "resolve"]

#: the elementary motions a custom chain is written with
MOTIONS = ("tx", "ty", "tz", "rx", "ry", "rz")

_ROT = ("rx", "ry", "rz")
_ANG3 = ("angle", "angle", "angle")

Range = tuple[float, float, str]  # lowest, highest, what the coordinate is


@dataclass(frozen=True)
class ChainKind:
    """One kind of chain.

    ``coordinates`` are the default names of chi's six entries and ``quantities`` say per
    entry whether it is a ``length`` (m) or an ``angle`` (rad). ``geometry`` names the
    closed-form inverse (``cartesian``, ``cylindrical``, ``spherical`` or ``tait_bryan``);
    ``ranges`` maps a coordinate index to the interval it cannot leave; ``singular`` is
    the index of the coordinate whose zero is the chain's singular point (cylindrical
    r = 0), or None.
    """

    name: str
    coordinates: tuple[str, ...]
    quantities: tuple[str, ...]
    transforms: tuple[str, ...]
    geometry: str
    singularities: str = ""
    ranges: dict[int, Range] = field(default_factory=dict)
    singular: int | None = None
    # whether target errors of its angles wrap to (-pi, pi] (Euler angles do; the
    # components of a rotation vector must not)
    wraps: bool = True

    def index(self, coordinate: str) -> int:
        """Position of ``coordinate`` in chi; KeyError listing the valid names otherwise."""
        if coordinate not in self.coordinates:
            raise KeyError(
                f"chain type '{self.name}' has no coordinate '{coordinate}'; available: "
                + ", ".join(self.coordinates)
            )
        return self.coordinates.index(coordinate)

    @property
    def rotation_axes(self) -> tuple[int, int, int]:
        """Axes (0 = x, 1 = y, 2 = z) of the three closing rotations, in order (Euler
        chains; a ``pose`` chain's orientation is a rotation vector)."""
        return tuple("xyz".index(t[1]) for t in self.transforms[3:])  # type: ignore[return-value]


# every chain ends in three rotations; the middle one is atan2(sin, cos >= 0)
_MIDDLE = (-math.pi / 2, math.pi / 2, "the middle angle of the orientation")

CHAIN_KINDS: dict[str, ChainKind] = {
    k.name: k
    for k in (
        ChainKind(
            "cartesian", ("x", "y", "z", "alpha", "beta", "gamma"),
            ("length",) * 3 + _ANG3, ("tx", "ty", "tz") + _ROT, "cartesian",
            "beta = +-pi/2 (alpha, gamma undefined)", {4: _MIDDLE}),
        ChainKind(
            "cylindrical", ("h", "theta", "r", "alpha", "beta", "gamma"),
            ("length", "angle", "length") + _ANG3, ("tz", "rz", "tx") + _ROT, "cylindrical",
            "r = 0 (theta and the radial frame undefined); beta = +-pi/2",
            {4: _MIDDLE, 2: (0.0, math.inf, "a distance from the axis")}, singular=2),
        ChainKind(
            "spherical", ("azimuth", "polar", "rho", "alpha", "beta", "gamma"),
            ("angle", "angle", "length") + _ANG3, ("rz", "ry", "tz") + _ROT, "spherical",
            "polar = 0 or pi (azimuth undefined); rho = 0 (all angles undefined); "
            "beta = +-pi/2",
            {4: _MIDDLE, 1: (0.0, math.pi, "an angle from the z axis"),
             2: (0.0, math.inf, "a distance from the centre")}, singular=2),
        # position, then the rotation vector (axis times angle, the log map of the
        # orientation) in place of Euler angles: no gimbal lock (issue 14.1)
        ChainKind(
            "pose", ("x", "y", "z", "rx", "ry", "rz"),
            ("length",) * 3 + _ANG3, ("tx", "ty", "tz", "lx", "ly", "lz"), "pose",
            "|(rx, ry, rz)| = pi (a half turn: r and -r are the same orientation)",
            {k: (-math.pi, math.pi, "a component of a rotation vector of norm <= pi")
             for k in (3, 4, 5)}, wraps=False),
    )
}


def resolve(chain_type: str, motions: Sequence[str] = ()) -> ChainKind:
    """The kind of a chain as the spec declares it: a catalogue name, or ``custom`` with
    its six ``motions``. A custom chain equal to a catalogue chain has that chain's
    geometry (and default coordinate names); UnsupportedChain when nothing resolves it."""
    if chain_type != "custom":
        return CHAIN_KINDS[chain_type]
    kinds = tuple(str(k).lower() for k in motions)
    bad = [k for k in kinds if k not in MOTIONS]
    if len(kinds) != 6 or bad:
        raise UnsupportedChain(
            f"a chain is six elementary transforms among {', '.join(MOTIONS)}; got "
            + (", ".join(kinds) or "nothing")
        )
    name = "custom(" + ",".join(kinds) + ")"
    for ct in CHAIN_KINDS.values():
        if ct.transforms == kinds:
            return ChainKind(name, ct.coordinates, ct.quantities, kinds, ct.geometry,
                             ct.singularities, dict(ct.ranges), ct.singular)
    trans, rots = kinds[:3], kinds[3:]
    if sorted(trans) == ["tx", "ty", "tz"] and len(set(rots)) == 3 and all(r in _ROT for r in rots):
        coords = tuple(t[1] for t in trans) + ("alpha", "beta", "gamma")
        return ChainKind(name, coords, ("length",) * 3 + _ANG3, kinds, "tait_bryan",
                         "middle rotation = +-pi/2", {4: _MIDDLE})
    raise UnsupportedChain(
        f"chain {', '.join(kinds)} has no closed-form inverse; supported: the chain types "
        f"{', '.join(n for n, k in CHAIN_KINDS.items() if k.geometry != 'pose')}, or three "
        "translations followed by three distinct rotations"
    )


def position_ranges(kind: ChainKind, centre: Sequence[float], radius: float, why: str,
                    ) -> dict[int, Range]:
    """Coordinate index -> range of the position coordinates of a chain whose target
    stays within ``radius`` of ``centre`` (3,), given in the chain's source frame:
    cartesian x, y, z; cylindrical h and r; spherical rho. Empty for other chains."""
    c = centre
    if kind.geometry in ("cartesian", "pose"):
        return {k: (c[k] - radius, c[k] + radius, why) for k in range(3)}
    if kind.geometry == "cylindrical":
        rc = math.hypot(c[0], c[1])
        return {0: (c[2] - radius, c[2] + radius, why),
                2: (max(0.0, rc - radius), rc + radius, why)}
    if kind.geometry == "spherical":
        d = math.sqrt(c[0] ** 2 + c[1] ** 2 + c[2] ** 2)
        return {2: (max(0.0, d - radius), d + radius, why)}
    return {}
