"""`trajsim bench`: results.json and summary.md, figures, gates, bad input, crashes, Ctrl-C.

Tiny scenarios (the 2-link arm, 0.15 s moves) keep each bench run to a few seconds;
figures are off except in one test.
"""

from __future__ import annotations

import copy
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from _helpers import tiny_scenario

from trajsim.bench.suite import bench_one, run_bench
from trajsim.cli import main

METRIC_KEYS = {
    "duration_s", "planning_time_ms", "tracking_rms_rad", "tracking_max_rad", "ee_position_rms_m",
    "ee_orientation_rms_rad", "peak_jerk_ref_rad_s3", "peak_jerk_sim_rad_s3", "isj_ref", "ldlj_ref",
    "sim_steps_per_s", "violations",
}  # fmt: skip
TIMING = ("planning_time_ms", "sim_steps_per_s", "wall_time_s")


def write_suite(folder: Path, *, failing: bool = True) -> Path:
    """Three scenarios: `alpha` passes, `beta` fails an expectation (unless not `failing`), `gamma` passes."""
    folder.mkdir(parents=True, exist_ok=True)
    never = '"cubic.tracking_rms_rad" = { max = 1e-15 }'
    for stem, goal, expect in (
        ("alpha", 0.3, ""),
        ("beta", 0.4, never if failing else ""),
        ("gamma", 0.2, ""),
    ):
        text = tiny_scenario(f"tiny {stem}", goal, extra=f"[expect]\n{expect}\n")
        (folder / f"{stem}.toml").write_text(text)
    return folder


def bench(args: list[str], capsys) -> tuple[int, str, dict[str, Any], str]:
    """Exit code, stderr, results.json and summary.md of `trajsim bench ARGS`."""
    out = Path(args[args.index("--out") + 1])
    code = main(["bench", *args])
    err = capsys.readouterr().err
    return code, err, json.loads((out / "results.json").read_text()), (out / "summary.md").read_text()


def without_timing(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: without_timing(v) for k, v in node.items() if k not in TIMING}
    if isinstance(node, list):
        return [without_timing(v) for v in node]
    return node


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> dict[str, Any]:
    """One bench of the three-scenario suite, shared by the tests that only read it."""
    tmp = tmp_path_factory.mktemp("bench")
    suite = write_suite(tmp / "suite")
    out = tmp / "out"
    code = main(["bench", str(suite), "--out", str(out), "--no-figures", "--jobs", "2"])
    return {
        "tmp": tmp,
        "suite": suite,
        "out": out,
        "code": code,
        "results": json.loads((out / "results.json").read_text()),
        "summary": (out / "summary.md").read_text(),
    }


def test_results_json_has_design_keys_one_entry_per_scenario(first_run) -> None:
    assert first_run["code"] == 1  # beta's expectation cannot hold
    results = first_run["results"]
    assert set(results["scenarios"]) == {"alpha", "beta", "gamma"}
    assert results["unfinished"] == []
    for stem, entry in results["scenarios"].items():
        assert entry["scenario"] == f"tiny {stem}"
        assert entry["robot"] == "planar2"
        assert isinstance(entry["trajsim_version"], str)
        assert set(entry["planners"]) == {"quintic", "cubic"}
        for planner in entry["planners"].values():
            assert planner["status"] == "ok" and planner["error"] is None
            assert set(planner["metrics"]) >= METRIC_KEYS
            for which in ("reference", "simulation"):
                for kind in ("position", "velocity", "acceleration", "jerk", "torque"):
                    fields = planner["metrics"]["violations"][which][kind]
                    assert set(fields) >= {"samples", "time_s", "worst_excess", "worst_ratio"}
    failed = results["scenarios"]["beta"]["failed_expectations"]
    assert len(failed) == 1 and failed[0].startswith("cubic.tracking_rms_rad")
    assert results["failures"] == [f"beta: {failed[0]}"]


def test_summary_puts_failed_expectations_first_and_bolds_the_best(first_run) -> None:
    summary = first_run["summary"]
    headings = re.findall(r"^## (.+)$", summary, flags=re.M)
    assert headings[0] == "Failed"
    assert headings[1:] == ["tiny beta", "tiny alpha", "tiny gamma"]
    assert summary.index("FAILED cubic.tracking_rms_rad") < summary.index("## tiny alpha")
    # The best value per column is bold: recompute the best tracking RMS from results.json.
    results = first_run["results"]["scenarios"]["alpha"]["planners"]
    best = min(results, key=lambda label: results[label]["metrics"]["tracking_rms_rad"])
    section = summary[summary.index("## tiny alpha") : summary.index("## tiny gamma")]
    header = next(line for line in section.splitlines() if line.startswith("| planner"))
    column = [c.strip() for c in header.split("|")].index("rms rad")
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")] for r in section.splitlines()
            if r.startswith("| ") and not r.startswith("| planner")}  # fmt: skip
    assert rows[best][column].startswith("**")
    other = next(label for label in rows if label != best)
    assert not rows[other][column].startswith("**")


def test_two_runs_are_identical_apart_from_timing(first_run, capsys) -> None:
    out = first_run["tmp"] / "again"
    code, _, again, _ = bench(
        [str(first_run["suite"]), "--out", str(out), "--no-figures", "--jobs", "1"], capsys
    )
    assert code == first_run["code"]
    first = without_timing(first_run["results"])
    second = without_timing(again)
    first.pop("jobs"), second.pop("jobs")
    assert second == first
    # And the timing fields really are there (the comparison above did not drop everything).
    assert again["scenarios"]["alpha"]["planners"]["cubic"]["metrics"]["planning_time_ms"] > 0


def test_planted_regression_fails_naming_it_and_equal_baseline_passes(first_run, capsys) -> None:
    tmp = first_run["tmp"]
    suite = write_suite(tmp / "passing", failing=False)
    base_out = tmp / "base"
    code, _, base, _ = bench([str(suite / "alpha.toml"), "--out", str(base_out), "--no-figures"], capsys)
    assert code == 0
    code, err, _, _ = bench(
        [str(suite / "alpha.toml"), "--out", str(tmp / "same"), "--no-figures",
         "--baseline", str(base_out / "results.json")],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    planted = copy.deepcopy(base)
    metrics = planted["scenarios"]["alpha"]["planners"]["quintic"]["metrics"]
    was = metrics["tracking_rms_rad"]
    metrics["tracking_rms_rad"] = was / 2  # a better number than this code achieves
    (tmp / "planted.json").write_text(json.dumps(planted))
    code, err, results, summary = bench(
        [str(suite / "alpha.toml"), "--out", str(tmp / "regressed"), "--no-figures",
         "--baseline", str(tmp / "planted.json")],
        capsys,
    )  # fmt: skip
    assert code == 1
    line = next(x for x in err.splitlines() if x.startswith("FAILED"))
    assert "tiny alpha" in line and "quintic" in line and "tracking_rms_rad" in line
    numbers = [float(x) for x in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", line)]
    assert any(abs(n - was) <= 1e-5 * was for n in numbers), line  # today's value
    bound = was / 2 * 1.1  # the baseline plus the default 10 % tolerance
    assert any(abs(n - bound) <= 1e-5 * bound for n in numbers), line
    assert "tracking_rms_rad" in summary and len(results["failures"]) == 1


def test_the_gate_says_what_it_compared_and_fails_when_it_compared_nothing(first_run, capsys) -> None:
    tmp = first_run["tmp"]
    suite = write_suite(tmp / "coverage", failing=False)
    only_alpha = tmp / "only_alpha.json"
    base = copy.deepcopy(first_run["results"])
    base["scenarios"] = {"alpha": base["scenarios"]["alpha"]}
    only_alpha.write_text(json.dumps(base))
    code, err, results, summary = bench(
        [str(suite), "--out", str(tmp / "partly"), "--no-figures", "--baseline", str(only_alpha)], capsys
    )
    assert code == 0, err
    said = (
        f"Gated against {only_alpha}: 1 scenario(s) compared; not in it, so not gated: tiny beta, tiny gamma."
    )
    assert said in err.splitlines()
    assert said.replace(str(only_alpha), f"`{only_alpha}`") in summary
    assert results["baseline"] == {
        "file": str(only_alpha),
        "compared": ["tiny alpha"],
        "not_in_baseline": ["tiny beta", "tiny gamma"],
    }
    # A baseline of other scenarios (renamed ones, an empty document) gates nothing: that fails.
    for name, document in (
        ("empty", {}),
        ("renamed", {"scenarios": {"x": {**base["scenarios"]["alpha"], "scenario": "tiny alphabet"}}}),
    ):
        path = tmp / f"{name}.json"
        path.write_text(json.dumps(document))
        code, err, results, _ = bench(
            [str(suite / "alpha.toml"), "--out", str(tmp / name), "--no-figures", "--baseline", str(path)],
            capsys,
        )
        assert code == 1, (name, err)
        assert results["failures"] == [
            f"{path}: --baseline holds none of this run's scenarios (matched by name)"
        ]


def test_a_misspelled_tolerance_metric_is_bad_input(first_run, capsys) -> None:
    out = first_run["tmp"] / "typo"
    code = main(
        [
            "bench",
            str(first_run["suite"] / "alpha.toml"),
            "--out",
            str(out),
            "--tolerance",
            "trackng_rms_rad=1",
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith(
        "trajsim bench: error: --tolerance: 'trackng_rms_rad' is not a gated metric; known: "
    )
    assert "tracking_rms_rad" in err and len(err.splitlines()) == 1 and not out.exists()


def test_a_scenario_that_fails_to_load_does_not_stop_the_others(first_run, capsys) -> None:
    tmp = first_run["tmp"]
    suite = write_suite(tmp / "with_bad", failing=False)
    bad = suite / "broken.toml"
    bad.write_text(
        tiny_scenario("broken").replace("times = [0.0, 0.15]", "times = 3")
    )
    code, err, results, summary = bench([str(suite), "--out", str(tmp / "bad_out"), "--no-figures"], capsys)
    assert code == 2
    entry = results["scenarios"]["broken"]
    assert str(bad) in entry["error"] and "task.times" in entry["error"]
    for stem in ("alpha", "beta", "gamma"):
        assert results["scenarios"][stem]["planners"]["quintic"]["status"] == "ok"
    assert sum(str(bad) in line for line in err.splitlines()) == 1
    assert "## broken — bad input" in summary


def crash_on_beta(
    path: str, out_dir: str, figures: bool, keys: dict[str, str], recordings: bool
) -> dict[str, Any]:
    """A bench worker whose process dies on `beta` (as a segfaulting extension would)."""
    if Path(path).stem == "beta":
        os._exit(3)
    return bench_one(path, out_dir, figures, keys, recordings)


def test_a_crashed_worker_loses_only_its_scenario(first_run, capsys) -> None:
    tmp = first_run["tmp"]
    suite = write_suite(tmp / "crashing", failing=False)
    out = tmp / "crash_out"
    code = run_bench([str(suite)], out_dir=str(out), jobs=2, figures=False, worker=crash_on_beta)
    err = capsys.readouterr().err
    results = json.loads((out / "results.json").read_text())
    assert code == 1
    assert set(results["scenarios"]) == {"alpha", "gamma"}
    assert results["unfinished"] == ["beta"]
    assert "beta: did not finish: the worker process crashed (exit code 3)" in results["failures"]
    assert "FAILED beta: did not finish" in err
    summary = (out / "summary.md").read_text()
    assert "## Did not finish\n\n- beta" in summary


def test_ctrl_c_keeps_finished_scenarios_and_names_the_rest(tmp_path: Path) -> None:
    suite = write_suite(tmp_path / "suite", failing=False)
    long = tiny_scenario("tiny slow").replace("settle = 0.02", "settle = 60.0")
    (suite / "zeta.toml").write_text(long)  # sorted last, runs a minute: still running at Ctrl-C
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "trajsim.cli", "bench", str(suite), "--out", str(out), "--no-figures",
         "--jobs", "1"],
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines = []
    while not any(line.startswith("[3/4]") for line in lines):
        line = proc.stderr.readline()
        assert line, "bench ended before three scenarios finished:\n" + "".join(lines)
        lines.append(line)
    time.sleep(0.5)  # zeta is now in its worker
    proc.send_signal(signal.SIGINT)
    err = "".join(lines) + proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    results = json.loads((out / "results.json").read_text())
    assert set(results["scenarios"]) == {"alpha", "beta", "gamma"}
    assert results["unfinished"] == ["zeta"]
    assert "interrupted: did not finish zeta" in err
    assert "Traceback" not in err
    assert "## Did not finish\n\n- zeta" in (out / "summary.md").read_text()


def _can_render() -> bool:
    """Whether MuJoCo's offscreen renderer works here (MUJOCO_GL=egl on a machine with EGL).

    Probed in a child process: without GL, GLFW aborts the process instead of raising.
    """
    probe = "import mujoco as m; m.Renderer(m.MjModel.from_xml_string('<mujoco/>'), 8, 8).render()"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=60).returncode == 0


def test_figures_are_written_and_linked(tmp_path: Path, capsys) -> None:
    suite = write_suite(tmp_path / "suite", failing=False)
    out = tmp_path / "out"
    code, _, results, summary = bench([str(suite / "alpha.toml"), "--out", str(out), "--jobs", "1"], capsys)
    assert code == 0
    figures = results["scenarios"]["alpha"]["figures"]
    expected = {"alpha/metrics.png", "alpha/quintic_joints.png", "alpha/cubic_joints.png"}
    assert expected <= set(figures)
    # Frames need an offscreen GL context: where MuJoCo can render, each planner must get a strip.
    frames = {f for f in figures if f.endswith("_frames.png")}
    assert frames == ({"alpha/quintic_frames.png", "alpha/cubic_frames.png"} if _can_render() else set())
    for fig in figures:
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({fig})" in summary


def test_frames_refuse_glfw_without_a_display(monkeypatch) -> None:
    """GLFW without a display would abort the worker; the strip is skipped, the plots still come."""
    import mujoco

    from trajsim.bench import figures as bench_figures
    class FakeGlfwContext:
        pass

    FakeGlfwContext.__module__ = "mujoco.glfw"
    monkeypatch.setattr(mujoco, "GLContext", FakeGlfwContext)
    monkeypatch.delenv("DISPLAY", raising=False)
    assert bench_figures.frame_strip(Path("unused.png"), None, None) is False


@pytest.mark.parametrize(
    ("content", "why"),
    [
        ("{", "Expecting property name"),
        ("[]", "not a JSON object"),
        ('{"scenarios": 3}', "not the layout trajsim bench writes"),
    ],
    ids=["not JSON", "not an object", "wrong layout"],
)
def test_a_malformed_baseline_is_refused_before_any_scenario_runs(first_run, capsys, content, why) -> None:
    baseline = first_run["tmp"] / "bad_baseline.json"
    baseline.write_text(content)
    out = first_run["tmp"] / "never"
    assert main(["bench", str(first_run["suite"]), "--out", str(out), "--baseline", str(baseline)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and why in err, err
    assert "--baseline is not a readable results.json" in err
    assert not out.exists()


def test_rrd_writes_each_scenarios_recording_and_links_it(first_run, capsys) -> None:
    from _helpers import verify_rrd
    from rerun.chunk import RrdReader

    tmp = first_run["tmp"]
    suite = write_suite(tmp / "recorded", failing=False)
    out = tmp / "recorded_out"
    code, _, results, summary = bench([str(suite), "--out", str(out), "--no-figures", "--rrd"], capsys)
    assert code == 0
    for stem in ("alpha", "beta", "gamma"):
        entry = results["scenarios"][stem]
        assert entry["recording"] == f"{stem}/{stem}.rrd"
        path = out / entry["recording"]
        verify_rrd(path)
        chunks = list(RrdReader(path).stream().to_chunks())
        # Each planner's joint positions (an entity per joint), every simulated sample (0.17 s at 2 ms).
        steps: dict[str, int] = {}
        for c in chunks:
            if "/joints/position/" in c.entity_path and not c.is_static:
                steps[c.entity_path] = steps.get(c.entity_path, 0) + c.num_rows
        assert steps == {f"/{p}/joints/position/joint{j}": 86 for p in ("quintic", "cubic") for j in (1, 2)}
        assert f"- recording: [{stem}/{stem}.rrd]({stem}/{stem}.rrd)" in summary
        assert sorted(p.name for p in (out / stem).iterdir()) == [f"{stem}.rrd"]  # no temporary left
    # Without --rrd nothing is recorded.
    assert "recording" not in first_run["results"]["scenarios"]["alpha"]
    assert not (first_run["out"] / "alpha").exists()


def fail_recording(
    path: str, out_dir: str, figures: bool, keys: dict[str, str], recordings: bool
) -> dict[str, Any]:
    """A bench worker whose recordings fail on their first planner (as on a full disk)."""
    from trajsim.recording import record as recording
    def full_disk(self, result) -> None:
        raise OSError(28, "No space left on device")

    recording.Recording.add = full_disk
    return bench_one(path, out_dir, figures, keys, recordings)


def test_a_failed_recording_costs_the_recording_only_and_fails_the_bench(first_run, capsys) -> None:
    tmp = first_run["tmp"]
    suite = write_suite(tmp / "full_disk", failing=False)
    out = tmp / "full_disk_out"
    code = run_bench([str(suite / "alpha.toml")], out_dir=str(out), jobs=1, figures=False,
                     recordings=True, worker=fail_recording)  # fmt: skip
    err = capsys.readouterr().err
    results = json.loads((out / "results.json").read_text())
    entry = results["scenarios"]["alpha"]
    assert code == 1
    assert entry["planners"]["quintic"]["status"] == "ok"  # the run's results are kept
    assert "recording" not in entry
    assert entry["recording_error"] == "alpha/alpha.rrd: OSError: [Errno 28] No space left on device"
    assert results["failures"] == [f"alpha: recording failed: {entry['recording_error']}"]
    assert "[1/1] alpha: 2 ok, recording failed" in err
    assert "FAILED alpha: recording failed" in err
    assert list((out / "alpha").iterdir()) == []  # neither the file nor its temporary
    assert "- recording failed: alpha/alpha.rrd: OSError" in (out / "summary.md").read_text()
