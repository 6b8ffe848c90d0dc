"""Cut a large CasADi SX function into stages that the C compiler builds apart (issue 19).

gcc spends most of a large controller's build on the QP data function, one straight-line
C function of thousands of operations (register allocation grows with it): 8,359
operations took about 1 s at -Og while everything else of the build compiled in about
0.5 s on the other core (the reference, before its index's gradient went reverse mode;
talos_com's 18,116 today). :func:`cut` splits such a function's algorithm (CasADi's own
instruction sequence, in its order) at one or more instructions:

* stage 0 takes the function's inputs and computes the first part of the sequence; its
  one output ``c1`` holds the values computed so far that later instructions read (the
  live work slots, and the function's outputs already reached);
* stage k takes the inputs and ``c1 ... ck`` and computes the next part, passing on
  ``c(k+1)``; the last stage writes the function's outputs.

Every operation is the one of the original sequence, on the same operands, so the stages
compute the very same numbers as the uncut function (bit for bit; nothing is computed
twice). What a cut costs at run time is a store and a load per carried value (a few
hundred for the reference, docs/benchmarks.md). The cuts are placed where the fewest
values are carried, with a fair share of the operations in every stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

__all__ = ["Staged", "stage_count", "cut", "MIN_SPLIT_OPS", "OPS_PER_STAGE"]

#: functions with fewer operations are not cut: the rest of the build (outputs at -O0,
#: entry points, link) takes about as long on the other core as such a function at -Og
#: (docs/benchmarks.md), so a cut would cost the step its carried values for nothing
MIN_SPLIT_OPS = 6000
#: a stage for about every this many operations, two at least and MAX_STAGES at most:
#: with two cores, more stages than two only add carried values
OPS_PER_STAGE = 8000
MAX_STAGES = 3
#: how far (a share of the operations) a cut may move from its balanced place to where
#: fewer values are live; with two stages, the smaller has at least BALANCE of them
_WINDOW = 0.06
BALANCE = 0.3

_NO_READ = (ca.OP_INPUT, ca.OP_CONST)


class NotSplittable(ValueError):
    """The function holds an instruction that :func:`cut` does not rebuild (a call)."""


@dataclass(frozen=True)
class Staged:
    """A function cut into stages: ``functions[k]`` takes the original inputs and
    ``c1 .. ck``; ``carried[k]`` is the length of ``c(k+1)``, the output of every stage
    but the last (which has the original outputs)."""

    original: ca.Function
    functions: tuple[ca.Function, ...]
    carried: tuple[int, ...]

    @property
    def n_in(self) -> int:
        return self.original.n_in()


def stage_count(f: ca.Function) -> int:
    """How many stages :func:`cut` should make of ``f`` (1: leave it whole)."""
    ops = f.n_instructions() - f.nnz_in() - f.nnz_out()
    if ops < MIN_SPLIT_OPS:
        return 1
    return max(2, min(MAX_STAGES, ops // OPS_PER_STAGE))


def _reads(op: int, i: list[int]) -> list[int]:
    if op == ca.OP_OUTPUT:
        return [i[0]]
    return [] if op in _NO_READ else list(i)


def _live_counts(ins: list[tuple[int, list[int], list[int]]]) -> list[int]:
    """live[k]: work slots written by an operation before instruction k and read at or
    after it (what a cut before k would carry, but for the outputs already reached)."""
    n = len(ins)
    diff = [0] * (n + 2)
    open_: dict[int, list[int]] = {}  # slot -> [written at, last read]
    spans = []
    for k, (op, i, o) in enumerate(ins):
        for s in _reads(op, i):
            if s in open_:
                open_[s][1] = k
        if op != ca.OP_OUTPUT:
            old = open_.pop(o[0], None)
            if old is not None:
                spans.append(old)
            if op not in _NO_READ:
                open_[o[0]] = [k, k]
    spans += open_.values()
    for a, b in spans:
        if b > a:
            diff[a + 1] += 1
            diff[b + 1] -= 1
    live, c = [], 0
    for k in range(n):
        c += diff[k]
        live.append(c)
    return live


def _profile(g: ca.Function):
    """g's instructions; for each k an estimate of what a cut before k carries (live
    computed slots and computed outputs reached) and the operations before k; and the
    number of operations."""
    ins = [(g.instruction_id(k), g.instruction_input(k), g.instruction_output(k))
           for k in range(g.n_instructions())]
    live = _live_counts(ins)
    cost, before, done, ops, computed = [], [], 0, 0, {}
    for (op, i, o), lv in zip(ins, live, strict=True):
        cost.append(lv + done)
        before.append(ops)
        if op == ca.OP_OUTPUT:
            done += computed.get(i[0], False)
        else:
            computed[o[0]] = op not in _NO_READ
            ops += op not in _NO_READ
    return ins, cost, before, ops


def _cuts(cost: list[int], before: list[int], total: int, stages: int) -> list[int]:
    """Instruction indices before which stages 1.. start, where the fewest values would
    be carried: two stages anywhere that leaves each at least BALANCE of the operations;
    more, each cut within _WINDOW of its equal share."""
    n = len(cost)
    cuts, lo = [], 1
    for s in range(1, stages):
        centre = next(k for k in range(n) if before[k] >= total * s / stages)
        if stages == 2:
            window = [k for k in range(1, n)
                      if BALANCE * total <= before[k] <= (1 - BALANCE) * total]
        else:
            w = int(_WINDOW * n)
            window = list(range(max(lo, centre - w), min(n - 1, centre + w) + 1))
        best = min(window or [centre], key=lambda k: (cost[k], abs(k - centre)))
        cuts.append(best)
        lo = best + 1
    return cuts


def cut(f: ca.Function, stages: int) -> Staged:
    """``f`` (an SX function) in ``stages`` stages; ``stages == 1``: ``f`` itself."""
    if stages <= 1:
        return Staged(f, (f,), ())
    if any(f.instruction_id(k) == ca.OP_CALL for k in range(f.n_instructions())):
        raise NotSplittable(f"{f.name()}: a function call in the algorithm")
    ins, cost, before, total = _profile(f)
    return _replay(f, ins, _cuts(cost, before, total, stages))


def _replay(f: ca.Function, ins, cuts: list[int]) -> Staged:
    """The stages of ``f`` cut before the instructions ``cuts``: its instructions executed
    on SX again, stage by stage, the values later stages read replaced by the carried
    symbols."""
    symbols = [ca.SX.sym(f.name_in(j), f.sparsity_in(j)) for j in range(f.n_in())]
    nonzeros = [s.nonzeros() for s in symbols]
    inputs = {e.element_hash() for nz in nonzeros for e in nz}
    work: dict[int, ca.SX] = {}
    outs: list[list] = [[None] * f.nnz_out(j) for j in range(f.n_out())]
    bounds = [0, *cuts, len(ins)]
    carried_syms: list[ca.SX] = []
    functions, carried = [], []
    for s in range(len(bounds) - 1):
        for k in range(bounds[s], bounds[s + 1]):
            op, i, o = ins[k]
            if op == ca.OP_INPUT:
                work[o[0]] = nonzeros[i[0]][i[1]]
            elif op == ca.OP_CONST:
                work[o[0]] = ca.SX(f.instruction_constant(k))
            elif op == ca.OP_OUTPUT:
                outs[o[0]][o[1]] = work[i[0]]
            elif len(i) == 1:
                work[o[0]] = ca.SX.unary(op, work[i[0]])
            else:
                work[o[0]] = ca.SX.binary(op, work[i[0]], work[i[1]])
        stage_in = symbols + carried_syms
        names_in = ([f.name_in(j) for j in range(f.n_in())]
                    + [f"c{j + 1}" for j in range(len(carried_syms))])
        fname = f"{f.name()}_part{s}"
        if s == len(bounds) - 2:
            res = [ca.SX(f.sparsity_out(j), ca.vertcat(*outs[j]) if outs[j] else ca.SX(0, 1))
                   for j in range(f.n_out())]
            functions.append(ca.Function(fname, stage_in, res, names_in,
                                         [f.name_out(j) for j in range(f.n_out())]))
            break
        # what later stages read: live slots and outputs reached, unless an input, a
        # constant or a value an earlier stage carried (those later stages have already)
        later = _live_after(ins, bounds[s + 1])
        have = inputs | {e.element_hash() for c in carried_syms for e in c.nonzeros()}
        values: dict[int, ca.SX] = {}
        reached = [v for row in outs for v in row if v is not None]
        for v in [work[slot] for slot in later] + reached:
            h = v.element_hash()
            if not v.is_constant() and h not in have:
                values.setdefault(h, v)
        c = ca.SX.sym(f"c{s + 1}", len(values))
        functions.append(ca.Function(fname, stage_in, [ca.vertcat(*values.values())],
                                     names_in, [f"c{s + 1}"]))
        carried.append(len(values))
        sym_of = {h: c[j] for j, h in enumerate(values)}
        for slot in later:
            work[slot] = sym_of.get(work[slot].element_hash(), work[slot])
        outs = [[None if v is None else sym_of.get(v.element_hash(), v) for v in row]
                for row in outs]
        carried_syms.append(c)
    return Staged(f, tuple(functions), tuple(carried))


def _live_after(ins, start: int) -> list[int]:
    """Work slots read at or after instruction ``start`` before being written again."""
    written, need, seen = set(), [], set()
    for op, i, o in ins[start:]:
        for s in _reads(op, i):
            if s not in written and s not in seen:
                need.append(s)
                seen.add(s)
        if op != ca.OP_OUTPUT:
            written.add(o[0])
    return need
