"""The docs say what the code does: docs/scenarios.md's planner table against the registry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from trajsim.planners import registry

DOC = Path(__file__).resolve().parent.parent / "docs" / "scenarios.md"
ROW = re.compile(r"^\| `(?P<kind>[a-z_]+)` \| (?P<space>joint|cartesian) \| (?P<options>.*?) \| [^|]* \|$")
OPTION = re.compile(r"`([a-z][a-z_]*)`")  # a backticked bare name; values are quoted (`"time"`) or numbers


def documented() -> dict[str, dict[str, object]]:
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = ROW.match(line)
        if m:
            options = m["options"]
            rows[m["kind"]] = {
                "space": m["space"],
                "options": set(OPTION.findall(options)) - {"task", "dmp", "limits", "name"},  # prose
                "needs_times": "(needs times)" in options,
            }
    return rows


def test_every_registered_kind_is_documented_and_nothing_else() -> None:
    assert set(documented()) == set(registry.known())


@pytest.mark.parametrize("spec", registry.specs(), ids=lambda s: s.kind)
def test_documented_space_options_and_times_match_the_registry(spec: registry.PlannerSpec) -> None:
    row = documented()[spec.kind]
    assert row["space"] == spec.space
    assert row["options"] == set(spec.options), f"docs {sorted(row['options'])}, code {sorted(spec.options)}"
    assert row["needs_times"] == spec.needs_times
