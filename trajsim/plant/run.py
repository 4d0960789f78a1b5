"""A run on a realistic plant: build (once) its model, then the rollout fast path or the per-step loop.

The controller keeps the robot's nominal rigid model (it does not know the gear springs,
the friction or the lag, as a real controller does not); the plant is a separate model from
the same MJCF with `trajsim.plant.model`'s edits. pid_feedforward and servo (a PID on the motor hinge) on a
`Trajectory` still run as one `mujoco.rollout` when everything the plant adds is MuJoCo-native
(elastic joints, coulomb/viscous friction, lag, delay); sensing, sample-and-hold, a torque-rate
limit or Gaz friction need Python between steps (`trajsim.plant.loop`), and so do
computed_torque, pd_gravity and joint_impedance, whose laws are Python's.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from trajsim.plant.config import PlantConfig
from trajsim.plant.drive_loop import command_rows, drive_loop, drive_loop_applies
from trajsim.plant.lockstep import (
    drive_lockstep,
    drive_lockstep_applies,
    impedance_lockstep,
    impedance_lockstep_applies,
)
from trajsim.plant.loop import measurement_noise, plant_loop
from trajsim.plant.model import PlantIndex, plant_index, plant_model, prime_actuators, set_initial_state
from trajsim.sim.controllers import ControllerConfig
from trajsim.sim.disturbances import Disturbance, Payload, Push, add_payloads, push_schedule
from trajsim.sim.dynamics import inverse_and_gravity
from trajsim.sim.joint_impedance import ImpedancePlan
from trajsim.sim.log import reference_samples
from trajsim.sim.pid_rollout import PidVariant, feedforward, pid_variant, run_rollout
from trajsim.sim.robot import Robot, robot_mjspec
from trajsim.sim.servo import motor_reference
from trajsim.trajectory import Trajectory

_MODELS: dict[tuple, mujoco.MjModel] = {}
"""Compiled plant models by (MJCF, edits, joints, timestep, plant): compiling costs more than a run."""


def _plant_model(robot: Robot, plant: PlantConfig, h: float) -> mujoco.MjModel:
    spec = robot.spec
    key = (str(spec.mjcf), spec.mjcf_edits, spec.joint_names, h, plant.key())
    model = _MODELS.get(key)
    if model is None:
        if len(_MODELS) >= 16:
            _MODELS.clear()
        model = _MODELS[key] = plant_model(robot_mjspec(spec), robot.model, spec.joint_names, plant, h)
    return model


def _motor_commands(robot: Robot, nominal: mujoco.MjModel, ref, kd: np.ndarray, stiffness, h: float):
    """(motor feed-forward, PID setpoint), (T, dof) each, along a sampled reference: its inverse
    dynamics plus K_d times the setpoint's rate, the setpoint the reference (a servo's motor
    reference when `stiffness` is given)."""
    setpoint, rate = ref[0], ref[1]
    if stiffness is None:
        ff = feedforward(nominal, robot, *ref)
    else:  # g(q_ref), the gear's static load, in the same pass (a second mj_inverse at rest where not equal)
        ff, static, at_rest = inverse_and_gravity(nominal, robot, *ref)
        if not at_rest:
            rest = np.zeros_like(ref[0])
            static = feedforward(nominal, robot, ref[0], rest, rest)
        setpoint, rate = motor_reference(static, ref[0], ref[1], stiffness, h)
    return ff + kd * rate, setpoint


def _drive(model, variant, index, plant, ff, setpoint, ref, kd, xfrc, n, seed, body_rows) -> dict:
    """The lean drive loop (`trajsim.plant.drive_loop`) from rest at the reference's start."""
    noise = measurement_noise(plant, n, len(kd), seed)
    rows = command_rows(variant, model.nu, ff, setpoint, kd, noise)
    data = mujoco.MjData(model)
    set_initial_state(model, data, index, plant, setpoint[0], ref[1][0])
    return drive_loop(model, variant, index, plant, data, rows, noise[0], xfrc, body_rows)


def run_plant(
    robot: Robot,
    nominal: mujoco.MjModel,
    controller: ControllerConfig,
    reference,
    disturbances: Sequence[Disturbance],
    n: int,
    h: float,
    plant: PlantConfig,
    seed: int,
    body_rows: np.ndarray,
    stiffness: np.ndarray | None = None,
    impedance: ImpedancePlan | None = None,
) -> dict:
    """The log dict of one run on `plant` (see `trajsim.sim.simulation`); body poses at `body_rows`.

    `stiffness`: a servo's, whose motor reference carries the gear's deflection
    (`trajsim.sim.servo.motor_reference`); None: the motor PID's setpoint is the reference.
    `impedance`: a joint_impedance's gains and model. A pid_feedforward under a torque-rate
    limit computes its PID in the loop (the limit acts on the torque command, which the plugin
    keeps inside MuJoCo).
    """
    pid = controller.kind == "pid_feedforward"
    kd = controller.gains(robot.dof)[1]
    plugin = pid and plant.torque_rate_limit is None
    variant = pid_variant(robot, controller, h, plant) if plugin else None
    base = variant.model if variant is not None else _plant_model(robot, plant, h)
    model = add_payloads(base, [d for d in disturbances if isinstance(d, Payload)])
    xfrc = push_schedule(model, [d for d in disturbances if isinstance(d, Push)], n, h)
    index = plant_index(model, robot.spec.joint_names)
    online = not isinstance(reference, Trajectory)
    ref = None
    if not online:
        ref = reference_samples(reference, np.arange(n) * h)
    ff = setpoint = None
    if pid and not online:
        ff, setpoint = _motor_commands(robot, nominal, ref, kd, stiffness, h)
    elif impedance is not None and not online:
        ff = impedance.reference_share(robot, *ref)
    if plugin and not online and not plant.per_step:
        first = np.zeros(model.nu)
        first[variant.motors] = ff[0]
        first[variant.pids] = setpoint[0]

        def init(data: mujoco.MjData) -> None:
            set_initial_state(model, data, index, plant, setpoint[0], ref[1][0])
            prime_actuators(model, data, first)

        out = run_rollout(
            variant, model, robot, ff, setpoint, xfrc, setpoint[0], ref[1][0],
            index=index, init=init, body_rows=body_rows,
        )  # fmt: skip
        out["q_ref"], out["qd_ref"], out["qdd_ref"] = ref
        return out
    if plugin and drive_loop_applies(plant, h, online):
        out = _drive(model, variant, index, plant, ff, setpoint, ref, kd, xfrc, n, seed, body_rows)
        out["q_ref"], out["qd_ref"], out["qdd_ref"] = ref
        return out
    pids = variant.pids if variant is not None else None
    return plant_loop(
        robot, model, nominal, index, plant, controller, pids, ref, reference, xfrc, n, h, seed, ff,
        body_rows, setpoint=setpoint, stiffness=stiffness, impedance=impedance,
    )  # fmt: skip


def lockstep_model(
    robot: Robot,
    controller: ControllerConfig,
    disturbances: Sequence[Disturbance],
    h: float,
    plant: PlantConfig,
    impedance: ImpedancePlan | None,
) -> tuple[mujoco.MjModel, PlantIndex, PidVariant | None] | None:
    """(plant model, its index, the drive's PID variant or None) that runs share in lockstep under
    `controller` (as `_as_run` gives it) on `plant`, or None where they cannot: a joint_impedance
    on elastic joints (`impedance_lockstep_applies`), or a drive's PID where `run_plant` would take
    the lean drive loop (neither the all-native rollout nor the general loop)."""
    payloads = [d for d in disturbances if isinstance(d, Payload)]
    if impedance is not None:
        model = add_payloads(_plant_model(robot, plant, h), payloads)
        index = plant_index(model, robot.spec.joint_names)
        shares_batch = impedance_lockstep_applies(robot, model, index, plant, impedance.model)
        return (model, index, None) if shares_batch else None
    drive = controller.kind == "pid_feedforward" and plant.torque_rate_limit is None
    if not drive or not plant.per_step or not drive_loop_applies(plant, h, online=False):
        return None
    variant = pid_variant(robot, controller, h, plant)
    model = add_payloads(variant.model, payloads)
    index = plant_index(model, robot.spec.joint_names)
    return (model, index, variant) if drive_lockstep_applies(variant, index) else None


def run_plant_many(
    robot: Robot,
    nominal: mujoco.MjModel,
    controller: ControllerConfig,
    references: Sequence[Trajectory],
    disturbances: Sequence[Disturbance],
    lengths: Sequence[int],
    h: float,
    plant: PlantConfig,
    seed: int,
    body_rows: Sequence[np.ndarray],
    stiffness: np.ndarray | None = None,
    impedance: ImpedancePlan | None = None,
) -> list[dict] | None:
    """The log dicts of two or more `references` (run i `lengths[i]` rows, its body poses at
    `body_rows[i]`) under one controller on `plant`, in lockstep (`trajsim.plant.lockstep`), or
    None where `lockstep_model` says they cannot share a batch (the caller runs them one by one)."""
    chosen = lockstep_model(robot, controller, disturbances, h, plant, impedance)
    if len(references) < 2 or chosen is None:
        return None
    model, index, variant = chosen
    xfrc = push_schedule(model, [d for d in disturbances if isinstance(d, Push)], max(lengths), h)
    refs = [reference_samples(r, np.arange(m) * h) for r, m in zip(references, lengths, strict=True)]
    if impedance is not None:
        shares = impedance.reference_shares(robot, refs)
        return impedance_lockstep(robot, model, index, plant, impedance, refs, shares, xfrc, h, seed,
                                  list(body_rows))  # fmt: skip
    kd = controller.gains(robot.dof)[1]
    starts, rows, noise_q = [], [], []
    for ref, m in zip(refs, lengths, strict=True):
        ff, setpoint = _motor_commands(robot, nominal, ref, kd, stiffness, h)
        noise = measurement_noise(plant, m, robot.dof, seed)
        rows.append(command_rows(variant, model.nu, ff, setpoint, kd, noise))
        starts.append((setpoint[0], ref[1][0]))
        noise_q.append(noise[0])
    outs = drive_lockstep(model, variant, index, plant, starts, rows, noise_q, xfrc, list(body_rows))
    for out, ref in zip(outs, refs, strict=True):
        out["q_ref"], out["qd_ref"], out["qdd_ref"] = ref
    return outs
