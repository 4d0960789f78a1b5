"""Regression gates: compare bench results against a baseline `results.json`, metric by metric."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from trajsim.limits import KINDS
from trajsim.metrics.catalog import (
    METRICS,
    VIOLATION_FIELDS_SPEC,
    VIOLATIONS,
    comparable,
    resolution,
    violation_names,
)

DEFAULT_TOLERANCE = 0.1
"""Relative slack allowed before a metric counts as a regression."""

ABSOLUTE_SLACK = 1e-12
"""Below this, differences are rounding, not regressions (e.g. 0 -> 1e-15 rad)."""

TIMING_KEYS = tuple(m.key for m in METRICS if m.timing)
"""Depend on the machine, not on the code's results: never gated (`catalog.Metric.timing`)."""

GATED_VIOLATION_FIELDS = tuple(f.name for f in VIOLATION_FIELDS_SPEC if f.gated)
"""What is compared of each limit violation (`catalog.ViolationField.gated`: time over and the
ratio follow from samples and the excess)."""


def gated_names() -> list[str]:
    """Every metric name a gate compares (and a `--tolerance METRIC=` may name): the catalogue's
    metrics with a direction that are not timings, and the gated violation fields."""
    return [m.key for m in METRICS if m.gated] + list(violation_names(gated_only=True))


def parse_tolerances(specs: Sequence[str]) -> dict[str, float]:
    """`["0.05", "tracking_rms_rad=0.2"]` -> {"*": 0.05, "tracking_rms_rad": 0.2}.

    Raises:
        ValueError: a value that is not a number >= 0, or a metric no gate compares (a typo
            would otherwise leave its metric at the default tolerance without a word).
    """
    out = {"*": DEFAULT_TOLERANCE}
    known = gated_names()
    for spec in specs:
        key, _, value = spec.rpartition("=")
        try:
            tol = float(value)
        except ValueError:
            raise ValueError(f"must be VALUE or METRIC=VALUE, got {spec!r}") from None
        if not tol >= 0:
            raise ValueError(f"must be a number >= 0, got {spec!r}")
        if key and key not in known:
            shown = ", ".join(k for k in known if not k.startswith("violations."))
            raise ValueError(
                f"{key!r} is not a gated metric; known: {shown}, violations.<reference|simulation>."
                f"<{'|'.join(KINDS)}>.<{'|'.join(GATED_VIOLATION_FIELDS)}>"
            )
        out[key or "*"] = tol
    return out


def baseline_coverage(baseline: Mapping[str, Any], current: Mapping[str, Any]) -> tuple[list[str], list[str]]:
    """(scenarios compared, scenarios of this run the baseline lacks), by scenario name."""
    base, now = _by_name(baseline), _by_name({"scenarios": current})
    return sorted(set(base) & set(now)), sorted(set(now) - set(base))


NEVER_IS_INFINITE = tuple(m.key for m in METRICS if m.null.worst)
"""Metrics whose None, in a measured run, means "never within the log" (`catalog.NEVER`): gated
as +inf, so a run that stops settling is a regression, not a metric that went missing."""


def metric_values(metrics: Mapping[str, Any], gated_only: bool = True) -> Iterator[tuple[str, float, bool]]:
    """(dotted name, value, lower_is_better) of every metric present with a comparable value
    (`catalog.comparable`: a "never" None is +inf); with `gated_only` False also the timings
    and the metrics without a direction (`lower_is_better` then False), and every violation field."""
    for m in METRICS:
        value = comparable(m.key, metrics.get(m.key)) if m.key in metrics else None
        if value is not None and (m.gated or not gated_only):
            yield m.key, value, m.better == "lower"
    fields = GATED_VIOLATION_FIELDS if gated_only else None
    for which, kinds in (metrics.get(VIOLATIONS) or {}).items():
        for kind, entry in (kinds or {}).items():
            for field, value in (entry or {}).items():
                if (fields is None or field in fields) and isinstance(value, int | float):
                    yield f"{VIOLATIONS}.{which}.{kind}.{field}", float(value), True


def gated_metrics(metrics: Mapping[str, Any]) -> Iterator[tuple[str, float, bool]]:
    """(dotted name, value, lower_is_better) for every gated metric present."""
    return metric_values(metrics, gated_only=True)


def bound(was: float, lower: bool, tolerance: float, key: str = "") -> float:
    """The worst value that still passes against baseline `was`: `tolerance` relative slack plus
    `ABSOLUTE_SLACK` or metric `key`'s resolution (`catalog.Metric.resolution`), whichever is
    larger, on the metric's worse side. The one rule of `bench --baseline` and `compare`."""
    slack = tolerance * abs(was) + max(ABSOLUTE_SLACK, resolution(key))
    return was + slack if lower else was - slack


def regressed(was: float, value: float, lower: bool, tolerance: float, key: str = "") -> bool:
    """Whether `value` is worse than baseline `was` beyond `bound`."""
    limit = bound(was, lower, tolerance, key)
    return value > limit if lower else value < limit


def tolerance_of(key: str, tolerances: Mapping[str, float]) -> float:
    """The relative tolerance for `key`: its own, else the `"*"` one, else `DEFAULT_TOLERANCE`."""
    return tolerances.get(key, tolerances.get("*", DEFAULT_TOLERANCE))


def acceptance_failures(
    where: str, old: Mapping[str, Any] | None, new: Mapping[str, Any] | None
) -> list[str]:
    """A planner the robot accepted in the baseline and rejects now (a verdict, not a number:
    no tolerance applies); a change among errors, or a rejection becoming accepted, is no regression."""
    if not old or old.get("result") != "accepted" or not new or new.get("result") == "accepted":
        return []
    at = (
        f" ({new.get('joint')} {new.get('quantity')} at t = {new.get('time_s')} s)"
        if new.get("joint")
        else ""
    )
    return [f"{where}.acceptance = {new.get('result')}{at} regressed: baseline accepted"]


def _by_name(document: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """Scenario entries by scenario name, from a bench results.json or a single `run --json`."""
    entries = document["scenarios"].values() if "scenarios" in document else [document]
    return {e["scenario"]: e for e in entries if isinstance(e, Mapping) and "planners" in e}


def baseline_failures(
    baseline: Mapping[str, Any], current: Mapping[str, Any], tolerances: Mapping[str, float]
) -> list[str]:
    """One message per regression: scenario, planner, metric, value and the bound it broke."""
    base = _by_name(baseline)
    now = _by_name({"scenarios": current})
    failures = []
    for name in sorted(set(base) & set(now)):
        for label, old in base[name]["planners"].items():
            new = now[name]["planners"].get(label)
            where = f"{name}: {label}"
            if new is None:
                failures.append(f"{where}: missing (in the baseline)")
                continue
            if old.get("status") == "ok" and new.get("status") != "ok":
                failures.append(f"{where}: status {new.get('status')} (baseline ok)")
                continue
            failures += acceptance_failures(where, old.get("acceptance"), new.get("acceptance"))
            fresh = {k: (v, lower) for k, v, lower in gated_metrics(new.get("metrics") or {})}
            for key, was, lower in gated_metrics(old.get("metrics") or {}):
                if key not in fresh:
                    continue
                value, tol = fresh[key][0], tolerance_of(key, tolerances)
                if regressed(was, value, lower, tol, key):
                    failures.append(f"{where}.{key} = {value:.6g} regressed: baseline {was:.6g}, "
                                    f"bound {bound(was, lower, tol, key):.6g}")  # fmt: skip
    return failures
