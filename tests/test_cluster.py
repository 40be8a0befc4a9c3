"""Sweeps on a real dask ``LocalCluster`` of 2 worker processes: the same file as in-process,
nothing lost when a worker is killed or the whole cluster goes, one-line errors for bad setups."""

import os
import signal
import threading
import time

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from vibro.cli.main import main  # noqa: E402
from vibro.dynamics.simulate import RunConfig  # noqa: E402
from vibro.errors import VibroError  # noqa: E402
from vibro.jobs import cluster  # noqa: E402
from vibro.sweeps.config import SweepConfig  # noqa: E402
from vibro.sweeps.result import load_sweep  # noqa: E402
from vibro.sweeps.run import run_sweep  # noqa: E402

FIELDS = ("poincare", "count", "lle", "period", "status", "sim_time")


def mujoco_config(omega=(1.3, 2.0, 3.64, 4.64, 6.0), **kw) -> SweepConfig:
    """A small MuJoCo sweep, one chunk per omega: each task takes about a second."""
    run = RunConfig(engine="mujoco", coarse_dt=3e-3, transient=kw.pop("transient", 30.0), periods=10)
    return SweepConfig(run=run, omega=tuple(omega), lyapunov=True, chunk=1, **kw)


@pytest.fixture(scope="module")
def client():
    with cluster.connect(workers=2) as c:
        yield c


@pytest.fixture(scope="module")
def in_process():
    return run_sweep(mujoco_config(nthread=1), progress=False)


def assert_same(a, b):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_a_sweep_on_the_cluster_is_bit_identical_to_in_process(client, in_process, tmp_path):
    out = tmp_path / "s.npz"
    on_cluster = run_sweep(mujoco_config(), out=out, progress=False, client=client)
    assert_same(on_cluster, in_process)
    assert_same(load_sweep(out), in_process)


def first_checkpoint(out, deadline=60.0):
    start = time.monotonic()
    while not out.exists():
        assert time.monotonic() - start < deadline, "no chunk finished"
        time.sleep(0.05)


def test_a_killed_worker_loses_nothing(client, in_process, tmp_path):
    out = tmp_path / "s.npz"
    box = {}
    sweep = threading.Thread(
        target=lambda: box.update(result=run_sweep(mujoco_config(), out=out, progress=False, client=client))
    )
    sweep.start()
    first_checkpoint(out)
    busy = [w for w, keys in client.processing().items() if keys]
    assert busy, "every chunk finished before a worker could be killed"
    pids = client.run(os.getpid)
    os.kill(pids[busy[0]], signal.SIGKILL)  # its nanny starts a new worker; the task runs again
    sweep.join(timeout=300)
    assert_same(box["result"], in_process)
    assert_same(load_sweep(out), in_process)


def test_a_cluster_that_loses_every_worker_keeps_what_finished(monkeypatch, in_process, tmp_path):
    monkeypatch.setattr(cluster, "WORKER_GRACE", 1.0)
    out = tmp_path / "s.npz"
    local = distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0")
    errors = []
    with distributed.Client(local) as c:

        def sweep():
            try:
                run_sweep(mujoco_config(), out=out, progress=False, client=c)
            except VibroError as exc:
                errors.append(str(exc))

        thread = threading.Thread(target=sweep)
        thread.start()
        first_checkpoint(out)
        local.scale(0)
        thread.join(timeout=120)
    local.close()
    assert errors and "no workers" in errors[0] and "--resume" in errors[0]
    partial = load_sweep(out)
    assert 1 <= (partial.status == "ok").sum() < len(partial.status)
    # resumed here, in-process: the same file as an uninterrupted sweep
    assert_same(run_sweep(mujoco_config(nthread=1), out=out, resume=True, progress=False), in_process)


def test_workers_with_another_version_are_refused_before_any_work(client, monkeypatch):
    real = cluster.made_by
    monkeypatch.setattr(cluster, "made_by", lambda: {**real(), "vibro": "0.0.0-other"})
    with pytest.raises(VibroError, match=r"scheduler: worker tcp://.* runs vibro .*here 0\.0\.0-other"):
        cluster.check_workers(client)


def test_an_unreachable_scheduler_is_one_line_within_the_timeout(capsys, monkeypatch):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 2.0)
    start = time.monotonic()
    code = main(["sweep", "--omega", "1.3", "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "scheduler" in err and "within 2 s" in err
    assert time.monotonic() - start < 10
