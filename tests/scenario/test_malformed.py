"""Malformed scenario files get one clear line and exit 2 from validate, run and bench.

A property test mutates a valid scenario document (deletes keys, swaps values for random
other TOML values, adds unknown keys, truncates the text, splices in random bytes) and
checks each verb's answer: exit 2 with exactly one stderr line naming the file and no
traceback, or exit 0 when the mutation happens to stay valid.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
import tempfile
import tomllib
from datetime import date, datetime, time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from trajsim.cli import main

VALID = """
name = "malformed base"
description = "a valid tiny scenario that the test breaks"
seed = 1

[robot]
model = "planar2"
home = [0.0, 0.0]

[sim]
timestep = 0.002
settle = 0.02

[controller]
kind = "pd_gravity"
kp = [400.0, 300.0]
kd = 40.0

[task]
space = "joint"
waypoints = [[0.0, 0.0], [0.3, 0.2]]
times = [0.0, 0.1]

[[planners]]
kind = "quintic"

[[planners]]
kind = "lspb"
name = "trapezoid"
limits = { velocity = 10.0, acceleration = [50.0, 50.0] }

[[disturbances]]
kind = "push"
body = "link2"
force = [0.0, 1.0, 0.0]
start = 0.05
duration = 0.01

[expect]
"quintic.tracking_rms_rad" = { max = 1.0 }
"""

ODD_NUMBERS = [0, -1, -1e-300, 1e308, -1e308, 10**18, -(10**18), 10**400, math.inf, -math.inf, math.nan]


def toml_value(v: Any) -> str:
    """TOML text of any value TOML can hold, including nan, inf and big integers."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v).replace("\x7f", "\\u007f")
    if isinstance(v, date | time | datetime):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"


def toml_dumps(doc: dict[str, Any]) -> str:
    """Top-level tables and arrays of tables as sections, everything else inline."""
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items() if not _section(v)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += [f"[{json.dumps(k)}]", *(f"{json.dumps(a)} = {toml_value(b)}" for a, b in v.items())]
        elif _section(v):
            for item in v:
                lines += [
                    f"[[{json.dumps(k)}]]",
                    *(f"{json.dumps(a)} = {toml_value(b)}" for a, b in item.items()),
                ]
    return "\n".join(lines) + "\n"


def _section(v: Any) -> bool:
    return isinstance(v, dict) or (isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v))


def paths_of(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key/index path into the document (tables and lists alike)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        out.append((*prefix, k))
        out += paths_of(v, (*prefix, k))
    return out


def parent_of(doc: Any, path: tuple) -> Any:
    for k in path[:-1]:
        doc = doc[k]
    return doc


scalars = st.one_of(
    st.sampled_from(ODD_NUMBERS),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.sampled_from(["panda", "robot", "quintic", "joint", "cartesian", "", "link2", "nonsense"]),
    st.booleans(),
    st.dates(),
)
toml_values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=2),
    max_leaves=6,
)
keys = st.one_of(st.text(min_size=1, max_size=8), st.sampled_from(["colour", "kind", "max", "times", "seed"]))


@st.composite
def malformed(draw: st.DrawFn) -> bytes:
    """A mutated VALID document, as the bytes of a file."""
    doc = tomllib.loads(VALID)
    how = draw(st.sampled_from(["delete", "replace", "odd number", "add", "truncate", "bytes", "splice"]))
    text = VALID
    if how in ("delete", "replace", "odd number", "add"):
        path = draw(st.sampled_from(paths_of(doc)))
        parent = parent_of(doc, path)
        if how == "delete":
            del parent[path[-1]]
        elif how == "replace":
            parent[path[-1]] = draw(toml_values)
        elif how == "odd number":
            parent[path[-1]] = draw(st.sampled_from(ODD_NUMBERS))
        else:
            target = parent[path[-1]]
            table = target if isinstance(target, dict) else parent if isinstance(parent, dict) else doc
            table[draw(keys)] = draw(toml_values)
        text = toml_dumps(doc)
    if how == "truncate":
        text = text[: draw(st.integers(0, len(text) - 1))]
    if how == "bytes":
        return draw(st.binary(max_size=200))
    data = text.encode()
    if how == "splice":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.binary(min_size=1, max_size=20)) + data[at:]
    return data


def answer(argv: list[str]) -> tuple[int, list[str]]:
    """Exit code and stderr lines of the CLI, run in this process."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue().splitlines()


def check_one_line(code: int, lines: list[str], path: Path, verb: str) -> None:
    assert code == 2, (verb, code, lines)
    naming = [line for line in lines if str(path) in line]
    assert len(naming) == 1, (verb, lines)
    assert not any("Traceback" in line for line in lines), (verb, lines)
    if verb != "bench":  # bench adds its progress and "wrote" lines, neither naming the file
        assert len(lines) == 1, (verb, lines)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(content=malformed())
@example(content=VALID.replace("seed = 1", "seed = " + "9" * 400).encode())
@example(content=VALID.replace("times = [0.0, 0.1]", "times = [0.0, 1" + "0" * 400 + "]").encode())
@example(content=b"\x00\xff\xfe garbage")
def test_malformed_scenarios_get_one_line_and_exit_2(content: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_bytes(content)
        code, lines = answer(["validate", str(path)])
        event("stayed valid" if code == 0 else "rejected")
        if code == 0:
            return  # the mutation kept the scenario valid: nothing to reject
        check_one_line(code, lines, path, "validate")
        check_one_line(*answer(["run", str(path), "--quiet"]), path, "run")
        out = Path(tmp) / "out"
        check_one_line(
            *answer(["bench", str(path), "--out", str(out), "--no-figures", "--jobs", "1"]), path, "bench"
        )
        entry = json.loads((out / "results.json").read_text())["scenarios"]["s"]
        assert str(path) in entry["error"]


def test_the_unmutated_scenario_is_valid(tmp_path: Path) -> None:
    """Otherwise every mutation above would be rejected for the same reason."""
    path = tmp_path / "s.toml"
    path.write_text(VALID)
    assert answer(["validate", str(path)]) == (0, [])


CARTESIAN = """
name = "cartesian base"
[robot]
model = "planar2"
[task]
space = "cartesian"
site = "{site}"
waypoints = [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.01, 0.0, 1.0, 0.0, 0.0, 0.0]]
times = [0.0, 0.1]
[[planners]]
kind = "cartesian_linear"
"""
GOAL_CHANGE = """
name = "goal change base"
[robot]
model = "planar2"
[task]
waypoints = [[0.0, 0.0], [0.3, 0.2]]
times = [0.0, 0.1]
[[planners]]
kind = "dmp"
[[disturbances]]
kind = "goal_change"
start = 0.05
goal = {goal}
"""


def test_a_joint_task_that_starts_away_from_home_is_refused(tmp_path: Path) -> None:
    """home was ignored (the arm starts at the first waypoint): a home elsewhere is a mistake to say."""
    path = tmp_path / "s.toml"
    path.write_text(VALID.replace("home = [0.0, 0.0]", "home = [0.0, 0.3]"))
    code, lines = answer(["validate", str(path)])
    why = "a joint task starts at its first waypoint, but joint2 is 0.3 here and 0.0 in task.waypoints[0]"
    assert code == 2 and len(lines) == 1 and f"{path}: robot.home: {why}" in lines[0], lines


NAMES_ONLY_THE_MODEL_KNOWS = {
    "push body": (VALID.replace('body = "link2"', 'body = "link_2"'),
                  "disturbances[0].body: 'link_2' is not a body of planar2; it has world, "),
    "payload body": (VALID.replace('kind = "push"', 'kind = "payload"\nmass = 1.0').replace(
                     'force = [0.0, 1.0, 0.0]\nstart = 0.05\nduration = 0.01\n', "").replace(
                     'body = "link2"', 'body = "tool"'),
                     "disturbances[0].body: 'tool' is not a body of planar2"),
    "task site": (CARTESIAN.format(site="eee"), "task.site: 'eee' is not a site of planar2; it has "),
    "goal outside the range": (GOAL_CHANGE.format(goal="[30.0, 0.0]"),
                               "disturbances[0].goal: joint1 = 30.0 is outside its limits"),
}  # fmt: skip


@pytest.mark.parametrize("case", NAMES_ONLY_THE_MODEL_KNOWS)
def test_what_only_the_robot_can_check_is_bad_input_before_any_run(tmp_path: Path, case: str) -> None:
    """A body, site or goal the robot does not have: validate, run and bench all refuse it (exit 2)."""
    text, message = NAMES_ONLY_THE_MODEL_KNOWS[case]
    path = tmp_path / "s.toml"
    path.write_text(text)
    for verb, argv in (
        ("validate", ["validate", str(path)]),
        ("run", ["run", str(path), "--quiet"]),
        ("bench", ["bench", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--jobs", "1"]),
    ):
        code, lines = answer(argv)
        check_one_line(code, lines, path, verb)
        assert any(message in line for line in lines), (verb, lines)


def test_subprocess_answers_without_a_traceback(tmp_path: Path) -> None:
    """The real console path (interpreter, argparse, exit status), for kinds of garbage and of
    values that once reached a factory, MuJoCo or the terminal raw."""
    cases = {
        "binary.toml": b"\x89PNG\r\n\x1a\n\x00\x00",
        "broken.toml": VALID[: VALID.index("[task]") + 10].encode(),
        "types.toml": VALID.replace("settle = 0.02", 'settle = "long"').encode(),
        "huge.toml": VALID.replace('kind = "quintic"', 'kind = "quintic"\nduration = 1' + "0" * 400).encode(),
        "label.toml": VALID.replace('name = "trapezoid"', 'name = "a\\u001b[2Jb"').encode(),
        "delay.toml": (VALID + "\n[plant]\ncontrol_delay_s = 1.0\n").encode(),
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
    paths = [str(tmp_path / name) for name in cases]
    calls = (
        ["validate", *paths],
        ["run", paths[2], "--quiet"],
        ["bench", *paths, "--no-figures", "--out", str(tmp_path / "out")],
    )
    for argv in calls:
        proc = subprocess.run(
            [sys.executable, "-m", "trajsim.cli", *argv], capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 2, (argv, proc.stderr)
        assert "Traceback" not in proc.stderr, proc.stderr
        for path in argv[1:]:
            if path.endswith(".toml"):
                assert sum(path in line for line in proc.stderr.splitlines()) == 1, proc.stderr


DEMO_ROWS = ["t,q0,q1", "0.0,0.0,0.0", "0.05,0.1,0.05", "0.1,0.3,0.2"]
BAD_DEMOS = {
    "NaN time": (
        "\n".join([*DEMO_ROWS[:2], "nan,0.1,0.05", DEMO_ROWS[3]]),
        "`t` must be finite: entry 1 is nan",
    ),
    "time going back": (
        "\n".join([DEMO_ROWS[0], DEMO_ROWS[2], DEMO_ROWS[1], DEMO_ROWS[3]]),
        "must be strictly increasing: entry 1 (0.0) after 0.05",
    ),
    "header only": (DEMO_ROWS[0], "has a header but no rows"),
    "empty file": ("", "has a header but no rows"),
    "text in a cell": ("\n".join([*DEMO_ROWS[:2], "0.05,abc,0.05", DEMO_ROWS[3]]), "not a numeric CSV table"),
    "ragged row": ("\n".join([*DEMO_ROWS[:2], "0.05,0.1", DEMO_ROWS[3]]), "not a numeric CSV table"),
    "no t column": ("\n".join(["time,q0,q1", *DEMO_ROWS[1:]]), "needs columns t and q0"),
}


def test_a_damaged_npz_demonstration_is_one_line(tmp_path: Path, capsys) -> None:
    demo = tmp_path / "demo.npz"
    demo.write_bytes(b"PK\x03\x04 not really a zip archive")
    scenario = tmp_path / "s.toml"
    scenario.write_text(VALID.replace('times = [0.0, 0.1]', f'times = [0.0, 0.1]\ndemo = "{demo}"')
                        + '\n[[planners]]\nkind = "dmp"\nname = "dmp"\n')  # fmt: skip
    assert main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "task.demo" in err and "not a readable .npz archive" in err, err
    np.savez(demo, t=np.array([0.0, 0.1], dtype=object), q0=np.zeros(2))  # pickled arrays
    assert main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err.strip()
    said = f"task.demo: {demo}: holds pickled (object) arrays; save float arrays with np.savez"
    assert err.endswith(said), err


@pytest.mark.parametrize(
    ("waypoints", "field", "said"),
    [("[[0.0, 0.0], [0.3, 0.2, 0.1]]", "task.waypoints",
      "must be a list of equal-length lists of numbers: row 1 has 3 numbers, row 0 has 2"),
     ("[[0.0, 0.0], [0.1, 0.1], [0.3]]", "task.waypoints",
      "must be a list of equal-length lists of numbers: row 2 has 1 numbers, row 0 has 2")],
)  # fmt: skip
def test_a_ragged_waypoint_row_is_named(tmp_path: Path, waypoints: str, field: str, said: str) -> None:
    path = tmp_path / "s.toml"
    path.write_text(VALID.replace("waypoints = [[0.0, 0.0], [0.3, 0.2]]", f"waypoints = {waypoints}"))
    code, lines = answer(["validate", str(path)])
    assert (code, lines) == (2, [f"trajsim: error: {path}: {field}: {said}"])


def test_a_zero_quaternion_names_its_row(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    two = "[[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.01, 0.0, 1.0, 0.0, 0.0, 0.0]]"
    three = two[:-1] + ", [0.0, 0.02, 0.0, 0, 0, 0, 0]]"
    text = CARTESIAN.format(site="ee").replace(f"waypoints = {two}", f"waypoints = {three}")
    path.write_text(text.replace("times = [0.0, 0.1]", "times = [0.0, 0.1, 0.2]"))
    code, lines = answer(["validate", str(path)])
    why = "has a zero quaternion (qw, qx, qy, qz all 0): no orientation"
    assert (code, lines) == (2, [f"trajsim: error: {path}: task.waypoints[2]: {why}"])


def test_malformed_demonstrations_are_one_short_line(tmp_path: Path) -> None:
    # Times are checked entry by entry: the error names the first bad one instead of printing a
    # recording's worth of samples, and numpy's own warnings do not reach stderr.
    for case, (text, message) in BAD_DEMOS.items():
        demo = tmp_path / "demo.csv"
        demo.write_text(text)
        scenario = tmp_path / "s.toml"
        scenario.write_text(VALID.replace('times = [0.0, 0.1]', f'times = [0.0, 0.1]\ndemo = "{demo}"')
                            + '\n[[planners]]\nkind = "dmp"\nname = "dmp"\n')  # fmt: skip
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            assert main(["validate", str(scenario)]) == 2, case
        line = err.getvalue().strip()
        assert len(line.splitlines()) == 1 and "task.demo" in line and message in line, (case, line)
        assert len(line) < 200 + 2 * len(str(tmp_path)), (case, line)  # the two paths and a message


WHAT_VALIDATE_NOW_SAYS = {
    "a push of no time": (VALID.replace("duration = 0.01", "duration = 0.0"),
                          "disturbances[0].duration: must be positive"),
    "an ee metric of a joint task": (VALID.replace('"quintic.tracking_rms_rad" = { max = 1.0 }',
                                                   '"quintic.ee_position_rms_m" = { max = 1.0 }'),
                                     "is measured in Cartesian tasks only"),
    "min above max": (VALID.replace("{ max = 1.0 }", "{ min = 2.0, max = 1.0 }"),
                      "min 2 is above max 1: nothing can pass"),
    "a planner's run too long": (VALID.replace('kind = "quintic"', 'kind = "quintic"\nduration = 1e5'),
                                 "planners[0] (quintic): runs 100000 s (duration, delay and settle)"),
    "true for a number": (VALID.replace('kind = "quintic"', 'kind = "quintic"\nduration = true'),
                          "planners[0] (quintic).duration: must be a number, got the boolean true"),
    "a number for a flag": (VALID.replace('kind = "quintic"', 'kind = "bspline"\nname = "quintic"\n'
                                          'rest_ends = 1'),
                            "planners[0] (quintic).rest_ends: must be true or false, got 1"),
    "an unknown retime limit": (
        VALID.replace('name = "trapezoid"', 'name = "trapezoid"\nretime = ["velocity", "power"]'),
        "planners[1].retime: unknown limit 'power'; known: velocity, acceleration"),
    "an unknown via_velocities": (
        VALID.replace('kind = "quintic"', 'kind = "double_s"\nname = "quintic"\nvia_velocities = "fast"'),
        "planners[0] (quintic): `via_velocities` must be one of ('zero', 'heuristic', "),
    "a [sweep] body the robot lacks": (VALID + '\n[sweep]\npayload = { body = "nope", mass = [0.0, 1.0] }\n',
                                       "sweep.payload.body: 'nope' is not a body of the robot"),
}  # fmt: skip


@pytest.mark.parametrize("case", WHAT_VALIDATE_NOW_SAYS)
def test_validate_says_what_the_run_or_sweep_would_hit(tmp_path: Path, case: str) -> None:
    """Each passed validate before and then failed in `run` or `sweep` (or never could pass)."""
    text, said = WHAT_VALIDATE_NOW_SAYS[case]
    path = tmp_path / "s.toml"
    path.write_text(text)
    code, lines = answer(["validate", str(path)])
    check_one_line(code, lines, path, "validate")
    assert said in lines[0], lines


BIG = "1" + "0" * 400  # 1e400 as a TOML integer: unbounded in TOML, beyond every float
HUGE_INTEGERS = {
    "planners[0].duration": VALID.replace('kind = "quintic"', f'kind = "quintic"\nduration = {BIG}'),
    "planners[1].limits.velocity": VALID.replace("velocity = 10.0", f"velocity = {BIG}"),
    "task.waypoints": VALID.replace("[0.3, 0.2]]", f"[0.3, {BIG}]]"),
    "controller.kp": VALID.replace("kp = [400.0, 300.0]", f"kp = [400.0, -{BIG}]"),
    "disturbances[0].force": VALID.replace("force = [0.0, 1.0, 0.0]", f"force = [0.0, {BIG}, 0.0]"),
    "plant.viscous": VALID + f"\n[plant]\nfriction = \"coulomb\"\nviscous = [{BIG}, 0.0]\n",
    "expect.quintic.tracking_rms_rad.max": VALID.replace("{ max = 1.0 }", f"{{ max = {BIG} }}"),
    "seed": VALID.replace("seed = 1", f"seed = {BIG}"),
}


@pytest.mark.parametrize("field", HUGE_INTEGERS)
def test_an_integer_too_large_for_a_float_is_named_wherever_it_is(tmp_path: Path, field: str) -> None:
    """A planner's option went to its factory as an int and raised OverflowError there (a traceback)."""
    path = tmp_path / "s.toml"
    path.write_text(HUGE_INTEGERS[field])
    for argv in (["validate", str(path)], ["run", str(path), "--quiet"]):
        code, lines = answer(argv)
        check_one_line(code, lines, path, argv[0])
        assert f"{path}: {field}: is an integer too large for a float (401 digits)" in lines[0], lines


def test_a_control_delay_as_long_as_the_run_is_refused(tmp_path: Path) -> None:
    """The arm stood still for the whole run and the table said "ok": its commands never arrived."""
    path = tmp_path / "s.toml"
    # the run of each planner: 0.1 s of reference and 0.02 s of settle
    for delay, code_wanted in (("0.12", 2), ("10.0", 2), ("0.118", 0)):
        path.write_text(VALID + f"\n[plant]\ncontrol_delay_s = {delay}\n")
        code, lines = answer(["run", str(path), "--quiet"])
        assert code == code_wanted, (delay, lines)
        if code == 2:
            check_one_line(code, lines, path, "run")
            said = f"{path}: plant.control_delay_s: {float(delay):g} s is not shorter than the run of"
            assert said in lines[0], lines


@pytest.mark.parametrize(("field", "edit"), [
    ("name", ('name = "malformed base"', 'name = "two\\nlines"')),
    ("planners[1].name", ('name = "trapezoid"', 'name = "red\\u001b[31m"')),
    ("planners[1].name", ('name = "trapezoid"', 'name = "back\\rto the start"')),
])  # fmt: skip
def test_a_label_with_control_characters_is_refused(tmp_path: Path, field: str, edit) -> None:
    """A newline split the results table's row, an escape code recoloured the user's terminal."""
    path = tmp_path / "s.toml"
    path.write_text(VALID.replace(*edit))
    for argv in (["validate", str(path)], ["run", str(path), "--quiet"]):
        code, lines = answer(argv)
        check_one_line(code, lines, path, argv[0])
        assert f"{path}: {field}: must be printable text on one line, got " in lines[0], lines
        assert all(c.isprintable() for c in lines[0])
    path.write_text(VALID.replace('name = "trapezoid"', 'name = "trapèze — ß"'))  # printable Unicode is fine
    assert answer(["validate", str(path)])[0] == 0


def test_a_preset_value_the_scenario_conflicts_with_names_the_scenario(tmp_path: Path, monkeypatch) -> None:
    """planar2's realistic preset delays commands 0.002 s; a 0.0007 s timestep cannot: the message
    named the preset's file (inside trajsim) and its field, not what the user wrote."""
    (tmp_path / "sub").mkdir()
    text = VALID.replace("timestep = 0.002", "timestep = 0.0007") + '\n[plant]\npreset = "realistic"\n'
    (tmp_path / "sub" / "s.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    code, lines = answer(["validate", "sub/s.toml"])
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("trajsim: error: sub/s.toml: plant.preset: control_delay_s of the robot's "
                               "realistic preset ("), lines  # fmt: skip
    assert "0.002 s is not a multiple of the timestep 0.0007 s; set plant.control_delay_s here" in lines[0]
    # overriding it there is the way out the message names: the next of the preset's values is named
    (tmp_path / "sub" / "s.toml").write_text(text + "control_delay_s = 0.0007\n")
    code, lines = answer(["validate", "sub/s.toml"])
    assert code == 2 and "sub/s.toml: plant.preset: control_rate_hz of the robot's realistic" in lines[0]


def test_a_run_just_over_the_step_cap_says_by_how_much(tmp_path: Path) -> None:
    """2000 s of task and 0.5 s of settle at 1 ms is 2,000,500 steps, 500 over the 2,000,000 cap:
    the message writes both the same way (it once read "2e+06 ...; at most 2,000,000")."""
    path = tmp_path / "long.toml"
    text = GOAL_CHANGE.replace("times = [0.0, 0.1]", "times = [0.0, 2000.0]").format(goal="[0.3, 0.2]")
    path.write_text(text.replace("[robot]", "[sim]\ntimestep = 0.001\n[robot]"))
    said = (f"trajsim: error: {path}: task.times: 2000.5 s at a 0.001 s timestep is 2,000,500 simulation "
            "steps; at most 2,000,000 are allowed")
    assert answer(["validate", str(path)]) == (2, [said])


@pytest.mark.parametrize("seed", ["-1", "1.5"])
def test_a_seed_that_is_not_a_whole_number_from_0_is_refused_as_written(tmp_path: Path, seed: str) -> None:
    path = tmp_path / "s.toml"
    path.write_text(VALID.replace("seed = 1", f"seed = {seed}"))
    said = f"trajsim: error: {path}: seed: must be a whole number >= 0, got {seed}"
    assert answer(["validate", str(path)]) == (2, [said])


EVERY_NUMBER_LIST = """
name = "every list of numbers"

[robot]
model = "planar2"
home = [0.0, 0.0]

[sim]
timestep = 0.002
settle = 0.02

[controller]
kind = "pid_feedforward"
kp = [400.0, 300.0]
kd = [40.0, 30.0]
ki = [1.0, 1.0]

[task]
space = "joint"
waypoints = [[0.0, 0.0], [0.3, 0.2]]
times = [0.0, 0.1]
velocities = [[0.0, 0.0], [0.0, 0.0]]
accelerations = [[0.0, 0.0], [0.0, 0.0]]

[plant]
coulomb = [0.1, 0.1]
viscous = [0.1, 0.1]

[sweep]
trials = 2
payload = { body = "link2", mass = [0.1, 0.2] }

[[planners]]
kind = "quintic"

[[planners]]
kind = "lspb"
name = "trapezoid"
acceleration = [150.0, 150.0]
limits = { velocity = [10.0, 10.0], acceleration = [50.0, 50.0], jerk = [1e3, 1e3], torque = [100.0, 100.0] }
shaper = { kind = "moving_average", frequency_hz = [20.0, 30.0] }

[[planners]]
kind = "dmp"
demo_from = "quintic"

[[disturbances]]
kind = "push"
body = "link2"
force = [0.0, 1.0, 0.0]
torque = [0.0, 0.0, 0.0]
start = 0.05
duration = 0.01

[[disturbances]]
kind = "payload"
body = "link2"
mass = 0.1
offset = [0.0, 0.0, 0.0]

[[disturbances]]
kind = "goal_change"
start = 0.05
goal = [0.2, 0.1]
planner = "dmp"
"""
"""A scenario with every list of numbers a scenario can hold (docs/scenarios.md's tables)."""


def _number_leaves(doc: dict[str, Any]) -> list[tuple]:
    """The path of every number inside a list of `doc` (`("task", "waypoints", 1, 0)`)."""
    return [
        p for p in paths_of(doc) if isinstance(p[-1], int) and type(parent_of(doc, p)[p[-1]]) in (int, float)
    ]


def _list_of(leaf: tuple) -> tuple:
    """The path of the list a leaf is in: up to its last key (`("task", "waypoints")`)."""
    return leaf[: max(i for i, k in enumerate(leaf) if isinstance(k, str)) + 1]


NUMBER_LEAVES = _number_leaves(tomllib.loads(EVERY_NUMBER_LIST))
LISTED_WHOLE = ("plant", "sweep", "shaper")
"""Tables whose own checks print the whole list rather than name its element."""


def test_the_every_number_list_scenario_is_valid_and_covers_each_kind_of_list(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(EVERY_NUMBER_LIST)
    assert answer(["validate", str(path)])[0] == 0
    lists = {_list_of(p) for p in NUMBER_LEAVES}
    # home, 3 gains, 4 task arrays, 2 plant, 1 sweep, 1 option, 4 limits, 1 shaper, 4 disturbances
    assert len(lists) == 21, sorted(map(str, lists))


def _field(path: tuple) -> str:
    """The dotted name a message gives the list at `path` (a key, or a row of a table array)."""
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else k)
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    leaf=st.sampled_from(NUMBER_LEAVES),
    bad=st.one_of(
        st.booleans(),
        st.floats(allow_nan=False, allow_infinity=False).map(repr),
        st.integers(-5, 5).map(str),
        st.text(st.characters(max_codepoint=0xFFFF, exclude_categories=("Cs",)), max_size=4),  # JSON = TOML
    ),
)
def test_a_string_or_boolean_in_any_list_of_numbers_is_refused_naming_it(leaf: tuple, bad: Any) -> None:
    """`times = ["0", "2"]`, `[false, true]` and their like were converted by numpy and run."""
    doc = tomllib.loads(EVERY_NUMBER_LIST)
    parent_of(doc, leaf)[leaf[-1]] = bad
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_text(toml_dumps(doc))
        code, lines = answer(["validate", str(path)])
    check_one_line(code, lines, path, "validate")
    field = _list_of(leaf)
    line = lines[0].replace("planners[1] (trapezoid)", "planners[1]")  # an option's name has its label
    assert f"{path}: {_field(field)}" in line and "must be" in line, (leaf, lines)
    if not any(k in leaf for k in LISTED_WHOLE):  # read as an array: the element itself is named
        element = "".join(f"[{k}]" for k in leaf[len(field):])
        assert f"{path}: {_field(field)}{element}: must be a number, got the " in line, (leaf, lines)
