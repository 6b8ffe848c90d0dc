"""The cost of collision avoidance (docs/collision.md, "Cost"): compile time and step
time with 0, 10, 28 and 50 monitored pairs, and the share of the step spent on the
collision part. ``make bench`` runs it (benchmarks/run.py); alone:

    python benchmarks/bench_collision.py [--quick] [--json benchmarks/collision.json]

The specs are examples/specs/avoid_glass.itasc (15 joints: the arm and the hand) with its
`avoid` statement replaced and its clearance output removed, so that only the monitored
pairs differ (the 28-pair variant is the example's own statement); `example` is the
example as it is (28 pairs and the clearance output `gap`). Every step is timed in the C
harness (benchmarks/harness.c: a closed loop q += dt qdot, pinned to one core), in two
situations:

- far: the glass moved 2 m away; nothing within any activation distance, so every pair
  costs its lower bound only;
- near: from a state of the head-on run where the hand is 2 cm from the glass, the loop
  slides the hand along it: several pairs within their activation distance (distances
  evaluated, rows in the QPs).

The share of a step spent on collision (shapes, lower bounds, distances, rows,
clearances) comes from a second build with -DITASC_COLLISION_TIMING, whose C sums the
time of that part over the same closed loop; `exact_per_step` is the number of distance
functions it called per step. `malloc_calls` counts the heap calls of the timed steps
(an LD_PRELOAD counter): the collision part allocates nothing.
"""

from __future__ import annotations

import argparse
import ctypes
import resource
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work" / "collision"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from bench_core import (  # noqa: E402
    DT,
    build_malloc_counter,
    compile_timed,
    log,
    run_harness,
    write_results,
)

SPEC = ROOT / "examples/specs/avoid_glass.itasc"
EXAMPLE_AVOID = ("avoid arm, hand with obstacle, table margin 1 cm allowance 0.1 mm "
                 "if avoidance")
FINGERS = "f1_proximal_geom, f1_distal_geom, f2_proximal_geom, f2_distal_geom"
VARIANTS = {
    "pairs_0": "",
    "pairs_10": f"avoid sdh_palm_geom, {FINGERS} with obstacle, table",
    "pairs_28": EXAMPLE_AVOID,
    "pairs_50": ("avoid arm, hand with world\n"
                 f"avoid {FINGERS} with arm_link3_geom, arm_link4_geom"),
    "example": None,
}
P_NEAR = [0.45, 0.0, 0.15, 1.0, 0.0, 0.0, 0.0]
P_FAR = [2.45, 2.0, 0.15, 1.0, 0.0, 0.0, 0.0]


def _spec_text(avoid: str | None) -> str:
    text = SPEC.read_text(encoding="utf-8")
    text = text.replace('"../../specs/models/', f'"{ROOT}/specs/models/')
    text = text.replace('scene "models/', f'scene "{ROOT}/examples/specs/models/')
    if avoid is None:
        return text
    assert EXAMPLE_AVOID in text
    text = "\n".join(line for line in text.splitlines() if not line.startswith("clearance "))
    return text.replace(EXAMPLE_AVOID, avoid) + "\n"


def _near_start(build: Path) -> list[float]:
    """q of the head-on run (kinematic) where the example's clearance first drops below
    2 cm."""
    from itasc_dsl.runtime import load_controller
    from itasc_dsl.sim.kinematic import integrate

    ctl = load_controller(build)
    tr = integrate(ctl, params=P_NEAR, duration=4.0)
    k = int(np.flatnonzero(tr.y[:, ctl.output_names.index("gap")] < 0.02)[0])
    return [float(v) for v in tr.q[k]]


def _timed_share(spec: Path, out: Path, q0, p, steps: int, warmup: int) -> dict:
    """The collision part's time per step (ns) and distances per step, from a build with
    -DITASC_COLLISION_TIMING stepped through the same closed loop as the harness."""
    from itasc_dsl.pipeline import Pipeline
    from itasc_dsl.runtime import load_controller

    pipe = Pipeline({})
    sources = pipe.emit(pipe.synthesize(pipe.lower(pipe.check_file(spec).program)))
    pipe.build(sources, out, ("ITASC_COLLISION_TIMING", "_POSIX_C_SOURCE=199309L"))
    ctl = load_controller(out)
    lib = ctl._lib  # noqa: SLF001 - the timing build's extra symbols
    ns = getattr(lib, f"{ctl.name}_collision_ns")
    exact = getattr(lib, f"{ctl.name}_collision_exact")
    for f in (ns, exact):
        f.restype, f.argtypes = ctypes.c_double, [ctypes.c_void_p]
    work = ctypes.addressof(ctl._work)  # noqa: SLF001
    q = np.array(q0, dtype=float)
    ns0 = ex0 = 0.0
    for k in range(warmup + steps):
        if k == warmup:
            ns0, ex0 = ns(work), exact(work)
        q = q + DT * ctl.step(q, k * DT, p).qdot
    return {"collision_ns_per_step": (ns(work) - ns0) / steps,
            "exact_per_step": (exact(work) - ex0) / steps}


def bench(quick: bool = False) -> dict:
    steps = 1000 if quick else 5000
    warmup = 200 if quick else 1000
    WORK.mkdir(parents=True, exist_ok=True)
    counter = build_malloc_counter()
    rows = {}
    example_build = None
    for name, avoid in VARIANTS.items():
        spec = WORK / f"{name}.itasc"
        spec.write_text(_spec_text(avoid).replace("task avoid_glass", f"task {name}"),
                        encoding="utf-8")
        build = WORK / name
        log(f"collision: compiling {name}")
        cpu0 = resource.getrusage(resource.RUSAGE_SELF)
        row = compile_timed(spec, build)
        cpu1 = resource.getrusage(resource.RUSAGE_SELF)
        row["python_cpu_s"] = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
        row["compile_cpu_s"] = row["python_cpu_s"] + row["gcc_cpu_s"]
        import yaml

        man = yaml.safe_load(next(build.glob("*.yaml")).read_text(encoding="utf-8"))
        row["monitored_pairs"] = sum(len(v["pairs"]) for v in
                                     (man.get("extra", {}).get("collision") or {}).values())
        rows[name] = row
        if name == "example":
            example_build = build
    q_near = _near_start(example_build)
    for name, row in rows.items():
        build = WORK / name
        for where, q0, p in (("far", _initial(build), P_FAR), ("near", q_near, P_NEAR)):
            r = run_harness(build, "step", steps, warmup, q0=q0, p=p)
            row[f"step_{where}_us"] = {k: r[k] for k in ("p50_us", "p99_us", "max_us",
                                                          "mean_us")}
            if row["monitored_pairs"] or name == "example":
                t = _timed_share(WORK / f"{name}.itasc", WORK / f"{name}_timing", q0, p,
                                 steps, warmup)
                t["share_of_mean_step"] = t["collision_ns_per_step"] / 1e3 / r["mean_us"]
                row[f"collision_{where}"] = t
        m = run_harness(build, "malloc", steps, warmup, q0=q_near, p=P_NEAR, preload=counter)
        row["heap_calls_near"] = sum(m[k] for k in ("malloc", "calloc", "realloc", "free"))
    return {"steps": steps, "warmup": warmup, "variants": rows,
            "date": time.strftime("%Y-%m-%d %H:%M")}


def _initial(build: Path) -> list[float]:
    import yaml

    man = yaml.safe_load(next(build.glob("*.yaml")).read_text(encoding="utf-8"))
    return [float(v) for v in man["extra"]["initial_configuration"]]


def markdown(res: dict) -> str:
    """The table of docs/collision.md, "Cost"."""
    lines = ["| variant | pairs | compile CPU s (gcc) | CasADi data ops | step far median / p99 us "
             "| step near median / p99 us | collision share far / near | distances per "
             "step near | heap calls |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name, r in res["variants"].items():
        far, near = r["step_far_us"], r["step_near_us"]
        cf, cn = r.get("collision_far", {}), r.get("collision_near", {})
        share = (f"{100 * cf['share_of_mean_step']:.0f} % / "
                 f"{100 * cn['share_of_mean_step']:.0f} %") if cf else "-"
        lines.append(
            f"| {name} | {r['monitored_pairs']} | {r['compile_cpu_s']:.1f} "
            f"({r['gcc_cpu_s']:.1f}) | {r['data_ops']} | {far['p50_us']:.1f} / "
            f"{far['p99_us']:.1f} | {near['p50_us']:.1f} / {near['p99_us']:.1f} | {share} | "
            f"{cn.get('exact_per_step', 0):.1f} | {r['heap_calls_near']} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=str(HERE / "collision.json"))
    a = ap.parse_args(argv)
    res = bench(a.quick)
    md = markdown(res)
    write_results(res, a.json, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
