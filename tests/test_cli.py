"""The command line: bad input is one line and exit 2; plan writes exact references; run is
deterministic and keeps going when a planner goes wrong."""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.cli import build_parser, main
from trajsim.scenario.reference_io import read_columns

QUICKSTART = ROOT / "scenarios" / "quickstart.toml"

SCENARIO = """
name = "cli test"
[robot]
model = "panda"
[sim]
settle = 0.1
[task]
waypoints = [[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]]
times = [0.0, 1.0]
[[planners]]
kind = "quintic"
[[planners]]
kind = "cubic"
"""

BAD_INPUTS = {
    "syntax error": (SCENARIO.replace('name = "cli test"', 'name = "cli test'), None),
    "unknown key": ("colour = 3\n" + SCENARIO, "colour"),
    "unknown planner kind": (SCENARIO.replace('kind = "cubic"', 'kind = "cubical"'), "planners[1].kind"),
    "waypoint of the wrong length": (SCENARIO.replace("0.3, 1.9, 0.2]", "0.3, 1.9]"), "task.waypoints"),
    "non-increasing times": (SCENARIO.replace("[0.0, 1.0]", "[0.0, -1.0]"), "task.times"),
    "NaN": (SCENARIO.replace("[0.0, 1.0]", "[0.0, nan]"), "task.times"),
    "home outside the limits": (
        SCENARIO.replace('model = "panda"', 'model = "panda"\nhome = [0, 0, 0, 0, 0, 0, 0]'),
        "robot.home",
    ),
    "unknown robot": (SCENARIO.replace('model = "panda"', 'model = "pandora"'), "robot.model"),
}


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
@pytest.mark.parametrize("verb", ["validate", "run", "plan"])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys, case: str, verb: str) -> None:
    text, field = BAD_INPUTS[case]
    path = write(tmp_path, text)
    argv = [verb, str(path)] + (["--out", str(tmp_path / "o.csv")] if verb == "plan" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(path) in err
    if field is not None:
        assert f": {field}:" in err


def test_missing_file_is_exit_2_without_traceback(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    proc = subprocess.run([sys.executable, "-m", "trajsim.cli", "run", str(missing)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"trajsim: error: {missing}: file not found"


def test_plan_writes_a_reference_that_meets_its_boundary_conditions(tmp_path: Path) -> None:
    out = tmp_path / "quintic.csv"
    assert main(["plan", str(QUICKSTART), "--planner", "quintic", "--out", str(out)]) == 0
    cols = read_columns(out)
    t = cols["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0, abs=1e-12)
    assert np.allclose(np.diff(t), 1e-3)
    start = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    goal = [0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2]
    for j in range(7):
        q, qd, qdd, qddd = (cols[f"{p}{j}"] for p in ("q", "qd", "qdd", "qddd"))
        assert abs(q[0] - start[j]) < 1e-9 and abs(q[-1] - goal[j]) < 1e-9
        for d in (qd, qdd):
            assert abs(d[0]) < 1e-9 and abs(d[-1]) < 1e-9
        # Derivative columns against central differences of the column below (O(dt^2) error).
        for lower, upper, scale in ((q, qd, 1e-5), (qd, qdd, 1e-4), (qdd, qddd, 1e-3)):
            fd = (lower[2:] - lower[:-2]) / (t[2:] - t[:-2])
            assert np.max(np.abs(fd - upper[1:-1])) < scale * max(1.0, np.max(np.abs(upper)))


def test_plan_npz_matches_csv(tmp_path: Path) -> None:
    csv, npz = tmp_path / "r.csv", tmp_path / "r.npz"
    assert main(["plan", str(QUICKSTART), "--planner", "septic", "--rate", "250", "--out", str(csv)]) == 0
    assert main(["plan", str(QUICKSTART), "--planner", "septic", "--rate", "250", "--out", str(npz)]) == 0
    a, b = read_columns(csv), read_columns(npz)
    assert list(a) == list(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def _without_timing(document: dict) -> dict:
    for p in document["planners"].values():
        for key in ("planning_time_ms", "sim_steps_per_s"):
            p["metrics"].pop(key)
    return document


def test_run_twice_gives_identical_json_apart_from_timing(tmp_path: Path) -> None:
    path = write(tmp_path, SCENARIO)
    docs = []
    for k in range(2):
        out = tmp_path / f"r{k}.json"
        assert main(["run", str(path), "--json", str(out), "--quiet"]) == 0
        docs.append(_without_timing(json.loads(out.read_text())))
    assert docs[0] == docs[1]
    assert set(docs[0]["planners"]) == {"quintic", "cubic"}


def test_failed_expectation_exits_1_and_names_it(tmp_path: Path, capsys) -> None:
    text = SCENARIO + '\n[expect]\n"quintic.tracking_rms_rad" = { max = 1e-12 }\n'
    assert main(["run", str(write(tmp_path, text))]) == 1
    out = capsys.readouterr().out
    assert "FAILED expectation quintic.tracking_rms_rad" in out
    assert main(["run", str(write(tmp_path, text)), "--quiet"]) == 1  # quiet: on stderr, nothing else
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.splitlines()) == 1
    assert captured.err.startswith("FAILED expectation quintic.tracking_rms_rad = ")


def test_list_shows_planners_robots_and_scenarios(capsys) -> None:
    assert main(["list", "planners"]) == 0
    kinds = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"cubic", "quintic", "septic", "lspb"} <= kinds
    assert main(["list", "robots"]) == 0
    robots = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"panda", "ur5e", "planar2", "jaco"} <= robots
    assert main(["list", "scenarios", "--dir", str(ROOT / "scenarios")]) == 0
    assert "quickstart.toml" in capsys.readouterr().out


def test_every_shipped_scenario_validates(capsys) -> None:
    paths = [str(p) for p in sorted((ROOT / "scenarios").glob("*.toml"))]
    assert main(["validate", *paths]) == 0, capsys.readouterr().err
    by_file = capsys.readouterr().out
    assert main(["validate", str(ROOT / "scenarios")]) == 0  # the folder: each of its files, as bench's
    assert capsys.readouterr().out == by_file


def test_validate_of_a_folder_lists_each_bad_file_on_one_line_and_exits_2(tmp_path, capsys) -> None:
    """As `bench scenarios/` does: a folder is its *.toml files (sorted), other files are not read."""
    good = (ROOT / "scenarios" / "quickstart.toml").read_text()
    (tmp_path / "a_good.toml").write_text(good)
    (tmp_path / "b_bad.toml").write_text(good.replace("times = [0.0, 2.0]", 'times = [0.0, "2"]'))
    (tmp_path / "c_bad.toml").write_text(good.replace("kp = 400.0", "kp = [400.0, true]"))
    (tmp_path / "notes.txt").write_text("not a scenario")
    (tmp_path / "empty").mkdir()
    assert main(["validate", str(tmp_path), str(tmp_path / "empty")]) == 2
    out, err = capsys.readouterr()
    name = "Quickstart: Panda point to point with cubic, quintic, septic and LSPB"
    assert out.splitlines() == [f"ok  {tmp_path / 'a_good.toml'}: {name} (4 planners)"]
    assert err.splitlines() == [
        f'trajsim: error: {tmp_path / "b_bad.toml"}: task.times[1]: must be a number, got the string "2"',
        f"trajsim: error: {tmp_path / 'c_bad.toml'}: controller.kp[1]: must be a number, got the boolean "
        "true",
        f"trajsim: error: {tmp_path / 'empty'}: no scenario files (*.toml) in this folder",
    ]


@pytest.mark.parametrize("rate", ["inf", "nan", "0", "-5"])
def test_plan_refuses_a_rate_that_is_not_positive_and_finite(tmp_path: Path, capsys, rate: str) -> None:
    argv = ["plan", str(QUICKSTART), "--rate", rate, "--out", str(tmp_path / "o.csv")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--rate" in err, err
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("flag", ["--json", "--rrd", "--out"])
def test_an_output_in_a_missing_directory_is_refused_up_front(tmp_path: Path, capsys, flag: str) -> None:
    path = write(tmp_path, SCENARIO)
    target = tmp_path / "missing" / ("o.csv" if flag == "--out" else "o.rrd")
    verb = "plan" if flag == "--out" else "run"
    assert main([verb, str(path), flag, str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{flag}: directory does not exist" in err, err
    assert list(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize("flag", ["--json", "--rrd", "--out"])
def test_an_output_that_is_a_directory_is_refused_up_front(tmp_path: Path, capsys, flag: str) -> None:
    path = write(tmp_path, SCENARIO)
    target = tmp_path / "existing.csv"
    target.mkdir()
    assert main(["plan" if flag == "--out" else "run", str(path), flag, str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{target}: {flag}: is a directory" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing.csv", "s.toml"]


def _read_entities(path: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {chunk.entity_path for chunk in RrdReader(path).stream().to_chunks()}


def test_interrupted_run_records_the_finished_planners(tmp_path: Path, monkeypatch, capsys) -> None:
    import trajsim.pipeline.run

    real = trajsim.pipeline.run.iter_scenario

    def first_then_interrupt(*args, **kwargs):
        items = real(*args, **kwargs)
        yield next(items)
        raise KeyboardInterrupt

    monkeypatch.setattr(trajsim.pipeline.run, "iter_scenario", first_then_interrupt)
    rrd, out = tmp_path / "r.rrd", tmp_path / "r.json"
    assert main(["run", str(write(tmp_path, SCENARIO)), "--rrd", str(rrd), "--json", str(out)]) == 130
    assert set(json.loads(out.read_text())["planners"]) == {"quintic"}
    entities = _read_entities(rrd)
    assert "/quintic/joints/position/joint1" in entities and not any(e.startswith("/cubic") for e in entities)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.rrd", "s.toml"]
    size = f"{rrd.stat().st_size / 1e6:.1f} MB"
    wrote = rf"wrote {re.escape(str(rrd))} \({size}; recording took \d+\.\d\d s\)"
    assert len(re.findall(wrote, capsys.readouterr().err)) == 1


def test_interrupted_before_any_planner_finished(tmp_path: Path, monkeypatch, capsys) -> None:
    import trajsim.pipeline.run

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(trajsim.pipeline.run, "iter_scenario", interrupt)
    rrd, out = tmp_path / "r.rrd", tmp_path / "r.json"
    assert main(["run", str(write(tmp_path, SCENARIO)), "--rrd", str(rrd), "--json", str(out)]) == 130
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert "writing the 0 finished planner(s)" in captured.err
    assert "no planner finished" in captured.out
    assert json.loads(out.read_text())["planners"] == {}  # the JSON still says what ran: nothing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "s.toml"]  # no recording of nothing


@pytest.mark.parametrize("step", ["add", "close"])
def test_a_failing_recording_costs_the_recording_only(tmp_path: Path, monkeypatch, capsys, step: str) -> None:
    import trajsim.recording.record

    def broken(self, *args) -> None:
        raise OSError("No space left on device")

    monkeypatch.setattr(trajsim.recording.record.Recording, step, broken)
    rrd, out = tmp_path / "r.rrd", tmp_path / "r.json"
    assert main(["run", str(write(tmp_path, SCENARIO)), "--rrd", str(rrd), "--json", str(out)]) == 1
    assert set(json.loads(out.read_text())["planners"]) == {"quintic", "cubic"}  # both still ran
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "error" in line] == [
        f"trajsim: error: {rrd}: recording failed, not written: OSError: No space left on device"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "s.toml"]  # no .rrd, no temporary


CARTESIAN = ROOT / "scenarios" / "cartesian_square.toml"
GOAL_CHANGE = """
[[disturbances]]
kind = "goal_change"
start = 3.0
goal = [0.35, 0.05, 0.55, 0.0, 0.9239556994702722, -0.38249949727600985, 0.0]
planner = "cartesian_dmp"
"""


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda t: t.replace("basis = 50", "basis = 50\nphase_stop = true"), "planners[3].phase_stop",
         "unknown key"),
        (lambda t: t + GOAL_CHANGE, "disturbances[0].kind", "before the simulation: none can take it"),
    ],
    ids=["phase_stop", "goal_change"],
)
def test_cartesian_dmp_refuses_what_offline_ik_cannot_do(tmp_path: Path, capsys, edit, field, message):
    # Its IK runs before the simulation: the DMP never sees the measured pose, so neither phase
    # stopping nor a goal change could act; both are refused, not silently ignored.
    path = write(tmp_path, edit(CARTESIAN.read_text()))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f": {field}: " in err and message in err, err


@pytest.mark.parametrize(
    ("content", "said"),
    [(None, "{path}: file not found"), ("/", "{path}: is not a file (a recording is one .rrd file)"),
     ("", "{path}: is empty, not a Rerun recording"),
     ("t,q0\n0,0\n", "{path}: is not a Rerun recording (a .rrd file starts with the bytes \"RRF\", "
                      "this one with b't,q0')")],
    ids=["missing", "a folder", "empty", "not a recording"],
)  # fmt: skip
def test_view_refuses_what_is_not_a_recording(tmp_path: Path, capsys, content: str | None, said: str) -> None:
    path = tmp_path / "reference.csv"
    if content == "/":
        path.mkdir()
    elif content is not None:
        path.write_text(content)
    assert main(["view", str(path)]) == 2
    assert capsys.readouterr().err.strip() == f"trajsim: error: {said.format(path=path)}"


def test_view_without_a_display_exits_2_naming_web(tmp_path: Path, capsys, monkeypatch) -> None:
    """As `run --spawn` is refused naming `--serve`: asked to open a window where none can open."""
    import trajsim.recording.record as record

    path = tmp_path / "run.rrd"
    path.write_bytes(b"RRF2\x00\x2f\x00\x00")  # a recording's first bytes: the display is what is missing
    monkeypatch.setattr(record.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(record.subprocess, "run", lambda *a, **k: pytest.fail("no viewer may start"))
    assert main(["view", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.splitlines()) == 1, captured
    assert captured.err.startswith(f"trajsim: error: {path}: no display") and "--web" in captured.err


@pytest.mark.parametrize("scenario", [QUICKSTART, CARTESIAN], ids=["joint", "cartesian"])
def test_plan_refuses_a_rate_whose_samples_would_not_fit(tmp_path: Path, capsys, scenario: Path) -> None:
    assert main(["plan", str(scenario), "--rate", "1e9", "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and ": --rate: 1e+09 Hz over " in err and "samples; at most" in err, err
    assert list(tmp_path.iterdir()) == []


def test_list_scenarios_in_a_missing_folder_is_an_error(tmp_path: Path, capsys) -> None:
    assert main(["list", "scenarios", "--dir", str(tmp_path / "nope")]) == 2
    assert "--dir: is not a directory" in capsys.readouterr().err


@settings(max_examples=200, deadline=None)
@given(duration=st.floats(0.01, 50.0), rate=st.sampled_from([1.0, 10.0, 100.0, 250.0, 500.0, 1000.0, 1234.5]))
def test_plan_samples_from_zero_to_the_end_without_a_near_duplicate(duration: float, rate: float) -> None:
    """The grid k / rate, ending exactly at the duration; never two samples closer than the grid's rounding.

    A duration of 2.58 s at 100 Hz printed 260 samples, the last two 1.4e-14 s apart.
    """
    from trajsim.pipeline.plan import sample_reference
    from trajsim.trajectory import PiecewisePolynomial

    move = PiecewisePolynomial([0.0, duration], np.array([[1.0], [0.0]]))
    t = sample_reference(move, rate).t
    gaps = np.diff(t)
    assert t[0] == 0.0 and t[-1] == duration
    assert np.all(gaps > 1e-9 / rate) and np.all(gaps <= 1.0 / rate * (1 + 1e-9))
    np.testing.assert_allclose(t[:-1], np.arange(t.size - 1) / rate, rtol=0, atol=1e-12 * duration)
    assert t.size == math.floor(duration * rate + 1e-9) + 1 + (gaps[-1] < 1.0 / rate * (1 - 1e-9))


def test_plan_of_2_58_s_at_100_hz_has_259_samples() -> None:
    from trajsim.pipeline.plan import sample_reference
    from trajsim.trajectory import PiecewisePolynomial

    move = PiecewisePolynomial([0.0, 2.5800000000000143], np.array([[1.0], [0.0]]))
    assert len(sample_reference(move, 100.0).t) == 259


def test_cartesian_plan_at_any_rate_samples_the_joint_reference_run_simulates(tmp_path: Path) -> None:
    """DESIGN's columns (pose, then the IK's joints); the IK steps at the scenario's time step
    whatever --rate is, so a 20 Hz file is the 1 kHz reference `run` feeds the arm, sampled.

    (The IK used to step at --rate: at 20 Hz its joints were off the 1 kHz path by 7e-3 rad.)
    """
    from trajsim.pipeline.run import run_scenario
    from trajsim.scenario.parse import load_scenario

    files = {}
    for rate in (1000, 20):
        out = tmp_path / f"squad{rate}.csv"
        argv = ["plan", str(CARTESIAN), "--planner", "squad", "--rate", str(rate), "--out", str(out)]
        assert main(argv) == 0
        files[rate] = read_columns(out)
    cols = list(files[20])
    dof = 7
    assert cols[:8] == ["t", "x", "y", "z", "qw", "qx", "qy", "qz"]
    assert cols[8:] == [f"{p}{j}" for p in ("q", "qd", "qdd", "qddd") for j in range(dof)]
    _, result = run_scenario(load_scenario(CARTESIAN), only=["squad"])
    ref = result.planners["squad"].reference  # the joint reference at the log's 1 kHz times
    coarse, fine = files[20], files[1000]
    rows = np.searchsorted(ref.t, coarse["t"] - 1e-9)
    np.testing.assert_allclose(ref.t[rows], coarse["t"], atol=1e-12)
    q = np.column_stack([coarse[f"q{j}"] for j in range(dof)])
    np.testing.assert_allclose(q, ref.q[rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(q, np.column_stack([fine[f"q{j}"] for j in range(dof)])[rows], atol=1e-12)


def test_plan_of_an_online_planner_says_its_goal_changes_are_not_in_the_file(tmp_path: Path, capsys) -> None:
    scenario = ROOT / "scenarios" / "dmp_goal_change.toml"
    for label, noted in (("dmp", True), ("demo", False)):  # the goal change names the dmp
        assert main(["plan", str(scenario), "--planner", label, "--out", str(tmp_path / f"{label}.csv")]) == 0
        err = capsys.readouterr().err
        assert ("goal changes act while it runs" in err) is noted, err


def test_python_dash_m_trajsim_is_the_trajsim_command() -> None:
    """`python -m trajsim` parses and answers like the console script (version, bad-input exit 2)."""
    from trajsim import __version__

    run = [sys.executable, "-m", "trajsim"]
    version = subprocess.run([*run, "--version"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert (version.returncode, version.stdout.strip()) == (0, f"trajsim {__version__}")
    missing = subprocess.run([*run, "validate", "no/such.toml"], capture_output=True, text=True, cwd=ROOT,
                             timeout=120)  # fmt: skip
    assert missing.returncode == 2
    assert len(missing.stderr.strip().splitlines()) == 1 and "no/such.toml" in missing.stderr


@pytest.mark.parametrize(
    ("argv", "absent"),
    [
        (["list", "planners"], ("mujoco", "rerun", "matplotlib", "scipy")),
        # a joint task of polynomials: no model, and no scipy (trajsim.pieces evaluates them)
        (["validate", str(QUICKSTART)], ("mujoco", "rerun", "matplotlib", "scipy")),
    ],
)
def test_light_verbs_import_no_simulator_or_recorder(argv: list[str], absent: tuple[str, ...]) -> None:
    """`list` and `validate` of a joint scenario import what they use, in a fresh interpreter (the
    test process has imported everything already); toppra would bring matplotlib with it, and
    a planning-library preload once brought scipy.interpolate, optimize and signal to both."""
    probe = (
        "import sys\nfrom trajsim.cli import main\ncode = main(sys.argv[1:])\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(absent)!r}))\nsys.exit(code)"
    )
    done = subprocess.run([sys.executable, "-c", probe, *argv], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"


def _header(table: str) -> str:
    return next(line for line in table.splitlines() if line.startswith("planner"))


def test_run_wide_prints_every_column_and_holding_expectations_say_so(tmp_path: Path, capsys) -> None:
    """At 120 columns some are left out and named; `--wide` shows every column with a value, the
    Markdown-only ones too. Expectations that hold say how many (of the planners run)."""
    from _helpers import tiny_scenario

    from trajsim.report import COLUMNS

    expect = ('\n[expect]\n"quintic.tracking_rms_rad" = { max = 1.0 }\n'
              '"quintic.overshoot_rad" = { max = 1.0 }\n"cubic.duration_s" = { min = 0.1 }\n')  # fmt: skip
    path = write(tmp_path, tiny_scenario("wide", extra=expect))
    assert main(["run", str(path)]) == 0
    narrow = capsys.readouterr().out
    assert "  3 expectations hold" in narrow.splitlines()
    assert "not shown at 120 columns" in narrow and "overshoot rad" not in _header(narrow)
    assert main(["run", str(path), "--wide", "--planner", "quintic"]) == 0
    wide = capsys.readouterr().out
    assert "  2 expectations hold" in wide.splitlines() and "not shown" not in wide
    assert main(["run", str(path), "--planner", "cubic"]) == 0
    assert "  1 expectation holds" in capsys.readouterr().out.splitlines()  # not "1 expectation hold"
    headers = _header(wide)
    shown = [c.header for c in COLUMNS if c.header in headers]
    assert {"overshoot rad", "energy J", "plan ms", "isj ref", "settle final s", "steps/s"} <= set(shown)
    assert len(headers) > 120
    assert "ee rms m" not in headers  # a joint task: no value, no column, even when wide


def _run_json(tmp_path: Path, name: str = "cmp") -> Path:
    from _helpers import tiny_scenario

    out = tmp_path / f"{name}.json"
    path = write(tmp_path, tiny_scenario(name), f"{name}.toml")
    assert main(["run", str(path), "--json", str(out), "--quiet"]) == 0
    return out


def test_compare_two_runs_reports_each_change_and_the_baseline_gates_verdict(tmp_path: Path, capsys) -> None:
    """Identical results pass; a planted regression is one line of `bench --baseline`'s own
    message, exit 1; a tolerance lets it through; an improvement reads better."""
    from trajsim.bench.gates import baseline_failures, parse_tolerances

    a = _run_json(tmp_path)
    assert main(["compare", str(a), str(a)]) == 0
    same = capsys.readouterr().out
    assert "cmp: quintic" in same and "cmp: cubic" in same and same.rstrip().endswith(": passed")
    doc = json.loads(a.read_text())
    was = doc["planners"]["quintic"]["metrics"]["tracking_rms_rad"]
    doc["planners"]["quintic"]["metrics"]["tracking_rms_rad"] = 3 * was  # worse
    doc["planners"]["cubic"]["metrics"]["peak_jerk_sim_rad_s3"] *= 0.5  # better
    b = tmp_path / "b.json"
    b.write_text(json.dumps(doc))
    md = tmp_path / "changes.md"
    assert main(["compare", str(a), str(b), "--markdown", str(md)]) == 1
    out = capsys.readouterr().out
    expected = baseline_failures(json.loads(a.read_text()), {"cmp": doc}, parse_tolerances([]))
    assert len(expected) == 1 and f"  {expected[0]}" in out.splitlines()
    row = next(line for line in out.splitlines() if line.strip().startswith("tracking_rms_rad"))
    assert row.split()[-3:] == ["+200%", "worse,", "regressed"] and f"{2 * was:+.3g}" in row
    jerk = next(line for line in out.splitlines() if "peak_jerk_sim_rad_s3" in line and "better" in line)
    assert "-50%" in jerk
    text = md.read_text()
    assert "### cmp: quintic" in text and "| `tracking_rms_rad` |" in text
    assert text.count("**worse, regressed**") == 1  # the regression; the better jerk is not bold
    assert f"- {expected[0]}" in text and "FAILED, 1 regression(s)" in text
    assert main(["compare", str(a), str(b), "--tolerance", "tracking_rms_rad=2.5"]) == 0
    capsys.readouterr()


def test_compare_reads_bench_folders_and_refuses_what_is_not_a_result(tmp_path: Path, capsys) -> None:
    a = _run_json(tmp_path)
    doc = json.loads(a.read_text())
    for folder in ("old", "new"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "results.json").write_text(json.dumps({"scenarios": {"cmp": doc}}))
    assert main(["compare", str(tmp_path / "old"), str(tmp_path / "new")]) == 0
    assert "cmp: quintic" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "old"), str(a)]) == 0  # a folder against a run's JSON
    capsys.readouterr()
    other = dict(doc, scenario="another")
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert main(["compare", str(a), str(tmp_path / "other.json")]) == 1  # nothing in common: no pass
    assert "share no scenario" in capsys.readouterr().out
    (tmp_path / "junk.json").write_text("{not json")
    for bad in (tmp_path / "junk.json", tmp_path / "missing.json", tmp_path):
        assert main(["compare", str(a), str(bad)]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and err.startswith("trajsim: error: ") and "results" in err
    assert main(["compare", str(a), str(a), "--tolerance", "ringing_hz=1"]) == 2  # not gated: no direction
    assert "--tolerance" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "said"),
    [(["run", "scenarios/quickstart.toml", "--planer", "quintic"],
      "trajsim run: error: unrecognized arguments: --planer quintic; did you mean --planner? "
      "(see `trajsim run --help`)"),
     (["run"], "trajsim run: error: the following arguments are required: scenario "
               "(see `trajsim run --help`)"),
     (["sweep", "--jobs", "x"], "trajsim sweep: error: argument --jobs: invalid int value: 'x' "
                                "(see `trajsim sweep --help`)"),
     (["modes", "panda", "--pose", "1,2"], "trajsim modes: error: --pose: must be 7 numbers (one per joint "
                                           "of panda), got 2")],
    ids=["misspelt flag", "missing argument", "bad value", "a command's flag"],
)  # fmt: skip
def test_a_bad_command_line_is_one_line_naming_the_command(capsys, argv: list[str], said: str) -> None:
    """argparse's own errors print the top-level usage block and, for a subcommand's unknown flag,
    no command at all: here they are one line naming the command, with the flag that was meant."""
    with pytest.raises(SystemExit) as stop:
        assert main(argv) == 2  # the modes case returns; the argparse ones exit
        raise SystemExit(2)
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines() == [said]


def test_list_planners_says_what_a_cli_user_can_do_not_which_python_function_to_call(capsys) -> None:
    """bspline's line ended "see bspline_fit": a function of its module, nothing a CLI user has.
    No summary may name a callable of its factory's module other than a planner kind or option."""
    import importlib

    from trajsim.planners import registry

    assert main(["list", "planners"]) == 0
    listed = capsys.readouterr().out
    kinds = set(registry.known())
    for spec in registry.specs():
        module = importlib.import_module(spec.factory.__module__)
        words = set(re.findall(r"[A-Za-z_]\w*", spec.summary)) - kinds - set(spec.options)
        assert not [w for w in words if callable(getattr(module, w, None))], (spec.kind, spec.summary)
        assert spec.summary in listed
    bspline = next(line for line in listed.splitlines() if line.startswith("bspline "))
    assert "control_points or smoothing set how near" in bspline


HELPED = list(build_parser().commands)


@pytest.mark.parametrize("command", HELPED)
def test_every_argument_has_help_that_states_its_default(command: str) -> None:
    """`trajsim COMMAND --help` says what each argument is and, for one with a default (a value,
    not off), what that default is: `bench --help` once showed neither for `--out` (bench-out)."""
    parser = build_parser().commands[command]
    unhelped = [a.dest for a in parser._actions if not isinstance(a, argparse._HelpAction) and not a.help]
    assert unhelped == []
    off = (None, False, [], argparse.SUPPRESS)
    silent = [a.dest for a in parser._actions if a.default not in off and "default" not in a.help]
    assert silent == []
    if command == "bench":
        assert "(default: bench-out)" in " ".join(parser.format_help().split())


def test_a_cartesian_plan_exports_csv_only_as_docs_scenarios_says(tmp_path: Path, capsys) -> None:
    out = tmp_path / "square.json"
    argv = ["plan", str(ROOT / "scenarios" / "cartesian_square.toml"), "--format", "joint-trajectory"]
    assert main([*argv, "--out", str(out)]) == 2
    said = capsys.readouterr().err.strip()
    assert said.endswith("--format: a Cartesian task exports as csv only") and not out.exists()
    docs = " ".join((ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8").split())
    assert "(`--format: a Cartesian task exports as csv only`)" in docs
