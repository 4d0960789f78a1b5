r"""MuJoCo's inverse dynamics for a whole sampled reference at once: Newton-Euler on the body
tree, vectorised over time.

Why by hand: MuJoCo has no batched ``mj_inverse``, and a Python loop of it costs about 9 us a
sample on the Panda (5 in the call, 4 writing the state in): as much as the simulation step the
sample feeds. The reference is known before the run, so its inverse dynamics is one array
computation over all samples (about 1 us a sample), here for the models trajsim's robots are:
hinge and slide joints on a tree of bodies, without contacts, tendons, equality constraints,
friction loss, gravity compensation or fluid forces (`unbatchable` says which of these a model
has). A row where a joint limit is active (a constraint force in ``mj_inverse``) is left to
``mj_inverse`` itself, and so is a whole model this module does not cover.

The computation is MuJoCo's, in world coordinates about the world origin (spatial velocity
:math:`(\omega, v_O)`, force :math:`(n_O, f)`): the body frames as ``mj_kinematics`` places them
(a hinge rotates by ``qpos - qpos0`` about its anchor), each joint's motion axis
:math:`S = (a, r \times a)` (hinge through anchor `r`) or :math:`(0, a)` (slide), the base
accelerating at :math:`-g`, and per body :math:`f = m \ddot c`, :math:`n_c = I \alpha + \omega
\times I \omega` about its centre of mass `c`, summed up the tree; :math:`\tau_j = S_j \cdot F`.
Then, as ``mj_inverseSkip`` adds them: + armature q'' - qfrc_passive (joint damping and springs).
`tests/sim/test_batch_inverse.py` holds it to ``mj_inverse`` on every shipped robot and on trees
with slides, offsets and several joints in one body.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

CHUNK = 8192
"""Samples computed together: the arrays of a chunk stay in cache and a long run's memory bounded."""
MIN_ROWS = 1000
"""Fewer rows go to ``mj_inverse`` row by row: the batch costs ~7 ms whatever the rows (some 1,700
numpy calls on small arrays) plus ~2.5 us a row, ``mj_inverse`` ~10 us a row, so the batch pays
from about 900 rows."""
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)


def unbatchable(model: mujoco.MjModel) -> str | None:
    """Why `model` needs ``mj_inverse`` sample by sample (the first feature it has that this module
    leaves out), or None when `inverse_rows` computes it."""
    off = model.opt.disableflags
    constraints_off = off & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    contacts_off = constraints_off or off & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    checks = (
        (np.any((model.jnt_type != _HINGE) & (model.jnt_type != _SLIDE)), "a ball or free joint"),
        (model.ntendon > 0, "tendons"),
        (model.neq > 0 and not constraints_off, "equality constraints"),
        (model.nflex > 0, "flexes"),
        (model.nmocap > 0, "mocap bodies"),
        (not contacts_off and (model.npair > 0 or np.any(model.geom_contype)), "geoms that can collide"),
        (
            not constraints_off
            and not off & int(mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
            and np.any(model.dof_frictionloss),
            "friction loss",
        ),
        (np.any(model.body_gravcomp), "gravity compensation"),
        (np.any(model.dof_dampingpoly) or np.any(model.jnt_stiffnesspoly), "nonlinear springs or dampers"),
        (np.any(model.jnt_plasticadr >= 0), "plastic joints"),
        (model.opt.density > 0 or model.opt.viscosity > 0, "fluid forces"),
        (model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE), "discrete-time inverse"),
        (model.nplugin > 0, "plugins"),
    )
    return next((why for has, why in checks if has), None)


@dataclass(frozen=True)
class InverseRows:
    """What `inverse_rows` gives, (T, nv) or (T, 3) each: ``qfrc_inverse`` per sample, g(q) (the
    Newton-Euler bias at zero velocity: no passive or constraint force) where asked, the site's
    world position where asked, whether any sample had an active constraint, and how many rows
    ``mj_inverse`` computed (all of them where the batch does not apply)."""

    qfrc: np.ndarray
    gravity: np.ndarray | None
    site_xpos: np.ndarray | None
    constrained: bool
    by_mj_inverse: int


def inverse_rows(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    *,
    gravity: bool = False,
    site: int | None = None,
) -> InverseRows:
    """``mj_inverse`` of `model` at every row of `qpos` (T, nq), `qvel` and `qacc` (T, nv), with
    g(q) (`gravity`) and a site's position (`site`) from the same kinematics. Batched where
    `unbatchable(model)` is None and there are `MIN_ROWS` rows or more, row by row through
    ``mj_inverse`` elsewhere and on the rows where a joint limit is active."""
    n = qpos.shape[0]
    qfrc = np.empty((n, model.nv))
    grav = np.empty((n, model.nv)) if gravity else None
    path = np.empty((n, 3)) if site is not None else None
    loop_rows = np.arange(n)
    if n >= MIN_ROWS and unbatchable(model) is None:
        tree = _Tree(model)
        for lo in range(0, n, CHUNK):
            rows = slice(lo, min(lo + CHUNK, n))
            out = tree.inverse(qpos[rows], qvel[rows], qacc[rows], gravity, site)
            qfrc[rows], grav_rows, site_rows = out
            if grav is not None:
                grav[rows] = grav_rows
            if path is not None:
                path[rows] = site_rows
        limited = _limit_active(model, qpos)
        loop_rows = np.flatnonzero(limited) if _agrees(model, qpos, qvel, qacc, qfrc, limited) else loop_rows
    constrained = _by_mj_inverse(model, qpos, qvel, qacc, loop_rows, qfrc, grav, path, site)
    return InverseRows(qfrc, grav, path, constrained, loop_rows.size)


def _agrees(model, qpos, qvel, qacc, qfrc, limited) -> bool:
    """Whether the batch reads what ``mj_inverse`` reads at its first unconstrained row: a guard
    against a force a later MuJoCo adds that `unbatchable` does not yet name (the whole batch is
    then redone by ``mj_inverse``)."""
    free = np.flatnonzero(~limited)
    if free.size == 0:
        return True
    k = free[0]
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.qacc[:] = qpos[k], qvel[k], qacc[k]
    mujoco.mj_inverse(model, data)
    return bool(np.allclose(qfrc[k], data.qfrc_inverse, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(qfrc[k]).max())))


def _limit_active(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(T,) whether a limited joint is within its margin of a limit at a row (MuJoCo then adds a
    limit constraint, whose force `mj_inverse` solves for). At the boundary, conservatively so."""
    active = np.zeros(qpos.shape[0], dtype=bool)
    off = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_LIMIT)
    if model.opt.disableflags & off:
        return active
    for j in np.flatnonzero(model.jnt_limited):
        q = qpos[:, model.jnt_qposadr[j]]
        lo, hi = model.jnt_range[j]
        active |= np.minimum(q - lo, hi - q) <= model.jnt_margin[j]
    return active


def _by_mj_inverse(model, qpos, qvel, qacc, rows, qfrc, grav, path, site) -> bool:
    """Fill `rows` of the outputs by ``mj_inverse`` (g as the bias at rest on its kinematics);
    whether any of them had an active constraint."""
    data = mujoco.MjData(model)
    constrained = False
    for k in rows:
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos[k], qvel[k], qacc[k]
        mujoco.mj_inverse(model, data)
        qfrc[k] = data.qfrc_inverse
        constrained = constrained or data.nefc > 0
        if path is not None:
            path[k] = data.site_xpos[site]
        if grav is not None:
            data.qvel[:] = 0.0
            mujoco.mj_comVel(model, data)
            mujoco.mj_rne(model, data, 0, grav[k])
    return constrained


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of (3, T) arrays, column by column (numpy's `cross` wants the 3 last and costs more)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.multiply(a[1], b[2], out[0])
    out[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out[1])
    out[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out[2])
    out[2] -= a[1] * b[0]
    return out


def _right_product(c: np.ndarray) -> np.ndarray:
    """The 4 x 4 matrix L with q * c = L q for quaternions (w, x, y, z): a constant rotation
    composed on the right as one matrix product over all samples."""
    w, x, y, z = c
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def _matrices(q: np.ndarray) -> np.ndarray:
    """(3, 3, T) rotation matrices of unit quaternions (4, T), as ``mju_quat2Mat`` writes them."""
    w, x, y, z = q
    out = np.empty((3, 3, q.shape[1]))
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    out[0, 0] = ww + xx - yy - zz
    out[1, 1] = ww - xx + yy - zz
    out[2, 2] = ww - xx - yy + zz
    for i, j, a, b, sign in ((0, 1, x * y, w * z, -1), (0, 2, x * z, w * y, 1), (1, 2, y * z, w * x, -1)):
        np.multiply(a + sign * b, 2.0, out[i, j])
        np.multiply(a - sign * b, 2.0, out[j, i])
    return out


def _rotation(quat: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3)


def _rotate(frames: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, T): each frame of (3, 3, T) applied to the one vector `v` (one matrix product)."""
    return np.matmul(v, frames)


class _Tree:
    """A model's body tree, its constants taken once: the per-sample arithmetic of `inverse`, on
    arrays laid out component first ((3, T), (3, 3, T)) so that every operation runs along time."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.parent = model.body_parentid.copy()
        self.body_right = [_right_product(q) for q in model.body_quat]
        # each body's inertia about its centre in its own axes: C diag(I) C^T, C its inertial frame
        frames = [_rotation(q) for q in model.body_iquat]
        self.inertia = [c @ np.diag(i) @ c.T for c, i in zip(frames, model.body_inertia, strict=True)]
        first, count = model.body_jntadr, model.body_jntnum
        self.joints = [range(first[b], first[b] + count[b]) for b in range(model.nbody)]
        # q * (cos(t/2), sin(t/2) u) = cos(t/2) q + sin(t/2) (q * (0, u)): a hinge's turn, per joint
        single = model.body_jntnum[model.jnt_bodyid] == 1
        self.simple = single & (model.jnt_type == _HINGE) & ~np.any(model.jnt_pos, axis=1)
        self.axis_right = [_right_product(np.concatenate(([0.0], a))) for a in model.jnt_axis]
        off = model.opt.disableflags
        self.g = np.zeros(3) if off & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY) else model.opt.gravity.copy()
        damper_off = off & int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
        self.damping = np.zeros(model.nv) if damper_off else model.dof_damping.copy()
        self.springs = not off & int(mujoco.mjtDisableBit.mjDSBL_SPRING) and bool(np.any(model.jnt_stiffness))

    def inverse(self, qpos, qvel, qacc, gravity: bool, site: int | None):
        """(qfrc (T, nv), g (T, nv) or None, site position (T, 3) or None) for one chunk of rows."""
        m, n = self.model, qpos.shape[0]
        angles = (qpos - m.qpos0).T  # (nq, T): each joint's row contiguous
        rot: list = [None] * m.nbody
        pos: list = [None] * m.nbody
        quat = np.zeros((m.nbody, 4, n))
        quat[0, 0] = 1.0
        pos[0] = np.zeros((3, n))
        axes: list[tuple[int, int, np.ndarray, np.ndarray]] = []  # (body, dof, angular, linear)
        for b in range(1, m.nbody):
            p = self.parent[b]
            x = pos[p] + (_rotate(rot[p], m.body_pos[b]) if p else m.body_pos[b][:, None])
            qb = self.body_right[b] @ quat[p]
            turns = []  # hinges whose axis and anchor are read off the body's final frame
            for j in self.joints[b]:
                angle = angles[m.jnt_qposadr[j]]
                if self.simple[j]:  # the body's one hinge, at its origin: axis and anchor after it
                    turns.append(j)
                    qb = np.cos(0.5 * angle) * qb + np.sin(0.5 * angle) * (self.axis_right[j] @ qb)
                    continue
                r = _matrices(qb)
                axis = _rotate(r, m.jnt_axis[j])
                if m.jnt_type[j] == _HINGE:
                    anchor = x + _rotate(r, m.jnt_pos[j])
                    qb = np.cos(0.5 * angle) * qb + np.sin(0.5 * angle) * (self.axis_right[j] @ qb)
                    x = anchor - _rotate(_matrices(qb), m.jnt_pos[j])
                    axes.append((b, m.jnt_dofadr[j], axis, _cross(anchor, axis)))
                else:
                    x = x + axis * angle
                    axes.append((b, m.jnt_dofadr[j], np.zeros((3, n)), axis))
            quat[b] = qb / np.sqrt(np.einsum("it,it->t", qb, qb))  # normalised, as mj_kinematics does
            rot[b], pos[b] = _matrices(quat[b]), x
            for j in turns:  # a turn about the axis leaves the axis where it was
                axis = _rotate(rot[b], m.jnt_axis[j])
                axes.append((b, m.jnt_dofadr[j], axis, _cross(x, axis)))
        centre = [None] + [pos[b] + _rotate(rot[b], m.body_ipos[b]) for b in range(1, m.nbody)]
        qfrc = self._newton_euler(rot, centre, axes, qvel.T, qacc.T, n)
        qfrc += m.dof_armature * qacc + self.damping * qvel
        if self.springs:
            for j in np.flatnonzero(m.jnt_stiffness):
                a = m.jnt_qposadr[j]
                qfrc[:, m.jnt_dofadr[j]] += m.jnt_stiffness[j] * (qpos[:, a] - m.qpos_spring[a])
        grav = self._newton_euler(rot, centre, axes, None, None, n) if gravity else None
        path = None
        if site is not None:
            b = m.site_bodyid[site]
            path = (pos[b] + _rotate(rot[b], m.site_pos[site])).T
        return qfrc, grav, path

    def _newton_euler(self, rot, centre, axes, qvel, qacc, n: int) -> np.ndarray:
        """(T, nv): the recursive Newton-Euler torques, `qvel` and `qacc` (nv, T); g(q) with None."""
        m, nb = self.model, self.model.nbody
        zero = np.zeros((3, n))
        w, v, al, a = [zero] * nb, [zero] * nb, [zero] * nb, [zero] * nb  # spatial velocity, acceleration
        a[0] = np.broadcast_to(-self.g[:, None], (3, n))  # the base accelerates up: gravity on every body
        moment, force = [None] * nb, [None] * nb
        body_axes: list[list] = [[] for _ in range(nb)]
        for b, dof, ang, lin in axes:
            body_axes[b].append((dof, ang, lin))
        for b in range(1, nb):
            p = self.parent[b]
            wb, vb, alb, ab = w[p], v[p], al[p], a[p]
            if qvel is not None:
                for dof, ang, lin in body_axes[b]:
                    qd, qdd = qvel[dof], qacc[dof]
                    alb = alb + _cross(wb, ang) * qd + ang * qdd  # S' qd + S qdd, S' = V x S
                    ab = ab + (_cross(wb, lin) + _cross(vb, ang)) * qd + lin * qdd
                    wb, vb = wb + ang * qd, vb + lin * qd
            w[b], v[b], al[b], a[b] = wb, vb, alb, ab
            c, r, inertia = centre[b], rot[b], self.inertia[b]
            if qvel is None:  # at rest: f = -m g, no turning
                f = np.broadcast_to(m.body_mass[b] * ab, (3, n))
                moment[b] = _cross(c, f)
            else:
                f = m.body_mass[b] * (ab + _cross(alb, c) + _cross(wb, vb + _cross(wb, c)))

                def spin(u, r=r, inertia=inertia):  # I u in world axes: R I_body R^T u
                    return np.einsum("ijt,jt->it", r, inertia @ np.einsum("jit,jt->it", r, u))

                moment[b] = spin(alb) + _cross(wb, spin(wb)) + _cross(c, f)
            force[b] = f
        qfrc = np.zeros((n, m.nv))
        for b in range(nb - 1, 0, -1):  # children after parents: sum the subtree up
            for dof, ang, lin in body_axes[b]:
                qfrc[:, dof] = np.einsum("it,it->t", ang, moment[b]) + np.einsum("it,it->t", lin, force[b])
            p = self.parent[b]
            if p:
                moment[p] = moment[p] + moment[b]
                force[p] = force[p] + force[b]
        return qfrc
