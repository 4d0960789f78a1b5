"""The pid_feedforward fast path: a PID-plugin variant of the model run through `mujoco.rollout`.

Everything the log needs is read from sensors MuJoCo fills inside each step (joint actuator
torque, end-effector and body poses), so the whole run is one C call. Row k of the log is the
state before step k; the rollout's state output is the state after it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from trajsim.plant.config import PlantConfig
from trajsim.plant.model import PlantIndex, apply_plant, copy_qpos0, delay_actuators
from trajsim.sim.controllers import ControllerConfig, add_pid_actuators, motor_ids
from trajsim.sim.dynamics import reference_dynamics
from trajsim.sim.log import body_pose_arrays
from trajsim.sim.robot import Robot, robot_mjspec

BAD_STATE = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""The warnings that mean MuJoCo found the state unusable (and reset it)."""


@dataclass(frozen=True)
class PidVariant:
    """The robot's model with PID actuators and logging sensors, and where to find them."""

    model: mujoco.MjModel
    motors: np.ndarray
    pids: np.ndarray
    tau_adr: np.ndarray
    ee_pos_adr: int
    ee_quat_adr: int
    body_adr: np.ndarray  # (nbody - 1,): framepos start; framequat follows at +3


_T0_S = 1.0
"""Simulated time at which a rollout starts (s); see `run_rollout`."""


def bad_state_span() -> slice:
    """The `BAD_STATE` warnings' rows of a warning table: adjacent in mjtWarning, so that a loop
    reads their counters as one view."""
    ids = sorted(int(w) for w in BAD_STATE)
    assert ids == list(range(ids[0], ids[0] + len(ids))), ids  # adjacent in mjtWarning
    return slice(ids[0], ids[-1] + 1)


def bad_state_counters(data: mujoco.MjData) -> tuple[np.ndarray, bytes]:
    """A live view of `data`'s counters of the `BAD_STATE` warnings and their bytes when none was
    raised: a loop checks ``view.tobytes() != clean`` after each step, one call where reading the
    four counters one by one takes four."""
    view = data.warning.number[bad_state_span()]
    return view, bytes(view.nbytes)


def bad_state_text(lastinfo: np.ndarray, number: np.ndarray) -> str | None:
    """MuJoCo's text of the first bad-state warning raised, from a warning table's columns (an
    MjData's, or one simulation's of a `mujoco.batch.Batch`), or None."""
    for w in BAD_STATE:
        if number[int(w)]:
            return f"{w.name}: {mujoco.mju_warningText(int(w), int(lastinfo[int(w)]))}"
    return None


def divergence_text(data: mujoco.MjData) -> str | None:
    """MuJoCo's text of the first bad-state warning raised in `data`, or None."""
    return bad_state_text(data.warning.lastinfo, data.warning.number)


def _add_sensor(spec: mujoco.MjSpec, name: str, kind: mujoco.mjtSensor, objtype: mujoco.mjtObj, obj: str):
    s = spec.add_sensor()
    s.name, s.type, s.objtype, s.objname = name, kind, objtype, obj
    return s


_CACHE: dict[tuple, PidVariant] = {}
"""Compiled variants by (MJCF, edits, joints, site, timestep, gains): compiling costs more than a run."""


def _variant(
    robot: Robot, timestep_s: float, config: ControllerConfig, plant: PlantConfig | None = None
) -> PidVariant:
    joint_names, ee_site = robot.spec.joint_names, robot.ee_site
    spec = robot_mjspec(robot.spec)
    spec.option.timestep = timestep_s
    if plant is not None:
        apply_plant(spec, joint_names, plant, timestep_s)
    pid_names = add_pid_actuators(spec, joint_names, config)
    if plant is not None:  # the PID's setpoint comes down the same delayed line as the feed-forward
        delay_actuators(spec, joint_names, plant, timestep_s)
    # mjOBJ_XBODY: a body's own frame (xpos, xquat), what the per-step loops log; mjOBJ_BODY would
    # give its centre-of-mass frame (xipos, ximat).
    jt, st, bd = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_XBODY
    for j in joint_names:
        _add_sensor(spec, f"tau_{j}", mujoco.mjtSensor.mjSENS_JOINTACTFRC, jt, j)
    _add_sensor(spec, "ee_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS, st, ee_site)
    _add_sensor(spec, "ee_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT, st, ee_site)
    for i, body in enumerate(b for b in spec.bodies if b is not spec.worldbody):
        if not body.name:  # sensors reference bodies by name
            body.name = f"_trajsim_body{i}"
        _add_sensor(spec, f"_xpos{i}", mujoco.mjtSensor.mjSENS_FRAMEPOS, bd, body.name)
        _add_sensor(spec, f"_xquat{i}", mujoco.mjtSensor.mjSENS_FRAMEQUAT, bd, body.name)
    model = spec.compile()
    if plant is None:
        model.qpos0[:] = robot.model.qpos0
    else:
        copy_qpos0(model, robot.model, joint_names)
    body_adr = np.zeros(model.nbody, dtype=int)
    for s in range(model.nsensor):
        if model.sensor_type[s] == mujoco.mjtSensor.mjSENS_FRAMEPOS and model.sensor_objtype[s] == bd:
            body_adr[model.sensor_objid[s]] = model.sensor_adr[s]

    def adr(name: str) -> int:
        return int(model.sensor_adr[model.sensor(name).id])

    joint_ids = np.array([model.joint(j).id for j in joint_names])
    return PidVariant(
        model=model,
        motors=motor_ids(model, joint_ids),
        pids=np.array([model.actuator(n).id for n in pid_names]),
        tau_adr=np.array([adr(f"tau_{j}") for j in joint_names]),
        ee_pos_adr=adr("ee_pos"),
        ee_quat_adr=adr("ee_quat"),
        body_adr=body_adr[1:],
    )


def pid_variant(
    robot: Robot, config: ControllerConfig, timestep_s: float, plant: PlantConfig | None = None
) -> PidVariant:
    """The PID variant of `robot` for `config`, compiled once per (MJCF, gains, timestep, plant).

    With a `plant`, the variant is that plant (elastic joints, friction, lag, delay: see
    `trajsim.plant.model`), the PID on the motor hinges.

    Built with `MjSpec` from the robot's MJCF (an `MjModel` cannot be turned back into a
    spec), then checked against `robot.model` so a robot whose model was edited after
    loading is refused rather than silently simulated with different dynamics.
    """
    kp, kd, ki = config.gains(robot.dof)
    gains = (tuple(kp), tuple(kd), tuple(ki), config.imax_nm)
    key = (str(robot.spec.mjcf), robot.spec.mjcf_edits, robot.spec.joint_names, robot.ee_site)
    key += (float(timestep_s), gains)
    if plant is not None:
        key += (plant.key(),)
    v = _CACHE.get(key)
    if v is None:
        if len(_CACHE) >= 16:
            _CACHE.clear()
        v = _CACHE[key] = _variant(robot, float(timestep_s), config, plant)
    m, ref = v.model, robot.model
    same_dofs = (m.nq, m.nv) == (ref.nq, ref.nv) or plant is not None  # a plant adds deflection hinges
    if not same_dofs or m.nbody != ref.nbody or not np.array_equal(m.body_mass, ref.body_mass):
        raise ValueError(f"`robot.model` does not match its MJCF {robot.spec.mjcf}: no PID variant")
    return v


def feedforward(
    nominal: mujoco.MjModel, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """Inverse-dynamics torque of the nominal model along the reference, (T, dof)."""
    return reference_dynamics(robot, q, qd, qdd, nominal, path=False)[0]


def _initial_state(
    plant: mujoco.MjModel,
    data: mujoco.MjData,
    robot: Robot,
    q0: np.ndarray,
    qd0: np.ndarray,
    init: Callable[[mujoco.MjData], None] | None,
) -> np.ndarray:
    """`data` set to the start (q0, qd0, or `init`'s) and forwarded; its full physics state.

    The clock starts at T0 > 0 (nothing in the model reads time): a reset restarts it at 0,
    so the step that diverged is found even when it is step 0 (from t = 0 its end time
    h would read as normal).
    """
    if init is None:
        data.qpos[robot.qpos_adr] = q0
        data.qvel[robot.dof_adr] = qd0
        data.time = _T0_S
    else:
        data.time = _T0_S
        init(data)
    mujoco.mj_forward(plant, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(plant, spec))
    mujoco.mj_getState(plant, data, state0, spec)
    return state0


def _controls(
    variant: PidVariant,
    plant: mujoco.MjModel,
    ctrl_ff: np.ndarray,
    q_ref: np.ndarray,
    xfrc: np.ndarray | None,
) -> tuple[np.ndarray, int]:
    """The rollout's (1, n, width) controls (motor feed-forward, PID setpoints, pushes) and their spec."""
    n = q_ref.shape[0]
    width = plant.nu + (0 if xfrc is None else xfrc.shape[1])
    control = np.zeros((1, n, width))
    control[0, :, variant.motors] = ctrl_ff.T
    control[0, :, variant.pids] = q_ref.T
    cspec = mujoco.mjtState.mjSTATE_CTRL.value
    if xfrc is not None:
        control[0, :, plant.nu :] = xfrc
        cspec |= mujoco.mjtState.mjSTATE_XFRC_APPLIED.value
    return control, cspec


def _diverged_row(t_after: np.ndarray, h: float) -> int:
    """The step that diverged: a reset restarts time at 0, so the first step whose end time is
    not T0 + (k+1) h (the last step if none, a divergence found only at the end)."""
    n = t_after.shape[0]
    expected = _T0_S + (np.arange(n) + 1) * h
    bad = np.flatnonzero(np.abs(t_after - expected) > 0.5 * h)
    return int(bad[0]) if bad.size else n - 1


def _body_poses(variant: PidVariant, sens: np.ndarray, nbody: int) -> tuple[np.ndarray, np.ndarray]:
    """Every body's position and quaternion per step, from the variant's framepos/framequat sensors."""
    n = sens.shape[0]
    body_pos, body_quat = body_pose_arrays(n, nbody)
    body_pos[:, 0], body_quat[:, 0] = 0.0, (1.0, 0.0, 0.0, 0.0)  # the world body
    cols = variant.body_adr[:, None] + np.arange(7)[None, :]
    pose = sens[:, cols]
    body_pos[:, 1:] = pose[:, :, :3]
    body_quat[:, 1:] = pose[:, :, 3:]
    return body_pos, body_quat


def run_rollout(
    variant: PidVariant,
    plant: mujoco.MjModel,
    robot: Robot,
    ctrl_ff: np.ndarray,
    q_ref: np.ndarray,
    xfrc: np.ndarray | None,
    q0: np.ndarray,
    qd0: np.ndarray,
    *,
    index: PlantIndex | None = None,
    init: Callable[[mujoco.MjData], None] | None = None,
    body_rows: np.ndarray | None = None,
) -> dict:
    """Roll the plant (the variant, maybe with payload) out under the open-loop controls.

    With a realistic plant, `index` says where its motor and deflection hinges are and `init`
    sets the initial state (called at the rollout's start time, so a delay line is primed there).
    `body_rows`: the steps whose body poses are kept (None: all).
    Returns the log arrays (rows valid up to `rows`), the divergence row or None and text.
    """
    n = q_ref.shape[0]
    data = mujoco.MjData(plant)
    state0 = _initial_state(plant, data, robot, q0, qd0, init)
    control, cspec = _controls(variant, plant, ctrl_ff, q_ref, xfrc)
    state, sens = mujoco.rollout.rollout(plant, data, state0[None], control, control_spec=cspec, nstep=n)
    state, sens = state[0], sens[0]
    # State layout of mjSTATE_FULLPHYSICS starts with time, qpos, qvel.
    t_after = state[:, 0]
    qpos = np.vstack([state0[None, 1 : 1 + plant.nq], state[:, 1 : 1 + plant.nq]])
    v0, v1 = 1 + plant.nq, 1 + plant.nq + plant.nv
    qvel = np.vstack([state0[None, v0:v1], state[:, v0:v1]])
    h = plant.opt.timestep
    text = divergence_text(data)
    div_k = None if text is None else _diverged_row(t_after, h)
    rows = n if div_k is None else div_k
    body_pos, body_quat = _body_poses(variant, sens if body_rows is None else sens[body_rows], plant.nbody)
    if index is None:
        da = robot.dof_adr
        q, qd, qd_all = qpos[:n, robot.qpos_adr], qvel[:n, da], qvel[:, da]
        motor = {}
    else:
        q_all, qd_all = index.link(qpos, qvel)
        q, qd = q_all[:n], qd_all[:n]
        motor = {"q_motor": qpos[:n, index.motor_qpos], "qd_motor": qvel[:n, index.motor_dof]}
    return {
        "q": q,
        "qd": qd,
        # Reconstructed: the acceleration the integrator applied, (qvel_{k+1} - qvel_k) / h
        # (equals data.qacc to rounding for Euler / implicitfast without joint damping).
        "qdd": (qd_all[1:] - qd_all[:-1]) / h,
        **motor,
        "tau": sens[:, variant.tau_adr],
        "ee_pos": sens[:, variant.ee_pos_adr : variant.ee_pos_adr + 3],
        "ee_quat": sens[:, variant.ee_quat_adr : variant.ee_quat_adr + 4],
        "body_pos": body_pos,
        "body_quat": body_quat,
        "rows": rows,
        "diverged_k": div_k,
        "divergence": text,
    }
