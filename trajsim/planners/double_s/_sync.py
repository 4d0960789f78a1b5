r"""Batched double-S planning in physical units: time optimum, time sync, phase sync.

Rows are independent 1-DOF problems (a batch of problems times their joints,
flattened). Units are normalised per row so that :math:`a_{max} = j_{max} = 1`:
time by :math:`a/j`, velocity by :math:`a^2/j`, position by :math:`a^3/j^2`,
which keeps the polynomials of `_poly` well conditioned.
"""

from __future__ import annotations

import numpy as np

from trajsim.errors import PlannerError
from trajsim.planners.double_s import _profiles as prof
from trajsim.planners.double_s import _reach as reach
from trajsim.planners.double_s import _scalar as scalar
from trajsim.planners.double_s import _scalar_moving as moving
from trajsim.planners.double_s._poly import middle_bound

SCALAR_MAX_ROWS = 64
"""Batches of at most this many rows, each at rest at both ends (`_scalar`) or moving with a far
displacement (`_scalar_moving`), take the scalar path: below it the batch solver's fixed cost of numpy
calls outweighs a loop over floats."""


class _Rows:
    """Normalised 1-DOF rows (each field (N,))."""

    def __init__(self, D, v0, vf, vmax, amax, jmax) -> None:
        self.tu = amax / jmax
        self.vu = amax * amax / jmax
        self.pu = self.vu * self.tu
        self.D, self.v0, self.vf, self.vmax = D / self.pu, v0 / self.vu, vf / self.vu, vmax / self.vu
        self.amax, self.jmax = amax, jmax
        self.v0_phys, self.vf_phys = v0, vf
        self._scalar_ok: bool | None = None  # every moving row far (`scalar`), worked out on first use

    def scalar(self) -> bool:
        """Whether the scalar path applies: few rows, each at rest at both ends or far (`_scalar_moving`)."""
        if self.D.size > SCALAR_MAX_ROWS:
            return False
        if self._scalar_ok is None:
            rest = (self.v0 == 0.0) & (self.vf == 0.0)
            self._scalar_ok = bool(rest.all()) or all(
                moving.is_far(d, a, b, vm)
                for d, a, b, vm in zip(*(x[~rest].tolist() for x in (self.D, self.v0, self.vf, self.vmax)),
                                       strict=True)
            )
        return self._scalar_ok


def min_durations(D, v0, vf, vmax, amax, jmax) -> np.ndarray:
    """Time-optimal durations (s) of independent rows, (N,)."""
    r = _Rows(*np.broadcast_arrays(*(np.asarray(a, float).ravel() for a in (D, v0, vf, vmax, amax, jmax))))
    return prof.min_time(r.D, r.v0, r.vf, r.vmax)[2] * r.tu


def _reachable(r: _Rows, idx, roots):
    """Reachable-duration intervals (s) of rows `idx` whose sorted roots are `roots`.

    Adds [g(0), inf) when x = 0 is a root: a hold at zero velocity that `solve` may not resolve.
    """
    D, v0, vf = r.D[idx], r.v0[idx], r.vf[idx]
    lo, hi = reach.reachable_intervals(D, v0, vf, r.vmax[idx], roots)
    zero = np.zeros_like(D)
    hold = np.abs(prof.change_distance(zero, v0, vf) - D) <= 1e-12 * (1 + np.abs(D))
    g0 = np.where(hold, prof.change_time(zero, v0, vf), np.nan)
    tu = r.tu[idx, None]
    lo = np.concatenate([lo, g0[:, None]], axis=1) * tu
    hi = np.concatenate([hi, np.where(hold, np.inf, np.nan)[:, None]], axis=1) * tu
    return lo, hi


def sync_durations(r: _Rows, groups: int, t_min=None, max_rounds: int = 20):
    r"""Earliest common duration (s) per group of rows, respecting blocked intervals.

    Rows are laid out group-major: row ``g * dof + d``. Starting from the
    slowest row's optimum (or `t_min`), each row moves to its next reachable
    duration and the group takes their maximum, until nothing moves.

    Only some rows can have blocked durations; the others reach every duration
    from their optimum on, so they never move the group and their intervals
    are not built at all. Those are the rows at rest at both ends, the rows
    without roots of f(x) = D (`_reach`: D stays on one side of f), and the rows with D beyond
    `middle_bound`: their one root :math:`x^*` has f < D on :math:`(0, x^*)`
    and f > D beyond, so :math:`[g(x^*), \infty)` is all they reach.
    """
    if r.scalar():  # rest rows and far moving rows reach every duration from their optimum on
        opt = _scalar_optimum(r)
        if opt is not None:
            x, tc, t_opt = opt
            t_opt = t_opt * r.tu
            t = t_opt.reshape(groups, -1).max(axis=1)
            return (t if t_min is None else np.maximum(t, t_min)), (x, tc, t_opt)
    # One set of values at +-vmax and one root solve serve the optimum and the intervals.
    ends = prof.cruise_ends(r.v0, r.vf, r.vmax)
    idx, roots = prof.solve_sparse(r.D, r.v0, r.vf, r.vmax, ends[1])
    x, tc, t_opt = prof.min_time(r.D, r.v0, r.vf, r.vmax, (idx, roots), ends)
    t_opt = t_opt * r.tu
    t = t_opt.reshape(groups, -1).max(axis=1)
    if t_min is not None:
        t = np.maximum(t, t_min)
    mid = middle_bound(r.v0[idx], r.vf[idx], ends[1][idx])[0]
    maybe = ((r.v0[idx] != 0.0) | (r.vf[idx] != 0.0)) & (np.abs(r.D[idx]) <= mid)
    idx, roots = idx[maybe], roots[maybe]
    if idx.size == 0:
        return t, (x, tc, t_opt)
    lo, hi = _reachable(r, idx, roots)
    dof = r.D.size // groups
    group = idx // dof
    for _ in range(max_rounds):
        nxt = t.copy()
        np.maximum.at(nxt, group, prof.next_feasible(lo, hi, t[group]))
        if np.all(nxt <= t * (1 + 1e-13)):
            break
        t = nxt
    return t, (x, tc, t_opt)


def profiles_for(r: _Rows, t_rows, optimum):
    """Segment durations and jerks (N, K) of every row for durations `t_rows` (s).

    Rows whose optimum already has that duration keep it (exactly); the
    others are solved for the fixed duration, by a cruise profile (K = 7)
    or, where none has it, by a blend of the two extreme ones (`_reach`,
    K = 14 for the whole batch then, zero-padded). Raises `PlannerError` for a
    row whose duration is not reachable.
    """
    if r.scalar():
        out = _scalar_profiles(r, t_rows, optimum)
        if out is not None:
            return out
    x, tc, t_opt = optimum
    fixed = np.abs(t_rows - t_opt) > 1e-12 * np.maximum(t_rows, 1.0)
    gaps = np.zeros(0, int)
    if np.any(fixed):
        idx = np.nonzero(fixed)[0]
        xf, tcf = prof.fixed_time(r.D[idx], r.v0[idx], r.vf[idx], r.vmax[idx], t_rows[idx] / r.tu[idx])
        x, tc = x.copy(), tc.copy()
        x[idx], tc[idx] = xf, tcf
        # No cruise profile has this duration: the durations between need sub-limit plateaus.
        gaps = idx[np.isnan(xf)]
    if gaps.size:
        _check_reachable(r, gaps, t_rows[gaps])
        x[gaps], tc[gaps] = 0.0, t_rows[gaps] / r.tu[gaps]
    durations, jerks = prof.segments_normalised(x, tc, r.v0, r.vf, r.tu, r.jmax)
    if gaps.size:
        g = gaps
        units = (r.tu[g], r.vu[g], r.pu[g], r.amax[g], r.jmax[g], r.v0_phys[g], r.vf_phys[g])
        dur_b, jerk_b = reach.blend(r.D[g], r.v0[g], r.vf[g], r.vmax[g], t_rows[g] / r.tu[g], units)
        width = dur_b.shape[1]
        durations = np.pad(durations, ((0, 0), (0, width - durations.shape[1])))
        jerks = np.pad(jerks, ((0, 0), (0, width - jerks.shape[1])))
        durations[g], jerks[g] = dur_b, jerk_b
    return durations, jerks


def _scalar_optimum(r: _Rows):
    """Time optima (x, Tc, T), normalised, by `_scalar` and `_scalar_moving`; None if one gives up."""
    out = []
    for d, a, b, vm in zip(r.D.tolist(), r.v0.tolist(), r.vf.tolist(), r.vmax.tolist(), strict=True):
        got = scalar.rest_min_time(d, vm) if a == 0.0 and b == 0.0 else moving.min_time(d, a, b, vm)
        if got is None:
            return None
        out.append(got)
    return tuple(np.array(a) for a in zip(*out, strict=True))


def _scalar_profiles(r: _Rows, t_rows, optimum):
    """`profiles_for` by `_scalar` and `_scalar_moving`; None if one row has no profile there."""
    fixed = (np.abs(t_rows - optimum[2]) > 1e-12 * np.maximum(t_rows, 1.0)).tolist()
    durations, jerks = [], []
    cols = (r.D, r.v0, r.vf, r.vmax, r.tu, r.jmax, t_rows)
    for i, (x, tc, d, a, b, vm, tu, jm, t) in enumerate(
            zip(optimum[0].tolist(), optimum[1].tolist(), *(c.tolist() for c in cols), strict=True)):
        if fixed[i]:
            rest = a == 0.0 and b == 0.0
            got = scalar.rest_fixed_time(d, vm, t / tu) if rest else moving.fixed_time(d, a, b, vm, t / tu)
            if got is None:
                return None
            x, tc = got
        dur, jerk = scalar.segments_between(x, tc, a, b, tu, jm)
        durations.append(dur)
        jerks.append(jerk)
    return np.array(durations), np.array(jerks)


def _check_reachable(r: _Rows, idx, t_rows) -> None:
    """Raise `PlannerError` unless every row `idx` can take its duration `t_rows` (s)."""
    has, roots = prof.solve_sparse(r.D[idx], r.v0[idx], r.vf[idx], r.vmax[idx])
    full = np.full((idx.size, max(roots.shape[1], 1)), np.nan)
    full[has, : roots.shape[1]] = roots
    lo, hi = _reachable(r, idx, full)
    ok = prof.next_feasible(lo, hi, t_rows) <= t_rows * (1 + 1e-9)
    if not np.all(ok):
        bad = idx[~ok][0]
        raise PlannerError(
            f"no jerk-limited profile of duration {t_rows[~ok][0]:.9g} s exists for row {bad} "
            f"(blocked by its boundary velocities)"
        )


def phase_problem(delta, v0, vf, vmax, amax, jmax):
    r"""The normalised path problem :math:`s: 0 \to 1` of a straight joint-space line.

    :math:`q = q_0 + s\,\Delta`, so :math:`\dot q = \dot s \Delta`: boundary path
    velocities must satisfy :math:`v = \dot s \Delta` for one scalar, and each
    limit of s is the tightest :math:`L_i / |\Delta_i|`. Raises `PlannerError`
    when the boundary velocities are not collinear with the displacement.
    """
    moving = np.abs(delta) > 0.0
    dd = float(delta @ delta)
    speeds = []
    for name, v in (("start", v0), ("goal", vf)):
        s = float(v @ delta) / dd
        if np.linalg.norm(v - s * delta) > 1e-9 * (1.0 + np.linalg.norm(v)):
            raise PlannerError(
                f"phase synchronisation impossible: the {name} velocity {v.tolist()} is not "
                f"collinear with the displacement {delta.tolist()}; use sync = 'time'"
            )
        speeds.append(s)
    lim = [float(np.min(L[moving] / np.abs(delta[moving]))) for L in (vmax, amax, jmax)]
    return speeds[0], speeds[1], lim
