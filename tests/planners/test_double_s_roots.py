"""The batched root solver's shortcuts give the same bits as the array code they replace.

`_poly.start_roots` bisects a few rows in floats and `_profiles._polished` finishes Newton's last
stragglers in floats; `_profiles.solve_sparse` sends only the rows that may have a root to the
solver, and `_via.repaired` reuses the synchronisation solve's optima. Each promises exactly the
numbers of the array path (checked here bit for bit against that path, run on its own), so
`via_velocities = "optimal"` and every other caller keep their results.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.planners.double_s import _poly, _via
from trajsim.planners.double_s import _profiles as prof
from trajsim.planners.double_s import _sync as sync_

velocity = st.floats(-60.0, 60.0, allow_nan=False)


def _f(x, v0, vf):
    return float(prof.change_distance(np.array([x]), np.array([v0]), np.array([vf]))[0])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(velocity, velocity, st.floats(1e-14, 1e-9), st.sampled_from([1.0, -1.0])),
                min_size=1, max_size=3))
def test_start_root_bisection_in_floats_matches_the_array_bisection(rows):
    """Rows with a root just past a branch start: alone (float path) and in a large batch (arrays)."""
    v0 = np.array([r[0] for r in rows])
    vf = np.array([r[1] for r in rows])
    sg = np.array([r[3] for r in rows])
    p = np.where(sg > 0, np.maximum(v0, vf), np.minimum(v0, vf))
    x = p + sg * np.array([r[2] for r in rows]) * (1.0 + np.maximum(np.abs(v0), np.abs(vf)) ** 2)
    D = np.array([_f(*z) for z in zip(x.tolist(), v0.tolist(), vf.tolist(), strict=True)])
    vmax = np.full(v0.size, 80.0)
    reps = _poly._FLOAT_BISECT_ROWS + 1  # enough copies that the batch takes the array path
    big = [np.tile(a, reps) for a in (D, v0, vf, vmax)]
    rows_big, x_big = _poly.start_roots(*big)
    for i in range(v0.size):
        r1, x1 = _poly.start_roots(D[i:i + 1], v0[i:i + 1], vf[i:i + 1], vmax[i:i + 1])
        got = np.sort(x_big[rows_big == i])
        assert np.array_equal(np.sort(x1), got)
        if r1.size:  # a bracketed root solves f(x) = D (the property the bisection is for)
            assert abs(_f(float(x1[0]), v0[i], vf[i]) - D[i]) <= 1e-9 * (1.0 + abs(D[i]))


@settings(max_examples=200, deadline=None)
@given(st.floats(-70.0, 70.0), velocity, velocity, st.floats(-5000.0, 5000.0),
       st.sampled_from([1.0, -1.0]), st.floats(0.0, 200.0))
def test_newton_in_floats_matches_the_array_iteration(x, v0, vf, D, eps, T):
    """`_newton_float` against the array Newton loop of `_polished` (written with `_energy`)."""
    c = 0.0 if eps == 1.0 else T
    xs = np.array([x])
    args = [np.array([a]) for a in (v0, vf, c, D)]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for _ in range(prof._NEWTON_STEPS):
            e, de, _ = prof._energy(xs, args[0], args[1], eps, args[2], args[3], with_scale=False)
            step = np.where((np.abs(de) > 1e-300) & np.isfinite(e / de), e / de, 0.0)
            old = xs
            xs = old - step
            if not np.abs(step)[0] > 1e-15 * (1.0 + np.abs(old)[0]):
                break
    got = prof._newton_float(x, v0, vf, c, D, eps, prof._NEWTON_STEPS)
    assert np.array_equal(np.array([got]), xs, equal_nan=True)


def _moving_rows(rng, n, dof=7, short=False):
    """Normalised-ish Panda-like rows: long moves, or short ones between fast states (near rows)."""
    vmax, amax, jmax = np.full(n * dof, 2.0), np.full(n * dof, 15.0), np.full(n * dof, 7500.0)
    v0, vf = rng.uniform(-1.0, 1.0, (2, n * dof)) * vmax
    D = rng.uniform(-0.05, 0.05, n * dof) if short else rng.uniform(-2.5, 2.5, n * dof)
    return D, v0, vf, vmax, amax, jmax


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_root_solve_is_row_by_row(seed, short):
    """A batch's time optima equal each row's solved alone, bit for bit (the live-row filter's premise)."""
    D, v0, vf, vmax, amax, jmax = _moving_rows(np.random.default_rng(seed), 12, short=short)
    whole = sync_.min_durations(D, v0, vf, vmax, amax, jmax)
    alone = np.array([sync_.min_durations(*(a[i:i + 1] for a in (D, v0, vf, vmax, amax, jmax)))[0]
                      for i in range(D.size)])
    assert np.array_equal(whole, alone)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_sync_optima_are_min_durations_on_the_batch_path(seed, short):
    """`_via.repaired` reads the per-joint optima off `sync_durations` when it takes the batch path."""
    D, v0, vf, vmax, amax, jmax = _moving_rows(np.random.default_rng(seed), 3, short=short)
    rows = sync_._Rows(D, v0, vf, vmax, amax, jmax)
    t_opt = sync_.sync_durations(rows, 3)[1][2]
    if not rows.scalar():
        assert np.array_equal(t_opt, sync_.min_durations(D, v0, vf, vmax, amax, jmax))


def test_repaired_keeps_its_result_on_short_moves():
    """The repair on small-step tasks (batch path, gaps common) against its definition written out."""
    rng = np.random.default_rng(3)
    vmax, amax, jmax = np.full(7, 2.0), np.full(7, 15.0), np.full(7, 7500.0)
    for _ in range(5):
        wp = np.cumsum(rng.uniform(-0.05, 0.05, (6, 7)), axis=0)
        gentle = _via.heuristic(wp, vmax, amax, jmax)
        vel = _via.optimal(wp, vmax, amax, jmax, gentle)
        times = _via._segment_times(wp, vel, vmax, amax, jmax)
        slowest = times.max(axis=1)
        gap = _via.sync_segments(wp, [vel], vmax, amax, jmax)[0] > slowest * (1.0 + 1e-9)
        want = vel.copy()
        for k in np.nonzero(gap)[0]:
            free = times[k] < slowest[k] * (1.0 - 1e-12)
            for end in (k, k + 1):
                if 0 < end < wp.shape[0] - 1:
                    want[end, free] = gentle[end, free]
        assert np.array_equal(_via.repaired(wp, vel, gentle, vmax, amax, jmax), want)
