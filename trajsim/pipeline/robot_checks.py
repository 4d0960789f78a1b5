"""A scenario checked against its robot, in one place: every check that needs the robot's
description or model, each where the value it checks is made.

Without MuJoCo: the robot's description found and the task and home checked against its limits
(`scenario_robot_spec`), its `[plant]` resolved with the controller (`scenario_plant`), and
whether a check needs the model at all (`needs_robot_model`). With the model, loaded only then:
the robot with its home override and the site and bodies the scenario names
(`load_scenario_robot`, `check_model_names`), and what `trajsim sweep` draws (`check_sweep`).
After planning: a control delay no command would outlast (`check_control_delay`).
`pipeline.validate` runs them in the order the CLI reports in; the interface profile's check is
`pipeline.acceptance.scenario_interface`.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from trajsim.errors import ScenarioError
from trajsim.plant.config import PlantConfig, PlantValueError, check_controller_plant, resolve_plant
from trajsim.robot_spec import RobotSpec, find_robot
from trajsim.scenario.parse import Scenario, check_against_robot
from trajsim.trajectory import max_delay_s

if TYPE_CHECKING:  # MuJoCo is imported where a check needs it: a joint task's checks load none
    from trajsim.pipeline.plan import Planned
    from trajsim.sim import Robot


def scenario_robot_spec(scenario: Scenario) -> RobotSpec:
    """The scenario's robot description (no MuJoCo), with the task and home checked against it."""
    try:
        spec = find_robot(scenario.robot.model, scenario.base_dir)
    except ValueError as exc:
        raise ScenarioError(str(scenario.path), "robot.model", str(exc)) from None
    check_against_robot(scenario, spec.limits)
    return spec


def needs_model(scenario: Scenario) -> bool:
    """Whether checking `scenario` needs its MuJoCo model: it names a site or a body in it."""
    return scenario.task.site is not None or any("body" in d.params for d in scenario.disturbances)


def needs_modes(scenario: Scenario) -> bool:
    """Whether a planner's `shaper` is tuned to a mode of the arm ("modeN"), found on its model."""
    return any(p.shaper is not None and not p.shaper.resolved for p in scenario.planners)


def needs_dynamics(scenario: Scenario) -> bool:
    """Whether a planner plans on the robot's inverse dynamics (toppra with `torque`)."""
    return any(p.plans_on_dynamics for p in scenario.planners)


def scenario_plant(scenario: Scenario, spec: RobotSpec) -> PlantConfig | None:
    """The scenario's `[plant]` on its robot (None: the ideal arm); bad values name file and field."""
    try:
        plant = resolve_plant(
            scenario.plant,
            spec.plant,
            dof=spec.dof,
            timestep_s=scenario.sim.timestep_s,
            where=str(scenario.path),
            robot_where=str(spec.sidecar or spec.mjcf),
        )
        check_controller_plant(
            scenario.controller,
            plant,
            spec.plant,
            dof=spec.dof,
            where=str(scenario.path),
            robot_where=str(spec.sidecar or spec.mjcf),
        )
    except PlantValueError as exc:
        if exc.where == str(scenario.path):
            raise ScenarioError(exc.where, exc.field, exc.message) from None
        # A value of the robot's preset that this scenario's own values make bad (a delay that is
        # no multiple of its timestep): named by the scenario's line that chose the preset.
        key = exc.field.removeprefix("plant.")
        why = (f"{key} of the robot's realistic preset ({_shown(exc.where)}): {exc.message}; "
               f"set plant.{key} here to override it")  # fmt: skip
        raise ScenarioError(str(scenario.path), "plant.preset", why) from None
    return plant


def _shown(path: str) -> str:
    """`path` relative to the working folder when it lies inside it (as the user would type it)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return path


def check_control_delay(scenario: Scenario, plant: PlantConfig | None, planned: dict[str, Planned]) -> None:
    """Refuse a `[plant] control_delay_s` as long as a planner's run (its duration, any wait of an
    online generator, the settle): its commands would never reach the joints, and the run would
    measure an arm that stood still as if it had been asked to."""
    delay = 0.0 if plant is None else plant.control_delay_s
    if not delay:
        return
    for label, p in planned.items():
        run_s = float(p.reference.duration) + max_delay_s(p.reference) + scenario.sim.settle_s
        if delay >= run_s * (1.0 - 1e-9):  # a delay equal to the run, up to the rounding of its sum
            why = (f"{delay:g} s is not shorter than the run of {label!r} ({run_s:g} s, reference and "
                   "sim.settle): no command would reach the joints")  # fmt: skip
            if "control_delay_s" in scenario.plant:
                raise ScenarioError(str(scenario.path), "plant.control_delay_s", why)
            why = f"control_delay_s of the robot's realistic preset: {why}; set plant.control_delay_s here"
            raise ScenarioError(str(scenario.path), "plant.preset", why)


def needs_robot_model(scenario: Scenario, sweep: bool) -> bool:
    """Whether a check needs the MuJoCo model: names in it, planning on its dynamics, or a
    shaper tuned to one of its modes."""
    drawn = sweep and any(getattr(scenario.sweep_plan, key) for key in ("payload", "push"))
    return needs_model(scenario) or drawn or needs_dynamics(scenario) or needs_modes(scenario)


def load_scenario_robot(scenario: Scenario) -> Robot:
    """The scenario's robot, with its home override, checked against the task first and
    for the bodies and site the scenario names (`check_model_names`); with `task.site`,
    that site is its end effector (logged, measured and recorded). The robot file is read once."""
    from trajsim.sim import load_robot

    spec = scenario_robot_spec(scenario)
    scenario_plant(scenario, spec)  # bad input before MuJoCo loads
    try:
        robot = load_robot(spec, scenario.base_dir, home=scenario.robot.home)
    except ValueError as exc:
        raise ScenarioError(str(scenario.path), "robot.model", str(exc)) from None
    check_model_names(scenario, robot)
    site = scenario.task.site
    if site is not None and site != robot.ee_site:  # the site the task moves is the one measured
        robot = replace(robot, spec=replace(robot.spec, ee_site=site))
    return robot


def check_model_names(scenario: Scenario, robot: Robot) -> None:
    """Refuse a task site or a disturbance body the robot's model lacks, before any planner runs."""
    import mujoco

    from trajsim.sim.disturbances import body_list

    path, model = str(scenario.path), robot.model
    site = scenario.task.site
    if site is not None and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) < 0:
        sites = ", ".join(model.site(i).name for i in range(model.nsite) if model.site(i).name)
        message = f"{site!r} is not a site of {robot.name}; it has {sites or 'none'}"
        raise ScenarioError(path, "task.site", message)
    for d in scenario.disturbances:
        body = d.params.get("body")
        if body is not None and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) < 0:
            message = f"{body!r} is not a body of {robot.name}; it has {', '.join(body_list(model))}"
            raise ScenarioError(path, f"disturbances[{d.index}].body", message)


def check_sweep(scenario: Scenario, robot: Robot | None, plant: PlantConfig | None) -> None:
    """What else `trajsim sweep` refuses before any trial: a `stiffness` range with no elastic
    joints to scale, a drawn payload or push on a body the robot lacks (`robot` is loaded then)."""
    path, plan = str(scenario.path), scenario.sweep_plan
    if plan.stiffness is not None and (plant is None or not plant.elastic):
        why = 'scales [plant] joint_stiffness, which this scenario has none of (preset = "realistic"?)'
        raise ScenarioError(path, "sweep.stiffness", why)
    drawn = {key: table["body"] for key in ("payload", "push") if (table := getattr(plan, key))}
    if drawn:
        from trajsim.sim.disturbances import body_list

        bodies = body_list(robot.model)
        for key, body in drawn.items():
            if body not in bodies:
                message = f"{body!r} is not a body of the robot; it has {', '.join(bodies)}"
                raise ScenarioError(path, f"sweep.{key}.body", message)
