r"""What the arm does after its reference has stopped: residual vibration, settling, overshoot.

Pure functions of sampled arrays; `trajsim.metrics` re-exports them. All three look at the
*settle window*: the log's samples from the reference's end :math:`t_e` (its nominal
duration, the first sample at or after it) to the end of the log, i.e. the scenario's
`[sim] settle` seconds. Errors are of the link side (`SimLog.q`, where the arm is, elastic
deflection included): :math:`e_{kj} = q_{ref,kj} - q_{kj}` (rad) for sample k, joint j.
Also here: the elastic deflection between motor and link, the other quantity a compliant
arm adds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from trajsim.metrics._arrays import finite, same_shape, times

DEFAULT_SETTLE_TOLERANCE_RAD = 1e-3
"""`[sim] settle_tolerance` when absent (rad): about 0.06 degrees, 0.5 mm at 0.5 m of reach."""

_APPROACH_FRACTION = 0.01
"""A joint's final approach: its last reference sample faster than this fraction of its peak speed."""


def settle_start(t: Any, end_s: float) -> int:
    """Index of the first sample at or after `end_s` (len(t) when the log ends before it).

    Rounding in the log's times (k * dt) must not push the sample at the end out, so
    "at" allows 1e-9 of the time scale, as `compute_metrics` does for `duration_s`.
    """
    return _start(times(t), end_s)


def _start(t: np.ndarray, end_s: float) -> int:
    """`settle_start` of times already checked."""
    return int(np.searchsorted(t, end_s - 1e-9 * max(1.0, abs(end_s)), side="left"))


def _window(t: Any, q_ref: Any, q: Any, end_s: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(times, errors q_ref - q) of the settle window, or None when the log ends before `end_s`."""
    q_ref, q = finite("q_ref", q_ref, 2), finite("q", q, 2)
    same_shape("q_ref", q_ref, "q", q)
    t = times(t, q.shape[0])
    k0 = _start(t, end_s)
    if k0 >= t.size:
        return None
    return t[k0:], q_ref[k0:] - q[k0:]


def residual_vibration(t: Any, q_ref: Any, q: Any, end_s: float) -> float | None:
    r"""Peak-to-peak link-side tracking error in the settle window, worst joint (rad).

    .. math:: \max_j \Big(\max_{t_k \ge t_e} e_{kj} - \min_{t_k \ge t_e} e_{kj}\Big)

    Peak-to-peak, not amplitude: a constant offset (an unmodelled payload's steady error)
    reads 0, a ringing :math:`R \sin \omega t` reads 2R once the window holds a full period
    (the analytic residual amplitude R of a rest-to-rest move is half of it). A window
    shorter than the ringing's period under-reads it; the value depends on `[sim] settle`.
    None when the log ends before `end_s` (a run that diverged during the motion).
    """
    window = _window(t, q_ref, q, end_s)
    if window is None:
        return None
    err = window[1]
    return float(np.max(err.max(axis=0) - err.min(axis=0)))


def settling_time(t: Any, q_ref: Any, q: Any, end_s: float, tolerance_rad: float) -> float | None:
    r"""Time (s) from the reference's end until every joint's error stays within `tolerance_rad`.

    .. math:: t_s = \min\{t_k \ge t_e : |e_{ij}| \le \mathrm{tol}\ \forall j,\ \forall i \ge k\} - t_e

    0 when the arm is within tolerance from the reference's end on. None when it never
    settles within the log: its last sample is outside the band (still ringing, or a
    steady error larger than the tolerance), or the log ends before `end_s`. None means
    "longer than the settle window", not "unknown": lengthen `[sim] settle` to measure it.
    The resolution is one sample (the first sample of the final in-band stretch).
    """
    if not (np.isfinite(tolerance_rad) and tolerance_rad > 0.0):
        raise ValueError(f"`tolerance_rad` must be finite and > 0, got {tolerance_rad}")
    window = _window(t, q_ref, q, end_s)
    if window is None:
        return None
    tw, err = window
    outside = np.any(np.abs(err) > tolerance_rad, axis=1)
    if outside[-1]:
        return None
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    return float(max(tw[last + 1] - end_s, 0.0))


def approach_direction(qd_ref: Any) -> np.ndarray:
    """Per joint, the sign (+1, -1) of the reference's final approach to its goal; 0 if it never moves.

    The sign of the velocity at the joint's last sample faster than 1 % of its peak
    speed: for a two-point move it is the sign of goal - start, for a move through via
    points the side it arrives from (a via point beyond the goal is not an overshoot).
    """
    qd_ref = finite("qd_ref", qd_ref, 2)
    speed = np.abs(qd_ref)
    peak = speed.max(axis=0)
    # The last fast sample per joint: a max down the columns (argmax along axis 0 copies the array).
    last = np.where(speed > _APPROACH_FRACTION * peak, np.arange(qd_ref.shape[0])[:, None], 0).max(axis=0)
    sign = np.sign(qd_ref[last, np.arange(qd_ref.shape[1])])
    return np.where(peak > 0.0, sign, 0.0)


def overshoot(t: Any, q_ref: Any, qd_ref: Any, q: Any, end_s: float) -> float | None:
    r"""How far the arm goes past its final goal, in the direction of motion, worst joint (rad).

    .. math:: \max_j \max\Big(0,\ \max_{t_k \ge t_e} s_j\,(q_{kj} - g_j)\Big)

    with :math:`g = q_{ref}` at the log's last sample (where the reference ends up) and
    :math:`s_j` the joint's final approach direction (`approach_direction`). Over the
    settle window only: the arm's own overshoot once its reference has stopped; motion
    past the goal while the reference still moves is tracking error (`tracking_max_rad`).
    Joints whose reference never moves have no direction and are left out; None when
    none moves, or the log ends before `end_s`.
    """
    q_ref, qd_ref, q = finite("q_ref", q_ref, 2), finite("qd_ref", qd_ref, 2), finite("q", q, 2)
    same_shape("q_ref", q_ref, "qd_ref", qd_ref)
    same_shape("q_ref", q_ref, "q", q)
    t = times(t, q.shape[0])
    k0 = _start(t, end_s)
    s = approach_direction(qd_ref)
    if k0 >= t.size or not s.any():
        return None
    past = s * (q[k0:] - q_ref[-1])
    return float(max(0.0, np.max(past[:, s != 0.0])))


def deflection_max(q: Any, q_motor: Any | None) -> float:
    r"""Largest elastic deflection :math:`\max_{k,j} |q_{kj} - q_{motor,kj}|` (rad), link vs motor side.

    `q_motor` None is a rigid arm (motor and link are one): 0.
    """
    q = finite("q", q, 2)
    if q_motor is None:
        return 0.0
    q_motor = finite("q_motor", q_motor, 2)
    same_shape("q", q, "q_motor", q_motor)
    return float(np.max(np.abs(q - q_motor)))


def settling_time_final(t: Any, q: Any, end_s: float, tolerance_rad: float) -> float | None:
    r"""Time (s) from the reference's end until every joint stays within `tolerance_rad` of where
    it ends up, its value at the log's last sample (the link side, `SimLog.q`).

    .. math:: t_f = \min\{t_k \ge t_e : |q_{ij} - q_{Nj}| \le \mathrm{tol}\ \forall j, i \ge k\} - t_e

    Beside `settling_time` (about the goal, the reference): an arm with a steady error (a
    payload, a flexible joint's sag) never settles to its goal but does settle to its final
    value, and this says when. The null rules are `settling_time`'s: None when the log ends
    before `end_s`, or when the arm never settles within the log, here when only the last sample
    is in the band (the arm moved more than the tolerance in its last step: it has no final
    value yet). The last sample is the estimate of the final value, so a window that ends while
    the arm still creeps reads it as settled sooner than it is: lengthen `[sim] settle` to see.
    """
    if not (np.isfinite(tolerance_rad) and tolerance_rad > 0.0):
        raise ValueError(f"`tolerance_rad` must be finite and > 0, got {tolerance_rad}")
    q = finite("q", q, 2)
    t = times(t, q.shape[0])
    k0 = _start(t, end_s)
    if k0 >= t.size:
        return None
    outside = np.any(np.abs(q[k0:] - q[-1]) > tolerance_rad, axis=1)
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last == outside.size - 2:
        return None
    return float(max(t[k0 + last + 1] - end_s, 0.0))


RING_MIN_PERIODS = 2.0
"""The lowest ringing frequency looked for holds this many periods in the settle window."""
RING_SAMPLES_PER_PERIOD = 4.0
"""The highest: a period of at least this many samples (a quarter of the sample rate)."""
RING_MIN_SAMPLES = 16
"""A shorter settle window has no room for an oscillation: the ringing metrics are None."""
RING_NOISE_FACTOR = 3.0
"""An oscillation is "above the noise" when its amplitude exceeds this many times the RMS of
what the fit leaves, a millionth of the window's error span, and `RING_FLOOR_RAD`."""
RING_FLOOR_RAD = 1e-9
"""Amplitudes below a nanoradian (0.5 nm at 0.5 m) are rounding, not ringing."""
RING_MAX_ZETA = 0.3
"""The most damped oscillation that is ringing: a second swing is still seen (a period takes
e^(-2 pi 0.3) = 15 % of it); more damped is slow recovery."""
_ZETA_BOUNDS = (-0.1, 0.95)
"""Damping ratios the fit may take: from slowly growing (an unstable loop) to nearly critical, so
that a heavily damped mode is fitted as what it is and then judged (`RING_MAX_ZETA`); held to
0.3, the fit read part of a mode damped at 0.5 as ringing at 0.3, or a 10 Hz mode damped at 0.6
as 24 Hz ringing."""
_EXACT_FIT = 1e-9
"""An RMS residual (of the error scaled to a span of 1) below which a fit is exact."""
_ZETA_GRID = (0.0, 0.03, 0.1, 0.25, 0.5)
"""Damping ratios of the coarse grid the fit starts from."""
_MAX_NFEV = 25
"""Evaluations of the final fit (its Jacobians' 3 each not counted): from the grid's best point
it needs few."""
_FD_STEP = 1.5e-8
"""Forward-difference step, relative to a parameter's size (about the square root of the float
epsilon, MINPACK's default)."""
_TRUST_FACTOR = 100.0
"""The first trust region's radius over the scaled start's size (MINPACK's `factor`)."""
_LMPAR_ITERATIONS = 10
"""Newton steps of the LM parameter's search (MINPACK's lmpar takes at most 10)."""
_FTOL, _XTOL = 1e-12, 1e-10
"""The fit stops when a step lowers the squared residual by less than _FTOL of itself or moves
the parameters by less than _XTOL of their size."""
_EDGE = 1e-3
"""A fitted frequency this close (relative) to the band's lowest is taken as at it."""


def _oscillation(tw: np.ndarray, f_hz: float, zeta: float) -> np.ndarray:
    """Columns [e^{-zeta w t} cos wt, e^{-zeta w t} sin wt] (one complex exponential)."""
    omega = 2.0 * np.pi * f_hz
    z = np.exp(complex(-zeta * omega, omega) * tw)
    return np.column_stack([z.real, z.imag])


def _slow(tw: np.ndarray, rho: float) -> np.ndarray:
    """Columns [1, s, e^{-rho t}, s e^{-rho t}], s = t/T: the slow recovery's."""
    s = tw / (tw[-1] if tw[-1] > 0 else 1.0)
    decay = np.exp(-rho * tw)
    return np.column_stack([np.ones_like(tw), s, decay, s * decay])


def _ring_basis(tw: np.ndarray, f_hz: float, zeta: float, rho: float) -> np.ndarray:
    """The ringing model's six columns: the slow recovery's four, then the oscillation's two."""
    return np.hstack([_slow(tw, rho), _oscillation(tw, f_hz, zeta)])


def _solve(basis: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(coefficients of the last two columns, residual) of the least-squares fit of `y` on `basis`.

    By QR (numpy's, no pivoting): the residual is y minus its projection on the columns' span,
    and the last two coefficients (the oscillation's) come from the last 2x2 block of R alone,
    so near-collinear slow columns before them (e^{-rho t} ~ 1 for small rho) cannot spoil them.
    """
    q, r = np.linalg.qr(basis)
    qy = q.T @ y
    tail = r[-2:, -2:]
    coef = np.linalg.solve(tail, qy[-2:]) if abs(np.linalg.det(tail)) > 1e-300 else np.zeros(2)
    return coef, y - q @ qy


def _trust_region_step(
    s: np.ndarray, ut_r: np.ndarray, vt: np.ndarray, radius: float
) -> tuple[np.ndarray, float]:
    """(step, lambda): the Levenberg-Marquardt step -V diag(s / (s^2 + lambda)) U^T r of the scaled
    problem J = U diag(s) V^T with the least lambda >= 0 whose step is no longer than `radius`
    (to 10 %, as MINPACK's lmpar): Newton on 1/|p(lambda)| - 1/radius, which is nearly linear."""
    sr = s * ut_r

    def step(lam: float) -> np.ndarray:
        return -(vt.T @ (sr / np.maximum(s * s + lam, 1e-300)))

    p, lam = step(0.0), 0.0
    norm = float(np.linalg.norm(p))
    if norm <= radius:
        return p, 0.0
    lo, hi = 0.0, float(np.linalg.norm(sr)) / radius  # |p(hi)| <= radius (More 1978)
    live = s > 0.0  # a zero singular value adds nothing to the step (sr = 0), nor to its slope
    sr2, s2 = sr[live] ** 2, s[live] ** 2
    for _ in range(_LMPAR_ITERATIONS):
        if abs(norm - radius) <= 0.1 * radius:
            break
        lo, hi = (lam, hi) if norm > radius else (lo, lam)
        slope = -float(np.sum(sr2 / (s2 + lam) ** 3)) / norm  # d|p| / d lambda
        lam += (1.0 / norm - 1.0 / radius) * norm * norm / slope
        if not lo < lam < hi:
            lam = max(0.5 * (lo + hi), 1e-3 * hi)
        p = step(lam)
        norm = float(np.linalg.norm(p))
    return p, lam


def _levenberg_marquardt(
    residual: Callable[[np.ndarray], np.ndarray], u: np.ndarray, max_evaluations: int
) -> np.ndarray:
    """The u that minimises |residual(u)|^2, from `u`: Levenberg-Marquardt as MINPACK's lmdif runs it.

    Written here, not taken from scipy's `least_squares(method="lm")`, because importing
    `scipy.optimize` costs every `trajsim run` (each measures ringing) about half a second, for
    three parameters. The method is More's ("The Levenberg-Marquardt algorithm: implementation
    and theory", 1978), as in MINPACK: a forward-difference Jacobian, variables scaled by the
    largest norm each Jacobian column has had, a trust region (starting at 100 times the scaled
    start) whose LM parameter `_trust_region_step` finds, grown or shrunk by how well the
    linear model predicted the step. At most `max_evaluations` calls of `residual`, the
    Jacobians' not counted (as scipy counts them for "lm"); on the shipped scenarios' errors it
    returns what scipy's does to the digits the metrics print.
    """
    r = residual(u)
    cost, evaluations = float(r @ r), 0
    col_max, radius = np.zeros(u.size), 0.0
    while evaluations < max_evaluations:
        jac = np.empty((r.size, u.size))
        for i in range(u.size):
            probe = u.copy()
            probe[i] += _FD_STEP * max(abs(u[i]), 1.0)
            jac[:, i] = (residual(probe) - r) / (probe[i] - u[i])
        if not np.all(np.isfinite(jac)):
            return u  # nowhere to go from here: keep the last finite point
        col_max = np.maximum(col_max, np.linalg.norm(jac, axis=0))
        scale = np.where(col_max > 0.0, col_max, 1.0)
        if radius == 0.0:
            radius = _TRUST_FACTOR * (float(np.linalg.norm(scale * u)) or 1.0)
        left, s, vt = np.linalg.svd(jac / scale, full_matrices=False)
        ut_r = left.T @ r
        while evaluations < max_evaluations:
            scaled, lam = _trust_region_step(s, ut_r, vt, radius)
            delta = scaled / scale
            r_new = residual(u + delta)
            evaluations += 1
            cost_new = float(r_new @ r_new)
            predicted = cost - float(np.sum((jac @ delta + r) ** 2))
            ratio = (cost - cost_new) / predicted if predicted > 0.0 else -1.0
            length = float(np.linalg.norm(scaled))
            if ratio < 0.25:  # the linear model promised more: shrink the region
                radius = 0.5 * min(radius, 10.0 * length if ratio >= 0.0 else length)
            elif lam == 0.0 or ratio >= 0.75:  # it predicted well: let the next step be longer
                radius = 2.0 * length
            size = float(np.linalg.norm(scale * u))
            if cost_new < cost:
                done = cost - cost_new <= _FTOL * cost or length <= _XTOL * size
                u, r, cost = u + delta, r_new, cost_new
                if done:
                    return u
                break
            if radius <= _XTOL * size:
                return u
    return u


def _spectral_peaks(tw: np.ndarray, r: np.ndarray, band: tuple[float, float], count: int = 3) -> list[float]:
    """The `count` largest local maxima (Hz) of the Hann-windowed, 8x zero-padded spectrum of `r`
    inside `band`, each refined by a parabola through its log magnitudes."""
    n = r.size
    nfft = 8 * (1 << (n - 1).bit_length())
    mag = np.abs(np.fft.rfft(r * np.hanning(n), nfft))
    df = 1.0 / (nfft * (tw[1] - tw[0]))
    lo, hi = int(np.ceil(band[0] / df)), min(int(band[1] / df), mag.size - 2)
    k = np.arange(max(lo, 1), hi + 1)
    peaks = k[(mag[k] >= mag[k - 1]) & (mag[k] > mag[k + 1])]
    if peaks.size == 0:
        return [0.5 * (band[0] + band[1])]
    best = peaks[np.argsort(mag[peaks])[::-1][:count]]
    out = []
    for p in best:
        a, b, c = np.log(mag[p - 1 : p + 2] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else 0.0
        out.append(float(np.clip((p + shift) * df, *band)))
    return out


def _fit_ringing(tw: np.ndarray, e: np.ndarray) -> tuple[float, float | None, float]:
    """(amplitude at tw[0], frequency Hz, RMS of the fit's residual) of one joint's window error;
    (0, None, RMS) when the best oscillation sits at the band's lowest frequency or at the
    highest damping looked for: that is the slow recovery leaking in, not ringing.

    Variable projection: for given (f, zeta, rho) the model
    c0 + c1 s + (c2 + c3 s) e^{-rho t} + e^{-zeta w t}(c4 cos wt + c5 sin wt), s = t/T, is linear
    in c, solved by least squares; Levenberg-Marquardt (`_levenberg_marquardt`, the bounds held
    by a smooth map) fits (f, zeta, rho) from the best
    point of a coarse grid (f within 4 % of the two largest spectral peaks of what the best
    slow-only fit leaves, zeta in `_ZETA_GRID`, that fit's rate) and the best fit's
    hypot(c4, c5) is the amplitude at the window's start. The slow part is an arm's
    second-order return to its goal (critically damped: (c2 + c3 s) e^{-rho t}) on a drift.
    """
    scale = float(np.max(np.abs(e - e.mean())))
    if scale == 0.0:
        return 0.0, None, 0.0
    y = (e - e.mean()) / scale
    dt, span = float(tw[1] - tw[0]), float(tw[-1])
    band = (RING_MIN_PERIODS / span, 1.0 / (RING_SAMPLES_PER_PERIOD * dt))
    rho_max = 2.0 * np.pi * band[1]
    # The slow recovery alone, over a grid of rates: what it leaves shows the oscillation.
    best = None  # only the best kept: a 60 s settle window would hold 16 x 2.4 MB otherwise
    for rho in np.geomspace(0.3 / span, rho_max, 16):
        q_slow = np.linalg.qr(_slow(tw, rho))[0]
        left = y - q_slow @ (q_slow.T @ y)
        if best is None or float(left @ left) < float(best[0] @ best[0]):
            best = (left, rho, q_slow)
    r0, rho0, q0 = best
    if float(np.sqrt(np.mean(r0**2))) < _EXACT_FIT:  # the slow recovery alone explains it all
        return 0.0, None, float(np.sqrt(np.mean(r0**2))) * scale

    def grid_cost(f: float, z: float) -> float:
        """What is left once the oscillation is fitted to the slow fit's residual (rate rho0)."""
        x = _oscillation(tw, f, z)
        x -= q0 @ (q0.T @ x)
        c = np.linalg.lstsq(x, r0, rcond=None)[0]
        left = r0 - x @ c
        return float(left @ left)

    # A coarse grid about each of the two largest spectral peaks, then one fit from its best point.
    near = 1.0 + np.linspace(-0.04, 0.04, 5)
    grid = [(f, z) for f0 in _spectral_peaks(tw, r0, band, count=2)
            for f in np.clip(f0 * near, *band) for z in _ZETA_GRID]  # fmt: skip
    f0, z0 = min(grid, key=lambda p: grid_cost(*p))
    lower = np.array([band[0], _ZETA_BOUNDS[0], 0.0])
    upper = np.array([band[1], _ZETA_BOUNDS[1], 2.0 * rho_max])

    def bounded(u: np.ndarray) -> np.ndarray:
        """(f, zeta, rho) from unbounded u: lower + (upper - lower)(1 + sin u)/2, smooth both ways
        (clipping would leave a flat region a search can stray into and stop in)."""
        return lower + (upper - lower) * 0.5 * (1.0 + np.sin(u))

    def residual(u: np.ndarray) -> np.ndarray:
        return _solve(_ring_basis(tw, *bounded(u)), y)[1]

    start = np.arcsin(np.clip(2.0 * (np.array([f0, z0, rho0]) - lower) / (upper - lower) - 1.0, -1.0, 1.0))
    best_x = bounded(_levenberg_marquardt(residual, start, _MAX_NFEV))
    coef, res = _solve(_ring_basis(tw, *best_x), y)
    noise = float(np.sqrt(np.mean(res**2)) * scale)
    f_hz, zeta = float(best_x[0]), float(best_x[1])
    if f_hz <= band[0] * (1.0 + _EDGE) or zeta > RING_MAX_ZETA:
        return 0.0, None, noise
    return float(np.hypot(coef[0], coef[1]) * scale), f_hz, noise


def ringing(t: Any, q_ref: Any, q: Any, end_s: float) -> tuple[float, float | None] | None:
    r"""(amplitude rad, frequency Hz or None) of the oscillation in the settle window, worst joint.

    Per joint the window's error :math:`e_j = q_{ref,j} - q_j` (link side) is fitted with a slow
    recovery plus one damped oscillation,

    .. math::
        e_j(t) \approx c_0 + c_1 s + (c_2 + c_3 s) e^{-\rho t}
        + e^{-\zeta\omega t}(c_4\cos\omega t + c_5\sin\omega t), \qquad s = t/T

    (t from the window's first sample, T its span; `_fit_ringing`), and the amplitude is
    :math:`\sqrt{c_4^2 + c_5^2}`, the oscillation's at the reference's end. Unlike the
    peak-to-peak `residual_vibration`, the slow recovery (an arm's return to its goal, a drift)
    does not count. Frequencies from two periods in the window to a quarter of the sample
    rate, damping ratios up to 0.95; a fit at the lowest frequency or damped beyond 0.3
    (`RING_MAX_ZETA`) is slow recovery. A joint rings when its amplitude is above the
    noise (`RING_NOISE_FACTOR`); the worst ringing joint gives both numbers, and (0.0, None)
    says no joint rings. One mode: with several, the fit takes the one that explains most of
    the error, and a beat between close modes reads as one decaying mode. None when the log
    ends before `end_s` or the window has fewer than `RING_MIN_SAMPLES` samples.
    """
    window = _window(t, q_ref, q, end_s)
    if window is None or window[0].size < RING_MIN_SAMPLES:
        return None
    tw, err = window[0] - window[0][0], window[1]
    found = []
    for j in range(err.shape[1]):
        amplitude, f_hz, noise = _fit_ringing(tw, err[:, j])
        floor = max(RING_NOISE_FACTOR * noise, 1e-6 * float(np.ptp(err[:, j])), RING_FLOOR_RAD)
        if f_hz is not None and amplitude > floor:
            found.append((amplitude, f_hz))
    return max(found) if found else (0.0, None)
