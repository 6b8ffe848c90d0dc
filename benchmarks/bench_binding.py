"""One step from Python through the binding, piece by piece (issue 19; docs/benchmarks.md,
"The binding"). ``make bench-binding`` runs it; alone:

    python benchmarks/bench_binding.py [--rounds 5] [--steps 3000] [--json benchmarks/binding.json]

On `common_arm` (the common problem's controller), in ``rounds`` interleaved rounds, each:

1. the C step in the C harness (benchmarks/harness.c, step mode: every `<name>_step` of a
   closed loop q += dt qdot timed with clock_gettime, pinned to one core): p50;
2. `Controller.step` through the extension (codegen/pyext.c) and through ctypes (the
   fallback, ``ITASC_NO_PYEXT=1`` at load), timed as `make bench` times it: each call of
   ``f(q, p) = ctl.step(q, t, p).qdot`` of a closed loop between two perf_counter_ns
   readings; p50, and its ratio to the round's C p50 (the goal: within 2x); and the same
   for main's ctypes step before this work (its code copied here, _AsOnMain);
3. the same closed loops timed in chunks of 50 steps (the median chunk), minus the same
   loop around a function that returns a constant qdot: what a step adds to a Python loop,
   without a clock reading around each call; and the per-call timing of item 2 around a
   stand-in whose step returns a ready result (what the measurement itself costs);
4. the pieces of the extension's step, from its timing build (-DITASC_PYEXT_TIMING: three
   clock_gettime readings inside the call): before the C step (arguments, copies in),
   the C step itself as called from Python, after it (copies out, the result);
5. the pieces of the ctypes path, each timed alone in the same closed loop (a copy in, the
   ctypes call, the copies out, the result tuple), less the cost of a perf_counter_ns pair;
6. the C step called from Python with nothing between the calls but the loop (the same q,
   t moving on), from the timing build: the C step with the interpreter's work between
   steps taken away (item 4 minus this is what that work costs the C step in its caches);
7. `Controller.integrate` on float64 arrays, the closed loops' other call, against the
   general path such arrays took before its shortcut.

Ratios count within a round; the summary gives the median over rounds and each round's.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
WORK = HERE / "work"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from bench_core import (  # noqa: E402
    DT,
    build_harness,
    compile_timed,
    log,
    loop_times,
    run_harness,
    write_results,
)

from itasc_dsl import runtime  # noqa: E402
from itasc_dsl.backend import pyext  # noqa: E402

WARMUP = 100


def _load(d: Path, fast: bool) -> runtime.Controller:
    """The controller with the extension (fast) or through ctypes."""
    old = os.environ.get(pyext.ENV_DISABLE)
    os.environ[pyext.ENV_DISABLE] = "0" if fast else "1"
    try:
        ctl = runtime.load_controller(d)
    finally:
        if old is None:
            del os.environ[pyext.ENV_DISABLE]
        else:
            os.environ[pyext.ENV_DISABLE] = old
    if (ctl._stepper is not None) != fast:
        raise SystemExit(f"the {'extension' if fast else 'ctypes'} path is not available: "
                         f"{pyext.unavailable_reason()}")
    return ctl


def _stepper_f(ctl):
    """make bench's closure (benchmarks/common_problem.py, generated_python)."""
    ctl.reset()
    clock = [0.0]

    def f(q, p):
        clock[0] += DT
        return ctl.step(q, clock[0], p).qdot

    return f


def per_call(ctl, q0, p, n: int) -> np.ndarray:
    """us of each call of the closure in a closed loop (make bench's measurement)."""
    return loop_times(_stepper_f(ctl), q0, p, n, WARMUP)[0]


def _loop(f, q0, p, n: int, chunk: int = 50) -> float:
    """us per step of the closed loop ``q += dt f(q, p)`` timed in chunks of ``chunk``
    steps: the median chunk (a chunk another process interrupted does not count)."""
    q = np.array(q0)
    for _ in range(WARMUP):
        q = q + DT * np.asarray(f(q, p))
    chunks = np.empty(max(n // chunk, 1))
    for c in range(chunks.size):
        t0 = time.perf_counter_ns()
        for _ in range(chunk):
            q = q + DT * np.asarray(f(q, p))
        chunks[c] = time.perf_counter_ns() - t0
    return float(np.median(chunks)) / chunk / 1e3


def loop_net(ctl, q0, p, n: int) -> float:
    """us a step adds to a closed loop timed in chunks (the same loop around a function
    returning a constant qdot subtracted)."""
    const = np.zeros(ctl.nv)
    empty = _loop(lambda q, p: const, q0, p, n)
    return _loop(_stepper_f(ctl), q0, p, n) - empty


class _AsOnMain:
    """The ctypes step as main had it before the extension (runtime.py at a4487b9), over
    a loaded controller's buffers: the "before" of this branch, timed in the same run."""

    def __init__(self, ctl):
        self.ctl = ctl
        self._view = np.frombuffer(ctl._work, dtype=np.intc, count=2)[1:]

    def reset(self) -> None:
        self.ctl.reset()

    def step(self, q, t, p=None):
        ctl = self.ctl
        qb = ctl._qbuf
        try:
            if len(q) != ctl.nq:
                raise ValueError
            np.copyto(qb, q, casting="same_kind")
        except (TypeError, ValueError):
            qb[:] = runtime._vec(q, ctl.nq, "q")
        if p is None:
            pp = None
        else:
            pp = ctl._pp
            pb = ctl._pbuf
            try:
                if len(p) != ctl.np or not ctl.np:
                    raise ValueError
                np.copyto(pb, p, casting="same_kind")
            except (TypeError, ValueError):
                pb[: ctl.np] = runtime._vec(p, ctl.np, "p")
        status = ctl._fast_step(ctl._w, t, ctl._pq, pp, ctl._pqdot, ctl._py)
        view = self._view
        return runtime.StepResult(ctl._qdot.copy(), ctl._yv.copy(), status, int(view[0]))


class _Ready:
    """A stand-in controller whose step returns a result made beforehand: timed like the
    real ones, it is the cost of the measurement (the closure, the clock readings)."""

    def __init__(self, nv: int, ny: int):
        self._r = runtime.StepResult(np.zeros(nv), np.zeros(ny), 0, 0)
        self.step = lambda q, t, p=None: self._r

    def reset(self) -> None:
        pass


def ext_pieces(ctl, q0, p, n: int, hot: bool = False) -> dict:
    """p50 (us) of the timing build's three pieces over a closed loop (``hot``: the same q
    every step, nothing between the calls but the loop)."""
    ctl.reset()
    q = np.array(q0)
    rec = np.empty((n, 3))
    t = 0.0
    for k in range(WARMUP + n):
        t += DT
        r = ctl.step(q, t, p)
        if k >= WARMUP:
            rec[k - WARMUP] = ctl._stepper.last_ns
        if not hot:
            q = q + DT * r.qdot
    med = np.median(rec, axis=0) / 1e3
    return {"before_us": float(med[0]), "c_step_us": float(med[1]), "after_us": float(med[2])}


def _pc_pair() -> float:
    """ns of two perf_counter_ns calls (what each timed piece below carries)."""
    d = np.empty(20000)
    for k in range(d.size):
        t0 = time.perf_counter_ns()
        t1 = time.perf_counter_ns()
        d[k] = t1 - t0
    return float(np.median(d))


def ctypes_pieces(ctl, q0, p, n: int) -> dict:
    """p50 (us) of the ctypes path's pieces, each timed alone in a closed loop of
    Controller.step's own statements (runtime.py), the perf_counter_ns pair subtracted."""
    pc = time.perf_counter_ns
    ctl.reset()
    q = np.array(q0)
    field = ctl._phase_field
    names = ("copy_q", "copy_p", "ctypes_call", "copies_out", "result", "ctypes_call_null")
    rec = np.empty((n, len(names)))
    t = 0.0
    for k in range(WARMUP + n):
        t += DT
        a = pc()
        ctl._qmv[:] = q
        b = pc()
        ctl._pmv[:] = p
        c = pc()
        status = ctl._fast_step(ctl._w, t, ctl._pq, ctl._pp, ctl._pqdot, ctl._py)
        d = pc()
        qdot, y = ctl._qdot.copy(), ctl._yv.copy()
        e = pc()
        tuple.__new__(runtime.StepResult, (qdot, y, status, field.value))
        f = pc()
        # the same call with a NULL work: the C returns at once (NOT_INITIALIZED), so this
        # is ctypes' own cost of the call
        ctl._fast_step(None, t, ctl._pq, ctl._pp, ctl._pqdot, ctl._py)
        g = pc()
        if k >= WARMUP:
            rec[k - WARMUP] = (b - a, c - b, d - c, e - d, f - e, g - f)
        q = q + DT * qdot
    pair = _pc_pair()
    med = (np.median(rec, axis=0) - pair) / 1e3
    return {**dict(zip(names, map(float, med), strict=True)), "perf_counter_pair": pair / 1e3}


def integrate_pieces(ctl, q0, n: int) -> dict:
    """p50 (us) of Controller.integrate on float64 arrays (its shortcut) and of the general
    path those arrays took before it (_vec's conversions and checks, then q + h qdot)."""
    pc = time.perf_counter_ns
    q, qdot = np.array(q0), np.full(ctl.nv, 0.1)
    rec = np.empty((n, 2))
    for k in range(n):
        a = pc()
        ctl.integrate(q, qdot, DT)
        b = pc()
        runtime._vec(q, ctl.nq, "q").copy() + DT * runtime._vec(qdot, ctl.nv, "qdot")
        c = pc()
        rec[k] = (b - a, c - b)
    med = (np.median(rec, axis=0) - _pc_pair()) / 1e3
    return {"integrate_us": float(med[0]), "general_path_us": float(med[1])}


def bench(rounds: int, steps: int) -> dict:
    spec = HERE / "specs" / "common_arm.itasc"
    d = WORK / "common_arm"
    compile_timed(spec, d)
    build_harness(d, "common_arm")
    fast, slow = _load(d, True), _load(d, False)
    timing = _load(d, True)
    timing._stepper = runtime.attach_stepper(timing, pyext.stepper_module(timing=True))
    if timing._stepper is None:
        raise SystemExit(f"no timing build: {pyext.unavailable_reason()}")
    q0 = np.array(fast.manifest["extra"]["initial_configuration"], float)
    p = np.array(fast.manifest["parameter_defaults"], float)
    per_round = []
    for rnd in range(rounds):
        log(f"binding: round {rnd + 1}/{rounds}")
        row = {"c_us": run_harness(d, "step", steps, 1000)["p50_us"]}
        for label, ctl in (("extension", fast), ("ctypes", slow), ("main", _AsOnMain(slow))):
            row[f"{label}_us"] = float(np.median(per_call(ctl, q0, p, steps)))
            row[f"{label}_ratio"] = row[f"{label}_us"] / row["c_us"]
        row["measurement_us"] = float(np.median(per_call(_Ready(fast.nv, fast.ny), q0, p,
                                                         steps)))
        for label, ctl in (("extension", fast), ("ctypes", slow)):
            row[f"{label}_loop_us"] = loop_net(ctl, q0, p, steps)
        row["extension_pieces"] = ext_pieces(timing, q0, p, steps)
        row["extension_hot"] = ext_pieces(timing, q0, p, steps, hot=True)
        row["ctypes_pieces"] = ctypes_pieces(slow, q0, p, steps)
        row["integrate"] = integrate_pieces(fast, q0, steps)
        per_round.append(row)
    flat = [k for k, v in per_round[0].items() if not isinstance(v, dict)]
    summary = {k: float(np.median([r[k] for r in per_round])) for k in flat}
    for k in ("extension_pieces", "extension_hot", "ctypes_pieces", "integrate"):
        summary[k] = {name: float(np.median([r[k][name] for r in per_round]))
                      for name in per_round[0][k]}
    return {"rounds": rounds, "steps": steps, "load_average": list(os.getloadavg()),
            "python": sys.version.split()[0], "summary": summary, "per_round": per_round}


def markdown(res: dict) -> str:
    s, rows = res["summary"], res["per_round"]

    def each(key: str, fmt: str = "{:.2f}") -> str:
        return ", ".join(fmt.format(r[key]) for r in rows)

    ep, hot, cp = s["extension_pieces"], s["extension_hot"], s["ctypes_pieces"]
    lines = [
        "# The binding, piece by piece (benchmarks/bench_binding.py)", "",
        f"`common_arm`, {res['rounds']} interleaved rounds of {res['steps']} steps, "
        f"Python {res['python']}, load average at the end "
        f"{' / '.join(f'{x:.2f}' for x in res['load_average'])}. Medians over rounds "
        "(each round's in brackets).", "",
        "| what | us | ratio to the C step |", "| --- | --- | --- |",
        f"| C step in the C harness (p50) | {s['c_us']:.2f} ({each('c_us')}) | 1 |",
        f"| `Controller.step`, extension (p50 per call) | {s['extension_us']:.2f} "
        f"({each('extension_us')}) | {s['extension_ratio']:.2f}x "
        f"({each('extension_ratio')}) |",
        f"| `Controller.step`, ctypes (p50 per call) | {s['ctypes_us']:.2f} "
        f"({each('ctypes_us')}) | {s['ctypes_ratio']:.2f}x ({each('ctypes_ratio')}) |",
        f"| ctypes as on main before the extension (runtime.py at a4487b9) | "
        f"{s['main_us']:.2f} ({each('main_us')}) | {s['main_ratio']:.2f}x "
        f"({each('main_ratio')}) |",
        f"| the same timing around a step that returns a ready result (the measurement's "
        f"own cost) | {s['measurement_us']:.2f} ({each('measurement_us')}) | |",
        f"| extension, what a step adds to a loop timed in chunks of 50 | "
        f"{s['extension_loop_us']:.2f} ({each('extension_loop_us')}) | "
        f"{s['extension_loop_us'] / s['c_us']:.2f}x |",
        f"| ctypes, what a step adds to a loop timed in chunks of 50 | "
        f"{s['ctypes_loop_us']:.2f} ({each('ctypes_loop_us')}) | "
        f"{s['ctypes_loop_us'] / s['c_us']:.2f}x |", "",
        "Pieces (p50 us):", "",
        "| extension | us | ctypes path | us |", "| --- | --- | --- | --- |",
        f"| before the C step (arguments, copies in) | {ep['before_us']:.3f} | copy q in | "
        f"{cp['copy_q']:.3f} |",
        f"| the C step, closed loop | {ep['c_step_us']:.3f} | copy p in | "
        f"{cp['copy_p']:.3f} |",
        f"| the C step, same q, nothing between calls | {hot['c_step_us']:.3f} | "
        f"ctypes call (with the C step) | {cp['ctypes_call']:.3f} |",
        f"| after (copies out, result) | {ep['after_us']:.3f} | copies of qdot and y | "
        f"{cp['copies_out']:.3f} |",
        f"| | | the result tuple | {cp['result']:.3f} |",
        f"| | | the ctypes call with a NULL work (C returns at once) | "
        f"{cp['ctypes_call_null']:.3f} |", "",
        f"Each ctypes piece is less a perf_counter_ns pair ({cp['perf_counter_pair']:.3f} us). "
        "The C step from Python exceeds the harness's by "
        f"{ep['c_step_us'] - s['c_us']:+.3f} us in the closed loop and "
        f"{hot['c_step_us'] - s['c_us']:+.3f} us with nothing between the calls.", "",
        f"`Controller.integrate(q, qdot, h)` on float64 arrays (the loops' other call): "
        f"{s['integrate']['integrate_us']:.3f} us; the general path those arrays took "
        f"before (_vec twice, then q + h qdot): {s['integrate']['general_path_us']:.3f} us.",
        ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3000, help="timed steps per round and path")
    ap.add_argument("--json", default=str(HERE / "binding.json"))
    a = ap.parse_args(argv)
    res = bench(a.rounds, a.steps)
    md = markdown(res)
    write_results(res, a.json, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
