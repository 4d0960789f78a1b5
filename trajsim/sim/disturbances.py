"""Disturbances of the plant the controller does not know about: pushes and payloads."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike


def _vec3(name: str, value: ArrayLike) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def body_list(model: mujoco.MjModel) -> list[str]:
    """The model's named bodies, world first."""
    return [model.body(i).name for i in range(model.nbody) if model.body(i).name]


def _body_id(model: mujoco.MjModel, body: str) -> int:
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if bid < 0:
        raise ValueError(f"`body` {body!r} is not a body of the model; it has {', '.join(body_list(model))}")
    return int(bid)


@dataclass(frozen=True)
class Push:
    r"""A world-frame force (N) and torque (N m) on `body` during [start_s, start_s + duration_s).

    Applied through ``data.xfrc_applied``, which MuJoCo applies at the body's centre of
    mass; see `push_schedule` for how the window maps onto steps.

    `ramp_s` (s, default 0: a step on and off) makes the wrench rise linearly from 0 to
    full over the first `ramp_s` of the window and fall back to 0 over its last `ramp_s`,
    a trapezoid :math:`w(t) = W \min(1, \tau / r, (T - \tau) / r)`, :math:`\tau = t - t_0`,
    for a window of length `T` = `duration_s` and ramp `r` <= `T` / 2. Linear rather
    than smoothstep: of all profiles reaching `W` within `r` it has the smallest peak
    rate `W / r`, so the smallest peak jerk the push itself causes,
    :math:`M^{-1} J^T F / r` (a smoothstep's is 1.5 or 1.875 times that); the wrench is
    continuous, so the jerk is bounded (it steps at the ramp's corners, no spike). With
    the controller's answer added, a cubic smoothstep measured peaks within 10 % of the
    linear ramp's in scenarios/dmp_push.toml.
    """

    body: str
    force_n: tuple[float, float, float]
    start_s: float
    duration_s: float
    torque_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ramp_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.body, str) or not self.body:
            raise ValueError(f"`body` must be a body name, got {self.body!r}")
        object.__setattr__(self, "force_n", _vec3("force_n", self.force_n))
        object.__setattr__(self, "torque_nm", _vec3("torque_nm", self.torque_nm))
        if not (np.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"`start_s` must be finite and >= 0, got {self.start_s!r}")
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"`duration_s` must be positive and finite, got {self.duration_s!r}")
        if not (np.isfinite(self.ramp_s) and 0.0 <= self.ramp_s <= 0.5 * self.duration_s):
            raise ValueError(
                f"`ramp_s` must be in [0, duration_s / 2 = {0.5 * self.duration_s!r}], got {self.ramp_s!r}"
            )


@dataclass(frozen=True)
class Payload:
    """A point mass `mass_kg` rigidly fixed to `body` at `offset_m` (body frame, from its origin).

    Added to the plant model only: the controller keeps the nominal model.
    """

    body: str
    mass_kg: float
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.body, str) or not self.body:
            raise ValueError(f"`body` must be a body name, got {self.body!r}")
        if not (np.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise ValueError(f"`mass_kg` must be positive and finite, got {self.mass_kg!r}")
        object.__setattr__(self, "offset_m", _vec3("offset_m", self.offset_m))


Disturbance = Push | Payload


def check_bodies(model: mujoco.MjModel, disturbances: Sequence[Disturbance]) -> None:
    """Raise ValueError naming the first disturbance whose body `model` lacks."""
    for d in disturbances:
        if not isinstance(d, Push | Payload):
            raise ValueError(f"`disturbances` must hold Push or Payload, got {d!r}")
        _body_id(model, d.body)


def _steiner(d: np.ndarray) -> np.ndarray:
    """Parallel-axis term |d|^2 1 - d d^T (per kg) of a mass displaced by d."""
    return d @ d * np.eye(3) - np.outer(d, d)


def add_payloads(model: mujoco.MjModel, payloads: Sequence[Payload]) -> mujoco.MjModel:
    r"""A copy of `model` with each payload's point mass merged into its body's inertia.

    The merged body has mass :math:`m = m_b + m_p`, centre
    :math:`c = (m_b c_b + m_p p) / m` and inertia about `c` (parallel axis theorem)
    :math:`I = R I_b R^T + m_b S(c_b - c) + m_p S(p - c)`, :math:`S(d) = |d|^2 1 - d d^T`,
    diagonalised again into `body_inertia` and `body_iquat`. Edited in place on a copy,
    rather than recompiled, so every other model parameter stays bit-identical.
    """
    if not payloads:
        return model
    plant = copy.copy(model)
    for p in payloads:
        b = _body_id(plant, p.body)
        mb, mp = float(plant.body_mass[b]), p.mass_kg
        cb, off = plant.body_ipos[b].copy(), np.asarray(p.offset_m)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, plant.body_iquat[b])
        rot = rot.reshape(3, 3)
        m = mb + mp
        c = (mb * cb + mp * off) / m
        inertia = rot @ np.diag(plant.body_inertia[b]) @ rot.T
        inertia += mb * _steiner(cb - c) + mp * _steiner(off - c)
        principal, axes = np.linalg.eigh(inertia)
        if np.linalg.det(axes) < 0.0:  # keep a proper rotation
            axes[:, 0] = -axes[:, 0]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, axes.ravel())
        plant.body_mass[b] = m
        plant.body_ipos[b] = c
        plant.body_inertia[b] = principal
        plant.body_iquat[b] = quat
    # Derived constants (subtree masses, inverse weights) follow the new inertias.
    mujoco.mj_setConst(plant, mujoco.MjData(plant))
    return plant


def push_schedule(
    model: mujoco.MjModel, pushes: Sequence[Push], n: int, timestep_s: float
) -> np.ndarray | None:
    """``xfrc_applied`` for each of `n` steps, (n, nbody * 6) [force, torque], or None without pushes.

    A push is on for the steps k = k0 .. k0 + m - 1 with k0 = ceil(start_s / h) and
    m = max(1, round(duration_s / h)): counted in steps, so that a 0.1 s push at 1 kHz
    lasts exactly 100 steps whatever the rounding of k h. Its ramp is counted in steps
    too, r = round(ramp_s / h), so the trapezoid's corners fall on step boundaries; step
    i = k - k0 then holds the trapezoid's mean over that step, which for a linear ramp
    is its value at the step's middle: min(1, (i + 1/2) / r, (m - i - 1/2) / r) times
    the wrench. Each step thus delivers the continuous push's impulse, W (m - r) h in
    all (for 2 r <= m). With r = 0 the wrench is a plain box, unscaled.
    """
    if not pushes:
        return None
    xfrc = np.zeros((n, model.nbody, 6))
    for p in pushes:
        b = _body_id(model, p.body)
        k0 = int(np.ceil(p.start_s / timestep_s - 1e-9))
        m = max(1, round(p.duration_s / timestep_s))
        r = round(p.ramp_s / timestep_s)
        wrench = np.concatenate([p.force_n, p.torque_nm])
        if r == 0:
            xfrc[k0 : k0 + m, b] += wrench
            continue
        mid = np.arange(m) + 0.5
        scale = np.minimum(1.0, np.minimum(mid, m - mid) / r)
        # Slicing clips a window that runs past the simulation's end; clip the profile alike.
        k1 = min(k0 + m, n)
        xfrc[k0:k1, b] += scale[: max(0, k1 - k0), None] * wrench
    return xfrc.reshape(n, model.nbody * 6)
