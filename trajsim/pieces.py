"""Piecewise polynomials in numpy alone: the slice of scipy's `PPoly` that `PiecewisePolynomial` uses.

Why by hand: `scipy.interpolate` takes 0.3-1 s to import (it loads `scipy.special`, `signal`'s
splines and more), and a scenario of point-to-point polynomials needs none of it, so
`trajsim validate` and `run` paid that import for four closed-form polynomials. What is kept
is scipy's layout and arithmetic: coefficients `c` (k, m, dof), highest power first, of piece
i in `t - x[i]` on [x[i], x[i+1]]; a value is summed from the lowest power up with the same
falling-factorial prefactors as scipy's `evaluate` (`scipy/interpolate/_ppoly.pyx`), so the
samples are scipy's to rounding; the derivative multiplies by the same factors. Real roots
come from the eigenvalues of companion matrices, batched (`numpy.linalg.eigvals`), as
`numpy.roots` finds them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CHUNK = 8192
"""Samples `Pieces.derivatives` evaluates at once: its temporaries (k gathered coefficient
arrays) stay within a few MB whatever the run's length, and in cache."""


class Pieces:
    """A piecewise polynomial (dof values per time), evaluated by `pieces(t, nu)`.

    Attributes:
        c: coefficients (k, m, dof), highest power first (scipy's PPoly layout).
        x: breakpoints (m + 1,), strictly increasing.
    """

    __slots__ = ("c", "compiled", "x")

    def __init__(self, c: np.ndarray, x: np.ndarray, compiled: Any = None) -> None:
        """`compiled`: the scipy `PPoly` (extrapolate=False) of the same c and x, for pieces a
        planner built with scipy (a spline), which has paid its import: sampling is then scipy's
        compiled loop, 2-3x faster on long splines than the numpy terms below."""
        self.c, self.x, self.compiled = c, x, compiled

    def __call__(self, t: np.ndarray, nu: int = 0) -> np.ndarray:
        """The `nu`-th derivative at times `t` (T,) -> (T, dof); NaN outside [x[0], x[-1]]
        (scipy's extrapolate=False), each end belonging to its piece."""
        return self.derivatives(t, (nu,))[0]

    def derivatives(self, t: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """The derivatives `orders` at times `t`, each (T, dof), NaN outside [x[0], x[-1]]: the piece
        lookup, the coefficient gather and the powers of t - x[i] done once for all of them
        (q, qd, qdd and qddd one at a time would repeat each four times; scipy does this in
        compiled code), `CHUNK` samples at a time so that the gathered coefficients stay a
        few MB on a long run. Each order's terms are summed from the lowest power up with
        scipy's falling-factorial prefactors, as its `evaluate` does."""
        if self.compiled is not None:
            return [self.compiled(t, nu) for nu in orders]
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        out = [np.empty((flat.size, self.c.shape[2])) for _ in orders]
        for start in range(0, flat.size, CHUNK):
            part = slice(start, start + CHUNK)
            for o, values in zip(out, self._derivatives(flat[part], orders), strict=True):
                o[part] = values
        return [o.reshape(*t.shape, self.c.shape[2]) for o in out]

    def _derivatives(self, flat: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """`derivatives` of one chunk of times (T,)."""
        x, c = self.x, self.c
        i = np.clip(np.searchsorted(x, flat, side="right") - 1, 0, x.size - 2)
        s = flat - x[i]
        k = c.shape[0]
        ci = [c[j, i] for j in range(k)]  # each (T, dof) gathered once, contiguous (c[:, i] is not)
        z = [np.ones(flat.size)]
        for _ in range(k - 1 - min(orders, default=0)):
            z.append(z[-1] * s)
        outside = (flat < x[0]) | (flat > x[-1])
        out, term = [], np.empty((flat.size, c.shape[2]))
        for nu in orders:
            res = np.zeros((flat.size, c.shape[2]))
            for kp in range(nu, k):  # `__call__`'s terms in its order; x * 1 is x, so skipped
                prefactor = float(np.prod(np.arange(kp, kp - nu, -1))) if nu else 1.0
                if kp == nu:
                    np.copyto(term, ci[k - kp - 1])
                else:
                    np.multiply(ci[k - kp - 1], z[kp - nu][:, None], out=term)
                if prefactor != 1.0:
                    term *= prefactor
                res += term
            res[outside] = np.nan
            out.append(res)
        return out

    def derivative(self) -> Pieces:
        """The first derivative, as scipy's `PPoly.derivative()` builds it."""
        k = self.c.shape[0]
        if k == 1:
            return Pieces(np.zeros_like(self.c), self.x)
        factor = np.arange(k - 1, 0, -1, dtype=float)
        return Pieces(self.c[:-1] * factor[:, None, None], self.x)

    def extrema_candidates(self) -> tuple[np.ndarray, np.ndarray]:
        """Values at the real roots of the derivative inside each piece: (values, joint index).

        Every eigenvalue of the derivative's companion matrix whose real part lies in a piece
        is a candidate (a complex pair counts by its real part): its value is one the
        polynomial takes there, so a spurious candidate can never widen a range, and every
        real root, where an interior extremum lies, is among them.
        """
        d = self.derivative().c  # (k - 1, m, dof)
        k, m, dof = d.shape
        h = np.diff(self.x)
        piece = np.repeat(np.arange(m), dof)
        joint = np.tile(np.arange(dof), m)
        # In the piece's unit time u = s / h, so that what is negligible is judged over the piece:
        # a leading coefficient below 1e-13 of the largest (a subnormal one, or rounding left by
        # a cancellation) lowers the degree instead of overflowing the companion matrix; a term
        # that small moves no value by more than rounding.
        powers = np.arange(k - 1, -1, -1)
        polys = d.reshape(k, m * dof).T * h[piece][:, None] ** powers  # (m dof, k), highest first
        big = np.abs(polys) > 1e-13 * np.abs(polys).max(axis=1, keepdims=True)
        degree = np.where(big.any(axis=1), k - 1 - np.argmax(big, axis=1), 0)
        values, joints = [], []
        for deg in range(1, k):
            rows = np.flatnonzero(degree == deg)
            if rows.size == 0:
                continue
            p = polys[rows][:, k - 1 - deg :]  # (n, deg + 1), leading coefficient not negligible
            companion = np.zeros((rows.size, deg, deg))
            companion[:, 0, :] = -p[:, 1:] / p[:, :1]
            companion[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
            u = np.linalg.eigvals(companion).real  # (n, deg)
            r_row, r_col = np.nonzero((u > 0.0) & (u < 1.0))
            r = u[r_row, r_col] * h[piece[rows[r_row]]]
            cs = self.c[:, piece[rows[r_row]], joint[rows[r_row]]]  # (k + 1, n_roots)
            v = np.zeros(r.size)
            for coefficient in cs:  # Horner in the piece's own time
                v = v * r + coefficient
            values.append(v)
            joints.append(joint[rows[r_row]])
        if not values:
            return np.zeros(0), np.zeros(0, dtype=int)
        return np.concatenate(values), np.concatenate(joints)
