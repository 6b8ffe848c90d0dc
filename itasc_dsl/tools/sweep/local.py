"""The local backend: a pool of worker processes on this machine, one run at a time each.

Not ``multiprocessing.Pool`` or ``concurrent.futures``: when a worker of those dies (a
segfault in a controller or in MuJoCo) the pool cannot say which run killed it, and
``ProcessPoolExecutor`` fails every pending run. Here the sweep's process knows which run
each worker holds, so a dead worker is that run's ``crash`` row and a fresh worker takes
its place; a worker past the time limit (the run's own timer did not fire: stuck in C)
is killed and its run is a ``timeout`` row. Workers are started with ``spawn`` (a clean
interpreter: nothing inherited from the parent's CasADi or threads) and ignore SIGINT,
so Ctrl-C reaches the sweep alone, which stops them without recording their runs.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from multiprocessing.connection import wait

from .runner import Payload, RunSettings, Task, error_row, execute, install, remove_work

__all__ = ["run_local", "GRACE_S"]

#: how long past the time limit a worker may stay silent before it is killed (s)
GRACE_S = 30.0


def _worker(conn, settings: RunSettings, target: Callable) -> None:
    """A worker's loop: install payloads, run tasks, send rows back, until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the sweep is gone
            return
        if msg[0] == "stop":
            return
        if msg[0] == "payload":
            install(msg[1])
        elif msg[0] == "task":
            conn.send(("row", target(msg[1], settings)))


@dataclass
class _Slot:
    proc: mp.Process
    conn: object
    has: set[str] = field(default_factory=set)
    task: Task | None = None
    started: float = 0.0


def _signal_name(code: int | None) -> str:
    if code is None:
        return "no exit code"
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


def run_local(tasks: Iterable[Task], payloads: Mapping[str, Payload], settings: RunSettings,
              on_row: Callable[[dict], None], *, jobs: int, tick: Callable[[], None] = None,
              target: Callable = execute) -> None:
    """Run ``tasks`` on ``jobs`` worker processes; ``on_row(row)`` for each finished run
    (in the order they finish), ``tick()`` about twice a second. ``target(task,
    settings) -> row`` is the run function (tests pass one that crashes)."""
    ctx = mp.get_context("spawn")
    pending = deque(tasks)
    slots: list[_Slot | None] = [None] * max(1, jobs)
    limit = settings.timeout_s + GRACE_S

    def start() -> _Slot:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, settings, target), daemon=True)
        proc.start()
        child.close()
        return _Slot(proc, parent)

    def give(slot: _Slot, task: Task) -> None:
        for key in (task.controller, task.scene):
            if key is not None and key not in slot.has:
                slot.conn.send(("payload", payloads[key]))
                slot.has.add(key)
        slot.conn.send(("task", task))
        slot.task, slot.started = task, time.perf_counter()

    def lost(i: int, outcome: str, reason: str) -> None:
        slot = slots[i]
        assert slot is not None and slot.task is not None
        on_row(error_row(slot.task, settings, outcome, reason,
                         time.perf_counter() - slot.started))
        if slot.proc.is_alive():
            slot.proc.kill()
        slot.proc.join(5)
        remove_work(slot.proc.pid)
        slots[i] = None

    try:
        while True:
            for i in range(len(slots)):
                if pending and (slots[i] is None or slots[i].task is None):
                    if slots[i] is None:
                        slots[i] = start()
                    try:
                        give(slots[i], pending[0])
                        pending.popleft()
                    except (BrokenPipeError, OSError):  # died before it got the task
                        slots[i].proc.kill()
                        slots[i] = None
            busy = [i for i, s in enumerate(slots) if s is not None and s.task is not None]
            if not busy and not pending:
                break
            handles = [slots[i].conn for i in busy] + [slots[i].proc.sentinel for i in busy]
            wait(handles, timeout=0.5)
            now = time.perf_counter()
            for i in busy:
                slot = slots[i]
                if slot.conn.poll():
                    try:
                        _, row = slot.conn.recv()
                    except (EOFError, OSError):
                        slot.proc.join(1)
                        lost(i, "crash", f"the worker process died "
                                         f"({_signal_name(slot.proc.exitcode)})")
                        continue
                    slot.task = None
                    on_row(row)
                elif not slot.proc.is_alive():
                    lost(i, "crash", f"the worker process died "
                                     f"({_signal_name(slot.proc.exitcode)})")
                elif now - slot.started > limit:
                    lost(i, "timeout", f"the run exceeded its time limit of "
                                       f"{settings.timeout_s:g} s (the worker was killed "
                                       f"after {limit:g} s)")
            if tick is not None:
                tick()
    finally:
        for slot in slots:
            if slot is None:
                continue
            if slot.task is None:
                try:
                    slot.conn.send(("stop",))
                except (BrokenPipeError, OSError):
                    pass
                slot.proc.join(5)
            if slot.proc.is_alive():
                slot.proc.kill()
                slot.proc.join(5)
            remove_work(slot.proc.pid)
