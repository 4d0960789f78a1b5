"""Results -> the terminal comparison table, JSON (keys defined in docs/design.md, "Metrics") and Markdown."""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trajsim import __version__
from trajsim.metrics.catalog import BY_KEY, METRICS, VIOLATIONS_AFTER, Better
from trajsim.results import Metrics, ScenarioResult

ROBOT_HEADER = "robot"
"""The acceptance column: the robot's verdict on the reference (`PlannerResult.acceptance`)."""

VIOLATION_LETTERS = {"position": "p", "velocity": "v", "acceleration": "a", "jerk": "j", "torque": "τ"}


@dataclass(frozen=True)
class Column:
    """A table column: header, metric key (None for derived text), format, direction, help.

    Built from `trajsim.metrics.catalog.METRICS` (`COLUMNS`): `drop` ranks the columns the
    terminal table leaves out to fit its width (the highest first; 0 stays); `terminal=False`
    columns are in the Markdown table only; `missing` is the text of a measured run whose value
    is None (`catalog.Null.cell`, e.g. "never" settled); `help` is the legend's.
    """

    header: str
    key: str | None
    fmt: str = ".3g"
    better: Better = "lower"
    drop: int = 0
    terminal: bool = True
    missing: str = ""
    help: str = ""


OVER_HELP = (
    "limits the reference broke (p position, v velocity, a acceleration, j jerk, τ torque), by the worst "
    "excess",
    f"the simulation's (τ sat: {BY_KEY['torque_saturated_s'].help.split(' (')[0]})",
)
"""The legend of the "ref over" / "sim over" columns (`violation_summary`)."""


def _columns() -> tuple[Column, ...]:
    """One column per catalogued metric with a header, in the catalogue's (the JSON's) order, the
    violation summaries where the JSON has `violations`."""
    out = []
    for m in METRICS:
        if m.header is not None:
            out.append(Column(m.header, m.key, m.fmt, m.better, m.drop, m.terminal, m.null.cell, m.help))
        if m.key == VIOLATIONS_AFTER:
            out += [Column("ref over", None, better=None, help=OVER_HELP[0]),
                    Column("sim over", None, better=None, help=OVER_HELP[1])]  # fmt: skip
    # The robot's verdict is not a metric (a verdict, in the JSON beside `metrics`): a column of its own.
    help_ = "the robot's verdict on the reference: accepted, or rejected (why: under the table)"
    return (*out, Column(ROBOT_HEADER, None, better=None, help=help_))


COLUMNS = _columns()

TERMINAL_WIDTH = 120
"""Characters the terminal table fits in, leaving out `drop`-ranked columns as needed."""
WIDE = None
"""`format_table`'s width for every column whatever the terminal (`trajsim run --wide`)."""
BELOW = ("sim over", "ref over")
"""Columns the terminal table moves below itself, one line per planner that has a value, in this
order, when leaving out every `drop`-ranked column is not enough to fit: their text is the
widest (a violation per kind) and too much to leave out."""


def clean(value: Any) -> Any:
    """JSON-safe copy: NaN and inf become None (JSON holds no NaN: an undefined metric is null)."""
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and not isinstance(value, str):  # numpy scalars
        return clean(value.item())
    return value


def to_json(result: ScenarioResult) -> dict[str, Any]:
    """The JSON document of one scenario run, with the keys docs/design.md defines ("Metrics")."""
    return clean(
        {
            "scenario": result.scenario,
            "robot": result.robot,
            "trajsim_version": __version__,
            "path": result.path,
            "planners": {
                label: {
                    "kind": r.kind,
                    "status": r.status,
                    "error": r.error,
                    "metrics": None if r.metrics is None else r.metrics.to_dict(),
                    "acceptance": None if r.acceptance is None else r.acceptance.to_dict(),
                    "shaper": r.shaper,
                }
                for label, r in result.planners.items()
            },
            "failed_expectations": list(result.failed_expectations),
        }
    )


def write_json(path: str | Path, document: Any) -> Path:
    """Write JSON (no NaN allowed), atomically: a temporary file, then a rename."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(clean(document), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def violation_summary(metrics: Metrics | None, which: str) -> str:
    """Compact violations: e.g. "v+12% j+3%" (kind letter, worst excess over the limit), or "-".

    The simulation's applied torque is clamped, never over: its saturation is
    shown instead, as "τ sat 0.12s" (time at the limit).
    """
    if not metrics:
        return ""
    parts = []
    for kind, letter in VIOLATION_LETTERS.items():
        entry = getattr(getattr(metrics.violations, which), kind)
        if entry is not None and entry.samples:
            parts.append(f"{letter}+{100 * entry.worst_ratio:.3g}%")
    saturated = metrics.torque_saturated_s if which == "simulation" else None
    if saturated:
        parts.append(f"τ sat {saturated:.3g}s")
    return " ".join(parts) or "-"


def acceptance_cell(verdict: Any, short: bool = False) -> str:
    """The verdict in a few characters: "accepted", or the error without libfranka's
    `joint_motion_generator_` prefix, with the joint and time ("" when not checked). `short`
    (the terminal's): "accepted" or "rejected" (the words `[expect]` takes), the rejection's
    whole reason being the line under the table (`format_table`)."""
    if verdict is None:
        return ""
    if short:
        return "accepted" if verdict.accepted else "rejected"
    if verdict.accepted:
        return "accepted"
    name = verdict.result.removeprefix("joint_motion_generator_")
    return f"{name} {verdict.joint} {verdict.time_s:.3f}s"


def _cells(
    result: ScenarioResult, columns: Sequence[Column], terminal: bool = False
) -> tuple[list[str], list[list[str]], list[list[Any]]]:
    labels = list(result.planners)
    texts, values = [], []
    for label in labels:
        r = result.planners[label]
        row_t, row_v = [], []
        for col in columns:
            if col.header == ROBOT_HEADER:
                row_t.append(acceptance_cell(r.acceptance, short=terminal))
                row_v.append(None)
                continue
            if col.key is None:
                which = "reference" if col.header.startswith("ref") else "simulation"
                row_t.append(violation_summary(r.metrics, which))
                row_v.append(None)
                continue
            v = None if r.metrics is None else getattr(r.metrics, col.key)
            row_t.append((col.missing if r.metrics else "") if v is None else format(v, col.fmt))
            row_v.append(v)
        texts.append(row_t)
        values.append(row_v)
    return labels, texts, values


def _used(result: ScenarioResult) -> list[Column]:
    """Columns with at least one value (Cartesian columns only for Cartesian runs)."""
    _, texts, _ = _cells(result, COLUMNS)
    return [c for i, c in enumerate(COLUMNS) if any(row[i] for row in texts)] if texts else list(COLUMNS)


def _terminal_columns(
    result: ScenarioResult, width: int | None
) -> tuple[list[Column], list[Column], list[Column]]:
    """(shown, left out, below): the terminal columns with values, the highest `drop` left out
    first until the table fits `width` characters (two between columns), then the `BELOW` ones
    moved under it; `width` None (`WIDE`): every column with values, the Markdown-only ones
    included."""
    if width is None:
        return _used(result), [], []
    shown = [c for c in _used(result) if c.terminal]
    labels, texts, _ = _cells(result, shown, terminal=True)
    widths = {c.header: max(len(c.header), *(len(row[i]) for row in texts)) for i, c in enumerate(shown)}
    statuses = [r.status for r in result.planners.values()]
    fixed = max(len("planner"), *map(len, labels)) + 2 + max(len("status"), *map(len, statuses))
    left_out: list[Column] = []
    below: list[Column] = []
    movable = [c for header in BELOW for c in shown if c.header == header]
    while fixed + sum(widths[c.header] + 2 for c in shown) > width:
        worst = max(shown, key=lambda c: c.drop)
        if worst.drop == 0:
            if not movable:
                break
            worst = movable.pop(0)
            below.append(worst)
        else:
            left_out.append(worst)
        shown.remove(worst)
    return shown, left_out, below


def format_table(result: ScenarioResult, width: int | None = TERMINAL_WIDTH, expectations: int = 0) -> str:
    """The comparison table for a terminal: one row per planner, fitted to `width` characters
    as far as leaving out `drop`-ranked columns can (they are in the JSON and Markdown); `width`
    None (`WIDE`) shows every column. `expectations`: how many `[expect]` entries were checked,
    for the line saying they hold."""
    if not result.planners:  # interrupted before the first planner finished
        return f"{result.scenario} — robot {result.robot}\n  no planner finished"
    columns, left_out, below = _terminal_columns(result, width)
    labels, texts, _ = _cells(result, columns, terminal=True)
    _, below_texts, _ = _cells(result, below, terminal=True)
    headers = ["planner", "status", *(c.header for c in columns)]
    rows = [[label, result.planners[label].status, *row] for label, row in zip(labels, texts, strict=True)]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    line = lambda cells: "  ".join(  # noqa: E731
        c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True))
    )
    out = [f"{result.scenario} — robot {result.robot}", line(headers), line(["-" * w for w in widths])]
    out += [line(r) for r in rows]
    wrap = lambda text: textwrap.wrap(text, width or len(text), initial_indent="  ",  # noqa: E731
                                      subsequent_indent="    ", break_on_hyphens=False)
    for label, r, moved in zip(labels, result.planners.values(), below_texts, strict=True):
        said = [f"{c.header} {text}" for c, text in zip(below, moved, strict=True) if text not in ("", "-")]
        if said:
            out += wrap(f"{label}: {'; '.join(said)}")
        if r.error:
            out += wrap(f"{label}: {r.error}")
        if r.acceptance is not None and not r.acceptance.accepted:
            out += wrap(f"{label}: robot rejects: {r.acceptance.describe()}")
    for failure in result.failed_expectations:
        out.append(f"  FAILED expectation {failure}")
    if expectations and not result.failed_expectations:
        out.append(f"  {expectation_count(expectations)} {'holds' if expectations == 1 else 'hold'}")
    shown_nulls = {c.missing for i, c in enumerate(columns) if any(r[i] == c.missing != "" for r in texts)}
    out += legend([*columns, *below], width or TERMINAL_WIDTH, shown_nulls)
    if left_out:
        names = ", ".join(c.header for c in sorted(left_out, key=lambda c: COLUMNS.index(c)))
        text = f"not shown at {width} columns: {names} (in --json, --wide and the Markdown table)"
        out += textwrap.wrap(text, width, initial_indent="  ", subsequent_indent="  ")
    return "\n".join(out)


def expectation_count(n: int) -> str:
    """ "1 expectation" / "12 expectations"."""
    return f"{n} expectation{'s' if n != 1 else ''}"


def legend(columns: Sequence[Column], width: int = TERMINAL_WIDTH, nulls: set[str] | None = None
           ) -> list[str]:  # fmt: skip
    """The table's legend: each shown column's help (the catalogue's) and what the null texts in
    `nulls` (default: every one these columns may show) mean, wrapped to `width`, two spaces in."""
    parts = [f"{c.header}: {c.help}" for c in columns if c.help]
    words = _null_words(columns)
    parts += [f"{cell}: {says}" for cell, says in words.items() if nulls is None or cell in nulls]
    return textwrap.wrap("; ".join(parts), width, initial_indent="  ", subsequent_indent="  ")


def _null_words(columns: Sequence[Column]) -> dict[str, str]:
    """{null text: its meaning} of the shown columns that have one."""
    return {BY_KEY[c.key].null.cell: BY_KEY[c.key].null.says for c in columns if c.key and c.missing}


def format_markdown(result: ScenarioResult) -> str:
    """The comparison table in Markdown, the best value of each column in bold."""
    if not result.planners:
        return "_no planner finished_"
    columns = _used(result)
    labels, texts, values = _cells(result, columns)
    for j, col in enumerate(columns):
        finite = [(v, i) for i, row in enumerate(values) if isinstance((v := row[j]), int | float)]
        if col.better is None or len(finite) < 2:
            continue
        best = min(finite)[0] if col.better == "lower" else max(finite)[0]
        for v, i in finite:
            if v == best:
                texts[i][j] = f"**{texts[i][j]}**"
    headers = ["planner", "status", *(c.header for c in columns)]
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for label, row in zip(labels, texts, strict=True):
        out.append("| " + " | ".join([label, result.planners[label].status, *row]) + " |")
    return "\n".join(out)
