r"""Time-optimal jerk-limited (double-S, 7-segment) profiles with multi-joint synchronisation.

Biagiotti & Melchiorri (2008, sec. 3.4) give the double-S profile between
rest or moving states; their iteration for non-zero boundary velocities
(shrinking the acceleration until a profile fits) is not time-optimal. Here
the 1-DOF problem is solved exactly (see `_profiles`): a velocity
change :math:`v_0 \to x`, a cruise, a change :math:`x \to v_f`, with every
branch's polynomial roots, including the profiles that first move away from
the goal (x of the other sign) that non-zero boundary velocities can need.
Durations agree with ruckig's to ~1e-10 (tests/planners/test_jerk_limited.py).
Small batches (`_sync.SCALAR_MAX_ROWS`) skip the batched root solver when every row is at
rest at both ends (closed forms of `_scalar`) or moving with a displacement far enough that
no duration is blocked (`_scalar_moving`, plain floats): same profiles, a fraction of the cost.
One two-waypoint motion goes through `_one_motion`, the same in floats end to end, which also
plans near joints (`_scalar_near`) for the duration the others set.

Synchronisation (option `sync`):

- ``"time"`` (default): every joint ends at the earliest common duration
  that all of them can reach. With non-zero boundary velocities a joint may
  be unable to take certain durations longer than its optimum (blocked
  intervals); the common duration skips them. The reachable durations
  and the stretched profiles come from `_reach`: for a fixed
  duration the reachable displacements form an interval bounded by two
  cruise-family profiles, and a displacement inside it is met by blending
  their jerks (a profile with acceleration plateaus below the limit, which
  the cruise family alone lacks; ruckig's step-2 shapes cover the same set).
- ``"phase"``: one normalised profile :math:`s(t): 0 \to 1` on the straight
  line :math:`q_0 + s\,\Delta`; boundary velocities must be collinear with
  :math:`\Delta`, else `PlannerError` (never a silent fallback to time sync).

More than two waypoints are chained: one synchronised segment per pair,
passing each interior waypoint at its `task.velocities` row when the task
gives velocities, else at the velocities option `via_velocities` picks:
``"zero"`` (at rest, the default), ``"heuristic"`` or ``"optimal"``
(`double_s._via`). `task.times` is ignored: the profile times itself (option
`duration` fixes the total duration of a two-waypoint motion instead).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from trajsim.errors import PlannerError
from trajsim.limits import JointLimits
from trajsim.planners._jerk_segments import position_range, union_pieces
from trajsim.planners.double_s import _one_motion as one_
from trajsim.planners.double_s import _sync as sync_
from trajsim.planners.double_s import _via as via_
from trajsim.planners.registry import register
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

SYNC_MODES = ("time", "phase")
_MARGIN = 1e-14
"""Limits are shrunk by this relative margin so that rounding never reads as a violation."""
_MIN_DURATION_S = 1e-9
"""A motion from rest to the same point at rest lasts 0 s; it is returned as a hold this long."""


class JerkLimitedTrajectory(PiecewisePolynomial):
    """A `PiecewisePolynomial` (cubic pieces) that also says how its joints were synchronised."""

    __slots__ = ("_sync_mode",)

    def __init__(self, breakpoints: ArrayLike, coefficients: ArrayLike, sync_mode: str) -> None:
        super().__init__(breakpoints, coefficients)
        self._sync_mode = sync_mode

    def _with_sync(self, sync_mode: str) -> JerkLimitedTrajectory:
        self._sync_mode = sync_mode
        return self

    @property
    def sync_mode(self) -> str:
        """ "time" or "phase"."""
        return self._sync_mode


def _limit_vectors(limits: JointLimits, dof: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if limits.dof != dof:
        raise ValueError(f"`limits` has {limits.dof} joints for a task with {dof}")
    out = [np.asarray(getattr(limits, name), float) for name in ("velocity", "acceleration", "jerk")]
    # One test for the common case: (v + a) @ j of positive limits is finite only if every limit is
    # (an overflow goes to the per-array test, which decides); three tests cost a sizeable part of
    # planning one small motion.
    if not np.isfinite((out[0] + out[1]) @ out[2]):
        for name, v in zip(("velocity", "acceleration", "jerk"), out, strict=True):
            if not np.isfinite(v).all():
                raise ValueError(f"`{name}` limits must be finite for double_s, got {v.tolist()}")
    return out[0], out[1], out[2]


def plan_segment(q0, q1, v0, v1, vmax, amax, jmax, *, sync: str = "time", duration: float | None = None):
    """Breakpoints and coefficients (4, m, dof) of one synchronised state-to-state motion.

    Raises:
        ValueError: `duration` shorter than the fastest synchronised motion or blocked.
        PlannerError: phase synchronisation impossible.
    """
    q0, q1, v0, v1 = (np.asarray(a, float) for a in (q0, q1, v0, v1))
    vmax, amax, jmax = (np.asarray(x, float) * (1.0 - _MARGIN) for x in (vmax, amax, jmax))
    v0, v1 = np.clip(v0, -vmax, vmax), np.clip(v1, -vmax, vmax)
    delta = q1 - q0
    if sync == "phase":
        if not np.any(delta != 0.0):
            if np.any(v0 != 0.0) or np.any(v1 != 0.0):
                raise PlannerError(
                    "phase synchronisation impossible: zero displacement with "
                    "non-zero boundary velocities; use sync = 'time'"
                )
            rows = sync_._Rows(*(np.zeros(1) for _ in range(4)), np.ones(1), np.ones(1))
        else:
            s0, s1, lim = sync_.phase_problem(delta, v0, v1, vmax, amax, jmax)
            rows = sync_._Rows(np.ones(1), np.array([s0]), np.array([s1]), *(np.array([x]) for x in lim))
    else:
        rows = sync_._Rows(delta, v0, v1, vmax, amax, jmax)
    t_min = _MIN_DURATION_S if duration is None else float(duration)
    t, optimum = sync_.sync_durations(rows, 1, t_min=np.array([t_min]))
    t = float(t[0])
    if duration is not None and not t <= duration * (1 + 1e-12):
        fastest = float(sync_.sync_durations(rows, 1)[0][0])
        why = "shorter than the fastest motion" if duration < fastest else "in a blocked interval"
        raise ValueError(f"`duration` {duration} s is {why}; the next reachable duration is {t:.9g} s")
    if duration is not None:
        t = float(duration)
    durations, jerks = sync_.profiles_for(rows, np.full(rows.D.size, t), optimum)
    if sync == "phase":
        durations = np.repeat(durations, delta.size, axis=0)
        jerks = delta[:, None] * jerks
    return union_pieces(q0, v0, np.zeros_like(q0), durations, jerks, t)


def _validated(task: JointTask, limits: JointLimits, sync: str, duration: float | None,
               via_velocities: str = "zero"):
    if sync not in SYNC_MODES:
        raise ValueError(f"`sync` must be one of {SYNC_MODES}, got {sync!r}")
    if via_velocities not in via_.VIA_MODES:
        raise ValueError(f"`via_velocities` must be one of {via_.VIA_MODES}, got {via_velocities!r}")
    if duration is not None:
        if task.waypoints.shape[0] != 2:
            raise ValueError(f"`duration` needs exactly 2 waypoints, got {task.waypoints.shape[0]}")
        if not np.isfinite(duration) or duration <= 0.0:
            raise ValueError(f"`duration` must be positive and finite, got {duration}")
    vmax, amax, jmax = _limit_vectors(limits, task.dof)
    if task.accelerations is not None and np.any(task.accelerations != 0.0):
        raise ValueError(
            f"`accelerations` must be zero at every waypoint for double_s, got {task.accelerations.tolist()}"
        )
    if task.velocities is None:  # at rest: within the (positive) limits
        return np.zeros_like(task.waypoints), vmax, amax, jmax
    vel = task.velocities
    over = np.abs(vel) > vmax * (1 + 1e-12)
    if over.any():
        i, j = np.argwhere(over)[0]
        raise ValueError(
            f"`velocities` row {i}: {limits.joint(j)} is {vel[i, j]} rad/s, above the "
            f"velocity limit {vmax[j]} rad/s: no profile exists"
        )
    return vel, vmax, amax, jmax


@register(
    "double_s",
    options=("sync", "duration", "via_velocities"),
    summary="time-optimal jerk-limited 7-segment (double-S) profile; joints synchronised",
)
def double_s(
    task: JointTask,
    limits: JointLimits,
    *,
    sync: str = "time",
    duration: float | None = None,
    via_velocities: str = "zero",
) -> JerkLimitedTrajectory:
    """Time-optimal double-S motion through `task.waypoints` within `limits`.

    Args:
        task: waypoints (N, dof); `velocities` rows are the boundary (and via)
            velocities, zero by default; accelerations must be zero.
        limits: finite velocity, acceleration and jerk limits; position limits
            are checked exactly (`PiecewisePolynomial.range`).
        sync: "time" or "phase" (see the module docstring).
        duration: a fixed total duration (s) instead of the time optimum, two waypoints only.
        via_velocities: "zero", "heuristic" or "optimal": the velocities at the interior
            waypoints when the task gives none (`double_s._via`). "optimal" keeps, of the
            optimised, the heuristic and the rest velocities, the fastest whose motion stays
            in the joint range.

    Raises:
        ValueError: bad limits, options, velocities above the limit, unreachable `duration`.
        PlannerError: phase sync impossible, or the motion leaves the joint range.
    """
    vel, vmax, amax, jmax = _validated(task, limits, sync, duration, via_velocities)
    wp = task.waypoints
    if task.velocities is not None or via_velocities == "zero" or wp.shape[0] < 3:
        return _chain(task, limits, vel, vmax, amax, jmax, sync, duration)
    if via_velocities == "heuristic":
        return _chain(task, limits, via_.heuristic(wp, vmax, amax, jmax), vmax, amax, jmax, sync, duration)
    gentle = via_.heuristic(wp, vmax, amax, jmax)
    best = via_.optimal(wp, vmax, amax, jmax, gentle)
    candidates = [best, via_.repaired(wp, best, gentle, vmax, amax, jmax), gentle, vel]
    if sync == "phase":  # phase sync needs collinear via velocities: only rest is safe
        candidates = [vel]
    order = np.argsort(via_.sync_total(wp, candidates, vmax, amax, jmax), kind="stable")
    first_error = None
    for i in order:
        try:
            return _chain(task, limits, candidates[i], vmax, amax, jmax, sync, duration)
        except PlannerError as exc:  # leaves the joint range: the next fastest candidate
            first_error = first_error or exc
    raise first_error


def _chain(task: JointTask, limits: JointLimits, vel, vmax, amax, jmax, sync, duration):
    """One segment per pair of waypoints, passing each at its row of `vel`; position limits checked."""
    wp = task.waypoints
    pieces = lengths = None
    if sync == "time" and duration is None:  # every segment in one batched solve
        if wp.shape[0] == 2:  # one motion: in floats where `_one_motion` takes it
            pieces, lengths = _one_pieces(wp, vel, vmax, amax, jmax) or (None, None)
        if pieces is None:
            pieces = _batch_pieces(wp[:-1], wp[1:], vel[:-1], vel[1:], vmax, amax, jmax)
    else:
        pieces = [plan_segment(wp[k], wp[k + 1], vel[k], vel[k + 1], vmax, amax, jmax,
                               sync=sync, duration=duration) for k in range(wp.shape[0] - 1)]
    if len(pieces) == 1:
        x, c = pieces[0]
    else:
        xs, cs, t0 = [], [], 0.0
        for k, (x, c) in enumerate(pieces):
            xs.append(x[:-1] + t0 if k < wp.shape[0] - 2 else x + t0)
            cs.append(c)
            t0 += float(x[-1])
        x, c = np.concatenate(xs), np.concatenate(cs, axis=1)
    _check_range(wp, vel, x, c, limits, lengths)
    if len(pieces) > 1:  # a chain's breakpoints are offset by sums: checked as any others
        return JerkLimitedTrajectory(x, c, sync)
    if not np.isfinite(c).all():  # finite by construction: this guards that promise
        raise PlannerError("double_s built non-finite cubic pieces (a bug: please report the task)")
    return JerkLimitedTrajectory._unchecked(x, c)._with_sync(sync)


def _check_range(wp: np.ndarray, vel: np.ndarray, x: np.ndarray, c: np.ndarray, limits: JointLimits,
                 lengths: list[float] | None = None) -> None:
    """Raise `PlannerError` if the motion leaves the joint range (beyond 1e-9 of rounding).

    `lengths`: bounds on each joint's path length (rad) of a two-waypoint motion, when known.
    """
    lower, upper = limits.position_lower, limits.position_upper
    moving = vel.any()
    if not moving and _inside_at_rest(wp, lower, upper):
        return
    if lengths is not None and _inside_by_length(wp, lengths, lower, upper):
        return
    tol = 1e-9 * (1.0 + np.abs(wp).max())
    if not moving:
        # At rest at every waypoint each segment's velocity keeps one sign (0 -> x -> 0, x of the
        # displacement's sign), so the positions stay between the waypoints: the range is exact.
        lo, hi = wp.min(axis=0), wp.max(axis=0)
    else:
        lo, hi = _outer_range(x, c)
    out = (lo < lower - tol) | (hi > upper + tol)
    if moving and out.any():  # the outer bound touches a limit: the exact range decides
        lo, hi = position_range(x, c)
        out = (lo < lower - tol) | (hi > upper + tol)
    if out.any():
        j = int(np.argmax(out))
        raise PlannerError(
            f"double_s leaves the joint range of {limits.joint(j)}: reaches [{lo[j]:.6g}, {hi[j]:.6g}] rad, "
            f"limits [{lower[j]:.6g}, {upper[j]:.6g}] rad"
        )


def _inside_at_rest(wp: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """`_check_range`'s test of a motion at rest at every waypoint, in floats: for a small motion a
    handful of array calls cost more than the loop."""
    rows = wp.tolist()
    tol = 1e-9 * (1.0 + max(max(map(abs, row)) for row in rows))
    lows, highs = [lo - tol for lo in lower.tolist()], [hi + tol for hi in upper.tolist()]
    return all(lo <= q <= hi for row in rows for q, lo, hi in zip(row, lows, highs, strict=True))


def _inside_by_length(wp: np.ndarray, lengths: list[float], lower: np.ndarray, upper: np.ndarray) -> bool:
    r"""Whether a two-waypoint motion stays inside the limits by its path lengths L, in floats.

    From :math:`q(t) = q_0 + \int_0^t v`, :math:`q \le q_0 + \int \max(v, 0) = q_0 + (D + L)/2`
    and :math:`q \ge q_0 + (D - L)/2`: when these are inside (with a margin for rounding),
    so is the motion, and `_check_range`'s exact test would say so; else that test decides.
    """
    (q0, q1) = rows = wp.tolist()
    tol = 1e-9 * (1.0 + max(abs(q) for row in rows for q in row))
    for a, b, length, lo, hi in zip(q0, q1, lengths, lower.tolist(), upper.tolist(), strict=True):
        margin = 1e-12 * (1.0 + abs(a) + length)
        low, high = a + 0.5 * ((b - a) - length), a + 0.5 * ((b - a) + length)
        if low - margin < lo - tol or high + margin > hi + tol:
            return False
    return True


def _one_pieces(wp: np.ndarray, vel: np.ndarray, vmax, amax, jmax) -> tuple[list, list[float]] | None:
    """`_batch_pieces` of one two-waypoint motion, solved in floats (`_one_motion`), and its joints' path
    length bounds; None where it does not apply (the batch path then decides)."""
    (q0, q1), (v0, v1) = wp.tolist(), vel.tolist()
    got = one_.plan(q0, q1, v0, v1, vmax.tolist(), amax.tolist(), jmax.tolist(), 1.0 - _MARGIN,
                    _MIN_DURATION_S)
    if got is None:
        return None
    t, v0c, durations, jerks, lengths = got
    return [union_pieces(wp[0], v0c, 0.0, durations, jerks, t)], lengths


def _outer_range(x: np.ndarray, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Bounds (dof,) containing the range of cubic pieces, in half the array operations of `position_range`.

    On a piece of width h, :math:`q(t)` is the chord between its end values plus
    :math:`t (t - h) (c_2 + c_3 (t + h))`, at most :math:`h^2 (|c_2| + 2 h |c_3|) / 4` in size:
    when these bounds are inside the limits, the motion is too.
    """
    c3, c2, c1, c0 = coeffs
    h = np.diff(x)[:, None]
    end = c0 + h * (c1 + h * (c2 + h * c3))
    bow = 0.25 * h * h * (np.abs(c2) + 2.0 * h * np.abs(c3))
    return (np.minimum(c0, end) - bow).min(axis=0), (np.maximum(c0, end) + bow).max(axis=0)


def batch_min_durations(q0, q1, v0, v1, vmax, amax, jmax) -> np.ndarray:
    """Time-optimal durations (s) of independent 1-DOF problems, broadcast, vectorised."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in (q0, q1, v0, v1, vmax, amax, jmax)))
    b = [np.broadcast_to(np.asarray(a, float), shape).ravel() for a in (q0, q1, v0, v1, vmax, amax, jmax)]
    return sync_.min_durations(b[1] - b[0], *b[2:]).reshape(shape)


def batch_sync_durations(q0, q1, v0, v1, vmax, amax, jmax) -> np.ndarray:
    """Time-synchronised durations (s) of a batch of multi-joint problems, all (N, dof) -> (N,)."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in (q0, q1, v0, v1, vmax, amax, jmax)))
    if len(shape) != 2:
        raise ValueError(f"batch arrays must broadcast to (N, dof), got {shape}")
    b = [np.broadcast_to(np.asarray(a, float), shape).ravel() for a in (q0, q1, v0, v1, vmax, amax, jmax)]
    rows = sync_._Rows(b[1] - b[0], *b[2:])
    return sync_.sync_durations(rows, shape[0])[0]


def batch_double_s(q0, q1, v0, v1, vmax, amax, jmax) -> list[JerkLimitedTrajectory]:
    """Time-synchronised trajectories of a batch of two-waypoint problems, all (N, dof) -> N.

    Durations and segment profiles of the whole batch are solved in one vectorised call, as in
    `batch_sync_durations`; only the assembly of each problem's cubic pieces loops. There are
    no position limits among the arguments, so none are checked (`double_s` checks them).

    Raises:
        ValueError: arrays that do not broadcast to (N, dof), or a boundary velocity above its limit.
    """
    shape = np.broadcast_shapes(*(np.shape(a) for a in (q0, q1, v0, v1, vmax, amax, jmax)))
    if len(shape) != 2:
        raise ValueError(f"batch arrays must broadcast to (N, dof), got {shape}")
    q0, q1, v0, v1, vmax, amax, jmax = (
        np.broadcast_to(np.asarray(a, float), shape) for a in (q0, q1, v0, v1, vmax, amax, jmax)
    )
    for name, v in (("v0", v0), ("v1", v1)):
        if np.any(np.abs(v) > vmax * (1 + 1e-12)):
            raise ValueError(
                f"`{name}` exceeds the velocity limit: max |{name}| / vmax = "
                f"{float(np.max(np.abs(v) / vmax))}"
            )
    return [JerkLimitedTrajectory._unchecked(x, c)._with_sync("time")
            for x, c in _batch_pieces(q0, q1, v0, v1, vmax, amax, jmax)]


def _batch_pieces(q0, q1, v0, v1, vmax, amax, jmax) -> list[tuple[np.ndarray, np.ndarray]]:
    """Breakpoints and cubic coefficients of `batch_double_s`'s problems, checked float arrays.

    q0, q1, v0, v1 are (N, dof); the limits (N, dof) or (dof,) (repeated per problem). Plain array
    arithmetic rather than `np.broadcast_arrays` and `np.clip`: for one small motion their Python
    overhead is a sizeable part of the plan.
    """
    n, dof = q0.shape

    def rows_of(x):
        x = x * (1.0 - _MARGIN)
        return x.ravel() if x.size == n * dof else np.tile(x, n)

    vm, am, jm = rows_of(vmax), rows_of(amax), rows_of(jmax)
    v0c = np.minimum(np.maximum(v0.ravel(), -vm), vm)
    v1c = np.minimum(np.maximum(v1.ravel(), -vm), vm)
    rows = sync_._Rows((q1 - q0).ravel(), v0c, v1c, vm, am, jm)
    t, optimum = sync_.sync_durations(rows, n, t_min=np.full(n, _MIN_DURATION_S))
    durations, jerks = sync_.profiles_for(rows, np.repeat(t, dof), optimum)
    a0 = np.zeros(dof)
    return [union_pieces(q0[g], v0c[g * dof:(g + 1) * dof], a0, durations[g * dof:(g + 1) * dof],
                         jerks[g * dof:(g + 1) * dof], float(t[g])) for g in range(n)]
