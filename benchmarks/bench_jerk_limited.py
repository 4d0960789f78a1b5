"""double_s against ruckig (planning time) and toppra (duration, limit overshoot) on Panda problems."""

from __future__ import annotations

import itertools
import time

import numpy as np
import ruckig

from trajsim.planners import registry
from trajsim.planners.double_s.jerk_limited import batch_sync_durations, double_s
from trajsim.robot_spec import find_robot
from trajsim.task import JointTask


def _problems(rng: np.random.Generator, n: int, lim, moving: bool):
    lo, hi = lim.position_lower + 0.3, lim.position_upper - 0.3
    q0, q1 = rng.uniform(lo, hi, (2, n, lim.dof))
    scale = 0.3 if moving else 0.0
    v0, v1 = rng.uniform(-scale, scale, (2, n, lim.dof)) * lim.velocity
    return q0, q1, v0, v1


def _short_fast(rng: np.random.Generator, n: int, lim):
    """Displacements up to what the boundary velocity changes alone cover, velocities up to the limit."""
    v0, v1 = rng.uniform(-1.0, 1.0, (2, n, lim.dof)) * lim.velocity
    a, j = lim.acceleration, lim.jerk
    w = np.maximum(np.abs(v0), np.abs(v1)) * j / a**2
    d = rng.uniform(-1.0, 1.0, (n, lim.dof)) * (w * w + 2.0 * w) * a**3 / j**2
    q0 = rng.uniform(lim.position_lower + 0.3, lim.position_upper - 0.3, (n, lim.dof))
    return q0, q0 + d, v0, v1


def _ruckig_call(r, inp, traj, q0, q1, v0, v1) -> float:
    inp.current_position, inp.target_position = q0, q1
    inp.current_velocity, inp.target_velocity = v0, v1
    r.calculate(inp, traj)
    return traj.duration


def _call_times(calls_a, calls_b, repeats: int = 5) -> tuple[float, float]:
    """Mean over problems of each call's fastest of `repeats` runs (s), for peers a and b.

    The machine is shared: each call's best run, rather than the best of whole blocks, keeps
    the ratio steadier under other load; the same rule for both. Each repeat runs all of a's
    calls, then all of b's, so neither runs with its caches cold from the other.
    """
    best = [np.full(len(calls_a), np.inf), np.full(len(calls_b), np.inf)]
    for _ in range(repeats):
        for calls, out in zip((calls_a, calls_b), best, strict=True):
            for i, call in enumerate(calls):
                t = time.perf_counter()
                call()
                out[i] = min(out[i], time.perf_counter() - t)
    return float(best[0].mean()), float(best[1].mean())


def main() -> dict:
    rng = np.random.default_rng(0)
    lim = find_robot("panda").limits
    dof = lim.dof
    q0, q1, v0, v1 = _problems(rng, 10_000, lim, moving=True)
    r, inp, traj = ruckig.Ruckig(dof), ruckig.InputParameter(dof), ruckig.Trajectory(dof)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = lim.velocity, lim.acceleration, lim.jerk

    n_one = 200
    tasks = [JointTask(np.stack([q0[i], q1[i]]), velocities=np.stack([v0[i], v1[i]])) for i in range(n_one)]
    ref = np.array([_ruckig_call(r, inp, traj, q0[i], q1[i], v0[i], v1[i]) for i in range(n_one)])
    mine = np.array([double_s(task, lim).duration for task in tasks])
    ruckig_one_s, double_s_one_s = _call_times(
        [lambda i=i: _ruckig_call(r, inp, traj, q0[i], q1[i], v0[i], v1[i]) for i in range(n_one)],
        [lambda task=task: double_s(task, lim) for task in tasks],
    )
    # Rest to rest (the closed forms of `double_s._scalar`), same rule for both peers. The moving
    # problems above take `double_s._scalar_moving` where every joint's move is far, else the batch.
    zero7 = np.zeros(dof)
    rest_tasks = [JointTask(np.stack([q0[i], q1[i]])) for i in range(n_one)]
    rest_ref = np.array([_ruckig_call(r, inp, traj, q0[i], q1[i], zero7, zero7) for i in range(n_one)])
    rest_mine = np.array([double_s(task, lim).duration for task in rest_tasks])
    ruckig_rest_s, double_s_rest_s = _call_times(
        [lambda i=i: _ruckig_call(r, inp, traj, q0[i], q1[i], zero7, zero7) for i in range(n_one)],
        [lambda task=task: double_s(task, lim) for task in rest_tasks],
    )
    batch_per_problem_s = np.inf
    for _ in range(3):
        t = time.perf_counter()
        batch = batch_sync_durations(q0, q1, v0, v1, lim.velocity, lim.acceleration, lim.jerk)
        batch_per_problem_s = min(batch_per_problem_s, (time.perf_counter() - t) / q0.shape[0])
    # Exactness over the whole batch, not just the timed calls: ruckig's answer for every problem.
    ref_all = np.array([_ruckig_call(r, inp, traj, q0[i], q1[i], v0[i], v1[i]) for i in range(q0.shape[0])])
    agree = float(np.max(np.abs(batch - ref_all) / ref_all))
    # Issue 4's regime: short moves between fast boundary states, where durations between the
    # cruise profiles' reach need sub-limit acceleration plateaus (and blocked intervals abound).
    s0, s1, w0, w1 = _short_fast(np.random.default_rng(1), 2000, lim)
    short = batch_sync_durations(s0, s1, w0, w1, lim.velocity, lim.acceleration, lim.jerk)
    ref_short = np.array([_ruckig_call(r, inp, traj, s0[i], s1[i], w0[i], w1[i]) for i in range(s0.shape[0])])
    agree_short = float(np.max(np.abs(short - ref_short) / ref_short))

    # toppra vs double_s, rest to rest on the same straight paths
    p0, p1, _, _ = _problems(rng, 20, lim, moving=False)
    ratios, overshoot_v, overshoot_a = [], [], []
    toppra = registry.get("toppra").factory
    for a, b in zip(p0, p1, strict=True):
        task = JointTask(np.stack([a, b]))
        tp, ds = toppra(task, lim), double_s(task, lim)
        ratios.append(tp.duration / ds.duration)
        overshoot_v.append(float(np.max(tp.peak(1) / lim.velocity)) - 1.0)
        overshoot_a.append(float(np.max(tp.peak(2) / lim.acceleration)) - 1.0)

    # Issue 18: via_velocities = "optimal" through 10 waypoints x 7 DOF, against ruckig stopping
    # at each (its free version has no waypoints: 9 calls), same waypoints, best of 5 each.
    wp10 = rng.uniform(lim.position_lower + 0.3, lim.position_upper - 0.3, (10, dof))
    zero = np.zeros(dof)
    optimal_s = ruckig_stop_s = np.inf
    for _ in range(5):
        t = time.perf_counter()
        double_s(JointTask(wp10), lim, via_velocities="optimal")
        optimal_s = min(optimal_s, time.perf_counter() - t)
        t = time.perf_counter()
        for a, b in itertools.pairwise(wp10):
            _ruckig_call(r, inp, traj, a, b, zero, zero)
        ruckig_stop_s = min(ruckig_stop_s, time.perf_counter() - t)

    out = {
        "double_s_optimal_10x7_ms": optimal_s * 1e3,
        "ruckig_stopping_10x7_ms": ruckig_stop_s * 1e3,
        "ruckig_one_call_us": ruckig_one_s * 1e6,
        "double_s_one_call_us": double_s_one_s * 1e6,
        "double_s_batch_per_problem_us": batch_per_problem_s * 1e6,
        "one_call_ratio_double_s_over_ruckig": double_s_one_s / ruckig_one_s,
        "ruckig_rest_to_rest_call_us": ruckig_rest_s * 1e6,
        "double_s_rest_to_rest_call_us": double_s_rest_s * 1e6,
        "rest_to_rest_ratio_double_s_over_ruckig": double_s_rest_s / ruckig_rest_s,
        "max_rel_duration_difference_rest_to_rest": float(np.max(np.abs(rest_mine - rest_ref) / rest_ref)),
        "batch_throughput_over_ruckig_rate": ruckig_one_s / batch_per_problem_s,
        "max_rel_duration_difference_vs_ruckig": agree,
        "max_rel_duration_difference_one_call": float(np.max(np.abs(mine - ref) / ref)),
        "max_rel_duration_difference_short_fast": agree_short,
        "toppra_over_double_s_duration_median": float(np.median(ratios)),
        "toppra_worst_velocity_overshoot": float(max(overshoot_v)),
        "toppra_worst_acceleration_overshoot": float(max(overshoot_a)),
    }
    ratio = out["one_call_ratio_double_s_over_ruckig"]
    print(f"7-DOF planning, moving boundaries: ruckig {out['ruckig_one_call_us']:.1f} us/call, double_s "
          f"{out['double_s_one_call_us']:.0f} us/call (ratio {ratio:.1f}x, target 20x)")
    print(f"7-DOF planning, rest to rest: ruckig {out['ruckig_rest_to_rest_call_us']:.1f} us/call, double_s "
          f"{out['double_s_rest_to_rest_call_us']:.0f} us/call "
          f"(ratio {out['rest_to_rest_ratio_double_s_over_ruckig']:.1f}x, target 20x); max rel. duration "
          f"difference {out['max_rel_duration_difference_rest_to_rest']:.1e}")
    print(f"double_s batch of 10^4 (durations): {out['double_s_batch_per_problem_us']:.1f} us/problem, "
          f"{out['batch_throughput_over_ruckig_rate']:.2f}x ruckig's one-call rate; "
          f"max rel. duration difference over all 10^4 {agree:.1e}")
    print(f"double_s via_velocities='optimal', 10 waypoints x 7 DOF: {out['double_s_optimal_10x7_ms']:.0f} "
          f"ms (target 50 ms); ruckig stopping at each: {out['ruckig_stopping_10x7_ms']:.2f} ms")
    print(f"short moves between fast states (2000 problems): max rel. duration difference {agree_short:.1e}")
    print(f"toppra / double_s duration (median of 20): {out['toppra_over_double_s_duration_median']:.3f}; "
          f"toppra overshoot: velocity {out['toppra_worst_velocity_overshoot']:+.2%}, "
          f"acceleration {out['toppra_worst_acceleration_overshoot']:+.2%} (jerk unlimited)")
    return out


if __name__ == "__main__":
    main()
