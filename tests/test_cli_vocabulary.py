"""One CLI vocabulary: every subcommand spells a shared concept the same way (the parser walked),
an existing output is refused without --force, and the initial state is given by the system's
state names on every command that takes one."""

import argparse
import re
from pathlib import Path

import pytest

from vibro.cli import main as cli
from vibro.cli.args import path_arg
from vibro.cli.main import FOLDER_FILES, OUTPUTS, build_parser, main

# concept -> its one option name, on every command that has the concept
CONCEPTS = {
    "result file": "--out",
    "folder of results": "--out-dir",
    "figure": "--figure",
    "Rerun recording": "--rrd",
    "initial state": "--initial-state",
    "no progress or summary": "--quiet",
    "write over outputs": "--force",
    "continue an interrupted run": "--resume",
    "the system": "--system",
    "a parameter": "--param",
    "excitation frequency": "--omega",
}
# what each kind of output (``vibro.cli.main.OUTPUTS``) is called
OUTPUT_NAMES = {
    "npz": CONCEPTS["result file"],
    "dir": CONCEPTS["folder of results"],
    "figure": CONCEPTS["figure"],
    "rrd": CONCEPTS["Rerun recording"],
    "csv": "--classify",
}
INPUTS = {"--config", "--model", "--from-sweep"}  # the path-valued options that are read, not written
LONG = {"simulate", "replay", "sweep", "basins", "continue", "compare", "figures"}  # minutes, not seconds
WITH_STATE = {"simulate", "replay", "sweep", "basins", "continue"}


def subparsers() -> dict[str, argparse.ArgumentParser]:
    (sub,) = (a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """The visible options (the renamed ones' old names are hidden) by their name."""
    return {
        a.option_strings[0]: a for a in parser._actions if a.option_strings and a.help != argparse.SUPPRESS
    }


COMMANDS = subparsers()


def test_every_command_is_walked():
    assert set(COMMANDS) == set(OUTPUTS) == {*LONG, "model", "map"}


@pytest.mark.parametrize("command", COMMANDS)
def test_outputs_are_named_by_their_kind(command):
    """--out a result file, --out-dir a folder, --figure a figure; every written path is in OUTPUTS."""
    opts = options(COMMANDS[command])
    for option, kind in OUTPUTS[command].items():
        assert f"--{option}" == OUTPUT_NAMES[kind], (command, option, kind)
        assert f"--{option}" in opts, (command, option)
    assert not [name for name, a in opts.items() if a.type is Path], "path options are path_arg: '' refused"
    written = {name for name, a in opts.items() if a.type is path_arg} - INPUTS
    assert written == {f"--{option}" for option in OUTPUTS[command]}, command
    for name, action in opts.items():
        if action.metavar == "DIR":
            assert name == "--out-dir", (command, name)
    assert ("--out-dir" in opts) == (command in FOLDER_FILES)


@pytest.mark.parametrize("command", COMMANDS)
def test_shared_options(command):
    opts = options(COMMANDS[command])
    state = {name for name, a in opts.items() if "state" in a.dest}
    assert state == ({"--initial-state"} if command in WITH_STATE else set()), command
    if command in WITH_STATE:
        metavar = opts["--initial-state"].metavar
        assert metavar == "NAME=VALUE,..." and "state labels" in opts["--initial-state"].help
    assert ("--quiet" in opts) == (command in LONG), command
    assert "--force" in opts, command  # every command writes something
    for name, action in opts.items():
        assert not re.search(r"\b[QXV]\d", str(action.metavar)), (command, name, action.metavar)
        if ":" in str(action.metavar):  # a range of values, or an interval's bounds
            assert re.search(r"START:STOP:STEP|LO:HI", action.metavar), (command, name)
            assert "LO:HI" not in action.metavar or name.endswith("-bounds") or name == "--box"


def test_no_two_commands_spell_a_concept_differently():
    spelled: dict[str, set[str]] = {}
    for parser in COMMANDS.values():
        for name, action in options(parser).items():
            spelled.setdefault(action.dest, set()).add(name)
    assert {dest: names for dest, names in spelled.items() if len(names) > 1} == {}
    for concept, name in CONCEPTS.items():
        assert spelled[name[2:].replace("-", "_")] == {name}, concept


@pytest.mark.parametrize(
    "command, old, new",
    [
        ("model", "--out", "--out-dir"),
        ("replay", "--out", "--out-dir"),
        ("figures", "--out", "--out-dir"),
        ("compare", "--out", "--out-dir"),
        ("continue", "--out", "--out-dir"),
        ("map", "--out", "--figure"),
        ("basins", "--state", "--initial-state"),
        ("continue", "--state", "--initial-state"),
        ("continue", "--omega-range", "--omega-bounds"),
        ("continue", "--param-range", "--param-bounds"),
    ],
)
def test_an_old_name_still_works_with_one_line(command, old, new, recwarn):
    hidden = {a.option_strings[0]: a for a in COMMANDS[command]._actions if a.help == argparse.SUPPRESS}
    action = hidden[old]
    assert action.dest == options(COMMANDS[command])[new].dest
    action(COMMANDS[command], argparse.Namespace(), "x", old)
    (warning,) = recwarn.list
    assert str(warning.message) == f"{old} is now {new} for this command (the old name goes in 0.4)"


def test_an_old_name_is_one_warning_line_and_runs(tmp_path, capsys):
    assert main(["model", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err == "vibro: warning: --out is now --out-dir for this command (the old name goes in 0.4)\n"
    assert (tmp_path / "scene.xml").exists()


# -- an existing output --------------------------------------------------------------------------
SIMULATE = ["simulate", "--engine", "reference", "--omega", "1.3", "--transient", "1", "--periods", "2"]


def refused(capsys, argv: list[str], field: str, path) -> str:
    """The one line of ``argv``'s refusal to write over ``path``."""
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"vibro: error: {field}: {str(path)!r} exists; give ") and "--force" in err
    return err


def test_an_existing_file_is_refused_without_force(tmp_path, capsys):
    out = tmp_path / "run.npz"
    out.write_bytes(b"keep")
    refused(capsys, [*SIMULATE, "--out", str(out)], "out", out)
    assert out.read_bytes() == b"keep"
    assert main([*SIMULATE, "--out", str(out), "--force", "--quiet"]) == 0
    assert out.read_bytes() != b"keep" and capsys.readouterr().out == ""


def test_an_existing_figure_is_refused_before_the_sweep_is_read(tmp_path, capsys):
    figure = tmp_path / "map.png"
    figure.write_bytes(b"keep")
    refused(capsys, ["map", str(tmp_path / "none.npz"), "--figure", str(figure)], "figure", figure)


def test_a_folder_is_refused_when_a_file_it_would_write_exists(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("not written by model")
    assert main(["model", "--out-dir", str(tmp_path)]) == 0  # other files are left alone
    capsys.readouterr()
    refused(capsys, ["model", "--out-dir", str(tmp_path)], "out-dir", tmp_path / "vibro-impact.xml")
    assert main(["model", "--out-dir", str(tmp_path), "--force"]) == 0
    capsys.readouterr()
    (tmp_path / "bifurcations.csv").write_text("keep")
    argv = ["continue", "--omega-bounds", "1:2", "--omega", "1.3", "--out-dir", str(tmp_path)]
    refused(capsys, argv, "out-dir", tmp_path / "bifurcations.csv")
    argv = ["replay", "--omega", "1.3", "--engines", "reference", "--rrd", str(tmp_path / "r.rrd")]
    (tmp_path / "reference.npz").write_text("keep")
    refused(capsys, [*argv, "--out-dir", str(tmp_path)], "out-dir", tmp_path / "reference.npz")
    (tmp_path / "compare.csv").write_text("keep")
    refused(
        capsys, ["compare", "--omega", "1.3", "--out-dir", str(tmp_path)], "out-dir", tmp_path / "compare.csv"
    )


def test_the_figures_folder_is_its_own(tmp_path, capsys):
    (tmp_path / "anything.txt").write_text("keep")
    refused(capsys, ["figures", "--out-dir", str(tmp_path)], "out-dir", tmp_path / "anything.txt")


def test_an_existing_sweep_is_refused_without_resume_or_force(tmp_path, capsys):
    out = tmp_path / "s.npz"
    out.write_bytes(b"keep")
    argv = ["sweep", "--omega", "1:2:0.5", "--engine", "reference", "--out", str(out)]
    assert "give --resume to continue it or --force to write over it" in refused(capsys, argv, "out", out)
    (tmp_path / "s_up.npz").write_bytes(b"keep")
    refused(capsys, [*argv, "--follow", "both"], "out", tmp_path / "s_up.npz")


# -- the initial state by the system's names -------------------------------------------------------
class Captured(Exception):
    """Raised in place of the work, carrying the initial state the command built."""


STATE_COMMANDS = {
    "simulate": (
        [*SIMULATE],
        ("vibro.cli.main", "simulate", lambda config: config.initial_state),
    ),
    "replay": (
        ["replay", "--omega", "1.3", "--engines", "reference", "--rrd", "r.rrd"],
        ("vibro.cli.main", "simulate", lambda config: config.initial_state),
    ),
    "sweep": (
        ["sweep", "--omega", "1:2:0.5", "--engine", "reference", "--out", "s.npz"],
        ("vibro.cli.sweep", "run_sweep", lambda config, **kw: config.run.initial_state),
    ),
    "basins": (
        ["basins", "--omega", "1.3", "--grid", "x2=0:0.01:0.01,v2=0:0.1:0.1", "--engine", "reference"],
        ("vibro.cli.basins", "run_basins", lambda config, **kw: config.sweep.run.initial_state),
    ),
    "continue": (
        ["continue", "--omega-bounds", "1:2", "--omega", "1.3", "--out-dir", "orbits"],
        ("vibro.orbits.continuation.switching", "continue_orbits", lambda family, state, *a, **kw: state),
    ),
}


@pytest.mark.parametrize("command", STATE_COMMANDS)
@pytest.mark.parametrize(
    "given", ["x1=0.01,v1=-0.02", "x1'=-0.02,x1=0.01", "0.01,-0.02,0,0"], ids=["names", "labels", "values"]
)
def test_the_initial_state_by_names(command, given, monkeypatch, tmp_path):
    """The same state vector on every command, by names, by labels or as all values in order."""
    import importlib

    monkeypatch.chdir(tmp_path)
    argv, (module, attribute, state_of) = STATE_COMMANDS[command]

    def stand_in(*args, **kwargs):
        raise Captured(tuple(float(v) for v in state_of(*args, **kwargs)))

    monkeypatch.setattr(importlib.import_module(module), attribute, stand_in)
    monkeypatch.setattr(cli, "_display_available", lambda: False)
    if command == "basins" and given == "0.01,-0.02,0,0":  # x2 and x2' are the grid's
        assert main([*argv, "--initial-state", given]) == 2
        return
    with pytest.raises(Captured) as info:
        main([*argv, "--initial-state", given])
    assert info.value.args[0] == (0.01, -0.02, 0.0, 0.0)


@pytest.mark.parametrize("command", STATE_COMMANDS)
@pytest.mark.parametrize("given", ["y1=0", "x1=abc", "x1=0,x1'=1,v1=2", "1,2"])
def test_a_bad_initial_state_is_one_line(command, given, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv, _ = STATE_COMMANDS[command]
    assert main([*argv, "--initial-state", given]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("vibro: error: initial-state")
    if given == "y1=0":
        assert err.endswith("has no state component 'y1'; accepted: x1, x1', x2, x2', v1, v2\n")
    assert not list(tmp_path.iterdir())  # refused before any work
