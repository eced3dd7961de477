"""Executors: send :class:`~benchmarks.runner.cells.CellTask` s to workers, hand back results as they finish.

- ``local``: one process per worker (``--workers N``, default the core count). ``N == 1`` runs cells in
  this process. Workers are *spawned*, not forked: the parent has already run torch (the shared RAE) and
  forking a process that has started OpenMP threads can deadlock the child.
- ``ray``: each cell is a Ray task (``num_cpus=1``) on ``ray.init(address=...)`` or, without an address, a
  local Ray instance with ``--workers`` CPUs. The results directory must be on storage every node sees.
  :func:`connect` joins the cluster before the run writes anything (no cluster: one line, nothing
  written); every task gets the driver's cache root through Ray's ``runtime_env`` (:func:`cell_env`), so
  a worker started from a shell without ``VOILA_CACHE`` still reads the driver's RAE and demos.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeVar

from benchmarks.runner.cells import CellResult, CellTask, run_cell

BACKENDS = ("local", "ray")
T = TypeVar("T")
R = TypeVar("R")


class BackendError(RuntimeError):
    """The backend cannot start (e.g. no Ray cluster at ``--address``); the message says what to do."""

OnResult = Callable[[CellResult], None]


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def _crashed(task: CellTask, err: BaseException) -> CellResult:
    return CellResult(task.cell_id, "failed", error=f"worker crashed: {type(err).__name__}: {err}".splitlines()[0])


PARENT_POLL_S = 1.0
"""How often a spawned worker checks that the process that started it is still alive [s]."""


WORKER_STOP_S = 5.0
"""How long an interrupted run waits for a terminated worker before killing it [s]."""


def _exit_with_parent(parent_pid: int) -> None:
    """Worker initializer: end this worker when its parent is gone (the driver killed, even by SIGKILL).
    Without it a killed driver left its workers running their cells to the end, holding the cores.
    The cell it was running stays unpublished and its lock goes stale, so the next run redoes it.

    A worker ignores SIGINT: Ctrl-C in a terminal reaches the whole process group, and the parent alone
    decides what stops (it terminates the workers, :func:`_stop_workers`); a worker that took the
    KeyboardInterrupt itself ended its cell while the pool handed it the next one."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)  # no cleanup: the parent that would collect results is gone

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def run_in_processes(fn: Callable[[T], R], tasks: Iterable[T], workers: int, on_result: Callable[[R], None],
                     crashed: Callable[[T, BaseException], R]) -> list[R]:
    """``fn`` over ``tasks`` in ``workers`` spawned processes (1: in this process), ``on_result`` as each ends.

    A worker that dies (e.g. BrokenProcessPool when it is killed) yields ``crashed(task, err)``, so one lost
    task never stops the others; a worker whose parent dies ends itself (:func:`_exit_with_parent`). Used
    by the suites (cells) and the budget curves (runs).
    """
    tasks = list(tasks)
    results: list[R] = []
    if workers <= 1:
        for task in tasks:
            results.append(fn(task))
            on_result(results[-1])
        return results
    _quiet_resource_tracker()
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_exit_with_parent,
                               initargs=(os.getpid(),))
    try:
        futures = {pool.submit(fn, task): task for task in tasks}
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as err:
                result = crashed(futures[future], err)
            results.append(result)
            on_result(result)
    except BaseException:  # Ctrl-C, SIGTERM: no queued task starts, running ones end now
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True)
    return results


QUIET_TRACKER = "ignore:resource_tracker:UserWarning"
"""A warnings filter for multiprocessing's resource tracker (a process of its own, started with the pool): a
worker terminated while it held a queue's lock leaves that semaphore for the tracker to remove, which it does,
with a warning per run that reads like a fault. Only that message is filtered."""


def _quiet_resource_tracker() -> None:
    """Add :data:`QUIET_TRACKER` to ``PYTHONWARNINGS`` before the pool starts the tracker (it reads it then)."""
    current = os.environ.get("PYTHONWARNINGS", "")
    if QUIET_TRACKER not in current.split(","):
        os.environ["PYTHONWARNINGS"] = ",".join(filter(None, [current, QUIET_TRACKER]))


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel every queued task and end the workers: SIGTERM, then SIGKILL after :data:`WORKER_STOP_S`.
    A cell a worker was running stays in ``runs/.partial/`` with a lock whose process is gone, so the next
    run of the same command redoes it; finished cells are already published."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor has no public handle on them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + WORKER_STOP_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(1.0)
    # with its workers gone the executor's manager thread finds the pool broken and closes its queues: wait
    # for that (bounded), or their semaphores outlive the run and the resource tracker warns at exit
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(WORKER_STOP_S)


def run_local(tasks: Iterable[CellTask], workers: int, on_result: OnResult) -> list[CellResult]:
    return run_in_processes(run_cell, tasks, workers, on_result, _crashed)


def cell_env() -> dict[str, str]:
    """Environment variables every Ray task gets (``runtime_env={"env_vars": ...}``): the driver's
    ``VOILA_*`` settings, with ``VOILA_CACHE`` set to the driver's cache root (absolute) even when the
    driver relies on the default. The experiment config itself travels inside each pickled :class:`CellTask`."""
    from core.cache import cache_root

    env = {k: v for k, v in os.environ.items() if k.startswith("VOILA_")}
    env["VOILA_CACHE"] = str(cache_root().resolve())
    return env


def connect(backend: str, workers: int, address: str | None = None) -> Callable[[], None]:
    """Start or join the backend before any work; returns the function that shuts it down again.

    Raises :class:`BackendError` (one line) when Ray is not installed or no cluster answers at ``address``.
    """
    if backend != "ray":
        return lambda: None
    try:
        import ray
    except ImportError:
        raise BackendError("--backend ray needs the cluster extra: pip install -e '.[cluster]'") from None
    if ray.is_initialized():
        return lambda: None
    try:
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=True)
    except (ConnectionError, RuntimeError, ValueError) as err:
        reason = str(err).splitlines()[0].rstrip(".") if str(err) else type(err).__name__
        raise BackendError(f"cannot start Ray at --address {address or '(local)'}: {reason}; start a cluster "
                           "with `ray start --head` on this node, or drop --address for a local Ray") from None
    return ray.shutdown


def run_ray(tasks: Iterable[CellTask], workers: int, on_result: OnResult, address: str | None = None) -> list[CellResult]:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--backend ray needs the cluster extra: pip install -e '.[cluster]'") from None
    tasks = list(tasks)
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=True)
    remote = ray.remote(num_cpus=1, max_retries=0, runtime_env={"env_vars": cell_env()})(run_cell)
    pending = {remote.remote(task): task for task in tasks}
    results: list[CellResult] = []
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            ref = done[0]
            task = pending.pop(ref)
            try:
                result = ray.get(ref)
            except Exception as err:  # RayTaskError, WorkerCrashedError, ...
                result = _crashed(task, err)
            results.append(result)
            on_result(result)
    except BaseException:  # Ctrl-C, SIGTERM: stop the cluster's tasks of this run, not just the driver
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()
    return results


def execute(tasks: Iterable[CellTask], backend: str, workers: int, on_result: OnResult,
            address: str | None = None) -> list[CellResult]:
    if backend == "local":
        return run_local(tasks, workers, on_result)
    if backend == "ray":
        return run_ray(tasks, workers, on_result, address=address)
    raise ValueError(f"unknown backend {backend!r}; use one of {BACKENDS}")
