"""The C of the checks of values read from runtime parameters (symbolic/param_checks.py):
a gain, weight or speed cap that p makes zero, negative or not finite is REJECTED_INPUT,
with nothing changed (docs/abi.md).

A controller without such a value has none of this: no function, no table, and the hook
in codegen/step.c.in is empty, so its code and its step are what they were.
"""

from __future__ import annotations

from ..symbolic import synthesis as ctl


def functions(syn: ctl.Synthesis) -> tuple:
    """The CasADi function ``<name>_pcheck(p) -> v``, if the controller has checks."""
    return () if syn.pcheck is None else (syn.pcheck,)


def hooks(syn: ctl.Synthesis, P: str, U: str) -> dict[str, str]:
    """Template values of codegen/step.c.in: the call, at the end of the line that rejects
    a NaN in t, q or p (before the step changes anything)."""
    if syn.pcheck is None:
        return {"param_check": ""}
    return {"param_check": (f"\n    if ({P}param_fault(pp, w->cg_iw, w->cg_w, &w->last_constraint))"
                            f"\n        return {P}fail(w, q, p, qdot, {U}_REJECTED_INPUT);")}


def definitions(syn: ctl.Synthesis, P: str, U: str) -> str:
    """The table and the C function the hook calls, placed before codegen/step.c.in."""
    if syn.pcheck is None:
        return ""
    info = syn.problem.param_check_info
    what = "; ".join(f"{syn.problem.constraints[k.constraint].name}: {k.option} "
                     f"{k.expression}" for k in info).replace("*/", "* /")
    return (
        f"\n/* ---- values read from p that must be positive (docs/abi.md, REJECTED_INPUT) "
        "---- */\n"
        f"#define {U}_NPCHECK {len(info)}  /* {what} */\n"
        f"static const int {P}pcheck_constraint[{U}_NPCHECK] = "
        "{" + ", ".join(str(k.constraint) for k in info) + "};\n\n"
        "/* 1 where p makes a gain, weight or speed cap that reads it zero, negative or not\n"
        " * finite, where `check` requires a constant in its place to be positive (a negative\n"
        " * gain drives the output away from its target): `which` gets its constraint\n"
        " * (last_constraint). A function of p alone: it runs before the step changes\n"
        " * anything. */\n"
        f"static int {P}param_fault(const double *pp, casadi_int *iw, casadi_real *cw,\n"
        "                          int *which) {\n"
        f"    const casadi_real *arg[{U}_SZ_ARG];\n"
        f"    casadi_real *res[{U}_SZ_RES];\n"
        f"    double v[{U}_NPCHECK];\n"
        "    int i;\n"
        "    arg[0] = pp;\n"
        "    res[0] = v;\n"
        f"    if ({P}pcheck(arg, res, iw, cw, 0)) return 1;\n"
        f"    for (i = 0; i < {U}_NPCHECK; ++i)\n"
        "        if (!(isfinite(v[i]) && v[i] > 0.0)) {\n"
        f"            *which = {P}pcheck_constraint[i];\n"
        "            return 1;\n"
        "        }\n"
        "    return 0;\n"
        "}\n\n")
