"""Geometric uncertainty: estimated coordinates (`uncertain`) and sensors (`sensor`).

``uncertain glass: x, y { prior ... sigma ...; motion KIND drift D; velocity ... }``
makes components of an object's position uncertainty coordinates chi_u, which the
generated controller estimates with an extended Kalman filter (docs/uncertainty.md).
``sensor NAME: pose of OBJECT in FRAME ...`` and ``sensor NAME: range of OBJECT from FRAME
radius R ...`` declare the measurements z = h(q, chi_u) that feed it.

Both run after the frames (a sensor names one) and produce ``ir.UncertainCoordinate``
and ``ir.Sensor`` entries in the context, in source order.
"""

from __future__ import annotations

from ...errors import BadValue, DuplicateDefinition, SpecError, UnknownName, WrongType
from .. import ir, syntax
from ..diagnostics import Note, did_you_mean
from ..units import LENGTH, PLAIN, RATE, TIME, VELOCITY
from .context import Context

#: the components of an object's position that can be uncertain (world frame)
AXES = ("x", "y", "z")
MOTIONS = ("constant_position", "constant_velocity")

#: the settings each sensor kind takes (besides its frame: `in` for pose, `from` for range)
SETTINGS = {"pose": ("noise", "rate", "latency", "gate"),
            "range": ("radius", "noise", "rate", "latency", "gate")}
FRAME_KEY = {"pose": "in", "range": "from"}

#: the estimator keeps twice the largest latency of history (docs/uncertainty.md); a
#: reading later than this is not one a controller can use
MAX_LATENCY_S = 1.0



def uncertainty(ck: Context) -> None:
    """Check every `uncertain` block, then every `sensor`, in source order."""
    seen: dict[str, syntax.Uncertain] = {}
    for item in ck.spec.items:
        if isinstance(item, syntax.Uncertain):
            try:
                first = seen.get(item.name.name)
                if first is not None:
                    raise DuplicateDefinition(
                        f"object `{item.name.name}` has two `uncertain` blocks; list all its "
                        "uncertain coordinates in one", item.name.span,
                        [Note("the first is here", first.span)])
                seen[item.name.name] = item
                ck.uncertain.extend(uncertain(ck, item))
            except SpecError as e:
                ck.error(e)
                ck.broken.add(f"uncertain {item.name.name}")
    for item in ck.spec.items:
        if isinstance(item, syntax.Sensor) and ck.owns(item.name, item):
            s = ck.guarded(sensor, item)
            if s is not None:
                ck.sensors.append(s)


def uncertain(ck: Context, item: syntax.Uncertain) -> list[ir.UncertainCoordinate]:
    decl = ck.lookup(item.name, ("object",), "object")
    if decl is None:
        return []
    obj: ir.Object | None = decl.value
    if obj is None:
        return []
    if obj.parameter is not None:
        raise WrongType(f"object `{obj.name}` has a runtime pose (`param`); an uncertain "
                        "object's pose is estimated instead: drop `param`", item.name.span,
                        [Note("declared here", obj.span)])
    axes: list[str] = []
    for c in item.coordinates:
        if c.name not in AXES:
            raise UnknownName(f"`{c.name}` is not an uncertainty coordinate (a component of "
                              "the object's position, world frame)"
                              + did_you_mean(c.name, AXES), c.span)
        if c.name in axes:
            raise DuplicateDefinition(f"coordinate `{c.name}` is listed twice", c.span)
        axes.append(c.name)
    n = len(axes)
    stmts: dict[str, syntax.UncertainStmt] = {}
    for s in item.body:
        key = s.kind if isinstance(s, syntax.UncertainPrior) else "motion"
        if key in stmts:
            raise DuplicateDefinition(f"`{key}` is given twice", s.span,
                                      [Note("first given here", stmts[key].span)])
        stmts[key] = s
    prior = stmts.get("prior")
    if not isinstance(prior, syntax.UncertainPrior):
        raise WrongType(f"`uncertain {obj.name}` needs `prior MEAN sigma SIGMA` (m), one "
                        f"value per coordinate ({', '.join(axes)})", item.span)
    mean = _floats(ck, prior.mean, n, LENGTH, "the prior mean")
    sigma = _positive(ck, prior.sigma, n, LENGTH, "the prior's sigma")
    motion = stmts.get("motion")
    kind, drift = "constant_position", 0.0
    if isinstance(motion, syntax.UncertainMotion):
        kind = motion.kind.name
        if kind not in MOTIONS:
            raise UnknownName(f"unknown motion model `{kind}`; the models: "
                              + ", ".join(f"`{m}`" for m in MOTIONS)
                              + did_you_mean(kind, MOTIONS), motion.kind.span)
        if motion.drift is not None:
            dims = VELOCITY if kind == "constant_velocity" else LENGTH
            what = ("the drift of a constant_velocity model (m/s gained in one second)"
                    if dims == VELOCITY else
                    "the drift of a constant_position model (m gained in one second)")
            drift = ck.positive(ck.number(motion.drift, dims, what), motion.drift.span,
                                "the drift", allow_zero=True)
    velocity = stmts.get("velocity")
    vmean, vsigma = (0.0,) * n, (0.0,) * n
    if kind == "constant_velocity":
        if not isinstance(velocity, syntax.UncertainPrior):
            raise WrongType("a `constant_velocity` model needs the velocity's prior: "
                            "`velocity MEAN sigma SIGMA` (m/s)",
                            motion.span if motion is not None else item.span)
        vmean = _floats(ck, velocity.mean, n, VELOCITY, "the velocity's prior mean")
        vsigma = _positive(ck, velocity.sigma, n, VELOCITY, "the velocity's sigma")
    elif velocity is not None:
        raise WrongType("`velocity` belongs to a `motion constant_velocity` model; this one "
                        f"is `{kind}`", velocity.span)
    return [ir.UncertainCoordinate(obj.name, a, mean[k], sigma[k], kind, drift, vmean[k],
                                   vsigma[k], item.span) for k, a in enumerate(axes)]


def _floats(ck: Context, e: syntax.Expr, n: int, dims, what: str) -> tuple[float, ...]:
    return tuple(x.value for x in ck.sized(e, n, dims, what))  # type: ignore[union-attr]


def _positive(ck: Context, e: syntax.Expr, n: int, dims, what: str) -> tuple[float, ...]:
    values = _floats(ck, e, n, dims, what)
    for v in values:
        ck.positive(v, e.span, what)
    return values


def sensor(ck: Context, item: syntax.Sensor) -> ir.Sensor | None:
    kind = item.kind.name
    if kind not in SETTINGS:
        raise UnknownName(f"unknown sensor kind `{kind}`; the kinds: `pose` (an object's "
                          "pose in a frame, a camera), `range` (the distance along a ray "
                          "to the object, a laser range finder)"
                          + did_you_mean(kind, tuple(SETTINGS)), item.kind.span)
    decl = ck.lookup(item.target, ("object",), "object")
    if decl is None or decl.value is None:
        return None
    # an `uncertain` block of the object that failed: the rest is still checked, quietly
    failed = f"uncertain {item.target.name}" in ck.broken
    if not failed and not any(c.object == item.target.name for c in ck.uncertain):
        raise WrongType(f"sensor `{item.name.name}` measures `{item.target.name}`, whose "
                        "pose is not uncertain; declare its uncertain coordinates with "
                        f"`uncertain {item.target.name}: x, y {{ ... }}`", item.target.span)
    allowed = (FRAME_KEY[kind],) + SETTINGS[kind]
    opts = ck.options(item.options, allowed, f"a `{kind}` sensor")
    frame = "world"
    key = FRAME_KEY[kind]
    if key in opts:
        o = opts[key]
        assert isinstance(o.value, syntax.Ident)
        name = ck.frame_ref(o.value)
        if name is None:
            return None
        frame = name
        f = ck.decls[name].value if name != "world" else None
        if f is not None and f.attached == "object" and f.owner == item.target.name:
            raise WrongType(f"frame `{name}` is on `{item.target.name}`, the object this "
                            "sensor measures: a sensor's frame is on the world or a robot",
                            o.value.span)
        if f is not None and f.part == "com":
            raise WrongType(f"frame `{name}` is at a centre of mass, which carries no "
                            "sensor: put the sensor on a site or link of the robot",
                            o.value.span)
    elif kind == "range":
        raise WrongType("a `range` sensor needs the frame its ray starts from: `from FRAME` "
                        "(the ray is the frame's z axis)", item.span)
    rows = 3 if kind == "pose" else 1

    def need(k: str) -> syntax.Option:
        if k not in opts:
            raise WrongType(f"a `{kind}` sensor needs `{k}`", item.span)
        return opts[k]

    o = need("noise")
    noise = _positive(ck, _expr(o), rows, LENGTH, "the noise (a standard deviation)")
    o = need("rate")
    rate = ck.positive(ck.number(_expr(o), RATE, "the rate (Hz)"), o.value.span, "the rate")
    latency = 0.0
    if "latency" in opts:
        o = opts["latency"]
        latency = ck.positive(ck.number(_expr(o), TIME, "the latency"), o.value.span,
                              "the latency", allow_zero=True)
        if latency > MAX_LATENCY_S:
            raise BadValue(f"a latency of {latency:g} s is beyond the estimator's reach "
                           f"(at most {MAX_LATENCY_S:g} s)", o.value.span)
    gate = 0.0  # the default, set by the number of rows the model uses (symbolic stage)
    if "gate" in opts:
        o = opts["gate"]
        gate = ck.positive(ck.number(_expr(o), PLAIN, "the gate (a Mahalanobis distance)"),
                           o.value.span, "the gate")
    radius = 0.0
    if kind == "range":
        o = need("radius")
        radius = ck.positive(ck.number(_expr(o), LENGTH, "the radius"), o.value.span,
                             "the radius")
    if failed:
        return None
    return ir.Sensor(item.name.name, kind, item.target.name, frame, noise, rate, latency,
                     gate, radius, item.span)


def _expr(o: syntax.Option) -> syntax.Expr:
    if isinstance(o.value, syntax.Ident):
        raise WrongType(f"`{o.key}` takes a value", o.value.span)
    return o.value
