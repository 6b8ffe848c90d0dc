"""The QP data function in stages compiled apart (symbolic/split.py), and the C of
``<name>_data`` that runs them in turn.

A large data function is the longest object of a build (docs/benchmarks.md, "Compile");
cut in two, its halves compile on both cores, each beside the smaller parts (only from
split.MIN_SPLIT_OPS operations on: below, the rest of the build takes as long). The stages
are CasADi functions ``<name>_data_part<k>``; the first goes into the ``data`` part with
the hard bounds and the sensors, each other into a part ``data<k>`` of its own, the last
one with ``<name>_data``: the function the step calls, with CasADi's signature, which
passes every stage's carried values to the next ones through the first entries of the
work vector ``w``. ``<name>_data_work`` gives its work sizes (what CasADi's own
``_work`` function would). A function too small to gain from a cut stays whole.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from ..symbolic import split

__all__ = ["DataStages", "data_stages"]

_SIG = "(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem)"


@dataclass(frozen=True)
class _Sizes:
    """The work sizes of ``<name>_data`` over its stages, with CasADi's method names (so
    that the emitter's size computation takes it where it took the function)."""

    fname: str
    arg: int
    res: int
    iw: int
    w: int

    def name(self) -> str:
        return self.fname

    def sz_arg(self) -> int:
        return self.arg

    def sz_res(self) -> int:
        return self.res

    def sz_iw(self) -> int:
        return self.iw

    def sz_w(self) -> int:
        return self.w


@dataclass(frozen=True)
class DataStages:
    """``whole``: the data function when it is not cut (it then goes into the data part
    as before), else empty; ``first_body``: the C of stage 0 (for the data part; "" when
    not cut); ``sizes``: what stands for the data function in the work sizes; ``parts``:
    (part name, C text) of every later stage, the last with ``<name>_data``."""

    whole: tuple[ca.Function, ...]
    first_body: str
    sizes: object
    parts: tuple[tuple[str, str], ...]
    staged: split.Staged


def data_stages(data: ca.Function, prefix: str,
                body: Callable[[str, tuple[ca.Function, ...]], str]) -> DataStages:
    """The stages of ``data``; ``body(prefix, funcs)`` is CasADi's C of ``funcs`` with its
    internal symbols prefixed (emit._casadi_body), ``prefix`` the controller's
    (``<name>_``)."""
    try:
        staged = split.cut(data, split.stage_count(data))
    except split.NotSplittable:  # (CasADi function calls inside: none today)
        staged = split.cut(data, 1)
    funcs = staged.functions
    if len(funcs) == 1:
        return DataStages((data,), "", data, (), staged)
    carried = sum(staged.carried)
    sizes = _Sizes(data.name(), max(f.sz_arg() for f in funcs), max(f.sz_res() for f in funcs),
                   max(f.sz_iw() for f in funcs), carried + max(f.sz_w() for f in funcs))
    texts = [_unchecked(body(f"{prefix}cg{k}_", (f,)), data.n_in(), k < len(funcs) - 1)
             for k, f in enumerate(funcs)]
    texts[-1] += _wrapper(staged, sizes)
    parts = tuple((f"data{k}", t) for k, t in enumerate(texts[1:], start=1))
    return DataStages((), texts[0], sizes, parts, staged)


# CasADi's C reads an input as `arg[i] ? arg[i][k] : 0` and writes an output under
# `if (res[j]!=0)`: a null pointer skips it. The carried vectors are never null (the
# wrapper below sets them), so their checks go: they were most of what a cut cost a step
# (a test and a branch on each of a few hundred values). A CasADi that writes them
# differently leaves the text as it is: correct, only slower.
_CARRIED_IN = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_CARRIED_OUT = re.compile(r"if \(res\[0\]!=0\) (res\[0\]\[\d+\]=)")


def _unchecked(text: str, n_in: int, carries: bool) -> str:
    """A stage's C without the null checks of its carried input and output vectors."""
    text = _CARRIED_IN.sub(lambda m: (f"arg[{m[1]}][{m[2]}]" if int(m[1]) >= n_in
                                      else m[0]), text)
    return _CARRIED_OUT.sub(r"\1", text) if carries else text


def _wrapper(staged: split.Staged, sizes: _Sizes) -> str:
    """C of ``<name>_data`` and ``<name>_data_work`` over the stages."""
    f = staged.original
    name, n_in, n_out = f.name(), f.n_in(), f.n_out()
    funcs = staged.functions
    lines = [
        "\n/* ---- the QP data function, run in stages (backend/data_stages.py) ---- */\n",
        *(f"int {g.name()}{_SIG};\n" for g in funcs),
        f"\n/* {name}: the stages in turn; what each carries to the later ones is kept at"
        " the start of w */\n",
        f"int {name}{_SIG} {{\n",
        f"    const casadi_real *a[{sizes.arg}];\n",
        f"    casadi_real *r[{sizes.res}];\n",
        f"    casadi_real *ws = w + {sum(staged.carried)};\n",
        "    int i;\n",
        f"    for (i = 0; i < {n_in}; ++i) a[i] = arg[i];\n",
    ]
    at = 0
    for k, g in enumerate(funcs[:-1]):
        lines += [f"    r[0] = w + {at};\n",
                  f"    if ({g.name()}(a, r, iw, ws, mem)) return 1;\n",
                  f"    a[{n_in + k}] = w + {at};\n"]
        at += staged.carried[k]
    lines += [f"    for (i = 0; i < {n_out}; ++i) r[i] = res[i];\n",
              f"    return {funcs[-1].name()}(a, r, iw, ws, mem);\n", "}\n\n",
              f"int {name}_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, "
              "casadi_int *sz_w) {\n",
              f"    if (sz_arg) *sz_arg = {sizes.arg};\n",
              f"    if (sz_res) *sz_res = {sizes.res};\n",
              f"    if (sz_iw) *sz_iw = {sizes.iw};\n",
              f"    if (sz_w) *sz_w = {sizes.w};\n",
              "    return 0;\n}\n"]
    return "".join(lines)
