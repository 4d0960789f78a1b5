"""SPARC and the speed-profile LDLJ against the published values of Balasubramanian et al.'s
reference code (siva82kb/smoothness, python/smoothness.py, its docstring examples), trajsim's own
LDLJ convention against the same profile by quadrature, and SPARC's invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from trajsim.metrics.smoothness import ldlj, ldlj_speed_profile, path_speed, sample_rate, sparc

# The reference code's example: a Gaussian speed, t in [-1, 1) step 0.01, sampled at 100 Hz.
T_GAUSS = np.arange(-1.0, 1.0, 0.01)
V_GAUSS = np.exp(-5.0 * T_GAUSS**2)
PUBLISHED_SPARC = -1.41403  # spectral_arclength(move, fs=100.) with padlevel=4, fc=10, amp_th=0.05
PUBLISHED_LDLJ = -5.81636  # log_dimensionless_jerk(move, fs=100.)


def test_sparc_reproduces_the_reference_codes_published_value() -> None:
    assert sparc(V_GAUSS, 100.0, padlevel=4, fc_hz=10.0, amp_th=0.05) == pytest.approx(
        PUBLISHED_SPARC, abs=5e-6
    )
    assert sparc(V_GAUSS, 100.0) == pytest.approx(PUBLISHED_SPARC, abs=5e-6)  # those are the defaults


def test_ldlj_speed_profile_reproduces_the_reference_codes_published_value() -> None:
    assert ldlj_speed_profile(V_GAUSS, 100.0) == pytest.approx(PUBLISHED_LDLJ, abs=5e-6)


def _continuous_ldlj(t0: float, t1: float, duration: float) -> float:
    """-ln((duration^3 / v_peak^2) * int_{t0}^{t1} v''^2 dt) for v = exp(-5 t^2), v'' = (100 t^2 - 10) v."""
    integral = quad(lambda t: ((100 * t**2 - 10) * math.exp(-5 * t**2)) ** 2, t0, t1, epsabs=0, epsrel=1e-12)[
        0
    ]
    return -math.log(duration**3 * integral)  # v_peak = 1 at t = 0


def test_trajsims_ldlj_convention_and_how_far_it_is_from_the_reference_codes() -> None:
    """trajsim's `ldlj` takes the sampled span (N-1)/fs as the duration, where the reference code
    takes N/fs: 3 ln(N/(N-1)) = 0.0150 higher for N = 200. Its finite differences (np.gradient
    twice, trapezoid) add 0.0011, so on this profile trajsim reads 0.0162 above the published value."""
    n, span = T_GAUSS.size, T_GAUSS[-1] - T_GAUSS[0]
    ours = ldlj(T_GAUSS, V_GAUSS)
    duration_part = 3.0 * math.log(n / (n - 1))
    assert duration_part == pytest.approx(0.01504, abs=1e-5)
    assert ours - PUBLISHED_LDLJ == pytest.approx(duration_part, abs=2e-3)
    assert ours - PUBLISHED_LDLJ == pytest.approx(0.0162, abs=1e-4)
    # Against the continuous value of trajsim's definition (span, integral over the samples' span):
    exact = _continuous_ldlj(T_GAUSS[0], T_GAUSS[-1], span)
    assert ours == pytest.approx(exact, abs=2e-3)  # finite differences at 100 Hz
    vd, vdd = -10 * T_GAUSS * V_GAUSS, (100 * T_GAUSS**2 - 10) * V_GAUSS
    assert ldlj(T_GAUSS, V_GAUSS, vd, vdd) == pytest.approx(exact, abs=1e-4)  # exact v'', trapezoid only
    # ... and the reference code's, in its own duration convention, to its sampling error:
    assert ldlj_speed_profile(V_GAUSS, 100.0) == pytest.approx(
        _continuous_ldlj(-0.995, 0.985, n / 100.0), abs=2e-3
    )


def test_sparc_sees_submovements() -> None:
    """Two bells far enough apart to make two speed peaks (a corrected reach: separation 2d beyond
    2 sigma = 0.63 s) are less smooth than one; more so the further apart."""
    t = np.arange(-2.0, 2.0, 0.01)
    one = np.exp(-5 * t**2)
    apart = [np.exp(-5 * (t + d) ** 2) + np.exp(-5 * (t - d) ** 2) for d in (0.45, 0.7, 0.9)]
    values = [sparc(v, 100.0) for v in (one, *apart)]
    assert values == sorted(values, reverse=True)
    assert values[0] - values[-1] > 1.0


def test_sparc_of_no_motion_is_undefined() -> None:
    assert sparc(np.zeros(100), 100.0) is None
    assert sparc([1.0], 100.0) is None
    with pytest.raises(ValueError, match="fs_hz"):
        sparc(V_GAUSS, 0.0)


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(1e-4, 1e4), rest=st.integers(0, 300), stretch=st.sampled_from([1, 2, 3]))
def test_sparc_is_invariant_to_amplitude_and_nearly_to_rest_and_duration(
    scale: float, rest: int, stretch: int
) -> None:
    base = sparc(V_GAUSS, 100.0)
    assert sparc(scale * V_GAUSS, 100.0) == pytest.approx(base, rel=1e-9)
    # Rest before and after only refines the frequency grid (a larger FFT): within 1 %.
    padded = np.concatenate([np.zeros(rest), V_GAUSS, np.zeros(rest // 2)])
    assert sparc(padded, 100.0) == pytest.approx(base, rel=1e-2)
    # The same bell `stretch` times slower, at the same rate: the spectrum shrinks, its shape does not.
    t = np.arange(-stretch, stretch, 0.01)
    assert sparc(np.exp(-5 * (t / stretch) ** 2), 100.0) == pytest.approx(base, rel=1e-2)


def test_path_speed_and_sample_rate() -> None:
    t = np.arange(0.0, 1.0 + 1e-12, 1e-3)
    u = np.array([3.0, 0.0, 4.0]) / 5.0
    s = t**2  # along a straight line: speed 2 t
    pos = np.array([0.1, 0.2, 0.3]) + np.outer(s, u)
    np.testing.assert_allclose(path_speed(t, pos), 2 * t, atol=1e-9)  # second order: exact for a parabola
    assert sample_rate(t) == pytest.approx(1000.0)


def _sparc_by_one_padded_fft(speed, fs_hz, padlevel=4, fc_hz=10.0, amp_th=0.05):
    """SPARC as the reference code computes it: one `nfft`-point FFT of the zero-padded speed."""
    nfft = 2 ** (math.ceil(math.log2(speed.size)) + padlevel)
    spectrum = np.fft.rfft(speed, nfft)
    keep = min(spectrum.size, math.floor(fc_hz * nfft / fs_hz) + 1)
    f = np.arange(keep) * (fs_hz / nfft)
    mag = np.abs(spectrum[:keep]) / np.abs(spectrum).max()
    above = np.flatnonzero(mag >= amp_th)
    if above.size < 2:
        return None
    f, mag = f[above[0] : above[-1] + 1], mag[above[0] : above[-1] + 1]
    return -float(np.sum(np.hypot(np.diff(f) / (f[-1] - f[0]), np.diff(mag))))


_RNG = np.random.default_rng(7)
SIGNALS = {
    "gaussian": V_GAUSS,
    "two bumps": np.exp(-20 * (T_GAUSS - 0.3) ** 2) + np.exp(-20 * (T_GAUSS + 0.3) ** 2),
    "noise": _RNG.random(1000),
    "signed sine (peak not at 0 Hz)": np.sin(np.linspace(0.0, 20.0, 777)),
    "power-of-two length": np.exp(-5 * np.linspace(-1.0, 1.0, 1024) ** 2),
    "a 22.5 s run at 1 kHz": np.abs(np.sin(np.linspace(0.0, 3.0, 22501))) + 0.01 * _RNG.random(22501),
}


@pytest.mark.parametrize("name", SIGNALS)
@pytest.mark.parametrize("padlevel", [0, 1, 4, 5])
@pytest.mark.parametrize("fs_hz", [100.0, 1000.0])
def test_sparc_spectrum_by_residues_equals_the_one_padded_fft(name, padlevel, fs_hz) -> None:
    """`sparc` transforms the 2^padlevel residue classes of the padded spectrum one at a time (a
    fraction of the memory); its value is the one padded FFT's to rounding."""
    speed = SIGNALS[name]
    expected = _sparc_by_one_padded_fft(speed, fs_hz, padlevel)
    got = sparc(speed, fs_hz, padlevel=padlevel)
    assert (got is None) == (expected is None)
    if expected is not None:
        assert got == pytest.approx(expected, rel=1e-12)
