"""The terminal table fits the 120 columns it says it fits (README), for every shipped scenario's
planners, with every cell as wide as its format lets it be: what it cannot hold (a violation per
kind, the robot's reason) is said in lines under it, not lost."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from _helpers import ROOT, metrics_with

from trajsim.interface.accept import Verdict
from trajsim.limits import KINDS
from trajsim.metrics.compute import METRIC_KEYS
from trajsim.report import TERMINAL_WIDTH, format_markdown, format_table, violation_summary
from trajsim.results import PlannerResult, ScenarioResult, Status
from trajsim.scenario import load_scenario

SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
WIDEST = -1.23456e4
"""Formats to the widest text every metric format gives ("-1.23e+04", "-12345.600")."""


def _widest_metrics():
    """Every metric at its widest, every limit broken on the reference and in the simulation
    by over a thousand percent, and the torque saturated."""
    values = dict.fromkeys(METRIC_KEYS, WIDEST) | {"torque_saturated_s": 1.23456}
    for which in ("reference", "simulation"):
        for kind in KINDS:
            values |= {f"violations__{which}__{kind}__samples": 12345,
                       f"violations__{which}__{kind}__worst_ratio": 12.3456}  # fmt: skip
    return metrics_with(**values)


REJECTED = Verdict("joint_motion_generator_acceleration_discontinuity", "joint7", 12.3456, "jerk", -12406.5,
                   -7500.0, 12346)  # fmt: skip


def widest_result(path: Path) -> ScenarioResult:
    """`path`'s planners, each with the widest cells, rejected by the robot."""
    scenario = load_scenario(path)
    m = _widest_metrics()
    planners = {p.name: PlannerResult(p.name, p.kind, Status.DIVERGED, metrics=m, acceptance=REJECTED)
                for p in scenario.planners}  # fmt: skip
    return ScenarioResult(scenario.name, scenario.robot.model, str(path), planners)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_the_table_of_every_shipped_scenario_fits_120_columns(path: Path) -> None:
    result = widest_result(path)
    table = format_table(result)
    too_wide = [line for line in table.splitlines() if len(line) > TERMINAL_WIDTH]
    assert not too_wide, "\n".join(too_wide)
    # What the columns cannot hold is under the table, whole: each planner's violations of the
    # simulation and the robot's reason.
    said = " ".join(table.split())
    m = next(iter(result.planners.values())).metrics
    for label in result.planners:
        assert f"{label}: sim over {violation_summary(m, 'simulation')}" in said
        assert f"{label}: robot rejects: {REJECTED.describe()}" in said
    rows = [line for line in table.splitlines() if line.split()[:1] and line.split()[0] in result.planners]
    assert rows and all(row.rstrip().endswith("rejected") for row in rows)


def test_the_robot_column_reads_accepted_or_rejected_and_markdown_keeps_the_reason() -> None:
    result = widest_result(ROOT / "scenarios" / "torque_limit.toml")
    first = next(iter(result.planners))
    accepted = replace(result.planners[first], acceptance=Verdict("accepted", samples=10))
    result = replace(result, planners={**result.planners, first: accepted})
    row = next(line for line in format_table(result).splitlines() if line.startswith(first + " "))
    assert row.rstrip().endswith("accepted")
    assert "acceleration_discontinuity joint7 12.346s" in format_markdown(result)


def test_a_table_that_fits_keeps_its_violation_columns() -> None:
    """Only a table too wide moves them: one planner with a single violation keeps them in the row."""
    m = metrics_with(violations__reference__velocity__samples=3,
                     violations__reference__velocity__worst_ratio=0.5)  # fmt: skip
    result = ScenarioResult("s", "panda", "s.toml", {"quintic": PlannerResult("quintic", "quintic", Status.OK,
                                                                               metrics=m)})  # fmt: skip
    table = format_table(result)
    header = table.splitlines()[1]
    assert "ref over" in header and "sim over" in header
    assert "quintic: ref over" not in table
