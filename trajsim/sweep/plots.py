"""PNG plots of a sweep: the distribution of each main metric per planner (box plots)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from trajsim.sweep.db import SweepDB

PLOTTED = (
    "tracking_rms_rad",
    "tracking_max_rad",
    "peak_jerk_ref_rad_s3",
    "peak_jerk_sim_rad_s3",
    "isj_ref",
    "ldlj_ref",
    "residual_vibration_rad",
    "settling_time_s",
)


def distribution_plots(db_path: Path, out: Path, metrics: Iterable[str] = ()) -> list[Path]:
    """One box plot per metric (all planners side by side) in `out/`, `PLOTTED` and `metrics` (those
    the scenario's `[expect]` names); returns the files."""
    db = SweepDB(db_path)
    rows = list(db.rows())
    db.close()
    planners = sorted({r["planner"] for r in rows})
    written = []
    for key in dict.fromkeys([*PLOTTED, *metrics]):
        data = [[r[key] for r in rows if r["planner"] == p and r[key] is not None] for p in planners]
        if not any(data):
            continue
        fig, ax = plt.subplots(figsize=(1.2 * len(planners) + 2, 3.2), constrained_layout=True)
        ax.boxplot([d or [float("nan")] for d in data], tick_labels=planners, showfliers=True)
        ax.set_title(f"{key} over {len({r['trial'] for r in rows})} trials", fontsize=9)
        if key != "ldlj_ref" and all(v > 0 for d in data for v in d):
            ax.set_yscale("log")
        path = out / f"{key}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    return written
