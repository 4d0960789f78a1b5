"""The Python API (`trajsim.api`, re-exported by `trajsim`), typed results, and the docs that show them:
checked against the registry's factories, analytic profiles, the CLI's JSON, and the docs' own output."""

from __future__ import annotations

import dataclasses
import doctest
import json
import os
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from _helpers import ROOT, metrics_with

import trajsim
from trajsim import api
from trajsim.cli import main
from trajsim.errors import PlannerError, ScenarioError
from trajsim.limits import KINDS, JointLimits
from trajsim.metrics.compute import METRIC_KEYS, VIOLATION_FIELDS
from trajsim.planners import registry
from trajsim.results import Metrics, Status
from trajsim.task import JointTask
from trajsim.trajectory import MayDelay, OnlineGenerator, RollsOut, SetsGoal, max_delay_s

QUICKSTART = ROOT / "scenarios" / "quickstart.toml"
TIMINGS = ("planning_time_ms", "sim_steps_per_s")  # the machine's, not the computation's


def test_import_trajsim_is_light_and_all_names_resolve() -> None:
    heavy = "('mujoco', 'scipy', 'trajsim.api')"
    code = f"import sys, trajsim; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    assert out.stdout.strip() == "[]"
    for name in trajsim.__all__:
        assert getattr(trajsim, name) is not None, name
    assert trajsim.plan is api.plan and trajsim.run is api.run and trajsim.Metrics is Metrics
    assert {"plan", "load_scenario", "run", "robots", "planner_kinds"} <= set(dir(trajsim))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        trajsim.nothing  # noqa: B018


def test_plan_quintic_is_the_registry_factory_and_meets_its_boundary_conditions() -> None:
    q0, q1, T = np.array([0.2, -0.4]), np.array([1.0, 0.5]), 1.6
    traj = trajsim.plan("quintic", [q0, q1], [0.0, T])
    factory = registry.get("quintic").factory(JointTask(np.array([q0, q1]), np.array([0.0, T])),
                                              JointLimits.unlimited(2))  # fmt: skip
    assert np.array_equal(traj.coefficients, factory.coefficients)
    assert traj.duration == T
    t = np.linspace(0.0, T, 401)
    s = traj.sample(t)
    # The textbook rest-to-rest quintic, q0 + h (10 u^3 - 15 u^4 + 6 u^5), u = t / T, and its derivatives.
    u, h = (t / T)[:, None], q1 - q0
    np.testing.assert_allclose(s.q, q0 + h * (10 * u**3 - 15 * u**4 + 6 * u**5), atol=1e-12)
    np.testing.assert_allclose(s.qd, h * (30 * u**2 - 60 * u**3 + 30 * u**4) / T, atol=1e-11)
    np.testing.assert_allclose(s.qdd, h * (60 * u - 180 * u**2 + 120 * u**3) / T**2, atol=1e-10)
    np.testing.assert_allclose(s.qddd, h * (60 - 360 * u + 360 * u**2) / T**3, atol=1e-9)
    ends = traj.sample([0.0, T])
    np.testing.assert_allclose(ends.q, [q0, q1], atol=1e-14)
    np.testing.assert_allclose(np.vstack([ends.qd, ends.qdd]), 0.0, atol=1e-12)


def test_plan_one_joint_and_boundary_velocities() -> None:
    traj = trajsim.plan("quintic", [0.0, 1.0], [0.0, 1.0], velocities=[0.5, -0.5])
    assert traj.dof == 1
    s = traj.sample([0.0, 1.0])
    np.testing.assert_allclose(s.q[:, 0], [0.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(s.qd[:, 0], [0.5, -0.5], atol=1e-12)


def test_plan_double_s_on_a_robots_limits_meets_them_in_the_analytic_time() -> None:
    # planar2: 5 rad/s, 20 rad/s^2, 1000 rad/s^3 (robots/planar2/robot.toml); velocity overridden to 1.
    traj = trajsim.plan("double_s", [[0.0, 0.0], [1.0, 0.5]], robot="planar2", limits={"velocity": 1.0})
    v, a, j, h = 1.0, 20.0, 1000.0, 1.0
    # Biagiotti & Melchiorri (2008, eq. 3.30), v and a reached: T = h / v + Ta, Ta = v / a + a / j.
    assert traj.duration == pytest.approx(h / v + v / a + a / j, rel=1e-9)
    s = traj.sample(np.linspace(0.0, traj.duration, 20001))
    for values, bound in ((s.qd, v), (s.qdd, a), (s.qddd, j)):
        assert np.abs(values).max() <= bound * (1 + 1e-9)
    assert np.abs(s.qd[:, 0]).max() == pytest.approx(v, rel=1e-6)  # it uses them: time-optimal
    with pytest.raises(ValueError, match="`waypoints` have 1 joints but robot 'planar2' has 2"):
        trajsim.plan("double_s", [0.0, 1.0], robot="planar2")


def test_plan_dmp_learns_a_demonstration_and_is_an_online_generator() -> None:
    demo = trajsim.plan("quintic", [[0.0], [1.0]], [0.0, 1.0])
    dmp = trajsim.plan("dmp", [[0.0], [0.6]], demo=demo)  # the demo's shape to a new goal
    assert all(isinstance(dmp, p) for p in (OnlineGenerator, SetsGoal, RollsOut, MayDelay))
    out = dmp.rollout(0.001)
    assert out.q[-1, 0] == pytest.approx(0.6, abs=1e-2) and out.q[0, 0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: trajsim.plan("quintik", [0, 1], [0, 1]), "unknown planner kind 'quintik'; known: bezier"),
        (lambda: trajsim.plan("quintic", [0, 1], [0, 1], sync=1), "no option 'sync'; options: duration"),
        (lambda: trajsim.plan("slerp", [0, 1], [0, 1]), "'slerp' plans Cartesian poses"),
        (lambda: trajsim.plan("dmp", [0, 1], demo_from="quintic"), "'demo_from' is for scenarios"),
        (lambda: trajsim.plan("toppra", [0, 1], torque=True), "needs `robot=`"),
    ],
)
def test_plan_refuses_bad_kinds_and_options_naming_them(call, message) -> None:
    with pytest.raises(PlannerError, match=re.escape(message)):
        call()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"waypoints": [[0.0, 0.0], [1.0]]}, "`waypoints` must be a rectangular array of numbers: its rows"),
        ({"waypoints": [["a", 0.0], [1.0, 2.0]]}, '`waypoints[0][0]` must be a number, got the string "a"'),
        ({"waypoints": [[0.0], [{"q": 1}]]}, "`waypoints[1][0]` must be a number, got a table {'q': 1}"),
        ({"waypoints": [[10**400], [1.0]]}, "`waypoints` has a number too large for a float"),
        ({"times": [[0.0], 1.0]}, "`times` must be a rectangular array of numbers: its rows differ"),
        ({"times": ["0", "one"]}, '`times[0]` must be a number, got the string "0"'),
        ({"times": [0.0, True]}, "`times[1]` must be a number, got the boolean true"),
        ({"times": np.array(["0", "2"])}, '`times[0]` must be a number, got the string "0"'),
        ({"times": "0 2"}, '`times` must be numbers, got the string "0 2"'),
        ({"velocities": [[0.0], [0.0, 0.0]]}, "`velocities` must be a rectangular array of numbers: its"),
        ({"accelerations": [[0.0], None, [0.0]]}, "`accelerations[1]` must be a number, got None"),
        ({"velocities": [[0.0, 0.0], [0.0, "0"]]}, '`velocities[1][1]` must be a number, got the string "0"'),
        ({"duration": "1.5"}, 'planner kind \'quintic\': `duration` must be a number, got the string "1.5"'),
        ({"duration": 10**400}, "planner kind 'quintic': `duration` is an integer too large for a float"),
        ({"robot": "planar2", "limits": {"velocity": [1.0, [2.0]]}}, "`limits['velocity']` must be a"),
        ({"robot": "planar2", "limits": {"jerk": "fast"}}, "`limits['jerk']` must be numbers, got the str"),
        ({"robot": "planar2", "limits": {"jerk": [1.0, False]}}, "`limits['jerk'][1]` must be a number, got"),
    ],
)
def test_plan_names_a_ragged_or_non_numeric_argument(kwargs, message) -> None:
    """numpy's own ValueError named neither the argument nor what was wrong with it; a huge
    integer raised OverflowError from inside the factory."""
    args = {"waypoints": [[0.0, 0.0], [1.0, -0.5]], "times": [0.0, 2.0], **kwargs}
    if "duration" in kwargs:
        del args["times"]
    with pytest.raises(PlannerError, match=re.escape(message)):
        trajsim.plan("quintic", **args)


PANDA_HOME = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (("quintic", [0.0, 1.0], [0.0, 0.0]), {}, "`times` must be strictly increasing"),
        (("quintic", [0.0, 1.0], [0.0, 2.0]), {"duration": -1.0},
         "`duration` must be a positive finite number, got -1.0"),
        (("quintic", [[0.0, 0.0], [1.0, 1.0]], [0.0, 2.0]), {"robot": "planar2", "limits": {"speed": 1.0}},
         "`limits`: unknown limit 'speed'; known: position_lower"),
        (("quintic", [0.0, 1.0], [0.0, 2.0]), {"robot": "pandaa"}, "`robot`: unknown robot 'pandaa'"),
        (("quintic", [[0.0, 0.0], [1.0, 1.0]], [0.0, 2.0]), {"robot": "panda"},
         "`waypoints` have 2 joints but robot 'panda' has 7"),
        (("quintic", [PANDA_HOME, [0.0, 0.0, 0.0, 1.8, 0.0, 1.571, 0.785]], [0.0, 2.0]), {"robot": "panda"},
         "`waypoints[1]`: joint4 = 1.8 is outside its limits [-3.0718, -0.0698]"),
        (("double_s", [0.0, 1.0]), {}, "`velocity` limits must be finite for double_s"),
        (("dmp", [0.0, 1.0]), {"demo": [0.0, 1.0]}, "`demo` must be a Trajectory or a Sample, got list"),
    ],
)
def test_plan_raises_planner_error_for_every_bad_input(args, kwargs, message) -> None:
    """README's Python API says to catch `trajsim.PlannerError`: the task's, the robot's, the
    limits' and the planner's own refusals are all one, and still a `ValueError` (as they were)."""
    with pytest.raises(PlannerError, match=re.escape(message)) as info:
        trajsim.plan(*args, **kwargs)
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


def test_without_a_robot_a_joint_is_named_by_its_0_based_index() -> None:
    """With bare `JointLimits` no names are known: the message must not read as a robot's joint3."""
    inf = np.full(3, np.inf)
    box = JointLimits(np.full(3, -1.0), np.full(3, 1.0), inf, inf, inf, inf)
    said = "`waypoints[1]`: joint index 2 (0-based) = 2.0 is outside its limits [-1.0, 1.0]"
    with pytest.raises(PlannerError, match=re.escape(said)):
        trajsim.plan("quintic", [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]], [0.0, 1.0], limits=box)
    named = JointLimits(box.position_lower, box.position_upper, inf, inf, inf, inf, names=("a", "b", "c"))
    with pytest.raises(PlannerError, match=re.escape("`waypoints[1]`: c = 2.0 is outside its limits")):
        trajsim.plan("quintic", [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]], [0.0, 1.0], limits=named)


def test_modes_refuses_bad_input_as_a_scenario_error() -> None:
    with pytest.raises(ScenarioError, match=re.escape("trajsim.modes: unknown robot 'pandaa'")):
        trajsim.modes("pandaa")
    with pytest.raises(ScenarioError, match=re.escape('trajsim.modes: pose[3]: must be a number, got the')):
        trajsim.modes("panda", [0.0, -0.785, 0.0, "-2.356", 0.0, 1.571, 0.785])


def test_plan_refuses_a_waypoint_outside_the_robots_range_as_a_scenario_does(tmp_path) -> None:
    """The Panda's joint 1 stops at +-2.8973 rad (its robot.toml): a waypoint at 9 rad is refused
    by the API in the words the scenario check uses; on the bound it is planned."""
    home = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    said = r"^`waypoints\[1\]`: joint1 = 9.0 is outside its limits \[-2.8973, 2.8973\]$"
    with pytest.raises(PlannerError, match=said):
        trajsim.plan("quintic", [home, [9.0, *home[1:]]], [0.0, 1.0], robot="panda")
    assert trajsim.plan("lspb", [home, [2.8973, *home[1:]]], [0.0, 2.0], robot="panda").duration == 2.0
    scenario = tmp_path / "far.toml"
    scenario.write_text(QUICKSTART.read_text().replace("[0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]",
                                                       "[9.0, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]"))  # fmt: skip
    with pytest.raises(ScenarioError, match=r"joint1 = 9.0 is outside its limits \[-2.8973, 2.8973\]"):
        trajsim.run(scenario)


def test_load_scenario_from_a_mapping_is_the_file_and_errors_name_the_mapping() -> None:
    data = tomllib.loads(QUICKSTART.read_text())
    from_file, from_mapping = trajsim.load_scenario(QUICKSTART), trajsim.load_scenario(data)
    assert from_mapping.planners == from_file.planners and from_mapping.controller == from_file.controller
    np.testing.assert_array_equal(from_mapping.task.waypoints, from_file.task.waypoints)
    assert str(from_mapping.path) == "<mapping>"
    assert trajsim.load_scenario(tomllib.loads(from_mapping.text)).planners == from_file.planners  # its text
    with pytest.raises(ScenarioError, match=re.escape("<mapping>: sim.timestep")):
        trajsim.load_scenario({**data, "sim": {"timestep": -1.0}})


def test_run_gives_the_metrics_the_cli_writes(tmp_path) -> None:
    out = tmp_path / "q.json"
    assert main(["run", str(QUICKSTART), "--planner", "quintic", "--planner", "lspb", "--json", str(out),
                 "--quiet"]) == 0  # fmt: skip
    cli = json.loads(out.read_text())["planners"]
    result = trajsim.run(str(QUICKSTART), planners=["quintic", "lspb"])
    assert list(result.planners) == ["quintic", "lspb"] and result.failed_expectations == ()
    for label, r in result.planners.items():
        assert r.status is Status.OK and cli[label]["status"] == "ok"
        mine = r.metrics.to_dict()
        for key in TIMINGS:
            mine.pop(key), cli[label]["metrics"].pop(key)
        assert mine == cli[label]["metrics"], label
        assert r.log.q.shape == r.reference.q.shape == (r.log.t.size, 7)
    # A Scenario object runs as its file does.
    again = trajsim.run(trajsim.load_scenario(QUICKSTART), planners=["quintic"]).planners["quintic"].metrics
    assert again.tracking_rms_rad == result.planners["quintic"].metrics.tracking_rms_rad


def test_metrics_are_compute_metrics_dict_typed(monkeypatch) -> None:
    """`PlannerResult.metrics.to_dict()` is the dict `compute_metrics` returned, key order too."""
    import trajsim.pipeline.run as run_module

    seen = []
    real = run_module.compute_metrics
    monkeypatch.setattr(run_module, "compute_metrics", lambda **kw: seen.append(real(**kw)) or seen[-1])
    scenario = ROOT / "scenarios" / "cartesian_square.toml"  # Cartesian: the ee metrics are measured
    result = trajsim.run(scenario, planners=["cartesian_linear", "squad"])
    assert len(seen) == len(result.planners) == 2
    for d, r in zip(seen, result.planners.values(), strict=True):
        assert json.dumps(r.metrics.to_dict()) == json.dumps(d)
        assert Metrics.from_dict(d) == r.metrics
        assert r.metrics.ee_position_rms_m == d["ee_position_rms_m"] is not None


def test_metrics_fields_are_the_json_keys_in_order_and_checked() -> None:
    assert [f.name for f in dataclasses.fields(Metrics) if f.name != "violations"] == list(METRIC_KEYS)
    m = metrics_with(tracking_rms_rad=0.25, violations__reference__jerk__samples=4)
    d = m.to_dict()
    assert set(d["violations"]["simulation"]) == set(KINDS)
    assert set(d["violations"]["reference"]["jerk"]) == set(VIOLATION_FIELDS)
    assert m.value("violations.reference.jerk.samples") == 4 and m.value(("tracking_rms_rad",)) == 0.25
    assert m.value("violations.reference.nothing") is None and m.value("tracking_rms_rad.more") is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.tracking_rms_rad = 0.0  # type: ignore[misc]
    del d["energy_j"]
    with pytest.raises(ValueError, match="Metrics: missing 'energy_j'"):
        Metrics.from_dict(d)
    with pytest.raises(ValueError, match="Violation: unknown key 'extra'"):
        Metrics.from_dict(metrics_with().to_dict() | {"violations": {
            "reference": metrics_with().to_dict()["violations"]["reference"],
            "simulation": {k: {"samples": 0, "time_s": 0, "worst_excess": 0, "worst_ratio": 0, "extra": 1}
                           for k in KINDS}}})  # fmt: skip


def test_status_is_the_json_string() -> None:
    assert [s.value for s in Status] == ["ok", "diverged", "failed"]
    assert json.dumps({"status": Status.DIVERGED}) == '{"status": "diverged"}' and f"{Status.OK}" == "ok"


def test_optional_generator_members_are_found_by_their_protocols() -> None:
    from trajsim.pipeline.run import GoalSchedule

    quintic = trajsim.plan("quintic", [0.0, 1.0], [0.0, 1.0])
    assert not isinstance(quintic, SetsGoal | MayDelay | RollsOut) and max_delay_s(quintic) == 0.0
    demo = trajsim.plan("quintic", [[0.0], [1.0]], [0.0, 1.0])
    waiting = trajsim.plan("dmp", [[0.0], [1.0]], demo=demo, max_delay_s=0.75)
    assert max_delay_s(waiting) == 0.75

    class NoGoal:  # an OnlineGenerator without set_goal
        duration, dof = 1.0, 1

        def reset(self) -> None: ...

        def step(self, dt, feedback=None):
            return np.zeros(1), np.zeros(1), np.zeros(1)

    assert isinstance(NoGoal(), OnlineGenerator) and not isinstance(NoGoal(), SetsGoal)
    with pytest.raises(TypeError, match="NoGoal cannot change its goal"):
        GoalSchedule(NoGoal(), [(0.5, np.ones(1))])


def test_api_docstring_examples(monkeypatch) -> None:
    monkeypatch.chdir(ROOT)  # the examples name scenarios/ relative to the repository
    failed, attempted = doctest.testmod(api, optionflags=doctest.ELLIPSIS)
    assert attempted >= 15 and failed == 0


def test_readme_python_api_example_prints_what_the_readme_shows(monkeypatch, capsys) -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    code, shown = re.findall(r"```(?:python)?\n(.*?)```", section, re.DOTALL)[:2]
    monkeypatch.chdir(ROOT)
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out == shown


def test_notebook_runs(tmp_path, monkeypatch) -> None:
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(ROOT / "docs" / "api.ipynb", as_version=4)
    for cell in nb.cells:
        cell.get("outputs", []).clear()
    where = {"metadata": {"path": str(ROOT / "docs")}}  # run from docs/, as Jupyter would
    NotebookClient(nb, timeout=300, kernel_name="python3", resources=where).execute()
    printed = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "quintic  ok: tracking rms" in printed and "failed expectations: []" in printed
    assert "duration 1.0700 s, peak velocity 1.0000 rad/s" in printed
