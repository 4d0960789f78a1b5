"""The per-step loop of a drive's PID on a realistic plant, lean: servo and pid_feedforward on a
sampled reference, sensed on the motor side at every physics step.

The PID plugin reads the true motor hinge; the sensed state differs from it by the noise (drawn up
front from the seed) and the encoder's quantisation. The noise's share of the command, a setpoint
shifted by -n and a feed-forward by -K_d n_qd, is known before the run, so it is folded into one
control row per step ahead (`command_rows`); per step only what depends on the state is left: the
quantisation of the sensed angle, Gaz et al.'s friction of the motor velocity, the step and its
log. On the realistic Panda a whole servo run, the feed-forward's inverse dynamics ahead
included (`trajsim.sim.batch_inverse`, about 2.5 us a sample), takes about 2x a bare Python
`mj_step` loop of the same model (benchmarks/bench_sim.py, `plant_servo`). What is left
per step is numpy's per-call cost on 7-element arrays (~0.6 us a ufunc: six for the rounding, five
for the friction) and the log's row copies; the same arithmetic on Python floats measured slower in
the loop. A scenario's runs share those calls in lockstep (`trajsim.plant.lockstep.drive_lockstep`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajsim.plant.config import PlantConfig
from trajsim.plant.friction import gaz_friction_fn
from trajsim.plant.model import PlantIndex, link_and_motor_rows, prime_actuators
from trajsim.sim.log import body_pose_arrays
from trajsim.sim.pid_rollout import PidVariant, bad_state_counters, divergence_text


def drive_loop_applies(plant: PlantConfig, h: float, online: bool) -> bool:
    """Whether `drive_loop` can run the plant: a sampled reference, motor-side sensing at every
    physics step (no hold) and no torque-rate limit (the plugin's torque is out of its reach)."""
    every_step = plant.control_rate_hz is None or round(1.0 / (plant.control_rate_hz * h)) == 1
    return not online and every_step and not plant.link_sensing and plant.torque_rate_limit is None


def command_rows(
    variant: PidVariant, nu: int, ff: np.ndarray, setpoint: np.ndarray, kd: np.ndarray, noise
) -> np.ndarray:
    """(n, nu) controls: motors ff - K_d n_qd, PID setpoints setpoint - n_q (the sensed state's noise)."""
    rows = np.zeros((ff.shape[0], nu))
    rows[:, variant.motors] = ff - kd * noise[1]
    rows[:, variant.pids] = setpoint - noise[0]
    return rows


def drive_loop(
    model: mujoco.MjModel,
    variant: PidVariant,
    index: PlantIndex,
    plant: PlantConfig,
    data: mujoco.MjData,
    rows: np.ndarray,
    noise_q: np.ndarray,
    xfrc: np.ndarray | None,
    body_rows: np.ndarray,
) -> dict:
    """Step `data` (set at the start) through the command `rows`; the log dict
    `simulate` packs (without the reference rows, which the caller adds)."""
    n, dof = rows.shape[0], noise_q.shape[1]
    mq, md = index.motor_qpos, index.motor_dof
    res = plant.encoder_resolution
    inv_res = 1.0 / res if res > 0.0 else 0.0
    friction = gaz_friction_fn(plant.identified) if plant.friction == "identified" else None
    lqpos, lqvel, lqacc = np.empty((n, model.nq)), np.empty((n, model.nv)), np.empty((n, model.nv))
    width = variant.ee_quat_adr + 4  # tau, ee_pos, ee_quat: the variant's first sensors
    lsens = np.empty((n, width))
    lbp, lbq = body_pose_arrays(body_rows.size, model.nbody)
    every_pose = body_rows.size == n  # every step's poses (no row test per step)
    pose_at, j = [*body_rows.tolist(), n], 0
    # MjData views taken once: basic indexing gives views into the live arrays, which each step
    # refreshes in place, where indexing per step costs a new view (or a gather) every time.
    qpos, qvel, qacc, ctrl = data.qpos, data.qvel, data.qacc, data.ctrl
    motor_q = qpos[mq] if isinstance(mq, slice) else None
    motor_qd = qvel[md] if isinstance(md, slice) else None
    sens, xpos, xquat = data.sensordata[:width], data.xpos, data.xquat
    applied_m = data.qfrc_applied[md] if isinstance(md, slice) else np.zeros(dof)
    xfrc_applied = data.xfrc_applied.reshape(-1)
    bad, clean = bad_state_counters(data)
    step = mujoco.mj_step
    ctrl_p = ctrl[variant.pids[0] : variant.pids[-1] + 1]
    contiguous = np.array_equal(variant.pids, variant.pids[0] + np.arange(dof))
    x, t = np.empty(dof), np.empty(dof)
    # The resolution as arrays: a Python float operand costs numpy ~0.3 us more a call (its scalar
    # conversion) than an array of it; the products are the same.
    inv_res_a, res_a = np.full(dof, inv_res), np.full(dof, res)
    out_rows, div_k = n, None
    for k in range(n):
        lqpos[k] = qpos
        lqvel[k] = qvel
        ctrl[:] = rows[k]
        if res > 0.0:  # the sensed angle's rounding: setpoint - (Q(x) - x), x = q + n
            np.add(motor_q if motor_q is not None else qpos[mq], noise_q[k], x)
            np.multiply(x, inv_res_a, t)
            np.rint(t, t)
            t *= res_a
            t -= x
            if contiguous:
                ctrl_p -= t
            else:
                ctrl[variant.pids] -= t
        if k == 0:  # lag and delay line start as if this command had always been applied
            prime_actuators(model, data, ctrl)
        if friction is not None:
            friction(motor_qd if motor_qd is not None else qvel[md], applied_m)
            if motor_qd is None:
                data.qfrc_applied[md] = applied_m
        if xfrc is not None:
            xfrc_applied[:] = xfrc[k]
        step(model, data)
        if bad.tobytes() != clean:
            out_rows, div_k = k, k
            break
        lqacc[k] = qacc
        lsens[k] = sens
        if every_pose or k == pose_at[j]:
            lbp[j] = xpos
            lbq[j] = xquat
            j += 1
    log = {"tau": lsens[:, variant.tau_adr], "ee_pos": lsens[:, variant.ee_pos_adr : variant.ee_pos_adr + 3]}
    log["ee_quat"] = lsens[:, variant.ee_quat_adr : variant.ee_quat_adr + 4]
    log.update(link_and_motor_rows(index, lqpos, lqvel, lqacc))
    log.update(body_pos=lbp, body_quat=lbq, rows=out_rows, diverged_k=div_k, divergence=divergence_text(data))
    return log

