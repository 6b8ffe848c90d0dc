"""CasADi functions + tables -> C source, C header and manifest text (no I/O).

``<name>.c`` is one translation unit: CasADi's generated bodies (the QP data and hard
bounds; the outputs and their Jacobian), the QP cascade kernel (``codegen/kernel.c.in``,
the same text in every controller), then the problem's constants and tables and the
entry points (``RUNTIME_PARTS``) instantiated for the problem's prefix. CasADi's parts are
compiled with a few warnings switched off by ``#pragma GCC diagnostic`` around them (they
have unused parameters); the project's own code passes ``-Wall -Wextra -Werror``.

The build does not compile that file in one piece: ``EmittedSources.parts`` holds the same
code as four files that compile separately (in parallel, each at its own optimisation
level, each object cached by content), the kernel's object being the same for every
controller, and a large data function's later stages in files of their own
(data_stages.py; docs/benchmarks.md has the timings). A user compiling ``<name>.c`` alone gets
the same functions.

Output is a pure function of the problem: no dates, no paths, floats printed with
``repr`` (shortest round-trip form).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import casadi as ca

from ..front.ir import JOINT_WEIGHT_RANGE
from ..resources import codegen_dir
from ..symbolic import synthesis as ctl
from . import abi, collision_emit, param_check_emit
from . import values as vals
from .data_stages import data_stages
from .integrate import integrate_function

#: the hand-written C of every controller after the kernel, in the order the translation
#: unit needs them: the estimator of the uncertainty coordinates (its state is part of the
#: work buffer; only in controllers that have one), the work buffer and its accessors,
#: the step and outputs entry points, the estimator's entry points, the kinematic rollout
RUNTIME_PARTS = ("estimator.c.in", "controller_state.c.in", "step.c.in", "measure.c.in",
                 "rollout.c.in")
#: the QP cascade kernel: null-space elimination, fast path, DAQP stages, primal fallback
KERNEL = "kernel.c.in"
#: the collision rows and clearance outputs, before step.c.in, in specs that have them
COLLISION_PART = "collision.c.in"

_BUILD_ID_PENDING = vals.BUILD_ID_PENDING
_num, _array = vals.num, vals.array

_CASADI_WARNINGS_OFF = (
    "#if defined(__GNUC__)\n"
    "#pragma GCC diagnostic push\n"
    '#pragma GCC diagnostic ignored "-Wunused-parameter"\n'
    '#pragma GCC diagnostic ignored "-Wunused-variable"\n'
    '#pragma GCC diagnostic ignored "-Wunused-function"\n'
    '#pragma GCC diagnostic ignored "-Wunused-but-set-variable"\n'
    '#pragma GCC diagnostic ignored "-Wsign-compare"\n'
    '#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"\n'
    "#endif\n"
)
_CASADI_WARNINGS_ON = "#if defined(__GNUC__)\n#pragma GCC diagnostic pop\n#endif\n"

# Optimisation level of each part (docs/benchmarks.md, "Compile time"). CasADi's
# straight-line code is mostly register allocation for gcc: -Og compiles the reference's
# QP data function in 1.0 s where -O1 takes 1.4 s and -O2 1.9 s, and it runs in 21.6 k
# instructions (-O1 21.0 k, -O2 18.9 k). The outputs function (dy/dq: as long as the data
# function, and not part of `step` but for its first call of a program with relative
# targets) at -O0; the kernel's loops over the joints at -O3, which vectorises them (it is
# compiled once, backend/build.py); the tables and entry points at -O2. No level
# reassociates floating-point sums (no -ffast-math), so each computes the same numbers.
# In the single translation unit the same levels are set by GCC pragmas around each part.
OPT_DATA, OPT_OUTPUTS, OPT_KERNEL, OPT_ENTRY = "Og", "O0", "O3", "O2"
#: the values part (values.py): a table and one function, compiled at every retune
OPT_VALUES = "O2"


def _opt(level: str, body: str) -> str:
    """``body`` compiled at ``level`` inside the single translation unit (GCC only)."""
    return ("#if defined(__GNUC__) && !defined(__clang__)\n#pragma GCC push_options\n"
            f'#pragma GCC optimize ("{level}")\n#endif\n' + body
            + "#if defined(__GNUC__) && !defined(__clang__)\n#pragma GCC pop_options\n"
            "#endif\n")


@dataclass(frozen=True)
class Part:
    """One separately compiled piece of ``<name>.c``: its complete text, the optimisation
    level it is built at, and whether it includes the controller's header."""

    name: str  # data (data1, ...: its later stages), outputs, kernel, entry
    text: str
    opt: str
    uses_header: bool


@dataclass(frozen=True)
class EmittedSources:
    """The three text artefacts of one controller, and the parts the build compiles."""

    name: str
    c_source: str
    header: str
    manifest: str
    parts: tuple[Part, ...] = field(default=(), compare=False)
    # the build id, and the texts before the tunable values were filled in (values.py)
    build_id: str = field(default="", compare=False)
    templates: vals.Templates | None = field(default=None, compare=False)


def _template(name: str) -> str:
    return (codegen_dir() / name).read_text()


def _fill(text: str, values: dict[str, str]) -> str:
    def sub(m: re.Match) -> str:
        key = m.group(1)
        if key not in values:
            raise KeyError(f"template placeholder @{key}@ has no value")
        return values[key]

    out = re.sub(r"@([A-Za-z_]+)@", sub, text)
    return out


def _work_sizes(funcs) -> dict[str, int]:
    return {
        "SZ_ARG": max(max(f.sz_arg() for f in funcs), 3),
        "SZ_RES": max(max(f.sz_res() for f in funcs), 8),
        "SZ_IW": max(max(f.sz_iw() for f in funcs), 1),
        "SZ_W": max(max(f.sz_w() for f in funcs), 1),
    }


def _tables(syn: ctl.Synthesis, P: str, U: str) -> str:
    pr = syn.problem
    nph, nl = len(pr.phases), len(syn.levels)
    nl1 = max(nl, 1)
    maxk = max(syn.max_level_rows, 1)
    maxt = max((len(ph.transitions) for ph in pr.phases), default=0) or 1
    nrows = [[len(syn.phase_rows[ph][k]) if k < nl else 0 for k in range(nl1)] for ph in range(nph)]
    rows = [
        [
            list(syn.phase_rows[ph][k]) + [0] * (maxk - len(syn.phase_rows[ph][k]))
            if k < nl
            else [0] * maxk
            for k in range(nl1)
        ]
        for ph in range(nph)
    ]
    trans = [
        [list(t) for t in ph.transitions] + [[0, 0]] * (maxt - len(ph.transitions))
        for ph in pr.phases
    ]
    out = []
    defaults = list(pr.param_defaults) or [0.0]
    out.append(
        f"static const double {P}p_default[{max(len(pr.param_defaults), 1)}] = "
        f"{_array(defaults, _num)};"
    )
    # sqrt(wq) and its inverse, as C computes them (both correctly rounded in IEEE 754):
    # the cascade scales by them, and they cost a square root and a division a joint
    # (runtime weights: the step computes them from the data function's wq)
    if not syn.uses_wq:
        sw = [math.sqrt(float(w)) for w in pr.joint_weights]
        out.append(f"static const double {P}sw[{U}_NV] = {_array(sw, _num)};")
        out.append(f"static const double {P}isw[{U}_NV] = "
                   f"{_array([1.0 / v for v in sw], _num)};")
    windows = _reading_windows(syn)
    out.append(f"static const double {P}q_accept_lo[{U}_NQ] = "
               f"{_array([w[0] for w in windows], _num)};")
    out.append(f"static const double {P}q_accept_hi[{U}_NQ] = "
               f"{_array([w[1] for w in windows], _num)};")
    out.append(
        f"static const int {P}nrows[{nph}][{nl1}] = "
        "{" + ", ".join("{" + ", ".join(map(str, r)) + "}" for r in nrows) + "};"
    )
    out.append(
        f"static const int {P}rows[{nph}][{nl1}][{maxk}] = {{\n"
        + ",\n".join(
            "  {" + ", ".join("{" + ", ".join(map(str, lv)) + "}" for lv in ph) + "}" for ph in rows
        )
        + "\n};"
    )
    eps = [[syn.level_eps(ph, k) if k < nl else ctl.EPS for k in range(nl1)] for ph in range(nph)]
    out.append(
        f"static const double {P}level_eps[{nph}][{nl1}] = "
        "{" + ", ".join(_array(r, _num) for r in eps) + "};"
    )
    out.append(f"static const int {P}row_constraint[{max(syn.nr, 1)}] = "
               f"{_array(list(syn.row_constraint) or [0])};")
    out.append(f"static const int {P}row_curved[{max(syn.nr, 1)}] = "
               f"{_array([int(c) for c in syn.row_curved] or [0])};")
    joint = list(syn.row_joint) or [-1] * syn.nr
    out.append(f"static const int {P}row_joint[{max(syn.nr, 1)}] = {_array(joint or [-1])};")
    out.append(
        f"static const int {P}ntrans[{nph}] = "
        "{" + ", ".join(str(len(ph.transitions)) for ph in pr.phases) + "};"
    )
    out.append(
        f"static const int {P}trans[{nph}][{maxt}][2] = {{\n"
        + ",\n".join("  {" + ", ".join(f"{{{a}, {b}}}" for a, b in ph) + "}" for ph in trans)
        + "\n};"
    )
    # `finish when` of each phase (a condition index, -1: none) and each monitor's condition
    out.append(f"static const int {P}finish[{nph}] = "
               f"{_array([ph.finish for ph in pr.phases])};")
    out.append(f"static const int {P}monitor_cond[{max(syn.nmon, 1)}] = "
               f"{_array(list(pr.monitor_conditions) or [0])};")
    return "\n".join(out) + "\n"


def _estimator_sizes(syn: ctl.Synthesis) -> dict[str, object]:
    """The estimator's #defines (codegen/estimator.c.in); NU = 0 without one."""
    model = syn.problem.estimator
    if model is None:
        return {"NU": 0}
    return {
        "NU": model.nu,
        "NX": model.nx,
        "NS": len(model.sensors),
        "NZMAX": model.max_reading,
        "NMMAX": model.max_rows,
        "NBUF": model.buffer,
        "HORIZON": _num(model.horizon),
        "NFATES": max(s.value for s in abi.STATUS) + 1,
        "ARG_U": 3 + int(syn.uses_y0),
    }


def _estimator_defines(syn: ctl.Synthesis, U: str) -> str:
    """The header's estimator sizes and sensor indices (empty without an estimator)."""
    model = syn.problem.estimator
    if model is None:
        return ""
    lines = [f"#define {U}_NX {model.nx}  /* estimator state: {' '.join(model.state_names)} */",
             f"#define {U}_NSENSORS {len(model.sensors)}  /* the `sensor` argument of "
             "measure() */"]
    for k, s in enumerate(model.sensors):
        lines.append(f"#define {U}_SENSOR_{s.name.upper()} {k}  /* {s.kind} of {s.object}: "
                     f"{s.nz} number{'s' if s.nz > 1 else ''} a reading */")
    return "\n".join(lines) + "\n"


def _estimator_tables(syn: ctl.Synthesis, P: str, U: str) -> str:
    """The estimator's static tables: prior, motion models, sensors (rows, noise, gates,
    their measurement functions)."""
    model = syn.problem.estimator
    if model is None:
        return ""
    ns, mm = len(model.sensors), model.max_rows
    out = [
        f"static const double {P}est_x0[{U}_NX] = {_array(model.x0, _num)};",
        f"static const double {P}est_p0[{U}_NX] = {_array(model.p0, _num)};",
        f"static const double {P}est_qc[{U}_NU] = {_array(model.density, _num)};",
        f"static const int {P}est_vel[{U}_NU] = {_array(model.velocity_of)};",
    ]
    if ns:
        def padded(values, fill):
            return "{" + ", ".join(values + [fill] * (mm - len(values))) + "}"

        out += [
            f"static const int {P}sensor_nz[{ns}] = {_array([s.nz for s in model.sensors])};",
            f"static const int {P}sensor_nm[{ns}] = "
            f"{_array([len(s.rows) for s in model.sensors])};",
            f"static const int {P}sensor_uses_q[{ns}] = "
            f"{_array([int(s.uses_q) for s in model.sensors])};",
            f"static const int {P}sensor_rows[{ns}][{mm}] = {{"
            + ", ".join(padded([str(r) for r in s.rows], "0") for s in model.sensors) + "};",
            # R: the noise variances of the modelled rows
            f"static const double {P}sensor_r[{ns}][{mm}] = {{"
            + ", ".join(padded([_num(v * v) for v in s.row_noise], "0.0")
                        for s in model.sensors) + "};",
            f"static const double {P}sensor_gate2[{ns}] = "
            f"{_array([s.gate ** 2 for s in model.sensors], _num)};",
            f"static const {P}hfun_t {P}sensor_h[{ns}] = "
            f"{_array([f.name() for f in syn.sensors])};",
        ]
    # the type of a CasADi function, for the table of measurement functions
    head = ("typedef int (*" + P + "hfun_t)(const casadi_real **arg, casadi_real **res, "
            "casadi_int *iw, casadi_real *w, int mem);\n") if ns else ""
    return head + "\n".join(out) + "\n"


def _reading_windows(syn: ctl.Synthesis) -> list[tuple[float, float]]:
    """(NQ,) accepted joint readings [lo, hi]: the problem's, else +-READING_MAX."""
    return list(syn.problem.reading_windows or
                [(-ctl.READING_MAX, ctl.READING_MAX)] * syn.nq)


def _casadi_body(name: str, prefix: str, funcs) -> str:
    """CasADi's C for ``funcs``, its internal symbols prefixed with ``prefix``, followed by
    ``#undef`` of every macro it defines (the next CasADi body defines them again)."""
    # the generator's own name is never written out; a fixed one keeps CasADi's name rules
    # (which refuse `null`, `jac`, `hess`) away from task names
    cg = ca.CodeGenerator("itasc_generated.c", {"prefix": prefix, "with_header": False})
    for f in funcs:
        cg.add(f)
    body = cg.dump()
    keep = {"casadi_real", "casadi_int"}  # the entry points' part uses both types
    macros = sorted(set(re.findall(r"^\s*#define\s+(\w+)", body, re.M)) - keep)
    return body + "".join(f"#undef {m}\n" for m in macros)


def _prototypes(funcs) -> str:
    return ("#ifndef casadi_real\n#define casadi_real double\n#endif\n"
            "#ifndef casadi_int\n#define casadi_int long long int\n#endif\n"
            "/* CasADi's functions, defined above (or compiled apart by itascc) */\n"
            + "".join(f"int {f.name()}(const casadi_real **arg, casadi_real **res, "
                      "casadi_int *iw, casadi_real *w, int mem);\n" for f in funcs))


def kernel_text() -> str:
    """The kernel (codegen/kernel.c.in) with the formulation's constants filled in: the
    same text in every controller."""
    return _fill(_template(KERNEL), {
        "fix_tol": _num(ctl.FIX_TOL), "primal_tol": _num(ctl.PRIMAL_TOL),
        "met_tol": _num(ctl.MET_TOL), "retry_tol": _num(ctl.RETRY_TOL),
        "dep_tol": _num(ctl.DEP_TOL), "zero_tol": _num(ctl.ZERO_TOL), "big": _num(ctl.BIG)})


def kernel_part() -> Part:
    """The kernel as the build compiles it: the same for every controller."""
    return Part("kernel", "/* the QP cascade kernel of itasc-dsl */\n#define ITASC_PART 3\n"
                + kernel_text(), OPT_KERNEL, False)


def emit(syn: ctl.Synthesis) -> EmittedSources:
    """Generate ``<name>.c``, ``<name>.h`` and the manifest text for a synthesis."""
    pr = syn.problem
    name = pr.name
    P, U = name + "_", name.upper()
    # the sensors' measurement functions (estimation.py) are called by the estimator in
    # step and measure, beside the data function; the collision part's shapes and distance
    # functions (docs/collision.md) by the collision hooks right after it
    collision = () if syn.collision is None else (syn.collision.shapes,
                                                  *syn.collision.functions)
    # a large data function in stages, the later ones in parts of their own (data_stages)
    stages = data_stages(syn.data, P, lambda prefix, fs: _casadi_body(name, prefix, fs))
    checks = param_check_emit.functions(syn)  # gains, weights, caps from p (> 0)
    funcs = (stages.sizes, syn.bounds, *syn.sensors, *collision, *checks, syn.outputs)
    # two CasADi bodies, so that the build compiles the outputs function (long and only
    # needed now and then) apart, at a lower level
    data_body = stages.first_body + _casadi_body(
        name, f"{name}_cg_", (*stages.whole, syn.bounds, *syn.sensors, *collision, *checks))
    outputs_body = _casadi_body(name, f"{name}_cgo_", (syn.outputs,))
    nl = len(syn.levels)
    nr = syn.nr
    nv_max = syn.nv + syn.max_level_rows
    sizes = _work_sizes(funcs)
    consts = {
        "NR": nr,
        "NR1": max(nr, 1),
        "NL1": max(nl, 1),
        "NC": syn.nc,
        "NC1": max(syn.nc, 1),
        "NY1": max(syn.ny, 1),
        "NVMAX": nv_max,
        "MAXK": max(syn.max_level_rows, 1),
        **sizes,
        "ITER_CAP": ctl.iteration_cap(nv_max, syn.nv + nr),
        "USES_Y0": int(syn.uses_y0),
        **_estimator_sizes(syn),
        # the data function's inputs after tau (and y0): the previous step (acceleration
        # and jerk limits, rate conditions) and the latched monitors
        "USES_MOTION": int(syn.uses_motion),
        "ARG_MOTION": 3 + int(syn.uses_y0) + int(syn.uses_u),
        "USES_MONITORS": int(syn.uses_monitors),
        "ARG_MON": 3 + int(syn.uses_y0) + int(syn.uses_u) + 3 * int(syn.uses_motion),
        "NMON": syn.nmon,
        "NMON1": max(syn.nmon, 1),
        # the data function's last output (res[8]) is W_q's diagonal (runtime weights)
        "USES_WQ": int(syn.uses_wq),
        # an output reads `elapsed`: the outputs function takes tau after q, p (and u)
        "USES_TIME": int(syn.uses_time),
        "OUT_ARG_TAU": 2 + int(syn.uses_u),
        # the table of tunable values (values.py), the data function's last input
        "NT": pr.nt,
        "ARG_T": len(syn.data_inputs()) - 1,
    }
    defines = "".join(f"#define {U}_{k} {v}\n" for k, v in consts.items())
    defines += (
        f"#define {U}_EPS {_num(ctl.EPS)}\n"
        f"#define {U}_RELAX_TOL {_num(ctl.RELAX_TOL)}\n"
        f"#define {U}_STEP_DAMPING {_num(ctl.STEP_DAMPING)}\n"
        f"#define {U}_STEP_H_MAX {_num(ctl.STEP_H_MAX)}\n"
        f"#define {U}_WQ_MIN {_num(JOINT_WEIGHT_RANGE[0])}\n"
        f"#define {U}_WQ_MAX {_num(JOINT_WEIGHT_RANGE[1])}\n"
    )
    values = {
        "name": name,
        "P": P,
        "U": U,
        "spec": pr.spec_source or "(no spec)",
        "nq": str(syn.nq),
        "nv": str(syn.nv),
        "np": str(syn.np_),
        "ny": str(syn.ny),
        "nphases": str(len(pr.phases)),
        "nlevels": str(nl),
        "abi_version": str(abi.ABI_VERSION),
        "build_id": _BUILD_ID_PENDING,
        "status_enum": abi.header_enum(name),
        "prototypes": abi.header_prototypes(name),
        "status_name_function": abi.status_name_function(name),
        "estimator_defines": _estimator_defines(syn, U),
        **collision_emit.hooks(syn, P, U),
        **param_check_emit.hooks(syn, P, U),
    }
    header = _fill(_template("controller.h.in"), values)
    kernel = kernel_text()
    # the estimator's core only where there is one (it is all `#if NU > 0` otherwise)
    parts = [part for part in RUNTIME_PARTS
             if part != "estimator.c.in" or pr.estimator is not None]
    tables = _tables(syn, P, U) + _estimator_tables(syn, P, U)
    if syn.collision is not None:
        parts.insert(parts.index("step.c.in"), COLLISION_PART)
        values["collision_function_table"] = collision_emit.function_table(syn, P)
        tables += collision_emit.tables(syn, P, U, _num, _array)
    entry = "".join((param_check_emit.definitions(syn, P, U) if part == "step.c.in" else "")
                    + _fill(_template(part), values) for part in parts)
    entry += integrate_function(P, U, pr.configuration)
    tables = (_prototypes(funcs) + "\n/* ---- problem constants and tables ---- */\n"
              + defines + vals.declaration(P, U, pr.nt) + tables + "\n")
    banner = (f"/* {name}.c: generated by itasc-dsl from {values['spec']}. Do not edit.\n"
              f" * Generated-code ABI and the QP formulation: docs/abi.md of itasc-dsl.\n"
              f" * The CasADi parts below were generated by CasADi {ca.__version__}. */\n\n")
    casadi_data = ("/* ---- CasADi: QP data and hard bounds of one step ---- */\n"
                   + _CASADI_WARNINGS_OFF)
    casadi_outputs = ("/* ---- CasADi: the outputs and their Jacobian ---- */\n"
                      + _CASADI_WARNINGS_OFF)
    c_source = (
        banner + f'#include "{name}.h"\n\n'
        + casadi_data + _opt(OPT_DATA, data_body + "".join(t for _, t in stages.parts))
        + _CASADI_WARNINGS_ON + "\n"
        + casadi_outputs + _opt(OPT_OUTPUTS, outputs_body) + _CASADI_WARNINGS_ON + "\n"
        + tables + _opt(OPT_KERNEL, kernel) + "\n" + entry
    )
    part_head = f"/* {name}.c, compiled in parts by itascc (see {name}.c) */\n"
    # the table of tunable values and the build id are filled in by values.finish, which
    # a recompile from the cache runs too (backend/retune.py)
    split = pr.tunable_split
    manifest = vals.manifest_template(
        manifest_dict(syn), tuple(split.velocity) if pr.nt else (),
        split.limit_gain if pr.nt and split.limit_gain is not None else -1)
    tpl = vals.Templates(
        name, c_source + "\n" + vals.VALUES_PENDING, header, manifest,
        f"{name}-abi{abi.ABI_VERSION}-nq{syn.nq}-np{syn.np_}-ny{syn.ny}-", part_head, pr.nt)
    done = vals.finish(tpl, pr.tunable_values)
    entry_text = (part_head + f'#include "{name}.h"\n#define ITASC_PART 4\n' + tables
                  + kernel + "\n" + entry)
    # the entry part does not read the build id (the values part defines build_id()), so
    # its object serves every build of the same structure (backend/build.py's key)
    assert f"{U}_BUILD_ID" not in entry_text
    parts = (
        Part("data", part_head + casadi_data + data_body + _CASADI_WARNINGS_ON, OPT_DATA,
             False),
        *(Part(pname, part_head + casadi_data + text + _CASADI_WARNINGS_ON, OPT_DATA, False)
          for pname, text in stages.parts),
        Part("outputs", part_head + casadi_outputs + outputs_body + _CASADI_WARNINGS_ON,
             OPT_OUTPUTS, False),
        kernel_part(),
        Part("entry", entry_text, OPT_ENTRY, True),
        Part("values", done.values_part, OPT_VALUES, True),
    )
    return EmittedSources(name, done.c_source, done.header, done.manifest, parts,
                          done.build_id, tpl)


def manifest_dict(syn: ctl.Synthesis) -> dict:
    """The manifest as a plain dict with a stable key order (docs/abi.md, "Manifest")."""
    pr = syn.problem
    meta = list(pr.constraint_meta) or [{} for _ in pr.constraints]
    extra = dict(pr.extra_manifest)
    cond_text = list(extra.pop("condition_text", []) or [])
    estimator = extra.pop("estimator", None)  # docs/uncertainty.md
    params = []
    for gname, meaning, start, length in pr.param_groups:
        params.append(
            {
                "name": gname,
                "meaning": meaning,
                "start": int(start),
                "length": int(length),
                "defaults": [float(v) for v in pr.param_defaults[start : start + length]],
            }
        )
    constraints = []
    for i, c in enumerate(pr.constraints):
        m = meta[i] if i < len(meta) else {}
        constraints.append(
            {
                "name": m.get("name", c.name),
                "level": int(m.get("level", c.level)),
                "kind": m.get("kind", c.kind),
                "rows": int(c.A.shape[0]),
                "outputs": list(m.get("outputs", [])),
            }
        )
    phases = []
    for ph in pr.phases:
        phases.append(
            {
                "name": ph.name,
                "active": [pr.constraints[a].name for a in ph.active],
                "transitions": [
                    {
                        "target": pr.phases[t].name,
                        "target_index": int(t),
                        "condition": int(c),
                        **({"text": cond_text[c]} if c < len(cond_text) else {}),
                    }
                    for t, c in ph.transitions
                ],
                **({"finish": int(ph.finish)} if ph.finish >= 0 else {}),
            }
        )
    versions = {
        "compiler": str(extra.pop("compiler_version", extra.pop("compiler", "unknown"))),
        "casadi": ca.__version__,
        "daqp": "bundled with casadi " + ca.__version__,
    }
    nv_max = syn.nv + syn.max_level_rows
    d = {
        "name": pr.name,
        "spec": pr.spec_source,
        "NQ": syn.nq,
        "NV": syn.nv,
        "NP": syn.np_,
        "NY": syn.ny,
        "joints": list(pr.joint_names),
        # qdot's entries (NV), and for NV != NQ how q and qdot line up, joint by joint
        "velocities": list(pr.qdot_names),
        **({"configuration": [dict(b) for b in pr.configuration]} if pr.configuration
           else {}),
        "parameters": params,
        "parameter_names": list(pr.param_names),
        "parameter_defaults": [float(v) for v in pr.param_defaults],
        "outputs": list(pr.output_names),
        "levels": [int(v) for v in syn.levels],
        "constraints": constraints,
        "phases": phases,
        **({"estimator": estimator} if estimator is not None else {}),
        **({"monitors": [{"name": n, "condition": int(c)} for n, c in
                         zip(pr.monitor_names, pr.monitor_conditions, strict=True)]}
           if pr.monitor_conditions else {}),
        "abi_version": abi.ABI_VERSION,
        "status_codes": {s.name.lower(): {"value": s.value, "meaning": s.meaning}
                         for s in abi.STATUS},
        "solver": {
            "eps": ctl.EPS,
            "fix_tol": ctl.FIX_TOL,
            "primal_tol": ctl.PRIMAL_TOL,
            "relax_tol": ctl.RELAX_TOL,
            "step_damping": ctl.STEP_DAMPING,
            "step_h_max": ctl.STEP_H_MAX,
            "iteration_cap": ctl.iteration_cap(nv_max, syn.nv + syn.nr),
            "joint_weights": [float(v) for v in pr.joint_weights],
            # a reading outside [lo, hi] is REJECTED_INPUT (docs/abi.md)
            "accepted_q": [[float(lo), float(hi)] for lo, hi in _reading_windows(syn)],
        },
        "versions": versions,
    }
    if extra:
        d["extra"] = extra
    return d


_yaml = vals.yaml_text
