r"""Joint-space discrete DMP: learned from a demonstration, stepped online by the simulation.

Equations (per joint; :math:`\tau_s = \mathrm{tau} \cdot T_{demo}` in s, :math:`K = \alpha_z\beta_z`):

.. math::
    \tau_s \dot z = \alpha_z(\beta_z(g - y) - z) - K (g - y_0)\, x + f(x),\qquad
    \tau_s \dot y = z,\qquad \tau_s \dot x = -\alpha_x x,\qquad
    f(x) = x \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)}.

This is the formulation of Pastor et al. 2009 / Hoffmann et al. 2009 (Ijspeert
et al. 2013, Sec. 3.3 discusses it): the forcing term is **not** multiplied by
:math:`(g - y_0)`. Why: with Ijspeert's multiplicative scaling, learning divides
by :math:`g - y_0` (blows up when a joint's start equals its goal) and a goal on
the other side of the start mirrors the shape. Here :math:`f` is the demonstrated
deviation in absolute units, so start = goal is harmless, and the
:math:`-K(g - y_0)x` term removes the acceleration jump at the start (at
:math:`x = 1` the goal terms cancel). **Promise for a new goal** :math:`g'`:
the system is linear in :math:`(y_0, g)`, so
:math:`y(t; g') = y(t; g) + (g' - g)\, s(t)` with :math:`s` the same monotone rise
from 0 to 1 for every demonstration — the demonstrated shape is added to a
goal-directed spring motion, never mirrored or scaled.

Goal changes during the motion go through Ijspeert 2013's goal filter
:math:`\tau_s \dot g = \alpha_g (g_{target} - g)`, so the reference acceleration
stays continuous. Phase stopping (Ijspeert 2013, Sec. 3.2:
:math:`\tau \dot x = -\alpha_x x / (1 + \alpha_e \|\tilde y - y\|^2)`): we slow the
*whole* DMP clock by that factor — canonical, transformation and goal systems —
so the reference waits on the same path instead of drifting to a frozen
attractor; :math:`\tilde y` is the measured position. `stop()` sets the clock
rate to 0 (velocity and acceleration drop to zero), `resume()` restores it.

The clock rate is smoothed: :math:`r` follows its target
:math:`r^* = 1/(1 + \alpha_e \|\tilde y - y\|^2)` (0 when stopped) through a critically
damped second-order low-pass with time constant `phase_stop_tau_s` (`dmp.core.ClockFilter`),
and the fed derivatives include its rate: :math:`\dot q = r z/\tau_s`,
:math:`\ddot q = r^2 z'/\tau_s^2 + \dot r z/\tau_s`. Why: :math:`r^*` falls from 0.6 to
0.01 within a fraction of a second when a push builds up an error (and rises as steeply
when the error falls through :math:`\alpha_e^{-1/2}`), so an unfiltered clock makes the
reference stop and restart abruptly and the controller turns that into jerk (measured in
scenarios/dmp_push.toml: peak simulated jerk 61.5 rad/s^3 unfiltered, 54.7 at 0.15 s, open
DMP 60.0; restart spikes of 127-377 rad/s^3 in variants, 57-62 filtered). The cost is
promptness: a filtered clock starts waiting about :math:`2T` later. Measured with an arm
held rigidly at its start for 0.8 s (tests/planners/test_dmp.py), the reference has gone 7 % of
the free motion at :math:`T = 0`, 9 % at 0.05 s, 17 % at 0.1 s, 28 % at 0.15 s; the push
scenario's peak jerk is lowest for :math:`T = 0.1`-0.2 s, barely lowered at 0.05 s (59.9
against 60.0), and each further 0.05 s adds about 1 % tracking error. No one value
serves both, so the default is 0 (wait at once, as unfiltered) and a task that wants a
smooth clock sets it
(scenarios/dmp_push.toml: 0.15 s). `stop()` is immediate (the filter is set to 0); the
restart after `resume()` is filtered. The Cartesian DMP drives `advance` with its own,
unfiltered rate.

A waiting DMP ends later than `duration`: `max_delay_s` says by how much at most,
and a run simulates `duration + max_delay_s + settle` for it. What phase stopping
cannot do: under a constant push a position controller holds its error at the
static deflection :math:`K^{-1} J^T F` whatever the reference does, so only the
part of the error that comes from the reference moving on (the lag of a controller
without inertia feed-forward) is removed (see scenarios/dmp_push.toml).

Learning: the target :math:`f_{target} = y'' - \alpha_z(\beta_z(g - y) - y') + K(g - y_0)x`
(primes: :math:`d/d\nu`, from the demonstration's own `qd`, `qdd`) is fitted by a
*global* least squares over all samples (normal equations by Cholesky, see
`dmp.core.least_squares`), not Ijspeert's
per-basis locally weighted regression, which fits worse with overlapping bases.

Integration: exact for the linear part, 3-node Gauss–Legendre for the forcing
term inside each step (see `dmp.core`), so the reproduction error is the fit
error and falls as basis functions are added.

Defaults: :math:`\alpha_z = 25`, :math:`\beta_z = \alpha_z / 4` (critically damped,
Ijspeert 2013); :math:`\alpha_x = \alpha_z / 3` (as in Ijspeert 2013's examples,
:math:`x = 2.4 \cdot 10^{-4}` at the nominal end); :math:`\alpha_g = \alpha_z / 2`
and :math:`\alpha_e = 10^4\ \mathrm{rad}^{-2}` are our choices.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajsim.limits import JointLimits
from trajsim.planners.dmp.core import Basis, ClockFilter, StepRule, least_squares, linear_recursion
from trajsim.planners.registry import register
from trajsim.task import JointTask
from trajsim.trajectory import Sample

PHASE_STOP_TAU_S = 0.0
"""Default time constant (s) of the clock-rate filter (module docstring): 0, no filter."""

DMP_OPTIONS = ("basis", "tau", "alpha_z", "beta_z", "alpha_x", "alpha_g", "phase_stop", "phase_stop_gain")


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"`{name}` must be positive and finite, got {value}")
    return v


def _endpoint(name: str, value: ArrayLike | None, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default.copy()
    v = np.asarray(value, dtype=float)
    if v.shape != default.shape or not np.all(np.isfinite(v)):
        raise ValueError(f"`{name}` must be {default.size} finite numbers, got {np.asarray(value).tolist()}")
    return v.copy()


class JointDMP:
    """A learned DMP and its online state; an `OnlineGenerator` (see module docstring).

    Build with `JointDMP.fit(demo, ...)`. `step` returns the reference at the
    new time, `rollout` the open-loop reference from the start.
    """

    def __init__(
        self,
        weights: np.ndarray,
        basis: Basis,
        start: np.ndarray,
        goal: np.ndarray,
        start_velocity: np.ndarray,
        tau_s: float,
        *,
        alpha_z: float,
        beta_z: float,
        alpha_x: float,
        alpha_g: float,
        phase_stop: bool = False,
        phase_stop_gain: float = 1e4,
        max_delay_s: float = 0.0,
        phase_stop_tau_s: float = PHASE_STOP_TAU_S,
    ) -> None:
        self.weights, self.basis = weights, basis
        self.start, self.demo_goal = start, goal
        self.z0 = start_velocity  # dy/dnu at the start
        self.tau_s = _positive("tau", tau_s)
        self.alpha_z, self.beta_z = _positive("alpha_z", alpha_z), _positive("beta_z", beta_z)
        self.alpha_x, self.alpha_g = _positive("alpha_x", alpha_x), _positive("alpha_g", alpha_g)
        self.phase_stop = bool(phase_stop)
        self.phase_stop_gain = float(phase_stop_gain)
        if not np.isfinite(self.phase_stop_gain) or self.phase_stop_gain < 0.0:
            raise ValueError(f"`phase_stop_gain` must be >= 0 and finite, got {phase_stop_gain}")
        self.max_delay_s = float(max_delay_s)
        if not np.isfinite(self.max_delay_s) or self.max_delay_s < 0.0:
            raise ValueError(f"`max_delay_s` must be >= 0 and finite, got {max_delay_s}")
        self.phase_stop_tau_s = float(phase_stop_tau_s)
        if not np.isfinite(self.phase_stop_tau_s) or self.phase_stop_tau_s < 0.0:
            raise ValueError(f"`phase_stop_tau_s` must be >= 0 and finite, got {phase_stop_tau_s}")
        self._clock = ClockFilter(self.phase_stop_tau_s) if self.phase_stop_tau_s > 0.0 else None
        self._rule = StepRule(self.alpha_z, self.beta_z)
        self.goal = goal.copy()
        self.reset()

    @classmethod
    def fit(
        cls,
        demo: Sample,
        *,
        basis: int = 50,
        tau: float = 1.0,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        alpha_x: float | None = None,
        alpha_g: float | None = None,
        phase_stop: bool = False,
        phase_stop_gain: float = 1e4,
        max_delay_s: float = 0.0,
        phase_stop_tau_s: float = PHASE_STOP_TAU_S,
        start: ArrayLike | None = None,
        goal: ArrayLike | None = None,
    ) -> JointDMP:
        """Learn the weights from `demo` (its t, q, qd, qdd) by global least squares.

        `start`, `goal` (rad) default to the demonstration's ends; the weights do
        not depend on them, so another start or goal reuses the learned shape.
        `max_delay_s` (s) is how long past `duration` the motion may be held up
        (phase stopping); a run simulates that much longer (see `trajsim.pipeline.run.run_planner`).
        `phase_stop_tau_s` (s) is the clock-rate filter's time constant (0: none).
        """
        t = np.asarray(demo.t, dtype=float)
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (demo.q, demo.qd, demo.qdd))
        if t.ndim != 1 or t.size < 3 or np.any(np.diff(t) <= 0.0) or not np.all(np.isfinite(t)):
            raise ValueError(f"`demo.t` must be >= 3 finite increasing times, got shape {t.shape}")
        for name, arr in (("q", q), ("qd", qd), ("qdd", qdd)):
            if arr.ndim != 2 or arr.shape[0] != t.size or not np.all(np.isfinite(arr)):
                raise ValueError(f"`demo.{name}` must be finite with shape ({t.size}, dof), got {arr.shape}")
        alpha_z = _positive("alpha_z", alpha_z)
        beta_z = alpha_z / 4.0 if beta_z is None else _positive("beta_z", beta_z)
        alpha_x = alpha_z / 3.0 if alpha_x is None else _positive("alpha_x", alpha_x)
        alpha_g = alpha_z / 2.0 if alpha_g is None else alpha_g
        span_s = float(t[-1] - t[0])
        x = np.exp(-alpha_x * (t - t[0]) / span_s)
        y0, g = q[0], q[-1]
        k = alpha_z * beta_z
        yv, ya = qd * span_s, qdd * span_s**2  # derivatives in normalised time
        target = ya - alpha_z * (beta_z * (g - q) - yv) + k * (g - y0) * x[:, None]
        phi = Basis(basis, alpha_x)
        weights = least_squares(phi.design(x), target)
        y0, g = _endpoint("start", start, y0), _endpoint("goal", goal, g)
        return cls(weights, phi, y0, g, yv[0].copy(), _positive("tau", tau) * span_s,
                   alpha_z=alpha_z, beta_z=beta_z, alpha_x=alpha_x, alpha_g=alpha_g,
                   phase_stop=phase_stop, phase_stop_gain=phase_stop_gain,
                   max_delay_s=max_delay_s, phase_stop_tau_s=phase_stop_tau_s)  # fmt: skip

    # -- OnlineGenerator ---------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Nominal duration (s): tau times the demonstration's."""
        return self.tau_s

    @property
    def dof(self) -> int:
        return int(self.start.size)

    @property
    def phase(self) -> float:
        """Current phase x (1 at the start, decaying to 0)."""
        return self._x

    def reset(self) -> None:
        """Back to the start state (keeps the current goal)."""
        self._y, self._z = self.start.copy(), self.z0.copy()
        self._x, self._nu = 1.0, 0.0
        self._g = self.goal.copy()
        self._stopped = False
        if self._clock is not None:
            self._clock.set(1.0)

    def set_goal(self, goal: ArrayLike) -> None:
        """New goal (rad, (dof,)); reached smoothly through the goal filter once moving."""
        g = np.asarray(goal, dtype=float)
        if g.shape != (self.dof,) or not np.all(np.isfinite(g)):
            raise ValueError(f"`goal` must be {self.dof} finite numbers, got {np.asarray(goal).tolist()}")
        self.goal = g.copy()
        if self._nu == 0.0:  # not started: nothing moves, so the filter need not run
            self._g = g.copy()

    def stop(self) -> None:
        """Freeze the DMP clock (the reference holds its position at rest)."""
        self._stopped = True

    def resume(self) -> None:
        self._stopped = False

    def _forcing(self, x: np.ndarray) -> np.ndarray:
        return self.basis.design(x) @ self.weights

    def _accel(self, y: np.ndarray, z: np.ndarray, x: Any, g: np.ndarray) -> np.ndarray:
        """dz/dnu at the given state(s)."""
        x = np.asarray(x, dtype=float)
        k = self.alpha_z * self.beta_z
        return (self.alpha_z * (self.beta_z * (g - y) - z) - k * (g - self.start) * x[..., None]
                + self._forcing(x))  # fmt: skip

    def step(
        self, dt: float, feedback: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by `dt` s; returns the reference (q, qd, qdd) at the new time."""
        if not np.isfinite(dt) or dt < 0.0:
            raise ValueError(f"`dt` must be >= 0 and finite, got {dt}")
        target = self.clock_rate(feedback)
        clock = self._clock
        if clock is None:
            return self.advance(dt, target)
        if self._stopped:  # an explicit stop is immediate; the restart is filtered
            clock.set(0.0)
        elif dt > 0.0:
            self._propagate(dt * clock.update(dt, target) / self.tau_s)
        return self._output(clock.rate, clock.rate_dot)

    def clock_rate(self, feedback: np.ndarray | None) -> float:
        """The target DMP clock rate in [0, 1]: 0 when stopped, slowed by the tracking error."""
        if self._stopped:
            return 0.0
        if not self.phase_stop or feedback is None:
            return 1.0
        err = np.asarray(feedback, dtype=float) - self._y
        return 1.0 / (1.0 + self.phase_stop_gain * float(err @ err))

    def advance(self, dt: float, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by `dt` s of wall time at clock `rate` (the Cartesian DMP shares its phase so)."""
        self._propagate(dt * rate / self.tau_s)
        return self._output(rate, 0.0)

    def _propagate(self, h: float) -> None:
        """Advance the DMP state by `h` of normalised time (exact + quadrature, see `dmp.core`)."""
        if h <= 0.0:
            return
        rule = self._rule
        rule.update(h)
        nodes = rule.offsets
        x_nodes = self._x * np.exp(-self.alpha_x * nodes)
        lag = np.exp(-self.alpha_g * nodes)[:, None]
        g_nodes = self.goal + (self._g - self.goal) * lag
        k = self.alpha_z * self.beta_z
        u = k * g_nodes - k * (g_nodes - self.start) * x_nodes[:, None] + self._forcing(x_nodes)
        s = rule.phi @ np.stack([self._y, self._z]) + np.einsum("js,jd->sd", rule.gain, u)
        self._y, self._z = s[0], s[1]
        self._x *= float(np.exp(-self.alpha_x * h))
        self._g = self.goal + (self._g - self.goal) * np.exp(-self.alpha_g * h)
        self._nu += h

    def _output(self, rate: float, rate_dot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The reference at clock `rate` (1) and its rate of change `rate_dot` (1/s).

        With :math:`\dot\nu = r/\tau_s`: :math:`\dot q = r z/\tau_s`,
        :math:`\ddot q = r^2 z'/\tau_s^2 + \dot r z/\tau_s` (primes: :math:`d/d\nu`).
        """
        qd = rate * self._z / self.tau_s
        qdd = rate**2 * self._accel(self._y, self._z, self._x, self._g) / self.tau_s**2
        if rate_dot != 0.0:
            qdd = qdd + rate_dot * self._z / self.tau_s
        return self._y.copy(), qd, qdd

    def rollout(self, dt: float, t_end: float | None = None) -> Sample:
        """Open-loop reference from the start to `t_end` (default: `duration`) every `dt` s.

        Vectorised: same exact-propagator + quadrature scheme as `step`, with the
        recursion run by `lfilter`; the goal is the current one, held fixed.
        """
        dt = _positive("dt", dt)
        t_end = self.duration if t_end is None else _positive("t_end", t_end)
        n = max(1, int(np.ceil(t_end / dt - 1e-9)))
        t = np.arange(n + 1) * dt
        h = dt / self.tau_s
        rule = StepRule(self.alpha_z, self.beta_z)
        rule.update(h)
        k = self.alpha_z * self.beta_z
        g, y0 = self.goal, self.start
        x_nodes = np.exp(-self.alpha_x * (np.arange(n)[:, None] * h + rule.offsets))  # (n, 3)
        u = k * g - k * (g - y0) * x_nodes[..., None] + self._forcing(x_nodes)  # (n, 3, dof)
        r = np.einsum("js,kjd->ksd", rule.gain, u)
        states = linear_recursion(rule.phi, np.stack([y0, self.z0]), r)
        y, z = states[:, 0], states[:, 1]
        x = np.exp(-self.alpha_x * t / self.tau_s)
        phi, dphi = self.basis.design_and_dx(x)
        acc = self.alpha_z * (self.beta_z * (g - y) - z) - k * (g - y0) * x[:, None] + phi @ self.weights
        dx = -self.alpha_x * x
        jerk = -k * z - self.alpha_z * acc + dx[:, None] * (dphi @ self.weights - k * (g - y0))
        ts = self.tau_s
        return Sample(t, y, z / ts, acc / ts**2, jerk / ts**3)


@register(
    "dmp",
    space="joint",
    options=(*DMP_OPTIONS, "max_delay_s", "phase_stop_tau_s", "demo_from"),
    online=True,
    summary="discrete DMP learned from task.demo (or demo_from); online goal change, phase stop",
    options_from=JointDMP.fit,
)
def dmp(task: JointTask, limits: JointLimits, **options: Any) -> JointDMP:
    """Factory: a `JointDMP` fitted to `task.demo`, starting at its start and ending at its goal."""
    del limits  # a DMP follows its demonstration; limits are measured, not imposed
    if task.demo is None:
        raise ValueError("`demo` is required for kind 'dmp' (set task.demo or the planner's `demo_from`)")
    known = (*DMP_OPTIONS, "max_delay_s", "phase_stop_tau_s")
    unknown = set(options) - set(known)
    if unknown:
        raise ValueError(f"unknown dmp option(s) {sorted(unknown)}; known: {list(known)}")
    return JointDMP.fit(task.demo, start=task.waypoints[0], goal=task.waypoints[-1], **options)
