"""`validate(scenario, robot=None)`: every check short of simulating, the one path that
`trajsim validate`, `plan`, `run`, `bench` and `sweep` all take.

The order is the cheap-first one the CLI has always reported in: the file (`load_scenario`,
before this), the robot description and `[plant]` (no MuJoCo), the names the scenario gives
bodies and sites in the model (MuJoCo, loaded only when a check needs it), then planning every
planner, which is what `run` simulates, so the plans are returned rather than made twice.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from trajsim.errors import ScenarioError
from trajsim.pipeline.acceptance import scenario_interface
from trajsim.pipeline.plan import Planned, plan_all
from trajsim.pipeline.robot_checks import (
    check_control_delay,
    check_sweep,
    load_scenario_robot,
    needs_robot_model,
    scenario_plant,
    scenario_robot_spec,
)
from trajsim.scenario.parse import Scenario

if TYPE_CHECKING:  # MuJoCo is imported where a check needs it: `validate` of a joint task loads none
    from trajsim.sim import Robot


def validate(
    scenario: Scenario, robot: Robot | None = None, *, only: list[str] | None = None, sweep: bool = False
) -> dict[str, Planned]:
    """Check `scenario` (and its `[sweep]` when `sweep`); return its planned references.

    `robot` is the scenario's robot when the caller has loaded it (`load_scenario_robot`,
    which checked it); without one, MuJoCo is loaded only for a scenario that names a site or
    a body, plans on the robot's dynamics, or draws bodies in `[sweep]`. `only` plans only
    those planners (`--planner`). Raises `ScenarioError` naming the file and the field.
    """
    if sweep and scenario.task.space != "joint":  # its waypoints are poses: drawn as joint angles, nonsense
        why = "trajsim sweep draws joint-space waypoints; a Cartesian task cannot be swept"
        raise ScenarioError(str(scenario.path), "task.space", why)
    if robot is None and needs_robot_model(scenario, sweep):
        robot = load_scenario_robot(scenario)
    modes = None
    if robot is None:
        spec = scenario_robot_spec(scenario)
        scenario_plant(scenario, spec)
        limits, site, dynamics = spec.limits, scenario.task.site or spec.ee_site, None
    else:
        from trajsim.pipeline.shaper_modes import modes_at
        from trajsim.sim.inverse_fn import inverse_dynamics_fn

        spec, limits, site, dynamics = robot.spec, robot.limits, robot.ee_site, inverse_dynamics_fn(robot)
        modes = modes_at(robot, scenario_plant(scenario, spec), scenario.controller)
    interface = scenario_interface(scenario, spec)  # an unknown one or a bad command path: before planning
    planned = plan_all(scenario, limits, only=only, site=site, dynamics=dynamics, modes=modes,
                       interface=interface)  # fmt: skip
    plant = scenario_plant(scenario, spec)
    check_control_delay(scenario, plant, planned)
    if sweep:
        check_sweep(scenario, robot, plant)
    return planned

