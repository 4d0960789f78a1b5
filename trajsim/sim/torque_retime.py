r"""Uniform time scaling of a joint reference so that its inverse-dynamics torque meets the limits.

Traversing the path at speed factor s (time scaled by k = 1/s),
:math:`\dot q \to s \dot q`, :math:`\ddot q \to s^2 \ddot q`, and the
torque of every sample splits into parts of known scaling:

.. math:: \tau(s) = s^2 A + s B + G,

:math:`A = M(q)\ddot q + C(q, \dot q)\dot q` (inertia and Coriolis, quadratic in
velocity), :math:`B` the velocity-linear passive forces (joint damping) and
:math:`G` the torque at rest (gravity, springs). Three `mj_inverse` passes
give them: :math:`\tau(\dot q, \ddot q)`, :math:`\tau(-\dot q, \ddot q)` and
:math:`\tau(0, 0)`. Each sample and joint then bounds s by the smallest
positive root of :math:`s^2 A + s B + G = \pm L`, and the reference is scaled
by the tightest one, which it then touches exactly. MuJoCo's friction loss is
a constraint force, not of this form; a few secant steps on the measured peak
ratio absorb it (none are needed for a model without one).
"""

from __future__ import annotations

import numpy as np

from trajsim.errors import PlannerError
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.robot import Robot
from trajsim.trajectory import PiecewisePolynomial, Sample, SampledTrajectory

Scalable = PiecewisePolynomial | SampledTrajectory
"""The joint references a uniform time scaling applies to exactly."""
_POLISH_STEPS = 8
_POLISH_TOL = 1e-9


def torque_grid(traj: PiecewisePolynomial, timestep_s: float) -> np.ndarray:
    """Times (s) at which the torque is bounded: a `timestep_s` grid and every breakpoint."""
    n = max(int(np.ceil(traj.duration / timestep_s)), 1)
    grid = traj.start + np.linspace(0.0, traj.duration, n + 1)
    return np.unique(np.concatenate([grid, traj.breakpoints]))


def torque_parts(robot: Robot, s: Sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, G), each (T, dof) N m, of `s` (see the module docstring).

    Three `reference_dynamics` passes, each all samples at once (`trajsim.sim.batch_inverse`).
    """
    fwd = reference_dynamics(robot, s.q, s.qd, s.qdd, path=False)[0]
    back = reference_dynamics(robot, s.q, -s.qd, s.qdd, path=False)[0]
    rest = reference_dynamics(robot, s.q, np.zeros_like(s.qd), np.zeros_like(s.qdd), path=False)[0]
    return 0.5 * (fwd + back) - rest, 0.5 * (fwd - back), rest


def _smallest_positive_root(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Smallest root > 0 of a s^2 + b s + c elementwise (inf where none)."""
    out = np.full(np.shape(a), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        quad = a != 0.0
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        # stable pair: q = -(b + sign(b) sq) / 2, roots q / a and c / q
        q = -0.5 * (b + np.where(b >= 0.0, sq, -sq))
        r1, r2 = q / a, c / q
        lin = -c / b
    for r in (r1, r2):
        ok = quad & np.isfinite(r) & (r > 0.0)
        out = np.where(ok, np.minimum(out, r), out)
    ok = ~quad & (b != 0.0) & np.isfinite(lin) & (lin > 0.0)
    return np.where(ok, np.minimum(out, lin), out)


def scaled_sample(s: Sample, speed: float) -> Sample:
    """`s` traversed `speed` times faster: times / speed, derivatives times speed^order."""
    return Sample(s.t / speed, s.q, s.qd * speed, s.qdd * speed**2, s.qddd * speed**3)


def peak_torque_ratio(robot: Robot, s: Sample, torque_nm: np.ndarray) -> float:
    """Largest |tau| / limit of the inverse dynamics of the samples `s` (limited joints only)."""
    tau = reference_dynamics(robot, s.q, s.qd, s.qdd, path=False)[0]
    lim = np.asarray(torque_nm, float)
    limited = np.isfinite(lim)
    return float(np.max(np.abs(tau[:, limited]) / lim[limited]))


def torque_speed_factor(robot: Robot, s: Sample, torque_nm: np.ndarray) -> float:
    """The largest speed factor (time scaled by its inverse) keeping the torque of every sample
    of `s` within `torque_nm`.

    Raises:
        PlannerError: no joint is torque-limited, or gravity alone (speed -> 0) exceeds a limit.
    """
    lim = np.asarray(torque_nm, float)
    limited = np.isfinite(lim)
    if not np.any(limited):
        raise PlannerError("`retime` names torque, but no joint has a finite torque limit")
    a, b, g = (x[:, limited] for x in torque_parts(robot, s))
    L = lim[limited]
    over = np.abs(g) > L
    if np.any(over):
        i, j = np.argwhere(over)[0]
        joint = robot.spec.joint_names[int(np.nonzero(limited)[0][j])]
        raise PlannerError(
            f"{joint} needs {g[i, j]:.6g} N m at rest at t = {s.t[i]:.6g} s (gravity), above its "
            f"torque limit {L[j]:.6g} N m: no time scaling meets it"
        )
    speed = min(float(np.min(_smallest_positive_root(a, b, g - L))),
                float(np.min(_smallest_positive_root(a, b, g + L))))
    if not np.isfinite(speed):
        return 1.0  # the torque does not depend on speed: any scaling meets it
    return _polish(robot, s, lim, speed)


def _polish(robot: Robot, s: Sample, lim: np.ndarray, speed: float) -> float:
    """Secant steps on the measured peak ratio (for forces outside the quadratic model)."""
    def excess(x: float) -> float:
        return peak_torque_ratio(robot, scaled_sample(s, x), lim) - 1.0

    f = excess(speed)
    if abs(f) <= _POLISH_TOL:
        return speed
    prev = speed * (1.0 - 1e-3)
    f_prev = excess(prev)
    for _ in range(_POLISH_STEPS):
        if f == f_prev:
            break
        speed, prev, f_prev = speed - f * (speed - prev) / (f - f_prev), speed, f
        f = excess(speed)
        if abs(f) <= _POLISH_TOL:
            break
    # never return a speed that exceeds the limit: back off by the remaining excess
    return speed / np.sqrt(1.0 + max(f, 0.0))


def torque_retime(robot: Robot, traj: Scalable, torque_nm: np.ndarray, timestep_s: float,
                  *, allow_speedup: bool = True) -> Scalable:
    """`traj` uniformly time-scaled to touch its tightest torque limit (`torque_speed_factor`).

    The torque is bounded at `torque_grid` (a `timestep_s` grid and the breakpoints) of a
    piecewise polynomial, at the samples of a `SampledTrajectory` (a Cartesian planner's IK
    reference). With ``allow_speedup=False`` a reference already within its torque limits is
    returned unchanged (how it composes with a kinematic retime, which touched a kinematic limit).
    """
    if isinstance(traj, PiecewisePolynomial):
        s = traj.sample(torque_grid(traj, timestep_s))
    else:
        s = traj.sample(traj.times)
    speed = torque_speed_factor(robot, s, torque_nm)
    if speed == 1.0 or (not allow_speedup and speed >= 1.0):
        return traj
    return time_scaled(traj, 1.0 / speed)


def time_scaled(traj: Scalable, factor: float) -> Scalable:
    """`traj` `factor` times slower (exact for both kinds: a sampled one keeps its samples)."""
    if isinstance(traj, PiecewisePolynomial):
        return traj.time_scaled(factor)
    return SampledTrajectory(scaled_sample(traj.sample(traj.times), 1.0 / factor))
