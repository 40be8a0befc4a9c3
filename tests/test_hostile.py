"""Hostile input: every bad input is one line naming its field, before any work; no traceback, no
hang, no lost result, no orphan process, no file in the user's folder."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vibro.cli.main import main
from vibro.errors import VibroError
from vibro.systems.description import _evaluate

SHORT = ["--engine", "reference", "--transient", "1", "--periods", "2"]


def one_line_error(capsys, argv, field):
    """Run the CLI; it must exit 2 with one line on stderr naming ``field``, and print nothing else."""
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (argv, code, err)
    assert err.count("\n") == 1 and err.startswith("vibro: error:"), err
    assert field in err, (field, err)
    return err


# -- 1. expressions and numbers past their limits --------------------------------------------
@pytest.mark.parametrize(
    "raw, words",
    [
        ("+".join(["m1"] * 1000), "at most 1000 characters"),  # was a RecursionError
        ("(" * 300 + "m1" + ")" * 300, "not an expression"),  # nested past the parser
        ("1" + "0" * 400, "401 digits"),  # was an OverflowError
        (10**400, "401 digits"),  # as TOML or JSON reads it
        ("True", "not an expression"),  # was accepted as 1.0
        ("m1 ** m1 ** m1 ** m1 ** m1", "no finite value"),
    ],
)
def test_expressions_past_their_limits(raw, words):
    with pytest.raises(VibroError, match=words) as info:
        _evaluate(raw, {"m1": 3.0}, "mass")
    assert "\n" not in str(info.value)


def test_a_huge_integer_in_a_system_file(tmp_path, capsys):
    text = Path("vibro/systems/vibro_impact.toml").read_text().replace("m1 = 100.0", "m1 = 1" + "0" * 400)
    path = tmp_path / "big.toml"
    path.write_text(text)
    one_line_error(capsys, ["simulate", "--omega", "1.3", "--system", str(path), *SHORT], "digits")


# -- 2. files that are not what they claim --------------------------------------------------
@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    good = tmp / "good.npz"
    assert main(["sweep", "--omega", "3.6:3.7:0.05", *SHORT, "--out", str(good), "--quiet"]) == 0
    data = good.read_bytes()
    files = {
        "truncated": data[: len(data) // 2],
        "bad-crc": data[:200] + bytes([data[200] ^ 0xFF]) + data[201:],
        "text": b"omega, x2\n1.0, 0.02\n",
        "empty": b"",
    }
    paths = {}
    for name, content in files.items():
        paths[name] = tmp / f"{name}.npz"
        paths[name].write_bytes(content)
    np.savez(tmp / "other.npz", a=np.zeros(3))
    paths["not-vibro"] = tmp / "other.npz"
    return paths


@pytest.mark.parametrize("kind", ["truncated", "bad-crc", "text", "empty", "not-vibro"])
@pytest.mark.parametrize("command", ["resume", "map", "from-sweep", "basins-resume", "load"])
def test_a_bad_file_is_one_line(bad_files, kind, command, capsys, tmp_path):
    path = bad_files[kind]
    if command == "load":
        import vibro

        with pytest.raises(VibroError) as info:
            vibro.load(path)
        assert "\n" not in str(info.value)
        return
    copy = tmp_path / "x.npz"
    copy.write_bytes(path.read_bytes())
    argv = {
        "resume": ["sweep", "--omega", "3.6:3.7:0.05", *SHORT, "--out", str(copy), "--resume"],
        "map": ["map", str(copy), "--figure", str(tmp_path / "m.png")],
        "from-sweep": ["continue", "--omega-bounds", "3.6:3.7", "--from-sweep", str(copy),
                       "--out-dir", str(tmp_path)],
        "basins-resume": ["basins", "--omega", "6", "--grid", "x2=-0.05:0.03:0.04,v2=-0.5:0.5:0.5",
                          "--engine", "reference", "--out", str(copy), "--resume"],
    }[command]  # fmt: skip
    one_line_error(capsys, argv, "")


def test_a_config_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_bytes(b"omega = '1:2:0.5'\n# \xff\xfe\n")
    one_line_error(capsys, ["sweep", "--config", str(path)], "config")


# -- 3. outputs checked before the work -------------------------------------------------------
@pytest.mark.parametrize(
    "argv, field",
    [
        (["sweep", "--omega", "1:2:0.5", *SHORT, "--figure", "f.txt"], "figure"),
        (["sweep", "--omega", "1:2:0.5", *SHORT, "--classify", "/proc/x.csv"], "classify"),
        (["sweep", "--omega", "1:2:0.5", *SHORT, "--out", ""], "out"),
        (["simulate", "--omega", "1.3", *SHORT, "--out", "/proc/run.npz"], "out"),
        (["continue", "--omega-bounds", "1:2", "--omega", "1.3", "--out-dir", "/proc/x"], "out-dir"),
        (["model", "--out-dir", "/proc/x"], "out-dir"),
        (["replay", "--omega", "1.3", "--rrd", "x.txt"], "rrd"),
        (
            ["basins", "--omega", "6", "--grid", "x2=-0.05:0.03:0.04,v2=-0.5:0.5:0.5", "--figure", "b.csv"],
            "figure",
        ),
    ],
)
def test_an_output_that_cannot_be_written_is_refused_before_any_work(
    argv, field, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    one_line_error(capsys, argv, field)
    assert time.perf_counter() - start < 2.0  # refused, not computed
    assert not any(tmp_path.iterdir())  # and nothing written


def test_a_sweep_out_that_is_a_folder_strands_nothing(tmp_path, capsys):
    folder = tmp_path / "existing"
    folder.mkdir()
    one_line_error(capsys, ["sweep", "--omega", "1:2:0.5", *SHORT, "--out", str(folder)], "folder")
    assert list(tmp_path.iterdir()) == [folder] and not any(folder.iterdir())


# -- 4. sizes without bounds ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, field",
    [
        (["sweep", "--omega", "1:2:1e-15", *SHORT], "omega"),
        (["simulate", "--omega", "1.3", "--engine", "reference", "--periods", "99999999999"], "periods"),
        (["sweep", "--omega", "1:2:0.001", "--engine", "reference", "--periods", "9999999"], "periods"),
        (["basins", "--omega", "6", "--grid", "x2=-0.05:0.03:1e-15,v2=-0.5:0.5:0.5"], "grid x2"),
        (["simulate", "--omega", "1.3", "--param", "stiffness_factor=1e30"], "dt"),
    ],
)
def test_sizes_past_their_bounds(argv, field, capsys):
    start = time.perf_counter()
    one_line_error(capsys, argv, field)
    assert time.perf_counter() - start < 5.0


# -- 5. cluster addresses ------------------------------------------------------------------------
@pytest.mark.parametrize("address", ["http://x", "tcp://", "tcp://host:notaport", "", "tcp://h:99999"])
def test_a_bad_scheduler_address(address, capsys, tmp_path):
    argv = ["sweep", "--omega", "1:2:0.5", *SHORT, "--scheduler", address, "--out", str(tmp_path / "s.npz")]
    one_line_error(capsys, argv, "scheduler")


# -- 6. messages swallowed or wrong ---------------------------------------------------------
@pytest.mark.parametrize(
    "argv, words",
    [
        (["sweep", "--omega", "1:0:0.1", *SHORT], "inverted"),
        (["sweep", "--omega", "1:2:0", *SHORT], "step must be > 0"),
        (["basins", "--omega", "6", "--samples", "4", "--box", ""], "box: empty"),
        (["simulate", "--omega", "1.3", *SHORT, "--param", "a2=1e300"], "orders of magnitude"),
    ],
)
def test_the_specific_message_stands(argv, words, capsys):
    one_line_error(capsys, argv, words)


# -- 7. silently accepted ---------------------------------------------------------------------
def test_an_empty_system_is_not_the_default(capsys):
    one_line_error(capsys, ["simulate", "--omega", "1.3", "--system", "", *SHORT], "system")


def test_a_system_name_too_long_for_the_file_system(capsys):
    # found by the property test: os.stat raised ENAMETOOLONG through load_system
    one_line_error(capsys, ["simulate", "--omega", "1.3", "--system", "1" * 400, *SHORT], "system")


def test_follow_refuses_a_cluster(capsys, tmp_path):
    argv = ["sweep", "--omega", "1:2:0.5", *SHORT, "--follow", "up", "--workers", "1"]
    one_line_error(capsys, [*argv, "--out", str(tmp_path / "s.npz")], "follow")


def test_a_step_far_above_the_system_is_refused_or_warned(capsys):
    one_line_error(capsys, ["simulate", "--omega", "1.3", "--dt", "0.002"], "dt")
    code = main(
        ["simulate", "--omega", "1.3", "--transient", "1", "--periods", "1", "--dt", "5e-4", "--json"]
    )
    err = capsys.readouterr().err
    assert code == 0 and err.count("\n") == 1 and err.startswith("vibro: warning: dt = 0.0005 s is 20x")


def test_mujoco_writes_no_log_into_the_working_folder(tmp_path):
    # a run that diverges makes MuJoCo warn; its log goes to vibro's own file
    log = tmp_path / "cache" / "mujoco.log"
    env = {**os.environ, "VIBRO_MUJOCO_LOG": str(log)}
    work = tmp_path / "work"
    work.mkdir()
    argv = [sys.executable, "-m", "vibro", "simulate", "--omega", "1.3", "--transient", "1", "--periods", "1"]
    argv += ["--initial-state", "0,0,0,1e6", "--coarse-dt", "none"]
    run = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True)
    assert "diverged" in run.stdout, run.stdout + run.stderr
    assert not any(work.iterdir()) and "unstable" in log.read_text()
    assert "WARNING" not in run.stderr


# -- 8. no orphans -------------------------------------------------------------------------------
def test_workers_die_with_a_killed_coordinator(tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "s.npz"
    argv = [sys.executable, "-m", "vibro", "sweep", "--engine", "reference", "--omega", "0.5:7:0.01"]
    argv += ["--lyapunov", "--chunk", "2", "--threads", "2", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(argv, stderr=subprocess.DEVNULL)
    coordinator = psutil.Process(proc.pid)
    deadline = time.monotonic() + 60
    while len(workers := coordinator.children(recursive=True)) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(workers) >= 2, "the sweep never started its workers"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    gone, alive = psutil.wait_procs(workers, timeout=5)
    assert not alive, [p.pid for p in alive]


# -- the campaign of issue #23 on main after the plan phase: each class it found ------------------
@pytest.mark.parametrize(
    "argv, field",
    [
        (["simulate", "--omega", "1.3", *SHORT, "--out", "a" * 300 + ".npz"], "out"),  # was ENAMETOOLONG
        (["model", "--out-dir", "a" * 300], "out-dir"),
        (["model", "--out-dir", ""], "out-dir"),  # was the working folder: Path("") is "."
        (["continue", "--omega-bounds", "3.6:3.62", "--omega", "3.61", "--out-dir", ""], "out-dir"),
        (["compare", "--omega", "3.6", "--variants", "reference", "--out-dir", ""], "out-dir"),
        (
            ["replay", "--omega", "1.3", "--engines", "reference", "--rrd", "r.rrd", "--out-dir", ""],
            "out-dir",
        ),
        (
            ["sweep", "--omega", "1:2:0.5", *SHORT, "--param", "B=0.02:0.03:0.01", "--figure", "f.png"],
            "figure",
        ),
        (
            ["sweep", "--omega", "1:2:0.5", *SHORT, "--param", "B=0.02:0.03:0.01", "--classify", "f.csv"],
            "classify",
        ),
    ],
)
def test_an_output_path_is_refused_before_any_work(argv, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    one_line_error(capsys, argv, field)
    assert time.perf_counter() - start < 2.0 and not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "argv, field",
    [
        (["simulate", "--omega", "1.3", "--engine", "reference", "--transient", "1e12"], "transient"),
        (["simulate", "--omega", "1.3", *SHORT, "--lyapunov", "--lyapunov-time", "1e12"], "lyapunov-time"),
        (["simulate", "--omega", "1e9", "--transient", "1", "--periods", "2"], "omega"),  # steps of T / 4
        (["simulate", "--omega", "1.3", *SHORT, "--sample-dt", "1e300"], "sample-dt"),
        (
            ["simulate", "--omega", "1.3", "--transient", "1", "--periods", "2", "--coarse-dt", "1e300"],
            "coarse-dt",
        ),
        (["sweep", "--omega", "3.6", *SHORT, "--extend", "999999999"], "extend"),
        (["basins", "--omega", "6", "--samples", "4", *SHORT, "--extend", "999999999"], "extend"),
        (["sweep", "--omega", "3.6:3.7:0.05", "--param", "mujoco.dt=1e-9:1e-5:1e-9"], "dt"),
        (["sweep", "--omega", "3.6", *SHORT, "--workers", "99999"], "workers"),
    ],
)
def test_a_run_longer_than_its_bounds(argv, field, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    one_line_error(capsys, argv, field)
    assert time.perf_counter() - start < 5.0


def test_a_system_that_is_not_a_file(capsys):
    one_line_error(capsys, ["simulate", "--omega", "1.3", "--system", "/dev/zero", *SHORT], "not a file")


@pytest.mark.parametrize(
    "argv, field",
    [
        (
            ["basins", "--omega", "6", "--samples", "2", *SHORT, "--seed", "-1"],
            "seed",
        ),  # was numpy's ValueError
        (["compare", "--omega", "3.6", "--variants", "reference,reference"], "variants"),
        (["replay", "--omega", "1.3", "--engines", "reference,", "--rrd", "r.rrd"], "engines"),
    ],
)
def test_a_value_the_options_accepted_and_the_work_refused(argv, field, capsys):
    one_line_error(capsys, argv, field)


def test_the_direct_solref_form_is_a_value_not_an_option(capsys):
    # --solref -1000,-10 (the documented -STIFFNESS,-DAMPING) was "expected one argument"
    argv = ["simulate", "--omega", "1.3", "--transient", "0.5", "--periods", "1", "--json"]
    assert main([*argv, "--solref", "-1000,-10"]) == 0
    assert main([*argv, "--solref", "obstacle=-1000,-10", "--initial-state", "-0.01,0,0,0"]) == 0


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda v: v.RunConfig(model="x"), "model"),  # was an AttributeError
        (
            lambda v: v.SweepConfig(run=v.RunConfig(engine="reference"), omega=(1.0,), min_points=1.5),
            "min-points",
        ),
        (lambda v: v.RunConfig(omega=True), "omega"),
        (lambda v: v.ModelOptions(contact_damping="x"), "contact-damping"),
        (lambda v: v.ModelOptions(solref=(True, 1)), "solref"),  # was read as 1.0
        (lambda v: v.SweepConfig(run=v.RunConfig(engine="reference"), omega=(1.0,), chunk="x"), "chunk"),
        (lambda v: v.SweepConfig(run="x", omega=(1.0,)), "run"),
        (lambda v: v.load(5), "result file"),
        (lambda v: v.simulate(omega=1.3, engine="reference", initial_state=5), "initial-state"),
        (lambda v: v.load_system(None), "system"),
        (lambda v: v.sweep(omega="3.6", engine="reference", client="tcp://x:8786", progress=False), "client"),
        (lambda v: v.continue_orbits(v.Family(), np.zeros(3), 3.61, bounds=(3.6, 3.62)), "state"),
        (
            lambda v: v.continue_orbits(v.Family(), np.zeros(4), 3.61, bounds=(3.6, 3.62), max_step=0),
            "max-step",
        ),
    ],
)
def test_a_python_value_of_the_wrong_kind_is_one_line(make, field):
    import vibro

    with pytest.raises(VibroError, match=field) as info:
        make(vibro)
    assert "\n" not in str(info.value)
