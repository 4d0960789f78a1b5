"""The per-step loop of a realistic plant: sensing, sample-and-hold, torque-rate limit, Gaz friction.

What MuJoCo cannot do inside a step, done between steps in Python, each in one line:

- sensing: the controller sees the motor side (the link side with `link_sensing`) plus Gaussian
  noise (drawn up front from the scenario's seed, so a run is identical run to run), quantised
  to `encoder_resolution`;
- control rate: the controller computes every m = (physics rate / control rate) steps and its
  command is held in between;
- torque-rate limit: the command moves by at most `torque_rate_limit` x (its period) per update;
- identified friction: Gaz et al.'s sigmoid of the motor velocity into ``qfrc_applied`` every
  physics step (explicit: its slope, 0.7-1.95 N m s/rad, is far below what 1 ms steps resolve).

joint_impedance senses the motor side, the link side (for gravity) and the gear's torque
(`trajsim.sim.joint_impedance`).
With pid_feedforward the PID runs in MuJoCo's plugin every physics step (as a joint drive does)
reading the motor hinge; the loop shifts its setpoint by (true - sensed) and its feed-forward by
``K_d (qd_true - qd_sensed)`` so that the PID acts on the sensed state exactly, and holds only
the outer command (reference and feed-forward) at the control rate; under a torque-rate limit
the PID is computed here with the plugin's rule (the limit bounds the whole torque command).
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from trajsim.plant.config import PlantConfig
from trajsim.plant.friction import gaz_friction_fn
from trajsim.plant.model import PlantIndex, link_and_motor_rows, prime_actuators, set_initial_state
from trajsim.sim.controllers import ControllerConfig, motor_ids
from trajsim.sim.dynamics import contiguous_index, gravity_after_inverse, has_rest_force
from trajsim.sim.joint_impedance import ImpedancePlan, share_row_fn
from trajsim.sim.log import body_pose_arrays, close_loop_log, reference_rows
from trajsim.sim.pid_rollout import bad_state_counters, divergence_text
from trajsim.sim.servo import motor_angle


def measurement_noise(plant: PlantConfig, n: int, dof: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity noise for `n` samples, (n, dof) each, from `seed` (zeros when off)."""
    rng = np.random.default_rng(seed)
    pos = (
        rng.standard_normal((n, dof)) * plant.noise_position
        if plant.noise_position > 0
        else np.zeros((n, dof))
    )
    vel = (
        rng.standard_normal((n, dof)) * plant.noise_velocity
        if plant.noise_velocity > 0
        else np.zeros((n, dof))
    )
    return pos, vel


def quantise(q: np.ndarray, resolution_rad: float) -> np.ndarray:
    """`q` rounded to the nearest multiple of `resolution_rad` (unchanged for 0)."""
    return np.rint(q * (1.0 / resolution_rad)) * resolution_rad if resolution_rad > 0 else q


def plant_loop(
    robot,
    model: mujoco.MjModel,
    nominal: mujoco.MjModel,
    index: PlantIndex,
    plant: PlantConfig,
    controller: ControllerConfig,
    pids: np.ndarray | None,
    ref,
    generator,
    xfrc: np.ndarray | None,
    n: int,
    h: float,
    seed: int,
    ff: np.ndarray | None,
    body_rows: np.ndarray,
    *,
    setpoint: np.ndarray | None = None,
    stiffness: np.ndarray | None = None,
    impedance: ImpedancePlan | None = None,
) -> dict:
    """Run `n` steps of the plant under the controller; the log dict `simulate` packs.

    Written for speed as the rigid loop is (`trajsim.sim.simulation`): MjData views and log rows
    hoisted, slices for addresses, every optional stage skipped by a flag rather than done as
    a no-op. `setpoint`: the motor PID's (a servo's motor reference), else the reference itself;
    `stiffness`: a servo's, whose online motor reference adds the gear's deflection. `impedance`:
    a joint_impedance's plan, `ff` then its reference share (`ImpedancePlan.reference_share`).
    `pids` None under pid_feedforward: its PID computed here, at the control rate (a user torque
    law, which the torque-rate limit then bounds).
    """
    dof, kind = robot.dof, controller.kind
    kp, kd, ki = controller.gains(dof)
    data, cdata = mujoco.MjData(model), mujoco.MjData(nominal)
    motors = contiguous_index(motor_ids(model, np.array([model.joint(j).id for j in robot.spec.joint_names])))
    pids = contiguous_index(pids) if pids is not None else None
    nqa, nda = contiguous_index(robot.qpos_adr), contiguous_index(robot.dof_adr)  # the nominal model's
    mq, md, dq, dd = index.motor_qpos, index.motor_dof, index.defl_qpos, index.defl_dof
    elastic = dq is not None
    online, q_ref, qd_ref, qdd_ref = reference_rows(ref, generator, n, dof, h)
    if setpoint is None and stiffness is not None:  # online: the motor reference row by row
        setpoint = np.zeros((n, dof))
        setpoint[0] = motor_angle(q_ref[0], _at_rest(nominal, cdata, nqa, nda, q_ref[0]), stiffness)
    # An impedance starts with the link on the reference (its motor reference holds the gear's sag).
    start = replace(plant, link_sensing=True) if impedance is not None and elastic else plant
    set_initial_state(model, data, index, start, q_ref[0] if setpoint is None else setpoint[0], qd_ref[0])
    noise_q, noise_qd = measurement_noise(plant, n, dof, seed)
    noisy = plant.noise_position > 0 or plant.noise_velocity > 0
    res = plant.encoder_resolution
    inv_res = 1.0 / res if res > 0.0 else 0.0
    hold, rate = control_hold(plant, h)
    # Scalars as arrays: a Python float operand costs numpy ~0.3 us more a call than an array of it.
    inv_res_a, res_a = np.full(dof, inv_res), np.full(dof, res)
    rate_hi, rate_lo = (None, None) if rate is None else (np.full(dof, rate), np.full(dof, -rate))
    friction = gaz_friction_fn(plant.identified) if plant.friction == "identified" else None
    link_side = plant.link_sensing and elastic and impedance is None  # an impedance senses both
    log = _log_rows(n, model, dof, body_rows.size)
    pose_at, j = [*body_rows.tolist(), n], 0  # the next row whose poses are kept (n: none left)
    lqpos, lqvel, lqacc, ee_mat = log.pop("qpos"), log.pop("qvel"), log.pop("qacc"), log.pop("ee_mat")
    ltau, lee, lbp, lbq = log["tau"], log["ee_pos"], log["body_pos"], log["body_quat"]
    qs_buf, qds_buf, delta = np.empty(dof), np.empty(dof), np.empty(dof)
    qpos, qvel, qacc, ctrl, frc_act = data.qpos, data.qvel, data.qacc, data.ctrl, data.qfrc_actuator
    xpos, xquat, site_xpos, site_xmat = data.xpos, data.xquat, data.site_xpos, data.site_xmat
    # A view when the motor dofs are evenly spaced (basic indexing), else a buffer copied in.
    applied_m = data.qfrc_applied[md] if isinstance(md, slice) else np.zeros(dof)
    xfrc_applied = data.xfrc_applied.reshape(-1)
    cqpos, cqvel, cqacc, cfrc = cdata.qpos, cdata.qvel, cdata.qacc, cdata.qfrc_inverse
    sid = robot.ee_site_id
    # MjData views taken once where the addresses are slices (basic indexing: views into the live
    # arrays, which each step refreshes in place); index arrays gather a copy per step instead.
    views = all(isinstance(a, slice) for a in (mq, md, dq, dd) if a is not None)
    m_q, m_qd = (qpos[mq], qvel[md]) if views else (None, None)
    d_q, d_qd = (qpos[dq], qvel[dd]) if views and elastic else (None, None)
    tau_m, ee_pos, ee_rot = frc_act[md], site_xpos[sid], site_xmat[sid]  # copied into the log at once
    bad, clean = bad_state_counters(data)
    every_pose = body_rows.size == n
    inverse, step = mujoco.mj_inverse, mujoco.mj_step
    kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne
    gravity = np.zeros(nominal.nv)
    rest_by_rne = not has_rest_force(nominal)
    gravity_a = gravity[nda] if isinstance(nda, slice) else None  # a view, refreshed by each mj_rne
    new_buf, link_q = np.empty(dof), cqpos[nqa] if isinstance(nqa, slice) else None
    command = np.zeros(dof)
    outer_ff, outer_ref = np.zeros(dof), np.zeros(dof)
    q_s = qd_s = None
    ct, ji = kind == "computed_torque", impedance is not None
    pid = kind == "pid_feedforward" and pids is not None
    pid_here = kind == "pid_feedforward" and pids is None
    integral, period = np.zeros(dof), hold * h  # the in-loop PID's (the plugin's own rule)
    period_a = np.full(dof, period)
    imax = np.inf if controller.imax_nm is None else controller.imax_nm
    i_max = np.full(dof, imax) / np.maximum(ki, 1e-300)  # the plugin clips the integral at imax / ki
    if ji:  # the joint torque the sensors read: the gear's spring and damper
        k_gear = plant.joint_stiffness if elastic else np.zeros(dof)
        d_gear = plant.joint_damping if elastic and plant.joint_damping is not None else np.zeros(dof)
        k_ji, d_ji, gain = impedance.stiffness, impedance.damping, impedance.torque_gain
        tau_j = np.zeros(dof)
        rest_gain = 1.0 - gain
        share_row = share_row_fn(impedance, robot) if ff is None else None
    # The reference's share of the control law, vectorised ahead: per step only the measured part.
    acc_ref = None if online or not ct else qdd_ref + kp * q_ref + kd * qd_ref
    tmp = np.empty(dof)
    rows, div_k = n, None
    for k in range(n):
        lqpos[k] = qpos
        lqvel[k] = qvel
        if not views:
            m_q, m_qd = qpos[mq], qvel[md]
            if elastic:
                d_q, d_qd = qpos[dq], qvel[dd]
        q_m, qd_m = m_q, m_qd
        if link_side or online:
            q_l, qd_l = (q_m + d_q, qd_m + d_qd) if elastic else (q_m, qd_m)
        if online and k > 0:
            q_ref[k], qd_ref[k], qdd_ref[k] = generator.step(h, (q_l if link_side else q_m).copy())
        update = k % hold == 0
        if update or pid:  # a drive's PID senses every physics step
            q_s, qd_s = (q_l, qd_l) if link_side else (q_m, qd_m)
            if noisy:
                q_s = np.add(q_s, noise_q[k], qs_buf)
                qd_s = np.add(qd_s, noise_qd[k], qds_buf)
            if res > 0.0:
                q_s = np.multiply(q_s, inv_res_a, qs_buf)
                np.rint(q_s, q_s)
                q_s *= res_a
        if pid:
            if update:
                if ff is None:  # online: the reference's inverse dynamics now
                    cqpos[nqa] = q_ref[k]
                    cqvel[nda] = qd_ref[k]
                    cqacc[nda] = qdd_ref[k]
                    inverse(nominal, cdata)
                    outer_ff = cfrc[nda] + kd * qd_ref[k]
                    if stiffness is not None:  # g(q_ref) on the kinematics mj_inverse left, where equal
                        if rest_by_rne and cdata.nefc == 0:
                            g_ref = gravity_after_inverse(nominal, cdata, nda, gravity)
                        else:
                            g_ref = _at_rest(nominal, cdata, nqa, nda, q_ref[k])  # after outer_ff is taken
                        setpoint[k] = motor_angle(q_ref[k], g_ref, stiffness)
                else:
                    outer_ff = ff[k]
                outer_ref = q_ref[k] if setpoint is None else setpoint[k]
            ctrl[motors] = outer_ff + kd * (qd_m - qd_s)
            ctrl[pids] = outer_ref + (q_m - q_s)
        elif update:
            if not (ji and elastic):  # an elastic impedance's gravity reads the link angles instead
                cqpos[nqa] = q_s
            if ct:
                cqvel[nda] = qd_s
                if acc_ref is None:
                    cqacc[nda] = qdd_ref[k] + kp * (q_ref[k] - q_s) + kd * (qd_ref[k] - qd_s)
                else:
                    np.multiply(kp, q_s, tmp)
                    tmp += kd * qd_s
                    np.subtract(acc_ref[k], tmp, cqacc[nda])
                inverse(nominal, cdata)
                new = cfrc[nda]
            elif ji:  # u = B B_theta^-1 u_theta + (I - B B_theta^-1) tau_J
                share = ff[k] if ff is not None else share_row(q_ref[k], qd_ref[k], qdd_ref[k])
                if elastic:  # gravity at the link angles, the impedance on the motor's
                    if link_q is not None:
                        np.add(q_m, d_q, link_q)
                    else:
                        cqpos[nqa] = q_m + d_q
                kinematics(nominal, cdata)
                com_pos(nominal, cdata)
                rne(nominal, cdata, 0, gravity)
                # share - K q_s - D qd_s + g, then B/B_theta (that) - (1 - B/B_theta)(K delta + D delta'):
                # the same operations in the same order as the expression, into buffers.
                new = np.multiply(k_ji, q_s, new_buf)
                np.subtract(share, new, new)
                np.subtract(new, np.multiply(d_ji, qd_s, tmp), new)
                np.add(new, gravity_a if gravity_a is not None else gravity[nda], new)
                if elastic:
                    np.multiply(k_gear, d_q, tau_j)
                    tau_j += np.multiply(d_gear, d_qd, tmp)
                    new *= gain
                    new -= np.multiply(rest_gain, tau_j, tmp)  # tau_J = -(K delta + D delta')
            elif pid_here:  # the plugin's law: kp e + ki int e - kd qd + ff, int e clipped to imax / ki
                if ff is None:
                    cqpos[nqa], cqvel[nda], cqacc[nda] = q_ref[k], qd_ref[k], qdd_ref[k]
                    inverse(nominal, cdata)
                    outer_ff = cfrc[nda] + kd * qd_ref[k]
                else:
                    outer_ff = ff[k]
                err = q_ref[k] - q_s
                integral += err * period_a
                np.clip(integral, -i_max, i_max, out=integral)
                new = outer_ff + kp * err + ki * integral - kd * qd_s  # integral: this error included
            else:  # pd_gravity: g(q) is the Newton-Euler bias at zero velocity
                kinematics(nominal, cdata)
                com_pos(nominal, cdata)
                rne(nominal, cdata, 0, gravity)
                new = kp * (q_ref[k] - q_s) + kd * (qd_ref[k] - qd_s) + gravity[nda]
            if rate is not None and k > 0:
                np.subtract(new, command, delta)
                np.minimum(delta, rate_hi, out=delta)
                np.maximum(delta, rate_lo, out=delta)
                command += delta
                ctrl[motors] = command
            elif rate is not None:
                command[:] = new
                ctrl[motors] = command
            else:  # no limit: the command is the law's, as it is
                ctrl[motors] = new
        if k == 0:
            prime_actuators(model, data, ctrl)
        if friction is not None:
            friction(qd_m, applied_m)
            if not views:
                data.qfrc_applied[md] = applied_m
        if xfrc is not None:
            xfrc_applied[:] = xfrc[k]
        step(model, data)
        if bad.tobytes() != clean:
            rows, div_k = k, k
            break
        lqacc[k] = qacc
        ltau[k] = tau_m if views else frc_act[md]
        lee[k] = ee_pos
        ee_mat[k] = ee_rot
        if every_pose or k == pose_at[j]:
            lbp[j] = xpos
            lbq[j] = xquat
            j += 1
    log.update(link_and_motor_rows(index, lqpos, lqvel, lqacc))
    return close_loop_log(log, ee_mat, (q_ref, qd_ref, qdd_ref), rows, div_k, divergence_text(data))


def _at_rest(nominal: mujoco.MjModel, cdata: mujoco.MjData, nqa, nda, q: np.ndarray) -> np.ndarray:
    """g(q): the nominal model's inverse dynamics at rest, as the sampled path's `feedforward(q, 0, 0)`
    gives it (an online servo's motor reference, once per control update)."""
    cdata.qpos[nqa], cdata.qvel[nda], cdata.qacc[nda] = q, 0.0, 0.0
    mujoco.mj_inverse(nominal, cdata)
    return cdata.qfrc_inverse[nda].copy()


def control_hold(plant: PlantConfig, h: float) -> tuple[int, float | None]:
    """(physics steps a command is held, the most it may move per update or None): the control
    rate as a whole number of steps of `h`, and the torque-rate limit over that period."""
    hold = 1 if plant.control_rate_hz is None else round(1.0 / (plant.control_rate_hz * h))
    rate = None if plant.torque_rate_limit is None else plant.torque_rate_limit * hold * h
    return hold, rate


def _log_rows(n: int, model: mujoco.MjModel, dof: int, poses: int) -> dict[str, np.ndarray]:
    """The loop's empty log rows. Whole qpos / qvel / qacc rows are logged (one copy each) and
    split into link and motor side after the loop, vectorised; `ee_mat` becomes quaternions."""
    log = {"qpos": np.empty((n, model.nq)), "qvel": np.empty((n, model.nv)), "qacc": np.empty((n, model.nv))}
    log.update(tau=np.empty((n, dof)), ee_pos=np.empty((n, 3)), ee_mat=np.empty((n, 9)))
    log["body_pos"], log["body_quat"] = body_pose_arrays(poses, model.nbody)
    return log
