"""`ringing` (amplitude and frequency of the oscillation after the reference ends, the slow
recovery removed) against the model it promises to read, and `settling_time_final` against an
exponential's crossing time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.metrics.vibration import RING_MIN_SAMPLES, ringing, settling_time, settling_time_final

DT = 1e-3
WINDOW = 0.5
T_WIN = np.arange(0.0, WINDOW + DT / 2, DT)  # 1 kHz over 0.5 s, the window starting at t = 0


def _read(e: np.ndarray, t: np.ndarray = T_WIN, end: float = 0.0) -> tuple[float, float | None]:
    """`ringing` of one joint whose error q_ref - q is `e` (the reference at rest at 0)."""
    got = ringing(t, np.zeros((t.size, 1)), -e[:, None], end)
    assert got is not None
    return got


@settings(max_examples=60, deadline=None)
@given(
    f=st.floats(5.0, 40.0),
    zeta=st.floats(0.0, 0.1),
    tau_periods=st.floats(3.0, 300.0),
    phi=st.floats(0.0, 2 * math.pi),
    A=st.floats(1e-5, 1e-1),
    b_over_a=st.floats(-10.0, 10.0),
    c_over_a=st.floats(-10.0, 10.0),
)
def test_ringing_reads_the_damped_oscillations_amplitude_and_frequency_over_a_slow_recovery(
    f: float, zeta: float, tau_periods: float, phi: float, A: float, b_over_a: float, c_over_a: float
) -> None:
    """e = A e^(-zeta w t) sin(w t + phi) + B e^(-t/tau) + C: A within 5 %, f within 1 %."""
    w, tau = 2 * math.pi * f, tau_periods / f
    slow = b_over_a * A * np.exp(-T_WIN / tau) + c_over_a * A
    e = A * np.exp(-zeta * w * T_WIN) * np.sin(w * T_WIN + phi) + slow
    amplitude, f_hz = _read(e)
    assert amplitude == pytest.approx(A, rel=0.05)
    assert f_hz is not None and f_hz == pytest.approx(f, rel=0.01)


@settings(max_examples=60, deadline=None)
@given(tau=st.floats(3.0 / 40.0, 100.0), B=st.floats(1e-5, 1e-1), sign=st.sampled_from([1.0, -1.0]),
       c_over_b=st.floats(-10.0, 10.0))  # fmt: skip
def test_a_slow_recovery_alone_is_no_ringing(tau: float, B: float, sign: float, c_over_b: float) -> None:
    """B e^(-t/tau) + C: under 5 % of B, and no frequency (nothing above the noise)."""
    amplitude, f_hz = _read(sign * B * np.exp(-T_WIN / tau) + c_over_b * B)
    assert amplitude < 0.05 * B
    assert f_hz is None


def test_noise_alone_has_no_frequency_and_ringing_stands_out_of_it() -> None:
    """White noise is not an oscillation; a ring 30x the noise is read through it."""
    noise = np.random.default_rng(7).normal(scale=1e-5, size=T_WIN.size)
    assert _read(noise)[1] is None
    w = 2 * math.pi * 12.0
    amplitude, f_hz = _read(3e-4 * np.exp(-0.03 * w * T_WIN) * np.cos(w * T_WIN) + noise)
    assert amplitude == pytest.approx(3e-4, rel=0.05) and f_hz == pytest.approx(12.0, rel=0.01)


def test_the_worst_joint_and_the_windows_edges() -> None:
    """Two joints: the larger ring is read; no motion at all reads 0 without a frequency; a log
    ending before the reference's end, or a window too short for an oscillation, reads None."""
    t = np.arange(0.0, 1.5 + DT / 2, DT)
    tw = np.clip(t - 1.0, 0.0, None)
    e = np.column_stack([2e-3 * np.sin(2 * np.pi * 8.0 * tw), 5e-3 * np.sin(2 * np.pi * 21.0 * tw)])
    amplitude, f_hz = ringing(t, np.zeros_like(e), -e, 1.0)
    assert amplitude == pytest.approx(5e-3, rel=1e-6) and f_hz == pytest.approx(21.0, rel=1e-6)
    assert ringing(t, np.zeros_like(e), np.zeros_like(e), 1.0) == (0.0, None)
    assert ringing(t[:900], np.zeros((900, 2)), -e[:900], 1.0) is None
    n = RING_MIN_SAMPLES - 1
    assert ringing(t[:1000 + n], np.zeros((1000 + n, 2)), -e[:1000 + n], 1.0) is None
    n = RING_MIN_SAMPLES  # "fewer than RING_MIN_SAMPLES" is None; exactly that many is measured
    assert ringing(t[:1000 + n], np.zeros((1000 + n, 2)), -e[:1000 + n], 1.0) is not None


def test_a_shift_of_time_or_angle_and_a_scale_of_the_error() -> None:
    """Ringing is of the error: a constant offset of both sides and of time changes nothing, and
    scaling the error scales the amplitude, not the frequency."""
    w = 2 * math.pi * 17.0
    e = 1e-3 * np.exp(-0.05 * w * T_WIN) * np.sin(w * T_WIN + 0.4) + 4e-3 * np.exp(-T_WIN / 0.4)
    a, f = _read(e)
    got = ringing(T_WIN + 3.0, np.full((T_WIN.size, 1), 0.7), 0.7 - e[:, None], 3.0)
    assert got is not None and got[0] == pytest.approx(a, rel=1e-6) and got[1] == pytest.approx(f, rel=1e-6)
    a10, f10 = _read(10.0 * e)
    assert a10 == pytest.approx(10.0 * a, rel=1e-6) and f10 == pytest.approx(f, rel=1e-6)


@pytest.mark.parametrize("window", [0.5, 1.0])
@pytest.mark.parametrize("f", [5.0, 10.0, 20.0])
def test_an_oscillation_damped_beyond_the_fits_range_is_slow_recovery(f: float, window: float) -> None:
    """Damped beyond 0.3 (at 0.35 a period takes e^(-2 pi 0.35) = 11 % of it) the oscillation is an
    arm's slow return to its goal, not ringing: (0, None), from 0.35 to 0.8 (the fit once held to
    0.3 read part of these as ringing, a 10 Hz mode at 0.6 as 24 Hz). The same oscillation damped
    at 0.2 is ringing, read at its damped frequency f sqrt(1 - zeta^2)."""
    w = 2 * math.pi * f
    t = np.arange(0.0, window + DT / 2, DT)

    def e(zeta: float) -> np.ndarray:
        return 1e-3 * np.exp(-zeta * w * t) * np.cos(w * math.sqrt(1 - zeta**2) * t)

    for zeta in (0.35, 0.4, 0.5, 0.6, 0.8):
        assert _read(e(zeta), t) == (0.0, None), zeta
    amplitude, f_hz = _read(e(0.2), t)
    assert amplitude == pytest.approx(1e-3, rel=0.05) and f_hz == pytest.approx(f * math.sqrt(0.96), rel=0.01)


@pytest.mark.parametrize(("A", "lam", "tol", "offset"), [(1e-2, 5.0, 1e-3, 0.0), (-3e-3, 20.0, 1e-4, 0.05)])
def test_settling_time_final_of_an_exponential_approach(A: float, lam: float, tol: float, offset: float
                                                        ) -> None:  # fmt: skip
    """q = goal + offset + A e^(-lam t) after the end: |A| e^(-lam t) = tol at ln(|A|/tol)/lam, to one
    sample, whatever the steady offset (to the goal, `settling_time`, that offset never settles)."""
    end, settle = 0.8, 3.0
    t = np.arange(0.0, end + settle + DT / 2, DT)
    q_ref = np.column_stack([np.minimum(t / end, 1.0), np.zeros(t.size)])
    q = q_ref.copy()
    q[t >= end, 0] += offset + A * np.exp(-lam * (t[t >= end] - end))
    q[t >= end, 1] += 0.4 * tol * np.sin(9.0 * t[t >= end])  # within the band throughout
    # The final value is the last sample's: A e^(-lam settle) off the asymptote, far inside the band.
    expected = math.log(abs(A) / tol) / lam
    got = settling_time_final(t, q, end, tol)
    assert got is not None and expected - DT <= got <= expected + DT
    if offset > tol:
        assert settling_time(t, q_ref, q, end, tol) is None


def test_settling_time_final_zero_never_and_too_short() -> None:
    end, tol = 1.0, 1e-3
    t = np.arange(0.0, 1.5 + DT / 2, DT)
    still = np.zeros((t.size, 2))
    assert settling_time_final(t, still + 0.3, end, tol) == 0.0
    # Creeping at v = 4 tol/s: within tol of the last sample from tol/v = 0.25 s before the end on
    # (the last sample stands for the final value: the limit the docstring states).
    creeping = np.column_stack([np.zeros(t.size), 4.0 * tol * t])
    assert settling_time_final(t, creeping, end, tol) == pytest.approx(0.25, abs=DT + 1e-12)
    moving = np.column_stack([np.zeros(t.size), 2.0 * tol / DT * t])  # moves 2 tol a step: no final value
    assert settling_time_final(t, moving, end, tol) is None
    assert settling_time_final(t[:900], still[:900], end, tol) is None
    with pytest.raises(ValueError, match="tolerance_rad"):
        settling_time_final(t, still, end, 0.0)
