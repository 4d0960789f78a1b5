"""`trajsim bench`: the scenario suite, headless and in parallel, as a regression gate.

Each scenario runs in its own worker process and writes its own plots (and,
with `recordings`, its Rerun recording `<key>/<key>.rrd`); the parent gathers
`results.json` and `summary.md` as scenarios finish, so an interrupted or
crashed run keeps every finished scenario on disk.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trajsim import __version__
from trajsim.bench.gates import baseline_coverage, baseline_failures, parse_tolerances
from trajsim.bench.pool import Worker, run_tasks, set_headless_gl
from trajsim.errors import ExitCode, ScenarioError, TrajsimError, one_line
from trajsim.report import clean, write_json
from trajsim.results import Status
from trajsim.scenario.files import find_scenarios

if TYPE_CHECKING:  # for hints only: the workers import these where they use them
    from trajsim.results import ScenarioResult
    from trajsim.scenario.parse import Scenario
    from trajsim.sim.robot import Robot


def bench_one(
    path: str,
    out_dir: str,
    figures: bool,
    keys: dict[str, str],
    recordings: bool | str = False,
    live_url: str | None = None,
) -> dict[str, Any]:
    """Run one scenario in a worker: its JSON entry, Markdown table, figure and recording paths.

    `keys` maps each path to its key in results.json, which names its folder of
    figures and its recording (`<key>/<key>.rrd`, with `recordings`; `recordings="viewer"`
    also screenshots and checks every tab of it in the web viewer, `<key>/viewer/`).
    `live_url`: also stream the recording to the Rerun viewer there (`--connect`,
    `--serve`, `--spawn`), as its own recording, each planner as it finishes.
    """
    from trajsim.pipeline.run import run_scenario
    from trajsim.report import format_markdown, to_json
    from trajsim.scenario.parse import load_scenario

    start = time.perf_counter()
    key = keys.get(path, Path(path).stem)
    recorded: dict[str, str] = {}
    try:
        scenario = load_scenario(path)
        if recordings or live_url:
            robot, result, recorded = _run_recorded(
                scenario, Path(out_dir), key, recordings == "viewer", live_url, file=bool(recordings)
            )
        else:
            robot, result = run_scenario(scenario)
    except TrajsimError as exc:
        return {"path": path, "error": str(exc), "wall_time_s": time.perf_counter() - start}
    entry = to_json(result)
    entry["markdown"] = format_markdown(result)
    entry["figures"] = []
    entry.update(recorded)
    if figures:
        from trajsim.bench.figures import scenario_figures

        entry["figures"] = scenario_figures(Path(out_dir), key, robot, result)
    entry["wall_time_s"] = time.perf_counter() - start
    return entry


def _run_recorded(
    scenario: Scenario,
    out: Path,
    key: str,
    viewer: bool = False,
    live_url: str | None = None,
    file: bool = True,
) -> tuple[Robot, ScenarioResult, dict[str, Any]]:
    """Run `scenario`, logging each planner to `out/<key>/<key>.rrd` (with `file`) and/or to the
    viewer at `live_url` as it finishes (as `trajsim run --rrd` / `--connect`).

    A recording that fails costs the recording only (`GuardedRecording`): no file, and the
    entry's `recording_error` says why (the bench then fails on it); else `recording` holds
    the file's path relative to `out`. Each scenario is its own Rerun application
    (`trajsim-<key>`), so that a viewer showing several keeps each one's layout.
    """
    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.pipeline.run import run_scenario
    from trajsim.recording.record import GuardedRecording
    from trajsim.report import format_markdown

    robot = load_scenario_robot(scenario)
    relative = f"{key}/{key}.rrd"
    if file:
        (out / key).mkdir(parents=True, exist_ok=True)
    labels = [p.name for p in scenario.planners]
    live = None
    if live_url is not None:
        import rerun as rr

        live = rr.GrpcSink(live_url)
    with GuardedRecording.open(
        out / relative if file else None, scenario_name=scenario.name, robot=robot,
        scenario_text=scenario.text, labels=labels, live=live, application_id=_application_id(key),
    ) as recording:  # fmt: skip
        _, result = run_scenario(scenario, on_result=lambda _, r: recording.add(r), robot=robot)
        if result.planners:
            recording.close(format_markdown(result))
    where = relative if file else f"{live_url} ({key})"
    if recording.error is not None:
        return robot, result, {"recording_error": f"{where}: {recording.error}"}
    if not file or not recording.written or recording.recording is None:
        return robot, result, {}
    if not viewer:
        return robot, result, {"recording": relative}
    drawn = sum(1 for r in result.planners.values() if r.log is not None and r.log.steps > 0)
    screens = _viewer_screens(out, key, recording.recording.tabs, drawn)
    return robot, result, {"recording": relative, **screens}


def _application_id(key: str) -> str:
    """`trajsim-<key>` in the characters Rerun takes in an application id (letters, digits, `-_`)."""
    return "trajsim-" + "".join(c if c.isascii() and (c.isalnum() or c in "-_") else "_" for c in key)


def _viewer_screens(out: Path, key: str, tabs: list, planners: int) -> dict[str, Any]:
    """Every tab of `out/<key>/<key>.rrd` in the web viewer, screenshotted into `out/<key>/viewer/`
    and checked (`trajsim.recording.viewer`): the paths, relative to `out`, and what failed.

    Without Chromium or Playwright, `viewer_skipped` says so; a viewer that does not come up
    is a problem of the recording's, as a pane that draws nothing is.
    """
    from trajsim.recording.viewer import browser_missing, screenshot_tabs

    missing = browser_missing()
    if missing is not None:
        return {"viewer_skipped": missing}
    try:
        shots = screenshot_tabs(out / key / f"{key}.rrd", out / key / "viewer", tabs, planners)
    except (TimeoutError, RuntimeError) as exc:
        return {"viewer_problems": [f"viewer: {exc}"]}
    problems = [f"{s.tab.name}: {p}" for s in shots for p in s.problems]
    return {"viewer_screens": [str(s.path.relative_to(out)) for s in shots], "viewer_problems": problems}


def preflight(path: Path) -> str | None:
    """The error `trajsim validate` would report for a scenario, or None; run in the parent.

    Loading, the robot checks and planning are cheap next to simulating, so a malformed
    file is reported at once, in the words `validate` uses, and costs no worker process.
    """
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.parse import load_scenario

    try:
        validate(load_scenario(path))
    except TrajsimError as exc:
        return str(exc)
    return None


def scenario_keys(files: Sequence[Path]) -> dict[str, str]:
    """Each file's key in results.json and its figure folder: the stem, or the path when stems clash."""
    stems = [f.stem for f in files]
    safe = lambda text: "".join(c if c.isalnum() or c in "-_." else "_" for c in text)  # noqa: E731
    return {str(f): f.stem if stems.count(f.stem) == 1 else safe(str(f)) for f in files}


class Progress:
    """A progress bar on a terminal, one plain line per scenario elsewhere (CI logs)."""

    def __init__(self, total: int) -> None:
        self.total, self.done, self.tty = total, 0, sys.stderr.isatty()

    def update(self, name: str, status: str) -> None:
        self.done += 1
        if self.tty:
            filled = int(30 * self.done / max(self.total, 1))
            bar = "#" * filled + "." * (30 - filled)
            print(f"\r[{bar}] {self.done}/{self.total} {name}: {status}".ljust(100), end="", file=sys.stderr)
            if self.done == self.total:
                print(file=sys.stderr)
        else:
            print(f"[{self.done}/{self.total}] {name}: {status}", file=sys.stderr, flush=True)


def _status(entry: dict[str, Any]) -> str:
    if "error" in entry:
        return "bad input"
    statuses = [p["status"] for p in entry["planners"].values()]
    summary = ", ".join(f"{statuses.count(s)} {s}" for s in Status if s in statuses)
    if entry["failed_expectations"]:
        summary += f", {len(entry['failed_expectations'])} expectation(s) failed"
    if "recording_error" in entry:
        summary += ", recording failed"
    return f"{summary} in {entry['wall_time_s']:.1f} s"


def write_outputs(
    out: Path,
    entries: dict[str, dict[str, Any]],
    unfinished: list[str],
    failures: list[str],
    jobs: int,
    wall_s: float,
    baseline: dict[str, Any] | None = None,
) -> None:
    """results.json and summary.md from what has finished so far.

    `baseline`: the file gated against and what it covered (`file`, `compared`,
    `not_in_baseline`), once the gates have run.
    """
    scenarios = {k: {f: v for f, v in e.items() if f != "markdown"} for k, e in sorted(entries.items())}
    document = {
        "trajsim_version": __version__,
        "jobs": jobs,
        "wall_time_s": wall_s,
        "scenarios": scenarios,
        "unfinished": unfinished,
        "failures": failures,
    }
    if baseline is not None:
        document["baseline"] = baseline
    write_json(out / "results.json", document)
    lines = [
        "# trajsim bench",
        "",
        f"{len(entries)} scenario(s) in {wall_s:.1f} s with {jobs} job(s); trajsim {__version__}.",
        "",
    ]
    if baseline is not None:
        lines += [_baseline_line(baseline), ""]
    if failures:
        lines += ["## Failed", "", *(f"- {f}" for f in failures), ""]
    if unfinished:
        lines += ["## Did not finish", "", *(f"- {u}" for u in unfinished), ""]
    ordered = sorted(entries.items(), key=lambda kv: (not _entry_failed(kv[1]), kv[0]))
    for name, e in ordered:
        if "error" in e:
            lines += [f"## {name} — bad input", "", f"`{e['error']}`", ""]
            continue
        lines += [f"## {e['scenario']}", "", f"`{e['path']}` · robot `{e['robot']}`", ""]
        lines += [f"- FAILED {f}" for f in e["failed_expectations"]]
        lines += ["", e["markdown"], ""]
        for p in e["planners"].values():
            if p["error"]:
                lines.append(f"- {p['status']}: {p['error']}")
        if "recording" in e:
            lines.append(f"- recording: [{e['recording']}]({e['recording']}) (`trajsim view` it)")
        if "recording_error" in e:
            lines.append(f"- recording failed: {e['recording_error']}")
        lines += [f"- viewer: {p}" for p in e.get("viewer_problems", [])]
        if "viewer_skipped" in e:
            lines.append(f"- viewer not checked: {e['viewer_skipped']}")
        for shot in e.get("viewer_screens", []):
            lines.append(f"![viewer {Path(shot).stem}]({shot})")
        for fig in e.get("figures", []):
            lines.append(f"![{Path(fig).stem}]({fig})")
        lines.append("")
    (out / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def _baseline_line(baseline: dict[str, Any]) -> str:
    """What the gate compared: the baseline file, how many scenarios, which were new to it."""
    line = f"Gated against `{baseline['file']}`: {len(baseline['compared'])} scenario(s) compared"
    if baseline["not_in_baseline"]:
        line += f"; not in it, so not gated: {', '.join(baseline['not_in_baseline'])}"
    return line + "."


def _entry_failed(entry: dict[str, Any]) -> bool:
    return "error" in entry or bool(entry.get("failed_expectations"))


def _scenario_files(paths: Sequence[str]) -> list[Path]:
    """The scenario files `paths` name (files, or folders of them); each must exist."""
    files = find_scenarios(paths)
    if not files:
        raise TrajsimError(f"no scenario files found in {', '.join(paths)}")
    for f in files:
        if not f.is_file():
            raise TrajsimError(f"{f}: file not found")
    return files


def _tolerances(specs: Sequence[str]) -> dict[str, float]:
    """`--tolerance` parsed, a bad one refused naming the flag (and only it)."""
    try:
        return parse_tolerances(specs)
    except ValueError as exc:
        raise ScenarioError("trajsim bench", "--tolerance", str(exc)) from None


def _read_baseline(baseline: str, tolerances: dict[str, float]) -> dict[str, Any]:
    """The `--baseline` results.json, refused up front when unreadable or not bench's layout."""
    try:
        base = json.loads(Path(baseline).read_text(encoding="utf-8"))
        if not isinstance(base, dict):
            raise ValueError("not a JSON object")
        baseline_failures(base, {}, tolerances)  # a malformed document fails here, not at the end
    except (OSError, ValueError) as exc:  # unreadable, or not JSON
        raise TrajsimError(f"{baseline}: --baseline is not a readable results.json ({exc})") from None
    except (KeyError, TypeError, AttributeError) as exc:  # JSON, but not what `trajsim bench` writes
        why = f"not the layout trajsim bench writes: {type(exc).__name__} {exc}"
        raise TrajsimError(f"{baseline}: --baseline is not a readable results.json ({why})") from None
    return base


def _failures(entries: dict[str, dict[str, Any]], crashed: dict[str, str]) -> list[str]:
    """One line per thing that failed: bad input, expectations, recordings, viewer, crashes."""
    failures = []
    for name, e in sorted(entries.items()):
        if "error" in e:
            failures.append(f"{name}: {e['error']}")
        else:
            failures += [f"{name}: {f}" for f in e["failed_expectations"]]
            if "recording_error" in e:
                failures.append(f"{name}: recording failed: {e['recording_error']}")
            failures += [f"{name}: viewer: {p}" for p in e.get("viewer_problems", [])]
    return failures + [f"{name}: did not finish: {why}" for name, why in sorted(crashed.items())]


def _gate(
    base: dict[str, Any], baseline: str, entries: dict[str, dict[str, Any]], tolerances: dict[str, float]
) -> tuple[list[str], dict[str, Any]]:
    """(failures, coverage) of this run gated against the baseline document `base`."""
    measured = {k: clean(v) for k, v in entries.items() if "error" not in v}
    failures = baseline_failures(base, measured, tolerances)
    compared, new = baseline_coverage(base, measured)
    coverage = {"file": baseline, "compared": compared, "not_in_baseline": new}
    if measured and not compared:  # a gate that compared nothing must not pass
        failures.append(f"{baseline}: --baseline holds none of this run's scenarios (matched by name)")
    print(_baseline_line(coverage).replace("`", ""), file=sys.stderr)
    return failures, coverage


def _open_live(mode: str | None, url: str | None, out: Path):
    """The viewer every worker streams to (None without `mode`); one that cannot be had is bad input."""
    if mode is None:
        return None
    from trajsim.recording.live import open_live

    try:
        viewer = open_live(mode, url, workers=True, title=f"trajsim bench {out}")
    except ValueError as exc:
        raise ScenarioError("trajsim bench", f"--{mode}", str(exc)) from None
    print(viewer.announce("bench"), file=sys.stderr, flush=True)
    return viewer


def run_bench(
    paths: Sequence[str],
    *,
    out_dir: str = "bench-out",
    baseline: str | None = None,
    jobs: int | None = None,
    tolerance: Sequence[str] = (),
    figures: bool = True,
    recordings: bool | str = False,
    worker: Worker = bench_one,
    live: str | None = None,
    connect: str | None = None,
) -> int:
    """Run the suite; exit code 0 clean, 1 on a failed gate, crash or recording, 2 on bad input,
    130 interrupted.

    Args:
        recordings: also write each scenario's Rerun recording, `out_dir/<key>/<key>.rrd`;
            "viewer": and screenshot and check its tabs in the web viewer, `out_dir/<key>/viewer/`.
        live: "connect", "serve" or "spawn": stream every scenario's recording, from its
            worker, to one Rerun viewer (`trajsim.recording.live`; `connect` is the URL of
            "connect"); "serve" keeps serving after the suite until Ctrl-C.
        worker: what each worker process runs per scenario,
            `worker(path, out_dir, figures, keys, recordings)`; a module-level function.
            Tests pass one that crashes to check crash handling.
    """
    files = _scenario_files(paths)
    tolerances = _tolerances(tolerance)
    base = None if baseline is None else _read_baseline(baseline, tolerances)
    jobs = max(1, jobs or os.cpu_count() or 1)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TrajsimError(f"{out}: --out cannot be created ({exc.strerror})") from None
    keys = scenario_keys(files)
    entries: dict[str, dict[str, Any]] = {}
    crashed: dict[str, str] = {}
    progress = Progress(len(files))
    start = time.perf_counter()

    def pending() -> list[str]:
        return [k for k in keys.values() if k not in entries and k not in crashed]

    def on_done(path: str, entry: dict[str, Any] | None, reason: str | None) -> None:
        key = keys[path]
        if entry is None:
            crashed[key] = reason or "did not finish"
            progress.update(key, f"did not finish: {crashed[key]}")
        else:
            entries[key] = entry
            progress.update(key, _status(entry))
        write_outputs(out, entries, pending() + sorted(crashed), [], jobs, time.perf_counter() - start)

    runnable = []
    for f in files:
        error = preflight(f)
        if error is None:
            runnable.append(str(f))
        else:
            on_done(str(f), {"path": str(f), "error": error, "wall_time_s": 0.0}, None)
    viewer = _open_live(live, connect, out) if runnable else None
    args = (str(out), figures, keys, recordings) + (() if viewer is None else (viewer.url,))
    interrupted = _run_workers(runnable, worker, args, jobs, on_done)
    unfinished = pending() + sorted(crashed)
    failures = _failures(entries, crashed)
    coverage = None
    if base is not None:
        gate_failures, coverage = _gate(base, str(baseline), entries, tolerances)
        failures += gate_failures
    write_outputs(out, entries, unfinished, failures, jobs, time.perf_counter() - start, coverage)
    wall_s = time.perf_counter() - start
    return _exit_code(out, entries, unfinished, failures, jobs, wall_s, interrupted, viewer)


def _run_workers(runnable: list[str], worker: Worker, args: tuple, jobs: int, on_done) -> bool:
    """Run `worker` on each scenario path on the pool, `on_done` as each ends; True if interrupted."""
    if not runnable:
        return False
    set_headless_gl()
    try:
        run_tasks(runnable, worker, args, jobs, lambda p, e, r: on_done(p, e, r))
    except KeyboardInterrupt:
        print(file=sys.stderr)
        return True
    return False


def _exit_code(
    out: Path,
    entries: dict[str, dict[str, Any]],
    unfinished: list[str],
    failures: list[str],
    jobs: int,
    wall_s: float,
    interrupted: bool,
    viewer=None,
) -> int:
    """Say what was written and what failed, hand the live `viewer` the summary (and, serving,
    wait for Ctrl-C); the exit code (documented at `run_bench`)."""
    for f in failures:
        print(f"FAILED {one_line(f)}", file=sys.stderr)
    print(
        f"wrote {out / 'results.json'} and {out / 'summary.md'} "
        f"({len(entries)} scenario(s), {wall_s:.1f} s, {jobs} job(s))",
        file=sys.stderr,
    )
    if viewer is not None:
        viewer.log_summary((out / "summary.md").read_text(encoding="utf-8"))
        if not interrupted:
            viewer.wait("bench")  # --serve: until Ctrl-C
        viewer.close()
    if interrupted:
        print(f"interrupted: did not finish {', '.join(unfinished) or 'nothing'}", file=sys.stderr)
        return ExitCode.INTERRUPTED
    if any("error" in e for e in entries.values()):
        return ExitCode.BAD_INPUT
    return ExitCode.FAILED if failures else ExitCode.OK
