"""Rerun recording of a run: every planner's arm, paths, joint plots and events in one `.rrd` file.

`Recording` takes each planner's result as soon as it is measured, so Rerun's
encoder thread compresses one planner's series while the next one simulates
(`trajsim run` streams this way); `write_recording` records finished results.
With a `live` sink the same stream also goes to a Rerun viewer as it is made
(`trajsim.recording.live`: `--connect`, `--serve`, `--spawn`).

Everything time-varying is on the `sim_time` timeline (simulated seconds) and is
sent as columns (`send_columns`, or one record batch for many entities); geometry and
styles are static.
Entity paths, with `{p}` the planner's label (made path-safe: other characters
than letters, digits and `_-.` become `_`):

    /scenario                              TextDocument (markdown): name and scenario text
    /metrics                               TextDocument (markdown): the metrics table
    /limits/{quantity}/{joint}             Scalars, an instance per finite bound (lower, upper):
                                           two rows spanning the run (absent without the limit)
    /{p}/status                            TextDocument: kind, status, error
    /{p}/events                            TextLog: disturbances, goal changes, first limit
                                           violation per joint and quantity, first torque
                                           saturation per joint, divergence, failure
    /{p}/events/marker                     Scalars 1.0 at each event time (a timeline marker)
    /{p}/arm/{body}                        Transform3D: body world pose (thinned to pose_rate_hz)
    /{p}/arm/{body}/{geom}_{id}            static Transform3D (pose in body) + shape
    /{p}/ee/path/actual | reference        static LineStrips3D (m, world)
    /{p}/ee/frames                         static Arrows3D: reference frames (Cartesian tasks)
    /{p}/ee/position/actual | ref          Scalars, instances x, y, z (m, float64); ref: the pose
                                           reference, or a joint reference's forward kinematics
    /{p}/ee/position_error_m               Scalars |p_ref - p| (m)
    /{p}/ee/orientation_error_rad          Scalars: rotation angle from reference to simulation
                                           (rad; pose references only)
    /{p}/joints/{quantity}/{joint}         Scalars: instance 0 the reference, 1 the simulation
                                           (every logged sample; children ref | actual where
                                           their times differ), styled by a SeriesLines;
                                           quantity in position, velocity, acceleration, jerk,
                                           torque (rad, rad/s, rad/s^2, rad/s^3, N m)
    /{p}/joints/tracking_error/{joint}     Scalars: q_ref - q (rad)
    /{p}/joints/tracking_error/{joint}/window
                                           Scalars, two rows over the residual-vibration
                                           window (from the reference's end to the log's):
                                           the error's least and greatest value there
    /{p}/joints/deflection/{joint}         Scalars: q - q_motor (rad), elastic joints only

The blueprint (`trajsim.recording.blueprint`) compares planners in place: per
quantity a grid of one plot per joint, each showing every planner's reference
and simulation of that joint and its limits (the entities of that joint); a
tracking-error grid likewise, with each planner's residual-vibration window; with
elastic joints a deflection grid; the 3D arms side by side.

Rerun stores geometry (translations, quaternions, line-strip points) as float32;
every `Scalars` series is float64 (Rerun's `Scalars` type), so the
`ee/position` series carry the exact values.

Analytics (read in rerun 0.41's source; 0.47's CLI also has `rerun analytics disable`): the
analytics pipeline stays off when `CI` is set (re_analytics native/pipeline.rs). Rerun's event list
(re_analytics event.rs) holds no event for SDK logging or file sinks: events come
from the viewer (viewer_started, open_recording, ...), the `rerun` CLI
(cli_command_invoked, e.g. `rerun rrd verify`), the web-viewer server
(serve_wasm) and the crash handler the SDK installs (crash-panic/-signal, only on
a crash). So writing a file should send nothing (read in the source, not
observed on the network); set `CI=1` anyway for the CLI and the viewer.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
import uuid
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from time import perf_counter
from types import TracebackType
from typing import Any
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun_bindings as rr_bindings

from trajsim.recording.blueprint import (
    Box,
    Logged,
    TabLayout,
    body_box,
    build_blueprint,
    has_log,
    layout_tabs,
    planner_root,
)
from trajsim.recording.columns import TimeIndex, scalars_column, time_column
from trajsim.recording.geometry import Geometry, arm_geometry, log_arm_geometry, log_body_poses, log_ee
from trajsim.recording.series import (
    derived_series,
    is_elastic,
    limit_events,
    log_events,
    log_joint_errors,
    log_joint_series,
    log_limits,
    log_unshaped,
    logged_series,
)
from trajsim.results import Event, PlannerResult
from trajsim.sim.robot import Robot

APPLICATION_ID = "trajsim"
RRD_MAGIC = b"RRF"
"""The first bytes of every `.rrd` file (Rerun's stream header, "RRF" and a format version)."""


def _markdown(text: str) -> rr.TextDocument:
    return rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN)


def scenario_markdown(name: str, robot_name: str, text: str) -> str:
    """The scenario document: its name, the robot, and the scenario file as a TOML code block.

    The fence is longer than any run of backticks in `text`, so the file shows as it is.
    """
    runs = [len(m) for m in re.findall(r"`+", text)]
    fence = "`" * max(3, max(runs, default=0) + 1)
    body = f"\n\n{fence}toml\n{text.rstrip()}\n{fence}\n" if text.strip() else ""
    return f"# {name}\n\nrobot: `{robot_name}`{body}"


def _log_planner(
    rec: rr.RecordingStream,
    root: str,
    index: int,
    robot: Robot,
    geometry: Geometry,
    result: PlannerResult,
    pose_rate_hz: float,
) -> Logged:
    """One planner: status, series, arm, paths and events; without a log, an error entry only.

    The series the log holds as they are go first, so that Rerun's encoder
    thread works through those bytes while this one computes the derived ones.
    Returns what it logged beyond the joint series (the layout shows views of those only).
    """
    status = f"**{result.label}** ({result.kind}): {result.status}" + (
        f"\n\n{result.error}" if result.error else ""
    )
    rec.log(f"{root}/status", _markdown(status), static=True)
    events: list[Event] = list(result.events)
    log = result.log
    if log is None or log.steps == 0:
        reason = result.error or "no simulation log"
        events.append(Event(0.0, "failure", f"{result.label} has no log ({result.status}): {reason}"))
        log_events(rec, root, events)
        return Logged(events=True, position_error=False)
    times = TimeIndex()
    series = logged_series(result)
    joints = robot.spec.joint_names
    complete = {q: parts for q, parts in series.items() if len(parts) == 2}
    log_joint_series(rec, root, index, result.label, joints, complete)
    log_unshaped(rec, root, index, result.label, joints, result)
    log_joint_errors(rec, root, index, result.label, joints, result)
    log_arm_geometry(rec, root, geometry)
    log_body_poses(rec, root, robot.model, log, pose_rate_hz)
    derived, joint_ref_path = derived_series(result, robot)
    pose_ref = result.pose_reference
    position_error, orientation_error = log_ee(
        rec, root, log, pose_ref, joint_ref_path if pose_ref is None else pose_ref.position, times
    )
    for quantity, parts in derived.items():
        series.setdefault(quantity, {}).update(parts)
    log_joint_series(rec, root, index, result.label, joints, {q: series[q] for q in derived})
    events += limit_events(series, robot)
    if log.diverged_at is not None and not any(e.kind == "divergence" for e in events):
        events.append(Event(float(log.diverged_at), "divergence", log.divergence or "simulation diverged"))
    log_events(rec, root, events)
    # A marker at each event time, so the plots' time cursor can jump to it.
    if events:
        marks = sorted(e.time_s for e in events)
        rec.send_columns(f"{root}/events/marker", [time_column(marks)], scalars_column(np.ones(len(marks))))
    return Logged(bool(events), position_error, orientation_error, deflection=is_elastic(log))


class Recording:
    """One `.rrd` being written: planners are added as they finish, and the file appears on `close`.

    The data goes to a temporary file in the target directory, moved over
    `path` (`os.replace`) by `close` only, so an existing recording is replaced
    only by a complete one; `discard`, or leaving a `with` block without
    `close`, removes it. A planner without a log (failed) is recorded as its
    status and an error entry.

    Args:
        path: the `.rrd` to write; None for none (then `live` is the only sink).
        labels: planner labels known up front, checked now for entity-path
            collisions (each added label is checked again).
        pose_rate_hz: rate of the 3D body poses (the viewer needs no more than
            its frame rate); time series keep every logged sample.
        live: a Rerun sink that gets the same stream as the file (`recording.live.Live.sink`:
            a `GrpcSink` to a viewer, or a `RelayServerSink` this process hosts): each planner
            as it is added, the layout with `close` (a layout per planner would cost ~0.3 s
            and ~1.7 MB each with quickstart's). `close` completes the file and leaves a
            hosted server serving until `stop`.
        application_id: Rerun's application id; the viewer keeps one layout per id, so
            recordings shown side by side in one viewer (`trajsim bench`) need their own.

    Raises:
        ValueError: missing directory, bad `pose_rate_hz`, or labels that
            collide once made path-safe ("a b" and "a_b").

    Attributes:
        tabs: the tabs of the layout `close` wrote (`recording.blueprint.layout_tabs`).
        busy_s: wall time spent inside this recording's calls (opening, `add`,
            `close`) in s: what recording cost the run.
    """

    def __init__(
        self,
        path: str | Path | None,
        *,
        scenario_name: str,
        robot: Robot,
        scenario_text: str = "",
        labels: Iterable[str] = (),
        pose_rate_hz: float = 100.0,
        live: Any = None,
        application_id: str = APPLICATION_ID,
    ) -> None:
        start = perf_counter()
        if path is None and live is None:
            raise ValueError("a recording needs a `path` or a `live` sink")
        self.path = None if path is None else Path(path)
        if not (np.isfinite(pose_rate_hz) and pose_rate_hz > 0.0):
            raise ValueError(f"`pose_rate_hz` must be positive and finite, got {pose_rate_hz!r}")
        if self.path is not None and not self.path.parent.is_dir():
            raise ValueError(f"`path` directory does not exist: {self.path.parent}")
        labels = list(labels)
        roots = [planner_root(label) for label in labels]
        if len(set(roots)) != len(roots):
            raise ValueError(f"planner labels collide as entity paths: {labels}")
        self._robot, self._pose_rate_hz = robot, pose_rate_hz
        self._results: list[PlannerResult] = []
        self._logged: dict[str, Logged] = {}
        self._boxes: list[Box] = []  # the 3D views' framing, a box per drawn planner, taken in `add`
        self.tabs: list[TabLayout] = []
        """The layout's tabs, once `close` wrote it (what `recording.viewer` checks)."""
        self._roots: dict[str, str] = {}
        self._geometry: Geometry | None = None
        self._span: tuple[float, float] | None = None
        self._live = live
        self._serving: rr.RecordingStream | None = None
        self._tmp: Path | None = None
        if self.path is not None:
            # Not tempfile.mkstemp: its 0600 mode would survive os.replace; this name honours the umask.
            self._tmp = self.path.with_name(f".{self.path.name}.{uuid.uuid4().hex}.tmp")
            os.close(os.open(self._tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        # A recording id of its own: the default derives from the process's authkey, which
        # spawned workers share, and recordings with one id merge in a viewer.
        self._rec: rr.RecordingStream | None = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        try:
            if live is None:
                self._rec.save(self._tmp)
            else:
                self._rec.set_sinks(*([] if self._tmp is None else [rr.FileSink(self._tmp)]), live)
            self._rec.send_recording_name(scenario_name)
            self._rec.log("/scenario", _markdown(scenario_markdown(scenario_name, robot.name, scenario_text)),
                          static=True)  # fmt: skip
        except BaseException:
            self.discard()
            raise
        self.busy_s = perf_counter() - start

    def _stream(self) -> rr.RecordingStream:
        if self._rec is None:
            raise ValueError(f"recording {self.path} is already closed")
        return self._rec

    def add(self, result: PlannerResult) -> None:
        """Log one planner's result now; its colour is its position in the order added."""
        start = perf_counter()
        try:
            self._add(self._stream(), result)
        finally:
            self.busy_s += perf_counter() - start

    def _add(self, rec: rr.RecordingStream, result: PlannerResult) -> None:
        root = planner_root(result.label)
        if root in self._roots:
            raise ValueError(
                f"planner label {result.label!r} collides with {self._roots[root]!r} as an entity path"
            )
        if has_log(result) and self._geometry is None:
            self._geometry = arm_geometry(self._robot.model)
        box = body_box(result.log) if has_log(result) else None
        index = len(self._results)
        logged = _log_planner(rec, root, index, self._robot, self._geometry or [], result, self._pose_rate_hz)
        self._logged[result.label] = logged
        self._roots[root] = result.label
        self._results.append(result)
        if box is not None:
            self._boxes.append(box)
        if result.log is not None and result.log.steps > 0:
            first, last = float(result.log.t[0]), float(result.log.t[-1])
            if self._span is not None:
                first, last = min(self._span[0], first), max(self._span[1], last)
            self._span = (first, last)

    def close(self, table_markdown: str = "") -> Path | None:
        """Add the limits, the metrics table and the layout, complete the file, and move it to `path`."""
        rec, start = self._stream(), perf_counter()
        try:
            if self._span is not None:
                log_limits(rec, self._robot.limits, self._robot.spec.joint_names, self._span)
            rec.log("/metrics", _markdown(table_markdown or "_no metrics table_"), static=True)
            # Active, not only default: the viewer keeps the last active layout per application
            # and would show another run's planners (other entity paths) in this one's views.
            layout = build_blueprint(self._robot, self._results, self._logged, self._boxes)
            self.tabs = layout_tabs(self._robot, self._results, self._logged)
            rec.send_blueprint(layout, make_active=True, make_default=True)
            if isinstance(self._live, rr.RelayServerSink):
                rec.flush()
                # Completes the file (its footer), keeping the server: reviewers may still connect.
                rr_bindings.finalize_deferred_sinks(recording=rec.to_native())
                self._serving = rec
            else:
                # Flushes, then closes the file sink, writing the footer, and a viewer's connection
                # (a `flush` before it costs a second wait of ~2 ms for nothing).
                rec.disconnect()
            self._rec = None
            if self._tmp is not None and self.path is not None:
                os.replace(self._tmp, self.path)
        except BaseException:
            self.discard()
            raise
        finally:
            self.busy_s += perf_counter() - start
        return self.path

    def stop(self) -> None:
        """Shut down the server a `RelayServerSink` hosts (`close` leaves it serving)."""
        if self._serving is not None:
            self._serving.disconnect()
            self._serving = None

    def discard(self) -> None:
        """Stop writing and remove the temporary file; an existing file at `path` is left alone."""
        if self._rec is not None:
            self._rec.disconnect()
            self._rec = None
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                self._tmp.unlink()

    def __enter__(self) -> Recording:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._rec is not None:
            self.discard()


class GuardedRecording:
    """A `Recording` whose failure costs the recording only, never the run that feeds it.

    The first exception in `add` or `close` (a bug, a full disk) discards the file, is kept
    in `error` ("Type: message") and passed to `on_error`; later calls do nothing. Leaving
    the `with` block unclosed removes the temporary file, as `Recording` does. `trajsim run`
    and `trajsim bench` stream their planners through one.
    """

    def __init__(
        self,
        recording: Recording | None,
        error: str | None = None,
        on_error: Callable[[str], None] | None = None,
    ) -> None:
        self.recording, self.error, self._on_error = recording, error, on_error
        self.written = False
        """Whether `close` completed the file."""

    @classmethod
    def open(
        cls, path: str | Path, on_error: Callable[[str], None] | None = None, **kwargs: Any
    ) -> GuardedRecording:
        """`Recording(path, **kwargs)`, or, if that raises, a guard that holds only the error."""
        guard = cls(None, on_error=on_error)
        try:
            guard.recording = Recording(path, **kwargs)
        except Exception as exc:  # a bug (or a full disk) in recording must not cost the run
            guard._failed(exc)
        return guard

    def add(self, result: PlannerResult) -> None:
        self._guard(lambda r: r.add(result))

    def close(self, table_markdown: str = "") -> None:
        self.written = self._guard(lambda r: r.close(table_markdown))

    def _guard(self, step: Callable[[Recording], object]) -> bool:
        if self.recording is None or self.error is not None:
            return False
        try:
            step(self.recording)
        except Exception as exc:  # a bug (or a full disk) in recording must not cost the run
            self._failed(exc)
            return False
        return True

    def _failed(self, exc: Exception) -> None:
        self.error = f"{type(exc).__name__}: {exc}"
        if self.recording is not None:
            self.recording.discard()
        if self._on_error is not None:
            self._on_error(self.error)

    def __enter__(self) -> GuardedRecording:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self.recording is not None:
            self.recording.__exit__(kind, exc, tb)


def write_recording(
    path: str | Path,
    *,
    scenario_name: str,
    robot: Robot,
    results: Sequence[PlannerResult],
    scenario_text: str = "",
    table_markdown: str = "",
    pose_rate_hz: float = 100.0,
) -> Path:
    """Write one `.rrd` with every planner of a finished run, atomically; returns the path written.

    See `Recording` for the arguments and errors.
    """
    with Recording(
        path,
        scenario_name=scenario_name,
        robot=robot,
        scenario_text=scenario_text,
        labels=[r.label for r in results],
        pose_rate_hz=pose_rate_hz,
    ) as recording:
        for result in results:
            recording.add(result)
        return recording.close(table_markdown)


def has_display() -> bool:
    """Whether a viewer window can open: macOS, Windows, or an X11 / Wayland display."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def recording_problem(path: Path) -> str | None:
    """Why `path` is not a Rerun recording to open, in words (None when it starts as one does).

    Read here, not left to the viewer: its own error is a window, or a log line of a server.
    """
    if not path.exists():
        return f"{path}: file not found"
    if not path.is_file():
        return f"{path}: is not a file (a recording is one .rrd file)"
    with path.open("rb") as f:
        head = f.read(8)
    if not head:
        return f"{path}: is empty, not a Rerun recording"
    if not head.startswith(RRD_MAGIC):
        return (f"{path}: is not a Rerun recording (a .rrd file starts with the bytes \"RRF\", "
                f"this one with {head[:4]!r})")  # fmt: skip
    return None


class _Terminated(Exception):
    """SIGTERM arrived while `trajsim view --web` served (`_serve_until_stopped`)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise _Terminated


def _serve_until_stopped(command: list[str], env: dict[str, str]) -> int:
    """Run the web viewer's server `command` until it exits or trajsim is stopped, and never
    leave it behind: it runs in a process group of its own (so a terminal's Ctrl-C reaches
    trajsim alone), stopped with that group however trajsim stops. Ctrl-C is how the user is
    told to stop it, so it is a normal end (0, "stopped the viewer"); SIGTERM ends trajsim
    as SIGTERM does (143) once the server is gone, where without its handler Python would die
    at once and leave the server running under init."""
    from trajsim.recording.viewer import stop_group

    process = subprocess.Popen(command, env=env, start_new_session=True)
    main = threading.current_thread() is threading.main_thread()  # signal handlers live there only
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if main else None
    try:
        return process.wait()
    except KeyboardInterrupt:
        stop_group(process)
        print("stopped the viewer", flush=True)
        return 0
    except _Terminated:
        stop_group(process)
        return 128 + signal.SIGTERM
    finally:
        if process.returncode is None:  # anything else that ended the wait
            stop_group(process)
        if main:
            signal.signal(signal.SIGTERM, previous)


def view(path: str | Path, web: bool = False) -> int:
    """Open the recording in the Rerun viewer; returns the viewer's exit code.

    `web`: serve it with the web viewer rerun-sdk bundles instead (`rerun --serve-web`, on
    free ports, all interfaces), print the address to open in a browser, and serve until
    interrupted: for a machine without a display.

    Raises:
        ValueError: `path` is not a recording (`recording_problem`), or there is no display to
            open the native viewer on (the message names `--web`, as `run --spawn`'s names `--serve`).
    """
    path = Path(path)
    problem = recording_problem(path)
    if problem is not None:
        raise ValueError(problem)
    if web:
        from trajsim.recording.viewer import free_port, rerun_cli

        port, grpc = free_port(), free_port()
        proxy = quote(f"rerun+http://127.0.0.1:{grpc}/relay", safe="")
        print(f"serving {path}: open http://127.0.0.1:{port}/?url={proxy} (this machine; from another, "
              "its host name for 127.0.0.1) - Ctrl-C stops", flush=True)  # fmt: skip
        # Every interface: rerun 0.47's `--serve-web` binds 127.0.0.1 unless told (`--bind`).
        command = [str(rerun_cli()), "--serve-web", "--bind", "0.0.0.0", "--web-viewer-port", str(port),
                   "--port", str(grpc), str(path)]  # fmt: skip
        # The CLI's own INFO lines (telemetry, loading, a second URL) are quiet unless asked for:
        # rerun logs at RUST_LOG's level, "info" by default.
        env = {"RUST_LOG": "warn", **os.environ, "CI": "1"}
        return _serve_until_stopped(command, env)
    if not has_display():
        # Refused, not a message and exit 0: a command asked to open a window did not open one.
        raise ValueError(f"{path}: no display to open the Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are "
                         f"unset); serve it to a browser with `trajsim view {path} --web`, or copy it to a "
                         "machine with a display")  # fmt: skip
    # The CLI that ships with the pinned rerun-sdk, so viewer and file versions match.
    return subprocess.run([sys.executable, "-m", "rerun", str(path)], check=False).returncode
