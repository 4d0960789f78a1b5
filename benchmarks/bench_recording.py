"""Cost of a Rerun recording against the simulation it records: Panda, 10 s at 1 kHz, three planners.

The peer is the simulation itself (`trajsim.sim.simulation`, computed torque).
Two targets: the marginal cost of logging a planner (`Recording.add`) at most
10 % of its simulation time, and the fixed cost of a file (opening; at `close`
the limits, the layout, the flush and the footer)
at most 60 ms. Two ways to count the recording, both printed:

- streamed (the target's number): what `trajsim run --rrd` spends recording.
  The run is timed as `trajsim run` does it (per planner: simulate, measure
  the reference, then `Recording.add`), and the recording's cost is the time
  inside the recorder: `add` plus opening and `close` (the layout, then
  waiting for the encoder to finish the last planner and the file). Rerun's
  encoder thread compresses one planner's series while the next simulates;
  whether that slows the rest of the run is checked by comparing the rest of
  a recorded run with a run without one (medians: the difference of two
  ~0.5 s runs is within their noise).
- after the fact: `write_recording` of three finished results, nothing to hide
  behind (a recording written from saved results).

A longer run (`LONG_S`) shows how the ratio moves with run length. Two
numbers say how much of the recorder's time is Rerun's own: the time inside
the `RecordingStream` calls of a streamed run (timed by wrapping them), and the
floor Rerun sets: a file holding only the 1 kHz
float64 joint series (the bulk of the bytes), each sent once as a (T, dof)
column, with nothing computed, no geometry and no blueprint. Every time is
the best of `REPEATS` runs, since the machine is shared and a single run
measures the neighbours as much as the code.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from time import perf_counter

import numpy as np
import rerun as rr

from trajsim.limits import JointLimits
from trajsim.planners.polynomial import cubic, quintic, septic
from trajsim.recording.columns import scalars_column, time_column
from trajsim.recording.record import Recording, write_recording
from trajsim.results import PlannerResult
from trajsim.sim.controllers import ControllerConfig
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.log import POSE_RATE_HZ
from trajsim.sim.robot import Robot, load_robot
from trajsim.sim.simulation import simulate
from trajsim.task import JointTask
from trajsim.trajectory import Sample, Trajectory

DURATION_S = 10.0
LONG_S = 40.0  # a second, longer run: how the ratio moves with run length
SETTLE_S = 1.0
TARGET_RATIO = 0.10  # marginal: Recording.add / simulation, per planner
TARGET_FIXED_S = 0.060  # fixed: opening and closing one file
REPEATS = 5
RUN_REPEATS = 9  # whole runs, compared by their medians
CONTROLLER = ControllerConfig("computed_torque", kp=400.0, kd=40.0)


def _series_only(path: Path, results: list[PlannerResult]) -> None:
    """The floor: every planner's 1 kHz (T, dof) series from the log, one `send_columns` each."""
    rec = rr.RecordingStream("trajsim_bench")
    rec.save(path)
    for r in results:
        log = r.log
        if log is None:
            continue
        index = [time_column(log.t)]
        arrays = (log.q, log.qd, log.qdd, log.q_ref, log.qd_ref, log.qdd_ref, log.tau, log.q_ref - log.q)
        for k, values in enumerate((*arrays, log.qdd, log.qdd)):  # + the two jerks' worth of bytes
            rec.send_columns(f"/{r.label}/{k}", index, scalars_column(values))
    rec.flush()
    rec.disconnect()


_STREAM_CALLS = ("__init__", "save", "send_recording_name", "log", "send_columns", "send_blueprint", "flush",
                 "disconnect")  # fmt: skip


@contextlib.contextmanager
def _inside_rerun() -> Iterator[list[float]]:
    """Time spent inside `rr.RecordingStream`'s methods (outermost calls only) while the block runs, in s.

    Wrapping the methods, rather than profiling, keeps the run at full speed;
    archetype constructors (`rr.SeriesLines(...)`) are not counted, so this is
    a lower bound on Rerun's share.
    """
    spent, depth = [0.0], [0]
    originals = {name: getattr(rr.RecordingStream, name) for name in _STREAM_CALLS}

    def timed(method: Callable) -> Callable:
        def call(self, *args, **kwargs):
            if depth[0]:
                return method(self, *args, **kwargs)
            depth[0] += 1
            start = perf_counter()
            try:
                return method(self, *args, **kwargs)
            finally:
                spent[0] += perf_counter() - start
                depth[0] -= 1

        return call

    for name, method in originals.items():
        setattr(rr.RecordingStream, name, timed(method))
    try:
        yield spent
    finally:
        for name, method in originals.items():
            setattr(rr.RecordingStream, name, method)


def _planners(robot: Robot, duration_s: float) -> list[tuple[str, Trajectory]]:
    """Cubic, quintic and septic moves of `duration_s - SETTLE_S` seconds on the Panda."""
    goal = robot.home + np.array([0.8, 0.5, 0.4, 0.5, 0.3, 0.3, -0.5])
    task = JointTask(np.vstack([robot.home, goal]), times=np.array([0.0, duration_s - SETTLE_S]))
    unlimited = JointLimits.unlimited(robot.dof)
    return [(name, make(task, unlimited)) for name, make in (("cubic", cubic), ("quintic", quintic),
                                                             ("septic", septic))]  # fmt: skip


def _simulation_s(
    robot: Robot, planners: list[tuple[str, Trajectory]], duration_s: float, repeats: int
) -> float:
    """Sum over the planners of the best simulation time of `repeats`."""
    total = 0.0
    for _, trajectory in planners:
        best = np.inf
        for _ in range(repeats):
            t0 = perf_counter()
            simulate(robot, trajectory, CONTROLLER, duration_s=duration_s)
            best = min(best, perf_counter() - t0)
        total += best
    return total


def _measured(
    robot: Robot, name: str, trajectory: Trajectory, duration_s: float = DURATION_S
) -> PlannerResult:
    """Simulate and measure one planner as `trajsim run` hands it to the recorder."""
    log = simulate(robot, trajectory, CONTROLLER, duration_s=duration_s, pose_rate_hz=POSE_RATE_HZ)
    held = trajectory.sample(np.minimum(log.t, trajectory.duration))  # at rest after its end
    reference = Sample(log.t, held.q, held.qd, held.qdd, held.qddd)  # at the log's times, as in a run
    tau_ref, ee_ref = reference_dynamics(robot, reference.q, reference.qd, reference.qdd)
    return PlannerResult(name, name, "ok", reference=reference, log=log,
                         reference_tau=tau_ref, reference_ee_pos=ee_ref)  # fmt: skip


def _run(
    robot: Robot, planners: list[tuple[str, Trajectory]], path: Path | None, duration_s: float = DURATION_S
) -> tuple[float, float, float]:
    """(wall time of a whole run, time inside `Recording.add`, inside opening and `close`).

    No recording when `path` is None.
    """
    start = perf_counter()
    recording = Recording(path, scenario_name="bench", robot=robot) if path is not None else None
    fixed_s, add_s = perf_counter() - start, 0.0
    for name, trajectory in planners:
        result = _measured(robot, name, trajectory, duration_s)
        if recording is not None:
            t0 = perf_counter()
            recording.add(result)
            add_s += perf_counter() - t0
    if recording is not None:
        t0 = perf_counter()
        recording.close("bench")
        fixed_s += perf_counter() - t0
    return perf_counter() - start, add_s, fixed_s


def _best_s(write: Callable[[Path], object], paths: list[Path]) -> float:
    """Best wall time of `write(path)` over `paths` (a new file each time, as a run writes)."""
    best = np.inf
    for path in paths:
        start = perf_counter()
        write(path)
        best = min(best, perf_counter() - start)
    return best


def main() -> dict:
    """Simulate three planners, record them, and compare the recording time with the simulation time."""
    os.environ.setdefault("CI", "1")  # keeps Rerun's analytics pipeline off
    robot = load_robot("panda")
    planners = _planners(robot, DURATION_S)
    sim_s = _simulation_s(robot, planners, DURATION_S, REPEATS)
    with tempfile.TemporaryDirectory() as tmp:
        bare, rest, adds, fixed = [], [], [], []
        for k in range(RUN_REPEATS):  # interleaved, so both see the same neighbours
            bare.append(_run(robot, planners, None)[0])
            wall, add, open_close = _run(robot, planners, Path(tmp) / f"stream{k}.rrd")
            rest.append(wall - add - open_close)
            adds.append(add)
            fixed.append(open_close)
        add_s, fixed_s = min(adds), min(fixed)
        inside, shares = [], []
        for k in range(REPEATS):
            with _inside_rerun() as spent:
                recorder_s = sum(_run(robot, planners, Path(tmp) / f"inside{k}.rrd")[1:])
            inside.append(spent[0])
            shares.append(spent[0] / recorder_s)
        inside_s, share = min(inside), float(np.median(shares))
        calls_s = add_s + fixed_s
        results = [_measured(robot, name, trajectory) for name, trajectory in planners]
        paths = [Path(tmp) / f"bench{k}.rrd" for k in range(REPEATS)]
        after_s = _best_s(
            lambda p: write_recording(p, scenario_name="bench", robot=robot, results=results), paths
        )
        size_mb = paths[0].stat().st_size / 1e6
        floors = [Path(tmp) / f"floor{k}.rrd" for k in range(REPEATS)]
        floor_s = _best_s(lambda p: _series_only(p, results), floors)
        floor_mb = floors[0].stat().st_size / 1e6
        long_planners = _planners(robot, LONG_S)
        long_sim_s = _simulation_s(robot, long_planners, LONG_S, 2)
        long_s = min(
            sum(_run(robot, long_planners, Path(tmp) / f"long{k}.rrd", LONG_S)[1:]) for k in range(3)
        )
    ratio = calls_s / sim_s
    bare_s, rest_s = float(np.median(bare)), float(np.median(rest))
    steps = results[0].log.steps if results[0].log is not None else 0
    slower = rest_s / bare_s - 1.0
    hidden = "hides behind the simulation" if slower <= 0.02 else f"slows the rest by {slower:.0%}"
    print(f"simulation: {sim_s:.3f} s for 3 x {steps} steps (7 DOF, 1 kHz), best of {REPEATS}")
    print(
        f"streamed:   {calls_s:.3f} s inside the recorder: {add_s:.3f} s in add (3 planners, "
        f"{add_s / sim_s:.3f} x simulation), {fixed_s:.3f} s opening and closing the {size_mb:.1f} MB file"
    )
    print(
        f"            rest of the run {rest_s:.3f} s with the recording, {bare_s:.3f} s without "
        f"(medians of {RUN_REPEATS}): the encoder's work {hidden}"
    )
    print(
        f"            inside Rerun's RecordingStream calls: {inside_s:.3f} s = {inside_s / sim_s:.3f} x "
        f"simulation (best of {REPEATS}), {share:.0%} of the recorder's time (median)"
    )
    print(
        f"after:      {after_s:.3f} s write_recording of finished results, {after_s / sim_s:.3f} x simulation"
    )
    print(
        f"floor:      {floor_s:.3f} s, {floor_mb:.1f} MB: the joint series alone, "
        f"{floor_s / sim_s:.3f} x simulation"
    )
    print(
        f"longer run: {LONG_S:.0f} s simulated in {long_sim_s:.3f} s, {long_s:.3f} s inside the recorder "
        f"= {long_s / long_sim_s:.3f} x simulation"
    )
    marginal = add_s / sim_s
    verdict = "within" if marginal <= TARGET_RATIO else "OVER"
    print(f"marginal: logging a planner / simulating it = {marginal:.3f} ({verdict} the "
          f"{TARGET_RATIO:.0%} target)")  # fmt: skip
    verdict = "within" if fixed_s <= TARGET_FIXED_S else "OVER"
    print(f"fixed:    opening and closing a file = {fixed_s * 1e3:.1f} ms ({verdict} the "
          f"{TARGET_FIXED_S * 1e3:.0f} ms target)")  # fmt: skip
    print(f"(all in: recording / simulation = {ratio:.3f})")
    return {
        "marginal_ratio": marginal,
        "target_marginal_ratio": TARGET_RATIO,
        "fixed_s": fixed_s,
        "target_fixed_s": TARGET_FIXED_S,
        "simulation_s": sim_s,
        "ratio": ratio,
        "recorder_s": calls_s,
        "recorder_add_s": add_s,
        "recorder_add_ratio": add_s / sim_s,
        "recorder_open_close_s": fixed_s,
        "inside_rerun_s": inside_s,
        "inside_rerun_ratio": inside_s / sim_s,
        "inside_rerun_share": share,
        "run_rest_with_recording_s": rest_s,
        "run_without_recording_s": bare_s,
        "after_the_fact_s": after_s,
        "after_the_fact_ratio": after_s / sim_s,
        "file_mb": size_mb,
        "series_only_s": floor_s,
        "series_only_mb": floor_mb,
        "series_only_ratio": floor_s / sim_s,
        "steps_per_planner": steps,
        "long_run_s": LONG_S,
        "long_run_simulation_s": long_sim_s,
        "long_run_recorder_s": long_s,
        "long_run_ratio": long_s / long_sim_s,
        "repeats": REPEATS,
        "run_repeats": RUN_REPEATS,
    }


if __name__ == "__main__":
    main()
