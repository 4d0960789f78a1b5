"""TOML scenario file -> validated `Scenario`; every error names the file and the field.

Only the standard library, numpy and the planner registry are imported here, so
a malformed scenario is reported before MuJoCo loads.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from trajsim.controller_config import KINDS as CONTROLLER_KINDS
from trajsim.controller_config import ControllerConfig
from trajsim.errors import PlannerError, ScenarioError
from trajsim.ik.bounds import BOUND_KINDS as IK_BOUNDS
from trajsim.ik.config import IKConfig
from trajsim.interface.accept import ACCEPTED, ERRORS
from trajsim.limits import KINDS, JointLimits, check_within
from trajsim.metrics.catalog import BY_KEY, METRIC_KEYS, VIOLATION_FIELDS, lookup  # noqa: F401 (sweep.db reads VIOLATION_FIELDS here)
from trajsim.metrics.vibration import DEFAULT_SETTLE_TOLERANCE_RAD
from trajsim.planners import registry
from trajsim.planners.shaping import ShaperConfig, ShaperError, shaper_config
from trajsim.plant.config import PlantValueError, check_plant_table
from trajsim.retime import KINEMATIC
from trajsim.scenario.fields import TableReader, as_array, built, refuse_huge_integers
from trajsim.scenario.goal_change import KIND as GOAL_CHANGE
from trajsim.scenario.goal_change import check_goal_changes
from trajsim.scenario.reference_io import load_demo, load_pose_demo
from trajsim.scenario.sweep_table import SweepPlan, parse_sweep
from trajsim.task import CartesianTask, JointTask
from trajsim.trajectory import Sample

SPACES = ("joint", "cartesian")
PLANNER_COMMON_KEYS = ("kind", "name", "limits", "retime", "ik", "command_path", "shaper")
COMMAND_PATH_KEYS = ("rate_limiter", "lowpass_hz")
"""libfranka's command path, modelled in the robot's acceptance check (`trajsim.interface.command`):
in `[robot]` for every planner, in a planner's `command_path` table for that one."""
RETIME_LIMITS = (*KINEMATIC, "torque")
"""What `retime` can meet: the kinematic limits exactly (`trajsim.retime`), torque by MuJoCo's
inverse dynamics (`trajsim.sim.torque_retime`)."""
LIMIT_KEYS = KINDS[1:]
"""What a planner's `limits` table may override: all but the position range, which is the robot's."""
IK_KEYS = ("backend", "bounds", "damping", "orientation_weight")

DISTURBANCES: dict[str, dict[str, bool]] = {
    # kind -> {key: required}
    "push": {"body": True, "force": True, "start": True, "duration": True, "torque": False, "ramp": False},
    "payload": {"body": True, "mass": True, "offset": False},
    GOAL_CHANGE: {"start": True, "goal": True, "planner": False},
}

VERDICTS = (ACCEPTED, "rejected", *sorted({name for rule in ERRORS.values() for name in rule.values()}))
"""What `"label.acceptance" = ...` may expect: any verdict, "rejected" (any error), or one error."""

MAX_SIM_STEPS = 2_000_000
"""Longest simulation a scenario may ask for (33 min at 1 kHz); its log would hold ~1 GB.
Checked by `check_step_count` only."""
VIOLATION_KINDS = KINDS  # the limited quantities, in the order metrics report them


@dataclass(frozen=True)
class RobotConfig:
    """`[robot]`: the model, its home, and the controller interface its commands are checked on
    (`interface`: a profile of the robot's `robot.toml`, None: its first), with libfranka's rate
    limiter and low-pass filter (cutoff Hz, None: off) in the command path or not."""

    model: str
    home: np.ndarray | None = None
    interface: str | None = None
    rate_limiter: bool = False
    lowpass_hz: float | None = None


@dataclass(frozen=True)
class SimConfig:
    timestep_s: float = 0.001
    settle_s: float = 0.5
    settle_tolerance_rad: float = DEFAULT_SETTLE_TOLERANCE_RAD


@dataclass(frozen=True)
class TaskConfig:
    """`[task]`: joint or Cartesian waypoints; arrays are validated for shape here."""

    space: str
    waypoints: np.ndarray
    times: np.ndarray | None = None
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    demo: Sample | tuple[np.ndarray, np.ndarray] | None = None
    """A joint task's demonstration `Sample`, or a Cartesian task's (times (T,), poses (T, 7))."""
    demo_path: str | None = None
    site: str | None = None


@dataclass(frozen=True)
class PlannerConfig:
    """One `[[planners]]` entry; `options` are the kind-specific keys."""

    index: int
    kind: str
    name: str
    limits: str | dict[str, Any] | None = None
    retime: tuple[str, ...] = ()
    """The limits `retime` meets (`RETIME_LIMITS`); empty: no retiming. `true` in the file is the
    kinematic three."""
    ik: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    command_path: dict[str, Any] = field(default_factory=dict)
    """Its own `rate_limiter` / `lowpass_hz` (`COMMAND_PATH_KEYS`), over `[robot]`'s."""
    shaper: ShaperConfig | None = None
    """Its `shaper` table (`trajsim.planners.shaping`): frequencies in Hz or mode names, which
    the pipeline resolves; None: the reference is used as planned."""

    @property
    def field(self) -> str:
        return f"planners[{self.index}]"

    @property
    def factory_options(self) -> dict[str, Any]:
        """What its factory is called with: the options but `demo_from` (planned first, its
        reference sampled into the task's demonstration)."""
        return {k: v for k, v in self.options.items() if k != "demo_from"}

    @property
    def plans_on_dynamics(self) -> bool:
        """Whether it plans on the robot's inverse dynamics (toppra's `torque = true`)."""
        return self.options.get("torque") is True


@dataclass(frozen=True)
class DisturbanceConfig:
    index: int
    kind: str
    params: dict[str, Any]


@dataclass(frozen=True)
class Expectation:
    """`"label.metric" = { max = ..., min = ... }` from `[expect]`, or
    `"label.acceptance" = "<verdict>"` (`equals`: "accepted", "rejected" or a robot error name)."""

    key: str
    label: str
    metric: tuple[str, ...]
    min: float | None
    max: float | None
    equals: str | None = None


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    description: str
    seed: int
    robot: RobotConfig
    sim: SimConfig
    controller: ControllerConfig
    task: TaskConfig
    planners: tuple[PlannerConfig, ...]
    disturbances: tuple[DisturbanceConfig, ...] = ()
    expect: tuple[Expectation, ...] = ()
    ik: dict[str, Any] = field(default_factory=dict)
    sweep: dict[str, Any] = field(default_factory=dict)
    text: str = ""
    plant: dict[str, Any] = field(default_factory=dict)
    """`[plant]` as written (keys checked here; resolved against the robot by `trajsim.pipeline.plan`)."""
    sweep_plan: SweepPlan = field(default_factory=SweepPlan)
    """`[sweep]` parsed, once, here (`sweep` is the table as written, which a trial redraws)."""

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def planner(self, label: str) -> PlannerConfig:
        for p in self.planners:
            if p.name == label:
                return p
        raise KeyError(label)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (TOML); raise `ScenarioError` on any problem."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(path), None, "file not found") from None
    except OSError as exc:
        raise ScenarioError(str(path), None, f"cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError:
        raise ScenarioError(str(path), None, "not a text file (invalid UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), None, f"TOML syntax error: {exc}") from None
    return parse_scenario(data, path, text)


def parse_scenario(data: Mapping[str, Any], path: Path, text: str = "") -> Scenario:
    """Validate an already parsed TOML document."""
    refuse_huge_integers(path, data)
    top = TableReader(path, data, "")
    top.only(
        (
            "name",
            "description",
            "seed",
            "robot",
            "sim",
            "controller",
            "task",
            "planners",
            "disturbances",
            "expect",
            "ik",
            "sweep",
            "plant",
        )
    )
    name = top.label("name", path.stem)
    description = top.str("description", "")
    seed = top.number("seed", 0.0)
    if seed != int(seed) or seed < 0:
        raise top.err("seed", f"must be a whole number >= 0, got {top.table['seed']!r}")

    robot = _robot(top.table_of("robot"))
    sim = _sim(top.table_of("sim"))
    controller = _controller(top.table_of("controller"))
    task = _task(top.table_of("task"))
    _check_sim_length(path, sim, task)
    ik = _ik(top.table_of("ik"))
    planners = _planners(path, data.get("planners"), task)
    disturbances = _disturbances(path, data.get("disturbances", []))
    expect = _expect(top.table_of("expect"), planners, task.space)
    sweep = top.table_of("sweep").table
    sweep_plan = parse_sweep(str(path), sweep)  # parsed here so that `validate` catches a bad [sweep] too
    plant = dict(top.table_of("plant").table)
    try:
        check_plant_table(plant, str(path), "plant", robot=False)
    except PlantValueError as exc:
        raise ScenarioError(exc.where, exc.field, exc.message) from None
    return Scenario(
        path,
        name,
        description,
        int(seed),
        robot,
        sim,
        controller,
        task,
        planners,
        disturbances,
        expect,
        ik,
        dict(sweep),
        text,
        plant=plant,
        sweep_plan=sweep_plan,
    )


def _robot(r: TableReader) -> RobotConfig:
    r.only(("model", "home", "interface", *COMMAND_PATH_KEYS))
    if not r.has("model"):
        raise r.err("model", 'is required (e.g. "panda"; see `trajsim list robots`)')
    interface = r.str("interface") if r.has("interface") else None  # checked against the robot's profiles
    limiter, lowpass = _command_path(r)
    return RobotConfig(r.str("model"), r.array("home", 1), interface, bool(limiter), lowpass)


def _command_path(r: TableReader) -> tuple[bool | None, float | None]:
    """`rate_limiter` (true/false, None when absent) and `lowpass_hz` (> 0; above half the
    interface's rate is refused where the interface is known, `check_command_path`)."""
    limiter = r.boolean("rate_limiter", False) if r.has("rate_limiter") else None
    lowpass = r.number("lowpass_hz", positive=True) if r.has("lowpass_hz") else None
    return limiter, lowpass


def _sim(r: TableReader) -> SimConfig:
    r.only(("timestep", "settle", "settle_tolerance"))
    timestep = r.number("timestep", 0.001, positive=True)
    if timestep > 0.05:
        raise r.err("timestep", f"{timestep} s is too coarse for a robot arm; use at most 0.05 s")
    tolerance = r.number("settle_tolerance", DEFAULT_SETTLE_TOLERANCE_RAD, positive=True)
    return SimConfig(timestep, r.number("settle", 0.5, nonnegative=True), tolerance)


def steps_text(steps: float) -> str:
    """A step count as the cap is written (2,000,500), so one just over it does not read as equal."""
    return f"{steps:,.0f}" if steps < 1e15 else f"{steps:.3g}"


def check_step_count(path: str | Path, field_name: str, steps: float, counted: str) -> None:
    """Refuse more than MAX_SIM_STEPS steps (or samples), which would exhaust memory before the
    run ended: the one place the cap is applied (`counted` says what was counted, and how)."""
    if steps > MAX_SIM_STEPS:
        raise ScenarioError(str(path), field_name, f"{counted}; at most {MAX_SIM_STEPS:,} are allowed")


def _check_sim_length(path: Path, sim: SimConfig, task: TaskConfig) -> None:
    """The settle, and the task's times with it, within `check_step_count`'s cap."""
    total_s = _last_time(task) + sim.settle_s
    for field_name, seconds in (("sim.settle", sim.settle_s), ("task.times", total_s)):
        steps = seconds / sim.timestep_s
        counted = (f"{seconds:.6g} s at a {sim.timestep_s:g} s timestep is "
                   f"{steps_text(steps)} simulation steps")
        check_step_count(path, field_name, steps, counted)


def _last_time(task: TaskConfig) -> float:
    return float(task.times[-1]) if task.times is not None else 0.0


def _controller(r: TableReader) -> ControllerConfig:
    r.only(("kind", "kp", "kd", "ki", "inertia_ratio"))
    kind = r.str("kind", "computed_torque", CONTROLLER_KINDS)
    # A gain left out is None: the kind's default (`trajsim.controller_config`).
    gains = {key: r.scalar_or_list(key, None) for key in ("kp", "kd", "ki")}
    ratio = r.number("inertia_ratio") if "inertia_ratio" in r.table else None
    return built(r, ControllerConfig, kind=kind, inertia_ratio=ratio, **gains)  # it checks the gains' kind


def _task(r: TableReader) -> TaskConfig:
    r.only(("space", "waypoints", "times", "velocities", "accelerations", "demo", "site"))
    space = r.str("space", "joint", SPACES)
    waypoints = r.array("waypoints", 2, required=True)
    times = r.array("times", 1)
    derivs = {key: r.array(key, 2) for key in ("velocities", "accelerations")}
    if space == "cartesian":  # the tasks check their own shapes, quaternions and times
        built(r, CartesianTask, poses=waypoints, times=times)
    built(r, JointTask, waypoints=waypoints, times=times, **derivs)  # derivatives: the waypoints' shape
    demo_path = r.str("demo", "") or None
    demo = None
    if demo_path is not None:
        file = (r.path.parent / demo_path).resolve()
        try:
            demo = load_pose_demo(file) if space == "cartesian" else load_demo(file)
        except FileNotFoundError:
            raise r.err("demo", f"file not found: {file}") from None
        except ValueError as exc:
            raise r.err("demo", f"{file}: {exc}") from None
    site = r.str("site", "") or None
    return TaskConfig(
        space, waypoints, times, derivs["velocities"], derivs["accelerations"], demo, demo_path, site
    )


def _ik(r: TableReader) -> dict[str, Any]:
    """`[ik]` or a planner's `ik`: the types read here, the values checked by `IKConfig` alone
    (a planner's table is merged over the scenario's when it is planned, and checked again)."""
    r.only(IK_KEYS)
    out: dict[str, Any] = {}
    if r.has("backend"):
        out["backend"] = r.str("backend")
    if r.has("bounds"):
        bounds = r.table["bounds"]
        if not isinstance(bounds, list) or not all(isinstance(b, str) for b in bounds):
            raise r.err("bounds", f"must be a list of {', '.join(IK_BOUNDS)}")
        out["bounds"] = tuple(bounds)
    for key in ("damping", "orientation_weight"):
        if r.has(key):
            out[key] = r.number(key)
    built(r, IKConfig, **out)
    return out


def _retime(r: TableReader) -> tuple[str, ...]:
    """`retime`: true/false, or a list of the limits to meet (each of `RETIME_LIMITS`, once)."""
    value = r.table.get("retime", False)
    if isinstance(value, bool):
        return RETIME_LIMITS[:3] if value else ()
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise r.err("retime", f"must be true, false or a list of {', '.join(RETIME_LIMITS)}, got {value!r}")
    for v in value:
        if v not in RETIME_LIMITS:
            raise r.err("retime", f"unknown limit {v!r}; known: {', '.join(RETIME_LIMITS)}")
    if len(set(value)) != len(value):
        raise r.err("retime", f"names a limit twice: {value!r}")
    return tuple(v for v in RETIME_LIMITS if v in value)


def _planners(path: Path, value: Any, task: TaskConfig) -> tuple[PlannerConfig, ...]:
    if value is None:
        raise ScenarioError(str(path), "planners", "at least one [[planners]] entry is required")
    if not isinstance(value, list) or not all(isinstance(p, Mapping) for p in value):
        raise ScenarioError(str(path), "planners", "must be an array of tables ([[planners]])")
    if not value:
        raise ScenarioError(str(path), "planners", "at least one [[planners]] entry is required")
    out: list[PlannerConfig] = []
    for i, table in enumerate(value):
        r = TableReader(path, table, f"planners[{i}]")
        kind = r.str("kind")
        try:
            spec = registry.get(kind)
        except PlannerError as exc:
            raise r.err("kind", str(exc)) from None
        if spec.space != task.space:
            raise r.err("kind", f"{kind!r} plans in {spec.space} space but task.space is {task.space!r}")
        r.only((*PLANNER_COMMON_KEYS, *sorted(spec.options)))
        name = r.label("name", kind)
        if any(p.name == name for p in out):
            raise r.err("name", f"duplicate planner name {name!r}; give each a unique `name`")
        limits = _planner_limits(r)
        command = {}
        if r.has("command_path"):
            c = r.table_of("command_path")
            c.only(COMMAND_PATH_KEYS)
            limiter, lowpass = _command_path(c)
            command = {k: v for k, v in (("rate_limiter", limiter), ("lowpass_hz", lowpass)) if v is not None}
        retime = _retime(r)  # without `limits`, against the robot's (as every planner is planned)
        if spec.needs_times and task.times is None and "duration" not in table:
            raise r.err("kind", f"{kind!r} needs task.times (or a `duration`)")
        ik = _ik(r.table_of("ik"))
        options = {k: v for k, v in table.items() if k not in PLANNER_COMMON_KEYS}
        try:
            registry.check_options(spec, options)  # names are known (`r.only`): their kinds
        except registry.OptionError as exc:
            raise ScenarioError(str(path), f"planners[{i}] ({name}).{exc.key}", exc.why) from None
        shaper = _shaper(r, spec, retime)
        out.append(PlannerConfig(i, kind, name, limits, retime, ik, options, command, shaper))
    labels = {p.name for p in out}
    for p in out:
        src = p.options.get("demo_from")
        if src is not None and (not isinstance(src, str) or src not in labels or src == p.name):
            raise ScenarioError(
                str(path), f"{p.field}.demo_from", f"must name another planner of this scenario, got {src!r}"
            )
    return tuple(out)


def _shaper(r: TableReader, spec: registry.PlannerSpec, retime: tuple[str, ...]) -> ShaperConfig | None:
    """`shaper`: checked here (`shaper_config`), on a joint-space reference planned offline only."""
    if not r.has("shaper"):
        return None
    if not spec.shapeable:
        what = "a Cartesian planner's poses" if spec.space == "cartesian" else "an online generator"
        raise r.err("shaper", f"shapes a joint-space reference planned offline; {spec.kind!r} gives {what}")
    if "torque" in retime:
        why = "torque retiming at run would stretch the shaper's impulse times off its frequency"
        raise r.err("shaper", why)
    try:
        return shaper_config(r.table["shaper"])
    except ShaperError as exc:
        raise r.err(f"shaper.{exc.key}" if exc.key else "shaper", exc.why) from None


def _planner_limits(r: TableReader) -> str | dict[str, Any] | None:
    if not r.has("limits"):
        return None
    value = r.table["limits"]
    if value in ("robot", "interface"):
        return value
    if not isinstance(value, Mapping):
        why = f'must be "robot", "interface" or a table of {", ".join(LIMIT_KEYS)}, got {value!r}'
        raise r.err("limits", why)
    sub = r.table_of("limits")
    sub.only(LIMIT_KEYS)
    out: dict[str, Any] = {}
    for key, v in value.items():
        if isinstance(v, list):
            arr = as_array(v, 1, lambda m, at="", k=key: sub.err(k + at, m))
        else:
            arr = np.asarray(sub.number(key))
        if np.any(arr <= 0):
            raise sub.err(key, f"must be positive, got {arr.tolist()}")
        out[key] = arr
    return out


def _disturbances(path: Path, value: Any) -> tuple[DisturbanceConfig, ...]:
    if not isinstance(value, list) or not all(isinstance(d, Mapping) for d in value):
        raise ScenarioError(str(path), "disturbances", "must be an array of tables ([[disturbances]])")
    out = []
    for i, table in enumerate(value):
        r = TableReader(path, table, f"disturbances[{i}]")
        kind = r.str("kind", choices=tuple(DISTURBANCES))
        keys = DISTURBANCES[kind]
        r.only(("kind", *keys))
        params: dict[str, Any] = {}
        for key, required in keys.items():
            if not r.has(key):
                if required:
                    raise r.err(key, f"is required for a {kind} disturbance")
                continue
            if key in ("body", "planner"):
                params[key] = r.str(key)
            elif key in ("force", "torque", "offset"):
                arr = r.array(key, 1)
                if arr.shape != (3,):
                    raise r.err(key, f"must be 3 numbers [x, y, z], got {arr.tolist()}")
                params[key] = arr
            elif key == "goal":
                params[key] = r.array(key, 1)
            elif key == "mass" or (kind, key) == ("push", "duration"):  # a push of no time is none
                params[key] = r.number(key, positive=True)
            else:
                params[key] = r.number(key, nonnegative=True)
        if params.get("ramp", 0.0) > 0.5 * params.get("duration", np.inf):
            ramp, duration = params["ramp"], params["duration"]
            raise r.err("ramp", f"{ramp} s is longer than half the push's duration ({duration} s)")
        out.append(DisturbanceConfig(i, kind, params))
    return tuple(out)


def _expect(r: TableReader, planners: tuple[PlannerConfig, ...], space: str) -> tuple[Expectation, ...]:
    """The `[expect]` table: each key a planner label and a metric the catalogue knows
    (`trajsim.metrics.catalog.lookup`), each value a `{ min, max }` bound."""
    labels = {p.name for p in planners}
    out = []
    for key, bound in r.table.items():
        label, _, rest = key.partition(".")
        if label not in labels:
            raise r.err(key, f"names no planner; planners: {', '.join(sorted(labels))}")
        metric = tuple(rest.split("."))
        if metric == ("acceptance",):
            if bound not in VERDICTS:
                names = ", ".join(sorted(set(VERDICTS) - {ACCEPTED, "rejected"}))
                raise r.err(
                    key,
                    f'must be "accepted", "rejected" or one of the robots\' errors ({names}), got {bound!r}',
                )
            out.append(Expectation(key, label, metric, None, None, bound))
            continue
        if lookup(rest) is None:
            raise r.err(
                key,
                f"unknown metric {rest!r}; known: {', '.join(METRIC_KEYS)}, acceptance or "
                "violations.<reference|simulation>.<kind>.<field>",
            )
        if space == "joint" and rest in BY_KEY and BY_KEY[rest].cartesian_only:
            raise r.err(key, f"{rest} is measured in Cartesian tasks only (against the pose reference)")
        if not isinstance(bound, Mapping) or not bound or set(bound) - {"min", "max"}:
            raise r.err(key, "must be a table { max = ... } and/or { min = ... }")
        b = TableReader(r.path, bound, f"{r.prefix}.{key}")
        lo = b.number("min") if "min" in bound else None
        hi = b.number("max") if "max" in bound else None
        if lo is not None and hi is not None and lo > hi:
            raise r.err(key, f"min {lo:g} is above max {hi:g}: nothing can pass")
        out.append(Expectation(key, label, metric, lo, hi))
    return tuple(out)


def check_against_robot(scenario: Scenario, limits: JointLimits) -> None:
    """Check what needs the robot (its `limits`, whose `names` name the joints in messages):
    waypoint length; home, waypoints and goal changes in the joint range."""
    path = str(scenario.path)
    _check_home(path, scenario.robot.home, limits)
    _check_lengths(path, scenario, limits.dof)
    check_goal_changes(scenario, limits)
    if scenario.task.space == "joint":
        _check_joint_task(path, scenario.task, scenario.robot.home, limits)


def _outside(path: str, field_name: str, q: np.ndarray, limits: JointLimits) -> None:
    """Refuse a configuration with a joint outside its limits (`check_within`: bounds allowed)."""
    try:
        check_within(q, limits.position_lower, limits.position_upper, limits.names)
    except ValueError as exc:
        raise ScenarioError(path, field_name, str(exc)) from None


def _check_home(path: str, home: np.ndarray | None, limits: JointLimits) -> None:
    if home is None:
        return
    if home.shape != (limits.dof,):
        raise ScenarioError(path, "robot.home", f"needs {limits.dof} joint values, got {home.shape[0]}")
    _outside(path, "robot.home", home, limits)


def _check_lengths(path: str, scenario: Scenario, dof: int) -> None:
    """Per-joint gains and planner limits: 1 value or one per joint."""
    for gain in ("kp", "kd", "ki"):
        value = getattr(scenario.controller, gain)
        if isinstance(value, tuple) and len(value) != dof:
            message = f"needs 1 or {dof} gains for this robot, got {len(value)}"
            raise ScenarioError(path, f"controller.{gain}", message)
    for p in scenario.planners:
        for key, value in (p.limits if isinstance(p.limits, dict) else {}).items():
            if np.ndim(value) == 1 and np.shape(value) != (dof,):
                n = len(value)
                message = f"needs 1 or {dof} values for this robot, got {n}"
                raise ScenarioError(path, f"{p.field}.limits.{key}", message)


def _check_joint_task(path: str, task: TaskConfig, home: np.ndarray | None, limits: JointLimits) -> None:
    """A joint task's rows: the robot's length, starting at home, inside the range; its demo's joints."""
    dof = limits.dof
    if task.waypoints.shape[1] != dof:
        n = task.waypoints.shape[1]
        raise ScenarioError(path, "task.waypoints", f"rows need {dof} joint values for this robot, got {n}")
    if home is not None and not np.allclose(home, task.waypoints[0], rtol=0.0, atol=1e-9):
        j = int(np.argmax(np.abs(home - task.waypoints[0])))
        message = (
            f"a joint task starts at its first waypoint, but {limits.joint(j)} is {home[j]} here and "
            f"{task.waypoints[0, j]} in task.waypoints[0] (home is the IK's start in Cartesian tasks)"
        )
        raise ScenarioError(path, "robot.home", message)
    for i, row in enumerate(task.waypoints):
        _outside(path, f"task.waypoints[{i}]", row, limits)
    if isinstance(task.demo, Sample) and task.demo.dof != dof:
        raise ScenarioError(path, "task.demo", f"has {task.demo.dof} joints, the robot {dof}")
