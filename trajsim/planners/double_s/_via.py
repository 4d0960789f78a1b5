r"""Via velocities for a double-S motion through N waypoints without stopping.

`double_s` chains one time-optimal synchronised segment per pair of waypoints;
what it passes each interior waypoint at is chosen here:

- ``"heuristic"``: Biagiotti & Melchiorri's rule (2008, sec. 4.4.1, eq. 4.25)
  per joint: zero where the motion reverses (the slopes
  :math:`d_k = \Delta q_k / T_k` of the adjacent segments differ in sign, or
  one is zero), else their mean. :math:`T_k` is the segment's synchronised
  rest-to-rest duration. Each velocity is then clipped to what both adjacent
  segments can reach from rest: the speed a time-optimal acceleration from
  rest attains over :math:`|\Delta q|` (`reach_from_rest`), so that a segment
  can take the via velocity without first backing away.
- ``"optimal"``: the via velocities minimising the total duration, by
  coordinate descent on the batch evaluator (`optimal`). The objective is
  :math:`\sum_k \max_j t_{kj}`, the per-joint time optima
  :math:`t_{kj}(v_{k-1,j}, v_{kj})` (one `min_durations` call evaluates every
  candidate of a sweep); a via point's joints are chosen jointly, exactly on
  the candidate grid (`_best_combination`). The synchronised duration can
  exceed that maximum (blocked intervals), so the final choice is made on
  true synchronised durations among the optimum, the heuristic and rest.

Feasibility never rests on the optimiser: whatever velocities come out,
`double_s` builds each segment as an exact profile between them (or raises).
"""

from __future__ import annotations

import numpy as np

from trajsim.planners.double_s import _sync as sync_

VIA_MODES = ("zero", "heuristic", "optimal")
_ROUNDS = 6
"""Sweeps of `optimal`: on random Panda tasks 12 shorten the result by 0.02% more, at twice the cost."""
_CAP_MARGIN = 1e-6
"""Relative margin inside `reach_from_rest` of the heuristic's clip."""
_GRID = 9
"""Candidates per joint and via point in one sweep (odd: the current value is the middle one)."""


def reach_from_rest(distance, vmax, amax, jmax) -> np.ndarray:
    r"""Speed (>= 0) reached by a time-optimal acceleration from rest covering `distance` (broadcast).

    In units :math:`a = j = 1` an acceleration to x covers :math:`x^{3/2}` (x < 1) or
    :math:`x (x + 1) / 2` (x >= 1); inverted in closed form and capped at `vmax`.
    """
    d, vmax, amax, jmax = np.broadcast_arrays(*(np.asarray(a, float) for a in (distance, vmax, amax, jmax)))
    vu, pu = amax * amax / jmax, amax**3 / jmax**2
    dn = np.abs(d) / pu
    x = np.where(dn >= 1.0, 0.5 * (np.sqrt(1.0 + 8.0 * dn) - 1.0), np.cbrt(dn * dn))
    return np.minimum(x * vu, vmax)


def _rest_durations(wp, vmax, amax, jmax) -> np.ndarray:
    """Synchronised rest-to-rest durations (s) of every segment, (N - 1,)."""
    d = np.diff(wp, axis=0)
    n, dof = d.shape
    z = np.zeros(n * dof)
    full = [np.broadcast_to(x, d.shape).ravel() for x in (vmax, amax, jmax)]
    rows = sync_._Rows(d.ravel(), z, z, *full)
    return sync_.sync_durations(rows, n)[0]


def heuristic(wp, vmax, amax, jmax) -> np.ndarray:
    """Via velocities (N, dof) by the mean-slope rule, zero at both ends (see the module docstring)."""
    wp = np.asarray(wp, float)
    d = np.diff(wp, axis=0)
    t = _rest_durations(wp, vmax, amax, jmax)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(t[:, None] > 0.0, d / t[:, None], 0.0)
    before, after = slope[:-1], slope[1:]
    same = np.sign(before) * np.sign(after) > 0.0
    v = np.where(same, 0.5 * (before + after), 0.0)
    cap = np.minimum(reach_from_rest(d[:-1], vmax, amax, jmax), reach_from_rest(d[1:], vmax, amax, jmax))
    # Just inside: on the cap itself the segment's cruise vanishes into a double root, which the
    # root finder resolves to ~sqrt(eps) only.
    cap = cap * (1.0 - _CAP_MARGIN)
    out = np.zeros_like(wp)
    out[1:-1] = np.clip(v, -cap, cap)
    return out


def _segment_times(wp, vel, vmax, amax, jmax) -> np.ndarray:
    """Per-joint time optima (N - 1, dof) of every segment between the velocities `vel`."""
    d = np.diff(wp, axis=0)
    shape = d.shape
    b = [np.broadcast_to(x, shape).ravel() for x in (vmax, amax, jmax)]
    return sync_.min_durations(d.ravel(), vel[:-1].ravel(), vel[1:].ravel(), *b).reshape(shape)


def _best_combination(a: np.ndarray, b: np.ndarray, prefer: np.ndarray) -> np.ndarray:
    r"""Per via point the candidate index of every joint minimising :math:`\max_j a + \max_j b`.

    Args:
        a, b: (V, dof, G) the joints' times on the segments before and after the via point,
            for each candidate.
        prefer: (V, dof, G) a tie-break score (smaller wins), e.g. the distance from a gentle
            velocity.

    For a threshold A on the first segment (each candidate value a is one), each joint takes,
    among its candidates with a <= A, the one with the least b; the best threshold (A*, B*)
    wins. Exact on the grid, (dof G)^2 per via point. Then every joint takes, among its
    candidates within (A*, B*), the preferred one: the joints that do not set a segment's
    duration are otherwise free, and a gentle choice keeps them away from the durations
    that fast boundary velocities block (`double_s._reach`).
    """
    nv, dof, g = a.shape
    thr = a.reshape(nv, 1, dof * g)  # every candidate value is a threshold
    allowed = a[:, :, :, None] <= thr[:, None, :, :]  # (V, dof, G, thresholds)
    bmin = np.where(allowed, b[:, :, :, None], np.inf).min(axis=2)  # (V, dof, thresholds)
    cost = thr[:, 0, :] + bmin.max(axis=1)
    best = np.argmin(cost, axis=1)
    a_star = thr[np.arange(nv), 0, best][:, None, None]
    b_star = bmin.max(axis=1)[np.arange(nv), best][:, None, None]
    ok = (a <= a_star) & (b <= b_star)
    return np.argmin(np.where(ok, prefer, np.inf), axis=2)


def optimal(wp, vmax, amax, jmax, gentle=None) -> np.ndarray:
    """Via velocities (N, dof) minimising the sum of the segments' slowest joint optima.

    Gauss-Seidel over via points of one parity at a time (those share no segment), every joint
    of a via point chosen together on a grid around its current value whose step halves when a
    sweep improves nothing. Starts from, and breaks ties towards, `gentle` (the heuristic
    velocities, computed when not given).
    """
    wp = np.asarray(wp, float)
    n, dof = wp.shape
    vmax, amax, jmax = (np.broadcast_to(np.asarray(x, float), (dof,)) for x in (vmax, amax, jmax))
    gentle = heuristic(wp, vmax, amax, jmax) if gentle is None else np.asarray(gentle, float)
    vel = gentle.copy()
    if n < 3:
        return vel
    step = np.broadcast_to(vmax / 2.0, (n, dof)).copy()
    offsets = np.linspace(-1.0, 1.0, _GRID)
    vias = np.arange(1, n - 1)
    mid = _GRID // 2  # offset 0: the current value
    for _ in range(_ROUNDS):
        improved = False
        for parity in (0, 1):
            k = vias[(vias - 1) % 2 == parity]
            if k.size == 0:
                continue
            cand = np.clip(vel[k][:, :, None] + step[k][:, :, None] * offsets, -vmax[:, None], vmax[:, None])
            # segment k-1 (wp k-1 -> k) and segment k (wp k -> k+1) for every candidate
            shape = cand.shape  # (V, dof, G)
            bvm, bam, bjm = (np.broadcast_to(x[None, :, None], shape) for x in (vmax, amax, jmax))
            d_a = np.broadcast_to((wp[k] - wp[k - 1])[:, :, None], shape)
            d_b = np.broadcast_to((wp[k + 1] - wp[k])[:, :, None], shape)
            v_a = np.broadcast_to(vel[k - 1][:, :, None], shape)
            v_b = np.broadcast_to(vel[k + 1][:, :, None], shape)
            times = sync_.min_durations(
                np.concatenate([d_a.ravel(), d_b.ravel()]),
                np.concatenate([v_a.ravel(), cand.ravel()]),
                np.concatenate([cand.ravel(), v_b.ravel()]),
                *(np.concatenate([x.ravel(), x.ravel()]) for x in (bvm, bam, bjm)),
            )
            ta, tb = times[: cand.size].reshape(shape), times[cand.size:].reshape(shape)
            pick = _best_combination(ta, tb, np.abs(cand - gentle[k][:, :, None]))
            # the sweep's gain, read off the table: the picked cost against the current one
            now = ta[:, :, mid].max(axis=1) + tb[:, :, mid].max(axis=1)
            new = (np.take_along_axis(ta, pick[:, :, None], axis=2).max(axis=(1, 2))
                   + np.take_along_axis(tb, pick[:, :, None], axis=2).max(axis=(1, 2)))
            improved |= bool(np.any(new < now * (1.0 - 1e-12)))
            vel[k] = np.take_along_axis(cand, pick[:, :, None], axis=2)[:, :, 0]
        if not improved:
            step *= 0.5
    return vel


def sync_segments(wp, candidates, vmax, amax, jmax) -> np.ndarray:
    """True synchronised segment durations (s) of each candidate velocity set (C, N, dof) -> (C, N - 1)."""
    wp = np.asarray(wp, float)
    c = len(candidates)
    vel = np.asarray(candidates, float)
    n, dof = wp.shape
    d = np.broadcast_to(np.diff(wp, axis=0), (c, n - 1, dof))
    b = [np.broadcast_to(x, d.shape).ravel() for x in (vmax, amax, jmax)]
    rows = sync_._Rows(d.ravel(), vel[:, :-1].ravel(), vel[:, 1:].ravel(), *b)
    return sync_.sync_durations(rows, c * (n - 1))[0].reshape(c, n - 1)


def sync_total(wp, candidates, vmax, amax, jmax) -> np.ndarray:
    """True synchronised total durations (s) of each candidate velocity set (C, N, dof) -> (C,)."""
    return sync_segments(wp, candidates, vmax, amax, jmax).sum(axis=1)


def repaired(wp, vel, gentle, vmax, amax, jmax) -> np.ndarray:
    """`vel` with the gentle velocities back on the joints that do not set a segment's duration,
    at both ends of every segment whose synchronised duration exceeds its slowest joint's optimum.

    Such a gap means a joint cannot take the common duration (a blocked interval of its boundary
    velocities, `double_s._reach`), which the optimiser's objective does not see; on random
    small-step Panda tasks this shortens the result by 1.6% on average, up to 10%.
    """
    wp = np.asarray(wp, float)
    d = np.diff(wp, axis=0)
    rows = sync_._Rows(d.ravel(), vel[:-1].ravel(), vel[1:].ravel(),
                       *(np.broadcast_to(x, d.shape).ravel() for x in (vmax, amax, jmax)))
    synced, (_, _, t_opt) = sync_.sync_durations(rows, d.shape[0])
    # The batch path's optima are `min_durations`' own (the same root solve): no second solve. The
    # scalar path's agree only to rounding, so there the batch evaluator is asked, as before.
    times = _segment_times(wp, vel, vmax, amax, jmax) if rows.scalar() else t_opt.reshape(d.shape)
    slowest = times.max(axis=1)
    gap = synced > slowest * (1.0 + 1e-9)
    out = np.array(vel, float)
    last = wp.shape[0] - 1
    for k in np.nonzero(gap)[0]:
        free = times[k] < slowest[k] * (1.0 - 1e-12)
        for end in (k, k + 1):
            if 0 < end < last:
                out[end, free] = gentle[end, free]
    return out
