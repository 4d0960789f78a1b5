"""The robot's own acceptance check of a command, cycle by cycle, and the robot's limits on a
reference before it is exported.

Franka (frankaemika/docs `control_parameters.rst`, "Joint trajectory requirements"; error names
from libfranka `include/franka/errors.h`): the command q_c is differenced backwards at the
interface's period, v_k = (q_k - q_{k-1}) / dt, a_k = (v_k - v_{k-1}) / dt,
j_k = (a_k - a_{k-1}) / dt, and each must stay strictly inside its limit; the motion starts
at rest at the measured pose and ends at rest. Both ends are modelled as the robot meets them:
before the first command the robot holds q_c(0) at rest, after the last it holds q_c(T), so a
command that starts or ends moving shows as the velocity, acceleration or jerk step it is.
Universal Robots `servoj`: a target implying more than `ignore_speed` on a joint is ignored
(UR client library, `resources/external_control.urscript`, `JOINT_IGNORE_SPEED`), and a
setpoint beyond the joint limits stops the arm (protective stop C204A3, "Invalid setpoints").
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from trajsim.interface.command import command_stream
from trajsim.interface.profile import InterfaceProfile

ACCEPTED = "accepted"

ERRORS: dict[str, dict[str, str]] = {
    "franka_joint_position": {
        "start": "joint_position_motion_generator_start_pose_invalid",
        "position": "joint_motion_generator_position_limits_violation",
        "velocity": "joint_motion_generator_velocity_limits_violation",
        "acceleration": "joint_motion_generator_velocity_discontinuity",
        "jerk": "joint_motion_generator_acceleration_discontinuity",
    },
    "franka_torque": {"torque_rate": "controller_torque_discontinuity"},
    "ur_servoj": {
        "ignore": "servoj_target_ignored",
        "position": "C204A3_invalid_setpoints",
        "velocity": "C204A3_invalid_setpoints",
        "acceleration": "C204A3_invalid_setpoints",
        "jerk": "C204A3_invalid_setpoints",
    },
}
"""The name the robot gives each violated check, by rule (`ur_servoj`'s acceleration and jerk
are `inf` in the shipped profile: UR publishes none)."""

START_POSE_TOL_RAD = 1e-6
"""How far q_c(0) may be from the pose the robot stands at: libfranka's documentation asks
q = q_c at t = 0 without a number; a planner starting at home meets it to rounding."""
ROUNDING = 1e-9
"""A value counts as over its limit when it exceeds it by more than this share: the robot's
inequalities are strict, but a planner that meets a limit exactly (double-S) differences to it
only up to the rounding of three differences at 1 ms (relative 1e-10 on a 1 rad move)."""


@dataclass(frozen=True)
class Verdict:
    """The robot's answer to one command: `accepted`, or its error for the first violation.

    Attributes:
        result: `ACCEPTED` or the error name (`ERRORS`).
        joint: the joint's name at the first violation, else None.
        time_s: the control cycle's time (s from the command's start; past the reference's
            duration when the end breaks it), else None.
        quantity: what broke ("velocity", "jerk", "torque_rate", ...), else None.
        value, limit: the offending value and its limit, in the quantity's unit.
        samples: control cycles checked.
        note: what else the verdict needs said (a rate limiter's command that never came to
            rest, so the motion was ended moving), else None.
        breaches: control cycles with any value over a limit (0 when accepted).
        worst: the largest excess over them, relative to its limit (the first is where the
            robot stops; the worst is how far off the command is), else None.
    """

    result: str
    joint: str | None = None
    time_s: float | None = None
    quantity: str | None = None
    value: float | None = None
    limit: float | None = None
    samples: int = 0
    note: str | None = None
    breaches: int = 0
    worst: LimitBreach | None = None

    @property
    def accepted(self) -> bool:
        return self.result == ACCEPTED

    def to_dict(self) -> dict:
        return {
            "result": self.result, "joint": self.joint, "time_s": self.time_s, "quantity": self.quantity,
            "value": self.value, "limit": self.limit, "samples": self.samples, "note": self.note,
        }  # fmt: skip

    def describe(self) -> str:
        """One line: `accepted`, or the error, joint, value against limit and time, and when
        more than one cycle is over a limit how many and the worst."""
        if self.accepted:
            return ACCEPTED
        text = (f"{self.result} ({self.joint} {self.quantity} {self.value:.6g} against {self.limit:.6g} "
                f"at t = {self.time_s:.4f} s)")  # fmt: skip
        if self.breaches > 1 and self.worst is not None:
            w = self.worst
            text += (f"; {self.breaches} cycles over a limit, the worst {w.joint} {w.quantity} {w.value:.6g} "
                     f"against {w.limit:.6g} ({w.percent}) at t = {w.time_s:.4f} s")  # fmt: skip
        return text if self.note is None else f"{text}: {self.note}"


def cycle_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """Control cycles k / rate from 0 until the reference's end is reached (the last at or just
    past it: a robot's stream has no shorter last step), clipped to the duration."""
    n = int(np.ceil(duration_s * rate_hz - 1e-9)) + 1
    return np.minimum(np.arange(n) / rate_hz, duration_s)


_UNITS = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3",
          "torque_rate": "N m/s", "torque": "N m"}  # fmt: skip


def unit(quantity: str) -> str:
    return _UNITS.get(quantity, "")


def check_command(
    q: np.ndarray,
    profile: InterfaceProfile,
    joint_names: tuple[str, ...],
    *,
    start: np.ndarray | None = None,
    rate_limiter: bool = False,
    lowpass_hz: float | None = None,
) -> Verdict:
    """The robot's verdict on the position stream `q` (N, dof), one row per control cycle from
    t = 0 (the reference sampled at `profile.rate_hz`), sent through libfranka's filter and
    rate limiter when asked (`command_path`). `start` is the pose the robot stands at
    (default q[0])."""
    q = np.asarray(q, dtype=float)
    if profile.rule == "franka_torque":
        raise ValueError("the franka_torque rule checks torques: use `check_torque`")
    errors = ERRORS[profile.rule]
    dt = profile.dt
    start = q[0] if start is None else np.asarray(start, dtype=float)
    if "start" in errors:
        off = np.abs(q[0] - start)
        if np.any(off > START_POSE_TOL_RAD):
            j = int(np.argmax(off))
            return Verdict(
                errors["start"], joint_names[j], 0.0, "position", float(q[0, j]), float(start[j]), 1
            )
    limiter = profile.rate_limiter if rate_limiter else None
    if rate_limiter and limiter is None:
        raise ValueError(f"interface {profile.name!r} has no rate limiter")
    sent, settled = command_stream(q, dt, limiter=limiter, cutoff_hz=lowpass_hz)
    if profile.rule == "ur_servoj":
        return _check_servoj(sent, profile, joint_names, start)
    # At rest before (3 cycles at q_c(0)) and after (3 at the last command): the ends' rule.
    padded = np.vstack([np.repeat(start[None], 3, axis=0), sent, np.repeat(sent[-1:], 3, axis=0)])
    times = (np.arange(padded.shape[0]) - 3) * dt
    v = np.diff(padded, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    jerk = np.diff(a, axis=0) / dt
    checks = [
        ("position", sent, times[3 : 3 + sent.shape[0]], profile.position_lower, profile.position_upper),
        ("velocity", v, times[1:], -profile.velocity, profile.velocity),
        ("acceleration", a, times[2:], -profile.acceleration, profile.acceleration),
        ("jerk", jerk, times[3:], -profile.jerk, profile.jerk),
    ]
    if profile.velocity_bound is not None:  # bounded at the pose each step starts from
        bound = profile.velocity_bound
        checks.insert(2, ("velocity", v, times[1:], bound.lower(padded[:-1]), bound.upper(padded[:-1])))
    verdict = _first(checks, errors, joint_names, sent.shape[0])
    if not settled and not verdict.accepted and verdict.time_s >= (sent.shape[0] - 1) * dt:
        held = (sent.shape[0] - q.shape[0]) * dt
        note = (f"the command through the rate limiter / filter had not come to rest {held:g} s after the "
                "reference ended, so the motion was ended moving")  # fmt: skip
        verdict = replace(verdict, note=note)
    return verdict


def _check_servoj(sent: np.ndarray, profile: InterfaceProfile, joint_names: tuple[str, ...],
                  start: np.ndarray) -> Verdict:  # fmt: skip
    """UR `servoj`: each target's implied speed against the ignore rule and the joint limits."""
    dt = profile.dt
    prev = np.vstack([start[None], sent[:-1]])
    v = (sent - prev) / dt
    times = np.arange(sent.shape[0]) * dt
    errors = ERRORS["ur_servoj"]
    checks = []
    if profile.ignore_speed is not None:
        speed = np.full(profile.dof, profile.ignore_speed)
        checks.append(("ignore", v, times, -speed, speed))
    checks += [
        ("position", sent, times, profile.position_lower, profile.position_upper),
        ("velocity", v, times, -profile.velocity, profile.velocity),
    ]
    if np.any(np.isfinite(profile.acceleration)) or np.any(np.isfinite(profile.jerk)):
        a = np.diff(np.vstack([np.zeros((1, profile.dof)), v]), axis=0) / dt
        checks.append(("acceleration", a, times, -profile.acceleration, profile.acceleration))
        jerk = np.diff(np.vstack([np.zeros((1, profile.dof)), a]), axis=0) / dt
        checks.append(("jerk", jerk, times, -profile.jerk, profile.jerk))
    return _first(checks, errors, joint_names, sent.shape[0])


def check_torque(tau: np.ndarray, profile: InterfaceProfile, joint_names: tuple[str, ...]) -> Verdict:
    """Franka's torque interface: (tau_k - tau_{k-1}) / dt within the torque-rate limit, for the
    torque stream `tau` (N, dof) at the interface's rate; the controller starts from zero
    commanded torque (the documentation's initial condition tau_d = 0 applies to the torque the
    user adds to gravity compensation, which the caller's `tau` is)."""
    if profile.torque_rate is None:
        raise ValueError(f"interface {profile.name!r} has no torque_rate")
    tau = np.asarray(tau, dtype=float)
    rate = np.diff(np.vstack([np.zeros((1, tau.shape[1])), tau]), axis=0) / profile.dt
    times = np.arange(tau.shape[0]) * profile.dt
    checks = [("torque_rate", rate, times, -profile.torque_rate, profile.torque_rate)]
    return _first(checks, ERRORS["franka_torque"], joint_names, tau.shape[0])


def _first(checks, errors: dict[str, str], joint_names: tuple[str, ...], samples: int) -> Verdict:
    """The earliest violation over `checks` (quantity, values (T, dof), times (T,), lower, upper);
    at one time the first check listed wins (position before velocity before ...). With it, the
    cycles over any limit and the worst excess relative to its limit (`worst_breach`)."""
    best: tuple[float, int, Verdict] | None = None
    worst: tuple[float, LimitBreach] | None = None
    over_times = []
    for order, (quantity, values, times, lower, upper) in enumerate(checks):
        lower = np.broadcast_to(lower, values.shape)
        upper = np.broadcast_to(upper, values.shape)
        finite_lower = np.abs(np.where(np.isfinite(lower), lower, 0.0))
        finite_upper = np.abs(np.where(np.isfinite(upper), upper, 0.0))
        bound = np.maximum(finite_upper, finite_lower)
        slack = ROUNDING * bound + 1e-12
        over = (values > upper + slack) | (values < lower - slack)
        rows = np.flatnonzero(over.any(axis=1))
        if rows.size == 0:
            continue
        over_times.append(np.asarray(times)[rows])
        name = "velocity" if quantity == "ignore" else quantity
        row = int(rows[0])
        joint = int(np.flatnonzero(over[row])[0])
        value = float(values[row, joint])
        limit = float(upper[row, joint] if value > upper[row, joint] else lower[row, joint])
        verdict = Verdict(errors[quantity], joint_names[joint], float(times[row]), name, value, limit,
                          samples)  # fmt: skip
        key = (float(times[row]), order)
        if best is None or key < best[:2]:
            best = (*key, verdict)
        # The worst: the excess over the bound broken, over the bound's size (the metrics' worst_ratio).
        excess = np.where(over, np.maximum(values - upper, lower - values), 0.0)
        ratio = excess / np.where(bound > 0.0, bound, 1.0)
        r, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if worst is None or ratio[r, j] > worst[0]:
            v = float(values[r, j])
            lim = float(upper[r, j] if v > upper[r, j] else lower[r, j])
            worst = (float(ratio[r, j]), LimitBreach(name, joint_names[j], float(times[r]), v, lim,
                                                     float(ratio[r, j])))  # fmt: skip
    if best is None:
        return Verdict(ACCEPTED, samples=samples)
    breaches = int(np.unique(np.concatenate(over_times)).size)
    return replace(best[2], breaches=breaches, worst=worst[1])


@dataclass(frozen=True)
class LimitBreach:
    """A sample beyond a limit: the worst of a reference's (`check_reference_limits`) or of a
    command's (`Verdict.worst`).

    Attributes:
        ratio: its excess over the limit's size (the metrics' `worst_ratio`: 0.441 is 44.1 %).
        samples: samples with any value beyond a limit, this the worst of them.
        first_time_s: when the first of them is (s).
    """

    quantity: str
    joint: str
    time_s: float
    value: float
    limit: float
    ratio: float = 0.0
    samples: int = 1
    first_time_s: float | None = None

    @property
    def percent(self) -> str:
        return f"+{100 * self.ratio:.3g}%"

    def describe(self) -> str:
        u = unit(self.quantity)
        excess = abs(self.value - self.limit)
        over = f"{self.value:.6g} {u} beyond the limit {self.limit:.6g} {u} (by {excess:.3g}, {self.percent})"
        text = f"{self.joint} {self.quantity} {over} at t = {self.time_s:.4f} s"
        if self.samples > 1:
            first = "" if self.first_time_s is None else f", the first at t = {self.first_time_s:.4f} s"
            text += f", the worst of {self.samples} samples beyond a limit{first}"
        return text


def check_reference_limits(
    t: np.ndarray,
    derivatives: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    magnitudes: dict[str, np.ndarray],
    joint_names: tuple[str, ...],
) -> LimitBreach | None:
    """The worst sample (the largest excess relative to its limit) at which the reference (q,
    qd, qdd, qddd at times `t`) leaves the position range or exceeds a velocity, acceleration or
    jerk magnitude, with `ROUNDING`'s slack, and how many samples do, and the first; None when
    it stays within them all. The worst, not the first: a reference that grazes a limit early
    and breaks it by 40 % later is refused for the 40 %, as the metrics' `worst_ratio` says."""
    q, qd, qdd, qddd = derivatives
    checks = [("position", q, t, lower, upper)]
    for quantity, values in (("velocity", qd), ("acceleration", qdd), ("jerk", qddd)):
        checks.append((quantity, values, t, -magnitudes[quantity], magnitudes[quantity]))
    verdict = _first(checks, {k: k for k in magnitudes | {"position": 0}}, joint_names, len(t))
    if verdict.accepted:
        return None
    return replace(verdict.worst, samples=verdict.breaches, first_time_s=verdict.time_s)
