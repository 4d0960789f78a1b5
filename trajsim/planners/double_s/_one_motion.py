"""One small time-synchronised double-S motion, durations and segments, end to end in plain floats.

`_sync` keeps its rows in arrays even where the float solvers of `_scalar` and `_scalar_moving`
do the solving: for one 7-DOF motion the array bookkeeping around them (normalisation, clipping,
masks, the synchronised maximum) costs more numpy calls than the solve. Here the same arithmetic,
row by row on Python floats and in the same order (IEEE operations give the same floats in both),
so the result is the one `_sync.sync_durations` and `profiles_for` give on the scalar path. Where
that path does not apply (a moving row nearer than `_scalar_moving.is_far`, more rows than
`_sync.SCALAR_MAX_ROWS`) or a float solver gives up, None sends the caller to the batch path.
"""

from __future__ import annotations

from trajsim.planners.double_s import _scalar as scalar
from trajsim.planners.double_s import _scalar_moving as moving
from trajsim.planners.double_s._sync import SCALAR_MAX_ROWS


def _rows(q0, q1, v0, v1, vmax, amax, jmax, keep: float):
    """Normalised rows (D, v0, vf, vmax, tu, jmax) and the clipped physical v0, as `_sync._Rows`; None if
    the scalar path does not take them (a moving row not far, or too many rows)."""
    if len(q0) > SCALAR_MAX_ROWS:
        return None
    rows, v0c = [], []
    all_rest = True
    for a, b, s0, s1, vm, am, jm in zip(q0, q1, v0, v1, vmax, amax, jmax, strict=True):
        vm, am, jm = vm * keep, am * keep, jm * keep
        s0, s1 = min(max(s0, -vm), vm), min(max(s1, -vm), vm)
        tu = am / jm
        vu = am * am / jm
        row = ((b - a) / (vu * tu), s0 / vu, s1 / vu, vm / vu, tu, jm)
        rows.append(row)
        v0c.append(s0)
        all_rest = all_rest and row[1] == 0.0 and row[2] == 0.0
    if not all_rest and not all(moving.is_far(d, a, b, vm) for d, a, b, vm, _, _ in rows
                                if a != 0.0 or b != 0.0):
        return None
    return rows, v0c


def plan(q0, q1, v0, v1, vmax, amax, jmax, keep: float, t_min: float):
    """(T, clipped v0, durations, jerks): the common duration (s), and per row 7 segment durations (s)
    and jerks of the time-synchronised motion; None where the batch path must decide.

    Arguments are lists of floats, one per joint; the limits are shrunk by the factor `keep` and
    the boundary velocities clipped to them, as `jerk_limited._batch_pieces` does; T is at least
    `t_min`.
    """
    got = _rows(q0, q1, v0, v1, vmax, amax, jmax, keep)
    if got is None:
        return None
    rows, v0c = got
    optima = []
    for d, a, b, vm, tu, _ in rows:
        opt = scalar.rest_min_time(d, vm) if a == 0.0 and b == 0.0 else moving.min_time(d, a, b, vm)
        if opt is None:
            return None
        optima.append((opt[0], opt[1], opt[2] * tu))
    t = max(max(o[2] for o in optima), t_min)
    tol = 1e-12 * max(t, 1.0)
    durations, jerks = [], []
    for (d, a, b, vm, tu, jm), (x, tc, t_opt) in zip(rows, optima, strict=True):
        if abs(t - t_opt) > tol:
            got = scalar.rest_fixed_time(d, vm, t / tu) if a == 0.0 and b == 0.0 else \
                moving.fixed_time(d, a, b, vm, t / tu)
            if got is None:
                return None
            x, tc = got
        dur, jerk = scalar.segments_between(x, tc, a, b, tu, jm)
        durations.append(dur)
        jerks.append(jerk)
    return t, v0c, durations, jerks
