"""Tasks on all cores: one single-threaded worker process per core (``in_processes``), which a
Ctrl-C or a kill of the coordinator terminates at once."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any


def in_processes(
    compute: Callable[..., Any],
    tasks: list[Any],
    bar,
    *,
    nthread: int,
    size: Callable[[Any], int],
):
    """Yield ``compute(task, nthread=..., on_finish=...)`` for each task as it finishes: here (one
    task, or one core: the engine on ``nthread`` threads), else in one single-threaded worker
    process per core, which a Ctrl-C or a kill terminates at once. ``size(task)``: its points,
    for the progress bar."""
    workers = min(nthread or os.cpu_count() or 1, len(tasks))
    if workers <= 1:
        for task in tasks:
            yield compute(task, nthread=nthread, on_finish=bar.update)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # fork (Linux) needs no ``if __name__ == "__main__"`` guard in the caller's script
    context = multiprocessing.get_context("fork" if sys.platform == "linux" else "spawn")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(compute, task, nthread=1): task for task in tasks}
        for future in as_completed(futures):
            done = future.result()
            bar.update(size(futures[future]))
            yield done
    except BaseException:  # Ctrl-C, a kill, an error: stop the tasks in flight now
        _terminate(pool)
        raise
    pool.shutdown(wait=True)


def _terminate(pool) -> None:
    """Kill a ProcessPoolExecutor's workers (``terminate_workers`` from Python 3.14) without
    waiting for their chunks, then join its manager thread."""
    from concurrent.futures import process as futures_process

    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=2.0)
        if process.is_alive():
            process.kill()
    if manager is not None:
        manager.join(timeout=5.0)
        if not manager.is_alive():
            # Python < 3.14 wakes every pool's manager at exit through a pipe that a pool whose
            # workers were killed may have closed ("Exception ignored ... Bad file descriptor")
            futures_process._threads_wakeups.pop(manager, None)


def _worker_init(coordinator: int) -> None:
    """Worker processes leave Ctrl-C to the coordinator, which keeps what has finished, die at
    once when it terminates them (not its handlers: the default SIGTERM), and die with it, even
    of a SIGKILL (Linux: the kernel's parent-death signal)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform == "linux":
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != coordinator:  # it died before the signal was armed
        os._exit(1)
