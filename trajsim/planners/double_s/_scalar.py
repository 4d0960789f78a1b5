r"""Closed-form 1-DOF double-S for rows at rest at both ends, in plain floats (normalised units).

The batched solver (`_profiles`, `_poly`) pays a fixed cost of some hundred numpy
calls per solve, whatever the batch size: for one 7-DOF motion that is most of the
planning time. Rest-to-rest rows (:math:`v_0 = v_f = 0`) have closed forms
(Biagiotti & Melchiorri 2008, sec. 3.4), so a small batch of them is solved here with
`math` on Python floats instead; `_sync` picks this path by problem size and falls
back to the batch path for anything else.

In units :math:`a_{max} = j_{max} = 1`, a change from rest to the peak velocity
:math:`x \ge 0` takes :math:`\tau(x) = x + 1` (acceleration limit reached,
:math:`x \ge 1`) or :math:`2\sqrt{x}` (not reached), and the two changes together
cover :math:`f(x) = x\,\tau(x)`; with a cruise :math:`T_c` at x the motion lasts
:math:`2\tau(x) + T_c` and covers :math:`x (T - \tau(x))`.

- Time optimum: if :math:`f(v_{max}) \le |D|` the profile cruises at
  :math:`v_{max}` (the velocity limit is reached); else it has no cruise and x solves
  :math:`f(x) = |D|`: :math:`x = (\sqrt{1 + 4|D|} - 1)/2` for :math:`|D| \ge 2`,
  :math:`x = (|D|/2)^{2/3}` below.
- Fixed duration T (not shorter than the optimum): the cruise profile with
  :math:`x (T - \tau(x)) = |D|` and :math:`T_c = T - 2\tau(x) \ge 0`. On that domain
  the left side grows with x (its slope is :math:`T - 3\sqrt{x} > 0` or
  :math:`T - 1 - 2x > 0`), so the root is unique, and it is the cruise-family
  member `_profiles.fixed_time` keeps: for :math:`x \ge 1` a quadratic, below it
  the cubic :math:`2u^3 - T u^2 + |D| = 0` in :math:`u = \sqrt{x}`, solved by
  Newton safeguarded by bisection on its bracket. Rest rows have no blocked
  durations (`_sync.sync_durations`), so every T from the optimum on has one.
"""

from __future__ import annotations

import math

_NEWTON_STEPS = 60


def tau(x: float) -> float:
    """Time of a time-optimal velocity change of size |x| (normalised)."""
    d = abs(x)
    return d + 1.0 if d >= 1.0 else 2.0 * math.sqrt(d)


def rest_min_time(D: float, vmax: float) -> tuple[float, float, float]:
    """Time-optimal (x, Tc, T) from rest to rest over displacement D (normalised)."""
    s, d = math.copysign(1.0, D), abs(D)
    t_vmax = tau(vmax)
    if vmax * t_vmax <= d:  # a cruise at vmax (ties go to it, as in `_profiles.min_time`)
        tc = (d - vmax * t_vmax) / vmax
        return s * vmax, tc, 2.0 * t_vmax + tc
    x = 0.5 * (math.sqrt(1.0 + 4.0 * d) - 1.0) if d >= 2.0 else (0.5 * d) ** (2.0 / 3.0)
    return s * x, 0.0, 2.0 * tau(x)


def _cubic_root(d: float, T: float, u_hi: float) -> float:
    """The root u in [0, u_hi] of 2u^3 - T u^2 + d (decreasing there from d >= 0)."""
    lo, hi = 0.0, u_hi
    u = min(u_hi, math.sqrt(d / T)) if T > 0.0 else u_hi  # the slow-cruise guess x ~ d / T
    for _ in range(_NEWTON_STEPS):
        p = (2.0 * u - T) * u * u + d
        if p > 0.0:
            lo = u
        else:
            hi = u
        dp = (6.0 * u - 2.0 * T) * u
        nxt = u - p / dp if dp < 0.0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - u) <= 1e-16 * (1.0 + u):
            return nxt
        u = nxt
    return u


def rest_fixed_time(D: float, vmax: float, T: float) -> tuple[float, float] | None:
    """(x, Tc) of the rest-to-rest cruise profile covering D in exactly T, None if none.

    None only where T is shorter than the optimum (beyond rounding): the caller then
    takes the batch path, which raises or finds what this does not.
    """
    s, d = math.copysign(1.0, D), abs(D)
    if d == 0.0:
        return 0.0, T
    # Conditional expressions where min/max of two floats are meant, with their exact rule (min(a, b)
    # is b if b < a else a; max likewise): a planning call runs this per joint, and the calls cost more.
    # x_cap: the largest x with Tc >= 0 (2 tau(x) = T), capped at vmax
    x_cap = T / 2.0 - 1.0 if T >= 4.0 else T * T / 16.0
    x_cap = x_cap if x_cap < vmax else vmax
    if x_cap * (T - tau(x_cap)) < d * (1.0 - 1e-12):
        return None
    if x_cap >= 1.0 and d >= T - 2.0:  # h(1) = T - 2 <= d: the root has x >= 1
        # the smaller root of x^2 - (T - 1) x + d, in the form without cancellation
        disc = (T - 1.0) ** 2 - 4.0 * d
        x = 2.0 * d / ((T - 1.0) + math.sqrt(0.0 if disc < 0.0 else disc))
        x = 1.0 if x < 1.0 else x
        x = x_cap if x_cap < x else x
    else:
        u = _cubic_root(d, T, math.sqrt(1.0 if x_cap > 1.0 else x_cap))
        x = u * u
    tc = T - 2.0 * tau(x)
    return s * x, 0.0 if tc < 0.0 else tc


def _change(vs: float, ve: float, tu: float, jmax: float) -> tuple[float, float, float]:
    """t1, t2 (s) and jerk of a time-optimal velocity change vs -> ve (normalised velocities)."""
    d = abs(ve - vs)
    sgn = (ve > vs) - (ve < vs)
    if d >= 1.0:
        return tu, (d - 1.0) * tu, sgn * jmax
    return math.sqrt(d) * tu, 0.0, sgn * jmax


def segments_between(x: float, tc: float, v0: float, vf: float, tu: float, jmax: float):
    """Seven segment durations (s) and jerks of the profile v0 -> x, cruise tc, x -> vf (normalised).

    The same arithmetic as `_profiles.segments_normalised`, on floats.
    """
    t1a, t2a, ja = _change(v0, x, tu, jmax)
    t1b, t2b, jb = _change(x, vf, tu, jmax)
    return (t1a, t2a, t1a, tc * tu, t1b, t2b, t1b), (ja, 0.0, -ja, 0.0, jb, 0.0, -jb)
