"""double_s's closed-form scalar path (rest to rest) against the batched root solver, branch by branch."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import assert_scalar_matches_batch
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.limits import JointLimits
from trajsim.planners._jerk_segments import integrate
from trajsim.planners.double_s import _one_motion as one_
from trajsim.planners.double_s import _scalar as scalar
from trajsim.planners.double_s import _sync as sync_
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.task import JointTask

# Normalised (a = j = 1) displacement ranges of each branch of `_scalar.rest_min_time`, for a vmax:
# no cruise without the acceleration limit (f(x) = 2 x^1.5 < 2), no cruise with it, and a cruise at
# vmax below the acceleration limit (vmax < 1) or reaching it.
BRANCHES = ("no_cruise_no_amax", "no_cruise_amax", "cruise_no_amax", "cruise_amax")


@st.composite
def _rest_row(draw, branch: str):
    """(D, vmax) normalised, inside `branch`; vmax large enough that the branch exists."""
    frac = draw(st.floats(0.02, 0.98))
    if branch == "no_cruise_no_amax":
        vmax = draw(st.floats(1.05, 20.0))
        return frac * 2.0, vmax
    if branch == "no_cruise_amax":
        vmax = draw(st.floats(1.2, 20.0))
        return 2.0 + frac * (vmax * (vmax + 1.0) - 2.0), vmax
    vmax = draw(st.floats(0.05, 0.98) if branch == "cruise_no_amax" else st.floats(1.0, 20.0))
    return scalar.tau(vmax) * vmax * (1.0 + draw(st.floats(0.01, 10.0))), vmax


@st.composite
def _problem(draw):
    """A rest-to-rest 1..7-joint problem in physical units, each joint in a branch drawn for it."""
    dof = draw(st.integers(1, 7))
    branches = [draw(st.sampled_from(BRANCHES)) for _ in range(dof)]
    rows = [draw(_rest_row(b)) for b in branches]
    amax = np.array([draw(st.floats(0.5, 50.0)) for _ in range(dof)])
    jmax = np.array([draw(st.floats(1.0, 500.0)) for _ in range(dof)])
    sign = np.array([draw(st.sampled_from([-1.0, 1.0])) for _ in range(dof)])
    vu, pu = amax**2 / jmax, amax**3 / jmax**2
    delta = sign * np.array([r[0] for r in rows]) * pu
    vmax = np.array([r[1] for r in rows]) * vu
    return branches, delta, vmax, amax, jmax


def _solve(rows, t_rows=None, stretch=1.0):
    t, opt = sync_.sync_durations(rows, 1)
    t = t * stretch
    return t, sync_.profiles_for(rows, np.full(rows.D.size, t[0]) if t_rows is None else t_rows, opt)


def _both(rows, stretch):
    got = _solve(rows, stretch=stretch)
    assert rows.scalar()
    with pytest.MonkeyPatch.context() as m:
        m.setattr(sync_, "SCALAR_MAX_ROWS", 0)
        assert not rows.scalar()
        want = _solve(rows, stretch=stretch)
    return got, want


@settings(max_examples=150, deadline=None)
@given(_problem(), st.sampled_from([1.0, 1.0, 1.003, 1.3, 4.0]))
def test_scalar_and_batch_paths_give_the_same_durations_and_profiles(problem, stretch):
    branches, delta, vmax, amax, jmax = problem
    z = np.zeros_like(delta)
    rows = sync_._Rows(delta, z, z, vmax, amax, jmax)
    # the branch each row was drawn in is the branch the closed form takes
    for b, d, vm in zip(branches, rows.D, rows.vmax, strict=True):
        x, tc, _ = scalar.rest_min_time(float(d), float(vm))
        assert (tc > 0.0) == b.startswith("cruise")
        assert (abs(x) >= 1.0) == (b.endswith("_amax") and not b.endswith("no_amax"))
    (t, (dur, jerk)), (t_ref, (dur_ref, jerk_ref)) = _both(rows, stretch)
    np.testing.assert_allclose(t, t_ref, rtol=1e-9, atol=0.0)
    # the batch path pads to 14 segments only for blends, which rest rows never need
    assert dur_ref.shape == dur.shape == jerk.shape == (delta.size, 7)
    np.testing.assert_allclose(dur, dur_ref, rtol=1e-9, atol=1e-9 * t[0])
    np.testing.assert_allclose(jerk, jerk_ref, rtol=1e-9, atol=1e-9 * jmax.max())


@settings(max_examples=40, deadline=None)
@given(_problem(), st.sampled_from([None, 1.0, 1.5]))
def test_double_s_trajectories_agree_between_paths(problem, stretch):
    _, delta, vmax, amax, jmax = problem
    n = delta.size
    lim = JointLimits(np.full(n, -1e9), np.full(n, 1e9), vmax, amax, jmax, np.full(n, np.inf))
    task = JointTask(np.stack([np.zeros(n), delta]))
    fastest = double_s(task, lim).duration
    duration = None if stretch is None else stretch * fastest
    assert_scalar_matches_batch(task, lim, duration)


def test_zero_displacement_is_a_hold_on_both_paths():
    z = np.zeros(3)
    rows = sync_._Rows(np.array([0.0, 1.0, -2.0]), z, z, np.full(3, 2.0), np.full(3, 3.0), np.full(3, 9.0))
    (t, (dur, jerk)), (t_ref, (dur_ref, jerk_ref)) = _both(rows, 1.0)
    np.testing.assert_allclose(t, t_ref, rtol=1e-12)
    np.testing.assert_allclose(dur, dur_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(jerk, jerk_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(jerk[0], 0.0)  # the joint that does not move holds (all cruise)
    assert dur[0, 3] == pytest.approx(t[0], rel=1e-12)


def test_near_moving_rows_and_large_batches_take_the_batch_path():
    one = np.ones(4)
    assert sync_._Rows(one, 0 * one, 0 * one, one, one, one).scalar()
    # moving with |D| beyond w^2 + 2w (w = 0.1 here: 0.21): far, scalar; one row within it: batch
    assert sync_._Rows(one, 0.1 * one, 0 * one, one, one, one).scalar()
    near = np.array([1.0, 1.0, 0.2, 1.0])
    assert not sync_._Rows(near, 0.1 * one, 0 * one, one, one, one).scalar()
    big = np.ones(sync_.SCALAR_MAX_ROWS + 1)
    assert not sync_._Rows(big, 0 * big, 0 * big, big, big, big).scalar()


@pytest.mark.parametrize(
    ("d", "vmax", "stretch"),
    [(10.0, 3.0, 1.01),   # peak >= 1 (acceleration limit reached): the quadratic
     (10.0, 3.0, 3.0),    # peak < 1: the cubic in sqrt(x)
     (40.0, 2.0, 1.2),    # the optimum cruises at vmax; stretched, it still reaches amax
     (0.3, 5.0, 1.5)],    # never near a limit
)
def test_fixed_duration_branches_solve_their_equation_like_the_batch_solver(d, vmax, stretch):
    from trajsim.planners.double_s import _profiles as prof

    T = scalar.rest_min_time(d, vmax)[2] * stretch
    x, tc = scalar.rest_fixed_time(-d, vmax, T)
    assert x < 0.0 and tc >= 0.0
    # the cruise profile's duration and displacement, from its definition
    assert 2.0 * scalar.tau(x) + tc == pytest.approx(T, rel=1e-12)
    assert abs(x) * (T - scalar.tau(x)) == pytest.approx(d, rel=1e-12)
    want = prof.fixed_time(np.array([-d]), np.zeros(1), np.zeros(1), np.array([vmax]), np.array([T]))
    assert x == pytest.approx(want[0][0], rel=1e-9) and tc == pytest.approx(want[1][0], rel=1e-9, abs=1e-12)
    assert scalar.rest_fixed_time(d, vmax, 0.99 * scalar.rest_min_time(d, vmax)[2]) is None


@settings(max_examples=200, deadline=None)
@given(st.floats(-30.0, 30.0) | st.sampled_from([0.0, -0.0, 1.0, -1.0]), st.floats(0.0, 50.0),
       st.floats(1e-4, 1.0), st.floats(1.0, 1e5))
def test_rest_segments_are_the_general_segments_and_path_length(x, tc, tu, jmax):
    # `_one_motion` takes rest rows through `_rest_segments`: it must give the same floats as the
    # general profile (`segments_between` from 0 to 0) and its `_path_length`, both acceleration
    # branches (|x| >= 1 reaches the limit) and the zero profile.
    dur, jerk, length = one_._rest_segments(x, tc, tu, jmax)
    want_dur, want_jerk = scalar.segments_between(x, tc, 0.0, 0.0, tu, jmax)
    assert dur == want_dur and jerk == want_jerk
    assert length == one_._path_length(x, 0.0, 0.0, want_dur)
    # rest to rest never reverses: the length (normalised velocity x s) is the displacement the
    # segments integrate to, in units vu = tu^2 jmax, and the motion ends at rest
    p, v, _ = integrate(np.zeros(1), np.zeros(1), np.zeros(1), np.array([dur]), np.array([jerk]))
    vu = tu * tu * jmax
    assert abs(p[0, -1]) == pytest.approx(vu * length, rel=1e-9, abs=1e-12 * vu * (1.0 + sum(dur)))
    assert abs(v[0, -1]) <= 1e-9 * vu * (1.0 + abs(x))
