"""Compile-time benchmarks (issue 19): ``itascc compile`` end to end against a calibration
compile measured in the same run, and recompiles after a small change.

Absolute times differ about 3x between the machines here, so every compile time is also
given as a ratio to the *calibration*: ``gcc`` building main's generated reference C as
of the issue (benchmarks/calibration/pinch_grasp.c.gz, frozen; the build command of that
time: one translation unit, ``-O2``, DAQP linked), timed in the same round. Each spec is
compiled by ``itascc compile`` in a new process (what a user waits for), into a fresh
output folder, with a cache that holds nothing but the QP kernel's object (compiled once
per machine: the first build ever pays about a second more, given apart). Rounds
alternate calibration and specs; the medians are reported.
"""

from __future__ import annotations

import gzip
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from bench_core import HERE, ROOT, WORK, log

CALIBRATION = HERE / "calibration"
ITASCC = [sys.executable, "-m", "itasc_dsl.cli"]


def _timed(cmd: list[str], env: dict | None = None, cwd: Path = ROOT) -> tuple[float, float]:
    """Wall and CPU seconds (the child's user + system) of a command; raises on failure."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd,
                         env={**os.environ, **(env or {})})
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed:\n{run.stderr[-2000:]}")
    return wall, (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)


def frozen_reference() -> Path:
    """main's generated reference controller as of the issue (C, header, manifest),
    unpacked into benchmarks/work/frozen_main/."""
    out = WORK / "frozen_main"
    out.mkdir(parents=True, exist_ok=True)
    for name in ("pinch_grasp.c", "pinch_grasp.h", "pinch_grasp.yaml"):
        (out / name).write_bytes(gzip.decompress((CALIBRATION / f"{name}.gz").read_bytes()))
    return out


def calibration_command(out: Path) -> list[str]:
    import casadi

    inc = Path(casadi.__file__).parent
    return ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared",
            "-I", str(out), "-I", str(inc / "include"), "-o", str(out / "libpinch_grasp.so"),
            str(out / "pinch_grasp.c"), str(inc / "libdaqpstat.a"), "-lm",
            "-Wl,--exclude-libs,ALL"]


def calibrate() -> tuple[float, float]:
    """(wall, CPU) s of the calibration compile; leaves the frozen library built."""
    out = frozen_reference()
    return _timed(calibration_command(out))


def kernel_cache() -> Path:
    """A cache folder holding the QP kernel's object and nothing else (compiling a small
    spec into a scratch cache makes it); returns it, and logs the cold kernel's cost."""
    sys.path.insert(0, str(ROOT))
    from itasc_dsl.backend.build import kernel_object
    from itasc_dsl.backend.cache import BuildCache

    scratch = WORK / "cache_scratch"
    shutil.rmtree(scratch, ignore_errors=True)
    spec = HERE / "specs" / "chain_7.itasc"
    wall, cpu = _timed(ITASCC + ["compile", str(spec), "-o", str(WORK / "kernel_warm")],
                       env={"ITASC_CACHE_DIR": str(scratch)})
    kernel = kernel_object(BuildCache(scratch))
    clean = WORK / "cache_kernel"
    shutil.rmtree(clean, ignore_errors=True)
    (clean / "objects").mkdir(parents=True)
    shutil.copyfile(kernel, clean / "objects" / kernel.name)
    log(f"kernel compiled once: chain_7 with a cold cache {wall:.2f} s wall, {cpu:.2f} s CPU")
    return clean


def _fresh_cache(template: Path, label: str) -> Path:
    root = WORK / "caches" / label
    shutil.rmtree(root, ignore_errors=True)
    shutil.copytree(template, root)
    return root


def cli_compile(spec: Path, out: Path, cache: Path, sets: dict | None = None,
                ) -> tuple[float, float]:
    """``itascc compile SPEC -o OUT`` in a new process with the given cache folder."""
    cmd = ITASCC + ["compile", str(spec), "-o", str(out)]
    for k, v in (sets or {}).items():
        cmd += ["--set", f"{k}={v}"]
    return _timed(cmd, env={"ITASC_CACHE_DIR": str(cache)})


def compile_specs() -> list[tuple[str, Path, dict]]:
    """Every spec the compile table reports: specs/, examples/specs/ (the vocabulary and
    robots examples that exist), the URDF arm and the 32-joint benchmarks."""
    out = []
    for folder in (ROOT / "specs", ROOT / "examples" / "specs"):
        for spec in sorted(folder.glob("*.itasc")):
            out.append((str(spec.relative_to(ROOT)), spec, {}))
            if spec.stem == "pinch_grasp":
                out.append(("specs/pinch_grasp.itasc --set manipulability=off", spec,
                            {"manipulability": "off"}))
    for name in ("arm_urdf", "dual_arm_32"):
        spec = HERE / "specs" / f"{name}.itasc"
        out.append((str(spec.relative_to(ROOT)), spec, {}))
    arm = HERE / "specs" / "arm_urdf.itasc"
    out.append(("benchmarks/specs/arm_urdf.itasc --set manipulability=off", arm,
                {"manipulability": "off"}))
    return out


def _changed(text: str, what: str) -> str:
    """The reference spec (with a limits block) after one small edit."""
    edits = {"gain": ("const k_hand = 5.0 1/s", "const k_hand = 4.0 1/s"),
             "target": ("place.z -> smooth by 0.1 m", "place.z -> smooth by 0.12 m"),
             "limit": ("velocity arm <= 60 deg/s", "velocity arm <= 50 deg/s"),
             # the same gain declared a runtime parameter: its default is a table entry
             "gain (a param)": ("param k_hand = 5.0 1/s", "param k_hand = 4.0 1/s")}
    old, new = edits[what]
    assert old in text, what
    return text.replace(old, new)


def _reference_copy(folder: Path, param_gain: bool = False) -> Path:
    """specs/pinch_grasp.itasc with a limits block (so that a limit can change), its model
    paths made absolute, written into ``folder``; with ``param_gain`` its gain k_hand a
    runtime parameter instead of a constant."""
    text = (ROOT / "specs" / "pinch_grasp.itasc").read_text(encoding="utf-8")
    if param_gain:
        text = text.replace("const k_hand = 5.0 1/s", "param k_hand = 5.0 1/s")
    text = re.sub(r'"(models/[^"]+)"', lambda m: f'"{ROOT / "specs" / m.group(1)}"', text)
    text += "\nlimits {\n    velocity arm <= 60 deg/s\n}\n"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "pinch_grasp.itasc"
    path.write_text(text, encoding="utf-8")
    return path


def section_compile_e2e(rounds: int = 3) -> dict:
    """End-to-end compile of every spec, the calibration in every round; medians."""
    template = kernel_cache()
    specs = compile_specs()
    samples: dict[str, list[tuple[float, float, float]]] = {label: [] for label, _, _ in specs}
    calib = []
    errors = {}
    for rnd in range(rounds):
        cw, cc = calibrate()
        calib.append((cw, cc))
        log(f"compile round {rnd + 1}/{rounds}: calibration {cw:.2f} s wall, {cc:.2f} s CPU")
        for label, spec, sets in specs:
            if label in errors:
                continue
            cache = _fresh_cache(template, "e2e")
            out = WORK / "e2e" / re.sub(r"\W+", "_", label)
            shutil.rmtree(out, ignore_errors=True)
            try:
                wall, cpu = cli_compile(spec, out, cache, sets)
            except RuntimeError as e:  # a spec another branch is editing: say so
                errors[label] = str(e)[-300:]
                log(f"  {label}: FAILED")
                continue
            samples[label].append((wall, cpu, wall / cw))
    rows = []
    for label, _spec, _sets in specs:
        if label in errors:
            rows.append({"spec": label, "error": errors[label]})
            continue
        s = samples[label]
        rows.append({"spec": label, "wall_s": _median([x[0] for x in s]),
                     "cpu_s": _median([x[1] for x in s]),
                     "ratio": _median([x[2] for x in s]), "rounds": len(s)})
    return {"calibration": {"wall_s": _median([c[0] for c in calib]),
                            "cpu_s": _median([c[1] for c in calib]),
                            "command": "gcc -std=c99 -Wall -Wextra -Werror -O2 -fPIC -shared "
                                       "pinch_grasp.c libdaqpstat.a (main's, frozen)"},
            "specs": rows, "recompile": section_recompile(template, rounds)}


def section_recompile(template: Path, rounds: int) -> dict:
    """The reference spec compiled, then compiled again after one small edit (a gain, a
    target, a limit: a retune, backend/retune.py) with the cache that first build left;
    and unchanged (a cache hit). Ratios of wall and of CPU time (with the compiler's
    processes) to the calibration's of the same round, medians, and each round's."""
    out: dict[str, list[tuple[float, float, float, float]]] = {}
    for rnd in range(rounds):
        cw, cc = calibrate()
        for what in ("gain", "target", "limit", "gain (a param)", "unchanged"):
            folder = WORK / "recompile" / re.sub(r"\W+", "_", what)
            shutil.rmtree(folder, ignore_errors=True)
            spec = _reference_copy(folder, param_gain=what == "gain (a param)")
            cache = _fresh_cache(template, "recompile")
            cli_compile(spec, folder / "out", cache)
            if what != "unchanged":
                spec.write_text(_changed(spec.read_text(encoding="utf-8"), what),
                                encoding="utf-8")
            wall, cpu = cli_compile(spec, folder / "out", cache)
            # CPU against the calibration's CPU too: both are mostly one process, and
            # CPU time moves less with the machine's load than wall time does
            out.setdefault(what, []).append((wall, cpu, wall / cw, cpu / cc))
        log(f"recompile round {rnd + 1}/{rounds}: " + ", ".join(
            f"{k} {v[-1][0]:.2f} s" for k, v in out.items()))
    return {k: {"wall_s": _median([x[0] for x in v]), "cpu_s": _median([x[1] for x in v]),
                "ratio": _median([x[2] for x in v]), "cpu_ratio": _median([x[3] for x in v]),
                "rounds": [round(x[2], 4) for x in v]} for k, v in out.items()}


def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    n = len(xs)
    if not n:
        return float("nan")
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])
