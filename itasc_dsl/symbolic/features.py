"""Virtual kinematic chains (VKC): chain types, Phi(chi) and its closed-form inverse.

A chain links object frame o1 to object frame o2 through six elementary transforms with
feature coordinates chi (6,): ``T_o1_o2 = Phi(chi)``. Feature coordinates are explicit
functions of the state, ``chi = Phi^-1(T_o1_o2(q, p))``, so their Jacobians come from
CasADi's automatic differentiation. Chain conventions (docs/kinematics.md has the
derivations and the analysis of the guards):

- cartesian   ``Tx(x) Ty(y) Tz(z) Rx(alpha) Ry(beta) Rz(gamma)``
- cylindrical ``Tz(h) Rz(theta) Tx(r) Rx(alpha) Ry(beta) Rz(gamma)`` (paper Fig. 4);
  alpha, beta, gamma are relative to the radial frame after ``Tx(r)``
  (x radial outward, z along the cylinder axis)
- spherical   ``Rz(azimuth) Ry(polar) Tz(rho) Rx(alpha) Ry(beta) Rz(gamma)``;
  polar is measured from o1's z axis, the radial frame's z points away from o1's origin

The orientation part is always the intrinsic x-y-z sequence, whose gimbal lock
(beta = +-pi/2) is as far as possible from the identity relative orientation.

Singular points (r = 0, the spherical poles, rho = 0, beta = +-pi/2) never produce NaN or
Inf, in value or derivative: distances are regularised with the scale `EPS_AXIS` (1e-9 m),
and atan2 is guarded at (0, 0) with a select. Angles about an axis (theta, azimuth, polar)
keep their exact value, so their derivative grows like 1/distance near the axis, exactly as
the geometry does; fading them out (`ANGLE_FADE_EPS`) would bound it, but makes a controller
that drives r below that scale turn the hand by up to theta (docs/kinematics.md), so it is
off by default.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca

from ..model.chains import CHAIN_KINDS, ChainKind, UnsupportedChain, resolve

__all__ = [
    "CHAIN_TYPES",
    "ChainType",
    "UnsupportedChain",
    "elementary",
    "custom_chain",
    "chain_type",
    "EPS_AXIS",
    "ANGLE_FADE_EPS",
]

# Length scale (m) below which distances to an axis or point are regularised. Far below any
# robot's precision and three decades below the r ~ 1e-6 m the controller must reach.
EPS_AXIS = 1e-9

# Scale (m) within which angles about an axis are faded to 0 (bounded derivative, ~3.4/eps);
# 0 disables the fade: exact angles, derivative ~1/d. Read when a chain is resolved.
ANGLE_FADE_EPS = 0.0

# Below this squared magnitude atan2's arguments count as (0, 0): its second argument is
# replaced by 1, so value and AD derivative stay finite (CasADi's atan2' is 0/0 there).
_ATAN2_TINY2 = 1e-200

# Added inside sqrt(cos(beta)^2 + .) of the Euler extraction: finite derivative at the lock.
_EULER_EPS2 = 1e-24


@dataclass(frozen=True)
class ChainType:
    """A chain kind of the catalogue (``model/chains.py``) with its symbolic maps.

    `coordinates`, `kinds` ('length' | 'angle' per entry) and `transforms` come from the
    catalogue. `forward(chi)` maps (6, 1) SX to the (4, 4) SX T_o1_o2; `inverse(T)` maps a
    (4, 4) T_o1_o2 to the (6, 1) chi (closed form).
    """

    name: str
    coordinates: tuple[str, ...]
    kinds: tuple[str, ...]
    transforms: tuple[str, ...]
    forward: Callable[[ca.SX], ca.SX]
    inverse: Callable[[ca.SX], ca.SX]
    singularities: str = ""

    def index(self, coordinate: str) -> int:
        """Position of `coordinate` in chi; KeyError listing the valid names otherwise."""
        if coordinate not in self.coordinates:
            raise KeyError(
                f"chain type '{self.name}' has no coordinate '{coordinate}'; available: "
                + ", ".join(self.coordinates)
            )
        return self.coordinates.index(coordinate)


# --------------------------------------------------------------------------- elementary

ELEMENTARY_KINDS = ("tx", "ty", "tz", "rx", "ry", "rz")


def elementary(kind: str, value) -> ca.SX:
    """(4, 4) SX elementary transform: translation along / rotation about x, y or z."""
    v = value if isinstance(value, ca.SX) else ca.SX(value)
    T = ca.SX.eye(4)
    if kind in ("tx", "ty", "tz"):
        T["xyz".index(kind[1]), 3] = v
        return T
    if kind not in ("rx", "ry", "rz"):
        raise ValueError(
            f"unknown elementary transform '{kind}'; expected one of {', '.join(ELEMENTARY_KINDS)}"
        )
    c, s = ca.cos(v), ca.sin(v)
    i = "xyz".index(kind[1])
    j, k = (i + 1) % 3, (i + 2) % 3  # right-handed: rotation takes axis j towards axis k
    T[j, j] = c
    T[k, k] = c
    T[j, k] = -s
    T[k, j] = s
    return T


def _compose(kinds: Sequence[str], chi: ca.SX) -> ca.SX:
    chi = _col6(chi)
    T = ca.SX.eye(4)
    for i, kind in enumerate(kinds):
        T = ca.mtimes(T, elementary(kind, chi[i]))
    return T


def _col6(chi) -> ca.SX:
    chi = chi if isinstance(chi, ca.SX) else ca.SX(chi)
    if chi.numel() != 6:
        raise ValueError(f"a chain has 6 coordinates, got {chi.numel()}")
    return ca.reshape(chi, 6, 1)


def _T(T) -> ca.SX:
    T = T if isinstance(T, ca.SX) else ca.SX(T)
    if T.shape != (4, 4):
        raise ValueError(f"a pose is 4x4, got {T.shape}")
    return T


# --------------------------------------------------------------------------- guarded pieces


def _safe_atan2(y: ca.SX, x: ca.SX) -> ca.SX:
    """atan2(y, x), with x replaced by 1 where (x, y) ~ (0, 0): value 0, derivative finite."""
    xs = ca.if_else(x * x + y * y > _ATAN2_TINY2, x, 1.0)
    return ca.atan2(y, xs)


def _reg_norm(n2: ca.SX) -> ca.SX:
    """Regularised distance from its square n2 >= 0: n2 / sqrt(n2 + eps^2).

    Equals sqrt(n2) (1 - eps^2 / (2 n2) + ...) away from 0 (error eps^2 / (2 d), 5e-19 m at
    d = 1 mm), is 0 exactly at 0, smooth, and its slope in d is bounded (<= 1.07) and -> 0 at
    d = 0 (so no 0/0). Below eps it behaves like d^2 / eps: a first-order controller on it
    still converges exponentially (at half the rate, see docs/kinematics.md).
    """
    return n2 / ca.sqrt(n2 + EPS_AXIS * EPS_AXIS)


def _angle_about_axis(y: ca.SX, x: ca.SX) -> ca.SX:
    """Angle of the point (x, y) about the axis through the origin: atan2(y, x), guarded at
    the axis (value 0 there, finite derivative), optionally faded (see `_fade`)."""
    return _safe_atan2(y, x) * _fade(x * x + y * y)


def _fade(d2: ca.SX) -> ca.SX | float:
    """1 - exp(-d2 / e^2) with e = ANGLE_FADE_EPS (1 when e = 0): 0 at d = 0, 1 to machine
    precision for d > 6 e; multiplied into an angle it bounds the angle's derivative, ~1/d
    otherwise, by ~3.4 / e."""
    e = ANGLE_FADE_EPS
    if e <= 0.0:
        return 1.0
    return 1.0 - ca.exp(-d2 / (e * e))


def _rot_xyz(a, b, c) -> ca.SX:
    return ca.mtimes(
        ca.mtimes(elementary("rx", a)[:3, :3], elementary("ry", b)[:3, :3]),
        elementary("rz", c)[:3, :3],
    )


def _euler_xyz(R: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(alpha, beta, gamma) with R = Rx(alpha) Ry(beta) Rz(gamma), beta in [-pi/2, pi/2].

    R = [[cb cg, -cb sg, sb], [.., .., -sa cb], [.., .., ca cb]]. At the lock (cb = 0) alpha
    and gamma are undefined; the guards make them 0 there with finite derivatives.
    """
    cb = ca.sqrt(R[0, 0] ** 2 + R[0, 1] ** 2 + _EULER_EPS2)
    beta = ca.atan2(R[0, 2], cb)
    alpha = _safe_atan2(-R[1, 2], R[2, 2])
    gamma = _safe_atan2(-R[0, 1], R[0, 0])
    return alpha, beta, gamma


def _rz3(theta) -> ca.SX:
    return elementary("rz", theta)[:3, :3]


def _ry3(v) -> ca.SX:
    return elementary("ry", v)[:3, :3]


# --------------------------------------------------------------------------- the chains



def _cartesian_inverse(T) -> ca.SX:
    T = _T(T)
    a, b, c = _euler_xyz(T[:3, :3])
    return ca.vertcat(T[0, 3], T[1, 3], T[2, 3], a, b, c)


def _radial_distance(x: ca.SX, y: ca.SX, theta: ca.SX) -> ca.SX:
    """The distance from the axis as the projection on the radial direction of theta:
    ``x cos(theta) + y sin(theta)``.

    With the exact theta this is sqrt(x^2 + y^2), and its gradient is the radial unit
    vector (the theta term cancels: -x sin + y cos = 0). On the axis the guarded theta is
    0, so r = 0 and its gradient is o1's x axis, the radial direction of the chain's
    convention there: a controller asked to move away from the axis starts along it. A
    regularised norm (``_reg_norm``) has a zero gradient on the axis, which left a
    cylindrical chain that starts exactly at r = 0 stuck there (qdot = 0) whatever r's
    target (issue 13.15).
    """
    r = x * ca.cos(theta) + y * ca.sin(theta)
    # beyond |d| ~ 1e150 the square overflows: such a distance is a fault (an object pose
    # of 1e300), reported as NaN data (status NONFINITE_DATA) as the regularised norm did,
    # rather than a finite row bound past BIG that the cascade would take for no bound
    return ca.if_else(x * x + y * y <= 1e300, r, float("nan"))


def _cylindrical_inverse(T) -> ca.SX:
    T = _T(T)
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    theta = _angle_about_axis(y, x)
    r = _radial_distance(x, y, _safe_atan2(y, x))
    # orientation of o2 relative to the radial frame Tz(h) Rz(theta) Tx(r)
    a, b, c = _euler_xyz(ca.mtimes(_rz3(theta).T, T[:3, :3]))
    return ca.vertcat(z, theta, r, a, b, c)


def _spherical_inverse(T) -> ca.SX:
    T = _T(T)
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    d2 = x * x + y * y
    azimuth = _angle_about_axis(y, x)
    n2 = d2 + z * z
    # polar is undefined at rho = 0 like theta on the axis: guarded (and faded) the same way
    polar = _safe_atan2(_reg_norm(d2), z) * _fade(n2)
    rho = _reg_norm(n2)
    R_rad = ca.mtimes(_rz3(azimuth), _ry3(polar))
    a, b, c = _euler_xyz(ca.mtimes(R_rad.T, T[:3, :3]))
    return ca.vertcat(azimuth, polar, rho, a, b, c)


# Series of theta / sin(theta) in s2 = sin(theta)^2 (asin(s) / s), for theta < pi / 2:
# used below s2 = 1e-4, where its truncation error is below 1e-15
_ASIN_SERIES = (1.0, 1.0 / 6.0, 3.0 / 40.0, 5.0 / 112.0, 35.0 / 1152.0)
_SERIES_S2 = 1e-4
# cos(theta) below which the axis is taken from the symmetric part of R (theta > 154 deg)
_NEAR_HALF_TURN = -0.9


def rotation_vector(R: ca.SX) -> ca.SX:
    """(3, 1) rotation vector r = theta a (the log map) of a (3, 3) rotation R, |r| <= pi.

    With ``v = (R - R')^vee / 2 = sin(theta) a`` and ``c = (tr R - 1) / 2 = cos(theta)``:
    ``r = theta / sin(theta) v``, where theta / sin(theta) is a series in |v|^2 near the
    identity (no square root of 0: value and derivative exact there, where a goal is
    reached), ``atan2(|v|, c) / |v|`` in between, and, past 154 deg where v loses its
    digits, ``r = theta a`` with the axis a from the symmetric part
    ``(R + R') / 2 - c I = (1 - c) a a'`` (its largest diagonal entry's column), signed
    along v. Both branches are finite everywhere (a select picks one), and the map is
    continuous except at theta = pi, where r and -r are the same orientation.
    """
    v = 0.5 * ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = ca.fmin(ca.fmax(c, -1.0), 1.0)
    s2 = ca.sumsqr(v)
    s = ca.sqrt(ca.fmax(s2, 1e-300))
    theta = ca.atan2(s, c)
    series = sum(coef * s2**k for k, coef in enumerate(_ASIN_SERIES))
    f = ca.if_else(ca.logic_and(s2 < _SERIES_S2, c > 0), series, theta / s)
    near = v * f
    B = 0.5 * (R + R.T) - c * ca.SX.eye(3)
    d0, d1, d2 = B[0, 0], B[1, 1], B[2, 2]
    first = ca.logic_and(d0 >= d1, d0 >= d2)
    second = ca.logic_and(ca.logic_not(first), d1 >= d2)
    col = ca.if_else(first, B[:, 0], ca.if_else(second, B[:, 1], B[:, 2]))
    bkk = ca.if_else(first, d0, ca.if_else(second, d1, d2))
    axis = col / ca.sqrt(ca.fmax(bkk * (1.0 - c), 1e-300))
    axis = ca.if_else(ca.dot(axis, v) >= 0, axis, -axis)
    return ca.if_else(c < _NEAR_HALF_TURN, theta * axis, near)


def rotation_matrix(r: ca.SX) -> ca.SX:
    """(3, 3) Exp([r]x), Rodrigues' formula with series of sin(t)/t and (1 - cos t)/t^2
    near t = |r| = 0 (the inverse of ``rotation_vector``)."""
    r = ca.reshape(r, 3, 1)
    t2 = ca.sumsqr(r)
    t = ca.sqrt(ca.fmax(t2, 1e-300))
    small = t2 < 1e-8
    a = ca.if_else(small, 1.0 - t2 / 6.0, ca.sin(t) / t)
    b = ca.if_else(small, 0.5 - t2 / 24.0, (1.0 - ca.cos(t)) / ca.fmax(t2, 1e-300))
    K = ca.vertcat(ca.horzcat(0, -r[2], r[1]), ca.horzcat(r[2], 0, -r[0]),
                   ca.horzcat(-r[1], r[0], 0))
    return ca.SX.eye(3) + a * K + b * ca.mtimes(K, K)


def _pose_inverse(T) -> ca.SX:
    T = _T(T)
    return ca.vertcat(T[0, 3], T[1, 3], T[2, 3], rotation_vector(T[:3, :3]))


def _pose_forward(chi) -> ca.SX:
    chi = _col6(chi)
    T = ca.SX.eye(4)
    T[:3, 3] = chi[:3]
    T[:3, :3] = rotation_matrix(chi[3:])
    return T


def _tait_bryan_inverse(transforms: tuple[str, ...]) -> Callable[[ca.SX], ca.SX]:
    trans = transforms[:3]
    axes = ["xyz".index(r[1]) for r in transforms[3:]]

    def inverse(T):
        T = _T(T)
        p = [T["xyz".index(t[1]), 3] for t in trans]
        a, b, c = _euler_tait_bryan(T[:3, :3], axes)
        return ca.vertcat(*p, a, b, c)

    return inverse


_INVERSES: dict[str, Callable[[ca.SX], ca.SX]] = {
    "cartesian": _cartesian_inverse,
    "cylindrical": _cylindrical_inverse,
    "spherical": _spherical_inverse,
    "pose": _pose_inverse,
}


def _symbolic(kind: ChainKind) -> ChainType:
    """The catalogue entry with its forward map and the inverse of its geometry."""
    inverse = (_tait_bryan_inverse(kind.transforms) if kind.geometry == "tait_bryan"
               else _INVERSES[kind.geometry])
    return ChainType(
        name=kind.name,
        coordinates=kind.coordinates,
        kinds=kind.quantities,
        transforms=kind.transforms,
        forward=(_pose_forward if kind.geometry == "pose"
                 else lambda chi, _t=kind.transforms: _compose(_t, chi)),
        inverse=inverse,
        singularities=kind.singularities,
    )


CHAIN_TYPES: dict[str, ChainType] = {name: _symbolic(k) for name, k in CHAIN_KINDS.items()}


def custom_chain(kinds: Sequence[str]) -> ChainType:
    """A chain from six elementary transforms, e.g. ('tz', 'rz', 'tx', 'rx', 'ry', 'rz').

    A closed-form `inverse` exists when the sequence is one of the catalogue's chain
    types, or three translations (any order: they commute) followed by three distinct
    rotations (any Tait-Bryan order, extracted in closed form). Anything else raises
    UnsupportedChain (``model.chains.resolve`` decides); a Newton resolution from the
    previous value is future work.
    """
    return _symbolic(resolve("custom", kinds))


def chain_type(chain_type_name: str, motions: Sequence[str] = ()) -> ChainType:
    """The symbolic chain of an IR chain (its type name, and motions when custom)."""
    return _symbolic(resolve(chain_type_name, motions))


def _euler_tait_bryan(R: ca.SX, axes: Sequence[int]) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Angles (a, b, c) of R = R_i(a) R_j(b) R_k(c) for distinct axes i, j, k.

    With e = +1 for an even permutation (x-y-z and its cyclic shifts) and -1 otherwise:
    R[i, k] = e sin b, R[j, k] = -e sin a cos b, R[k, k] = cos a cos b,
    R[i, j] = -e cos b sin c, R[i, i] = cos b cos c.
    """
    i, j, k = axes
    e = 1.0 if (j - i) % 3 == 1 else -1.0
    cb = ca.sqrt(R[i, i] ** 2 + R[i, j] ** 2 + _EULER_EPS2)
    b = ca.atan2(e * R[i, k], cb)
    a = _safe_atan2(-e * R[j, k], R[k, k])
    c = _safe_atan2(-e * R[i, j], R[i, i])
    return a, b, c
