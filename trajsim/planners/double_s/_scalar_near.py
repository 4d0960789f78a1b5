r"""The cruise profile of a *near* moving row for a given duration, in plain floats (normalised units).

A row is near when :math:`|D| \le w^2 + 2w` (`_scalar_moving.is_far` false): f(x) = D may then
have several roots, the profile may overshoot and return (x of the other sign), and some
durations beyond the optimum may be blocked. Its time optimum and blocked intervals stay with
the batch path; what is solved here is the common case of a small motion, where a *far* or
rest joint sets the synchronised duration T and the near joint only has to take it: its
cruise-family profile of duration T, when one exists (`_one_motion`; None otherwise sends the
motion to the batch path, which also finds the blended profiles of `_reach`).

With :math:`a = \min(v_0, v_f)`, :math:`b = \max(v_0, v_f)`, g (`_scalar_moving._fg`) falls
for x < a, rises for x > b and on [a, b] is :math:`\tau(x - a) + \tau(b - x)`: concave,
symmetric about m = (a + b)/2, with g(a) = g(b) its minimum. So :math:`\{g \le T\}` within
:math:`[-v_{max}, v_{max}]` is empty (T < g(a)), one interval :math:`[x_L, x_R]`
(:math:`g(m) \le T`), or two, :math:`[x_L, a + \delta]` and :math:`[b - \delta, x_R]` with
:math:`g(a + \delta) = T`. On each, the displacement of the cruise profile
:math:`H(x) = f(x) + x (T - g(x))` is nondecreasing (:math:`H' = T - g + \sum_s h(|x - v_s|)`
with :math:`h(d) = \sqrt d / 2` or 1/2, see `_scalar_moving`), so each holds at most one root
of H = D, bracketed by its ends. Of the (at most two) roots the one with the longest cruise,
T - g(x), is kept, as `_profiles.fixed_time` does.
"""

from __future__ import annotations

import math

from trajsim.planners.double_s import _scalar_moving as moving

_RESIDUAL_TOL = 1e-11
"""Relative residual a root must meet (as `_profiles._RESIDUAL_TOL`)."""


def _g_equals_down(T: float, vmax: float, v0: float, vf: float) -> float | None:
    """x in [-vmax, min(v0, vf)] with g(x) = T, g falling there: `_g_equals_up` mirrored."""
    x = moving._g_equals_up(T, max(-v0, -vf), vmax, -v0, -vf)
    return None if x is None else -x


def _bisect_rising(T: float, lo: float, hi: float, v0: float, vf: float) -> float:
    """x in [lo, hi] with g(x) = T where g rises (g(lo) <= T < g(hi)), by bisection to rounding."""
    for _ in range(moving._STEPS):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        if moving._fg(mid, v0, vf)[1] <= T:
            lo = mid
        else:
            hi = mid
    return lo


def _intervals(T: float, v0: float, vf: float, vmax: float) -> list[tuple[float, float]] | None:
    """The intervals of {g <= T} in [-vmax, vmax], in increasing x; None if a bound is not found."""
    a, b = min(v0, vf), max(v0, vf)
    if moving._fg(b, v0, vf)[1] > T:
        return []
    right = vmax if moving._fg(vmax, v0, vf)[1] <= T else moving._g_equals_up(T, b, vmax, v0, vf)
    left = -vmax if moving._fg(-vmax, v0, vf)[1] <= T else _g_equals_down(T, vmax, v0, vf)
    if right is None or left is None:
        return None
    m = 0.5 * (a + b)
    if moving._fg(m, v0, vf)[1] <= T:
        return [(left, right)]
    delta = _bisect_rising(T, a, m, v0, vf) - a
    return [(left, a + delta), (b - delta, right)]


def _residual_ok(x: float, D: float, v0: float, vf: float, T: float) -> bool:
    """Whether H(x) = D to `_RESIDUAL_TOL` of its terms' size (as `_profiles._polished`'s test)."""
    h = x * T
    mag = abs(x * T) + abs(D) + 1e-300
    for v in (v0, vf):
        d = abs(x - v)
        t = d + 1.0 if d >= 1.0 else 2.0 * math.sqrt(d)
        h += 0.5 * (v - x) * t
        mag += 0.5 * (abs(v) + abs(x)) * t
    return abs(h - D) <= _RESIDUAL_TOL * mag


def fixed_time(D: float, v0: float, vf: float, vmax: float, T: float) -> tuple[float, float] | None:
    """(x, Tc) of the cruise profile covering D in exactly T with the longest cruise, None if none found.

    None also where no cruise profile has duration T (T blocked, or a blend needed): the
    caller then takes the batch path.
    """
    s = 1.0 if D > 0.0 else -1.0
    D, v0, vf = s * D, s * v0, s * vf
    spans = _intervals(T, v0, vf, vmax)
    if not spans:
        return None
    h = moving._equation(v0, vf, T, None, 1.0)
    best = None
    for lo, hi in spans:
        if not h(lo)[1] <= D <= h(hi)[1]:  # H rises on the interval: no root in it
            continue
        x = moving._solve_on(lambda c, sg: moving._equation(v0, vf, T, c, sg), D, lo, hi, v0, vf)
        if x is None or not _residual_ok(x, D, v0, vf, T):
            return None
        x = min(max(x, lo), hi)
        tc = T - moving._fg(x, v0, vf)[1]
        if tc >= -1e-9 * max(T, 1.0) and (best is None or tc > best[1]):
            best = (x, tc)
    return None if best is None else (s * best[0], max(best[1], 0.0))
