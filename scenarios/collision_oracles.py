"""The distance table of docs/collision.md: symbolic/distance.py against coal (GJK/EPA,
shipped with the `pin` wheel) and MuJoCo's mj_geomDistance on random poses.

    .venv/bin/python -m scenarios.collision_oracles [--n 1000] [--json out.json]

Per pair of kinds (shapes: sphere r 0.05; capsule and cylinder r 0.04, half length 0.1;
box half sizes 0.06 0.04 0.1; the plane z = 0 of its frame), positions uniform in a
0.3 m cube and rotations uniform (fixed seed): for the poses that are apart, the largest
|ours - coal|, |ours - MuJoCo| and witness point error against coal (exact pairs), or the
range of ours - coal (approximated pairs: never above 0 is the safe side); for the
overlapping ones, |ours - coal| (the depth).
"""

from __future__ import annotations

import argparse
import itertools
import json

import casadi as ca
import coal
import mujoco
import numpy as np

from itasc_dsl.symbolic.distance import distance_function, method

SIZES = {"sphere": (0.05,), "capsule": (0.04, 0.1), "cylinder": (0.04, 0.1),
         "box": (0.06, 0.04, 0.1), "plane": ()}


def _coal_shape(kind, size):
    if kind == "sphere":
        return coal.Sphere(size[0])
    if kind in ("capsule", "cylinder"):
        return (coal.Capsule if kind == "capsule" else coal.Cylinder)(size[0], 2 * size[1])
    if kind == "box":
        return coal.Box(*[2 * s for s in size])
    return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)


def _coal(ka, kb, Ta, Tb):
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    coal.distance(_coal_shape(ka, SIZES[ka]), coal.Transform3s(Ta[:3, :3], Ta[:3, 3]),
                  _coal_shape(kb, SIZES[kb]), coal.Transform3s(Tb[:3, :3], Tb[:3, 3]),
                  req, res)
    return res.min_distance, np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())


def _mj_geom(kind, size, T, name):
    R = T[:3, :3]
    mj_size = size if kind != "plane" else (0, 0, 1)
    return (f'<geom name="{name}" type="{kind}" size="{" ".join(map(str, mj_size))}" '
            f'pos="{" ".join(map(str, T[:3, 3]))}" '
            f'xyaxes="{" ".join(map(str, R[:, 0]))} {" ".join(map(str, R[:, 1]))}"/>')


def _mujoco(ka, kb, Ta, Tb):
    xml = ("<mujoco><worldbody>" + _mj_geom(ka, SIZES[ka], Ta, "a")
           + _mj_geom(kb, SIZES[kb], Tb, "b") + "</worldbody></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return mujoco.mj_geomDistance(m, d, 0, 1, 1.0, np.zeros(6))


def _pose(rng, kind):
    T = np.eye(4)
    if kind == "plane":
        T[:3, 3] = [0.0, 0.0, -0.2]
        return T
    w, x, y, z = (v := rng.normal(size=4)) / np.linalg.norm(v)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = rng.uniform(-0.15, 0.15, 3)
    return T


def table(n: int = 1000, seed: int = 7) -> dict:
    rng = np.random.default_rng(seed)
    out = {}
    for ka, kb in itertools.combinations_with_replacement(SIZES, 2):
        if ka == kb == "plane":
            continue
        f = distance_function(ka, SIZES[ka], kb, SIZES[kb])
        how = method(ka, kb)
        exact = "lower bound" not in how
        apart, deep = [], []
        for _ in range(n):
            Ta, Tb = _pose(rng, ka), _pose(rng, kb)
            d, pa, pb = (np.array(v).ravel() for v in f(ca.DM(Ta), ca.DM(Tb)))
            dc, ca_, cb_ = _coal(ka, kb, Ta, Tb)
            if dc > 0:
                dm = _mujoco(ka, kb, Ta, Tb)
                wit = max(np.abs(pa - ca_).max(), np.abs(pb - cb_).max()) if exact else 0.0
                apart.append((d[0] - dc, d[0] - dm, wit))
            else:
                deep.append(d[0] - dc)
        a = np.array(apart)
        out[f"{ka}-{kb}"] = {
            "method": how, "apart": len(apart), "overlapping": len(deep),
            "vs_coal": float(np.abs(a[:, 0]).max()) if exact else
            [float(a[:, 0].min()), float(a[:, 0].max())],
            "witness_vs_coal": float(a[:, 2].max()) if exact else None,
            "vs_mujoco": float(np.abs(a[:, 1]).max()) if exact else
            [float(a[:, 1].min()), float(a[:, 1].max())],
            "depth_vs_coal": float(np.abs(deep).max()) if deep else None,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--json")
    a = ap.parse_args()
    res = table(a.n)
    for k, v in res.items():
        print(f"{k:18s} {v['apart']:4d} apart  coal {v['vs_coal']}  witness "
              f"{v['witness_vs_coal']}  MuJoCo {v['vs_mujoco']}  depth {v['depth_vs_coal']}")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
