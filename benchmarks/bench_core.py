"""Shared pieces of the benchmarks: constants, compiling a spec timed by stage, the C
latency harness, statistics."""

from __future__ import annotations

import json
import os
import resource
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

import make_models  # noqa: E402,F401
import make_specs as ms  # noqa: E402,F401

DT = 1e-3  # control period of every closed loop (s)
MINK_VERSION = "1.3.0"
#: mink's LM damping = the level's mu (our EPS, since the spec sets no damping)
MINK_DAMPING = 1e-6


def log(msg: str) -> None:
    print(f"[bench] {msg}", flush=True)


# ---- setup ---------------------------------------------------------------------------------


def ensure_mink() -> str | None:
    try:
        import mink  # noqa: F401
    except ImportError:
        log(f"mink missing: pip install mink=={MINK_VERSION}")
        r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",
                            f"mink=={MINK_VERSION}"], capture_output=True, text=True)
        if r.returncode != 0:
            log("could not install mink; the mink column is skipped:\n" + r.stderr[-2000:])
            return None
    import mink

    return getattr(mink, "__version__", MINK_VERSION)


def taskset_prefix() -> list[str]:
    if shutil.which("taskset") and (os.cpu_count() or 1) >= 2:
        return ["taskset", "-c", "1"]
    return []


# ---- compile (timed by stage) ------------------------------------------------------------


def compile_timed(spec: Path, out_dir: Path, overrides: dict[str, str] | None = None) -> dict:
    """Compile through the pipeline; returns its stage timings (s) and the build's files.

    ``gcc_s`` is the build stage (writing the three files and gcc), ``gcc_cpu_s`` the CPU
    time of the C compiler: what the wall time would be on an idle machine."""
    from itasc_dsl.pipeline import Pipeline

    pipe = Pipeline(dict(overrides or {}))
    t0 = time.perf_counter()
    program = pipe.check_file(spec).program
    problem = pipe.lower(program)
    syn = pipe.synthesize(problem)
    sources = pipe.emit(syn)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    built = pipe.build(sources, out_dir)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = time.perf_counter() - t0
    s = pipe.timings
    return {
        "name": problem.name, "dir": str(Path(out_dir).relative_to(ROOT)), "nq": syn.nq,
        "nr": syn.nr,
        "levels": len(syn.levels),
        "front_end_s": s["read"] + s["parse"] + s["check"], "lower_s": s["lower"],
        "synthesize_s": s["synthesize"], "symbolic_s": s["lower"] + s["synthesize"],
        "emit_s": s["emit"], "gcc_s": s["build"], "total_s": total,
        "gcc_cpu_s": (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime),
        "c_bytes": built.c_file.stat().st_size, "so_bytes": built.library.stat().st_size,
        "data_ops": int(syn.data.n_instructions()),
    }


def manifest(build_dir: Path) -> dict:
    import yaml

    (m,) = sorted(build_dir.glob("*.yaml"))
    with open(m, encoding="utf-8") as f:
        return yaml.safe_load(f)


# ---- C harness ---------------------------------------------------------------------------


def build_harness(build_dir: Path, name: str) -> Path:
    exe = build_dir / "harness"
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", f"-DCTL_HEADER=\"{name}.h\"", f"-DCTL_NAME={name}",
           f"-DCTL_UNAME={name.upper()}", "-I", str(build_dir), str(HERE / "harness.c"),
           "-L", str(build_dir), f"-l{name}", f"-Wl,-rpath,{build_dir}", "-lm", "-ldl",
           "-o", str(exe)]
    subprocess.run(cmd, check=True)
    return exe


def build_malloc_counter() -> Path:
    so = WORK / "malloc_count.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", str(HERE / "malloc_count.c"), "-o",
                    str(so), "-ldl"], check=True)
    return so


def run_harness(build_dir: Path, mode: str, steps: int, warmup: int,
                q0=None, preload: Path | None = None, p=None) -> dict:
    man = manifest(build_dir)
    name = man["name"]
    exe = build_dir / "harness"
    if not exe.exists():
        build_harness(build_dir, name)
    q0 = man["extra"]["initial_configuration"] if q0 is None else list(q0)
    p = (man.get("parameter_defaults") or []) if p is None else list(p)
    trace = build_dir / f"trace_{mode}.txt"
    cmd = taskset_prefix() + [str(exe), mode, str(steps), str(warmup), repr(DT), str(trace)]
    cmd += [repr(float(v)) for v in q0] + [repr(float(v)) for v in p]
    env = dict(os.environ)
    if preload:
        env["LD_PRELOAD"] = str(preload)
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    if mode == "loop":  # timed as a whole: no per-step trace
        return out
    data = np.loadtxt(trace, dtype=np.int64, ndmin=2)
    step_us = data[:, 0] / 1e3
    out.update(stats(step_us))
    if mode == "data":
        out["data"] = stats(data[:, 1] / 1e3)
    out["phases"] = {}
    for ph in np.unique(data[:, 2]):
        sel = data[:, 2] == ph
        out["phases"][man["phases"][int(ph)]["name"]] = stats(step_us[sel])
    return out


def loop_times(f, q0, p, steps: int, warmup: int) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop q += DT f(q, p) from ``q0``: the wall time of each of the ``steps`` calls
    after ``warmup`` (us, (steps,)) and the final q."""
    q = np.array(q0, dtype=float)
    times = np.empty(steps)
    for k in range(warmup + steps):
        t0 = time.perf_counter_ns()
        v = f(q, p)
        t1 = time.perf_counter_ns()
        if k >= warmup:
            times[k - warmup] = (t1 - t0) / 1e3
        q = q + DT * np.asarray(v)
    return times, q


def write_results(res: dict, json_path: str | Path, md: str) -> None:
    """A benchmark's results: ``json_path`` and the markdown table beside it (.md)."""
    json_path = Path(json_path)
    json_path.write_text(json.dumps(res, indent=1) + "\n", encoding="utf-8")
    json_path.with_suffix(".md").write_text(md, encoding="utf-8")


def stats(us: np.ndarray) -> dict:
    us = np.asarray(us, dtype=float)
    return {"n": int(us.size), "p50_us": float(np.percentile(us, 50)),
            "p99_us": float(np.percentile(us, 99)), "p999_us": float(np.percentile(us, 99.9)),
            "max_us": float(us.max()),
            "mean_us": float(us.mean()), "min_us": float(us.min())}


