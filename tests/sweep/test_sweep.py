"""`trajsim sweep`: trial k's inputs are fixed by (seed, k); every executor gives the same
statistics; a killed sweep resumes to the uninterrupted result; the database, CSV export,
replay and TOML writer hold what they promise; bad input is one line and exit 2."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import socket
import sqlite3
import statistics as pystats
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim import __version__
from trajsim.cli import main
from trajsim.robot_spec import find_robot
from trajsim.scenario.parse import load_scenario
from trajsim.scenario.sweep_table import parse_sweep, trial_document
from trajsim.sweep.db import BASE_COLUMNS, METRIC_COLUMNS, SweepDB, flatten
from trajsim.sweep.stats import TIMING_COLUMNS, statistics, stats_json
from trajsim.sweep.trials import run_sweep, run_trial, sweep_source
from trajsim.toml_write import dumps

TRIALS = 16
PLANNERS = ("via_cubic", "via_quintic")

# planar2, 0.3 s with a via point and 0.05 s settle: a trial is a few tens of ms.
SCENARIO = """
name = "tiny sweep"
seed = 3

[robot]
model = "planar2"

[sim]
timestep = 0.001
settle = 0.05

[task]
space = "joint"
waypoints = [[0.0, 0.0], [0.5, 0.5], [1.0, -0.5]]
times = [0.0, 0.15, 0.3]

[[planners]]
kind = "via_cubic"

[[planners]]
kind = "via_quintic"

[sweep]
trials = 16
margin = 0.2
start = "uniform"
goal = "uniform"
via_sigma = 0.1
payload = { body = "link2", mass = [0.1, 0.5] }
push = { body = "link2", force = [1.0, 5.0], start = [0.05, 0.2], duration = [0.02, 0.05] }
"""


def _write(folder: Path, text: str = SCENARIO, name: str = "tiny.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _rows(db_path: Path) -> list[dict]:
    db = SweepDB(db_path)
    try:
        return list(db.rows())
    finally:
        db.close()


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> tuple[Path, Path]:
    """The reference sweep: in-process, one trial after another."""
    folder = tmp_path_factory.mktemp("serial")
    scenario = _write(folder)
    db_path = run_sweep(str(scenario), str(folder / "out"), trials=TRIALS, jobs=1)
    return scenario, db_path


@pytest.fixture(scope="module")
def pool(serial, tmp_path_factory) -> Path:
    """The same sweep on a local pool of two spawned processes."""
    return run_sweep(str(serial[0]), str(tmp_path_factory.mktemp("pool") / "out"), trials=TRIALS, jobs=2)


def _same_rows(a: Path, b: Path) -> None:
    """Every row equal, timing columns aside (they measure the machine, not the trial)."""
    strip = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in _rows(a)]
    assert strip == [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in _rows(b)]


def _limits() -> tuple[np.ndarray, np.ndarray]:
    spec = find_robot("planar2")
    return spec.limits.position_lower, spec.limits.position_upper


# --- trial inputs ---------------------------------------------------------------------------


def test_trial_inputs_do_not_depend_on_order() -> None:
    doc = tomllib.loads(SCENARIO)
    plan = parse_sweep("tiny.toml", doc["sweep"])
    lower, upper = _limits()
    forward = [trial_document(doc, plan, lower, upper, 3, k) for k in range(8)]
    backward = [trial_document(doc, plan, lower, upper, 3, k) for k in reversed(range(8))][::-1]
    interleaved = [trial_document(doc, plan, lower, upper, 3, k) for k in (5, 0, 7, 2, 1, 6, 3, 4)]
    assert forward == backward
    assert sorted(interleaved, key=lambda d: d[0]["name"]) == sorted(forward, key=lambda d: d[0]["name"])
    assert len({json.dumps(inputs) for _, inputs in forward}) == 8  # every trial draws anew


def test_worker_processes_draw_the_same_inputs(serial, pool) -> None:
    scenario, db_path = serial
    doc = tomllib.loads(SCENARIO)
    plan = parse_sweep(str(scenario), doc["sweep"])
    lower, upper = _limits()
    for db in (db_path, pool):
        for row in _rows(db):
            _, inputs = trial_document(doc, plan, lower, upper, 3, row["trial"])
            assert json.loads(row["inputs"]) == inputs


@settings(max_examples=60, deadline=None)
@given(
    dof=st.integers(1, 7),
    data=st.data(),
    margin=st.floats(0.0, 0.49),
    seed=st.integers(0, 2**32 - 1),
    trial=st.integers(0, 10_000),
)
def test_inputs_stay_inside_limits_and_ranges(dof, data, margin, seed, trial) -> None:
    lower = np.array(data.draw(st.lists(st.floats(-3.0, 0.0), min_size=dof, max_size=dof)))
    width = np.array(data.draw(st.lists(st.floats(0.1, 6.0), min_size=dof, max_size=dof)))
    upper = lower + width
    mass = sorted(data.draw(st.lists(st.floats(0.0, 5.0), min_size=2, max_size=2)))
    force = sorted(data.draw(st.lists(st.floats(0.0, 50.0), min_size=2, max_size=2)))
    table = {
        "margin": margin,
        "start": "uniform",
        "goal": "uniform",
        "via_sigma": 0.5,
        "payload": {"body": "b", "mass": mass},
        "push": {"body": "b", "force": force, "start": [0.1, 0.9], "duration": 0.05},
    }
    plan = parse_sweep("x.toml", table)
    mid = (lower + upper) / 2
    doc = {"robot": {"model": "m"}, "task": {"waypoints": [mid.tolist()] * 4}}
    out, inputs = trial_document(doc, plan, lower, upper, seed, trial)
    pad = margin * width
    wp = np.array(out["task"]["waypoints"])
    assert np.all(wp >= lower + pad - 1e-12) and np.all(wp <= upper - pad + 1e-12)
    assert wp[0].tolist() == inputs["start"] and wp[-1].tolist() == inputs["goal"]
    assert mass[0] <= inputs["payload_kg"] <= mass[1]
    push = inputs["push"]
    assert force[0] - 1e-9 <= math.hypot(*push["force_n"]) <= force[1] + 1e-9
    assert 0.1 <= push["start_s"] <= 0.9 and push["duration_s"] == 0.05
    assert doc["task"]["waypoints"] == [mid.tolist()] * 4  # the scenario document is not modified


def test_fixed_ends_and_seeds() -> None:
    doc = tomllib.loads(SCENARIO)
    lower, upper = _limits()
    plan = parse_sweep("tiny.toml", doc["sweep"] | {"start": "fixed", "via_sigma": 0.0})
    out, inputs = trial_document(doc, plan, lower, upper, 3, 0)
    assert out["task"]["waypoints"][:2] == doc["task"]["waypoints"][:2]
    assert "start" not in inputs and "via" not in inputs
    plan = parse_sweep("tiny.toml", doc["sweep"])
    a = trial_document(doc, plan, lower, upper, 3, 0)[1]
    assert trial_document(doc, plan, lower, upper, 3, 0)[1] == a
    assert trial_document(doc, plan, lower, upper, 4, 0)[1] != a
    assert trial_document(doc, plan, lower, upper, 3, 1)[1] != a


# --- executors, kill and resume -----------------------------------------------------------


def test_serial_sweep_is_a_real_result(serial) -> None:
    stats = json.loads(stats_json(serial[1]))
    assert sorted(stats) == sorted(PLANNERS)
    for entry in stats.values():
        assert entry["trials"] == TRIALS and entry["ok"] + entry["diverged"] > 0
        assert entry["metrics"]["tracking_rms_rad"]["worst"] > 0
        assert not set(TIMING_COLUMNS) & set(entry["metrics"])


def test_pool_matches_serial(serial, pool) -> None:
    assert stats_json(pool) == stats_json(serial[1])
    _same_rows(pool, serial[1])


def test_local_ray_matches_serial(serial, tmp_path) -> None:
    ray = pytest.importorskip("ray")
    scenario, db_path = serial
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        out = run_sweep(str(scenario), str(tmp_path / "ray"), trials=TRIALS, ray_address="local")
    finally:
        ray.shutdown()
    assert stats_json(out) == stats_json(db_path)
    _same_rows(out, db_path)


def _done_trials(db_path: Path) -> int:
    try:
        conn = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True, timeout=1.0)
    except sqlite3.OperationalError:
        return 0
    try:
        return conn.execute("SELECT COUNT(DISTINCT trial) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet, or locked by the writer
        return 0
    finally:
        conn.close()


def test_killed_sweep_resumes_to_the_uninterrupted_result(serial, tmp_path) -> None:
    scenario, db_path = serial
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "trajsim.cli", "sweep", str(scenario), "--trials", str(TRIALS)]
    cmd += ["--jobs", "1", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while _done_trials(out / "results.db") < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    rows = _rows(out / "results.db")
    done = {r["trial"] for r in rows}
    assert 3 <= len(done) < TRIALS, "the sweep must be killed half-way"
    for k in done:  # a finished trial has every planner or none
        assert sorted(r["planner"] for r in rows if r["trial"] == k) == sorted(PLANNERS)
    seen: list[int] = []
    run_sweep(
        str(scenario), str(out), trials=TRIALS, jobs=2, resume=True, on_trial=lambda d, n: seen.append(d)
    )
    assert seen[0] == len(done) + 1 and seen[-1] == TRIALS  # only the rest was run
    assert stats_json(out / "results.db") == stats_json(db_path)


def test_an_infeasible_planner_fails_alone(tmp_path) -> None:
    r"""LSPB with a fixed blend acceleration $a$ reaches $h$ in $T$ only if $a \ge 4|h|/T^2$."""
    text = SCENARIO.replace("[0.5, 0.5], ", "").replace("0.15, ", "").replace('"via_cubic"', '"quintic"')
    text = text.replace('kind = "via_quintic"', 'kind = "lspb"\nacceleration = 40.0')
    scenario = _write(tmp_path, text)
    doc = tomllib.loads(text)
    plan = parse_sweep(str(scenario), doc["sweep"])
    lower, upper = _limits()
    outcomes = set()
    source = sweep_source(load_scenario(scenario))
    for k in range(6):
        rows = {r["planner"]: r for r in run_trial(source, 3, k)}
        inputs = trial_document(doc, plan, lower, upper, 3, k)[1]
        needed = 4 * np.abs(np.subtract(inputs["goal"], inputs["start"])) / 0.3**2
        feasible = bool(np.all(needed <= 40.0))
        assert (rows["lspb"]["status"] != "failed") == feasible
        assert rows["quintic"]["status"] != "failed" and rows["quintic"]["metrics"]["tracking_rms_rad"] > 0
        if not feasible:
            assert "acceleration" in rows["lspb"]["error"] and rows["lspb"]["metrics"] is None
        outcomes.add(feasible)
    assert outcomes == {True, False}  # both cases were exercised


def test_a_trial_goes_in_whole_or_not_at_all(tmp_path) -> None:
    db = SweepDB(tmp_path / "results.db")
    good = {"trial": 4, "seed": 1, "planner": "a", "kind": "cubic", "status": "ok", "error": None}
    good |= {"inputs": {}, "metrics": {"tracking_rms_rad": 0.5}}
    bad = good | {"planner": "b", "status": None}  # NOT NULL violated by the second row
    with pytest.raises(sqlite3.IntegrityError):
        db.add_trial([good, bad])
    assert list(db.rows()) == [] and db.done_trials() == set()
    db.add_trial([good, good | {"planner": "b"}])
    assert db.done_trials() == {4} and len(list(db.rows())) == 2
    db.close()


# --- database, export, replay ------------------------------------------------------------


def test_database_schema(serial) -> None:
    scenario, db_path = serial
    conn = sqlite3.connect(db_path)
    columns = [r[1] for r in conn.execute("PRAGMA table_info(trials)")]
    keys = conn.execute("SELECT trial, planner FROM trials").fetchall()
    config = dict(conn.execute("SELECT key, value FROM config"))
    conn.close()
    assert set(columns) == {*BASE_COLUMNS, *METRIC_COLUMNS}
    assert "viol_simulation_torque_samples" in columns and "tracking_rms_rad" in columns
    assert sorted(keys) == sorted((k, p) for k in range(TRIALS) for p in PLANNERS)
    assert config["trajsim_version"] == __version__
    assert config["scenario_text"] == scenario.read_text(encoding="utf-8")
    assert config["seed"] == "3" and config["trials"] == str(TRIALS)


def test_a_database_from_before_a_metric_was_added_keeps_its_trials(tmp_path: Path) -> None:
    path = tmp_path / "results.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE trials (trial INTEGER NOT NULL, seed INTEGER NOT NULL, planner TEXT NOT NULL, "
                 "kind TEXT NOT NULL, status TEXT NOT NULL, error TEXT, inputs TEXT NOT NULL, "
                 "tracking_rms_rad REAL, PRIMARY KEY (trial, planner))")  # fmt: skip
    conn.execute("INSERT INTO trials VALUES (0, 9, 'p', 'quintic', 'ok', NULL, '{}', 1e-4)")
    conn.commit()
    conn.close()
    db = SweepDB(path)
    metrics = {"tracking_rms_rad": 2e-4, "residual_vibration_rad": 3e-5}
    db.add_trial([{"trial": 1, "seed": 9, "planner": "p", "kind": "quintic", "status": "ok", "error": None,
                   "inputs": {}, "metrics": metrics}])  # fmt: skip
    rows = list(db.rows())
    db.close()
    assert [(r["trial"], r["tracking_rms_rad"], r["residual_vibration_rad"]) for r in rows] == [
        (0, 1e-4, None), (1, 2e-4, 3e-5)]  # fmt: skip


def test_export_csv_equals_database(serial, tmp_path, capsys) -> None:
    scenario, db_path = serial
    out = db_path.parent
    args = ["sweep", str(scenario), "--out", str(out), "--trials", str(TRIALS), "--resume"]
    assert main([*args, "--export", "csv"]) == 0
    assert (out / "stats.json").exists() and (out / "tracking_rms_rad.png").exists()
    with (out / "results.csv").open(newline="", encoding="utf-8") as fh:
        written = list(csv.DictReader(fh))
    rows = _rows(db_path)
    assert len(written) == len(rows) == TRIALS * len(PLANNERS)
    for w, r in zip(written, rows, strict=True):
        assert w == {k: "" if v is None else str(v) for k, v in r.items()}
    for w in written:  # floats survive the text round trip exactly
        assert float(w["tracking_rms_rad"]) == next(
            r["tracking_rms_rad"]
            for r in rows
            if (r["trial"], r["planner"]) == (int(w["trial"]), w["planner"])
        )


def test_replay_reproduces_the_worst_trial(serial, capsys) -> None:
    scenario, db_path = serial
    out = db_path.parent
    stats = statistics(_rows(db_path))
    k = stats["via_cubic"]["metrics"]["tracking_rms_rad"]["worst_trial"]
    assert main(["sweep", str(scenario), "--out", str(out), "--replay", str(k)]) == 0
    replayed = out / f"trial_{k}.toml"
    assert load_scenario(replayed).name.endswith(f"(trial {k})")
    assert main(["run", str(replayed), "--json", str(out / "replay.json"), "--quiet"]) == 0
    result = json.loads((out / "replay.json").read_text(encoding="utf-8"))["planners"]
    rows = [r for r in _rows(db_path) if r["trial"] == k]
    assert sorted(result) == sorted(r["planner"] for r in rows)
    for r in rows:
        got = flatten(result[r["planner"]]["metrics"])
        for key in METRIC_COLUMNS:
            if key not in TIMING_COLUMNS:
                assert got[key] == r[key], (r["planner"], key)


def test_replay_finds_a_robot_file_relative_to_the_scenario(tmp_path, monkeypatch, capsys) -> None:
    shutil.copytree(ROOT / "trajsim" / "robots" / "planar2", tmp_path / "scen" / "arm")
    text = SCENARIO.replace('model = "planar2"', 'model = "arm/planar2.xml"')
    _write(tmp_path / "scen", text)
    monkeypatch.chdir(tmp_path)  # a relative scenario path, as typed on the command line
    assert main(["sweep", "scen/tiny.toml", "--trials", "1", "--jobs", "1", "--out", "out"]) == 0
    monkeypatch.chdir(tmp_path / "out")  # replay and run from elsewhere
    assert main(["sweep", "x.toml", "--out", ".", "--replay", "0"]) == 0
    assert main(["run", "trial_0.toml", "--json", "replay.json", "--quiet"]) == 0
    result = json.loads(Path("replay.json").read_text(encoding="utf-8"))["planners"]
    rows = _rows(Path("results.db"))
    for r in rows:
        assert flatten(result[r["planner"]]["metrics"])["tracking_rms_rad"] == r["tracking_rms_rad"]


# --- statistics ------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30), st.integers(0, 3))
def test_statistics_against_the_standard_library(values, failed) -> None:
    rows = [
        {"trial": k, "seed": 9, "planner": "p", "status": "ok"} | dict.fromkeys(METRIC_COLUMNS)
        for k in range(len(values) + failed)
    ]
    for row, v in zip(rows, values, strict=False):
        row["tracking_rms_rad"], row["ldlj_ref"] = v, v
    for row in rows[len(values) :]:
        row["status"] = "failed"
    entry = statistics(rows)["p"]
    assert (entry["trials"], entry["ok"], entry["failed"]) == (len(rows), len(values), failed)
    m = entry["metrics"]["tracking_rms_rad"]
    assert m["mean"] == pytest.approx(pystats.fmean(values), rel=1e-12, abs=1e-6)
    assert m["median"] == pytest.approx(pystats.median(values), rel=1e-12, abs=1e-9)
    p95 = pystats.quantiles(values, n=100, method="inclusive")[94] if len(values) > 1 else values[0]
    assert m["p95"] == pytest.approx(p95, rel=1e-9, abs=1e-6)
    assert m["worst"] == max(values) and values[m["worst_trial"]] == max(values)
    assert entry["metrics"]["ldlj_ref"]["worst"] == min(values)  # higher LDLJ is smoother
    assert m["worst_seed"] == 9 and set(entry["metrics"]) == {"tracking_rms_rad", "ldlj_ref"}


# --- TOML writer -----------------------------------------------------------------------------

_keys = st.text(min_size=0, max_size=8)
_scalars = (
    st.text(max_size=12)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.integers(-(2**63), 2**63 - 1)
    | st.booleans()
)
_values = st.recursive(_scalars, lambda inner: st.lists(inner, max_size=4), max_leaves=8)
_tables = st.recursive(
    st.dictionaries(_keys, _values, max_size=4),
    lambda inner: st.dictionaries(
        _keys, _values | inner | st.lists(inner, min_size=1, max_size=3), max_size=4
    ),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(_tables)
def test_toml_round_trip(doc) -> None:
    assert tomllib.loads(dumps(doc)) == doc


def test_toml_refuses_what_toml_cannot_hold() -> None:
    with pytest.raises(ValueError, match="finite"):
        dumps({"x": float("nan")})
    with pytest.raises(ValueError, match="cannot write"):
        dumps({"x": None})


# --- bad input -------------------------------------------------------------------------------

BAD_SWEEPS = {
    "unknown key": ("margin = 0.2", "margin = 0.2\ncolour = 3", "sweep.colour"),
    "negative margin": ("margin = 0.2", "margin = -0.1", "sweep.margin"),
    "margin as a boolean": ("margin = 0.2", "margin = false", "sweep.margin"),
    "payload without mass": ("mass = [0.1, 0.5] }", "kg = [0.1, 0.5] }", "sweep.payload"),
    "payload as a number": (
        'payload = { body = "link2", mass = [0.1, 0.5] }',
        "payload = 2.0",
        "sweep.payload",
    ),
    "negative payload mass": ("mass = [0.1, 0.5]", "mass = [-0.1, 0.5]", "sweep.payload.mass"),
    "push range reversed": ("force = [1.0, 5.0]", "force = [5.0, 1.0]", "sweep.push.force"),
    "unknown start": ('start = "uniform"', 'start = "random"', "sweep.start"),
}


@pytest.mark.parametrize("case", BAD_SWEEPS, ids=list(BAD_SWEEPS))
def test_malformed_sweep_table_is_one_line_and_exit_2(case, tmp_path, capsys) -> None:
    old, new, field = BAD_SWEEPS[case]
    assert old in SCENARIO
    scenario = _write(tmp_path, SCENARIO.replace(old, new))
    assert main(["sweep", str(scenario), "--trials", "2", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{field}:" in err
    assert not (tmp_path / "out" / "results.db").exists()


def test_scenario_that_cannot_plan_is_refused_before_any_trial(tmp_path, capsys) -> None:
    scenario = _write(tmp_path, SCENARIO.replace('kind = "via_cubic"', 'kind = "cubic"'))
    assert main(["sweep", str(scenario), "--trials", "2", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "planners[0]" in err


def test_a_cartesian_scenario_is_refused_not_swept_as_joint_angles(tmp_path, capsys) -> None:
    """Its waypoints are poses; drawn as joint angles every trial was nonsense (and failed)."""
    scenario = ROOT / "scenarios" / "cartesian_square.toml"
    out = tmp_path / "out"
    assert main(["sweep", str(scenario), "--trials", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"trajsim: error: {scenario}: task.space: trajsim sweep draws joint-space waypoints; "
        "a Cartesian task cannot be swept"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (SCENARIO + '[[disturbances]]\nkind = "payload"\nbody = "nope"\nmass = 1\n', "disturbances[0].body"),
        (SCENARIO.replace('payload = { body = "link2"', 'payload = { body = "nope"'), "sweep.payload.body"),
        (SCENARIO.replace('push = { body = "link2"', 'push = { body = "nope"'), "sweep.push.body"),
    ],
)
def test_a_body_the_robot_lacks_is_refused_before_any_trial(text, field, tmp_path, capsys) -> None:
    assert main(["sweep", str(_write(tmp_path, text)), "--trials", "2", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{field}: 'nope' is not a body" in err
    assert not (tmp_path / "out" / "results.db").exists()


def test_resume_and_out_are_checked(tmp_path, capsys) -> None:
    scenario = _write(tmp_path)
    out = str(tmp_path / "out")
    assert main(["sweep", str(scenario), "--trials", "1", "--jobs", "1", "--out", out]) == 0
    capsys.readouterr()
    assert main(["sweep", str(scenario), "--trials", "1", "--out", out]) == 2
    assert "--out" in capsys.readouterr().err  # an existing results.db without --resume
    other = _write(tmp_path, SCENARIO.replace("settle = 0.05", "settle = 0.06"), "other.toml")
    assert main(["sweep", str(other), "--trials", "1", "--out", out, "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--resume" in err
    assert main(["sweep", str(scenario), "--trials", "1", "--jobs", "2", "--ray", "local", "--out", out]) == 2
    assert "--ray" in capsys.readouterr().err
    assert len(_rows(Path(out) / "results.db")) == len(PLANNERS)  # nothing was added or lost


def test_an_unreachable_ray_address_is_refused_quickly(tmp_path, capsys) -> None:
    pytest.importorskip("ray")
    with socket.socket() as probe:  # a port nothing listens on: bound, then released
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = tmp_path / "out"
    assert main(["sweep", str(_write(tmp_path)), "--trials", "1", "--ray", f"127.0.0.1:{port}",
                 "--out", str(out)]) == 2  # fmt: skip
    # Our message, so the check ran before ray.init (which retries such an address for minutes).
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and f"--ray 127.0.0.1:{port}: no Ray head answers there" in err
    assert not (out / "results.db").exists()  # refused before the sweep's database was created


def test_out_that_is_a_file_and_replay_without_a_sweep_are_one_line_errors(tmp_path, capsys) -> None:
    scenario = _write(tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    assert main(["sweep", str(scenario), "--trials", "1", "--out", str(a_file)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and f"{a_file}: --out: cannot be created" in err
    empty = tmp_path / "empty"
    for out in (empty, tmp_path / "missing"):
        empty.mkdir(exist_ok=True)
        assert main(["sweep", str(scenario), "--replay", "0", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.splitlines() == [err] and "--replay: no sweep there to replay" in err
    assert list(empty.iterdir()) == [] and not (tmp_path / "missing").exists()  # nothing created


def test_a_negative_seed_is_a_one_line_error(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["sweep", str(_write(tmp_path)), "--trials", "1", "--seed", "-1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and "--seed: must be a whole number >= 0, got -1" in err
    assert not out.exists()


def test_a_results_db_that_is_not_a_database_is_a_one_line_error(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.db").write_text("not sqlite")
    scenario = _write(tmp_path)
    for argv in (["--trials", "1", "--resume"], ["--replay", "0"]):
        assert main(["sweep", str(scenario), *argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.splitlines() == [err] and "results.db: --out: is not a sweep database" in err, err
    assert (out / "results.db").read_text() == "not sqlite"  # left as it was


def test_ctrl_c_to_the_main_process_alone_stops_the_workers_and_exits_130(tmp_path) -> None:
    """A SIGINT that reaches only the parent (as `kill -INT` or `timeout -s INT` sends it):
    the pool's workers ignore SIGINT, so the parent must stop them. With concurrent.futures it
    hung in the executor's shutdown, its workers still running."""
    scenario = _write(tmp_path, SCENARIO.replace("trials = 16", "trials = 400"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "trajsim.cli", "sweep", str(scenario), "--jobs", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while _done_trials(out / "results.db") < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)  # to this process only, not its process group
        err = proc.communicate(timeout=30)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "continue with --resume" in err and "Traceback" not in err
    assert 4 <= _done_trials(out / "results.db") < 400


def crash_on_trial_2(call: tuple) -> list:
    """A sweep task whose worker process dies on trial 2 (as a segfaulting extension would)."""
    if call[2] == 2:
        os._exit(3)
    return run_trial(*call)


def test_a_crashed_trial_is_recorded_failed_and_the_others_run(tmp_path) -> None:
    from trajsim.sweep.trials import _local

    scenario = _write(tmp_path)
    rows: list[list[dict]] = []
    source = sweep_source(load_scenario(scenario))
    calls = [(source, 3, k) for k in range(4)]
    _local(
        2, calls, [("via_cubic", "via_cubic"), ("via_quintic", "via_quintic")], rows.append, crash_on_trial_2
    )
    by_trial = {r[0]["trial"]: r for r in rows}
    assert sorted(by_trial) == [0, 1, 2, 3]
    assert [(r["planner"], r["status"]) for r in by_trial[2]] == [
        ("via_cubic", "failed"),
        ("via_quintic", "failed"),
    ]
    assert by_trial[2][0]["error"] == "the worker process crashed (exit code 3)"
    assert all(r["status"] == "ok" for k in (0, 1, 3) for r in by_trial[k])


# --- the command line: help, a finished sweep's folder, the summary, what was written --------


def test_every_sweep_flag_says_what_it_does_and_out_its_default() -> None:
    from trajsim.cli import build_parser

    sweep = build_parser()._subparsers._group_actions[0].choices["sweep"]
    for action in sweep._actions:
        assert action.help, action.option_strings or action.dest
    helps = {a.dest: a.help for a in sweep._actions}
    assert "default: sweep-out" in helps["out"] and "'local'" in helps["ray"]
    assert "without running it again" in helps["export"]


def test_export_of_a_finished_sweep_runs_nothing_and_needs_no_scenario(serial, tmp_path, capsys) -> None:
    _, db_path = serial
    out = tmp_path / "finished"
    shutil.copytree(db_path.parent, out, ignore=shutil.ignore_patterns("*.csv", "*.toml", "*.json"))
    before = (out / "results.db").read_bytes()
    assert main(["sweep", "--out", str(out), "--export", "csv"]) == 0
    assert (out / "results.db").read_bytes() == before  # not a trial run again, not a row rewritten
    with (out / "results.csv").open(newline="", encoding="utf-8") as fh:
        assert len(list(csv.DictReader(fh))) == TRIALS * len(PLANNERS)
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"wrote results.csv in {out}{os.sep}"
    # the scenario given again is accepted; another one is refused, naming the sweep there
    other = _write(tmp_path, SCENARIO.replace("seed = 3", "seed = 4"), "other.toml")
    assert main(["sweep", str(other), "--out", str(out), "--export", "csv"]) == 2
    assert "holds a sweep of another scenario" in capsys.readouterr().err


def test_replay_needs_no_scenario_and_a_run_without_one_is_one_line(serial, tmp_path, capsys) -> None:
    scenario, db_path = serial
    assert main(["sweep", "--out", str(db_path.parent), "--replay", "1"]) == 0
    replayed = load_scenario(db_path.parent / "trial_1.toml")
    assert replayed.name == f"{load_scenario(scenario).name} (trial 1)"
    capsys.readouterr()
    assert main(["sweep", "--out", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and "SCENARIO: a scenario file is needed" in err


def test_summary_fits_the_terminal_and_escapes_labels(serial, monkeypatch, capsys) -> None:
    from trajsim.sweep.db import METRIC_NAMES
    from trajsim.sweep.stats import SUMMARY_METRICS, summary_table

    db_path = serial[1]
    monkeypatch.setenv("COLUMNS", "80")  # what shutil.get_terminal_size reads first
    assert main(["sweep", "--out", str(db_path.parent), "--export", "csv"]) == 0
    table = capsys.readouterr().out.rstrip("\n").splitlines()
    assert max(len(line) for line in table) <= 80
    stats = statistics(_rows(db_path))
    for planner in PLANNERS:  # every planner's status counts and every shown metric's numbers
        assert any(line.split()[:4] == [planner, str(TRIALS), "0", "0"] for line in table)
        m = stats[planner]["metrics"]["tracking_rms_rad"]
        cells = [f"{m[k]:.3g}" for k in ("median", "p95", "worst")] + [str(m["worst_trial"])]
        assert any(line.split() == [planner, *cells] for line in table)
    # named as [expect] and --tolerance name them, not by their database columns
    assert [line for line in table if line in set(map(METRIC_NAMES.get, SUMMARY_METRICS))] == [
        METRIC_NAMES[k] for k in SUMMARY_METRICS]
    assert "violations.reference.torque.samples" in table and "viol_reference_torque_samples" not in table
    # a long label with a newline and a terminal escape: one line per row, cut, nothing emitted raw
    label = "a planner\nwith \x1b[31ma very long label " + "x" * 80
    long = summary_table({label: stats["via_cubic"]}, width=60)
    assert max(len(line) for line in long.splitlines()) <= 60
    assert "\x1b" not in long and len(long.splitlines()) == 3 + 1 + len(SUMMARY_METRICS) * 2


def test_the_last_line_names_every_file_the_sweep_wrote(tmp_path, capsys) -> None:
    scenario, out = _write(tmp_path), tmp_path / "out"
    argv = ["sweep", str(scenario), "--trials", "2", "--jobs", "1", "--out", str(out), "--export", "csv"]
    assert main(argv) == 0
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("wrote ") and last.endswith(f" in {out}{os.sep}")
    named = last.removeprefix("wrote ").removesuffix(f" in {out}{os.sep}").split(", ")
    assert sorted(named) == sorted(p.name for p in out.iterdir())
    assert {"results.db", "stats.json", "results.csv", "tracking_rms_rad.png"} <= set(named)


def pid_of_trial(call: tuple) -> list:
    """A sweep task that says which process ran it."""
    return [{"trial": call[2], "pid": os.getpid()}]


def test_the_first_trial_runs_here_while_the_workers_start(tmp_path) -> None:
    from trajsim.sweep.trials import _local

    rows: list[list[dict]] = []
    calls = [(None, 3, k) for k in range(4)]
    _local(2, calls, [], rows.append, pid_of_trial)
    by_trial = {r[0]["trial"]: r[0]["pid"] for r in rows}
    assert sorted(by_trial) == [0, 1, 2, 3] and rows[0][0]["trial"] == 0
    assert by_trial[0] == os.getpid()  # reported before any worker could answer
    assert os.getpid() not in (by_trial[1], by_trial[2])  # the workers' first tasks, sent as they start


SWEEPS = [p for p in sorted((ROOT / "scenarios").glob("*.toml")) if "sweep" in tomllib.loads(p.read_text())]


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_a_sweep_summary_shows_what_its_scenario_asks_about_by_its_dotted_name(path: Path) -> None:
    """Every metric the scenario's [expect] names is a row of the summary, named as [expect]
    names it; sweep_point_to_point, about velocity violations, shows them."""
    from trajsim.sweep.stats import expected_metrics, summary_table

    text = path.read_text()
    stub = {"septic": {"ok": 1, "diverged": 0, "failed": 0, "metrics": {}}}
    rows = summary_table(stub, width=120, metrics=expected_metrics(text)).splitlines()
    asked = {k.split(".", 1)[1] for k in tomllib.loads(text).get("expect", {})}
    assert asked <= set(rows), sorted(asked - set(rows))
    assert "torque_saturated_s" in rows and not any(row.startswith("viol_") for row in rows)
    if path.stem == "sweep_point_to_point":
        assert "violations.reference.velocity.samples" in rows


def test_the_summary_leads_with_the_expected_then_the_described_metrics() -> None:
    from trajsim.sweep.stats import expected_metrics

    text = ('description = "rings (`ringing_hz`) and saturates, torque_saturated_s; not max_rad"\n'
            '[expect]\n"septic.violations.simulation.jerk.worst_ratio" = { max = 1 }\n'
            '"quintic.settling_time_s" = { max = 1 }\n')  # fmt: skip
    assert expected_metrics(text) == ("viol_simulation_jerk_worst_ratio", "settling_time_s", "ringing_hz",
                                      "torque_saturated_s")  # fmt: skip
