"""trajsim.pieces against scipy's PPoly, whose layout and arithmetic it keeps: every value and
derivative equal (bit for bit on these CPUs: same sums in the same order, rtol 1e-15 allowed),
the derivative's coefficients equal, and extrema never beyond, and at, PPoly's derivative roots."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import PPoly

from trajsim.pieces import Pieces
from trajsim.trajectory import PiecewisePolynomial


def _case(seed: int, k: int, m: int, dof: int, lead_zero: bool):
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 3.0, m))])
    c = rng.normal(size=(k, m, dof)) * rng.choice([1e-3, 1.0, 1e3], size=(1, m, dof))
    if lead_zero:
        c[0] = 0.0
    return x, c


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8), st.integers(1, 6), st.integers(1, 4), st.booleans())
def test_values_and_derivatives_are_ppolys(seed, k, m, dof, lead_zero) -> None:
    x, c = _case(seed, k, m, dof, lead_zero)
    ours, theirs = Pieces(c, x), PPoly(c, x, extrapolate=False)
    t = np.concatenate([np.linspace(-0.5, x[-1] + 0.5, 201), x])  # breakpoints and both outsides
    for nu in range(4):
        np.testing.assert_allclose(ours(t, nu), theirs(t, nu), rtol=1e-15, atol=0, equal_nan=True)
    np.testing.assert_array_equal(ours.derivative().c, theirs.derivative().c)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8), st.integers(1, 6), st.integers(1, 4), st.booleans(),
       st.sets(st.integers(0, 3), min_size=1))  # fmt: skip
def test_derivatives_at_once_are_each_derivative_to_the_bit(seed, k, m, dof, lead_zero, orders) -> None:
    """`derivatives` shares the lookup and powers of t - x[i] between orders: the same floats as
    one call per order (each checked against scipy above), NaN outside included, in any order."""
    x, c = _case(seed, k, m, dof, lead_zero)
    ours = Pieces(c, x)
    t = np.concatenate([np.linspace(-0.5, x[-1] + 0.5, 201), x])
    asked = tuple(sorted(orders, reverse=seed % 2 == 1))
    for nu, got in zip(asked, ours.derivatives(t, asked), strict=True):
        np.testing.assert_array_equal(got, ours(t, nu))


def test_derivatives_across_chunks_are_each_derivative_to_the_bit(monkeypatch) -> None:
    """Chunked (here 64 samples at a time, the last chunk short): the same floats as whole calls."""
    from trajsim import pieces

    monkeypatch.setattr(pieces, "CHUNK", 64)
    x, c = _case(7, 6, 5, 3, lead_zero=False)
    t = np.linspace(-0.5, x[-1] + 0.5, 1001)
    for nu, got in zip((0, 1, 2, 3), Pieces(c, x).derivatives(t, (0, 1, 2, 3)), strict=True):
        np.testing.assert_array_equal(got, Pieces(c, x)(t, nu))


def test_a_spline_made_by_scipy_samples_with_scipy_as_the_numpy_pieces_do() -> None:
    """`from_ppoly` keeps scipy's compiled evaluation; its samples are the numpy pieces' to rounding
    (the same terms in the same order), inside the domain and held at rest outside it."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(1)
    x = np.cumsum(rng.uniform(0.05, 0.3, 40))
    spline = PiecewisePolynomial.from_ppoly(CubicSpline(x, rng.normal(size=(40, 3)), bc_type="clamped"))
    plain = PiecewisePolynomial(spline.breakpoints, spline.coefficients)
    assert spline.ppoly.compiled is not None and plain.ppoly.compiled is None
    t = np.linspace(x[0] - 1.0, x[-1] + 1.0, 3001)
    ours, theirs = spline.sample(t), plain.sample(t)
    for name in ("q", "qd", "qdd", "qddd"):
        b = getattr(theirs, name)
        np.testing.assert_allclose(getattr(ours, name), b, rtol=1e-14, atol=1e-12 * np.abs(b).max())


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 8), st.integers(1, 6), st.integers(1, 3), st.integers(0, 2))
def test_range_is_ppolys_from_its_derivative_roots(seed, k, m, dof, order) -> None:
    x, c = _case(seed, k, m, dof, lead_zero=False)
    lo, hi = PiecewisePolynomial(x, c).range(order)
    pp = PPoly(c, x, extrapolate=False).derivative(order) if order else PPoly(c, x, extrapolate=False)
    roots = pp.derivative().roots(discontinuity=False, extrapolate=False)
    h = np.diff(x)
    powers = np.arange(pp.c.shape[0] - 1, -1, -1)
    for j in range(dof):
        r = roots[j] if dof > 1 or roots.dtype == object else roots
        r = np.asarray(r, dtype=float)
        inner = pp(r[np.isfinite(r)])[:, j]
        left = pp.c[-1, :, j]  # each piece's value at its start, and at its end:
        right = np.einsum("pm,pm->m", pp.c[:, :, j], h[None, :] ** powers[:, None])
        want_lo = min(inner.min(initial=np.inf), left.min(), right.min())
        want_hi = max(inner.max(initial=-np.inf), left.max(), right.max())
        scale = 1.0 + max(abs(want_lo), abs(want_hi))
        assert abs(lo[j] - want_lo) <= 1e-9 * scale and abs(hi[j] - want_hi) <= 1e-9 * scale, (j, lo, hi)


def test_a_subnormal_leading_coefficient_lowers_the_degree() -> None:
    """2.2e-309 leading a cubic: dividing by it overflowed the companion matrix (LinAlgError)."""
    c = np.zeros((4, 1, 1))
    c[0], c[1], c[3] = 2.2250738585e-309, 1.0, -1.0  # q = tiny s^3 + s^2 - 1 on [0, 1]
    lo, hi = PiecewisePolynomial([0.0, 1.0], c).range(0)
    assert lo[0] == -1.0 and 0.0 < hi[0] < 1e-300  # q(0) = -1, q(1) = the tiny coefficient
