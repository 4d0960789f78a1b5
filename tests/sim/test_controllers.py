"""The controllers real arms run (`servo`, `joint_impedance`) against independent references.

Servo: on a rigid one-link arm its closed loop is a linear system whose response scipy gives;
on the realistic Panda the links ring at the motors-held modes (scipy's generalised eigenvalues
of the gear stiffness and MuJoCo's link-side mass matrix).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from trajsim.plant.config import resolve_plant
from trajsim.plant.model import plant_index, plant_model
from trajsim.sim import ControllerConfig, load_robot, simulate
from trajsim.sim.disturbances import Push
from trajsim.sim.robot import robot_mjspec
from trajsim.sim.servo import servo_gains
from trajsim.trajectory import PiecewisePolynomial

ONELINK = Path(__file__).resolve().parent / "models" / "onelink" / "robot.toml"
J_ONELINK = 100.0 + 0.1  # kg m^2: rotor (armature) plus link about the vertical axis


@pytest.fixture(scope="module")
def onelink():
    return load_robot(str(ONELINK))


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def plant_of(robot, table: dict, timestep_s: float = 0.001):
    where = str(robot.spec.sidecar)
    return resolve_plant(
        table, robot.spec.plant, dof=robot.dof, timestep_s=timestep_s, where="test.toml", robot_where=where
    )


def hold(q: np.ndarray, T: float) -> PiecewisePolynomial:
    """The reference that stays at `q` for `T` s."""
    return PiecewisePolynomial([0.0, T], np.asarray(q, dtype=float).reshape(1, 1, -1))


def cubic_move(q0: np.ndarray, q1: np.ndarray, T: float) -> PiecewisePolynomial:
    """Rest to rest in `T` s on a cubic: its acceleration steps at both ends, exciting every mode."""
    h = q1 - q0
    c = np.zeros((4, 1, q0.size))
    c[0, 0], c[1, 0], c[3, 0] = -2 * h / T**3, 3 * h / T**2, q0
    return PiecewisePolynomial([0.0, T], c)


@pytest.mark.parametrize("ki", [0.0, 2.0e5], ids=["P-P (2nd order)", "P-PI (3rd order)"])
def test_servo_on_a_rigid_link_is_the_linear_cascade(onelink, ki):
    """A step torque d on the held link: J e'' + Kv e' + (Kv Kp + Ki) e + Ki Kp int e = -d, the
    cascade's error response, from scipy's `lti.step`; within 1 % of its peak at a 0.2 ms step."""
    h, d, t0 = 2e-4, 500.0, 0.05
    kp, kv = 30.0, J_ONELINK * 120.0  # a 120 rad/s velocity loop, a 30 rad/s position loop
    ctl = ControllerConfig("servo", kp=kp, kd=kv, ki=ki)
    push = Push("link", (0.0, 0.0, 0.0), t0, 1.0, torque_nm=(0.0, 0.0, d))
    log = simulate(onelink, hold([0.0], 0.5), ctl, duration_s=0.5, disturbances=[push], timestep_s=h)
    error = (log.q_ref - log.q)[:, 0]
    system = scipy.signal.lti([-d, 0.0], [J_ONELINK, kv, kv * kp + ki, ki * kp])
    k0 = int(np.ceil(t0 / h - 1e-9))
    t = log.t[k0:] - log.t[k0]
    _, expected = system.step(T=t)
    peak = np.abs(expected).max()
    assert peak > 5e-4  # the push does move the link
    np.testing.assert_allclose(error[k0:], expected, rtol=0.0, atol=0.01 * peak)
    assert np.abs(error[:k0]).max() < 1e-12  # at rest on the reference before it


def test_servo_default_gains_follow_the_rule(panda):
    """Realistic Panda: T_d = 1 ms delay + 1 ms lag + 0.5 ms, omega_v = (pi / 3) / T_d = 419 rad/s,
    Kv = B omega_v on the rotor inertia B, Kp = omega_v / 4, Ki = Kv omega_v / 40; the ideal arm's
    loop is held to omega_v h = 0.5 and drives rotor and link (M_ii at home)."""
    plant = plant_of(panda, {"preset": "realistic"})
    kp, kv, ki = servo_gains(panda, ControllerConfig("servo"), plant, 0.001)
    w = (np.pi / 3) / 0.0025
    B = np.array(panda.spec.plant["motor_inertia"])
    np.testing.assert_allclose(kv, B * w, rtol=1e-12)
    np.testing.assert_allclose(kp, w / 4, rtol=1e-12)
    np.testing.assert_allclose(ki, B * w * w / 40, rtol=1e-12)
    kp, kv, _ = servo_gains(panda, ControllerConfig("servo", kp=7.0), None, 0.001)
    data = panda.home_data()
    M = np.zeros((panda.model.nv, panda.model.nv))
    mujoco.mj_fullM(panda.model, data, M)
    np.testing.assert_allclose(kv, np.diag(M) * 500.0, rtol=1e-12)
    np.testing.assert_array_equal(kp, np.full(7, 7.0))  # a gain given is kept


@pytest.mark.parametrize("pose", ["home", "goal"])
def test_servo_default_gains_hold_every_mode_stable(panda, pose):
    """The linearised closed loop (`closed_loop_modes`) of the default servo on the realistic Panda
    damps every mode, at the ready pose and at the shipped realistic scenarios' goal: an integrator
    corner at omega_v / 10 gave the goal's 7.2 Hz first mode damping -0.007 (a run away)."""
    from trajsim.sim.modes import closed_loop_modes

    q = panda.home if pose == "home" else np.array([0.8, -0.3, 0.4, -1.8, 0.3, 1.9, 0.2])
    modes = closed_loop_modes(panda, "realistic", "servo", q)
    assert modes.damping_ratio.min() > 0.01, modes.damping_ratio[:3]
    assert np.all(modes.real_poles < 0.0)


def motors_held_first_mode_hz(robot, plant, q: np.ndarray) -> float:
    """The first mode with the motors held at `q`: generalised eigenvalues of diag(K) and the
    link-side mass matrix (the deflection hinges' block of MuJoCo's mass matrix)."""
    model = plant_model(robot_mjspec(robot.spec), robot.model, robot.spec.joint_names, plant, 0.001)
    index = plant_index(model, robot.spec.joint_names)
    data = mujoco.MjData(model)
    data.qpos[index.motor_qpos] = q
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    dd = np.arange(model.nv)[index.defl_dof]
    w2 = scipy.linalg.eigh(np.diag(plant.joint_stiffness), M[np.ix_(dd, dd)], eigvals_only=True)
    return float(np.sqrt(w2.min()) / (2 * np.pi))


def test_realistic_panda_under_servo_rings_at_the_motors_held_mode(panda):
    """After a cubic move to the ready pose, the link-side error's spectrum peaks within 15 % of
    the motors-held first mode (9.83 Hz; measured 8.6 Hz: the servo holds the motors with a finite
    stiffness, which lowers it)."""
    plant = plant_of(panda, {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0})
    expected = motors_held_first_mode_hz(panda, plant, panda.home)
    assert expected == pytest.approx(9.84, abs=0.02)
    q0 = panda.home - np.array([0.5, 0.3, -0.3, 0.4, 0.3, -0.3, 0.3])
    T = 0.6
    log = simulate(
        panda, cubic_move(q0, panda.home, T), ControllerConfig("servo"), duration_s=T + 4.0, plant=plant
    )
    assert not log.diverged
    after = log.t > T + 0.02
    raw = (log.q_ref - log.q)[after]
    e = (raw - raw.mean(axis=0)) * np.hanning(raw.shape[0])[:, None]
    n = 1 << 16  # zero-padded: a peak read to 0.015 Hz
    power = (np.abs(np.fft.rfft(e, n=n, axis=0)) ** 2).sum(axis=1)
    freq = np.fft.rfftfreq(n, log.t[1] - log.t[0])
    band = freq > 2.0  # the ringing, above the motor loop's slow recovery (its integrator's 1.7 Hz)
    peak = float(freq[band][np.argmax(power[band])])
    assert peak == pytest.approx(expected, rel=0.15), (peak, expected)
    assert np.abs(raw - raw.mean(axis=0)).max() > 1e-5  # it does ring (measured 5e-4 after the move)


def test_an_online_reference_gets_the_servos_motor_reference_of_a_sampled_one(panda):
    """The motor reference is one rule on both paths (`servo.motor_angle`: the gears' static sag
    only): the same cubic fed online, row by row through the plant loop, rings as the sampled one
    does. Measured within 0.6 % of the ringing's peak (the online path leaves the sag's rate out of
    its feed-forward); a loop that still added the dynamic deflection K^-1 (M qdd + c) was 91 % off."""
    from test_sim import Replay

    plant = plant_of(panda, {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0})
    q0 = panda.home - np.array([0.5, 0.3, -0.3, 0.4, 0.3, -0.3, 0.3])
    T = 0.6
    ref = cubic_move(q0, panda.home, T)
    servo = ControllerConfig("servo")
    runs = [simulate(panda, r, servo, duration_s=T + 1.0, plant=plant) for r in (ref, Replay(ref))]
    after = runs[0].t > T
    sampled, online = ((log.q_ref - log.q)[after] for log in runs)
    assert np.abs(sampled).max() > 1e-4  # it rings
    assert np.abs(online - sampled).max() <= 0.05 * np.abs(sampled).max()


def test_servo_ignores_the_user_torque_rate_limit(panda):
    """libfranka's 1000 N m/s rule is for user torque commands; a drive's own torque may move faster
    (a cubic's acceleration step asks for a torque step), while computed_torque keeps within it."""
    plant = plant_of(panda, {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0})
    q0 = panda.home - 0.3
    ref = cubic_move(q0, panda.home, 0.6)
    rates = {}
    for kind in ("servo", "computed_torque"):
        log = simulate(panda, ref, ControllerConfig(kind), duration_s=0.8, plant=plant)
        rates[kind] = float(np.abs(np.diff(log.tau, axis=0)).max() / 0.001)
    assert rates["servo"] > 2000.0 and rates["computed_torque"] <= 1000.0 * (1 + 1e-6), rates


def test_servo_holds_the_link_on_the_reference_under_gravity(panda):
    """The motor reference carries the gear's deflection K^-1 tau_link: at rest the link (not the
    motor) sits on the reference, the motor off it by the spring's sag."""
    plant = plant_of(panda, {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0})
    log = simulate(panda, hold(panda.home, 1.0), ControllerConfig("servo"), duration_s=1.0, plant=plant)
    assert np.abs(log.q[-1] - panda.home).max() < 5e-5
    assert np.abs(log.q_motor[-1] - panda.home).max() > 1e-3  # the gear does sag


QUIET = {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0}  # noise off, for exact checks


def test_joint_impedance_holds_the_link_on_the_reference_under_gravity(panda):
    """At rest K (theta_d - theta) = g_true(q) - g(q): with the model right the link sits on the
    reference (the gear's sag, about 2 mrad at the shoulder, is in the motor reference)."""
    plant = plant_of(panda, QUIET)
    ctl = ControllerConfig("joint_impedance")
    log = simulate(panda, hold(panda.home, 2.0), ctl, duration_s=2.0, plant=plant)
    assert np.abs(log.q[-1] - panda.home).max() < 1e-7
    assert np.abs(log.q_motor[-1] - panda.home).max() > 1e-3


def test_joint_impedance_yields_to_an_unmodelled_payload_by_its_two_springs(panda):
    """A payload the model does not know: at rest q_d - q = (K^-1 + K_gear^-1) (g_true - g) at the
    measured q (MuJoCo's gravity of the arm with and without it), within 2 %."""
    from trajsim.sim.disturbances import Payload, add_payloads

    plant = plant_of(panda, QUIET)
    payload = Payload("link7", 2.0, (0.0, 0.0, 0.1))
    ctl = ControllerConfig("joint_impedance")
    log = simulate(panda, hold(panda.home, 3.0), ctl, duration_s=3.0, plant=plant, disturbances=[payload])
    q = log.q[-1]

    def g(model) -> np.ndarray:
        data = mujoco.MjData(model)
        data.qpos[panda.qpos_adr] = q
        mujoco.mj_forward(model, data)
        return data.qfrc_bias[panda.dof_adr].copy()

    delta_g = g(add_payloads(panda.model, [payload])) - g(panda.model)
    k = np.array([3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0])  # libfranka's
    expected = (1.0 / k + 1.0 / plant.joint_stiffness) * delta_g
    assert np.abs(expected).max() > 1e-3  # the payload does pull
    np.testing.assert_allclose(panda.home - q, expected, rtol=0.0, atol=0.02 * np.abs(expected).max())


def test_joint_impedance_default_damping_is_critical_for_the_joints_mass_and_rotor(onelink):
    """The rigid one-link arm (rotor B = 100 plus link 0.1 kg m^2: the motor appears as B itself,
    no torque loop on a rigid joint) with K = 1000 N m/rad and the default D = 2 sqrt(K (M_ii + B)):
    a constant torque F on the link from t = 0 moves it as the critically damped
    x = (F / K)(1 - (1 + w t) e^(-w t)), w = sqrt(K / J), to within w h (semi-implicit Euler's
    error at step h) of F / K."""
    k, force, T = 1000.0, 10.0, 4.0
    push = Push("link", (0.0, 0.0, 0.0), 0.0, T + 1.0, torque_nm=(0.0, 0.0, force))
    ctl = ControllerConfig("joint_impedance", kp=k)
    log = simulate(onelink, hold([0.0], T), ctl, duration_s=T, disturbances=[push])
    w = np.sqrt(k / J_ONELINK)
    x = (force / k) * (1.0 - (1.0 + w * log.t) * np.exp(-w * log.t))
    np.testing.assert_allclose(log.q[:, 0], x, rtol=0.0, atol=w * 0.001 * force / k)


def test_joint_impedance_motor_reference_rate_carries_the_gears_sag_rate(panda):
    """The damping acts on thetad_d = d/dt (q_d + K_gear^-1 g(q_d)) (Ott et al.'s static
    equivalence, differentiated): the damping's share of the law's reference part, D thetad_d, is
    D (qd_d + K_gear^-1 dg/dq qd_d), with g MuJoCo's gravity torque and dg/dq by central differences
    in q (not the control step's time differences), to 1 % of the sag's largest rate."""
    from dataclasses import replace

    from trajsim.sim.joint_impedance import impedance_plan
    from trajsim.sim.log import reference_samples

    plant = plant_of(panda, QUIET)
    plan = impedance_plan(panda, panda.model, ControllerConfig("joint_impedance"), plant, 0.001)
    ref = reference_samples(cubic_move(panda.home - 0.4, panda.home + 0.3, 1.0), np.arange(1001) * 0.001)
    q, qd, qdd = ref
    rate = (plan.reference_share(panda, q, qd, qdd) - replace(plan, damping=0.0 * plan.damping)
            .reference_share(panda, q, qd, qdd)) / plan.damping  # fmt: skip
    data = mujoco.MjData(panda.model)

    def g(x: np.ndarray) -> np.ndarray:
        data.qpos[panda.qpos_adr], data.qvel[:] = x, 0.0
        mujoco.mj_forward(panda.model, data)
        return data.qfrc_bias[panda.dof_adr].copy()

    def dg_dq(x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
        return np.column_stack([(g(x + eps * e) - g(x - eps * e)) / (2 * eps) for e in np.eye(panda.dof)])

    sag_rate = np.array([dg_dq(qk) @ vk for qk, vk in zip(q, qd, strict=True)]) / plant.joint_stiffness
    assert np.abs(sag_rate).max() > 1e-3  # the sag does change along the move
    np.testing.assert_allclose(rate, qd + sag_rate, rtol=0.0, atol=0.01 * np.abs(sag_rate).max())


def motor_frequency(onelink, ratio: float) -> tuple[float, float]:
    """(measured, predicted) rad/s of the one-link motor's free oscillation under an undamped motor
    impedance K = 100 N m/rad with the torque loop's apparent inertia `ratio` B: measured from the
    motor angle's zero crossings, predicted by scipy's eigenvalues of the motor-gear-link chain."""
    plant = plant_of(onelink, {"preset": "realistic"})  # K_gear 100, B 100, link 0.1, no lag or delay
    ctl = ControllerConfig("joint_impedance", kp=100.0, kd=0.0, inertia_ratio=ratio)
    push = Push("link", (0.0, 0.0, 0.0), 0.0, 0.2, torque_nm=(0.0, 0.0, 20.0))
    log = simulate(onelink, hold([0.0], 12.0), ctl, duration_s=12.0, plant=plant, disturbances=[push])
    theta = log.q_motor[log.t > 0.5, 0]
    t = log.t[log.t > 0.5]
    theta = theta - theta.mean()
    s = np.flatnonzero(np.sign(theta[1:]) != np.sign(theta[:-1]))
    crossings = t[s] - theta[s] * (t[s + 1] - t[s]) / (theta[s + 1] - theta[s])
    measured = np.pi / np.diff(crossings).mean()
    k, kg, b, link = 100.0, 100.0, 100.0 * ratio, 0.1
    w2 = scipy.linalg.eigh(np.array([[k + kg, -kg], [-kg, kg]]), np.diag([b, link]), eigvals_only=True)
    return measured, float(np.sqrt(w2.min()))


def test_the_torque_loop_makes_the_motor_appear_with_inertia_b_theta(onelink):
    """u = B B_theta^-1 u_theta + (I - B B_theta^-1) tau_J: the closed loop rings as if the rotor were
    B_theta, so a quarter of B doubles its frequency (sqrt(B / B_theta)); each within 1 % of the
    eigenvalue of the chain with rotor B_theta."""
    full, full_expected = motor_frequency(onelink, 1.0)
    quarter, quarter_expected = motor_frequency(onelink, 0.25)
    assert full == pytest.approx(full_expected, rel=0.01)
    assert quarter == pytest.approx(quarter_expected, rel=0.01)
    assert quarter / full == pytest.approx(2.0, rel=0.01)


def test_the_lean_drive_loop_is_the_general_loop(panda):
    """Servo on the whole realistic preset runs `trajsim.plant.drive_loop` (noise folded into the
    command rows ahead); the general `plant_loop` on the same model, reference and seed gives the
    same run to rounding."""
    from trajsim.plant.loop import plant_loop
    from trajsim.plant.run import _motor_commands
    from trajsim.sim.log import reference_samples
    from trajsim.sim.pid_rollout import pid_variant
    from trajsim.sim.servo import servo_as_pid

    plant = plant_of(panda, {"preset": "realistic"})
    ref = cubic_move(panda.home - 0.2, panda.home, 0.5)
    fast = simulate(panda, ref, ControllerConfig("servo"), duration_s=0.7, plant=plant, seed=5)
    plant = type(plant)(**{**plant.__dict__, "torque_rate_limit": None})  # as `simulate` runs a servo
    pid, model, stiffness = servo_as_pid(panda, panda.model, ControllerConfig("servo"), plant, 0.001)
    variant = pid_variant(panda, pid, 0.001, plant)
    n = fast.t.size
    samples = reference_samples(ref, np.arange(n) * 0.001)
    kd = pid.gains(7)[1]
    ff, setpoint = _motor_commands(panda, model, samples, kd, stiffness, 0.001)
    index = plant_index(variant.model, panda.spec.joint_names)
    general = plant_loop(
        panda, variant.model, model, index, plant, pid, variant.pids, samples, ref, None, n, 0.001, 5, ff,
        np.arange(n), setpoint=setpoint, stiffness=stiffness,
    )  # fmt: skip
    np.testing.assert_allclose(fast.q, general["q"], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(fast.tau, general["tau"], rtol=0.0, atol=1e-9)


SCENARIO = """
[robot]
model = "{robot}"
[controller]
kind = "{kind}"
{gains}
{plant}
[task]
waypoints = [{q0}, {q1}]
times = [0.0, 0.5]
[[planners]]
kind = "quintic"
"""


def validate(tmp_path, kind: str, gains: str = "", plant: str = "", robot: str = "panda"):
    """(exit code, [scenario path, *stderr lines]) of `trajsim validate` on a one-planner scenario."""
    import contextlib
    import io

    from trajsim.cli import main

    q0 = [float(q) for q in load_robot(robot).home]
    q1 = [q + 0.1 for q in q0]
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(robot=robot, kind=kind, gains=gains, plant=plant, q0=q0, q1=q1))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["validate", str(path)])
    return code, [str(path), *err.getvalue().splitlines()]


BAD_CONTROLLERS = [
    ("servo", "kp = -1.0", "", "panda", "controller.kp"),
    ("servo", "kd = nan", "", "panda", "controller.kd"),
    ("servo", "ki = [1.0, 2.0]", "", "panda", "controller.ki"),
    ("joint_impedance", "kp = [3000.0, -1.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0]", "", "panda", "controller.kp"),  # noqa: E501
    ("joint_impedance", "kd = inf", "", "panda", "controller.kd"),
    ("joint_impedance", "ki = 1.0", "", "panda", "controller.ki"),
    ("joint_impedance", "inertia_ratio = 0.0", "", "panda", "controller.inertia_ratio"),
    ("servo", "inertia_ratio = 0.5", "", "panda", "controller.inertia_ratio"),
    ("servo", "", '[plant]\npreset = "realistic"\nlink_sensing = true', "panda", "plant.link_sensing"),
    ("joint_impedance", "", "", "ur5e", "controller.kind"),  # no link-side or torque sensing
]


@pytest.mark.parametrize(("kind", "gains", "plant", "robot", "field"), BAD_CONTROLLERS)
def test_bad_controller_input_is_one_line_naming_file_and_field(tmp_path, kind, gains, plant, robot, field):
    code, (path, *lines) = validate(tmp_path, kind, gains, plant, robot)
    assert code == 2 and len(lines) == 1, lines
    assert path in lines[0] and field in lines[0] and "Traceback" not in lines[0], lines


@pytest.mark.parametrize("kind", ["servo", "joint_impedance", "pid_feedforward"])
@pytest.mark.parametrize("plant", ["", '[plant]\npreset = "realistic"'])
def test_every_controller_is_accepted_on_every_plant(tmp_path, kind, plant):
    assert validate(tmp_path, kind, "", plant)[0] == 0


@pytest.mark.parametrize("kind", ["servo", "joint_impedance"])
def test_the_robots_own_controllers_track_the_ideal_arm(panda, kind):
    """On the rigid, exactly known arm both follow a cubic to a fraction of a milliradian and end
    on it (their feed-forward is the arm's exact inverse dynamics)."""
    ref = cubic_move(panda.home - 0.3, panda.home, 1.0)
    log = simulate(panda, ref, ControllerConfig(kind), duration_s=1.5)
    error = np.abs(log.q_ref - log.q)
    assert not log.diverged and error.max() < 1e-3 and error[-1].max() < 1e-6
