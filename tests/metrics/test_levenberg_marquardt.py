"""The ringing fit's own Levenberg-Marquardt (written so a run need not import scipy.optimize)
against scipy's MINPACK `least_squares(method="lm")` on problems with a known least-squares
minimum, and on the ringing fit's own variable-projection residual."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from trajsim.metrics import vibration
from trajsim.metrics.vibration import _levenberg_marquardt

T = np.linspace(0.0, 2.0, 200)


def test_rosenbrock_reaches_its_minimum() -> None:
    """Rosenbrock's valley (residuals 10 (y - x^2), 1 - x): the minimum is (1, 1) with cost 0."""
    u = _levenberg_marquardt(
        lambda u: np.array([10.0 * (u[1] - u[0] ** 2), 1.0 - u[0]]), np.array([-1.2, 1.0]), 200
    )
    np.testing.assert_allclose(u, [1.0, 1.0], atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(0.5, 5.0),
    rate=st.floats(0.3, 5.0),
    omega=st.floats(2.0, 20.0),
    noise=st.floats(0.0, 0.2),
    seed=st.integers(0, 2**16),
)
def test_an_exponential_and_a_sinusoid_fit_as_minpack_fits_them(
    a: float, rate: float, omega: float, noise: float, seed: int
) -> None:
    """y = a e^{-rate t} + sin(omega t) + noise, fitted for (a, rate, omega) from 10 % off: the cost
    reached is MINPACK's (to 1e-6 relative) or lower, never higher."""
    y = (
        a * np.exp(-rate * T)
        + np.sin(omega * T)
        + noise * np.random.default_rng(seed).standard_normal(T.size)
    )

    def residual(u: np.ndarray) -> np.ndarray:
        return u[0] * np.exp(-u[1] * T) + np.sin(u[2] * T) - y

    start = np.array([a, rate, omega]) * 1.1
    ours = residual(_levenberg_marquardt(residual, start, 100))
    theirs = residual(least_squares(residual, start, method="lm", max_nfev=100).x)
    assert ours @ ours <= (theirs @ theirs) * (1.0 + 1e-6) + 1e-20


def test_the_ringing_fit_reads_what_it_read_with_minpack(monkeypatch) -> None:
    """A lightly damped 9 Hz ring over a slow recovery, with noise: `_fit_ringing` gives the same
    amplitude and frequency (to 1e-6) with scipy's MINPACK in the place of its own loop."""
    rng = np.random.default_rng(3)
    tw = np.arange(0.0, 0.5, 1e-3)
    w = 2 * np.pi * 9.0
    e = 2e-3 * np.exp(-12.0 * tw) + 4e-4 * np.exp(-0.05 * w * tw) * np.cos(w * tw + 0.4)
    e += 2e-6 * rng.standard_normal(tw.size)
    ours = vibration._fit_ringing(tw, e)

    def minpack(residual, u, n):
        return least_squares(residual, u, method="lm", xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=n).x

    monkeypatch.setattr(vibration, "_levenberg_marquardt", minpack)
    theirs = vibration._fit_ringing(tw, e)
    np.testing.assert_allclose(ours[:2], theirs[:2], rtol=1e-6)
    np.testing.assert_allclose(ours[0], 4e-4, rtol=0.02)
    np.testing.assert_allclose(ours[1], 9.0 * np.sqrt(1 - 0.05**2), rtol=0.005)


def test_a_residual_that_turns_nan_ends_the_fit_at_the_last_finite_point() -> None:
    """Beyond u = 2 the residual is NaN, and the start sits so close to it that the Jacobian's
    probe steps over: the loop stops there, never raises."""

    def residual(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - 3.0, np.sqrt(2.0 - u[0]) if u[0] <= 2.0 else np.nan])

    with np.errstate(invalid="ignore"):
        u = _levenberg_marquardt(residual, np.array([2.0 - 1e-9]), 50)
    assert u[0] == 2.0 - 1e-9


def test_a_parameter_the_residual_ignores_leaves_the_step_finite_and_quiet() -> None:
    """A zero singular value (a parameter the residual does not depend on: the ringing fit's slow
    rate when the slow part vanishes) gives no step along it and no 0/0 in the LM parameter's
    search: the step has the trust region's length, |p| = 6 / (4 + lambda) = 0.5 at lambda = 8."""
    import warnings

    from trajsim.metrics.vibration import _trust_region_step

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        step, lam = _trust_region_step(np.array([2.0, 0.0]), np.array([3.0, 0.0]), np.eye(2), 0.5)
        u = _levenberg_marquardt(lambda u: np.array([u[0] - 1.0, 2 * (u[0] - 1.0), 0.0 * u[1]]),
                                 np.array([50.0, 3.0]), 30)  # fmt: skip
    np.testing.assert_allclose(step, [-0.5, 0.0])
    np.testing.assert_allclose(lam, 8.0)
    np.testing.assert_allclose(u, [1.0, 3.0], atol=1e-9)
