"""Shared test helpers: the repository root, polynomial/spline checks, recordings checked by the rerun CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

from trajsim.limits import JointLimits
from trajsim.planners.double_s import _sync as sync_
from trajsim.planners.double_s.jerk_limited import double_s
from trajsim.task import JointTask
from trajsim.trajectory import PiecewisePolynomial

ROOT = Path(__file__).resolve().parent.parent  # the repository: scenarios/, docs/, trajsim/robots/


def one_sided(traj: PiecewisePolynomial, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Left and right limits of the `order`-th derivative at every interior breakpoint, (m - 1, dof).

    The left limit evaluates piece i - 1 at its right end, the right limit piece
    i at its left end, each with numpy's polyval (not the planner's formulas).
    """
    pp = traj.derivative_ppoly(order)
    x, c = pp.x, pp.c
    h = np.diff(x)
    left = np.array([[np.polyval(c[:, i - 1, j], h[i - 1]) for j in range(c.shape[2])]
                     for i in range(1, x.size - 1)])
    right = np.array([[np.polyval(c[:, i, j], 0.0) for j in range(c.shape[2])]
                      for i in range(1, x.size - 1)])
    return left.reshape(-1, traj.dof), right.reshape(-1, traj.dof)


def assert_continuous(traj: PiecewisePolynomial, order: int, rtol: float = 1e-9) -> None:
    """The `order`-th derivative has equal left and right limits at every breakpoint."""
    left, right = one_sided(traj, order)
    scale = 1.0 + np.abs(traj.peak(order)).max()
    np.testing.assert_allclose(left, right, rtol=0, atol=rtol * scale)


def assert_derivatives_match_fd(traj: PiecewisePolynomial, rng: np.random.Generator) -> None:
    """Each derivative column agrees with a central difference of the column before it."""
    x = traj.breakpoints
    i = rng.integers(0, x.size - 1, size=20)
    w = rng.uniform(0.2, 0.8, size=20)
    t = x[i] + w * (x[i + 1] - x[i])  # interior of a piece, away from kinks
    h = 1e-5 * np.min(np.diff(x))  # relative to the piece length, so long durations work too
    s, sp, sm = traj.sample(t), traj.sample(t + h), traj.sample(t - h)
    for lo, hi in (("q", "qd"), ("qd", "qdd"), ("qdd", "qddd")):
        fd = (getattr(sp, lo) - getattr(sm, lo)) / (2 * h)
        scale = 1.0 + np.abs(getattr(s, hi)).max()
        np.testing.assert_allclose(fd, getattr(s, hi), rtol=0, atol=1e-5 * scale)


def dense_peak(traj: PiecewisePolynomial, order: int, n: int = 20001) -> np.ndarray:
    """max |derivative| per joint over a dense grid (plus every breakpoint's one-sided values)."""
    t = np.linspace(traj.start, traj.duration, n)
    vals = np.abs(traj.sample(t).derivative(order)).max(axis=0)
    if order > 0:
        left, right = one_sided(traj, order)
        if left.size:
            vals = np.maximum(vals, np.abs(np.concatenate([left, right])).max(axis=0))
    return vals


@st.composite
def joint_tasks(draw, min_points: int = 2, max_points: int = 8, max_dof: int = 4) -> JointTask:
    """Random waypoints (rad) at random strictly increasing times from 0 (s)."""
    n = draw(st.integers(min_points, max_points))
    dof = draw(st.integers(1, max_dof))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    wp = rng.uniform(-2.0, 2.0, size=(n, dof))
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 3.0, size=n - 1))])
    return JointTask(wp, times)

RERUN_CLI = Path(sys.executable).with_name("rerun")


TINY_SCENARIO = """
name = "{name}"
[robot]
model = "planar2"
[sim]
timestep = 0.002
settle = 0.02
[task]
waypoints = [[0.0, 0.0], [{goal}, 0.2]]
times = [0.0, 0.15]
{planners}
"""
QUINTIC_AND_CUBIC = '[[planners]]\nkind = "quintic"\n[[planners]]\nkind = "cubic"'


def tiny_scenario(name: str, goal: float = 0.3, planners: str = QUINTIC_AND_CUBIC, extra: str = "") -> str:
    """A 0.15 s planar2 move, the tests' smallest scenario: `planners` as TOML tables, `extra` after."""
    return TINY_SCENARIO.format(name=name, goal=goal, planners=planners) + extra


def _rrd(command: str, path: Path, *options: str) -> str:
    """Output (stdout and stderr) of `rerun rrd COMMAND PATH`, which must succeed (analytics off: CI set)."""
    out = subprocess.run([str(RERUN_CLI), "rrd", command, *options, str(path)], capture_output=True,
                         text=True, env={**os.environ, "CI": "1"}, check=False, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return out.stdout + out.stderr


def verify_rrd(path: Path) -> None:
    """`rerun rrd verify` accepts the file."""
    assert "without error" in _rrd("verify", path)


def rrd_summary(path: Path) -> str:
    """`rerun rrd print -v`: the file's stores, chunks and commands, one line each."""
    return _rrd("print", path, "-v")


def metrics_with(**values: object):
    """A complete `Metrics` of zeros (no violation), with some values set; a key's dots (written
    as `__`) reach into violations, e.g. ``violations__simulation__torque__samples=3``."""
    from trajsim.limits import KINDS
    from trajsim.metrics.compute import METRIC_KEYS, VIOLATION_FIELDS
    from trajsim.results import Metrics

    def none_over() -> dict:
        return {kind: dict.fromkeys(VIOLATION_FIELDS, 0.0) | {"samples": 0} for kind in KINDS}

    data: dict = dict.fromkeys(METRIC_KEYS, 0.0)
    data["violations"] = {"reference": none_over(), "simulation": none_over()}
    for key, value in values.items():
        *path, last = key.split("__")
        table = data
        for part in path:
            table = table[part]
        table[last] = value
    return Metrics.from_dict(data)


def assert_scalar_matches_batch(task: JointTask, lim: JointLimits, duration: float | None) -> None:
    """`double_s` on its scalar paths against the batch path (the scalar ones switched off): the
    same duration to 1e-9 and the same q, qd, qdd to 1e-8 of their scale."""
    got = double_s(task, lim, duration=duration)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(sync_, "SCALAR_MAX_ROWS", 0)
        want = double_s(task, lim, duration=duration)
    assert got.duration == pytest.approx(want.duration, rel=1e-9)
    t = np.linspace(0.0, min(got.duration, want.duration), 201)  # past its end a trajectory rests
    a, b = got.sample(t), want.sample(t)
    scale = 1.0 + np.abs(task.waypoints[-1] - task.waypoints[0]).max()
    for order, (x, y) in enumerate(((a.q, b.q), (a.qd, b.qd), (a.qdd, b.qdd))):
        ref = np.abs(y).max() + (scale if order == 0 else 1e-300)
        np.testing.assert_allclose(x, y, rtol=0.0, atol=1e-8 * ref)


def ruckig_duration(q0, q1, v0, v1, vm, am, jm) -> float:
    """ruckig's time-optimal duration (s) from (q0, v0) to (q1, v1), boundary accelerations zero."""
    import ruckig  # a peer extra: imported only by the tests that compare against it

    n = np.size(q0)
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = q0, q1
    inp.current_velocity, inp.target_velocity = v0, v1
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vm, am, jm
    traj = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj.duration
