"""Would the real robot take it: a scenario's interface profile resolved, a joint reference
sampled as its controller reads it and given the robot's verdict (`trajsim.interface.accept`),
and the robot's own limits on a reference before `trajsim plan` exports it. No MuJoCo."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajsim.errors import ScenarioError
from trajsim.interface.accept import (
    LimitBreach,
    Verdict,
    check_command,
    check_reference_limits,
    check_torque,
    cycle_times,
)
from trajsim.interface.profile import InterfaceProfile
from trajsim.pipeline.plan import sample_reference
from trajsim.robot_spec import RobotSpec
from trajsim.scenario.parse import PlannerConfig, Scenario
from trajsim.trajectory import RollsOut, Trajectory


@dataclass(frozen=True)
class CommandPath:
    """One planner's command path on the scenario's interface."""

    profile: InterfaceProfile
    rate_limiter: bool = False
    lowpass_hz: float | None = None


def scenario_interface(scenario: Scenario, spec: RobotSpec) -> InterfaceProfile | None:
    """The profile `[robot] interface` names (default the robot's first), None for a robot with
    none; an unknown name, or a command path the profile cannot take, is bad input."""
    path, name = str(scenario.path), scenario.robot.interface
    if not spec.interfaces:
        if name is not None:
            raise ScenarioError(path, "robot.interface", f"robot {spec.name!r} has no interface profiles")
        return None
    if name is None:
        name = next(iter(spec.interfaces))
    if name not in spec.interfaces:
        known = ", ".join(spec.interfaces)
        raise ScenarioError(path, "robot.interface", f"unknown interface {name!r}; {spec.name} has {known}")
    profile = spec.interfaces[name]
    check_command_path(path, "robot", profile, scenario.robot.rate_limiter, scenario.robot.lowpass_hz)
    for p in scenario.planners:
        c = command_path_of(profile, scenario, p)
        check_command_path(path, f"{p.field}.command_path", profile, c.rate_limiter, c.lowpass_hz)
    return profile


def start_pose(scenario: Scenario, home: np.ndarray) -> np.ndarray:
    """Where the robot stands when the motion starts: a joint task's first waypoint (the task
    starts there, `[robot] home` must equal it), else the robot's home (a Cartesian task's IK
    starts there); `home` is the robot's, the scenario's override applied."""
    if scenario.task.space == "joint":
        return np.asarray(scenario.task.waypoints[0], dtype=float)
    return np.asarray(home, dtype=float)


def check_command_path(
    path: str, where: str, profile: InterfaceProfile, limiter: bool, lowpass: float | None
) -> None:
    """Refuse a rate limiter where the profile has none, a cutoff above half its rate."""
    if limiter and profile.rate_limiter is None:
        raise ScenarioError(
            path,
            f"{where}.rate_limiter",
            f"interface {profile.name!r} has no rate limiter (libfranka's, Franka only)",
        )
    if lowpass is not None and lowpass > profile.rate_hz / 2:
        raise ScenarioError(path, f"{where}.lowpass_hz", f"{lowpass:g} Hz is above half the interface's "
                            f"{profile.rate_hz:g} Hz rate (the filter is discrete at that rate)")  # fmt: skip
    if lowpass is not None and profile.rule != "franka_joint_position":
        why = "models libfranka's filter on joint position commands; this interface takes none"
        raise ScenarioError(path, f"{where}.lowpass_hz", f"{why} ({profile.name}, {profile.rule})")


def command_path_of(profile: InterfaceProfile, scenario: Scenario, config: PlannerConfig) -> CommandPath:
    """The planner's command path: its `command_path` table over `[robot]`'s."""
    limiter = config.command_path.get("rate_limiter", scenario.robot.rate_limiter)
    lowpass = config.command_path.get("lowpass_hz", scenario.robot.lowpass_hz)
    return CommandPath(profile, bool(limiter), lowpass)


def verdict(path: CommandPath, q: np.ndarray, joint_names: tuple[str, ...], start: np.ndarray,
            tau: np.ndarray | None = None) -> Verdict:  # fmt: skip
    """The robot's verdict on the positions `q` (one row per control cycle from t = 0); for a
    torque interface, on the torques `tau` (N m, same rows) instead."""
    if path.profile.rule == "franka_torque":
        if tau is None:
            raise ValueError("a torque interface needs the reference's torque")
        return check_torque(tau, path.profile, joint_names)
    return check_command(q, path.profile, joint_names, start=start, rate_limiter=path.rate_limiter,
                         lowpass_hz=path.lowpass_hz)  # fmt: skip


def reference_verdict(
    path: CommandPath, reference: Trajectory | RollsOut, joint_names: tuple[str, ...], start: np.ndarray
) -> Verdict:
    """The verdict on a joint reference sampled at the interface's rate (`cycle_times`); an
    online generator rolled out open loop at that rate (in a run it is checked as fed)."""
    dt = 1.0 / path.profile.rate_hz
    if isinstance(reference, Trajectory):
        q = reference.sample(cycle_times(reference.duration, path.profile.rate_hz)).q
    else:
        q = reference.rollout(dt).q
    return verdict(path, q, joint_names, start)


def logged_verdict(
    path: CommandPath,
    reference: object,
    log_t: np.ndarray,
    q_ref: np.ndarray,
    until_s: float,
    joint_names: tuple[str, ...],
    start: np.ndarray,
    tau_ref: np.ndarray | None,
) -> Verdict:
    """The verdict in a run: a joint `Trajectory` sampled exactly at the control cycles, anything
    else (an online generator, as fed) from the log's reference, linear between its steps, up to
    `until_s`; a torque interface reads a torque (`tau_ref`, at `log_t`) so."""
    t = cycle_times(until_s, path.profile.rate_hz)
    tau = None
    if tau_ref is not None and path.profile.rule == "franka_torque":
        tau = np.column_stack([np.interp(t, log_t, tau_ref[:, j]) for j in range(tau_ref.shape[1])])
    if isinstance(reference, Trajectory) and tau is None:
        q = reference.sample(t).q
    else:
        q = np.column_stack([np.interp(t, log_t, q_ref[:, j]) for j in range(q_ref.shape[1])])
    return verdict(path, q, joint_names, start, tau)


def reference_limit_breach(reference: Trajectory | RollsOut, rate_hz: float, spec: RobotSpec,
                           profile: InterfaceProfile | None = None) -> LimitBreach | None:  # fmt: skip
    """The first sample (at `rate_hz`; an online generator rolled out) of a joint reference
    beyond the robot's limits: its
    interface profile's where the profile limits a quantity (the robot as commanded through it:
    an FR3 profile on the Panda model), the robot's own `[limits]` where it does not (`inf`:
    the UR5e's controller checks no acceleration, its chosen limit still applies)."""
    s = sample_reference(reference, rate_hz)
    lim = spec.limits if profile is None else profile.limits_over(spec.limits)
    magnitudes = {k: getattr(lim, k) for k in ("velocity", "acceleration", "jerk")}
    derivatives = (s.q, s.qd, s.qdd, s.qddd)
    return check_reference_limits(s.t, derivatives, lim.position_lower, lim.position_upper, magnitudes,
                                  spec.joint_names)  # fmt: skip
