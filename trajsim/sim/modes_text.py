"""The text `trajsim modes` prints: the structure's modes and the closed loop's, one table each."""

from __future__ import annotations

import numpy as np

from trajsim.controller_config import RULED, ControllerConfig
from trajsim.sim.modes import DELAY_Z, RIGID_HZ, ClosedLoopModes, StructureModes

DOMINANT = 0.3
"""A joint is named in a mode's shape when its entry is at least this share of the largest."""


def dominant_joints(shape: np.ndarray, names: tuple[str, ...], most: int = 3) -> str:
    """`shape`'s largest entries as "joint2 +1.00, joint4 -0.55" (at most `most`, >= `DOMINANT`)."""
    scaled = shape / np.max(np.abs(shape))
    order = [j for j in np.argsort(-np.abs(scaled)) if abs(scaled[j]) >= DOMINANT][:most]
    return ", ".join(f"{names[j]} {scaled[j]:+.2f}" for j in order)


def _gains(controller: ControllerConfig, dof: int, ruled_gains: tuple | None = None) -> str:
    """The gains as given; a ruled kind's (servo, joint_impedance) left-out gains say "rule", with
    the values the rule gave when `ruled_gains` (kp, kd, ki) holds them."""
    ruled = controller.kind in RULED

    def values(v: np.ndarray) -> str:
        return f"{v[0]:.4g}" if np.all(v == v[0]) else f"[{', '.join(f'{x:.4g}' for x in v)}]"

    def one(name: str, v: np.ndarray | None) -> str:
        if v is None:
            k = ("kp", "kd", "ki").index(name)
            if ruled_gains is None or k >= len(ruled_gains):
                return f"{name} rule"
            return f"{name} rule = {values(np.asarray(ruled_gains[k], float))}"
        return f"{name} {values(v)}"

    given = [controller.given(k, dof) for k in ("kp", "kd", "ki")]
    if not ruled:
        given = list(controller.gains(dof))
    parts = [one("kp", given[0]), one("kd", given[1])]
    if controller.kind in ("pid_feedforward", "servo") and (given[2] is None or np.any(given[2])):
        parts.append(one("ki", given[2]))
    return ", ".join(parts)


def structure_text(held: StructureModes, gravity: StructureModes, names: tuple[str, ...]) -> list[str]:
    """The motors-held table: undamped Hz, with gravity stiffness, damped Hz and zeta, the shape."""
    lines = [
        "Structure, motors held: K phi = w^2 M(q) phi (K = diag(joint_stiffness), M link-side)",
        f"  {'mode':>4}  {'Hz':>8}  {'Hz K+G':>8}  {'damped Hz':>9}  {'zeta':>6}  shape (dominant joints)",
    ]
    for k in range(held.hz.size):
        lines.append(
            f"  {k + 1:>4}  {held.hz[k]:8.3f}  {gravity.hz[k]:8.3f}  {held.damped_hz[k]:9.3f}  "
            f"{held.damping_ratio[k]:6.3f}  {dominant_joints(held.shapes[:, k], names)}"
        )
    return lines


def loop_text(
    loop: ClosedLoopModes,
    kind: str,
    controller: ControllerConfig,
    names: tuple[str, ...],
    ruled_gains: tuple | None = None,
) -> list[str]:
    """The closed loop's table, its real poles and what was dropped; `ruled_gains` (kp, kd, ki)
    are a ruled kind's gains as its rule resolved them, printed beside "rule"."""
    step = f"{loop.timestep_s * 1e3:g} ms steps, delay {loop.delay_steps}, hold {loop.hold_steps} step(s)"
    lines = [
        f"Closed loop, {kind} ({_gains(controller, len(names), ruled_gains)}), linearised: {step}",
        f"  {'mode':>4}  {'Hz':>8}  {'zeta':>6}  shape (dominant joints)",
    ]
    for k in range(loop.hz.size):
        lines.append(f"  {k + 1:>4}  {loop.hz[k]:8.3f}  {loop.damping_ratio[k]:6.3f}  "
                     f"{dominant_joints(loop.shapes[:, k], names)}")  # fmt: skip
    if loop.real_poles.size:
        lines.append("  real poles (1/s): " + " ".join(f"{p:.4g}" for p in loop.real_poles))
    lines.append(
        f"  dropped: {loop.dropped_delay} delay-line and hold states (|z| < {DELAY_Z:g}), "
        f"{loop.dropped_rigid} rigid or integrator poles (below {RIGID_HZ:g} Hz)"
    )
    nyquist = 0.5 / (loop.hold_steps * loop.timestep_s)
    if np.any(loop.hz > 0.5 * nyquist):
        lines.append(f"  modes near or above half the control rate ({nyquist:g} Hz) are the discrete delay, "
                     "hold and lag's own (|lambda| includes the real part)")  # fmt: skip
    lines.append("  stable" if loop.stable else "  UNSTABLE: a mode with zeta < 0 or a real pole > 0")
    return lines
