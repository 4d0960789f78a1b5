"""Scenario planners -> references: resolve limits, build the task, call the factory, retime.

This stage needs no MuJoCo for joint-space planners, so `trajsim plan` and
`trajsim validate` use it directly. Cartesian planners produce a pose
reference here; the run turns it into joint motion with IK.
"""

from __future__ import annotations

import inspect
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from trajsim.errors import PlannerError, ScenarioError
from trajsim.ik.config import IKConfig
from trajsim.interface.profile import InterfaceProfile
from trajsim.limits import JointLimits
from trajsim.planners import registry
from trajsim.planners.registry import PlannerSpec
from trajsim.planners.shaping import Shaped, ShaperError, length_s, shape
from trajsim.retime import KINEMATIC, retime
from trajsim.scenario.parse import PlannerConfig, Scenario, check_step_count, steps_text
from trajsim.task import CartesianTask, JointTask
from trajsim.trajectory import OnlineGenerator, PiecewisePolynomial, RollsOut, Sample, Trajectory, max_delay_s

DEMO_RATE_HZ = 1000.0
"""Rate at which another planner's reference is sampled to serve as a demonstration."""


@dataclass(frozen=True)
class Planned:
    """One planner's reference, before simulation.

    Attributes:
        config: its scenario entry.
        spec: its registered kind.
        reference: a joint `Trajectory` or `OnlineGenerator`, or a pose
            reference (a `PoseTrajectory`) for Cartesian planners.
        limits: the limits it was planned (and is measured) against.
        planning_time_ms: wall time of the factory call and retiming.
        ik: the IK settings (scenario `[ik]` and the planner's `ik` table) for
            Cartesian planners, validated here so that a bad one stops the run
            before anything is simulated; None for joint planners.
        shaped: what its `shaper` did (impulses, extra duration, the unshaped reference),
            or None without one.
    """

    config: PlannerConfig
    spec: PlannerSpec
    reference: Any
    limits: JointLimits
    planning_time_ms: float
    ik: IKConfig | None = None
    shaped: Shaped | None = None

    @property
    def label(self) -> str:
        return self.config.name

    @property
    def online(self) -> bool:
        return isinstance(self.reference, OnlineGenerator) and not isinstance(self.reference, Trajectory)


def resolve_limits(
    robot_limits: JointLimits, config: PlannerConfig, interface: InterfaceProfile | None = None
) -> JointLimits:
    """The planner's limits: the robot's, with the scenario's overrides applied, or with
    `limits = "interface"` the robot as its interface commands it (`InterfaceProfile.limits_over`)."""
    if isinstance(config.limits, dict):
        return robot_limits.with_overrides(config.limits)
    if config.limits == "interface":
        if interface is None:
            raise ValueError('`limits = "interface"` needs a robot with interface profiles; it has none')
        return interface.limits_over(robot_limits)
    return robot_limits


def sample_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """k / rate_hz from 0, ending exactly at `duration_s` (appended when the grid falls short)."""
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if duration_s - t[-1] <= 1e-9 / rate_hz:  # the grid ends at the end, up to rounding
        t[-1] = duration_s
    else:
        t = np.append(t, duration_s)
    return t


def sample_reference(reference: Trajectory | OnlineGenerator, rate_hz: float) -> Sample:
    """A reference sampled from 0 to its duration inclusive at `rate_hz` (online ones rolled out)."""
    if not isinstance(reference, Trajectory) and isinstance(reference, RollsOut):
        return reference.rollout(1.0 / rate_hz)
    return reference.sample(sample_times(reference.duration, rate_hz))


def _task(scenario: Scenario, demo: Any, site: str | None) -> JointTask | CartesianTask:
    task = scenario.task
    if task.space == "cartesian":
        demo_t = demo_poses = None
        if demo is not None:  # another Cartesian planner's reference, sampled (a PoseSample)
            demo_t, demo_poses = demo.t, np.hstack([demo.position, demo.quaternion])
        elif task.demo is not None:  # the task's demonstration file: (times, poses)
            demo_t, demo_poses = task.demo
        return CartesianTask(task.waypoints, task.times, site or task.site or "ee", demo_t, demo_poses)
    return JointTask(
        task.waypoints,
        task.times,
        task.velocities,
        task.accelerations,
        demo if demo is not None else task.demo,
    )


def _check_run_length(scenario: Scenario, where: str, reference: Any) -> None:
    """Refuse a planner whose run (its duration, any delay it may take, the settle) would exceed
    the cap (`check_step_count`): the loader checks `task.times`, but a planner's own `duration` or
    `max_delay_s` can be longer, and the run would exhaust memory instead of failing."""
    delay = max_delay_s(reference)
    seconds = float(reference.duration) + delay + scenario.sim.settle_s
    steps = seconds / scenario.sim.timestep_s
    counted = (f"runs {seconds:.6g} s (duration, delay and settle) at a {scenario.sim.timestep_s:g} s "
               f"timestep: {steps_text(steps)} simulation steps")
    check_step_count(scenario.path, where, steps, counted)


def _timed_call(call: Callable[[], Any]) -> tuple[Any, float]:
    """`call()` and its wall time in ms, free of the imports its first call makes.

    Planners import scipy (or a peer library) on first use, so that `trajsim list` and `validate`
    load only what the scenario's planners need; the first planner of a run must not be charged
    that import (0.5-2 s for scipy). A call that grew `sys.modules` is therefore made again and
    the second is timed: a factory is a pure function of its arguments, and it happens once per
    library and process.
    """
    modules = len(sys.modules)
    start = time.perf_counter()
    result = call()
    elapsed_ms = (time.perf_counter() - start) * 1e3
    if len(sys.modules) > modules:
        start = time.perf_counter()
        result = call()
        elapsed_ms = (time.perf_counter() - start) * 1e3
    return result, elapsed_ms


def plan_one(
    scenario: Scenario,
    config: PlannerConfig,
    robot_limits: JointLimits,
    *,
    demo: Sample | None = None,
    site: str | None = None,
    dynamics: Any = None,
    modes: ModesFn | None = None,
    interface: InterfaceProfile | None = None,
) -> Planned:
    """Plan one scenario planner; bad arguments become a `ScenarioError` naming its entry.

    `dynamics` is the robot's inverse dynamics tau(q, qd, qdd) when the caller has the model
    loaded (planning itself needs no MuJoCo); a factory taking `inverse_dynamics` gets it.
    `modes` gives the arm's mode frequencies at a pose, for a `shaper` tuned to "modeN".
    """
    spec = registry.get(config.kind)
    try:
        limits = resolve_limits(robot_limits, config, interface)
    except ValueError as exc:
        raise ScenarioError(str(scenario.path), f"{config.field}.limits", str(exc)) from None
    options = config.factory_options  # checked by the parser (`registry.check_options`)
    where = f"{config.field} ({config.name})"
    if "torque" in config.retime and not np.any(np.isfinite(limits.torque)):
        raise ScenarioError(str(scenario.path), f"{config.field}.retime",
                            "names torque, but neither the robot nor the planner's `limits` limit any torque")
    try:
        task = _task(scenario, demo, site)
        takes_dynamics = "inverse_dynamics" in inspect.signature(spec.factory).parameters
        extra = {"inverse_dynamics": dynamics} if takes_dynamics else {}
        kinematic = tuple(k for k in config.retime if k in KINEMATIC)

        def make() -> Any:
            reference = spec.factory(task, limits, **options, **extra)
            if config.retime and spec.space == "joint" and not isinstance(reference, PiecewisePolynomial):
                raise ValueError(
                    f"`retime` needs a piecewise polynomial, {config.kind!r} gives {type(reference).__name__}"
                )
            if kinematic and spec.space == "joint":  # a Cartesian planner's joint reference: after IK
                reference = retime(reference, limits, kinds=kinematic)
            if config.shaper is None:
                return reference, None
            return _shape(scenario, config, reference, modes)  # after retiming: it would stretch impulses

        (reference, shaped), elapsed_ms = _timed_call(make)
    except (ValueError, PlannerError, OverflowError) as exc:  # OverflowError: a float() of a huge int
        raise ScenarioError(str(scenario.path), where, str(exc)) from None
    except TypeError as exc:  # a factory called with an option of the wrong type
        raise ScenarioError(str(scenario.path), where, f"bad option: {exc}") from None
    _check_run_length(scenario, where, reference)
    ik = None
    if spec.space == "cartesian":
        try:
            ik = IKConfig(**{**scenario.ik, **config.ik})
        except (TypeError, ValueError) as exc:
            raise ScenarioError(str(scenario.path), f"{config.field}.ik", str(exc)) from None
    return Planned(config, spec, reference, limits, elapsed_ms, ik, shaped)


ModesFn = Callable[[np.ndarray], list[float]]
"""The arm's mode frequencies (Hz, ascending) at a joint pose (dof,): the pipeline builds it on
the loaded robot (`trajsim.pipeline.shaper_modes`), so planning itself needs no MuJoCo."""


def _shape(scenario: Scenario, config: PlannerConfig, reference: Any, modes: ModesFn | None):
    """(shaped reference, `Shaped`): its `shaper`, a mode name resolved at the motion's end pose."""
    field = f"{config.field}.shaper.frequency_hz"
    if not isinstance(reference, PiecewisePolynomial):
        kind = type(reference).__name__
        raise ValueError(f"`shaper` needs a piecewise polynomial, {config.kind!r} gives {kind}")
    shaper = config.shaper
    if not shaper.resolved:
        if modes is None:
            raise ScenarioError(str(scenario.path), field, "names a mode, and mode frequencies need the "
                                "robot's model loaded (plan through `validate`), or give it in Hz")
        try:
            shaper = shaper.with_modes(modes(np.asarray(scenario.task.waypoints[-1], float)))
        except (ShaperError, ValueError) as exc:
            raise ScenarioError(str(scenario.path), field, str(exc)) from None
    nyquist = 0.5 / scenario.sim.timestep_s
    for f in shaper.frequencies_hz:
        if f >= nyquist:  # its impulses (or its average) would fall within one simulation step
            why = (f"{f:g} Hz is not below half the simulation's rate ({nyquist:g} Hz at a "
                   f"{scenario.sim.timestep_s:g} s timestep): a shaper that short is lost between two steps")
            raise ScenarioError(str(scenario.path), field, why)
    # Refused before it is built: a shaper of a very low frequency lasts past the step cap.
    _check_run_length(scenario, field, _Lasting(reference.duration + length_s(shaper)))
    return shape(reference, shaper)


@dataclass(frozen=True)
class _Lasting:
    """Something of a `duration` (s) alone, for `_check_run_length`."""

    duration: float


def plan_all(
    scenario: Scenario,
    robot_limits: JointLimits,
    *,
    only: list[str] | None = None,
    site: str | None = None,
    dynamics: Any = None,
    modes: ModesFn | None = None,
    interface: InterfaceProfile | None = None,
) -> dict[str, Planned]:
    """Plan the scenario's planners (or those named in `only`), demonstrations first; `interface`
    is the scenario's interface profile, for planners with `limits = "interface"`."""
    configs = {p.name: p for p in scenario.planners}
    if only:
        unknown = [name for name in only if name not in configs]
        if unknown:
            raise ScenarioError(
                str(scenario.path),
                "planners",
                f"no planner named {unknown[0]!r}; planners: {', '.join(configs)}",
            )
    wanted = list(only) if only else list(configs)
    planned: dict[str, Planned] = {}

    def visit(label: str, chain: tuple[str, ...]) -> Planned:
        if label in planned:
            return planned[label]
        config = configs[label]
        demo = None
        source = config.options.get("demo_from")
        if source is not None:
            if source in chain:
                raise ScenarioError(
                    str(scenario.path),
                    f"{config.field}.demo_from",
                    f"demonstrations form a cycle: {' -> '.join((*chain, source))}",
                )
            demo = sample_reference(visit(source, (*chain, label)).reference, DEMO_RATE_HZ)
        planned[label] = plan_one(scenario, config, robot_limits, demo=demo, site=site, dynamics=dynamics,
                                  modes=modes, interface=interface)
        return planned[label]

    for label in wanted:
        visit(label, ())
    return {label: planned[label] for label in wanted}

