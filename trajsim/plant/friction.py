r"""Gaz et al.'s identified joint friction (RA-L 2019): the sigmoid a real Panda's joints show.

Smooth and asymmetric, which no MuJoCo joint parameter expresses, so the plant applies it per
step through ``qfrc_applied`` (`trajsim.plant.loop`); plain numpy, no MuJoCo.
"""

from __future__ import annotations

import numpy as np


def gaz_friction_fn(phi: np.ndarray, shape: tuple[int, ...] | None = None):
    """`out[:] = -gaz_friction(qd, phi)` as `f(qd, out)`, constants folded: five ufunc calls, no
    temporaries (it runs every physics step); `shape`: `qd`'s, (dof,) by default, (runs, dof) for runs
    in lockstep. The sigmoid as a tanh, 1 / (1 + e^-z) = (1 + tanh(z / 2))
    / 2, so -tau_f = -(phi1 / 2) tanh(phi2 (qd + phi3) / 2) - (phi1 / 2 - at_rest)."""
    p1, p2, p3 = (np.array(row, dtype=float) for row in phi)
    at_rest = p1 / (1.0 + np.exp(-p2 * p3))
    slope, offset = 0.5 * p2, 0.5 * p2 * p3
    scale, shift = -0.5 * p1, 0.5 * p1 - at_rest
    buf = np.empty_like(p1) if shape is None else np.empty(shape)

    def resisting(qd: np.ndarray, out: np.ndarray) -> None:
        np.multiply(slope, qd, buf)
        np.add(buf, offset, buf)
        np.tanh(buf, buf)
        np.multiply(buf, scale, buf)
        np.subtract(buf, shift, out)

    return resisting


def gaz_friction(qd: np.ndarray, phi: np.ndarray) -> np.ndarray:
    r"""Gaz et al. (RA-L 2019) friction torque (N m) a joint needs at velocity `qd` (rad/s), per joint.

    :math:`\tau_f = \phi_1 / (1 + e^{-\phi_2 (\dot q + \phi_3)}) - \phi_1 / (1 + e^{-\phi_2 \phi_3})`,
    zero at rest; the joint receives :math:`-\tau_f`. `phi` is (3, dof).
    """
    p1, p2, p3 = phi
    return p1 / (1.0 + np.exp(-p2 * (qd + p3))) - p1 / (1.0 + np.exp(-p2 * p3))
