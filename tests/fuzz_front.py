"""Mutation fuzzer of the front end (parse + check), in-process and seeded.

    python tests/fuzz_front.py -n 50000 --seed 1          # the long run (`make fuzz`)
    python tests/fuzz_front.py --replay                   # re-run tests/fuzz_regressions/

Every input is a mutant of a spec in ``specs/`` or ``tests/ui/``: the token, line and
byte edits of ``tests/mutate.py`` plus grammar-aware operators (insertion of random but
well-formed statements, deep nesting of expressions and blocks, very long lines, many
statements, unicode identifiers). Each goes through :func:`run_one` (the same oracle as
``tests/test_mutation.py``): the outcome must be success or ``SpecErrors`` whose
diagnostics lie inside the text; and every input that parses goes through ``fmt``, whose
output must parse again and format to itself. Any other exception escaping, a broken
round trip, or an input under 10 kB taking more than 1 s of CPU, is a *finding*.
Findings are saved to ``tests/fuzz_regressions/`` (``<kind>-<sha1>.itasc``, raw bytes,
plus a ``.txt`` note: the seed spec, then the problem); every file there is replayed by
``tests/test_fuzz.py``.

Deterministic for a given seed (mutations only; timing findings depend on the machine).
"""

from __future__ import annotations

import argparse
import hashlib
import random
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from mutate import KEYWORDS, mutate  # noqa: E402
from test_mutation import run_one  # noqa: E402

from itasc_dsl.errors import SpecErrors  # noqa: E402
from itasc_dsl.front.fmt import format_spec  # noqa: E402
from itasc_dsl.front.parser import parse, source_from_bytes  # noqa: E402

REGRESSIONS = HERE / "fuzz_regressions"
SLOW_S = 1.0  # an input under SMALL bytes taking longer than this is a finding
SMALL = 10_000

# -- grammar-aware pieces --------------------------------------------------------------

IDENTS = ["glass", "pinched", "pinch", "grasp", "place", "i_z", "reach", "arm", "hand",
          "lwr_sdh", "world", "pinch_synergy", "k_wrist", "manipulability", "approach",
          "close", "hold", "lift", "x", "y", "z", "h", "r", "theta", "alpha", "beta",
          "gamma", "q", "f1_base", "arm_j1", "undefined_name", "_", "é_ident", "a" * 64]
UNITS = ["", " m", " mm", " deg", " rad", " s", " 1/s", " m/s", " deg/s", " kg"]
NUMBERS = ["0", "1", "-1", "0.5", "1e-9", "1e9", "1e308", "1e400", "-0.0", "3.14159",
           "pi", "pi / 2", "-pi", "999999999999", "0.000001", "2e-308"]


def _num(rng: random.Random) -> str:
    return rng.choice(NUMBERS) + rng.choice(UNITS)


def _ident(rng: random.Random) -> str:
    return rng.choice(IDENTS)


def _expr(rng: random.Random, depth: int = 0) -> str:
    r = rng.random()
    if depth > 4 or r < 0.35:
        return _num(rng) if rng.random() < 0.6 else _ident(rng) + (
            "." + _ident(rng) if rng.random() < 0.5 else "")
    if r < 0.6:
        return f"{_expr(rng, depth + 1)} {rng.choice('+-*/')} {_expr(rng, depth + 1)}"
    if r < 0.75:
        return f"({_expr(rng, depth + 1)})"
    if r < 0.85:
        return "-" + _expr(rng, depth + 1)
    return f"[{', '.join(_expr(rng, depth + 1) for _ in range(rng.randint(0, 7)))}]"


def _cond(rng: random.Random, depth: int = 0) -> str:
    r = rng.random()
    if depth > 3 or r < 0.5:
        lhs = rng.choice(["elapsed", f"{_ident(rng)}.{_ident(rng)}", _ident(rng)])
        return f"{lhs} {rng.choice(['<', '>', '<=', '>=', 'within'])} {_num(rng)}"
    if r < 0.8:
        return f"{_cond(rng, depth + 1)} {rng.choice(['and', 'or'])} {_cond(rng, depth + 1)}"
    return f"not ({_cond(rng, depth + 1)})"


def random_statement(rng: random.Random) -> str:
    """A statement that is usually well formed (often not well typed)."""
    k = rng.randrange(16)
    n, m = _ident(rng), _ident(rng)
    if k == 0:
        return f"const {n} = {_expr(rng)}"
    if k == 1:
        return f"flag {n} = {rng.choice(['on', 'off', 'maybe'])}"
    if k == 2:
        return f"object {n} param at [{_num(rng)}, {_num(rng)}, {_num(rng)}] m quat " \
               f"[{_num(rng)}, 0, 0, {_num(rng)}]"
    if k == 3:
        return f"frame {n} on {m}" + rng.choice(["", f" site {_ident(rng)}",
                                                  f" link {_ident(rng)}",
                                                  f" rpy [{_expr(rng)}, 0, 0] deg"])
    if k == 4:
        kind = rng.choice(["cylindrical", "spherical", "cartesian", "custom", "bogus"])
        coords = ", ".join(_ident(rng) for _ in range(rng.choice([0, 1, 5, 6, 7])))
        return f"chain {n}: {kind} {m} -> {_ident(rng)} ({coords})"
    if k == 5:
        return (f"index {n}: manipulability of {m} in {_ident(rng)} along "
                f"[{', '.join(_num(rng) for _ in range(rng.choice([3, 6, 7])))}] using "
                f"{_ident(rng)}")
    if k == 6:
        return (f"constraint {n}: {m}.{_ident(rng)} -> {_expr(rng)} gain {_num(rng)}"
                + rng.choice(["", f" priority {rng.randint(-2, 9)}", f" weight {_num(rng)}",
                              f" damping {_num(rng)}", f" if {_ident(rng)}"]))
    if k == 7:
        return f"constraint {n}: {m}.{_ident(rng)} in [{_expr(rng)}, {_expr(rng)}] gain 1"
    if k == 8:
        return (f"constraint {n}: {m} -> {rng.choice(['ramp', 'smooth'])} {_num(rng)} to "
                f"{_num(rng)} over {_num(rng)} gain 1")
    if k == 9:
        body = "\n    ".join([f"activate {', '.join(_ident(rng) for _ in range(3))}",
                              f"next {_ident(rng)} when {_cond(rng)}"])
        return f"phase {n} {{\n    {body}\n}}"
    if k == 10:
        cols = ", ".join(_expr(rng) for _ in range(rng.choice([1, 7, 8, 9])))
        return f"synergy {n} on {m} {{\n    column [{cols}]\n    offset [{cols}]\n}}"
    if k == 11:
        return f"output {n}: {m}.{_ident(rng)}"
    if k == 12:
        return f"limits {rng.choice(['position', 'velocity'])} gain {_num(rng)}"
    if k == 13:
        return f"robot {n} from \"{rng.choice(['models/lwr_sdh.xml', 'nope.xml', '', '/'])}\""
    if k == 14:
        return f"scene \"{rng.choice(['models/pinch_scene.xml', 'x.xml', '../../etc'])}\""
    return f"{rng.choice(KEYWORDS)} {_ident(rng)} {rng.choice(KEYWORDS)} {_expr(rng)}"


def grammar_mutate(text: str, rng: random.Random) -> str:
    lines = text.split("\n")
    op = rng.randrange(8)
    if op <= 2:  # insert 1..5 random statements at random line boundaries
        for _ in range(rng.randint(1, 5)):
            lines.insert(rng.randrange(len(lines) + 1), random_statement(rng))
        return "\n".join(lines)
    if op == 3:  # deep nesting of an expression
        d = rng.choice([50, 200, 1000, 3000])
        e = "(" * d + "1" + ")" * d
        s = f"const deep_{d} = {e}" if rng.random() < 0.5 else \
            f"constraint deep: grasp.r -> {e} m gain 1"
        lines.insert(rng.randrange(len(lines) + 1), s)
        return "\n".join(lines)
    if op == 4:  # deep nesting of brackets / blocks / unary minus / not
        d = rng.choice([100, 500, 2000])
        s = rng.choice(["[" * d + "]" * d, "{" * d + "}" * d, "-" * d + "1",
                        "phase p { next q when " + "not " * d + "elapsed > 1 s }",
                        "const c = " + " + ".join(["1"] * d)])
        lines.insert(rng.randrange(len(lines) + 1), s)
        return "\n".join(lines)
    if op == 5:  # a very long line (a long list, a long name, a long comment)
        n = rng.choice([1000, 5000, 20000])
        s = rng.choice([
            "const long = [" + ", ".join("1" for _ in range(n // 3)) + "]",
            "const " + "x" * n + " = 1",
            "# " + "c" * n,
            "constraint c: grasp.r -> " + "1 + " * (n // 4) + "1 m gain 1",
            '"' + "s" * n + '"'])
        lines.insert(rng.randrange(len(lines) + 1), s)
        return "\n".join(lines)
    if op == 6:  # many statements (a long file)
        i = rng.randrange(len(lines)) if lines else 0
        stmt = lines[i] if lines else ""
        k = rng.choice([100, 1000])
        return "\n".join(lines[:i] + [stmt] * k + lines[i:])
    # a mutate() edit on top of a grammar edit
    return mutate(grammar_mutate(text, rng), rng)


def generate(text: str, rng: random.Random) -> str:
    r = rng.random()
    if r < 0.55:
        return mutate(text, rng)
    if r < 0.9:
        return grammar_mutate(text, rng)
    return mutate(mutate(grammar_mutate(text, rng), rng), rng)


# -- the campaign ----------------------------------------------------------------------


def seeds() -> list[tuple[Path, str]]:
    out = []
    for folder in (ROOT / "specs", ROOT / "tests" / "ui"):
        for f in sorted(folder.glob("*.itasc")):
            try:
                out.append((f, f.read_text(encoding="utf-8")))
            except UnicodeDecodeError:
                out.append((f, f.read_bytes().decode("utf-8", "replace")))
    return out


def check_input(path: Path, text: str) -> tuple[str | None, float, float]:
    """(problem or None, wall seconds, CPU seconds); a slow small input is a problem too.

    "Slow" is judged on the process's CPU time: the machine may be shared, and wall time
    then measures the neighbours as much as the front end."""
    t0, c0 = time.perf_counter(), time.process_time()
    problem = run_one(path, text)
    if problem is None:
        problem = fmt_round_trip(path, text)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    if problem is None and dc > SLOW_S and len(text.encode("utf-8", "surrogatepass")) < SMALL:
        problem = f"slow: {dc:.2f} s CPU ({dt:.2f} s wall) for {len(text)} characters"
    return problem, dt, dc


def fmt_round_trip(path: Path, text: str) -> str | None:
    """`itascc fmt` on every input that parses: no exception, and its output parses again
    and formats to itself (the property fmt's docstring promises)."""
    name = str(path.relative_to(ROOT))
    try:
        source = source_from_bytes(text.encode("utf-8", "surrogatepass"), name, path)
        spec = parse(source)
    except SpecErrors:
        return None
    except Exception:  # noqa: BLE001 - run_one reports these
        return None
    try:
        out = format_spec(spec, source)
        again = source_from_bytes(out.encode("utf-8", "surrogatepass"), name, path)
        out2 = format_spec(parse(again), again)
    except SpecErrors as e:
        return f"fmt output does not parse: {e.diagnostics[0].message}"
    except Exception:  # noqa: BLE001 - what the fuzzer looks for
        return "fmt: " + traceback.format_exc(limit=6)
    if out2 != out:
        return "fmt is not idempotent"
    return None


def save_finding(text: str, seed_path: Path, problem: str) -> Path:
    REGRESSIONS.mkdir(parents=True, exist_ok=True)
    data = text.encode("utf-8", "surrogatepass")
    kind = ("slow" if problem.startswith("slow") else "fmt" if problem.startswith("fmt")
            else "crash")
    name = f"{kind}-{hashlib.sha1(data).hexdigest()[:12]}"
    (REGRESSIONS / f"{name}.itasc").write_bytes(data)
    (REGRESSIONS / f"{name}.txt").write_text(
        f"seed spec: {seed_path.relative_to(ROOT)}\n{problem}\n", encoding="utf-8")
    return REGRESSIONS / f"{name}.itasc"


def regression_seed_path(f: Path) -> Path:
    """The spec the finding was derived from (so relative model paths resolve the same)."""
    note = f.with_suffix(".txt")
    if note.is_file():
        first = note.read_text(encoding="utf-8").splitlines()[0]
        if first.startswith("seed spec: "):
            return ROOT / first[len("seed spec: "):]
    return ROOT / "specs" / f.name


def replay() -> list[tuple[Path, str]]:
    bad = []
    for f in sorted(REGRESSIONS.glob("*.itasc")):
        text = f.read_bytes().decode("utf-8", "surrogateescape")
        problem, _, _ = check_input(regression_seed_path(f), text)
        if problem is not None:
            bad.append((f, problem))
    return bad


def campaign(n: int, seed: int, save: bool = True, log=sys.stderr, max_findings=200):
    """Run ``n`` inputs; returns a dict of counts, time and the findings."""
    rng = random.Random(seed)
    corpus = seeds()
    valid = [s for s in corpus if s[0].parent.name == "specs"]
    broken = [s for s in corpus if s[0].parent.name != "specs"]
    findings: list[tuple[str, str, Path | None]] = []
    seen: set[str] = set()
    t0 = time.perf_counter()
    slowest = (0.0, "")
    small_wall: list[float] = []  # per input under SMALL bytes
    small_cpu: list[float] = []
    n_small = 0
    for i in range(n):
        pool = valid if i % 2 == 0 else broken
        path, text = pool[rng.randrange(len(pool))]
        mutant = generate(text, rng)
        problem, dt, dc = check_input(path, mutant)
        if len(mutant.encode("utf-8", "surrogatepass")) < SMALL:
            n_small += 1
            small_wall.append(dt)
            small_cpu.append(dc)
        if dc > slowest[0]:
            slowest = (dc, f"{len(mutant)} chars from {path.name}")
        if problem is not None:
            # one finding per distinct last traceback line (or per slow kind)
            key = problem.strip().splitlines()[-1][:200] if not problem.startswith("slow") \
                else "slow"
            saved = None
            if key not in seen and len(findings) < max_findings:
                seen.add(key)
                saved = save_finding(mutant, path, problem) if save else None
                print(f"[{i}] finding ({path.name}): {problem.strip().splitlines()[-1]}",
                      file=log)
            findings.append((key, problem, saved))
        if log and (i + 1) % 5000 == 0:
            print(f"  {i + 1}/{n} inputs, {time.perf_counter() - t0:.0f} s, "
                  f"{len(findings)} findings", file=log)
    return {"inputs": n, "seconds": time.perf_counter() - t0, "findings": findings,
            "distinct": sorted(seen), "slowest": slowest, "small_inputs": n_small,
            "small_wall_s": _percentiles(small_wall), "small_cpu_s": _percentiles(small_cpu)}


def _percentiles(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {}
    ys = sorted(xs)

    def q(f: float) -> float:
        return ys[min(len(ys) - 1, int(f * len(ys)))]

    return {"median": q(0.5), "p99": q(0.99), "p999": q(0.999), "max": ys[-1]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=50_000, help="number of inputs")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-save", action="store_true", help="do not write findings")
    ap.add_argument("--replay", action="store_true", help="re-run tests/fuzz_regressions/")
    ap.add_argument("--json", help="write the counts and times to this file")
    args = ap.parse_args(argv)
    if args.replay:
        bad = replay()
        for f, problem in bad:
            print(f"{f.name}: {problem.strip().splitlines()[-1]}")
        print(f"{len(list(REGRESSIONS.glob('*.itasc')))} regression inputs, {len(bad)} failing")
        return 1 if bad else 0
    res = campaign(args.n, args.seed, save=not args.no_save)
    print(f"fuzz: {res['inputs']} inputs in {res['seconds']:.1f} s "
          f"({res['inputs'] / res['seconds']:.0f}/s), {len(res['findings'])} failing inputs, "
          f"{len(res['distinct'])} distinct; slowest {res['slowest'][0]:.3f} s "
          f"CPU ({res['slowest'][1]})")
    print(f"  inputs under {SMALL} bytes: {res['small_inputs']}; CPU s "
          f"{_fmt(res['small_cpu_s'])}; wall s {_fmt(res['small_wall_s'])}")
    if args.json:
        import json

        keep = {k: v for k, v in res.items() if k != "findings"}
        keep.update(seed=args.seed, failing_inputs=len(res["findings"]),
                    saved=[str(f[2].relative_to(ROOT)) for f in res["findings"] if f[2]])
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(keep, indent=1), encoding="utf-8")
    for key in res["distinct"]:
        print(f"  distinct: {key}")
    return 1 if res["findings"] else 0


def _fmt(p: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.4f}" for k, v in p.items())


if __name__ == "__main__":
    raise SystemExit(main())
