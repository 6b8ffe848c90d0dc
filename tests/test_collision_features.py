"""The competing features of a pair's distance (symbolic/competing.py; docs/collision.md,
"Competing features"): their values against independent computations (numpy for point
to segment and heights, MuJoCo's mj_geomDistance for an end point against a box), their
gradients in the generated C's distance functions against central differences, and the
property the avoidance rows rely on: over a small motion, the distance stays above the
smallest first-order prediction of the rows (the distance's and its present features'),
where the distance's own row alone can be wrong by the motion's first order."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from test_collision_distance import PAIRS, SIZES, _poses

from itasc_dsl.symbolic.collision_code import distance_function, function_kinds
from itasc_dsl.symbolic.competing import ABSENT, feature_count, features
from itasc_dsl.symbolic.distance import distance, place

mujoco = pytest.importorskip("mujoco")


def _function(ka, kb):
    """(Ta, Tb) -> (d, features) of two placed shapes, Python side."""
    Ta, Tb = ca.SX.sym("Ta", 4, 4), ca.SX.sym("Tb", 4, 4)
    A, B = place(ka, SIZES[ka], Ta), place(kb, SIZES[kb], Tb)
    fs = features(A, B)
    return ca.Function("f", [Ta, Tb], [distance(A, B)[0],
                                       ca.vertcat(*fs) if fs else ca.SX(0, 1)])


def _point_segment(x, a, b):
    t = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return np.linalg.norm(a + t * (b - a) - x)


def _ends(kind, T):
    h = SIZES[kind][1]
    return T[:3, 3] - h * T[:3, 2], T[:3, 3] + h * T[:3, 2]


@pytest.mark.parametrize("ka,kb", PAIRS)
def test_features_are_never_below_the_distance(ka, kb):
    """Every present feature is finite and at least the distance (a candidate of its
    minimum), and the count is the one the C reserves rows for."""
    f = _function(ka, kb)
    assert f.size_out(1)[0] == feature_count(ka, kb)
    rng = np.random.default_rng(11)
    for Ta, Tb in _poses(rng, ka, kb, 80):
        d, fv = (np.array(v).ravel() for v in f(Ta, Tb))
        assert np.all(np.isfinite(fv))
        present = fv[fv < ABSENT / 2]
        assert np.all(present >= d[0] - 1e-12), (ka, kb)


def _parallel_capsules(rng, tilt=0.02):
    """Two capsules side by side, nearly parallel (their axes ~tilt rad apart) and
    overlapping along their length."""
    Ta, Tb = np.eye(4), np.eye(4)
    tilt = rng.normal(size=3) * tilt
    K = np.array([[0, -tilt[2], tilt[1]], [tilt[2], 0, -tilt[0]], [-tilt[1], tilt[0], 0]])
    Tb[:3, :3] = np.eye(3) + K + K @ K / 2
    Tb[:3, 3] = [0.1 + rng.uniform(0, 0.02), rng.uniform(-0.01, 0.01), rng.uniform(-0.05, 0.05)]
    return Ta, Tb


@pytest.mark.parametrize("kb", ["capsule", "cylinder"])
def test_end_point_features_against_numpy(kb):
    """Capsule against capsule (or a cylinder's enclosing capsule, its side nearest):
    the four end point features are numpy's point-to-segment distances less the radii,
    one of them absent (the distance's own) where the witness is at an end, none where
    it is inside both segments."""
    f = _function("capsule", kb)
    rng = np.random.default_rng(3)
    seen_both = 0
    for _ in range(60):
        Ta, Tb = _parallel_capsules(rng)
        d, fv = (np.array(v).ravel() for v in f(Ta, Tb))
        a0, a1 = _ends("capsule", Ta)
        b0, b1 = _ends(kb, Tb)
        r = SIZES["capsule"][0] + SIZES[kb][0]
        ref = [_point_segment(a0, b0, b1), _point_segment(a1, b0, b1),
               _point_segment(b0, a0, a1), _point_segment(b1, a0, a1)]
        cap = fv[:4]
        present = cap < ABSENT / 2
        assert np.allclose(cap[present], np.array(ref)[present] - r, atol=1e-12)
        # the absent one is the distance itself
        for k in np.flatnonzero(~present):
            assert abs(ref[k] - r - d[0]) < 1e-12
        seen_both += present.sum() >= 3
    assert seen_both > 40  # near-parallel: the competing ends are rows


def test_segment_box_features_against_mujoco():
    """Capsule against box: the two end point features equal MuJoCo's distance from a
    sphere of the capsule's radius at that end point to the box."""
    f = _function("capsule", "box")
    rng = np.random.default_rng(4)
    r = SIZES["capsule"][0]
    checked = 0
    for Ta, Tb in _poses(rng, "capsule", "box", 120):
        d, fv = (np.array(v).ravel() for v in f(Ta, Tb))
        if d[0] <= 1e-6:
            continue
        R = Tb[:3, :3]
        box = (f'<geom type="box" size="{" ".join(map(str, SIZES["box"]))}" '
               f'pos="{" ".join(map(str, Tb[:3, 3]))}" '
               f'xyaxes="{" ".join(map(str, R[:, 0]))} {" ".join(map(str, R[:, 1]))}"/>')
        for k, x in enumerate(_ends("capsule", Ta)):
            if fv[k] >= ABSENT / 2:
                continue
            xml = (f'<mujoco><worldbody><geom type="sphere" size="{r}" '
                   f'pos="{" ".join(map(str, x))}"/>{box}</worldbody></mujoco>')
            m = mujoco.MjModel.from_xml_string(xml)
            data = mujoco.MjData(m)
            mujoco.mj_forward(m, data)
            dm = mujoco.mj_geomDistance(m, data, 0, 1, 1.0, np.zeros(6))
            if dm > 1e-6:
                assert abs(fv[k] - dm) < 1e-9, (k, fv[k], dm)
                checked += 1
    assert checked > 50


def test_plane_and_slab_features_against_numpy():
    """Heights over a plane: a box's vertices (less nothing) and a capsule's ends (less
    its radius); a cylinder's slab: a capsule's ends beyond the plane of the cap on
    their side. The absent one is the distance's own; the others equal numpy's."""
    rng = np.random.default_rng(5)
    fb, fc = _function("box", "plane"), _function("capsule", "plane")
    for Ta, Tb in _poses(rng, "box", "plane", 40):
        _d, fv = (np.array(v).ravel() for v in fb(Ta, Tb))
        h = np.array(SIZES["box"])
        verts = [Ta[:3, 3] + Ta[:3, :3] @ (np.array(s) * h) for s in
                 [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]]
        heights = np.array([Tb[:3, 2] @ (v - Tb[:3, 3]) for v in verts])
        present = fv < ABSENT / 2
        assert present.sum() == 7 and np.allclose(fv[present], heights[present], atol=1e-12)
        assert np.isclose(heights[~present][0], heights.min(), atol=1e-12)
    for Ta, Tb in _poses(rng, "capsule", "plane", 40):
        _d, fv = (np.array(v).ravel() for v in fc(Ta, Tb))
        ends = np.array([Tb[:3, 2] @ (e - Tb[:3, 3]) for e in _ends("capsule", Ta)])
        ends -= SIZES["capsule"][0]
        present = fv < ABSENT / 2
        assert present.sum() == 1 and np.isclose(fv[present][0], ends.max(), atol=1e-12)
    # a capsule lying over the top cap of a cylinder: the slab branch, both ends' gaps
    fs = _function("capsule", "cylinder")
    for _ in range(20):
        Ta = np.eye(4)
        tilt = rng.normal(scale=0.05)
        Ta[:3, :3] = np.array([[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0],
                               [-np.sin(tilt), 0, np.cos(tilt)]]) @ np.array(
                                   [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # axis along x
        Ta[:3, 3] = [rng.uniform(-0.01, 0.01), 0.0, 0.1 + 0.04 + rng.uniform(0.005, 0.02)]
        d, fv = (np.array(v).ravel() for v in fs(Ta, np.eye(4)))
        ends = np.array([e[2] for e in _ends("capsule", Ta)]) - 0.1 - SIZES["capsule"][0]
        assert np.isclose(d[0], ends.min(), atol=1e-12)  # the slab gap is the distance
        slab = fv[4:]
        present = slab < ABSENT / 2
        assert present.sum() == 1 and np.isclose(slab[present][0], ends.max(), atol=1e-12)
        assert np.all(fv[:4] >= ABSENT / 2)  # the capsule branch is not the distance's


@pytest.mark.parametrize("ka,kb", [p for p in PAIRS if feature_count(*p)])
def test_generated_feature_gradients_against_finite_differences(ka, kb):
    """The generated C's distance functions (symbolic/collision_code.py): each present
    feature's gradient in the twists of both frames against central differences of the
    feature itself, at random apart poses (a feature whose neighbourhood changes which
    candidates are present is skipped)."""
    fa, fb = function_kinds(ka, kb)
    fn = distance_function("t_", fa, fb)
    sa = list(SIZES[fa]) + [0.0] * (3 - len(SIZES[fa]))
    sb = list(SIZES[fb]) + [0.0] * (3 - len(SIZES[fb]))

    def flat(T):
        return np.concatenate([T[:3, :3].ravel(order="F"), T[:3, 3]])

    def moved(T, xi):
        w = xi[3:]
        th = np.linalg.norm(w)
        K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        R = np.eye(3) + (np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K
                         if th > 0 else 0)
        out = T.copy()
        out[:3, :3] = R @ T[:3, :3]
        out[:3, 3] = T[:3, 3] + xi[:3]
        return out

    def ev(Ta, Tb):
        _d, _g, f, g = fn(flat(Ta), flat(Tb), sa, sb)
        F = feature_count(fa, fb)
        return np.array(f).ravel(), np.array(g).reshape(F, 12)

    rng = np.random.default_rng(8)
    checked, h = 0, 1e-6
    for Ta, Tb in _poses(rng, fa, fb, 60):
        f0, g0 = ev(Ta, Tb)
        for k in np.flatnonzero(f0 < 0.5)[:4]:
            if f0[k] < 2e-3 or checked >= 12:
                continue
            fd = np.zeros(12)
            ok = True
            for i in range(12):
                e = np.zeros(6)
                e[i % 6] = h
                if i < 6:
                    up, dn = ev(moved(Ta, e), Tb)[0][k], ev(moved(Ta, -e), Tb)[0][k]
                else:
                    up, dn = ev(Ta, moved(Tb, e))[0][k], ev(Ta, moved(Tb, -e))[0][k]
                ok &= max(up, dn) < ABSENT / 2
                fd[i] = (up - dn) / (2 * h)
            if ok:
                assert np.max(np.abs(g0[k] - fd)) < 1e-6, (ka, kb, k, g0[k], fd)
                checked += 1
    assert checked >= 10


def test_rows_bound_the_distance_over_a_step():
    """The property the avoidance rows need: after a small motion xi of capsule a (a
    step), the capsule-capsule distance is at least the smallest first-order
    prediction over its rows (the distance and every present feature), up to second
    order; with the distance's own row only, near-parallel capsules break it at first
    order (the nearest end flips)."""
    fn = distance_function("t_", "capsule", "capsule")
    s = list(SIZES["capsule"]) + [0.0]
    rng = np.random.default_rng(9)

    def flat(T):
        return np.concatenate([T[:3, :3].ravel(order="F"), T[:3, 3]])

    worst_rows, worst_own = np.inf, np.inf
    for _ in range(300):
        Ta, Tb = _parallel_capsules(rng, 5e-4)
        d, g, f, gf = (np.array(v).ravel() for v in fn(flat(Ta), flat(Tb), s, s))
        gf = gf.reshape(4, 12)
        xi = rng.normal(size=6) * np.array([1e-4] * 3 + [2e-3] * 3)
        v, w = xi[:3], xi[3:]
        th = np.linalg.norm(w)
        K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / th
        T2 = Ta.copy()
        T2[:3, :3] = (np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K) @ Ta[:3, :3]
        T2[:3, 3] = Ta[:3, 3] + v
        d2 = float(fn(flat(T2), flat(Tb), s, s)[0])
        pred_own = d[0] + g[:6] @ xi
        present = f < ABSENT / 2
        pred = min([pred_own] + list(f[present] + gf[present, :6] @ xi))
        # second order: the end points move by up to 0.1 m |w| (half length), and the
        # distance's curvature is below 1 / 0.02 m (the gap between the cores)
        second = 0.1 * th**2 + (v @ v + (0.1 * th) ** 2) / 0.02
        worst_rows = min(worst_rows, (d2 - pred) / second)
        worst_own = min(worst_own, (d2 - pred_own) / second)
    assert worst_rows > -1.0, worst_rows
    assert worst_own < -10.0, worst_own  # first order: the nearest end flips
