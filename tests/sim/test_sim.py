"""simulate, controllers and disturbances, checked against MuJoCo itself and planar 2-link analytics."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.limits import JointLimits
from trajsim.robot_spec import ROBOTS_DIR, RobotSpec
from trajsim.sim import ControllerConfig, Payload, Push, Robot, SimLog, load_robot, simulate
from trajsim.sim.pid_rollout import pid_variant
from trajsim.trajectory import PiecewisePolynomial

L1 = L2 = 1.0  # link lengths (m); each link is a 1 kg point-ish mass at its middle
G = 9.81
PLANAR_XML = """
<mujoco model="planar_test">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 1 0" {frc}/>
      <inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.09 0.09"/>
      <geom type="capsule" fromto="0 0 0 1 0 0" size="0.03" contype="0" conaffinity="0"/>
      <body name="link2" pos="1 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" {frc}/>
        <inertial pos="0.5 0 0" mass="1" diaginertia="0.01 0.09 0.09"/>
        <geom type="capsule" fromto="0 0 0 1 0 0" size="0.03" contype="0" conaffinity="0"/>
        <site name="tip" pos="1 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="j1" joint="j1" {ctrl}/>
    <motor name="j2" joint="j2" {ctrl}/>
  </actuator>
</mujoco>
"""


def make_planar(tmp: Path, tau_max: float | None = 50.0) -> Robot:
    """A planar 2-link arm in the x-z plane; no torque limit when `tau_max` is None."""
    frc = "" if tau_max is None else f'actuatorfrcrange="{-tau_max} {tau_max}"'
    ctrl = "" if tau_max is None else f'ctrlrange="{-tau_max} {tau_max}"'
    path = tmp / f"planar_{tau_max}.xml"
    path.write_text(PLANAR_XML.format(frc=frc, ctrl=ctrl))
    lim = np.inf if tau_max is None else tau_max
    limits = JointLimits([-3.0, -3.0], [3.0, 3.0], 10.0, 100.0, 1e4, lim)
    spec = RobotSpec("planar_test", path, ("j1", "j2"), limits, np.zeros(2), "tip")
    return Robot(spec=spec, model=mujoco.MjModel.from_xml_path(str(path)))


@pytest.fixture(scope="module")
def planar(tmp_path_factory) -> Robot:
    return make_planar(tmp_path_factory.mktemp("planar"))


def quintic(q0, q1, duration_s: float) -> PiecewisePolynomial:
    """Rest-to-rest quintic: q0 + h (10 s^3 - 15 s^4 + 6 s^5), s = t / T."""
    q0, h, T = np.asarray(q0, float), np.asarray(q1, float) - np.asarray(q0, float), duration_s
    c = np.zeros((6, 1, q0.size))
    c[0, 0], c[1, 0], c[2, 0], c[5, 0] = 6 * h / T**5, -15 * h / T**4, 10 * h / T**3, q0
    return PiecewisePolynomial([0.0, T], c)


def hold(q, duration_s: float = 1.0) -> PiecewisePolynomial:
    """A constant reference at q."""
    return quintic(q, q, duration_s)


def rms(log: SimLog) -> float:
    return float(np.sqrt(np.mean((log.q_ref - log.q) ** 2)))


CT = ControllerConfig("computed_torque", kp=400.0, kd=40.0)
PDG = ControllerConfig("pd_gravity", kp=400.0, kd=40.0)
PID = ControllerConfig("pid_feedforward", kp=400.0, kd=40.0, ki=20.0)
MOVE = quintic([0.0, 0.0], [0.8, -0.6], 1.0)


def test_reference_boundary_conditions():
    s = MOVE.sample([0.0, 1.0])
    np.testing.assert_allclose(s.q, [[0.0, 0.0], [0.8, -0.6]], atol=1e-12)
    np.testing.assert_allclose(np.r_[s.qd, s.qdd], 0.0, atol=1e-12)


def test_config_validation():
    with pytest.raises(ValueError, match="kind"):
        ControllerConfig("lqr")
    with pytest.raises(ValueError, match="kp"):
        ControllerConfig(kp=-1.0)
    with pytest.raises(ValueError, match="kd"):
        ControllerConfig(kd=[1.0, np.nan])
    with pytest.raises(ValueError, match="ki"):
        ControllerConfig("computed_torque", ki=1.0)
    with pytest.raises(ValueError, match="imax_nm"):
        ControllerConfig("pid_feedforward", ki=1.0, imax_nm=-2.0)
    with pytest.raises(ValueError, match="kp"):
        ControllerConfig(kp=[1.0, 2.0, 3.0]).gains(2)
    np.testing.assert_array_equal(ControllerConfig(kp=[1.0, 2.0]).gains(2)[0], [1.0, 2.0])


def test_disturbance_validation(planar):
    with pytest.raises(ValueError, match="force_n"):
        Push("link2", (1.0, 2.0), 0.0, 0.1)
    with pytest.raises(ValueError, match="duration_s"):
        Push("link2", (1.0, 0.0, 0.0), 0.0, 0.0)
    with pytest.raises(ValueError, match="mass_kg"):
        Payload("link2", -1.0)
    with pytest.raises(ValueError, match="nosuchbody"):
        simulate(planar, MOVE, CT, duration_s=0.1, disturbances=[Payload("nosuchbody", 1.0)])
    with pytest.raises(ValueError, match="duration_s"):
        simulate(planar, MOVE, CT, duration_s=-1.0)
    with pytest.raises(ValueError, match="dof"):
        simulate(planar, quintic([0.0], [1.0], 1.0), CT, duration_s=0.1)


def test_log_shapes_and_times(planar):
    log = simulate(planar, MOVE, CT, duration_s=1.2)
    n = 1201
    assert log.steps == n and log.t[-1] == pytest.approx(1.2)
    assert log.q.shape == log.tau.shape == log.qdd_ref.shape == (n, 2)
    assert log.body_pos.shape == (n, planar.model.nbody, 3) and log.body_quat.shape[-1] == 4
    np.testing.assert_allclose(np.linalg.norm(log.ee_quat, axis=1), 1.0, atol=1e-12)
    # Row 0 is the initial state: the tip of the stretched arm at (2, 0, 0).
    np.testing.assert_allclose(log.ee_pos[0], [2.0, 0.0, 0.0], atol=1e-12)
    assert not log.diverged and log.wall_time_s > 0.0


@pytest.mark.parametrize("kind", ["planar", "panda"])
def test_computed_torque_tracks_exact_model(planar, kind):
    if kind == "panda":
        if not (ROBOTS_DIR / "panda").exists():
            pytest.skip("trajsim/robots/panda not shipped yet")
        robot = load_robot("panda")
        ref = quintic(robot.home, robot.home + np.linspace(0.3, -0.3, 7), 1.0)
    else:
        robot, ref = planar, MOVE
    log = simulate(robot, ref, CT, duration_s=1.3)
    assert rms(log) < 1e-3
    # pd_gravity with the same (N m-scaled) gains tracks worse on the moving reference.
    assert rms(simulate(robot, ref, PDG, duration_s=1.3)) > 3.0 * rms(log)


def payload_gravity(q: np.ndarray, mass_kg: float) -> np.ndarray:
    r"""Joint torque that holds a point mass at the tip: dV/dq, V = m g z_tip.

    With axis +y a positive angle turns x toward -z:
    :math:`z = -(l_1 \sin q_1 + l_2 \sin(q_1 + q_2))`.
    """
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return -mass_kg * G * np.array([L1 * c1 + L2 * c12, L2 * c12])


@settings(max_examples=4, deadline=None)
@given(
    q1=st.floats(-1.2, 1.2), q2=st.floats(-1.5, 1.5), mass=st.floats(0.2, 1.0), kp=st.floats(400.0, 800.0)
)
def test_pd_gravity_steady_state_error_matches_analytic(planar, q1, q2, mass, kp):
    q_ref = np.array([q1, q2])
    cfg = ControllerConfig("pd_gravity", kp=kp, kd=2.0 * np.sqrt(3.0 * kp))  # about critical
    exact = simulate(planar, hold(q_ref), cfg, duration_s=0.5)
    np.testing.assert_allclose(exact.q[-1], q_ref, atol=1e-9)  # exact gravity: no error
    load = [Payload("link2", mass, (1.0, 0, 0))]
    log = simulate(planar, hold(q_ref), cfg, duration_s=5.0, disturbances=load)
    assert np.abs(log.tau).max() < 50.0  # unsaturated, so the linear law holds
    # Steady state: kp e = g_payload(q_ref - e); solve the fixed point by iteration.
    e = np.zeros(2)
    for _ in range(100):
        e = payload_gravity(q_ref - e, mass) / kp
    np.testing.assert_allclose(q_ref - log.q[-1], e, rtol=1e-4, atol=1e-7)


def test_payload_raises_tracking_error(planar):
    load = [Payload("link2", 1.5, (1.0, 0.0, 0.0))]
    for cfg in (CT, PDG, PID):
        clean = rms(simulate(planar, MOVE, cfg, duration_s=1.3))
        loaded = rms(simulate(planar, MOVE, cfg, duration_s=1.3, disturbances=load))
        assert loaded > 2.0 * clean, cfg.kind


def test_payload_changes_plant_mass_only(planar):
    from trajsim.sim.disturbances import add_payloads

    plant = add_payloads(planar.model, [Payload("link2", 2.0, (1.0, 0.0, 0.0))])
    b = planar.model.body("link2").id
    assert plant.body_mass[b] == pytest.approx(3.0) and planar.model.body_mass[b] == 1.0
    np.testing.assert_allclose(plant.body_ipos[b], [(0.5 + 2.0) / 3.0, 0, 0])
    # MuJoCo's own subtree mass agrees once the model is used.
    d = mujoco.MjData(plant)
    mujoco.mj_forward(plant, d)
    assert plant.body_subtreemass[1] == pytest.approx(4.0)


def test_push_moves_arm_only_from_its_window(planar):
    q_ref = np.array([0.3, 0.4])
    push = Push("link2", (0.0, 0.0, 30.0), start_s=0.5, duration_s=0.1)
    base = simulate(planar, hold(q_ref), CT, duration_s=1.5)
    pushed = simulate(planar, hold(q_ref), CT, duration_s=1.5, disturbances=[push])
    k0, k1 = 500, 600
    np.testing.assert_array_equal(pushed.q[:k0 + 1], base.q[:k0 + 1])  # force acts in step k0
    dev = np.linalg.norm(pushed.ee_pos - base.ee_pos, axis=1)
    assert dev[k0 + 5] > 0.0
    assert pushed.ee_pos[k1, 2] > base.ee_pos[k1, 2]  # pushed up (+z), it moved up
    assert np.argmax(dev) <= k1 + 50  # the largest excursion is in or just after the window
    assert dev[-1] < 0.01 * dev.max()  # and the controller brings it back


def test_divergence_is_a_result_not_an_exception(tmp_path):
    robot = make_planar(tmp_path, tau_max=None)
    cfg = ControllerConfig("pd_gravity", kp=1e9, kd=0.0)
    log = simulate(robot, MOVE, cfg, duration_s=2.0, timestep_s=0.01)
    assert log.diverged and log.diverged_at is not None and "mjWARN" in log.divergence
    assert log.steps < 201 and log.t[-1] < log.diverged_at
    assert np.all(np.isfinite(log.q)) and log.q.shape[0] == log.tau.shape[0] == log.steps
    pid = ControllerConfig("pid_feedforward", kp=1e9, kd=0.0)
    log = simulate(robot, MOVE, pid, duration_s=2.0, timestep_s=0.01)
    assert log.diverged and log.steps < 201 and np.all(np.isfinite(log.q))


@pytest.mark.parametrize("cfg", [CT, PDG, PID], ids=lambda c: c.kind)
def test_torque_saturates_at_model_limit(tmp_path, cfg):
    robot = make_planar(tmp_path, tau_max=5.0)
    log = simulate(robot, quintic([0.0, 0.0], [1.5, -1.5], 0.3), cfg, duration_s=0.6)
    assert np.abs(log.tau).max() <= 5.0 + 1e-12
    assert np.isclose(np.abs(log.tau).max(), 5.0)


def plain_loop(model: mujoco.MjModel, robot: Robot, ctrl: np.ndarray, q0, xfrc=None) -> dict:
    """A plain Python mj_step loop over open-loop controls, logging what a step computed."""
    d = mujoco.MjData(model)
    d.qpos[:] = q0
    n = ctrl.shape[0]
    out = {k: [] for k in ("q", "qd", "qacc", "sens")}
    for k in range(n):
        out["q"].append(d.qpos.copy())
        out["qd"].append(d.qvel.copy())
        d.ctrl[:] = ctrl[k]
        if xfrc is not None:
            d.xfrc_applied[:] = xfrc[k].reshape(model.nbody, 6)
        mujoco.mj_step(model, d)
        out["qacc"].append(d.qacc.copy())
        out["sens"].append(d.sensordata.copy())
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("push", [False, True])
def test_pid_rollout_equals_plain_python_loop(planar, push):
    dist = [Push("link1", (5.0, 0.0, 0.0), 0.2, 0.1)] if push else []
    log = simulate(planar, MOVE, PID, duration_s=1.2, disturbances=dist)
    v = pid_variant(planar, PID, 0.001)
    n = log.steps
    ctrl = np.zeros((n, v.model.nu))
    ctrl[:, v.pids] = log.q_ref
    # Feed-forward: the reference's inverse dynamics plus kd qd_ref (the plugin's D term is -kd qd),
    # as the batch computes it (held to mj_inverse here, and in tests/sim/test_batch_inverse.py).
    from trajsim.sim.dynamics import reference_dynamics

    tau_ff = reference_dynamics(planar, log.q_ref, log.qd_ref, log.qdd_ref, path=False)[0]
    d = mujoco.MjData(planar.model)
    for k in (0, n // 3, n - 1):
        d.qpos[:], d.qvel[:], d.qacc[:] = log.q_ref[k], log.qd_ref[k], log.qdd_ref[k]
        mujoco.mj_inverse(planar.model, d)
        np.testing.assert_allclose(tau_ff[k], d.qfrc_inverse, rtol=1e-12, atol=1e-12)
    ctrl[:, v.motors] = tau_ff + 40.0 * log.qd_ref
    xfrc = None
    if push:
        xfrc = np.zeros((n, v.model.nbody * 6))
        xfrc[200:300, 6 * 1] = 5.0
    ref = plain_loop(v.model, planar, ctrl, log.q_ref[0], xfrc)
    # Bit for bit: state, applied torque (jointactuatorfrc sensor) and poses.
    np.testing.assert_array_equal(log.q, ref["q"])
    np.testing.assert_array_equal(log.qd, ref["qd"])
    np.testing.assert_array_equal(log.tau, ref["sens"][:, v.tau_adr])
    np.testing.assert_array_equal(log.ee_pos, ref["sens"][:, v.ee_pos_adr : v.ee_pos_adr + 3])
    # qdd is reconstructed from velocities: equal to data.qacc up to rounding.
    np.testing.assert_allclose(log.qdd, ref["qacc"], rtol=0, atol=1e-9)


class Replay:
    """An online generator that replays a trajectory step by step, recording its feedback."""

    def __init__(self, traj: PiecewisePolynomial) -> None:
        self.traj, self.dof, self.duration = traj, traj.dof, traj.duration
        self.k, self.feedback = 0, []

    def reset(self) -> None:
        self.k, self.feedback = 0, []

    def step(self, dt, feedback=None):
        self.feedback.append(None if feedback is None else np.array(feedback))
        s = self.traj.sample([self.k * dt])
        self.k += 1
        return s.q[0], s.qd[0], s.qdd[0]


@pytest.mark.parametrize("cfg", [CT, PID], ids=lambda c: c.kind)
def test_online_generator_matches_trajectory(planar, cfg):
    gen = Replay(MOVE)
    online = simulate(planar, gen, cfg, duration_s=1.2)
    offline = simulate(planar, MOVE, cfg, duration_s=1.2)
    np.testing.assert_array_equal(online.q_ref, offline.q_ref)
    if cfg.kind == "pid_feedforward":  # the online feed-forward is mj_inverse's, the sampled one
        # the batch's (trajsim.sim.batch_inverse): equal to rounding, so the runs are too
        np.testing.assert_allclose(online.q, offline.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(online.tau, offline.tau, rtol=0, atol=1e-9)
    else:  # the same arithmetic on both paths: bit for bit
        np.testing.assert_array_equal(online.q, offline.q)
        np.testing.assert_array_equal(online.tau, offline.tau)
    np.testing.assert_array_equal(gen.feedback[5], online.q[5])  # fed the measured q


@pytest.mark.parametrize("cfg", [CT, PDG, PID], ids=lambda c: c.kind)
def test_deterministic(planar, cfg):
    dist = [Push("link2", (0.0, 0.0, 10.0), 0.3, 0.05), Payload("link2", 0.5)]
    a = simulate(planar, MOVE, cfg, duration_s=1.0, disturbances=dist)
    b = simulate(planar, MOVE, cfg, duration_s=1.0, disturbances=dist)
    for f in dataclasses.fields(SimLog):
        if isinstance(getattr(a, f.name), np.ndarray):
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


# --- push ramp (issue 5): a trapezoid force profile with a bounded onset jerk -----------------


def trapezoid(tau_s, duration_s: float, ramp_s: float) -> float:
    """The documented profile: 0 -> 1 linearly over `ramp_s`, 1, then back to 0 over the last `ramp_s`."""
    return min(1.0, tau_s / ramp_s, (duration_s - tau_s) / ramp_s) if ramp_s > 0 else 1.0


@settings(max_examples=25, deadline=None)
@given(
    h=st.sampled_from([0.001, 0.002, 0.005]),
    m=st.integers(2, 300),
    ramp_frac=st.floats(0.0, 1.0),
    k0=st.integers(0, 50),
)
def test_push_ramp_schedule_holds_the_trapezoids_mean_per_step(planar, h, m, ramp_frac, k0):
    from scipy.integrate import quad

    from trajsim.sim.disturbances import push_schedule

    r = int(ramp_frac * (m // 2))  # ramp in whole steps, at most half the window
    force, torque = np.array([3.0, -1.0, 2.0]), np.array([0.0, 0.5, 0.0])
    push = Push("link2", force, k0 * h, m * h, torque, ramp_s=r * h)
    n = k0 + m + 10
    xfrc = push_schedule(planar.model, [push], n, h).reshape(n, planar.model.nbody, 6)
    b = planar.model.body("link2").id
    T, R = m * h, r * h
    # Reference: the continuous trapezoid averaged over each step by quadrature.
    means = [quad(trapezoid, i * h, (i + 1) * h, args=(T, R), points=[R, T - R])[0] / h for i in range(m)]
    np.testing.assert_allclose(xfrc[k0 : k0 + m, b, :3], np.outer(means, force), rtol=0, atol=1e-12)
    np.testing.assert_allclose(xfrc[k0 : k0 + m, b, 3:], np.outer(means, torque), rtol=0, atol=1e-12)
    assert not np.any(xfrc[:k0]) and not np.any(xfrc[k0 + m :])
    assert np.count_nonzero(np.any(xfrc, axis=2).any(axis=0)) == 1  # only link2 is pushed
    # The impulse is the trapezoid's area, F (T - R).
    np.testing.assert_allclose(xfrc[:, b, :3].sum(axis=0) * h, force * (T - R), rtol=1e-12, atol=1e-15)


def test_zero_ramp_push_is_the_plain_box(planar):
    from trajsim.sim.disturbances import push_schedule

    n, nb = 400, planar.model.nbody
    box = np.zeros((n, nb * 6))  # the schedule before ramps existed: the full wrench on steps 200..299
    box[200:300, 6 * 2 : 6 * 2 + 3] = [0.0, 0.0, 30.0]
    box[200:300, 6 * 2 + 3 : 6 * 2 + 6] = [0.1, 0.0, 0.0]
    for push in (
        Push("link2", (0.0, 0.0, 30.0), 0.2, 0.1, (0.1, 0.0, 0.0)),
        Push("link2", (0.0, 0.0, 30.0), 0.2, 0.1, (0.1, 0.0, 0.0), ramp_s=0.0),
    ):
        np.testing.assert_array_equal(push_schedule(planar.model, [push], n, 0.001), box)
    q_ref = np.array([0.3, 0.4])
    default, zero = Push("link2", (0, 0, 30.0), 0.2, 0.1), Push("link2", (0, 0, 30.0), 0.2, 0.1, ramp_s=0.0)
    a = simulate(planar, hold(q_ref), PDG, duration_s=0.5, disturbances=[default])
    b = simulate(planar, hold(q_ref), PDG, duration_s=0.5, disturbances=[zero])
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.qdd, b.qdd)


def test_push_ramp_validation():
    for bad in (-0.01, 0.051, np.nan, np.inf):
        with pytest.raises(ValueError, match="ramp_s"):
            Push("link2", (1.0, 0.0, 0.0), 0.0, 0.1, ramp_s=bad)
    assert Push("link2", (1.0, 0.0, 0.0), 0.0, 0.1, ramp_s=0.05).ramp_s == 0.05  # a triangle is allowed


def test_onset_jerk_falls_as_one_over_the_ramp(planar):
    r"""At the onset the arm's jerk is the force rate through the mass matrix, M^{-1} J_com^T F / ramp.

    Checked against MuJoCo's own M and J at the held pose; the step (ramp 0) is the
    acceleration step over one time step, M^{-1} J^T F / h (`sim_jerk`'s one-step difference).
    Gravity compensation only (zero gains): no feedback answers the push within the
    few steps looked at, so the jerk is the push's own.
    """
    from trajsim.metrics.smoothness import sim_jerk

    q_ref, force, h = np.array([0.3, 0.4]), np.array([0.0, 0.0, 30.0]), 0.001
    model, data = planar.model, mujoco.MjData(planar.model)
    data.qpos[:] = q_ref
    mujoco.mj_forward(model, data)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacBodyCom(model, data, jacp, None, model.body("link2").id)
    accel = np.zeros(model.nv)
    mujoco.mj_solveM(model, data, accel.reshape(1, -1), (jacp.T @ force).reshape(1, -1))
    a = np.max(np.abs(accel))  # qacc change per unit of push (rad/s^2)
    k0, free = 500, ControllerConfig("pd_gravity", kp=0.0, kd=0.0)
    peaks = {}
    for ramp in (0.0, 0.02, 0.05, 0.1, 0.2):
        push = Push("link2", force, k0 * h, 0.4, ramp_s=ramp)
        log = simulate(planar, hold(q_ref), free, duration_s=0.6, disturbances=[push])
        jerk = np.abs(sim_jerk(log.t, log.qdd))
        peaks[ramp] = jerk[k0 - 2 : k0 + 5].max()
        expected = a / h if ramp == 0 else a / ramp
        assert peaks[ramp] == pytest.approx(expected, rel=0.03), ramp
        assert jerk[: k0 - 2].max() < 1e-6 * expected  # held still before the push
    ramps = sorted(peaks)
    assert all(peaks[x] > peaks[y] for x, y in itertools.pairwise(ramps))


@pytest.mark.parametrize("start_s", [0.0, 0.01, 0.02])
@pytest.mark.parametrize("cfg", [CT, PID], ids=lambda c: c.kind)
def test_divergence_time_is_the_step_that_diverged(planar, cfg, start_s):
    # A one-step push too strong for MuJoCo in step k = start_s / h: the log keeps rows
    # 0 .. k-1 (the states before the bad step), on the Python loop and the rollout alike.
    push = Push("link2", (0.0, 0.0, 1e300), start_s=start_s, duration_s=0.01)
    log = simulate(planar, MOVE, cfg, duration_s=0.5, timestep_s=0.01, disturbances=[push])
    k = round(start_s / 0.01)
    assert log.diverged and log.diverged_at == pytest.approx(start_s)
    assert log.steps == k and np.all(np.isfinite(log.q))


@pytest.mark.parametrize("cfg", [CT, PDG, PID], ids=lambda c: c.kind)
def test_body_poses_kept_at_the_pose_rate_are_those_of_every_step(planar, cfg):
    """`pose_rate_hz` keeps every stride-th body pose and the last (as the recording thins them),
    the very values the every-step log holds there; nothing else in the log changes."""
    every = simulate(planar, MOVE, cfg, duration_s=0.5055)
    kept = simulate(planar, MOVE, cfg, duration_s=0.5055, pose_rate_hz=100.0)
    n = every.steps
    np.testing.assert_array_equal(kept.body_rows, [*range(0, n, 10), n - 1])
    np.testing.assert_array_equal(kept.body_pos, every.body_pos[kept.body_rows])
    np.testing.assert_array_equal(kept.body_quat, every.body_quat[kept.body_rows])
    assert every.body_rows is None and every.body_pos.shape[0] == n
    for name in ("t", "q", "qd", "qdd", "tau", "ee_pos", "ee_quat", "q_ref"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(every, name))


@pytest.mark.parametrize("cfg", [CT, PID], ids=lambda c: c.kind)
def test_kept_body_poses_end_with_a_diverged_log(planar, cfg):
    push = Push("link2", (0.0, 0.0, 1e300), start_s=0.0255, duration_s=0.001)
    log = simulate(planar, MOVE, cfg, duration_s=0.5, disturbances=[push], pose_rate_hz=100.0)
    assert log.diverged and log.steps == 26
    np.testing.assert_array_equal(log.body_rows, [0, 10, 20])
    assert log.body_pos.shape[0] == log.body_quat.shape[0] == 3 and np.all(np.isfinite(log.body_pos))


@pytest.mark.parametrize("name", ["panda", "jaco", "ur5e"])
def test_inverse_and_gravity_is_mujocos_inverse_dynamics_and_at_rest(name, monkeypatch):
    """One pass gives what two `mj_inverse` passes give: the reference's inverse dynamics, and g(q)
    equal to `mj_inverse(q, 0, 0)` wherever it says so (`at_rest`), each to rounding (the batch
    sums in another order than MuJoCo); the jaco's friction loss is a constraint MuJoCo keeps at
    rest, so there it must say no."""
    from trajsim.sim import batch_inverse
    from trajsim.sim.dynamics import inverse_and_gravity, reference_dynamics

    monkeypatch.setattr(batch_inverse, "MIN_ROWS", 1)  # the batch, on these 50 rows

    robot = load_robot(name)
    rng = np.random.default_rng(3)
    lo, hi = robot.spec.limits.position_lower, robot.spec.limits.position_upper
    q = rng.uniform(np.maximum(lo, -3.0), np.minimum(hi, 3.0), (50, robot.dof))
    qd, qdd = rng.normal(0, 1, q.shape), rng.normal(0, 5, q.shape)
    tau, g, at_rest = inverse_and_gravity(robot.model, robot, q, qd, qdd)
    assert np.array_equal(tau, reference_dynamics(robot, q, qd, qdd, path=False)[0])
    rest = reference_dynamics(robot, q, 0 * qd, 0 * qdd, path=False)[0]
    frictionloss = bool(np.any(robot.model.dof_frictionloss))
    assert at_rest is not frictionloss
    def mujoco_rows(qd_rows, qdd_rows):
        data, out = mujoco.MjData(robot.model), np.empty_like(q)
        for k in range(q.shape[0]):
            data.qpos[robot.qpos_adr], data.qvel[robot.dof_adr] = q[k], qd_rows[k]
            data.qacc[robot.dof_adr] = qdd_rows[k]
            mujoco.mj_inverse(robot.model, data)
            out[k] = data.qfrc_inverse[robot.dof_adr]
        return out

    scale = 1e-12 * (1.0 + np.abs(tau).max())
    np.testing.assert_allclose(tau, mujoco_rows(qd, qdd), rtol=0, atol=scale)
    if at_rest:
        np.testing.assert_allclose(g, mujoco_rows(0 * qd, 0 * qdd), rtol=0, atol=scale)
        np.testing.assert_allclose(g, rest, rtol=0, atol=scale)
        from trajsim.sim.dynamics import gravity_after_inverse, has_rest_force

        assert not has_rest_force(robot.model)
        data = mujoco.MjData(robot.model)  # the online path's one row at a time
        data.qpos[robot.qpos_adr], data.qvel[robot.dof_adr], data.qacc[robot.dof_adr] = q[7], qd[7], qdd[7]
        mujoco.mj_inverse(robot.model, data)
        assert data.nefc == 0
        here = gravity_after_inverse(robot.model, data, robot.dof_adr, np.zeros(robot.model.nv))
        np.testing.assert_allclose(here, rest[7], rtol=0, atol=scale)
    beyond = q.copy()
    beyond[0, 0] = hi[0] + 0.1  # a joint limit crossed: a constraint at rest
    if np.isfinite(hi[0]) and robot.model.jnt_limited[robot.model.joint(robot.spec.joint_names[0]).id]:
        assert not inverse_and_gravity(robot.model, robot, beyond, qd, qdd)[2]


@pytest.mark.parametrize("cfg", [CT, PID], ids=lambda c: c.kind)
def test_logged_body_poses_are_the_bodies_frames_at_the_logged_angles(cfg):
    """Each row's body poses are MuJoCo's own forward kinematics (xpos, xquat: the body frames,
    not their centres of mass) at that row's joint angles, on the per-step loop (computed_torque)
    and on the rollout path (pid_feedforward's sensors) alike. The Panda's links have their
    centres of mass off their frames (body 3 by about 2 cm), so the two cannot be confused."""
    panda = load_robot("panda")
    h = panda.home
    move = PiecewisePolynomial([0.0, 0.3], np.stack([np.zeros((1, 7)), np.full((1, 7), 0.5 / 0.3), h[None]]))
    log = simulate(panda, move, cfg, duration_s=0.3)
    data = mujoco.MjData(panda.model)
    for k in (0, log.steps // 2, log.steps - 1):
        data.qpos[:] = log.q[k]
        mujoco.mj_kinematics(panda.model, data)
        np.testing.assert_allclose(log.body_pos[k], data.xpos, atol=1e-9)
        np.testing.assert_allclose(np.abs(np.sum(log.body_quat[k] * data.xquat, axis=1)), 1.0, atol=1e-9)


def test_logged_quaternions_are_mujocos_mat2quat_on_every_branch():
    """`ee_quaternions` (all rows at once) against `mju_mat2Quat` row by row: random rotations, each
    of its four branches' half-turns, the identity, and a degenerate (zero) matrix."""
    from trajsim.sim.log import ee_quaternions

    rng = np.random.default_rng(3)
    quats = rng.normal(size=(4000, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    mats = np.full((quats.shape[0] + 7, 9), 7.0)  # the last row stays: a log cut short
    for i, q in enumerate(quats):
        mujoco.mju_quat2Mat(mats[i], q)
    # Half-turns about x, y, z, the identity, a zero matrix and a scaled one (normalised as MuJoCo does).
    diagonals = ((1, -1, -1), (-1, 1, -1), (-1, -1, 1), (1, 1, 1), (0, 0, 0), (1.5, 1.5, 1.5))
    mats[-7:-1] = [np.diag(d).ravel() for d in diagonals]
    rows = mats.shape[0] - 1
    got = ee_quaternions(mats, rows)
    want = np.zeros_like(got)
    for i in range(rows):
        mujoco.mju_mat2Quat(want[i], mats[i])
    # Equal here bit for bit; a MuJoCo build that fuses its norm's multiply-adds may round the last bit apart.
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-15)
    assert np.all(got[rows:] == 0.0)
    branches = {int(np.argmax(np.abs(q))) for q in want[: quats.shape[0]]}
    assert branches == {0, 1, 2, 3}
