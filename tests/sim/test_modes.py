"""Modes against independent references: closed forms, characteristic polynomials, MuJoCo's simulation.

The one-link test arm (tests/sim/models/onelink) turns about a vertical axis: no gravity torque,
link inertia J = 0.1 kg m^2 on a gear of K = 100 N m/rad. planar2's uniform rods have the textbook
two-link mass matrix and gravity written out below, independent of MuJoCo.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from trajsim.controller_config import ControllerConfig
from trajsim.plant.config import PlantConfig
from trajsim.plant.model import set_initial_state
from trajsim.sim import load_robot, simulate
from trajsim.sim.modes import (
    _linearise,
    _loop_model,
    as_run,
    check_pose,
    closed_loop_modes,
    modes_hz,
    period_map,
    predicted_ringing,
    robot_plant,
    structure_modes,
)
from trajsim.sim.servo import INTEGRAL_RATIO
from trajsim.trajectory import PiecewisePolynomial

ONELINK = Path(__file__).resolve().parent / "models" / "onelink" / "robot.toml"
J, K = 0.1, 100.0  # the one-link arm's link inertia and gear stiffness
G0 = 9.81


@pytest.fixture(scope="module")
def onelink():
    return load_robot(str(ONELINK))


@pytest.fixture(scope="module")
def planar2():
    return load_robot("planar2")


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def bare(plant: PlantConfig, **changes) -> PlantConfig:
    """`plant` with lag, delay, hold, friction and the rate limit off (and `changes`)."""
    off = dict(actuator_lag_s=0.0, control_delay_s=0.0, control_rate_hz=None, friction="none",
               identified=None, coulomb=None, viscous=None, torque_rate_limit=None)  # fmt: skip
    return replace(plant, **{**off, **changes})


def planar2_mass(q: np.ndarray) -> np.ndarray:
    """Two uniform 1 m, 1 kg rods: Siciliano et al. 2009 (7.82) with l_c = 0.5 m, I = m l^2 / 12."""
    c2 = np.cos(q[1])
    m11, m12, m22 = 1 / 12 + 1 / 12 + 0.25 + 1.0 + 0.25 + c2, 1 / 12 + 0.25 + 0.5 * c2, 1 / 12 + 0.25
    return np.array([[m11, m12], [m12, m22]])


def planar2_gravity_stiffness(q: np.ndarray) -> np.ndarray:
    """Hessian of the rods' potential g (1.5 sin q1 + 0.5 sin(q1 + q2)) (positive angles lift)."""
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    return -G0 * np.array([[1.5 * s1 + 0.5 * s12, 0.5 * s12], [0.5 * s12, 0.5 * s12]])


def two_dof_omegas(k: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The roots of det(k - w^2 m) = 0 for 2x2 symmetric k, m: the quadratic in w^2."""
    a = m[0, 0] * m[1, 1] - m[0, 1] ** 2
    b = -(k[0, 0] * m[1, 1] + k[1, 1] * m[0, 0] - 2 * k[0, 1] * m[0, 1])
    c = k[0, 0] * k[1, 1] - k[0, 1] ** 2
    disc = np.sqrt(b * b - 4 * a * c)
    return np.sqrt(np.array([(-b - disc) / (2 * a), (-b + disc) / (2 * a)]))


def test_one_link_structure_mode_is_sqrt_k_over_j(onelink):
    s = structure_modes(onelink, "realistic", [0.3])
    assert s.hz == pytest.approx([np.sqrt(K / J) / (2 * np.pi)], rel=1e-9)
    assert s.damping_ratio == pytest.approx([0.0], abs=1e-12)  # joint_damping = 0
    assert s.shapes[0, 0] == pytest.approx(1 / np.sqrt(J), rel=1e-9)  # mass-normalised


@pytest.mark.parametrize("pose", [[0.0, 0.0], [0.3, -0.7], [-1.2, 2.0]])
@pytest.mark.parametrize("gravity", [False, True])
def test_two_link_structure_modes_are_the_closed_form(planar2, pose, gravity):
    q = np.array(pose)
    s = structure_modes(planar2, "realistic", q, gravity=gravity)
    m = planar2_mass(q)
    k = np.diag([2000.0, 500.0]) + (planar2_gravity_stiffness(q) if gravity else 0.0)
    assert s.mass == pytest.approx(m, rel=1e-9, abs=1e-12)
    assert s.hz * 2 * np.pi == pytest.approx(two_dof_omegas(k, m), rel=1e-7)
    assert s.shapes.T @ m @ s.shapes == pytest.approx(np.eye(2), abs=1e-7)


def split_roots(coefficients: list) -> tuple[np.ndarray, np.ndarray, int]:
    """(modes Im > 0 by |s|, real roots by |s|, zero roots) of a characteristic polynomial."""
    s = np.roots(coefficients)
    zero = np.abs(s) < 1e-9
    live = s[~zero]
    modes = live[live.imag > 1e-9]
    real = np.sort(live[np.abs(live.imag) <= 1e-9].real)
    return modes[np.argsort(np.abs(modes))], real[np.argsort(np.abs(real))], int(zero.sum())


def assert_poles(loop, coefficients: list, rel: float) -> None:
    modes, real, zeros = split_roots(coefficients)
    assert loop.hz * 2 * np.pi == pytest.approx(np.abs(modes), rel=rel)
    assert loop.damping_ratio == pytest.approx(-modes.real / np.abs(modes), abs=rel)
    assert loop.real_poles == pytest.approx(real, rel=rel)
    assert loop.dropped_rigid == zeros


B, D = 0.2, 0.3  # the one-link arm's motor inertia and gear damping in the closed-loop tests
H_FINE = 1e-4  # s: the continuous-time polynomials hold to O(h)


@pytest.fixture(scope="module")
def two_mass(onelink):
    return bare(robot_plant(onelink, "realistic"), motor_inertia=np.array([B]), joint_damping=np.array([D]))


def link_and_motor(kp: float, kd: float, ki: float = 0.0) -> list:
    """det [[J s^2 + D s + K, -(D s + K)], [-(D s + K), B s^2 + (D + kd) s + K + kp + ki / s]] s."""
    link, coupling = np.array([J, D, K]), np.polymul([D, K], [D, K])
    motor = np.array([B, D + kd, K + kp] + ([ki] if ki else []))
    if ki:  # times s: the integral's state
        coupling = np.polymul([1.0, 0.0], coupling)
    return list(np.polysub(np.polymul(link, motor), coupling))


def test_a_free_motor_is_the_two_mass_oscillator(onelink, two_mass):
    """No loop: s^2 (J B s^2 + D (J + B) s + K (J + B)) = 0, the rigid pair dropped."""
    loop = closed_loop_modes(onelink, two_mass, ControllerConfig("pd_gravity", kp=0.0, kd=0.0),
                             [0.2], timestep_s=H_FINE)  # fmt: skip
    assert loop.dropped_rigid == 2
    w = np.sqrt(K * (J + B) / (J * B))
    assert loop.hz == pytest.approx([w / (2 * np.pi)], rel=1e-3)
    assert_poles(loop, [J * B, D * (J + B), K * (J + B), 0.0, 0.0], rel=1e-3)


@pytest.mark.parametrize(("kind", "gain"), [("pd_gravity", 1.0), ("computed_torque", 100.1)])
def test_a_motor_pd_loop_has_the_characteristic_polynomials_roots(onelink, two_mass, kind, gain):
    """computed_torque on this arm is a PD scaled by the nominal inertia, 0.1 + 100 kg m^2 (its
    armature is the rotor's); pd_gravity senses no gravity torque about a vertical axis."""
    kp, kd = 50.0, 2.0
    loop = closed_loop_modes(onelink, two_mass, ControllerConfig(kind, kp=kp / gain, kd=kd / gain),
                             [0.2], timestep_s=H_FINE)  # fmt: skip
    assert loop.stable
    assert_poles(loop, link_and_motor(kp, kd), rel=2e-3)


def test_the_pid_plugin_is_linearised_natively(onelink, two_mass):
    """pid_feedforward: the plugin's integral is a state of A: a fifth-order polynomial."""
    kp, kd, ki = 50.0, 2.0, 20.0
    loop = closed_loop_modes(onelink, two_mass, ControllerConfig("pid_feedforward", kp=kp, kd=kd, ki=ki),
                             [0.2], timestep_s=H_FINE)  # fmt: skip
    assert_poles(loop, link_and_motor(kp, kd, ki), rel=2e-3)


STEP_LAWS = {
    "pd_gravity": (ControllerConfig("pd_gravity", kp=50.0, kd=2.0), {}),
    "computed_torque": (ControllerConfig("computed_torque", kp=0.5, kd=0.02), {}),
    "joint_impedance": (ControllerConfig("joint_impedance", kp=50.0, kd=2.0), {}),
    "servo": (ControllerConfig("servo"), {}),  # its rule's gains: the plugin's PID
    "pid_plugin": (ControllerConfig("pid_feedforward", kp=50.0, kd=2.0, ki=20.0), {}),
    # Under a torque-rate limit the loop computes the PID, its integral a state of the period map.
    "pid_loop": (ControllerConfig("pid_feedforward", kp=50.0, kd=2.0, ki=20.0),
                 {"torque_rate_limit": np.array([1e3])}),
}


@pytest.mark.parametrize("name", list(STEP_LAWS))
def test_delay_hold_and_lag_reproduce_the_simulated_response(onelink, two_mass, name):
    """The period map (shift register of the 2 ms delay, the 500 Hz hold, the 1 ms lag's state, a
    PID's integral) against MuJoCo's own delay line in `simulate`: a 1 mrad reference step at 50 ms,
    every 2 ms for 1.4 s, to a millionth of the step. MuJoCo's PID plugin reads its setpoint from
    ctrl undelayed (its channels are `direct`: with them delayed the plugin cases miss by 3 %)."""
    ctl, extra = STEP_LAWS[name]
    plant = replace(two_mass, actuator_lag_s=0.001, control_delay_s=0.002, control_rate_hz=500.0, **extra)
    step, k0, h = 1e-3, 50, 0.001
    ref = PiecewisePolynomial([0.0, (k0 - 0.5) * h, 1.5], np.array([[[0.0], [step]]]))
    log = simulate(onelink, ref, ctl, duration_s=1.5, plant=plant)
    run = as_run(onelink, ctl, plant, h)
    loop = _loop_model(onelink, run[1], run[0], h)
    a_mat, b_mat, f_mat, g_mat, e_mat = _linearise(onelink, loop, run, np.array([step]), h)
    delay, hold = 2, 2
    period = period_map(a_mat, b_mat, f_mat, delay, hold, g_mat, e_mat, loop.pids)
    z = np.zeros(period.shape[0])
    z[loop.index.motor_qpos] = -step  # the motor where it was; the commands (0) where they were
    got = []
    for _ in range((log.t.size - k0) // hold):
        got.append(z[loop.index.motor_qpos] + z[loop.index.defl_qpos])
        z = period @ z
    expected = log.q[k0 : k0 + hold * len(got) : hold, 0] - step
    assert np.abs(expected).max() > 0.5 * step  # it moves
    assert np.array(got)[:, 0] == pytest.approx(expected, abs=1e-6 * step)
    modes = closed_loop_modes(onelink, plant, ctl, [step])
    assert (modes.delay_steps, modes.hold_steps) == (delay, hold)


@pytest.mark.parametrize("damped", [False, True])
def test_a_stiff_motor_loop_holds_the_motors(panda, damped):
    """Heavy rotors (10 kg m^2) under a 1e8 N m/rad PD (a 500 Hz loop, 1.4e4 x the gear stiffness):
    the closed loop's first seven modes are the structure's with the motors held, gravity
    stiffness included, at the link's pose (the gears' static deflection added to the pose). At
    10 us steps: MuJoCo's implicit damping adds h D to the wrists' few-gram-metre^2 inertias, which
    at 0.1 ms lowers the damped modes by up to 0.1 %."""
    h = 1e-5
    plant = bare(robot_plant(panda, "realistic", h), motor_inertia=np.full(7, 10.0))
    if not damped:
        plant = replace(plant, joint_damping=None)
    ctl = ControllerConfig("pd_gravity", kp=1e8, kd=2 * 0.7 * np.sqrt(1e8 * 10.0))
    loop = closed_loop_modes(panda, plant, ctl, timestep_s=h)
    model = _loop_model(panda, plant, ctl, h)
    data = mujoco.MjData(model.model)
    set_initial_state(model.model, data, model.index, plant, panda.home, np.zeros(7))
    link = model.index.link(data.qpos, data.qvel)[0]
    held = structure_modes(panda, plant, link, gravity=True)
    assert loop.stable
    assert loop.hz[:7] == pytest.approx(held.damped_hz if damped else held.hz, rel=2e-4)
    assert loop.damping_ratio[:7] == pytest.approx(held.damping_ratio, abs=1e-3)  # the PD damps a little
    assert loop.hz[7] > 5 * held.hz[-1]  # the rest are the motor loop's
    mac = np.abs(np.sum(loop.shapes[:, :7] * held.shapes, axis=0))
    mac /= np.linalg.norm(loop.shapes[:, :7], axis=0) * np.linalg.norm(held.shapes, axis=0)
    assert mac.min() > 0.999


def cubic_residual(h: float, T: float, w: float) -> float:
    """|int_0^T q''(t) e^{-i w t} dt| / w for the rest-to-rest cubic of height h, q'' = a + b t
    (a = 6 h / T^2, b = -12 h / T^3): a (1 - e^{-sT}) / s + b (1 - e^{-sT} (1 + sT)) / s^2, s = i w."""
    s = 1j * w
    a, b = 6 * h / T**2, -12 * h / T**3
    e = np.exp(-s * T)
    return abs(a * (1 - e) / s + b * (1 - e * (1 + s * T)) / s**2) / w


@pytest.mark.parametrize("T", [0.5, 1.0, 1.3])
@pytest.mark.parametrize("mass", ["end", "path"])
def test_one_link_ringing_of_a_cubic_is_the_closed_form(onelink, T, mass):
    from trajsim.planners.polynomial import cubic
    from trajsim.task import JointTask

    ref = cubic(JointTask(np.array([[0.0], [0.5]]), np.array([0.0, T])), onelink.limits)
    got = predicted_ringing(onelink, "realistic", ref, mass=mass)
    expected = cubic_residual(0.5, T, np.sqrt(K / J))
    assert got.amplitude_rad[0] == pytest.approx(expected, rel=1e-5)  # sampled at 2000 per period
    assert got.bound_rad[0] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("damped", [False, True])
def test_two_link_ringing_is_the_simulated_linear_structure(planar2, damped):
    """A quintic on planar2 against scipy integrating M_end d'' + D d' + K d = -M_end q_ref''
    directly: the peak |d_j| after the move, each joint. Damped: the modal (classical) damping
    approximation of the diagonal D, within 1 %."""
    from scipy.integrate import solve_ivp

    from trajsim.planners.polynomial import quintic
    from trajsim.task import JointTask

    plant = robot_plant(planar2, "realistic")
    if not damped:
        plant = replace(plant, joint_damping=None)
    ref = quintic(JointTask(np.array([[0.0, 0.0], [0.8, -0.6]]), np.array([0.0, 0.4])), planar2.limits)
    got = predicted_ringing(planar2, plant, ref, window_s=1.0)
    m = planar2_mass(np.array([0.8, -0.6]))
    k = np.diag(plant.joint_stiffness)
    d = np.diag(plant.joint_damping) if damped else np.zeros((2, 2))

    def rhs(t, y):
        qdd = ref.sample(np.array([min(t, ref.duration)])).qdd[0] if t <= ref.duration else np.zeros(2)
        return np.concatenate([y[2:], np.linalg.solve(m, -m @ qdd - d @ y[2:] - k @ y[:2])])

    t_out = np.linspace(ref.duration, ref.duration + 1.0, 20001)
    sol = solve_ivp(rhs, (0.0, t_out[-1]), np.zeros(4), t_eval=t_out, method="DOP853", rtol=1e-11,
                    atol=1e-15, max_step=1e-3)  # fmt: skip
    peak = np.abs(sol.y[:2]).max(axis=1)
    assert peak.min() > 1e-5  # it rings
    assert got.amplitude_rad == pytest.approx(peak, rel=1e-2 if damped else 1e-5)


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["nosuch"], "ROBOT"),
        (["panda", "--pose", "0,0,0"], "--pose"),
        (["panda", "--pose", "0,0,nan,-1,0,1,0"], "--pose"),
        (["panda", "--pose", "0,0,0,0,0,0,0"], "--pose"),  # joint4's upper limit is -0.0698
        (["panda", "--pose", "a,b"], "--pose"),
        (["panda", "--controller", "lqr"], "--controller"),
        (["panda", "--plant", "soft"], "--plant"),
        (["jaco"], "--plant"),  # no [plant]: no realistic values
        (["panda", "--kp", "1,2"], "--kp"),
        (["planar2", "--controller", "joint_impedance"], "--kp"),  # its default stiffness is a Panda's
        (["panda", "--timestep", "0.0003"], "--timestep"),  # the 1 ms delay is not a multiple
        (["panda", "--plant", "ideal", "--timestep", "0.06"], "--timestep"),  # a scenario takes <= 0.05 s
    ],
)
def test_bad_modes_input_is_one_line_naming_the_flag(capsys, argv, flag):
    from trajsim.cli import main

    assert main(["modes", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f": {flag}: " in err[0], err


def test_modes_prints_both_tables_and_modes_hz_agrees(capsys, panda):
    from trajsim.cli import main

    assert main(["modes", "panda", "--controller", "pd_gravity"]) == 0
    out = capsys.readouterr().out
    held = structure_modes(panda)
    assert "Structure, motors held" in out and "Closed loop, pd_gravity" in out and "stable" in out
    assert f"{held.hz[0]:8.3f}" in out
    assert modes_hz(panda, "realistic", None, None) == held.hz.tolist()
    loop = closed_loop_modes(panda, "realistic", "pd_gravity")
    assert modes_hz(panda, "realistic", "pd_gravity", panda.home) == loop.hz.tolist()
    with pytest.raises(ValueError, match="outside its limits"):
        check_pose(panda, np.zeros(7))


# --- The realistic Panda: ringing against the modes (issue 23 item 4) -------------------------------
# The controller is the servo's cascade as a motor-side PID (the rule of a drive: a velocity loop at
# (pi/3) / dead time, 2.5 ms here from the 1 ms delay, 1 ms lag and half a 1 ms period; the position
# loop at a quarter of it, the integrator's corner at `INTEGRAL_RATIO`), without a servo's compliance
# compensation. pid_feedforward cannot apply the torque-rate limit (its PID is inside MuJoCo): lifted;
# noise and quantisation off. One move: joint2 0.4 rad up from the ready pose.

SETTLE_S = 1.5


@pytest.fixture(scope="module")
def arm(panda):
    plant = replace(robot_plant(panda, "realistic"), noise_position=0.0, noise_velocity=0.0,
                    encoder_resolution=0.0, torque_rate_limit=None)  # fmt: skip
    omega_v = (np.pi / 3) / (0.001 + 0.001 + 0.0005)
    kv = plant.motor_inertia * omega_v
    kp, ki = omega_v / 4, kv * omega_v / INTEGRAL_RATIO
    cascade = ControllerConfig("pid_feedforward", kp=kv * kp + ki, kd=kv, ki=ki * kp)
    start = panda.home.copy()
    end = start + np.array([0.0, 0.4, 0, 0, 0, 0, 0])
    return {"plant": plant, "cascade": cascade, "waypoints": np.array([start, end]), "runs": {}}


def measured_ringing(panda, arm, name: str, ref, controller=None) -> tuple[float, float]:
    """(ringing_rad, ringing_hz) of the simulated run, cached per name (each costs seconds)."""
    from trajsim.metrics.vibration import ringing

    key = (name, None if controller is None else controller.kind)
    if key not in arm["runs"]:
        log = simulate(panda, ref, controller or arm["cascade"], duration_s=ref.duration + SETTLE_S,
                       plant=arm["plant"])  # fmt: skip
        arm["runs"][key] = ringing(log.t, log.q_ref, log.q, ref.duration)
    return arm["runs"][key]


def modal_ringing(panda, arm, ref, controller=None) -> tuple[float, float]:
    """The same metric on the modal prediction's link error (closed-loop frequencies)."""
    from trajsim.metrics.vibration import ringing

    got = predicted_ringing(panda, arm["plant"], ref, controller=controller or arm["cascade"])
    s = np.arange(0.0, SETTLE_S, 0.001)
    e = got.link_error(s)
    return ringing(s, np.zeros_like(e), -e, 0.0)


def fir_double_s(panda, waypoints, t1: float, t2: float, t3: float):
    """The double-S whose FIR stages last t1 = h / vmax, t2 = vmax / amax, t3 = amax / jmax."""
    from trajsim.limits import JointLimits
    from trajsim.planners.double_s.jerk_limited import double_s
    from trajsim.task import JointTask

    h = float(np.max(np.abs(waypoints[1] - waypoints[0])))
    vmax, lim = h / t1, panda.limits
    amax = vmax / t2
    limits = JointLimits(lim.position_lower, lim.position_upper, np.full(7, vmax), np.full(7, amax),
                         np.full(7, amax / t3), lim.torque)  # fmt: skip
    ref = double_s(JointTask(waypoints), limits)
    assert ref.duration == pytest.approx(t1 + t2 + t3, rel=1e-9)
    return ref


def first_mode_hz(panda, arm) -> float:
    return float(closed_loop_modes(panda, arm["plant"], arm["cascade"], arm["waypoints"][1]).hz[0])


def planned(panda, arm, kind: str):
    import trajsim

    if kind == "double_s":  # the jerk phase half a period of the first mode: no null near it
        return fir_double_s(panda, arm["waypoints"], 0.55, 0.25, 0.5 / first_mode_hz(panda, arm))
    return trajsim.plan(kind, arm["waypoints"], [0.0, 0.8], robot="panda")


def test_the_arm_rings_at_its_first_closed_loop_mode(panda, arm):
    """ringing_hz within 10 % of the first closed-loop mode (measured 0.03 %), and that within 15 %
    of the motors-held one (measured -9.8 %: the motor loop's finite stiffness in series)."""
    ring_hz = measured_ringing(panda, arm, "cubic", planned(panda, arm, "cubic"))[1]
    loop_hz = first_mode_hz(panda, arm)
    held_hz = structure_modes(panda, arm["plant"], arm["waypoints"][1]).hz[0]
    assert ring_hz == pytest.approx(loop_hz, rel=0.10)
    assert loop_hz == pytest.approx(held_hz, rel=0.15)


@pytest.mark.parametrize("kind", ["cubic", "lspb", "quintic", "double_s"])
def test_the_servos_ringing_is_the_modal_prediction(panda, arm, kind):
    """Under the servo itself (its rule's gains, its motor reference holding the gear's static
    deflection), ringing_rad of the simulation within 25 % of the modal prediction's (measured
    -15, -15, -14, -15 %: the prediction has the motors follow the reference, which the servo's
    finite stiffness does not exactly), at the same frequency."""
    servo = ControllerConfig("servo")
    ref = planned(panda, arm, kind)
    sim = measured_ringing(panda, arm, kind, ref, servo)
    modal = modal_ringing(panda, arm, ref, servo)
    assert sim[0] == pytest.approx(modal[0], rel=0.25)
    assert sim[1] == pytest.approx(modal[1], rel=0.02)


def test_a_stiff_motor_loop_rings_as_predicted(panda, arm):
    """A motor PID of 8 N m s/rad per kg m^2 of rotor per ms (nearly holding the motors, 2 % below the
    motors-held modes): the modal prediction within 5 % (measured -0.6 %)."""
    rotor = arm["plant"].motor_inertia
    kd = 0.8 * rotor / 0.001
    stiff = ControllerConfig("pid_feedforward", kp=rotor * (kd / (1.4 * rotor)) ** 2, kd=kd)
    ref = planned(panda, arm, "quintic")
    sim = measured_ringing(panda, arm, "quintic", ref, stiff)
    assert sim[0] == pytest.approx(modal_ringing(panda, arm, ref, stiff)[0], rel=0.05)


def test_the_servo_rings_at_its_first_closed_loop_mode(panda, arm):
    """The servo itself (its rule's gains, its motor reference holding the gear's static
    deflection): ringing_hz within 10 % of its first closed-loop mode (measured -0.2 %), that within
    15 % of the motors-held mode (measured -12.3 %)."""
    servo = ControllerConfig("servo")
    ring_hz = measured_ringing(panda, arm, "cubic", planned(panda, arm, "cubic"), servo)[1]
    loop_hz = closed_loop_modes(panda, arm["plant"], servo, arm["waypoints"][1]).hz[0]
    held_hz = structure_modes(panda, arm["plant"], arm["waypoints"][1]).hz[0]
    assert ring_hz == pytest.approx(loop_hz, rel=0.10)
    assert loop_hz == pytest.approx(held_hz, rel=0.15)


def test_a_jerk_phase_of_one_period_nulls_the_ringing(panda, arm):
    """Biagiotti & Melchiorri, under the servo: a double-S whose jerk phase lasts one period of the
    excited mode (the servo's first closed-loop mode) leaves <= 10 % of the ringing of one lasting
    half a period (measured 8.9 %)."""
    servo = ControllerConfig("servo")
    f1 = float(closed_loop_modes(panda, arm["plant"], servo, arm["waypoints"][1]).hz[0])
    null = measured_ringing(
        panda, arm, "null", fir_double_s(panda, arm["waypoints"], 0.55, 0.25, 1.0 / f1), servo
    )
    half = measured_ringing(
        panda, arm, "half", fir_double_s(panda, arm["waypoints"], 0.55, 0.25, 0.5 / f1), servo
    )
    assert half[0] > 1e-4  # the comparison move rings
    assert null[0] <= 0.10 * half[0]


def test_modes_prints_the_gains_a_ruled_controller_resolved(capsys):
    """`trajsim modes` says "kp rule = ..." with the rule's numbers: the servo's position loop
    omega_v / 4 with omega_v = (pi / 3) / dead time (1 ms delay + 1 ms lag + half a 1 ms period on
    the realistic Panda), its velocity loop B omega_v with the preset's rotor inertia on joints 1-4."""
    from trajsim.cli import main

    assert main(["modes", "panda", "--plant", "realistic", "--controller", "servo"]) == 0
    header = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("Closed loop"))
    omega_v = (np.pi / 3) / (0.001 + 0.001 + 0.0005)
    assert f"kp rule = {omega_v / 4:.4g}," in header
    assert f"kd rule = [{0.5 * omega_v:.4g}, " in header, header
