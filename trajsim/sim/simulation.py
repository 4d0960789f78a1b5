"""`simulate`: a robot tracking a reference under a controller and disturbances, as a `SimLog`.

A fixed-step loop with control at every physics step. Row k of the log is the state at
``t_k = k h`` (before step k) with the torque, acceleration and poses MuJoCo computed in
that step's forward pass; rows run from t = 0 to `duration_s` inclusive.

Paths: computed_torque and pd_gravity run a Python loop (state feedback every step);
pid_feedforward on a `Trajectory` is open loop in Python's eyes (the PID lives inside
MuJoCo) and runs through `mujoco.rollout`. An `OnlineGenerator` needs the measured state
between steps, so with pid_feedforward it runs the same PID model in the Python loop.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import replace
from time import perf_counter

import mujoco
import numpy as np

from trajsim.controller_config import DRIVE_KINDS
from trajsim.plant.config import PlantConfig
from trajsim.plant.run import lockstep_model, run_plant, run_plant_many
from trajsim.sim.controllers import ControllerConfig, motor_ids
from trajsim.sim.disturbances import Disturbance, Payload, Push, add_payloads, check_bodies, push_schedule
from trajsim.sim.dynamics import contiguous_index
from trajsim.sim.joint_impedance import impedance_plan, share_row_fn
from trajsim.sim.log import (
    SimLog,
    body_pose_arrays,
    close_loop_log,
    kept_pose_rows,
    reference_rows,
    reference_samples,
)
from trajsim.sim.pid_rollout import bad_state_counters, divergence_text, feedforward, pid_variant, run_rollout
from trajsim.sim.robot import Robot
from trajsim.sim.servo import servo_as_pid
from trajsim.trajectory import OnlineGenerator, Trajectory


def _with_timestep(model: mujoco.MjModel, timestep_s: float) -> mujoco.MjModel:
    if model.opt.timestep == timestep_s:
        return model
    out = copy.copy(model)
    out.opt.timestep = timestep_s
    return out


def simulate(
    robot: Robot,
    reference: Trajectory | OnlineGenerator,
    controller: ControllerConfig,
    *,
    duration_s: float,
    disturbances: Sequence[Disturbance] = (),
    timestep_s: float | None = None,
    plant: PlantConfig | None = None,
    seed: int = 0,
    pose_rate_hz: float | None = None,
) -> SimLog:
    """Simulate `robot` tracking `reference` for `duration_s` seconds (reference + settle).

    The arm starts at the reference's initial position and velocity. Torques saturate at
    the model's ctrlrange / actuatorfrcrange, and the log holds the torque MuJoCo applied.
    A run MuJoCo finds unstable comes back truncated with `diverged_at`; it never raises.
    `plant` (None: the ideal rigid arm, exactly as without it) makes the arm realistic
    (`trajsim.plant.run`); `seed` seeds its measurement noise. `pose_rate_hz` keeps the
    body poses (for recordings only) at about that rate (`kept_pose_rows`); None: every step.

    Raises:
        ValueError: bad duration, timestep, reference dof, gains or disturbance body.
    """
    wall0 = perf_counter()
    h = _checked(robot, reference, duration_s, timestep_s, disturbances)
    n = round(duration_s / h) + 1
    times = np.arange(n) * h
    body_rows = kept_pose_rows(n, h, pose_rate_hz)
    online = not isinstance(reference, Trajectory)

    nominal = _with_timestep(robot.model, h)
    controller, nominal, plant, stiffness, impedance = _as_run(robot, controller, nominal, plant, h)
    kd = controller.gains(robot.dof)[1]
    if plant is not None:
        if online:
            reference.reset()
        out = run_plant(
            robot, nominal, controller, reference, disturbances, n, h, plant, seed, body_rows,
            stiffness, impedance,
        )  # fmt: skip
    else:
        out = _run_ideal(
            robot, nominal, controller, reference, disturbances, n, h, kd, online, times, body_rows, impedance
        )
    return _sim_log(out, times, body_rows, pose_rate_hz, perf_counter() - wall0)


def simulate_many(
    robot: Robot,
    references: Sequence[Trajectory | OnlineGenerator],
    controller: ControllerConfig,
    *,
    durations_s: Sequence[float],
    disturbances: Sequence[Disturbance] = (),
    timestep_s: float | None = None,
    plant: PlantConfig | None = None,
    seed: int = 0,
    pose_rate_hz: float | None = None,
) -> list[SimLog]:
    """`simulate` of each reference for its duration, under one controller, plant and disturbances:
    the same logs, number for number. Trajectories that `shares_a_batch` run in lockstep
    (`trajsim.plant.lockstep`: the per-step numpy calls shared by the runs), each log's
    ``wall_time_s`` then its share of the batch's by rows; anything else runs one by one.

    Raises:
        ValueError: as `simulate`, for any of the runs, before any runs.
    """
    if len(references) != len(durations_s):
        raise ValueError(f"{len(references)} references but {len(durations_s)} durations")
    wall0 = perf_counter()
    h = float(robot.model.opt.timestep if timestep_s is None else timestep_s)
    for reference, duration_s in zip(references, durations_s, strict=True):
        _checked(robot, reference, duration_s, timestep_s, disturbances)
    nominal = _with_timestep(robot.model, h)
    run_controller, nominal, on, stiffness, impedance = _as_run(robot, controller, nominal, plant, h)
    if on is not None and all(isinstance(r, Trajectory) for r in references):
        lengths = [round(d / h) + 1 for d in durations_s]
        body_rows = [kept_pose_rows(m, h, pose_rate_hz) for m in lengths]
        outs = run_plant_many(
            robot, nominal, run_controller, references, disturbances, lengths, h, on, seed, body_rows,
            stiffness, impedance,
        )  # fmt: skip
        if outs is not None:
            wall, rows = perf_counter() - wall0, sum(lengths)
            return [
                _sim_log(out, np.arange(m) * h, kept, pose_rate_hz, wall * m / rows)
                for out, m, kept in zip(outs, lengths, body_rows, strict=True)
            ]
    return [
        simulate(robot, reference, controller, duration_s=duration_s, disturbances=disturbances,
                 timestep_s=timestep_s, plant=plant, pose_rate_hz=pose_rate_hz, seed=seed)
        for reference, duration_s in zip(references, durations_s, strict=True)
    ]


def shares_a_batch(
    robot: Robot,
    controller: ControllerConfig,
    *,
    plant: PlantConfig | None,
    timestep_s: float | None = None,
    disturbances: Sequence[Disturbance] = (),
) -> bool:
    """Whether `simulate_many` runs two or more trajectories under `controller` on `plant` in
    lockstep (`trajsim.plant.run.lockstep_model`); a caller need not gather its runs otherwise."""
    if plant is None:
        return False
    h = float(robot.model.opt.timestep if timestep_s is None else timestep_s)
    run_controller, _, on, _, impedance = _as_run(robot, controller, _with_timestep(robot.model, h), plant, h)
    return lockstep_model(robot, run_controller, disturbances, h, on, impedance) is not None


def _checked(robot: Robot, reference, duration_s: float, timestep_s: float | None, disturbances) -> float:
    """The run's timestep after checking what `simulate` is given (ValueError naming the argument)."""
    if not (np.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"`duration_s` must be positive and finite, got {duration_s!r}")
    h = float(robot.model.opt.timestep if timestep_s is None else timestep_s)
    if not (np.isfinite(h) and 0.0 < h <= duration_s):
        raise ValueError(f"`timestep_s` must be positive, finite and <= duration_s, got {timestep_s!r}")
    online = not isinstance(reference, Trajectory)
    if online and not isinstance(reference, OnlineGenerator):
        kind = type(reference).__name__
        raise ValueError(f"`reference` must be a Trajectory or OnlineGenerator, got {kind}")
    if reference.dof != robot.dof:
        raise ValueError(f"`reference` has {reference.dof} dof, robot {robot.name!r} has {robot.dof}")
    check_bodies(robot.model, disturbances)
    return h


def _sim_log(out: dict, times: np.ndarray, body_rows: np.ndarray, pose_rate_hz: float | None, wall_s: float):
    """The `SimLog` of a run path's log dict: rows cut where the run stopped, arrays contiguous."""
    rows = out["rows"]
    poses = int(np.searchsorted(body_rows, rows))  # the kept rows before the log ends
    log = {
        k: np.ascontiguousarray(v[: poses if k in ("body_pos", "body_quat") else rows])
        for k, v in out.items()
        if isinstance(v, np.ndarray)
    }
    if "q_motor" not in log:  # a rigid arm: motor and link side are one
        log["q_motor"], log["qd_motor"] = log["q"], log["qd"]
    return SimLog(
        t=times[:rows].copy(),
        **log,
        diverged_at=None if out["diverged_k"] is None else float(times[out["diverged_k"]]),
        divergence=out["divergence"],
        wall_time_s=wall_s,
        body_rows=None if pose_rate_hz is None else body_rows[:poses],
    )


def _as_run(robot: Robot, controller: ControllerConfig, nominal, plant: PlantConfig | None, h: float):
    """(controller, nominal model, plant, stiffness, impedance) as the run paths take them: a servo
    as the motor-hinge PID it is with its own feed-forward model and the gear stiffness its motor
    reference compensates (None on rigid joints); a joint_impedance with its `ImpedancePlan`;
    under the robot's own joint controllers no user torque-rate limit."""
    if plant is not None and controller.kind in DRIVE_KINDS:
        plant = replace(plant, torque_rate_limit=None)  # libfranka's rule for user torques only
    if controller.kind == "servo":
        controller, nominal, stiffness = servo_as_pid(robot, nominal, controller, plant, h)
        return controller, nominal, plant, stiffness, None
    if controller.kind == "joint_impedance":
        impedance = impedance_plan(robot, nominal, controller, plant, h)
        return controller, impedance.model, plant, None, impedance
    return controller, nominal, plant, None, None


def _run_ideal(
    robot, nominal, controller, reference, disturbances, n, h, kd, online, times, body_rows, impedance
) -> dict:
    """The rigid, exactly known arm: the rollout fast path or the per-step loop."""
    pid = controller.kind == "pid_feedforward"
    variant = pid_variant(robot, controller, h) if pid else None
    payloads = [d for d in disturbances if isinstance(d, Payload)]
    plant = add_payloads(variant.model if pid else nominal, payloads)
    xfrc = push_schedule(plant, [d for d in disturbances if isinstance(d, Push)], n, h)

    if online:
        reference.reset()
        ref = None
    else:
        ref = reference_samples(reference, times)
    if pid and not online:
        ff = feedforward(nominal, robot, *ref) + kd * ref[1]
        out = run_rollout(variant, plant, robot, ff, ref[0], xfrc, ref[0][0], ref[1][0], body_rows=body_rows)
        out["q_ref"], out["qd_ref"], out["qdd_ref"] = ref
    else:
        share = None if impedance is None or online else impedance.reference_share(robot, *ref)
        out = _python_loop(
            robot, plant, nominal, controller, variant, ref, reference, xfrc, n, h, body_rows,
            impedance, share,
        )  # fmt: skip
    return out


def _python_loop(
    robot, plant, nominal, controller, variant, ref, generator, xfrc, n, h, body_rows, impedance, share
) -> dict:
    """The per-step loop: read state, compute torque, step, log (hoisted, preallocated); body
    poses at `body_rows` only. A joint_impedance on the rigid arm is its u_theta (no deflection for
    the torque loop), `share` its reference part (`ImpedancePlan.reference_share`; None online)."""
    dof, kind = robot.dof, controller.kind
    kp, kd, _ = controller.gains(dof)
    # Slices where addresses are contiguous: basic indexing is several times cheaper per step.
    qa, da = contiguous_index(robot.qpos_adr), contiguous_index(robot.dof_adr)
    data, cdata = mujoco.MjData(plant), mujoco.MjData(nominal)
    motors = motor_ids(plant, np.array([plant.joint(j).id for j in robot.spec.joint_names]))
    if not np.all(plant.actuator_gear[motors, 0] == 1.0):
        raise ValueError(f"robot {robot.name!r}: motors must have gear 1 (ctrl = joint torque)")
    motors = contiguous_index(motors)
    pids = contiguous_index(variant.pids) if variant is not None else None
    online, q_ref, qd_ref, qdd_ref = reference_rows(ref, generator, n, dof, h)
    data.qpos[qa] = q_ref[0]
    data.qvel[da] = qd_ref[0]
    log = {k: np.empty((n, dof)) for k in ("q", "qd", "qdd", "tau")}
    log["ee_pos"], ee_mat = np.empty((n, 3)), np.empty((n, 9))
    log["body_pos"], log["body_quat"] = body_pose_arrays(body_rows.size, plant.nbody)
    pose_at, j = [*body_rows.tolist(), n], 0  # the next row whose poses are kept (n: none left)
    lq, lqd, lqdd, ltau = log["q"], log["qd"], log["qdd"], log["tau"]
    lee, lbp, lbq = log["ee_pos"], log["body_pos"], log["body_quat"]
    qpos, qvel, qacc, ctrl, frc_act = data.qpos, data.qvel, data.qacc, data.ctrl, data.qfrc_actuator
    xpos, xquat, site_xpos, site_xmat = data.xpos, data.xquat, data.site_xpos, data.site_xmat
    xfrc_applied = data.xfrc_applied.reshape(-1)
    cqpos, cqvel, cqacc, cfrc = cdata.qpos, cdata.qvel, cdata.qacc, cdata.qfrc_inverse
    sid = robot.ee_site_id
    bad, clean = bad_state_counters(data)
    inverse, step = mujoco.mj_inverse, mujoco.mj_step
    kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne
    gravity = np.zeros(nominal.nv)
    ct, pdg, ji = kind == "computed_torque", kind == "pd_gravity", impedance is not None
    share_row = share_row_fn(impedance, robot) if ji and share is None else None
    rows, div_k = n, None
    for k in range(n):
        q = qpos[qa]
        qd = qvel[da]
        lq[k] = q
        lqd[k] = qd
        if online and k > 0:
            q_ref[k], qd_ref[k], qdd_ref[k] = generator.step(h, lq[k].copy())
        if ct:
            cqpos[:] = qpos
            cqvel[:] = qvel
            cqacc[da] = qdd_ref[k] + kp * (q_ref[k] - q) + kd * (qd_ref[k] - qd)
            inverse(nominal, cdata)
            ctrl[motors] = cfrc[da]
        elif pdg:
            # g(q): recursive Newton-Euler bias at zero velocity (cqvel stays 0).
            cqpos[:] = qpos
            kinematics(nominal, cdata)
            com_pos(nominal, cdata)
            rne(nominal, cdata, 0, gravity)
            ctrl[motors] = kp * (q_ref[k] - q) + kd * (qd_ref[k] - qd) + gravity[da]
        elif ji:  # rigid: u = u_theta, g(q) at the measured angles as for pd_gravity
            cqpos[:] = qpos
            kinematics(nominal, cdata)
            com_pos(nominal, cdata)
            rne(nominal, cdata, 0, gravity)
            row = share[k] if share is not None else share_row(q_ref[k], qd_ref[k], qdd_ref[k])
            ctrl[motors] = row - impedance.stiffness * q - impedance.damping * qd + gravity[da]
        else:
            cqpos[qa] = q_ref[k]
            cqvel[da] = qd_ref[k]
            cqacc[da] = qdd_ref[k]
            inverse(nominal, cdata)
            ctrl[motors] = cfrc[da] + kd * qd_ref[k]
            ctrl[pids] = q_ref[k]
        if xfrc is not None:
            xfrc_applied[:] = xfrc[k]
        step(plant, data)
        if bad.tobytes() != clean:
            rows, div_k = k, k
            break
        lqdd[k] = qacc[da]
        ltau[k] = frc_act[da]
        lee[k] = site_xpos[sid]
        ee_mat[k] = site_xmat[sid]
        if k == pose_at[j]:
            lbp[j] = xpos
            lbq[j] = xquat
            j += 1
    return close_loop_log(log, ee_mat, (q_ref, qd_ref, qdd_ref), rows, div_k, divergence_text(data))
