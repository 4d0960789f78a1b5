"""The docs say what the code does: docs/scenarios.md's planner table against the registry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from _helpers import ROOT

from trajsim.planners import registry

DOC = ROOT / "docs" / "scenarios.md"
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


QUICKSTART = DOC.parent.parent / "scenarios" / "quickstart.toml"
KEY = re.compile(r"^\| `\[{0,2}([a-z_]+)\]{0,2}` \|")


def documented_keys(heading: str) -> set[str]:
    """First-column keys of the table under `## {heading}` (table names without their brackets)."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split(f"\n## {heading}", 1)[1].split("\n## ", 1)[0]
    return {m[1] for line in section.splitlines() if (m := KEY.match(line))}


def known_keys(tmp_path: Path, edit) -> set[str]:
    """The keys the loader names when `edit` puts an unknown key in the quickstart scenario."""
    from trajsim.errors import ScenarioError
    from trajsim.scenario.parse import load_scenario

    path = tmp_path / "s.toml"
    path.write_text(edit(QUICKSTART.read_text(encoding="utf-8")), encoding="utf-8")
    with pytest.raises(ScenarioError, match="unknown key; known: ") as err:
        load_scenario(path)
    return set(str(err.value).split("; known: ", 1)[1].split(", "))


@pytest.mark.parametrize(
    ("heading", "edit"),
    [
        ("Top level", lambda t: "zzz_unknown = 1\n" + t),
        ("`[robot]`", lambda t: t.replace("[robot]\n", "[robot]\nzzz_unknown = 1\n")),
        ("`[sim]`", lambda t: t.replace("[sim]\n", "[sim]\nzzz_unknown = 1\n")),
        ("`[controller]`", lambda t: t.replace("[controller]\n", "[controller]\nzzz_unknown = 1\n")),
        ("`[task]`", lambda t: t.replace("[task]\n", "[task]\nzzz_unknown = 1\n")),
        ("`[ik]`", lambda t: t.replace("[robot]\n", "[ik]\nzzz_unknown = 1\n\n[robot]\n")),
    ],
    ids=["top", "robot", "sim", "controller", "task", "ik"],
)
def test_documented_keys_are_the_keys_the_loader_accepts(tmp_path: Path, heading: str, edit) -> None:
    assert documented_keys(heading) == known_keys(tmp_path, edit)


def test_documented_common_planner_keys_are_the_loaders(tmp_path: Path) -> None:
    first = registry.get("cubic")  # quickstart's first planner
    known = known_keys(tmp_path, lambda t: t.replace("[[planners]]\n", "[[planners]]\nzzz_unknown = 1\n", 1))
    common = documented_keys("`[[planners]]`") - set(documented())  # the kinds table shares the section
    assert common == known - set(first.options)


def test_documented_disturbances_are_the_loaders() -> None:
    from trajsim.scenario.parse import DISTURBANCES

    text = DOC.read_text(encoding="utf-8")
    section = text.split("\n## `[[disturbances]]`", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        if m := re.match(r"^\| `([a-z_]+)` \| (.*?) \| [^|]* \|$", line):
            # "`key` (type, required ...), `key` (type, optional ...)": a key is a name before " ("
            starts = list(re.finditer(r"`([a-z_]+)` \(", m[2]))
            ends = [k.start() for k in starts[1:]] + [len(m[2])]
            pairs = zip(starts, ends, strict=True)
            rows[m[1]] = {k[1]: "required" in m[2][k.end() : end] for k, end in pairs}
    assert rows == DISTURBANCES


def test_documented_plant_keys_are_the_keys_the_loader_accepts(tmp_path: Path) -> None:
    plant = known_keys(tmp_path, lambda t: t.replace("[robot]\n", "[plant]\nzzz_unknown = 1\n\n[robot]\n"))
    assert documented_keys("`[plant]`") == plant


ROOT = DOC.parent.parent
DESIGN = ROOT / "docs" / "design.md"
SUFFIXES = {".py", ".md", ".toml", ".yml"}
TOPS = ("trajsim", "tests", "docs", "benchmarks", "scenarios")
FILES = sorted(p for t in TOPS for p in (ROOT / t).rglob("*") if p.suffix in SUFFIXES)
SHIPPED = [ROOT / "README.md", *FILES]
# What users do not have: the starting design notes and the course notes the project grew from
# (spelled in pieces so that this file does not cite them itself; docs/design.md is shipped).
UNSHIPPED = re.compile("DESIGN" + r"\.md|(?i:the " + "lecture)")
CITATION = re.compile(r'design\.md,\s*\\?"([^"\\]+)\\?"')  # a section cited by its title


def _metrics_section() -> str:
    return DESIGN.read_text(encoding="utf-8").split("\n## Metrics\n", 1)[1].split("\n## ", 1)[0]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_shipped_file_cites_what_users_do_not_have(path: Path) -> None:
    found = UNSHIPPED.findall(path.read_text(encoding="utf-8"))
    assert not found, f"{path.name} cites what users do not have: {found}"


def test_planner_summaries_cite_nothing_users_do_not_have() -> None:
    """What `trajsim list planners` prints."""
    for spec in registry.specs():
        assert not UNSHIPPED.search(spec.summary), spec.kind


def test_every_json_metric_is_defined_in_the_design_doc() -> None:
    """Each scalar key and violation field of the JSON's `metrics` is a row (a backticked first
    cell) of docs/design.md's Metrics section, and each limited quantity is named there."""
    from trajsim.limits import KINDS
    from trajsim.metrics import METRIC_KEYS, VIOLATION_FIELDS

    section = _metrics_section()
    rows = set(re.findall(r"^\| `([a-z0-9_]+)` \|", section, re.M))
    keys = set(METRIC_KEYS) | set(VIOLATION_FIELDS)
    assert keys <= rows, f"not defined in docs/design.md: {sorted(keys - rows)}"
    assert [kind for kind in KINDS if f"`{kind}`" not in section] == []


def test_cited_design_sections_exist() -> None:
    """Every section of docs/design.md that the package, tests and docs cite by title is a heading."""
    headings = set(re.findall(r"^#+ (.+)$", DESIGN.read_text(encoding="utf-8"), re.M))
    cited = {m[1]: p.name for p in SHIPPED for m in CITATION.finditer(p.read_text(encoding="utf-8"))}
    assert len(cited) >= 3, "the code cites docs/design.md by section"
    assert {title: where for title, where in cited.items() if title not in headings} == {}


REPO_PATH = re.compile(r"(?<![\w/.-])((?:trajsim|tests|docs|benchmarks|scenarios|scripts)/[\w./-]*"
                       r"\.(?:py|toml|md))\b")
"""A path into the repository as the docs name one (`tests/planners/test_jerk_limited.py`)."""
PRINTED = re.compile(r"^trajsim: ")
"""A line of printed output, whose paths are the user's own (`scenarios/mine.toml` in an error)."""


@pytest.mark.parametrize("doc", [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))],
                         ids=lambda p: p.name)  # fmt: skip
def test_every_repository_path_the_docs_name_exists(doc: Path) -> None:
    named = {m[1]: n for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), start=1)
             if not PRINTED.match(line) for m in REPO_PATH.finditer(line)}  # fmt: skip
    assert named, f"{doc.name} names no repository path: the pattern has stopped matching"
    missing = {path: f"{doc.name}:{line}" for path, line in named.items() if not (ROOT / path).exists()}
    assert missing == {}
