"""The data function's compile time (issue 19): a configuration index's gradient in reverse
mode (symbolic/indices.output_jacobian) against forward mode and finite differences; and
a large data function cut into stages compiled apart (symbolic/split.py,
backend/data_stages.py): the stages compute bit for bit what the uncut function does, on
random graphs and on the reference's data function, and the library's ``<name>_data``
(the stages in C) agrees with CasADi's."""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from itasc_dsl.backend import emit
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.symbolic import split
from itasc_dsl.symbolic.indices import output_jacobian

ROOT = Path(__file__).resolve().parent.parent


def _random_function(seed: int, n_ops: int) -> ca.Function:
    """An SX function of three inputs (one sparse output, one an input copied, one a
    constant) built from random unary and binary operations on earlier values, so that
    many values stay live across any cut."""
    rng = np.random.default_rng(seed)
    x, y, z = ca.SX.sym("x", 6), ca.SX.sym("y", 3), ca.SX.sym("z")
    pool = [x[i] for i in range(6)] + [y[i] for i in range(3)] + [z]
    unary = (ca.sin, ca.cos, ca.tanh, lambda a: ca.sqrt(a * a + 1), ca.fabs, lambda a: -a)
    binary = (lambda a, b: a + b, lambda a, b: a * b, lambda a, b: a - b,
              lambda a, b: a / (b * b + 1), ca.fmin, ca.fmax,
              lambda a, b: ca.if_else(a > b, a, 2.5 * b), ca.atan2)
    for _ in range(n_ops):
        recent = pool[-40:] if rng.random() < 0.8 else pool
        a = recent[rng.integers(len(recent))]
        if rng.random() < 0.3:
            pool.append(unary[rng.integers(len(unary))](a))
        else:
            b = pool[rng.integers(len(pool))]
            pool.append(binary[rng.integers(len(binary))](a, b))
    picks = rng.choice(len(pool) - 10, size=40, replace=False) + 10
    dense = ca.vertcat(*[pool[k] for k in picks[:30]])
    sparse = ca.SX(ca.Sparsity.lower(4))
    for m, k in enumerate(picks[30:40]):
        sparse[sparse.sparsity().row()[m], sparse.sparsity().get_col()[m]] = pool[k]
    return ca.Function("rnd", [x, y, z], [dense, sparse, ca.vertcat(y[1], 3.0)],
                       ["x", "y", "z"], ["a", "b", "c"])


def _chain(staged: split.Staged, args: list) -> list[np.ndarray]:
    """The stages evaluated in turn, as ``<name>_data`` runs them in C."""
    carried: list = []
    for f in staged.functions:
        out = f.call(args + carried)
        if f is not staged.functions[-1]:
            carried.append(out[0])
    return [np.array(o) for o in out]


def _operations(f: ca.Function) -> int:
    """Instructions of f that compute (not an input, an output or a constant)."""
    io = (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST)
    return sum(f.instruction_id(k) not in io for k in range(f.n_instructions()))


@pytest.mark.parametrize("stages", [2, 3, 4])
def test_stages_compute_the_same_bits_on_random_graphs(stages):
    f = _random_function(stages, 1500)
    staged = split.cut(f, stages)
    assert len(staged.functions) == stages and len(staged.carried) == stages - 1
    assert all(c > 0 for c in staged.carried)
    rng = np.random.default_rng(7)
    for _ in range(20):
        args = [rng.standard_normal(6) * 3, rng.standard_normal(3), rng.standard_normal()]
        want = [np.array(o) for o in f.call(args)]
        got = _chain(staged, args)
        for w, g in zip(want, got, strict=True):
            assert w.shape == g.shape
            assert np.array_equal(w, g, equal_nan=True)  # bit for bit, not to a tolerance
    # nothing computed twice: every operation of f is in exactly one stage (the stages
    # add only the carried values' inputs and outputs)
    assert sum(_operations(g) for g in staged.functions) == _operations(f)


def test_small_functions_stay_whole():
    f = _random_function(0, 300)
    assert split.stage_count(f) == 1
    staged = split.cut(f, 1)
    assert staged.functions == (f,) and staged.carried == ()


@pytest.fixture(scope="module")
def reference():
    pipe = Pipeline(cache=False)
    return pipe.synthesize(pipe.lower(pipe.check_file(ROOT / "specs" / "pinch_grasp.itasc")
                                      .program))


@pytest.fixture
def cut_small(monkeypatch):
    """The reference's data function (4,630 operations since the index's gradient is
    taken in reverse mode) is below the size that is cut: cut it anyway."""
    monkeypatch.setattr(split, "MIN_SPLIT_OPS", 1000)


def test_index_gradient_in_reverse_mode():
    """output_jacobian against CasADi's jacobian of the whole column (forward mode, what
    lowering used before) and central differences, at random configurations."""
    pipe = Pipeline(cache=False)
    checked = pipe.check_file(ROOT / "specs" / "pinch_grasp.itasc")
    pr = pipe.lower(checked.program)
    q, y = pr.q, pr.y
    k = [o.kind for o in checked.program.outputs].index("index")
    ours = ca.Function("ours", [q, pr.p], [output_jacobian(y, q, checked.program.outputs)])
    forward = ca.Function("forward", [q, pr.p], [ca.jacobian(y, q)])
    value = ca.Function("value", [q, pr.p], [y[k]])
    rng = np.random.default_rng(5)
    p0 = np.array(pr.param_defaults)
    for _ in range(3):
        q0 = rng.uniform(-1.0, 1.0, q.numel())
        a, b = np.array(ours(q0, p0)), np.array(forward(q0, p0))
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max())
        fd = [(float(value(q0 + 1e-6 * e, p0)) - float(value(q0 - 1e-6 * e, p0))) / 2e-6
              for e in np.eye(q.numel())]
        assert np.allclose(a[k], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    assert ours.n_instructions() < 0.6 * forward.n_instructions()


def test_reference_data_function_in_two_stages(reference):
    data = reference.data
    assert split.stage_count(data) == 1  # 4,630 operations: not cut by default
    staged = split.cut(data, 2)
    # the carried values cost the step a store and a load each (docs/benchmarks.md)
    assert 0 < staged.carried[0] <= 300
    sizes = [g.n_instructions() for g in staged.functions]
    assert min(sizes) >= 0.25 * sum(sizes)  # both cores get a fair share
    rng = np.random.default_rng(3)
    for _ in range(5):
        args = [rng.uniform(-1, 1, data.nnz_in(k)) for k in range(data.n_in())]
        want = [np.array(o) for o in data.call(args)]
        for w, g in zip(want, _chain(staged, args), strict=True):
            assert np.array_equal(w, g, equal_nan=True)


def test_reference_parts_name_the_stages(reference, cut_small):
    src = emit.emit(reference)
    names = [p.name for p in src.parts]
    assert names == ["data", "data1", "outputs", "kernel", "entry", "values"]
    data1 = next(p for p in src.parts if p.name == "data1").text
    assert "int pinch_grasp_data(const casadi_real **arg" in data1
    # the carried vector is read and written without CasADi's null checks
    assert "arg[4]? arg[4]" not in data1 and "arg[4][" in data1
    data0 = next(p for p in src.parts if p.name == "data").text
    first = data0[:data0.index("#undef casadi_f0")]  # stage 0's body, before the bounds'
    assert "#define CASADI_PREFIX(ID) pinch_grasp_cg0_" in first
    assert "if (res[0]!=0) res[0][" not in first and "res[0][0]=" in first
    # one translation unit for users: the same functions, once each
    definition = ("int pinch_grasp_data(const casadi_real **arg, casadi_real **res, "
                  "casadi_int *iw, casadi_real *w, int mem) {")
    assert src.c_source.count(definition) == 1
    assert emit.emit(reference).parts == src.parts  # deterministic


@pytest.mark.slow
def test_library_data_function_agrees_with_casadi(reference, cut_small, tmp_path):
    """The built library's ``pinch_grasp_data`` (two stages and the wrapper, compiled
    apart at -Og) against CasADi's own evaluation of the uncut function."""
    res = Pipeline().build(emit.emit(reference), tmp_path)
    assert "data1" in res.parts
    lib = ctypes.CDLL(str(res.library))
    cint, dbl = ctypes.c_longlong, ctypes.c_double
    sz = [cint() for _ in range(4)]
    lib.pinch_grasp_data_work(*[ctypes.byref(v) for v in sz])
    data = reference.data
    iw = (cint * max(sz[2].value, 1))()
    w = (dbl * sz[3].value)()
    rng = np.random.default_rng(11)
    for _ in range(5):
        args = [rng.uniform(-1, 1, data.nnz_in(k)) for k in range(data.n_in())]
        want = [np.array(o).ravel(order="F") for o in data.call(args)]
        bufs = [(dbl * len(a))(*a) for a in args]
        outs = [(dbl * data.nnz_out(k))() for k in range(data.n_out())]
        arg = (ctypes.POINTER(dbl) * sz[0].value)(*[ctypes.cast(b, ctypes.POINTER(dbl))
                                                    for b in bufs])
        out = (ctypes.POINTER(dbl) * sz[1].value)(*[ctypes.cast(b, ctypes.POINTER(dbl))
                                                    for b in outs])
        assert lib.pinch_grasp_data(arg, out, iw, w, 0) == 0
        for k in range(data.n_out()):
            got = np.array(outs[k][:])
            assert np.allclose(got, want[k], rtol=1e-12, atol=1e-12, equal_nan=True), k
