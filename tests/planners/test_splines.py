"""cubic_spline by its defining conditions, B-spline fits and their report, the classroom Bezier."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from _helpers import assert_continuous, assert_derivatives_match_fd, joint_tasks
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import BSpline
from scipy.optimize import brentq

from trajsim.limits import JointLimits
from trajsim.planners import get
from trajsim.planners.splines import bspline_fit
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial


def _plan(kind: str, task: JointTask, **options):
    return get(kind).factory(task, JointLimits.unlimited(task.dof), **options)


def _random_task(rng: np.random.Generator, n: int = 12, dof: int = 4, T: float = 6.0) -> JointTask:
    t = np.sort(rng.uniform(0, T, n))
    t = np.concatenate([[0.0], t[1:] + 0.05 * np.arange(1, n)])
    return JointTask(rng.uniform(-2, 2, (n, dof)), t, rng.uniform(-1, 1, (n, dof)))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), bc=st.sampled_from(["natural", "clamped", "not-a-knot", "periodic"]))
def test_cubic_spline_meets_its_defining_conditions(seed: int, bc: str) -> None:
    """A piecewise cubic through the waypoints, C2, and the two end conditions of `bc`, all
    evaluated on the result. Together these determine the spline uniquely."""
    rng = np.random.default_rng(seed)
    task = _random_task(rng)
    wp = task.waypoints.copy()
    if bc == "periodic":
        wp[-1] = wp[0]
        task = JointTask(wp, task.times, task.velocities)
    traj = _plan("cubic_spline", task, bc=bc)
    t, T = task.times, task.times[-1]
    assert traj.degree <= 3
    np.testing.assert_array_equal(traj.breakpoints, t)
    np.testing.assert_allclose(traj.sample(t).q, wp, rtol=0, atol=1e-9)
    assert_continuous(traj, 2)
    ends = traj.sample([0.0, T])
    scale = [1.0 + np.abs(traj.peak(order)).max() for order in range(4)]
    if bc == "clamped":
        np.testing.assert_allclose(ends.qd, task.velocities[[0, -1]], rtol=0, atol=1e-9 * scale[1])
    elif bc == "natural":
        np.testing.assert_allclose(ends.qdd, 0.0, rtol=0, atol=1e-9 * scale[2])
    elif bc == "periodic":
        for order in range(3):
            d = ends.derivative(order)
            np.testing.assert_allclose(d[0], d[1], rtol=0, atol=1e-9 * scale[order])
    else:
        # not-a-knot: the jerk (constant on each piece) does not jump at t_1 and t_{N-2}, so the
        # first two and the last two pieces are one cubic each; elsewhere it does jump.
        eps = 1e-3 * np.diff(t).min()
        jerk = {i: traj.sample([t[i] - eps, t[i] + eps]).qddd for i in (1, 2, t.size - 2)}
        for i in (1, t.size - 2):
            np.testing.assert_allclose(jerk[i][0], jerk[i][1], rtol=0, atol=1e-8 * scale[3])
        assert np.abs(jerk[2][0] - jerk[2][1]).max() > 1e-6 * scale[3]
    assert_derivatives_match_fd(traj, rng)


def test_cubic_spline_boundary_conditions_evaluated() -> None:
    task = _random_task(np.random.default_rng(7))
    T = task.times[-1]
    clamped = _plan("cubic_spline", task, bc="clamped").sample([0.0, T])
    np.testing.assert_allclose(clamped.qd, task.velocities[[0, -1]], atol=1e-9)
    natural = _plan("cubic_spline", task, bc="natural").sample([0.0, T])
    np.testing.assert_allclose(natural.qdd, 0.0, atol=1e-9)
    rest = _plan("cubic_spline", JointTask(task.waypoints, task.times)).sample([0.0, T])
    np.testing.assert_allclose(rest.qd, 0.0, atol=1e-9)
    assert_derivatives_match_fd(_plan("cubic_spline", task), np.random.default_rng(0))


def test_cubic_spline_errors() -> None:
    task = _random_task(np.random.default_rng(8))
    with pytest.raises(ValueError, match=r"periodic.*waypoints"):
        _plan("cubic_spline", task, bc="periodic")
    with pytest.raises(ValueError, match="bc"):
        _plan("cubic_spline", task, bc="relaxed")
    with pytest.raises(ValueError, match="times"):
        _plan("cubic_spline", JointTask(task.waypoints))


def test_bspline_least_squares_solves_the_normal_equations_and_reports_error() -> None:
    rng = np.random.default_rng(9)
    t = np.linspace(0, 5, 40)
    clean = np.stack([np.sin(t), np.cos(0.7 * t), 0.3 * t], axis=1)
    task = JointTask(clean + rng.normal(0, 0.02, clean.shape), t)
    traj, report = bspline_fit(task, degree=3, control_points=10, rest_ends=False)
    assert report.control_points == 10 and report.degree == 3
    err = traj.sample(t).q - task.waypoints
    dist = np.linalg.norm(err, axis=1)
    assert report.max_distance_rad == pytest.approx(dist.max(), rel=1e-12)
    assert report.rms_distance_rad == pytest.approx(np.sqrt(np.mean(dist**2)), rel=1e-12)
    # An approximation: close to the clean curve, not through the noisy points.
    assert 0.005 < report.rms_distance_rad < 0.06
    assert np.abs(traj.sample(t).q - clean).max() < 0.05
    # The fit is a cubic spline on its knots (read back from our breakpoints, the distinct
    # knots): B-spline coefficients reproduce it on a dense grid ...
    knots = _knots(traj, 3)
    dense = np.linspace(0.0, 5.0, 501)
    B_dense = BSpline.design_matrix(dense, knots, 3).toarray()
    c = np.linalg.lstsq(B_dense, traj(dense), rcond=None)[0]
    assert c.shape[0] == 10
    np.testing.assert_allclose(B_dense @ c, traj(dense), rtol=0, atol=1e-9)
    assert_continuous(traj, 2)
    # ... and those coefficients solve the least-squares normal equations B'(B c - W) = 0,
    # B the design matrix at the data sites: the residual is orthogonal to every basis spline.
    B = BSpline.design_matrix(t, knots, 3).toarray()
    residual = B @ c - task.waypoints
    assert np.abs(residual).max() > 1e-2  # not interpolating, so the condition is not trivial
    np.testing.assert_allclose(B.T @ residual, 0.0, rtol=0, atol=1e-9)
    # As many coefficients as points: the fit interpolates.
    interpolant = bspline_fit(task, control_points=40, rest_ends=False)[1]
    np.testing.assert_allclose(interpolant.max_distance_rad, 0.0, atol=1e-9)


def test_bspline_smoothing_trades_precision_for_smoothness() -> None:
    rng = np.random.default_rng(10)
    t = np.linspace(0, 4, 50)
    wp = np.stack([np.sin(t), np.sin(2 * t)], axis=1) + rng.normal(0, 0.01, (50, 2))
    task = JointTask(wp, t)
    exact, r0 = bspline_fit(task, smoothing=0.0, rest_ends=False)
    smooth, r1 = bspline_fit(task, smoothing=50 * 0.01**2 * 2, rest_ends=False)
    assert r0.max_distance_rad < 1e-9 < r1.max_distance_rad
    # the smoothing fit uses fewer knots and has far less jerk
    assert smooth.breakpoints.size < exact.breakpoints.size
    assert smooth.peak(3).max() < 0.5 * exact.peak(3).max()
    sse = np.sum(np.linalg.norm(smooth.sample(t).q - wp, axis=1) ** 2)
    assert sse <= 50 * 0.01**2 * 2 * (1 + 2e-3)  # FITPACK meets s to 0.1 %


def test_bspline_errors() -> None:
    task = JointTask(np.random.default_rng(11).uniform(-1, 1, (4, 2)), [0, 1, 2, 3.0])
    with pytest.raises(ValueError, match="degree"):
        bspline_fit(task, degree=4)
    with pytest.raises(ValueError, match="degree"):
        bspline_fit(task, degree=0)
    with pytest.raises(ValueError, match="control_points"):
        bspline_fit(task, degree=3, control_points=3, rest_ends=False)
    with pytest.raises(ValueError, match="smoothing"):
        bspline_fit(task, degree=2, smoothing=-1.0, rest_ends=False)
    with pytest.raises(ValueError, match="smoothing"):
        _plan("bspline", task, degree=2, smoothing=1.0, control_points=3)


def test_bezier_equals_uniform_cubic_bspline_of_the_polygon() -> None:
    """Equal times: between the end spans the construction is the uniform cubic B-spline (scipy)."""
    rng = np.random.default_rng(12)
    n, T = 8, 0.5
    P = rng.uniform(-1, 1, (n, 3))
    traj = _plan("bezier", JointTask(P, T * np.arange(n)))
    ref = BSpline(T * (np.arange(n + 4) - 2.0), P, 3)
    t = np.linspace(T, (n - 2) * T, 500, endpoint=False)  # spans 1 .. n - 3
    s = traj.sample(t)
    for order, name in enumerate(("q", "qd", "qdd", "qddd")):
        np.testing.assert_allclose(getattr(s, name), ref(t, order), atol=1e-9)
    ends = traj.sample([0.0, (n - 1) * T])
    np.testing.assert_allclose(ends.q, P[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(ends.qd, 0.0, atol=1e-12)
    assert np.abs(traj.sample(T * np.arange(1, n - 1)).q - P[1:-1]).max() > 1e-3  # not interpolating


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 8), dof=st.integers(1, 4))
def test_bezier_meets_given_end_velocities(seed: int, n: int, dof: int) -> None:
    """Nonzero end velocities: evaluated at t = 0 and T, and by one-sided differences of q there."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 2.0, n - 1))])
    v = rng.uniform(-1.0, 1.0, (n, dof))
    v[[0, -1]] = rng.choice([-1.0, 1.0], (2, dof)) * rng.uniform(0.3, 1.5, (2, dof))  # |v| >= 0.3
    task = JointTask(rng.uniform(-2, 2, (n, dof)), t, v)
    traj = _plan("bezier", task)
    T = t[-1]
    ends = traj.sample([0.0, T])
    np.testing.assert_allclose(ends.q, task.waypoints[[0, -1]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ends.qd, v[[0, -1]], rtol=0, atol=1e-9)
    # Second-order one-sided differences of the position alone, into the trajectory at each end.
    h = 1e-4 * np.diff(t).min()
    for end, sign, row in ((0.0, 1.0, 0), (T, -1.0, -1)):
        q0, q1, q2 = traj.sample([end, end + sign * h, end + sign * 2 * h]).q
        fd = sign * (-3.0 * q0 + 4.0 * q1 - q2) / (2.0 * h)
        np.testing.assert_allclose(fd, v[row], rtol=0, atol=1e-6 * (1.0 + traj.peak(3).max()))
    assert_continuous(traj, 1, rtol=1e-8)
    assert_derivatives_match_fd(traj, rng)


@settings(max_examples=30, deadline=None)
@given(
    task=joint_tasks(min_points=2),
    kind=st.sampled_from(["cubic_spline", "bezier", "bspline", "bspline_smooth"]),
)
def test_spline_property(task: JointTask, kind: str) -> None:
    n = task.waypoints.shape[0]
    if kind.startswith("bspline"):
        degree = min(3, n - 1)
        rest = n >= 2 * degree + 1  # rest_ends fixes `degree` (<= 3) coefficients at each end
        options = {"degree": degree, "rest_ends": rest}
        if kind == "bspline_smooth":
            options["smoothing"] = 0.1
        traj = _plan("bspline", task, **options)
        if not rest:
            with pytest.raises(ValueError, match="waypoints"):
                _plan("bspline", task, **{**options, "rest_ends": True})
    else:
        traj = _plan(kind, task)
    assert traj.start == 0.0 and traj.duration == pytest.approx(task.times[-1], rel=1e-12)
    assert np.all(np.isfinite(traj.coefficients))
    assert_continuous(traj, 1, rtol=1e-8)
    if kind == "cubic_spline":
        np.testing.assert_allclose(traj.sample(task.times).q, task.waypoints, atol=1e-9)
        assert_continuous(traj, 2, rtol=1e-8)
    if kind == "bezier" or (kind.startswith("bspline") and options["rest_ends"]):
        ends = traj.sample([0.0, task.times[-1]])
        np.testing.assert_allclose(ends.q, task.waypoints[[0, -1]], atol=1e-9)
        np.testing.assert_allclose(ends.qd, 0.0, atol=1e-9)


# ---- rest_ends: B-spline fits that start and stop at rest on the end waypoints -------------------


def _noisy_task(rng: np.random.Generator, n: int, dof: int, sigma: float = 0.02) -> JointTask:
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.5, n - 1))])
    freq, phase = rng.uniform(0.3, 2.0, dof), rng.uniform(0, 2 * np.pi, dof)
    clean = np.sin(np.outer(t, freq) + phase)
    return JointTask(clean + rng.normal(0, sigma, clean.shape), t)


def _knots(traj: PiecewisePolynomial, k: int) -> np.ndarray:
    """The clamped knot vector, read back from the distinct knots (our breakpoints)."""
    x = traj.breakpoints
    return np.concatenate([[x[0]] * k, x, [x[-1]] * k])


def _rest_constraints(knots: np.ndarray, k: int, w: np.ndarray, orders: int):
    """Rows d^j B/dt^j at both ends (j < orders), evaluated by scipy; targets w_0, 0, .., w_end, 0, .."""
    basis = BSpline(knots, np.eye(knots.size - k - 1), k)
    rows = [basis(knots[0], nu) for nu in range(orders)] + [basis(knots[-1], nu) for nu in range(orders)]
    zero = np.zeros((orders - 1, w.shape[1]))
    return basis, np.array(rows), np.vstack([w[:1], zero, w[-1:], zero])


def _isj_exact(spl_or_traj, knots: np.ndarray) -> float:
    """Integrated squared jerk of a cubic: its jerk is constant per span, so midpoints are exact."""
    x = np.unique(knots)
    mid = 0.5 * (x[:-1] + x[1:])
    jerk = spl_or_traj(mid, 3) if isinstance(spl_or_traj, BSpline) else spl_or_traj.sample(mid).qddd
    return float(np.sum(np.diff(x)[:, None] * jerk.reshape(mid.size, -1) ** 2))


def test_bspline_rest_ends_is_the_constrained_least_squares_fit() -> None:
    """Ends at rest (evaluated and by finite differences) and equal to a KKT solve of the same problem."""
    rng = np.random.default_rng(21)
    task = _noisy_task(rng, 40, 3)
    traj, report = bspline_fit(task, degree=3, control_points=12)
    T = task.times[-1]
    ends = traj.sample([0.0, T])
    np.testing.assert_allclose(ends.q, task.waypoints[[0, -1]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ends.qd, 0.0, atol=1e-9)
    np.testing.assert_allclose(ends.qdd, 0.0, atol=1e-9)
    # Finite differences of the position alone: at rest with zero acceleration the curve leaves
    # its end as h^3, so doubling h multiplies the displacement by 8 (a velocity would give 2).
    h = 1e-3 * T
    for end, sign in ((0.0, 1.0), (T, -1.0)):
        d1, d2 = (np.linalg.norm(traj.sample([end + sign * x]).q[0] - traj.sample([end]).q[0])
                  for x in (h, 2 * h))  # fmt: skip
        assert 7.5 < d2 / d1 < 8.5
    # Independent reference: minimise ||B c - W||^2 subject to the end conditions written as
    # derivative rows (not as equal coefficients), by the KKT system.
    knots = _knots(traj, 3)
    basis, A, b = _rest_constraints(knots, 3, task.waypoints, 3)
    B = basis(task.times)
    kkt = np.block([[B.T @ B, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
    sol = np.linalg.solve(kkt, np.vstack([B.T @ task.waypoints, b]))[: B.shape[1]]
    t = np.linspace(0.0, T, 777)
    np.testing.assert_allclose(traj.sample(t).q, BSpline(knots, sol, 3)(t), atol=1e-9)
    assert report.control_points == 12
    assert_continuous(traj, 2)
    # Without rest_ends the fit on the same knots starts wherever it falls.
    free = bspline_fit(task, degree=3, control_points=12, rest_ends=False)[0].sample([0.0]).qd
    assert np.abs(free).max() > 1e-3


def test_bspline_rest_ends_error_shrinks_with_more_control_points() -> None:
    t = np.linspace(0.0, 3.0, 200)
    clean = np.stack([np.sin(2 * t), np.cos(t) + 0.3 * t], axis=1)  # moving at both ends
    task = JointTask(clean, t)
    reports = [bspline_fit(task, control_points=m)[1] for m in (8, 12, 20, 40, 80)]
    max_err = [r.max_distance_rad for r in reports]
    rms_err = [r.rms_distance_rad for r in reports]
    assert np.all(np.diff(max_err) < 0) and np.all(np.diff(rms_err) < 0)
    assert rms_err[-1] < 0.2 * rms_err[0]


def test_bspline_rest_ends_smoothing_meets_s_and_is_least_jerk() -> None:
    """SSE = s; isj falls as s grows; and the KKT solution of min isj s.t. SSE <= s (ends at rest) agrees."""
    rng = np.random.default_rng(22)
    task = _noisy_task(rng, 14, 1, sigma=0.03)
    w, t = task.waypoints, task.times
    # The floor: with the ends pinned at rest, even the unpenalised fit (one coefficient per
    # waypoint) misses; below it `smoothing` gives that fit.
    unpenalised = bspline_fit(task, control_points=14)[0]
    floor = np.sum((unpenalised.sample(t).q - w) ** 2)
    below = bspline_fit(task, smoothing=0.5 * floor)[0]
    np.testing.assert_allclose(below.sample(t).q, unpenalised.sample(t).q, atol=1e-7)
    targets = np.array([1.5, 2.0, 3.0, 5.0]) * floor
    fits = [bspline_fit(task, smoothing=s)[0] for s in targets]
    knots = _knots(fits[0], 3)
    for traj, s in zip(fits, targets, strict=True):
        np.testing.assert_allclose(np.sum((traj.sample(t).q - w) ** 2), s, rtol=1e-6)
        ends = traj.sample([0.0, t[-1]])
        np.testing.assert_allclose(ends.q, w[[0, -1]], atol=1e-9)
        np.testing.assert_allclose(np.stack([ends.qd, ends.qdd]), 0.0, atol=1e-9)
    isj = [_isj_exact(traj, knots) for traj in fits]
    assert np.all(np.diff(isj) < 0)
    # Independent reference on the same knots: all coefficients free, end conditions as rows,
    # the Gram by quadrature, the constrained optimum from its KKT conditions.
    basis, A, b = _rest_constraints(knots, 3, w, 3)
    B, s = basis(t), targets[1]
    c_ref = _least_jerk_fit(_jerk_gram_quad(knots, 3), A, b[:, 0], B, w[:, 0], s)
    assert isj[1] <= _isj_exact(BSpline(knots, c_ref, 3), knots) * (1 + 1e-6)
    tt = np.linspace(0.0, t[-1], 301)
    scale = np.abs(w).max()
    np.testing.assert_allclose(fits[1].sample(tt).q[:, 0], basis(tt) @ c_ref, atol=1e-6 * scale)


def _least_jerk_fit(G: np.ndarray, A: np.ndarray, b: np.ndarray, B: np.ndarray, w: np.ndarray, s: float):
    r"""argmin c'Gc  s.t.  A c = b,  ||B c - w||^2 <= s, from the KKT conditions of this convex problem.

    With the inequality active, stationarity reads (G + mu B'B) c + A' nu / 2 = mu B'w for a
    multiplier mu > 0: a linear solve for each mu, and mu is the root of SSE(mu) = s (SSE falls
    as mu grows). A dense solve and a bracketing root find: no optimiser's stopping rule decides
    the result, so it is the same on every CPU to rounding.
    """
    n, e = G.shape[0], A.shape[0]

    def coefficients(log_mu: float) -> np.ndarray:
        mu = np.exp(log_mu)
        kkt = np.block([[G + mu * B.T @ B, A.T], [A, np.zeros((e, e))]])
        return np.linalg.solve(kkt, np.concatenate([mu * B.T @ w, b]))[:n]

    def excess(log_mu: float) -> float:
        return float(np.sum((B @ coefficients(log_mu) - w) ** 2)) - s

    lo, hi = -30.0, 30.0
    assert excess(lo) > 0.0 > excess(hi), "s must lie between the least-jerk and the least-squares fits"
    return coefficients(brentq(excess, lo, hi, xtol=1e-12, rtol=1e-14))


def _jerk_gram_quad(knots: np.ndarray, k: int) -> np.ndarray:
    """G_ij = integral of B_i^(3) B_j^(3) over the knot range, span by span, by scipy.integrate.quad."""
    m = knots.size - k - 1
    jerk = [BSpline(knots, np.eye(m)[i], k).derivative(3) for i in range(m)]
    G = np.zeros((m, m))
    x = np.unique(knots)
    for a, b in itertools.pairwise(x):
        live = [i for i in range(m) if knots[i] <= a and b <= knots[i + k + 1]]  # B_i's support
        for i in live:
            for j in (j for j in live if j >= i):
                G[i, j] += quad(
                    lambda u, i=i, j=j: jerk[i](u) * jerk[j](u), a, b, epsabs=1e-10, epsrel=1e-12
                )[0]
                G[j, i] = G[i, j]
    return G


def _isj_quad(jerk, x: np.ndarray) -> float:
    """Integrated squared jerk, `jerk(u)` the jerk vector, by scipy.integrate.quad on each piece of x."""
    return sum(
        quad(lambda u: float(np.sum(np.asarray(jerk(u)) ** 2)), a, b, epsabs=1e-10, epsrel=1e-12)[0]
        for a, b in itertools.pairwise(x)
    )


@pytest.mark.parametrize("degree", [4, 5])
def test_bspline_rest_ends_smoothing_is_least_jerk_at_high_degree(degree: int) -> None:
    """As the degree-3 KKT check above, at degrees 4 and 5, where the squared jerk is a
    polynomial of degree 2 and 4 per span and so a low-order quadrature would not be exact.
    The reference integrates it with scipy.integrate.quad."""
    k = degree
    rng = np.random.default_rng(22)
    task = _noisy_task(rng, 14, 1, sigma=0.03)
    w, t = task.waypoints, task.times
    unpenalised = bspline_fit(task, degree=k, control_points=14)[0]
    s = 2.0 * np.sum((unpenalised.sample(t).q - w) ** 2)
    fit = bspline_fit(task, degree=k, smoothing=s)[0]
    np.testing.assert_allclose(np.sum((fit.sample(t).q - w) ** 2), s, rtol=1e-6)
    knots = _knots(fit, k)
    basis, A, b = _rest_constraints(knots, k, w, 3)
    B, G = basis(t), _jerk_gram_quad(knots, k)
    c_ref = _least_jerk_fit(G, A, b[:, 0], B, w[:, 0], s)
    isj = _isj_quad(lambda u: fit.sample([u]).qddd, fit.breakpoints)
    # the Gram reproduces the directly integrated jerk of the optimiser's spline
    optimum = BSpline(knots, c_ref, k).derivative(3)
    isj_ref = _isj_quad(lambda u: optimum(u), fit.breakpoints)
    np.testing.assert_allclose(isj_ref, c_ref @ G @ c_ref, rtol=1e-9)
    assert isj <= isj_ref * (1 + 1e-6)
    tt = np.linspace(0.0, t[-1], 301)
    np.testing.assert_allclose(fit.sample(tt).q[:, 0], basis(tt) @ c_ref, atol=1e-6 * np.abs(w).max())


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(7, 40),
    dof=st.integers(1, 4),
    degree=st.integers(1, 5),
    variant=st.sampled_from(["control_points", "smoothing", "default"]),
)
def test_bspline_rest_ends_property(seed: int, n: int, dof: int, degree: int, variant: str) -> None:
    """Random noisy data: exact end waypoints, as many zero end derivatives as the degree allows."""
    rng = np.random.default_rng(seed)
    task = _noisy_task(rng, n, dof)
    r = min(degree, 3)
    options: dict = {"degree": degree}
    if variant == "control_points":
        options["control_points"] = int(rng.integers(2 * r + 1, n + 1))
    elif variant == "smoothing":
        options["smoothing"] = float(rng.uniform(0.3, 3.0) * n * dof * 0.02**2)
    traj, report = bspline_fit(task, **options)
    assert np.all(np.isfinite(traj.coefficients))
    T = task.times[-1]
    ends = traj.sample([0.0, T])
    np.testing.assert_allclose(ends.q, task.waypoints[[0, -1]], rtol=0, atol=1e-9)
    for order in range(1, r):  # velocity from degree 2, acceleration from degree 3
        scale = 1.0 + traj.peak(order).max()
        np.testing.assert_allclose(ends.derivative(order), 0.0, atol=1e-9 * scale)
    if degree <= 2:  # the next derivative is free: it is generically not zero
        assert np.abs(ends.derivative(r)).max() > 1e-6
    if degree >= 2:
        assert_continuous(traj, degree - 1, rtol=1e-7)
    if variant == "smoothing":  # SSE = s, clamped to what the penalty reaches (`rest_smoothing`)
        sse = np.sum((traj.sample(task.times).q - task.waypoints) ** 2)
        floor = bspline_fit(task, degree=degree, control_points=n)[1].rms_distance_rad ** 2 * n
        stiff = bspline_fit(task, degree=degree, smoothing=1e12)[0]  # the penalty alone: lambda -> inf
        ceiling = np.sum((stiff.sample(task.times).q - task.waypoints) ** 2)
        np.testing.assert_allclose(sse, min(max(options["smoothing"], floor), ceiling), rtol=1e-6)
    assert report.max_distance_rad >= report.rms_distance_rad


def test_bspline_rest_ends_errors() -> None:
    task = _noisy_task(np.random.default_rng(23), 10, 2)
    with pytest.raises(ValueError, match=r"rest_ends.*7 `waypoints`, got 6"):
        bspline_fit(JointTask(task.waypoints[:6], task.times[:6]))
    with pytest.raises(ValueError, match=r"waypoints"):
        bspline_fit(JointTask(task.waypoints[:4], task.times[:4]), degree=2)
    bspline_fit(JointTask(task.waypoints[:5], task.times[:5]), degree=2)  # 2 * 2 + 1 is enough
    with pytest.raises(ValueError, match=r"control_points.*7\.\.10"):
        bspline_fit(task, control_points=6)
    with pytest.raises(ValueError, match="rest_ends"):
        _plan("bspline", task, rest_ends="yes")
    with pytest.raises(ValueError, match="smoothing"):
        bspline_fit(task, smoothing="a lot")
