"""The two paths of ``Controller.step`` (issue 19, the binding): the extension
(codegen/pyext.c, backend/pyext.py) and ctypes (runtime.py, the fallback) give the same
results bit for bit and raise the same errors, over streams of random inputs of every
form ``step`` accepts or refuses; the fallback is silent when the extension cannot be
built (no Python.h, no compiler) or is turned off (``ITASC_NO_PYEXT``); the extension is
compiled once into the build cache; the caller's arrays are never written.

The oracle for the extension is the ctypes path, a separate implementation of the same
step (runtime.py's own code, unchanged in what it computes), on a second controller loaded
from the same build and fed the same calls."""

from __future__ import annotations

import gc
import inspect
import math
import weakref
from pathlib import Path

import numpy as np
import pytest

from itasc_dsl import runtime
from itasc_dsl.backend import pyext
from itasc_dsl.pipeline import Pipeline

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "benchmarks" / "models" / "lwr_arm.xml"
# NP = 7 (the target's pose), NY = 8, two phases (the phase changes at 20 ms)
SPEC = f"""task bind_probe
robot lwr from "{MODEL}" {{
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    initial arm = [0, 0.5, 0, -1.5, 0, 1.0, 0]
}}
object target param at [-0.1, -0.15, 0.98] m quat [1, 0, 0, 0]
frame goal on target
frame tool on lwr site flange
chain reach: cartesian goal -> tool (x, y, z, roll, pitch, yaw)
constraint to_goal: reach.(x, y, z) -> 0 m gain 1 1/s
constraint bend: q.arm_j4 -> -1.2 rad gain 2 1/s priority 2
constraint hold: q.arm_j2 in [0.3, 0.6] rad gain 1 1/s priority 2
phase first {{
    activate to_goal, bend, hold
    next second when elapsed > 0.02 s
}}
phase second {{
    activate bend
}}
limits {{
    gain 10 1/s
}}
"""


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("binding")
    spec = tmp / "bind_probe.itasc"
    spec.write_text(SPEC)
    Pipeline().compile_file(spec, tmp / "out")
    return tmp / "out"


def _load(built: Path, monkeypatch, fast: bool) -> runtime.Controller:
    with monkeypatch.context() as m:
        m.setenv(pyext.ENV_DISABLE, "0" if fast else "1")
        ctl = runtime.load_controller(built)
    if fast and ctl._stepper is None:
        pytest.skip(f"the extension cannot be built here: {pyext.unavailable_reason()}")
    assert (ctl._stepper is None) == (not fast)
    return ctl


@pytest.fixture
def pair(built, monkeypatch) -> tuple[runtime.Controller, runtime.Controller]:
    """(the extension's controller, the ctypes one), from the same build."""
    return _load(built, monkeypatch, True), _load(built, monkeypatch, False)


def _q0(ctl) -> np.ndarray:
    return np.array(ctl.manifest["extra"]["initial_configuration"], float)


def _p0(ctl) -> np.ndarray:
    return np.array(ctl.manifest["parameter_defaults"], float)


def _outcome(ctl, *args, **kwargs):
    """What a call returns or raises: (result, None) or (None, (type, message))."""
    try:
        return ctl.step(*args, **kwargs), None
    except Exception as e:  # noqa: BLE001 - the error itself is what is compared
        return None, (type(e), str(e))


def _same(a, b) -> None:
    """Two outcomes are the same: the same error, or results equal bit for bit with the
    same types, shapes, dtypes and flags (new arrays that own their data)."""
    (ra, ea), (rb, eb) = a, b
    assert ea == eb
    if ea is not None:
        return
    assert type(ra) is type(rb) is runtime.StepResult
    assert ra.status == rb.status and ra.phase == rb.phase
    assert type(ra.status) is type(rb.status) is int
    assert type(ra.phase) is type(rb.phase) is int
    for x, y in ((ra.qdot, rb.qdot), (ra.y, rb.y)):
        assert type(x) is type(y) is np.ndarray
        assert x.dtype == y.dtype == np.float64 and x.shape == y.shape
        assert x.tobytes() == y.tobytes()
        assert x.flags.owndata and x.flags.writeable and x.flags.c_contiguous
        assert y.flags.owndata and y.flags.writeable and y.flags.c_contiguous


def _forms(rng, v: np.ndarray) -> list:
    """The same vector in the forms step accepts, converts or refuses."""
    ro = v.copy()
    ro.flags.writeable = False
    wide = np.zeros(2 * v.size)
    wide[::2] = v
    with np.errstate(invalid="ignore", over="ignore"):  # NaN and 1e300 cast to int, float32
        return [v.copy(), v.tolist(), tuple(v.tolist()), ro, wide[::2], v[::-1].copy()[::-1],
                v.astype(np.float32), np.round(v).astype(int), v.reshape(-1, 1), v[None, :],
                v.astype(">f8"), [np.float64(x) for x in v], list(map(str, v)), v[:-1],
                np.r_[v, 0.0], v.astype(complex), None, "abc", 0.5, [True] * v.size,
                v.tolist()[:-1] + [1], np.zeros((2, v.size))]


def test_both_paths_agree_on_random_streams(pair):
    """1,200 steps of random inputs in every form, fed to both controllers: the same
    results (bit for bit) or the same errors at every step, and the controllers' states
    stay in step (the phase change, clocks, rejected input and time going backwards)."""
    fast, slow = pair
    rng = np.random.default_rng(19)
    q0, p0 = _q0(fast), _p0(fast)
    nq = fast.nq
    seen, errors, t = set(), 0, 0.0
    earlier = []  # results kept: later steps must not change them
    for i in range(1200):
        q = q0 + rng.normal(0, 0.3, nq)
        p = p0 + rng.normal(0, 0.02, fast.np)
        kind = rng.integers(12)
        if kind == 0:
            q[rng.integers(nq)] = rng.choice([np.nan, np.inf, -np.inf, 1e300])
        elif kind == 1:
            p[rng.integers(fast.np)] = rng.choice([np.nan, np.inf, 1e300])
        elif kind == 2:
            p[3:7] = 0.0
        qf, pf = _forms(rng, q), _forms(rng, p)
        qx = qf[0] if kind < 6 else qf[rng.integers(len(qf))]
        px = pf[0] if kind < 6 else [None, *pf][rng.integers(len(pf) + 1)]
        t_next = t + float(rng.uniform(0, 0.004))
        tx = rng.choice(np.array([t_next, t - 0.5, np.nan, 1e300, t_next], dtype=object))
        if kind == 7:
            with np.errstate(over="ignore"):
                tx = [int(t_next) + 1, np.float64(t_next), np.float32(t_next), str(t_next),
                      None, True, 2**70][rng.integers(7)]
        args = (qx, tx) if px is None and rng.integers(2) else (qx, tx, px)
        before = [np.array(a, copy=True) if isinstance(a, np.ndarray) else None for a in args]
        a, b = _outcome(fast, *args), _outcome(slow, *args)
        _same(a, b)
        for x, keep in zip(args, before, strict=True):
            if keep is not None:
                assert x.tobytes() == keep.tobytes()
        if a[1] is not None:
            errors += 1
        else:
            seen.add(a[0].status)
            if i % 50 == 0:
                earlier.append((a[0], a[0].qdot.copy(), a[0].y.copy()))
            if (isinstance(tx, (float, int)) and not isinstance(tx, bool)
                    and math.isfinite(float(tx)) and tx > t):
                t = float(tx)
        assert fast.phase == slow.phase
    for r, qd, y in earlier:
        assert r.qdot.tobytes() == qd.tobytes() and r.y.tobytes() == y.tobytes()
    assert {"ok", "rejected_input", "time_backwards"} <= {fast.status_names[s] for s in seen}
    assert errors > 30 and fast.phase == 1


def test_keywords_and_argument_errors_are_the_same(pair):
    fast, slow = pair
    q, p = _q0(fast), _p0(fast)
    calls = [((), {"q": q, "t": 0.01}), ((q,), {"t": 0.02, "p": p}),
             ((), {"q": q, "t": 0.03, "p": None}), ((q, 0.04), {"p": p}),
             ((q,), {}), ((), {}), ((q, 0.05, p, 1), {}), ((q, 0.06), {"r": 1}),
             ((q, 0.07), {"q": q}), ((q, 0.08, p), {"p": p}), ((q, 0.09), {"t": 1.0}),
             ((q, "0.1"), {}), ((q, b"1"), {}), ((q, 0.11, "p"), {}), ((q, 0.12, 7), {}),
             ((q, 0.13, [0.0] * 6), {}), ((q, 0.14, np.zeros(7, complex)), {})]
    for args, kwargs in calls:
        _same(_outcome(fast, *args, **kwargs), _outcome(slow, *args, **kwargs))
    def params(f):
        return [(x.name, x.kind, x.default) for x in inspect.signature(f).parameters.values()]

    assert params(fast.step) == params(slow.step) == [
        ("q", inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.empty),
        ("t", inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.empty),
        ("p", inspect.Parameter.POSITIONAL_OR_KEYWORD, None)]


def test_the_fallback_is_ctypes_and_silent(built, monkeypatch):
    """ITASC_NO_PYEXT=1, a Python without its headers, a compiler that fails: the
    controller loads and steps through ctypes without a word."""
    monkeypatch.setenv(pyext.ENV_DISABLE, "1")
    assert pyext.stepper_module() is None
    assert pyext.ENV_DISABLE in pyext.unavailable_reason()
    monkeypatch.delenv(pyext.ENV_DISABLE)
    pyext._load.cache_clear()
    try:
        with monkeypatch.context() as m:
            m.setattr(pyext.sysconfig, "get_paths", lambda: {"include": str(built)})
            assert pyext.stepper_module() is None
            assert "Python.h" in pyext.unavailable_reason()
            ctl = runtime.load_controller(built)
            assert ctl._stepper is None and "step" not in vars(ctl)
            assert ctl.step(_q0(ctl), 0.0).status in (0, 1)
        pyext._load.cache_clear()
        with monkeypatch.context() as m:
            m.setenv("ITASC_NO_CACHE", "1")
            m.setenv("CC", "false")  # a compiler that fails every compile
            assert pyext.stepper_module() is None
            assert "failed" in pyext.unavailable_reason()
            assert runtime.load_controller(built)._stepper is None
    finally:
        pyext._load.cache_clear()


def test_compiled_once_into_the_cache(built, monkeypatch):
    """A second process (here: the loader's memo cleared) takes the extension from the
    build cache's object store without running the compiler."""
    if pyext.stepper_module() is None:
        pytest.skip(pyext.unavailable_reason())
    pyext._load.cache_clear()
    try:
        def no_compiler(*a, **k):
            raise AssertionError("the extension was compiled again")

        monkeypatch.setattr(pyext, "compile_extension", no_compiler)
        assert pyext.stepper_module() is not None
        assert runtime.load_controller(built)._stepper is not None
    finally:
        pyext._load.cache_clear()


def test_a_subclass_keeps_its_own_step(built):
    class Logged(runtime.Controller):
        def step(self, q, t, p=None):
            self.calls = getattr(self, "calls", 0) + 1
            return super().step(q, t, p)

    ctl = Logged(built)
    assert ctl._stepper is None
    ctl.step(_q0(ctl), 0.0)
    assert ctl.calls == 1


def test_a_controller_with_the_extension_is_collected(built):
    """The Stepper and the controller refer to each other (the fallback is the bound
    ctypes step): the garbage collector frees both."""
    ctl = runtime.load_controller(built)
    ctl.step(_q0(ctl), 0.0)
    ref = weakref.ref(ctl)
    del ctl
    gc.collect()
    assert ref() is None


def test_integrate_of_arrays_is_that_of_any_other_form(built):
    """integrate's shortcut for float64 arrays (the loops' case) gives the bits of the
    general path (lists, converted and checked by _vec), returns a new array and leaves
    its arguments alone."""
    ctl = runtime.load_controller(built)
    rng = np.random.default_rng(7)
    for _ in range(200):
        q, qdot = rng.normal(0, 2, ctl.nq), rng.normal(0, 5, ctl.nv)
        q[rng.integers(ctl.nq)] = rng.choice([np.nan, np.inf, 1e300, 0.0])
        h = float(rng.choice([0.0, 1e-3, -2.5, 1e300]))
        keep = q.tobytes(), qdot.tobytes()
        with np.errstate(over="ignore", invalid="ignore"):
            fast = ctl.integrate(q, qdot, h)
            general = ctl.integrate(q.tolist(), qdot.tolist(), h)
        assert fast.tobytes() == general.tobytes() and fast is not q
        assert (q.tobytes(), qdot.tobytes()) == keep


@pytest.mark.slow  # two compiles of the extension (about 1 s)
def test_a_damaged_cache_entry_is_compiled_again(built, monkeypatch, tmp_path):
    """An object-store entry that does not load (truncated, say) is replaced, not a
    reason to fall back for good."""
    monkeypatch.setenv("ITASC_CACHE_DIR", str(tmp_path / "cache"))
    pyext._load.cache_clear()
    try:
        if pyext.stepper_module() is None:
            pytest.skip(pyext.unavailable_reason())
        entries = list((tmp_path / "cache" / "objects").iterdir())
        assert len(entries) == 1
        entries[0].write_bytes(b"not an ELF file")
        pyext._load.cache_clear()
        assert pyext.stepper_module() is not None
        assert entries[0].read_bytes()[:4] == b"\x7fELF"
    finally:
        pyext._load.cache_clear()
