r"""``joint_impedance``: what a Franka runs behind its joint position interface, a joint impedance
on the motor side with a joint-torque loop that makes the motor appear light.

The law (Albu-Schäffer, Ott, Hirzinger, IJRR 26(1) 2007; Ott, Albu-Schäffer, Kugi, Hirzinger,
T-RO 24(2) 2008), every control period, from the motor position and velocity
:math:`\theta, \dot\theta` (libfranka's ``theta``, ``dtheta``), the link-side angles `q` (``q``,
for gravity) and the joint torque :math:`\tau_J` its torque sensors read (``tau_J``: the gear's
spring and damper):

.. math::
    u_\theta = K (\theta_d - \theta) + D (\dot\theta_d - \dot\theta) + g(q) + \tau_{ff}, \qquad
    u = B B_\theta^{-1} u_\theta + (I - B B_\theta^{-1}) \tau_J.

With the motor's :math:`B \ddot\theta + \tau_J = u` this is :math:`B_\theta \ddot\theta + \tau_J =
u_\theta`: the motor appears with inertia :math:`B_\theta` (its friction scaled by
:math:`B_\theta / B`). The impedance acts on the motor side, as libfranka's name for it says
(`setJointImpedance`'s :math:`K_\theta`) and as Ott et al. need for passivity: a damping on the
link side, behind the gear, is not collocated with the torque and drives the motor-gear mode
unstable (measured: a 25-30 Hz limit cycle on the realistic Panda). The motor reference holds the
gear's static deflection, :math:`\theta_d = q_d + K_{gear}^{-1} g(q_d)` (Ott et al.'s static link
equivalence, as `trajsim.sim.servo.motor_reference`), and gravity is compensated at the measured
link angles, so at rest :math:`K (\theta_d - \theta) = g_{true}(q) - g(q)`: zero when the model
is right, and the link sits on the reference. The model knows the link dynamics (the nominal rigid
model), the apparent rotor :math:`B_\theta` and the gear stiffness; the feed-forward
:math:`\tau_{ff} = (M(q_d) + B_\theta)\ddot q_d + c(q_d, \dot q_d)` is the reference's inverse
dynamics less its gravity. The torque sensors are taken as exact (no noise is modelled on them),
and the link angles' noise (1e-5 rad) moves g(q) by far less than a milli-newton-metre, so gravity
reads the link angles as they are.

On a rigid arm (the ideal plant) there is no deflection for the torque loop to act on and the
motor torque is the commanded one: :math:`u = u_\theta`, :math:`B_\theta = B`, :math:`\theta = q`.

Defaults (`impedance_gains`): the stiffness libfranka's examples give the internal joint
impedance controller (``examples/examples_common.cpp`` ``setDefaultBehavior``:
``setJointImpedance({{3000, 3000, 3000, 2500, 2500, 2000, 2000}})`` N m/rad) for a 7-joint arm,
since our references are joint motions that controller tracks (the {600, ..., 50} of
``examples/joint_impedance_control.cpp`` are a user torque law's, on the torque interface, where
the robot's own controller is bypassed); the damping critical for each joint's own mass,
:math:`D_i = 2 \sqrt{K_i (M_{ii}(q_{home}) + B_{\theta,i})}` (libfranka publishes none for the
internal controller); the apparent inertia :math:`B_\theta = 0.8 B` (a torque-loop gain
:math:`B / B_\theta - 1 = 0.25`): the strongest torque loop that keeps a margin under the realistic
Panda's 1 ms lag and 1 ms delay at the 1 kHz rate (measured after a quintic move: 0.75 and 0.8
settle, 0.65 rings at 76 Hz, 0.25 at 78 Hz; the DLR and Franka torque loops run in the joint
drives, faster and without the interface's delay, which is why they can go further).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from trajsim.controller_config import ControllerConfig
from trajsim.plant.config import PlantConfig
from trajsim.sim.dynamics import contiguous_index, gravity_after_inverse, inverse_and_gravity
from trajsim.sim.robot import Robot

LIBFRANKA_STIFFNESS = (3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0)
"""N m/rad: libfranka examples/examples_common.cpp setDefaultBehavior, setJointImpedance."""
INERTIA_RATIO = 0.8
"""The default apparent motor inertia B_theta / B (module docstring)."""
DAMPING_RATIO = 1.0
"""zeta of D = 2 zeta sqrt(K (M_ii + B_theta)): critical."""


def rotor_inertia(robot: Robot, plant: PlantConfig | None) -> np.ndarray:
    """(dof,) B: the plant's motor inertia, else the model's armature."""
    if plant is not None and plant.motor_inertia is not None:
        return plant.motor_inertia.copy()
    return robot.model.dof_armature[robot.dof_adr].copy()


def impedance_gains(
    robot: Robot, config: ControllerConfig, plant: PlantConfig | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K N m/rad, D N m s/rad, B_theta kg m^2) per joint: the scenario's where given, else the
    defaults of the module docstring. ValueError when `kp` is left out on an arm that is not
    7-jointed (libfranka's values are the Panda's)."""
    dof = robot.dof
    ratio = INERTIA_RATIO if config.inertia_ratio is None else config.inertia_ratio
    rigid = plant is None or not plant.elastic
    b_theta = rotor_inertia(robot, plant) * (1.0 if rigid else ratio)
    stiffness = config.given("kp", dof)
    if stiffness is None:
        if dof != len(LIBFRANKA_STIFFNESS):
            why = f"is required: joint_impedance's default stiffness is a 7-joint arm's, not {dof}"
            raise ValueError(f"`kp` {why}")
        stiffness = np.array(LIBFRANKA_STIFFNESS)
    damping = config.given("kd", dof)
    if damping is None:
        data = robot.home_data()
        full = np.zeros((robot.model.nv, robot.model.nv))
        mujoco.mj_fullM(robot.model, data, full)
        link = np.diag(full)[robot.dof_adr] - robot.model.dof_armature[robot.dof_adr]
        damping = 2.0 * DAMPING_RATIO * np.sqrt(stiffness * (link + b_theta))
    return stiffness, damping, b_theta


def impedance_model(nominal: mujoco.MjModel, robot: Robot, b_theta: np.ndarray) -> mujoco.MjModel:
    """The controller's model: the nominal rigid links, their armature the apparent rotor B_theta."""
    out = copy.copy(nominal)
    out.dof_armature[robot.dof_adr] = b_theta
    return out


def gravity(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray) -> None:
    """`out[:]` = g(data.qpos), the Newton-Euler bias at zero velocity (data.qvel must be 0)."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_rne(model, data, 0, out)


def impedance_feedforward(
    model: mujoco.MjModel, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(tau_ff, g), (T, dof) each, along the reference: tau_ff = (M(q_d) + B_theta) qdd_d +
    c(q_d, qd_d), the inverse dynamics of `model` (the controller's) less its gravity, and
    g(q_d), the static torque the gear carries to the link (its deflection, K^-1 g, is what the
    motor reference holds: Ott et al.'s static equivalence)."""
    ff, grav, _ = inverse_and_gravity(model, robot, q, qd, qdd)  # g: the bias at rest, as the law's
    ff -= grav
    return ff, grav


@dataclass(frozen=True)
class ImpedancePlan:
    """What the run paths need of a joint_impedance: its gains per joint, the torque loop's
    B / B_theta (1 on a rigid arm) and the controller's model."""

    stiffness: np.ndarray
    damping: np.ndarray
    torque_gain: np.ndarray
    model: mujoco.MjModel
    gear_stiffness: np.ndarray | None
    h: float

    def reference_share(self, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """(T, dof) K theta_d + D thetad_d + tau_ff along a reference: the law's part known ahead (an
        online generator's row by row, its deflection's rate then left out), so that per step only
        the measured part is computed."""
        ff, static = impedance_feedforward(self.model, robot, q, qd, qdd)
        return self._share(q, qd, ff, static)

    def reference_shares(self, robot: Robot, refs: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> list:
        """`reference_share` of each (q, qd, qdd) in `refs`, their inverse dynamics one batch over all
        their rows (the batch's fixed cost, `trajsim.sim.batch_inverse`, paid once, not per run)."""
        q, qd, qdd = (np.concatenate(part) for part in zip(*refs, strict=True))
        ff, static = impedance_feedforward(self.model, robot, q, qd, qdd)
        ends = np.cumsum([r[0].shape[0] for r in refs])[:-1]
        parts = (np.split(a, ends) for a in (q, qd, ff, static))
        return [self._share(*row) for row in zip(*parts, strict=True)]

    def _share(self, q: np.ndarray, qd: np.ndarray, ff: np.ndarray, static: np.ndarray) -> np.ndarray:
        theta, rate = q, qd
        if self.gear_stiffness is not None:
            sag = static / self.gear_stiffness
            theta = q + sag
            rate = qd + (np.gradient(sag, self.h, axis=0) if sag.shape[0] > 1 else 0.0)
        return self.stiffness * theta + self.damping * rate + ff


def share_row_fn(plan: ImpedancePlan, robot: Robot):
    """`plan.reference_share` of one reference row, as `f(q, qd, qdd)` (dof,): ``mj_inverse`` and the
    bias at rest on a private MjData of the controller's model, for an online generator's row per
    step (the batch's fixed cost, `trajsim.sim.batch_inverse`, is milliseconds a call). The
    deflection's rate is left out, as for any single row."""
    model, data = plan.model, mujoco.MjData(plan.model)
    qa, da = contiguous_index(robot.qpos_adr), contiguous_index(robot.dof_adr)
    rest = np.zeros(model.nv)

    def share(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        data.qpos[qa], data.qvel[da], data.qacc[da] = q, qd, qdd
        mujoco.mj_inverse(model, data)
        ff = data.qfrc_inverse[da].copy()
        static = gravity_after_inverse(model, data, da, rest)  # the bias at zero velocity, as the batch's
        ff -= static
        theta = q if plan.gear_stiffness is None else q + static / plan.gear_stiffness
        return plan.stiffness * theta + plan.damping * qd + ff

    return share


def impedance_plan(
    robot: Robot, nominal: mujoco.MjModel, config: ControllerConfig, plant: PlantConfig | None, h: float
) -> ImpedancePlan:
    """The `ImpedancePlan` of `config` on `robot` and `plant` (defaults: `impedance_gains`)."""
    stiffness, damping, b_theta = impedance_gains(robot, config, plant)
    gain = rotor_inertia(robot, plant) / b_theta
    gear = plant.joint_stiffness if plant is not None and plant.elastic else None
    return ImpedancePlan(stiffness, damping, gain, impedance_model(nominal, robot, b_theta), gear, h)
