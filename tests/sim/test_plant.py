"""The realistic plant against physics: residual vibration, FIR nulls, friction, delay, lag, noise.

The one-link test arm (tests/sim/models/onelink) turns about a vertical axis (no gravity torque):
a 0.1 kg m^2 link on a 100 N m/rad gear behind a 100 kg m^2 rotor, so w = sqrt(K / I) = 31.62
rad/s and, under a stiff motor-side loop, the link obeys e'' + w^2 e = -q_ref'' about its reference.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from trajsim.limits import JointLimits
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.planners.polynomial import cubic, quintic
from trajsim.plant.config import PlantConfig, resolve_plant
from trajsim.plant.friction import gaz_friction
from trajsim.plant.loop import measurement_noise, quantise
from trajsim.plant.model import plant_model, prime_actuators
from trajsim.sim import ControllerConfig, load_robot, simulate
from trajsim.sim.robot import robot_mjspec
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

ONELINK = Path(__file__).resolve().parent / "models" / "onelink" / "robot.toml"
W = np.sqrt(100.0 / 0.1)  # rad/s: the test arm's gear stiffness over its link inertia
H = 0.5  # rad: every test move's height
STIFF = ControllerConfig("computed_torque", kp=1e4, kd=200.0)  # the motor follows closely


@pytest.fixture(scope="module")
def onelink():
    return load_robot(str(ONELINK))


def plant_of(robot, table: dict, timestep_s: float = 0.001) -> PlantConfig | None:
    return resolve_plant(
        table,
        robot.spec.plant,
        dof=robot.dof,
        timestep_s=timestep_s,
        where="test.toml",
        robot_where=str(ONELINK),
    )


def analytic_residual(traj, w: float) -> float:
    """R = |int_0^T q''(t) exp(-i w t) dt| / w by adaptive quadrature between the breakpoints."""
    T = traj.duration
    breaks = [float(b) for b in np.asarray(traj.breakpoints) if 0.0 < b < T]

    def acc(t: float) -> float:
        return float(traj.sample(np.array([t])).qdd[0, 0])

    re = quad(lambda t: acc(t) * np.cos(w * t), 0.0, T, points=breaks or None, limit=200, epsabs=1e-13)[0]
    im = quad(lambda t: -acc(t) * np.sin(w * t), 0.0, T, points=breaks or None, limit=200, epsabs=1e-13)[0]
    return abs(complex(re, im)) / w


def simulated_residual(robot, traj, plant) -> float:
    """Half the peak-to-peak of link minus reference from 0.2 s after the move (the motor has settled)."""
    log = simulate(robot, traj, STIFF, duration_s=traj.duration + 1.2, plant=plant)
    after = log.t > traj.duration + 0.2
    e = log.q[after, 0] - log.q_ref[after, 0]
    return 0.5 * float(e.max() - e.min())


def double_s_move(robot, t1: float, t2: float, t3: float):
    """The double-S of height H whose moving averages last t1 = h/vmax, t2 = vmax/amax, t3 = amax/jmax."""
    vmax = H / t1
    amax = vmax / t2
    lim = robot.limits
    limits = JointLimits(
        lim.position_lower,
        lim.position_upper,
        np.array([vmax]),
        np.array([amax]),
        np.array([amax / t3]),
        lim.torque,
    )
    traj = double_s(JointTask(np.array([[0.0], [H]])), limits)
    assert traj.duration == pytest.approx(t1 + t2 + t3, rel=1e-9)  # the FIR form's duration
    return traj


def test_residual_vibration_matches_the_analytic_amplitude(onelink):
    """Within 5 %; measured about -0.8 % for all three, MuJoCo's semi-implicit Euler step
    (which shrinks a ringing's position amplitude by about w h / 4 = 0.79 % at 1 ms; -0.42 %
    at 0.5 ms, -0.24 % at 0.25 ms)."""
    plant = plant_of(onelink, {"preset": "realistic"})
    task = JointTask(np.array([[0.0], [H]]), np.array([0.0, 1.0]))
    moves = {
        "cubic": cubic(task, onelink.limits),
        "quintic": quintic(task, onelink.limits),
        "double_s": double_s_move(onelink, 1.0, 0.45, 0.13),
    }
    errors = {}
    for name, traj in moves.items():
        expected = analytic_residual(traj, W)
        errors[name] = simulated_residual(onelink, traj, plant) / expected - 1.0
    assert max(abs(e) for e in errors.values()) < 0.05, errors


def test_analytic_residual_of_a_double_s_is_the_fir_product(onelink):
    """Biagiotti & Melchiorri 2012: R = h |sinc(w T1/2) sinc(w T2/2) sinc(w T3/2)| for the double-S."""
    t1, t2, t3 = 1.0, 0.45, 0.13
    traj = double_s_move(onelink, t1, t2, t3)
    fir = H * abs(np.prod([np.sinc(W * t / 2.0 / np.pi) for t in (t1, t2, t3)]))
    assert analytic_residual(traj, W) == pytest.approx(fir, rel=1e-6)


def test_double_s_with_t3_at_the_period_leaves_no_residual(onelink):
    """T3 = 2 pi / w puts a null of the FIR filter on the mode: <= 5 % of the T3 = pi / w move's."""
    plant = plant_of(onelink, {"preset": "realistic"})
    null = simulated_residual(onelink, double_s_move(onelink, 1.0, 0.45, 2 * np.pi / W), plant)
    half = simulated_residual(onelink, double_s_move(onelink, 1.0, 0.45, np.pi / W), plant)
    assert half > 1e-4  # the comparison move does ring
    assert null <= 0.05 * half, (null, half)


def constant_velocity(v: float, T: float) -> PiecewisePolynomial:
    c = np.zeros((2, 1, 1))
    c[0, 0, 0], c[1, 0, 0] = v, 0.0
    return PiecewisePolynomial([0.0, T], c)


@pytest.mark.parametrize("v", [0.5, -0.5, 2.0])
def test_friction_at_constant_velocity_equals_the_model(onelink, v):
    """Once the arm glides at v, the applied torque is the friction torque: the model's value."""
    ctl = ControllerConfig("computed_torque", kp=400.0, kd=40.0)
    phi = np.array([onelink.spec.plant["identified_friction"][k] for k in ("phi1", "phi2", "phi3")])
    cases = {
        "identified": (plant_of(onelink, {"friction": "identified"}), gaz_friction(np.array([v]), phi)[0]),
        "coulomb": (plant_of(onelink, {"coulomb": 0.3, "viscous": 0.2}), 0.3 * np.sign(v) + 0.2 * v),
    }
    for name, (plant, expected) in cases.items():
        log = simulate(onelink, constant_velocity(v, 2.0), ctl, duration_s=2.0, plant=plant)
        steady = log.tau[log.t > 1.5, 0]  # 1.5 s = 30 time constants of the 40 1/s loop
        assert abs(float(steady.mean()) - expected) < 1e-6 + 1e-4 * abs(expected), (
            name,
            steady.mean(),
            expected,
        )


def test_gaz_friction_is_the_published_sigmoid():
    """Zero at rest; the asymmetric plateaus phi1 (1 - s0) and -phi1 s0, s0 = 1 / (1 + exp(-phi2 phi3))."""
    phi = np.array([[0.54615], [5.1181], [0.039533]])
    s0 = 1.0 / (1.0 + np.exp(-phi[1] * phi[2]))
    assert gaz_friction(np.zeros(1), phi) == pytest.approx(0.0, abs=1e-15)
    assert gaz_friction(np.array([50.0]), phi) == pytest.approx(phi[0] * (1 - s0), rel=1e-9)
    assert gaz_friction(np.array([-50.0]), phi) == pytest.approx(-phi[0] * s0, rel=1e-9)


def open_loop(delay_s: float, onelink, extra: dict | None = None):
    """pid_feedforward with zero gains: the applied torque is the feed-forward alone."""
    ctl = ControllerConfig("pid_feedforward", kp=0.0, kd=0.0)
    table = {"joint_stiffness": 100.0, "motor_inertia": 100.0, "control_delay_s": delay_s, **(extra or {})}
    traj = cubic(JointTask(np.array([[0.0], [H]]), np.array([0.0, 0.3])), onelink.limits)
    return simulate(onelink, traj, ctl, duration_s=0.4, plant=plant_of(onelink, table))


@pytest.mark.parametrize("extra", [{}, {"encoder_resolution": 1e-9}], ids=["rollout", "per-step loop"])
def test_a_delay_shifts_the_applied_torque_by_exactly_its_steps(onelink, extra):
    base = open_loop(0.0, onelink, extra)
    for steps in (1, 7):
        late = open_loop(steps * 0.001, onelink, extra)
        np.testing.assert_array_equal(late.tau[steps:], base.tau[:-steps])
        np.testing.assert_array_equal(late.tau[:steps], np.repeat(base.tau[:1], steps, axis=0))  # primed


def test_a_drives_feedforward_is_held_between_control_samples(onelink):
    """pid_feedforward with zero gains at a 250 Hz control rate (4 physics steps a sample): the
    applied torque is the feed-forward sampled at each control instant and held (a zero-order
    hold), i.e. the every-step run's torque at step k - k mod 4."""
    every = open_loop(0.0, onelink)
    held = open_loop(0.0, onelink, {"control_rate_hz": 250.0})
    k = np.arange(held.tau.shape[0])
    np.testing.assert_array_equal(held.tau[:, 0], every.tau[k - k % 4, 0])
    assert np.unique(held.tau[:, 0]).size > 10  # and the feed-forward does vary


def test_lag_is_the_exact_first_order_response(onelink):
    """filterexact: after a command step u the torque is u + (tau0 - u) exp(-t / T), to rounding."""
    plant = plant_of(onelink, {"actuator_lag_s": 0.004})
    model = plant_model(robot_mjspec(onelink.spec), onelink.model, onelink.spec.joint_names, plant, 0.001)
    data = mujoco.MjData(model)
    prime_actuators(model, data, np.array([2.0]))
    tau = []
    for _ in range(20):
        data.ctrl[0] = 5.0
        mujoco.mj_step(model, data)
        tau.append(data.qfrc_actuator[0])
    k = np.arange(20)
    np.testing.assert_allclose(tau, 5.0 + (2.0 - 5.0) * np.exp(-k * 0.001 / 0.004), rtol=1e-12)


def test_noise_has_the_configured_statistics_and_follows_the_seed():
    plant = PlantConfig(noise_position=2e-4, noise_velocity=3e-2)
    n = 20000
    pos, vel = measurement_noise(plant, n, 2, seed=5)
    tol = 4.0 / np.sqrt(2 * n)  # 4 sigma of a sample std's relative error
    assert np.std(pos, axis=0) == pytest.approx([2e-4, 2e-4], rel=tol)
    assert np.std(vel, axis=0) == pytest.approx([3e-2, 3e-2], rel=tol)
    assert abs(float(np.mean(pos))) < 4 * 2e-4 / np.sqrt(2 * n)
    np.testing.assert_array_equal(measurement_noise(plant, n, 2, seed=5)[0], pos)
    assert not np.array_equal(measurement_noise(plant, n, 2, seed=6)[0], pos)


def test_noise_reaches_the_controller_as_configured(onelink):
    """pd_gravity holding still: the torque is -kp n_q - kd n_qd, std sqrt(kp^2 s_q^2 + kd^2 s_v^2)."""
    sq, sv, kp, kd = 1e-4, 1e-2, 400.0, 40.0
    plant = plant_of(onelink, {"sensor_noise": {"position": sq, "velocity": sv}})
    ctl = ControllerConfig("pd_gravity", kp=kp, kd=kd)
    hold = constant_velocity(0.0, 1.0)
    log = simulate(onelink, hold, ctl, duration_s=4.0, plant=plant, seed=1)
    n = log.tau.shape[0]
    assert np.std(log.tau) == pytest.approx(np.hypot(kp * sq, kd * sv), rel=4.0 / np.sqrt(2 * n))
    again = simulate(onelink, hold, ctl, duration_s=4.0, plant=plant, seed=1)
    np.testing.assert_array_equal(again.tau, log.tau)


def test_quantise_rounds_to_the_nearest_count():
    q = np.linspace(-1.0, 1.0, 1001)
    out = quantise(q, 0.003)
    np.testing.assert_allclose(out / 0.003, np.round(out / 0.003), atol=1e-9)
    assert np.max(np.abs(out - q)) <= 0.0015 + 1e-12
    assert quantise(q, 0.0) is q


def test_sample_and_hold_and_torque_rate_limit(onelink):
    traj = cubic(JointTask(np.array([[0.0], [H]]), np.array([0.0, 0.5])), onelink.limits)
    ctl = ControllerConfig("computed_torque", kp=400.0, kd=40.0)
    held = simulate(onelink, traj, ctl, duration_s=0.6, plant=plant_of(onelink, {"control_rate_hz": 250.0}))
    k = np.arange(held.tau.shape[0])
    np.testing.assert_array_equal(held.tau[:, 0], held.tau[k - k % 4, 0])  # 4 physics steps per sample
    assert np.unique(held.tau[:, 0]).size > 100  # and it does control
    rate = 2000.0
    limited = simulate(
        onelink, traj, ctl, duration_s=0.6, plant=plant_of(onelink, {"torque_rate_limit": rate})
    )
    free = simulate(onelink, traj, ctl, duration_s=0.6)
    assert np.max(np.abs(np.diff(free.tau[:, 0]))) > 10 * rate * 0.001  # the cubic's start asks for a jump
    assert np.max(np.abs(np.diff(limited.tau[:, 0]))) <= rate * 0.001 * (1 + 1e-9)


def test_fast_path_and_per_step_loop_agree(onelink, monkeypatch):
    """The rollout (MuJoCo-native plant) and the Python loop simulate the same plant alike."""
    ctl = ControllerConfig("pid_feedforward", kp=2000.0, kd=100.0, ki=50.0)
    table = {"joint_stiffness": 100.0, "motor_inertia": 100.0, "control_delay_s": 0.003}
    table |= {"actuator_lag_s": 0.002, "coulomb": 0.4, "viscous": 0.3}
    plant = plant_of(onelink, table)
    traj = quintic(JointTask(np.array([[0.0], [H]]), np.array([0.0, 0.5])), onelink.limits)
    fast = simulate(onelink, traj, ctl, duration_s=0.8, plant=plant)
    monkeypatch.setattr(PlantConfig, "per_step", property(lambda self: True))  # force the loop
    slow = simulate(onelink, traj, ctl, duration_s=0.8, plant=plant)
    for name in ("q", "qd", "q_motor", "qd_motor", "tau"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-9, err_msg=name)


def test_rigid_log_has_motor_side_equal_to_link_side(onelink):
    log = simulate(onelink, constant_velocity(0.1, 0.2), STIFF, duration_s=0.2)
    assert log.q_motor is log.q and log.qd_motor is log.qd


def test_plant_loop_keeps_body_poses_at_the_pose_rate(onelink):
    """The realistic plant's per-step loop keeps the same rows of body poses as the rigid one."""
    plant = plant_of(onelink, {"sensor_noise": {"position": 1e-4, "velocity": 1e-2}})
    ctl = ControllerConfig("pd_gravity", kp=400.0, kd=40.0)
    hold = constant_velocity(0.0, 1.0)
    every = simulate(onelink, hold, ctl, duration_s=0.2, plant=plant, seed=1)
    kept = simulate(onelink, hold, ctl, duration_s=0.2, plant=plant, seed=1, pose_rate_hz=100.0)
    np.testing.assert_array_equal(kept.body_rows, np.arange(0, 201, 10))
    np.testing.assert_array_equal(kept.body_pos, every.body_pos[kept.body_rows])
    np.testing.assert_array_equal(kept.tau, every.tau)


SENSED = [{"link_sensing": True}, {"sensor_noise": {"position": 1e-4, "velocity": 1e-2}}]


@pytest.mark.parametrize("sensing", SENSED, ids=["link_sensing", "noise"])
@pytest.mark.parametrize("ki", [0.0, 50.0])
def test_pid_plugin_acts_on_the_sensed_state(sensing, ki):
    """The plugin reads the true motor hinge, so the loop moves its setpoint by (true - sensed):
    its run must equal the textbook PID computed in Python on the sensed state (the path a
    torque-rate limit takes, here one never reached), with the link side or noise sensed. Flipping
    the sign of that shift in `trajsim.plant.loop` fails every case."""
    panda = load_robot("panda")  # where: the error text's file, unused here
    table = {"preset": "realistic", "actuator_lag_s": 0.0, "control_delay_s": 0.0, **sensing}

    def plant(limit: float) -> PlantConfig:
        with_limit = {**table, "torque_rate_limit": limit}
        return resolve_plant(with_limit, panda.spec.plant, dof=7, timestep_s=0.001, where="t", robot_where="")

    plugin, in_loop = plant(0.0), plant(1e12)
    ctl = ControllerConfig("pid_feedforward", kp=400.0, kd=40.0, ki=ki)
    q0 = panda.home
    task = JointTask(np.array([q0, q0 + 0.2]), np.array([0.0, 0.5]))
    ref = quintic(task, panda.limits)
    a = simulate(panda, ref, ctl, duration_s=1.0, plant=plugin, seed=3)
    b = simulate(panda, ref, ctl, duration_s=1.0, plant=in_loop, seed=3)
    assert np.abs(a.q - a.q_ref).max() > 1e-4  # the run tracks with an error to compare
    np.testing.assert_allclose(a.q, b.q, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("kind", ["servo", "joint_impedance", "computed_torque", "pd_gravity"])
def test_a_diverging_step_on_the_realistic_plant_ends_the_log_before_it(kind):
    """A one-step push too strong for MuJoCo in step k: every per-step plant loop (the servo's lean
    drive loop, the general loop of the others) keeps rows 0 .. k-1, finite, and says why."""
    from trajsim.sim import Push

    panda = load_robot("panda")
    plant = resolve_plant({"preset": "realistic"}, panda.spec.plant, dof=7, timestep_s=0.001, where="t",
                          robot_where="")  # fmt: skip
    ref = PiecewisePolynomial([0.0, 0.3], np.zeros((1, 1, 7)) + panda.home)
    gains = {} if kind in ("servo", "joint_impedance") else {"kp": 400.0, "kd": 40.0}
    k = 123
    push = Push("link7", (0.0, 0.0, 1e300), start_s=k * 0.001, duration_s=0.001)
    ctl = ControllerConfig(kind, **gains)
    log = simulate(panda, ref, ctl, duration_s=0.3, plant=plant, disturbances=[push])
    assert log.diverged and log.diverged_at == pytest.approx(k * 0.001) and "mjWARN_BAD" in log.divergence
    assert log.steps == k and np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.tau))
