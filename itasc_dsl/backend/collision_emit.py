"""The collision part of a controller's C (codegen/collision.c.in; docs/collision.md, "In
the generated C"): its tables, work buffer fields and the hooks that the step and
outputs entry points call. Specs without `avoid` or `clearance` get empty hooks, so their
C is what it was without this part."""

from __future__ import annotations

from ..symbolic import synthesis as ctl
from ..symbolic.avoidance import RECOVERY
from ..symbolic.competing import feature_count

#: codegen/collision.c.in's shape kinds (a cylinder is bounded as its enclosing capsule)
_KIND = {"sphere": 0, "capsule": 1, "cylinder": 1, "box": 2, "plane": 3}

_EMPTY = {"collision_work": "", "collision_step": "", "collision_phase_start": "",
          "collision_outputs": ""}


def hooks(syn: ctl.Synthesis, P: str, U: str) -> dict[str, str]:
    """Template values: the work buffer's fields and the calls in step.c.in (each is
    appended to the end of a template line, so an empty one leaves the line as it was)."""
    if syn.collision is None:
        return dict(_EMPTY)
    fail = f"return {P}fail(w, q, p, qdot, {U}_NONFINITE_DATA);"
    return {
        "collision_work": (
            "\n    /* collision avoidance (codegen/collision.c.in): shape poses (12 each),"
            "\n     * twist Jacobians (6 x NV each), a clearance's lower bounds, sorted */"
            f"\n    double col_T[12 * {U}_NSHAPES];"
            f"\n    double col_J[6 * {U}_NV * {U}_NSHAPES];"
            f"\n    double col_lbd[{U}_NCLRPAIRS1];"
            f"\n    int col_order[{U}_NCLRPAIRS1];"
            "\n#ifdef ITASC_COLLISION_TIMING"
            "\n    double col_ns, col_exact;  /* benchmarks/bench_collision.py */"
            "\n#endif"),
        "collision_step": f"\n    if ({P}col_step(w, q, pp)) {fail}",
        "collision_phase_start": (
            f"\n        if ({P}col_shapes(w, q, pp) || {P}col_clearances(w, w->y0, 0))"
            f"\n            {fail}"),
        "collision_outputs": (
            f"\n    if ({P}col_shapes(w, q, pp) || {P}col_clearances(w, y, dy_dq))"
            f"\n        return {U}_NONFINITE_DATA;"),
    }


def function_table(syn: ctl.Synthesis, P: str) -> str:
    """The distance functions by index, for codegen/collision.c.in."""
    names = [f.name() for f in syn.collision.functions]
    return (f"static const {P}col_fn_t {P}col_fns[{len(names)}] = {{"
            + ", ".join(names) + "};")


def tables(syn: ctl.Synthesis, P: str, U: str, num, array) -> str:
    """``#define``s and static tables of the collision part (``num``, ``array``: the
    emitter's number and array formatters)."""
    cs = syn.collision
    cp = cs.problem
    ns, npairs = len(cp.kinds), len(cs.pairs)
    row_of = {}
    for r, ci in enumerate(syn.row_constraint):
        row_of.setdefault(ci, r)
    rows = [row_of[pr.row] if pr.row >= 0 else -1 for pr in cp.pairs]
    # col_rows writes these rows' weights as 1 (the data function leaves them out)
    assert all(syn.problem.constraints[pr.row].weight == 1.0 for pr in cp.pairs
               if pr.row >= 0)
    clr_pairs = [k for _, ks in cp.clearances for k in ks]
    starts = [0]
    for _, ks in cp.clearances:
        starts.append(starts[-1] + len(ks))
    longest = max((len(ks) for _, ks in cp.clearances), default=0)
    sizes = [list(sz[:3]) + [0.0] * (3 - len(sz[:3])) if k != "plane" else [0.0] * 3
             for k, sz in zip(cp.kinds, cp.sizes, strict=True)]
    inphase = []
    for ph in syn.phase_rows:
        active = {r for level in ph for r in level}
        inphase.append([int(r >= 0 and r in active) for r in rows])
    # competing features per pair (symbolic/competing.py): rows r + 1 .. r + F of its
    # avoidance row r; none for a pair that only a clearance reads
    nfeat = [feature_count(cp.kinds[pr.a], cp.kinds[pr.b]) if pr.row >= 0 else 0
             for pr in cp.pairs]
    maxf = max([f.size_out(2)[0] for f in cs.functions] + [1])
    out = [
        f"#define {U}_NSHAPES {ns}",
        f"#define {U}_COL_MAXF {maxf}",
        f"#define {U}_NPAIRS {npairs}",
        f"#define {U}_NCLR {len(cp.clearances)}",
        f"#define {U}_NCLRPAIRS1 {max(longest, 1)}",
        f"#define {U}_COL_RECOVERY {num(RECOVERY)}",
        f"static const int {P}col_kind[{ns}] = {array([_KIND[k] for k in cp.kinds])};",
        f"static const double {P}col_size[{ns}][3] = {{"
        + ", ".join("{" + ", ".join(num(v) for v in s) + "}" for s in sizes) + "};",
        f"static const double {P}col_bound[{ns}] = {array(cs.bound, num)};",
        f"static const int {P}col_moves[{ns}] = {array([int(m) for m in cp.moves])};",
        f"static const int {P}col_a[{npairs}] = {array([a for a, _, _ in cs.pairs])};",
        f"static const int {P}col_b[{npairs}] = {array([b for _, b, _ in cs.pairs])};",
        f"static const int {P}col_fn[{npairs}] = {array([f for _, _, f in cs.pairs])};",
        f"static const int {P}col_row[{npairs}] = {array(rows)};",
        f"static const int {P}col_nfeat[{npairs}] = {array(nfeat)};",
        f"static const double {P}col_margin[{npairs}] = "
        f"{array([pr.margin for pr in cp.pairs], num)};",
        f"static const double {P}col_act[{npairs}] = "
        f"{array([pr.activation for pr in cp.pairs], num)};",
        f"static const double {P}col_gain[{npairs}] = "
        f"{array([pr.gain for pr in cp.pairs], num)};",
        f"static const int {P}col_inphase[{len(inphase)}][{npairs}] = {{"
        + ", ".join(array(r) for r in inphase) + "};",
        f"static const int {P}clr_out[{max(len(cp.clearances), 1)}] = "
        f"{array([k for k, _ in cp.clearances] or [0])};",
        f"static const int {P}clr_start[{len(starts)}] = {array(starts)};",
        f"static const int {P}clr_pair[{max(len(clr_pairs), 1)}] = "
        f"{array(clr_pairs or [0])};",
    ]
    return "\n".join(out) + "\n"
