"""Limit violations of sampled joint quantities: samples over, time over, worst excess."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from trajsim.limits import KINDS, JointLimits
from trajsim.metrics._arrays import finite, times


def _bounds(name: str, value: Any, dof: int) -> np.ndarray:
    """A (dof,) bound vector from a number or dof numbers; +-inf allowed, NaN not."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(dof, float(arr))
    if arr.shape != (dof,) or np.isnan(arr).any():
        raise ValueError(f"`{name}` must be a number or {dof} numbers without NaN, got {value!r}")
    return arr


def sample_durations(t: np.ndarray) -> np.ndarray:
    """The time each sample stands for (s): half the spacing to each neighbour.

    These Voronoi cells tile [t_0, t_end] exactly, so a quantity over its bound
    at every sample reads the whole span, and a single sample reads one spacing.
    """
    if t.size < 2:
        return np.zeros_like(t)
    gaps = np.diff(t)
    return 0.5 * (np.concatenate([[0.0], gaps]) + np.concatenate([gaps, [0.0]]))


ROUNDING_SLACK = 1e-12
"""Relative excess over a limit below which a sample counts as on the limit, not over it."""


def violations(
    t: Any,
    values: Any,
    lower: Any,
    upper: Any,
    *,
    scale: Any = None,
    exact_lower: Any = None,
    exact_upper: Any = None,
) -> dict[str, Any]:
    r"""How far one quantity (T, dof) leaves its per-joint bounds [lower, upper].

    Excess at a sample is :math:`\max(x - upper, lower - x, 0)`, in the
    quantity's unit; infinite bounds never violate.

    Args:
        t: sample times (T,), s.
        values: (T, dof) samples (1-D is one joint).
        lower, upper: bounds, a number or (dof,).
        scale: per-joint size that `worst_ratio` divides by; default the limit
            magnitude :math:`\max(|lower|, |upper|)`, so for symmetric limits
            the ratio is :math:`|x|/limit - 1`. Joints whose scale is not finite
            and positive are left out of the ratio.
        exact_lower, exact_upper: exact per-joint extrema of the quantity (e.g.
            `PiecewisePolynomial.range`), which set the worst excess even when
            the peak falls between samples. Counts and time stay sample-based.

    Returns:
        ``samples`` (int): samples where any joint is outside; ``time_s``: their
        total duration (each sample stands for half the spacing to each
        neighbour); ``worst_excess``: largest excess (0 when none);
        ``worst_ratio``: largest excess / scale over joints (0 when none).
    """
    x = finite("values", values, 2)
    t = times(t, x.shape[0])
    dof = x.shape[1]
    lo, hi = _bounds("lower", lower, dof), _bounds("upper", upper, dof)
    if np.any(lo > hi):
        raise ValueError(f"`lower` exceeds `upper`: {lo.tolist()} > {hi.tolist()}")
    sc = np.maximum(np.abs(lo), np.abs(hi)) if scale is None else _bounds("scale", scale, dof)
    # `x - inf` is -inf, never positive: infinite bounds drop out with no special case.
    # An excess within ROUNDING_SLACK of the bound's size is floating-point rounding of a
    # profile that touches its limit exactly (time-optimal planners do), not a violation.
    slack = ROUNDING_SLACK * np.where(np.isfinite(sc), sc, 0.0)
    excess = x - hi  # in place from here: a long log's (T, dof) temporaries are its largest
    np.maximum(excess, lo - x, out=excess)
    np.maximum(excess, 0.0, out=excess)
    over = np.any(excess > slack, axis=1)
    worst = excess.max(axis=0)
    for name, ext, sign in (("exact_lower", exact_lower, -1.0), ("exact_upper", exact_upper, 1.0)):
        if ext is not None:
            e = _bounds(name, ext, dof)
            beyond = e - hi if sign > 0 else lo - e
            worst = np.maximum(worst, np.where(np.isfinite(beyond), np.maximum(beyond, 0.0), 0.0))
    worst = np.where(worst > slack, worst, 0.0)
    usable = np.isfinite(sc) & (sc > 0.0)
    ratio = float(np.max(worst[usable] / sc[usable])) if usable.any() else 0.0
    return {
        "samples": int(over.sum()),
        "time_s": float(sample_durations(t)[over].sum()),
        "worst_excess": float(worst.max()),
        "worst_ratio": ratio,
    }


SATURATION_TOLERANCE = 1e-9
"""Relative distance to a torque limit within which an applied torque counts as saturated."""


def saturated_time(t: Any, tau: Any, limit: Any) -> float:
    """Time (s) during which any joint's applied torque sits at its limit |tau| = limit (saturated).

    The simulation clamps what the controller asks for to the limit, so its
    torque never exceeds it (`violations` reads none); reaching it is the
    event that matters: the controller asked for more than the motor has.
    Infinite limits never saturate. Each sample stands for its Voronoi cell
    (`sample_durations`), as in `violations`.
    """
    x = finite("tau", tau, 2)
    t = times(t, x.shape[0])
    bound = _bounds("limit", limit, x.shape[1])
    at = np.any(np.abs(x) >= bound * (1.0 - SATURATION_TOLERANCE), axis=1)  # |x| >= inf: never
    return float(sample_durations(t)[at].sum())


def limit_violations(
    t: Any,
    q: Any,
    qd: Any,
    qdd: Any,
    qddd: Any,
    tau: Any,
    limits: JointLimits,
    exact: Mapping[str, tuple[Any, Any]] | None = None,
) -> dict[str, dict[str, Any] | None]:
    """`violations` of position, velocity, acceleration, jerk and torque against `limits`.

    Velocity, acceleration, jerk and torque are checked against the symmetric
    `limits.magnitude(kind)` (ratio = |x|/limit - 1); position against
    [position_lower, position_upper] with ratio = excess / (upper - lower),
    the joint's range, since a position bound's magnitude means nothing.

    Args:
        t: sample times (T,), s.
        q, qd, qdd, qddd, tau: (T, dof) each; `tau` may be None (a reference
            with no torque computed for it), and then the torque entry is None:
            not measured, rather than a made-up zero.
        limits: the robot's limits, `limits.dof` joints.
        exact: optional exact extrema per kind, ``{kind: (lower, upper)}``,
            each (dof,), passed to `violations` as exact_lower/exact_upper.

    Returns:
        ``{kind: violations dict or None}`` for every kind of `limits.KINDS`.
    """
    exact = dict(exact or {})
    unknown = sorted(set(exact) - set(KINDS))
    if unknown:
        raise ValueError(f"`exact` has unknown kind {unknown[0]!r}; known: {', '.join(KINDS)}")
    values = dict(zip(KINDS, (q, qd, qdd, qddd, tau), strict=True))
    out: dict[str, dict[str, Any] | None] = {}
    for kind in KINDS:
        x = values[kind]
        if x is None:
            if kind != "torque":
                raise ValueError(f"`{kind}` values must be given (only `tau` may be None)")
            out[kind] = None
            continue
        x = finite(kind, x, 2)
        if x.shape[1] != limits.dof:
            raise ValueError(f"`{kind}` has {x.shape[1]} joints but `limits` has {limits.dof}")
        if kind == "position":
            lo, hi = limits.position_lower, limits.position_upper
            scale = hi - lo
        else:
            hi = limits.magnitude(kind)
            lo, scale = -hi, hi
        ext_lo, ext_hi = exact.get(kind, (None, None))
        out[kind] = violations(t, x, lo, hi, scale=scale, exact_lower=ext_lo, exact_upper=ext_hi)
    return out
