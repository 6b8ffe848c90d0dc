"""Generated code: determinism, strict compilation, the C embedding example, no malloc."""

from __future__ import annotations

import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from malloc_hook import write_malloc_counter
from test_controller import arm_level1, random_problem

from itasc_dsl import runtime
from itasc_dsl.backend import build, emit
from itasc_dsl.pipeline import Pipeline
from itasc_dsl.symbolic.synthesis import synthesize

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_deterministic_bytes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    Pipeline().compile_problem(random_problem(), a)
    Pipeline().compile_problem(random_problem(), b)
    for ext in ("c", "h", "yaml"):
        assert (a / f"rand15.{ext}").read_bytes() == (b / f"rand15.{ext}").read_bytes()
    text = (a / "rand15.c").read_text()
    assert str(tmp_path) not in text and "/work" not in text


def test_manifest_keys_and_symbols_prefixed(tmp_path):
    res = Pipeline().compile_problem(arm_level1(), tmp_path)
    m = yaml.safe_load(res.manifest_file.read_text())
    for key in ("name", "joints", "parameters", "outputs", "constraints", "phases",
                "status_codes", "versions", "NQ", "NP", "NY"):
        assert key in m
    assert m["phases"][0]["transitions"][0]["text"] == "tau >= 1.0"
    syms = subprocess.run(["nm", "-D", "--defined-only", str(res.library)],
                          capture_output=True, text=True, check=True).stdout.split()
    exported = [s for s in syms if s and not s[0].isdigit() and len(s) > 1 and s[0] != "_"]
    ours = [s for s in exported if s.startswith("arm1_")]
    assert "arm1_step" in ours
    # every exported symbol is the controller's: DAQP (linked statically) stays hidden, so
    # two controllers in one process never share its copy
    assert set(exported) == set(ours), sorted(set(exported) - set(ours))[:10]
    gen = emit.emit(synthesize(arm_level1())).c_source
    assert "int arm1_step(" in gen


@pytest.mark.slow
def test_wrapper_passes_werror(tmp_path):
    """build.py compiles with -Wall -Wextra -Werror -std=c99 already; check the header too."""
    res = Pipeline().compile_problem(arm_level1(), tmp_path)
    src = tmp_path / "use.c"
    src.write_text('#include "arm1.h"\nint main(void) { return (int)arm1_work_size() == 0; }\n')
    subprocess.run(["gcc", *build.CFLAGS, "-I", str(tmp_path), "-c", str(src), "-o",
                    str(tmp_path / "use.o")], check=True)
    assert res.seconds < 10


@pytest.mark.slow
def test_embed_loop_example(tmp_path):
    Pipeline().compile_problem(arm_level1(), tmp_path)
    exe = tmp_path / "embed_loop"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2",
                    '-DCTL_HEADER="arm1.h"', "-DCTL_NAME=arm1", "-DCTL_UNAME=ARM1",
                    "-I", str(tmp_path), str(REPO / "examples" / "embed_loop.c"),
                    "-L", str(tmp_path), "-larm1", f"-Wl,-rpath,{tmp_path}", "-lm",
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out.startswith("steps 1000 phase 0")  # 1000 x 1 ms: tau reaches 0.999 < 1.0
    assert "solver_failed=0" in out


@pytest.mark.slow
def test_step_does_not_call_malloc(tmp_path):
    """An LD_PRELOAD malloc counter around 1000 steps of a C loop."""
    Pipeline().compile_problem(random_problem(), tmp_path)
    hook = write_malloc_counter(tmp_path)
    main = tmp_path / "loop.c"
    main.write_text(textwrap.dedent("""
        #include <stdio.h>
        #include "rand15.h"
        extern long itasc_mallocs;
        static double work[1 << 18];
        int main(void) {
            double q[RAND15_NQ] = {0}, qd[RAND15_NQ];
            long before; int k;
            rand15_init(work);
            rand15_step(work, 0.0, q, 0, qd, 0);
            before = itasc_mallocs;
            for (k = 1; k < 1000; ++k) rand15_step(work, k * 1e-3, q, 0, qd, 0);
            printf("%ld\\n", itasc_mallocs - before);
            return 0;
        }
    """))
    exe = tmp_path / "loop"
    subprocess.run(["gcc", "-O2", "-I", str(tmp_path), str(main), str(hook), "-ldl",
                    "-L", str(tmp_path), "-lrand15", f"-Wl,-rpath,{tmp_path}", "-lm",
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "0"


def test_runtime_shapes(tmp_path):
    Pipeline().compile_problem(arm_level1(), tmp_path)
    ctl = runtime.load_controller(tmp_path)
    r = ctl.step(np.zeros(3), 0.0)
    assert r.qdot.shape == (3,) and r.y.shape == (5,)
    assert ctl.manifest["name"] == "arm1"
