"""itasc-dsl benchmarks (issue 6): step latency, side by side with mink, compile time,
scaling, no allocation.  ``make bench`` runs it; writes benchmarks/results.{md,json} and
benchmarks/scaling.png.  Build products go to benchmarks/work/ (git-ignored).

    python benchmarks/run.py [--quick] [--no-scaling] [--steps N]

C timings are pinned to one core with ``taskset -c 1`` when that is available.  The
machine is shared and noisy: compare the ratios of one run, not absolute numbers across
runs.  docs/benchmarks.md explains every measurement and the mink mapping.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

import make_models  # noqa: E402
import make_specs as ms  # noqa: E402
from bench_core import (  # noqa: E402
    DT,
    MINK_VERSION,
    build_harness,
    build_malloc_counter,
    compile_timed,
    ensure_mink,
    log,
    manifest,
    run_harness,
    stats,
    taskset_prefix,
)
from common_problem import Common, agreement_points, c_qdot, frame_error  # noqa: E402
from compile_bench import (  # noqa: E402
    compile_specs,
    frozen_reference,
    kernel_cache,
    section_compile_e2e,  # noqa: E402
)
from report import goals, plot, write_md  # noqa: E402

# ---- sections ----------------------------------------------------------------------------


def section_compile(quick: bool) -> tuple[list[dict], dict]:
    """Every spec of the compile table, stage by stage in this process (the object cache
    holding only the kernel, so gcc compiles each spec's own parts)."""
    rows = []
    builds = {}
    template = kernel_cache()
    for label, spec, ov in compile_specs():
        log(f"compile {label}")
        cache = WORK / "caches" / "stages"
        shutil.rmtree(cache, ignore_errors=True)
        shutil.copytree(template, cache)
        os.environ["ITASC_CACHE_DIR"] = str(cache)
        key = re.sub(r"\W+", "_", label)
        try:
            r = compile_timed(spec, WORK / key, ov or None)
        except Exception as e:  # noqa: BLE001 - a spec others are editing; report it
            msg = str(getattr(e, "diagnostics", "") or e)
            log(f"  FAILED: {type(e).__name__}: {msg[:300]}")
            rows.append({"spec": label, "error": f"{type(e).__name__}: {msg[:300]}"})
            continue
        r["spec"] = label
        rows.append(r)
        builds[label] = WORK / key
    os.environ["ITASC_CACHE_DIR"] = str(WORK / "cache_scratch")
    named = {"pinch_grasp": builds["specs/pinch_grasp.itasc"],
             "pinch_grasp_nomanip": builds["specs/pinch_grasp.itasc --set manipulability=off"]}
    return rows, {"builds": {k: str(v) for k, v in named.items()}}


def section_reference(builds: dict, steps: int, warmup: int, rounds: int = 5) -> dict:
    """The reference controller's step, and main's as of the issue (the frozen C of the
    calibration, built the way main built it) in the same run: the ratio of the two is the
    speed-up on whatever machine this runs."""
    frozen = frozen_reference()
    from compile_bench import calibration_command

    subprocess.run(calibration_command(frozen), check=True, capture_output=True)
    dirs = {"pinch_grasp": Path(builds["pinch_grasp"]),
            "pinch_grasp_nomanip": Path(builds["pinch_grasp_nomanip"]),
            "pinch_grasp_main": frozen}
    for d in dirs.values():
        build_harness(d, manifest(d)["name"])
    # Interleaved rounds: one run of each controller per round, so that a slow stretch of
    # the shared machine slows all three; the goal is the median of the rounds' ratios
    # (one pass each gave 0.42x and 0.63x in two runs of the same build, 2026-12-16).
    runs: dict[str, list[dict]] = {label: [] for label in dirs}
    for k in range(rounds):
        for label, d in dirs.items():
            log(f"C step latency {label} (round {k + 1}/{rounds})")
            runs[label].append(run_harness(d, "data", steps, warmup))
    res = {}
    for label, rs in runs.items():  # the round with the median p50 stands for the label
        order = sorted(range(rounds), key=lambda i: rs[i]["p50_us"])
        res[label] = dict(rs[order[rounds // 2]],
                          rounds_p50_us=[r["p50_us"] for r in rs])
    res["ratio_rounds"] = [n["p50_us"] / m["p50_us"] for n, m in
                           zip(runs["pinch_grasp"], runs["pinch_grasp_main"], strict=True)]
    return res


def _trace_us(build_dir: Path, mode: str) -> np.ndarray:
    return np.loadtxt(build_dir / f"trace_{mode}.txt", dtype=np.int64, ndmin=2)[:, 0] / 1e3


def section_common(steps_c: int, steps_py: int, warmup: int, rounds: int = 5) -> dict:
    """The common problem, every implementation in the same run, interleaved in
    ``rounds`` rounds (each a closed loop from q0 towards the default target) so that a
    change of the machine's load affects them alike; statistics over all rounds."""
    spec = HERE / "specs" / "common_arm.itasc"
    d = WORK / "common_arm"
    comp = compile_timed(spec, d)
    build_harness(d, "common_arm")
    c = Common(d)
    have_mink = ensure_mink() is not None
    makers = {"generated C, from Python (binding: extension)": c.generated_python,
              "generated C, from Python (binding: ctypes fallback)": c.generated_python_ctypes,
              "CasADi step function from Python (data + ca.conic daqp)": c.casadi_step,
              "CasADi data from Python + qpsolvers daqp": c.casadi_data_qpsolvers,
              "plain Python: Pinocchio + qpsolvers daqp": c.pinocchio_qpsolvers}
    if have_mink:
        makers[f"mink {MINK_VERSION} solve_ik daqp (update + solve_ik)"] = c.mink
    samples: dict[str, list[np.ndarray]] = {k: [] for k in makers}
    c_samples = []
    c_status = np.zeros(8, dtype=int)
    mink_only: list[float] = []
    n_c, n_py = max(steps_c // rounds, 1), max(steps_py // rounds, 1)
    per_round: list[dict] = []  # each round's p50s: the ratios are taken round by round
    for rnd in range(rounds):
        log(f"common problem: round {rnd + 1}/{rounds}")
        c_run = run_harness(d, "step", n_c, warmup)
        c_samples.append(_trace_us(d, "step"))
        c_status += np.array(c_run["status_counts"])
        this = {"c": float(np.percentile(c_samples[-1], 50))}
        for name, make in makers.items():
            f = make()
            q = np.array(c.q0)
            mine, alone = [], []
            for k in range(min(warmup, 100) + n_py):
                t0 = time.perf_counter_ns()
                v = f(q, c.p0)
                t1 = time.perf_counter_ns()
                if k >= min(warmup, 100):
                    mine.append((t1 - t0) / 1e3)
                if have_mink and name.startswith("mink") and k >= min(warmup, 100):
                    # solve_ik alone at the same q (configuration already updated)
                    t0 = time.perf_counter_ns()
                    f.solve_only()
                    alone.append((time.perf_counter_ns() - t0) / 1e3)
                q = q + DT * np.asarray(v)
            samples[name] += mine
            mink_only += alone
            this[name] = float(np.percentile(mine, 50))
            if alone:
                this["mink solve_ik alone"] = float(np.percentile(alone, 50))
        per_round.append(this)
    out = {"compile": comp, "c": {**stats(np.concatenate(c_samples)),
                                  "status_counts": c_status.tolist()},
           "rounds": rounds}
    timings = {name: stats(np.array(v)) for name, v in samples.items()}
    if have_mink:
        timings[f"mink {MINK_VERSION} solve_ik alone (after Configuration.update)"] = \
            stats(np.array(mink_only))
    base = out["c"]["p50_us"]
    for st in timings.values():
        st["ratio_to_c_p50"] = st["p50_us"] / base
    out["python"] = timings
    out["per_round"] = per_round
    out["rollout"] = _rollout_vs_c(d, c, steps_py * 5, warmup)

    # agreement: qdot of every implementation against the generated controller (C)
    agree = []
    for label, q, p in agreement_points(c):
        ref = c_qdot(d, q, p)
        row = {"point": label, "q": q.tolist(), "p": list(map(float, p)),
               "frame_error": frame_error(c, q, p), "qdot_c": ref.tolist(),
               "max_abs_qdot": float(np.abs(ref).max()),
               "at_limit": bool(np.any(np.isclose(ref, c.qdot_lo(q), rtol=0, atol=1e-9)
                                       | np.isclose(ref, c.qdot_hi(q), rtol=0, atol=1e-9))),
               "diff": {}}
        for name, make in makers.items():
            v = np.asarray(make()(np.array(q), np.asarray(p)), dtype=float)
            row["diff"][name] = float(np.abs(v - ref).max())
        agree.append(row)
    out["agreement"] = agree
    return out


def _rollout_vs_c(d: Path, c: Common, steps: int, warmup: int, rounds: int = 5) -> dict:
    """The kinematic loop of `steps` steps: in C (the harness's loop mode, timed as a whole)
    and from Python through Controller.rollout (one call), alternating; medians."""
    import itasc_dsl

    ctl = itasc_dsl.load_controller(d)
    c_s, py_s = [], []
    for _ in range(rounds):
        c_s.append(run_harness(d, "loop", steps, warmup)["loop_ns"] / 1e9)
        ctl.reset()
        warm = ctl.rollout(c.q0, warmup, DT, p=c.p0, record=())
        t0 = time.perf_counter()
        ctl.rollout(warm.q_final, steps, DT, t0=warmup * DT, p=c.p0, record=("qdot",))
        py_s.append(time.perf_counter() - t0)
    c_med, py_med = float(np.median(c_s)), float(np.median(py_s))
    return {"steps": steps, "c_s": c_med, "python_s": py_med, "ratio": py_med / c_med,
            "c_rounds": c_s, "python_rounds": py_s}


def section_malloc(builds: dict, steps: int) -> dict:
    so = build_malloc_counter()
    res = {}
    for label in ("pinch_grasp", "common_arm"):
        d = Path(builds[label])
        log(f"malloc count {label} ({steps} steps)")
        res[label] = run_harness(d, "malloc", steps, 1000, preload=so)
    return res


def section_scaling(steps: int, warmup: int) -> dict:
    series = {"joints": [f"chain_{n}" for n in ms.CHAIN_SIZES],
              "rows": [f"rows_{k}" for k in ms.ROW_CHAINS],
              "levels": [f"levels_{lv}" for lv in ms.LEVELS]}
    out = {}
    for key, names in series.items():
        out[key] = []
        for name in names:
            spec = HERE / "specs" / f"{name}.itasc"
            d = WORK / name
            log(f"scaling: compile {name}")
            comp = compile_timed(spec, d)
            build_harness(d, name)
            log(f"scaling: run {name}")
            r = run_harness(d, "data", steps, warmup)
            out[key].append({"name": name, "compile": comp, "run": r})
    return out


def section_profile(builds: dict, steps: int) -> dict:
    """Where the time of a step goes, in instructions (callgrind: deterministic, unlike
    the wall clock of a shared machine): the CasADi data function, the cascade's own
    code (building each QP in the null space, pinning rows) and DAQP."""
    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        log("valgrind not found: no instruction profile")
        return {}
    out = {}
    for label, d in builds.items():
        d = Path(d)
        man = manifest(d)
        name = man["name"]
        exe = d / "harness"
        q0 = man["extra"]["initial_configuration"]
        p = man.get("parameter_defaults") or []
        cg = d / "callgrind.out"
        log(f"instruction profile {label} ({steps} steps under callgrind)")
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}",
                        str(exe), "step", str(steps), "0", repr(DT), str(d / "trace_cg.txt")]
                       + [repr(float(v)) for v in q0] + [repr(float(v)) for v in p],
                       check=True, capture_output=True)
        r = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(cg)],
                           capture_output=True, text=True, check=True)
        incl = {}
        for line in r.stdout.splitlines():
            parts = line.split()
            if len(parts) >= 2 and parts[0].replace(",", "").isdigit() and ":" in line:
                fn = line.split(":", 1)[1].split()[0] if "???:" in line else parts[-2]
                incl.setdefault(fn.split(".")[0], int(parts[0].replace(",", "")))
        step = incl.get(f"{name}_step", 0)
        data = incl.get(f"{name}_data", 0)
        daqp = incl.get("daqp_ldp", 0) + incl.get("activate_constraints", 0)
        out[label] = {"steps": steps, "step_instr": step / steps, "data_instr": data / steps,
                      "daqp_instr": daqp / steps,
                      "cascade_own_instr": (step - data - daqp) / steps,
                      "top": {k: v / steps for k, v in sorted(incl.items(), key=lambda kv: -kv[1])
                              if k.startswith(name) or k in ("daqp_ldp", "update_LDL_add",
                                                             "activate_constraints")}}
    return out



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    ap.add_argument("--no-scaling", action="store_true", help="skip the scaling series")
    ap.add_argument("--no-profile", action="store_true",
                    help="skip the instruction profile (callgrind)")
    ap.add_argument("--steps", type=int, default=20000, help="timed C steps per run")
    ap.add_argument("--report-only", action="store_true",
                    help="only write results.md again from results.json")
    args = ap.parse_args(argv)
    if args.report_only:
        res = json.loads((HERE / "results.json").read_text(encoding="utf-8"))
        write_md(res, HERE / "results.md")
        if res.get("scaling"):
            plot(res["scaling"], HERE / "scaling.png")
        return 0
    steps = 2000 if args.quick else args.steps
    steps_py = 300 if args.quick else 2000
    malloc_steps = 5000 if args.quick else 100000
    warmup = 200 if args.quick else 1000
    t_start = time.perf_counter()
    WORK.mkdir(parents=True, exist_ok=True)
    make_models.main()
    ms.main()
    mink_version = ensure_mink()
    res: dict = {"environment": {
        "date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.processor() or
        platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
        "mink": mink_version, "pin": taskset_prefix(), "dt": DT,
        "steps_c": steps, "steps_python": steps_py}}
    try:
        import casadi

        res["environment"]["casadi"] = casadi.__version__
    except ImportError:
        pass
    os.environ["ITASC_CACHE_DIR"] = str(WORK / "cache_scratch")
    compile_rows, extra = section_compile(args.quick)
    res["compile"] = compile_rows
    builds = dict(extra["builds"])
    res["compile_e2e"] = section_compile_e2e(rounds=1 if args.quick else 3)
    res["reference"] = section_reference(builds, steps, warmup)
    res["common"] = section_common(steps, steps_py, warmup)
    builds["common_arm"] = str(WORK / "common_arm")
    res["malloc"] = section_malloc(builds, malloc_steps)
    if not args.no_scaling:
        res["scaling"] = section_scaling(steps // 2 if not args.quick else steps, warmup)
        plot(res["scaling"], HERE / "scaling.png")
    if not args.no_profile:
        prof = {k: builds[k] for k in ("pinch_grasp", "pinch_grasp_nomanip", "common_arm")}
        if res.get("scaling"):
            prof["chain_60"] = str(WORK / "chain_60")
        res["profile"] = section_profile(prof, 50 if args.quick else 200)
    __import__("bench_collision").main(["--quick"] if args.quick else [])  # docs/collision.md
    res["goals"] = goals(res)
    res["environment"]["wall_s"] = time.perf_counter() - t_start
    (HERE / "results.json").write_text(json.dumps(res, indent=1, sort_keys=False) + "\n",
                                       encoding="utf-8")
    write_md(res, HERE / "results.md")
    log(f"done in {res['environment']['wall_s']:.0f} s: benchmarks/results.md")
    for g in res["goals"]:
        log(f"{'MET ' if g['met'] else 'MISS'} {g['goal']}: {g['measured']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
