"""Inverse dynamics of a joint reference on a robot's nominal model (MuJoCo's mj_inverse, batched)."""

from __future__ import annotations

import mujoco
import numpy as np

from trajsim.sim.batch_inverse import inverse_rows
from trajsim.sim.robot import Robot


def contiguous_index(adr: np.ndarray) -> slice | np.ndarray:
    """`adr` as a slice when contiguous (basic indexing: views, and a third of the cost of writing
    MjData through an index array), else the array itself."""
    adr = np.asarray(adr, dtype=int)
    if adr.size and np.array_equal(adr, adr[0] + np.arange(adr.size)):
        return slice(int(adr[0]), int(adr[0]) + adr.size)
    return adr


def reference_dynamics(
    robot: Robot,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    model: mujoco.MjModel | None = None,
    *,
    path: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Joint torques (T, dof) in N m that realise a reference exactly, and its end-effector path (T, 3) in m.

    `model`'s (default the robot's) `mj_inverse` at every sample, computed for all samples at once
    (`trajsim.sim.batch_inverse`); the site position from the same forward kinematics (None with
    ``path=False``, which the simulation's feed-forward uses). It is the torque a reference asks
    of the robot (for torque-limit checks and recordings), independent of any controller.
    """
    model = robot.model if model is None else model
    site = robot.ee_site_id if path else None
    rows = inverse_rows(model, *_whole_state(model, robot, q, qd, qdd), site=site)
    return rows.qfrc[:, robot.dof_adr], rows.site_xpos


def inverse_and_gravity(
    model: mujoco.MjModel, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, bool]:
    """(tau, g, at_rest), tau and g (T, dof): `model`'s inverse dynamics along a reference and its
    gravity g(q) at the reference's angles, from the same kinematics.

    g is the Newton-Euler bias at zero velocity. `at_rest` says whether g is also what
    `mj_inverse(q, 0, 0)` gives: that adds M 0 - qfrc_passive - qfrc_constraint, all zero unless
    the model has a force at rest (a joint spring, gravity compensation) or a row has an active
    constraint (a joint limit crossed); the caller takes `mj_inverse` at rest where it is False.
    """
    rows = inverse_rows(model, *_whole_state(model, robot, q, qd, qdd), gravity=True)
    tau, g = rows.qfrc[:, robot.dof_adr], rows.gravity[:, robot.dof_adr]
    return tau, g, not (rows.constrained or has_rest_force(model))


def _whole_state(
    model: mujoco.MjModel, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(qpos (T, nq), qvel, qacc (T, nv)): the robot's rows in `model`'s whole state, any other
    joint at its reference position and at rest (as a fresh MjData holds it)."""
    n = q.shape[0]
    qpos = np.tile(model.qpos0, (n, 1))
    qvel, qacc = np.zeros((n, model.nv)), np.zeros((n, model.nv))
    qpos[:, robot.qpos_adr], qvel[:, robot.dof_adr], qacc[:, robot.dof_adr] = q, qd, qdd
    return qpos, qvel, qacc


def has_rest_force(model: mujoco.MjModel) -> bool:
    """Whether `model` applies a passive force to an arm at rest (a joint or tendon spring, gravity
    compensation), which `mj_inverse(q, 0, 0)` subtracts from the bias g(q)."""
    return bool(np.any(model.jnt_stiffness) or np.any(model.body_gravcomp) or np.any(model.tendon_stiffness))


def gravity_after_inverse(model: mujoco.MjModel, data: mujoco.MjData, dof_adr, out: np.ndarray) -> np.ndarray:
    """g(q) at the angles of the `mj_inverse` just run on `data`: the bias at zero velocity on its
    kinematics (qvel set to 0, `mj_comVel`, `mj_rne` into `out`, nv long), the robot's dofs of it.
    `mj_inverse(q, 0, 0)` bit for bit where `has_rest_force` is False and `data.nefc` is 0."""
    data.qvel[dof_adr] = 0.0
    mujoco.mj_comVel(model, data)
    mujoco.mj_rne(model, data, 0, out)
    return out[dof_adr].copy()
