"""`trajsim plan` refuses what the robot would not take, writes files a robot reads (each read back),
`validate --strict`, `show robot`, and bad input about interfaces: exit 2, one line."""

from __future__ import annotations

import json
import re
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from trajsim.cli import main
from trajsim.pipeline.plan import sample_times
from trajsim.planners.polynomial import quintic
from trajsim.robot_spec import ROBOTS_DIR, find_robot
from trajsim.task import JointTask

PANDA = find_robot("panda")
HOME = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
GOAL = [1.0, -0.4, 0.5, -1.8, 0.4, 2.1, 0.1]
UR_HOME = [0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0]


def scenario(tmp_path: Path, robot: str = "", planners: str = "", name: str = "s.toml") -> Path:
    text = f"""
    name = "t"
    [robot]
    model = "panda"
    home = {HOME}
    {robot}
    [task]
    space = "joint"
    waypoints = [{HOME}, {GOAL}]
    times = [0.0, 1.0]
    [[planners]]
    kind = "quintic"
    [[planners]]
    kind = "linear"
    name = "linear_100hz"
    demo_from = "quintic"
    demo_rate_hz = 100.0
    {planners}
    """
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def ur_scenario(tmp_path: Path) -> Path:
    """A via-point quintic on the UR5e with 0.5 s between far via points: it breaks 180 deg/s."""
    text = f"""
    name = "ur"
    [robot]
    model = "ur5e"
    [task]
    space = "joint"
    waypoints = [{UR_HOME}, [1.2, -0.9, 0.6, -2.2, -0.6, 1.0], [2.4, -1.9, 2.2, -0.8, -2.0, 2.2],
                 [0.6, -1.2, 1.0, -1.9, -1.0, 0.4], [0.2, -1.4, 1.4, -1.6, -1.4, 0.1]]
    times = [0.0, 0.5, 1.0, 1.5, 2.0]
    [[planners]]
    kind = "via_quintic"
    [[planners]]
    kind = "double_s"
    """
    path = tmp_path / "ur.toml"
    path.write_text(textwrap.dedent(text))
    return path


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_plan_refuses_a_reference_the_robot_rejects_and_writes_it_with_force(tmp_path: Path, capsys) -> None:
    path, out = scenario(tmp_path, 'interface = "fr3"'), tmp_path / "o.csv"
    assert main(["plan", str(path), "--planner", "linear_100hz", "--out", str(out)]) == 1
    err = one_line(capsys)
    assert "refused: linear_100hz: joint_motion_generator_acceleration_discontinuity (joint1 jerk" in err
    assert "against 5000 at t = 0.0110 s" in err and not out.exists()
    assert main(["plan", str(path), "--planner", "linear_100hz", "--out", str(out), "--force"]) == 0
    assert out.exists()
    assert main(["plan", str(path), "--planner", "quintic", "--out", str(tmp_path / "q.csv")]) == 0


def test_plan_refuses_the_ur5e_via_quintic_beyond_its_limits(tmp_path: Path, capsys) -> None:
    path, out = ur_scenario(tmp_path), tmp_path / "o.csv"
    assert main(["plan", str(path), "--out", str(out)]) == 1
    err = one_line(capsys)
    assert re.search(r"refused: via_quintic: joint\d \w+ -?[\d.]+ rad/s\S* beyond the limit", err), err
    assert "at t = " in err and "(ur5e's limits on interface servoj)" in err and not out.exists()
    assert main(["validate", str(path)]) == 0  # without --strict: planning is fine
    capsys.readouterr()
    assert main(["validate", "--strict", str(path)]) == 1
    assert "via_quintic" in capsys.readouterr().err


def test_validate_strict_passes_what_plan_writes(tmp_path: Path, capsys) -> None:
    path = scenario(tmp_path, 'interface = "fr3"')
    assert main(["validate", "--strict", str(path)]) == 1  # linear_100hz
    assert "linear_100hz: joint_motion_generator_acceleration_discontinuity" in capsys.readouterr().err
    ok = scenario(tmp_path, 'interface = "fr3"\nrate_limiter = true\nlowpass_hz = 100.0', name="ok.toml")
    assert main(["validate", "--strict", str(ok)]) == 0


def test_a_planner_with_limits_interface_plans_as_the_interface_checks(tmp_path: Path, capsys) -> None:
    """On the FR3 profile a time-optimal double-S planned on the robot's (FER) limits uses joint 1's
    7500 rad/s^3 and joint 6's 20 rad/s^2 and is refused at the FR3's 5000 and 10, for the worst
    (the acceleration, 100 % over); with `limits = "interface"` it plans on the
    profile's limits (the FR3's where it checks a quantity), touches 5000 and passes `--strict`."""
    from trajsim.pipeline.validate import validate
    from trajsim.scenario import load_scenario

    fr3 = PANDA.interfaces["fr3"]
    both = '[[planners]]\nkind = "double_s"\nname = "on_robot"\nlimits = "robot"\n' \
           '[[planners]]\nkind = "double_s"\nname = "on_interface"\nlimits = "interface"\n'  # fmt: skip
    path = scenario(tmp_path, 'interface = "fr3"', both)
    out = tmp_path / "o.csv"
    assert main(["plan", str(path), "--planner", "on_robot", "--out", str(out)]) == 1
    said = one_line(capsys)
    worst = "refused: on_robot: joint6 acceleration 20 rad/s^2 beyond the limit 10 rad/s^2 (by 10, +100%)"
    assert worst in said
    assert re.search(r"the worst of \d+ samples beyond a limit, the first at t = 0\.0000 s", said), said
    assert main(["plan", str(path), "--planner", "on_interface", "--out", str(out)]) == 0
    capsys.readouterr()
    planned = validate(load_scenario(path), only=["on_interface"])["on_interface"]
    np.testing.assert_array_equal(planned.limits.jerk, fr3.jerk)
    np.testing.assert_array_equal(planned.limits.velocity, np.where(np.isfinite(fr3.velocity), fr3.velocity,
                                                                    PANDA.limits.velocity))  # fmt: skip
    jerk = planned.reference.sample(sample_times(planned.reference.duration, 10_000.0)).qddd
    assert np.all(np.abs(jerk) <= fr3.jerk * (1 + 1e-9)) and np.max(np.abs(jerk) / fr3.jerk) > 0.999
    nothing = tmp_path / "p2.toml"
    nothing.write_text('[robot]\nmodel = "planar2"\n[task]\nwaypoints = [[0.0, 0.0], [0.3, 0.2]]\n'
                       '[[planners]]\nkind = "double_s"\nlimits = "interface"\n')  # fmt: skip
    assert main(["validate", str(nothing)]) == 2
    said = 'planners[0].limits: `limits = "interface"` needs a robot with interface profiles; it has none'
    assert said in one_line(capsys)


def reference():
    traj = quintic(JointTask(np.array([HOME, GOAL]), np.array([0.0, 1.0])), PANDA.limits)
    return traj


def test_joint_trajectory_json_reads_back_as_the_message(tmp_path: Path) -> None:
    out = tmp_path / "q.json"
    assert main(["plan", str(scenario(tmp_path)), "--format", "joint-trajectory", "--rate", "100",
                 "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads(out.read_text())
    assert doc["joint_names"] == list(PANDA.joint_names)
    points = doc["points"]
    t = sample_times(1.0, 100.0)
    assert len(points) == t.size == 101
    s = reference().sample(t)
    for k in (0, 37, 100):
        p = points[k]
        assert p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 == pytest.approx(
            t[k], abs=1e-9
        )
        assert 0 <= p["time_from_start"]["nanosec"] < 1_000_000_000
        assert np.allclose(p["positions"], s.q[k], atol=1e-15) and np.allclose(p["velocities"], s.qd[k])
        assert np.allclose(p["accelerations"], s.qdd[k])
    assert points[37]["time_from_start"] == {"sec": 0, "nanosec": 370_000_000}


def test_franka_stream_is_one_row_per_millisecond_from_the_start(tmp_path: Path) -> None:
    out = tmp_path / "f.csv"
    assert main(["plan", str(scenario(tmp_path)), "--format", "franka", "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert header == ["t", *PANDA.joint_names]
    assert table.shape == (1001, 8)
    assert np.allclose(np.diff(table[:, 0]), 1e-3) and table[0, 0] == 0.0
    assert np.allclose(table[:, 1:], reference().sample(table[:, 0]).q, atol=1e-15)
    assert np.allclose(table[0, 1:], HOME) and np.allclose(table[-1, 1:], GOAL)


def test_urscript_is_a_servoj_program_at_the_interface_rate(tmp_path: Path) -> None:
    out = tmp_path / "p.script"
    assert main(["plan", str(ur_scenario(tmp_path)), "--planner", "double_s", "--format", "urscript",
                 "--out", str(out)]) == 0  # fmt: skip
    text = out.read_text()
    lines = text.splitlines()
    assert lines[0] == "def trajsim_double_s():" and lines[-2] == "end" and lines[-1] == "trajsim_double_s()"
    number = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"
    servo = re.compile(
        rf"^  servoj\(\[((?:{number}, ){{5}}{number})\], 0, 0, ({number}), ({number}), ({number})\)$"
    )
    rows = [servo.match(line) for line in lines if line.lstrip().startswith("servoj")]
    assert rows and all(rows)
    q = np.array([[float(v) for v in m.group(1).split(", ")] for m in rows])
    assert {(float(m.group(2)), float(m.group(3)), float(m.group(4))) for m in rows} == {(0.002, 0.1, 300.0)}
    assert np.allclose(q[0], UR_HOME) and np.all(np.abs(np.diff(q, axis=0)) / 0.002 <= np.pi * (1 + 1e-9))
    assert "movej(" in lines[2] and lines[-3] == "  stopj(2.0)"


def test_show_robot_lists_limits_interfaces_and_plant_with_sources(capsys) -> None:
    assert main(["show", "robot", "panda"]) == 0
    out = capsys.readouterr().out
    for text in ("velocity     [2.175", "fer: franka_joint_position at 1000 Hz", "fr3_si59:",
                 "dq_offset [0.6599", "libfranka 0.9.2", "control-parameters-joint-fr3.csv",
                 "joint_stiffness = ", "Gaz",
                 "sensors = ['motor_position', 'link_position', 'joint_torque']"):  # fmt: skip
        assert text in out, text
    assert "motor encoders only" not in out
    assert main(["show", "robot", "ur5e"]) == 0
    out = capsys.readouterr().out
    assert "servoj lookahead_time 0.1 s, gain 300" in out and "sensors: motor encoders only" in out


@pytest.mark.parametrize(
    ("robot", "planners", "field"),
    [
        ('interface = "fr4"', "", "robot.interface"),
        ("lowpass_hz = 0.0", "", "robot.lowpass_hz"),
        ("lowpass_hz = -5.0", "", "robot.lowpass_hz"),
        ("lowpass_hz = 600.0", "", "robot.lowpass_hz"),
        ("rate_limiter = 1", "", "robot.rate_limiter"),
        ("", "command_path = { lowpass_hz = 501.0 }", "planners[1].command_path.lowpass_hz"),
        ("", "command_path = { filter = true }", "planners[1].command_path.filter"),
    ],
)
@pytest.mark.parametrize("verb", ["validate", "plan", "run"])
def test_bad_interface_input_is_exit_2_naming_file_and_field(
    tmp_path: Path, capsys, robot: str, planners: str, field: str, verb: str
) -> None:
    path = scenario(tmp_path, robot, planners)
    argv = [verb, str(path), *(["--out", str(tmp_path / "o.csv")] if verb == "plan" else [])]
    assert main(argv) == 2
    err = one_line(capsys)
    assert f"{path}: {field}:" in err


def test_unknown_format_and_wrong_suffix_are_exit_2(tmp_path: Path, capsys) -> None:
    path = scenario(tmp_path)
    assert main(["plan", str(path), "--format", "yaml", "--out", str(tmp_path / "o.yaml")]) == 2
    assert "--format: unknown format 'yaml'" in one_line(capsys)
    assert main(["plan", str(path), "--format", "urscript", "--out", str(tmp_path / "o.script")]) == 2
    assert "--format: urscript needs a ur_servoj interface" in one_line(capsys)
    assert main(["plan", str(path), "--format", "franka", "--out", str(tmp_path / "o.json")]) == 2
    assert "--out: --format franka writes .csv files" in one_line(capsys)
    assert (
        main(["plan", str(path), "--format", "franka", "--rate", "500", "--out", str(tmp_path / "o.csv")])
        == 2
    )
    assert "--rate: franka streams at the interface's 1000 Hz" in one_line(capsys)


def test_a_profile_missing_a_limit_is_exit_2_naming_the_sidecar_field(tmp_path: Path, capsys) -> None:
    robot = tmp_path / "arm"
    shutil.copytree(ROBOTS_DIR / "planar2", robot)
    sidecar = robot / "robot.toml"
    sidecar.write_text(sidecar.read_text() + textwrap.dedent("""
        [interfaces.stream]
        rule = "franka_joint_position"
        rate_hz = 1000.0
        position_lower = -3.0
        position_upper = 3.0
        velocity = 2.0
        acceleration = 10.0
        sources = { limits = "chosen", rule = "chosen" }
        """))  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent("""
        [robot]
        model = "arm"
        [task]
        waypoints = [[0.0, 0.5], [0.3, 0.2]]
        times = [0.0, 1.0]
        [[planners]]
        kind = "quintic"
        """))  # fmt: skip
    home = find_robot("planar2").home.tolist()
    path.write_text(path.read_text().replace("[0.0, 0.5]", str(home)))
    assert main(["validate", str(path)]) == 2
    assert f"{sidecar}: `interfaces.stream.jerk`: missing" in one_line(capsys)
