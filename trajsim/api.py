"""The Python API: plan one reference, load and run a scenario, list robots and planner kinds.

Everything here is re-exported by `trajsim/__init__.py` (lazily: `import trajsim` loads no
planner, scipy or MuJoCo); a notebook imports from `trajsim` only. The functions are thin:
`plan` calls the same registered factory a scenario's `[[planners]]` entry does, and `run`
is `trajsim run` without the table.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from trajsim.errors import PlannerError, ScenarioError, one_line
from trajsim.strict_numbers import described, first_non_number

if TYPE_CHECKING:
    from trajsim.limits import JointLimits
    from trajsim.results import ScenarioResult
    from trajsim.scenario.parse import Scenario
    from trajsim.trajectory import OnlineGenerator, Sample, Trajectory

MAPPING_PATH = Path("<mapping>")
"""The path a scenario given as a mapping is named by in errors (its relative paths resolve
against the current directory)."""

_NOT_OPTIONS = {
    "demo_from": "it names another planner of a scenario; pass `demo=` (a Trajectory or Sample)",
}


def plan(
    kind: str,
    waypoints: ArrayLike,
    times: ArrayLike | None = None,
    *,
    robot: str | None = None,
    limits: JointLimits | Mapping[str, Any] | None = None,
    velocities: ArrayLike | None = None,
    accelerations: ArrayLike | None = None,
    demo: Trajectory | Sample | None = None,
    shaper: Mapping[str, Any] | None = None,
    **options: Any,
) -> Trajectory | OnlineGenerator:
    """Plan a joint-space reference of one planner kind through `waypoints`.

    Args:
        kind: a joint-space planner kind (see `planner_kinds()`), e.g. "quintic", "double_s".
        waypoints: (N, dof) joint positions in rad, or (N,) for one joint.
        times: (N,) times in s from 0, or None for planners that time themselves.
        robot: a shipped robot name (see `robots()`) or the path of an MJCF with its
            `robot.toml`; its published limits are planned against.
        limits: the `JointLimits` to plan against, or overrides of the robot's as in a
            planner's `limits` table (``{"velocity": 1.0}``); with neither, nothing is
            limited (planners that need limits, such as double_s, then say so).
        velocities, accelerations: (N, dof) boundary states at the waypoints (task's keys).
        demo: the demonstration a DMP learns: a `Trajectory` (sampled at 1 kHz) or a `Sample`.
        shaper: an input shaper or moving averages to filter the reference through, as a
            planner's `shaper` table (``{"kind": "zvd", "frequency_hz": 9.8}``; in Hz: a mode
            name needs a scenario's robot); the result lasts longer by the shaper's length.
        **options: the planner's options, as in a scenario's `[[planners]]` table.

    Returns:
        A `Trajectory` (`.duration`, `.sample(t)` giving `.q .qd .qdd .qddd`, each (T, dof)),
        or, for online kinds (DMPs), an `OnlineGenerator` (`.rollout(dt)` gives a `Sample`).

    Raises:
        PlannerError: any bad input, its message naming the argument: an unknown kind, robot
            or limit, a Cartesian kind, an option the kind does not take or of the wrong type,
            an array argument that is ragged, too large for a float or holds a string or a
            boolean, and what the task or the planner refuses (shapes, times, a waypoint
            outside the joint range, a planner that needs limits given none). A `ValueError`
            too, so `except ValueError` catches it as before.

    Examples:
        >>> import trajsim
        >>> traj = trajsim.plan("quintic", [[0.0, 0.0], [1.0, -0.5]], [0.0, 2.0])
        >>> traj.duration
        2.0
        >>> s = traj.sample([0.0, 1.0, 2.0])
        >>> s.q.round(6).tolist()
        [[0.0, 0.0], [0.5, -0.25], [1.0, -0.5]]
        >>> s.qd[[0, 2]].tolist()  # at rest at both ends
        [[0.0, 0.0], [0.0, 0.0]]
        >>> # planar2's published acceleration 20 rad/s^2 and jerk 1000 rad/s^3, velocity 1 rad/s:
        >>> # T = h / v + v / a + a / j = 1 + 0.05 + 0.02 s (Biagiotti & Melchiorri 2008, 3.4)
        >>> ds = trajsim.plan("double_s", [[0.0, 0.0], [1.0, 0.5]], robot="planar2", limits={"velocity": 1.0})
        >>> round(ds.duration, 9), round(float(ds.sample([0.535]).qd[0, 0]), 9)
        (1.07, 1.0)
        >>> trajsim.plan("quintic", [0.0, 1.0], [0.0, 1.0], sync=True)
        Traceback (most recent call last):
        ...
        trajsim.errors.PlannerError: planner kind 'quintic' takes no option 'sync'; options: duration
    """
    from trajsim.planners import registry

    spec = registry.get(kind)
    if spec.space != "joint":
        raise PlannerError(f"planner kind {kind!r} plans Cartesian poses: run it in a scenario")
    for key in options:
        if key in _NOT_OPTIONS:
            raise PlannerError(f"planner kind {kind!r}: option {key!r} is for scenarios: {_NOT_OPTIONS[key]}")
    try:
        registry.check_options(spec, options, hidden=_NOT_OPTIONS)
    except registry.OptionError as exc:
        why = exc.why if exc.unknown else f"planner kind {kind!r}: `{exc.key}` {exc.why}"
        raise PlannerError(why) from None
    for key, value in options.items():
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > sys.float_info.max:
            raise PlannerError(f"planner kind {kind!r}: `{key}` is an integer too large for a float")
    arrays = {"times": times, "velocities": velocities, "accelerations": accelerations}
    try:  # every refusal of the task, the robot, the limits or the planner: a PlannerError
        return _planned(spec, waypoints, arrays, robot, limits, demo, shaper, options)
    except PlannerError:
        raise
    except ValueError as exc:  # the task's, the limits' or the factory's own words, naming the argument
        raise PlannerError(one_line(str(exc))) from None


def _planned(
    spec: Any,
    waypoints: ArrayLike,
    arrays: Mapping[str, ArrayLike | None],
    robot: str | None,
    limits: Any,
    demo: Any,
    shaper: Mapping[str, Any] | None,
    options: dict[str, Any],
) -> Trajectory | OnlineGenerator:
    """`plan` once its kind and options are checked: the task, the limits, the factory's reference."""
    from trajsim.task import JointTask

    kind = spec.kind
    q = _numbers("waypoints", waypoints)
    times, velocities, accelerations = (arrays[k] for k in ("times", "velocities", "accelerations"))
    task = JointTask(
        q[:, None] if q.ndim == 1 else q,
        None if times is None else _numbers("times", times),
        None if velocities is None else _rows("velocities", velocities, q.ndim),
        None if accelerations is None else _rows("accelerations", accelerations, q.ndim),
        _demo(demo),
    )
    if isinstance(limits, Mapping):
        for key, value in limits.items():
            _numbers(f"limits[{key!r}]", value)
    joint_limits = _limits(robot, limits, task.dof)
    _check_waypoints(task.waypoints, joint_limits)
    extra = {}
    if options.get("torque") is True and "inverse_dynamics" in inspect.signature(spec.factory).parameters:
        extra["inverse_dynamics"] = _dynamics(robot, kind)
    try:
        reference = spec.factory(task, joint_limits, **options, **extra)
    except TypeError as exc:  # an option of the wrong type (TOML would have refused it)
        raise PlannerError(f"planner kind {kind!r}: bad option: {exc}") from None
    return reference if shaper is None else _shaped(spec, reference, shaper)


def _shaped(spec: Any, reference: Any, table: Mapping[str, Any]) -> Trajectory:
    """`reference` through the `shaper` table, its errors a `PlannerError` naming `shaper.<key>`."""
    from trajsim.planners.shaping import ShaperError, shape, shaper_config
    from trajsim.trajectory import PiecewisePolynomial

    try:
        config = shaper_config(table)
    except ShaperError as exc:
        raise PlannerError(f"`shaper.{exc.key}` {exc.why}" if exc.key else f"`shaper` {exc.why}") from None
    if not config.resolved:
        raise PlannerError("`shaper.frequency_hz` names a mode, which needs a scenario's robot; give Hz")
    if not spec.shapeable or not isinstance(reference, PiecewisePolynomial):
        gives = type(reference).__name__
        raise PlannerError(f"`shaper` needs a piecewise polynomial, {spec.kind!r} gives {gives}")
    return shape(reference, config)[0]


def _numbers(name: str, value: Any) -> np.ndarray:
    """`value` as a float array; a ragged, non-numeric or overflowing one is a `PlannerError`
    naming the argument (numpy's own message names neither it nor the row), a string or a
    boolean one naming its element (numpy would convert "2" and True to numbers)."""
    if isinstance(value, str | bool):
        raise PlannerError(f"`{name}` must be numbers, got {described(value)}")
    found = first_non_number(value)
    if found is not None:
        raise PlannerError(f"`{name}{found[0]}` must be a number, got {described(found[1])}")
    try:
        return np.asarray(value, dtype=float)
    except OverflowError:  # a Python integer beyond 1.8e308
        raise PlannerError(f"`{name}` has a number too large for a float") from None
    except (TypeError, ValueError) as exc:
        ragged = "inhomogeneous" in str(exc) or "sequence" in str(exc)
        why = "its rows differ in length" if ragged else one_line(str(exc))
        raise PlannerError(f"`{name}` must be a rectangular array of numbers: {why}") from None


def _rows(name: str, value: ArrayLike, waypoint_ndim: int) -> np.ndarray:
    """Per-waypoint states shaped like the waypoints: (N,) becomes (N, 1) for one joint."""
    arr = _numbers(name, value)
    return arr[:, None] if waypoint_ndim == 1 and arr.ndim == 1 else arr


def _demo(demo: Any) -> Sample | None:
    """A DMP's demonstration as a `Sample`: a trajectory sampled as scenarios sample `demo_from`."""
    from trajsim.trajectory import Sample

    if demo is None or isinstance(demo, Sample):
        return demo
    if not hasattr(demo, "sample") and not hasattr(demo, "rollout"):
        raise PlannerError(f"`demo` must be a Trajectory or a Sample, got {type(demo).__name__}")
    from trajsim.pipeline.plan import DEMO_RATE_HZ, sample_reference

    return sample_reference(demo, DEMO_RATE_HZ)


def _limits(robot: str | None, limits: Any, dof: int) -> JointLimits:
    from trajsim.limits import JointLimits

    if isinstance(limits, JointLimits):
        joint_limits, where = limits, "`limits`"
    else:
        base = _robot_spec(robot).limits if robot is not None else JointLimits.unlimited(dof)
        try:
            joint_limits = base.with_overrides(limits) if limits else base
        except ValueError as exc:
            raise PlannerError(f"`limits`: {exc}") from None
        where = f"robot {robot!r}"
    if joint_limits.dof != dof:
        raise PlannerError(f"`waypoints` have {dof} joints but {where} has {joint_limits.dof}")
    return joint_limits


def _check_waypoints(waypoints: np.ndarray, joint_limits: JointLimits) -> None:
    """Refuse a waypoint outside the joint range, by the rule a scenario's waypoints obey."""
    from trajsim.limits import check_within

    for k, q in enumerate(waypoints):
        try:
            check_within(q, joint_limits.position_lower, joint_limits.position_upper, joint_limits.names)
        except ValueError as exc:
            raise PlannerError(f"`waypoints[{k}]`: {exc}") from None


def _robot_spec(robot: str):
    from trajsim.robot_spec import find_robot

    try:
        return find_robot(robot)
    except ValueError as exc:  # an unknown name, or a robot.toml that does not load
        raise PlannerError(f"`robot`: {exc}") from None


def _dynamics(robot: str | None, kind: str) -> Any:
    """The robot's inverse dynamics tau(q, qd, qdd) (loads MuJoCo), for a torque-limited plan."""
    if robot is None:
        raise PlannerError(f"planner kind {kind!r}: `torque = true` needs `robot=` (its dynamics)")
    from trajsim.sim.inverse_fn import inverse_dynamics_fn
    from trajsim.sim.robot import load_robot

    return inverse_dynamics_fn(load_robot(robot))


def robots() -> list[str]:
    """Names of the shipped robots, as `trajsim list robots` prints them.

    Examples:
        >>> import trajsim
        >>> "panda" in trajsim.robots() and "planar2" in trajsim.robots()
        True
    """
    from trajsim.robot_spec import known_robots

    return known_robots()


def planner_kinds() -> list[str]:
    """Every available planner kind, sorted (joint and Cartesian; `trajsim list planners`).

    Examples:
        >>> import trajsim
        >>> {"quintic", "double_s", "dmp", "slerp"} <= set(trajsim.planner_kinds())
        True
    """
    from trajsim.planners import registry

    return registry.known()


def modes(
    robot: str,
    pose: ArrayLike | None = None,
    *,
    plant: str = "realistic",
    controller: str | Any = "computed_torque",
    timestep_s: float = 0.001,
) -> Any:
    """The arm's modes at `pose` (default: home), as `trajsim modes` prints them.

    Args:
        robot: a shipped robot name or an MJCF path with its `robot.toml`.
        pose: joint angles (rad) within the position limits.
        plant: "realistic" (the robot's `[plant]`) or "ideal" (rigid joints: no structural modes).
        controller: a controller kind (kp 400, kd 40) or a `ControllerConfig`.
        timestep_s: the physics step the closed loop is linearised at.

    Returns:
        An `ArmModes` (`trajsim.sim.modes`): `.structure` (motors held: `.hz`, `.damping_ratio`,
        `.shapes`; None on rigid joints), `.structure_gravity` (with gravity stiffness) and
        `.closed_loop` (`.hz`, `.damping_ratio`, `.shapes`, `.real_poles`, `.stable`).

    Raises:
        ScenarioError: an unknown robot, plant or controller, a bad timestep or pose (one
            holding a string or a boolean among them); named `trajsim.modes`, the message says
            which, as `trajsim modes` does.

    Examples:
        >>> import trajsim
        >>> found = trajsim.modes("panda")
        >>> round(float(found.structure.hz[0]), 2), found.closed_loop.stable
        (9.83, True)
    """
    from trajsim.sim.modes import arm_modes

    found = None if pose is None else ("", pose) if isinstance(pose, str | bool) else first_non_number(pose)
    if found is not None:
        why = f"must be a number, got {described(found[1])}"
        raise ScenarioError("trajsim.modes", f"pose{found[0]}", why)
    try:
        return arm_modes(robot, plant, controller, pose, timestep_s=timestep_s)
    except ValueError as exc:  # the robot's, the plant's, the controller's or the pose's own words
        raise ScenarioError("trajsim.modes", None, one_line(str(exc))) from None


def load_scenario(source: str | Path | Mapping[str, Any]) -> Scenario:
    """A validated `Scenario` from a TOML file's path, or from a mapping (a parsed TOML).

    A mapping is named `<mapping>` in errors and its relative paths (a robot's MJCF, a
    reference file) resolve against the current directory.

    Raises:
        ScenarioError: the first problem, naming the file and field.

    Examples:
        >>> import trajsim
        >>> s = trajsim.load_scenario({
        ...     "robot": {"model": "planar2"},
        ...     "task": {"waypoints": [[0.0, 0.0], [0.5, -0.3]], "times": [0.0, 1.0]},
        ...     "planners": [{"kind": "quintic"}],
        ... })
        >>> [p.name for p in s.planners], s.sim.timestep_s
        (['quintic'], 0.001)
        >>> trajsim.load_scenario({"robot": {"model": "planar2"}, "planners": "quintic"})
        Traceback (most recent call last):
        ...
        trajsim.errors.ScenarioError: <mapping>: task.waypoints: is required
    """
    from trajsim.scenario.parse import load_scenario as load_file
    from trajsim.scenario.parse import parse_scenario

    if not isinstance(source, Mapping):
        return load_file(source)
    from trajsim.toml_write import dumps

    try:  # the text a recording embeds and a sweep's workers re-read
        text = dumps(source)
    except (TypeError, ValueError):
        text = ""  # a value TOML cannot hold: the parser names it below
    return parse_scenario(source, MAPPING_PATH, text)


def run(
    scenario: Scenario | str | Path | Mapping[str, Any], planners: Sequence[str] | None = None
) -> ScenarioResult:
    """Run a scenario (a `Scenario`, a path or a mapping): plan, simulate and measure each planner.

    Args:
        scenario: what `load_scenario` takes, or a `Scenario` it gave.
        planners: the labels of the planners to run (default: all), as `trajsim run --planner`.

    Returns:
        The `ScenarioResult`: `.planners[label]` has `.status` (a `Status`), `.metrics` (a
        `Metrics`: attributes named as the JSON keys, `.to_dict()` its JSON form), `.log`
        (the simulated `SimLog`) and `.reference` (the joint reference at the log's times);
        `.failed_expectations` lists the `[expect]` bounds missed.

    Raises:
        ScenarioError: bad input, before anything is simulated. A planner that fails or
            diverges is a result, not an exception.

    Examples:
        >>> import trajsim
        >>> result = trajsim.run("scenarios/quickstart.toml", planners=["quintic"])
        >>> r = result.planners["quintic"]
        >>> r.status, r.metrics.duration_s, float(r.log.t[-1])  # 0.5 s of settle after the motion
        (<Status.OK: 'ok'>, 2.0, 2.5)
        >>> r.metrics.tracking_rms_rad < 0.01
        True
    """
    from trajsim.pipeline.run import run_scenario
    from trajsim.scenario.parse import Scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    _, result = run_scenario(scenario, only=list(planners) if planners else None)
    return result
