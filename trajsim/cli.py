"""The `trajsim` command: run, compare, plan, bench, sweep, validate, list, show, view, modes.

Exit codes (`trajsim.errors.ExitCode`): 0 when it ran (a diverged planner is a result), 1 when a scenario
expectation or a benchmark gate failed, 2 on bad input (one line on stderr,
no traceback), 130 when interrupted (finished results are still written).
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import math
import sys
import typing
from collections.abc import Sequence
from pathlib import Path

from trajsim import __version__
from trajsim.errors import ExitCode, PlannerError, ScenarioError, TrajsimError, one_line


def _err(message: str, prog: str = "trajsim") -> None:
    # One line whatever the message holds: text from the user's file may carry newlines.
    print(f"{prog}: error: {one_line(message)}", file=sys.stderr)


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad command line gets one line naming the command, as bad input does
    everywhere else (argparse's own error prints the usage block of the top-level parser)."""

    def error(self, message: str) -> typing.NoReturn:
        _err(f"{message} (see `{self.prog} --help`)", self.prog)
        sys.exit(ExitCode.BAD_INPUT)

    def unrecognized(self, extra: Sequence[str]) -> typing.NoReturn:
        """Refuse arguments this command does not take, suggesting the flag that was meant."""
        known = [o for a in self._actions for o in a.option_strings]
        guesses = [m for x in extra if x.startswith("-") for m in difflib.get_close_matches(x, known, 1)]
        hint = f"; did you mean {', '.join(guesses)}?" if guesses else ""
        self.error(f"unrecognized arguments: {' '.join(extra)}{hint}")


def _output_file(flag: str, path: str | None) -> None:
    """Refuse an output path that cannot be written now, not after the run has been computed."""
    if path is None:
        return
    if Path(path).is_dir():
        raise ScenarioError(path, flag, "is a directory; give a file name")
    if not Path(path).parent.is_dir():
        raise ScenarioError(path, flag, f"directory does not exist: {Path(path).parent}")


LIVE_FLAGS = ("connect", "serve", "spawn")


def _live_mode(verb: str, args: argparse.Namespace) -> str | None:
    """Which of `--connect`, `--serve`, `--spawn` was given (at most one: more is bad input)."""
    given = [name for name in LIVE_FLAGS if getattr(args, name) not in (None, False)]
    if len(given) > 1:
        flags = " and ".join(f"--{name}" for name in given)
        raise ScenarioError(f"trajsim {verb}", f"--{given[1]}",
                            f"{flags} cannot be combined: stream to one viewer")  # fmt: skip
    return given[0] if given else None


def _open_live(verb: str, args: argparse.Namespace, mode: str | None, **kwargs):
    """The viewer `--connect` / `--serve` / `--spawn` names, ready before the first planner runs;
    one that cannot be had (nothing listening, no display) is bad input."""
    if mode is None:
        return None
    from trajsim.recording.live import open_live

    try:
        live = open_live(mode, args.connect or None, **kwargs)
    except ValueError as exc:
        raise ScenarioError(f"trajsim {verb}", f"--{mode}", str(exc)) from None
    if live.serving or not getattr(args, "quiet", False):  # --serve's address is needed even then
        print(live.announce(), file=sys.stderr, flush=True)
    return live


def _open_recording(args: argparse.Namespace, scenario, robot, labels: list[str], live=None):
    """The `--rrd` recording and/or the live stream (guarded: its failure costs it only, said in one
    line), open before the first planner runs so that each is logged as it finishes; a bad path or
    label is bad input."""
    if not args.rrd and live is None:
        return contextlib.nullcontext()
    from trajsim.recording.record import GuardedRecording, Recording

    where = args.rrd or live.url
    try:
        recording = Recording(
            args.rrd, scenario_name=scenario.name, robot=robot, scenario_text=scenario.text, labels=labels,
            live=None if live is None else live.sink(),
        )  # fmt: skip
    except ValueError as exc:
        raise ScenarioError(where, "--rrd", str(exc)) from None
    return GuardedRecording(
        recording, on_error=lambda why: _err(f"{where}: recording failed, not written: {why}")
    )


def cmd_run(args: argparse.Namespace) -> int:
    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.pipeline.run import check_expectations, iter_scenario
    from trajsim.report import TERMINAL_WIDTH, WIDE, format_markdown, format_table, to_json, write_json
    from trajsim.results import ScenarioResult
    from trajsim.scenario.parse import load_scenario

    mode = _live_mode("run", args)
    _output_file("--json", args.json)
    _output_file("--rrd", args.rrd)
    scenario = load_scenario(args.scenario)
    robot = load_scenario_robot(scenario)
    labels = [p.name for p in scenario.planners if not args.planner or p.name in args.planner]
    results = {}
    interrupted = False
    live = _open_live("run", args, mode)
    with _open_recording(args, scenario, robot, labels, live) as recording:
        try:
            for _, result in iter_scenario(scenario, only=args.planner or None, robot=robot):
                results[result.label] = result
                if recording is not None:  # logged now: Rerun encodes it while the next planner runs
                    recording.add(result)
                if not args.quiet:
                    log = result.log
                    took = f" in {log.wall_time_s:.2f} s" if log is not None else ""
                    print(f"  {result.label}: {result.status}{took}", file=sys.stderr)
        except KeyboardInterrupt:
            interrupted = True
            _err(f"interrupted; writing the {len(results)} finished planner(s)")
        failures = tuple(check_expectations(scenario.expect, results))
        outcome = ScenarioResult(scenario.name, robot.name, str(scenario.path), results, failures)
        if args.json:
            write_json(args.json, to_json(outcome))
        if recording is not None and results:
            recording.close(format_markdown(outcome))
    if args.quiet:  # the table says which expectations failed; without it, say so here
        for failure in failures:
            print(f"FAILED expectation {one_line(failure)}", file=sys.stderr)
    else:
        width = WIDE if args.wide else TERMINAL_WIDTH
        print(format_table(outcome, width, expectations=len(_checked(scenario.expect, results))))
        if args.json:
            print(f"wrote {args.json}", file=sys.stderr)
        if recording is not None and recording.written and args.rrd:
            size_mb = Path(args.rrd).stat().st_size / 1e6
            took = f"{size_mb:.1f} MB; recording took {recording.recording.busy_s:.2f} s"
            print(f"wrote {args.rrd} ({took})", file=sys.stderr)
    if interrupted:
        _stop_live(live, recording)
        return ExitCode.INTERRUPTED
    recording_failed = recording is not None and recording.error is not None
    if live is not None and recording is not None and recording.written:
        live.wait("run")  # --serve: until Ctrl-C
    _stop_live(live, recording)
    return ExitCode.FAILED if failures or recording_failed else ExitCode.OK


def _checked(expectations, results) -> list:
    """The expectations this run checked: those of the planners it ran (`--planner` selects)."""
    return [e for e in expectations if e.label in results]


def cmd_compare(args: argparse.Namespace) -> int:
    from trajsim.bench.compare import compare_command

    return compare_command(args.a, args.b, tolerance=args.tolerance, markdown=args.markdown)


def _stop_live(live, recording) -> None:
    if live is not None and recording is not None and recording.recording is not None:
        recording.recording.stop()


def _check_sample_count(scenario_path: str, duration_s: float, rate_hz: float) -> None:
    """Refuse a `--rate` whose samples would exhaust memory (the cap of a simulated run)."""
    from trajsim.scenario.parse import check_step_count

    samples = math.floor(duration_s * rate_hz) + 1
    counted = f"{rate_hz:g} Hz over {duration_s:g} s is {samples:,} samples"
    check_step_count(scenario_path, "--rate", samples, counted)


def _plan_format(args: argparse.Namespace, out: Path) -> str:
    """`--format` checked against the known ones and `--out`'s suffix (bad input otherwise)."""
    from trajsim.interface.export import FORMATS, check_suffix

    fmt = args.format
    if fmt not in FORMATS:
        known = ", ".join(FORMATS)
        raise ScenarioError(str(args.scenario), "--format", f"unknown format {fmt!r}; known: {known}")
    why = check_suffix(fmt, out)
    if why is not None:
        raise ScenarioError(str(out), "--out", why)
    return fmt


def _plan_rate(args: argparse.Namespace, fmt: str, profile) -> float:
    """The sample rate: --rate (default 1000 Hz), or the interface's for a robot's stream."""
    if fmt in ("franka", "urscript"):
        rule = None if profile is None else profile.rule
        if rule != ("franka_joint_position" if fmt == "franka" else "ur_servoj"):
            want = "a franka_joint_position interface" if fmt == "franka" else "a ur_servoj interface"
            raise ScenarioError(str(args.scenario), "--format", f"{fmt} needs {want} ([robot] interface)")
        if args.rate is not None and args.rate != profile.rate_hz:
            raise ScenarioError(str(args.scenario), "--rate", f"{fmt} streams at the interface's "
                                f"{profile.rate_hz:g} Hz ({profile.name}), got {args.rate:g}")  # fmt: skip
        return profile.rate_hz
    rate = 1000.0 if args.rate is None else args.rate
    if not (math.isfinite(rate) and rate > 0):
        raise ScenarioError(str(args.scenario), "--rate", f"must be positive and finite, got {rate}")
    return rate


def _refusal(scenario, spec, planned, reference, rate_hz: float) -> str | None:
    """Why the robot would not take `reference` (a joint trajectory, or an online generator
    rolled out open loop): the first sample beyond the robot's limits at `rate_hz`, else its
    interface's verdict; None when it would."""
    from trajsim.pipeline.acceptance import (
        command_path_of,
        reference_limit_breach,
        reference_verdict,
        scenario_interface,
        start_pose,
    )
    from trajsim.trajectory import RollsOut, Trajectory

    if not isinstance(reference, Trajectory | RollsOut):
        return None  # an online generator that only steps: checked in `trajsim run`, as fed
    label = planned.label
    profile = scenario_interface(scenario, spec)
    breach = reference_limit_breach(reference, rate_hz, spec, profile)
    if breach is not None:
        where = f"{spec.name}'s limits" + ("" if profile is None else f" on interface {profile.name}")
        return f"{label}: {breach.describe()} ({where})"
    if profile is None or profile.rule == "franka_torque":  # its torque comes from a run
        return None
    home = start_pose(scenario, spec.home if scenario.robot.home is None else scenario.robot.home)
    verdict = reference_verdict(command_path_of(profile, scenario, planned.config), reference,
                                spec.joint_names, home)  # fmt: skip
    if verdict.accepted:
        return None
    return f"{label}: {verdict.describe()} (interface {profile.name})"


def cmd_plan(args: argparse.Namespace) -> int:
    from trajsim.pipeline.acceptance import scenario_interface
    from trajsim.pipeline.plan import sample_reference
    from trajsim.pipeline.robot_checks import scenario_robot_spec
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.goal_change import goal_changes_for
    from trajsim.scenario.parse import load_scenario

    out = Path(args.out)
    _output_file("--out", args.out)
    fmt = _plan_format(args, out)
    scenario = load_scenario(args.scenario)
    spec = scenario_robot_spec(scenario)
    profile = scenario_interface(scenario, spec)
    rate = _plan_rate(args, fmt, profile)
    label = args.planner or scenario.planners[0].name
    if scenario.task.space == "cartesian":
        if fmt != "csv":
            raise ScenarioError(str(args.scenario), "--format", "a Cartesian task exports as csv only")
        return _plan_cartesian(scenario, label, rate, out, spec, args.force)
    config = next((p for p in scenario.planners if p.name == label), None)
    if config is not None and ("torque" in config.retime or config.plans_on_dynamics):
        planned, reference = _plan_on_dynamics(scenario, label)  # needs the model loaded
    else:
        planned = validate(scenario, only=[label])[label]
        reference = planned.reference
    _check_sample_count(str(args.scenario), reference.duration, rate)
    refused = _refusal(scenario, spec, planned, reference, rate)
    if refused is not None and not args.force:
        print(f"trajsim: refused: {refused}; not written (--force writes it anyway)", file=sys.stderr)
        return ExitCode.FAILED
    if refused is not None:
        print(f"warning: {refused}; written as --force asks", file=sys.stderr)
    n = _write_plan(fmt, out, reference, rate, spec, profile, label, sample_reference)
    print(f"wrote {out}: {label}, {n} samples at {rate:g} Hz, {reference.duration:.4f} s", file=sys.stderr)
    if goal_changes_for(scenario, label, planned.online):
        print(
            f"note: {label}'s goal changes act while it runs (trajsim run); this is its reference "
            "without them",
            file=sys.stderr,
        )
    return ExitCode.OK


def _write_plan(
    fmt: str, out: Path, reference, rate: float, spec, profile, label: str, sample_reference
) -> int:
    """Write `reference` in `fmt` (`trajsim.interface.export`); the number of samples written."""
    from trajsim.interface import export
    from trajsim.interface.accept import cycle_times
    from trajsim.scenario.reference_io import write_reference
    from trajsim.trajectory import Trajectory

    if fmt == "csv":
        sample = sample_reference(reference, rate)
        write_reference(out, sample)
        return len(sample)
    if fmt == "joint-trajectory":
        sample = sample_reference(reference, rate)
        export.write_joint_trajectory(out, sample, spec.joint_names)
        return len(sample)
    if isinstance(reference, Trajectory):
        q = reference.sample(cycle_times(reference.duration, rate)).q
    else:
        q = sample_reference(reference, rate).q
    if fmt == "franka":
        export.write_franka(out, q, 1.0 / rate, spec.joint_names)
    else:
        export.write_urscript(out, q, profile, label)
    return q.shape[0]


def _plan_on_dynamics(scenario, label: str):
    """A joint planner's (Planned, reference) when it plans or retimes on the robot's dynamics."""
    from trajsim.pipeline.retime_at_run import retime_at_run
    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.pipeline.validate import validate

    robot = load_scenario_robot(scenario)
    planned = validate(scenario, robot, only=[label])[label]
    reference = planned.reference
    if "torque" in planned.config.retime:
        try:
            reference = retime_at_run(robot, reference, planned.limits, planned.config.retime,
                                      scenario.sim.timestep_s, cartesian=False)[0]
        except PlannerError as exc:
            raise ScenarioError(str(scenario.path), f"{planned.config.field}.retime", str(exc)) from None
    return planned, reference


def _plan_cartesian(scenario, label: str, rate_hz: float, out: Path, spec, force: bool) -> int:
    import numpy as np

    from trajsim.ik.solve import solve_ik
    from trajsim.pipeline.plan import sample_times
    from trajsim.pipeline.robot_checks import load_scenario_robot
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.reference_io import write_reference

    robot = load_scenario_robot(scenario)
    site = robot.ee_site  # the task's site, when it names one
    planned = validate(scenario, robot, only=[label])[label]
    _check_sample_count(str(scenario.path), planned.reference.duration, rate_hz)
    # The IK steps at the simulation's time step, as `run` does: its bounds are per step, so
    # stepping at --rate would be another joint path. --rate only samples it (linearly
    # between IK steps where the rates do not divide).
    dt = scenario.sim.timestep_s
    ik = solve_ik(
        robot.model,
        site,
        planned.reference,
        robot.home,
        planned.limits,
        dt,
        planned.ik,
        joint_qpos_adr=robot.qpos_adr,
        joint_dof_adr=robot.dof_adr,
    )
    joints, pose_traj = ik.trajectory, planned.reference
    if planned.config.retime:  # as `run` does: on the IK's joint reference, the pose scaled alike
        from trajsim.pipeline.retime_at_run import TimeScaledPose, retime_at_run

        try:
            joints, factor = retime_at_run(robot, joints, planned.limits, planned.config.retime, dt,
                                           cartesian=True)
        except PlannerError as exc:
            raise ScenarioError(str(scenario.path), f"{planned.config.field}.retime", str(exc)) from None
        pose_traj = TimeScaledPose(pose_traj, factor)
    refused = _refusal(scenario, spec, planned, joints, rate_hz)
    if refused is not None and not force:
        why = f"{refused} (its IK joints); not written (--force writes it anyway)"
        print(f"trajsim: refused: {why}", file=sys.stderr)
        return ExitCode.FAILED
    if refused is not None:
        print(f"warning: {refused} (its IK joints); written as --force asks", file=sys.stderr)
    t = sample_times(pose_traj.duration, rate_hz)
    pose = pose_traj.sample(t)
    write_reference(out, joints.sample(t), np.hstack([pose.position, pose.quaternion]))
    print(
        f"wrote {out}: {label}, {t.size} samples at {rate_hz:g} Hz of the IK's {1.0 / dt:g} Hz steps "
        f"({ik.infeasible_steps} infeasible)",
        file=sys.stderr,
    )
    return ExitCode.OK


def cmd_validate(args: argparse.Namespace) -> int:
    from trajsim.scenario.files import find_scenarios

    bad = refused = 0
    for name in args.scenarios:
        files = find_scenarios([name])  # a folder: its *.toml, as `bench` runs them
        if not files:
            _err(str(ScenarioError(name, None, "no scenario files (*.toml) in this folder")))
            bad += 1
        for path in files:
            verdict = _validate_one(path, args.strict)
            bad += verdict is None
            refused += verdict is False
    if bad:
        return ExitCode.BAD_INPUT
    return ExitCode.FAILED if refused else ExitCode.OK


def _validate_one(path: Path, strict: bool) -> bool | None:
    """Validate one scenario file, printing its line: True ok, False refused (`--strict`), None bad."""
    from trajsim.pipeline.validate import validate
    from trajsim.scenario.parse import load_scenario

    try:
        scenario = load_scenario(path)
        # with [sweep]: what `sweep` would refuse
        planned = validate(scenario, sweep=bool(scenario.sweep))
        problems = _strict(scenario, planned) if strict else []
    except TrajsimError as exc:
        _err(str(exc))
        return None
    for problem in problems:
        print(f"refused  {path}: {problem}", file=sys.stderr)
    state = "refused" if problems else "ok"
    print(f"{state:<3s} {path}: {scenario.name} ({len(scenario.planners)} planners)")
    return not problems


def _strict(scenario, planned: dict) -> list[str]:
    """`validate --strict`: what `trajsim plan` would refuse of each joint planner, at 1 kHz
    (a Cartesian planner's joints come from the IK and a torque retiming from the model, at run)."""
    from trajsim.pipeline.robot_checks import scenario_robot_spec

    spec = scenario_robot_spec(scenario)
    out = []
    for p in planned.values():
        if p.spec.space != "joint" or "torque" in p.config.retime:
            continue
        why = _refusal(scenario, spec, p, p.reference, 1000.0)
        if why is not None:
            out.append(why)
    return out


def cmd_show(args: argparse.Namespace) -> int:
    """`trajsim show robot NAME`: limits, interfaces and plant values, each with its source."""
    from trajsim.robot_spec import find_robot

    try:
        spec = find_robot(args.name)
    except ValueError as exc:
        raise ScenarioError("trajsim show robot", "NAME", str(exc)) from None
    print(_show_robot(spec))
    return ExitCode.OK


def _show_robot(spec) -> str:
    import numpy as np

    def row(values) -> str:
        return ", ".join(f"{v:g}" for v in values)

    lim = spec.limits
    lines = [f"{spec.name}: {spec.dof} DOF, joints {', '.join(spec.joint_names)}, ee site {spec.ee_site!r}",
             f"  model {spec.mjcf}", "limits (robot.toml [limits]):"]  # fmt: skip
    for key, unit_ in (("position", "rad"), ("velocity", "rad/s"), ("acceleration", "rad/s^2"),
                       ("jerk", "rad/s^3"), ("torque", "N m")):  # fmt: skip
        values = f"[{row(lim.position_lower)}] .. [{row(lim.position_upper)}]" if key == "position" else \
            f"[{row(getattr(lim, key))}]"
        lines.append(f"  {key:<12s} {values} {unit_}")
        lines.append(f"  {'':<12s} source: {spec.sources.get(key, '-')}")
    lines.append(
        "interfaces (robot.toml [interfaces.<name>]; a scenario's [robot] interface, default the first):"
    )
    if not spec.interfaces:
        lines.append("  none")
    for name, p in spec.interfaces.items():
        lines.append(f"  {name}: {p.rule} at {p.rate_hz:g} Hz: {p.description}")
        lines.append(f"    position [{row(p.position_lower)}] .. [{row(p.position_upper)}] rad")
        lines.append(f"    velocity [{row(p.velocity)}] rad/s, acceleration [{row(p.acceleration)}] rad/s^2, "
                     f"jerk [{row(p.jerk)}] rad/s^3")  # fmt: skip
        if not all(np.all(np.isfinite(getattr(p, k))) for k in ("velocity", "acceleration", "jerk")):
            lines.append("    (inf: this controller checks none; plan applies the robot's [limits] there)")
        if p.velocity_bound is not None:
            b = p.velocity_bound
            bound = f"dq_offset [{row(b.dq_offset)}], ddq_dec [{row(b.ddq_dec)}]"
            lines.append(f"    position-dependent velocity: {bound}")
        if p.torque_rate is not None:
            lines.append(f"    torque rate [{row(p.torque_rate)}] N m/s")
        if p.ignore_speed is not None:
            lines.append(f"    ignores a target implying more than {p.ignore_speed:g} rad/s")
        if p.lookahead_time is not None:
            lines.append(f"    servoj lookahead_time {p.lookahead_time:g} s, gain {p.gain:g}")
        if p.rate_limiter is not None:
            lines.append(f"    rate limiter (rate_limiter = true): {p.rate_limiter.source}")
        for key, text in p.sources.items():
            lines.append(f"    source ({key}): {text}")
    lines.append("plant (robot.toml [plant], a scenario's [plant] preset = \"realistic\"):")
    plant = {k: v for k, v in spec.plant.items() if k not in ("sources", "identified_friction")}
    if not plant:
        lines.append("  none")
    for key, value in plant.items():
        lines.append(f"  {key} = {value}")
        lines.append(f"    source: {spec.plant.get('sources', {}).get(key, '-')}")
    if "sensors" not in plant:  # what the controllers may read: joint_impedance needs more
        lines.append("  sensors: motor encoders only (none declared; `joint_impedance` needs "
                     "link_position and joint_torque)")  # fmt: skip
    return "\n".join(lines)


def cmd_list(args: argparse.Namespace) -> int:
    what = args.what
    if what == "planners":
        from trajsim.planners import registry

        for spec in registry.specs():
            opts = ", ".join(sorted(spec.options)) or "-"
            origin = "" if spec.package == "trajsim" else f"  (from {spec.package})"
            print(one_line(f"{spec.kind:18s} {spec.space:9s} {spec.summary}  [options: {opts}]{origin}"))
        for why in registry.broken().values():  # listed, and the exit code says so
            _err(why)
        if registry.broken():
            return ExitCode.BAD_INPUT
    elif what == "robots":
        from trajsim.robot_spec import find_robot, known_robots

        for name in known_robots():
            spec = find_robot(name)
            interfaces = f"  interfaces {', '.join(spec.interfaces)}" if spec.interfaces else ""
            print(f"{name:10s} {spec.dof} DOF  ee site {spec.ee_site!r}  {spec.mjcf}{interfaces}")
    else:
        from trajsim.scenario.parse import load_scenario

        folder = Path(args.dir)
        if not folder.is_dir():
            raise ScenarioError(str(folder), "--dir", "is not a directory")
        for path in sorted(folder.glob("*.toml")):
            try:
                s = load_scenario(path)
                print(f"{path}: {s.name}")
            except TrajsimError as exc:
                print(f"{path}: INVALID ({exc})")
    return ExitCode.OK


def cmd_view(args: argparse.Namespace) -> int:
    from trajsim.recording.record import view

    try:
        return view(args.file, web=args.web)
    except ValueError as exc:  # its message names the file
        raise TrajsimError(str(exc)) from None


def _numbers(flag: str, text: str | None) -> list[float] | None:
    """A comma-separated list of numbers (`--pose`, `--kp`), or None when the flag is absent."""
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        why = f"must be numbers separated by commas, got {text!r}"
        raise ScenarioError("trajsim modes", flag, why) from None


def _modes_inputs(args: argparse.Namespace):
    """(robot, plant, controller, pose) from `trajsim modes`' arguments; bad input names its flag."""
    from trajsim.controller_config import KINDS, ControllerConfig
    from trajsim.plant.config import PRESETS
    from trajsim.sim.modes import as_run, check_pose, robot_plant
    from trajsim.sim.robot import load_robot

    where = "trajsim modes"
    if not (math.isfinite(args.timestep) and 0 < args.timestep <= 0.05):  # a scenario's [sim] timestep rule
        why = f"must be in (0, 0.05] s, as a scenario's, got {args.timestep}"
        raise ScenarioError(where, "--timestep", why)
    try:
        robot = load_robot(args.robot)
    except ValueError as exc:
        raise ScenarioError(where, "ROBOT", str(exc)) from None
    if args.plant not in PRESETS:
        raise ScenarioError(where, "--plant", f"must be one of {', '.join(PRESETS)}, got {args.plant!r}")
    try:
        plant = robot_plant(robot, args.plant, args.timestep)
    except ValueError as exc:
        flag = "--plant" if "preset" in str(exc) else "--timestep"
        raise ScenarioError(where, flag, str(exc)) from None
    if args.controller not in KINDS:
        why = f"must be one of {', '.join(KINDS)}, got {args.controller!r}"
        raise ScenarioError(where, "--controller", why)
    gains = {k: v for k in ("kp", "kd", "ki") if (v := _numbers(f"--{k}", getattr(args, k))) is not None}
    try:
        controller = ControllerConfig(args.controller, **gains)
        controller.gains(robot.dof)
        as_run(robot, controller, plant, args.timestep)  # a ruled kind's gains need the robot
    except ValueError as exc:
        flag = next((f"--{k}" for k in ("kp", "kd", "ki") if f"`{k}`" in str(exc)), "--controller")
        raise ScenarioError(where, flag, str(exc)) from None
    try:
        pose = check_pose(robot, _numbers("--pose", args.pose))
    except ValueError as exc:
        raise ScenarioError(where, "--pose", str(exc)) from None
    return robot, plant, controller, pose


def cmd_modes(args: argparse.Namespace) -> int:
    from trajsim.sim.modes import arm_modes
    from trajsim.sim.modes_text import loop_text, structure_text

    robot, plant, controller, pose = _modes_inputs(args)
    try:
        found = arm_modes(robot, plant, controller, pose, timestep_s=args.timestep)
    except ValueError as exc:  # the structure unstable at the pose under gravity, say
        raise ScenarioError("trajsim modes", "--pose", str(exc)) from None
    names = robot.spec.joint_names
    print(f"{robot.name}, plant {args.plant}, pose [{', '.join(f'{x:.4g}' for x in pose)}] rad")
    lines = ["Structure: rigid joints (no joint_stiffness), no structural modes"]
    if found.structure is not None:
        lines = structure_text(found.structure, found.structure_gravity, names)
    ruled = None
    if controller.kind == "servo":
        from trajsim.sim.servo import servo_gains

        ruled = servo_gains(robot, controller, plant, args.timestep)
    elif controller.kind == "joint_impedance":
        from trajsim.sim.joint_impedance import impedance_gains

        ruled = impedance_gains(robot, controller, plant)[:2]
    loop = loop_text(found.closed_loop, controller.kind, controller, names, ruled)
    print("\n".join([*lines, "", *loop]))
    return ExitCode.OK


def cmd_bench(args: argparse.Namespace) -> int:
    from trajsim.bench.suite import run_bench

    if args.jobs is not None and args.jobs < 1:
        raise ScenarioError("trajsim bench", "--jobs", f"must be at least 1, got {args.jobs}")
    return run_bench(
        args.paths or ["scenarios"],
        out_dir=args.out,
        baseline=args.baseline,
        jobs=args.jobs,
        tolerance=args.tolerance,
        figures=not args.no_figures,
        recordings="viewer" if args.rrd and args.viewer else args.rrd,
        live=_live_mode("bench", args),
        connect=args.connect or None,
    )


def cmd_sweep(args: argparse.Namespace) -> int:
    from trajsim.sweep.trials import sweep_command

    return sweep_command(args)


def _live_flags(p: argparse.ArgumentParser) -> None:
    """`--connect [URL]`, `--serve`, `--spawn`: stream the recording live (one of them; with or without
    --rrd)."""
    p.add_argument("--connect", nargs="?", const="", default=None, metavar="URL",
                   help="stream to a running Rerun viewer (default: Rerun's, "
                   "rerun+http://127.0.0.1:9876/relay; a port number will do)")  # fmt: skip
    p.add_argument("--serve", action="store_true",
                   help="host the web viewer here and print its address; serves until Ctrl-C after the run")
    p.add_argument("--spawn", action="store_true", help="start the native Rerun viewer (needs a display)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="trajsim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"trajsim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="plan, simulate and measure a scenario; print the table")
    p.add_argument("scenario", help="the scenario file (.toml)")
    p.add_argument("--planner", action="append", metavar="NAME", help="only this planner (repeatable)")
    p.add_argument("--json", metavar="FILE", help="write results as JSON")
    p.add_argument("--rrd", metavar="FILE", help="write a Rerun recording")
    _live_flags(p)
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--wide", action="store_true", help="print every column, whatever the terminal's width")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="compare two results (run --json, bench folders) by the baseline gate")
    p.add_argument("a", metavar="A", help="the baseline: a results JSON, or a bench folder with results.json")
    p.add_argument("b", metavar="B", help="the new results, likewise")
    p.add_argument("--markdown", metavar="FILE", help="also write the comparison as Markdown")
    p.add_argument("--tolerance", action="append", default=[], metavar="[METRIC=]REL",
                   help="relative regression tolerance, as bench --baseline's (default 0.1)")  # fmt: skip
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("plan", help="write a planner's reference (CSV, NPZ or a file a robot reads) without "
                       "simulating; refused if the robot would not take it")  # fmt: skip
    p.add_argument("scenario", help="the scenario file (.toml)")
    p.add_argument("--planner", metavar="NAME", help="planner label (default: the first)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="sample rate (default 1000; franka and urscript stream at the interface's)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="the file to write; its suffix fits --format (csv: .csv or .npz)")
    p.add_argument("--format", default="csv", metavar="FORMAT",
                   help="csv (or .npz), joint-trajectory (ROS 2 JSON), franka, urscript (default csv; "
                   "a Cartesian task: csv only)")
    p.add_argument("--force", action="store_true",
                   help="write it even if it breaks the robot's limits or its interface's acceptance rule")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("bench", help="run scenarios headless in parallel; gate on expectations/baseline")
    p.add_argument("paths", nargs="*", metavar="SCENARIO|DIR",
                   help="scenario files, or folders whose *.toml are run (default: scenarios)")
    p.add_argument("--out", default="bench-out", metavar="DIR",
                   help="folder of results.json, summary.md and each scenario's DIR/<stem>/ "
                   "(default: bench-out)")  # fmt: skip
    p.add_argument("--baseline", metavar="FILE", help="an earlier results.json to compare against")
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="[METRIC=]REL",
        help="relative regression tolerance, for all metrics or one (default 0.1)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip PNG plots and frames")
    p.add_argument(
        "--rrd", action="store_true", help="also write each scenario's Rerun recording, DIR/<stem>/<stem>.rrd"
    )
    p.add_argument(
        "--viewer",
        action="store_true",
        help="with --rrd: screenshot every tab of each recording in the web viewer (headless Chromium), "
        "DIR/<stem>/viewer/, and fail on a pane that draws nothing",
    )
    _live_flags(p)
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="parallel jobs (default: cores)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("sweep", help="randomised trials of a scenario (statistics per planner)")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="the scenario with a [sweep] table (not needed by --replay, --export or --resume "
                   "of a sweep already in --out)")  # fmt: skip
    p.add_argument("--trials", type=int, default=None, metavar="N",
                   help="number of trials (default: [sweep] trials)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="the sweep's seed: trial k draws from (seed, k) (default: the scenario's seed)")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: cores)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="run the trials on Ray: 'local' starts one here, 'auto' or host:port joins a cluster")
    p.add_argument("--out", default="sweep-out", metavar="DIR",
                   help="folder of results.db, stats.json and plots (default: sweep-out)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    p.add_argument("--export", choices=("csv",), default=None,
                   help="also write DIR/results.csv, one row per trial and planner; of a sweep already in "
                   "--out, without running it again")  # fmt: skip
    p.add_argument("--replay", type=int, default=None, metavar="K",
                   help="write trial K of the sweep in --out as a scenario, DIR/trial_K.toml")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("validate", help="check scenario files (or folders of them) without simulating")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO|DIR", help="scenario files, folders of *.toml")
    p.add_argument("--strict", action="store_true",
                   help="also refuse (exit 1) what `plan` would refuse: limits and the robot's acceptance")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("list", help="list planners, robots or scenarios")
    p.add_argument("what", nargs="?", default="planners", choices=("planners", "robots", "scenarios"),
                   help="what to list (default: planners)")
    p.add_argument("--dir", default="scenarios", help="folder for `list scenarios` (default: scenarios)")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("modes", help="the arm's modes at a pose: motors held, and under a controller")
    p.add_argument("robot", metavar="ROBOT", help="a shipped robot or an MJCF with its robot.toml")
    p.add_argument("--pose", metavar="Q1,Q2,...", help="joint angles in rad (default: the robot's home)")
    p.add_argument("--plant", default="realistic", metavar="ideal|realistic", help="default realistic")
    p.add_argument("--controller", default="computed_torque", metavar="KIND", help="default computed_torque")
    for gain, default in (("kp", 400), ("kd", 40), ("ki", 0)):
        why = f"one gain or one per joint (default {default}; servo and joint_impedance: their rule)"
        p.add_argument(f"--{gain}", metavar="G[,G...]", help=why)
    p.add_argument("--timestep", type=float, default=0.001, metavar="S", help="physics step (default 0.001)")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("show", help="show a robot's limits, interfaces and plant values with their sources")
    p.add_argument("what", choices=("robot",), help="what to show: a robot")
    p.add_argument("name", metavar="NAME",
                   help="a shipped robot (`trajsim list robots`), or an MJCF with its robot.toml")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("view", help="open a Rerun recording")
    p.add_argument("file", metavar="FILE.rrd", help="a Rerun recording (`trajsim run --rrd`)")
    p.add_argument(
        "--web", action="store_true", help="serve it to a browser with Rerun's web viewer (no display needed)"
    )
    p.set_defaults(func=cmd_view)
    parser.commands = sub.choices  # the command parsers, for errors that name their command
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.commands[args.command].unrecognized(extra)
    try:
        return args.func(args)
    except ScenarioError as exc:
        if exc.path.startswith("trajsim "):  # a flag of a command, not a field of a file
            _err(f"{exc.field}: {exc.message}" if exc.field else exc.message, exc.path)
        else:
            _err(str(exc))
        return ExitCode.BAD_INPUT
    except TrajsimError as exc:
        _err(str(exc))
        return ExitCode.BAD_INPUT
    except KeyboardInterrupt:
        _err("interrupted")
        return ExitCode.INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
