"""Sweeps on a ``dask.distributed`` cluster: an existing scheduler, or a ``LocalCluster``.

What travels to a worker is the sweep configuration and the chunk's indices, never a model
file: each worker builds its engine from its own installed vibro (whose MJCF is package data).
So every worker must run the same vibro, MuJoCo and NumPy as this machine; ``connect`` checks
that before any work is sent. A ``RunConfig.model_path`` must be readable on the workers too
(a point whose model a worker cannot read fails with that message, and is not lost: fix and
``--resume``).

Each chunk is one task (``vibro.sweeps.run.compute_chunk``, on one thread); ``computed_on`` runs any
task function, and imports nothing of the sweeps. A worker that dies
takes its tasks with it; the scheduler runs them again elsewhere, and since a point's result
depends on nothing but its configuration, the file comes out the same. If every worker is
gone for ``WORKER_GRACE`` s the sweep stops with a one-line error, keeping what finished.
"""

from __future__ import annotations

import itertools
import logging
import os
import re
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import TypeVar

from vibro._version import made_by
from vibro.errors import VibroError

CONNECT_TIMEOUT = 10.0  # s to reach a scheduler and see its first worker
WORKER_GRACE = 30.0  # s a sweep waits on a cluster with no workers before it stops
MAX_WORKERS_PER_CORE = 4  # a LocalCluster's processes per core, at most
POLL = 1.0  # s between checks of the cluster while waiting on chunks
IN_FLIGHT_PER_WORKER = 4  # tasks queued per worker
ADDRESS = re.compile(r"((tcp|tls)://)?(?P<host>\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})")
T = TypeVar("T")  # a task
R = TypeVar("R")  # its result


def versions() -> dict[str, str]:
    """The package versions a worker must share with the coordinator."""
    return {key: made_by()[key] for key in ("vibro", "mujoco", "numpy")}


@contextmanager
def connect(
    *, scheduler: str | None = None, workers: int | None = None, timeout: float | None = None
) -> Iterator:
    """A ``distributed.Client`` of the scheduler at ``scheduler``, or of a new ``LocalCluster``
    of ``workers`` single-threaded worker processes; closed (and the cluster shut) on exit.
    timeout: s to reach the scheduler and see a worker (None: CONNECT_TIMEOUT)."""
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    if scheduler is not None:
        check_address(scheduler)
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise VibroError("scheduler: dask.distributed is not installed; pip install 'vibro[dask]'") from None
    cluster = None
    if scheduler is None:
        if workers is None or workers < 1:
            raise VibroError(f"workers: must be an integer >= 1, got {workers}")
        most = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
        if workers > most:
            raise VibroError(f"workers: {workers} processes on {os.cpu_count()} cores; at most {most}")
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        scheduler = cluster.scheduler_address
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except Exception as exc:  # distributed raises OSError, TimeoutError, ValueError, ... for an address
        if cluster is not None:
            cluster.close()
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise VibroError(f"scheduler: cannot reach {scheduler} within {timeout:g} s ({reason})") from None
    try:
        check_workers(client, timeout=timeout)
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def check_address(address: str) -> None:
    """Refuse, in one line, a scheduler address that is not [tcp:// or tls://]HOST:PORT."""
    match = ADDRESS.fullmatch(address.strip())
    if match is None or not 0 < int(match["port"]) < 65536:
        raise VibroError(f"scheduler: expected tcp://HOST:PORT (or tls://, or HOST:PORT), got {address!r}")


def check_workers(client, *, timeout: float = CONNECT_TIMEOUT) -> None:
    """Wait up to timeout s for a worker; every worker must run this machine's ``versions``."""
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        address = client.scheduler.address
        raise VibroError(f"scheduler: no worker joined {address} within {timeout:g} s") from None
    here = versions()
    for address, theirs in client.run(versions).items():
        if theirs != here:
            diff = ", ".join(f"{k} {theirs.get(k)} (here {v})" for k, v in here.items() if theirs.get(k) != v)
            raise VibroError(f"scheduler: worker {address} runs {diff}; install the same versions there")


def computed_on(
    client,
    compute: Callable[[T], R],
    tasks: Iterable[T],
    *,
    key: Callable[[T], str],
    grace: float | None = None,
) -> Iterator[R]:
    """Yield ``compute(task)`` of every task as the cluster finishes them, in any order.

    compute: a picklable function of one task, run on one thread of a worker; key: each task's
    unique name on the scheduler; grace: s without workers before it gives up (None: WORKER_GRACE).
    """
    from distributed import wait

    grace = WORKER_GRACE if grace is None else grace
    queue = iter(tasks)
    pending: set = set()

    def submit(count: int) -> None:
        for task in itertools.islice(queue, count):
            pending.add(client.submit(compute, task, key=key(task), pure=False))

    alone_since = None
    try:
        submit(_in_flight(client))
        while pending:
            try:
                done, _ = wait(pending, timeout=POLL, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for future in done:
                pending.discard(future)
                yield _result(future)
            submit(_in_flight(client) - len(pending))
            if client.scheduler_info().get("workers"):
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since > grace:
                raise VibroError(
                    f"scheduler: the cluster has had no workers for {grace:g} s; "
                    f"{len(pending)} chunks left undone (finished ones are saved: --resume continues)"
                )
    finally:
        client.cancel(list(pending))


def _in_flight(client) -> int:
    """Tasks kept on the cluster at once: enough to keep every worker busy, and few enough that
    the coordinator's and the scheduler's memory do not grow with the grid."""
    workers = client.scheduler_info().get("workers", {})
    return IN_FLIGHT_PER_WORKER * max(len(workers), 1)


def _result(future):
    from distributed import KilledWorker

    try:
        result = future.result()
    except KilledWorker:
        raise VibroError(
            f"scheduler: task {future.key} killed every worker that ran it; finished chunks are "
            "saved (--resume continues)"
        ) from None
    future.release()
    return result
