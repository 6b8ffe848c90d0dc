"""The sweep description: what varies, how runs are judged, how they are simulated.

A description is a small YAML file (``itascc sweep SPEC --description FILE``) or the same
items on the command line (``--vary``, ``--runs``, ``--seed``, ``--success``, ``--metric``);
the command line adds to the file and wins where both give an item. Every varied input
has one name, used alike in the file, on the command line and as the results' column:

- ``pose.<body>.<x|y|z|roll|pitch|yaw>``: the pose of an object (an MJCF body of the
  scene; in a kinematic run the object's pose parameter), in the world frame, m and rad;
  the angles are fixed-axis roll, pitch, yaw and replace the body's orientation;
- ``param.<name>``: a runtime parameter (a scalar ``param`` of the spec, or one entry of
  an object's pose parameter, ``param.glass.x``): no recompilation;
- ``set.<name>``: a flag or constant of the spec, as ``--set``: runs are grouped by their
  ``set.*`` values and each group is compiled once;
- ``scene.<element>.<attribute>``: an attribute of a named element of the MuJoCo scene
  (``scene.glass_geom.friction``) or of ``option`` (``scene.option.timestep``);
- ``sensor.<option>``: how the simulated sensors of an estimator depart from the ideal
  (``sensor.dropout``, ``sensor.jitter_s``, ``sensor.outliers``, ``sensor.outlier_size``,
  ``sensor.noise_scale``; docs/uncertainty.md); their noise is drawn from the run's seed.

A value is a number (SI, or a string with a unit: ``"-180 deg"``, ``"5 mm"``), a list
(one run per entry), ``{grid: [low, high], n: N}`` (N evenly spaced values) or a random
draw ``{uniform: [low, high]}`` / ``{normal: [mean, sd]}``, either optionally ``around:
c`` (the value is ``c`` plus the draw). The runs are the product of the lists and grids
(the last varying fastest) with ``runs`` random draws; every grid point gets the same
draws (common random numbers), so grid points are compared on the same situations.
The draws are made up front, in run order, from ``numpy.random.default_rng(seed)``;
a draw that breaks a placement rule (``on: {glass: table_top}``: the object's footprint
must lie on that box geom's top) is drawn again, all its random values together.
Each run also gets a seed of its own, from the sweep's seed and its index alone, so
nothing about a run depends on the backend, the worker or the order of completion.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from itertools import product
from pathlib import Path

import numpy as np
import yaml

from ...errors import UsageError
from ...front.source import Span
from ...front.units import unit

__all__ = ["Law", "Variable", "Description", "RunInput", "load_description",
           "parse_value", "parse_cli_law", "merge", "expand", "run_seed", "POSE_COORDS",
           "SIMULATIONS"]

POSE_COORDS = ("x", "y", "z", "roll", "pitch", "yaw")
SIMULATIONS = ("physics", "kinematic")
SECTIONS = ("pose", "param", "set", "scene", "sensor")
#: the simulated sensors' options (sim/sensors.py SensorOptions) a sweep may vary
SENSOR_OPTIONS = ("jitter_s", "dropout", "outliers", "outlier_size", "noise_scale")
_KEYS = ("spec", "simulation", "duration", "rate", "seed", "runs", "timeout", "set",
         "vary", "on", "metrics", "success", "scene")


@dataclass(frozen=True)
class Law:
    """How one input varies: ``fixed`` (values[0]), ``choices`` (a list or a grid: one
    run per value), or a random draw ``uniform`` (a = low, b = high) or ``normal``
    (a = mean, b = standard deviation), plus ``around``."""

    kind: str  # "fixed" | "choices" | "uniform" | "normal"
    values: tuple = ()
    a: float = 0.0
    b: float = 0.0
    around: float | None = None

    @property
    def random(self) -> bool:
        return self.kind in ("uniform", "normal")

    def draw(self, rng: np.random.Generator) -> float:
        v = float(rng.uniform(self.a, self.b) if self.kind == "uniform"
                  else rng.normal(self.a, self.b))
        # `around + draw`, written as the old Monte Carlo wrote it (nominal + U(-d, d)),
        # so that the same seed gives the same numbers to the last bit
        return v if self.around is None else self.around + v


@dataclass(frozen=True)
class Variable:
    """A varied (or fixed) input: ``name`` as in the module docstring, its ``law`` and
    where it was written (``span``: the description file's line, None on the command
    line)."""

    name: str
    law: Law
    span: Span | None = None

    @property
    def section(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def target(self) -> str:
        """The name after the section: ``glass.x`` of ``pose.glass.x``."""
        return self.name.split(".", 1)[1]


@dataclass(frozen=True)
class Description:
    """A whole sweep description (see the module docstring)."""

    variables: tuple[Variable, ...] = ()
    runs: int | None = None  # number of random draws (default 1 without random inputs)
    seed: int = 0
    simulation: str = "physics"
    duration: float | None = None  # s; None: the simulations' default rule
    rate_hz: float = 1000.0
    timeout_s: float = 600.0  # per run, wall time
    metrics: tuple[tuple[str, str], ...] = ()  # (name, expression), in order
    success: tuple[str, ...] = ()  # conditions, all must hold
    on: tuple[tuple[str, str], ...] = ()  # (body, supporting box geom)
    spec: Path | None = None
    scene: Path | None = None
    origin: str = "<command line>"
    spans: Mapping[str, Span] = field(default_factory=dict)  # item -> where it was written

    def variable(self, name: str) -> Variable | None:
        return next((v for v in self.variables if v.name == name), None)


@dataclass(frozen=True)
class RunInput:
    """One run: its index, the value of every variable (name -> float or str, in the
    description's order) and its own seed; ``overrides`` are its ``--set`` values (fixed
    and varied), which decide its compile group."""

    index: int
    values: tuple[tuple[str, float | str], ...]
    seed: int
    overrides: tuple[tuple[str, str], ...]

    def by_section(self, section: str) -> dict[str, float | str]:
        return {n.split(".", 1)[1]: v for n, v in self.values if n.split(".", 1)[0] == section}


# ---- values -----------------------------------------------------------------------------

_NUMBER = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z/1]*)\s*$")


def parse_value(value, where: str, span: Span | None = None) -> float:
    """A number (SI) or a string ``NUMBER UNIT`` (``"-180 deg"``, ``"5mm"``, ``"2 1/s"``)
    as a float in SI units."""
    if isinstance(value, bool):
        raise UsageError(f"{where}: expected a number, got `{value}`", span)
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        m = _NUMBER.match(value)
        if m:
            try:
                scale = unit(m.group(2))[0] if m.group(2) else 1.0
            except KeyError:
                raise UsageError(f"{where}: unknown unit `{m.group(2)}` in `{value}` (units: "
                                 "m, cm, mm, rad, deg, s, ms, 1/s, X/s)", span) from None
            return float(m.group(1)) * scale
    raise UsageError(f"{where}: expected a number (with an optional unit), got `{value}`", span)


def _set_text(value) -> str:
    """A ``set.*`` value as ``--set`` takes it (YAML reads on/off as booleans)."""
    if isinstance(value, bool):
        return "on" if value else "off"
    return str(value)


def _law(name: str, value, span: Span | None) -> Law:
    """The law of ``name`` from its YAML value (see the module docstring)."""
    section = name.split(".", 1)[0]
    scalar = (_set_text if section == "set" else str if section == "scene"
              else lambda v: parse_value(v, name, span))
    if isinstance(value, list):
        if not value:
            raise UsageError(f"{name}: an empty list gives no run", span)
        return Law("choices", tuple(scalar(v) for v in value))
    if not isinstance(value, dict):
        return Law("fixed", (scalar(value),))
    keys = set(value)
    laws = keys & {"grid", "list", "uniform", "normal", "value"}
    if len(laws) != 1:
        raise UsageError(f"{name}: give exactly one of `grid`, `list`, `uniform`, `normal`, "
                         f"`value`; got {', '.join(sorted(keys)) or 'nothing'}", span)
    kind = laws.pop()
    allowed = {"grid": {"grid", "n"}, "list": {"list"}, "value": {"value"},
               "uniform": {"uniform", "around"}, "normal": {"normal", "around"}}[kind]
    if keys - allowed:
        raise UsageError(f"{name}: `{kind}` takes {', '.join(sorted(allowed))}; unexpected "
                         f"{', '.join(sorted(keys - allowed))}", span)
    if kind == "value":
        return Law("fixed", (scalar(value["value"]),))
    if kind == "list":
        return _law(name, list(value["list"]) if isinstance(value["list"], list)
                    else [value["list"]], span)
    if section in ("set", "scene") and kind != "list":
        raise UsageError(f"{name}: a `{section}` value is text; give a list of values", span)
    pair = value[kind]
    if not isinstance(pair, list) or len(pair) != 2:
        what = "mean, sd" if kind == "normal" else "low, high"
        raise UsageError(f"{name}: `{kind}` takes two numbers, [{what}]", span)
    a, b = (parse_value(v, name, span) for v in pair)
    if kind == "grid":
        n = value.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise UsageError(f"{name}: a grid needs `n`, a whole number >= 1", span)
        return Law("choices", tuple(float(v) for v in np.linspace(a, b, n)))
    if kind == "uniform" and not a < b:
        raise UsageError(f"{name}: uniform needs low < high, got [{a:g}, {b:g}]", span)
    if kind == "normal" and not b > 0:
        raise UsageError(f"{name}: normal needs a standard deviation > 0, got {b:g}", span)
    around = value.get("around")
    return Law(kind, (), a, b, None if around is None else parse_value(around, name, span))


_CLI = re.compile(r"^\s*(?:(?P<around>[^+]+?)\s*\+\s*)?(?P<kind>uniform|normal)\((?P<args>.*)\)"
                  r"\s*$")


def parse_cli_law(text: str) -> tuple[str, Law]:
    """``NAME=RANGE`` of ``--vary``: ``LOW:HIGH:N`` (a grid), ``A,B,C`` (a list),
    ``[C+]uniform(LOW,HIGH)``, ``[C+]normal(MEAN,SD)`` or one value."""
    name, eq, rhs = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise UsageError(f"--vary expects NAME=RANGE, got `{text}`")
    _check_name(name, None)
    m = _CLI.match(rhs)
    if m:
        args = [a.strip() for a in m.group("args").split(",")]
        value: object = {m.group("kind"): args}
        if m.group("around"):
            value["around"] = m.group("around").strip()  # type: ignore[index]
        return name, _law(name, value, None)
    parts = rhs.split(":")
    if len(parts) == 3:
        try:
            n = int(parts[2])
        except ValueError:
            raise UsageError(f"--vary {name}: a grid is LOW:HIGH:N with N a whole number, "
                             f"got `{rhs}`") from None
        return name, _law(name, {"grid": parts[:2], "n": n}, None)
    items = [s.strip() for s in rhs.split(",")]
    return name, _law(name, items if len(items) > 1 else items[0], None)


def _check_name(name: str, span: Span | None) -> None:
    section, _, rest = name.partition(".")
    if section not in SECTIONS or not rest:
        raise UsageError(f"`{name}`: a varied input is named SECTION.NAME with SECTION one "
                         f"of {', '.join(SECTIONS)} (pose.glass.x, param.k, set.k_wrist, "
                         "scene.glass_geom.friction, sensor.dropout)", span)
    if section == "pose":
        body, _, coord = rest.rpartition(".")
        if not body or coord not in POSE_COORDS:
            raise UsageError(f"`{name}`: a pose input is pose.BODY.COORD with COORD one of "
                             f"{', '.join(POSE_COORDS)}", span)
    if section == "sensor" and rest not in SENSOR_OPTIONS:
        raise UsageError(f"`{name}`: the sensors' options are "
                         + ", ".join(f"sensor.{o}" for o in SENSOR_OPTIONS), span)
    if section == "scene" and "." not in rest:
        raise UsageError(f"`{name}`: a scene input is scene.ELEMENT.ATTRIBUTE "
                         "(scene.glass_geom.friction, scene.option.timestep)", span)


# ---- the YAML file ----------------------------------------------------------------------


def _plain(node: yaml.Node, file: str, spans: dict[str, Span], path: str = ""):
    """A composed YAML node as plain values, recording the span of every mapping key.
    Keys are taken as written (YAML 1.1 would read the key `on` as true)."""
    if isinstance(node, yaml.MappingNode):
        out = {}
        for k, v in node.value:
            if not isinstance(k, yaml.ScalarNode):
                raise UsageError("a key must be a plain name", _span(k, file))
            full = f"{path}.{k.value}" if path else k.value
            if k.value in out:
                raise UsageError(f"`{k.value}` is given twice", _span(k, file))
            spans[full] = _span(k, file)
            out[k.value] = _plain(v, file, spans, full)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_plain(v, file, spans, path) for v in node.value]
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_object(node)
    finally:
        loader.dispose()


def _span(node: yaml.Node, file: str) -> Span:
    return Span(node.start_mark.line + 1, node.start_mark.column + 1, node.end_mark.line + 1,
                node.end_mark.column + 1, file)


def load_description(path: str | Path) -> Description:
    """Read a description file; raises ``UsageError`` (with the file's line) on a mistake."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"cannot read sweep description `{path}`: "
                         f"{getattr(e, 'strerror', None) or e}") from None
    spans: dict[str, Span] = {}
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        span = (Span(mark.line + 1, mark.column + 1, mark.line + 1, mark.column + 2, str(path))
                if mark is not None else None)
        raise UsageError(f"not valid YAML: {getattr(e, 'problem', None) or e}", span) from None
    data = _plain(node, str(path), spans) if node is not None else {}
    if not isinstance(data, dict):
        raise UsageError(f"{path}: a sweep description is a mapping (keys: {', '.join(_KEYS)})")
    return _from_mapping(data, path, spans)


def _from_mapping(data: dict, path: Path, spans: dict[str, Span]) -> Description:
    for key in data:
        if key not in _KEYS:
            from ...front.diagnostics import did_you_mean

            raise UsageError(f"unknown key `{key}`" + did_you_mean(key, _KEYS), spans.get(key))
    base = path.parent
    kw: dict = {"origin": str(path), "spans": dict(spans)}
    variables: list[Variable] = []
    for name, value in (data.get("set") or {}).items():
        full = f"set.{name}"
        variables.append(Variable(full, Law("fixed", (_set_text(value),)), spans.get(
            f"set.{name}")))
    vary = data.get("vary") or {}
    if not isinstance(vary, dict):
        raise UsageError("`vary` is a mapping NAME: VALUE", spans.get("vary"))
    for name, value in vary.items():
        span = spans.get(f"vary.{name}")
        _check_name(name, span)
        variables.append(Variable(name, _law(name, value, span), span))
    kw["variables"] = tuple(variables)
    for key, conv in (("duration", float), ("rate", float), ("timeout", float)):
        if data.get(key) is not None:
            v = parse_value(data[key], key, spans.get(key))
            if not (math.isfinite(v) and v > 0):
                raise UsageError(f"`{key}` must be > 0, got {data[key]}", spans.get(key))
            kw[{"rate": "rate_hz", "timeout": "timeout_s"}.get(key, key)] = conv(v)
    for key in ("seed", "runs"):
        if data.get(key) is not None:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "seed" else 1):
                raise UsageError(f"`{key}` must be a whole number >= "
                                 f"{0 if key == 'seed' else 1}, got {v}", spans.get(key))
            kw[key] = v
    if data.get("simulation") is not None:
        if data["simulation"] not in SIMULATIONS:
            raise UsageError(f"`simulation` is one of {', '.join(SIMULATIONS)}, got "
                             f"`{data['simulation']}`", spans.get("simulation"))
        kw["simulation"] = data["simulation"]
    metrics = data.get("metrics") or {}
    if not isinstance(metrics, dict) or not all(isinstance(v, str) for v in metrics.values()):
        raise UsageError("`metrics` is a mapping NAME: EXPRESSION", spans.get("metrics"))
    kw["metrics"] = tuple((str(k), v) for k, v in metrics.items())
    success = data.get("success") or []
    if isinstance(success, str):
        success = [success]
    if not isinstance(success, list) or not all(isinstance(s, str) for s in success):
        raise UsageError("`success` is a list of conditions", spans.get("success"))
    kw["success"] = tuple(success)
    on = data.get("on") or {}
    if not isinstance(on, dict) or not all(isinstance(v, str) for v in on.values()):
        raise UsageError("`on` is a mapping BODY: BOX_GEOM", spans.get("on"))
    kw["on"] = tuple((str(k), v) for k, v in on.items())
    for key in ("spec", "scene"):
        if data.get(key) is not None:
            kw[key] = (base / str(data[key])).resolve()
    return Description(**kw)


def merge(base: Description, *, variables: Sequence[Variable] = (), **items) -> Description:
    """``base`` with command-line items: a variable replaces the file's of the same name in
    its place (the draws keep their order), a new one comes after them; other items (not
    None) replace the file's."""
    given = {v.name: v for v in variables}
    merged = [given.pop(v.name, v) for v in base.variables] + list(given.values())
    changes = {k: v for k, v in items.items() if v is not None and v != ()}
    return replace(base, variables=tuple(merged), **changes)


# ---- expansion into runs ------------------------------------------------------------------


def run_seed(seed: int, index: int) -> int:
    """The seed of run ``index``: from the sweep's seed and the index only (numpy's
    SeedSequence), so it is the same whatever runs first or where."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def expand(desc: Description,
           accept: Callable[[dict[str, float | str]], bool] | None = None,
           max_attempts: int = 100_000) -> list[RunInput]:
    """Every run of ``desc``, in index order (see the module docstring for the order).

    ``accept(values)`` is the placement rule of one draw (its random and fixed values,
    by name); a draw it refuses is drawn again, at most ``max_attempts`` times in all."""
    grid = [v for v in desc.variables if v.law.kind == "choices"]
    draws = [v for v in desc.variables if v.law.random]
    fixed = {v.name: v.law.values[0] for v in desc.variables if v.law.kind == "fixed"}
    n_draws = desc.runs if desc.runs is not None else 1
    if desc.runs is not None and not draws and desc.runs != 1:
        raise UsageError(f"`runs: {desc.runs}` draws random values, but no input is random "
                         "(uniform or normal); without one, the runs are the lists and grids",
                         desc.spans.get("runs"))
    rng = np.random.default_rng(desc.seed)
    sample: list[dict[str, float | str]] = []
    attempts = 0
    for _ in range(n_draws):
        while True:
            attempts += 1
            if attempts > max_attempts:
                raise UsageError(f"the placement rule (`on`) refused {max_attempts} draws in a "
                                 "row: do the ranges allow any pose on the support?",
                                 desc.spans.get("on"))
            drawn = {v.name: v.law.draw(rng) for v in draws}
            if accept is None or accept(fixed | drawn):
                sample.append(drawn)
                break
    order = [v.name for v in desc.variables]
    runs = []
    for point in product(*(v.law.values for v in grid)):
        chosen = dict(zip((v.name for v in grid), point, strict=True))
        for drawn in sample:
            values = fixed | chosen | drawn
            index = len(runs)
            overrides = tuple((n.split(".", 1)[1], str(values[n])) for n in order
                              if n.startswith("set."))
            runs.append(RunInput(index, tuple((n, values[n]) for n in order),
                                 run_seed(desc.seed, index), overrides))
    return runs
