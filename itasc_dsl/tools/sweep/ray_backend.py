"""The Ray backend: one Ray task per run, on a cluster (``--address``) or a local Ray.

The built controller and the scene go into Ray's object store once (``ray.put`` of their
bytes) and each task gets their references, so no node needs the sweep's files: a worker
fetches a payload the first time it meets it and keeps it installed for later tasks.
Each task runs :func:`runner.execute`, the local backend's function, so the rows are the
same. At most one task per CPU of the cluster is in flight, so a task starts when it is
submitted and its time limit can be watched from here: the run's own timer makes it a
``timeout`` row; one silent for ``GRACE_S`` longer is cancelled (its worker killed).
A worker that dies (a segfault) is retried ``retries`` times by Ray, then recorded as a
``crash`` row.

Ray is optional (``pip install 'itasc-dsl[cluster]'``); without it ``--backend ray`` is a
usage error.
"""

from __future__ import annotations

import logging
import socket
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping

from ...errors import UsageError
from ...version import __version__
from .local import GRACE_S
from .runner import Payload, RunSettings, Task, error_row, execute

__all__ = ["run_ray", "import_ray"]


def import_ray():
    """The ``ray`` module, or a ``UsageError`` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise UsageError("--backend ray needs Ray, which is not installed: "
                         "pip install 'itasc-dsl[cluster]' (or pip install ray)") from None
    return ray


def check_address(address: str, timeout: float = 10.0) -> None:
    """A ``HOST:PORT`` address (or ``ray://HOST:PORT``) must answer a TCP connection, or
    ``UsageError``: ``ray.init`` itself would wait for an absent cluster for many minutes.
    Other forms (``auto``) are left to Ray."""
    rest = address.split("://", 1)[-1]
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        raise UsageError(f"--address {address}: no Ray cluster answers there "
                         f"({e.strerror or e}); start its head with `ray start --head "
                         f"--port={port}`") from None


def _remote_run(task: Task, settings: RunSettings, refs: list, version: str) -> dict:
    """A Ray task: one run, with the payloads fetched from the object store when new."""
    import ray

    if version != __version__:
        return error_row(task, settings, "error", f"this Ray worker has itasc-dsl "
                         f"{__version__}, the sweep {version}: install the same version on "
                         "every node", 0.0)
    return execute(task, settings, lambda key: ray.get(refs[0][key]))


def run_ray(tasks: Iterable[Task], payloads: Mapping[str, Payload], settings: RunSettings,
            on_row: Callable[[dict], None], *, address: str | None, jobs: int,
            retries: int = 1, tick: Callable[[], None] | None = None) -> dict:
    """Run ``tasks`` on Ray; ``on_row`` as for the local backend. Connects to the cluster
    at ``address`` (``auto``: the one started on this machine with ``ray start``), or
    without one starts a local Ray with ``jobs`` CPUs (and stops it at the end). Returns
    {"cpus": the cluster's CPUs, "nodes": its alive nodes}."""
    ray = import_ray()
    started = False
    if not ray.is_initialized():
        # workers import itasc_dsl from the installed package, as on a cluster
        kw = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        if address:
            check_address(address)
        try:
            if address:
                ray.init(address=address, **kw)
            else:  # "local": a new instance, even beside a cluster `ray start` left here
                ray.init(address="local", num_cpus=max(1, jobs), **kw)
        except (ConnectionError, RuntimeError, ValueError) as e:
            where = f"the Ray cluster at {address}" if address else "a local Ray"
            raise UsageError(f"--backend ray: cannot start or reach {where}: "
                             + " ".join(str(e).split())) from None
        started = True
    try:
        cpus = int(ray.cluster_resources().get("CPU", jobs))
        nodes = sum(1 for n in ray.nodes() if n.get("Alive"))
        remote = ray.remote(num_cpus=1, max_retries=retries)(_remote_run)
        refs = [{key: ray.put(p) for key, p in payloads.items()}]
        pending = deque(tasks)
        flying: dict = {}  # ObjectRef -> (task, submitted at)
        limit = settings.timeout_s + GRACE_S
        while pending or flying:
            while pending and len(flying) < max(1, cpus):
                task = pending.popleft()
                flying[remote.remote(task, settings, refs, __version__)] = (
                    task, time.perf_counter())
            done, _ = ray.wait(list(flying), num_returns=1, timeout=0.5)
            for ref in done:
                task, t0 = flying.pop(ref)
                on_row(_collect(ray, ref, task, settings, t0))
            now = time.perf_counter()
            for ref, (task, t0) in list(flying.items()):
                if now - t0 > limit:
                    ray.cancel(ref, force=True)
                    flying.pop(ref)
                    on_row(error_row(task, settings, "timeout",
                                     f"the run exceeded its time limit of "
                                     f"{settings.timeout_s:g} s (the task was cancelled "
                                     f"after {limit:g} s)", now - t0))
            if tick is not None:
                tick()
        return {"cpus": cpus, "nodes": nodes}
    finally:
        if started:
            ray.shutdown()


def _collect(ray, ref, task: Task, settings: RunSettings, t0: float) -> dict:
    try:
        return ray.get(ref)
    except ray.exceptions.WorkerCrashedError:
        return error_row(task, settings, "crash", "the worker process died (Ray: "
                         "WorkerCrashedError)", time.perf_counter() - t0)
    except ray.exceptions.TaskCancelledError:
        return error_row(task, settings, "timeout", "the task was cancelled",
                         time.perf_counter() - t0)
    except ray.exceptions.RayError as e:  # the task itself could not run
        return error_row(task, settings, "error", f"Ray: {type(e).__name__}: {e}",
                         time.perf_counter() - t0)
