"""`trajsim compare A B`: two results, metric by metric, judged by the baseline gate's rule.

A and B are each a `trajsim run --json` file or a `trajsim bench` output folder (its
results.json), A the baseline. Per scenario, planner and metric: both values, the change
(absolute and relative) and whether it is better or worse by the metric's direction
(`trajsim.metrics.catalog`); then the verdict of `trajsim.bench.gates.baseline_failures`, the
same rule `bench --baseline` applies, which sets the exit code.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trajsim.bench.gates import (
    DEFAULT_TOLERANCE,
    baseline_coverage,
    baseline_failures,
    metric_values,
    parse_tolerances,
    regressed,
    tolerance_of,
)
from trajsim.errors import ExitCode, ScenarioError, TrajsimError
from trajsim.metrics.catalog import BY_KEY, better, null_of, unit_text


@dataclass(frozen=True)
class Change:
    """One metric of one planner in A and B.

    Attributes:
        scenario, planner, metric: where (metric: the JSON key or dotted violation path).
        a, b: the two values (+inf for a "never" null, None for not measured).
        verdict: "better", "worse", "same", "changed" (a metric without a direction),
            "no value in A" / "in B" (its null: no oscillation, not measured) or "not in A" / "in B"
            (a key that file lacks: an older trajsim's).
        gated: whether the baseline gate compares this metric.
        regressed: worse beyond the gate's bound (`gates.regressed`, the rule of
            `baseline_failures`) at the tolerances `changes` was given.
    """

    scenario: str
    planner: str
    metric: str
    a: float | None
    b: float | None
    verdict: str
    gated: bool
    regressed: bool = False

    @property
    def delta(self) -> float | None:
        """b − a, or None when either is missing or infinite."""
        if self.a is None or self.b is None or not (math.isfinite(self.a) and math.isfinite(self.b)):
            return None
        return self.b - self.a

    @property
    def relative(self) -> float | None:
        """(b − a) / |a|, or None when a is 0 or the change is undefined."""
        d = self.delta
        return None if d is None or self.a == 0 else d / abs(self.a)


def read_results(path: str) -> dict[str, Any]:
    """A results document: `path` a JSON file, or a folder holding `results.json` (bench's).

    Raises:
        ScenarioError: unreadable, not JSON, or not the layout `trajsim run --json` / `bench` write.
    """
    file = Path(path) / "results.json" if Path(path).is_dir() else Path(path)
    try:
        document = json.loads(file.read_text(encoding="utf-8"))
        if not isinstance(document, dict):
            raise ValueError("not a JSON object")
        scenarios = _scenarios(document)
        baseline_failures(document, {}, {})  # the gate's own reading of the layout
    except (OSError, ValueError) as exc:
        raise ScenarioError(str(file), "results", f"is not a readable results JSON ({exc})") from None
    except (KeyError, TypeError, AttributeError) as exc:
        why = f"not the layout trajsim run --json / bench write: {type(exc).__name__} {exc}"
        raise ScenarioError(str(file), "results", why) from None
    if not scenarios:
        raise ScenarioError(str(file), "results", "holds no scenario results")
    return document


def _scenarios(document: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """{scenario name: entry}: a bench results.json's `scenarios`, or a single run's document."""
    entries = document["scenarios"].values() if "scenarios" in document else [document]
    return {e["scenario"]: e for e in entries if isinstance(e, Mapping) and "planners" in e}


def _verdict(metric: str, a: float, b: float) -> str:
    if a == b:
        return "same"
    direction = better(metric)
    if direction is None:
        return "changed"
    return "better" if (b < a) == (direction == "lower") else "worse"


def changes(a: Mapping[str, Any], b: Mapping[str, Any], tolerances: Mapping[str, float] | None = None
            ) -> list[Change]:  # fmt: skip
    """Every metric of every planner the two documents share a scenario for, in A's order then
    B's; limit violations only where either side has a non-zero value."""
    out = []
    sa, sb = _scenarios(a), _scenarios(b)
    for name in [n for n in sa if n in sb]:
        pa, pb = sa[name]["planners"], sb[name]["planners"]
        for label in [*pa, *(p for p in pb if p not in pa)]:
            raw_a = (pa.get(label) or {}).get("metrics") or {}
            raw_b = (pb.get(label) or {}).get("metrics") or {}
            ma = {k: v for k, v, _ in metric_values(raw_a, gated_only=False)}
            mb = {k: v for k, v, _ in metric_values(raw_b, gated_only=False)}
            gated = {k for k, _, _ in metric_values(raw_a)}
            for key in [*ma, *(k for k in mb if k not in ma)]:
                x, y = ma.get(key), mb.get(key)
                if key.startswith("violations.") and not (x or y):
                    continue
                if x is None or y is None:  # a key the other lacks, or its null ("no oscillation")
                    side, raw = ("A", raw_a) if x is None else ("B", raw_b)
                    verdict = f"no value in {side}" if key in raw else f"not in {side}"
                else:
                    verdict = _verdict(key, x, y)
                lower, tol = better(key) == "lower", tolerance_of(key, tolerances or {})
                hit = key in gated and x is not None and y is not None and regressed(x, y, lower, tol, key)
                out.append(Change(name, label, key, x, y, verdict, key in gated, hit))
    return out


def _value(metric: str, v: float | None) -> str:
    if v is None:
        return "-"
    if math.isinf(v):
        return null_of(metric).cell or "inf"
    return f"{v:.4g}"


def _rows(found: Sequence[Change]) -> list[list[str]]:
    rows = []
    for c in found:
        d, r = c.delta, c.relative
        unit = unit_text(BY_KEY[c.metric].unit) if c.metric in BY_KEY else ""
        rows.append([
            c.metric, unit if unit != "1" else "", _value(c.metric, c.a), _value(c.metric, c.b),
            "" if d is None else f"{d:+.3g}", "" if r is None else f"{100 * r:+.3g}%",
            f"{c.verdict}, regressed" if c.regressed
            else c.verdict if c.gated or c.verdict in _PLAIN else f"{c.verdict} (not gated)",
        ])  # fmt: skip
    return rows


_PLAIN = ("same", "no value in A", "no value in B", "not in A", "not in B")
"""Verdicts that need no "(not gated)"."""
HEADERS = ("metric", "unit", "A", "B", "B − A", "relative", "")


def _gate_lines(failures: Sequence[str], tolerances: Mapping[str, float]) -> list[str]:
    tol = tolerances.get("*", DEFAULT_TOLERANCE)
    own = ", ".join(f"{k}={v:g}" for k, v in tolerances.items() if k != "*")
    rule = f"gate (the rule of bench --baseline, tolerance {tol:g}{'; ' + own if own else ''})"
    if not failures:
        return [f"{rule}: passed"]
    return [f"{rule}: FAILED, {len(failures)} regression(s)", *(f"  {f}" for f in failures)]


def _aligned(cells: Sequence[str], widths: Sequence[int]) -> str:
    """One row, two spaces in: names and the verdict left-aligned, numbers right-aligned."""
    pairs = enumerate(zip(cells, widths, strict=True))
    return "  " + "  ".join(c.ljust(w) if i in (0, 1, 6) else c.rjust(w) for i, (c, w) in pairs).rstrip()


def format_terminal(found: Sequence[Change], failures: Sequence[str], tolerances: Mapping[str, float]) -> str:
    """The comparison as aligned text, one block per scenario and planner, then the gate."""
    out: list[str] = []
    for (scenario, planner), block in _blocks(found).items():
        rows = _rows(block)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADERS)]
        rule = ["-" * w for w in widths]
        out += [f"{scenario}: {planner}", *(_aligned(r, widths) for r in (list(HEADERS), rule, *rows))]
        out.append("")
    return "\n".join(out + _gate_lines(failures, tolerances))


def format_markdown(found: Sequence[Change], failures: Sequence[str], tolerances: Mapping[str, float]) -> str:
    """The comparison as Markdown: a table per scenario and planner, a regression in bold."""
    out: list[str] = []
    for (scenario, planner), block in _blocks(found).items():
        out += [f"### {scenario}: {planner}", "", "| " + " | ".join(HEADERS[:-1]) + " | verdict |",
                "|" + "---|" * len(HEADERS)]  # fmt: skip
        for c, row in zip(block, _rows(block), strict=True):
            if c.regressed:
                row[-1] = f"**{row[-1]}**"
            out.append(
                "| " + " | ".join(f"`{row[0]}`" if i == 0 else cell for i, cell in enumerate(row)) + " |"
            )
        out.append("")
    gate = _gate_lines(failures, tolerances)
    return "\n".join([*out, f"**{gate[0]}**", *(f"- {f.strip()}" for f in gate[1:])]) + "\n"


def _blocks(found: Sequence[Change]) -> dict[tuple[str, str], list[Change]]:
    blocks: dict[tuple[str, str], list[Change]] = {}
    for c in found:
        blocks.setdefault((c.scenario, c.planner), []).append(c)
    return blocks


def compare_command(a: str, b: str, *, tolerance: Sequence[str] = (), markdown: str | None = None) -> int:
    """`trajsim compare A B`: print the comparison (and write it as Markdown); 1 when the gate fails."""
    try:
        tolerances = parse_tolerances(tolerance)
    except ValueError as exc:
        raise ScenarioError("trajsim compare", "--tolerance", str(exc)) from None
    if markdown is not None and (Path(markdown).is_dir() or not Path(markdown).parent.is_dir()):
        raise ScenarioError(markdown, "--markdown", "is not a file that can be written")
    base, new = read_results(a), read_results(b)
    current = _scenarios(new)
    failures = baseline_failures(base, current, tolerances)
    compared, _ = baseline_coverage(base, current)
    if not compared:  # as bench's gate: comparing nothing must not pass
        failures.append(f"{a} and {b} share no scenario (matched by name)")
    found = changes(base, new, tolerances)
    print(format_terminal(found, failures, tolerances))
    if markdown is not None:
        try:
            Path(markdown).write_text(format_markdown(found, failures, tolerances), encoding="utf-8")
        except OSError as exc:
            raise TrajsimError(f"{markdown}: --markdown: {exc}") from None
        print(f"wrote {markdown}", file=sys.stderr)
    return ExitCode.FAILED if failures else ExitCode.OK
