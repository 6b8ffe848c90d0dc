"""Issue 14, item 8: monitors, `while`, `finish` and the status DONE
(examples/specs/monitors.itasc).

Oracles: the latching semantics written out on the trace (a goal starts exactly one step
after its monitor's condition first holds), the first-order law of the second goal from its
start, the finish condition evaluated independently on the trace (the joint rates of the
previous step), and the runs of `itascc run` (MuJoCo) and of the kinematic loop ending at
DONE."""

from __future__ import annotations

import re

import numpy as np
import pytest
from cli_helpers import itascc
from malloc_hook import write_malloc_counter
from vocab_helpers import ARM, EXAMPLES, build, closed_loop

from itasc_dsl.backend.abi import status_value

SPEC = EXAMPLES / "monitors.itasc"
DONE = status_value("DONE")
H = 2e-3
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    return build(SPEC, tmp_path_factory.mktemp("monitors"))


def test_goals_start_and_end_on_their_monitors_and_the_task_finishes(ctl):
    r = closed_loop(ctl, 6000, H, stop_on=DONE)
    z = r.y[:, ctl.output_names.index("place.z")]
    y = r.y[:, ctl.output_names.index("place.y")]
    # `lowered` first holds at step k: latched after it, so `side` acts from step k + 1 on
    k = int(np.argmax(np.abs(z - 0.75) <= 2e-3))
    assert k > 0 and np.all(np.abs(y[:k + 2]) < 1e-12) and y[k + 2] > 1e-6
    # from its start the second goal follows y_i = 0.2 (1 - (1 - K h)^i)
    i = np.arange(1, 400)
    np.testing.assert_allclose(y[k + 1 + i], 0.2 * (1 - (1 - 2 * H) ** i), atol=2e-4)
    # finish: `across` latched (its condition held at an earlier step) and the arm's
    # joint rates at the previous step below 1 deg/s; DONE from that step on, and only then
    across = np.abs(y - 0.2) <= 2e-3
    latched = np.concatenate([[False], np.cumsum(across)[:-1] > 0])
    slow = np.concatenate([[True], np.linalg.norm(r.qdot[:-1], axis=1) < np.radians(1)])
    first = int(np.argmax(latched & slow))
    assert r.status[-1] == DONE and np.all(r.status[:-1] != DONE)
    assert len(r.status) - 1 == first
    # condition 0 is the finish, then the monitors
    assert ctl.manifest["phases"][0]["finish"] == 0
    assert ctl.manifest["monitors"] == [{"name": "lowered", "condition": 1},
                                        {"name": "across", "condition": 2}]


def test_set_phase_clears_the_monitors_and_done(ctl):
    ctl.reset()
    r = closed_loop(ctl, 6000, H, stop_on=DONE)
    q = r.q[-1]
    ctl.set_phase("work", 100.0)
    step = ctl.step(q, 100.0)
    assert step.status != DONE  # `across` is no longer latched


def test_rollout_stops_at_the_step_that_is_done(ctl):
    """``<name>_rollout`` (ABI 7) ends at the step where the Python loop of ``step`` sees
    DONE: the same steps to the bit, that step recorded and q not moved by it; a rollout
    from there runs one step (the task stays finished); rows past the end are untouched."""
    import ctypes

    ctl.reset()
    loop = closed_loop(ctl, 6000, H, stop_on=DONE)  # the oracle: step by step from Python
    ctl.reset()
    q0 = np.array(ctl.manifest["extra"]["initial_configuration"], float)
    run = ctl.rollout(q0, 6000, H)
    assert run.done and run.last_status == DONE
    assert run.steps == len(loop.status) < 6000
    assert run.q.tobytes() == loop.q.tobytes() and run.qdot.tobytes() == loop.qdot.tobytes()
    assert run.y.tobytes() == loop.y.tobytes() and run.status.tolist() == loop.status.tolist()
    assert run.q_final.tobytes() == loop.q[-1].tobytes()  # the DONE step's q
    again = ctl.rollout(run.q_final, 50, H, t0=run.steps * H)
    assert again.steps == 1 and again.status.tolist() == [DONE]
    assert again.q_final.tobytes() == run.q_final.tobytes()
    # the C entry point itself: status_out past the DONE step keeps the caller's values
    status = (ctypes.c_int * 5)(*([-1] * 5))
    qbuf = (ctypes.c_double * ctl.nq)(*run.q_final)
    assert ctl._rollout(ctl._work, (run.steps + 1) * H, H, 5, qbuf, None, None, None, None,
                        status) == DONE
    assert list(status) == [DONE, -1, -1, -1, -1] and ctl._rollout_steps(ctl._work) == 1


def test_the_kinematic_loop_ends_at_done(ctl):
    from itasc_dsl.sim.kinematic import integrate

    kt = integrate(ctl, duration=30.0, rate_hz=1 / H, progress=False)
    assert kt.status[-1] == DONE and kt.t[-1] < 10.0
    assert np.sum(kt.status == DONE) == 1


def test_itascc_run_ends_at_done(ctl, tmp_path):
    # the arm of benchmarks/models/lwr_arm.xml with a position servo per joint
    text = ARM.read_text()
    servos = "".join(f'<position name="arm_j{k}" joint="arm_j{k}" kp="500"/>'
                     for k in range(1, 8))
    (tmp_path / "scene.xml").write_text(
        re.sub(r"</mujoco>\s*$", f"<actuator>{servos}</actuator></mujoco>", text))
    out = tmp_path / "out"
    from itasc_dsl.sim.loop import simulate  # the loop of `itascc run` (run_spec)

    simulate(ctl, tmp_path / "scene.xml", out, duration=30.0, progress=False)
    lines = (out / "trace.csv").read_text().splitlines()
    header, last = lines[0].split(","), lines[-1].split(",")
    assert last[header.index("status")] == "done"
    assert float(last[0]) < 15.0 and sum(ln.endswith(",done") or ",done," in ln
                                         for ln in lines) == 1


def test_misuse_is_located(tmp_path):
    text = SPEC.read_text().replace("../../benchmarks/models/lwr_arm.xml", str(ARM))
    text += ("monitor loop: lowered and place.x > 0\n"
             "constraint c1: place.x -> 0.3 while nowhere\n"
             "constraint c2: place.x -> 0.3 while place\n"
             "monitor fast: rate place.(x, y) < 1 m/s\n"
             "monitor units: speed q.arm < 1 m/s\n")
    spec = tmp_path / "bad.itasc"
    spec.write_text(text)
    run = itascc("check", str(spec))
    assert run.code == 1
    assert "a monitor's condition cannot read monitors" in run.err
    assert "unknown monitor `nowhere`" in run.err
    assert "`place` is a chain, not a monitor" in run.err
    assert "a rate condition compares one output's rate" in run.err
    assert "must be an angular velocity (rad/s), not a velocity (m/s)" in run.err


def test_the_step_with_monitors_and_the_previous_step_allocates_nothing(ctl, tmp_path):
    """The generated C of this spec (it reads the previous step and latches monitors) under
    the malloc counter of tests/malloc_hook.py linked in."""
    import subprocess
    import textwrap

    d = ctl.directory
    hook = write_malloc_counter(tmp_path)
    q0 = ", ".join(repr(v) for v in ctl.manifest["extra"]["initial_configuration"])
    main = tmp_path / "loop.c"
    main.write_text(textwrap.dedent(f"""
        #include <stdio.h>
        #include "monitors.h"
        extern long itasc_mallocs;
        static double work[1 << 18];
        int main(void) {{
            double q[MONITORS_NQ] = {{{q0}}}, qd[MONITORS_NQ];
            long before; int k, i, done = 0;
            monitors_init(work);
            monitors_step(work, 0.0, q, 0, qd, 0);
            before = itasc_mallocs;
            for (k = 1; k < 3000; ++k) {{
                done += monitors_step(work, k * 2e-3, q, 0, qd, 0) == MONITORS_DONE;
                for (i = 0; i < MONITORS_NQ; ++i) q[i] += 2e-3 * qd[i];
            }}
            printf("%ld %d\\n", itasc_mallocs - before, done > 0);
            return 0;
        }}
    """))
    exe = tmp_path / "loop"
    subprocess.run(["gcc", "-O2", "-I", str(d), str(main), str(hook), "-ldl", "-L", str(d),
                    "-lmonitors", f"-Wl,-rpath,{d}", "-lm", "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["0", "1"]  # no allocation, and the task finished
