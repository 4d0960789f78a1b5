"""Joint limits of a robot: position, velocity, acceleration, jerk, torque (no MuJoCo)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

KINDS = ("position", "velocity", "acceleration", "jerk", "torque")
"""Names of the limited quantities, in the order metrics report them."""

_SYMMETRIC = ("velocity", "acceleration", "jerk", "torque")


def _vector(name: str, value: Any, dof: int) -> np.ndarray:
    """A per-joint float vector from a scalar or a sequence of `dof` numbers."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(dof, float(arr))
    if arr.shape != (dof,):
        raise ValueError(f"`{name}` must be a number or {dof} numbers, got shape {arr.shape}")
    if np.isnan(arr).any():
        raise ValueError(f"`{name}` contains NaN: {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits; `np.inf` where a quantity is not limited.

    Velocity, acceleration, jerk and torque limits are symmetric magnitudes
    (rad/s, rad/s^2, rad/s^3, N m); position limits are a lower and an upper
    bound (rad).
    """

    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    torque: np.ndarray
    names: tuple[str, ...] = ()
    """The joints' names (the robot's `joints`), for messages (`joint_label`); empty: unknown."""

    def __post_init__(self) -> None:
        lower_shape = np.shape(self.position_lower)
        if len(lower_shape) != 1:  # it alone fixes the joint count, so it cannot be a scalar
            raise ValueError(f"`position_lower` must have one bound per joint, got shape {lower_shape}")
        dof = lower_shape[0]
        for name in ("position_lower", "position_upper", *_SYMMETRIC):
            object.__setattr__(self, name, _vector(name, getattr(self, name), dof))
            getattr(self, name).setflags(write=False)
        if np.any(self.position_lower > self.position_upper):
            raise ValueError(
                f"`position_lower` exceeds `position_upper`: "
                f"{self.position_lower.tolist()} > {self.position_upper.tolist()}"
            )
        for name in _SYMMETRIC:
            if np.any(getattr(self, name) <= 0.0):
                raise ValueError(f"`{name}` limits must be positive, got {getattr(self, name).tolist()}")
        object.__setattr__(self, "names", tuple(self.names))
        if self.names and len(self.names) != dof:
            raise ValueError(f"`names` must name {dof} joints, got {list(self.names)}")

    @property
    def dof(self) -> int:
        return int(self.position_lower.shape[0])

    def joint(self, j: int) -> str:
        """Joint `j` (0-based) as a message names it: its name, else its index (`joint_label`)."""
        return joint_label(j, self.names)

    @classmethod
    def unlimited(cls, dof: int) -> JointLimits:
        """Limits that nothing violates (for tests and unconstrained planning)."""
        inf = np.full(dof, np.inf)
        return cls(-inf, inf, inf, inf, inf, inf)

    def magnitude(self, kind: str) -> np.ndarray:
        """The symmetric limit of `kind` (velocity, acceleration, jerk or torque)."""
        if kind not in _SYMMETRIC:
            raise ValueError(f"`kind` must be one of {_SYMMETRIC}, got {kind!r}")
        return getattr(self, kind)

    def with_overrides(self, overrides: Mapping[str, Any]) -> JointLimits:
        """A copy with some limits replaced, e.g. ``{"velocity": 2.0, "jerk": [...]}``.

        Keys: velocity, acceleration, jerk, torque, position_lower, position_upper.
        """
        allowed = ("position_lower", "position_upper", *_SYMMETRIC)
        unknown = sorted(set(overrides) - set(allowed))
        if unknown:
            raise ValueError(f"unknown limit {unknown[0]!r}; known: {', '.join(allowed)}")
        return replace(self, **{k: _vector(k, v, self.dof) for k, v in overrides.items()})

    def contains(self, q: np.ndarray) -> np.ndarray:
        """Whether each joint of configuration `q` lies within the position range (`check_within`)."""
        q = np.asarray(q, dtype=float)
        return (q >= self.position_lower) & (q <= self.position_upper)


def joint_label(j: int, names: Sequence[str] = ()) -> str:
    """Joint `j` (0-based) in a message: its name (`joint4`), as the robot's `joints` and every
    verdict name it; without names (an API call without a robot) unambiguously its index,
    `joint index 3 (0-based)`, since robots name their joints from 1."""
    return names[j] if names else f"joint index {j} (0-based)"


def check_within(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, names: Sequence[str] = ()) -> None:
    """Raise ValueError naming the first joint of configuration `q` outside [lower, upper]
    (by `names`, the robot's joint names, when given: `joint_label`).

    The one rule for every configuration a user gives: a robot's `home` (its sidecar, a
    scenario's `robot.home`, `load_robot(home=)`), a joint task's waypoints and a goal change's
    goal. The range is closed, a bound itself allowed, because a joint task's home is its
    first waypoint, which may lie on a bound, and the metrics count a position violation only
    beyond a bound (`trajsim.metrics.violations`): a home strictly inside would refuse a start
    the waypoints and the measurement both accept.
    """
    q = np.asarray(q, dtype=float)
    bad = np.flatnonzero(~((q >= lower) & (q <= upper)))  # NaN is outside too
    if bad.size:
        j = int(bad[0])
        raise ValueError(f"{joint_label(j, names)} = {q[j]} is outside its limits [{lower[j]}, {upper[j]}]")
