"""The `goal_change` disturbance in one place: what it must say, and whose run it moves.

A goal change moves the goal of an online generator (a DMP) while it runs. It is checked here
with the robot (`check_goal_changes`, from `check_against_robot`, before any planner is planned)
and picked for a planner's run here (`goal_changes_for`: the run and `trajsim plan`'s note).
The parser reads its keys (`DISTURBANCES` in `scenario.parse`); `pipeline.run.GoalSchedule` applies it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from trajsim.errors import ScenarioError
from trajsim.limits import check_within
from trajsim.planners import registry

if TYPE_CHECKING:
    from trajsim.limits import JointLimits
    from trajsim.scenario.parse import Scenario

KIND = "goal_change"


def check_goal_changes(scenario: Scenario, limits: JointLimits) -> None:
    """Each goal change: a joint task's, a goal of the robot's length inside its range, and for a
    planner that can take it: the one it names (an online one), or unnamed, every online one."""
    path = str(scenario.path)
    planners = {p.name: p for p in scenario.planners}
    online = [name for name, p in planners.items() if registry.get(p.kind).online]
    for d in scenario.disturbances:
        if d.kind != KIND:
            continue
        if scenario.task.space != "joint":  # else it would apply to no planner, silently
            why = "a Cartesian task's planners go through the IK before the simulation: none can take it"
            raise ScenarioError(path, f"disturbances[{d.index}].kind", why)
        goal = d.params["goal"]
        if goal.shape != (limits.dof,):
            raise ScenarioError(
                path, f"disturbances[{d.index}].goal", f"needs {limits.dof} joint values, got {goal.size}"
            )
        try:
            check_within(goal, limits.position_lower, limits.position_upper, limits.names)  # else: the stops
        except ValueError as exc:
            raise ScenarioError(path, f"disturbances[{d.index}].goal", str(exc)) from None
        label = d.params.get("planner")
        if label is None and not online:  # else it would move nothing
            why = "applies to every online planner (a DMP), and this scenario has none"
            raise ScenarioError(path, f"disturbances[{d.index}]", why)
        if label is None:
            continue
        field = f"disturbances[{d.index}].planner"
        if label not in planners:
            raise ScenarioError(path, field, f"names no planner of this scenario: {label!r}")
        if label not in online:
            raise ScenarioError(
                path, field, f"{label!r} is not an online planner (a DMP): its goal cannot change"
            )


def goal_changes_for(scenario: Scenario, label: str, online: bool) -> list[tuple[float, np.ndarray]]:
    """The (start s, goal) changes meant for planner `label`: none unless it is `online`; those
    naming it, and those naming no planner (checked by `check_goal_changes`)."""
    if not online:
        return []
    return [
        (float(d.params["start"]), d.params["goal"])
        for d in scenario.disturbances
        if d.kind == KIND and d.params.get("planner", label) == label
    ]
