"""Inverse dynamics of a joint reference on a robot's nominal model (MuJoCo's mj_inverse)."""

from __future__ import annotations

import mujoco
import numpy as np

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

    MuJoCo has no batched inverse dynamics, so this is one `mj_inverse` per
    sample on a private MjData, with the MjData views taken once; the site
    position is the forward kinematics `mj_inverse` computes on the way (None
    with ``path=False``, which the simulation's feed-forward uses). It is
    the torque a reference asks of the robot (for torque-limit checks and
    recordings), independent of any controller.
    """
    model = robot.model if model is None else model
    data = mujoco.MjData(model)
    qadr, vadr, site = contiguous_index(robot.qpos_adr), contiguous_index(robot.dof_adr), robot.ee_site_id
    qpos, qvel, qacc, qfrc, site_xpos = data.qpos, data.qvel, data.qacc, data.qfrc_inverse, data.site_xpos
    tau = np.empty((q.shape[0], robot.dof))
    ee = np.empty((q.shape[0], 3)) if path else None
    for k in range(q.shape[0]):
        qpos[qadr] = q[k]
        qvel[vadr] = qd[k]
        qacc[vadr] = qdd[k]
        mujoco.mj_inverse(model, data)
        tau[k] = qfrc[vadr]
        if ee is not None:
            ee[k] = site_xpos[site]
    return tau, ee


def inverse_and_gravity(
    model: mujoco.MjModel, robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, bool]:
    """(tau, g, at_rest), tau and g (T, dof): `model`'s inverse dynamics along a reference and its
    gravity g(q) at the reference's angles, in one pass.

    After each row's `mj_inverse` the kinematics at q are in place, so g is the Newton-Euler bias
    at zero velocity on them (`mj_comVel` with qvel = 0, then `mj_rne`): a third of a second
    `mj_inverse` pass at rest. `at_rest` says whether g is also what `mj_inverse(q, 0, 0)` gives,
    bit for bit: it adds only M 0 - qfrc_passive - qfrc_constraint, all zero unless the model has
    a force at rest (a joint spring, gravity compensation) or a row has an active constraint (a
    joint limit crossed); the caller takes `mj_inverse` at rest where it is False.
    """
    data = mujoco.MjData(model)
    qa, da = contiguous_index(robot.qpos_adr), contiguous_index(robot.dof_adr)
    whole = isinstance(da, slice) and (da.start, da.stop) == (0, model.nv)
    qpos, qvel, qacc, qfrc = data.qpos, data.qvel, data.qacc, data.qfrc_inverse
    if isinstance(qa, slice) and isinstance(da, slice):  # views: a row is written in one setitem each
        qpos, qvel, qacc, qfrc, qa, da = qpos[qa], qvel[da], qacc[da], qfrc[da], slice(None), slice(None)
    tau, g = np.empty_like(q), np.empty_like(q)
    bias, rest = np.zeros(model.nv), np.zeros(q.shape[1])
    inverse, com_vel, rne = mujoco.mj_inverse, mujoco.mj_comVel, mujoco.mj_rne
    constrained = False
    for qk, qdk, qddk, tk, gk in zip(q, qd, qdd, tau, g, strict=True):
        qpos[qa] = qk
        qvel[da] = qdk
        qacc[da] = qddk
        inverse(model, data)
        tk[:] = qfrc[da]
        constrained = constrained or data.nefc > 0
        qvel[da] = rest  # an array: a scalar fill costs numpy more
        com_vel(model, data)
        if whole:
            rne(model, data, 0, gk)
        else:
            rne(model, data, 0, bias)
            gk[:] = bias[contiguous_index(robot.dof_adr)]
    return tau, g, not (constrained or has_rest_force(model))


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
