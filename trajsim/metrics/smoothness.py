r"""Jerk metrics of joint motion: peak jerk, integrated squared jerk, log dimensionless jerk.

Pure functions of sampled arrays; `trajsim.metrics.compute` re-exports them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from trajsim.metrics._arrays import finite, same_shape, times

_DJ_FLOOR = 1e-10


def isj(t: Any, qddd: Any) -> float:
    r"""Integrated squared jerk :math:`\int \|\dddot q\|^2 dt` (rad^2/s^5), trapezoid rule.

    The trapezoid rule rather than Simpson's: jerk is often only piecewise
    continuous (double-S, splines), where Simpson's higher order gains nothing,
    and the trapezoid takes uneven spacing. Dirac jerks (acceleration steps,
    e.g. LSPB blends) are absent from sampled exact derivatives: pass
    `with_steps` to count them.
    """
    qddd = finite("qddd", qddd, 2)
    t = times(t, qddd.shape[0])
    return float(np.trapezoid(np.sum(qddd**2, axis=1), t)) if t.size > 1 else 0.0


def with_steps(
    t: Any, qdd: Any, qddd: Any, step_times: Any, velocity_steps: Any, acceleration_steps: Any
) -> tuple[np.ndarray, np.ndarray]:
    r"""Reference acceleration and jerk (T, dof) as a controller sampling at `t` meets them.

    Exact derivatives miss impulses: a velocity step :math:`\Delta v` (a
    linear interpolation's knot) is an acceleration of :math:`\Delta v/\Delta t`
    over one interval, hence a jerk of :math:`+\Delta v/\Delta t^2` then
    :math:`-\Delta v/\Delta t^2`; an acceleration step :math:`\Delta a` (an LSPB
    blend, a cubic's start from rest) is a jerk of :math:`\Delta a/\Delta t`.
    Each exact step (`PiecewisePolynomial.steps`) is placed at its nearest
    sample and divided by that sample's spacing, so the values depend on the
    rate, as the controller's demand does. Steps below 1e-9 of their scale are
    rounding of a continuous derivative and are left out. An array no step changes is returned
    as given (not copied: a long reference's (T, dof) arrays are kept once).
    """
    qdd = finite("qdd", qdd, 2)
    qddd = finite("qddd", qddd, 2)
    t = times(t, qddd.shape[0])
    if t.size < 2:
        return qdd, qddd
    st = np.atleast_1d(np.asarray(step_times, dtype=float))
    spacing = sample_spacing(t)
    own_qdd = own_qddd = False
    for order, jumps in ((1, velocity_steps), (2, acceleration_steps)):
        dv = np.asarray(jumps, dtype=float).reshape(st.size, qddd.shape[1])
        keep = np.max(np.abs(dv), axis=1) > 1e-9 * max(1.0, float(np.max(np.abs(dv), initial=0.0)))
        if not keep.any():
            continue
        if order == 1 and not own_qdd:
            qdd, own_qdd = qdd.copy(), True
        if not own_qddd:
            qddd, own_qddd = qddd.copy(), True
        k = np.clip(np.searchsorted(t, st[keep]), 0, t.size - 1)
        k = np.where((k > 0) & (np.abs(t[k - 1] - st[keep]) < np.abs(t[k] - st[keep])), k - 1, k)
        dt = spacing[k, None]
        if order == 1:
            np.add.at(qdd, k, dv[keep] / dt)
            np.add.at(qddd, k, dv[keep] / dt**2)
            nxt = k + 1 < t.size
            np.add.at(qddd, k[nxt] + 1, -dv[keep][nxt] / dt[nxt] ** 2)
        else:
            np.add.at(qddd, k, dv[keep] / dt)
    return qdd, qddd


def sample_spacing(t: np.ndarray) -> np.ndarray:
    """The time each sample stands for (s): half the spacing to each neighbour, one at the ends."""
    dt = np.diff(t)
    return 0.5 * (np.concatenate([dt[:1], dt]) + np.concatenate([dt, dt[-1:]]))


def _speed_curvature(t: np.ndarray, qd: np.ndarray, qdd: np.ndarray, qddd: np.ndarray) -> np.ndarray:
    r""":math:`\ddot v` of the speed :math:`v = \|\dot q\|` from exact derivatives.

    With :math:`u = \dot q / v`: :math:`\dot v = u\cdot\ddot q` and
    :math:`\ddot v = (\|\ddot q\|^2 + \dot q\cdot\dddot q - \dot v^2)/v
    = \|\ddot q_\perp\|^2 / v + u\cdot\dddot q` with
    :math:`\ddot q_\perp = \ddot q - \dot v\,u`; the perpendicular vector is
    formed before squaring so nothing cancels catastrophically near rest. At
    rest samples (v <= 1e-9 v_peak) the quotient is 0/0: there the value is
    interpolated from the nearest moving samples (for a rest-to-rest motion
    :math:`\ddot v` is continuous there, e.g. :math:`\|\dddot q\|` for a quintic).
    """
    v = np.linalg.norm(qd, axis=1)
    moving = v > 1e-9 * v.max()
    u = qd[moving] / v[moving, None]
    vd = np.sum(u * qdd[moving], axis=1)
    perp = qdd[moving] - vd[:, None] * u
    vdd = np.sum(perp**2, axis=1) / v[moving] + np.sum(u * qddd[moving], axis=1)
    return np.interp(t, t[moving], vdd)


def ldlj(
    t: Any, qd: Any, qdd: Any = None, qddd: Any = None, *, rest_ends: tuple[bool, bool] = (False, False)
) -> float | None:
    r"""Log dimensionless jerk of the speed :math:`v = \|\dot q\|` over the samples' span T.

    .. math:: \mathrm{DJ} = -\frac{T^3}{v_{peak}^2}\int_{t_0}^{t_0+T} \ddot v^2\,dt,
              \qquad \mathrm{LDLJ} = -\ln|\mathrm{DJ}|

    (Hogan & Sternad 2009; Balasubramanian et al. 2015), integral by the
    trapezoid rule. It is negative, closer to 0 is smoother, and it is the same
    for a profile scaled in amplitude or duration. A rest-to-rest quintic reads
    -ln 204.8.

    :math:`\ddot v` is exact (`_speed_curvature`) when `qdd` and `qddd` are
    given; otherwise it is `np.gradient` applied twice to v, which also sees
    acceleration steps (Dirac jerks, e.g. LSPB blends) as spikes at the sample
    scale, so for such motions the value depends on the sample rate.

    Args:
        t: sample times (T,), s.
        qd, qdd, qddd: velocity, acceleration, jerk, each (T, dof); give both
            `qdd` and `qddd` or neither.
        rest_ends: finite differences only: take the speed as 0 one sample
            spacing before the first (`rest_ends[0]`) and after the last
            sample (`rest_ends[1]`), where the arm is known to rest around the
            motion, so that speed and acceleration steps at those ends count.

    Returns:
        The LDLJ, or None where it is undefined: no motion (v_peak = 0), fewer
        than 3 samples, or a speed without curvature (DJ <= 1e-10, rounding of
        a constant speed, whose true DJ, with speed steps at the ends, is infinite).
    """
    qd = finite("qd", qd, 2)
    t = times(t, qd.shape[0])
    if (qdd is None) != (qddd is None):
        raise ValueError("give both `qdd` and `qddd` for the exact speed curvature, or neither")
    before, after = (bool(r) for r in rest_ends)
    if qdd is not None and (before or after):
        raise ValueError(f"`rest_ends={rest_ends}` needs finite differences: do not pass `qdd`, `qddd`")
    v = np.linalg.norm(qd, axis=1)
    v_peak = float(v.max())
    if t.size < 3 or v_peak == 0.0:
        return None
    duration = float(t[-1] - t[0])
    if qdd is not None:
        qdd, qddd = finite("qdd", qdd, 2), finite("qddd", qddd, 2)
        same_shape("qd", qd, "qdd", qdd)
        same_shape("qd", qd, "qddd", qddd)
        tt, vdd = t, _speed_curvature(t, qd, qdd, qddd)
    else:
        tt = t
        if before:
            tt, v = np.concatenate([[2.0 * t[0] - t[1]], tt]), np.concatenate([[0.0], v])
        if after:
            tt, v = np.concatenate([tt, [2.0 * t[-1] - t[-2]]]), np.concatenate([v, [0.0]])
        vdd = np.gradient(np.gradient(v, tt, edge_order=2), tt, edge_order=2)
    dj = duration**3 / v_peak**2 * float(np.trapezoid(vdd**2, tt))
    # A constant speed gives DJ of rounding size (~eps^2 (T/dt)^4, far below any
    # real motion's DJ): that is "no curvature", not an extremely smooth motion.
    return -math.log(dj) if math.isfinite(dj) and dj > _DJ_FLOOR else None


def peak_jerk(qddd: Any) -> float:
    """Peak |jerk| over samples and joints (rad/s^3)."""
    return float(np.max(np.abs(finite("qddd", qddd, 2))))


def sim_jerk(t: Any, qdd: Any) -> np.ndarray:
    """Simulated jerk (T, dof) in rad/s^3: the one-step difference of the logged acceleration.

    The log holds MuJoCo's `qacc` per step, not jerk, so jerk is
    `(qdd[k] - qdd[k-1]) / (t[k] - t[k-1])`; the first sample, with nothing
    before it, takes the second's value. One step, not `np.gradient`'s central difference, because that is
    how the reference's jerk counts a step (`with_steps`: an acceleration step
    Δa is Δa/Δt at one sample): the central difference would read the same step
    as Δa/(2Δt) over two samples, so a simulation that follows its reference
    exactly would show half its jerk. It is noisy by nature and depends on the
    time step (a torque step of the controller is a qacc step). A single sample
    gives zeros.
    """
    qdd = finite("qdd", qdd, 2)
    t = times(t, qdd.shape[0])
    if t.size < 2:
        return np.zeros_like(qdd)
    jerk = np.empty_like(qdd)
    jerk[1:] = np.diff(qdd, axis=0) / np.diff(t)[:, None]
    jerk[0] = jerk[1]
    return jerk


def _speed_profile(name: str, speed: Any, fs_hz: float) -> np.ndarray:
    speed = finite(name, speed, 1)
    if not (math.isfinite(fs_hz) and fs_hz > 0.0):
        raise ValueError(f"`fs_hz` must be finite and > 0, got {fs_hz}")
    return speed


def sparc(
    speed: Any, fs_hz: float, *, padlevel: int = 4, fc_hz: float = 10.0, amp_th: float = 0.05
) -> float | None:
    r"""Spectral arc length (SPARC) of a speed profile sampled at `fs_hz` (dimensionless, < 0).

    Balasubramanian, Melendez-Calderon, Roby-Brami, Burdet, "On the analysis of movement
    smoothness", J. NeuroEng. Rehabil. 12:112 (2015), as their reference code computes it
    (siva82kb/smoothness): the magnitude spectrum :math:`\hat V(f) = |\mathcal F v|(f) /
    |\mathcal F v|(0)` of the speed zero-padded to :math:`2^{\lceil \log_2 N\rceil + padlevel}`
    points, kept on :math:`[0, f_c]` and then on the span from the first to the last
    frequency where :math:`\hat V \ge` `amp_th`, :math:`[f_a, f_b]`; SPARC is minus its arc
    length with frequency normalised by that span:

    .. math:: \mathrm{SPARC} = -\sum_i \sqrt{\Big(\frac{\Delta f_i}{f_b - f_a}\Big)^2
              + \big(\Delta \hat V_i\big)^2}

    Closer to 0 is smoother (a single bell-shaped speed reads about -1.4, every extra
    oscillation in the speed adds arc length); it does not change when the speed is
    scaled in amplitude, nor (apart from the frequency grid) in duration, nor with rest
    appended. The default `fc_hz` = 10 and `amp_th` = 0.05 are the paper's (for human
    reaching): the measure sees the speed's spectrum below 10 Hz only, so a joint
    resonance above it is `residual_vibration`'s to find, not SPARC's. One-sided FFT
    (`np.fft.rfft`): a real speed's spectrum is symmetric, so it holds the same values.

    Returns:
        SPARC, or None where undefined: no motion (zero speed), fewer than 2 samples,
        or no more than one spectral line above `amp_th` below `fc_hz`.
    """
    speed = _speed_profile("speed", speed, fs_hz)
    if speed.size < 2 or not np.any(speed):
        return None
    nfft = 2 ** (math.ceil(math.log2(speed.size)) + int(padlevel))
    keep = min(nfft // 2 + 1, math.floor(fc_hz * nfft / fs_hz) + 1)  # the lines f <= fc_hz
    low, peak = _padded_spectrum(speed, nfft, keep)
    f = np.arange(keep) * (fs_hz / nfft)
    mag = low / peak
    above = np.flatnonzero(mag >= amp_th)
    if above.size < 2:
        return None
    f, mag = f[above[0] : above[-1] + 1], mag[above[0] : above[-1] + 1]
    return -float(np.sum(np.hypot(np.diff(f) / (f[-1] - f[0]), np.diff(mag))))


def _padded_spectrum(x: np.ndarray, nfft: int, keep: int) -> tuple[np.ndarray, float]:
    r"""(|X(k)| for k < keep, max over k of |X(k)|) of the `nfft`-point DFT of `x` zero-padded,
    without the `nfft`-point transform: SPARC pads 16x, and that transform (its padded input,
    output and magnitudes) was the largest transient of a run, ~290 B per sample.

    With `nfft` = L P, P = :math:`2^{\lceil \log_2 N \rceil}` >= N and line k = L m + r:
    :math:`X(Lm + r) = \sum_n x_n e^{-2\pi i r n/nfft} e^{-2\pi i m n/P}`, the P-point DFT of
    `x` turned by r/nfft cycles per sample. So the L residues r are transformed one at a time
    (P points each), keeping only the lines below `keep` and the running peak: equal to the
    padded transform up to rounding (relative 1e-15), in ~1/L of its memory.
    """
    n = x.size
    p = 2 ** math.ceil(math.log2(n))
    if nfft <= p:  # no padding beyond the power of two (or truncation): one transform is small
        spectrum = np.abs(np.fft.rfft(x, nfft))
        return spectrum[:keep], float(spectrum.max())
    lines = nfft // p
    low = np.empty(keep)
    peak = 0.0
    turn = np.arange(n) * (-2.0 * np.pi / nfft)
    for r in range(lines):
        part = np.abs(np.fft.fft(x * np.exp(1j * r * turn), p))
        peak = max(peak, float(part.max()))
        mine = low[r::lines]  # lines r, r + L, ... below `keep`
        mine[:] = part[: mine.size]
    return low, peak


def ldlj_speed_profile(speed: Any, fs_hz: float) -> float | None:
    r"""LDLJ of a speed profile in the convention of Balasubramanian et al.'s reference code.

    .. math:: \mathrm{DJ} = -\frac{(N/f_s)^3}{v_{peak}^2}\sum_{k=1}^{N-2}
              \Big(\frac{v_{k+1} - 2v_k + v_{k-1}}{\Delta t^2}\Big)^2 \Delta t,
              \qquad \mathrm{LDLJ} = -\ln|\mathrm{DJ}|

    (siva82kb/smoothness `log_dimensionless_jerk`): duration N/fs (N samples, each one
    interval long), second differences, a rectangle sum. trajsim's own `ldlj` (hence
    `ldlj_ref`) takes the sampled span (N-1)/fs, `np.gradient` twice and the trapezoid
    rule: for the reference code's example (a Gaussian speed, 200 samples at 100 Hz) it
    reads 0.016 higher, 3 ln(N/(N-1)) = 0.015 of it from the duration. Given for values
    that compare with published ones; None for no motion or fewer than 3 samples.
    """
    speed = _speed_profile("speed", speed, fs_hz)
    peak = float(np.max(np.abs(speed)))
    if speed.size < 3 or peak == 0.0:
        return None
    dt = 1.0 / fs_hz
    jerk = np.diff(speed, 2) / dt**2
    dj = (speed.size * dt) ** 3 / peak**2 * float(np.sum(jerk**2)) * dt
    return -math.log(dj) if math.isfinite(dj) and dj > 0.0 else None


def path_speed(t: Any, position: Any) -> np.ndarray:
    """Speed (T,) of a sampled path (T, 3) in m/s: the norm of `np.gradient` (second order)."""
    position = finite("position", position, 2)
    t = times(t, position.shape[0])
    if t.size < 2:
        return np.zeros(t.size)
    return np.linalg.norm(np.gradient(position, t, axis=0, edge_order=2 if t.size > 2 else 1), axis=1)


def sample_rate(t: Any) -> float:
    """Samples per second of uniformly sampled times (Hz): (N - 1) / span."""
    t = times(t)
    if t.size < 2:
        raise ValueError("`t` needs 2 samples for a sample rate")
    return (t.size - 1) / float(t[-1] - t[0])
