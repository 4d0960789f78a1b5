"""Memory of a run per simulated step: what each planner's result keeps, and the peak RSS.

quickstart (Panda, 7 DOF, 1 kHz) with its settle stretched, run by `trajsim run --json` in
fresh processes: peak RSS with one planner for a short and a long run gives the whole
footprint of a step (kept + transient); the long run with four planners against one gives
what each further planner keeps per step; and the same four with `--rrd`. Target: <= 1 KB
per step per planner for 7 DOF (it was ~1.4 KB, ~1.7 KB with a recording: float64 body poses,
the reference sampled and kept twice; then 900 B kept and a 1.65 KB peak, SPARC's 16x padded FFT
the largest transient; now body poses are kept at the recording's 100 Hz and SPARC's spectrum is
computed by residues: ~620 B kept, a ~0.9 KB peak). The bytes a `PlannerResult` holds are counted exactly
too, in this process, array by array.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHORT_S, LONG_S, TIMESTEP_S, MOVE_S = 0.5, 60.5, 1e-3, 2.0  # settles; quickstart moves for 2 s
# LONG_S: 60,000 steps more than the short run: their peaks differ by ~50 MB, far above a run's noise.
# The child's own peak: Linux's VmHWM belongs to the process's memory map, which exec replaces.
# Not ru_maxrss: on Linux a child reports at least its parent's RSS at fork (the fork copies the
# parent's map, and exec keeps its high-water mark), so under `make bench`, whose process had
# grown past 300 MB, the short and the long run read the same peak and the bench printed 0 B.
CHILD = """
import resource, sys
from trajsim.cli import main
code = main(sys.argv[1:])
try:
    status = open("/proc/self/status").read()
    peak_kb = int(status.split("VmHWM:")[1].split()[0])
except (OSError, IndexError):  # not Linux: ru_maxrss (kB here too; bytes on macOS, not supported)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print("MAXRSS_KB", peak_kb, file=sys.stderr)
sys.exit(code)
"""


def _scenario(folder: Path, settle_s: float) -> Path:
    text = (ROOT / "scenarios" / "quickstart.toml").read_text()
    path = folder / f"quickstart_settle_{settle_s:g}.toml"
    path.write_text(re.sub(r"(?m)^settle = [0-9.]+", f"settle = {settle_s}", text))
    return path


def _peak_rss_bytes(scenario: Path, planners: list[str], rrd: bool = False) -> int:
    out = scenario.with_suffix(".json")
    args = ["run", str(scenario), "--quiet", "--json", str(out)]
    if rrd:
        args += ["--rrd", str(scenario.with_suffix(".rrd"))]
    for name in planners:
        args += ["--planner", name]
    done = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True, cwd=ROOT)
    found = re.search(r"MAXRSS_KB (\d+)", done.stderr)
    if found is None:
        raise RuntimeError(f"trajsim run failed: {done.stderr[-2000:]}")
    return int(found.group(1)) * 1024


def _kept_bytes(result) -> int:
    """Bytes of the distinct numpy buffers a PlannerResult holds (shared arrays counted once)."""
    buffers: dict[int, int] = {}

    def walk(obj) -> None:
        if isinstance(obj, np.ndarray):
            base = obj
            while isinstance(base.base, np.ndarray):
                base = base.base
            buffers[id(base)] = base.nbytes
        elif hasattr(obj, "__dataclass_fields__"):
            for name in obj.__dataclass_fields__:
                walk(getattr(obj, name))

    walk(result)
    return sum(buffers.values())


def main() -> dict:
    from trajsim.pipeline.run import run_scenario
    from trajsim.scenario.parse import load_scenario

    steps = round((LONG_S - SHORT_S) / TIMESTEP_S)  # the long run's extra steps
    long_steps = round((MOVE_S + LONG_S) / TIMESTEP_S) + 1
    with tempfile.TemporaryDirectory() as tmp:
        short, long = _scenario(Path(tmp), SHORT_S), _scenario(Path(tmp), LONG_S)
        one = ["quintic"]
        rss_short = _peak_rss_bytes(short, one)
        rss_long = _peak_rss_bytes(long, one)
        rss_long4 = _peak_rss_bytes(long, [])  # all four planners
        rss_rrd = [_peak_rss_bytes(s, [], rrd=True) for s in (short, long)]
        _, result = run_scenario(load_scenario(long), only=one)
    log_steps = result.planners["quintic"].log.steps
    out = {
        "kept_bytes_per_step_per_planner": _kept_bytes(result.planners["quintic"]) / log_steps,
        "peak_rss_bytes_per_step_one_planner": (rss_long - rss_short) / steps,
        "peak_rss_bytes_per_step_per_further_planner": (rss_long4 - rss_long) / (3 * long_steps),
        "peak_rss_mb_four_planners": rss_long4 / 1e6,
        "peak_rss_bytes_per_step_per_planner_with_rrd": (rss_rrd[1] - rss_rrd[0]) / (4 * steps),
    }
    print(f"kept by one planner's result: {out['kept_bytes_per_step_per_planner']:.0f} B per step "
          "(target <= 1024)")  # fmt: skip
    print(f"peak RSS per step: {out['peak_rss_bytes_per_step_one_planner']:.0f} B for one planner "
          f"(kept + transient), {out['peak_rss_bytes_per_step_per_further_planner']:.0f} B per further "
          f"planner; {out['peak_rss_mb_four_planners']:.0f} MB for 4 planners "
          f"x {MOVE_S + LONG_S:g} s")  # fmt: skip
    print(f"with --rrd: {out['peak_rss_bytes_per_step_per_planner_with_rrd']:.0f} B per step per planner "
          "(4 planners; what writing the recording adds)")  # fmt: skip
    return out


if __name__ == "__main__":
    main()
