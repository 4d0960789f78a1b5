r"""Piecewise-constant-jerk segments per joint -> one cubic `PiecewisePolynomial`.

Each joint has its own segment boundaries; a `PiecewisePolynomial` needs one
set of breakpoints for all joints, so the pieces are the union of every
joint's boundaries. On a piece starting at :math:`t_k` inside segment s of a
joint (jerk :math:`J`, start state :math:`p_s, v_s, a_s` at :math:`t_s`,
:math:`h = t_k - t_s`):

.. math:: q(t_k + \delta) = p + v \delta + \tfrac12 a \delta^2 + \tfrac16 J \delta^3

with :math:`a = a_s + J h`, :math:`v = v_s + a_s h + J h^2 / 2`,
:math:`p = p_s + v_s h + a_s h^2 / 2 + J h^3 / 6`.
"""

from __future__ import annotations

import functools

import numpy as np

# 0-d arrays for the constants: an array operand skips the Python-scalar conversion numpy does on
# every call (~0.4 us each, a sizeable share of one small motion's pieces); the floats are the same.
_ZERO, _HALF, _TWO, _SIX = np.array(0.0), np.array(0.5), np.array(2.0), np.array(6.0)


def integrate(p0, v0, a0, durations, jerks, out: np.ndarray | None = None):
    """Start states (p, v, a), each (dof, K + 1), of every segment and the end (into `out` (3, dof, K + 1)).

    Running sums of per-segment increments: numpy's `add.accumulate` (`cumsum` without its Python
    wrapper) adds in order, as a loop over the segments would (the same floats), in a dozen array
    operations whatever K.
    """
    h, j = durations, jerks
    dof, k = h.shape
    p, v, a = np.empty((3, dof, k + 1)) if out is None else out
    hj = h * j
    a[:, 0] = a0
    a[:, 1:] = hj
    np.add.accumulate(a, axis=1, out=a)
    a_s = a[:, :-1]
    v[:, 0] = v0
    v[:, 1:] = h * (a_s + hj / _TWO)
    np.add.accumulate(v, axis=1, out=v)
    p[:, 0] = p0
    p[:, 1:] = h * (v[:, :-1] + h * (a_s / _TWO + hj / _SIX))
    np.add.accumulate(p, axis=1, out=p)
    return p, v, a


def union_pieces(p0, v0, a0, durations, jerks, total_s: float):
    """Breakpoints (m + 1,) and cubic coefficients (4, m, dof) of the joints' segments.

    Args:
        p0, v0, a0: start states (dof,).
        durations, jerks: (dof, K) segment durations (s, >= 0) and jerks (rad/s^3).
        total_s: the common duration; every joint's durations sum to it (to rounding).

    For one small motion the count of numpy calls, not their size, sets the cost: the states,
    bounds and jerks are one array gathered in one step, laid out (piece, joint) as the result.
    """
    given = np.array((durations, jerks), float)  # lists or arrays, converted in one call
    durations = np.maximum(given[0], _ZERO, out=given[0])
    dof, k = durations.shape
    # p, v, a at every segment start, the segment bounds and the jerks (0 after the last segment)
    state = np.empty((5, dof, k + 1))
    state[4, :, :k] = given[1]
    state[4, :, k] = 0.0
    integrate(p0, v0, a0, durations, given[1], out=state[:3])
    bounds = state[3]
    bounds[:, 0] = 0.0
    np.add.accumulate(durations, axis=1, out=bounds[:, 1:])
    x = np.array(_merged_breakpoints(bounds[:, 1:-1].ravel().tolist(), total_s))
    start = x[:-1]
    mid = _HALF * (start + x[1:])
    # Every joint's segment under each piece: the count of its bounds 1..k-1 <= the piece's middle
    # (the pieces innermost: numpy's loops are then long, not many).
    s = np.add.reduce(bounds[:, 1:k, None] <= mid, axis=1, dtype=np.intp)  # intp: no cast of the counts
    s += _row_starts(dof, k + 1)
    p_s, v_s, a_s, b_s, j = state.reshape(5, -1).take(s.T, axis=1)  # `take`: a third of `[:, s.T]`'s cost
    h = start[:, None] - b_s
    hj = h * j
    out = np.empty((4, x.size - 1, dof))
    c3, c2, c1, c0 = out  # in place, in `union_pieces`' formula's order of operations (same floats)
    np.divide(j, _SIX, out=c3)
    np.add(a_s, hj, out=c2)
    c2 /= _TWO  # (a_s + hj) / 2
    np.divide(hj, _TWO, out=c1)
    c1 += a_s
    c1 *= h
    c1 += v_s  # v_s + h (a_s + hj / 2)
    np.divide(a_s, _TWO, out=c0)
    c0 += hj / _SIX
    c0 *= h
    c0 += v_s
    c0 *= h
    c0 += p_s  # p_s + h (v_s + h (a_s / 2 + hj / 6))
    return x, out


@functools.lru_cache(maxsize=64)
def _row_starts(rows: int, width: int) -> np.ndarray:
    """Flat index (rows, 1) of each row's start in a C-ordered (rows, width) table; cached (read only):
    building it costs a sizeable part of one small motion's pieces."""
    out = np.arange(0, rows * width, width)[:, None]
    out.flags.writeable = False
    return out


def _merged_breakpoints(inner: list[float], total_s: float) -> list[float]:
    """0, the sorted inner bounds and `total_s`, bounds closer than rounding (1e-12 relative) merged."""
    tol = 1e-12 * max(total_s, 1.0)
    keep = [0.0]
    last, end = 0.0, total_s - tol
    for t in sorted(inner):
        if tol < t < end and t - last > tol:  # such slivers are rounding, not motion
            keep.append(t)
            last = t
    keep.append(total_s)
    return keep


def position_range(x: np.ndarray, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact minimum and maximum (dof,) of cubic pieces (breakpoints `x`, coefficients (4, m, dof)).

    The same candidates as `PiecewisePolynomial.range(0)` (piece ends, interior roots of the
    velocity), with the quadratic velocity's roots in closed form for all pieces at once: scipy's
    `PPoly.roots` solves piece by piece, which costs more than the whole plan of a small motion.
    A root's rounding moves the value only to second order (the velocity vanishes there).
    """
    c3, c2, c1, c0 = coeffs
    h = np.diff(x)[:, None]
    end = c0 + h * (c1 + h * (c2 + h * c3))
    lo, hi = np.minimum(c0, end).min(axis=0), np.maximum(c0, end).max(axis=0)
    # roots of 3 c3 t^2 + 2 c2 t + c1 on (0, h)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        disc = np.sqrt(c2 * c2 - 3.0 * c3 * c1)
        cands = [(-c2 + disc) / (3.0 * c3), (-c2 - disc) / (3.0 * c3), -c1 / (2.0 * c2)]
        cands[2] = np.where(c3 == 0.0, cands[2], np.nan)
        for t in cands:
            inside = (t > 0.0) & (t < h)
            if np.any(inside):
                val = c0 + t * (c1 + t * (c2 + t * c3))
                lo = np.minimum(lo, np.where(inside, val, np.inf).min(axis=0))
                hi = np.maximum(hi, np.where(inside, val, -np.inf).max(axis=0))
    return lo, hi
