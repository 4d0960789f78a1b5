"""`trajsim sweep`: many randomised trials of a scenario, on a local pool or a Ray cluster.

Trials stream into `results.db` (see `sweep.db`) as they finish; an interrupted
sweep keeps every finished trial and `--resume` runs only the rest. Statistics
come from the database, so they are the same whichever executor ran the trials.
"""

from __future__ import annotations

import os
import sys
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from trajsim import __version__
from trajsim.bench.pool import run_tasks
from trajsim.errors import ExitCode, ScenarioError
from trajsim.report import clean, write_json
from trajsim.results import Status
from trajsim.scenario.sweep_table import SweepPlan, parse_sweep, trial_document
from trajsim.sweep.db import SweepDB
from trajsim.sweep.ray_cluster import ray_connect, ray_trials
from trajsim.sweep.stats import expected_metrics, export_csv, statistics, summary_table
from trajsim.toml_write import dumps

if TYPE_CHECKING:
    from trajsim.scenario.parse import Scenario


@dataclass(frozen=True)
class SweepSource:
    """What every trial of a sweep starts from, read once in the parent (`sweep_source`) and
    sent with each trial: the scenario's TOML document and text, its `[sweep]` as parsed with
    the scenario, and its robot's position range, which the drawn waypoints keep inside."""

    document: dict[str, Any]
    plan: SweepPlan
    path: str
    text: str
    lower: np.ndarray
    upper: np.ndarray


def sweep_source(scenario: Scenario) -> SweepSource:
    """The `SweepSource` of a loaded (and validated) scenario."""
    from trajsim.robot_spec import find_robot

    limits = find_robot(scenario.robot.model, scenario.base_dir).limits
    document = tomllib.loads(scenario.text)  # the TOML the trials redraw (its [sweep]: `plan`)
    return SweepSource(
        document,
        scenario.sweep_plan,
        str(scenario.path),
        scenario.text,
        limits.position_lower,
        limits.position_upper,
    )


def run_trial(source: SweepSource, seed: int, trial: int) -> list[dict[str, Any]]:
    """Run trial `trial` of the sweep `source`; one row per planner, never raises for bad luck.

    Each planner is planned on its own, so one planner made infeasible by the drawn
    inputs is recorded as failed while the others still run.
    """
    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.pipeline.run import in_lockstep, run_planner
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.parse import parse_scenario

    doc, inputs = trial_document(source.document, source.plan, source.lower, source.upper, seed, trial)
    scenario = parse_scenario(doc, Path(source.path), source.text)
    base = {"trial": trial, "seed": seed, "inputs": inputs}
    try:
        robot = load_scenario_robot(scenario)
    except ScenarioError as exc:  # the drawn inputs do not fit the robot: every planner fails alike
        return [_failed(base, p.name, p.kind, exc.message) for p in scenario.planners]
    planned, infeasible = {}, {}
    for p in scenario.planners:
        try:
            planned[p.name] = validate(scenario, robot, only=[p.name])[p.name]
        except ScenarioError as exc:  # the drawn inputs made this planner infeasible: a result
            infeasible[p.name] = exc.message
    simulated = in_lockstep(scenario, robot, planned)  # the trial's trajectories together, where they can be
    rows = []
    for p in scenario.planners:
        if p.name in infeasible:
            rows.append(_failed(base, p.name, p.kind, infeasible[p.name]))
            continue
        try:
            r = run_planner(scenario, robot, planned[p.name], simulated.get(p.name))
        except ScenarioError as exc:  # as in planning: the drawn inputs made it infeasible
            rows.append(_failed(base, p.name, p.kind, exc.message))
            continue
        rows.append(
            base
            | {
                "planner": p.name,
                "kind": r.kind,
                "status": r.status,
                "error": r.error,
                "metrics": clean(None if r.metrics is None else r.metrics.to_dict()),
            }
        )
    return rows


def _failed(base: dict[str, Any], planner: str, kind: str, message: str) -> dict[str, Any]:
    failed = {"planner": planner, "kind": kind, "status": Status.FAILED, "error": message, "metrics": None}
    return base | failed


def _trial_task(call: tuple) -> list[dict[str, Any]]:
    """`run_trial(*call)`: one trial, as a task of `bench.pool.run_tasks`."""
    return run_trial(*call)


Record = Callable[[list[dict[str, Any]]], None]
"""What is done with one finished trial's rows (written to the database as it arrives)."""


def _local(
    jobs: int, calls: list[tuple], planners: list[tuple[str, str]], record: Record, task=_trial_task
) -> None:
    """Run the trials on `jobs` worker processes (`trajsim.bench.pool`), `record`ing each as it ends.

    The bench's pool, not `concurrent.futures`: a crashed trial (a segfaulting
    extension) costs that trial only, recorded as failed for each of `planners`
    ((name, kind)), where a ProcessPoolExecutor breaks every pending future; and
    Ctrl-C terminates the workers, where the executor's shutdown waited on them
    (a SIGINT to the main process alone left it hanging, its workers running).
    `task` runs one call in a worker (a module-level function; tests pass one that crashes).
    The first trial, and more while the workers start, run here (`run_tasks`' `first_here`): a
    worker takes seconds to import what a trial needs, and the first result should not wait.
    """
    if jobs == 1:
        for args in calls:
            record(task(args))
        return

    def on_done(call: tuple, rows: list[dict[str, Any]] | None, reason: str | None) -> None:
        if rows is None:
            _, seed, trial = call
            base = {"trial": trial, "seed": seed, "inputs": {}}
            rows = [_failed(base, name, kind, reason or "did not finish") for name, kind in planners]
        record(rows)

    run_tasks(calls, task, (), jobs, on_done, first_here=True)  # a first result within seconds


def run_sweep(
    scenario_path: str,
    out_dir: str,
    *,
    trials: int | None = None,
    seed: int | None = None,
    jobs: int | None = None,
    ray_address: str | None = None,
    resume: bool = False,
    on_trial: Callable[[int, int], None] | None = None,
) -> Path:
    """Run (or resume) a sweep into `out_dir/results.db`; returns the database path."""
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.parse import load_scenario

    scenario = load_scenario(scenario_path)  # reads the whole file, [sweep] included
    validate(scenario, sweep=True)  # a scenario that cannot plan at all is bad input, not failed trials
    plan = scenario.sweep_plan
    trials = plan.trials if trials is None else trials
    if trials < 1:
        raise ScenarioError(scenario_path, "--trials", f"must be at least 1, got {trials}")
    seed = scenario.seed if seed is None else seed
    if seed < 0:  # numpy's SeedSequence takes none
        raise ScenarioError(scenario_path, "--seed", f"must be a whole number >= 0, got {seed}")
    db_path = _results_db(Path(out_dir), resume)
    if ray_address:
        ray_connect(ray_address)  # before the database, so that a bad address leaves no sweep behind
    db = _open_db(db_path, scenario, seed, trials)
    todo = [k for k in range(trials) if k not in db.done_trials()]
    source = sweep_source(scenario)
    calls = [(source, seed, k) for k in todo]
    done = trials - len(todo)

    def record(rows: list[dict[str, Any]]) -> None:
        nonlocal done
        db.add_trial(rows)
        done += 1
        if on_trial is not None:
            on_trial(done, trials)

    try:
        if ray_address:
            for rows in ray_trials(ray_address, calls, run_trial):
                record(rows)
        else:
            planners = [(p.name, p.kind) for p in scenario.planners]
            _local(max(1, jobs or os.cpu_count() or 1), calls, planners, record)
    finally:
        db.close()
    return db_path


def _results_db(out: Path, resume: bool) -> Path:
    """`out/results.db`, its folder made; refused when a sweep is there and `resume` is off."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file in the way, no permission
        raise ScenarioError(str(out), "--out", f"cannot be created ({exc.strerror})") from None
    db_path = out / "results.db"
    if db_path.exists() and not resume:
        raise ScenarioError(str(db_path), "--out", "already holds a sweep; use --resume or another --out")
    return db_path


def _open_db(db_path: Path, scenario: Scenario, seed: int, trials: int) -> SweepDB:
    """The sweep's database, holding what it runs (a resumed one must hold the same)."""
    db = SweepDB(db_path)
    config = {
        "scenario_path": str(scenario.path.resolve()),  # so --replay finds its files from any folder
        "scenario_text": scenario.text,
        "seed": str(seed),
        "trials": str(trials),
        "trajsim_version": __version__,
    }
    old = db.config()
    differ = [k for k in ("scenario_text", "seed", "trials") if old and old.get(k) != config[k]]
    if differ:
        db.close()
        said = {"scenario_text": "the scenario's text differs"} | {
            k: f"{k} {old.get(k)} there, {config[k]} here" for k in ("seed", "trials")
        }
        why = f"{'; '.join(said[k] for k in differ)}: resume with the same, or use another --out"
        raise ScenarioError(str(db_path), "--resume", why)
    db.set_config(config)
    return db


def replay(db_path: Path, trial: int, out: Path) -> Path:
    """Write trial `trial` of a sweep as a scenario file of its own."""
    if not db_path.is_file():  # checked first: opening it would create an empty database
        raise ScenarioError(str(db_path), "--replay", "no sweep there to replay (run one with this --out)")
    db = SweepDB(db_path)
    config = db.config()
    db.close()
    if not config:
        raise ScenarioError(str(db_path), "--replay", "no sweep there to replay")
    trials = int(config["trials"])
    if not 0 <= trial < trials:
        why = f"trial must be in [0, {trials}) (trials count from 0), got {trial}"
        raise ScenarioError(str(db_path), "--replay", why)
    from trajsim.robot_spec import find_robot

    document = tomllib.loads(config["scenario_text"])
    # The database holds the scenario as text only (the sweep that parsed it has ended, maybe in
    # another trajsim): its [sweep] is parsed again, by the one parser of [sweep].
    plan = parse_sweep(config["scenario_path"], document.get("sweep", {}))
    try:
        spec = find_robot(document["robot"]["model"], Path(config["scenario_path"]).parent)
    except ValueError as exc:  # the robot file moved since the sweep ran
        raise ScenarioError(config["scenario_path"], "robot.model", str(exc)) from None
    doc, _ = trial_document(
        document, plan, spec.limits.position_lower, spec.limits.position_upper, int(config["seed"]), trial
    )
    _absolute_files(doc, Path(config["scenario_path"]).parent)
    out.write_text(dumps(doc), encoding="utf-8")
    return out


def _absolute_files(doc: dict[str, Any], base: Path) -> None:
    """Point the files a scenario names relative to its folder (robot MJCF, demo) at absolute paths.

    The replayed scenario is written into the sweep's folder, not next to the original.
    """
    robot, task = doc.get("robot", {}), doc.get("task", {})
    for table, key in ((robot, "model"), (task, "demo")):
        value = table.get(key)
        if isinstance(value, str) and value and not Path(value).expanduser().is_absolute():
            candidate = base / value
            if candidate.exists():  # a shipped robot name ("panda") is no file and stays as it is
                table[key] = str(candidate.resolve())


def _sweep_config(db_path: Path, flag: str) -> dict[str, str]:
    """The configuration of the sweep in `db_path` (checked to exist first: opening a missing one
    would create an empty database)."""
    if not db_path.is_file():
        raise ScenarioError(str(db_path), flag, "no sweep there (run one with this --out)")
    db = SweepDB(db_path)
    config = db.config()
    db.close()
    if not config:
        raise ScenarioError(str(db_path), flag, "no sweep there")
    return config


def _export_finished(db_path: Path, scenario: str | None) -> list[Path]:
    """`--export` of the sweep already in --out, without running anything: its CSV (and the summary
    on stdout); refused when `scenario` names another scenario than the one swept there."""
    config = _sweep_config(db_path, "--export")
    given = Path(scenario) if scenario is not None else None
    if given is not None and given.is_file() and given.read_text(encoding="utf-8") != config["scenario_text"]:
        why = f"holds a sweep of another scenario ({config['scenario_path']}); use another --out"
        raise ScenarioError(str(db_path), "--out", why)
    db = SweepDB(db_path)
    rows = list(db.rows())
    done = len(db.done_trials())
    db.close()
    print(summary_table(statistics(rows), metrics=expected_metrics(config["scenario_text"])))
    if done < int(config["trials"]):
        print(f"note: {done} of {config['trials']} trials are done; continue with --resume", file=sys.stderr)
    return [export_csv(db_path, db_path.parent / "results.csv")]


def sweep_command(args) -> int:
    """The CLI verb: run/resume, then statistics, summary, plots; or export / replay a finished sweep.

    --replay, --export of a finished sweep and --resume take the scenario from the sweep's folder."""
    out = Path(args.out)
    db_path = out / "results.db"
    if args.replay is not None:
        path = replay(db_path, args.replay, out / f"trial_{args.replay}.toml")
        print(f"wrote {path}; run it with: trajsim run {path}", file=sys.stderr)
        return ExitCode.OK
    if args.export is not None and not args.resume and db_path.exists():
        _wrote(_export_finished(db_path, args.scenario))
        return ExitCode.OK
    scenario = args.scenario
    resumed = _sweep_config(db_path, "--resume") if args.resume and db_path.exists() else {}
    if scenario is None and args.resume:  # the folder's own (a missing sweep says so)
        scenario = _sweep_config(db_path, "--resume")["scenario_path"]
    if scenario is None:
        why = "a scenario file is needed to run a sweep (--replay, --export and --resume read --out's)"
        raise ScenarioError("trajsim sweep", "SCENARIO", why)
    if args.jobs is not None and args.jobs < 1:
        raise ScenarioError(scenario, "--jobs", f"must be at least 1, got {args.jobs}")
    if args.jobs is not None and args.ray is not None:
        raise ScenarioError(scenario, "--ray", "runs on Ray's workers; do not combine it with --jobs")
    start = time.perf_counter()
    tty = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        end = "" if tty and done < total else "\n"
        prefix = "\r" if tty else ""
        print(f"{prefix}trial {done}/{total} ({time.perf_counter() - start:.1f} s)", end=end, file=sys.stderr)

    try:
        run_sweep(
            scenario,
            args.out,
            trials=args.trials if args.trials is not None or not resumed else int(resumed["trials"]),
            seed=args.seed if args.seed is not None or not resumed else int(resumed["seed"]),
            jobs=args.jobs,
            ray_address=args.ray,
            resume=args.resume,
            on_trial=progress,
        )
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished trials are in {db_path}; continue with --resume", file=sys.stderr)
        return ExitCode.INTERRUPTED
    db = SweepDB(db_path)
    stats = statistics(db.rows())
    asked = expected_metrics(db.config()["scenario_text"])
    db.close()
    written = [db_path, write_json(out / "stats.json", {"trajsim_version": __version__, "planners": stats})]
    print(summary_table(stats, metrics=asked))
    if args.export == "csv":
        written.append(export_csv(db_path, out / "results.csv"))
    try:
        from trajsim.sweep.plots import distribution_plots

        written += distribution_plots(db_path, out, asked)
    except ImportError:  # matplotlib missing: the numbers are all there, only pictures are not
        pass
    _wrote(written)
    return ExitCode.OK


def _wrote(paths: list[Path]) -> None:
    """The last line: every file written, by name, in their folder."""
    folder = paths[0].parent
    print(f"wrote {', '.join(p.name for p in paths)} in {folder}{os.sep}", file=sys.stderr)
