"""Metrics against independent references: closed-form quintics integrated by scipy's quad,
analytic crossing times of sines, hand-built violations, and invariance properties."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from trajsim.limits import KINDS, JointLimits
from trajsim.metrics.compute import (
    METRIC_KEYS,
    METRIC_UNITS,
    VIOLATION_FIELDS,
    compute_metrics,
    ee_errors,
    isj,
    ldlj,
    limit_violations,
    lower_is_better,
    peak_jerk,
    reference_as_met,
    sim_jerk,
    tracking,
    violations,
    with_steps,
)
from trajsim.results import PoseReference
from trajsim.scenario import parse as scenario
from trajsim.sim.log import SimLog
from trajsim.trajectory import Sample

# The rest-to-rest quintic in normalised time, from its six boundary conditions
# (s, s', s'' = 0 at tau = 0 and s = 1, s', s'' = 0 at tau = 1), solved here.
_A = np.array([[1, 1, 1], [3, 4, 5], [6, 12, 20]], dtype=float)
_S = Polynomial(np.r_[0, 0, 0, np.linalg.solve(_A, [1.0, 0.0, 0.0])])


def quintic(h: np.ndarray, T: float, t: np.ndarray) -> Sample:
    """q(t) = h s(t / T) and its derivatives, from the polynomial's own derivatives."""
    d = [_S.deriv(k)(t / T) / T**k for k in range(4)]
    return Sample(t, *(np.outer(x, h) for x in d))


def quintic_references(h: np.ndarray, T: float) -> tuple[float, float]:
    """isj and ldlj of the quintic by adaptive quadrature of the closed form (no sampling)."""
    jerk = lambda t: float(np.sum((_S.deriv(3)(t / T) / T**3 * h) ** 2))  # noqa: E731
    isj_ref = quad(jerk, 0.0, T, epsabs=0, epsrel=1e-12)[0]
    speed = _S.deriv(1) * (np.linalg.norm(h) / T)  # v(T tau), a polynomial in tau
    peak = -minimize_scalar(lambda x: -speed(x), bounds=(0, 1), method="bounded").fun
    vdd = speed.deriv(2)  # d2v/dtau2, so d2v/dt2 = vdd / T^2
    integral = quad(lambda t: (vdd(t / T) / T**2) ** 2, 0.0, T, epsabs=0, epsrel=1e-12)[0]
    return isj_ref, -math.log(T**3 / peak**2 * integral)


@pytest.mark.parametrize("seed", range(6))
def test_quintic_isj_and_ldlj_match_quadrature(seed: int) -> None:
    rng = np.random.default_rng(seed)
    dof, T = int(rng.integers(1, 8)), float(rng.uniform(0.3, 5.0))
    h = rng.uniform(-2.0, 2.0, dof)
    n = 4001
    s = quintic(h, T, np.linspace(0.0, T, n))
    isj_ref, ldlj_ref = quintic_references(h, T)
    assert isj(s.t, s.qddd) == pytest.approx(isj_ref, rel=1e-6)
    assert isj_ref == pytest.approx(720.0 * h @ h / T**5, rel=1e-9)  # docs/design.md's closed form
    assert ldlj_ref == pytest.approx(-math.log(204.8), abs=1e-9)
    assert ldlj(s.t, s.qd, s.qdd, s.qddd) == pytest.approx(ldlj_ref, abs=1e-5)
    assert ldlj(s.t, s.qd) == pytest.approx(ldlj_ref, abs=1e-5)
    # Zero-speed padding at rest ends changes the integral only near the ends: O(dt / T).
    assert ldlj(s.t, s.qd, rest_ends=(True, True)) == pytest.approx(ldlj_ref, abs=10.0 / n)


def test_exact_speed_curvature_agrees_with_finite_differences_on_a_curved_path() -> None:
    # A non-straight path (speed never zero), where the perpendicular-acceleration term matters.
    t = np.linspace(0.0, 3.0, 30001)
    q = np.stack([np.cos(t), np.sin(2 * t), 0.3 * t**2], axis=1)
    qd = np.stack([-np.sin(t), 2 * np.cos(2 * t), 0.6 * t], axis=1)
    qdd = np.stack([-np.cos(t), -4 * np.sin(2 * t), 0.6 + 0 * t], axis=1)
    qddd = np.stack([np.sin(t), -8 * np.cos(2 * t), 0 * t], axis=1)
    assert np.allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=1e-6)  # the test's own algebra
    assert ldlj(t, qd, qdd, qddd) == pytest.approx(ldlj(t, qd), abs=1e-5)


def test_acceleration_steps_are_seen_by_finite_differences_and_at_rest_ends() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    s = t / 2.0
    cubic_qd = (6 * (s - s**2) / 2.0)[:, None]
    quintic_value = ldlj(t, quintic(np.ones(1), 2.0, t).qd, rest_ends=(True, True))
    # A cubic's acceleration jumps at its ends; resting around it, it is rougher than the quintic.
    assert ldlj(t, cubic_qd, rest_ends=(True, True)) < quintic_value - 1.0
    # Constant speed has no curvature inside: undefined, not "infinitely smooth".
    assert ldlj(t, np.ones((t.size, 2))) is None
    for ends in ((True, False), (False, True)):
        assert ldlj(t, np.ones((t.size, 2)), rest_ends=ends) < quintic_value - 1.0


def test_ldlj_argument_errors() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="qddd"):
        ldlj(t, np.ones((11, 2)), qdd=np.ones((11, 2)))
    with pytest.raises(ValueError, match="rest_ends"):
        ldlj(t, np.ones((11, 2)), np.ones((11, 2)), np.ones((11, 2)), rest_ends=(True, False))
    with pytest.raises(ValueError, match="strictly increasing"):
        ldlj(t[::-1], np.ones((11, 2)))
    with pytest.raises(ValueError, match="finite"):
        isj(t, np.full((11, 2), np.nan))


def test_tracking_of_one_joint_reads_its_error_and_ee_errors_read_the_rotation_angle() -> None:
    q = np.zeros((100, 7))
    off = q.copy()
    off[:, 3] = 1e-3
    m = tracking(q, off)
    assert m["tracking_rms_rad"] == pytest.approx(1e-3) and m["tracking_max_rad"] == pytest.approx(1e-3)
    theta = np.linspace(0.0, 3.0, 50)
    quat = np.stack([np.cos(theta / 2), 0 * theta, 0 * theta, np.sin(theta / 2)], axis=1)
    ident = np.tile([1.0, 0, 0, 0], (50, 1))
    pos = np.zeros((50, 3))
    e = ee_errors(pos, pos + np.array([0.0, 0.03, 0.04]), ident, -quat)  # -Q is the same rotation as Q
    assert e["ee_position_rms_m"] == pytest.approx(0.05)
    assert e["ee_orientation_rms_rad"] == pytest.approx(np.sqrt(np.mean(theta**2)))
    assert ee_errors(pos, pos, quat, quat * 3.0)["ee_orientation_rms_rad"] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(("amplitude", "bound", "omega"), [(1.0, 0.6, 2.0), (2.0, 1.9, 5.0)])
def test_time_over_a_bound_matches_the_sine_arc(amplitude: float, bound: float, omega: float) -> None:
    t = np.linspace(0.0, 4 * np.pi / omega, 3001)  # two periods: 2 intervals above, 2 below
    dt = t[1] - t[0]
    x = amplitude * np.sin(omega * t)
    per_interval = (np.pi - 2 * np.arcsin(bound / amplitude)) / omega
    v = violations(t, x, -bound, bound)
    assert v["time_s"] == pytest.approx(4 * per_interval, abs=4 * dt)  # within a sample per interval
    assert v["samples"] == pytest.approx(4 * per_interval / dt, abs=4 + 1)
    assert v["worst_excess"] == pytest.approx(amplitude - bound, abs=amplitude * (omega * dt) ** 2)
    assert v["worst_ratio"] == pytest.approx(amplitude / bound - 1, abs=(omega * dt) ** 2 * amplitude / bound)
    up = violations(t, x, -np.inf, bound)
    assert up["time_s"] == pytest.approx(2 * per_interval, abs=2 * dt)
    exact = violations(t, x, -bound, bound, exact_lower=-amplitude, exact_upper=amplitude)
    assert exact["worst_excess"] == amplitude - bound


def test_ratio_semantics_infinite_bounds_and_exact_extrema() -> None:
    t = np.linspace(0.0, 1.0, 5)
    limits = JointLimits(np.array([-1.0, -1.0]), np.array([2.0, 1.0]), 2.0, 10.0, 100.0, [50.0, 5.0])
    q = np.tile([2.5, 0.0], (5, 1))  # joint 0 is 0.5 rad over a 3 rad range
    qd = np.tile([0.0, -3.0], (5, 1))  # |qd| = 3 against 2 rad/s: 50 % over
    zero = np.zeros((5, 2))
    tau = zero.copy()
    tau[2, 1] = 6.0  # one sample, 20 % over, standing for one spacing
    v = limit_violations(t, q, qd, zero, zero, tau, limits, exact={"jerk": ([0.0, -130.0], [0.0, 0.0])})
    assert set(v) == set(KINDS)
    assert v["position"] == {"samples": 5, "time_s": 1.0, "worst_excess": 0.5, "worst_ratio": 0.5 / 3.0}
    assert v["velocity"]["worst_excess"] == 1.0 and v["velocity"]["worst_ratio"] == 0.5
    assert v["torque"]["samples"] == 1 and v["torque"]["time_s"] == pytest.approx(0.25)
    assert v["torque"]["worst_ratio"] == pytest.approx(0.2)
    # The jerk peak falls between samples: only the exact extremum sees it.
    assert v["jerk"]["samples"] == 0 and v["jerk"]["worst_excess"] == pytest.approx(30.0)
    assert v["acceleration"] == {"samples": 0, "time_s": 0.0, "worst_excess": 0.0, "worst_ratio": 0.0}
    assert limit_violations(t, q, qd, zero, zero, None, limits)["torque"] is None
    free = limit_violations(t, 1e9 * q, 1e9 * qd, zero, zero, tau, JointLimits.unlimited(2))
    assert all(free[k]["samples"] == 0 and free[k]["worst_excess"] == 0.0 for k in KINDS)
    on_bound = violations(t, np.full(5, 2.0), -2.0, 2.0)  # touching the bound is not over it
    assert on_bound["samples"] == 0
    with pytest.raises(ValueError, match="exact"):
        limit_violations(t, q, qd, zero, zero, tau, limits, exact={"speed": (0, 0)})
    with pytest.raises(ValueError, match="lower"):
        violations(t, q, [1.0, 1.0], [0.0, 0.0])


arrays = st.integers(0, 2**32 - 1).map(np.random.default_rng)


@settings(max_examples=30, deadline=None)
@given(rng=arrays, scale=st.floats(-50.0, 50.0).filter(lambda c: abs(c) > 1e-3))
def test_metrics_invariant_to_joint_order_and_tracking_scales(rng: np.random.Generator, scale: float) -> None:
    n, dof = int(rng.integers(5, 60)), int(rng.integers(1, 7))
    t = np.cumsum(rng.uniform(0.001, 0.01, n))
    a, b, c = (rng.normal(size=(n, dof)) for _ in range(3))
    lo, hi = -rng.uniform(0.1, 2, dof), rng.uniform(0.1, 2, dof)
    p = rng.permutation(dof)
    assert tracking(a[:, p], b[:, p]) == pytest.approx(tracking(a, b))
    assert isj(t, c[:, p]) == pytest.approx(isj(t, c)) and peak_jerk(c[:, p]) == peak_jerk(c)
    assert ldlj(t, a[:, p], b[:, p], c[:, p]) == pytest.approx(ldlj(t, a, b, c))
    assert ldlj(t, a[:, p]) == pytest.approx(ldlj(t, a))
    assert violations(t, a[:, p], lo[p], hi[p]) == pytest.approx(violations(t, a, lo, hi))
    scaled = tracking(scale * a, scale * b)
    for key, value in tracking(a, b).items():
        assert scaled[key] == pytest.approx(abs(scale) * value, rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    rng=arrays,
    amplitude=st.floats(1e-3, 1e3),
    duration_s=st.floats(1e-2, 1e2),
)
def test_ldlj_invariant_to_amplitude_and_duration(
    rng: np.random.Generator, amplitude: float, duration_s: float
) -> None:
    # A random rest-to-rest path: the quintic plus bumps tau^3 (1 - tau)^3 p(tau) per joint.
    dof = int(rng.integers(1, 5))
    bumps = [Polynomial([0, 0, 0, 1]) * Polynomial([1, -1]) ** 3 * Polynomial(rng.normal(size=3))
             for _ in range(dof)]  # fmt: skip
    paths = [_S * rng.normal() + b for b in bumps]
    tau = np.linspace(0.0, 1.0, 801)

    def measure(a: float, T: float) -> tuple[float | None, float | None]:
        t = tau * T
        d = [np.stack([a * f.deriv(k)(tau) / T**k for f in paths], axis=1) for k in (1, 2, 3)]
        return ldlj(t, d[0]), ldlj(t, *d)

    base = measure(1.0, 1.0)
    assert None not in base
    assert measure(amplitude, duration_s) == pytest.approx(base, abs=1e-7)


def test_sim_jerk_is_the_derivative_of_acceleration() -> None:
    t = np.linspace(0.0, 1.0, 101)
    qdd = np.stack([t**2, 3.0 * t], axis=1)
    # A one-step difference of a quadratic is its derivative at the interval's midpoint, exactly.
    mid = 0.5 * (t[1:] + t[:-1])
    expected = np.stack([2 * mid, 3.0 + 0 * mid], axis=1)
    jerk = sim_jerk(t, qdd)
    assert np.allclose(jerk[1:], expected, atol=1e-12)
    assert np.array_equal(jerk[0], jerk[1])
    assert np.array_equal(sim_jerk(t[:1], qdd[:1]), np.zeros((1, 2)))


@settings(max_examples=50, deadline=None)
@given(
    dt=st.floats(1e-4, 1e-2),
    n=st.integers(5, 60),
    at=st.floats(0.15, 0.85),
    jump=st.floats(-50.0, 50.0).filter(lambda v: abs(v) > 1e-3),
)
def test_sim_jerk_reads_an_acceleration_step_as_the_reference_counts_it(dt, n, at, jump) -> None:
    """A simulation that follows its reference exactly shows the reference's jerk, steps included.

    The reference counts an acceleration step as jerk Δa/Δt at the sample nearest
    the step (`with_steps`); the logged acceleration of an arm that follows it has
    that step between two samples. Both must read the same (central differences
    read Δa/(2Δt) over two samples: half the reference's peak).
    """
    t = np.arange(n) * dt
    k = max(2, round(at * (n - 1)))  # the first sample has no step behind it: it takes the second's
    t_step = t[k] - 0.25 * dt  # nearest sample: k
    qdd = np.where(t >= t_step, jump, 0.0)[:, None]  # the acceleration as fed and as followed
    _, jerk_ref = with_steps(t, np.zeros_like(qdd), np.zeros_like(qdd), [t_step], [[0.0]], [[jump]])
    np.testing.assert_allclose(sim_jerk(t, qdd), jerk_ref, rtol=1e-12, atol=1e-9 * abs(jump) / dt)
    assert np.max(np.abs(jerk_ref)) == pytest.approx(abs(jump) / dt)


# The JSON's keys (docs/design.md, "Metrics"), written out here rather than taken from the module under test.
DESIGN_KEYS = {
    "duration_s", "planning_time_ms", "tracking_rms_rad", "tracking_max_rad", "ee_position_rms_m",
    "ee_orientation_rms_rad", "peak_jerk_ref_rad_s3", "peak_jerk_sim_rad_s3", "isj_ref", "ldlj_ref",
    "sim_steps_per_s", "violations",
}  # fmt: skip
EXTENSION_KEYS = {  # trajsim's own, beyond the starting set (extend freely)
    "torque_saturated_s", "residual_vibration_rad", "settling_time_s", "overshoot_rad", "peak_torque_nm",
    "peak_torque_rate_nm_s", "energy_j", "deflection_max_rad", "sparc_ee_ref", "sparc_ee_sim",
    "settling_time_final_s", "ringing_rad", "ringing_hz",
}  # fmt: skip
DESIGN_KINDS = {"position", "velocity", "acceleration", "jerk", "torque"}
DESIGN_FIELDS = {"samples", "time_s", "worst_excess", "worst_ratio"}


def _log(ref: Sample, offset: float = 0.0, wall_time_s: float = 0.5) -> SimLog:
    n, dof = ref.q.shape
    q = ref.q + offset
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return SimLog(ref.t, q, ref.qd, ref.qdd, ref.q, ref.qd, ref.qdd, np.zeros((n, dof)), np.zeros((n, 3)),
                  quat, np.zeros((n, 2, 3)), np.zeros((n, 2, 4)), None, None, wall_time_s)  # fmt: skip


def _held_after(s: Sample, T: float) -> Sample:
    """`s` with zero derivatives after T, as PiecewisePolynomial holds its end at rest."""
    rest = (s.t > T)[:, None]
    return Sample(s.t, s.q, *(np.where(rest, 0.0, d) for d in (s.qd, s.qdd, s.qddd)))


def _check_shape(m: dict) -> None:
    assert set(m) == DESIGN_KEYS | EXTENSION_KEYS
    assert set(m["violations"]) == {"reference", "simulation"}
    for side in m["violations"].values():
        assert set(side) == DESIGN_KINDS
        assert all(e is None or set(e) == DESIGN_FIELDS for e in side.values())
    json.dumps(m, allow_nan=False)
    assert all(isinstance(v, (int, float, dict)) or v is None for v in m.values())


def test_compute_metrics_quintic_with_settle() -> None:
    dt, T, settle = 1e-3, 1.5, 0.3
    t = np.arange(0.0, T + settle + dt / 2, dt)
    h = np.array([0.4, -0.8, 0.2])
    clipped = quintic(h, T, np.minimum(t, T))
    ref = _held_after(Sample(t, clipped.q, clipped.qd, clipped.qdd, clipped.qddd), T)
    limits = JointLimits(-np.full(3, 3.0), np.full(3, 3.0), 0.5, 10.0, 1e3, 80.0)
    pose = PoseReference(np.tile([0.0, 0.0, 0.01], (t.size, 1)), np.tile([1.0, 0, 0, 0], (t.size, 1)))
    m = compute_metrics(reference=ref, log=_log(ref, 1e-3 / np.sqrt(3)), limits=limits,
                        planning_time_ms=2.0, duration_s=T, reference_tau=np.zeros((t.size, 3)),
                        pose_reference=pose)  # fmt: skip
    _check_shape(m)
    isj_quad, ldlj_quad = quintic_references(h, T)
    assert m["isj_ref"] == pytest.approx(isj_quad, rel=1e-5)
    assert m["ldlj_ref"] == pytest.approx(ldlj_quad, abs=10 * dt / T)
    assert m["tracking_rms_rad"] == pytest.approx(1e-3) and m["ee_position_rms_m"] == pytest.approx(0.01)
    assert m["sim_steps_per_s"] == pytest.approx((t.size - 1) / 0.5)  # steps taken: samples after t_0
    peak_speed = np.linalg.norm(h, np.inf) * 1.875 / T  # the quintic's speed peaks at 15/8 h/T
    over = m["violations"]["reference"]["velocity"]
    assert over["samples"] > 0 and over["worst_excess"] == pytest.approx(peak_speed - 0.5, rel=1e-5)
    assert m["violations"]["reference"]["torque"]["samples"] == 0
    assert m["peak_jerk_ref_rad_s3"] == pytest.approx(60.0 * np.abs(h).max() / T**3)  # at t = 0
    # An exact extremum between samples (as PiecewisePolynomial.range finds) sets the peak.
    deep = {"jerk": (-np.full(3, 1e4), np.zeros(3))}
    unposed = compute_metrics(reference=ref, log=_log(ref), limits=limits, planning_time_ms=2.0,
                              duration_s=T, exact_ranges=deep)  # fmt: skip
    _check_shape(unposed)
    assert unposed["peak_jerk_ref_rad_s3"] == 1e4
    assert unposed["violations"]["reference"]["jerk"]["worst_excess"] == pytest.approx(9e3)
    assert unposed["ee_position_rms_m"] is None and unposed["ee_orientation_rms_rad"] is None
    assert unposed["violations"]["reference"]["torque"] is None
    assert unposed["violations"]["simulation"]["torque"] is not None


def test_ldlj_ref_counts_the_stop_only_when_the_reference_rests_after_its_duration() -> None:
    # Half a quintic: starts at rest, ends at its peak speed at t = T.
    dt, T = 1e-3, 1.0
    t = np.arange(0.0, 1.5 + dt / 2, dt)
    go_on = quintic(np.ones(2), 2.0 * T, t)  # keeps moving after T, as an online generator may
    stop = _held_after(go_on, T)
    lim = JointLimits.unlimited(2)
    kw = {"limits": lim, "planning_time_ms": 0.0, "duration_s": T}
    ldlj_go = compute_metrics(reference=go_on, log=_log(go_on), **kw)["ldlj_ref"]
    ldlj_stop = compute_metrics(reference=stop, log=_log(stop), **kw)["ldlj_ref"]
    inside = t <= T + 1e-12
    # The arm rests before t = 0 in both; only the resting reference is padded after T.
    assert ldlj_go == pytest.approx(ldlj(t[inside], go_on.qd[inside], rest_ends=(True, False)), abs=1e-9)
    assert ldlj_stop < ldlj_go - 1.0


def test_compute_metrics_at_rest_is_nan_free() -> None:
    t = np.arange(0.0, 1.0, 1e-3)
    z = np.zeros((t.size, 2))
    ref = Sample(t, z, z, z, z)
    m = compute_metrics(reference=ref, log=_log(ref, wall_time_s=0.0), limits=JointLimits.unlimited(2),
                        planning_time_ms=0.0, duration_s=0.5)  # fmt: skip
    _check_shape(m)
    assert m["ldlj_ref"] is None and m["sim_steps_per_s"] is None
    assert m["isj_ref"] == 0.0 and m["tracking_max_rad"] == 0.0 and m["peak_jerk_sim_rad_s3"] == 0.0
    with pytest.raises(ValueError, match="samples"):
        compute_metrics(reference=Sample(t[:5], z[:5], z[:5], z[:5], z[:5]), log=_log(ref),
                        limits=JointLimits.unlimited(2), planning_time_ms=0.0, duration_s=0.5)  # fmt: skip


def test_lower_is_better_and_units() -> None:
    assert set(METRIC_UNITS) == (DESIGN_KEYS | EXTENSION_KEYS) - {"violations"}
    # The scenario parser reads the names for `[expect]` from the catalogue: the same.
    assert scenario.METRIC_KEYS == METRIC_KEYS and scenario.VIOLATION_FIELDS == VIOLATION_FIELDS
    assert not lower_is_better("ldlj_ref") and not lower_is_better("sim_steps_per_s")
    assert not lower_is_better("sparc_ee_ref") and not lower_is_better("sparc_ee_sim")
    assert lower_is_better("residual_vibration_rad") and lower_is_better("settling_time_s")
    assert lower_is_better("tracking_rms_rad") and lower_is_better("violations.simulation.torque.time_s")
    assert not lower_is_better("ringing_hz")  # a frequency: neither direction
    with pytest.raises(ValueError, match="key"):
        lower_is_better("smoothness")


def test_metrics_import_no_mujoco() -> None:
    code = "import sys, trajsim.metrics.compute; sys.exit('mujoco' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_acceleration_steps_are_the_jumps_seen_by_dense_sampling() -> None:
    """PiecewisePolynomial.acceleration_steps against one-sided limits sampled just beside each knot."""
    from trajsim.trajectory import PiecewisePolynomial

    rng = np.random.default_rng(3)
    traj = PiecewisePolynomial([0.0, 0.4, 1.0, 1.7], rng.normal(size=(4, 3, 2)))
    times_s, steps = traj.steps(2)
    eps = 1e-7
    for k, x in enumerate(times_s):
        after = traj.sample([x + eps]).qdd[0] if x < traj.duration else np.zeros(2)
        before = traj.sample([x - eps]).qdd[0] if x > 0.0 else np.zeros(2)
        np.testing.assert_allclose(steps[k], after - before, atol=1e-5)


def test_reference_jerk_counts_an_acceleration_step_once() -> None:
    """A rest-to-rest cubic: its acceleration steps at both ends show as Δa/Δt, and the
    effective jerk integrates back to the acceleration (zero at the end)."""
    from trajsim.metrics.compute import with_steps
    from trajsim.trajectory import PiecewisePolynomial

    T, h = 2.0, 0.8
    a2, a3 = 3 * h / T**2, -2 * h / T**3  # rest-to-rest cubic, from its boundary conditions below
    traj = PiecewisePolynomial([0.0, T], np.array([[a3], [a2], [0.0], [0.0]])[:, :, None])
    assert traj.sample([T]).q[0, 0] == pytest.approx(h) and abs(traj.sample([T]).qd[0, 0]) < 1e-12
    t = np.arange(0.0, T + 0.5 + 1e-12, 1e-3)
    s = traj.sample(t)
    knots, dv = traj.steps(1)
    _, jerk = with_steps(t, s.qdd, s.qddd, knots, dv, traj.steps(2)[1])
    assert jerk[0, 0] == pytest.approx(6 * a3 + 2 * a2 / 1e-3)  # exact jerk + the step from rest to 2 a2
    k_end = round(T / 1e-3)
    assert jerk[k_end, 0] == pytest.approx(6 * a3 - (6 * a3 * T + 2 * a2) / 1e-3)  # back to rest
    rebuilt = np.cumsum(jerk[:, 0] * np.gradient(t))  # ∫ jerk dt = acceleration
    assert abs(rebuilt[-1]) < 1.5 * abs(6 * a3) * 1e-3  # one sample of the constant jerk: the sum's end
    acc, smooth = with_steps(t, s.qdd, s.qddd, knots, np.zeros_like(dv), np.zeros_like(dv))
    np.testing.assert_array_equal(smooth, s.qddd)
    np.testing.assert_array_equal(acc, s.qdd)


def test_a_velocity_step_is_an_acceleration_impulse() -> None:
    """Linear interpolation: the knot's velocity step is Δv/Δt of acceleration for one sample, and
    the acceleration it implies integrates back to the velocity change."""
    from trajsim.metrics.compute import with_steps
    from trajsim.trajectory import PiecewisePolynomial

    # q = t on [0, 1], then q = 1 + 3 (t - 1) on [1, 2]: a velocity step of +2 at t = 1 (and 0->1, 3->0).
    traj = PiecewisePolynomial([0.0, 1.0, 2.0], np.array([[[1.0], [3.0]], [[0.0], [1.0]]]))
    knots, dv = traj.steps(1)
    np.testing.assert_allclose(dv[:, 0], [1.0, 2.0, -3.0])
    dt = 1e-3
    t = np.arange(0.0, 2.5 + dt / 2, dt)
    s = traj.sample(t)
    acc, jerk = with_steps(t, s.qdd, s.qddd, knots, dv, traj.steps(2)[1])
    k = round(1.0 / dt)
    assert acc[k, 0] == pytest.approx(2.0 / dt)
    assert jerk[k, 0] == pytest.approx(2.0 / dt**2) and jerk[k + 1, 0] == pytest.approx(-2.0 / dt**2)
    velocity = np.cumsum(acc[:, 0] * dt)  # from rest before t = 0
    assert velocity[k - 1] == pytest.approx(1.0) and velocity[k] == pytest.approx(3.0)
    assert abs(velocity[-1]) < 1e-9


def test_tracking_is_the_norm_over_joints_at_each_sample() -> None:
    """Errors of 3e-3 and 4e-3 rad on two joints at once are one error of 5e-3 (a 3-4-5 triangle)."""
    q = np.zeros((50, 3))
    off = q.copy()
    off[20, :2] = [3e-3, 4e-3]  # one sample off on two joints
    off[30, 2] = 4.5e-3  # another, larger on one joint than either above, smaller than their norm
    m = tracking(q, off)
    assert m["tracking_max_rad"] == pytest.approx(5e-3, rel=1e-12)
    assert m["tracking_rms_rad"] == pytest.approx(np.sqrt((25e-6 + 4.5e-3**2) / 50), rel=1e-12)
    assert m["tracking_max_rad"] >= m["tracking_rms_rad"]


def test_an_excess_above_rounding_counts_and_one_at_rounding_does_not() -> None:
    t = np.array([0.0, 0.1, 0.2])
    over = violations(t, np.array([0.0, 2.0 * (1 + 1e-9), 0.0]), -2.0, 2.0)
    assert over["samples"] == 1 and over["worst_excess"] == pytest.approx(2e-9, rel=1e-6)
    assert over["time_s"] == pytest.approx(0.1)
    on = violations(t, np.array([0.0, 2.0 * (1 + 1e-13), 0.0]), -2.0, 2.0)  # a rounded value on the bound
    assert on["samples"] == 0 and on["worst_excess"] == 0.0


def test_a_reference_moving_at_its_start_has_no_step_there() -> None:
    """q = t on [0, 1] then rest: only the stop at t = 1 is a velocity step (the arm starts moving).

    Its start is where the simulation starts (at the reference's velocity), so
    the jump from rest that `steps` reports at t = 0 must not be counted: the
    jerk there is zero, and the acceleration impulse -1/dt is at t = 1 only.
    """
    from trajsim.trajectory import PiecewisePolynomial

    ramp = PiecewisePolynomial([0.0, 1.0], np.array([[1.0], [0.0]]))  # q = t, one joint
    dt = 1e-3
    t = np.arange(0.0, 1.2 + dt / 2, dt)
    ref = ramp.sample(t)
    knots, dv = ramp.steps(1)
    limits = JointLimits.unlimited(1)
    limits = JointLimits(limits.position_lower, limits.position_upper, limits.velocity,
                         np.array([10.0]), limits.jerk, limits.torque)  # fmt: skip
    acc_met, jerk_met = reference_as_met(ref, (knots, dv, ramp.steps(2)[1]))
    met = Sample(ref.t, ref.q, ref.qd, acc_met, jerk_met)
    m = compute_metrics(reference=met, log=_log(ref), limits=limits, planning_time_ms=0.0, duration_s=1.0)
    acceleration = m["violations"]["reference"]["acceleration"]
    assert acceleration["samples"] == 1  # -1/dt = -1000 rad/s^2 at t = 1, nothing at t = 0
    assert acceleration["worst_excess"] == pytest.approx(1.0 / dt - 10.0)
    # The stop's impulse is a jerk of +-1/dt^2 on the two samples around t = 1; nothing at t = 0.
    assert m["peak_jerk_ref_rad_s3"] == pytest.approx(1.0 / dt**2)
    _, jerk = with_steps(t, ref.qdd, ref.qddd, knots[1:], dv[1:], np.zeros_like(dv[1:]))
    assert jerk[0, 0] == 0.0


@settings(max_examples=40, deadline=None)
@given(offset=st.floats(-0.49, 0.49), dt=st.floats(1e-4, 1e-2), size=st.floats(1e-6, 1e3))
def test_with_steps_places_a_step_at_its_nearest_sample(offset, dt, size) -> None:
    """A step between samples lands on the nearer one, at any size above rounding (1e-9 of its scale)."""
    t = np.arange(20) * dt
    at = t[10] + offset * dt  # nearest sample: 10
    z = np.zeros((20, 1))
    _, jerk = with_steps(t, z, z, [at], [[0.0]], [[size]])
    assert np.flatnonzero(jerk[:, 0]).tolist() == [10]
    assert jerk[10, 0] == pytest.approx(size / dt)
    # The scale of rounding is the largest step, or 1 (rad/s, rad/s^2) when all are smaller:
    scale = max(size, 1.0)
    # a step of 1e-6 of it is kept, next to the large one...
    _, both = with_steps(t, z, z, [at, t[15]], [[0.0], [0.0]], [[size], [scale * 1e-6]])
    assert np.flatnonzero(both[:, 0]).tolist() == [10, 15]
    # ...and one of 1e-12 of it is rounding of a continuous derivative, left out.
    _, rounding = with_steps(t, z, z, [at, t[15]], [[0.0], [0.0]], [[size], [scale * 1e-12]])
    assert np.flatnonzero(rounding[:, 0]).tolist() == [10]


def test_saturated_time_is_the_time_at_the_limit() -> None:
    from trajsim.metrics.compute import saturated_time

    t = np.arange(11) * 0.1
    tau = np.zeros((11, 2))
    tau[3:6, 0] = 50.0  # three samples at joint 0's limit
    tau[5:8, 1] = -20.0  # three at joint 1's, one of them shared: five samples in all
    assert saturated_time(t, tau, [50.0, 20.0]) == pytest.approx(0.5)
    assert saturated_time(t, tau * (1 - 1e-6), [50.0, 20.0]) == 0.0  # near is not at
    assert saturated_time(t, tau * (1 - 1e-12), [50.0, 20.0]) == pytest.approx(0.5)  # rounding is at
    assert saturated_time(t, tau, [np.inf, np.inf]) == 0.0  # unlimited never saturates
    tau[0, 0] = 50.0  # an end sample stands for half a step
    assert saturated_time(t, tau, [50.0, 20.0]) == pytest.approx(0.55)


def test_compute_metrics_settle_effort_and_sparc() -> None:
    """The new keys are the pure functions of the log's arrays: the link side rings after the end,
    the motor side (when the log has one) sets energy and deflection, SPARC is of the ee speed."""
    from trajsim.metrics.effort import energy, peak_torque, peak_torque_rate
    from trajsim.metrics.smoothness import path_speed, sparc
    from trajsim.metrics.vibration import overshoot, residual_vibration, settling_time

    dt, T, settle = 1e-3, 1.0, 0.5
    t = np.arange(0.0, T + settle + dt / 2, dt)
    h = np.array([0.5, -0.3])
    clipped = quintic(h, T, np.minimum(t, T))
    ref = _held_after(Sample(t, clipped.q, clipped.qd, clipped.qdd, clipped.qddd), T)
    ring = np.where(t >= T, 2e-3 * np.exp(-4.0 * (t - T)) * np.sin(2 * np.pi * 9 * (t - T)), 0.0)
    rigid = _log(ref)
    tau = np.column_stack([np.sin(3 * t), 2 * np.cos(5 * t)])
    path = np.column_stack([np.cos(ref.q[:, 0]), np.zeros(t.size), np.sin(ref.q[:, 0])])  # an arc
    q = ref.q - ring[:, None] * np.sign(h)  # past the goal first, in each joint's direction
    rigid = replace(rigid, q=q, tau=tau, ee_pos=path)
    kw = {"limits": JointLimits.unlimited(2), "planning_time_ms": 0.0, "duration_s": T}
    m = compute_metrics(reference=ref, log=rigid, settle_tolerance_rad=5e-4, reference_ee_pos=path, **kw)
    _check_shape(m)
    assert m["residual_vibration_rad"] == residual_vibration(t, ref.q, q, T) > 3e-3
    assert m["settling_time_s"] == settling_time(t, ref.q, q, T, 5e-4) > 0.1
    assert m["overshoot_rad"] == overshoot(t, ref.q, ref.qd, q, T) > 1e-3
    assert m["peak_torque_nm"] == peak_torque(tau) and m["peak_torque_rate_nm_s"] == peak_torque_rate(t, tau)
    assert m["energy_j"] == energy(t, tau, rigid.qd) and m["deflection_max_rad"] == 0.0
    assert m["sparc_ee_ref"] == m["sparc_ee_sim"] == sparc(path_speed(t, path), 1 / dt) < -1.0
    assert compute_metrics(reference=ref, log=rigid, **kw)["sparc_ee_ref"] is None  # no reference path
    loose = compute_metrics(reference=ref, log=rigid, **kw)["settling_time_s"]  # the default 1e-3 rad
    assert loose == settling_time(t, ref.q, q, T, 1e-3) < m["settling_time_s"]
    offset = compute_metrics(reference=ref, log=replace(rigid, q=q + 2e-3), **kw)
    assert offset["settling_time_s"] is None and offset["residual_vibration_rad"] == pytest.approx(
        m["residual_vibration_rad"])  # a steady 2 mrad error: never within 1 mrad, no extra vibration
    # An elastic log: the motor side lags the link by a known deflection and moves at its own speed.
    q_motor, qd_motor = q + 1e-3 * np.sin(t)[:, None], rigid.qd + 0.1
    elastic = replace(rigid, q_motor=q_motor, qd_motor=qd_motor)
    m2 = compute_metrics(reference=ref, log=elastic, **kw)
    assert m2["deflection_max_rad"] == pytest.approx(1e-3 * np.sin(t).max())
    assert m2["energy_j"] == energy(t, tau, qd_motor) != m["energy_j"]
    unset = replace(rigid, q_motor=None, qd_motor=None)  # None: a rigid arm
    assert compute_metrics(reference=ref, log=unset, **kw)["energy_j"] == m["energy_j"]


def test_sparc_of_the_ee_sees_a_ripple_just_under_its_cutoff_at_the_logs_rate() -> None:
    """SPARC sees the speed's spectrum below 10 Hz only, in Hz of the log's own rate: a 1 s bell
    of end-effector speed with a 30 % ripple at 9.5 Hz (just under the cutoff) reads as the SPARC
    of that exact speed at 1 kHz, the path's finite differences changing it by far less than 1e-3
    (read at a rate 10 % off, the ripple would sit past the cutoff and the value move by 0.03)."""
    from scipy.integrate import cumulative_trapezoid

    from trajsim.metrics.smoothness import sparc

    dt, T = 1e-3, 1.0
    t = np.arange(0.0, T + 0.5 + dt / 2, dt)

    def speed(x: np.ndarray) -> np.ndarray:
        bell = np.where(x < T, np.sin(np.pi * np.clip(x / T, 0.0, 1.0)) ** 2, 0.0)
        return bell * (1.0 + 0.3 * np.cos(2 * np.pi * 9.5 * x))

    fine = np.linspace(0.0, t[-1], 20 * (t.size - 1) + 1)
    x = cumulative_trapezoid(speed(fine), fine, initial=0.0)[::20]  # the path along x, to O(dt^2 / 400)
    path = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    clipped = quintic(np.array([0.5, -0.3]), T, np.minimum(t, T))
    ref = _held_after(Sample(t, clipped.q, clipped.qd, clipped.qdd, clipped.qddd), T)
    log = replace(_log(ref), ee_pos=path)
    m = compute_metrics(reference=ref, log=log, limits=JointLimits.unlimited(2), planning_time_ms=0.0,
                        duration_s=T, reference_ee_pos=path)  # fmt: skip
    exact = sparc(speed(t), 1.0 / dt)
    assert m["sparc_ee_sim"] == pytest.approx(exact, abs=1e-3)
    assert m["sparc_ee_ref"] == pytest.approx(exact, abs=1e-3)
