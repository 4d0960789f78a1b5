"""A sweep's results database (SQLite): one row per trial and planner, streamed as trials finish.

Tables:
- `config(key, value)`: the sweep's configuration (scenario text, seed, trials,
  trajsim version), so results of different versions can be compared by query.
- `trials`: `trial, seed, planner, kind, status, error, inputs` (JSON of the
  randomised inputs) and one REAL column per metric (violations flattened as
  `viol_<reference|simulation>_<kind>_<field>`), primary key (trial, planner).
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from trajsim.errors import ScenarioError
from trajsim.scenario.parse import METRIC_KEYS, VIOLATION_FIELDS, VIOLATION_KINDS

VIOLATION_COLUMNS = tuple(
    f"viol_{which}_{kind}_{field}"
    for which in ("reference", "simulation")
    for kind in VIOLATION_KINDS
    for field in VIOLATION_FIELDS
)
METRIC_COLUMNS = (*METRIC_KEYS, *VIOLATION_COLUMNS)
METRIC_NAMES: dict[str, str] = {k: k for k in METRIC_KEYS} | {
    f"viol_{which}_{kind}_{field}": f"violations.{which}.{kind}.{field}"
    for which in ("reference", "simulation")
    for kind in VIOLATION_KINDS
    for field in VIOLATION_FIELDS
}
"""Each metric column's name as `[expect]`, `--tolerance` and the JSON write it (dotted: the
column `viol_reference_torque_samples` is `violations.reference.torque.samples`); the columns
themselves are the database's and the CSV's, and stay as they are."""
BASE_COLUMNS = ("trial", "seed", "planner", "kind", "status", "error", "inputs")


def flatten(metrics: Mapping[str, Any] | None) -> dict[str, float | None]:
    """The nested metrics (docs/design.md, "Metrics") as flat columns."""
    metrics = metrics or {}
    row: dict[str, float | None] = {k: metrics.get(k) for k in METRIC_KEYS}
    violations = metrics.get("violations") or {}
    for which in ("reference", "simulation"):
        for kind in VIOLATION_KINDS:
            entry = (violations.get(which) or {}).get(kind) or {}
            for field in VIOLATION_FIELDS:
                row[f"viol_{which}_{kind}_{field}"] = entry.get(field)
    return row


class SweepDB:
    """The results database of one sweep folder."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.conn = sqlite3.connect(self.path)
        metric_cols = ", ".join(f'"{c}" REAL' for c in METRIC_COLUMNS)
        try:
            self.conn.executescript(
                "CREATE TABLE IF NOT EXISTS config (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                "CREATE TABLE IF NOT EXISTS trials (trial INTEGER NOT NULL, seed INTEGER NOT NULL, "
                "planner TEXT NOT NULL, kind TEXT NOT NULL, status TEXT NOT NULL, error TEXT, "
                f"inputs TEXT NOT NULL, {metric_cols}, PRIMARY KEY (trial, planner));"
            )
            # A sweep begun by a version with fewer metrics: its trials stay, the new columns come empty.
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}
            for c in METRIC_COLUMNS:
                if c not in have:
                    self.conn.execute(f'ALTER TABLE trials ADD COLUMN "{c}" REAL')
            self.conn.commit()
        except sqlite3.DatabaseError as exc:  # another file where results.db should be
            self.conn.close()
            raise ScenarioError(str(self.path), "--out", f"is not a sweep database ({exc})") from None

    def close(self) -> None:
        self.conn.close()

    def config(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT key, value FROM config"))

    def set_config(self, values: Mapping[str, str]) -> None:
        self.conn.executemany("INSERT OR REPLACE INTO config VALUES (?, ?)", list(values.items()))
        self.conn.commit()

    def done_trials(self) -> set[int]:
        return {r[0] for r in self.conn.execute("SELECT DISTINCT trial FROM trials")}

    def add_trial(self, rows: list[dict[str, Any]]) -> None:
        """All planners of one trial, in one transaction (a trial is in or out, never half)."""
        cols = (*BASE_COLUMNS, *METRIC_COLUMNS)
        sql = (
            f"INSERT OR REPLACE INTO trials ({', '.join(f'{c!r}' for c in cols)}) "
            f"VALUES ({', '.join('?' for _ in cols)})"
        )
        values = []
        for r in rows:
            flat = flatten(r["metrics"])
            values.append(
                [
                    r["trial"],
                    r["seed"],
                    r["planner"],
                    r["kind"],
                    r["status"],
                    r["error"],
                    json.dumps(r["inputs"]),
                    *(flat[c] for c in METRIC_COLUMNS),
                ]
            )
        with self.conn:
            self.conn.executemany(sql, values)

    def rows(self) -> Iterator[dict[str, Any]]:
        cur = self.conn.execute("SELECT * FROM trials ORDER BY trial, planner")
        names = [d[0] for d in cur.description]
        for values in cur:
            yield dict(zip(names, values, strict=True))
