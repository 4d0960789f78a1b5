"""A sweep's statistics from its database: per planner and metric, median, p95, worst and its trial."""

from __future__ import annotations

import csv
import json
import re
import shutil
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from trajsim.errors import one_line
from trajsim.metrics.compute import METRIC_KEYS, lower_is_better
from trajsim.results import Status
from trajsim.sweep.db import METRIC_COLUMNS, METRIC_NAMES, SweepDB

TIMING_COLUMNS = ("planning_time_ms", "sim_steps_per_s")
"""Depend on the machine, not on the trial: left out of `stats_json`."""
HIGHER_IS_BETTER = tuple(k for k in METRIC_KEYS if not lower_is_better(k))
"""Columns whose worst trial is the smallest value (`metrics.lower_is_better`)."""


def statistics(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Per planner: counts by status and, per metric, mean, median, p95, worst and its trial."""
    by_planner: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_planner.setdefault(r["planner"], []).append(r)
    out: dict[str, Any] = {}
    for planner, rs in sorted(by_planner.items()):
        entry: dict[str, Any] = {"trials": len(rs)}
        for status in Status:
            entry[status.value] = sum(r["status"] == status for r in rs)
        metrics = {}
        for key in METRIC_COLUMNS:
            pairs = [(r[key], r["trial"], r["seed"]) for r in rs if r[key] is not None]
            if not pairs:
                continue
            values = np.array([p[0] for p in pairs], dtype=float)
            worst = int(np.argmax(values) if key not in HIGHER_IS_BETTER else np.argmin(values))
            metrics[key] = {
                "mean": float(values.mean()),
                "median": float(np.median(values)),
                "p95": float(np.percentile(values, 95)),
                "worst": float(values[worst]),
                "worst_trial": pairs[worst][1],
                "worst_seed": pairs[worst][2],
            }
        entry["metrics"] = metrics
        out[planner] = entry
    return out


SUMMARY_METRICS = (
    "tracking_rms_rad", "peak_jerk_ref_rad_s3", "viol_reference_velocity_samples",
    "viol_reference_torque_samples", "torque_saturated_s",
)  # fmt: skip
"""What the summary shows (database columns; printed by their dotted names, `METRIC_NAMES`):
tracking, the reference's samples beyond the velocity limits (what random long moves in a
fixed time break first) and what it asks of the motors beyond theirs, and how long the arm
then saturates (every metric is in stats.json and results.db)."""
_NUMBER = 10
"""Width of one number column ("-1.23e+04" and a space)."""


def _cell(text: str, width: int) -> str:
    """`text` on one line (control characters escaped), cut to `width` with an ellipsis."""
    text = one_line(text)
    return text if len(text) <= width else text[: max(width - 1, 0)] + "\u2026"


def expected_metrics(scenario_text: str) -> tuple[str, ...]:
    """The metrics a scenario asks about, as database columns, in order: those its `[expect]`
    names ("septic.ringing_rad" gives ringing_rad), then those its description names (a
    metric's name or dotted name as a word: `torque_saturated_s`,
    `violations.reference.velocity.samples`), so what the summary shows first."""
    try:
        document = tomllib.loads(scenario_text)
    except tomllib.TOMLDecodeError:
        return ()
    expect = document.get("expect", {})
    keys = (k.split(".", 1)[1].replace(".", "_") for k in expect if isinstance(k, str) and "." in k)
    columns = [f"viol_{k.removeprefix('violations_')}" if k.startswith("violations_") else k for k in keys]
    description = document.get("description", "")
    if isinstance(description, str):
        named = []
        for column, name in METRIC_NAMES.items():
            words = (rf"(?<![\w.]){re.escape(n)}(?![\w.])" for n in {column, name})
            found = [m.start() for word in words for m in re.finditer(word, description)]
            if found:
                named.append((min(found), column))
        columns += [column for _, column in sorted(named)]
    return tuple(dict.fromkeys(k for k in columns if k in METRIC_COLUMNS))


def summary_table(stats: dict[str, Any], width: int | None = None, metrics: Iterable[str] = ()) -> str:
    """A terminal table of at most `width` columns (default: the terminal's): status counts per
    planner, then per metric (`metrics`, then `SUMMARY_METRICS`; database columns, named as
    `[expect]` names them) its median, p95 and worst with
    the worst trial (--replay it); "-" for the trial when every trial gave the same value.

    One row per planner and metric, so that four metrics fit 80 columns whatever the planners'
    number; a label too long for the width is cut, never wrapped.
    """
    width = shutil.get_terminal_size().columns if width is None else width
    numbers = 4 * _NUMBER  # median, p95, worst, trial
    shown = tuple(dict.fromkeys([*metrics, *SUMMARY_METRICS]))
    names = [f"  {p}" for p in stats] + [METRIC_NAMES[k] for k in shown] + ["planner"]
    label = max(12, min(max(len(n) for n in names), width - numbers))
    head = f"{'planner':{label}s} {'ok':>5s} {'div':>5s} {'fail':>5s}"
    lines = [head]
    for planner, e in stats.items():
        lines.append(f"{_cell(planner, label):{label}s} {e['ok']:5d} {e['diverged']:5d} {e['failed']:5d}")
    lines.append("")
    lines.append(f"{'':{label}s}" + "".join(f"{h:>{_NUMBER}s}" for h in ("median", "p95", "worst", "trial")))
    for key in shown:
        lines.append(_cell(METRIC_NAMES[key], label + numbers))
        for planner, e in stats.items():
            m = e["metrics"].get(key)
            cells = ["-"] * 4 if m is None else [f"{m[k]:.3g}" for k in ("median", "p95", "worst")]
            if m is not None:
                cells.append("-" if m["worst"] == m["mean"] else str(m["worst_trial"]))
            row = "".join(f"{c:>{_NUMBER}s}" for c in cells)
            lines.append(f"{_cell('  ' + planner, label):{label}s}{row}")
    return "\n".join(lines)


def export_csv(db_path: Path, out: Path) -> Path:
    db = SweepDB(db_path)
    rows = list(db.rows())
    db.close()
    with out.open("w", newline="", encoding="utf-8") as fh:
        if rows:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return out


def stats_json(db_path: Path) -> str:
    """Statistics as canonical JSON without timing fields (for comparing executors)."""
    db = SweepDB(db_path)
    stats = statistics(db.rows())
    db.close()
    for entry in stats.values():
        for key in TIMING_COLUMNS:
            entry["metrics"].pop(key, None)
    return json.dumps(stats, sort_keys=True)
