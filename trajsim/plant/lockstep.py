"""A scenario's runs on one realistic plant, stepped in lockstep: a joint_impedance's law, or a
drive's sensing and friction (servo, pid_feedforward), on (N, dof) arrays, the N simulations
stepped by MuJoCo's `mujoco.batch.Batch`.

Why: per step a joint_impedance's law is about thirty numpy calls on 7-element arrays, and each
costs numpy's call overhead (~0.5 us), not its arithmetic; together they cost more than the
`mj_step` they feed, which is why one run alone reaches only ~0.3x a bare `mj_step` loop
(`trajsim.plant.loop`). On (N, dof) arrays the same calls cost about the same, so a scenario's N
planners run together share them. MuJoCo's `Batch` steps the N simulations, bit for bit as one
MjData each would, and binds their state as live (N, ...) arrays, so nothing is gathered or
scattered per step.

A drive's numbers are `drive_loop`'s operation for operation, equal bit for bit. A joint_impedance's
are `plant_loop`'s to rounding: its law is the same sum, its terms regrouped into one matrix
product of the sensed state, and its gravity at the link angles comes from the plant's own
kinematics (`trajsim.plant.link_gravity`) where `plant_loop` runs ``mj_rne`` on the controller's
model; for that the batch is persistent and each step computes the next state's position and
velocity stages (``mj_step1``'s), which the next step continues from. The angles then differ by
~1e-14 rad, the accelerations by up to ~5e-12 of their largest over 10 s. Two consequences of the
rounding, both far below the physics: where the encoder's rounding of a sensed angle falls within
it of a half count (about once in 10^9 updates) the two read one count apart at that step and
~1e-7 rad apart after it; and a step that integrates into a NaN or huge angle or velocity
(mjWARN_BADQPOS, BADQVEL) is found by that step's stages, one row before `plant_loop`'s next step
finds it (a bad acceleration or command, the way a realistic run diverges, at the same row).
tests/sim/test_lockstep.py checks every logged row against the one-run loops. Each run's state
row (``mjSTATE_INTEGRATION``) holds all it carries from step to step: the actuators' lag and the
PID plugin's integral (``act``), the delay line (``history``). Each run keeps its own length (a
simulation that has reached its last row, or diverged, is no longer stepped) and its own
measurement noise from the seed; pushes and payloads are the scenario's, shared.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
from mujoco.batch import Batch

from trajsim.plant.config import PlantConfig
from trajsim.plant.friction import gaz_friction_fn
from trajsim.plant.link_gravity import LinkGravity, link_gravity_applies
from trajsim.plant.loop import control_hold, measurement_noise
from trajsim.plant.model import (
    PlantIndex,
    link_and_motor_rows,
    prime_actuators,
    set_initial_state,
)
from trajsim.sim.controllers import motor_ids
from trajsim.sim.dynamics import contiguous_index
from trajsim.sim.joint_impedance import ImpedancePlan
from trajsim.sim.log import body_pose_arrays, close_loop_log
from trajsim.sim.pid_rollout import PidVariant, bad_state_span, bad_state_text

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_VELOCITY_STAGE = mujoco.mjtStage.mjSTAGE_VEL


def impedance_lockstep_applies(robot, model: mujoco.MjModel, index: PlantIndex, plant: PlantConfig,
                               nominal: mujoco.MjModel) -> bool:  # fmt: skip
    """Whether `impedance_lockstep` runs a joint_impedance on `plant`: elastic, with no torque-rate
    limit (the robot's own controller has none), its addresses evenly spaced (live views of the
    batch's rows, not copies), and the controller's model `nominal` one whose gravity the plant's
    kinematics give (`link_gravity_applies`)."""
    if not plant.elastic or plant.torque_rate_limit is not None:
        return False
    motors = _motors(robot, model)
    addresses = (index.motor_qpos, index.motor_dof, index.defl_qpos, index.defl_dof, motors)
    views = all(isinstance(a, slice) for a in addresses)
    return views and link_gravity_applies(model, nominal, index)


def drive_lockstep_applies(variant: PidVariant, index: PlantIndex) -> bool:
    """Whether `drive_lockstep` runs a drive's PID variant (once `drive_loop_applies`): its motor
    addresses evenly spaced and its PID actuators adjacent (live views of the batch's rows)."""
    pids = variant.pids
    adjacent = np.array_equal(pids, pids[0] + np.arange(pids.size))
    return adjacent and isinstance(index.motor_qpos, slice) and isinstance(index.motor_dof, slice)


def impedance_lockstep(
    robot,
    model: mujoco.MjModel,
    index: PlantIndex,
    plant: PlantConfig,
    impedance: ImpedancePlan,
    refs: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    shares: list[np.ndarray],
    xfrc: np.ndarray | None,
    h: float,
    seed: int,
    body_rows: list[np.ndarray],
) -> list[dict]:
    """Run each sampled reference `refs[i]` (its own number of rows) under the joint_impedance
    `impedance` on `plant`; one log dict per run, as `plant_loop` gives it. `shares[i]`: the
    law's reference part along `refs[i]` (`ImpedancePlan.reference_share`); `xfrc`: the pushes
    for the longest run's rows, or None; `body_rows[i]`: the rows whose body poses run i keeps.

    The law is `plant_loop`'s, its terms regrouped so that per step it is one matrix product of the
    sensed state (module docstring); the controller's gravity comes from the plant's kinematics
    (`LinkGravity`), which a persistent batch computes at each new state as it steps (``mj_step1``'s
    stages, that the next step then continues from, as ``mj_step2`` does)."""
    runs, dof = len(refs), robot.dof
    lengths = [r[0].shape[0] for r in refs]
    n = max(lengths)
    hold, rate = control_hold(plant, h)
    assert rate is None, "a joint_impedance has no torque-rate limit"
    batch = Batch(model, nsim=runs, nthread=1, persistent=True)
    # An impedance starts with the link on the reference (its motor reference holds the gear's sag).
    _start(batch, model, index, replace(plant, link_sensing=True), [(q[0], qd[0]) for q, qd, _ in refs])
    motors = _motors(robot, model)
    mq, md, dq, dd = index.motor_qpos, index.motor_dof, index.defl_qpos, index.defl_dof
    gain = impedance.torque_gain

    # Live (runs, ...) views of the batch's state rows and of the fields each step computes. The
    # sensed state is the rows' qpos and qvel, side by side in mjSTATE_INTEGRATION after the time.
    qpos, qvel, ctrl, applied = batch.qpos, batch.qvel, batch.ctrl, batch.qfrc_applied
    qacc, motor_frc = batch.qacc, batch.qfrc_actuator[:, md]
    ee_xpos, ee_xmat = batch.site_xpos[:, robot.ee_site_id], batch.site_xmat[:, robot.ee_site_id]
    nq, nv = model.nq, model.nv
    time_size = mujoco.mj_stateSize(model, int(mujoco.mjtState.mjSTATE_TIME))
    whole = batch.state[:, time_size : time_size + nq + nv]
    assert np.shares_memory(whole[:, :nq], qpos) and np.shares_memory(whole[:, nq:], qvel), "state layout"
    m_qd, applied_m, ctrl_m = qvel[:, md], applied[:, md], ctrl[:, motors]
    xfrc_applied = batch.xfrc_applied.reshape(runs, -1)

    # The law, u = B/B_theta (K theta~ + D thetad~ + g) - (1 - B/B_theta) tau_J with theta~ = theta_d
    # - theta sensed and tau_J the gear's K_g delta + D_g deltad, regrouped as share + sensed @ law:
    # share (scaled ahead) the reference's part; sensed the state as sensed (the motor angle in encoder
    # counts, its resolution in the gains) beside the controller's gravity; law the gains on each column.
    share = _padded([s * gain for s in shares], n)
    width = nq + nv + dof
    q_cols, qd_cols, g_cols = np.arange(nq), nq + np.arange(nv), nq + nv + np.arange(dof)
    res = plant.encoder_resolution
    count = res if res > 0.0 else 1.0  # rad per sensed unit of the motor angle
    d_gear = plant.joint_damping if plant.joint_damping is not None else np.zeros(dof)
    law = np.zeros((width, dof))
    for cols, gains in (
        (q_cols[mq], -gain * impedance.stiffness * count),
        (qd_cols[md], -gain * impedance.damping),
        (q_cols[dq], -(1.0 - gain) * plant.joint_stiffness),
        (qd_cols[dd], -(1.0 - gain) * d_gear),
        (g_cols, np.ones(dof)),  # the gravity, scaled ahead (`LinkGravity`'s scale)
    ):
        law[cols, np.arange(dof)] = gains
    noise = [measurement_noise(plant, m, dof, seed) for m in lengths]
    noisy = plant.noise_position > 0 or plant.noise_velocity > 0
    if noisy:  # the sensed state's noise, on the motor's angle and velocity columns
        sensed_noise = np.zeros((n, runs, nq + nv))
        sensed_noise[:, :, q_cols[mq]] = _padded([z[0] for z in noise], n)
        sensed_noise[:, :, qd_cols[md]] = _padded([z[1] for z in noise], n)
    per_count = np.full(dof, 1.0 / count)
    friction = gaz_friction_fn(plant.identified, (runs, dof)) if plant.friction == "identified" else None

    lstate, lqacc = np.empty((n, runs, nq + nv)), np.empty((n, runs, nv))
    ltau, lee, ee_mat = np.empty((n, runs, dof)), np.empty((n, runs, 3)), np.empty((n, runs, 9))
    state = _Runs(batch, model, lengths, body_rows)
    sensed, u = np.empty((runs, width)), np.empty((runs, dof))
    sensed_state, sensed_q = sensed[:, : nq + nv], sensed[:, mq]
    link_gravity = LinkGravity(batch, model, impedance.model, index.defl_jnt, gain, out=sensed[:, nq + nv :])
    step, vel = batch.step, int(_VELOCITY_STAGE)
    batch.forward(None, _VELOCITY_STAGE)  # state 0's kinematics, as each step leaves the next's
    for k in range(n):
        state.start(k)
        lstate[k] = whole
        lee[k] = ee_xpos
        ee_mat[k] = ee_xmat
        state.keep_poses(k)
        if k % hold == 0:
            if noisy:
                np.add(whole, sensed_noise[k], sensed_state)
            else:
                sensed_state[:] = whole
            if res > 0.0:  # the encoder's count, rint((q + noise) / resolution)
                np.multiply(sensed_q, per_count, sensed_q)
                np.rint(sensed_q, sensed_q)
            link_gravity()
            np.add(np.matmul(sensed, law, u), share[k], ctrl_m)
        if k == 0:
            _prime(batch, model, ctrl)
        if friction is not None:
            friction(m_qd, applied_m)
        if xfrc is not None:
            xfrc_applied[:] = xfrc[k]
        step(state.ids, 1, vel)
        lqacc[k] = qacc
        ltau[k] = motor_frc
        if not state.stepped(k):
            break
    out = []
    for i, ref in enumerate(refs):
        body_pos, body_quat = state.poses[i]
        log = {"tau": ltau[:, i], "ee_pos": lee[:, i], "body_pos": body_pos, "body_quat": body_quat}
        log.update(link_and_motor_rows(index, lstate[:, i, :nq], lstate[:, i, nq:], lqacc[:, i]))
        end = (state.rows[i], state.diverged_k[i], state.divergence[i])
        out.append(close_loop_log(log, ee_mat[:, i], ref, *end))
    return out


def drive_lockstep(
    model: mujoco.MjModel,
    variant: PidVariant,
    index: PlantIndex,
    plant: PlantConfig,
    starts: list[tuple[np.ndarray, np.ndarray]],
    rows: list[np.ndarray],
    noise_q: list[np.ndarray],
    xfrc: np.ndarray | None,
    body_rows: list[np.ndarray],
) -> list[dict]:
    """`drive_loop` of each run in lockstep: run i from `starts[i]` (`set_initial_state`'s angles
    and velocities) through its command rows `rows[i]` (`command_rows`: its own length) with its
    sensed angles' noise `noise_q[i]`; one log dict per run, as `drive_loop` gives it."""
    runs, dof = len(rows), noise_q[0].shape[1]
    lengths = [r.shape[0] for r in rows]
    n = max(lengths)
    batch = Batch(model, nsim=runs, nthread=1)
    _start(batch, model, index, plant, starts)
    command, noise = _padded(rows, n), _padded(noise_q, n)
    mq, md = index.motor_qpos, index.motor_dof
    res = plant.encoder_resolution
    inv_res_a, res_a = np.full(dof, 1.0 / res if res > 0.0 else 0.0), np.full(dof, res)
    friction = gaz_friction_fn(plant.identified, (runs, dof)) if plant.friction == "identified" else None
    width = variant.ee_quat_adr + 4  # tau, ee_pos, ee_quat: the variant's first sensors
    qpos, qvel, ctrl, applied = batch.qpos, batch.qvel, batch.ctrl, batch.qfrc_applied
    qacc, sens = batch.qacc, batch.sensordata[:, :width]
    motor_q, motor_qd, applied_m = qpos[:, mq], qvel[:, md], applied[:, md]
    ctrl_p = ctrl[:, variant.pids[0] : variant.pids[-1] + 1]
    xfrc_applied = batch.xfrc_applied.reshape(runs, -1)
    lqpos, lqvel, lqacc = (np.empty((n, runs, w)) for w in (model.nq, model.nv, model.nv))
    lsens = np.empty((n, runs, width))
    state = _Runs(batch, model, lengths, body_rows)
    x, t = np.empty((runs, dof)), np.empty((runs, dof))
    step = batch.step
    for k in range(n):
        state.start(k)
        lqpos[k] = qpos
        lqvel[k] = qvel
        ctrl[:] = command[k]
        if res > 0.0:  # the sensed angle's rounding: setpoint - (Q(x) - x), x = q + n, as drive_loop's
            np.add(motor_q, noise[k], x)
            np.multiply(x, inv_res_a, t)
            np.rint(t, t)
            t *= res_a
            t -= x
            ctrl_p -= t
        if k == 0:
            _prime(batch, model, ctrl)
        if friction is not None:
            friction(motor_qd, applied_m)
        if xfrc is not None:
            xfrc_applied[:] = xfrc[k]
        step(state.ids)
        lqacc[k] = qacc
        lsens[k] = sens
        state.keep_poses(k)
        if not state.stepped(k):
            break
    out = []
    for i in range(runs):
        s = lsens[:, i]
        log = {"tau": s[:, variant.tau_adr], "ee_pos": s[:, variant.ee_pos_adr : variant.ee_pos_adr + 3]}
        log["ee_quat"] = s[:, variant.ee_quat_adr : variant.ee_quat_adr + 4]
        log.update(link_and_motor_rows(index, lqpos[:, i], lqvel[:, i], lqacc[:, i]))
        log.update(body_pos=state.poses[i][0], body_quat=state.poses[i][1], rows=state.rows[i])
        log.update(diverged_k=state.diverged_k[i], divergence=state.divergence[i])
        out.append(log)
    return out


class _Runs:
    """Which runs a lockstep loop still steps, and what each logged: its rows, where and why it
    diverged, its kept body poses. The batch's `ids` are the running runs (None: all of them)."""

    def __init__(self, batch: Batch, model: mujoco.MjModel, lengths: list[int], body_rows: list[np.ndarray]):
        runs = len(lengths)
        self.active, self.ids = list(range(runs)), None
        self.rows, self.diverged_k, self.divergence = list(lengths), [None] * runs, [None] * runs
        self.poses = [body_pose_arrays(r.size, model.nbody) for r in body_rows]
        self._keep, self._ends = _by_step(body_rows), _by_step([np.array([m]) for m in lengths])
        self._kept = [0] * runs
        self._warning = batch.warning  # (runs, warning, [lastinfo, number])
        self._counters = batch.warning[:, bad_state_span(), 1]
        self._seen = self._counters.tobytes()  # the counters as last read: a change is a run gone bad
        self._xpos, self._xquat = batch.xpos, batch.xquat

    def start(self, k: int) -> None:
        """Before step k: the runs whose last row was k - 1 are done."""
        ended = self._ends.get(k)
        if ended:
            self.active = [i for i in self.active if i not in ended]
            self.ids = np.array(self.active, np.int32)

    def stepped(self, k: int) -> bool:
        """After step k: the runs MuJoCo found unstable stop there (as the one-run loops stop). False
        when no run is left."""
        if self._counters.tobytes() != self._seen:
            for i in [i for i in self.active if self._counters[i].any()]:
                self.rows[i], self.diverged_k[i] = k, k
                self.divergence[i] = bad_state_text(self._warning[i, :, 0], self._warning[i, :, 1])
                self.active.remove(i)
            self.ids, self._seen = np.array(self.active, np.int32), self._counters.tobytes()
        return bool(self.active)

    def keep_poses(self, k: int) -> None:
        """The body poses of the runs that keep step k's, while the batch's body fields hold step k's
        state: after the step in `drive_lockstep` (one behind, as `mj_step` leaves them), before it in
        `impedance_lockstep` (whose steps compute the stages of the state they reach)."""
        for i in self._keep.get(k, ()):
            self.poses[i][0][self._kept[i]], self.poses[i][1][self._kept[i]] = self._xpos[i], self._xquat[i]
            self._kept[i] += 1


def _motors(robot, model: mujoco.MjModel) -> slice | np.ndarray:
    """The robot's motor actuators in `model`, a slice where adjacent."""
    return contiguous_index(motor_ids(model, np.array([model.joint(j).id for j in robot.spec.joint_names])))


def _padded(rows: list[np.ndarray], n: int) -> np.ndarray:
    """(n, runs, width): each run's rows, a short run's last row repeated (never read)."""
    return np.stack([np.concatenate([r, np.repeat(r[-1:], n - r.shape[0], 0)]) for r in rows], axis=1)


def _by_step(rows: list[np.ndarray]) -> dict[int, list[int]]:
    """step -> the runs i whose `rows[i]` hold it: where each keeps its body poses, or ends."""
    out: dict[int, list[int]] = {}
    for i, steps in enumerate(rows):
        for k in steps.tolist():
            out.setdefault(k, []).append(i)
    return out


def _start(batch: Batch, model: mujoco.MjModel, index: PlantIndex, plant: PlantConfig, starts) -> None:
    """Each run's state row as its loop alone starts it: at rest in static equilibrium at
    `starts[i]` = (sensed angles, velocities) (`set_initial_state`)."""
    scratch = mujoco.MjData(model)
    for i, (q0, qd0) in enumerate(starts):
        mujoco.mj_resetData(model, scratch)
        set_initial_state(model, scratch, index, plant, q0, qd0)
        mujoco.mj_getState(model, scratch, batch.state[i], _STATE)


def _prime(batch: Batch, model: mujoco.MjModel, ctrl: np.ndarray) -> None:
    """`prime_actuators` on each run's state row: lag and delay line as if its first command had
    always been applied."""
    scratch = mujoco.MjData(model)
    for i in range(batch.nsim):
        mujoco.mj_setState(model, scratch, batch.state[i], _STATE)
        prime_actuators(model, scratch, ctrl[i])
        mujoco.mj_getState(model, scratch, batch.state[i], _STATE)
