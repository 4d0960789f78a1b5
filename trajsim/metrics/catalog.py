"""The one list of metrics: key, unit, direction, table column, help and what a null means.

Everything that names a metric reads it from `METRICS` (and `VIOLATION_FIELDS` for the nested
limit violations): the keys `compute_metrics` returns and `results.Metrics` holds, in the
JSON's order; the comparison table's columns, their legend and the order the terminal leaves
them out in (`trajsim.report`); the direction and the null rule of the baseline gate and of
`trajsim compare` (`trajsim.bench.gates`); the names `[expect]` and `--tolerance` accept.
Each metric's full definition is docs/design.md, "Metrics" (tests/test_one_place.py holds
the docs' tables and README's list to this one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from trajsim.limits import KINDS

Better = Literal["lower", "higher"] | None
"""Which way a metric improves; None: neither (a frequency), so no gate and no bold best."""


@dataclass(frozen=True)
class Null:
    """What a null (None) value of a measured run means, said the same way everywhere.

    Attributes:
        cell: the table's text for it.
        says: the words of an `[expect]` failure or a comparison.
        worst: whether it is worse than any number (a settling that never happened): a gate
            and an expectation read it as the worst end of the scale (+inf for lower-is-better)
            rather than as "not measured", so a run that stops settling is a regression.
    """

    cell: str
    says: str
    worst: bool


NOT_MEASURED = Null("", "not measured (no value in this run)", worst=False)
"""Undefined for this run (a joint task's end-effector error, LDLJ of no motion, ...)."""
NEVER = Null("never", "did not happen within the log", worst=True)
"""Did not happen before the log ended (settling): longer than the settle window."""
NO_RINGING = Null("", "no oscillation above the noise", worst=False)
"""No oscillation to give a frequency of (a blank cell: `ringing_rad` beside it reads 0, or is
blank too when the window was too short to look)."""


@dataclass(frozen=True)
class Metric:
    """One scalar of the JSON's `metrics` object.

    Attributes:
        key: the JSON key (and the `results.Metrics` attribute, the sweep database's column).
        unit: "1" for dimensionless; `^` for powers ("rad/s^3"), see `unit_text`.
        better: "lower", "higher" or None (no direction).
        header: the table column's header; None: no column of its own.
        help: a short definition, for the table's legend and `trajsim compare`.
        fmt: the table's number format.
        null: what None reads as and means (`NOT_MEASURED`, `NEVER`, `NO_RINGING`).
        timing: a measure of the machine, not of the run: never gated.
        drop: the terminal table leaves the highest first out when it would not fit (0 stays).
        terminal: False: in the Markdown table only.
        cartesian_only: measured against a pose reference: joint tasks have none.
        resolution: the smallest change the metric resolves, in its unit: below it the baseline
            gate sees no regression (0 for most, whose zero is exact; see `ringing_rad`).
    """

    key: str
    unit: str
    better: Better
    header: str | None
    help: str
    fmt: str = ".3g"
    null: Null = NOT_MEASURED
    timing: bool = False
    drop: int = 0
    terminal: bool = True
    cartesian_only: bool = False
    resolution: float = 0.0

    @property
    def gated(self) -> bool:
        """Compared by the baseline gate: a direction, and not a timing."""
        return self.better is not None and not self.timing


METRICS: tuple[Metric, ...] = (
    Metric("duration_s", "s", "lower", "duration s", "the reference's nominal duration", ".3f", drop=2),
    Metric("planning_time_ms", "ms", "lower", "plan ms", "wall time of planning (and IK)", ".2f",
           timing=True, drop=5),
    Metric("tracking_rms_rad", "rad", "lower", "rms rad", "RMS of the joint tracking error norm", ".2e"),
    Metric("tracking_max_rad", "rad", "lower", "max rad", "max of the joint tracking error norm", ".2e",
           drop=3),
    Metric("ee_position_rms_m", "m", "lower", "ee rms m", "RMS end-effector position error", ".2e",
           cartesian_only=True),
    Metric("ee_orientation_rms_rad", "rad", "lower", "ee rot rad", "RMS end-effector rotation error",
           ".2e", drop=1, cartesian_only=True),
    Metric("peak_jerk_ref_rad_s3", "rad/s^3", "lower", "jerk ref",
           "peak |jerk| of the reference, steps counted"),
    Metric("peak_jerk_sim_rad_s3", "rad/s^3", "lower", "jerk sim", "peak |jerk| of the simulated motion",
           drop=4),
    Metric("isj_ref", "rad^2/s^5", "lower", "isj ref", "integrated squared jerk of the reference", drop=7),
    Metric("ldlj_ref", "1", "higher", "ldlj ref", "log dimensionless jerk (closer to 0 is smoother)", ".3f"),
    Metric("sim_steps_per_s", "1/s", "higher", "steps/s", "simulated steps per wall-clock second",
           timing=True, drop=6),
    Metric("torque_saturated_s", "s", "lower", None,
           "time the applied torque sat at its limit (in sim over)"),
    Metric("residual_vibration_rad", "rad", "lower", "resid rad",
           "peak-to-peak tracking error after the reference ends", ".2e"),
    Metric("settling_time_s", "s", "lower", "settle s",
           "time until every joint stays within the settle tolerance of the goal", ".3f", null=NEVER),
    Metric("settling_time_final_s", "s", "lower", "settle final s",
           "time until every joint stays within the settle tolerance of its final value", ".3f",
           null=NEVER, drop=8),
    Metric("overshoot_rad", "rad", "lower", "overshoot rad", "how far past the goal it goes", ".2e",
           terminal=False),
    # A fit reads a damped sinusoid in a window: at a tenth of a microradian (an exactly known rigid
    # arm under computed torque) whether it calls it ringing or slow recovery turns on the fit's last
    # steps, so 0 -> 1.6e-7 rad is no regression. A microradian is 0.5 um at 0.5 m.
    Metric("ringing_rad", "rad", "lower", "ring rad",
           "amplitude of the oscillation after the reference ends", ".2e", drop=10, resolution=1e-6),
    Metric("ringing_hz", "Hz", None, "ring Hz", "frequency of that oscillation", ".3g",
           null=NO_RINGING, drop=9),
    Metric("peak_torque_nm", "N m", "lower", "peak τ N m", "peak |applied torque|", terminal=False),
    Metric("peak_torque_rate_nm_s", "N m/s", "lower", "peak τ rate N m/s", "peak |torque rate|",
           terminal=False),
    Metric("energy_j", "J", "lower", "energy J", "mechanical energy the motors deliver", terminal=False),
    Metric("deflection_max_rad", "rad", "lower", "deflection rad", "largest elastic deflection", ".2e",
           terminal=False),
    Metric("sparc_ee_ref", "1", "higher", "sparc ee ref", "SPARC of the reference's end-effector speed",
           ".3f", terminal=False),
    Metric("sparc_ee_sim", "1", "higher", "sparc ee sim", "SPARC of the simulated end-effector speed",
           ".3f", terminal=False),
)  # fmt: skip
"""Every scalar metric, in the JSON's order (`VIOLATIONS` sits after `VIOLATIONS_AFTER`)."""

BY_KEY: dict[str, Metric] = {m.key: m for m in METRICS}

VIOLATIONS = "violations"
"""The JSON key of the nested limit violations: `violations.<which>.<kind>.<field>`."""
VIOLATIONS_AFTER = "sim_steps_per_s"
"""The scalar the `violations` object follows in the JSON (and the table's "ref over"/"sim over")."""
VIOLATION_SIDES = ("reference", "simulation")


@dataclass(frozen=True)
class ViolationField:
    """One number of a `Violation`: name, unit ("*": the quantity's own), whether gated."""

    name: str
    unit: str
    gated: bool
    help: str


VIOLATION_FIELDS_SPEC: tuple[ViolationField, ...] = (
    ViolationField("samples", "count", True, "samples with some joint over the limit"),
    ViolationField("time_s", "s", False, "time over the limit (follows from samples: not gated)"),
    ViolationField("worst_excess", "*", True, "the largest excess, in the quantity's unit"),
    ViolationField("worst_ratio", "1", False, "that excess over the limit (follows from it: not gated)"),
)
VIOLATION_FIELDS: tuple[str, ...] = tuple(f.name for f in VIOLATION_FIELDS_SPEC)

VIOLATION_UNITS: dict[str, str] = {
    "position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3", "torque": "N m",
}  # fmt: skip
"""Unit of `worst_excess` per limited quantity (revolute joints)."""

METRIC_KEYS: tuple[str, ...] = tuple(m.key for m in METRICS)
"""The scalar keys, in the JSON's order."""


def json_keys() -> tuple[str, ...]:
    """Every key of the JSON's `metrics` object in order: the scalars with `violations` in its place."""
    at = METRIC_KEYS.index(VIOLATIONS_AFTER) + 1
    return (*METRIC_KEYS[:at], VIOLATIONS, *METRIC_KEYS[at:])


def violation_names(gated_only: bool = False) -> tuple[str, ...]:
    """Every dotted violation metric, ``violations.<side>.<kind>.<field>``."""
    fields = [f.name for f in VIOLATION_FIELDS_SPEC if f.gated or not gated_only]
    return tuple(
        f"{VIOLATIONS}.{side}.{kind}.{name}" for side in VIOLATION_SIDES for kind in KINDS for name in fields
    )


def lookup(name: str) -> Metric | ViolationField | None:
    """The spec of a metric name (a scalar key or a dotted violation), or None for no metric."""
    if name in BY_KEY:
        return BY_KEY[name]
    parts = name.split(".")
    if len(parts) == 4 and parts[0] == VIOLATIONS and parts[1] in VIOLATION_SIDES and parts[2] in KINDS:
        return next((f for f in VIOLATION_FIELDS_SPEC if f.name == parts[3]), None)
    return None


def better(name: str) -> Better:
    """The direction of a metric name (violations are all lower-is-better).

    Raises:
        ValueError: `name` is no metric of the JSON.
    """
    spec = lookup(name)
    if spec is None:
        raise ValueError(f"`key` must be a metric of the JSON (docs/design.md, Metrics), got {name!r}")
    return "lower" if isinstance(spec, ViolationField) else spec.better


def resolution(name: str) -> float:
    """`Metric.resolution` of a metric name (0 for a violation or an unknown name)."""
    spec = lookup(name)
    return spec.resolution if isinstance(spec, Metric) else 0.0


def null_of(name: str) -> Null:
    """What a None of metric `name` means (`NOT_MEASURED` for a violation or an unknown name)."""
    spec = lookup(name)
    return spec.null if isinstance(spec, Metric) else NOT_MEASURED


def comparable(name: str, value: object) -> float | None:
    """`value` as a number to compare, the null rule applied: a `Null.worst` None is the worst end
    of the metric's scale (+inf lower-is-better, -inf higher), any other None or non-number None."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        if value is None and null_of(name).worst:
            return -math.inf if better(name) == "higher" else math.inf
        return None
    return float(value)


_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def unit_text(unit: str) -> str:
    """A unit as the docs write it: "rad/s^3" -> "rad/s³", "rad^2/s^5" -> "rad²/s⁵"."""
    parts = unit.split("^")
    return parts[0] + "".join(p[0].translate(_SUPERSCRIPTS) + p[1:] for p in parts[1:] if p)
