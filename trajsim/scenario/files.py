"""Which scenario files a command line names: files as given, folders as the *.toml files in them.

`trajsim bench` and `trajsim validate` take the same arguments (`trajsim list scenarios --dir`
lists a folder the same way), so that `validate scenarios/` checks what `bench scenarios/` runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def find_scenarios(paths: Sequence[str | Path]) -> list[Path]:
    """Scenario files named directly or found (*.toml, sorted) in the named folders, in order."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found += sorted(p.glob("*.toml"))
        else:
            found.append(p)
    return found
