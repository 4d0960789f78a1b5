"""The whole pipeline on the Panda: tracking against the issue's bounds, payload and controller
effects, divergence kept as a result, online generators and goal changes."""

from __future__ import annotations

import json
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT, metrics_with

from trajsim.cli import main
from trajsim.controller_config import ControllerConfig
from trajsim.pipeline.run import run_scenario
from trajsim.results import Metrics
from trajsim.scenario.parse import DisturbanceConfig, load_scenario

BASE = """
name = "run test"
[robot]
model = "panda"
[sim]
settle = 0.2
[controller]
kind = "computed_torque"
kp = 400.0
kd = 40.0
[task]
waypoints = [[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]]
times = [0.0, 2.0]
[[planners]]
kind = "quintic"
"""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("run") / "s.toml"
    path.write_text(textwrap.dedent(BASE))
    return load_scenario(path)


def rms(scenario) -> float:
    _, result = run_scenario(scenario)
    r = result.planners["quintic"]
    assert r.status == "ok", r.error
    return r.metrics.tracking_rms_rad


def test_controllers_and_payload(scenario) -> None:
    ct = rms(scenario)
    assert ct < 1e-3  # the bound: exact model, computed torque, quintic
    pd = rms(replace(scenario, controller=ControllerConfig("pd_gravity", 400.0, 40.0)))
    assert pd > 5 * ct  # feedback alone lags the reference visibly
    payload = (DisturbanceConfig(0, "payload", {"body": "link7", "mass": 2.0}),)
    assert rms(replace(scenario, disturbances=payload)) > 2 * ct
    pd_payload = replace(
        scenario, controller=ControllerConfig("pd_gravity", 400.0, 40.0), disturbances=payload
    )
    assert rms(pd_payload) > pd


def test_pid_feedforward_tracks_through_rollout(scenario) -> None:
    pid = rms(replace(scenario, controller=ControllerConfig("pid_feedforward", 400.0, 40.0, 10.0)))
    assert pid < 1e-2


def test_a_diverging_planner_is_a_result_and_the_others_run(tmp_path: Path, capsys) -> None:
    # The push (absurdly strong) starts after the short planner's run has ended, so only the
    # long one meets it: MuJoCo flags the state as unstable and resets it.
    text = BASE.replace('kind = "quintic"', 'kind = "quintic"\nname = "short"\nduration = 1.0')
    text += '\n[[planners]]\nkind = "septic"\nname = "long"\n'
    text += '\n[[disturbances]]\nkind = "push"\nbody = "link7"\nforce = [0.0, 0.0, 1e15]\n'
    text += "start = 1.5\nduration = 0.1\n"
    path = tmp_path / "diverge.toml"
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "r.json"
    assert main(["run", str(path), "--json", str(out), "--rrd", str(tmp_path / "r.rrd")]) == 0
    doc = json.loads(out.read_text())
    assert doc["planners"]["short"]["status"] == "ok"
    long = doc["planners"]["long"]
    assert long["status"] == "diverged"
    assert "diverged at t = 1.5" in long["error"]
    assert long["metrics"]["tracking_rms_rad"] is not None
    assert (tmp_path / "r.rrd").stat().st_size > 0
    assert "diverged" in capsys.readouterr().out


def test_reference_torque_violation_is_measured(scenario) -> None:
    fast = replace(scenario, task=replace(scenario.task, times=np.array([0.0, 0.25])))
    _, result = run_scenario(fast)
    torque = result.planners["quintic"].metrics.violations.reference.torque
    assert torque.samples > 0 and torque.worst_ratio > 0


@pytest.mark.parametrize("controller", ["computed_torque", "pd_gravity", "pid_feedforward"])
def test_divergence_in_the_first_step_is_a_result(tmp_path: Path, controller: str) -> None:
    # An absurd push from t = 0 makes MuJoCo reset the state in step 0: the log has no
    # valid row, which must still be a "diverged" result (no traceback), at t = 0.
    text = BASE.replace('"computed_torque"', f'"{controller}"')
    text += '\n[[disturbances]]\nkind = "push"\nbody = "link7"\nforce = [0.0, 0.0, 1e300]\n'
    text += "start = 0.0\nduration = 0.1\n"
    path = tmp_path / "diverge0.toml"
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "r.json"
    assert main(["run", str(path), "--quiet", "--json", str(out)]) == 0
    entry = json.loads(out.read_text())["planners"]["quintic"]
    assert entry["status"] == "diverged"
    assert "diverged at t = 0.0000 s" in entry["error"]


def _result(label: str, metrics: Metrics | None, status: str = "ok", error: str | None = None):
    from trajsim.results import PlannerResult

    return PlannerResult(label, "quintic", status, error, metrics=metrics)


@pytest.mark.parametrize(
    ("value", "low", "high", "failure"),
    [
        (0.5, 0.2, 1.0, None),
        (0.2, 0.2, 1.0, None),  # bounds are inclusive
        (1.0, 0.2, 1.0, None),
        (0.1, 0.2, 1.0, "p.tracking_rms_rad = 0.1 is below min 0.2"),
        (1.5, 0.2, 1.0, "p.tracking_rms_rad = 1.5 exceeds max 1"),
        (0.1, 0.2, None, "p.tracking_rms_rad = 0.1 is below min 0.2"),
        (9.0, None, 1.0, "p.tracking_rms_rad = 9 exceeds max 1"),
    ],
)
def test_expectations_check_both_bounds(value, low, high, failure) -> None:
    from trajsim.pipeline.run import check_expectations
    from trajsim.scenario.parse import Expectation

    expect = (Expectation("p.tracking_rms_rad", "p", ("tracking_rms_rad",), low, high),)
    got = check_expectations(expect, {"p": _result("p", metrics_with(tracking_rms_rad=value))})
    assert got == ([] if failure is None else [failure])


def test_expectations_of_unmeasured_and_unselected_planners() -> None:
    from trajsim.pipeline.run import check_expectations
    from trajsim.scenario.parse import Expectation

    nested = ("violations", "simulation", "torque", "samples")
    expect = (
        Expectation("p.x", "p", nested, None, 0.0),
        Expectation("q.x", "q", ("tracking_rms_rad",), 0.1, None),  # q was not run: not checked
    )
    failed = _result("p", None, status="failed", error="IK infeasible")
    assert check_expectations(expect, {"p": failed}) == [
        "p.violations.simulation.torque.samples: not measured (failed: IK infeasible)"
    ]
    measured = _result("p", metrics_with(violations__simulation__torque__samples=3))
    assert check_expectations(expect, {"p": measured}) == [
        "p.violations.simulation.torque.samples = 3 exceeds max 0"
    ]


FAST = """
name = "too fast for the motors"
[robot]
model = "planar2"
[sim]
timestep = 0.002
settle = 0.1
[controller]
kind = "computed_torque"
[task]
waypoints = [[0.0, 0.0], [1.5, 0.0]]
times = [0.0, 0.3]
[[planners]]
kind = "quintic"
"""


def test_torque_saturation_is_measured_where_mujoco_clamped_the_torque(tmp_path: Path) -> None:
    """The applied torque cannot exceed the limit (MuJoCo clamps it), so its saturation is the metric.

    Checked against the model MuJoCo ran: the samples at which a joint's applied
    torque equals its actuator's force range, read from the MjModel.
    """

    from trajsim.report import format_table

    path = tmp_path / "fast.toml"
    path.write_text(FAST)
    robot, result = run_scenario(load_scenario(path))
    r = result.planners["quintic"]
    log, m = r.log, r.metrics
    model = robot.model
    bound = np.array([model.jnt_actfrcrange[model.joint(j).id][1] for j in robot.spec.joint_names])
    if not np.all(bound > 0):  # the motor's own ctrlrange bounds it instead
        bound = np.abs(model.actuator_ctrlrange[:, 1] * model.actuator_gear[:, 0])
    at = np.any(np.abs(log.tau) >= bound * (1 - 1e-12), axis=1)
    assert at.sum() > 10  # the quintic asks ~4x joint 1's 50 N m: it saturates for a while
    dt = log.t[1] - log.t[0]
    interior = at[1:-1].sum() + 0.5 * (at[0] + at[-1])
    assert m.torque_saturated_s == pytest.approx(interior * dt, rel=1e-9)
    assert m.violations.simulation.torque.samples == 0  # never over: clamped
    assert m.violations.reference.torque.samples > 0  # the reference asked for more
    assert f"τ sat {m.torque_saturated_s:.3g}s" in format_table(result)


def test_events_name_what_happened_to_each_planner() -> None:
    """A goal change is an event of the planner it moves only; a push has a start and an end."""
    root = ROOT / "scenarios"
    _, result = run_scenario(load_scenario(root / "dmp_goal_change.toml"))
    kinds = {label: [e.kind for e in r.events] for label, r in result.planners.items()}
    assert "goal_change" in kinds["dmp"] and "goal_change" not in kinds["demo"]  # the quintic cannot move
    _, pushed = run_scenario(load_scenario(root / "push.toml"), only=["quintic"])
    pushes = [(e.time_s, e.text) for e in pushed.planners["quintic"].events if e.kind == "disturbance"]
    assert [t for t, _ in pushes] == [pytest.approx(1.0), pytest.approx(1.1)]
    assert pushes[1][1] == "push on link7 ends"


def test_the_task_site_is_the_end_effector_that_is_measured(tmp_path: Path) -> None:
    """`task.site` names the end effector: logged, measured, recorded (the model's default was).

    planar2 with a second site at the elbow, whose path is (cos q1, 0, 2.5 + sin q1) in closed form.
    """
    import shutil

    folder = tmp_path / "planar2_elbow"
    shutil.copytree(ROOT / "trajsim" / "robots" / "planar2", folder)
    xml = folder / "planar2.xml"
    elbow = '<body name="link2" pos="1 0 0">\n        <site name="elbow"/>'
    xml.write_text(xml.read_text().replace('<body name="link2" pos="1 0 0">', elbow))
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        f"""
name = "elbow"
[robot]
model = "{folder / "robot.toml"}"
[sim]
timestep = 0.002
settle = 0.05
[task]
site = "elbow"
waypoints = [[0.0, 0.0], [0.5, 0.3]]
times = [0.0, 0.3]
[[planners]]
kind = "quintic"
"""
    )
    robot, result = run_scenario(load_scenario(scenario))
    assert robot.ee_site == "elbow"
    log = result.planners["quintic"].log
    q1 = log.q[:, 0]
    elbow_path = np.column_stack([np.cos(q1), 0 * q1, 2.5 + np.sin(q1)])
    np.testing.assert_allclose(log.ee_pos, elbow_path, atol=1e-9)


def test_tighter_planner_torque_limits_are_violations_not_saturation(tmp_path: Path) -> None:
    """The model clamps at the robot's torque; a planner's tighter limit is measured, not applied."""
    path = tmp_path / "tight.toml"
    path.write_text(FAST.replace("times = [0.0, 0.3]", "times = [0.0, 2.0]").replace(
        'kind = "quintic"', 'kind = "quintic"\nlimits = { torque = 1.0 }'
    ))  # fmt: skip
    _, result = run_scenario(load_scenario(path))
    m = result.planners["quintic"].metrics
    assert m.torque_saturated_s == 0.0  # a 2 s move never reaches 50 / 20 N m
    assert m.violations.simulation.torque.samples > 0  # but holds more than 1 N m


LIFT = """
name = "lift the planar arm"
[robot]
model = "planar2"
[sim]
settle = 0.2
[controller]
kind = "computed_torque"
[task]
waypoints = [[-1.5707963267948966, 0.0], [0.0, 0.0]]
times = [0.0, 2.0]
[[planners]]
kind = "quintic"
"""


def test_rigid_arm_energy_is_the_potential_energy_gained_and_it_settles_at_once(tmp_path: Path) -> None:
    """planar2 lifted from hanging to horizontal, elbow straight, slowly enough that the shoulder's
    torque (gravity 19.6 cos q1 N m, at most 2.67 kg m^2 x 2.3 rad/s^2 of inertia) never opposes
    the motion: the power is >= 0, so ∫|τ·q̇| dt is the work done, m g Δz = 9.81 (0.5 + 1.5) J
    (kinetic energy is 0 at both ends; the model has no friction)."""
    from trajsim.report import format_table

    path = tmp_path / "lift.toml"
    path.write_text(LIFT)
    _, result = run_scenario(load_scenario(path))
    r = result.planners["quintic"]
    m, log = r.metrics, r.log
    assert r.status == "ok", r.error
    assert np.all(np.sum(log.tau * log.qd, axis=1) > -1e-6)  # the premise: no braking
    assert m.energy_j == pytest.approx(9.81 * 2.0, rel=2e-3)
    assert m.deflection_max_rad == 0.0  # rigid: motor and link are one
    assert m.peak_torque_nm == pytest.approx(np.abs(log.tau).max())
    assert m.residual_vibration_rad < 1e-4 and m.settling_time_s == 0.0 and m.overshoot_rad < 1e-4
    assert m.sparc_ee_sim == pytest.approx(m.sparc_ee_ref, abs=1e-3)  # it follows its reference
    table = format_table(result)
    assert max(len(line) for line in table.splitlines()) <= 120
    assert "resid rad" in table and "settle s" in table
    header = lambda text: text.splitlines()[1]  # noqa: E731
    narrow = format_table(result, width=90)
    assert max(len(line) for line in narrow.splitlines()[:4]) <= 90
    assert "jerk sim" not in header(narrow) and "steps/s" not in header(narrow)  # left out first
    assert "rms rad" in header(narrow) and "resid rad" in header(narrow)  # never left out
    left_out = narrow[narrow.index("not shown at 90 columns: "):]  # wrapped to the width
    assert "jerk sim" in left_out and max(len(line) for line in narrow.splitlines()) <= 90
    never = replace(r, metrics=replace(m, settling_time_s=None))
    assert "never" in format_table(replace(result, planners={"quintic": never}))


REALISTIC = (
    BASE.replace('kind = "computed_torque"\nkp = 400.0\nkd = 40.0', 'kind = "{kind}"')
    .replace("[task]", '[plant]\npreset = "realistic"\n[task]')
    .replace("times = [0.0, 2.0]", "times = [0.0, 0.6]")
    + '\n[[planners]]\nkind = "cubic"\n[[planners]]\nkind = "double_s"\nduration = 0.8\n'
    + '[[planners]]\nkind = "dmp"\ndemo_from = "cubic"\n'  # online: it runs alone
)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in d.items():
        if isinstance(value, dict):
            out |= _flat(value, f"{prefix}{key}.")
        else:
            out[prefix + key] = value
    return out


FIT_REL = 1e-4
"""A joint_impedance's ringing fit (`trajsim.metrics.vibration`) together and alone: its logs are equal
to rounding (the law regrouped in lockstep, its gravity from the plant's kinematics: the angles
differ by ~2e-15 relative), and on a ringing as small as these short moves leave (0.1-0.2 mrad at
65-75 Hz, near the sensor noise) the Levenberg-Marquardt stops in a flat valley: the amplitude moves
by up to 4e-6 relative, the frequency by 1.4e-6 (and by 4e-6 to 8e-6 under 1e-13 of noise on the
angles). Every other metric, and a drive's ringing (its lockstep equal bit for bit), to 1e-9."""


def assert_same_together_and_alone(scenario, loop: str, labels: set[str], monkeypatch) -> None:
    """`run_scenario` simulates `scenario`'s trajectories together (`in_lockstep`, through the
    lockstep `loop`); each planner's status, events and metrics are what it gets run alone (`only`)."""
    from trajsim.plant import run

    batches: list[int] = []
    real = getattr(run, loop)
    monkeypatch.setattr(run, loop, lambda *a, **k: batches.append(1) or real(*a, **k))
    _, together = run_scenario(scenario)
    assert set(together.planners) == labels
    assert batches == [1]  # the trajectories together; an online generator alone
    for label, result in together.planners.items():
        _, alone = run_scenario(scenario, only=[label])
        single = alone.planners[label]
        assert (result.status, result.error) == (single.status, single.error), label
        assert [(e.time_s, e.kind, e.text) for e in result.events] == [
            (e.time_s, e.kind, e.text) for e in single.events
        ], label
        got, want = _flat(result.metrics.to_dict()), _flat(single.metrics.to_dict())
        assert got.keys() == want.keys()
        assert got["planning_time_ms"] > 0.0  # the planner's own, kept through the batch
        for key, value in want.items():
            if key.endswith("_ms") or "per_s" in key:
                continue  # the machine's, not the run's
            if isinstance(value, float) and np.isfinite(value):
                fitted = key.startswith("ringing_") and loop == "impedance_lockstep"
                rel = FIT_REL if fitted else 1e-9
                assert got[key] == pytest.approx(value, rel=rel, abs=1e-12), (label, key)
            else:
                assert got[key] == value, (label, key)
    assert batches == [1]  # alone, nothing shares a batch


@pytest.mark.parametrize("kind", ["joint_impedance", "servo"])
def test_a_realistic_scenarios_planners_read_the_same_together_and_alone(
    tmp_path: Path, kind: str, monkeypatch
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(REALISTIC.replace("{kind}", kind)))
    loop = "impedance_lockstep" if kind == "joint_impedance" else "drive_lockstep"
    labels = {"quintic", "cubic", "double_s", "dmp"}
    assert_same_together_and_alone(load_scenario(path), loop, labels, monkeypatch)


CARTESIAN = """
name = "cartesian together"
[plant]
preset = "realistic"
[robot]
model = "panda"
[sim]
settle = 0.2
[controller]
kind = "servo"
[task]
space = "cartesian"
waypoints = [[0.30702, 0.0, 0.59027, 0.0, 0.9239557, -0.3824995, 0.0],
             [0.35702, 0.0, 0.59027, 0.0, 0.923803, 0.382868, 0.0]]
times = [0.0, 0.5]
[ik]
bounds = ["position", "velocity", "acceleration"]
[[planners]]
kind = "cartesian_linear"
[[planners]]
kind = "slerp"
"""


def test_cartesian_planners_through_the_ik_read_the_same_together_and_alone(tmp_path: Path, monkeypatch):
    """Their joint references come from the IK ahead of the batch: the IK's events, the pose
    reference and the planning time travel with each run (`Simulated`)."""
    path = tmp_path / "c.toml"
    path.write_text(textwrap.dedent(CARTESIAN))
    labels = {"cartesian_linear", "slerp"}
    assert_same_together_and_alone(load_scenario(path), "drive_lockstep", labels, monkeypatch)


def test_what_the_joint_reference_logs_reaches_each_planners_events_once(tmp_path: Path, monkeypatch):
    """Events logged while a joint reference is made (the IK's, retiming's) travel with the run
    simulated ahead in the batch, once each, as when the planner runs alone."""
    from trajsim.pipeline import run
    from trajsim.results import Event

    made = run._joint_reference

    def marked(scenario, robot, planned, events):
        out = made(scenario, robot, planned, events)
        events.append(Event(0.0, "ik", f"made {planned.label}"))
        return out

    monkeypatch.setattr(run, "_joint_reference", marked)
    path = tmp_path / "c.toml"
    path.write_text(textwrap.dedent(CARTESIAN))
    _, result = run_scenario(load_scenario(path))
    for label, planner in result.planners.items():
        assert [e.text for e in planner.events if e.kind == "ik"] == [f"made {label}"], label
