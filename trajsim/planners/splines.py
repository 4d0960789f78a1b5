r"""Interpolating cubic splines, B-spline approximation, and the classroom Bezier "spline by hand".

- `cubic_spline` wraps scipy's `CubicSpline` (C2, through every waypoint).
- `bspline` fits (does not interpolate) a B-spline of a chosen degree, by
  smoothing or by least squares on `control_points` coefficients, knots shared
  by all joints. With `rest_ends` (the default) it starts and stops at rest
  exactly on the first and last waypoints (`_rest_bspline`), as a robot
  reference must; without, it is scipy's `make_splprep` / `make_lsq_spline`.
  `bspline_fit` returns the trajectory with a `FitReport`.
- `bezier` builds the classroom "spline by hand": one cubic Bezier per span,
  written out here because scipy has no such construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from trajsim.limits import JointLimits
from trajsim.planners._piecewise import choice, task_times
from trajsim.planners._rest_bspline import rest_count, rest_lsq, rest_smoothing
from trajsim.planners.registry import register
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

if TYPE_CHECKING:
    from scipy.interpolate import BSpline


@register(
    "cubic_spline",
    options=("bc",),
    summary="interpolating C2 cubic spline (natural, clamped, not-a-knot, periodic)",
    needs_times=True,
)
def cubic_spline(task: JointTask, limits: JointLimits, bc: str = "clamped") -> PiecewisePolynomial:
    """scipy's CubicSpline through every waypoint at `task.times`.

    Args:
        bc: "clamped" (end velocities from the task, zero by default: rest to
            rest), "natural" (zero end accelerations), "not-a-knot", or
            "periodic" (first and last waypoints must be equal).
    """
    from scipy.interpolate import CubicSpline

    choice("bc", bc, ("natural", "clamped", "not-a-knot", "periodic"))
    t, q = task_times(task, "cubic_spline"), task.waypoints.copy()
    bc_type: object = bc
    if bc == "clamped":
        bc_type = ((1, task.boundary("velocities", 0)), (1, task.boundary("velocities", -1)))
    elif bc == "periodic":
        if not np.allclose(q[0], q[-1], rtol=0.0, atol=1e-12):
            raise ValueError(
                f"`bc` = 'periodic' needs equal first and last `waypoints`, got {q[0].tolist()} "
                f"and {q[-1].tolist()}"
            )
        q[-1] = q[0]
    return PiecewisePolynomial.from_ppoly(CubicSpline(t, q, axis=0, bc_type=bc_type))


@dataclass(frozen=True)
class FitReport:
    """How far a B-spline approximation is from the waypoints it was fitted to.

    Attributes:
        max_distance_rad: max over waypoints of the joint-space distance ||q(t_i) - w_i||.
        rms_distance_rad: RMS of that distance over the waypoints.
        max_joint_error_rad: max |q_j(t_i) - w_ij| per joint, (dof,).
        degree: spline degree.
        control_points: number of B-spline coefficients per joint.
    """

    max_distance_rad: float
    rms_distance_rad: float
    max_joint_error_rad: np.ndarray
    degree: int
    control_points: int


def _averaged_knots(t: np.ndarray, n_ctrl: int, k: int) -> np.ndarray:
    """Clamped knots from de Boor's averaging of `n_ctrl` parameters resampled from the data times.

    The parameters are the data times interpolated at `n_ctrl` evenly spaced
    indices; interior knot j is the mean of parameters j .. j + k - 1. With
    `n_ctrl` = N this is the classical interpolation knot choice; in general
    every knot span holds data (the Schoenberg-Whitney conditions), so the
    least-squares problem is well posed.
    """
    tau = np.interp(np.linspace(0.0, t.size - 1.0, n_ctrl), np.arange(t.size), t)
    inner = np.array([tau[j : j + k].mean() for j in range(1, n_ctrl - k)])
    return np.concatenate([np.full(k + 1, t[0]), inner, np.full(k + 1, t[-1])])


def _to_piecewise(spl: BSpline) -> PiecewisePolynomial:
    """Per-joint `PPoly.from_spline` (it takes one column at a time), empty knot spans dropped."""
    from scipy.interpolate import PPoly

    cols = [PPoly.from_spline((spl.t, spl.c[:, j], spl.k)) for j in range(spl.c.shape[1])]
    x = cols[0].x
    keep = np.diff(x) > 0.0
    xs = np.concatenate([x[:-1][keep], [x[-1]]])
    return PiecewisePolynomial(xs, np.stack([p.c[:, keep] for p in cols], axis=-1))


# One coefficient per waypoint is plenty for a penalised fit (Eilers & Marx use 20-40 spans); the
# cap bounds its O(n^3) eigen-decomposition on long demonstrations.
_SMOOTHING_MAX_CTRL = 200


def bspline_fit(
    task: JointTask,
    degree: int = 3,
    smoothing: float | None = None,
    control_points: int | None = None,
    rest_ends: bool = True,
) -> tuple[PiecewisePolynomial, FitReport]:
    r"""Approximate the waypoints with a B-spline and report the fitting error.

    Exactly one of `smoothing` and `control_points` may be given; with
    neither, `control_points` = max(minimum, N // 3). Knots are clamped
    (de Boor's averaging of the data times, `_averaged_knots`).

    `rest_ends` = True: the fit passes exactly through the first and last
    waypoints with zero velocity and acceleration there (degree >= 3; degree 2
    zero velocity only, degree 1 position only: r = min(degree, 3) coefficients
    are fixed at each end, so at least 2r + 1 control points, hence waypoints,
    are needed). `control_points`: least squares for the other coefficients.
    `smoothing` = s: one coefficient per waypoint (at most 200) and a penalty
    :math:`\lambda \int \|q^{(p)}\|^2 dt`, p = min(degree, 3), whose weight is
    found so that :math:`\sum_i \|q(t_i) - w_i\|^2 = s` (clamped to the
    reachable range: s below the unpenalised residual gives that least-squares
    fit). See `_rest_bspline`.

    `rest_ends` = False: the fit starts and ends where it falls, ignoring the
    boundary velocities. `control_points`: scipy `make_lsq_spline`;
    `smoothing` = s: scipy `make_splprep`, the fewest knots with
    :math:`\sum_i \|q(t_i) - w_i\|^2 \le s` (to FITPACK's 0.1 %).

    Raises:
        ValueError: degree outside 1..5 or >= the number of waypoints; too
            few waypoints for `rest_ends`; bad smoothing or control-point count.
    """
    from scipy.interpolate import BSpline, make_lsq_spline, make_splprep

    t, q = task_times(task, "bspline"), task.waypoints
    n = q.shape[0]
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or not 1 <= degree <= 5:
        raise ValueError(f"`degree` must be an integer in 1..5, got {degree!r}")
    k = int(degree)
    if k >= n:
        raise ValueError(f"`degree` {k} is too high for {n} waypoints (needs degree < {n})")
    if not isinstance(rest_ends, bool | np.bool_):
        raise ValueError(f"`rest_ends` must be true or false, got {rest_ends!r}")
    if smoothing is not None and control_points is not None:
        raise ValueError("give `smoothing` or `control_points`, not both")
    number = isinstance(smoothing, int | float | np.number) and not isinstance(smoothing, bool)
    s = float(smoothing) if number else 0.0
    if (smoothing is not None and not number) or not np.isfinite(s) or s < 0.0:
        raise ValueError(f"`smoothing` must be a non-negative number, got {smoothing!r}")
    r = rest_count(k) if rest_ends else 0
    least = 2 * r + 1 if rest_ends else k + 1  # rest_ends: at least one fitted coefficient
    if n < least:
        raise ValueError(
            f"`rest_ends` = true with `degree` {k} fixes {r} coefficients at each end and needs at "
            f"least {least} `waypoints`, got {n} (pass rest_ends = false or a lower degree)"
        )
    if smoothing is not None:
        if rest_ends:
            spl = rest_smoothing(t, q, _averaged_knots(t, min(n, _SMOOTHING_MAX_CTRL), k), k, s)
        else:
            spl, _ = make_splprep(list(q.T), u=t, k=k, s=s)
            spl = BSpline(spl.t, np.asarray(spl.c).reshape(len(spl.t) - k - 1, -1), k)
    else:
        n_ctrl = max(least, n // 3) if control_points is None else control_points
        if isinstance(n_ctrl, bool) or not isinstance(n_ctrl, int | np.integer) or not least <= n_ctrl <= n:
            extra = f" with `rest_ends` and degree {k}" if rest_ends else ""
            raise ValueError(f"`control_points` must be an integer in {least}..{n}{extra}, got {n_ctrl!r}")
        knots = _averaged_knots(t, int(n_ctrl), k)
        spl = rest_lsq(t, q, knots, k) if rest_ends else make_lsq_spline(t, q, knots, k=k, axis=0)
    traj = _to_piecewise(spl)
    err = traj(t) - q
    dist = np.linalg.norm(err, axis=1)
    report = FitReport(
        float(dist.max()), float(np.sqrt(np.mean(dist**2))), np.abs(err).max(axis=0), k, spl.c.shape[0]
    )
    return traj, report


@register(
    "bspline",
    options=("degree", "smoothing", "control_points", "rest_ends"),
    summary="B-spline approximation: near, not through, the interior waypoints (control_points or smoothing "
    "set how near), at rest on the end waypoints by default",
    needs_times=True,
)
def bspline(
    task: JointTask,
    limits: JointLimits,
    degree: int = 3,
    smoothing: float | None = None,
    control_points: int | None = None,
    rest_ends: bool = True,
) -> PiecewisePolynomial:
    """The trajectory of `bspline_fit` (call that for the `FitReport`)."""
    return bspline_fit(task, degree, smoothing, control_points, rest_ends)[0]


@register(
    "bezier",
    summary="spline by hand: polygon thirds, anchors across each vertex, a cubic Bezier per span",
    needs_times=True,
)
def bezier(task: JointTask, limits: JointLimits) -> PiecewisePolynomial:
    r"""One cubic Bezier per waypoint interval, from the classroom construction
    (docs/design.md, "Via points and the Bézier spline by hand").

    Span i (waypoints :math:`P_i, P_{i+1}`, times :math:`[t_i, t_{i+1}]`, duration
    :math:`T_i`) has inner control points at its thirds,
    :math:`A_i = P_i + (P_{i+1} - P_i)/3`, :math:`B_i = P_i + 2(P_{i+1} - P_i)/3`,
    and anchors :math:`S_i` on the segment :math:`B_{i-1} A_i` across vertex
    :math:`P_i`: its midpoint for equal times (as taught), in general
    :math:`S_i = (T_i B_{i-1} + T_{i-1} A_i)/(T_{i-1} + T_i)`, which makes the
    velocity continuous for any times. The curve on span i is the Bezier of
    :math:`(S_i, A_i, B_i, S_{i+1})` with :math:`u = (t - t_i)/T_i`.

    It passes through the first and last waypoints but NOT through the
    interior ones (it cuts their corners: away from the ends it is the uniform
    cubic B-spline of the waypoint polygon). At the ends :math:`S_0 = P_0` and
    :math:`A_0 = P_0 + \dot q_0 T_0/3` (and the mirror at the end), so the task's
    boundary velocities (zero by default) hold. It is C1 at every knot; for
    equal time intervals also C2 at every knot except the second and the
    second-to-last, where moving :math:`A_0`, :math:`B_{N-2}` for the end
    velocities breaks the thirds.
    """
    t, P = task_times(task, "bezier"), task.waypoints
    T = np.diff(t)[:, None]
    A = P[:-1] + (P[1:] - P[:-1]) / 3.0
    B = P[:-1] + 2.0 * (P[1:] - P[:-1]) / 3.0
    A[0] = P[0] + task.boundary("velocities", 0) * T[0] / 3.0
    B[-1] = P[-1] - task.boundary("velocities", -1) * T[-1] / 3.0
    S = np.empty_like(P)
    S[0], S[-1] = P[0], P[-1]
    S[1:-1] = (T[1:] * B[:-1] + T[:-1] * A[1:]) / (T[:-1] + T[1:])
    P0, P1, P2, P3 = S[:-1], A, B, S[1:]
    # Bernstein -> power basis in u, then u^p -> (t - t_i)^p / T^p.
    coeffs = [-P0 + 3 * P1 - 3 * P2 + P3, 3 * (P0 - 2 * P1 + P2), 3 * (P1 - P0), P0]
    return PiecewisePolynomial(t, np.stack([c / T ** (3 - p) for p, c in enumerate(coeffs)]))
