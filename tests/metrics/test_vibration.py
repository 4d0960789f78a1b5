"""Settle-window and effort metrics against closed forms: a damped sinusoid's extrema, an
exponential's crossing time, integrals of known power, and invariance properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.metrics.effort import energy, peak_torque, peak_torque_rate
from trajsim.metrics.vibration import (
    approach_direction,
    deflection_max,
    overshoot,
    residual_vibration,
    settle_start,
    settling_time,
)

DT = 1e-3


def ringing(A: float, sigma: float, omega_d: float, tau: np.ndarray) -> np.ndarray:
    """A e^(-sigma tau) sin(omega_d tau) for tau >= 0, 0 before."""
    return np.where(tau >= 0.0, A * np.exp(-sigma * np.clip(tau, 0, None)) * np.sin(omega_d * tau), 0.0)


def first_extrema(A: float, sigma: float, omega_d: float) -> tuple[float, float]:
    """(first maximum, first minimum) of `ringing`, from its derivative's zeros:
    omega_d cos(omega_d tau) = sigma sin(omega_d tau), i.e. omega_d tau = atan(omega_d / sigma) + k pi."""
    phi = math.atan2(omega_d, sigma)
    t1 = phi / omega_d
    peak = A * math.exp(-sigma * t1) * math.sin(phi)
    return peak, -peak * math.exp(-sigma * math.pi / omega_d)


def _move(end_s: float = 1.0, settle_s: float = 0.6, dof: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Times and a reference that moves (a cosine ramp, joint j by j + 1 rad) until `end_s`, then rests."""
    t = np.arange(0.0, end_s + settle_s + DT / 2, DT)
    s = np.where(t < end_s, 0.5 - 0.5 * np.cos(np.pi * np.clip(t / end_s, 0, 1)), 1.0)
    return t, np.outer(s, np.arange(1.0, dof + 1.0))


@pytest.mark.parametrize(("A", "zeta", "f_hz"), [(2e-3, 0.02, 10.0), (5e-4, 0.1, 7.0), (1e-2, 0.3, 23.0)])
def test_residual_vibration_is_the_damped_sinusoids_peak_to_peak(A: float, zeta: float, f_hz: float) -> None:
    end = 1.0
    t, q_ref = _move(end)
    omega = 2 * np.pi * f_hz
    sigma, omega_d = zeta * omega, omega * math.sqrt(1 - zeta**2)
    q = q_ref.copy()
    q[:, 1] -= ringing(A, sigma, omega_d, t - end)  # error e = q_ref - q rings on joint 1
    q[:, 0] -= ringing(0.3 * A, sigma, omega_d, t - end)  # a smaller ring on joint 0: not the worst
    q[t < end, 0] += 0.5  # a large error during the motion: outside the window, not counted
    hi, lo = first_extrema(A, sigma, omega_d)
    # Sampling at 1 kHz misses a peak by at most (omega dt)^2 / 8 of it.
    assert residual_vibration(t, q_ref, q, end) == pytest.approx(hi - lo, rel=(omega * DT) ** 2 / 4)


def test_undamped_ringing_reads_twice_its_amplitude_and_an_offset_reads_zero() -> None:
    t, q_ref = _move(1.0, settle_s=0.5)
    R = 1e-3
    q = q_ref - R * np.sin(2 * np.pi * 10.0 * (t - 1.0))[:, None] * (t >= 1.0)[:, None]
    assert residual_vibration(t, q_ref, q, 1.0) == pytest.approx(2 * R, rel=1e-9)  # 5 full periods
    assert residual_vibration(t, q_ref, q_ref + 0.02, 1.0) == pytest.approx(0.0, abs=1e-15)
    assert residual_vibration(t[:500], q_ref[:500], q[:500], 1.0) is None  # log ends before the end


@pytest.mark.parametrize(("A", "lam", "tol"), [(1e-2, 5.0, 1e-3), (3e-3, 20.0, 1e-4), (-5e-3, 8.0, 1e-3)])
def test_settling_time_of_an_exponential_decay(A: float, lam: float, tol: float) -> None:
    end = 0.8
    t, q_ref = _move(end, settle_s=1.5)
    q = q_ref.copy()
    q[:, 0] -= np.where(t >= end, A * np.exp(-lam * (t - end)), 0.0)
    q[:, 1] -= np.where(t >= end, 0.5 * tol * np.exp(-lam * (t - end)), 0.0)  # always within
    expected = math.log(abs(A) / tol) / lam  # |A| e^(-lam t) = tol
    got = settling_time(t, q_ref, q, end, tol)
    assert expected <= got + 1e-12 <= expected + DT + 1e-12  # the first sample inside the band


def test_settling_time_zero_never_and_too_short() -> None:
    end, tol = 1.0, 1e-3
    t, q_ref = _move(end)
    assert settling_time(t, q_ref, q_ref + 0.5 * tol, end, tol) == 0.0
    assert settling_time(t, q_ref, q_ref + 2.0 * tol, end, tol) is None  # a steady error beyond the band
    q = q_ref.copy()
    q[-1, 1] += 2 * tol  # outside again at the very end: it has not settled within the log
    assert settling_time(t, q_ref, q, end, tol) is None
    assert settling_time(t[:900], q_ref[:900], q_ref[:900], end, tol) is None
    with pytest.raises(ValueError, match="tolerance_rad"):
        settling_time(t, q_ref, q_ref, end, 0.0)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_overshoot_is_the_first_lobe_past_the_goal_in_the_direction_of_motion(direction: float) -> None:
    end, A, sigma, omega_d = 1.0, 4e-3, 6.0, 2 * np.pi * 8.0
    t, q_ref = _move(end)
    q_ref = direction * q_ref
    q = q_ref.copy()
    q[:, 0] += direction * ringing(A, sigma, omega_d, t - end)  # goes past the goal first
    q[:, 1] -= direction * ringing(0.5 * A, sigma, omega_d, t - end)  # falls short first, then past
    hi, lo = first_extrema(A, sigma, omega_d)
    np.testing.assert_array_equal(approach_direction(np.gradient(q_ref, t, axis=0)), [direction, direction])
    qd_ref = np.gradient(q_ref, t, axis=0)
    got = overshoot(t, q_ref, qd_ref, q, end)
    assert got == pytest.approx(max(hi, -0.5 * lo), rel=(omega_d * DT) ** 2 / 4)


def test_overshoot_of_a_via_point_beyond_the_goal_and_of_no_motion() -> None:
    """0 -> 1.5 -> 1: the arm arrives from above, so dipping below 1 after the end is overshoot
    and having been at 1.5 (during the motion) is not."""
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    q_ref = np.where(t < 0.5, 3.0 * t, np.where(t < 1.5, 1.5 - 0.5 * (t - 0.5), 1.0))[:, None]
    qd_ref = np.gradient(q_ref, t, axis=0)
    assert approach_direction(qd_ref)[0] == -1.0
    q = q_ref - 2e-3 * (t > 1.7)[:, None]
    assert overshoot(t, q_ref, qd_ref, q, 1.5) == pytest.approx(2e-3)
    assert overshoot(t, q_ref, qd_ref, q + 4e-3, 1.5) == 0.0  # above the goal: short of it
    z = np.zeros_like(q_ref)
    assert overshoot(t, z, z, z, 1.5) is None


def test_settle_start_takes_the_sample_at_the_end_despite_rounding() -> None:
    t = np.arange(2501) * 1e-3  # k * dt, as the simulation logs it
    assert settle_start(t, 2.0) == 2000
    assert settle_start(t, 2.0005) == 2001
    assert settle_start(t, 9.0) == t.size


def test_deflection_is_the_largest_motor_link_difference() -> None:
    t = np.arange(0.0, 1.0, DT)
    q = np.column_stack([np.sin(t), np.cos(t)])
    assert deflection_max(q, None) == 0.0  # a rigid arm
    q_motor = q + np.column_stack([1e-4 * np.sin(20 * t), -3e-4 * np.sin(7 * t) ** 2])
    assert deflection_max(q, q_motor) == pytest.approx(3e-4 * np.max(np.sin(7 * t) ** 2))
    with pytest.raises(ValueError, match="same shape"):
        deflection_max(q, q_motor[:, :1])


def test_energy_of_known_power() -> None:
    # tau = c constant, qd = sin(omega t) over 3 periods: integral |c sin| = 3 * 4 c / omega.
    omega, c = 2 * np.pi * 2.0, 5.0
    t = np.linspace(0.0, 3 * 2 * np.pi / omega, 30001)
    qd = np.sin(omega * t)[:, None]
    assert energy(t, np.full_like(qd, c), qd) == pytest.approx(12 * c / omega, rel=1e-6)
    # Two joints whose powers cancel at every instant: one brakes what the other drives.
    tau2 = np.column_stack([np.full(t.size, c), np.full(t.size, -c)])
    assert energy(t, tau2, np.column_stack([qd[:, 0], qd[:, 0]])) == pytest.approx(0.0, abs=1e-12)
    # Constant power P over T: P T.
    assert energy(t, np.full((t.size, 1), 2.0), np.full((t.size, 1), 3.0)) == pytest.approx(6.0 * t[-1])


def test_peak_torque_and_its_rate() -> None:
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    a, omega = 7.0, 2 * np.pi * 3.0
    tau = np.column_stack([a * np.sin(omega * t), 0.5 * a * np.cos(omega * t)])
    assert peak_torque(tau) == pytest.approx(a, rel=1e-6)
    assert peak_torque_rate(t, tau) == pytest.approx(a * omega, rel=(omega * DT) ** 2)
    step = np.where(t >= 0.5, 2.0, 0.0)[:, None]
    assert peak_torque_rate(t, step) == pytest.approx(2.0 / DT)  # a controller's step: one interval
    assert peak_torque(-step) == 2.0
    assert peak_torque_rate(t[:1], step[:1]) == 0.0


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(
    shift=finite,
    t0=st.floats(0.0, 100.0),
    scale=st.floats(1e-3, 1e3),
    seed=st.integers(0, 2**16),
)
def test_settle_metrics_are_invariant_to_shifts_and_scale_with_the_error(
    shift: float, t0: float, scale: float, seed: int
) -> None:
    end = 1.0
    t, q_ref = _move(end, settle_s=0.3, dof=3)
    e = np.random.default_rng(seed).normal(scale=1e-3, size=q_ref.shape)
    q = q_ref - e
    qd_ref = np.gradient(q_ref, t, axis=0)
    rv = residual_vibration(t, q_ref, q, end)
    # An exact follow: no vibration, settled at once, no overshoot.
    assert residual_vibration(t, q_ref, q_ref, end) == 0.0
    assert settling_time(t, q_ref, q_ref, end, 1e-9) == 0.0
    assert overshoot(t, q_ref, qd_ref, q_ref, end) == 0.0
    # A constant shift of every angle, and of time, changes nothing.
    shifted = (t + t0, q_ref + shift, q + shift, end + t0)
    assert residual_vibration(*shifted) == pytest.approx(rv, rel=1e-6, abs=1e-9 * (1 + abs(shift)))
    ts = settling_time(t, q_ref, q, end, 2e-3)
    ts_shifted = settling_time(t + t0, q_ref + shift, q + shift, end + t0, 2e-3)
    assert ts_shifted == ts or ts_shifted == pytest.approx(ts, abs=1e-9)
    # The error scaled by k: vibration and overshoot scale by k, settling with the band scaled alike.
    assert residual_vibration(t, q_ref, q_ref - scale * e, end) == pytest.approx(scale * rv, rel=1e-9)
    os = overshoot(t, q_ref, qd_ref, q, end)
    assert overshoot(t, q_ref, qd_ref, q_ref - scale * e, end) == pytest.approx(scale * os, rel=1e-9)
    scaled_ts = settling_time(t, q_ref, q_ref - scale * e, end, 2e-3 * scale)
    assert scaled_ts == ts or scaled_ts == pytest.approx(ts, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(k=st.floats(-1e2, 1e2).filter(lambda x: abs(x) > 1e-6), seed=st.integers(0, 2**16))
def test_energy_scales_with_torque_and_is_zero_at_rest(k: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.arange(200) * DT
    tau, qd = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    assert energy(t, k * tau, qd) == pytest.approx(abs(k) * energy(t, tau, qd), rel=1e-9)
    assert energy(t, tau, np.zeros_like(qd)) == 0.0  # holding still does no work
    assert energy(t, tau, qd) >= abs(np.trapezoid(np.sum(tau * qd, axis=1), t)) - 1e-12  # |∫P| <= ∫|P|


@settings(max_examples=30, deadline=None)
@given(exponent=st.floats(-4.0, 3.0), sign=st.sampled_from([1.0, -1.0]))
def test_overshoot_and_approach_direction_do_not_depend_on_the_moves_size(exponent: float, sign: float
                                                                          ) -> None:  # fmt: skip
    """The via-point move 0 -> 1.5 -> 1 scaled by c (a 1e-4 rad nudge or a 1e3 rad sweep, either
    way): it still arrives from the via point's side (direction -sign c), and the arm going c d
    past the goal after the end is an overshoot of |c| d. The final approach is judged against
    the joint's own peak speed, so a move's size (its unit) cannot change the side it arrives from."""
    c, d = sign * 10.0**exponent, 2e-3
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    q_ref = np.where(t < 0.5, 3.0 * t, np.where(t < 1.5, 1.5 - 0.5 * (t - 0.5), 1.0))[:, None]
    qd_ref = np.gradient(q_ref, t, axis=0)
    q = q_ref - d * (t > 1.7)[:, None]
    assert approach_direction(c * qd_ref)[0] == -np.sign(c)
    assert overshoot(t, c * q_ref, c * qd_ref, c * q, 1.5) == pytest.approx(abs(c) * d, rel=1e-9)


def test_an_error_exactly_at_the_tolerance_is_within_the_band() -> None:
    """The band is closed, |e| <= tol (the docstring's definition): a steady error of exactly tol
    (2^-10 rad, exact in binary, so no rounding decides it) has settled from the reference's end on."""
    end, tol = 1.0, 2.0**-10
    t, q_ref = _move(end)
    assert settling_time(t, q_ref, q_ref - tol, end, tol) == 0.0
    assert settling_time(t, q_ref, q_ref + tol, end, tol) == 0.0
    assert settling_time(t, q_ref, q_ref + 2 * tol, end, tol) is None
