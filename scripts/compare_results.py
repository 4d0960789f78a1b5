"""Record every shipped scenario's results and compare two recordings (timings aside).

Usage:
    python scripts/compare_results.py run DIR     # trajsim run scenarios/*.toml --json DIR/<stem>.json
    python scripts/compare_results.py diff A B    # exit 1 and print the paths that differ
    python scripts/compare_results.py diff A B --rtol 1e-9   # numbers equal to a relative tolerance

Why: a refactor promises "no behaviour change"; this shows it over every shipped scenario.
Keys that measure the machine (wall-clock, plan ms, steps/s, file sizes) are ignored.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# Keys whose values depend on the machine or the moment, not on the computation.
MACHINE_KEY = re.compile(r"(_ms$|_per_s$|_time_s$|wall|elapsed|_bytes$|_mb$|timestamp)", re.IGNORECASE)


def run(out_dir: Path) -> int:
    """Run `trajsim run --json` on every scenarios/*.toml into out_dir; return the number that crashed."""
    out_dir.mkdir(parents=True, exist_ok=True)
    crashed = 0
    for scenario in sorted((ROOT / "scenarios").glob("*.toml")):
        target = (out_dir / f"{scenario.stem}.json").resolve()
        relative = str(scenario.relative_to(ROOT))  # the JSON's `path`: the same in any checkout
        cmd = [sys.executable, "-m", "trajsim.cli", "run", relative, "--json", str(target), "--quiet"]
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        (out_dir / f"{scenario.stem}.exit").write_text(f"{proc.returncode}\n{proc.stderr}")
        print(f"{scenario.name}: exit {proc.returncode}", flush=True)
        if proc.returncode not in (0, 1):  # 1 = an expectation failed, still a result
            crashed += 1
    return crashed


def _checkout_relative(value) -> object:
    """A scenario path as `scenarios/<name>` (its folder and name), whichever checkout it was run from."""
    return "/".join(Path(value).parts[-2:]) if isinstance(value, str) else value


def _differences(a, b, path: str, rtol: float = 0.0) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        found = []
        for key in sorted(set(a) | set(b)):
            if MACHINE_KEY.search(str(key)):
                continue
            if key not in a or key not in b:
                found.append(f"{path}/{key}: only in {'B' if key not in a else 'A'}")
                continue
            if key == "path" and _checkout_relative(a[key]) == _checkout_relative(b[key]):
                continue  # the same scenario file, read from another checkout
            found += _differences(a[key], b[key], f"{path}/{key}", rtol)
        return found
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in _differences(x, y, f"{path}[{i}]", rtol)]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b))
    if numbers and rtol > 0 and abs(a - b) <= rtol * max(abs(a), abs(b)):
        return []
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def diff(dir_a: Path, dir_b: Path, rtol: float = 0.0) -> int:
    """Compare two recordings; return 1 if any non-timing value, exit code or file differs (numbers
    by more than `rtol` relative)."""
    found: list[str] = []
    names = sorted({p.name for p in dir_a.glob("*")} | {p.name for p in dir_b.glob("*")})
    for name in names:
        pa, pb = dir_a / name, dir_b / name
        if not pa.exists() or not pb.exists():
            found.append(f"{name}: only in {'B' if not pa.exists() else 'A'}")
        elif name.endswith(".json"):
            found += _differences(json.loads(pa.read_text()), json.loads(pb.read_text()), name, rtol)
        elif name.endswith(".exit"):
            code_a, code_b = pa.read_text().split("\n", 1)[0], pb.read_text().split("\n", 1)[0]
            if code_a != code_b:
                found.append(f"{name}: exit {code_a} != {code_b}")
    for line in found:
        print(line)
    print(f"{len(names)} files compared, {len(found)} differences")
    return 1 if found else 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "run":
        return 1 if run(Path(argv[1])) else 0
    if len(argv) == 3 and argv[0] == "diff":
        return diff(Path(argv[1]), Path(argv[2]))
    if len(argv) == 5 and argv[0] == "diff" and argv[3] == "--rtol":
        return diff(Path(argv[1]), Path(argv[2]), float(argv[4]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
