"""The stages stay layered: heavy libraries at the edges, no stage importing a later one,
no import cycles (lazy imports inside functions included), and no oversized units.

The import graph is read from the sources with ``ast`` (every ``import`` statement,
wherever it stands), so an import that only runs on some path is held to the same rules.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "itasc_dsl"

#: the pipeline's order: a module may import modules of its own rank or lower
RANKS = (
    ("core", ("itasc_dsl.version", "itasc_dsl.errors", "itasc_dsl.resources",
              "itasc_dsl.yamlout", "itasc_dsl.front.source", "itasc_dsl.front.diagnostics")),
    ("model", ("itasc_dsl.model",)),
    ("front", ("itasc_dsl.front",)),
    ("symbolic", ("itasc_dsl.symbolic",)),
    ("backend", ("itasc_dsl.backend",)),
    ("runtime", ("itasc_dsl.runtime",)),
    ("pipeline", ("itasc_dsl.pipeline",)),
    ("sim", ("itasc_dsl.sim",)),
    ("tools", ("itasc_dsl.tools",)),
    ("top", ("itasc_dsl.cli", "itasc_dsl")),
)

#: heavy third-party libraries and the stages allowed to import them
HEAVY = {
    "casadi": ("itasc_dsl.symbolic", "itasc_dsl.backend"),
    "mujoco": ("itasc_dsl.sim",),
    "pinocchio": ("itasc_dsl.model",),
    "coal": ("itasc_dsl.model",),
    "lark": ("itasc_dsl.front.parser",),
    "matplotlib": ("itasc_dsl.sim",),
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _imports(name: str, path: Path) -> set[str]:
    """Every module ``name`` imports (absolute names; relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.add(target)
            # `from pkg import module` imports the module
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:
                    found.add(f"{target}.{a.name}")
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _rank(module: str) -> int:
    best = (-1, -1)  # (length of the matched prefix, rank)
    for rank, (_, prefixes) in enumerate(RANKS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                best = max(best, (len(prefix), rank))
    assert best[1] >= 0, f"{module} belongs to no stage of RANKS"
    return best[1]


def _within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def test_every_module_has_a_stage():
    for name in MODULES:
        _rank(name)


@pytest.mark.parametrize("library", sorted(HEAVY))
def test_heavy_libraries_stay_at_their_stage(library):
    offenders = sorted(name for name, imported in GRAPH.items()
                       if any(i == library or i.startswith(library + ".") for i in imported)
                       and not _within(name, HEAVY[library]))
    assert not offenders, f"{library} imported outside {HEAVY[library]}: {offenders}"


def test_no_stage_imports_a_later_one():
    wrong = []
    for name, imported in GRAPH.items():
        for target in imported:
            if target.startswith("itasc_dsl") and target in MODULES or \
                    target.startswith("itasc_dsl."):
                if _rank(target) > _rank(name):
                    wrong.append(f"{name} ({RANKS[_rank(name)][0]}) imports {target} "
                                 f"({RANKS[_rank(target)][0]})")
    assert not wrong, "\n".join(sorted(wrong))


def test_no_import_cycles():
    inside = {n: {t for t in ts if t in MODULES and t != n} for n, ts in GRAPH.items()}
    # a package's __init__ is imported with any of its modules: not a dependency edge
    # of the module on the package's other modules unless __init__ imports them itself
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in inside[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    for v in inside:
        if v not in index:
            strong(v)
    assert not cycles, f"import cycles: {cycles}"


def test_check_loads_neither_casadi_nor_mujoco():
    """`itascc check` in a fresh interpreter: the modules loaded afterwards."""
    code = ("import sys\nfrom itasc_dsl.cli import main\n"
            "rc = main(['check', 'specs/pinch_grasp.itasc'])\n"
            "print(rc, ' '.join(m for m in ('casadi', 'mujoco', 'matplotlib', 'pinocchio',"
            " 'itasc_dsl.model.mjcf') if m in sys.modules))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    rc, *loaded = run.stdout.split()
    assert rc == "0"
    assert "casadi" not in loaded and "mujoco" not in loaded and "matplotlib" not in loaded
    # the robot models are read (the check is real), by the model stage's own MJCF
    # reader: Pinocchio is not needed for that
    assert "itasc_dsl.model.mjcf" in loaded and "pinocchio" not in loaded


def _units(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield node.name, node.end_lineno - node.lineno + 1


SOURCES = sorted(p for folder in ("itasc_dsl", "tests", "benchmarks", "scenarios")
                 for p in (ROOT / folder).rglob("*.py"))


def test_no_module_over_600_lines():
    big = {str(p.relative_to(ROOT)): n for p in SOURCES
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > 600}
    assert not big, f"modules over 600 lines: {big}"


def test_no_function_or_class_over_300_lines():
    big = [f"{p.relative_to(ROOT)}: {name} ({n} lines)" for p in SOURCES
           for name, n in _units(p) if n > 300]
    assert not big, "\n".join(big)
