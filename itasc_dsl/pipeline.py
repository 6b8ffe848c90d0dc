"""The one stage chain: file -> source -> AST -> IR -> symbolic -> synthesis -> C -> library.

    pipe = Pipeline(overrides={"manipulability": "off"})
    checked = pipe.check_file("specs/pinch_grasp.itasc")  # source, spec, program, warnings
    built = pipe.compile_program(checked.program, "build/pinch")
    pipe.timings                                           # {"read": s, "parse": s, ...}

Each stage is a method taking the previous stage's value, so a caller can stop anywhere
(``itascc check`` stops after ``check`` and never imports CasADi: the later stages import
their modules when first run). The command line, the simulator, the benchmarks and the
tests all go through this class; ``on_stage(name, seconds)`` is called after every stage
(progress, benchmarks), and ``timings`` keeps the last duration of each.

Builds use the build cache (``itasc_dsl/backend/cache.py``): ``compile_file`` looks for
a finished build of the same inputs right after parsing, before the checker (so before
Pinocchio and CasADi are imported); failing that, after the checker, for a build of the
same structure (``backend/retune.py``: the same spec but for gains, targets, band bounds
and limits, which every compile makes a table of, ``front/tunable.py``), which it rebuilds
with the new values without CasADi; and every build takes the objects it compiled before
from it. ``Pipeline(cache=False)`` (``itascc compile --no-cache``) or ``ITASC_NO_CACHE=1``
turns it off; ``ITASC_CACHE_DIR`` moves it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .front import ir, syntax
from .front.diagnostics import Diagnostic
from .front.source import Source
from .front.tunable import TunableSplit, split_program

if TYPE_CHECKING:  # the later stages' types, without importing CasADi here
    from .backend.cache import BuildCache
    from .backend.emit import EmittedSources
    from .backend.install import BuildResult
    from .symbolic.problem import SymbolicProblem
    from .symbolic.synthesis import Synthesis

__all__ = ["Pipeline", "Checked", "STAGES", "check_file", "compile_spec"]

#: the stages in order, as ``timings`` and ``on_stage`` name them
STAGES = ("read", "parse", "cache", "check", "lower", "synthesize", "emit", "build")


@dataclass(frozen=True)
class Checked:
    """A spec that passed the checker: its text, syntax tree, program and warnings."""

    source: Source
    spec: syntax.Spec
    program: ir.TaskProgram
    warnings: tuple[Diagnostic, ...]


@dataclass
class Pipeline:
    """The stages of itascc with one set of ``--set`` overrides; see the module docstring."""

    overrides: Mapping[str, str] = field(default_factory=dict)
    on_stage: Callable[[str, float], None] | None = None
    timings: dict[str, float] = field(default_factory=dict)
    #: True: the cache the environment names (backend/cache.py); False: none; or a cache
    cache: bool | BuildCache = True
    #: the checker's warnings of the last ``compile_file`` (also on a cache hit)
    warnings: tuple[Diagnostic, ...] = ()

    def build_cache(self) -> BuildCache | None:
        """The cache this pipeline uses, or None."""
        from .backend.cache import BuildCache

        if isinstance(self.cache, BuildCache):
            return self.cache if self.cache.enabled else None
        return BuildCache.default() if self.cache else None

    @contextmanager
    def _stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        yield
        dt = time.perf_counter() - t0
        self.timings[name] = dt
        if self.on_stage is not None:
            self.on_stage(name, dt)

    # -- front end: never imports CasADi or MuJoCo

    def read(self, path: str | Path) -> Source:
        from .front.parser import read_source

        with self._stage("read"):
            return read_source(path)

    def parse(self, source: Source) -> syntax.Spec:
        from .front.parser import parse

        with self._stage("parse"):
            return parse(source)

    def check(self, spec: syntax.Spec, source: Source) -> Checked:
        from .front.check import check

        with self._stage("check"):
            program, warnings = check(spec, source, self.overrides)
        return Checked(source, spec, program, tuple(warnings))

    def check_file(self, path: str | Path) -> Checked:
        """read, parse and check; raises ``SpecErrors`` with every error of the spec."""
        source = self.read(path)
        return self.check(self.parse(source), source)

    # -- symbolic stage and back end

    def lower(self, program: ir.TaskProgram, tunable: bool | TunableSplit = False,
              ) -> SymbolicProblem:
        """The symbolic problem; with ``tunable`` (True, or the program's split) its gains,
        targets, band bounds and limits are the entries of a table (front/tunable.py),
        as every compile makes them; without, constants (analysis)."""
        from .symbolic.lower import lower

        if not program.joints:  # a valid spec (check accepts it), but no controller
            from .errors import BadValue, SpecErrors

            raise SpecErrors([BadValue("nothing to compile: the spec has no robot with a "
                                       "movable joint (`robot NAME from \"FILE\"`)",
                                       program.span).diagnostic])
        with self._stage("lower"):
            if tunable is True:
                tunable = split_program(program)
            return lower(program, tunable or None)

    def synthesize(self, problem: SymbolicProblem) -> Synthesis:
        from .symbolic.synthesis import synthesize

        with self._stage("synthesize"):
            return synthesize(problem)

    def emit(self, synthesis: Synthesis) -> EmittedSources:
        from .backend.emit import emit

        with self._stage("emit"):
            return emit(synthesis)

    def build(self, sources: EmittedSources, out_dir: str | Path,
              defines: Sequence[str] = ()) -> BuildResult:
        """Write ``<name>.{c,h,yaml}`` into ``out_dir`` and build ``lib<name>.so``;
        ``defines`` are extra ``-D`` macros (tests)."""
        from .backend.build import build

        with self._stage("build"):
            return build(sources, Path(out_dir), defines, self.build_cache())

    def compile_problem(self, problem: SymbolicProblem, out_dir: str | Path,
                        defines: Sequence[str] = ()) -> BuildResult:
        return self.build(self.emit(self.synthesize(problem)), out_dir, defines)

    def compile_program(self, program: ir.TaskProgram, out_dir: str | Path,
                        defines: Sequence[str] = ()) -> BuildResult:
        return self.compile_problem(self.lower(program, tunable=True), out_dir, defines)

    def compile_file(self, path: str | Path, out_dir: str | Path,
                     defines: Sequence[str] = ()) -> BuildResult:
        """Every stage, from the spec file to the shared library; a build of exactly the
        same inputs comes from the build cache (``BuildResult.cached``)."""
        source = self.read(path)
        return self.compile_parsed(source, self.parse(source), out_dir, defines)

    def compile_parsed(self, source: Source, spec: syntax.Spec, out_dir: str | Path,
                       defines: Sequence[str] = ()) -> BuildResult:
        """``compile_file`` from a parsed spec; ``warnings`` holds the checker's."""
        cache = self.build_cache()
        key = None
        if cache is not None:
            from .backend import cache as cache_mod
            from .backend.toolchain import CFLAGS, cc_command

            with self._stage("cache"):
                key = cache_mod.build_key(source, spec, self.overrides, defines, cc_command(),
                                          CFLAGS)
                entry = cache.get_build(key) if key else None
            if entry is not None:
                from .backend.install import install_cached

                with self._stage("build"):
                    built = install_cached(entry, Path(out_dir))
                self.warnings = tuple(entry.warnings)
                return built
        checked = self.check(spec, source)
        self.warnings = checked.warnings
        split = split_program(checked.program)
        skey = None
        if cache is not None and checked.program.joints:
            built = self._retuned(cache, split, source, spec, out_dir, defines)
            if built is not None and not isinstance(built, str):
                if key:
                    cache.put_build(key, (built.c_file, built.h_file, built.manifest_file,
                                          built.library), checked.warnings)
                return built
            skey = built if isinstance(built, str) else None
        sources = self.emit(self.synthesize(self.lower(checked.program, tunable=split)))
        built = self.build(sources, out_dir, defines)
        if cache is not None and key:
            cache.put_build(key, (built.c_file, built.h_file, built.manifest_file,
                                  built.library), checked.warnings)
        if cache is not None and skey:
            from .backend import retune
            from .backend.build import retune_entry

            entry = retune_entry(sources, built, defines)
            if entry is not None:
                retune.store(cache, skey, entry)
        return built

    def _retuned(self, cache: BuildCache, split: TunableSplit, source: Source,
                 spec: syntax.Spec, out_dir: str | Path, defines: Sequence[str],
                 ) -> BuildResult | str | None:
        """The build from a cached one of the same structure (backend/retune.py), else
        the structure's key (None: no key)."""
        from .backend import retune
        from .backend.toolchain import CFLAGS, cc_command

        with self._stage("cache"):
            skey = retune.structure_key(split, source, spec, self.overrides, defines,
                                        cc_command(), CFLAGS)
            entry = retune.lookup(cache, skey) if skey else None
        if entry is not None:
            with self._stage("build"):
                built = retune.install_retuned(cache, entry, split.values, Path(out_dir))
            if built is not None:
                return built
        return skey


def check_file(path: str | Path, overrides: Mapping[str, str] | None = None,
               ) -> tuple[ir.TaskProgram, list[Diagnostic]]:
    """``(program, warnings)`` of a spec file; raises ``SpecErrors``."""
    checked = Pipeline(dict(overrides or {})).check_file(path)
    return checked.program, list(checked.warnings)


def compile_spec(path: str | Path, out_dir: str | Path,
                 overrides: Mapping[str, str] | None = None) -> Any:
    """Compile a spec file into ``out_dir``; returns the ``BuildResult``."""
    return Pipeline(dict(overrides or {})).compile_file(path, out_dir)
