"""Simulated sensors for the estimator of a controller (docs/uncertainty.md).

The manifest's ``estimator.sensors`` say what each sensor measures; here they read the
MuJoCo scene:

- ``pose`` (a camera): the pose of the body named like the object, in the sensor's frame
  (x y z qw qx qy qz), with Gaussian noise of the declared standard deviation on the
  position;
- ``range`` (a laser range finder): MuJoCo's ``rangefinder`` sensor on a site added to
  the robot's body at the sensor's frame (its ray is the frame's z axis), with Gaussian
  noise; a ray that meets nothing (MuJoCo's -1) gives no reading.

Each sensor reads at its declared rate, stamps the reading with the time it was taken
and delivers it ``latency`` seconds later (plus an optional uniform jitter, which makes
readings arrive out of order); ``dropout`` loses readings at random and ``outliers``
replaces some by a wrong value (an offset of ``outlier_size``), to exercise the
estimator's gate.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..errors import SceneError

__all__ = ["SensorOptions", "SimulatedSensors", "load_scene", "RANGE_SITE"]

#: name of the site (and rangefinder) added for range sensor NAME
RANGE_SITE = "itasc_range_{}"


@dataclass(frozen=True)
class SensorOptions:
    """How the simulated sensors depart from the ideal (all off by default)."""

    seed: int = 0
    jitter_s: float = 0.0  # extra latency, uniform in [0, jitter_s]: out-of-order arrivals
    dropout: float = 0.0  # probability that a reading is lost
    outliers: float = 0.0  # probability that a reading is replaced by an outlier
    outlier_size: float = 0.05  # the outlier's offset (m) on each position entry / range
    noise_scale: float = 1.0  # the simulated noise is this times the declared one


def _quat_mul(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _quat_mat(q) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, float))
    return m.reshape(3, 3)


def _part_pose(model, data, fp: dict) -> tuple[np.ndarray, np.ndarray]:
    """World pose (position (3,), rotation (3, 3)) of a sensor frame (manifest
    ``frame_pose``) in ``data``."""
    off_p = np.array(fp["position"], float)
    off_R = _quat_mat(fp["quaternion"])
    if fp["attached"] == "world":
        return off_p, off_R
    if fp["attached"] != "robot":
        raise SceneError(f"a sensor frame on `{fp.get('owner')}` cannot be simulated")
    if fp["part"] == "site":
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, fp["part_name"])
        p, R = data.site_xpos[i], data.site_xmat[i].reshape(3, 3)
    else:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, fp["part_name"])
        p, R = data.xpos[i], data.xmat[i].reshape(3, 3)
    if i < 0:
        raise SceneError(f"the scene has no {fp['part']} `{fp['part_name']}` (a sensor frame)")
    return p + R @ off_p, R @ off_R


def load_scene(scene, manifest: dict):
    """The MuJoCo model of ``scene`` with a site and a ``rangefinder`` for every range
    sensor of the manifest (on the body of the frame's robot part)."""
    try:
        model = mujoco.MjModel.from_xml_path(str(scene))
    except ValueError as e:  # MuJoCo's parse and compile errors
        raise SceneError(f"MuJoCo cannot load scene `{scene}`: " + " ".join(str(e).split())
                         ) from None
    ranges = [s for s in (manifest.get("estimator") or {}).get("sensors", [])
              if s["kind"] == "range"]
    if not ranges:
        return model
    spec = mujoco.MjSpec.from_file(str(scene))
    for s in ranges:
        fp = s["frame_pose"]
        if fp["attached"] != "robot":
            raise SceneError(f"range sensor `{s['name']}`: only frames on a robot are "
                             "simulated")
        off_p = np.array(fp["position"], float)
        off_q = np.array(fp["quaternion"], float)
        if fp["part"] == "site":
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, fp["part_name"])
            if sid < 0:
                raise SceneError(f"the scene has no site `{fp['part_name']}`")
            body = int(model.site_bodyid[sid])
            R = _quat_mat(model.site_quat[sid])
            pos = model.site_pos[sid] + R @ off_p
            quat = _quat_mul(model.site_quat[sid], off_q)
        else:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, fp["part_name"])
            if body < 0:
                raise SceneError(f"the scene has no body `{fp['part_name']}`")
            pos, quat = off_p, off_q
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
        site = RANGE_SITE.format(s["name"])
        spec.body(name).add_site(name=site, pos=list(pos), quat=list(quat))
        sensor = spec.add_sensor(name=site, type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                                 objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
        sensor.intprm = [1, 0, 0]  # the distance only
    try:
        return spec.compile()
    except ValueError as e:
        raise SceneError(f"cannot add the range sensors to `{scene}`: {e}") from None


@dataclass(order=True)
class _Pending:
    arrives: float
    seq: int
    sensor: int = field(compare=False)
    t: float = field(compare=False)
    z: np.ndarray = field(compare=False)
    q: np.ndarray | None = field(compare=False)


class SimulatedSensors:
    """The sensors of a controller's manifest, read from a MuJoCo model and data.

    ``tick(t, q)`` takes the readings due at ``t`` (after ``mj_kinematics``: the state
    the controller sees at ``t``); ``deliver(t, ctl)`` hands every reading that has
    arrived by ``t`` to ``ctl.measure`` and returns ``[(sensor, t_taken, status)]``.
    """

    def __init__(self, manifest: dict, model, data, options: SensorOptions | None = None):
        self.model, self.data = model, data
        self.options = options or SensorOptions()
        self.rng = np.random.default_rng(self.options.seed)
        self.sensors = list((manifest.get("estimator") or {}).get("sensors", []))
        self.next_t = [0.0] * len(self.sensors)
        self.pending: list[_Pending] = []
        self.seq = 0
        self.log: list[tuple[int, float, int]] = []  # (sensor, t taken, status)
        self.outliers: set[tuple[int, float]] = set()  # (sensor, t taken) of those injected
        self.newest = [-np.inf] * len(self.sensors)  # latest t taken delivered, per sensor
        self.out_of_order = [0] * len(self.sensors)  # delivered after a later one
        self.body = []
        self.adr = []
        for s in self.sensors:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, s["object"])
            if b < 0:
                raise SceneError(f"sensor `{s['name']}` measures `{s['object']}`, but the "
                                 f"scene has no body `{s['object']}`")
            self.body.append(b)
            if s["kind"] == "range":
                sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR,
                                        RANGE_SITE.format(s["name"]))
                if sid < 0:
                    raise SceneError(f"range sensor `{s['name']}`: load the scene with "
                                     "sensors.load_scene")
                self.adr.append(int(model.sensor_adr[sid]))
            else:
                self.adr.append(-1)

    def truth(self, k: int) -> np.ndarray:
        """The noise-free reading of sensor k in the current ``data``."""
        s, m, d = self.sensors[k], self.model, self.data
        if s["kind"] == "pose":
            p, R = _part_pose(m, d, s["frame_pose"])
            b = self.body[k]
            pos = R.T @ (d.xpos[b] - p)
            fq = np.zeros(4)
            mujoco.mju_mat2Quat(fq, R.reshape(-1).copy())
            fq[1:] *= -1.0  # the frame's inverse rotation
            return np.concatenate([pos, _quat_mul(fq, d.xquat[b])])
        mujoco.mj_sensorPos(m, d)
        return np.array([d.sensordata[self.adr[k]]])

    def tick(self, t: float, q: np.ndarray) -> None:
        o = self.options
        for k, s in enumerate(self.sensors):
            if t + 1e-12 < self.next_t[k]:
                continue
            self.next_t[k] += 1.0 / float(s["rate_hz"])
            if self.next_t[k] <= t:  # a slow control loop: keep the phase of the rate
                self.next_t[k] = t + 1.0 / float(s["rate_hz"])
            z = self.truth(k)
            if s["kind"] == "range" and z[0] < 0:  # the ray met nothing
                continue
            if o.dropout and self.rng.random() < o.dropout:
                continue
            noise = np.array(s["noise"], float) * o.noise_scale
            n = noise.size
            z[:n] += noise * self.rng.standard_normal(n)
            if o.outliers and self.rng.random() < o.outliers:
                z[:n] += o.outlier_size * self.rng.choice([-1.0, 1.0], n)
                self.outliers.add((k, t))
            delay = float(s["latency_s"]) + (self.rng.uniform(0, o.jitter_s)
                                              if o.jitter_s else 0.0)
            self.seq += 1
            heapq.heappush(self.pending, _Pending(t + delay, self.seq, k, t, z,
                                                  q.copy() if s["uses_q"] else None))

    def summary(self, status_names: dict[int, str]) -> dict:
        """run.json's account of the readings: per sensor, how many ``measure`` returned
        each status for (``measurements``) and, with injected outliers, how many there were
        and what became of them (``injected_outliers``)."""
        counts: dict[str, dict[str, int]] = {}
        fate: dict[str, dict[str, int]] = {}
        for k, t, status in self.log:
            name = self.sensors[k]["name"]
            word = status_names.get(status, str(status))
            per = counts.setdefault(name, {})
            per[word] = per.get(word, 0) + 1
            if (k, t) in self.outliers:
                f = fate.setdefault(name, {})
                f[word] = f.get(word, 0) + 1
        out: dict = {"measurements": counts,
                     "out_of_order": {s["name"]: n for s, n in zip(self.sensors,
                                                                   self.out_of_order,
                                                                   strict=True)}}
        if self.options.outliers:
            out["injected_outliers"] = fate
        return out

    def deliver(self, t: float, ctl) -> list[tuple[int, float, int]]:
        out = []
        while self.pending and self.pending[0].arrives <= t + 1e-12:
            r = heapq.heappop(self.pending)
            if r.t < self.newest[r.sensor]:
                self.out_of_order[r.sensor] += 1
            self.newest[r.sensor] = max(self.newest[r.sensor], r.t)
            status = ctl.measure(r.sensor, r.t, r.z, r.q)
            out.append((r.sensor, r.t, status))
        self.log.extend(out)
        return out
