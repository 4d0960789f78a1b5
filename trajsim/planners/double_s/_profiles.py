r"""Exact, vectorised 1-DOF time-optimal double-S (jerk-limited) profiles.

With zero boundary accelerations a time-optimal profile is: a velocity change
:math:`v_0 \to x`, a cruise at :math:`x` for :math:`T_c \ge 0`, a change
:math:`x \to v_f`, with :math:`|x| \le v_{max}`. Each change is itself
time-optimal (jerk :math:`\pm j`, acceleration saturated or not), so in units
where :math:`a_{max} = j_{max} = 1` a change of :math:`\Delta = |x - v|` takes

.. math:: \tau(\Delta) = \Delta + 1 \ (\Delta \ge 1), \qquad 2\sqrt{\Delta} \ (\Delta < 1)

and, its acceleration being symmetric, covers :math:`(v + x)\,\tau / 2`.
:math:`x` may lie outside :math:`[v_0, v_f]`: that is the overshoot-and-return
family (ruckig's UDDU with a reversal, and UDUD). With :math:`T_c` eliminated,
both the minimum-time and the fixed-duration problem reduce to one equation

.. math:: E(x) = \sum_{s \in \{0, f\}} \tfrac{1}{2}(v_s + \epsilon x)\,\tau(|x - v_s|) + c\,x - D = 0

(:math:`\epsilon = 1, c = 0` with :math:`T_c = 0` for the time optimum;
:math:`\epsilon = -1, c = T` with :math:`T_c = T - \tau_0 - \tau_f` for a given
duration T). On each branch (sign of :math:`x - v_s`, saturated or not) E is a
polynomial in :math:`x` or in :math:`\sqrt{|x - v_s|}` of degree at most 6
after squaring out the roots; its roots are found all at once from batched
companion matrices, then polished by Newton on the true (C^1) E, which also
rejects the spurious roots that squaring introduced. Along any family with
:math:`T_c > 0`, T falls as |x| grows, so the optimum is a root (T_c = 0) or a
cruise at :math:`\pm v_{max}`. The family does not take every duration a row
can take (`_reach` covers the rest, and the blocked intervals of
non-zero boundary velocities), but it holds the extreme displacements.
"""

from __future__ import annotations

import math

import numpy as np

from trajsim.planners.double_s._poly import candidate_roots, ends_distance, may_have_roots, start_roots

_NEWTON_STEPS = 12
_FLOAT_NEWTON_ROWS = 4
"""Once this few candidates are still moving, `_polished` finishes their Newton steps in floats."""
_RESIDUAL_TOL = 1e-11


def col(a: np.ndarray) -> np.ndarray:
    """A (N,) array as an (N, 1) column, to broadcast against candidates (N, R)."""
    return a[:, None]


def tau(delta: np.ndarray) -> np.ndarray:
    """Time of a time-optimal velocity change of size `delta` (normalised units, an array)."""
    d = np.abs(delta)
    out = d + 1.0
    # Most changes of a batch saturate (d >= 1): take square roots only where they do not.
    small = d < 1.0
    np.multiply(np.sqrt(d, out=np.empty_like(d), where=small), 2.0, out=out, where=small)
    return out


def _energy(x, v0, vf, eps, c, D, with_scale: bool = True):
    """E(x), its derivative and its magnitude scale (for a relative residual test; None unless asked).

    It runs in every Newton step of every root of a batch: the scale is built only for the
    final residual test.
    """
    total = c * x - D
    deriv = c + np.zeros_like(x)
    mag = np.abs(c * x) + np.abs(D) + 1e-300 if with_scale else None
    for v in (v0, vf):
        d = np.abs(x - v)
        sgn = np.sign(x - v)
        sat = d >= 1.0
        t = np.where(sat, d + 1.0, 2.0 * np.sqrt(d))
        with np.errstate(divide="ignore"):
            dt = np.where(sat, 1.0, 1.0 / np.sqrt(np.maximum(d, 1e-300)))
        m = v + eps * x
        total = total + 0.5 * m * t
        deriv = deriv + 0.5 * eps * t + 0.5 * m * dt * sgn
        if with_scale:
            mag = mag + 0.5 * (np.abs(v) + np.abs(x)) * t
    return total, deriv, mag


def _newton_float(x: float, v0: float, vf: float, c: float, D: float, eps: float, steps: int) -> float:
    """`_polished`'s Newton steps on one candidate in floats: `_energy` written out, same operations
    in the same order (the same bits), without ~25 numpy calls a step for a single straggler."""
    for _ in range(steps):
        e, de = c * x - D, c + 0.0
        for v in (v0, vf):
            r = x - v
            d = abs(r)
            sgn = 1.0 if r > 0.0 else -1.0 if r < 0.0 else 0.0 if r == 0.0 else math.nan
            if d >= 1.0:
                t, dt = d + 1.0, 1.0
            else:
                t = 2.0 * math.sqrt(d)
                dm = d if d >= 1e-300 or d != d else 1e-300  # np.maximum(d, 1e-300), NaN kept
                dt = 1.0 / math.sqrt(dm)
            m = v + eps * x
            e = e + 0.5 * m * t
            de = de + 0.5 * eps * t + 0.5 * m * dt * sgn
        step = 0.0
        if abs(de) > 1e-300:
            q = e / de
            if math.isfinite(q):
                step = q
        x_old, x = x, x - step
        if not abs(step) > 1e-15 * (1.0 + abs(x_old)):
            break
    return x


def _polished(D, v0, vf, vmax, T, f_ends):
    """Polished real roots as flat (row, x) pairs, sorted by row then x (see `solve`)."""
    eps, c = (1.0, np.zeros_like(D)) if T is None else (-1.0, np.asarray(T, float))
    rows, xs = candidate_roots(D, v0, vf, vmax, eps, c, f_ends)
    if T is None:
        # Roots within ~1e-10 of a branch start: bisected in sqrt-space, appended after polishing.
        near = start_roots(D, v0, vf, vmax)
    if T is not None:
        # A slow cruise x ~ D / T makes gamma = D - c x cancel in the sextic: seed it directly.
        with np.errstate(divide="ignore", invalid="ignore"):
            slow = D / c
        fin = np.nonzero(np.isfinite(slow))[0]
        rows, xs = np.concatenate([rows, fin]), np.concatenate([xs, slow[fin]])
    args = [v0[rows], vf[rows], c[rows], D[rows]]
    active = np.arange(xs.size)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for it in range(_NEWTON_STEPS):
            if active.size == 0:
                break
            if active.size <= _FLOAT_NEWTON_ROWS:  # usually one straggler, for all the steps left
                cols = [xs[active]] + [a[active] for a in args]
                for i, z in zip(active.tolist(), zip(*(a.tolist() for a in cols), strict=True), strict=True):
                    xs[i] = _newton_float(*z, eps, _NEWTON_STEPS - it)
                break
            xa = xs[active]
            va, vfa, ca, da = (a[active] for a in args)
            e, de, _ = _energy(xa, va, vfa, eps, ca, da, with_scale=False)
            step = np.where((np.abs(de) > 1e-300) & np.isfinite(e / de), e / de, 0.0)
            xs[active] = xa - step
            active = active[np.abs(step) > 1e-15 * (1.0 + np.abs(xa))]
        e, _, mag = _energy(xs, args[0], args[1], eps, args[2], args[3])
        vm = vmax[rows]
        ok = (np.abs(e) <= _RESIDUAL_TOL * mag) & (np.abs(xs) <= vm * (1 + 1e-12))
    rows, xs = rows[ok], np.clip(xs[ok], -vm[ok], vm[ok])
    if T is None:
        rows, xs = np.concatenate([rows, near[0]]), np.concatenate([xs, near[1]])
    # Adjacent pieces find a root on their common breakpoint twice: keep one, so rows stay narrow
    # (relative test only: near x = 0, g(x) ~ sqrt|x| tells 0 from -1e-16 apart).
    order = np.lexsort((xs, rows))
    rows, xs = rows[order], xs[order]
    dup = np.zeros(rows.size, bool)
    dup[1:] = (rows[1:] == rows[:-1]) & (xs[1:] - xs[:-1] <= 1e-13 * np.abs(xs[1:]))
    return rows[~dup], xs[~dup]


def solve(D, v0, vf, vmax, T=None):
    """All polished real roots x of E (N, K), NaN-padded, each row's roots in any order.

    `T` None solves the minimum-time equation, else the fixed-duration one.
    Candidates come piece by piece from `candidate_roots`; Newton on the true
    (C^1) E polishes them, stopping each one once its step is at rounding
    level, and rejects those that are not roots (spurious roots of squaring).
    """
    return _scatter(*_polished(D, v0, vf, vmax, T, None), D.size)


def solve_sparse(D, v0, vf, vmax, f_ends=None):
    """Roots of the minimum-time equation for the rows that have any: (rows (n,), sorted roots (n, w)).

    Most rows of a batch have no root (they cruise at +-vmax); keeping only the others keeps
    every later array narrow. `f_ends` (N, 2) are f(+vmax), f(-vmax) when the caller has them.
    """
    # Only the rows that may have a root go to the solver (most cruise at +-vmax): it is row by row,
    # so their roots are the same bits, and its per-row work (`start_roots`, the piece tests) shrinks.
    if f_ends is None:
        f_ends = ends_distance(v0, vf, vmax)
    live = np.nonzero(may_have_roots(D, v0, vf, f_ends)[0])[0]
    if live.size == 0:
        return live, np.zeros((0, 0))
    if live.size < D.size:
        D, v0, vf, vmax, f_ends = D[live], v0[live], vf[live], vmax[live], f_ends[live]
    rows, xs = _polished(D, v0, vf, vmax, None, f_ends)
    rows = live[rows]
    if rows.size == 0:
        return rows, np.zeros((0, 0))
    first = np.ones(rows.size, bool)
    first[1:] = rows[1:] != rows[:-1]
    which = np.cumsum(first) - 1
    start = np.nonzero(first)[0]
    pos = np.arange(rows.size) - start[which]
    out = np.full((start.size, int(pos.max()) + 1), np.nan)
    out[which, pos] = xs
    return rows[start], out


def _scatter(rows: np.ndarray, xs: np.ndarray, n: int) -> np.ndarray:
    """Flat (row, value) pairs as an (n, K) array, NaN-padded, K the largest count of a row."""
    counts = np.bincount(rows, minlength=n)
    out = np.full((n, max(int(counts.max(initial=0)), 1)), np.nan)
    order = np.argsort(rows, kind="stable")
    rows = rows[order]
    pos = np.arange(rows.size) - (np.cumsum(counts) - counts)[rows]
    out[rows, pos] = xs[order]
    return out


def change_time(x, v0, vf):
    """g(x): time of both velocity changes (normalised)."""
    return tau(x - v0) + tau(x - vf)


def change_distance(x, v0, vf):
    """f(x): distance covered by both changes (normalised)."""
    return 0.5 * ((v0 + x) * tau(x - v0) + (vf + x) * tau(x - vf))


def _f_and_g(x, v0, vf):
    """f(x) and g(x) (`change_distance`, `change_time`) from one pair of tau evaluations."""
    t0, tf = tau(x - v0), tau(x - vf)
    return 0.5 * ((v0 + x) * t0 + (vf + x) * tf), t0 + tf


def cruise_ends(v0, vf, vmax):
    """The cruises x = +vmax, -vmax (N, 2) with f and g there, each (N, 2).

    They serve three times: the root bracket of `candidate_roots`, the cruise
    candidates of `min_time`, and (through `min_time`) the reachable durations
    of rows without roots.
    """
    cruise = np.stack([vmax, -vmax], axis=1)
    f, g = _f_and_g(cruise, col(v0), col(vf))
    return cruise, f, g


def min_time(D, v0, vf, vmax, sparse=None, ends=None):
    r"""Time-optimal (x, Tc, T), each (N,), in normalised units.

    The candidates are the roots of f(x) = D (no cruise, T = g(x)) and the
    cruises at +-vmax with :math:`T_c = (D - f(x))/x \ge 0`; a root wins a tie.
    `sparse` is `solve_sparse(D, v0, vf, vmax)` and `ends` `cruise_ends(v0, vf, vmax)`,
    when the caller already has them.
    """
    cruise, f, g = cruise_ends(v0, vf, vmax) if ends is None else ends
    idx, xr = solve_sparse(D, v0, vf, vmax, f) if sparse is None else sparse
    with np.errstate(invalid="ignore", divide="ignore"):
        tc = (col(D) - f) / cruise
        total = np.where(tc >= 0.0, g + tc, np.inf)
    back = total[:, 1] < total[:, 0]  # the cruise at -vmax wins (ties go to +vmax)
    x = np.where(back, cruise[:, 1], cruise[:, 0])
    tc = np.maximum(np.where(back, tc[:, 1], tc[:, 0]), 0.0)
    total = np.where(back, total[:, 1], total[:, 0])
    if idx.size:
        gr = change_time(xr, col(v0[idx]), col(vf[idx]))
        gr = np.where(np.isfinite(gr), gr, np.inf)
        j = np.argmin(gr, axis=1)
        best = gr[np.arange(idx.size), j]
        win = best <= total[idx]
        x[idx] = np.where(win, xr[np.arange(idx.size), j], x[idx])
        tc[idx] = np.where(win, 0.0, tc[idx])
        total[idx] = np.where(win, best, total[idx])
    lost = np.nonzero(~np.isfinite(total))[0]
    if lost.size:
        # Both cruises infeasible means f(-vmax) < D < f(vmax): f is continuous, so a root exists
        # that `solve` lost to underflow (displacements near 1e-300). Bisect for it.
        x[lost] = _bisect_root(D[lost], v0[lost], vf[lost], vmax[lost])
        tc[lost], total[lost] = 0.0, change_time(x[lost], v0[lost], vf[lost])
    return np.where(np.isfinite(total), x, np.nan), tc, total


def _bisect_root(D, v0, vf, vmax, steps: int = 100):
    """A root of f(x) = D in [-vmax, vmax] by bisection, where f(-vmax) < D < f(vmax)."""
    lo, hi = -vmax.copy(), vmax.copy()
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        below = change_distance(mid, v0, vf) < D
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def next_feasible(lo, hi, T, slack=1e-9):
    """Smallest reachable duration >= T per row (inf if none), from `_reach.reachable_intervals`."""
    Tc = T[:, None]
    cand = np.maximum(Tc, lo)
    with np.errstate(invalid="ignore"):
        ok = cand <= hi * (1 + slack) + slack
    return np.min(np.where(ok, cand, np.inf), axis=1)


def fixed_time(D, v0, vf, vmax, T):
    """(x, Tc) of a cruise-family profile reaching D in exactly T (normalised), NaN if none.

    NaN does not mean T is blocked: it may need a profile of `_reach.blend`.

    Among several solutions the one with the longest cruise (gentlest changes) is kept.
    """
    x = solve(D, v0, vf, vmax, T)
    tc = T[:, None] - change_time(x, v0[:, None], vf[:, None])
    slack = 1e-9 * np.maximum(T, 1.0)[:, None]
    valid = np.isfinite(x) & (tc >= -slack)
    score = np.where(valid, tc, -np.inf)
    i = np.argmax(score, axis=1)
    rows = np.arange(D.shape[0])
    found = valid[rows, i]
    return np.where(found, x[rows, i], np.nan), np.where(found, np.maximum(tc[rows, i], 0.0), np.nan)


def segments_normalised(x, tc, v0, vf, tu, jmax):
    """Seven segment durations (N, 7), in s, and jerks (N, 7) of normalised profiles (x, Tc, v0, vf).

    The change sizes come from the normalised velocities the durations were solved with, so the
    segments add up to that duration: from physical ones, a cruise at a boundary velocity on the
    limit (x = v exactly, normalised) can differ by an ulp and open two slivers of ~1e-8 s.
    """

    def change(vs, ve):
        d = np.abs(ve - vs)
        sat = d >= 1.0
        t1 = np.where(sat, 1.0, np.sqrt(d)) * tu
        t2 = np.where(sat, d - 1.0, 0.0) * tu
        return t1, t2, np.sign(ve - vs) * jmax

    t1a, t2a, ja = change(v0, x)
    t1b, t2b, jb = change(x, vf)
    z = np.zeros_like(x)
    durations = np.stack([t1a, t2a, t1a, tc * tu, t1b, t2b, t1b], axis=1)
    jerks = np.stack([ja, z, -ja, z, jb, z, -jb], axis=1)
    return durations, jerks


def segments(x, tc, v0, vf, amax, jmax):
    """Seven segment durations (N, 7) and jerks (N, 7) in physical units.

    `x`, `tc`, `v0`, `vf` are physical (rad/s, s).
    """

    def change(vs, ve):
        d = np.abs(ve - vs)
        sgn = np.sign(ve - vs)
        sat = d >= amax * amax / jmax
        t1 = np.where(sat, amax / jmax, np.sqrt(d / jmax))
        t2 = np.where(sat, d / amax - amax / jmax, 0.0)
        return t1, t2, sgn * jmax

    t1a, t2a, ja = change(v0, x)
    t1b, t2b, jb = change(x, vf)
    z = np.zeros_like(x)
    durations = np.stack([t1a, t2a, t1a, tc, t1b, t2b, t1b], axis=1)
    jerks = np.stack([ja, z, -ja, z, jb, z, -jb], axis=1)
    return durations, jerks
