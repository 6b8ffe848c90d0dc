"""Load a built controller (``lib<name>.so`` + ``<name>.yaml``) and step it from Python.

    ctl = load_controller(DIR)
    r = ctl.step(q, t, p=None)     # StepResult(qdot (NV), y (NY), status, phase)
    y, dy_dq = ctl.outputs(q, t)   # dy_dq: (NY, NQ)
    run = ctl.rollout(q0, steps=10000, h=1e-3)   # the kinematic loop inside the library
    status = ctl.measure("camera", t, z, q=None)   # a sensor reading (docs/uncertainty.md)
    x, P = ctl.estimate()          # the estimate the last step used (NX,), (NX, NX)

``step`` is one call of ``<name>_step``: the inputs are copied into buffers allocated once
and the pointers to them are computed once. It goes through a small CPython extension
(codegen/pyext.c, compiled once into the build cache by backend/pyext.py) that does this in
C, so that a step costs the C step and a few tenths of a microsecond; without the
extension (no Python.h, no C compiler, ``ITASC_NO_PYEXT=1``) through ctypes, with the same
results and errors and about 1.5 microseconds more (docs/benchmarks.md, "The binding").
``rollout`` runs a whole kinematic loop in one call.
    q = ctl.integrate(q, r.qdot, h)  # q after moving with qdot for h seconds

q has NQ entries (``manifest["joints"]``), qdot NV (``manifest["velocities"]``): they
differ for a floating or mobile base (a quaternion in q, an angular velocity in qdot), a
ball joint or locked joints (read, never moved); ``integrate`` is the one correct way to
move q with qdot for all of them.
"""

from __future__ import annotations

import ctypes
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from .backend import abi, pyext
from .backend.install import folder_lock
from .errors import ControllerLoadError, UsageError


class RuntimeLoadError(ControllerLoadError):
    """The directory does not hold a loadable controller (manifest or library missing)."""


class StepResult(NamedTuple):
    """What one step returns (its arrays are the caller's: later steps do not change them)."""

    qdot: np.ndarray  # (NV,) joint velocities, always finite
    y: np.ndarray  # (NY,) outputs at q (not updated on rejected input)
    status: int  # status code, see Controller.status_names / the manifest
    phase: int  # phase index after the step (a transition takes effect next step)

    @property
    def ok(self) -> bool:
        """The cascade solved the step (OK, RELAXED, or DONE: solved and finished)."""
        return self.status in (0, 1, abi.status_value("DONE"))

    @property
    def done(self) -> bool:
        """The task is finished: a phase's `finish when` has held (status DONE)."""
        return self.status == abi.status_value("DONE")


@dataclass(frozen=True)
class Rollout:
    """A kinematic loop run by ``Controller.rollout``: step k at ``t0 + k h`` from ``q[k]``,
    then ``q[k + 1] = integrate(q[k], qdot[k], h)``; it ends early at the first step that
    returns DONE. Arrays not asked for are None; the others have ``steps`` rows."""

    q: np.ndarray | None  # (steps, NQ) q at each step, before its update
    qdot: np.ndarray | None  # (steps, NV)
    y: np.ndarray | None  # (steps, NY)
    status: np.ndarray | None  # (steps,) status codes
    q_final: np.ndarray  # (NQ,) q after the last step's update (a DONE step's: its q)
    last_status: int  # the last step's status (0 for no step)
    steps: int = 0  # how many steps ran: those asked for, or up to the first DONE one

    @property
    def done(self) -> bool:
        """The loop ended because the task is finished (its last step returned DONE)."""
        return self.last_status == abi.status_value("DONE")


_DP = ctypes.POINTER(ctypes.c_double)
_new_tuple = tuple.__new__
_F64 = np.dtype(np.float64)  # numpy's own float64 dtype (native byte order)
_VP = ctypes.c_void_p
_RECORDS = ("q", "qdot", "y", "status")
#: the manifest's `parameter_checks` options, as parameter_fault says them
_OPTION_WORDS = {"gain": "gain", "weight": "weight", "speed": "speed cap"}


def _vec(x, n: int, what: str) -> np.ndarray:
    """``x`` as a contiguous float64 vector of ``n`` entries; UsageError otherwise."""
    if np.iscomplexobj(x):
        raise UsageError(f"{what} must be real numbers, got complex ones")
    try:
        a = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError):
        raise UsageError(f"{what} must be {n} numbers, got {type(x).__name__}") from None
    if a.size != n:
        raise UsageError(f"{what} must have {n} entries, got {a.size}")
    return a


def _convert_into(buf: np.ndarray, x, n: int, what: str) -> None:
    """``x`` (n numbers in any form numpy casts to float64 same_kind, else what _vec
    accepts) into ``buf`` (n entries, or 1 when n is 0); UsageError otherwise."""
    try:
        if len(x) != n or not n:
            raise ValueError
        np.copyto(buf, x, casting="same_kind")
    except (TypeError, ValueError):
        buf[:n] = _vec(x, n, what)


def _index(value, count: int, what: str, first: int = 0) -> int:
    """``value`` as an index in first..first+count-1; UsageError otherwise (ctypes would
    truncate a large int silently)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise UsageError(f"{what} must be an integer, got {value!r}")
    if not first <= int(value) < first + count:
        raise UsageError(f"{what} must be in {first}..{first + count - 1}, got {value}")
    return int(value)


def _header_build_id(path: Path, name: str) -> str | None:
    """``<NAME>_BUILD_ID`` of the header at ``path`` ("" if it has none), None if there is
    no header. Read up to 4 MB: a generated header is a few kilobytes."""
    try:
        with open(path, "rb") as f:
            text = f.read(4_000_000).decode("utf-8", "replace")
    except FileNotFoundError:
        return None
    except OSError as e:
        raise RuntimeLoadError(f"cannot read {path}: {e.strerror or e}") from None
    m = re.search(rf'^#define {re.escape(name.upper())}_BUILD_ID "([^"\n]*)"', text, re.M)
    return m.group(1) if m else ""


class Controller:
    """A generated controller loaded with ctypes; owns one workspace."""

    def __init__(self, directory, name: str | None = None):
        directory = Path(directory)
        manifests = sorted(directory.glob("*.yaml")) if name is None else [
            directory / f"{name}.yaml"]
        if not manifests or not manifests[0].is_file():
            raise RuntimeLoadError(f"no controller manifest (<name>.yaml) in {directory}")
        if len(manifests) > 1:
            raise RuntimeLoadError(
                f"several manifests in {directory}: {[m.name for m in manifests]}; pass name=")
        # the manifest and the library are read under the folder's shared lock: a build
        # moving its files in (backend/install.py) is not seen halfway
        with folder_lock(directory, shared=True):
            with open(manifests[0], encoding="utf-8") as f:
                self.manifest: dict = yaml.safe_load(f)
            if not isinstance(self.manifest, dict) or "name" not in self.manifest:
                raise RuntimeLoadError(f"{manifests[0]} is not a controller manifest")
            self.name: str = self.manifest["name"]
            self.directory: Path = directory  # where the manifest, sources and library are
            lib = directory / f"lib{self.name}.so"
            if not lib.is_file():
                raise RuntimeLoadError(f"library {lib} not found (build it first)")
            try:
                self._lib = ctypes.CDLL(str(lib.resolve()))
            except OSError as e:
                raise RuntimeLoadError(f"cannot load {lib}: {e}") from None
            self._header_id = _header_build_id(directory / f"{self.name}.h", self.name)
        self.nq, self.np, self.ny = (int(self.manifest[k]) for k in ("NQ", "NP", "NY"))
        self.nv = int(self.manifest.get("NV", self.nq))
        self.joint_names = list(self.manifest["joints"])
        #: qdot's entries (NV): the joint names unless NV != NQ (docs/abi.md)
        self.velocity_names = list(self.manifest.get("velocities") or self.joint_names)
        self._blocks = [dict(b) for b in self.manifest.get("configuration") or []]
        self.output_names = list(self.manifest["outputs"])
        self.status_names = {v["value"]: k for k, v in self.manifest["status_codes"].items()}
        est = self.manifest.get("estimator") or {}
        #: the estimator's state (``glass.x``, ``glass.vx``, ...) and sensors, in order
        self.state_names: list[str] = list(est.get("state", []))
        self.sensors: list[dict] = list(est.get("sensors", []))
        self._bind()
        _refuse_other_builds(self)
        size = int(self._work_size())
        # an array of doubles: the workspace must be aligned for double
        self._work = (ctypes.c_double * ((size + 7) // 8))()
        self._w = ctypes.addressof(self._work)
        # the step's buffers, allocated once, and their addresses as plain ints (what
        # ctypes converts fastest)
        self._qbuf = np.zeros(self.nq)
        self._pbuf = np.zeros(max(self.np, 1))
        self._qdot = np.zeros(self.nv)
        self._y = np.zeros(max(self.ny, 1))
        self._pq, self._pp, self._pqdot, self._py = (
            v.ctypes.data for v in (self._qbuf, self._pbuf, self._qdot, self._y))
        self._yv = self._y[: self.ny]
        # the inputs' buffers as memoryviews: assigning a float64 array to one is a copy of
        # its bytes, several times faster than np.copyto for a handful of numbers
        self._qmv = memoryview(self._qbuf)
        self._pmv = memoryview(self._pbuf[: self.np]) if self.np else None
        self._fast_step = getattr(self._lib, f"{self.name}_step")
        self._fast_step.restype = ctypes.c_int
        self._fast_step.argtypes = [_VP, ctypes.c_double, _VP, _VP, _VP, _VP]
        self._phase_field = self._phase_in_work()
        self.reset()
        #: the fast path's Stepper (codegen/pyext.c), None when stepping through ctypes
        self._stepper = attach_stepper(self)

    def _phase_in_work(self):
        """The work buffer's phase field as a ctypes int over the buffer (codegen/
        controller_state.c.in keeps `phase` right after the magic number), or None if the
        library disagrees: reading it costs a tenth of a ctypes call."""
        field = ctypes.c_int.from_buffer(self._work, ctypes.sizeof(ctypes.c_int))
        for phase in (len(self.manifest["phases"]) - 1, 0):
            self._init(self._work)
            if phase and self._set_phase(self._work, phase, 0.0) != 0:
                return None
            if field.value != int(self._phase(self._work)) or field.value != phase:
                return None
        return field

    def _bind(self) -> None:
        """One ctypes function per entry point of the ABI table (``self._<suffix>``)."""
        version = int(self.manifest.get("abi_version", 1))
        for e in abi.ENTRY_POINTS:
            if e.since > version:
                continue
            try:
                fn = getattr(self._lib, f"{self.name}_{e.suffix}")
            except AttributeError:
                raise RuntimeLoadError(
                    f"library of `{self.name}` in {self.directory} has no "
                    f"`{self.name}_{e.suffix}`: it was not built for this manifest "
                    "(recompile with `itascc compile`)") from None
            fn.restype = abi.ctypes_type(e.returns)
            fn.argtypes = [abi.ctypes_type(c_type) for c_type, _ in e.params]
            setattr(self, f"_{e.suffix}", fn)

    def set_phase(self, phase: int | str, t: float = 0.0) -> None:
        """Enter a phase (index or name) as if its transition fired at time ``t``."""
        names = [ph["name"] for ph in self.manifest["phases"]]
        if isinstance(phase, str):
            if phase not in names:
                raise UsageError(f"no phase {phase!r}; phases: {', '.join(names)}")
            phase = names.index(phase)
        index = _index(phase, len(names), "phase")
        if self._set_phase(self._work, index, float(t)) != 0:
            raise UsageError(f"cannot enter phase {phase} at t = {t}")

    def reset(self) -> None:
        """Back to phase 0; the next step's t starts the phase clock."""
        self._init(self._work)

    @staticmethod
    def _ptr(a: np.ndarray | None):
        return None if a is None else a.ctypes.data_as(_DP)

    def _p(self, p):
        if p is None:
            return None
        return _vec(p, self.np, "p")

    def step(self, q, t: float, p=None) -> StepResult:
        """One control step: qdot (NV) from q (NQ) at time t with parameters p (NP; None:
        the spec's defaults)."""
        # The ctypes path: what the extension's Stepper (codegen/pyext.c) does in C, and
        # what it hands anything unusual to (so both raise the same errors). Written for
        # speed (docs/benchmarks.md): one copy in per input (a native float64 vector by its
        # bytes through a memoryview, else numpy's cast, else _vec's checks), one ctypes
        # call, one copy out per output
        try:
            if type(q) is not np.ndarray:
                raise TypeError
            self._qmv[:] = q  # ValueError unless a native float64 vector of NQ entries
        except (TypeError, ValueError):
            _convert_into(self._qbuf, q, self.nq, "q")
        if p is None:
            pp = None
        else:
            pp = self._pp
            try:
                if type(p) is not np.ndarray or self._pmv is None:
                    raise TypeError
                self._pmv[:] = p
            except (TypeError, ValueError):
                _convert_into(self._pbuf, p, self.np, "p")
        status = self._fast_step(self._w, t, self._pq, pp, self._pqdot, self._py)
        field = self._phase_field
        # tuple.__new__ is StepResult(...) without its Python-level __new__
        return _new_tuple(StepResult, (self._qdot.copy(), self._yv.copy(), status,
                                       field.value if field is not None
                                       else self._phase(self._w)))

    def parameter_fault(self, p) -> str | None:
        """Why every step with parameters ``p`` (NP) is REJECTED_INPUT, when a gain, weight
        or speed cap that reads them is not finite and positive (the manifest's
        ``extra.parameter_checks``; docs/abi.md): e.g. "constraint `up`: its gain `k` must
        be positive (k = -2)"; None when p makes none of them so. It steps a workspace of
        its own at the initial configuration: this controller's state is not touched."""
        return _parameter_fault(self, _vec(p, self.np, "p"))

    def rollout(self, q0, steps: int, h: float = 1e-3, t0: float = 0.0, p=None,
                record=_RECORDS) -> Rollout:
        """``steps`` steps of the ideal kinematic loop from ``q0`` (step k at ``t0 + k h``,
        then q moved by qdot for h as ``integrate`` does), inside the library
        (``<name>_rollout``); ``record`` names what to keep, among "q" (steps, NQ), "qdot"
        (steps, NV), "y", "status". It stops at the first step that returns DONE (the
        task is finished; that step is recorded, q is not moved by it): ``steps`` of the
        result says how many ran. The controller's state carries on from its last step,
        as with ``step``."""
        steps = _index(steps, 1 << 30, "steps")
        if not (np.isfinite(h) and h >= 0 and np.isfinite(t0)):
            raise UsageError(f"h must be finite and >= 0 and t0 finite, got h={h}, t0={t0}")
        bad = set(record) - set(_RECORDS)
        if bad:
            raise UsageError(f"record: unknown {sorted(bad)}; choose among {list(_RECORDS)}")
        q = _vec(q0, self.nq, "q0").copy()
        pv = self._p(p)
        out = {"q": np.zeros((steps, self.nq)) if "q" in record else None,
               "qdot": np.zeros((steps, self.nv)) if "qdot" in record else None,
               "y": np.zeros((steps, self.ny)) if "y" in record else None,
               "status": np.zeros(steps, dtype=np.intc) if "status" in record else None}
        ip = ctypes.POINTER(ctypes.c_int)
        last = self._rollout(self._work, float(t0), float(h), steps, self._ptr(q),
                             self._ptr(pv), self._ptr(out["q"]),
                             self._ptr(out["qdot"]),
                             self._ptr(out["y"] if self.ny else None),
                             None if out["status"] is None else out["status"].ctypes.data_as(ip))
        ran = int(self._rollout_steps(self._work))  # fewer than steps: ended at DONE
        kept = {k: None if v is None else v[:ran] for k, v in out.items()}
        return Rollout(kept["q"], kept["qdot"], kept["y"], kept["status"], q, int(last), ran)

    def outputs(self, q, t: float = 0.0, p=None) -> tuple[np.ndarray, np.ndarray]:
        """Outputs ``y`` (NY,) and their Jacobian ``dy_dq`` (NY, NQ) at ``q``."""
        qv = _vec(q, self.nq, "q")
        pv = self._p(p)
        y = np.zeros(max(self.ny, 1))
        jac = np.zeros(max(self.ny * self.nq, 1))  # column-major NY x NQ
        status = self._outputs(self._work, float(t), self._ptr(qv), self._ptr(pv),
                               self._ptr(y), self._ptr(jac))
        if status != 0:
            raise UsageError(f"outputs rejected the input: status {status} "
                             f"({self.status_names.get(status, 'unknown')})")
        return y[: self.ny], jac[: self.ny * self.nq].reshape((self.ny, self.nq), order="F")

    def measure(self, sensor: int | str, t: float, z, q=None) -> int:
        """Give the estimator a reading ``z`` of ``sensor`` (its name or index in
        ``sensors``; ``z`` as many numbers as its ``reading``) taken at time ``t`` with the
        joints at ``q`` (NQ; None when the sensor's model does not use it). Returns the
        status code: 0 used, MEASUREMENT_GATED / _LATE / _UNUSABLE, REJECTED_INPUT."""
        if isinstance(sensor, str):
            names = [s["name"] for s in self.sensors]
            if sensor not in names:
                raise UsageError(f"no sensor {sensor!r}; sensors: {', '.join(names) or 'none'}")
            sensor = names.index(sensor)
        sensor = _index(sensor, len(self.sensors), "sensor") if self.sensors else sensor
        n = int(self.sensors[sensor]["reading"]) if 0 <= sensor < len(self.sensors) else 1
        zv = _vec(z, n, "z")
        qv = None if q is None else _vec(q, self.nq, "q")
        return int(self._measure(self._work, int(sensor), float(t), self._ptr(qv),
                                 self._ptr(zv)))

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The estimate (NX,) and its covariance (NX, NX) that the last step used, in the
        order of ``state_names`` (the prior before any step)."""
        nx = len(self.state_names)
        x = np.zeros(max(nx, 1))
        P = np.zeros(max(nx * nx, 1))
        self._estimate(self._work, self._ptr(x), self._ptr(P))
        return x[:nx].copy(), P[: nx * nx].reshape(nx, nx).copy()

    def measurement_count(self, status: int) -> int:
        """How many ``measure`` calls since the last reset returned ``status``."""
        return int(self._measurement_count(self._work, int(status)))

    @property
    def phase(self) -> int:
        """The current phase's index (read from the work buffer when the library keeps it
        where the runtime expects, else through ``<name>_phase``)."""
        field = self._phase_field
        return field.value if field is not None else int(self._phase(self._work))

    @property
    def last_constraint(self) -> str | None:
        """Name of the constraint a RELAXED status is about (its worst row), else None."""
        i = int(self._last_constraint(self._work))
        return self.manifest["constraints"][i]["name"] if i >= 0 else None

    @property
    def last_level(self) -> int:
        """The level a RELAXED or solver status is about (1-based; NLEVELS + 1: the final
        stage), 0 otherwise. A property here; ``<name>_last_level(work)`` in C."""
        return int(self._last_level(self._work))

    def integrate(self, q, qdot, h: float) -> np.ndarray:
        """(NQ,) configuration reached from ``q`` (NQ) moving with ``qdot`` (NV) for ``h``
        seconds: 1-dof coordinates by ``q + h qdot``; a quaternion by the exponential map
        of its angular velocity (in the rotated frame), normalised; a free joint's position
        by its linear velocity (in its parent's frame); a diff-drive base along the arc of
        its forward speed and yaw rate; locked joints not at all."""
        if (not self._blocks and type(q) is np.ndarray and type(qdot) is np.ndarray
                and q.dtype is _F64 and qdot.dtype is _F64 and q.shape == qdot.shape
                and q.shape == (self.nq,)):
            # the loops' case (docs/benchmarks.md): what _vec would pass unchanged
            return q + float(h) * qdot
        qv = _vec(q, self.nq, "q").copy()
        vv = _vec(qdot, self.nv, "qdot")
        if not self._blocks:
            return qv + float(h) * vv
        return integrate_blocks(self._blocks, qv, vv, float(h))

    def level_slack(self, level: int) -> float:
        """Largest |slack| of priority level ``level`` (1-based) at the last step."""
        levels = len(self.manifest.get("levels", ())) or 1
        return float(self._level_slack(self._work, _index(level, levels, "level", 1)))

    @property
    def solver_exitflag(self) -> int:
        """DAQP's exit flag of the last QP solved (1 optimal, -1 infeasible, -4 cap, ...)."""
        return int(self._solver_exitflag(self._work))

    @property
    def iterations(self) -> int:
        return int(self._iterations(self._work))


def _parameter_fault(ctl: Controller, pv: np.ndarray) -> str | None:
    """Controller.parameter_fault of ``pv`` (NP,)."""
    checks = (ctl.manifest.get("extra") or {}).get("parameter_checks") or []
    if not checks:
        return None
    work = (ctypes.c_double * len(ctl._work))()  # a workspace of its own
    ctl._init(work)
    q = np.array(ctl.manifest["extra"]["initial_configuration"], dtype=np.float64)
    qdot = np.zeros(max(ctl.nv, 1))
    status = ctl._fast_step(ctypes.addressof(work), 0.0, q.ctypes.data, pv.ctypes.data,
                            qdot.ctypes.data, None)
    which = int(ctl._last_constraint(work))
    if status != abi.status_value("REJECTED_INPUT") or which < 0:
        return None  # accepted, or rejected for something else (NaN, a crossed band)
    name = ctl.manifest["constraints"][which]["name"]
    names = list(ctl.manifest.get("parameter_names") or [])
    mine = [c for c in checks if c["constraint"] == name]
    # the value of a bare parameter is known here: those that fail, else the others
    bare = [c for c in mine if c["value"] in names]
    mine = ([c for c in bare if not pv[names.index(c["value"])] > 0]
            or [c for c in mine if c not in bare] or mine)
    read = dict.fromkeys(n for c in mine for n in c["parameters"])
    what = " or ".join(f"{_OPTION_WORDS.get(c['option'], c['option'])} `{c['value']}`"
                       for c in mine)
    values = ", ".join(f"{n} = {pv[names.index(n)]:g}" for n in read)
    return f"constraint `{name}`: its {what} must be positive ({values})"


def _refuse_other_builds(ctl: Controller) -> None:
    """Refuse a library that does not belong to the manifest beside it (an interrupted
    or concurrent rebuild leaves a new manifest beside an old library, whose sizes
    differ: stepping it would overrun the buffers)."""
    want_abi = int(ctl.manifest.get("abi_version", 1))
    if want_abi != abi.ABI_VERSION:
        raise RuntimeLoadError(
            f"controller `{ctl.name}` in {ctl.directory} was built for ABI version "
            f"{want_abi}; this itasc-dsl reads version {abi.ABI_VERSION}: recompile it "
            "with `itascc compile`")
    have_abi = int(ctl._abi_version())
    have_id = ctl._build_id().decode("utf-8", "replace")
    want_id = str(ctl.manifest.get("build_id", ""))
    if have_abi != want_abi or have_id != want_id:
        raise RuntimeLoadError(
            f"the library and the manifest in {ctl.directory} are from different "
            f"builds (library {have_id!r}, manifest {want_id!r}): recompile with "
            "`itascc compile`")
    # the header a C caller compiles against: absent is fine (Python does not read it)
    if ctl._header_id is not None and ctl._header_id != have_id:
        raise RuntimeLoadError(
            f"the header {ctl.name}.h and the library in {ctl.directory} are from "
            f"different builds (header {ctl._header_id!r}, library {have_id!r}): "
            "recompile with `itascc compile`")


def attach_stepper(ctl: Controller, mod=None):
    """Bind ``ctl.step`` to the extension's Stepper for the controller's buffers (the same
    work as the ctypes path, Controller.step, in C: docs/benchmarks.md, "The binding") and
    return it; None (and ``step`` the ctypes path) when the extension is not available
    (backend/pyext.py) or a subclass has its own ``step``. ``mod``: the extension to use
    (the benchmarks pass its timing build)."""
    if type(ctl).step is not Controller.step:
        return None
    mod = mod or pyext.stepper_module()
    if mod is None:
        return None
    field = ctl._phase_field

    def address(fn) -> int:
        return ctypes.cast(fn, ctypes.c_void_p).value

    stepper = mod.Stepper(
        step=address(ctl._fast_step), phase=address(ctl._phase), work=ctl._w,
        phase_field=None if field is None else ctypes.addressof(field), q=ctl._qbuf,
        p=ctl._pbuf, qdot=ctl._qdot, y=ctl._y, nq=ctl.nq, np=ctl.np, nv=ctl.nv, ny=ctl.ny,
        result=StepResult, slow=Controller.step.__get__(ctl), keep=(ctl._work, ctl._lib))
    # an instance attribute: `ctl.step(...)` calls the Stepper without a Python frame; what
    # it does not handle it passes, unchanged, to Controller.step (the ctypes path)
    ctl.step = stepper.step
    return stepper


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def _quat_step(quat: np.ndarray, omega: np.ndarray, h: float) -> np.ndarray:
    """quat (x) exp(omega h / 2), omega in the rotated frame; normalised."""
    th = float(np.linalg.norm(omega)) * h
    half = th / 2
    # sin(half) / |omega|, exact near 0
    k = h / 2 * (np.sinc(half / np.pi) if th > 0 else 1.0)
    out = _quat_mul(quat, np.r_[np.cos(half), k * omega])
    return out / np.linalg.norm(out)


def integrate_blocks(blocks: list[dict], q: np.ndarray, qdot: np.ndarray,
                     h: float) -> np.ndarray:
    """`Controller.integrate` for a manifest's `configuration` blocks."""
    out = q.copy()
    for b in blocks:
        i, v, kind = int(b["q"]), int(b["v"]), b["kind"]
        if v < 0:  # locked
            continue
        if kind == "ball":
            out[i:i + 4] = _quat_step(q[i:i + 4], qdot[v:v + 3], h)
        elif kind == "free":
            out[i:i + 3] = q[i:i + 3] + h * qdot[v:v + 3]
            out[i + 3:i + 7] = _quat_step(q[i + 3:i + 7], qdot[v + 3:v + 6], h)
        elif kind == "unicycle":
            speed, rate = qdot[v], qdot[v + 1]
            yaw = q[i + 2]
            if abs(rate * h) > 1e-9:  # along the arc
                out[i] += speed / rate * (np.sin(yaw + rate * h) - np.sin(yaw))
                out[i + 1] -= speed / rate * (np.cos(yaw + rate * h) - np.cos(yaw))
            else:
                out[i] += speed * h * np.cos(yaw + rate * h / 2)
                out[i + 1] += speed * h * np.sin(yaw + rate * h / 2)
            out[i + 2] = yaw + rate * h
        else:  # 1-dof joints and planar bases: coordinate by coordinate
            n = int(b["nq"])
            out[i:i + n] = q[i:i + n] + h * qdot[v:v + n]
    return out


def load_controller(directory, name: str | None = None) -> Controller:
    """Load the controller built in ``directory`` (its manifest names the library)."""
    return Controller(directory, name)
