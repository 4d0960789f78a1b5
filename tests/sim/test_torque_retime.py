"""retime to torque: MuJoCo's inverse dynamics at the retimed samples is the reference.

The solver predicts the time scaling from three inverse-dynamics passes of the original
reference; every check here recomputes the torque with `mj_inverse` at the retimed trajectory.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from _helpers import ROOT

from trajsim.errors import PlannerError, ScenarioError
from trajsim.limits import JointLimits
from trajsim.pipeline.plan import plan_one
from trajsim.pipeline.run import run_scenario
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.planners.polynomial import quintic
from trajsim.scenario import parse_scenario
from trajsim.sim import load_robot
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.torque_retime import peak_torque_ratio, torque_grid, torque_retime
from trajsim.task import JointTask


def _ratio(robot, traj, lim, dt=1e-3):
    return peak_torque_ratio(robot, traj.sample(torque_grid(traj, dt)), lim)


@pytest.mark.parametrize("model", ["planar2", "panda", "jaco"])
def test_retimed_reference_touches_its_tightest_torque_limit(model):
    """planar2: rigid bodies only; panda: armature; jaco: damping and friction loss as well."""
    robot = load_robot(model, ROOT)
    lim = robot.limits
    rng = np.random.default_rng(3)
    goal = np.clip(robot.home + rng.uniform(-0.6, 0.6, robot.dof), lim.position_lower, lim.position_upper)
    traj = double_s(JointTask(np.stack([robot.home, goal])), lim)
    before = _ratio(robot, traj, lim.torque)
    for scale in (0.6, 3.0):  # a tight limit slows it down, a loose one lets it speed up
        torque = np.maximum(lim.torque * before * scale, 1e-3)
        # gravity alone must stay within: raise the limit where the rest torque would exceed it
        s = traj.sample(torque_grid(traj, 1e-3))
        rest = reference_dynamics(robot, s.q, 0 * s.qd, 0 * s.qdd, path=False)[0]
        torque = np.maximum(torque, 1.05 * np.abs(rest).max(axis=0))
        out = torque_retime(robot, traj, torque, 1e-3)
        assert _ratio(robot, out, torque) == pytest.approx(1.0, abs=1e-6)
        # the smallest scaling: a hair faster breaks the limit
        assert _ratio(robot, out.time_scaled(1 - 1e-4), torque) > 1.0
        # the path is the same, only slower or faster
        np.testing.assert_allclose(out.sample(out.duration * np.linspace(0, 1, 11)).q,
                                   traj.sample(traj.duration * np.linspace(0, 1, 11)).q, atol=1e-12)


def test_gravity_beyond_the_limit_is_a_planner_error_and_speedup_can_be_refused():
    robot = load_robot("planar2", ROOT)
    lim = robot.limits
    traj = quintic(JointTask(np.array([[0.0, 0.0], [0.2, 0.1]]), times=np.array([0.0, 2.0])), lim)
    # horizontal arm: gravity is m g (l/2) + m g (3 l / 2) = 2 g = 19.6 N m at the shoulder
    with pytest.raises(PlannerError, match=r"^joint1 needs .* at rest"):
        torque_retime(robot, traj, np.array([10.0, 20.0]), 1e-3)
    with pytest.raises(PlannerError, match="no joint has a finite torque limit"):
        torque_retime(robot, traj, np.full(2, np.inf), 1e-3)
    assert _ratio(robot, traj, lim.torque) < 1.0
    assert torque_retime(robot, traj, lim.torque, 1e-3, allow_speedup=False) is traj


SCENARIO = """
name = "torque retime"
[robot]
model = "planar2"
[sim]
timestep = 0.001
settle = 0.05
[controller]
kind = "computed_torque"
[task]
waypoints = [[0.0, 0.0], [1.2, -0.8]]
[[planners]]
kind = "double_s"
name = "kinematic"
limits = { torque = [30.0, 12.0] }
retime = true
[[planners]]
kind = "double_s"
name = "both"
limits = { torque = [30.0, 12.0] }
retime = ["velocity", "acceleration", "jerk", "torque"]
"""


def test_run_composes_torque_with_kinematic_limits_and_refuses_no_torque_limits(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    scenario = parse_scenario(tomllib.loads(SCENARIO), path)
    _, result = run_scenario(scenario)
    kin, both = result.planners["kinematic"], result.planners["both"]
    assert kin.status == "ok" and both.status == "ok"
    lim = np.array([30.0, 12.0])
    tau_kin, tau = kin.reference_tau, both.reference_tau  # mj_inverse at the simulation's samples
    assert np.max(np.abs(tau_kin) / lim) > 1.05  # the kinematic retime leaves it over the torque limit
    assert np.max(np.abs(tau) / lim) <= 1.0 + 1e-6  # at the simulation's samples too
    assert np.max(np.abs(tau) / lim) >= 1.0 - 1e-3
    assert both.metrics.duration_s > kin.metrics.duration_s
    # composed: the kinematic limits still hold (torque only slowed it down)
    for key, cap in (("qd", 5.0), ("qdd", 20.0)):
        assert np.max(np.abs(getattr(both.reference, key))) <= cap * (1 + 1e-9)
    unlimited = JointLimits(-np.full(2, 3.0), np.full(2, 3.0), 5.0, 20.0, 1000.0, np.inf)
    config = scenario.planners[1]
    config = type(config)(config.index, config.kind, config.name, None, config.retime, {}, {})
    with pytest.raises(ScenarioError, match=r"planners\[1\]\.retime: names torque"):
        plan_one(scenario, config, unlimited)


def test_toppra_torque_constraint_on_mujocos_inverse_dynamics():
    """toppra with its JointTorqueConstraint: slower than without, torque near its limit (toppra
    bounds it at the grid points of a collocation scheme and its output is a spline fit of them,
    so within several per cent, not exactly: that is toppra's answer, measured here)."""
    from trajsim.planners.peers import toppra_planner
    from trajsim.sim.inverse_fn import inverse_dynamics_fn

    robot = load_robot("panda", ROOT)
    lim = robot.limits
    goal = robot.home + np.array([0.8, 0.585, 0.5, 0.756, 0.8, 0.429, 0.715])
    task = JointTask(np.stack([robot.home, goal]))
    torque = np.array([15.0, 25.0, 15.0, 25.0, 2.0, 3.0, 1.0])
    tight = JointLimits(lim.position_lower, lim.position_upper, lim.velocity, lim.acceleration,
                        lim.jerk, torque)
    free = toppra_planner(task, tight)
    fn = inverse_dynamics_fn(robot)
    out = toppra_planner(task, tight, torque=True, inverse_dynamics=fn)
    assert out.duration > free.duration
    assert _ratio(robot, free, torque) > 1.2
    assert 0.95 < _ratio(robot, out, torque) < 1.1
    # the callable is MuJoCo's inverse dynamics at one state
    s = out.sample([0.3 * out.duration])
    np.testing.assert_allclose(fn(s.q[0], s.qd[0], s.qdd[0]),
                               reference_dynamics(robot, s.q, s.qd, s.qdd, path=False)[0][0], rtol=1e-12)
    with pytest.raises(ValueError, match="inverse dynamics"):
        toppra_planner(task, tight, torque=True)


CARTESIAN = (ROOT / "scenarios" / "near_limits.toml").read_text().split("[[planners]]")[0] + """
[[planners]]
kind = "cartesian_linear"
name = "raw"
ik = { bounds = ["position"] }

[[planners]]
kind = "cartesian_linear"
name = "retimed"
ik = { bounds = ["position"] }
limits = { torque = [20.0, 40.0, 20.0, 30.0, 5.0, 5.0, 5.0] }
retime = ["velocity", "acceleration", "torque"]
"""


def test_a_cartesian_planners_ik_reference_is_retimed_and_its_pose_reference_with_it(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(CARTESIAN)
    _, result = run_scenario(parse_scenario(tomllib.loads(CARTESIAN), path))
    raw, out = result.planners["raw"], result.planners["retimed"]
    assert raw.status == "ok" and out.status == "ok"
    v = raw.metrics.violations.reference
    assert v.velocity.samples > 0 and v.acceleration.samples > 0  # the IK breaks them
    v = out.metrics.violations.reference
    assert v.velocity.samples == v.acceleration.samples == v.torque.samples == 0
    assert out.metrics.duration_s > 1.4 * raw.metrics.duration_s
    # the pose reference was slowed alike: the arm follows it to a fraction of a millimetre (against
    # the unscaled pose, a 0.43 m move 1.4 times slower would be centimetres behind)
    assert out.metrics.ee_position_rms_m < 1e-3
    lim = np.array([20.0, 40.0, 20.0, 30.0, 5.0, 5.0, 5.0])
    assert np.max(np.abs(out.reference_tau) / lim) <= 1.0 + 1e-6
