"""Trajectory protocol, `Sample`, and `PiecewisePolynomial` (scipy's PPoly layout, in numpy: `pieces`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from trajsim.pieces import Pieces

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

ORDERS = ("q", "qd", "qdd", "qddd")
"""Position and its first three time derivatives, in `Sample` field order."""


@dataclass(frozen=True)
class Sample:
    """A joint reference or motion sampled at times `t`.

    Attributes:
        t: times (T,) in s.
        q, qd, qdd, qddd: position (rad), velocity (rad/s), acceleration
            (rad/s^2) and jerk (rad/s^3), each (T, dof).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray

    @property
    def dof(self) -> int:
        return int(self.q.shape[1])

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def derivative(self, order: int) -> np.ndarray:
        """The `order`-th derivative array (0 = position ... 3 = jerk)."""
        return getattr(self, ORDERS[order])


@runtime_checkable
class Trajectory(Protocol):
    """A joint-space reference defined over [0, duration]."""

    @property
    def duration(self) -> float: ...

    @property
    def dof(self) -> int: ...

    def sample(self, t: ArrayLike) -> Sample:
        """Position and three derivatives at times `t`, vectorised."""
        ...


@runtime_checkable
class OnlineGenerator(Protocol):
    """A reference generated step by step, reacting to the measured state (DMPs).

    `step` advances the generator by `dt` seconds; `feedback` is the measured
    joint position (dof,) or None. It returns the reference position, velocity
    and acceleration, each (dof,).

    Optional members, each with a protocol of its own so that a caller checks for
    it with `isinstance` (the joint DMP has all three):

    - `set_goal(goal)` (`SetsGoal`): move the goal mid-run, for the `goal_change`
      disturbance.
    - `max_delay_s` (`MayDelay`): how long past `duration` the generator may be held
      up (phase stopping), so that the run simulates that much longer; read it with
      `max_delay_s`, which gives 0 for a generator that never waits.
    - `rollout(dt, t_end=None)` (`RollsOut`): the whole reference sampled without
      feedback, used when another planner learns from it (`demo_from`).
    """

    @property
    def duration(self) -> float: ...

    @property
    def dof(self) -> int: ...

    def reset(self) -> None: ...

    def step(
        self, dt: float, feedback: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@runtime_checkable
class SetsGoal(Protocol):
    """An online generator whose goal can change while it runs (`OnlineGenerator`)."""

    def set_goal(self, goal: ArrayLike) -> None: ...


@runtime_checkable
class MayDelay(Protocol):
    """An online generator that may end up to `max_delay_s` (s) after its `duration`."""

    max_delay_s: float


@runtime_checkable
class RollsOut(Protocol):
    """A generator that can sample its whole reference without feedback, every `dt` s to `t_end`."""

    def rollout(self, dt: float, t_end: float | None = None) -> Sample: ...


def max_delay_s(reference: object) -> float:
    """How long past its duration `reference` may run (s): its `max_delay_s`, else 0."""
    return float(reference.max_delay_s or 0.0) if isinstance(reference, MayDelay) else 0.0


def check_times(name: str, times: ArrayLike, *, start_at_zero: bool = False) -> np.ndarray:
    """Validate a 1-D array of strictly increasing, finite times (s)."""
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"`{name}` must be a 1-D array of at least 2 times, got shape {t.shape}")
    # The first offending entry, not the whole array: times can be a 10^4-sample recording.
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"`{name}` must be finite: entry {bad[0]} is {float(t[bad[0]])!r}")
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        k = int(back[0])
        after, before = float(t[k + 1]), float(t[k])
        raise ValueError(f"`{name}` must be strictly increasing: entry {k + 1} ({after!r}) after {before!r}")
    if start_at_zero and t[0] != 0.0:
        raise ValueError(f"`{name}` must start at 0, got {t[0]}")
    return t


class PiecewisePolynomial:
    r"""An immutable piecewise polynomial joint trajectory with exact derivatives.

    Piece `i` on :math:`[x_i, x_{i+1}]` is
    :math:`q(t) = \sum_p c[p, i] (t - x_i)^{k-1-p}` (scipy's PPoly layout:
    coefficients `(k, m, dof)`, highest power first). The first three
    derivatives are built once. Outside [x_0, x_m] the trajectory holds its end
    positions at rest (zero derivatives), which is what a controller is given
    while the arm settles.
    """

    __slots__ = ("_derivs", "_pp", "_t0", "_t1")

    def __init__(self, breakpoints: ArrayLike, coefficients: ArrayLike) -> None:
        x = check_times("breakpoints", breakpoints)
        c = np.asarray(coefficients, dtype=float)
        if c.ndim == 2:
            c = c[:, :, None]
        if c.ndim != 3 or c.shape[1] != x.size - 1:
            raise ValueError(f"`coefficients` must have shape (k, {x.size - 1}, dof), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("`coefficients` must be finite")
        self._pp = Pieces(np.ascontiguousarray(c), x)
        self._derivs: list[Pieces] = [self._pp]  # derivative pieces, built on first use
        self._t0 = float(x[0])
        self._t1 = float(x[-1])

    @classmethod
    def _unchecked(cls, breakpoints: np.ndarray, coefficients: np.ndarray):
        """An instance of `cls` from arrays valid by construction, without `__init__`'s checks.

        For planners whose pieces are strictly increasing and finite by how they are built (a
        float array (m + 1,) and a C-contiguous float array (k, m, dof)): for a small motion the
        checks cost more than the plan. A subclass sets its own fields after.
        """
        self = object.__new__(cls)
        self._pp = Pieces(coefficients, breakpoints)
        self._derivs = [self._pp]
        self._t0, self._t1 = float(breakpoints[0]), float(breakpoints[-1])
        return self

    @classmethod
    def from_ppoly(cls, pp: PPoly) -> PiecewisePolynomial:
        """Wrap a scipy PPoly (e.g. a CubicSpline) whose values are (dof,) vectors; it samples with
        scipy's compiled evaluation (`Pieces.compiled`), as its maker imported scipy already."""
        from scipy.interpolate import PPoly  # imported already by whoever made `pp`

        self = cls(pp.x, pp.c)
        c, x = self._pp.c, self._pp.x
        self._pp = Pieces(c, x, PPoly.construct_fast(c, x, extrapolate=False))
        self._derivs = [self._pp]
        return self

    @property
    def ppoly(self) -> Pieces:
        """The position polynomial pieces, `.c` and `.x` as a PPoly's (read them, do not modify them)."""
        return self._pp

    @property
    def breakpoints(self) -> np.ndarray:
        return self._pp.x

    @property
    def coefficients(self) -> np.ndarray:
        return self._pp.c

    @property
    def start(self) -> float:
        return self._t0

    @property
    def duration(self) -> float:
        return self._t1

    @property
    def dof(self) -> int:
        return int(self._pp.c.shape[2])

    @property
    def degree(self) -> int:
        return int(self._pp.c.shape[0]) - 1

    def derivative_ppoly(self, order: int) -> Pieces:
        """The pieces of the `order`-th derivative, 0 <= order <= 3 (built once, on first use)."""
        while len(self._derivs) <= order:
            self._derivs.append(self._derivs[-1].derivative())
        return self._derivs[order]

    def sample(self, t: ArrayLike) -> Sample:
        """Position, velocity, acceleration and jerk at times `t` (s), vectorised.

        Derivatives are evaluated from the position coefficients directly
        (as scipy's `PPoly.__call__(t, nu)`), which costs no more than evaluating
        prebuilt derivative polynomials and needs none built.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pp = self._pp
        if t.size and t.min() >= self._t0 and t.max() <= self._t1:  # the common case: no masking
            return Sample(t, *pp.derivatives(t, (0, 1, 2, 3)))
        tc = np.clip(t, self._t0, self._t1)
        inside = ((t >= self._t0) & (t <= self._t1))[:, None]
        q, *d = pp.derivatives(tc, (0, 1, 2, 3))
        return Sample(t, q, *(np.where(inside, v, 0.0) for v in d))

    def derivatives(self, t: ArrayLike, orders: tuple[int, ...]) -> list[np.ndarray]:
        """The derivatives `orders` (0 = position ... 3 = jerk) alone at times `t`, each exactly as
        `sample(t)` gives it: for a caller that keeps some, without the others' (T, dof) arrays."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        pp = self._pp
        if t.size and t.min() >= self._t0 and t.max() <= self._t1:
            return pp.derivatives(t, orders)
        tc = np.clip(t, self._t0, self._t1)
        inside = ((t >= self._t0) & (t <= self._t1))[:, None]
        values = pp.derivatives(tc, orders)
        return [np.where(inside, v, 0.0) if k else v for k, v in zip(orders, values, strict=True)]

    def __call__(self, t: ArrayLike) -> np.ndarray:
        """Position only at times `t` (clamped to the domain)."""
        return self._pp(np.clip(np.asarray(t, dtype=float), self._t0, self._t1))

    def range(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact minimum and maximum of the `order`-th derivative per joint.

        Candidates are both one-sided ends of every piece (derivatives may jump
        at breakpoints) and the interior roots of the next derivative; no dense
        sampling. Returns `(lower, upper)`, each (dof,).
        """
        pp = self.derivative_ppoly(order)
        c, x = pp.c, pp.x
        h = np.diff(x)
        powers = np.arange(c.shape[0] - 1, -1, -1)
        right = np.einsum("pmd,pm->md", c, h[None, :] ** powers[:, None])
        left = c[-1]
        ends = np.concatenate([left, right], axis=0)
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        if c.shape[0] > 2:  # interior extrema exist only for degree >= 2
            values, joints = pp.extrema_candidates()
            np.minimum.at(lo, joints, values)
            np.maximum.at(hi, joints, values)
        return lo, hi

    def steps(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """Exact jumps of the `order`-th derivative at every breakpoint and at both ends.

        Returns `(times (m+1,), jumps (m+1, dof))` with ``d(t+) - d(t-)``, where
        the trajectory is at rest outside its domain (so a start or stop with
        non-zero velocity or acceleration is a jump too). Continuous
        derivatives give jumps at rounding level. Velocity and acceleration
        jumps are impulses in acceleration and jerk that exact derivatives
        cannot show.
        """
        pp = self.derivative_ppoly(order)
        c, x = pp.c, pp.x
        powers = np.arange(c.shape[0] - 1, -1, -1)
        right_end = np.einsum("pmd,pm->md", c, np.diff(x)[None, :] ** powers[:, None])
        zero = np.zeros((1, self.dof))
        after = np.concatenate([c[-1], zero])  # d(x_i+): each piece's start, rest after the end
        before = np.concatenate([zero, right_end])  # d(x_i-): rest before the start, each piece's end
        return x.copy(), after - before

    def peak(self, order: int) -> np.ndarray:
        """Exact peak magnitude of the `order`-th derivative per joint, (dof,)."""
        lo, hi = self.range(order)
        return np.maximum(np.abs(lo), np.abs(hi))

    def time_scaled(self, factor: float) -> PiecewisePolynomial:
        r"""The same path traversed `factor` times slower: :math:`\tilde q(t) = q(t / k)`.

        Velocity scales by 1/k, acceleration by 1/k^2, jerk by 1/k^3.
        """
        k = float(factor)
        if not np.isfinite(k) or k <= 0.0:
            raise ValueError(f"`factor` must be positive and finite, got {factor}")
        c = self._pp.c
        powers = np.arange(c.shape[0] - 1, -1, -1, dtype=float)
        return PiecewisePolynomial(self._pp.x * k, c / k ** powers[:, None, None])

    def __repr__(self) -> str:
        return (
            f"PiecewisePolynomial(dof={self.dof}, degree={self.degree}, "
            f"pieces={self._pp.c.shape[1]}, duration={self.duration:.6g})"
        )


class SampledTrajectory:
    """A trajectory known only at sample times (IK output, DMP rollouts, peers).

    Values between samples are linearly interpolated, column by column; outside
    [t_0, t_end] it holds the end positions at rest, like `PiecewisePolynomial`.
    Use it only where no exact polynomial exists, and say so where it is built.
    """

    __slots__ = ("_data", "_t")

    def __init__(self, sample: Sample) -> None:
        t = check_times("t", sample.t)
        for name in ORDERS:
            arr = np.asarray(getattr(sample, name), dtype=float)
            if arr.shape != (t.size, sample.q.shape[1]):
                raise ValueError(f"`{name}` must have shape ({t.size}, dof), got {arr.shape}")
        self._t = t
        # One (T, 4 * dof) block so that interpolation is a single vectorised pass.
        self._data = np.concatenate([np.asarray(getattr(sample, n), float) for n in ORDERS], axis=1)

    @property
    def duration(self) -> float:
        return float(self._t[-1])

    @property
    def dof(self) -> int:
        return self._data.shape[1] // 4

    @property
    def times(self) -> np.ndarray:
        return self._t

    def sample(self, t: ArrayLike) -> Sample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, self._t[0], self._t[-1])
        i = np.clip(np.searchsorted(self._t, tc, side="right") - 1, 0, self._t.size - 2)
        w = ((tc - self._t[i]) / (self._t[i + 1] - self._t[i]))[:, None]
        v = self._data[i] * (1.0 - w) + self._data[i + 1] * w
        n = self.dof
        inside = ((t >= self._t[0]) & (t <= self._t[-1]))[:, None]
        d = [np.where(inside, v[:, k * n : (k + 1) * n], 0.0) for k in (1, 2, 3)]
        return Sample(t, v[:, :n], d[0], d[1], d[2])
