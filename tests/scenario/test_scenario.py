"""Scenario loading: every malformed input gets a ScenarioError naming the file and the field."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT

from trajsim.errors import ScenarioError
from trajsim.limits import JointLimits
from trajsim.metrics.vibration import DEFAULT_SETTLE_TOLERANCE_RAD
from trajsim.scenario.parse import check_against_robot, load_scenario

GOOD = """
name = "t"
[robot]
model = "panda"
[task]
waypoints = [[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]]
times = [0.0, 2.0]
[[planners]]
kind = "quintic"
[expect]
"quintic.tracking_rms_rad" = { max = 1e-3 }
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_good_scenario_loads(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, GOOD))
    assert s.name == "t"
    assert s.task.waypoints.shape == (2, 7)
    assert s.planners[0].name == "quintic"
    assert s.expect[0].metric == ("tracking_rms_rad",)
    assert s.sim.timestep_s == 0.001 and s.controller.kind == "computed_torque"
    assert s.sim.settle_tolerance_rad == DEFAULT_SETTLE_TOLERANCE_RAD == 1e-3  # the documented default
    tight = GOOD.replace("[[planners]]", "[sim]\nsettle_tolerance = 2e-4\n[[planners]]", 1)
    assert load_scenario(write(tmp_path, tight)).sim.settle_tolerance_rad == 2e-4


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (GOOD.replace('name = "t"', 'name = "t'), None),  # TOML syntax error
        ("bogus = 1\n" + GOOD, "bogus"),
        (GOOD.replace('kind = "quintic"', 'kind = "quintik"'), "planners[0].kind"),
        (GOOD.replace("times = [0.0, 2.0]", "times = [0.0, 0.0]"), "task.times"),
        (GOOD.replace("times = [0.0, 2.0]", "times = [0.0, nan]"), "task.times"),
        (GOOD.replace("times = [0.0, 2.0]", "times = [1.0, 2.0]"), "task.times"),
        (GOOD.replace("[0.8, -0.3", "[nan, -0.3"), "task.waypoints"),
        (GOOD.replace('model = "panda"', "model = 3"), "robot.model"),
        (GOOD.replace("[[planners]]", "[sim]\ntimestep = -1\n[[planners]]"), "sim.timestep"),
        (GOOD.replace("[[planners]]", "[sim]\nsettle_tolerance = 0\n[[planners]]"), "sim.settle_tolerance"),
        (GOOD.replace("[[planners]]", '[sim]\nsettle_tolerance = "1"\n[[planners]]'), "sim.settle_tolerance"),
        (GOOD.replace('"quintic.tracking', '"nobody.tracking'), "expect.nobody.tracking_rms_rad"),
        (GOOD.replace("tracking_rms_rad", "tracking_rms_deg"), "expect.quintic.tracking_rms_deg"),
        (GOOD.replace('kind = "quintic"', 'kind = "quintic"\nwobble = 2'), "planners[0].wobble"),
        (GOOD + '\n[[disturbances]]\nkind = "push"\nbody = "link7"\n', "disturbances[0].force"),
        (GOOD + '\n[[disturbances]]\nkind = "shake"\n', "disturbances[0].kind"),
        (GOOD + '\n[controller]\nkind = "magic"\n', "controller.kind"),
    ],
)
def test_bad_scenario_names_the_field(tmp_path: Path, text: str, field: str | None) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.path == str(path)
    assert err.field == field
    assert "\n" not in str(err)


def test_missing_file_and_binary_garbage(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "missing.toml")
    garbage = tmp_path / "g.toml"
    garbage.write_bytes(bytes(range(256)))
    with pytest.raises(ScenarioError, match="not a text file"):
        load_scenario(garbage)


def _box(lower, upper, names=()) -> JointLimits:
    """Position limits only (nothing else limited), named or not."""
    inf = np.full(len(lower), np.inf)
    return JointLimits(np.asarray(lower, float), np.asarray(upper, float), inf, inf, inf, inf, names=names)


def test_robot_checks(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, GOOD))
    lower, upper = -np.full(7, 3.0), np.full(7, 3.0)
    check_against_robot(s, _box(lower, upper))
    with pytest.raises(ScenarioError, match="rows need 6 joint values") as info:
        check_against_robot(s, _box(lower[:6], upper[:6]))
    assert info.value.field == "task.waypoints"
    with pytest.raises(ScenarioError) as info:
        check_against_robot(s, _box(lower, np.full(7, 0.5)))
    assert info.value.field == "task.waypoints[0]"
    home = GOOD.replace('model = "panda"', 'model = "panda"\nhome = [0, 0, 0, 9, 0, 0, 0]')
    with pytest.raises(ScenarioError, match=r"joint index 3 \(0-based\) = 9\.0 is outside") as info:
        check_against_robot(load_scenario(write(tmp_path, home)), _box(lower, upper))
    assert info.value.field == "robot.home"
    names = tuple(f"j{k}" for k in "abcdefg")  # not numbered: a message must take the name, not the index
    with pytest.raises(ScenarioError, match=r"robot.home: jd = 9\.0 is outside its limits \[-3\.0, 3\.0\]$"):
        check_against_robot(load_scenario(write(tmp_path, home)), _box(lower, upper, names))


def test_demo_file_is_resolved_relative_to_the_scenario(tmp_path: Path) -> None:
    text = GOOD.replace("times = [0.0, 2.0]", 'times = [0.0, 2.0]\ndemo = "demos/none.csv"')
    with pytest.raises(ScenarioError, match="file not found") as info:
        load_scenario(write(tmp_path, text))
    assert info.value.field == "task.demo"


def test_every_shipped_scenario_loads() -> None:
    paths = sorted((ROOT / "scenarios").glob("*.toml"))
    assert paths, "no scenarios shipped"
    for path in paths:
        load_scenario(path)


def test_goal_change_size_is_checked_with_the_robot(tmp_path: Path) -> None:
    text = GOOD + '\n[[disturbances]]\nkind = "goal_change"\nstart = 0.5\ngoal = [0.1, 0.2]\n'
    s = load_scenario(write(tmp_path, text))
    with pytest.raises(ScenarioError, match="needs 7 joint values, got 2") as info:
        check_against_robot(s, _box(-np.full(7, 3.0), np.full(7, 3.0)))
    assert info.value.field == "disturbances[0].goal"


def test_goal_change_must_name_an_online_planner(tmp_path: Path) -> None:
    from trajsim.pipeline.validate import validate

    goal = "goal = [0.1, -0.5, 0, -2, 0, 1.6, 0.7]\n"
    text = GOOD + '\n[[disturbances]]\nkind = "goal_change"\nstart = 0.5\n' + goal
    # Unnamed, it applies to the online planners, and GOOD has none: it would move nothing.
    with pytest.raises(ScenarioError, match=r"applies to every online planner .*this scenario has none"):
        validate(load_scenario(write(tmp_path, text)))
    named = text + 'planner = "quintic"\n'
    with pytest.raises(ScenarioError, match="not an online planner") as info:
        validate(load_scenario(write(tmp_path, named)))
    assert info.value.field == "disturbances[0].planner"
