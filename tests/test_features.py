"""Virtual kinematic chains: Phi against an independent NumPy composition, round trips,
finite and bounded derivatives at singular points, the loop-closure Jacobian against
Pinocchio, and first-order convergence of r through the regularised radius."""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from randomtrees import pinocchio_q, random_tree, to_urdf

from itasc_dsl.model.robot import load_robot
from itasc_dsl.symbolic import features
from itasc_dsl.symbolic.features import (
    CHAIN_TYPES,
    EPS_AXIS,
    UnsupportedChain,
    custom_chain,
    elementary,
)
from itasc_dsl.symbolic.kinematics import build_scene, pose_inverse


def np_elem(kind, v):
    T = np.eye(4)
    if kind[0] == "t":
        T["xyz".index(kind[1]), 3] = v
        return T
    c, s = np.cos(v), np.sin(v)
    if kind == "rx":
        T[1:3, 1:3] = [[c, -s], [s, c]]
    elif kind == "ry":
        T[0, 0], T[0, 2], T[2, 0], T[2, 2] = c, s, -s, c
    else:
        T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def np_phi(kinds, chi):
    T = np.eye(4)
    for k, v in zip(kinds, chi, strict=True):
        T = T @ np_elem(k, v)
    return T


def _funcs(chain):
    chi = ca.SX.sym("chi", 6)
    T = ca.SX.sym("T", 4, 4)
    fwd = ca.Function("fwd", [chi], [chain.forward(chi)])
    inv_expr = chain.inverse(T)
    inv = ca.Function("inv", [T], [inv_expr, ca.jacobian(inv_expr, ca.vec(T))])
    return fwd, inv


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _sample(chain, rng):
    chi = np.empty(6)
    for i, kind in enumerate(chain.kinds):
        chi[i] = (
            rng.uniform(0.05, 1.0) * rng.choice([-1, 1])
            if kind == "length"
            else rng.uniform(-3.0, 3.0)
        )
    chi[4] = rng.uniform(-1.3, 1.3)  # beta away from the gimbal lock
    if chain.name == "cylindrical":
        chi[2] = abs(chi[2])  # r >= 0
    if chain.name == "spherical":
        chi[1] = rng.uniform(0.1, np.pi - 0.1)  # polar away from the poles
        chi[2] = abs(chi[2])
    return chi


def test_registry():
    assert list(CHAIN_TYPES)[:3] == ["cartesian", "cylindrical", "spherical"]
    cyl = CHAIN_TYPES["cylindrical"]
    assert cyl.coordinates == ("h", "theta", "r", "alpha", "beta", "gamma")
    assert cyl.kinds == ("length", "angle", "length", "angle", "angle", "angle")
    assert cyl.index("r") == 2
    with pytest.raises(KeyError, match="available: h, theta"):
        cyl.index("radius")


@pytest.mark.parametrize("kind", ["tx", "ty", "tz", "rx", "ry", "rz"])
def test_elementary_vs_numpy(kind):
    for v in (-2.0, 0.3, 1.7):
        np.testing.assert_allclose(np.array(ca.evalf(elementary(kind, v))), np_elem(kind, v))


@pytest.mark.parametrize("name", ["cartesian", "cylindrical", "spherical"])
def test_forward_vs_numpy_and_round_trip(name):
    chain = CHAIN_TYPES[name]
    fwd, inv = _funcs(chain)
    rng = np.random.default_rng(0)
    for _ in range(200):
        chi = _sample(chain, rng)
        T = np.array(fwd(chi))
        np.testing.assert_allclose(T, np_phi(chain.transforms, chi), atol=1e-12)
        back, _ = inv(T)
        back = np.array(back).ravel()
        d = back - chi
        ang = [k == "angle" for k in chain.kinds]
        d[ang] = _wrap(d[ang])
        np.testing.assert_allclose(d, 0, atol=1e-9, err_msg=f"{chi} -> {back}")


def test_custom_chains():
    rng = np.random.default_rng(1)
    for perm in itertools.permutations(["rx", "ry", "rz"]):
        for tperm in (("tx", "ty", "tz"), ("tz", "tx", "ty")):
            kinds = tperm + perm
            chain = custom_chain(kinds)
            fwd, inv = _funcs(chain)
            for _ in range(20):
                chi = rng.uniform(-1.2, 1.2, 6)
                T = np_phi(kinds, chi)
                np.testing.assert_allclose(np.array(fwd(chi)), T, atol=1e-12)
                back = np.array(inv(T)[0]).ravel()
                np.testing.assert_allclose(back, chi, atol=1e-9, err_msg=str(kinds))
    # a registered sequence resolves to that chain's inverse
    cyl = custom_chain(["tz", "rz", "tx", "rx", "ry", "rz"])
    assert cyl.coordinates == CHAIN_TYPES["cylindrical"].coordinates
    with pytest.raises(UnsupportedChain, match="no closed-form inverse"):
        custom_chain(["rz", "tx", "rz", "tx", "rx", "ry"])
    with pytest.raises(UnsupportedChain, match="six elementary transforms"):
        custom_chain(["tx", "ty"])
    with pytest.raises(UnsupportedChain, match="six elementary transforms"):
        custom_chain(["tx", "ty", "tz", "rx", "ry", "rw"])


# --------------------------------------------------------------------------- singularities


def _perturbed_inverse(chain):
    """chi(u) = Phi^-1(Trans(u[:3]) Rx Ry Rz(u[3:]) T0) and d chi / d u, for a base pose T0."""
    u = ca.SX.sym("u", 6)
    T0 = ca.SX.sym("T0", 4, 4)
    D = ca.SX.eye(4)
    D[:3, 3] = u[:3]
    for k, a in zip(("rx", "ry", "rz"), (u[3], u[4], u[5]), strict=True):
        D = ca.mtimes(D, elementary(k, a))
    chi = chain.inverse(ca.mtimes(D, T0))
    return ca.Function("chi", [T0, u], [chi, ca.jacobian(chi, u)])


SINGULAR = [
    ("cylindrical", 2, [0.0, 1e-300, 1e-12, 1e-9, 1e-6]),  # r
    ("spherical", 1, [0.0, 1e-12, 1e-6, np.pi - 1e-12, np.pi]),  # polar, at both poles
    ("spherical", 2, [0.0, 1e-12, 1e-6]),  # rho
    ("cartesian", 4, [np.pi / 2, np.pi / 2 - 1e-9, -np.pi / 2]),  # gimbal lock
    ("cylindrical", 4, [np.pi / 2, -np.pi / 2]),
]


def _distance_to_singular_set(name, index, chi):
    if name == "cylindrical" and index == 2:
        return chi[2]
    if name == "spherical":
        return chi[2] * abs(np.sin(chi[1]))  # distance to the polar axis (and the origin)
    return np.inf


def _check_singular(name, index, values, angle_bound):
    chain = CHAIN_TYPES[name]
    f = _perturbed_inverse(chain)
    rng = np.random.default_rng(index)
    for v in values:
        for _ in range(5):
            chi = _sample(chain, rng)
            chi[index] = v
            T0 = np_phi(chain.transforms, chi)
            val, jac = f(T0, np.zeros(6))
            val, jac = np.array(val), np.array(jac)
            assert np.all(np.isfinite(val)) and np.all(np.isfinite(jac)), (name, chi)
            if index != 4:  # the Euler lock has the exact ~1/cos(beta) derivative
                d = _distance_to_singular_set(name, index, chi)
                assert np.abs(jac).max() < angle_bound(d), (name, chi, np.abs(jac).max())
            for i, kind in enumerate(chain.kinds):
                if kind == "length":  # lengths are 1-Lipschitz (regularised: <= 1.07)
                    assert np.abs(jac[i]).max() < 1.1
            # the pose is still reproduced where it is defined
            T1 = np_phi(chain.transforms, val.ravel())
            np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=3 * EPS_AXIS)
            if index != 4 and angle_bound(0.0) == np.inf:
                np.testing.assert_allclose(T1[:3, :3], T0[:3, :3], atol=1e-8)


@pytest.mark.parametrize("name, index, values", SINGULAR)
def test_finite_value_and_derivative_at_singularities(name, index, values):
    # exact angles (default): derivative finite, and no worse than the geometry's ~1/d
    _check_singular(name, index, values, lambda d: np.inf if d == 0 else 20.0 / d)


@pytest.mark.parametrize("name, index, values", SINGULAR)
def test_faded_angles_have_bounded_derivative(name, index, values, monkeypatch):
    monkeypatch.setattr(features, "ANGLE_FADE_EPS", 1e-9)
    _check_singular(name, index, values, lambda d: 4.0 / 1e-9)


def test_r_is_exact_away_from_axis_and_zero_on_it():
    f = _perturbed_inverse(CHAIN_TYPES["cylindrical"])
    for r in (0.0, 1e-7, 1e-6, 1e-3, 0.5):
        chi = np.array([0.1, 0.7, r, 0.2, -0.3, 0.4])
        val = np.array(f(np_phi(CHAIN_TYPES["cylindrical"].transforms, chi), np.zeros(6))[0])
        # r_reg = r^2 / sqrt(r^2 + eps^2): error eps^2 / (2 r)
        assert val[2, 0] == pytest.approx(r, abs=EPS_AXIS**2 / max(r, EPS_AXIS))


def test_r_converges_first_order_to_1e_minus_6_and_below():
    """Resolved-rate control of r alone: p' = A^+ (-k r), A = dr/dp. r must decay as
    exp(-k t) down to well below 1e-6 m (and at half the rate once r << EPS_AXIS)."""
    chain = CHAIN_TYPES["cylindrical"]
    p = ca.SX.sym("p", 3)
    T = ca.SX.eye(4)
    T[:3, 3] = p
    r = chain.inverse(T)[2]
    f = ca.Function("r", [p], [r, ca.jacobian(r, p)])
    k, dt = 1.0, 0.01
    x = np.array([0.08, -0.06, 0.3])
    rs = []
    for _ in range(2500):
        rv, A = f(x)
        rv, A = float(rv), np.array(A)
        rs.append(rv)
        a = A.ravel()
        x = x + dt * a / max(float(a @ a), 1e-300) * (-k * rv)
    rs = np.array(rs)
    ratio = rs[1:] / rs[:-1]
    band = (rs[:-1] < 1e-3) & (rs[:-1] > 10 * EPS_AXIS)
    assert band.sum() > 100
    np.testing.assert_allclose(ratio[band], 1 - k * dt, atol=1e-6)
    assert rs.min() < 1e-8
    assert np.all(np.isfinite(rs))


# --------------------------------------------------------------------------- loop closure


def _fd_chain_twist(kinds, chi, h=1e-6):
    """(6, 6) J_f: twist of Phi(chi) (o2 w.r.t. o1, expressed in o1) per unit chi-dot, by FD."""
    J = np.zeros((6, 6))
    T0 = np_phi(kinds, chi)
    for i in range(6):
        d = np.zeros(6)
        d[i] = h
        Tp, Tm = np_phi(kinds, chi + d), np_phi(kinds, chi - d)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


@pytest.mark.parametrize("name", ["cartesian", "cylindrical", "spherical"])
@pytest.mark.parametrize("seed", range(3))
def test_feature_jacobian_equals_loop_closure_form(name, seed, tmp_path):
    chain = CHAIN_TYPES[name]
    tree = random_tree(40 + seed, max_joints=14, joint_pos=False)
    path = tmp_path / "t.urdf"
    path.write_text(to_urdf(tree))
    robot = load_robot(path)
    sk = build_scene([robot])
    o1, o2 = "s_b0", tree.bodies[-1].name and f"s_{tree.bodies[-1].name}"
    T1, T2 = sk.frame_pose(robot.name, o1), sk.frame_pose(robot.name, o2)
    chi = chain.inverse(ca.mtimes(pose_inverse(T1), T2))
    f = ca.Function("chi", [sk.q], [chi, ca.jacobian(chi, sk.q)])

    pm = pin.buildModelFromUrdf(str(path))
    pd = pm.createData()
    cols = [pm.idx_vs[pm.getJointId(n)] for n in robot.joint_names]
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, robot.nq)
        cv, dchi = f(q)
        cv, dchi = np.array(cv).ravel(), np.array(dchi)
        if abs(np.cos(cv[4])) < 0.2 or (name != "cartesian" and cv[2] < 0.05):
            continue
        if name == "spherical" and min(cv[1], np.pi - cv[1]) < 0.2:
            continue
        pin.computeJointJacobians(pm, pd, pinocchio_q(pm, robot.joint_names, q))
        pin.updateFramePlacements(pm, pd)
        i1, i2 = pm.getFrameId(o1), pm.getFrameId(o2)
        M1, M2 = pd.oMf[i1], pd.oMf[i2]
        J1 = np.reshape(pin.getFrameJacobian(pm, pd, i1, pin.LOCAL_WORLD_ALIGNED), (6, -1))
        J2 = np.reshape(pin.getFrameJacobian(pm, pd, i2, pin.LOCAL_WORLD_ALIGNED), (6, -1))
        J1, J2 = J1[:, cols], J2[:, cols]
        # relative twist of o2 w.r.t. o1, expressed in o1 (docs/kinematics.md):
        #   v = R1' (v2 - v1 - w1 x (p2 - p1)),  w = R1' (w2 - w1)
        R1, d = M1.rotation, M2.translation - M1.translation
        J_rel = np.vstack(
            [R1.T @ (J2[:3] - J1[:3] + pin.skew(d) @ J1[3:]), R1.T @ (J2[3:] - J1[3:])]
        )
        J_f = _fd_chain_twist(chain.transforms, cv)
        # iTaSC loop closure J_q qdot + J_f chidot = 0 with J_q = -J_rel
        J_q = -J_rel
        np.testing.assert_allclose(dchi, -np.linalg.solve(J_f, J_q), atol=1e-6)
        checked += 1
    assert checked >= 3


def test_reference_approach_converges_through_the_axis_singularity():
    """Resolved-rate control of (r, alpha, beta, gamma) -> 0 on the reference arm, the
    spec's start pose and glass, K = 1: r first order to < 1e-9 m, the orientation errors
    converge too (no spurious turn of the hand near the axis), never a NaN."""
    from pathlib import Path

    from itasc_dsl.symbolic.kinematics import pose_from_position_quaternion

    lwr = Path(__file__).resolve().parent.parent / "specs" / "models" / "lwr_sdh.xml"
    if not lwr.is_file():
        pytest.skip("lwr_sdh.xml not written yet")
    robot = load_robot(lwr)
    sk = build_scene([robot])
    T1 = pose_from_position_quaternion([0.55, 0.20, 0.15], [1, 0, 0, 0])
    # o2 = site pinch re-oriented by rpy [-90, 0, -90] deg, as in specs/pinch_grasp.itasc
    off = np_elem("rz", -np.pi / 2) @ np_elem("rx", -np.pi / 2)
    T2 = ca.mtimes(sk.frame_pose(robot.name, "pinch"), ca.DM(off))
    chi = CHAIN_TYPES["cylindrical"].inverse(ca.mtimes(pose_inverse(T1), T2))
    y = chi[[2, 3, 4, 5]]
    f = ca.Function("y", [sk.q], [y, ca.jacobian(y, sk.q)[:, :7]])
    q = np.r_[np.radians([0, 50, 0, -70, 0, 60, 0]), np.radians([-90, 0, -90, 0, -90, 0, 0, 0])]
    k, dt = 1.0, 0.01
    rs, errs = [], []
    for _ in range(2400):
        yv, A = f(q)
        e = np.array(yv).ravel()
        e[1:] = np.angle(np.exp(1j * e[1:]))
        A = np.array(A)
        rs.append(e[0])
        errs.append(np.abs(e[1:]).max())
        qd = A.T @ np.linalg.solve(A @ A.T + 1e-12 * np.eye(4), -k * e)
        assert np.all(np.isfinite(qd))
        q[:7] += dt * qd
    rs = np.array(rs)
    ratio = rs[1:] / rs[:-1]
    band = (rs[:-1] < 1e-4) & (rs[:-1] > 1e-8)
    np.testing.assert_allclose(ratio[band], 1 - k * dt, atol=1e-4)
    assert rs[-1] < 1e-9
    # orientation error: first order too, until positional rounding (~1e-16 m) divided by
    # r (~1e-10 m) shows as ~1e-6 rad of noise in theta, hence in the radial frame
    assert max(errs[-1000:]) < 1e-4
    assert errs[int(np.argmax(rs < 1e-6))] < 1e-5
