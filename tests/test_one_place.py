"""Each check lives in one place (#16): the step cap, the allowed values, the validation path.

The scans read the package's source (ast), so a second copy written later fails here; the
behaviour tests show the parser's one line and the value object's own error are one message.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

import trajsim
from trajsim.cli import main
from trajsim.controller_config import ControllerConfig
from trajsim.ik.config import IKConfig

PACKAGE = Path(trajsim.__file__).parent


def _trees():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE), ast.parse(path.read_text(encoding="utf-8"))


def _enclosing_functions(tree: ast.AST, predicate) -> list[str]:
    """The names of the functions holding a node for which `predicate` is true (module: '<module>')."""
    found = []

    def visit(node: ast.AST, owner: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) else owner
            if predicate(child):
                found.append(owner)
            visit(child, name)

    visit(tree, "<module>")
    return found


def test_the_step_cap_is_compared_in_one_function():
    def compares_cap(node: ast.AST) -> bool:
        return isinstance(node, ast.Compare) and any(
            isinstance(n, ast.Name) and n.id == "MAX_SIM_STEPS" for n in ast.walk(node)
        )

    places = [f"{path}:{fn}" for path, tree in _trees() for fn in _enclosing_functions(tree, compares_cap)]
    assert places == ["scenario/parse.py:check_step_count"]
    literal = [
        str(path)
        for path, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and node.value == 2_000_000
    ]
    assert literal == ["scenario/parse.py"]


ALLOWED = {
    ("computed_torque", "pd_gravity", "pid_feedforward", "servo", "joint_impedance"): "controller kinds",
    ("proxsuite", "mink"): "IK backends",
    ("position", "velocity", "acceleration"): "IK bounds",
    ("velocity", "acceleration", "jerk", "torque"): "limit names",
    ("position", "velocity", "acceleration", "jerk", "torque"): "limited quantities",
}


@pytest.mark.parametrize("values", list(ALLOWED), ids=list(ALLOWED.values()))
def test_each_list_of_allowed_values_is_written_once(values):
    """A tuple literal of these names appears once in the package; everyone else imports it."""
    written = [
        f"{path}:{node.lineno}"
        for path, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.Tuple)
        and all(isinstance(e, ast.Constant) for e in node.elts)
        and tuple(e.value for e in node.elts) == values
    ]
    assert len(written) == 1, f"{ALLOWED[values]} written in {written}"


def test_a_scenarios_checks_against_its_robot_are_one_module():
    """What checks a scenario against its robot (its description, plant, model names, sweep, delay)
    is defined in pipeline/robot_checks.py alone, so following a scenario through `validate` no
    longer climbs back and forth between plan and validate."""
    names = ("scenario_robot_spec", "scenario_plant", "load_scenario_robot", "check_model_names",
             "check_sweep", "check_control_delay", "needs_robot_model", "needs_model", "needs_dynamics",
             "needs_modes")  # fmt: skip
    where = {
        node.name: str(path)
        for path, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.name in names
    }
    assert set(where) == set(names) and set(where.values()) == {"pipeline/robot_checks.py"}, where


def test_only_validate_plans_a_scenario_and_loads_its_robot():
    """`plan_all` (the planning half of the checks) is called from `validate` only, which the
    verbs call; `load_scenario_robot` is defined once, with the other checks against the robot."""

    def calls(name):
        return lambda node: isinstance(node, ast.Call) and ast.unparse(node.func).endswith(name)

    found = ((path, _enclosing_functions(tree, calls("plan_all"))) for path, tree in _trees())
    planners = {f"{path}:{fn}" for path, functions in found for fn in functions}
    assert planners == {"pipeline/validate.py:validate"}
    defined = [
        str(path)
        for path, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.name in ("load_scenario_robot", "validate")
    ]
    assert sorted(defined) == ["pipeline/robot_checks.py", "pipeline/validate.py"]
    callers = {str(path) for path, tree in _trees() for _ in _enclosing_functions(tree, calls("validate"))}
    assert {"cli.py", "bench/suite.py", "sweep/trials.py", "pipeline/run.py"} <= callers


VALID = """
[robot]
model = "planar2"

[controller]
kind = "{kind}"
{gain}

[task]
waypoints = [[0.0, 0.0], [0.3, 0.2]]
times = [0.0, 0.5]

[[planners]]
kind = "quintic"
"""


@pytest.mark.parametrize(
    ("kind", "gain", "values"),
    [
        ("pd_gravity", "ki = 2.0", {"kind": "pd_gravity", "ki": 2.0}),
        ("pid_feedforward", "ki = [1.0, -1.0]", {"kind": "pid_feedforward", "ki": [1.0, -1.0]}),
    ],
)
def test_a_controller_error_is_the_controller_configs_own_words(tmp_path, capsys, kind, gain, values):
    """The parser builds ControllerConfig: its ValueError "`ki` says why" is the line for controller.ki."""
    with pytest.raises(ValueError) as own:
        ControllerConfig(**values)
    field, _, why = str(own.value).partition(" ")
    path = tmp_path / "s.toml"
    path.write_text(VALID.format(kind=kind, gain=gain))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    if kind == "pd_gravity":  # checked by ControllerConfig only: the same words
        assert err == f"trajsim: error: {path}: controller.{field.strip('`')}: {why}"
    else:  # a negative gain: the field reader says it first, naming the same field
        assert err.startswith(f"trajsim: error: {path}: controller.ki: ")


@pytest.mark.parametrize(
    ("line", "values"),
    [
        ('backend = "osqp"', {"backend": "osqp"}),
        ('bounds = ["position", "speed"]', {"bounds": ("position", "speed")}),
        ("damping = -1.0", {"damping": -1.0}),
    ],
)
def test_an_ik_error_is_the_ik_configs_own_words(tmp_path, capsys, line, values):
    """`[ik]` values are checked by IKConfig alone (its backends and bounds are not copied)."""
    with pytest.raises(ValueError) as own:
        IKConfig(**values)
    field, _, why = str(own.value).partition(" ")
    path = tmp_path / "s.toml"
    path.write_text(VALID.format(kind="computed_torque", gain="") + f"\n[ik]\n{line}\n")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip() == f"trajsim: error: {path}: ik.{field.strip('`')}: {why}"


JOINT_TASK = """
[robot]
model = "planar2"

[task]
waypoints = {waypoints}
{extra}

[[planners]]
kind = "{kind}"
"""


TWO = [[0.0, 0.0], [0.3, 0.2]]
THREE = [[0.0, 0.0], [0.3, 0.2], [0.1, 0.1]]


@pytest.mark.parametrize(
    "task",
    [
        {"waypoints": [[0.0, 0.0]]},
        {"waypoints": TWO, "times": [0.0, 0.5, 1.0]},
        {"waypoints": TWO, "times": [0.1, 0.5]},
        {"waypoints": THREE, "times": [0.0, 0.5, 0.5]},
        {"waypoints": TWO, "velocities": [[0.0, 0.0]]},
    ],
)
def test_a_task_error_is_the_tasks_own_words(tmp_path, capsys, task):
    """The parser builds JointTask: its ValueError "`field` says why" is the line for task.field."""
    from trajsim.task import JointTask

    with pytest.raises(ValueError) as own:
        JointTask(**task)
    field, _, why = str(own.value).partition(" ")
    extra = "\n".join(f"{key} = {value}" for key, value in task.items() if key != "waypoints")
    path = tmp_path / "s.toml"
    path.write_text(JOINT_TASK.format(waypoints=task["waypoints"], extra=extra, kind="quintic"))
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip() == f"trajsim: error: {path}: task.{field.strip('`')}: {why}"


def test_the_parser_no_longer_writes_the_tasks_checks():
    text = (PACKAGE / "scenario" / "parse.py").read_text(encoding="utf-8")
    words = ("zero quaternion", "strictly increasing", "must start at 0", "entries for", "2 waypoints")
    assert not [w for w in words if w in text]


HOME_TASK = """
[robot]
model = "planar2"
home = [0.0, {q1!r}]

[task]
waypoints = [[0.0, {q1!r}], [0.3, 0.2]]
times = [0.0, 0.5]

[[planners]]
kind = "quintic"
"""


def _planar2_sidecar(tmp_path: Path, home: str) -> Path:
    """A copy of planar2's folder whose sidecar gives `home`."""
    import shutil

    from trajsim.robot_spec import ROBOTS_DIR

    folder = tmp_path / "arm"
    shutil.copytree(ROBOTS_DIR / "planar2", folder)
    sidecar = folder / "robot.toml"
    sidecar.write_text(sidecar.read_text().replace("home = [0.0, 0.0]", f"home = {home}", 1))
    return folder


def test_a_home_on_its_limit_is_accepted_everywhere_and_one_beyond_refused_alike(tmp_path, capsys):
    """One rule (`limits.check_within`, closed range) for the sidecar's home, `load_robot(home=)`
    and a scenario's `robot.home`, on the run path too (the model loaded with that home)."""
    import math

    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.robot_spec import find_robot
    from trajsim.scenario.parse import load_scenario
    from trajsim.sim.robot import load_robot

    upper = math.pi  # planar2's position_upper
    assert find_robot(str(_planar2_sidecar(tmp_path / "on", f"[0.0, {upper!r}]"))).home[1] == upper
    assert load_robot("planar2", home=[0.0, upper]).home[1] == upper
    on = tmp_path / "on.toml"
    on.write_text(HOME_TASK.format(q1=upper))
    assert main(["validate", str(on)]) == 0
    assert load_scenario_robot(load_scenario(on)).home[1] == upper  # what `run` loads

    beyond = float(np.nextafter(upper, 4.0))
    words = f"joint2 = {beyond!r} is outside its limits [{-upper!r}, {upper!r}]"
    with pytest.raises(ValueError, match=re.escape(words)):
        find_robot(str(_planar2_sidecar(tmp_path / "off", f"[0.0, {beyond!r}]")))
    with pytest.raises(ValueError, match=re.escape(words)):
        load_robot("planar2", home=[0.0, beyond])
    off = tmp_path / "off.toml"
    off.write_text(HOME_TASK.format(q1=beyond))
    capsys.readouterr()
    assert main(["validate", str(off)]) == 2
    assert capsys.readouterr().err.strip() == f"trajsim: error: {off}: robot.home: {words}"


def test_goal_change_is_named_and_handled_in_one_module():
    """The `goal_change` kind is spelled once (`scenario/goal_change.py`, checked there with the
    robot and picked for a planner's run there); the parser, the run and `plan` import it."""
    spelled = [
        f"{path}:{node.lineno}"
        for path, tree in _trees()
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and node.value == "goal_change"
    ]
    assert [s.split(":")[0] for s in spelled] == ["scenario/goal_change.py"], spelled


def test_planner_options_are_checked_by_one_function(tmp_path, capsys):
    """`registry.check_options` is the one check of option kinds: a scenario and `trajsim.plan`
    refuse `duration = true` (TOML's true is the int 1: it ran as 1 s) in the same words."""
    import trajsim as api
    from trajsim.errors import PlannerError

    readers = {
        f"{path}:{fn}"
        for path, tree in _trees()
        for fn in _enclosing_functions(
            tree,
            lambda n: isinstance(n, ast.Attribute) and n.attr == "default" and "parameters" in ast.unparse(n),
        )
    }
    assert readers == {"planners/registry.py:check_options"}
    with pytest.raises(
        PlannerError, match=r"^planner kind 'quintic': `duration` must be a number, got the boolean true$"
    ):
        api.plan("quintic", [0.0, 1.0], duration=True)
    path = tmp_path / "s.toml"
    path.write_text(VALID.format(kind="computed_torque", gain="") + "duration = true\n")
    assert main(["validate", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    said = "planners[0] (quintic).duration: must be a number, got the boolean true"
    assert line == f"trajsim: error: {path}: {said}"


def test_sweep_is_parsed_with_the_scenario_and_again_only_from_a_database():
    """Trials get the parsed `[sweep]` (`SweepSource`); `replay` re-parses the text a results.db stores."""

    def calls(node):
        return isinstance(node, ast.Call) and ast.unparse(node.func).endswith("parse_sweep")

    places = {f"{path}:{fn}" for path, tree in _trees() for fn in _enclosing_functions(tree, calls)}
    assert places == {"scenario/parse.py:parse_scenario", "sweep/trials.py:replay"}


# --- The metrics catalogue (#26): one list of names, units, directions, columns and null rules ---

ROOT = PACKAGE.parent


def _catalogue():
    from trajsim.metrics import catalog

    return catalog


def _tiny_metrics() -> dict:
    """`compute_metrics` of a two-joint arm resting at its reference: every key, computed."""
    from trajsim.limits import JointLimits
    from trajsim.metrics.compute import compute_metrics
    from trajsim.sim.log import SimLog
    from trajsim.trajectory import Sample

    t = np.arange(301) * 1e-3
    z = np.zeros((t.size, 2))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    log = SimLog(t, z, z, z, z, z, z, z, np.zeros((t.size, 3)), quat, np.zeros((t.size, 2, 3)),
                 np.zeros((t.size, 2, 4)), None, None, 0.1)  # fmt: skip
    return compute_metrics(reference=Sample(t, z, z, z, z), log=log, limits=JointLimits.unlimited(2),
                           planning_time_ms=1.0, duration_s=0.1)  # fmt: skip


def test_compute_metrics_and_the_results_record_hold_the_catalogues_keys_in_its_order():
    cat = _catalogue()
    from dataclasses import fields

    from trajsim.results import Metrics

    assert tuple(_tiny_metrics()) == cat.json_keys()
    assert tuple(f.name for f in fields(Metrics)) == cat.json_keys()
    assert Metrics.from_dict(_tiny_metrics()).to_dict() == _tiny_metrics()


def test_the_tables_columns_are_the_catalogues():
    """Every metric with a header is a column, in the catalogue's order, with its format, drop
    rank, Markdown-only flag, direction, help and null text; the violation summaries sit where
    the JSON has `violations`."""
    cat = _catalogue()
    from trajsim.report import COLUMNS

    keyed = [c for c in COLUMNS if c.key is not None]
    assert [c.key for c in keyed] == [m.key for m in cat.METRICS if m.header is not None]
    for c in keyed:
        m = cat.BY_KEY[c.key]
        assert (c.header, c.fmt, c.drop, c.terminal, c.better, c.help, c.missing) == (
            m.header, m.fmt, m.drop, m.terminal, m.better, m.help, m.null.cell)  # fmt: skip
    headers = [c.header for c in COLUMNS]
    after = cat.BY_KEY[cat.VIOLATIONS_AFTER].header
    assert headers[headers.index(after) + 1 : headers.index(after) + 3] == ["ref over", "sim over"]
    assert len(set(headers)) == len(headers)


def test_the_gate_reads_the_catalogues_directions_and_null_rules():
    cat = _catalogue()
    from trajsim.bench import gates

    assert gates.gated_names() == [m.key for m in cat.METRICS if m.better and not m.timing] + list(
        cat.violation_names(gated_only=True)
    )
    assert gates.TIMING_KEYS == ("planning_time_ms", "sim_steps_per_s")
    assert gates.NEVER_IS_INFINITE == ("settling_time_s", "settling_time_final_s")
    full = _tiny_metrics()
    seen = {key: lower for key, _, lower in gates.metric_values(full, gated_only=False)}
    assert {k: v for k, v in seen.items() if k in cat.BY_KEY} == {
        m.key: m.better == "lower" for m in cat.METRICS if full[m.key] is not None or m.null.worst
    }
    assert "ringing_hz" not in dict((k, v) for k, v, _ in gates.gated_metrics(full | {"ringing_hz": 9.0}))


def test_expect_takes_every_catalogued_metric_and_nothing_else(tmp_path, capsys):
    """A scenario may bound any metric of the catalogue (the Cartesian ones in Cartesian tasks
    only); a name it does not hold is refused naming the field."""
    cat = _catalogue()
    lines = [f'"quintic.{m.key}" = {{ max = 1e9 }}' for m in cat.METRICS if not m.cartesian_only]
    lines += [f'"quintic.{name}" = {{ max = 1e9 }}' for name in cat.violation_names()]
    path = tmp_path / "s.toml"
    path.write_text(VALID.format(kind="computed_torque", gain="") + "\n[expect]\n" + "\n".join(lines) + "\n")
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    for bad, why in (("ringing_amplitude", "unknown metric"), ("ee_position_rms_m", "Cartesian tasks only"),
                     ("violations.simulation.jerk.worst", "unknown metric")):  # fmt: skip
        expect = f'\n[expect]\n"quintic.{bad}" = {{ max = 1 }}\n'
        path.write_text(VALID.format(kind="computed_torque", gain="") + expect)
        assert main(["validate", str(path)]) == 2
        err = capsys.readouterr().err
        assert f"expect.quintic.{bad}: " in err and why in err


def test_a_never_reads_the_same_in_the_table_the_expectation_and_the_gate():
    """`settling_time_s` None of a measured run: the table's cell, the `[expect]` failure and the
    gate's +inf all come from `catalog.NEVER`."""
    cat = _catalogue()
    from tests._helpers import metrics_with
    from trajsim.bench.gates import baseline_failures
    from trajsim.pipeline.run import check_expectations
    from trajsim.report import format_table
    from trajsim.results import PlannerResult, ScenarioResult, Status
    from trajsim.scenario.parse import Expectation

    never = metrics_with(settling_time_s=None, tracking_rms_rad=1e-4)
    result = PlannerResult("quintic", "quintic", Status.OK, metrics=never)
    table = format_table(ScenarioResult("s", "planar2", "s.toml", {"quintic": result}))
    row = next(line for line in table.splitlines() if line.startswith("quintic"))
    assert f" {cat.NEVER.cell}" in row and f"{cat.NEVER.cell}: {cat.NEVER.says}" in table.replace("\n  ", " ")
    bound = Expectation("quintic.settling_time_s", "quintic", ("settling_time_s",), None, 0.5)
    assert check_expectations((bound,), {"quintic": result}) == [
        f"quintic.settling_time_s = {cat.NEVER.cell} exceeds max 0.5"]
    low = Expectation("quintic.settling_time_s", "quintic", ("settling_time_s",), 0.1, None)
    assert check_expectations((low,), {"quintic": result}) == []  # +inf is above any min
    def doc(value):
        entry = {"status": "ok", "metrics": {"settling_time_s": value}}
        return {"scenario": "s", "planners": {"quintic": entry}}

    settled, now = doc(0.2), {"s": doc(None)}
    assert baseline_failures(settled, now, {}) == [
        "s: quintic.settling_time_s = inf regressed: baseline 0.2, bound 0.22"]


def _literal_strings(node: ast.AST) -> list[str]:
    elts = node.keys if isinstance(node, ast.Dict) else getattr(node, "elts", [])
    return [e.value for e in elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]


def test_no_module_but_the_catalogue_writes_the_list_of_metrics_or_their_null_words():
    """A tuple, list, set or dict literal naming ten or more metric keys is a second copy of the
    catalogue (a selection, like the sweep's plotted few, is fine); the null words ("never",
    "did not happen within the log", ...) are the catalogue's alone."""
    cat = _catalogue()
    keys = set(cat.METRIC_KEYS)
    copies = [
        f"{path}:{node.lineno}"
        for path, tree in _trees()
        if str(path) != "metrics/catalog.py"
        for node in ast.walk(tree)
        if isinstance(node, ast.Tuple | ast.List | ast.Set | ast.Dict)
        and len(keys & set(_literal_strings(node))) >= 10
    ]
    assert copies == []
    says = {n.says for n in (cat.NEVER, cat.NO_RINGING, cat.NOT_MEASURED)}
    cells = {c for c in (cat.NEVER.cell, cat.NO_RINGING.cell) if c}  # common words: where metrics show
    shows = ("report.py", "results.py", "bench/", "pipeline/run.py", "sweep/")
    written = [
        f"{path}:{node.lineno}"
        for path, tree in _trees()
        if str(path) != "metrics/catalog.py"
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and (node.value in says or (node.value in cells and str(path).startswith(shows)))
    ]
    assert written == []


def _design_rows() -> dict[str, list[str]]:
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    section = text[text.index("\n## Metrics") : text.index("\n## Corrections")]
    found = re.finditer(r"^\| `([a-z0-9_]+)` \| (.+) \|$", section, re.M)
    return {m[1]: [c.strip() for c in m[2].split(" | ")] for m in found}


def test_the_docs_metric_tables_and_lists_are_the_catalogues():
    """docs/design.md has a row per metric whose unit cell is the catalogue's unit; README names
    every metric beyond the starting set and lists the terminal's drop order as the catalogue
    ranks it; docs/scenarios.md's `[expect]` list is the catalogue's keys in order."""
    cat = _catalogue()
    rows = _design_rows()
    units = {m.key: cat.unit_text(m.unit) for m in cat.METRICS}
    assert {m.key: rows.get(m.key, ["?"])[0] for m in cat.METRICS} == units
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    starting = {"duration_s", "planning_time_ms", "tracking_rms_rad", "tracking_max_rad",
                "ee_position_rms_m", "ee_orientation_rms_rad", "peak_jerk_ref_rad_s3",
                "peak_jerk_sim_rad_s3", "isj_ref", "ldlj_ref", "sim_steps_per_s"}  # fmt: skip
    listed = set(re.findall(r"^- `([a-z0-9_]+)`(?:, `([a-z0-9_]+)`)?", readme, re.M))
    named = {k for pair in listed for k in pair if k}
    assert [m.key for m in cat.METRICS if m.key not in starting | named | {"torque_saturated_s"}] == []
    said = re.search(r"it leaves\s+out (.+?), in that order", readme, re.S)
    assert said is not None
    order = re.findall(r"`([^`]+)`", said[1])
    ranked = sorted((m for m in cat.METRICS if m.drop), key=lambda m: -m.drop)
    assert order == [m.header for m in ranked]
    scenarios = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    listing = scenarios[scenarios.index("`METRIC` is one of") : scenarios.index("`violations.<reference")]
    assert tuple(re.findall(r"`([a-z0-9_]+)`", listing)) == cat.METRIC_KEYS
