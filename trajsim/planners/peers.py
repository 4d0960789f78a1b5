"""ruckig and toppra as planners, for side-by-side comparison (registered when installed).

Both results are wrapped as exact `PiecewisePolynomial`s: ruckig's trajectory
is piecewise constant-jerk per joint and its Python API exposes every
section's profile (`traj.profiles[section][dof]` with segment durations `t`,
jerks `j` and start states `p, v, a`, plus an optional brake pre-profile), so
it is rebuilt exactly; toppra's default output (`ParametrizeSpline`) is a
scipy `CubicSpline` in time, wrapped as it is. Only local computation: ruckig's
offline `Ruckig(dof).calculate`, never its cloud waypoint service: through
more than two waypoints it is one call per segment, at the task's via velocities
(at rest by default).

Both are imported when a planner of theirs runs, not when the registry loads: toppra imports
matplotlib.pyplot, seconds of start-up that `trajsim list` and `validate` do not need.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable

import numpy as np

from trajsim.errors import PlannerError
from trajsim.limits import JointLimits
from trajsim.planners import registry
from trajsim.planners._jerk_segments import union_pieces
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

_HINT = (
    "install the peer planners: `make demo` in a checkout (or `.venv/bin/pip install -e '.[peers]'`), "
    "`pip install 'trajsim[peers]'` otherwise"
)


def _finite(limits: JointLimits, names: tuple[str, ...], who: str) -> list[np.ndarray]:
    out = []
    for name in names:
        v = np.asarray(getattr(limits, name), float)
        if not np.all(np.isfinite(v)):
            raise ValueError(f"`{name}` limits must be finite for {who}, got {v.tolist()}")
        out.append(v)
    return out


def ruckig_piecewise(traj) -> PiecewisePolynomial:
    """Rebuild a one-section ruckig `Trajectory` exactly as a cubic `PiecewisePolynomial`."""
    profiles = traj.profiles[0]
    dur, jerk, start = [], [], []
    for p in profiles:
        b = p.brake
        # brake (<= 2 segments) runs first when the start state violates a limit
        bt = list(b.t) if b.duration > 0 else []
        bj = list(b.j) if b.duration > 0 else []
        dur.append([*bt, *p.t] + [0.0] * (2 - len(bt)))
        jerk.append([*bj, *p.j] + [0.0] * (2 - len(bj)))
        start.append((b.p[0], b.v[0], b.a[0]) if b.duration > 0 else (p.p[0], p.v[0], p.a[0]))
    s = np.array(start)
    x, c = union_pieces(s[:, 0], s[:, 1], s[:, 2], np.array(dur), np.array(jerk), float(traj.duration))
    return PiecewisePolynomial(x, c)


if importlib.util.find_spec("ruckig") is None:
    registry.mark_unavailable("ruckig", _HINT)
else:

    @registry.register(
        "ruckig",
        options=("sync",),
        summary="ruckig (offline, local): time-optimal jerk-limited state to state",
        requires="peers",
    )
    def ruckig_planner(task: JointTask, limits: JointLimits, *, sync: str = "time") -> PiecewisePolynomial:
        """ruckig's time-optimal motion through the waypoints, one offline call per segment.

        Boundary velocities and accelerations come from the task (zero by default), so with
        more than two waypoints it stops at every one unless the task gives via velocities:
        ruckig's free version has no waypoints (its Pro version and cloud service do).
        """
        import ruckig as _ruckig

        modes = {"time": _ruckig.Synchronization.Time, "phase": _ruckig.Synchronization.Phase}
        if sync not in modes:
            raise ValueError(f"`sync` must be one of {sorted(modes)}, got {sync!r}")
        vmax, amax, jmax = _finite(limits, ("velocity", "acceleration", "jerk"), "ruckig")
        dof, wp = task.dof, task.waypoints
        zero = np.zeros_like(wp)
        vel = zero if task.velocities is None else task.velocities
        acc = zero if task.accelerations is None else task.accelerations
        xs, cs, t0 = [], [], 0.0
        for k in range(wp.shape[0] - 1):
            inp = _ruckig.InputParameter(dof)
            inp.current_position, inp.target_position = wp[k], wp[k + 1]
            inp.current_velocity, inp.target_velocity = vel[k], vel[k + 1]
            inp.current_acceleration, inp.target_acceleration = acc[k], acc[k + 1]
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax, amax, jmax
            inp.synchronization = modes[sync]
            traj = _ruckig.Trajectory(dof)
            try:
                result = _ruckig.Ruckig(dof).calculate(inp, traj)
            except RuntimeError as exc:  # ruckig raises on invalid input
                raise PlannerError(f"ruckig rejected segment {k} of the task: {exc}") from exc
            if result not in (_ruckig.Result.Working, _ruckig.Result.Finished):
                raise PlannerError(f"ruckig failed on segment {k}: {result}")
            seg = ruckig_piecewise(traj)
            x = seg.breakpoints
            xs.append(x[:-1] + t0 if k < wp.shape[0] - 2 else x + t0)
            cs.append(seg.coefficients)
            t0 += float(x[-1])
        return PiecewisePolynomial(np.concatenate(xs), np.concatenate(cs, axis=1))


if importlib.util.find_spec("toppra") is None:
    registry.mark_unavailable("toppra", _HINT)
else:

    @registry.register(
        "toppra",
        options=("gridpoints", "torque"),
        summary="toppra: time-optimal path parameterisation of a cubic spline (ignores jerk)",
        requires="peers",
    )
    def toppra_planner(
        task: JointTask,
        limits: JointLimits,
        *,
        gridpoints: int = 200,
        torque: bool = False,
        inverse_dynamics: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> PiecewisePolynomial:
        """Time-optimal parameterisation of a spline through the waypoints.

        The path is toppra's `SplineInterpolator` over a chord-length parameter;
        velocity and acceleration limits are enforced at `gridpoints` path points.
        toppra has no jerk constraint, so the result's jerk is whatever the fit
        gives (its acceleration jumps between grid intervals). Rest to rest only.
        With `torque`, toppra's `JointTorqueConstraint` adds the torque limits, on
        `inverse_dynamics` (the run passes MuJoCo's, `trajsim.sim.inverse_fn`).
        """
        import toppra as _toppra
        import toppra.algorithm as _toppra_algo
        import toppra.constraint as _toppra_constraint

        if task.velocities is not None and np.any(task.velocities != 0.0):
            raise ValueError("`velocities` must be zero for toppra (rest to rest)")
        if int(gridpoints) < 2:
            raise ValueError(f"`gridpoints` must be >= 2, got {gridpoints}")
        vmax, amax = _finite(limits, ("velocity", "acceleration"), "toppra")
        if torque and inverse_dynamics is None:
            raise ValueError("`torque` needs the robot's inverse dynamics, which only a run with the "
                             "robot loaded supplies")
        wp = task.waypoints
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
        if np.any(np.diff(chord) <= 0.0):
            raise ValueError("`waypoints` must not repeat consecutively for toppra")
        ss = chord / chord[-1]
        path = _toppra.SplineInterpolator(ss, wp)
        constraints = [
            _toppra_constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1)),
            _toppra_constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1)),
        ]
        if torque:
            tau = _finite(limits, ("torque",), "toppra's torque constraint")[0]
            constraints.append(_toppra_constraint.JointTorqueConstraint(
                inverse_dynamics, np.stack([-tau, tau], axis=1), np.zeros_like(tau)))
        grid = np.linspace(0.0, 1.0, int(gridpoints))
        algo = _toppra_algo.TOPPRA(constraints, path, gridpoints=grid, parametrizer="ParametrizeSpline")
        out = algo.compute_trajectory(0.0, 0.0)
        if out is None:
            raise PlannerError("toppra found no parameterisation within the limits")
        return PiecewisePolynomial.from_ppoly(out.cspl)
