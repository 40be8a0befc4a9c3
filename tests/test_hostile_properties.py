"""Property-based hostile input (hypothesis): random system files and random argument strings of
every subcommand end in exit code 0, 1 or 2 with at most one error line, never a traceback, and
within seconds."""

import time

import hypothesis.strategies as st
from hypothesis import HealthCheck, given, settings

from vibro.cli.main import main
from vibro.errors import VibroError
from vibro.systems.description import parse_system

# numbers and texts a user (or a fuzzer) types where a number or a range goes
NUMBERS = st.sampled_from(
    ["", " ", "0", "-1", "1e-300", "1e300", "1e400", "nan", "inf", "-inf", "abc", "1,", ",", "1:2", "1:0:0.1",
     "1:2:0", "1:2:-1", "0:1:1e-20", "1e999:2:1", "１", "1_0", "0x10", "True", "--", "1" * 400]
)  # fmt: skip
# and where a MuJoCo setting, a stop's setting, a state by names or a name goes
SETTINGS = st.sampled_from(
    ["-1000,-10", "0.02,1", "obstacle=0.02,1", "nostop=0.02,1", "=0.02,1", "obstacle=", "1e-6,1",
     "0.9,0.95,0.001,0.5,2", "obstacle=0.9,0.95,0.001,0.5,2", "mujoco.timeconst=0.001:0.002:0.001",
     "mujoco.timeconst=1e-6:1e-5:1e-6", "mujoco.integrator=Euler,RK4", "mujoco.integrator=Euler,Euler",
     "mujoco.dt=1e-9:1e-5:1e-9", "mujoco.foo=1:2:1", "x2=0.01,v2=0.1", "x2'=0.1", "x9=1", "x2=nan",
     "x2=1,x2=2", "discrete", "Euler", "RK4", "é", "a" * 300]
)  # fmt: skip
TEXTS = st.one_of(NUMBERS, SETTINGS, st.text(max_size=20))
SAFE = ["--engine", "reference", "--transient", "0.5", "--periods", "2"]  # a legal run stays short

OPTIONS = {
    "simulate": [
        "--omega",
        "--transient",
        "--periods",
        "--dt",
        "--coarse-dt",
        "--sample-dt",
        "--lyapunov-time",
        "--initial-state",
        "--param",
        "--system",
        "--obstacle",
        "--integrator",
        "--speed",
        "--solref",
        "--solimp",
    ],
    "sweep": [
        "--omega",
        "--transient",
        "--periods",
        "--dt",
        "--coarse-dt",
        "--tol",
        "--min-points",
        "--min-time",
        "--extend",
        "--chunk",
        "--threads",
        "--initial-state",
        "--param",
        "--system",
        "--follow",
        "--speed",
        "--solref",
        "--solimp",
        "--integrator",
        "--extend",
    ],
    "basins": [
        "--omega",
        "--grid",
        "--box",
        "--samples",
        "--initial-state",
        "--transient",
        "--periods",
        "--seed",
        "--dt",
        "--chunk",
        "--solref",
        "--integrator",
        "--extend",
    ],
    "continue": [
        "--omega-bounds",
        "--omega",
        "--initial-state",
        "--period",
        "--max-period",
        "--max-step",
        "--param",
    ],
}  # fmt: skip (compare and replay run minutes when legal: their bad input has tests of its own)
REQUIRED = {"simulate": ["--omega", "1.3"], "sweep": ["--omega", "3.6:3.7:0.05"], "basins": ["--omega", "6"],
            "continue": ["--omega-bounds", "3.6:3.62", "--omega", "3.61", "--max-period", "1"]}  # fmt: skip
BUDGET = {"simulate": SAFE, "sweep": SAFE, "basins": SAFE, "continue": []}


@st.composite
def argv(draw):
    command = draw(st.sampled_from(sorted(OPTIONS)))
    hostile = draw(st.lists(st.tuples(st.sampled_from(OPTIONS[command]), TEXTS), min_size=1, max_size=3))
    args = [command, *REQUIRED[command], *BUDGET[command]]
    for option, value in hostile:
        args += [option, value]
    return args


def _one_line_or_success(code, err):
    assert code in (0, 1, 2), code
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("vibro: error:")]
    assert len(errors) <= 1 and (code != 2 or (len(errors) == 1 and err.count("\n") == 1)), err


# derandomized: CI explores the same examples every run (a new bug found by a wider search, as
# `--system` with a 400-character name was, gets its own test in test_hostile.py)
@settings(
    max_examples=50,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(args=argv())
def test_random_arguments_are_one_line_or_a_short_run(args, capsys, tmp_path_factory):
    out = tmp_path_factory.mktemp("h")
    extra = {"continue": ["--out-dir", str(out)], "sweep": ["--out", str(out / "s.npz"), "--quiet"],
             "basins": ["--out", str(out / "b.npz"), "--quiet", "--figure", str(out / "b.png")]}  # fmt: skip
    start = time.perf_counter()
    try:
        code = main(args + extra.get(args[0], []))
    except SystemExit as exc:  # --help and the like
        code = exc.code
    _one_line_or_success(code, capsys.readouterr().err)
    if code == 2:
        assert time.perf_counter() - start < 5.0  # refused before any work


# -- system files -------------------------------------------------------------------------------
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**500), max_value=10**500),
    st.booleans(),
    st.text(max_size=30),
    st.sampled_from(["m1", "m1 * 2", "m1 ** 400", "-m1", "(m1", "m1 / 0", "__import__('os')", "m1." * 50]),
    st.lists(st.text(max_size=5), max_size=3),
    st.none(),
)
KEYS = st.sampled_from(["mass", "stiffness", "damping", "amplitude", "gap", "phase", "name", "on", "between",
                        "offset", "extension", "compression"])  # fmt: skip
ELEMENTS = st.sampled_from(["mass", "spring", "damper", "force", "stop", "base"])


@st.composite
def system_files(draw):
    data = {"name": "fuzz", "parameters": {"m1": draw(VALUES)}}
    data["mass"] = [{"name": "x1", "mass": "m1"}, {"name": "x2", "mass": draw(VALUES)}]
    for _ in range(draw(st.integers(0, 4))):
        element = draw(ELEMENTS)
        data.setdefault(element, []).append(
            {draw(KEYS): draw(VALUES) for _ in range(draw(st.integers(0, 4)))}
        )
    if draw(st.booleans()):
        data[draw(st.text(max_size=8))] = draw(VALUES)
    return data


@settings(max_examples=200, deadline=None, derandomize=True)
@given(data=system_files())
def test_random_system_files_build_or_are_one_line(data):
    try:
        description = parse_system(data, "fuzz.toml")
        description.evaluate(description.parameters)
    except VibroError as exc:
        assert "\n" not in str(exc), str(exc)
