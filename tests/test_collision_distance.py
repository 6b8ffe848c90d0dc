"""Signed distances between collision shapes (symbolic/distance.py) against two
independent implementations, Pinocchio's collision library coal (GJK/EPA) and MuJoCo's
mj_geomDistance; their derivatives against finite differences; finite values at
touching, parallel and deeply penetrating configurations. docs/collision.md quotes the
numbers these tests measure."""

from __future__ import annotations

import itertools
import zlib

import casadi as ca
import numpy as np
import pytest

from itasc_dsl.symbolic.distance import distance, distance_function, method, place

coal = pytest.importorskip("coal")
mujoco = pytest.importorskip("mujoco")

SIZES = {"sphere": (0.05,), "capsule": (0.04, 0.1), "cylinder": (0.04, 0.1),
         "box": (0.06, 0.04, 0.1), "plane": ()}
PAIRS = [(a, b) for a, b in itertools.combinations_with_replacement(SIZES, 2)
         if not a == b == "plane"]
EXACT = [p for p in PAIRS if method(*p) and "enclosing capsule" not in method(*p)]


def _coal_shape(kind, size):
    if kind == "sphere":
        return coal.Sphere(size[0])
    if kind == "capsule":
        return coal.Capsule(size[0], 2 * size[1])
    if kind == "cylinder":
        return coal.Cylinder(size[0], 2 * size[1])
    if kind == "box":
        return coal.Box(*[2 * s for s in size])
    return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)


def _rotation(rng):
    w, x, y, z = (v := rng.normal(size=4)) / np.linalg.norm(v)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _poses(rng, ka, kb, n):
    for _ in range(n):
        Ta, Tb = np.eye(4), np.eye(4)
        Ta[:3, :3], Tb[:3, :3] = _rotation(rng), _rotation(rng)
        Ta[:3, 3], Tb[:3, 3] = rng.uniform(-0.15, 0.15, 3), rng.uniform(-0.15, 0.15, 3)
        if ka == "plane":
            Ta[:3, 3] = [0, 0, -0.2]
        if kb == "plane":
            Tb[:3, 3] = [0, 0, -0.2]
        yield Ta, Tb


def _seed(ka: str, kb: str) -> int:
    """The same poses in every process (``hash`` of strings is salted per process, which
    made these tests draw new poses on every run)."""
    return zlib.crc32(f"{ka}-{kb}".encode())


def _coal_distance(ka, kb, Ta, Tb):
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    # GJK to 1e-12: at coal's default tolerance its box-box distance is up to 4.5e-7 m above
    # the exact one (18,000 random poses), which is no oracle for a 1e-9 m comparison
    req.gjk_tolerance = 1e-12
    req.gjk_max_iterations = 1000
    coal.distance(_coal_shape(ka, SIZES[ka]), coal.Transform3s(Ta[:3, :3], Ta[:3, 3]),
                  _coal_shape(kb, SIZES[kb]), coal.Transform3s(Tb[:3, :3], Tb[:3, 3]),
                  req, res)
    return res.min_distance, res.getNearestPoint1(), res.getNearestPoint2()


def _mj_geom(kind, size, T, name):
    R = T[:3, :3]
    mj_size = size if kind != "plane" else (0, 0, 1)
    return (f'<geom name="{name}" type="{kind}" size="{" ".join(map(str, mj_size))}" '
            f'pos="{" ".join(map(str, T[:3, 3]))}" '
            f'xyaxes="{" ".join(map(str, R[:, 0]))} {" ".join(map(str, R[:, 1]))}"/>')


def _mj_distance(ka, kb, Ta, Tb):
    xml = ("<mujoco><worldbody>" + _mj_geom(ka, SIZES[ka], Ta, "a")
           + _mj_geom(kb, SIZES[kb], Tb, "b") + "</worldbody></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ft = np.zeros(6)
    dist = mujoco.mj_geomDistance(m, d, 0, 1, 1.0, ft)
    return dist, ft[:3], ft[3:]


@pytest.mark.slow
@pytest.mark.parametrize("ka,kb", PAIRS)
def test_distance_against_coal(ka, kb):
    """Apart: exact pairs equal coal's distance and witness points to 1e-9 m; the pairs
    with a cylinder stay conservative (never above coal's distance). Overlapping: the
    depth of exact pairs equals coal's (EPA) to 1e-6 m, cylinders' excepted (EPA's own
    error on cylinders reaches 1 cm, see the MuJoCo test)."""
    f = distance_function(ka, SIZES[ka], kb, SIZES[kb])
    rng = np.random.default_rng(_seed(ka, kb))
    exact = (ka, kb) in EXACT
    n_apart = 0
    for Ta, Tb in _poses(rng, ka, kb, 300):
        d, pa, pb = (np.array(v).ravel() for v in f(Ta, Tb))
        dc, pca, pcb = _coal_distance(ka, kb, Ta, Tb)
        assert np.isfinite(d) and np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))
        if dc > 1e-6:
            n_apart += 1
            if exact:
                assert abs(d[0] - dc) < 1e-9, (ka, kb, d, dc)
                assert np.linalg.norm(pa - pca) < 1e-7 and np.linalg.norm(pb - pcb) < 1e-7
            else:
                assert d[0] <= dc + 1e-9, (ka, kb, d, dc)
        elif exact and "cylinder" not in (ka, kb):
            assert abs(d[0] - dc) < 1e-6, (ka, kb, d, dc)
        else:
            assert d[0] <= 1e-9
    assert n_apart > 30


@pytest.mark.slow
@pytest.mark.parametrize("ka,kb", PAIRS)
def test_distance_against_mujoco(ka, kb):
    """Apart: exact pairs equal mj_geomDistance to 1e-6 m; pairs with a cylinder stay at
    or below it. Overlapping: both negative (MuJoCo's depth is its contact's, which for
    capsule-box and box-box is not the penetration depth; sphere-cylinder agrees to
    1e-6 m, where coal's EPA is off)."""
    f = distance_function(ka, SIZES[ka], kb, SIZES[kb])
    rng = np.random.default_rng(1 + _seed(kb, ka))
    exact = (ka, kb) in EXACT
    for Ta, Tb in _poses(rng, ka, kb, 100):
        d = float(f(Ta, Tb)[0])
        dm, _fa, _fb = _mj_distance(ka, kb, Ta, Tb)
        if dm > 1e-6 and exact:
            assert abs(d - dm) < 1e-6, (ka, kb, d, dm)
        elif dm > 1e-6:
            assert d <= dm + 1e-6, (ka, kb, d, dm)
        else:
            assert d <= 1e-9, (ka, kb, d, dm)
            if (ka, kb) in (("sphere", "cylinder"), ("sphere", "box"), ("sphere", "sphere"),
                            ("sphere", "capsule"), ("capsule", "capsule")):
                assert abs(d - dm) < 1e-6, (ka, kb, d, dm)


@pytest.mark.parametrize("ka,kb", PAIRS)
def test_gradient_against_finite_differences(ka, kb):
    """d(d)/d(pose) by CasADi (the envelope gradient at the witness points) against
    central differences in the 6 twist coordinates of shape a, at random apart states."""
    xi = ca.SX.sym("xi", 6)
    Tb = ca.SX.sym("Tb", 4, 4)
    T0 = ca.SX.sym("T0", 4, 4)
    w = xi[3:]
    K = ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]),
                   ca.horzcat(-w[1], w[0], 0))
    th = ca.sqrt(ca.dot(w, w) + 1e-30)
    R = ca.SX.eye(3) + ca.sin(th) / th * K + (1 - ca.cos(th)) / th**2 * ca.mtimes(K, K)
    Ta = ca.SX.eye(4)
    Ta[:3, :3] = ca.mtimes(R, T0[:3, :3])
    Ta[:3, 3] = T0[:3, 3] + xi[:3]
    d = distance(place(ka, SIZES[ka], Ta), place(kb, SIZES[kb], Tb))[0]
    f = ca.Function("f", [xi, T0, Tb], [d, ca.jacobian(d, xi)])
    rng = np.random.default_rng(7)
    checked = 0
    for A0, B0 in _poses(rng, ka, kb, 40):
        val, g = f(np.zeros(6), A0, B0)
        if float(val) < 2e-3:
            continue
        h = 1e-6
        fd = [(float(f(h * e, A0, B0)[0]) - float(f(-h * e, A0, B0)[0])) / (2 * h)
              for e in np.eye(6)]
        assert np.max(np.abs(np.array(g).ravel() - fd)) < 1e-5, (ka, kb)
        checked += 1
    assert checked >= 5


def _finite_everywhere(ka, kb, Ta, Tb):
    xi = ca.SX.sym("x", 3)
    Tsym = ca.SX(Ta)
    Tsym[:3, 3] = Tsym[:3, 3] + xi
    d = distance(place(ka, SIZES[ka], Tsym), place(kb, SIZES[kb], ca.SX(Tb)))[0]
    val, g = ca.Function("g", [xi], [d, ca.jacobian(d, xi)])(np.zeros(3))
    return float(val), np.array(g).ravel()


@pytest.mark.parametrize("ka,kb", PAIRS)
def test_touching_coincident_and_deep_states_are_finite(ka, kb):
    """Concentric (the deepest overlap), touching at the origin and parallel axes: value
    and gradient finite, the sign that of the geometry (<= 0 when they overlap)."""
    I4 = np.eye(4)
    if ka != "plane" and kb != "plane":
        val, g = _finite_everywhere(ka, kb, I4, I4)  # same pose: fully overlapping
        assert np.isfinite(val) and np.all(np.isfinite(g)) and val < 0
    # parallel axes side by side, just touching: shape b at x = extent_a + extent_b; a
    # plane (normal +z at the origin) under the other shape standing on it
    ext = {"sphere": 0.05, "capsule": 0.04, "cylinder": 0.04, "box": 0.06, "plane": 0.0}
    up = {"sphere": 0.05, "capsule": 0.14, "cylinder": 0.1, "box": 0.1}
    Ta, Tb = np.eye(4), np.eye(4)
    if kb == "plane":
        Ta[2, 3] = up[ka]
    elif ka == "plane":
        Tb[2, 3] = up[kb]
    else:
        Tb[0, 3] = ext[ka] + ext[kb]
    val, g = _finite_everywhere(ka, kb, Ta, Tb)
    assert np.isfinite(val) and np.all(np.isfinite(g))
    assert abs(val) < 1e-9, (ka, kb, val)
    # deep: b's centre 1 mm from a's, the axes parallel
    Tb2 = np.eye(4)
    Tb2[1, 3] = 1e-3
    if "plane" not in (ka, kb):
        val, g = _finite_everywhere(ka, kb, I4, Tb2)
        assert np.isfinite(val) and np.all(np.isfinite(g)) and val < 0
