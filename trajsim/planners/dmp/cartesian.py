r"""Cartesian DMP: position as three joint-style DMPs, orientation as a unit-quaternion DMP.

Both run on one phase :math:`\tau_s \dot x = -\alpha_x x` and one clock (phase
stopping slows both). Position: exactly `trajsim.planners.dmp.joint` with three
coordinates. Orientation (Ude et al. 2014 form, with the same start term as the
position DMP so a changed goal neither jumps the acceleration nor rescales the
shape):

.. math::
    \tau_s \dot\eta = \alpha_z(\beta_z\, 2\log(g \bar q) - \eta)
        - \alpha_z\beta_z\, 2\log(g \bar q_0)\, x + f_o(x),\qquad
    \tau_s \dot q = \tfrac12 \eta * q,

with `rotations.log` (:math:`\log q = \frac\theta2 \hat n`), so :math:`2\log(g\bar q)`
is the world-frame rotation vector from `q` to `g` and :math:`\eta = \tau_s\omega`.
Integration in :math:`\nu = t/\tau_s`: Heun's method on the group,
:math:`q_{k+1} = \exp(\frac h2 \bar\eta) q_k` with :math:`\bar\eta` the mean of the
two stages — second order, and the quaternion exponential keeps
:math:`|q| = 1` to rounding (a unit quaternion times a unit quaternion).
A goal change is filtered on the sphere, :math:`g \leftarrow \mathrm{slerp}(g,
g_{target}, 1 - e^{-\alpha_g h})`, the analogue of the position DMP's filter.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajsim import rotations as rot
from trajsim.limits import JointLimits
from trajsim.planners.dmp import _quat_heun as qh
from trajsim.planners.dmp.core import least_squares
from trajsim.planners.dmp.joint import DMP_OPTIONS, JointDMP
from trajsim.planners.pose import PoseSample
from trajsim.planners.registry import register
from trajsim.task import CartesianTask
from trajsim.trajectory import Sample


def _unit(name: str, q: ArrayLike) -> np.ndarray:
    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
        raise ValueError(f"`{name}` must be a nonzero quaternion (w, x, y, z), got {np.asarray(q).tolist()}")
    return a / np.linalg.norm(a)


class CartesianDMP:
    """A learned pose DMP with online state; `step` gives pose, twist and its derivative."""

    def __init__(self, position: JointDMP, weights: np.ndarray, q0: np.ndarray, goal: np.ndarray,
                 eta0: np.ndarray) -> None:  # fmt: skip
        self.position, self.weights = position, weights
        self.q0, self.eta0 = q0, eta0
        self.goal_q = goal.copy()
        self._start_key: np.ndarray | None = None
        self._start_term = np.zeros(3)
        self.reset()

    @classmethod
    def fit(cls, times: ArrayLike, poses: ArrayLike, **options: Any) -> CartesianDMP:
        """Learn from demonstrated poses (T, 7) at `times` (T,); derivatives from a cubic spline."""
        from scipy.interpolate import CubicSpline  # scipy on use: `trajsim list` needs none

        t = np.asarray(times, dtype=float)
        p = np.asarray(poses, dtype=float)
        if p.ndim != 2 or p.shape[1] != 7 or p.shape[0] != t.shape[0] or p.shape[0] < 4:
            raise ValueError(f"`demo_poses` must be (T >= 4, 7) matching `demo_times` {t.shape}, "
                             f"got {p.shape}")  # fmt: skip
        if not np.all(np.isfinite(p)) or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
            raise ValueError("`demo_times` must increase and `demo_poses` be finite")
        quats = rot.continuous(rot.normalize(p[:, 3:]))
        spline = CubicSpline(t, np.concatenate([p[:, :3], quats], axis=1))
        d1, d2, d3 = (spline(t, k) for k in (1, 2, 3))
        demo = Sample(t, p[:, :3], d1[:, :3], d2[:, :3], d3[:, :3])
        position = JointDMP.fit(demo, **options)
        span_s = float(t[-1] - t[0])
        # The spline of the components is not exactly unit norm; rotations' formulas
        # for omega and its derivative assume it is, so use the normalised path.
        omega = rot.angular_velocity(quats, d1[:, 3:])
        domega = rot.angular_acceleration(quats, d2[:, 3:])
        eta, deta = omega * span_s, domega * span_s**2
        g, q0 = quats[-1], quats[0]
        x = np.exp(-position.alpha_x * (t - t[0]) / span_s)
        az, bz = position.alpha_z, position.beta_z
        target = (deta - az * (bz * rot.difference(g, quats) - eta)
                  + az * bz * rot.difference(g, q0)[None, :] * x[:, None])  # fmt: skip
        weights = least_squares(position.basis.design(x), target)
        return cls(position, weights, q0, g, eta[0])

    @property
    def duration(self) -> float:
        return self.position.duration

    def reset(self) -> None:
        self.position.reset()
        self._q, self._eta = self.q0.copy(), self.eta0.copy()
        self._g = self.goal_q.copy()

    def set_goal(self, pose: ArrayLike) -> None:
        """New goal pose `[x, y, z, qw, qx, qy, qz]` (m, unit quaternion)."""
        p = np.asarray(pose, dtype=float)
        if p.shape != (7,):
            raise ValueError(f"`goal` must be a pose of 7 numbers, got shape {p.shape}")
        started = self.position._nu > 0.0
        self.position.set_goal(p[:3])
        self.goal_q = rot.align(_unit("goal", p[3:]), self._g)
        if not started:
            self._g = self.goal_q.copy()

    def stop(self) -> None:
        self.position.stop()

    def resume(self) -> None:
        self.position.resume()

    def _start(self, g: np.ndarray) -> tuple[float, float, float]:
        r"""The start term :math:`\alpha_z\beta_z 2\log(g\bar q_0)`, recomputed only when the goal changes."""
        if self._start_key is not g:
            az, bz = self.position.alpha_z, self.position.beta_z
            self._start_term, self._start_key = az * bz * rot.difference(g, self.q0), g
        return tuple(self._start_term.tolist())

    def _deta(self, q: np.ndarray, eta: np.ndarray, x: float, g: np.ndarray, f: np.ndarray) -> np.ndarray:
        pos = self.position
        args = (tuple(g.tolist()), self._start(g), tuple(f.tolist()), pos.alpha_z, pos.beta_z)
        return np.array(qh.slope(tuple(q.tolist()), tuple(eta.tolist()), float(x), *args))

    def _heun(self, h: float, x1: float, k1: np.ndarray, f1: np.ndarray) -> np.ndarray:
        """One group-Heun step of the orientation from slope `k1`; returns the slope at the new state."""
        g = self._g
        if not np.array_equal(g, self.goal_q):  # the goal filter is idle unless the goal moved
            g = rot.slerp(g, self.goal_q, 1.0 - np.exp(-self.position.alpha_g * h))
        pos = self.position
        state = (tuple(self._q.tolist()), tuple(self._eta.tolist()), tuple(k1.tolist()))
        qs, etas, ks = qh.heun_steps(*state, h, [float(x1)], [tuple(f1.tolist())], tuple(g.tolist()),
                                     self._start(g), pos.alpha_z, pos.beta_z)  # fmt: skip
        self._q, self._eta, self._g = np.array(qs[0]), np.array(etas[0]), g
        return np.array(ks[0])

    def step(
        self, dt: float, feedback: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""Advance `dt` s; returns pose (7,), twist :math:`[v, \omega]` (6,), its derivative (6,).

        `feedback` is the measured pose (7,) or None; for phase stopping the
        error is :math:`\|p_m - p\|^2 + |2\log(q_m \bar q)|^2` (m² + rad²).
        """
        pos = self.position
        rate = pos.clock_rate(None if feedback is None else np.asarray(feedback, float)[:3])
        if pos.phase_stop and feedback is not None and rate > 0.0:
            e_rot = rot.difference(_unit("feedback quaternion", np.asarray(feedback)[3:]), self._q)
            rate = 1.0 / (1.0 / rate + pos.phase_stop_gain * float(e_rot @ e_rot))
        x0 = pos.phase
        y, yd, ydd = pos.advance(dt, rate)
        h = dt * rate / pos.tau_s
        x1 = pos.phase
        basis = pos.basis.design(np.array([x0, x1])) @ self.weights
        if h > 0.0:
            k1 = self._deta(self._q, self._eta, x0, self._g, basis[0])
            deta = self._heun(h, x1, k1, basis[1])
        else:
            deta = self._deta(self._q, self._eta, x1, self._g, basis[1])
        ts = pos.tau_s
        pose = np.concatenate([y, self._q])
        return (pose, np.concatenate([yd, rate * self._eta / ts]),
                np.concatenate([ydd, rate**2 * deta / ts**2]))  # fmt: skip

    def rollout(self, dt: float, t_end: float | None = None) -> PoseSample:
        """Open-loop pose reference from the start every `dt` s to `t_end` (default `duration`).

        Position is the vectorised joint rollout; the orientation loop runs over
        steps (`_quat_heun`, scalar arithmetic) with the forcing term precomputed for all
        phases at once. The online state is left untouched.
        """
        lin = self.position.rollout(dt, t_end)
        pos = self.position
        h = dt / pos.tau_s
        x = np.exp(-pos.alpha_x * lin.t / pos.tau_s)
        forcing = pos.basis.design(x) @ self.weights
        g = self.goal_q
        args = (tuple(g.tolist()), self._start(g), pos.alpha_z, pos.beta_z)
        f, xs = forcing.tolist(), x.tolist()
        q, e = tuple(self.q0.tolist()), tuple(self.eta0.tolist())
        k = qh.slope(q, e, xs[0], args[0], args[1], tuple(f[0]), args[2], args[3])
        # the slope at the end of a step is the next step's first stage
        quat, eta, deta = qh.heun_steps(q, e, k, h, xs[1:], f[1:], *args)
        quat.insert(0, q)
        eta.insert(0, e)
        deta.insert(0, k)
        quat, eta, deta = np.array(quat), np.array(eta), np.array(deta)
        ts = pos.tau_s
        return PoseSample(lin.t, lin.q, quat, lin.qd, eta / ts, lin.qdd, deta / ts**2)

    def sample(self, t: ArrayLike) -> PoseSample:
        """Open-loop reference at times `t` (s): a 1 kHz rollout, interpolated (slerp for q)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(t)):
            raise ValueError("`t` must be finite")
        ref = self.rollout(1e-3, max(float(t.max()), self.duration, 1e-3))
        tc = np.clip(t, 0.0, ref.t[-1])
        i = np.clip(np.searchsorted(ref.t, tc, side="right") - 1, 0, ref.t.size - 2)
        w = (tc - ref.t[i]) / (ref.t[i + 1] - ref.t[i])

        def lerp(a: np.ndarray) -> np.ndarray:
            return a[i] * (1.0 - w[:, None]) + a[i + 1] * w[:, None]

        quat = rot.slerp(ref.quaternion[i], ref.quaternion[i + 1], w)
        return PoseSample(t, lerp(ref.position), quat, lerp(ref.velocity), lerp(ref.angular_velocity),
                          lerp(ref.acceleration), lerp(ref.angular_acceleration))  # fmt: skip


# What a scenario may set. Phase stopping (and goal changes) need the measured pose while the arm
# moves, but a scenario's Cartesian reference goes through the IK before the simulation starts: the
# DMP would never see feedback, so `phase_stop*` are refused there rather than silently ignored.
# `CartesianDMP.fit` and `step(feedback=...)` still offer them to callers that close the loop.
SCENARIO_OPTIONS = (*(o for o in DMP_OPTIONS if not o.startswith("phase_stop")), "demo_from")


# Its options go on to `JointDMP.fit` (by `CartesianDMP.fit`), whose defaults judge their kinds.
@register("cartesian_dmp", space="cartesian", options=SCENARIO_OPTIONS, online=True,
          summary="Cartesian DMP: 3 position DMPs + unit-quaternion DMP on one phase",
          options_from=JointDMP.fit)  # fmt: skip
def cartesian_dmp(task: CartesianTask, limits: JointLimits, **options: Any) -> CartesianDMP:
    """Factory: a `CartesianDMP` fitted to `task.demo_times`, `task.demo_poses`."""
    del limits
    if task.demo_poses is None or task.demo_times is None:
        raise ValueError(
            "needs a demonstration: `task.demo` (a file with columns t, x, y, z, qw, qx, qy, qz, as "
            "`trajsim plan` writes for a Cartesian planner) or the option `demo_from`"
        )
    unknown = set(options) - set(DMP_OPTIONS)
    if unknown:
        raise ValueError(f"unknown cartesian_dmp option(s) {sorted(unknown)}; known: {list(DMP_OPTIONS)}")
    return CartesianDMP.fit(task.demo_times, task.demo_poses, **options)
