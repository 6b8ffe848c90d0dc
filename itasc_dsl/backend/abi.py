"""The generated controller's ABI, in one table: status codes and entry points.

Everything that names a status code or an entry point is generated from here: the
header's enum and prototypes (``emit``), ``<name>_status_name`` in the C, the manifest's
``status_codes`` and ``abi_version``, the ctypes bindings of ``itasc_dsl.runtime``, and
the tables of docs/abi.md (a test compares them). A feature that needs the ABI to grow
(a velocity dimension NV for floating bases, measurement inputs, a status for a finished
task) adds its rows here and bumps ``ABI_VERSION``; existing entry points keep their
signatures and status codes keep their values.

Plain Python: the runtime imports it without CasADi.
"""

from __future__ import annotations

import ctypes
import textwrap
from dataclasses import dataclass

__all__ = ["ABI_VERSION", "Status", "STATUS", "EntryPoint", "ENTRY_POINTS", "status_value",
           "header_enum", "header_prototypes", "status_name_function", "ctypes_type"]

#: version of the generated controller's ABI, written into the header
#: (``<NAME>_ABI_VERSION``), the manifest (``abi_version``) and the library
#: (``<name>_abi_version()``). 1: the ABI before this table; 2: the table, the ABI version
#: and the build id; 3: the estimator of uncertainty coordinates (measure, estimate,
#: measurement_count and the MEASUREMENT_* codes; docs/uncertainty.md); 4: NV (qdot's
#: length, which differs from NQ for floating and mobile bases, ball joints and locked
#: joints) and ``integrate``; 5: the status DONE (a phase's `finish when` has held); 6:
#: ``<name>_rollout`` (N kinematic steps inside the library); 7: ``rollout`` stops at the
#: first step that returns DONE (it stepped on before) and ``<name>_rollout_steps`` says
#: how many steps the last rollout ran.
ABI_VERSION = 7


@dataclass(frozen=True)
class Status:
    """One return code of the generated entry points."""

    name: str  # the enum's suffix: <NAME>_<name>
    value: int
    meaning: str  # manifest and docs
    comment: str  # the header's comment beside the enum value


STATUS: tuple[Status, ...] = (
    Status("OK", 0, "solved; every level satisfied to tolerance",
           "solved; every level satisfied to tolerance"),
    Status("RELAXED", 1,
           "solved; a level could not be satisfied and was relaxed (least squares); "
           "last_level() says which (the highest-priority one)",
           "solved; level @name@_last_level() (the highest such) was relaxed"),
    Status("REJECTED_INPUT", 2,
           "NaN/Inf in t, q or p, NULL q, q outside solver.accepted_q, or p giving an "
           "active row crossed bounds (lower > upper), a joint weight outside "
           "[1e-6, 1e6] or a gain, weight or speed cap <= 0 (extra.parameter_checks): "
           "safe qdot, state unchanged",
           "NaN/Inf in t, q or p, a NULL q/qdot, a joint reading outside its accepted "
           "window (manifest), or p crossing an active row's bounds, giving a joint "
           "weight outside [WQ_MIN, WQ_MAX] or a gain, weight or speed cap <= 0: "
           "nothing changed"),
    Status("TIME_BACKWARDS", 3,
           "t earlier than the previous step: safe qdot, state unchanged",
           "t earlier than the previous step's t: nothing changed"),
    Status("SOLVER_ITERLIMIT", 4,
           "DAQP hit its iteration cap in QP last_level(): solution of the "
           "last QP that succeeded (clipped), or the safe qdot",
           "DAQP hit its iteration cap in QP @name@_last_level()"),
    Status("SOLVER_FAILED", 5,
           "DAQP failed otherwise in QP last_level(): as SOLVER_ITERLIMIT",
           "DAQP failed otherwise (cycling, infeasible) in that QP"),
    Status("NONFINITE_DATA", 6,
           "the model gave NaN/Inf (or a weight <= 0) for finite input: safe qdot",
           "the model gave NaN/Inf (or a weight <= 0) for finite input"),
    Status("NOT_INITIALIZED", 7,
           "work is NULL or init was not called: qdot = 0",
           "work is NULL or @name@_init was not called on it"),
    # measure() only (docs/uncertainty.md): what the estimator did with a reading
    Status("MEASUREMENT_GATED", 8,
           "measure: the reading's innovation is beyond the sensor's gate (an outlier): "
           "not used",
           "measure: an outlier (Mahalanobis distance beyond the sensor's gate): not used"),
    Status("MEASUREMENT_LATE", 9,
           "measure: the reading was taken before the estimator's horizon (estimator."
           "horizon_s before the last step): not used",
           "measure: taken before the estimator's horizon: too late to be used"),
    Status("MEASUREMENT_UNUSABLE", 10,
           "measure: the model does not apply to the reading here (a range whose modelled "
           "ray misses the object, a singular innovation covariance): not used",
           "measure: its model does not apply here (a modelled ray that misses): not used"),
    Status("DONE", 11,
           "solved, and the task is finished: a phase's `finish when` condition has held "
           "(at this step or before, since init or set_phase); qdot as for OK",
           "solved, and the task is finished (a phase's `finish when` has held since "
           "@name@_init or @name@_set_phase)"),
)


def status_value(name: str) -> int:
    """The value of status ``name`` (``"OK"``, ``"RELAXED"``, ...)."""
    return next(s.value for s in STATUS if s.name == name)


@dataclass(frozen=True)
class EntryPoint:
    """One exported function ``<name>_<suffix>``. ``params`` are (C type, name) pairs."""

    suffix: str
    returns: str
    params: tuple[tuple[str, str], ...]
    doc: str  # the header's comment; @name@ and @U@ are filled in
    since: int = 1  # the ABI version that introduced it


_WORK = ("void *", "work")
_CWORK = ("const void *", "work")

ENTRY_POINTS: tuple[EntryPoint, ...] = (
    EntryPoint("work_size", "size_t", (), "bytes of the caller's workspace; the buffer must "
               "be aligned for double"),
    EntryPoint("init", "int", (_WORK,), "reset phase and internal state; returns @U@_OK"),
    EntryPoint("step", "int", (_WORK, ("double", "t"), ("const double *", "q"),
                               ("const double *", "p"), ("double *", "qdot"),
                               ("double *", "y")),
               "one control step at time t: qdot (NV) from q (NQ) and p (NP; NULL: the "
               "spec's defaults), and the outputs y (NY; may be NULL)"),
    EntryPoint("outputs", "int", (_WORK, ("double", "t"), ("const double *", "q"),
                                  ("const double *", "p"), ("double *", "y"),
                                  ("double *", "dy_dq")),
               "the outputs y (NY) and their Jacobian dy_dq (NY x NQ, column-major) at q"),
    EntryPoint("phase", "int", (_CWORK,), "current phase index (0 = initial)"),
    EntryPoint("phase_start", "double", (_CWORK,), "t at which the current phase started"),
    EntryPoint("set_phase", "int", (_WORK, ("int", "phase"), ("double", "t")),
               "enter `phase` as if its transition fired at time t (resume a program, "
               "tests); returns @U@_OK, or @U@_REJECTED_INPUT for a bad phase index or t"),
    EntryPoint("last_constraint", "int", (_CWORK,),
               "for @U@_RELAXED: index in the manifest's `constraints` of the constraint "
               "whose row was furthest from being met in level last_level(); for "
               "@U@_REJECTED_INPUT because p makes a gain, weight or speed cap <= 0: that "
               "constraint; -1 otherwise"),
    EntryPoint("last_level", "int", (_CWORK,),
               "level (1..NLEVELS, NLEVELS+1 = final stage) of the last status; 0"),
    EntryPoint("level_slack", "double", (_CWORK, ("int", "level")),
               "max |slack| of a level (1-based) at the last step"),
    EntryPoint("iterations", "int", (_CWORK,), "DAQP iterations of the last step, all QPs"),
    EntryPoint("solver_exitflag", "int", (_CWORK,),
               "DAQP exit flag of the last QP (1 optimal)"),
    EntryPoint("status_name", "const char *", (("int", "status"),),
               "the name of a status code (lower case, as in the manifest)"),
    EntryPoint("abi_version", "int", (), "@U@_ABI_VERSION, the ABI this library implements",
               since=2),
    EntryPoint("build_id", "const char *", (),
               "@U@_BUILD_ID: identifies the generated sources; the manifest and the "
               "header of the same build carry the same string", since=2),
    EntryPoint("measure", "int", (_WORK, ("int", "sensor"), ("double", "t"),
                                  ("const double *", "q"), ("const double *", "z")),
               "give the estimator a reading z of sensor `sensor` (manifest `estimator."
               "sensors`) taken at time t (the clock of step) with the joints at q (NQ; "
               "may be NULL when the sensor's model does not use q): @U@_OK (used), "
               "@U@_MEASUREMENT_GATED, @U@_MEASUREMENT_LATE, @U@_MEASUREMENT_UNUSABLE, or "
               "@U@_REJECTED_INPUT (bad index, NaN/Inf; nothing changed)", since=3),
    EntryPoint("estimate", "int", (_CWORK, ("double *", "x"), ("double *", "P")),
               "the estimate (NX; manifest `estimator.state`) and its covariance (NX x NX) "
               "that the last step used, predicted to its t (the prior before any step); "
               "x or P may be NULL", since=3),
    EntryPoint("measurement_count", "int", (_CWORK, ("int", "status")),
               "how many measure() calls since init returned `status`", since=3),
    EntryPoint("integrate", "int", (("const double *", "q"), ("const double *", "qdot"),
                                    ("double", "h"), ("double *", "q_next")),
               "q_next (NQ): q (NQ) moved by qdot (NV) for h seconds (quaternions by the "
               "exponential map, normalised; locked joints unchanged); q_next may be q; "
               "@U@_OK, or @U@_REJECTED_INPUT for NULL or non-finite input", since=4),
    EntryPoint("rollout", "int", (_WORK, ("double", "t0"), ("double", "h"), ("int", "steps"),
                                  ("double *", "q"), ("const double *", "p"),
                                  ("double *", "q_out"), ("double *", "qdot_out"),
                                  ("double *", "y_out"), ("int *", "status_out")),
               "`steps` kinematic steps: step k is @name@_step at t0 + k h from q, then q "
               "moved by qdot for h (@name@_integrate); q (NQ) holds the last q on return. "
               "Stops after the first step that returns @U@_DONE (the task is finished), "
               "without moving q by it; @name@_rollout_steps() says how many steps ran. "
               "Records what is not NULL: q_out (steps x NQ, q before step k's move), "
               "qdot_out (steps x NV), y_out (steps x "
               "NY), status_out (steps); rows past the steps that ran are not written. "
               "Returns the last step's status (@U@_OK for no "
               "step), @U@_REJECTED_INPUT for a NULL q, steps < 0, or t0 or h not finite "
               "or h < 0", since=6),
    EntryPoint("rollout_steps", "int", (_CWORK,),
               "how many steps the last @name@_rollout ran: its `steps`, or fewer when a "
               "step returned @U@_DONE (that step counted); 0 after init or a refused "
               "rollout", since=7),
)


def _fill(text: str, name: str) -> str:
    return text.replace("@name@", name).replace("@U@", name.upper())


_WIDTH = 90  # of the generated header's lines


def _comment(text: str, indent: str = "") -> str:
    """A C block comment of ``text``, wrapped at the header's width."""
    lines = textwrap.wrap(text, _WIDTH - len(indent) - 3)
    body = f"\n{indent} * ".join(lines)
    return f"{indent}/* {body} */"


def header_enum(name: str) -> str:
    """The C enum of the status codes, prefixed with ``name``; a comment above each."""
    lines = [f"enum {name}_status {{"]
    for i, s in enumerate(STATUS):
        lines.append(_comment(_fill(s.comment, name), "    "))
        lines.append(f"    {name.upper()}_{s.name} = {s.value}"
                     + ("," if i < len(STATUS) - 1 else ""))
    lines.append("};")
    return "\n".join(lines)


def _signature(name: str, e: EntryPoint) -> str:
    params = [f"{t}{'' if t.endswith('*') else ' '}{n}" for t, n in e.params] or ["void"]
    head = e.returns + ("" if e.returns.endswith("*") else " ") + f"{name}_{e.suffix}("
    lines, line = [], head
    for k, prm in enumerate(params):
        item = prm + (", " if k < len(params) - 1 else ");")
        if len(line) + len(item.rstrip()) > _WIDTH and line.strip() != head.strip():
            lines.append(line.rstrip())
            line = " " * len(head)
        line += item
    return "\n".join(lines + [line])


def header_prototypes(name: str) -> str:
    """The prototypes of every entry point, each under its comment."""
    return "\n".join(f"{_comment(_fill(e.doc, name))}\n{_signature(name, e)}"
                     for e in ENTRY_POINTS)


def status_name_function(name: str) -> str:
    """The C definition of ``<name>_status_name``."""
    cases = "\n".join(f'    case {name.upper()}_{s.name}: return "{s.name.lower()}";'
                      for s in STATUS)
    return (f"const char *{name}_status_name(int status) {{\n    switch (status) {{\n"
            f"{cases}\n    default: return \"unknown\";\n    }}\n}}")


_CTYPES = {
    "void": None,
    "int": ctypes.c_int,
    "size_t": ctypes.c_size_t,
    "double": ctypes.c_double,
    "void *": ctypes.c_void_p,
    "const void *": ctypes.c_void_p,
    "double *": ctypes.POINTER(ctypes.c_double),
    "const double *": ctypes.POINTER(ctypes.c_double),
    "int *": ctypes.POINTER(ctypes.c_int),
    "const char *": ctypes.c_char_p,
}


def ctypes_type(c_type: str):
    """The ctypes type of a C type of the table."""
    return _CTYPES[c_type]
