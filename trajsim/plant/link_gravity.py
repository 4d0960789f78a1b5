r"""The controller's gravity at the plant's link angles, from the kinematics the plant's own step
has already computed: a joint_impedance's g(q) for runs in lockstep (`trajsim.plant.lockstep`).

Why by hand: the law needs g(q) of the controller's model (the nominal rigid links, no payload it
was not told of) at the measured link angles every step. ``mj_rne`` on a second MjData costs a
forward pass of that model, about 2.5 us a run-step; but the plant places the same bodies at the
same link angles (each link turns by motor plus deflection, `trajsim.plant.model`), so its body
frames, joint anchors and axes are the controller model's. For hinge joints gravity then needs
only the mass-weighted centres each joint carries:

.. math::
    g_j(q) = -\big(\textstyle\sum_{i \in \mathrm{sub}(j)} m_i c_i - M_j p_j\big) \cdot (g \times a_j),

with :math:`m_i, c_i` the controller's masses and centres (placed by the plant's frames),
:math:`M_j` the mass of joint j's subtree, :math:`p_j, a_j` its anchor and axis: three numpy calls
on (runs, dof, 3) arrays, shared by the runs (six where a payload moves a body's centre).
`tests/sim/test_link_gravity.py` holds it to ``mj_rne`` at rest on the controller's model: the
Panda with a payload on the plant, and arms with joint offsets, zero angles, a tilted or no gravity
and fixed bodies.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trajsim.plant.model import PlantIndex, strided_index

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)


def link_gravity_applies(model: mujoco.MjModel, nominal: mujoco.MjModel, index: PlantIndex) -> bool:
    """Whether `LinkGravity` gives `nominal`'s gravity from `model`'s kinematics: `nominal` is the
    arm's hinges alone, one to a body (a body with two gains its deflection hinges after both motor
    hinges, and turns otherwise than the controller's), on the bodies `model` has, placed alike,
    its zero angles the plant's motor plus deflection zeros (`index`: where the plant's hinges are,
    its link side in `nominal`'s joint order, evenly spaced for live views of their anchors and axes)."""
    joints = index.defl_jnt
    if joints is None or nominal.nv != nominal.njnt or nominal.njnt != len(joints):
        return False
    if not isinstance(strided_index(joints), slice):
        return False
    if np.unique(nominal.jnt_bodyid).size != nominal.njnt:
        return False
    tree, placed = ("body_parentid", "body_pos", "body_quat"), ("jnt_bodyid", "jnt_pos", "jnt_axis")
    same_tree = all(np.array_equal(getattr(nominal, f), getattr(model, f)) for f in tree)
    same_joints = all(np.array_equal(getattr(nominal, f), getattr(model, f)[joints]) for f in placed)
    same_zero = np.array_equal(model.qpos0[index.motor_qpos] + model.qpos0[index.defl_qpos], nominal.qpos0)
    hinges = bool(np.all(nominal.jnt_type == _HINGE))
    return same_tree and same_joints and same_zero and hinges


class LinkGravity:
    r"""``scale * g(q)`` of `nominal` per run, (runs, dof), from the live (runs, ...) arrays of a
    batch of `model`, current at the state the law reads. `joints`: the plant's link-side joint
    ids, evenly spaced (so that their anchors and axes are live views); `scale` (dof,) a per-joint
    gain folded into the constants (the torque loop's B / B_theta), so that it costs no call;
    `out`: the (runs, dof) array (a view will do) each call writes, a new one where None.

    Where the plant's bodies weigh what the controller's do, the mass-weighted sum is the plant's
    own ``subtree_com`` (:math:`M_j s_j`, so :math:`g_j = -M_j (s_j - p_j) \cdot (g \times a_j)`:
    three numpy calls); where a payload the controller does not know is merged into a body, the
    sum is taken over the controller's masses at the centres the plant's frames place (six)."""

    def __init__(self, batch, model: mujoco.MjModel, nominal: mujoco.MjModel, joints, scale: np.ndarray,
                 out: np.ndarray | None = None):  # fmt: skip
        runs, dof, nbody = batch.nsim, nominal.njnt, nominal.nbody
        links = strided_index(joints)
        if not isinstance(links, slice):
            raise ValueError(f"link-side joints {list(joints)} not evenly spaced: no live view of them")
        carries = np.zeros((dof, nbody))  # joint j turns body i: i in the subtree of j's body
        for i in range(1, nbody):
            b = i
            while b > 0:
                carries[nominal.jnt_bodyid == b, i] = 1.0
                b = nominal.body_parentid[b]
        off = nominal.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
        g = np.zeros(3) if off else nominal.opt.gravity.copy()
        skew = np.array([[0.0, -g[2], g[1]], [g[2], 0.0, -g[0]], [-g[1], g[0], 0.0]])  # skew @ a = g x a
        subtree_mass = carries @ nominal.body_mass
        bodies = strided_index(nominal.jnt_bodyid)
        same = all(np.array_equal(getattr(nominal, f), getattr(model, f)) for f in ("body_mass", "body_ipos"))
        self._plants_centres = same and isinstance(bodies, slice)
        # a_j @ force[j] = -scale_j (M_j if the lever is s_j - p_j) (g x a_j)
        weight = scale * (subtree_mass if self._plants_centres else 1.0)
        self._force = -weight[:, None, None] * skew.T
        self._lever = np.empty((runs, dof, 3))
        self._anchor, self._axes = batch.xanchor[:, links], batch.xaxis[:, links][:, :, None, :]
        if self._plants_centres:
            self._centre = batch.subtree_com[:, bodies]
        else:  # the payload's body: the controller's centre is the plant's frame applied to its offset
            self._masses, self._subtree_mass = carries * nominal.body_mass, subtree_mass[:, None]
            self._moved = [(b, nominal.body_ipos[b] - model.body_ipos[b]) for b in range(1, nbody)
                           if not np.array_equal(nominal.body_ipos[b], model.body_ipos[b])]  # fmt: skip
            self._xipos, self._xmat = batch.xipos, batch.xmat
            self._centres, self._arm = np.empty((runs, nbody, 3)), np.empty((runs, dof, 3))
        self.value = np.empty((runs, dof)) if out is None else out
        # (1, 3) @ (3, 3), then (1, 3) @ (3, 1), per run and joint: one matmul each, no reduction
        self._forces = np.empty((runs, dof, 1, 3))
        self._levers, self._dots = self._lever[:, :, :, None], self.value[:, :, None, None]

    def __call__(self) -> np.ndarray:
        """scale * g(q), (runs, dof): `out`, overwritten."""
        lever = self._lever
        if self._plants_centres:
            np.subtract(self._centre, self._anchor, lever)
        else:
            centres = self._centres
            centres[:] = self._xipos
            for b, offset in self._moved:
                centres[:, b] += np.matmul(self._xmat[:, b].reshape(-1, 3, 3), offset)
            np.matmul(self._masses, centres, lever)  # sum_i m_i c_i - M_j p_j
            np.multiply(self._subtree_mass, self._anchor, self._arm)
            lever -= self._arm
        np.matmul(self._axes, self._force, self._forces)
        np.matmul(self._forces, self._levers, self._dots)
        return self.value
