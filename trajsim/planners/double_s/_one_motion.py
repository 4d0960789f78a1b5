"""One small time-synchronised double-S motion, durations and segments, end to end in plain floats.

`_sync` keeps its rows in arrays even where the float solvers of `_scalar` and `_scalar_moving`
do the solving: for one 7-DOF motion the array bookkeeping around them (normalisation, clipping,
masks, the synchronised maximum) costs more numpy calls than the solve. Here the same arithmetic,
row by row on Python floats and in the same order (IEEE operations give the same floats in both),
so the result is the one `_sync.sync_durations` and `profiles_for` give on the scalar path. Rows
nearer than `_scalar_moving.is_far` are planned too when the others set the duration
(`_scalar_near`, `plan`), to rounding of the batch path's profile. Where none of this applies
(more rows than `_sync.SCALAR_MAX_ROWS`, only near rows, a near row without a cruise profile of
the common duration) or a float solver gives up, None sends the caller to the batch path.
"""

from __future__ import annotations

import math

from trajsim.planners.double_s import _scalar as scalar
from trajsim.planners.double_s import _scalar_moving as moving
from trajsim.planners.double_s import _scalar_near as near_
from trajsim.planners.double_s import _sync as sync_


def _rows(q0, q1, v0, v1, vmax, amax, jmax, keep: float):
    """Normalised rows (D, v0, vf, vmax, tu, jmax, vu, near) and the clipped physical v0, as `_sync._Rows`;
    `near`: a moving row that is not far (`_scalar_moving.is_far`). None if there are too many rows."""
    if len(q0) > sync_.SCALAR_MAX_ROWS:  # read here: tests switch the scalar paths off by it
        return None
    rows, v0c = [], []
    for a, b, s0, s1, vm, am, jm in zip(q0, q1, v0, v1, vmax, amax, jmax, strict=True):
        vm, am, jm = vm * keep, am * keep, jm * keep
        # min(max(s, -vm), vm) without the two calls (the same value, NaN included)
        s0 = vm if s0 > vm else -vm if s0 < -vm else s0
        s1 = vm if s1 > vm else -vm if s1 < -vm else s1
        tu = am / jm
        vu = am * am / jm
        d, n0, n1, nvm = (b - a) / (vu * tu), s0 / vu, s1 / vu, vm / vu
        near = (n0 != 0.0 or n1 != 0.0) and not moving.is_far(d, n0, n1, nvm)
        rows.append((d, n0, n1, nvm, tu, jm, vu, near))
        v0c.append(s0)
    return rows, v0c


def plan(q0, q1, v0, v1, vmax, amax, jmax, keep: float, t_min: float):
    """(T, clipped v0, durations, jerks, lengths): the common duration (s), and per row 7 segment
    durations (s), jerks and a bound on the path length (`_path_length`, rad) of the
    time-synchronised motion; None where the batch path must decide.

    Arguments are lists of floats, one per joint; the limits are shrunk by the factor `keep` and
    the boundary velocities clipped to them, as `jerk_limited._batch_pieces` does; T is at least
    `t_min`. Near rows (`_scalar_near`) are planned here only when the other rows set T and the
    near ones have a cruise profile of that duration: T is then reachable for them, so no
    optimum of theirs exceeds it and none of their blocked intervals holds it (`_sync`'s rounds
    would stop at T at once).
    """
    got = _rows(q0, q1, v0, v1, vmax, amax, jmax, keep)
    if got is None:
        return None
    rows, v0c = got
    optima = []
    for d, a, b, vm, tu, _, _, near in rows:
        if near:
            optima.append(None)
            continue
        opt = scalar.rest_min_time(d, vm) if a == 0.0 and b == 0.0 else moving.min_time(d, a, b, vm)
        if opt is None:
            return None
        optima.append((opt[0], opt[1], opt[2] * tu))
    known = [o[2] for o in optima if o is not None]
    if not known:
        return None
    t = max(max(known), t_min)
    tol = 1e-12 * max(t, 1.0)
    durations, jerks, lengths = [], [], []
    for (d, a, b, vm, tu, jm, vu, near), opt in zip(rows, optima, strict=True):
        if near:
            got = near_.fixed_time(d, a, b, vm, t / tu)
        elif abs(t - opt[2]) > tol:
            got = scalar.rest_fixed_time(d, vm, t / tu) if a == 0.0 and b == 0.0 else \
                moving.fixed_time(d, a, b, vm, t / tu)
        else:
            got = opt[:2]
        if got is None:
            return None
        if a == 0.0 and b == 0.0:
            dur, jerk, length = _rest_segments(got[0], got[1], tu, jm)
        else:
            dur, jerk = scalar.segments_between(got[0], got[1], a, b, tu, jm)
            length = _path_length(got[0], a, b, dur)
        durations.append(dur)
        jerks.append(jerk)
        lengths.append(vu * length)
    return t, v0c, durations, jerks, lengths


def _rest_segments(x: float, tc: float, tu: float, jmax: float):
    """`_scalar.segments_between(x, tc, 0, 0, tu, jmax)` and `_path_length` of that profile, the same
    floats in fewer calls: from rest to rest both velocity changes have the size |x|."""
    d = abs(x)
    sgn = (x > 0.0) - (x < 0.0)
    t1, t2 = (tu, (d - 1.0) * tu) if d >= 1.0 else (math.sqrt(d) * tu, 0.0)
    ja, jb = sgn * jmax, -sgn * jmax
    dur = (t1, t2, t1, tc * tu, t1, t2, t1)
    half = 0.5 * d
    length = d * dur[3] + half * (t1 + t2 + t1) + half * (t1 + t2 + t1)
    return dur, (ja, 0.0, -ja, 0.0, jb, 0.0, -jb), length


def _path_length(x: float, v0: float, vf: float, dur) -> float:
    r"""An upper bound on :math:`\int |v|\,dt` of the profile v0 -> x -> vf (normalised velocities, s).

    A time-optimal change is point-symmetric in velocity, so between velocities of one sign it
    covers their mean times its duration exactly; one that reverses covers at most its larger
    speed times its duration. `jerk_limited` bounds the position range by it (an exact bound for
    a motion that does not reverse).
    """
    total = abs(x) * dur[3]
    for v, span in ((v0, dur[0] + dur[1] + dur[2]), (vf, dur[4] + dur[5] + dur[6])):
        total += (0.5 * abs(v + x) if v * x >= 0.0 else max(abs(v), abs(x))) * span
    return total
