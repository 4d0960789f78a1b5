r"""Joint time series and timeline events for a Rerun recording, all sent as columns.

One entity per (planner, quantity, joint), so that a per-joint plot is just the
entities of its joint: `{r}/joints/{quantity}/{joint}` holds, per logged sample,
two `Scalars` instances, the reference (0) and the simulation (1), styled by one
`SeriesLines` with an entry each (named "{planner} ref" and "{planner}"); where the
two have different times (a reference torque computed at fewer samples) they are the
children `.../{joint}/ref` and `.../{joint}/actual`. Also per joint: `{r}/joints/tracking_error/{joint}`
($q_{ref} - q$, rad) with its child `window` (the residual-vibration window, two
lines at the error's least and greatest value there, named as the planner: one legend
entry each), and with elastic joints `{r}/joints/deflection/{joint}` ($q - q_{motor}$,
rad). The limits, shared by all planners, are `/limits/{quantity}/{joint}`: two rows
spanning the run, an instance per finite bound (lower, upper; both named "limit", one
legend entry), absent for a joint without the limit.

Why so: the viewer applies a `SeriesLines.visible_series` default or override to
every instance of an entity alike (its first value), so no view can pick joint j
out of a (T, dof) series; the alternative, a component mapping per (plot, entity)
in the blueprint, costs two blueprint entities each (~600 for a 3-planner Panda
layout, ~0.1 s to write). Every series is sent in one `send_record_batch` per
distinct times (`recording.columns.send_scalars`): Rerun splits it into one chunk
per entity itself, so the entity count costs rows, not Python calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
import rerun as rr

from trajsim.limits import KINDS, JointLimits
from trajsim.metrics.smoothness import sim_jerk
from trajsim.metrics.vibration import settle_start
from trajsim.metrics.violations import SATURATION_TOLERANCE
from trajsim.recording.columns import send_scalars, send_static, time_column
from trajsim.recording.geometry import entity_part
from trajsim.results import Event, PlannerResult
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.log import SimLog
from trajsim.sim.robot import Robot

QUANTITIES = KINDS
"""Plotted per joint, reference against simulation (units rad, rad/s, rad/s^2, rad/s^3, N m)."""

_TORQUE_REF_SAMPLES = 1000
Series = dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]
"""`{quantity: {"ref" | "actual": (times (T,), values (T, dof))}}`."""
_LIMIT_RGB = (220, 30, 30)
# Planner colours (a colour-blind-safe palette); the reference is the same hue, lighter and thinner.
_PALETTE = ((0, 114, 178), (230, 159, 0), (0, 158, 115), (204, 121, 167), (86, 180, 233), (213, 94, 0))


def planner_rgb(index: int, *, reference: bool = False) -> tuple[int, int, int]:
    """Colour of planner number `index` in plots; the reference is blended halfway to white."""
    rgb = np.array(_PALETTE[index % len(_PALETTE)], dtype=float)
    if reference:
        rgb = 0.5 * (rgb + 255.0)
    r, g, b = (round(float(c)) for c in rgb)
    return r, g, b


def reference_torque_and_path(
    robot: Robot, t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Reference torque $\tau = M(q)\ddot q + c(q, \dot q)$ and end-effector path, for a
    result that does not carry them (`PlannerResult.reference_tau` / `reference_ee_pos`).

    Evaluated at <= 1000 evenly spaced samples (`trajsim.sim.dynamics.reference_dynamics`);
    a plot or a drawn path needs no more.

    Returns:
        (times (K,), torque (K, dof) in N m, end-effector positions (K, 3) in m, world frame).
    """
    rows = np.unique(np.linspace(0, t.shape[0] - 1, min(t.shape[0], _TORQUE_REF_SAMPLES)).astype(int))
    torque, path = reference_dynamics(robot, q[rows], qd[rows], qdd[rows])
    return t[rows], torque, path


def _log_of(result: PlannerResult) -> SimLog:
    if result.log is None:
        raise ValueError(f"`result` {result.label!r} has no log")
    return result.log


def logged_series(result: PlannerResult) -> Series:
    """The part of `joint_series` that is in the log as it stands (nothing to compute)."""
    log = _log_of(result)
    t = log.t
    return {
        "position": {"ref": (t, log.q_ref), "actual": (t, log.q)},
        "velocity": {"ref": (t, log.qd_ref), "actual": (t, log.qd)},
        "acceleration": {"ref": (t, log.qdd_ref), "actual": (t, log.qdd)},
        "torque": {"actual": (t, log.tau)},
    }


def derived_series(result: PlannerResult, robot: Robot) -> tuple[Series, np.ndarray]:
    """The part of `joint_series` that is computed (both jerks and the reference torque), and the
    reference's end-effector path (K, 3) that comes with the torque (`reference_torque_and_path`).

    Both jerks are the ones the metrics measure, so the plots show what the
    table reads: the reference's with its steps counted (`result.reference_jerk`;
    else the exact `reference.qddd`, else `sim_jerk` of `qdd_ref`), the
    simulation's `sim_jerk(t, qdd)`.
    """
    log = _log_of(result)
    t = log.t
    ref = result.reference
    if result.reference_jerk is not None and ref is not None:
        jerk_ref = (ref.t, result.reference_jerk)
    elif ref is not None and len(ref) >= 2:
        jerk_ref = (ref.t, ref.qddd)
    else:
        jerk_ref = (t, sim_jerk(t, log.qdd_ref))
    jerk_sim = sim_jerk(t, log.qdd)
    if result.reference_tau is not None and result.reference_ee_pos is not None:
        t_ref, torque_ref, path = t, result.reference_tau, result.reference_ee_pos  # measured in the run
    else:
        t_ref, torque_ref, path = reference_torque_and_path(robot, t, log.q_ref, log.qd_ref, log.qdd_ref)
    series = {"jerk": {"ref": jerk_ref, "actual": (t, jerk_sim)}, "torque": {"ref": (t_ref, torque_ref)}}
    return series, path


def joint_series(result: PlannerResult, robot: Robot) -> Series:
    """`{quantity: {"ref" | "actual": (times (T,), values (T, dof))}}` of one planner's run, every quantity.

    The reference is what the controller was given (`log.*_ref`), see
    `logged_series` and `derived_series`.
    """
    series = {q: dict(v) for q, v in logged_series(result).items()}
    for quantity, parts in derived_series(result, robot)[0].items():
        series.setdefault(quantity, {}).update(parts)
    return {q: {"ref": series[q]["ref"], "actual": series[q]["actual"]} for q in QUANTITIES}


def limit_bounds(limits: JointLimits, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bound per joint of `quantity` (inf where unlimited)."""
    if quantity == "position":
        return limits.position_lower, limits.position_upper
    upper = limits.magnitude(quantity)
    return -upper, upper


@lru_cache(maxsize=256)
def series_style(
    colors: tuple[tuple[int, int, int], ...], names: tuple[str, ...], widths: tuple[float, ...]
) -> rr.SeriesLines:
    """Line style of a joint series entity, an entry per instance (reference, simulation).

    Cached: a planner's styles repeat for every quantity and joint, and building the
    archetype costs ~8x sending a built one.
    """
    return rr.SeriesLines(colors=list(colors), names=list(names), widths=list(widths))


def _pair_style(index: int, label: str) -> rr.SeriesLines:
    """A planner's reference and simulation lines, named as the end-effector tab names its own
    ("x ref", "x"): "{planner} ref" (lighter, thinner) and the planner's name, so the first
    plot's legend stays narrow and leaves most of that plot's lines in view."""
    return series_style((planner_rgb(index, reference=True), planner_rgb(index)),
                        (f"{label} ref", label), (1.0, 1.5))  # fmt: skip


def _one_style(index: int, label: str, *, reference: bool = False) -> rr.SeriesLines:
    return series_style((planner_rgb(index, reference=reference),), (label,), (1.0 if reference else 1.5,))


def joint_entity(root: str, quantity: str, joint: str) -> str:
    """The entity of one joint's `quantity` series: `{root}/joints/{quantity}/{joint}`, path-safe."""
    return f"{root}/joints/{quantity}/{entity_part(joint)}"


def joint_parts(joints: Sequence[str]) -> list[str]:
    """The joints' entity-path segments; raises ValueError when two collide once made path-safe."""
    parts = [entity_part(j) for j in joints]
    if len(set(parts)) != len(parts):
        raise ValueError(f"joint names collide as entity paths: {list(joints)}")
    return parts


class JointBatches:
    """Per-joint series gathered by their times and sent in one record batch per distinct times,
    with every entity's style in one static batch (`recording.columns.send_scalars`/`send_static`)."""

    def __init__(self) -> None:
        self._by_times: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
        self._styles: dict[str, rr.AsComponents] = {}

    def add(self, entity: str, t: np.ndarray, values: np.ndarray, style: rr.AsComponents) -> None:
        """`values` (T, n) or (T,) at times `t` (T,) on `entity`, drawn in `style`."""
        for times, entities in self._by_times:
            if t is times or (t.shape == times.shape and np.array_equal(t, times)):
                entities[entity] = values
                break
        else:
            self._by_times.append((t, {entity: values}))
        self._styles[entity] = style

    def add_joints(
        self, entities: Sequence[str], t: np.ndarray, values: np.ndarray, style: rr.AsComponents
    ) -> None:
        """`values` (T, dof) or (T, dof, n): joint j's on `entities[j]`."""
        columns = np.ascontiguousarray(np.moveaxis(values, 1, 0))  # each joint's rows contiguous
        for entity, column in zip(entities, columns, strict=True):
            self.add(entity, t, column, style)

    def send(self, rec: rr.RecordingStream) -> None:
        send_static(rec, self._styles)
        for t, entities in self._by_times:
            send_scalars(rec, t, entities)
        self._by_times, self._styles = [], {}


def log_joint_series(
    rec: rr.RecordingStream, root: str, index: int, label: str, joints: Sequence[str], series: Series
) -> None:
    """Every quantity of `series` (part or all of `joint_series`, each with "ref" and "actual"),
    an entity per joint (`joint_entity`): instance 0 the reference, 1 the simulation.

    Where reference and simulation have different times (a reference torque at fewer
    samples), they go to the joint entity's children `ref` and `actual` instead.
    `index` picks the planner's colour, `label` its legend name.
    """
    batches, parts = JointBatches(), joint_parts(joints)
    for quantity, pair in series.items():
        (t_ref, ref), (t_sim, sim) = pair["ref"], pair["actual"]
        entities = [f"{root}/joints/{quantity}/{p}" for p in parts]
        if t_ref is t_sim or (t_ref.shape == t_sim.shape and np.array_equal(t_ref, t_sim)):
            pairs = np.empty((len(parts), t_sim.shape[0], 2))  # joint-major: one copy, no transpose after
            pairs[..., 0], pairs[..., 1] = ref.T, sim.T
            for entity, rows in zip(entities, pairs, strict=True):
                batches.add(entity, t_sim, rows, _pair_style(index, label))
            continue
        batches.add_joints([f"{e}/ref" for e in entities], t_ref, ref,
                           _one_style(index, f"{label} ref", reference=True))  # fmt: skip
        batches.add_joints([f"{e}/actual" for e in entities], t_sim, sim,
                           _one_style(index, label))  # fmt: skip
    batches.send(rec)


def log_unshaped(
    rec: rr.RecordingStream, root: str, index: int, label: str, joints: Sequence[str], result: PlannerResult
) -> None:
    """A shaped planner's reference before shaping, per joint on the position plot's child
    `{root}/joints/position/{joint}/unshaped` (named "{planner} unshaped", thin, the reference's
    hue): in the same plot as the shaped reference the controller was given. Nothing without one."""
    if result.unshaped_reference is None or result.log is None:
        return
    batches, parts = JointBatches(), joint_parts(joints)
    entities = [f"{joint_entity(root, 'position', p)}/unshaped" for p in parts]
    style = series_style((planner_rgb(index, reference=True),), (f"{label} unshaped",), (0.75,))
    batches.add_joints(entities, result.log.t, result.unshaped_reference, style)
    batches.send(rec)


def is_elastic(log: SimLog) -> bool:
    """Whether `log` has a motor side apart from its link side (elastic joints): a rigid arm's
    `q_motor` is None or the very array `q` (`SimLog`)."""
    return log.q_motor is not None and log.q_motor is not log.q


def settle_window(result: PlannerResult) -> int | None:
    """Index of the log's first sample in the residual-vibration window (from the reference's
    nominal end, `metrics.duration_s`, to the log's end; `metrics.vibration`), or None
    without metrics or when the log ends before it."""
    log = result.log
    if result.metrics is None or log is None or log.steps == 0:
        return None
    k0 = settle_start(log.t, result.metrics.duration_s)
    return k0 if k0 < log.steps else None


def log_joint_errors(
    rec: rr.RecordingStream, root: str, index: int, label: str, joints: Sequence[str], result: PlannerResult
) -> None:
    """Per joint: the tracking error `q_ref - q` (rad) at the log's times; the residual-vibration
    window as two lines over it at the error's least and greatest value there (their distance
    is the joint's peak-to-peak `residual_vibration_rad` reads); and with elastic joints the
    deflection `q - q_motor` (rad, link minus motor side)."""
    log = _log_of(result)
    batches, parts = JointBatches(), joint_parts(joints)
    error = log.q_ref - log.q
    entities = [f"{root}/joints/tracking_error/{p}" for p in parts]
    batches.add_joints(entities, log.t, error, _one_style(index, label))
    k0 = settle_window(result)
    if k0 is not None:
        window = error[k0:]
        bounds = np.stack([np.tile(window.min(axis=0), (2, 1)), np.tile(window.max(axis=0), (2, 1))], axis=-1)
        # Named as the planner's error line: the legend shares one entry between series of one
        # name, so the first plot's legend lists the planners only and covers less of its data.
        style = series_style((planner_rgb(index, reference=True),) * 2, (label, label), (2.0, 2.0))
        batches.add_joints([f"{e}/window" for e in entities], log.t[[k0, -1]], bounds, style)
    if is_elastic(log):
        entities = [f"{root}/joints/deflection/{p}" for p in parts]
        batches.add_joints(entities, log.t, log.q - log.q_motor, _one_style(index, label))
    batches.send(rec)


def log_limits(
    rec: rr.RecordingStream, limits: JointLimits, joints: Sequence[str], span_s: tuple[float, float]
) -> None:
    """Each quantity's finite limits as two-row constant series over `span_s` on
    `/limits/{quantity}/{joint}`, an instance per finite bound (lower, upper; `limit_bounds`);
    nothing for a joint without the limit."""
    t = np.array(span_s, dtype=float)
    batches, parts = JointBatches(), joint_parts(joints)
    for quantity in QUANTITIES:
        lower, upper = (np.asarray(b, dtype=float) for b in limit_bounds(limits, quantity))
        for j, part in enumerate(parts):
            # one name for both: the legend shares one entry between items of the same name
            bounds = [(b[j], "limit") for b in (lower, upper) if np.isfinite(b[j])]
            if not bounds:
                continue
            values, names = zip(*bounds, strict=True)
            style = series_style((_LIMIT_RGB,) * len(names), tuple(names), (1.0,) * len(names))
            batches.add(f"/limits/{quantity}/{part}", t, np.tile(values, (2, 1)), style)
    batches.send(rec)


def _joints_outside(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Mask of the joints (columns of `values` (T, dof)) with a sample outside [lower, upper]; NaN is not.

    Reductions along axis 0 of a narrow (T, dof) array run ~30x slower per
    element than over a flat one, so a flat check answers the usual "nothing
    outside" case, and only otherwise are the columns reduced (transposed).
    """
    if values.size == 0:
        return np.zeros(values.shape[1], dtype=bool)
    if values.max() <= upper.min() and values.min() >= lower.max():  # False when NaN: checked below
        return np.zeros(values.shape[1], dtype=bool)
    columns = np.ascontiguousarray(values.T)
    return (np.fmax.reduce(columns, axis=1) > upper) | (np.fmin.reduce(columns, axis=1) < lower)


def limit_events(series: Series, robot: Robot) -> list[Event]:
    """The first time each joint leaves each limit, in reference and in simulation, and the first
    time each joint's applied torque saturates (it is clamped at its limit, never beyond it)."""
    events: list[Event] = []
    for quantity in QUANTITIES:
        lower, upper = limit_bounds(robot.limits, quantity)
        for which, source in (("ref", "reference"), ("actual", "simulation")):
            t, values = series[quantity][which]
            if quantity == "torque" and which == "actual":
                # At the limit, as `metrics.saturated_time` counts it.
                lower, upper = lower * (1.0 - SATURATION_TOLERANCE), upper * (1.0 - SATURATION_TOLERANCE)
            leaves = _joints_outside(values, lower, upper)
            for j in np.flatnonzero(leaves):
                column = values[:, j]
                k = int(np.argmax((column > upper[j]) | (column < lower[j])))
                bound = upper[j] if column[k] > upper[j] else lower[j]
                if quantity == "torque" and which == "actual":
                    text = f"simulation: {robot.spec.joint_names[j]} torque saturated at {column[k]:.4g} N m"
                    events.append(Event(float(t[k]), "saturation", text))
                    continue
                text = (
                    f"{source}: {robot.spec.joint_names[j]} {quantity} {column[k]:.4g} "
                    f"beyond limit {bound:.4g} (first violation)"
                )
                events.append(Event(float(t[k]), "limit_violation", text))
    return events


def log_events(rec: rr.RecordingStream, root: str, events: list[Event]) -> None:
    """Events as `TextLog` rows at their times on `{root}/events`, in time order."""
    if not events:
        return
    events = sorted(events, key=lambda e: e.time_s)
    level = {"divergence": "ERROR", "failure": "ERROR", "limit_violation": "WARN", "saturation": "WARN",
             "acceptance": "ERROR"}  # fmt: skip
    rec.send_columns(
        f"{root}/events",
        [time_column(np.array([e.time_s for e in events]))],
        rr.TextLog.columns(
            text=[f"[{e.kind}] {e.text}" for e in events], level=[level.get(e.kind, "INFO") for e in events]
        ),
    )
