"""Interface profiles: a robot's `[interfaces.<name>]` tables in its `robot.toml`, parsed.

A profile is what one controller interface of a real robot accepts: the rate it reads
commands at, the limits it checks every cycle, its rule (which checks, which error names),
its start and end conditions, and, for libfranka, the constants of its rate limiter.
Each number carries its source, as the robot's `[limits]` do (trajsim/robots/README.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from trajsim.limits import JointLimits

RULES = ("franka_joint_position", "franka_torque", "ur_servoj")
"""What the controller checks: Franka's FCI joint position motion generator (position,
velocity, acceleration and jerk of the command differenced at 1 ms, at rest at both ends),
Franka's torque interface (the torque rate), Universal Robots' `servoj` (the joint speed a
target implies, the safety limits)."""

_LIMIT_KEYS = ("position_lower", "position_upper", "velocity", "acceleration", "jerk")
_KEYS = {
    "description", "rule", "rate_hz", *_LIMIT_KEYS, "torque_rate", "velocity_bound", "ignore_speed",
    "lookahead_time", "gain", "rate_limiter", "sources",
}  # fmt: skip
_BOUND_KEYS = ("velocity", "dq_offset", "ddq_dec", "position_upper", "position_lower")
_LIMITER_KEYS = ("velocity", "acceleration", "jerk", "margin", "lost_packets", "velocity_bound", "source")


@dataclass(frozen=True)
class VelocityBound:
    """Position-dependent joint velocity limits (Franka Research 3):

    upper_i(q) = min(v_i, max(0, -off_i + sqrt(max(0, 2 dec_i (q_max,i - q_i))))) - tolerance,
    lower_i(q) = max(-v_i, min(0, off_i - sqrt(max(0, 2 dec_i (q_i - q_min,i))))) + tolerance,

    the form of libfranka's `computeUpperLimitsJointVelocity` / `computeLowerLimitsJointVelocity`
    (include/franka/rate_limiting.h, 0.15.0) and of the FR3 documentation's table (dq_offset,
    ddq_dec): the joint may move towards a bound only as fast as it can still stop before it.
    """

    velocity: np.ndarray
    dq_offset: np.ndarray
    ddq_dec: np.ndarray
    position_upper: np.ndarray
    position_lower: np.ndarray
    tolerance: float | np.ndarray = 0.0

    def upper(self, q: np.ndarray) -> np.ndarray:
        reach = np.sqrt(np.maximum(0.0, 2.0 * self.ddq_dec * (self.position_upper - q)))
        return np.minimum(self.velocity, np.maximum(0.0, -self.dq_offset + reach)) - self.tolerance

    def lower(self, q: np.ndarray) -> np.ndarray:
        reach = np.sqrt(np.maximum(0.0, 2.0 * self.ddq_dec * (q - self.position_lower)))
        return np.maximum(-self.velocity, np.minimum(0.0, self.dq_offset - reach)) + self.tolerance


@dataclass(frozen=True)
class RateLimiterConstants:
    """The limits one libfranka build's `limitRate` holds a joint position command to, margins
    applied as its `rate_limiting.h` applies them: acceleration and jerk lowered by `kLimitEps`
    (1e-3), the velocity by kLimitEps + kTolNumberPacketsLost * kDeltaT * a_max (3 lost packets
    in 0.9.2, the Panda's last, none in FR3 builds), or position-dependent (`VelocityBound`)."""

    velocity: np.ndarray | VelocityBound
    acceleration: np.ndarray
    jerk: np.ndarray
    source: str

    def bounds(self, q_last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(upper, lower) velocity bound for the next step, given the last command."""
        if isinstance(self.velocity, VelocityBound):
            return self.velocity.upper(q_last), self.velocity.lower(q_last)
        return self.velocity, -self.velocity


@dataclass(frozen=True)
class InterfaceProfile:
    """One controller interface of a robot (see the module docstring and `RULES`).

    Attributes:
        name: its key in `[interfaces]`.
        rule: one of `RULES`.
        rate_hz: the rate the controller reads commands at (1000 Franka, 500 UR e-Series).
        position_lower, position_upper, velocity, acceleration, jerk: what it checks, per joint
            (`inf` where the controller checks nothing: UR publishes no acceleration limit).
        velocity_bound: position-dependent velocity limits checked as well, or None.
        torque_rate: N m/s, for `franka_torque`; None otherwise.
        ignore_speed: rad/s; a `servoj` target implying more on a joint is ignored (UR client
            library's `JOINT_IGNORE_SPEED`); None where there is no such rule.
        lookahead_time, gain: `servoj`'s parameters for an exported program (UR only).
        rate_limiter: libfranka's `limitRate` constants for this robot's build, or None.
        sources: where each number came from.
    """

    name: str
    rule: str
    rate_hz: float
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    description: str = ""
    velocity_bound: VelocityBound | None = None
    torque_rate: np.ndarray | None = None
    ignore_speed: float | None = None
    lookahead_time: float | None = None
    gain: float | None = None
    rate_limiter: RateLimiterConstants | None = None
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return int(self.position_lower.shape[0])

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def limits_over(self, robot: JointLimits) -> JointLimits:
        """The robot as commanded through this interface: the profile's limit where it checks a
        quantity, the robot's own where it does not (`inf`: the UR5e's controller checks no
        acceleration, the robot's chosen limit still applies); torque the robot's. What `plan`
        checks a reference against and what a planner's `limits = "interface"` plans against."""

        def pick(own: np.ndarray, theirs: np.ndarray) -> np.ndarray:
            return np.where(np.isfinite(theirs), theirs, own)

        names = ("position_lower", "position_upper", "velocity", "acceleration", "jerk")
        return replace(robot, **{k: pick(getattr(robot, k), getattr(self, k)) for k in names})


class ProfileError(ValueError):
    """A malformed `[interfaces.<name>]` table: `field` is the dotted key inside the sidecar."""

    def __init__(self, field_name: str, message: str) -> None:
        self.field = field_name
        self.message = message
        super().__init__(f"`{field_name}`: {message}")


def parse_interfaces(doc: object, dof: int) -> dict[str, InterfaceProfile]:
    """The sidecar's `[interfaces]` table: name -> `InterfaceProfile`, in the file's order (the
    first is a scenario's default). Raises `ProfileError` naming the field."""
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ProfileError("interfaces", f"must be a table of profiles, got {doc!r}")
    return {name: _profile(name, table, dof) for name, table in doc.items()}


def _profile(name: str, table: object, dof: int) -> InterfaceProfile:
    where = f"interfaces.{name}"
    if not isinstance(table, dict):
        raise ProfileError(where, f"must be a table, got {table!r}")

    def bad(key: str, message: str) -> ProfileError:
        return ProfileError(f"{where}.{key}", message)

    unknown = sorted(set(table) - _KEYS)
    if unknown:
        raise bad(unknown[0], f"unknown key; known: {', '.join(sorted(_KEYS))}")
    rule = table.get("rule")
    if rule not in RULES:
        raise bad("rule", f"must be one of {', '.join(RULES)}, got {rule!r}")
    rate = _positive(table.get("rate_hz"), bad, "rate_hz")
    limits = {}
    for key in _LIMIT_KEYS:
        if key not in table:
            raise bad(
                key, f"missing; a profile needs {', '.join(_LIMIT_KEYS)} (inf where the robot checks none)"
            )
        limits[key] = _vector(
            table[key], dof, bad, key, positive=key not in ("position_lower", "position_upper")
        )
    if np.any(limits["position_lower"] > limits["position_upper"]):
        raise bad("position_lower", "exceeds position_upper")
    sources = table.get("sources")
    if not isinstance(sources, dict) or not all(isinstance(v, str) and v.strip() for v in sources.values()):
        raise bad("sources", "must be a table of texts saying where each number came from")
    for key in ("limits", "rule"):
        if key not in sources:
            raise bad(f"sources.{key}", "missing: cite where the profile's limits and rule came from")
    torque_rate = None
    if rule == "franka_torque" or "torque_rate" in table:
        if "torque_rate" not in table:
            raise bad("torque_rate", "missing; the franka_torque rule checks the commanded torque's rate")
        torque_rate = _vector(table["torque_rate"], dof, bad, "torque_rate", positive=True)
    bound = _bound(table["velocity_bound"], dof, bad, "velocity_bound") if "velocity_bound" in table else None
    ignore = _positive(table["ignore_speed"], bad, "ignore_speed") if "ignore_speed" in table else None
    lookahead = gain = None
    if rule == "ur_servoj":
        lookahead = _positive(table.get("lookahead_time"), bad, "lookahead_time")
        gain = _positive(table.get("gain"), bad, "gain")
        if not 0.03 <= lookahead <= 0.2:
            raise bad("lookahead_time", f"servoj takes 0.03-0.2 s, got {lookahead:g}")
        if not 100.0 <= gain <= 2000.0:
            raise bad("gain", f"servoj takes 100-2000, got {gain:g}")
    limiter = _limiter(table["rate_limiter"], dof, 1.0 / rate, bad) if "rate_limiter" in table else None
    description = table.get("description", "")
    if not isinstance(description, str):
        raise bad("description", f"must be a text, got {description!r}")
    return InterfaceProfile(
        name, rule, rate, **limits, description=description, velocity_bound=bound, torque_rate=torque_rate,
        ignore_speed=ignore, lookahead_time=lookahead, gain=gain, rate_limiter=limiter,
        sources={str(k): str(v) for k, v in sources.items()},
    )  # fmt: skip


def _limiter(
    table: object, dof: int, dt: float, outer: Callable[[str, str], ProfileError]
) -> RateLimiterConstants:
    """`rate_limiter = { velocity, acceleration, jerk, margin, lost_packets, source }` (or
    `velocity_bound` instead of `velocity`), margins applied as libfranka applies them."""
    if not isinstance(table, dict):
        raise outer("rate_limiter", f"must be a table, got {table!r}")

    def bad(key: str, message: str) -> ProfileError:
        return outer(f"rate_limiter.{key}", message)

    unknown = sorted(set(table) - set(_LIMITER_KEYS))
    if unknown:
        raise bad(unknown[0], f"unknown key; known: {', '.join(_LIMITER_KEYS)}")
    for key in ("acceleration", "jerk", "margin", "lost_packets", "source"):
        if key not in table:
            raise bad(key, "missing")
    if ("velocity" in table) == ("velocity_bound" in table):
        raise bad("velocity", "give exactly one of `velocity` (constant) and `velocity_bound`")
    margin = _number(table["margin"], bad, "margin")
    lost = _number(table["lost_packets"], bad, "lost_packets")
    if margin < 0 or lost < 0:
        raise bad("margin" if margin < 0 else "lost_packets", "must be at least 0")
    acc = _vector(table["acceleration"], dof, bad, "acceleration", positive=True) - margin
    jerk = _vector(table["jerk"], dof, bad, "jerk", positive=True) - margin
    tolerance = margin + lost * dt * acc  # kJointVelocityLimitsTolerance / kMaxJointVelocity's margin
    if "velocity" in table:
        velocity: np.ndarray | VelocityBound = (
            _vector(table["velocity"], dof, bad, "velocity", positive=True) - tolerance
        )
    else:
        raw = _bound(table["velocity_bound"], dof, bad, "velocity_bound")
        velocity = VelocityBound(raw.velocity, raw.dq_offset, raw.ddq_dec, raw.position_upper,
                                 raw.position_lower, tolerance=tolerance)  # fmt: skip
    if not isinstance(table["source"], str) or not table["source"].strip():
        raise bad("source", "must cite the libfranka file and version the constants came from")
    return RateLimiterConstants(velocity, acc, jerk, table["source"])


def _bound(table: object, dof: int, outer: Callable[[str, str], ProfileError], key: str) -> VelocityBound:
    if not isinstance(table, dict) or set(table) != set(_BOUND_KEYS):
        raise outer(key, f"must be a table of exactly {', '.join(_BOUND_KEYS)}, got {table!r}")
    values = {
        k: _vector(table[k], dof, outer, f"{key}.{k}", positive=k in ("velocity", "ddq_dec"))
        for k in _BOUND_KEYS
    }
    return VelocityBound(**values)


def _number(value: object, bad: Callable[[str, str], ProfileError], key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise bad(key, f"must be a finite number, got {value!r}")
    return float(value)


def _positive(value: object, bad: Callable[[str, str], ProfileError], key: str) -> float:
    if value is None:
        raise bad(key, "missing")
    number = _number(value, bad, key)
    if number <= 0:
        raise bad(key, f"must be positive, got {number:g}")
    return number


def _vector(
    value: object, dof: int, bad: Callable[[str, str], ProfileError], key: str, positive: bool = False
) -> np.ndarray:
    """A number (every joint) or `dof` numbers; `inf` allowed (the robot checks nothing there)."""
    items = value if isinstance(value, list) else [value] * dof
    if len(items) != dof or any(isinstance(v, bool) or not isinstance(v, int | float) for v in items):
        raise bad(key, f"must be a number or {dof} numbers (one per joint), got {value!r}")
    arr = np.array(items, dtype=float)
    if np.isnan(arr).any() or (positive and np.any(arr <= 0)):
        raise bad(key, f"must be {'positive ' if positive else ''}numbers, got {value!r}")
    return arr
