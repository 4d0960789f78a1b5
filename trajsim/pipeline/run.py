"""run_scenario: plan -> (IK) -> simulate -> measure, keeping every finished result.

Planning comes first for every planner, so bad input is reported before any
simulation starts. Then each planner is simulated and measured in turn; a
diverged or failed planner is recorded as such and the others still run. Where the
controller and plant share a batch (`shares_a_batch`: a realistic plant under a
joint_impedance or a drive's lean loop) the planners' trajectories are simulated together
first (`simulate_many`: the same numbers, the per-step loop's cost shared), then measured
and reported in turn.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from trajsim.metrics.catalog import comparable, null_of
from trajsim.metrics.compute import compute_metrics, reference_as_met
from trajsim.metrics.smoothness import sim_jerk
from trajsim.pipeline.acceptance import command_path_of, logged_verdict, scenario_interface, start_pose
from trajsim.pipeline.plan import Planned
from trajsim.pipeline.retime_at_run import TimeScaledPose, retime_at_run
from trajsim.pipeline.robot_checks import load_scenario_robot, scenario_plant
from trajsim.pipeline.validate import validate
from trajsim.results import Event, Metrics, PlannerResult, PoseReference, ScenarioResult, Status
from trajsim.scenario.goal_change import KIND as GOAL_CHANGE
from trajsim.scenario.goal_change import goal_changes_for
from trajsim.scenario.parse import Expectation, Scenario
from trajsim.sim import Payload, Push, Robot, SimLog, shares_a_batch, simulate, simulate_many
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.log import POSE_RATE_HZ
from trajsim.trajectory import OnlineGenerator, PiecewisePolynomial, Sample, SetsGoal, Trajectory, max_delay_s

_DERIVATIVE_KINDS = ("position", "velocity", "acceleration", "jerk")


class GoalSchedule:
    """An online generator whose goal changes at given times (the `goal_change` disturbance)."""

    def __init__(self, generator: OnlineGenerator, changes: list[tuple[float, np.ndarray]]) -> None:
        if not isinstance(generator, SetsGoal):
            raise TypeError(f"{type(generator).__name__} cannot change its goal (it has no `set_goal`)")
        self._gen = generator
        self._changes = sorted(changes, key=lambda c: c[0])
        self._t = 0.0
        self._next = 0

    @property
    def duration(self) -> float:
        return self._gen.duration

    @property
    def dof(self) -> int:
        return self._gen.dof

    def reset(self) -> None:
        self._gen.reset()
        self._t, self._next = 0.0, 0

    def step(self, dt: float, feedback: np.ndarray | None = None):
        while self._next < len(self._changes) and self._t >= self._changes[self._next][0] - 1e-12:
            self._gen.set_goal(self._changes[self._next][1])
            self._next += 1
        self._t += dt
        return self._gen.step(dt, feedback)


def _disturbance_events(scenario: Scenario, planned: Planned) -> list[Event]:
    """Timeline events of what disturbs this planner's run: pushes (start and end), payloads,
    and the goal changes it takes (`goal_changes_for`)."""
    events = []
    for d in scenario.disturbances:
        p = d.params
        if d.kind == "push":
            text = f"push on {p['body']}: force {np.round(p['force'], 3).tolist()} N for {p['duration']} s"
            events.append(Event(float(p["start"]), "disturbance", text))
            end = float(p["start"]) + float(p["duration"])
            events.append(Event(end, "disturbance", f"push on {p['body']} ends"))
        elif d.kind == "payload":
            events.append(Event(0.0, "disturbance", f"payload of {p['mass']} kg on {p['body']}"))
    for start, goal in goal_changes_for(scenario, planned.label, planned.online):
        events.append(Event(start, GOAL_CHANGE, f"goal -> {np.round(goal, 4).tolist()}"))
    return events


def _sim_disturbances(scenario: Scenario) -> list[Any]:
    out: list[Any] = []
    for d in scenario.disturbances:
        p = d.params
        if d.kind == "push":
            torque, ramp = p.get("torque", np.zeros(3)), p.get("ramp", 0.0)
            out.append(Push(p["body"], p["force"], p["start"], p["duration"], torque, ramp))
        elif d.kind == "payload":
            out.append(Payload(p["body"], p["mass"], p.get("offset", np.zeros(3))))
    return out


def _measured_reference(reference: Trajectory | None, log) -> Sample:
    """The joint reference at the log's times: exact for trajectories, as fed for online ones.

    The log already holds a trajectory's position, velocity and acceleration at these times
    (`simulate` sampled it there): they are shared, not sampled and kept a second time, so a
    run keeps 3 x dof floats less per step; only the jerk is new.
    """
    if isinstance(reference, PiecewisePolynomial):  # the jerk alone: no (T, dof) arrays dropped
        return Sample(log.t, log.q_ref, log.qd_ref, log.qdd_ref, reference.derivatives(log.t, (3,))[0])
    if reference is not None:
        return Sample(log.t, log.q_ref, log.qd_ref, log.qdd_ref, reference.sample(log.t).qddd)
    # Differenced as the simulation's jerk is, so that the two compare like for like.
    return Sample(log.t, log.q_ref, log.qd_ref, log.qdd_ref, sim_jerk(log.t, log.qdd_ref))


@dataclass(frozen=True)
class Simulated:
    """A planner's joint reference and its run, simulated ahead with others (`in_lockstep`):
    what `run_planner` would otherwise compute first, and the events that computing logged."""

    reference: Trajectory
    pose_traj: Any  # the Cartesian planner's poses, or None
    planning_ms: float
    log: SimLog | None  # None until simulated
    nominal_s: float
    events: tuple[Event, ...]


def run_planner(
    scenario: Scenario, robot: Robot, planned: Planned, simulated: Simulated | None = None
) -> PlannerResult:
    """Simulate and measure one planned reference; never raises for a run that goes wrong.

    Three steps: the joint reference (`_joint_reference`: IK, retiming at run), the simulation
    (`_simulate`), the measurement (`_measure`). A failure in the first two is a failed result.
    `simulated`: the first two, done ahead with the scenario's other planners.
    """
    events = _disturbance_events(scenario, planned)
    shaped = planned.shaped
    if shaped is not None:
        events.insert(0, Event(0.0, "shaper", shaped.describe()))
    shaper = None if shaped is None else shaped.to_dict()
    label, kind = planned.label, planned.config.kind
    try:
        if simulated is None:
            reference, pose_traj, planning_ms = _joint_reference(scenario, robot, planned, events)
            reference, log, nominal_s = _simulate(scenario, robot, planned, reference, pose_traj)
        else:
            events.extend(simulated.events)
            reference, pose_traj, log = simulated.reference, simulated.pose_traj, simulated.log
            planning_ms, nominal_s = simulated.planning_ms, simulated.nominal_s
    except Exception as exc:  # a failed run is a result: report it, keep the others
        error = f"{type(exc).__name__}: {exc}"
        return PlannerResult(label, kind, Status.FAILED, error, events=tuple(events), shaper=shaper)
    if log.steps == 0:  # diverged in its very first step: a result, with nothing to measure
        error = f"simulation diverged at t = {log.diverged_at:.4f} s: {log.divergence}"
        events.append(Event(float(log.diverged_at), "divergence", error))
        events_ = tuple(events)
        return PlannerResult(label, kind, Status.DIVERGED, error, log=log, events=events_, shaper=shaper)
    trajectory = reference if isinstance(reference, Trajectory) else None
    metrics, ref, pose_ref, tau_ref, ee_ref, jerk_ref = _measure(
        scenario, robot, planned, trajectory, pose_traj, log, nominal_s, planning_ms
    )
    status, error = Status.OK, None
    if log.diverged:
        status = Status.DIVERGED
        error = f"simulation diverged at t = {log.diverged_at:.4f} s: {log.divergence}"
        events.append(Event(float(log.diverged_at), "divergence", error))
    acceptance = _acceptance(scenario, robot, planned, reference, log, nominal_s)
    if acceptance is not None and not acceptance.accepted:
        text = f"robot rejects: {acceptance.describe()}"
        events.append(Event(float(acceptance.time_s), "acceptance", text))
    return PlannerResult(
        label, kind, status, error, Metrics.from_dict(metrics), ref, pose_ref, log, tuple(events),
        tau_ref, ee_ref, jerk_ref, acceptance, shaper, None if shaped is None else shaped.unshaped(log.t),
    )  # fmt: skip


def _acceptance(scenario: Scenario, robot: Robot, planned: Planned, reference: Any, log, nominal_s: float):
    """The robot's verdict on this planner's joint reference, or for a torque interface on the
    simulated controller's torque (None: the robot has no interface profile), over its nominal
    duration and any delay it may take."""
    profile = scenario_interface(scenario, robot.spec)
    if profile is None:
        return None
    path = command_path_of(profile, scenario, planned.config)
    until = min(float(nominal_s) + max_delay_s(reference), float(log.t[-1]))
    names = robot.spec.joint_names
    tau = None
    if profile.rule == "franka_torque":  # the controller's torque as applied, less gravity,
        # which the robot adds to a user's torque itself (libfranka: the command excludes it)
        from trajsim.sim.inverse_fn import inverse_dynamics_fn

        dynamics, rest = inverse_dynamics_fn(robot), np.zeros(robot.spec.dof)
        gravity = np.array([dynamics(q, rest, rest) for q in log.q])
        tau = log.tau - gravity
    start = start_pose(scenario, robot.home)
    return logged_verdict(path, reference, log.t, log.q_ref, until, names, start, tau)


def _joint_reference(
    scenario: Scenario, robot: Robot, planned: Planned, events: list[Event]
) -> tuple[Any, Any, float]:
    """(joint reference, pose reference or None, planning ms so far): a Cartesian planner's
    poses through the IK, then retiming that needs the robot (torque, or after the IK)."""
    reference, pose_traj = planned.reference, None
    planning_ms = planned.planning_time_ms
    if planned.spec.space == "cartesian":
        from trajsim.ik.solve import solve_ik

        pose_traj = reference
        site = scenario.task.site or robot.ee_site
        start = time.perf_counter()
        ik = solve_ik(
            robot.model,
            site,
            pose_traj,
            robot.home,
            planned.limits,
            scenario.sim.timestep_s,
            planned.ik,
            joint_qpos_adr=robot.qpos_adr,
            joint_dof_adr=robot.dof_adr,
            duration_s=pose_traj.duration + scenario.sim.settle_s,  # IK runs through the settle too
        )
        planning_ms += (time.perf_counter() - start) * 1e3
        if ik.infeasible_steps:
            events.append(Event(0.0, "ik", f"{ik.infeasible_steps} IK steps infeasible: closest step taken"))
        reference = ik.trajectory
    if planned.config.retime and (pose_traj is not None or "torque" in planned.config.retime):
        start = time.perf_counter()
        reference, factor = retime_at_run(robot, reference, planned.limits, planned.config.retime,
                                          scenario.sim.timestep_s, cartesian=pose_traj is not None)
        planning_ms += (time.perf_counter() - start) * 1e3
        if pose_traj is not None and factor != 1.0:
            pose_traj = TimeScaledPose(pose_traj, factor)
    return reference, pose_traj, planning_ms


def _simulate(scenario: Scenario, robot: Robot, planned: Planned, reference: Any, pose_traj: Any):
    """(reference as simulated, log, nominal duration s). Simulated time: the nominal duration +
    settle, plus, for an online generator, its ``max_delay_s`` (0 when it has none): a generator
    that may wait (a DMP with phase stopping) still gets the whole settle after its delayed end.
    The sim loop is fixed-length and knows nothing of planners, so the delay is declared up front
    rather than detected. ``duration_s`` in the metrics stays the nominal duration."""
    delay_s = max_delay_s(reference)  # 0 for all but an online generator that may wait
    changes = goal_changes_for(scenario, planned.label, planned.online)
    if changes:
        reference = GoalSchedule(reference, changes)
    elif isinstance(reference, OnlineGenerator) and not isinstance(reference, Trajectory):
        reference.reset()
    nominal_s = (pose_traj if pose_traj is not None else reference).duration
    duration_s = nominal_s + delay_s + scenario.sim.settle_s
    options = _sim_options(scenario, robot)
    log = simulate(robot, reference, scenario.controller, duration_s=duration_s, **options)
    return reference, log, nominal_s


def _sim_options(scenario: Scenario, robot: Robot) -> dict[str, Any]:
    """What every run of `scenario` is simulated with besides its reference and duration."""
    return {
        "disturbances": _sim_disturbances(scenario),
        "timestep_s": scenario.sim.timestep_s,
        "plant": scenario_plant(scenario, robot.spec),
        "seed": scenario.seed,
        "pose_rate_hz": POSE_RATE_HZ,  # body poses serve the recording only: kept at its rate
    }


def in_lockstep(scenario: Scenario, robot: Robot, planned: dict[str, Planned]) -> dict[str, Simulated]:
    """The planners whose trajectories run in lockstep (`simulate_many`), simulated, by label:
    none unless the scenario's controller and plant share a batch (`shares_a_batch`) and two or
    more planners give trajectories. The rest (online generators, references that fail) run in
    `run_planner` as always, which then reports their errors; a reference that fails here is
    computed there again."""
    options = _sim_options(scenario, robot)
    batch = {k: options[k] for k in ("plant", "timestep_s", "disturbances")}
    shared = shares_a_batch(robot, scenario.controller, **batch)
    if not shared or sum(not item.online for item in planned.values()) < 2:
        return {}
    ready: dict[str, Simulated] = {}
    for item in planned.values():
        events: list[Event] = []
        try:
            reference, pose_traj, planning_ms = _joint_reference(scenario, robot, item, events)
        except Exception:  # run_planner reports it, with the planner's other events
            continue
        if isinstance(reference, Trajectory):
            nominal_s = (pose_traj if pose_traj is not None else reference).duration
            ready[item.label] = Simulated(reference, pose_traj, planning_ms, None, nominal_s, tuple(events))
    if len(ready) < 2:
        return {}
    durations = [r.nominal_s + scenario.sim.settle_s for r in ready.values()]  # a trajectory never waits
    try:
        logs = simulate_many(robot, [r.reference for r in ready.values()], scenario.controller,
                             durations_s=durations, **options)  # fmt: skip
    except Exception:  # each runs alone, and reports its own error
        return {}
    return {label: replace(r, log=log) for (label, r), log in zip(ready.items(), logs, strict=True)}


def _measure(
    scenario: Scenario,
    robot: Robot,
    planned: Planned,
    trajectory: Trajectory | None,
    pose_traj: Any,
    log,
    nominal_s: float,
    planning_ms: float,
):
    """(metrics dict, joint reference, pose reference, reference torque and end-effector
    path, jerk as met): the run measured against its reference."""
    ref = _measured_reference(trajectory, log)
    pose_ref = None
    if pose_traj is not None:
        ps = pose_traj.sample(log.t)
        pose_ref = PoseReference(ps.position, ps.quaternion)
    exact = steps = None
    if isinstance(trajectory, PiecewisePolynomial):
        exact = {k: trajectory.range(i) for i, k in enumerate(_DERIVATIVE_KINDS)}
        knots, dv = trajectory.steps(1)
        steps = (knots, dv, trajectory.steps(2)[1])
    tau_ref, ee_ref = reference_dynamics(robot, ref.q, ref.qd, ref.qdd)
    # The reference as met (steps counted) once: measured here and kept for the recording's plots.
    acc_met, jerk_ref = reference_as_met(ref, steps)
    metrics = compute_metrics(
        reference=Sample(ref.t, ref.q, ref.qd, acc_met, jerk_ref),
        log=log,
        limits=planned.limits,
        planning_time_ms=planning_ms,
        duration_s=float(nominal_s),
        reference_tau=tau_ref,
        pose_reference=pose_ref,
        exact_ranges=exact,
        clamp_torque=robot.limits.torque,  # what the model clamps at, whatever the planner's limits
        settle_tolerance_rad=scenario.sim.settle_tolerance_rad,
        reference_ee_pos=ee_ref,
    )
    return metrics, ref, pose_ref, tau_ref, ee_ref, jerk_ref


def iter_scenario(
    scenario: Scenario, *, only: list[str] | None = None, robot: Robot | None = None
) -> Iterator[tuple[Robot, PlannerResult]]:
    """Plan everything, then yield each planner's result as soon as it is measured (a batch's runs,
    `in_lockstep`, once the batch is simulated)."""
    robot = robot or load_scenario_robot(scenario)
    planned = validate(scenario, robot, only=only)
    simulated = in_lockstep(scenario, robot, planned)
    for item in planned.values():
        yield robot, run_planner(scenario, robot, item, simulated.get(item.label))


def metric_value(metrics: Metrics | None, path: tuple[str, ...]) -> Any:
    """The metric at a dotted path (e.g. violations.reference.jerk.samples), or None."""
    return None if metrics is None else metrics.value(path)


def check_expectations(expectations: tuple[Expectation, ...], results: dict[str, PlannerResult]) -> list[str]:
    """One message per failed expectation, naming planner, metric, value and bound."""
    failures = []
    for e in expectations:
        result = results.get(e.label)
        if result is None:
            continue  # the planner was not selected for this run
        name = f"{e.label}.{'.'.join(e.metric)}"
        if e.equals is not None:  # "label.acceptance" = "accepted" | "rejected" | an error name
            got = result.acceptance
            if got is None:
                failures.append(f"{name}: not checked ({result.status}; the robot has no interface profile?)")
            elif not (got.result == e.equals or (e.equals == "rejected" and not got.accepted)):
                failures.append(f"{name} = {got.describe()}, expected {e.equals}")
            continue
        raw = metric_value(result.metrics, e.metric)
        value = comparable(".".join(e.metric), raw) if result.metrics is not None else None
        if value is None:  # not measured: the planner failed, or the metric has no value here
            why = f"not measured ({result.status}: {result.error})" if result.error else None
            failures.append(f"{name}: {why or null_of('.'.join(e.metric)).says}")
            continue
        shown = f"{value:.6g}" if raw is not None else null_of(".".join(e.metric)).cell  # "never" reads +inf
        if e.max is not None and value > e.max:
            failures.append(f"{name} = {shown} exceeds max {e.max:.6g}")
        elif e.min is not None and value < e.min:
            failures.append(f"{name} = {shown} is below min {e.min:.6g}")
    return failures


def run_scenario(
    scenario: Scenario,
    *,
    only: list[str] | None = None,
    on_result: Callable[[Robot, PlannerResult], None] | None = None,
    robot: Robot | None = None,
) -> tuple[Robot, ScenarioResult]:
    """Run a whole scenario; `on_result` sees each planner's result as it finishes.

    `robot` is the scenario's robot when the caller has loaded it already.
    """
    results: dict[str, PlannerResult] = {}
    robot = robot or load_scenario_robot(scenario)
    for _, result in iter_scenario(scenario, only=only, robot=robot):
        results[result.label] = result
        if on_result is not None:
            on_result(robot, result)
    failures = check_expectations(scenario.expect, results)
    return robot, ScenarioResult(
        scenario.name, robot.name, str(Path(scenario.path)), results, tuple(failures)
    )
