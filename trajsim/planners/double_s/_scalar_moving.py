r"""1-DOF double-S between moving boundary states, in plain floats (normalised units), where it is simple.

The companion of `_scalar` (rest to rest) for rows with :math:`v_0, v_f \ne 0`: the
batched solver's fixed cost of numpy calls dominates a 7-DOF motion, so rows whose
displacement is *far*, :math:`|D| > w^2 + 2w` with :math:`w = \max(|v_0|, |v_f|)`
(`_poly.middle_bound`), are solved here with `math`. Those rows have no blocked
durations (every T from the optimum on is reachable, `_sync.sync_durations`) and, as
shown below, exactly one cruise-family profile for each such T, so no blend is needed.
Rows nearer (short moves between fast states: overshoot-and-return, blocked intervals,
sub-limit plateaus) stay with the batch path in `_sync`, which sends the whole group there;
for one motion `_one_motion` solves them when another joint sets the duration (`_scalar_near`).

Mirrored so that D > 0 (:math:`D, v_0, v_f \to -D, -v_0, -v_f`, then :math:`x \to -x`);
:math:`a = \min(v_0, v_f)`, :math:`b = \max(v_0, v_f)`; f and g are
`_profiles.change_distance` and `change_time`. With :math:`|f| \le w^2 + 2w` for
:math:`x \le \max(b, 0)` and f increasing beyond (`_poly.middle_bound`):

- Time optimum: the cruise at :math:`v_{max}` if :math:`f(v_{max}) \le D`, else the one
  root of :math:`f(x) = D` on :math:`[\max(b, 0), v_{max}]`, where f increases.
- Fixed duration T: a cruise profile at x covers :math:`H(x) = f(x) + x\,(T - g(x))`
  with :math:`g(x) \le T`. On :math:`\{g \le T\}`, :math:`H' \ge T - g \ge 0`; g falls
  below a, is concave on :math:`[a, b]` and rises beyond b, so :math:`\{g \le T\}` has at
  most two intervals. At an interval's left end (g = T, or x = 0) H is f (or less, for
  x < 0) and so below D; the interval around a ends at g = T left of b, where H = f < D
  too, so only the upper interval (up to :math:`x_T`: :math:`g(x_T) = T`, or
  :math:`v_{max}`, where :math:`H = D_{max}(T) \ge D`) holds a root, and one. It is
  bracketed by walking the breakpoints :math:`v_s, v_s \pm 1` down from :math:`x_T`
  (where g > T, left of b, H < f < D: a bracket there still holds only that root).

Beyond :math:`b + 1` both changes saturate and f, g and H are polynomials of degree 2 at
most: roots there (most rows of an arm, whose :math:`a^2/j` is small against its speeds) are
taken in closed form. Other roots are found by Newton safeguarded by bisection; next to a
breakpoint :math:`v_s`, where :math:`\tau` grows like :math:`2\sqrt{|x - v_s|}`, in
:math:`u = \sqrt{|x - v_s|}`, in which the equations are smooth (x itself cannot resolve a root there, see
`_poly.start_roots`). A step the solver cannot take returns None: the caller falls back
to the batch path, which is exact everywhere.
"""

from __future__ import annotations

import math

_TOL = 1e-9
"""Relative slack of the far test (as `_poly._TOL`, with a margin)."""
_STEPS = 200


def _fg(x: float, v0: float, vf: float) -> tuple[float, float]:
    """f(x) and g(x): distance and time of both velocity changes v0 -> x -> vf (normalised)."""
    f = g = 0.0
    for v in (v0, vf):
        d = abs(x - v)
        t = d + 1.0 if d >= 1.0 else 2.0 * math.sqrt(d)
        f += 0.5 * (v + x) * t
        g += t
    return f, g


def is_far(D: float, v0: float, vf: float, vmax: float) -> bool:
    """Whether the row is solved here: |D| beyond `_poly.middle_bound` (with its slack, and more)."""
    w = max(abs(v0), abs(vf))
    mid = w * w + 2.0 * w
    # |f(+-vmax)| <= (vmax + w) (vmax + w + 1) (tau(d) <= d + 1): a slack at least `middle_bound`'s
    slack = _TOL * (2.0 * (vmax + w) * (vmax + w + 1.0) + mid)
    return abs(D) > (mid + slack) * (1.0 + 1e-9) + 1e-300


def _side(x: float, v: float, u: float | None, dxdu: float) -> tuple[float, float]:
    """tau(|x - v|) and its derivative in the solver's variable (x = c + sigma u^2, or x itself).

    `u` is given when v is the centre c of that variable: tau then comes from u, exactly.
    """
    if u is not None:
        d = u * u
        return (d + 1.0, 2.0 * u) if d >= 1.0 else (2.0 * u, 2.0)
    e = x - v
    d = abs(e)
    s = dxdu if e >= 0.0 else -dxdu
    if d >= 1.0:
        return d + 1.0, s
    r = math.sqrt(d)
    return 2.0 * r, (s / r if r > 0.0 else math.inf)


def _equation(v0: float, vf: float, T: float | None, c: float | None, sg: float):
    """F(w) -> (value, derivative) of f(x) (T None) or H(x) = xT + (1/2) sum (v_s - x) tau_s, in w.

    w is u with x = c + sg u^2 when c (one of v0, vf) is given, else x itself.
    """
    def fun(w: float) -> tuple[float, float, float]:
        if c is None:
            x, dxdu = w, 1.0
        else:
            x, dxdu = c + sg * w * w, 2.0 * sg * w
        val = dval = 0.0
        if T is not None:
            val, dval = x * T, T * dxdu
        for v in (v0, vf):
            t, dt = _side(x, v, w if c is not None and v == c else None, dxdu)
            if T is None:
                val += 0.5 * (v + x) * t
                dval += 0.5 * (dxdu * t + (v + x) * dt)
            else:  # (v - x) tau' -> 0 as x -> v: no 0 * inf
                val += 0.5 * (v - x) * t
                dval += 0.5 * (-dxdu * t + ((v - x) * dt if v != x else 0.0))
        return x, val, dval

    return fun


def _root(fun, target: float, lo: float, hi: float) -> float | None:
    """The root w of fun(w) = target bracketed by [lo, hi] (fun - target changes sign), None if none."""
    f_lo = fun(lo)[1] - target
    f_hi = fun(hi)[1] - target
    if f_lo == 0.0:
        return lo
    if f_hi == 0.0:
        return hi
    if (f_lo < 0.0) == (f_hi < 0.0) or not (math.isfinite(f_lo) and math.isfinite(f_hi)):
        return None
    neg_lo = f_lo < 0.0
    w = lo - f_lo * (hi - lo) / (f_hi - f_lo)  # regula falsi start
    if not lo < w < hi:
        w = 0.5 * (lo + hi)
    for _ in range(_STEPS):
        _, val, dval = fun(w)
        val -= target
        if val == 0.0:
            return w
        if (val < 0.0) == neg_lo:
            lo = w
        else:
            hi = w
        tol = 1e-15 * (1.0 + abs(w))
        if dval != 0.0 and math.isfinite(dval):
            nxt = w - val / dval
            if abs(nxt - w) <= tol:  # converged (tested before the bracket: it may round onto an end)
                return nxt
        else:
            nxt = 0.5 * (lo + hi)
        if not lo < nxt < hi:
            if hi - lo <= tol:  # the bracket is at rounding level
                return 0.5 * (lo + hi)
            nxt = 0.5 * (lo + hi)
        w = nxt
    return None


def _solve_on(fun_of, target: float, x_lo: float, x_hi: float, v0: float, vf: float) -> float | None:
    """x in [x_lo, x_hi] solving fun = target, in u about a bracket end that is a v_s, else in x."""
    for c, sg in ((x_lo, 1.0), (x_hi, -1.0)):
        if c in (v0, vf):
            w = _root(fun_of(c, sg), target, 0.0, math.sqrt(x_hi - x_lo))
            return None if w is None else c + sg * w * w
    return _root(fun_of(None, 1.0), target, x_lo, x_hi)


def min_time(D: float, v0: float, vf: float, vmax: float) -> tuple[float, float, float] | None:
    """Time-optimal (x, Tc, T) of a far row (`is_far`), normalised; None if the solver gives up."""
    s = 1.0 if D > 0.0 else -1.0
    D, v0, vf = s * D, s * v0, s * vf
    f_top, g_top = _fg(vmax, v0, vf)
    if f_top <= D:  # a cruise at vmax (a root there ties with it and wins: the same profile)
        tc = (D - f_top) / vmax
        return s * vmax, tc, g_top + tc
    b = max(v0, vf)
    lo = max(b, 0.0)
    # Beyond b + 1 both changes saturate and f(x) = x^2 + x + c: its root in closed form, when there.
    e = D - 0.5 * (v0 - v0 * v0 + vf - vf * vf)
    if e > 0.0:
        x = 2.0 * e / (1.0 + math.sqrt(1.0 + 4.0 * e))
        if max(b + 1.0, lo) <= x <= vmax:
            return s * x, 0.0, _fg(x, v0, vf)[1]
    x = _solve_on(lambda c, sg: _equation(v0, vf, None, c, sg), D, lo, vmax, v0, vf)
    if x is None:
        return None
    x = min(max(x, lo), vmax)
    return s * x, 0.0, _fg(x, v0, vf)[1]


def _g_equals(T: float, lo: float, hi: float, v0: float, vf: float) -> float:
    """A point of [lo, hi] where g crosses T (g(lo) > T >= g(hi)), by bisection: rare, cheap enough."""
    for _ in range(_STEPS):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        if _fg(mid, v0, vf)[1] > T:
            lo = mid
        else:
            hi = mid
    return hi


def fixed_time(D: float, v0: float, vf: float, vmax: float, T: float) -> tuple[float, float] | None:
    """(x, Tc) of the cruise profile of a far row covering D in exactly T (normalised), None if none found.

    T must not be shorter than the row's optimum (`min_time`).
    """
    s = 1.0 if D > 0.0 else -1.0
    D, v0, vf = s * D, s * v0, s * vf
    a, b = min(v0, vf), max(v0, vf)

    def g(x):
        return _fg(x, v0, vf)[1]

    def h(x):
        f, gx = _fg(x, v0, vf)
        return f + x * (T - gx), gx

    # x_T: the upper end of the upper interval of {g <= T}; beyond b + 1, g(x) = 2x - v0 - vf + 2
    top = 0.5 * (T + v0 + vf - 2.0)
    if g(vmax) <= T:
        top = vmax
    elif not b + 1.0 <= top <= vmax:
        if g(b) > T * (1.0 + 1e-12):
            return None
        top = _g_equals_up(T, b, vmax, v0, vf)
    if top is None or top <= 0.0:
        return None
    # Beyond b + 1, H(x) = -x^2 + B x - C' is quadratic, increasing up to B/2 > x_T: its smaller root
    # (without cancellation), when it lies in the upper interval, is the root.
    B = T + v0 + vf - 1.0
    C = D + 0.5 * (v0 * v0 + vf * vf) - 0.5 * (v0 + vf)
    disc = B * B - 4.0 * C
    if B > 0.0 and disc >= 0.0:
        x = 2.0 * C / (B + math.sqrt(disc))
        if max(b + 1.0, 0.0) <= x <= top:
            return _cruise(s, x, T, v0, vf)

    def fun_of(c, sg):
        return _equation(v0, vf, T, c, sg)

    low = max(b, 0.0)
    if low < top:  # the common case: the cruise is faster than both ends, where g increases
        hp, gp = h(low)
        if hp < D:
            x = _solve_on(fun_of, D, low, top, v0, vf)
            return None if x is None else _cruise(s, x, T, v0, vf)
    prev = top
    for p in sorted({p for p in (a - 1.0, a, a + 1.0, b - 1.0, b, b + 1.0) if 0.0 < p < top} | {0.0},
                    reverse=True):
        hp, gp = h(p)
        if gp <= T and hp >= D:
            prev = p
            continue
        # Where g > T (x > 0, left of b), H = f + x (T - g) < f < D: a root of H = D on [p, prev]
        # is in {g <= T}, so in the upper interval. Past its left end (g(p) > T) bracket from there.
        left = p if gp <= T else _g_equals(T, p, prev, v0, vf)
        x = _solve_on(fun_of, D, left, prev, v0, vf)
        return None if x is None or g(x) > T * (1.0 + 1e-12) else _cruise(s, x, T, v0, vf)
    return None


def _g_equals_up(T: float, lo: float, hi: float, v0: float, vf: float) -> float | None:
    """x in [lo, hi] with g(x) = T where g increases (beyond max(v0, vf)), in u about max(v0, vf)."""
    c = max(v0, vf)

    def fun(w):
        x, dxdu = c + w * w, 2.0 * w
        val = dval = 0.0
        for v in (v0, vf):
            t, dt = _side(x, v, w if v == c else None, dxdu)
            val += t
            dval += dt
        return x, val, dval

    w = _root(fun, T, math.sqrt(max(lo - c, 0.0)), math.sqrt(hi - c))
    return None if w is None else c + w * w


def _cruise(s: float, x: float, T: float, v0: float, vf: float) -> tuple[float, float]:
    return s * x, max(T - _fg(x, v0, vf)[1], 0.0)
