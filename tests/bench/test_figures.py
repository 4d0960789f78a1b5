"""`trajsim bench`'s figures: a Cartesian scenario's show end-effector errors, not joint tracking.

For a pose reference the joint reference is the IK's, so the joint tracking RMS is ~1e-15 rad
by construction; the bars and the per-planner error plot must carry the end-effector position
(m) and orientation (rad) errors, the same numbers the metrics hold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _helpers import tiny_scenario

from trajsim.bench import figures
from trajsim.bench.figures import bar_panels, ee_error_series, is_cartesian, scenario_figures
from trajsim.pipeline.run import run_scenario
from trajsim.scenario.parse import load_scenario

# Soft gains on a short move: errors of ~1e-3, far above arccos's resolution in the metrics.
CARTESIAN = """
name = "tiny cartesian"
[robot]
model = "panda"
home = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
[sim]
timestep = 0.002
settle = 0.05
[controller]
kind = "computed_torque"
kp = 25.0
kd = 10.0
[task]
space = "cartesian"
waypoints = [[0.30702, 0.0, 0.59027, 0.0, 0.92396, -0.3825, 0.0],
             [0.35702, 0.03, 0.59027, 0.0, 0.9238, 0.3829, 0.0]]
times = [0.0, 0.3]
[[planners]]
kind = "cartesian_linear"
"""


def _run(tmp_path: Path, text: str, name: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return run_scenario(load_scenario(path))


@pytest.fixture(scope="module")
def cartesian(tmp_path_factory: pytest.TempPathFactory):
    return _run(tmp_path_factory.mktemp("cartesian"), CARTESIAN, "cartesian")


def test_cartesian_bars_are_the_end_effector_errors(cartesian) -> None:
    _, result = cartesian
    metrics = result.planners["cartesian_linear"].metrics
    assert is_cartesian(result) and metrics.tracking_rms_rad < 1e-9  # the IK's reference, tracked exactly
    (position, [position_m]), (orientation, [orientation_rad]), *rest = bar_panels(result)
    assert position == "end-effector position error RMS (m)" and position_m == metrics.ee_position_rms_m
    assert orientation == "end-effector orientation error RMS (rad)"
    assert orientation_rad == metrics.ee_orientation_rms_rad
    assert position_m > 1e-5 and orientation_rad > 1e-5  # soft gains: errors a figure can show
    assert all("tracking" not in title for title, _ in rest)


def test_ee_error_series_is_what_the_metrics_average(cartesian) -> None:
    """Its RMS is the metrics' RMS (computed there by arccos of the quaternion dot product, here by
    the rotation's log): two routes to the same numbers."""
    _, result = cartesian
    planner = result.planners["cartesian_linear"]
    t, position_m, orientation_rad = ee_error_series(planner)
    assert t.shape == position_m.shape == orientation_rad.shape == planner.log.t.shape
    np.testing.assert_allclose(np.sqrt(np.mean(position_m**2)), planner.metrics.ee_position_rms_m, rtol=1e-9)
    np.testing.assert_allclose(np.sqrt(np.mean(orientation_rad**2)), planner.metrics.ee_orientation_rms_rad,
                               rtol=1e-6)  # fmt: skip


@pytest.fixture
def no_frames(monkeypatch: pytest.MonkeyPatch) -> None:
    """Skip the rendered frame strips (seconds of software GL; not what these tests look at)."""
    monkeypatch.setattr(figures, "frame_strip", lambda *args: False)


def test_figures_of_a_cartesian_scenario_include_the_error_plot(cartesian, tmp_path: Path, no_frames) -> None:
    robot, result = cartesian
    written = scenario_figures(tmp_path, "tiny", robot, result)
    assert "tiny/cartesian_linear_ee_error.png" in written
    assert (tmp_path / "tiny" / "cartesian_linear_ee_error.png").stat().st_size > 5000


def test_joint_scenario_bars_keep_joint_tracking(tmp_path: Path, no_frames) -> None:
    text = tiny_scenario("tiny joint", planners='[[planners]]\nkind = "quintic"')
    robot, result = _run(tmp_path, text, "joint")
    assert not is_cartesian(result)
    (title, [value]), *_ = bar_panels(result)
    assert title == "tracking RMS (rad)" and value == result.planners["quintic"].metrics.tracking_rms_rad
    written = scenario_figures(tmp_path, "joint", robot, result)
    assert not any(w.endswith("_ee_error.png") for w in written)
