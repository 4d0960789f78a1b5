"""double_s's float path for near moving joints (`_scalar_near`, `_one_motion`) vs the batch path and ruckig.

A near row (|D| <= w^2 + 2w) is planned in floats only for a duration another joint sets; its
cruise profile lies on one of the (one or two) intervals of {g <= T}. Each branch is forced
below and compared with the batch solver (`_profiles.fixed_time`) and with the definitions.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import ruckig_duration
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from trajsim.errors import PlannerError
from trajsim.limits import JointLimits
from trajsim.planners._jerk_segments import integrate, position_range
from trajsim.planners.double_s import _one_motion as one_
from trajsim.planners.double_s import _profiles as prof
from trajsim.planners.double_s import _scalar as scalar
from trajsim.planners.double_s import _scalar_moving as moving
from trajsim.planners.double_s import _scalar_near as near
from trajsim.planners.double_s import _sync as sync_
from trajsim.planners.double_s import jerk_limited as jl
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.task import JointTask


def _arr(*values):
    return [np.array([v]) for v in values]


def _check_definitions(x, tc, D, v0, vf, vmax, T):
    """The cruise profile (x, tc): duration g(x) + tc = T, displacement f(x) + x tc = D, within limits;
    and, integrated segment by segment, it ends at D with velocity vf and zero acceleration."""
    xs, a, b = _arr(x, v0, vf)
    assert prof.change_time(xs, a, b)[0] + tc == pytest.approx(T, rel=1e-12)
    assert prof.change_distance(xs, a, b)[0] + x * tc == pytest.approx(D, rel=1e-10, abs=1e-12)
    assert abs(x) <= vmax and tc >= 0.0
    dur, jerk = scalar.segments_between(x, tc, v0, vf, 1.0, 1.0)
    p, v, acc = integrate(np.zeros(1), np.array([v0]), np.zeros(1), np.array([dur]), np.array([jerk]))
    scale = 1.0 + abs(D) + vmax * T
    assert p[0, -1] == pytest.approx(D, abs=1e-12 * scale)
    assert v[0, -1] == pytest.approx(vf, abs=1e-12 * (1.0 + vmax))
    assert acc[0, -1] == pytest.approx(0.0, abs=1e-12)
    assert np.abs(v).max() <= vmax * (1 + 1e-12) and np.abs(acc).max() <= 1.0 + 1e-12


# (branch, (D, v0, vf, vmax, T)) normalised, found by a random search over near rows and durations
# beyond their optimum. Branch: intervals of {g <= T} (after mirroring to D > 0), the one holding
# the root, whether an end is +-vmax, and the sign of the mirrored cruise x (x < 0: the profile
# first moves away from the goal, overshoot-and-return).
_BRANCHES = [
    ("one/root/x<0", (-1.518231989306026, 0.4526685416577267, -1.5837864126729468, 2.682106819313571,
                      5.140354605068076)),
    ("one/root/x>=0", (-12.640606633340406, 1.7511960957714983, -4.35295373700079, 4.955579036380838,
                       8.649809942621474)),
    ("one/left=-vmax", (-30.839214234983853, 4.963869476932592, 0.24704127289877004, 8.059779091266533,
                        19.980053468370667)),
    ("one/right=vmax/x<0", (3.1524727916522814, 2.490519924386486, -0.48910750582722395, 6.760177663123289,
                            15.49567410828561)),
    ("two/lower/x<0", (-1.25566796235284, -2.453216691175617, 1.5391521003460769, 3.295252289041532,
                       5.6750986412425215)),
    ("two/lower/x>=0", (0.3942338297280329, 0.5346166180332719, 0.021205030644382245, 0.707702831384694,
                        1.7663652274461699)),
    ("two/upper", (-5.278460248903701, -2.2033858581287142, 0.029777682038661667, 3.4143242538395886,
                   3.992016245051437)),
    ("two/upper/right=vmax", (3.6225032455880766, 1.7729687468464583, 0.24057975277708477, 1.830017404669079,
                              3.1117591967062133)),
]


@pytest.mark.parametrize(("branch", "row"), _BRANCHES)
def test_each_branch_finds_the_batch_solvers_cruise(branch, row):
    D, v0, vf, vmax, T = row
    assert not moving.is_far(D, v0, vf, vmax)
    assert prof.min_time(*_arr(D, v0, vf, vmax))[2][0] < T
    s = 1.0 if D > 0.0 else -1.0
    spans = near._intervals(T, s * v0, s * vf, vmax)
    x, tc = near.fixed_time(D, v0, vf, vmax, T)
    count, where = branch.split("/")[:2]
    assert len(spans) == {"one": 1, "two": 2}[count]
    holding = [i for i, (lo, hi) in enumerate(spans) if lo <= s * x <= hi]
    assert holding == [{"root": 0, "lower": 0, "upper": 1}.get(where, 0)]
    assert ("left=-vmax" in branch) == (spans[0][0] == -vmax)
    assert ("right=vmax" in branch) == (spans[-1][1] == vmax)
    if "x<0" in branch or "x>=0" in branch:
        assert ("x<0" in branch) == (s * x < 0.0)
    want_x, want_tc = prof.fixed_time(*_arr(D, v0, vf, vmax, T))
    assert x == pytest.approx(want_x[0], rel=1e-9, abs=1e-12)
    assert tc == pytest.approx(want_tc[0], rel=1e-9, abs=1e-12)
    _check_definitions(x, tc, D, v0, vf, vmax, T)


def test_no_cruise_profile_is_left_to_the_batch_path():
    # The batch solver has none either (this T needs a blend of `_reach`, or is blocked).
    D, v0, vf, vmax, T = (9.350137577745064, 3.5127313020173903, 0.452005474906784, 4.0242813527091235,
                          4.8679333838749415)
    assert near.fixed_time(D, v0, vf, vmax, T) is None
    assert np.isnan(prof.fixed_time(*_arr(D, v0, vf, vmax, T))[0][0])
    # T below the shortest velocity changes: {g <= T} is empty
    assert near._intervals(0.5, 0.2, 1.5, 2.0) == []
    assert near.fixed_time(0.1, 0.2, 1.5, 2.0, 0.5) is None


def test_a_root_next_to_a_boundary_velocity_that_the_batch_solver_misses_is_a_valid_cruise():
    # Just above the optimum, the cruise sits 4e-4 below v0: the batch's root candidates miss it
    # (it blends instead); the float path's bracket on [b - delta, x_R] finds it.
    D, v0, vf, vmax, T = (1.8810309166153827, 2.1542741304704562, 1.9656459474767538, 2.2714675484502496,
                          0.9112341404291686)
    assert np.isnan(prof.fixed_time(*_arr(D, v0, vf, vmax, T))[0][0])
    x, tc = near.fixed_time(D, v0, vf, vmax, T)
    assert 0.0 < v0 - x < 1e-3 and tc > 0.0
    _check_definitions(x, tc, D, v0, vf, vmax, T)


@st.composite
def _near_row_and_duration(draw):
    """(D, v0, vf, vmax, T) normalised: a near row and a duration from its optimum to 100 times it."""
    vmax = draw(st.floats(0.05, 10.0))
    v0, vf = (draw(st.floats(-1.0, 1.0)) * vmax for _ in range(2))
    if draw(st.booleans()):
        vf = draw(st.sampled_from([-v0, v0, 0.0]))
    w = max(abs(v0), abs(vf))
    assume(w > 1e-6 * vmax)  # below, rounding-level rows: the float path may leave them to the batch
    frac = draw(st.floats(-1.0, 1.0))
    assume(frac == 0.0 or abs(frac) > 1e-9)
    D = frac * (w * w + 2.0 * w)
    assume(not moving.is_far(D, v0, vf, vmax))
    t_opt = float(prof.min_time(*_arr(D, v0, vf, vmax))[2][0])
    return D, v0, vf, vmax, t_opt * (1.0 + draw(st.floats(1e-6, 100.0)))


@settings(max_examples=150, deadline=None)
@given(_near_row_and_duration())
def test_near_fixed_time_agrees_with_the_batch_solver(row):
    D, v0, vf, vmax, T = row
    got = near.fixed_time(D, v0, vf, vmax, T)
    want_x, want_tc = (a[0] for a in prof.fixed_time(*_arr(D, v0, vf, vmax, T)))
    if got is None:  # left to the batch path: only where it has no cruise profile either
        assert np.isnan(want_x)
        return
    x, tc = got
    _check_definitions(x, tc, D, v0, vf, vmax, T)
    if not np.isnan(want_x):  # both found a cruise: the same one, the longest
        assert tc == pytest.approx(want_tc, rel=1e-9, abs=1e-9 * T)
        assert x == pytest.approx(want_x, rel=1e-9, abs=1e-9 * vmax)


@st.composite
def _motion(draw):
    """A 2..7-joint motion in physical units: joint 0 far and slow (it sets the duration), the
    others near, moving, with robot-like limits (jerk 5 to 500 times the acceleration)."""
    dof = draw(st.integers(2, 7))
    amax = np.array([draw(st.floats(0.5, 20.0)) for _ in range(dof)])
    jmax = amax * np.array([draw(st.floats(5.0, 500.0)) for _ in range(dof)])
    vmax = np.array([draw(st.floats(0.2, 5.0)) for _ in range(dof)])
    # Fractions below 1e-6 are zero: a velocity of 1e-16 rad/s makes segments shorter than the
    # breakpoints' merging tolerance (`union_pieces`), on either path, which is not at issue here.
    def frac():
        f = draw(st.floats(-1.0, 1.0))
        return 0.0 if abs(f) < 1e-6 else f

    v0, vf = (np.array([0.9 * frac() for _ in range(dof)]) * vmax for _ in range(2))
    vu, pu = amax**2 / jmax, amax**3 / jmax**2
    w = np.maximum(np.abs(v0), np.abs(vf)) / vu
    delta = np.array([frac() for _ in range(dof)]) * (w * w + 2.0 * w) * pu
    delta[0] = draw(st.sampled_from([-1.0, 1.0])) * vmax[0] * draw(st.floats(3.0, 30.0))  # far, long
    return delta, v0, vf, vmax, amax, jmax


@settings(max_examples=60, deadline=None)
@given(_motion(), st.floats(-2.0, 2.0))
def test_motions_with_near_joints_on_the_float_path_match_ruckig_and_the_batch_path(motion, start):
    delta, v0, vf, vmax, amax, jmax = motion
    n = delta.size
    keep = 1.0 - 1e-14
    got = one_.plan([start] * n, (start + delta).tolist(), v0.tolist(), vf.tolist(), vmax.tolist(),
                    amax.tolist(), jmax.tolist(), keep, 1e-9)
    assume(got is not None)  # the float path takes it (else the batch path does, tested elsewhere)
    q0 = np.full(n, start)
    lim = JointLimits(np.full(n, -1e9), np.full(n, 1e9), vmax, amax, jmax, np.full(n, np.inf))
    task = JointTask(np.stack([q0, q0 + delta]), velocities=np.stack([v0, vf]))
    tr = double_s(task, lim)
    assert tr.duration == pytest.approx(got[0], rel=1e-15)
    assert tr.duration == pytest.approx(ruckig_duration(q0, q0 + delta, v0, vf, vmax, amax, jmax), rel=1e-8)
    s = tr.sample([0.0, tr.duration])
    scale = 1.0 + abs(start) + np.abs(delta).max()
    np.testing.assert_allclose(s.q, np.stack([q0, q0 + delta]), rtol=0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(s.qd, np.stack([v0, vf]), rtol=0.0, atol=1e-9 * (1.0 + vmax.max()))
    np.testing.assert_allclose(s.qdd, 0.0, atol=1e-9 * (1.0 + amax.max()))
    for order, limit in ((1, vmax), (2, amax), (3, jmax)):
        assert np.all(tr.peak(order) <= limit * (1 + 1e-9)), order
    # the batch path (scalar paths off): the same motion to rounding, on the limits' scales (the
    # near joints' cruise comes from another root solver, so its last bits may differ)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(sync_, "SCALAR_MAX_ROWS", 0)
        want = double_s(task, lim)
    assert want.duration == pytest.approx(tr.duration, rel=1e-12)
    t = np.linspace(0.0, tr.duration, 201)
    a, b = tr.sample(t), want.sample(t)
    for x, y, size in ((a.q, b.q, scale), (a.qd, b.qd, vmax.max()), (a.qdd, b.qdd, amax.max())):
        np.testing.assert_allclose(x, y, rtol=0.0, atol=1e-8 * size)


def test_only_near_joints_leave_the_motion_to_the_batch_path():
    # No far or rest joint sets the duration: the near joint's own optimum (roots of f(x) = D,
    # blocked intervals) is the batch path's; double_s still gives ruckig's duration.
    vmax, amax, jmax = np.array([2.0, 2.0]), np.array([5.0, 5.0]), np.array([50.0, 50.0])
    q0, q1 = np.zeros(2), np.array([0.05, -0.02])
    v0, vf = np.array([1.0, -0.8]), np.array([0.9, 0.7])
    vu, pu = amax**2 / jmax, amax**3 / jmax**2
    rows = zip(*((q1 - q0) / pu, v0 / vu, vf / vu, vmax / vu), strict=True)
    assert not any(moving.is_far(*(float(z) for z in row)) for row in rows)
    assert one_.plan(q0.tolist(), q1.tolist(), v0.tolist(), vf.tolist(), vmax.tolist(), amax.tolist(),
                     jmax.tolist(), 1.0 - 1e-14, 1e-9) is None
    lim = JointLimits(np.full(2, -10.0), np.full(2, 10.0), vmax, amax, jmax, np.full(2, np.inf))
    tr = double_s(JointTask(np.stack([q0, q1]), velocities=np.stack([v0, vf])), lim)
    assert tr.duration == pytest.approx(ruckig_duration(q0, q1, v0, vf, vmax, amax, jmax), rel=1e-8)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 7), st.booleans(), st.integers(0, 2**32 - 1))
def test_rest_and_far_motions_get_the_bits_of_the_sync_scalar_path(dof, at_rest, seed):
    # `_one_motion` repeats `_sync`'s scalar path in floats: the same operations, the same floats.
    rng = np.random.default_rng(seed)
    amax = rng.uniform(0.5, 20.0, dof)
    jmax = amax * rng.uniform(5.0, 500.0, dof)
    vmax = rng.uniform(0.2, 5.0, dof)
    v0, vf = (np.zeros(dof) if at_rest else rng.uniform(-1.0, 1.0, dof) * vmax for _ in range(2))
    delta = rng.choice([-1.0, 1.0], dof) * vmax * rng.uniform(0.5, 5.0, dof)
    q0 = rng.uniform(-1.0, 1.0, dof)
    wp, vel = np.stack([q0, q0 + delta]), np.stack([v0, vf])
    rows = one_._rows(q0.tolist(), (q0 + delta).tolist(), v0.tolist(), vf.tolist(), vmax.tolist(),
                      amax.tolist(), jmax.tolist(), 1.0 - 1e-14)[0]
    assume(not any(row[-1] for row in rows))  # no near row (those are solved to rounding, above)
    got = jl._one_pieces(wp, vel, vmax, amax, jmax)
    assert got is not None
    (x, c), = got[0]
    (want_x, want_c), = jl._batch_pieces(wp[:-1], wp[1:], vel[:-1], vel[1:], vmax, amax, jmax)
    np.testing.assert_array_equal(x, want_x)
    np.testing.assert_array_equal(c, want_c)


@settings(max_examples=150, deadline=None)
@given(_motion(), st.floats(-2.0, 2.0), st.booleans())
def test_path_length_bounds_contain_the_exact_position_range(motion, start, at_rest):
    # `_check_range` trusts q0 + (D -+ L)/2 as bounds of the range: they must contain the exact one
    # (position_range, from the pieces' own extrema), and without a reversal they are that range.
    delta, v0, vf, vmax, amax, jmax = motion
    if at_rest:
        v0, vf = np.zeros_like(v0), np.zeros_like(vf)
    n = delta.size
    q0 = np.full(n, start)
    wp, vel = np.stack([q0, q0 + delta]), np.stack([v0, vf])
    got = jl._one_pieces(wp, vel, vmax, amax, jmax)
    assume(got is not None)
    ((x, c),), lengths = got
    lo, hi = position_range(x, c)
    length = np.array(lengths)
    scale = 1e-12 * (1.0 + abs(start) + length)
    assert np.all(lo >= start + 0.5 * (delta - length) - scale)
    assert np.all(hi <= start + 0.5 * (delta + length) + scale)
    if at_rest:  # rest to rest never reverses: the bounds are the waypoints
        np.testing.assert_allclose(length, np.abs(delta), rtol=1e-12, atol=1e-15)


def test_a_reversal_past_the_joint_limit_is_still_caught():
    # Starting next to the lower limit while moving towards it, the joint overshoots past it; the
    # path-length bound reaches the limit, so the exact range decides and rejects the motion.
    vmax, amax, jmax = np.array([2.0, 2.0]), np.array([5.0, 5.0]), np.array([50.0, 50.0])
    lim = JointLimits(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), vmax, amax, jmax, np.full(2, np.inf))
    q0, q1 = np.array([-0.99, 0.0]), np.array([0.5, 0.5])
    task = JointTask(np.stack([q0, q1]), velocities=np.stack([np.array([-1.5, 0.0]), np.zeros(2)]))
    with pytest.raises(PlannerError, match=r"joint range of joint index 0 \(0-based\)"):
        double_s(task, lim)
    # the same motion from further inside reverses within the range: accepted, exact range inside
    task = JointTask(np.stack([q0 + 0.5, q1]), velocities=task.velocities)
    _, lengths = jl._one_pieces(task.waypoints, task.velocities, vmax, amax, jmax)
    assert not jl._inside_by_length(task.waypoints, lengths, lim.position_lower, lim.position_upper)
    tr = double_s(task, lim)
    lo, _ = position_range(tr.breakpoints, tr.coefficients)
    assert lo[0] < q0[0] + 0.5 and lo[0] >= -1.0
