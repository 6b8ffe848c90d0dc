"""The generated estimator (codegen/estimator.c.in, docs/uncertainty.md) against an
independent extended Kalman filter written here from the equations, on the same recorded
readings; its consistency over a Monte Carlo of 50 runs; what it does with late,
out-of-order, outlying, missing and non-finite readings; no malloc in measure or step.

The oracle shares nothing with the generated code or the CasADi model: the range
finder's ray comes from MuJoCo's kinematics of the model file, the ray-cylinder distance
and its derivative (implicit differentiation of |P (o + s d - c)| = R) are written out
below, and the filter processes every reading that was in time, in the order it was
taken, from the prior.
"""

from __future__ import annotations

import math
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest
from malloc_hook import write_malloc_counter

from itasc_dsl import runtime
from itasc_dsl.backend import abi
from itasc_dsl.pipeline import Pipeline

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "tests" / "specs" / "uncertain_pantilt.itasc"
MODEL = ROOT / "tests" / "specs" / "models" / "pan_tilt.xml"
OK, GATED, LATE, UNUSABLE, REJECTED = (abi.status_value(n) for n in (
    "OK", "MEASUREMENT_GATED", "MEASUREMENT_LATE", "MEASUREMENT_UNUSABLE", "REJECTED_INPUT"))
CAMERA_AT = np.array([0.5, 0.0, 1.0])  # the spec's camera frame: turned by 180 deg about x
CAMERA_R = np.diag([1.0, -1.0, -1.0])
CUP_Z = 0.2
RADIUS = 0.04


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pantilt")
    Pipeline().compile_file(SPEC, out)
    return out


@pytest.fixture
def ctl(built):
    return runtime.load_controller(built)


# ---- the oracle -----------------------------------------------------------------------


class Laser:
    """The range finder's ray (origin, direction: the site's z axis) by MuJoCo."""

    def __init__(self) -> None:
        import mujoco

        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_path(str(MODEL))
        self.data = mujoco.MjData(self.model)
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "laser")

    def ray(self, q) -> tuple[np.ndarray, np.ndarray]:
        self.data.qpos[:] = q
        self.mj.mj_kinematics(self.model, self.data)
        return (self.data.site_xpos[self.site].copy(),
                self.data.site_xmat[self.site].reshape(3, 3)[:, 2].copy())


def range_model(o, d, c, radius):
    """Distance along the ray o + s d to the vertical cylinder of ``radius`` about c (x, y)
    and its derivative by (cx, cy); None where the ray passes the axis farther than
    0.95 radius (the model's rim), starts inside, or meets it behind."""
    on = np.array([o[0] - c[0], o[1] - c[1]])
    dn = np.array(d[:2])
    a, b = dn @ dn, on @ dn
    cc = on @ on - radius**2
    disc = b * b - a * cc
    if cc <= 0 or disc <= a * (1 - 0.95**2) * radius**2:
        return None
    s = (-b - math.sqrt(disc)) / a
    if s <= 0:
        return None
    w = on + s * dn  # from the axis to the hit point, in the horizontal plane
    return s, w / (w @ dn)


class Oracle:
    """x = [cx, cy, vx, vy], white acceleration of density qc on each axis."""

    def __init__(self, man: dict, laser: Laser) -> None:
        est = man["estimator"]
        self.x0 = np.array(est["prior_mean"])
        self.P0 = np.diag(np.array(est["prior_sd"]) ** 2)
        self.qc = np.array([m["drift"] ** 2 for m in est["motion"]])
        self.sensors = est["sensors"]
        self.horizon = est["horizon_s"]
        self.laser = laser

    def predict(self, x, P, dt):
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        Q = np.zeros((4, 4))
        for i in range(2):
            q = self.qc[i]
            Q[i, i] = q * dt**3 / 3
            Q[i, i + 2] = Q[i + 2, i] = q * dt**2 / 2
            Q[i + 2, i + 2] = q * dt
        return F @ x, F @ P @ F.T + Q

    def update(self, x, P, r):
        s = self.sensors[r["sensor"]]
        if s["kind"] == "pose":
            rows = s["rows"]
            h = (CAMERA_R.T @ (np.array([x[0], x[1], CUP_Z]) - CAMERA_AT))[rows]
            Hc = CAMERA_R.T[rows][:, :2]
            z = np.asarray(r["z"])[rows]
        else:
            o, d = self.laser.ray(r["q"])
            m = range_model(o, d, x[:2], s["radius"])
            if m is None:
                return x, P, UNUSABLE
            h, Hc = np.array([m[0]]), m[1][None, :]
            z = np.asarray(r["z"])[:1]
        H = np.hstack([Hc, np.zeros((len(h), 2))])
        R = np.diag(np.array(s["noise"])[s["rows"]] ** 2)
        S = H @ P @ H.T + R
        nu = z - h
        if nu @ np.linalg.solve(S, nu) > s["gate"] ** 2:
            return x, P, GATED
        K = P @ H.T @ np.linalg.inv(S)
        return x + K @ nu, (np.eye(4) - K @ H) @ P, OK

    def estimate(self, readings, t_start, t):
        """The estimate at t from the prior at t_start and ``readings`` (those in time),
        processed in the order they were taken."""
        x, P, tk = self.x0.copy(), self.P0.copy(), t_start
        fates = []
        for r in sorted(readings, key=lambda r: r["t"]):
            x, P = self.predict(x, P, r["t"] - tk)
            tk = r["t"]
            x, P, fate = self.update(x, P, r)
            fates.append(fate)
        x, P = self.predict(x, P, t - tk)
        return x, P, fates


# ---- recorded readings -----------------------------------------------------------------


def _truth(t):
    """The cup: (cx, cy) at time t, moving at (-1, 2) cm/s from (0.6, 0.1)."""
    return np.array([0.6 - 0.01 * t, 0.1 + 0.02 * t])


def _recording(laser: Laser, rng) -> list[dict]:
    """Readings of 3 s: the camera at 30 Hz (80 ms late), the laser at 50 Hz (20 ms late)
    with the pan-tilt aimed near the cup; some arrive out of order (jitter), one camera
    reading is an outlier, one laser reading points away (the model's ray misses), one
    arrives 200 ms late and one 0.5 s late (beyond the horizon of 0.25 s)."""
    out = []
    for k in range(90):
        t = k / 30
        c = _truth(t)
        pos = CAMERA_R.T @ (np.array([c[0], c[1], CUP_Z]) - CAMERA_AT)
        pos += np.array([0.002, 0.003, 0.005]) * rng.standard_normal(3)
        if k == 40:
            pos[:2] += 0.012  # an outlier: d about 6.6, beyond the gate of 3.7
        delay = 0.08 + (0.06 if k % 7 == 3 else 0.0)  # some overtaken by the next
        if k == 50:
            delay = 0.2  # 200 ms late: used, at its time
        if k == 60:
            delay = 0.5  # beyond the horizon
        out.append({"sensor": 0, "t": t, "z": list(pos) + [1.0, 0.0, 0.0, 0.0], "q": None,
                    "arrives": t + delay})
    for k in range(150):
        t = k / 50
        c = _truth(t)
        pan = math.atan2(c[1], c[0]) + 0.03 * math.sin(3 * t)  # a scan about the cup
        if k == 75:
            pan += 1.0  # pointing away: no hit in the model either
        q = np.array([pan, 0.05 * math.sin(2 * t)])
        o, d = laser.ray(q)
        m = range_model(o, d, c, RADIUS)
        z = (m[0] if m is not None else 1.0) + 0.001 * rng.standard_normal()
        out.append({"sensor": 1, "t": t, "z": [z], "q": q, "arrives": t + 0.02})
    return out


def test_estimator_matches_an_independent_ekf_on_recorded_readings(ctl):
    laser = Laser()
    oracle = Oracle(ctl.manifest, laser)
    rng = np.random.default_rng(7)
    readings = sorted(_recording(laser, rng), key=lambda r: r["arrives"])
    q0 = np.array([0.165, 0.0])
    dt, horizon = 0.01, oracle.horizon
    delivered, statuses, compared = [], {}, 0
    i = 0
    for k in range(320):
        t = k * dt
        while i < len(readings) and readings[i]["arrives"] <= t + 1e-9:
            r = readings[i]
            st = ctl.measure(r["sensor"], r["t"], r["z"], r["q"])
            late = k > 0 and r["t"] < (k - 1) * dt - horizon
            assert (st == LATE) == late, (r, st)
            statuses[(r["sensor"], r["t"])] = st
            if not late:
                delivered.append(r)
            i += 1
        res = ctl.step(q0, t)
        assert res.ok
        if k % 16 == 0 or k == 319:
            x, P = ctl.estimate()
            xo, Po, fates = oracle.estimate(delivered, 0.0, t)
            np.testing.assert_allclose(x, xo, rtol=0, atol=1e-10)
            np.testing.assert_allclose(P, Po, rtol=1e-8, atol=1e-14)
            compared += 1
    # the statuses measure() returned are the oracle's fates (when first processed)
    _x, _P, fates = oracle.estimate(delivered, 0.0, 3.2)
    fate = {(r["sensor"], r["t"]): f for r, f in zip(sorted(delivered, key=lambda r: r["t"]),
                                                        fates, strict=True)}
    assert statuses[(0, 40 / 30)] == GATED and fate[(0, 40 / 30)] == GATED
    assert statuses[(1, 75 / 50)] == UNUSABLE and fate[(1, 75 / 50)] == UNUSABLE
    assert statuses[(0, 60 / 30)] == LATE
    assert statuses[(0, 50 / 30)] == OK
    assert compared >= 20
    assert ctl.measurement_count(OK) == sum(1 for s in statuses.values() if s == OK) > 200
    # and it found the cup: within 2 mm of the truth at the end
    x, P = ctl.estimate()
    assert np.linalg.norm(x[:2] - _truth(3.19)) < 2e-3
    assert np.all(np.sqrt(np.diag(P)[:2]) < 2e-3)


def test_bad_readings_change_nothing(ctl):
    q0 = np.array([0.165, 0.0])
    ctl.step(q0, 0.0)
    x0, P0 = ctl.estimate()
    cam = [0.11, -0.09, 0.8, 1, 0, 0, 0]
    assert ctl.measure("camera", 0.0, [math.nan] + cam[1:]) == REJECTED
    assert ctl.measure("camera", math.inf, cam) == REJECTED
    assert ctl.measure("laser", 0.0, [0.5], None) == REJECTED  # its model needs q
    assert ctl.measure("laser", 0.0, [0.5], [math.nan, 0.0]) == REJECTED
    assert ctl.measure("laser", 0.0, [0.5], [1e10, 0.0]) == REJECTED  # outside the window
    assert ctl._measure(ctl._work, 5, 0.0, None, ctl._ptr(np.zeros(7))) == REJECTED
    assert ctl._measure(ctl._work, -1, 0.0, None, ctl._ptr(np.zeros(7))) == REJECTED
    assert ctl.measure("camera", 0.0, [1e300, 1e300, 0.8, 1, 0, 0, 0]) == GATED
    assert ctl.measure("camera", 10.0, cam) == REJECTED  # taken 10 s after the last step
    ctl.step(q0, 0.0)
    x1, P1 = ctl.estimate()
    np.testing.assert_array_equal(x0, x1)
    np.testing.assert_array_equal(P0, P1)
    # time going backwards in step is refused and the estimate stays put
    ctl.step(q0, 0.1)
    x2, _ = ctl.estimate()
    assert ctl.step(q0, 0.05).status == abi.status_value("TIME_BACKWARDS")
    np.testing.assert_array_equal(x2, ctl.estimate()[0])


def _chi2(p: float, k: int) -> float:
    """Chi-square quantile by Wilson and Hilferty's approximation (0.1 % at k = 200)."""
    z = {0.025: -1.959964, 0.975: 1.959964}[p]
    return k * (1 - 2 / (9 * k) + z * math.sqrt(2 / (9 * k))) ** 3


def test_consistency_over_50_runs(ctl):
    """NEES e' P^-1 e of the estimate the rows use, averaged over 50 runs in which the
    cup moves as the model says (white acceleration of the declared density, a start
    drawn from the prior) and the camera reads with the declared noise and latency: the
    average stays inside the two-sided 95 % chi-square bounds of 4 x 50 degrees of
    freedom at (nearly) every instant."""
    man = ctl.manifest["estimator"]
    oracle = Oracle(ctl.manifest, Laser())
    rng = np.random.default_rng(11)
    runs, n, rate, latency = 50, 90, 30.0, 0.08
    cam_sd = np.array(man["sensors"][0]["noise"])
    nees = np.zeros((runs, n))
    L0 = np.linalg.cholesky(oracle.P0)
    q0 = np.array([0.165, 0.0])
    for run in range(runs):
        ctl.reset()
        x = oracle.x0 + L0 @ rng.standard_normal(4)
        grid = sorted({round(k / rate, 9) for k in range(n)} |
                      {round(k / rate + latency, 9) for k in range(n)})
        truth, t_prev = {}, 0.0
        for t in grid:
            xm, Q = oracle.predict(x, np.zeros((4, 4)), t - t_prev)
            x = xm + np.linalg.cholesky(Q + 1e-30 * np.eye(4)) @ rng.standard_normal(4)
            truth[t], t_prev = x.copy(), t
        ctl.step(q0, 0.0)
        for k in range(n):
            ts = round(k / rate, 9)
            c = truth[ts]
            pos = CAMERA_R.T @ (np.array([c[0], c[1], CUP_Z]) - CAMERA_AT)
            pos += cam_sd * rng.standard_normal(3)
            ta = round(ts + latency, 9)
            assert ctl.measure("camera", ts, list(pos) + [1, 0, 0, 0]) in (OK, GATED)
            ctl.step(q0, ta)
            xe, P = ctl.estimate()
            e = xe - truth[ta]
            nees[run, k] = e @ np.linalg.solve(P, e)
    anees = nees.mean(axis=0)
    lo, hi = _chi2(0.025, 4 * runs) / runs, _chi2(0.975, 4 * runs) / runs
    inside = np.mean((anees >= lo) & (anees <= hi))
    assert inside >= 0.9, (inside, anees.min(), anees.max())
    assert lo <= float(np.mean(anees)) <= hi


def test_measure_and_step_do_not_call_malloc(built, tmp_path):
    hook = write_malloc_counter(tmp_path)
    main = tmp_path / "loop.c"
    main.write_text(textwrap.dedent("""
        #include <stdio.h>
        #include "pantilt.h"
        extern long itasc_mallocs;
        static double work[1 << 18];
        int main(void) {
            double q[PANTILT_NQ] = {0.165, 0.0}, qd[PANTILT_NQ], x[PANTILT_NX];
            double cam[7] = {0.1, -0.1, 0.8, 1, 0, 0, 0}, rng[1] = {0.55};
            long before; int k, bad = 0;
            pantilt_init(work);
            pantilt_step(work, 0.0, q, 0, qd, 0);
            before = itasc_mallocs;
            for (k = 1; k < 2000; ++k) {
                double t = k * 1e-3;
                if (k % 33 == 0) pantilt_measure(work, PANTILT_SENSOR_CAMERA, t - 0.08, 0, cam);
                if (k % 20 == 0) pantilt_measure(work, PANTILT_SENSOR_LASER, t - 0.02, q, rng);
                if (pantilt_step(work, t, q, 0, qd, 0) > 1) ++bad;
                pantilt_estimate(work, x, 0);
            }
            printf("%ld %d\\n", itasc_mallocs - before, bad);
            return 0;
        }
    """))
    exe = tmp_path / "loop"
    subprocess.run(["gcc", "-O2", "-I", str(built), str(main), str(hook), "-ldl",
                    "-L", str(built), "-lpantilt", f"-Wl,-rpath,{built}", "-lm",
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["0", "0"]


STRESS = r"""
/* Random readings against the estimator under ASan + UBSan (tests/test_estimator.py). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "pantilt.h"

static uint64_t rs = 88172645463325252ull;
static uint64_t rnd(void) { rs ^= rs << 13; rs ^= rs >> 7; rs ^= rs << 17; return rs; }
static double unif(void) { return (double)(rnd() >> 11) / 9007199254740992.0; }
static double weird(void) {
    switch (rnd() % 4) { case 0: return NAN; case 1: return INFINITY; case 2: return -1e300;
    default: return 1e300; }
}

int main(int argc, char **argv) {
    const int steps = argc > 1 ? atoi(argv[1]) : 3000;
    static double work[1 << 17], moved[1 << 17];
    double *w = work, q[PANTILT_NQ], qd[PANTILT_NQ], x[PANTILT_NX], P[PANTILT_NX * PANTILT_NX];
    double t = 0.0;
    int k, i, st;
    pantilt_init(w);
    for (k = 0; k < steps; ++k) {
        int n = (int)(rnd() % 4), bursts = rnd() % 97 == 0 ? 60 : 1;  /* now and then a flood */
        q[0] = 0.165 + 0.3 * (unif() - 0.5);
        q[1] = 0.2 * (unif() - 0.5);
        for (i = 0; i < n * bursts; ++i) {
            double z[7] = {0.1 + 0.05 * unif(), -0.1 + 0.05 * unif(), 0.8, 1, 0, 0, 0};
            double r[1] = {0.3 + 0.4 * unif()};
            /* taken now, a little earlier, far too early, or after t */
            double stamp = t - (rnd() % 5 == 0 ? 2.0 * unif() : 0.2 * unif()) + 0.01 * unif();
            if (rnd() % 50 == 0) z[rnd() % 7] = weird();
            if (rnd() % 50 == 0) r[0] = weird();
            if (rnd() % 80 == 0) stamp = weird();
            st = rnd() % 2 ? pantilt_measure(w, PANTILT_SENSOR_CAMERA, stamp, 0, z)
                           : pantilt_measure(w, PANTILT_SENSOR_LASER, stamp,
                                             rnd() % 40 ? q : 0, r);
            if (st != PANTILT_OK && st != PANTILT_MEASUREMENT_GATED &&
                st != PANTILT_MEASUREMENT_LATE && st != PANTILT_MEASUREMENT_UNUSABLE &&
                st != PANTILT_REJECTED_INPUT) { printf("measure status %d\n", st); return 2; }
        }
        if (rnd() % 500 == 0) {  /* any sensor index, with a reading as long as any */
            double z[7] = {0.1, -0.1, 0.8, 1, 0, 0, 0};
            pantilt_measure(w, (int)(rnd() % 9) - 4, t, q, z);
        }
        t += rnd() % 3 ? 1e-3 : 0.05 * unif();
        if (rnd() % 1000 == 0) t *= 1e290;  /* a clock gone wild: predictions overflow */
        st = pantilt_step(w, t, q, 0, qd, 0);
        for (i = 0; i < PANTILT_NQ; ++i)
            if (!isfinite(qd[i])) { printf("qdot not finite at %d\n", k); return 3; }
        pantilt_estimate(w, x, P);
        for (i = 0; i < PANTILT_NX; ++i)
            if (!isfinite(x[i]) || !(P[i * PANTILT_NX + i] >= 0.0)) {
                printf("estimate not finite or P not positive at %d\n", k); return 4;
            }
        if (st > 1 && st != PANTILT_TIME_BACKWARDS) { printf("step status %d\n", st); return 5; }
        if (rnd() % 300 == 0) {  /* the workspace may be moved between calls */
            double *other = w == work ? moved : work;
            memcpy(other, w, pantilt_work_size());
            w = other;
        }
        if (rnd() % 1500 == 0 || t > 1e200) { pantilt_init(w); t = 0.0; }
    }
    printf("ok %d\n", pantilt_measurement_count(w, PANTILT_OK));
    return 0;
}
"""


def test_random_readings_under_sanitizers(built, tmp_path):
    """AddressSanitizer and UBSan around 3000 steps with random readings: late, early,
    taken after the step, floods that overflow the buffer, NaN/Inf/huge values, NULL q,
    bad sensor indices, the workspace moved, re-init, the clock jumping to 1e290 s (the
    prediction overflows: the estimator restarts from its prior). qdot and the estimate
    stay finite, every status is one of measure's, and no step is NONFINITE_DATA."""
    from itasc_dsl.backend import build

    driver = tmp_path / "stress.c"
    driver.write_text(STRESS)
    exe = tmp_path / "stress"
    cmd = [build.find_cc(), "-std=c99", "-Wall", "-Wextra", "-fsanitize=address,undefined",
           "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O0",
           "-I", str(built), "-I", str(build.daqp_include_dir()), "-o", str(exe),
           str(driver), str(built / "pantilt.c"), str(build.daqp_static_lib()), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    env = {"ASAN_OPTIONS": "detect_leaks=1:exitcode=23",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=24", "PATH": "/usr/bin"}
    proc = subprocess.run([str(exe), "3000"], capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert proc.stdout.startswith("ok ") and int(proc.stdout.split()[1]) > 0
