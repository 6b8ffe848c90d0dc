"""The generated C of every spec under AddressSanitizer + UBSan, and under valgrind.

For each spec in specs/, the controller's C file is built together with a small C driver
(``DRIVER`` below, generated per controller with its joint limits) with
``-fsanitize=address,undefined -fno-omit-frame-pointer -g`` (and
``-fno-sanitize-recover=all``, ``UBSAN_OPTIONS=halt_on_error=1``: any report is fatal).
The driver runs random steps: q uniform in the joint range widened by 0.5 rad on each
side (so often outside the limits) or, one step in five, within 5 mrad of the spec's
initial configuration, t increasing by random amounts, and now and then a
NaN/Inf/huge value in q, p or t, a zero quaternion in p, t going backwards, a random
phase entered with ``set_phase``, a call to ``outputs``, the workspace moved with
memcpy, re-``init``. It exits non-zero if a qdot is not finite or above its joint's
velocity limit, or a status is outside 0..6. ASan/UBSan exit with their own non-zero
code and a report on stderr.

``libdaqpstat.a`` (from the casadi wheel) is not instrumented: ASan and UBSan check
the controller's own code (including its accesses to the workspace it shares with
DAQP), not DAQP's; valgrind, which needs no instrumentation, covers DAQP too.

Valgrind (memcheck, ``--error-exitcode=1 --leak-check=full``, leaks of every kind but
"still reachable" are errors) runs a plain ``-O1 -g`` build of the same driver (in the
test suite linked to the controller's ``lib<name>.so``; skipped if valgrind is not
installed). A positive control plants a heap overflow, a signed overflow and a leak in a
small program and checks that each tool reports it.

Test suite: ``SANITIZE_STEPS`` (default 3,000) steps per spec, ``VALGRIND_STEPS``
(default 300). Long run (`make sanitize`):
``python tests/test_sanitizers.py --steps 100000 --valgrind-steps 5000``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from itasc_dsl.backend import build  # noqa: E402
from itasc_dsl.pipeline import Pipeline, check_file  # noqa: E402
from itasc_dsl.symbolic.lower import lower  # noqa: E402

# sanitizer builds and runs of every spec: the slow lane
pytestmark = pytest.mark.slow

SPECS = sorted((ROOT / "specs").glob("*.itasc"))
STEPS = int(os.environ.get("SANITIZE_STEPS", "3000"))
VALGRIND_STEPS = int(os.environ.get("VALGRIND_STEPS", "300"))
SAN_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer", "-g", "-O0")
PLAIN_FLAGS = ("-g", "-O1")
SAN_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=23",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=24"}

DRIVER = r"""
/* Random-input driver for a generated controller (tests/test_sanitizers.py). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "@name@.h"

static const double qmin[@U@_NQ] = { @qmin@ };
static const double qmax[@U@_NQ] = { @qmax@ };
static const double vmax[@U@_NQ] = { @vmax@ };
static const double qinit[@U@_NQ] = { @qinit@ };
static const double pdef[@U@_NP > 0 ? @U@_NP : 1] = { @pdef@ };

static uint64_t rs = 88172645463325252ull;
static uint64_t rnd(void) { rs ^= rs << 13; rs ^= rs >> 7; rs ^= rs << 17; return rs; }
static double uni(void) { return (double)(rnd() >> 11) * (1.0 / 9007199254740992.0); }
static double odd(void) {
    switch (rnd() % 6) {
    case 0: return NAN;
    case 1: return INFINITY;
    case 2: return -INFINITY;
    case 3: return 1e300;
    case 4: return -1e300;
    default: return 0.0;
    }
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 1000, k;
    int i, status, counts[8] = {0};
    double t = 0.0, tt;
    double q[@U@_NQ], p[@U@_NP > 0 ? @U@_NP : 1], qdot[@U@_NQ];
    double *y = malloc(sizeof(double) * (@U@_NY > 0 ? @U@_NY : 1));
    double *jac = malloc(sizeof(double) * (@U@_NY > 0 ? @U@_NY : 1) * @U@_NQ);
    size_t ws = @P@work_size();
    void *work = malloc(ws), *work2 = malloc(ws);
    if (argc > 2) rs = (uint64_t)atoll(argv[2]) * 2654435761ull + 1;
    if (!work || !work2 || !y || !jac) return 2;
    if (@P@init(work) != @U@_OK) return 2;
    for (k = 0; k < steps; ++k) {
        unsigned kind = (unsigned)(rnd() % 40);
        for (i = 0; i < @U@_NQ; ++i) {
            double lo = isfinite(qmin[i]) ? qmin[i] : -3.0, hi = isfinite(qmax[i]) ? qmax[i] : 3.0;
            q[i] = lo - 0.5 + (hi - lo + 1.0) * uni();
        }
        if (kind >= 12 && kind < 20)  /* near the spec's initial configuration */
            for (i = 0; i < @U@_NQ; ++i) q[i] = qinit[i] + 0.01 * (uni() - 0.5);
        for (i = 0; i < @U@_NP; ++i) p[i] = pdef[i] + 0.05 * (uni() - 0.5);
        t += 0.001 + 0.05 * uni();
        tt = t;
        if (kind == 0) q[rnd() % @U@_NQ] = odd();
        if (kind == 1 && @U@_NP > 0) p[rnd() % (@U@_NP > 0 ? @U@_NP : 1)] = odd();
        if (kind == 2) tt = odd();
        if (kind == 3) tt = t - 1.0;
        if (kind == 4 && @U@_NP >= 7) { p[3] = p[4] = p[5] = p[6] = 0.0; }
        if (kind == 5)
            @P@set_phase(work, (int)(rnd() % (@U@_NPHASES + 1)) - (rnd() % 2 ? 0 : 1), t);
        if (kind == 6) {
            status = @P@outputs(work, t, q, @U@_NP > 0 ? p : NULL, y, jac);
            if (status != @U@_OK && status != @U@_REJECTED_INPUT && status != @U@_NONFINITE_DATA) {
                fprintf(stderr, "outputs status %d\n", status);
                return 4;
            }
        }
        if (kind == 7) { memcpy(work2, work, ws); { void *s = work; work = work2; work2 = s; } }
        if (kind == 8 && rnd() % 8 == 0) { @P@init(work); t = 0.0; tt = 0.0; }
        if (kind == 9) t += 1e3 * uni();  /* a long pause: phases time out */
        status = @P@step(work, tt, q, (kind == 10 || @U@_NP == 0) ? NULL : p, qdot,
                         (kind == 11) ? NULL : y);
        if (status < 0 || status > 6) {
            fprintf(stderr, "step %ld: status %d\n", k, status);
            return 3;
        }
        counts[status]++;
        for (i = 0; i < @U@_NQ; ++i)
            if (!isfinite(qdot[i]) || fabs(qdot[i]) > vmax[i] * (1.0 + 1e-9) + 1e-12) {
                fprintf(stderr, "step %ld: qdot[%d] = %g (status %d)\n", k, i, qdot[i], status);
                return 3;
            }
        /* a huge t that was accepted: every later step would be "backwards"; start over */
        if (kind == 2 && status != @U@_REJECTED_INPUT) { @P@init(work); t = 0.0; }
        (void)@P@status_name(status);
        (void)@P@last_level(work);
        (void)@P@level_slack(work, 1 + (int)(rnd() % (@U@_NLEVELS + 1)));
        (void)@P@iterations(work);
        (void)@P@phase_start(work);
        (void)@P@last_constraint(work);
        (void)@P@solver_exitflag(work);
    }
    printf("steps %ld", steps);
    for (i = 0; i < 8; ++i) printf(" %s=%d", @P@status_name(i), counts[i]);
    printf("\n");
    free(work);
    free(work2);
    free(y);
    free(jac);
    return 0;
}
"""


def _fmt(values) -> str:
    out = []
    for v in values:
        v = float(v)
        out.append("INFINITY" if v == float("inf") else "-INFINITY" if v == -float("inf")
                   else repr(v))
    return ", ".join(out) if out else "0.0"


def generate(spec: Path, folder: Path) -> tuple[Path, Path, str]:
    """Compile the spec's controller into ``folder``; write the driver. -> (c, driver, name)"""
    program, _ = check_file(spec)
    problem = lower(program)
    res = Pipeline().compile_problem(problem, folder)
    name = res.name
    lims = res.manifest_file.read_text(encoding="utf-8")
    import yaml

    man = yaml.safe_load(lims)
    jl = man["extra"]["joint_limits"]
    text = (DRIVER.replace("@name@", name).replace("@U@", name.upper())
            .replace("@P@", name + "_")
            .replace("@qmin@", _fmt(j["lower"] for j in jl))
            .replace("@qmax@", _fmt(j["upper"] for j in jl))
            .replace("@vmax@", _fmt(j["velocity"] for j in jl))
            .replace("@qinit@", _fmt(man["extra"]["initial_configuration"]))
            .replace("@pdef@", _fmt(man.get("parameter_defaults") or [])))
    driver = folder / "driver.c"
    driver.write_text(text, encoding="utf-8")
    return res.c_file, driver, name


def compile_driver(c_file: Path, driver: Path, exe: Path, flags) -> None:
    cmd = [build.find_cc(), "-std=c99", "-Wall", "-Wextra", *flags, "-I", str(c_file.parent),
           "-I", str(build.daqp_include_dir()), "-o", str(exe), str(driver), str(c_file),
           str(build.daqp_static_lib()), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr[-4000:]}"


def link_driver(c_file: Path, driver: Path, exe: Path, name: str) -> None:
    """The driver alone (-O1 -g), linked to the controller's ``lib<name>.so`` as built by
    itascc (-O2): no second compile of the big generated file (the test suite's valgrind
    run; the long run builds everything with -g)."""
    folder = c_file.parent
    cmd = [build.find_cc(), "-std=c99", "-Wall", "-Wextra", *PLAIN_FLAGS, "-I", str(folder),
           "-o", str(exe), str(driver), "-L", str(folder), f"-l{name}",
           f"-Wl,-rpath,{folder}", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr[-4000:]}"


def run_sanitized(exe: Path, steps: int, seed: int = 1) -> subprocess.CompletedProcess:
    env = dict(os.environ, **SAN_ENV)
    env.pop("LD_PRELOAD", None)
    return subprocess.run([str(exe), str(steps), str(seed)], capture_output=True, text=True,
                          env=env, timeout=3600)


def run_valgrind(exe: Path, steps: int, seed: int = 1) -> subprocess.CompletedProcess:
    cmd = ["valgrind", "--tool=memcheck", "--error-exitcode=1", "--leak-check=full",
           "--show-leak-kinds=all", "--errors-for-leak-kinds=definite,indirect,possible",
           "--track-origins=yes", str(exe), str(steps), str(seed)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=3600)


def valgrind_summary(stderr: str) -> dict[str, str]:
    """The lines of memcheck's summary that matter: errors, heap in use at exit, leaks."""
    out = {}
    for line in stderr.splitlines():
        body = line.split("== ", 1)[-1].strip()
        for key in ("ERROR SUMMARY:", "in use at exit:", "total heap usage:",
                    "All heap blocks were freed", "definitely lost:", "indirectly lost:",
                    "possibly lost:", "still reachable:"):
            if body.startswith(key):
                out[key.rstrip(":")] = body
    return out


def valgrind_clean(proc) -> bool:
    s = valgrind_summary(proc.stderr)
    return (proc.returncode == 0 and s.get("ERROR SUMMARY", "").startswith(
        "ERROR SUMMARY: 0 errors from 0 contexts")
        and ("All heap blocks were freed" in s or "in use at exit: 0 bytes" in s.get(
            "in use at exit", "")))


def status_counts(stdout: str) -> dict[str, int]:
    """The driver's last line: ``steps N ok=.. relaxed=.. ...``."""
    words = stdout.strip().splitlines()[-1].split()
    return {k: int(v) for k, v in (w.split("=") for w in words[2:])}


def _report(proc) -> str:
    return f"exit {proc.returncode}\nstdout: {proc.stdout[-2000:]}\nstderr: {proc.stderr[-6000:]}"


@pytest.fixture(scope="module", params=SPECS, ids=lambda p: p.stem)
def generated(request, tmp_path_factory):
    from itasc_dsl.errors import SpecErrors

    folder = tmp_path_factory.mktemp("san_" + request.param.stem)
    try:
        return generate(request.param, folder)
    except SpecErrors as e:  # a spec being edited; test_frontend reports it
        pytest.skip(f"{request.param.name} does not check: {e}")


def test_asan_ubsan_random_steps(generated):
    c_file, driver, name = generated
    exe = c_file.parent / "driver_asan"
    compile_driver(c_file, driver, exe, SAN_FLAGS)
    proc = run_sanitized(exe, STEPS)
    assert proc.returncode == 0, _report(proc)
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr, \
        _report(proc)
    assert proc.stdout.startswith(f"steps {STEPS}")
    counts = status_counts(proc.stdout)
    # the bad-input branches of the driver really ran, and so did the cascade
    assert counts["rejected_input"] > 0 and counts["time_backwards"] > 0, counts
    assert counts["ok"] + counts["relaxed"] > STEPS // 4, counts


BUGGY = r"""
#include <stdlib.h>
int main(int argc, char **argv) {
    double *a = malloc(4 * sizeof(double));
    int i = argc + 3, n = argc > 5 ? 1 : 2147483647;
    a[i] = 1.0;                        /* heap overflow by one: ASan, memcheck */
    n += argc;                         /* signed overflow: UBSan */
    (void)argv;
    return (int)a[0] + (n & 1);        /* a never freed: a leak; a[0] uninitialised */
}
"""


@pytest.mark.parametrize("tool", ["asan", "ubsan", "valgrind"])
def test_the_harness_catches_a_planted_bug(tool, tmp_path):
    """Positive control: the same flags, options and checks on a program with a heap
    overflow, a signed overflow and a leak must fail (else "clean" would mean nothing)."""
    if tool == "valgrind" and shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    src = tmp_path / "buggy.c"
    src.write_text(BUGGY, encoding="utf-8")
    exe = tmp_path / "buggy"
    flags = {"asan": SAN_FLAGS, "ubsan": ("-fsanitize=undefined", *SAN_FLAGS[1:]),
             "valgrind": PLAIN_FLAGS}[tool]
    proc = subprocess.run([build.find_cc(), *flags, "-o", str(exe), str(src)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    if tool == "valgrind":
        proc = run_valgrind(exe, 1)
        assert not valgrind_clean(proc), _report(proc)
        assert "Invalid write of size 8" in proc.stderr, _report(proc)
        assert "definitely lost: 32 bytes" in valgrind_summary(proc.stderr)[
            "definitely lost"], _report(proc)
    else:
        proc = run_sanitized(exe, 1)
        assert proc.returncode != 0, _report(proc)
        want = "heap-buffer-overflow" if tool == "asan" else "signed integer overflow"
        assert want in proc.stderr, _report(proc)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_valgrind_memcheck(generated):
    c_file, driver, name = generated
    exe = c_file.parent / "driver_plain"
    link_driver(c_file, driver, exe, name)
    proc = run_valgrind(exe, VALGRIND_STEPS)
    assert valgrind_clean(proc), _report(proc)
    assert proc.stdout.startswith(f"steps {VALGRIND_STEPS}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="long sanitizer + valgrind run (make sanitize)")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--valgrind-steps", type=int, default=5_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", help="write the per-spec results to this file")
    args = ap.parse_args(argv)
    failed = 0
    results = []
    with tempfile.TemporaryDirectory(prefix="itasc_san_") as tmp:
        for spec in SPECS:
            folder = Path(tmp) / spec.stem
            entry: dict = {"spec": spec.name}
            results.append(entry)
            try:
                c_file, driver, name = generate(spec, folder)
            except Exception as e:  # noqa: BLE001 - report and go on
                print(f"{spec.name}: cannot compile ({e}); skipped")
                entry["skipped"] = str(e)
                continue
            exe = folder / "driver_asan"
            t0 = time.perf_counter()
            compile_driver(c_file, driver, exe, SAN_FLAGS)
            proc = run_sanitized(exe, args.steps, args.seed)
            ok = (proc.returncode == 0 and "runtime error" not in proc.stderr
                  and "Sanitizer" not in proc.stderr
                  and proc.stdout.startswith(f"steps {args.steps}"))
            failed += not ok
            entry.update(asan_ubsan_steps=args.steps, asan_ubsan_clean=ok,
                         asan_ubsan_s=time.perf_counter() - t0,
                         asan_ubsan_statuses=status_counts(proc.stdout) if ok else None)
            print(f"{spec.name}: asan+ubsan {'clean' if ok else 'FAILED'} "
                  f"({time.perf_counter() - t0:.0f} s) {proc.stdout.strip()}", flush=True)
            if not ok:
                print(_report(proc))
            if shutil.which("valgrind"):
                exe2 = folder / "driver_plain"
                t0 = time.perf_counter()
                compile_driver(c_file, driver, exe2, PLAIN_FLAGS)
                proc = run_valgrind(exe2, args.valgrind_steps, args.seed)
                ok = valgrind_clean(proc)
                failed += not ok
                summary = valgrind_summary(proc.stderr)
                entry.update(valgrind_steps=args.valgrind_steps, valgrind_clean=ok,
                             valgrind_s=time.perf_counter() - t0, valgrind_summary=summary)
                print(f"{spec.name}: valgrind {'clean' if ok else 'FAILED'} "
                      f"({time.perf_counter() - t0:.0f} s) {proc.stdout.strip()}", flush=True)
                for line in summary.values():
                    print(f"    {line}")
                if not ok:
                    print(_report(proc))
            else:
                print(f"{spec.name}: valgrind not installed, skipped")
    if args.json:
        import json

        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=1), encoding="utf-8")
    print("sanitize:", "all clean" if not failed else f"{failed} FAILED")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
