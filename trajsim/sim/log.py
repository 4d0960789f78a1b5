"""`SimLog`: what one simulated run recorded, as arrays over simulated time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trajsim.trajectory import PiecewisePolynomial

BODY_POSE_DTYPE = np.float32
"""Body poses are logged for the recording only, which Rerun stores as float32 (`Vec3D`,
`Quaternion`): float64 would double the largest arrays of a run (7 x nbody floats per step)
for digits no one sees. Nothing measured reads them; the end effector stays float64."""


def body_pose_arrays(steps: int, nbody: int) -> tuple[np.ndarray, np.ndarray]:
    """Empty (steps, nbody, 3) positions and (steps, nbody, 4) quaternions for a log."""
    return np.empty((steps, nbody, 3), BODY_POSE_DTYPE), np.empty((steps, nbody, 4), BODY_POSE_DTYPE)


POSE_RATE_HZ = 100.0
"""Rate at which the run path keeps body poses (`simulate(pose_rate_hz=)`): the recording's
default pose rate, since body poses are kept for the 3D view only (the viewer animates at display
rate); at 1 kHz every pose would cost 7 x nbody float32 per step (~340 B for a Panda)."""


def kept_pose_rows(n: int, h: float, rate_hz: float | None) -> np.ndarray:
    """The rows of an `n`-row log at step `h` whose body poses are kept: every one for None, else
    every stride-th at about `rate_hz` and the last (as the recording thins them, `pose_rows`)."""
    if rate_hz is None:
        return np.arange(n)
    stride = max(1, int(np.floor(1.0 / (rate_hz * h) + 1e-9)))
    rows = np.arange(0, n, stride)
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def reference_samples(reference, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, qd, qdd) of a `Trajectory` at `times`: what a loop tracks (no jerk computed and
    dropped for a `PiecewisePolynomial`, whose `derivatives` gives the same values)."""
    if isinstance(reference, PiecewisePolynomial):
        q, qd, qdd = reference.derivatives(times, (0, 1, 2))
        return q, qd, qdd
    s = reference.sample(times)
    return s.q, s.qd, s.qdd


def reference_rows(
    ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None, generator, n: int, dof: int, h: float
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray]:
    """(online, q_ref, qd_ref, qdd_ref) for a per-step loop: the sampled reference `ref`, or
    for an online `generator` (`ref` None) rows the loop fills as it steps it, row 0 done here."""
    if ref is not None:
        return False, *ref
    q_ref, qd_ref, qdd_ref = (np.zeros((n, dof)) for _ in range(3))
    q_ref[0], qd_ref[0], qdd_ref[0] = generator.step(h, None)
    return True, q_ref, qd_ref, qdd_ref


MINVAL = 1e-15
"""MuJoCo's mjMINVAL (mjmodel.h), below which `mju_normalize4` returns the unit quaternion."""


def ee_quaternions(ee_mat: np.ndarray, rows: int) -> np.ndarray:
    """(n, 4) end-effector quaternions of the first `rows` logged rotation matrices (n, 9), as
    MuJoCo's `mju_mat2Quat` converts one (engine_util_spatial.c: the largest of w, x, y, z first,
    then normalised), for all rows at once after a loop: calling it row by row costs ~1 us a row,
    a tenth of the step it logs (tests/sim/test_sim.py checks it against MuJoCo's, every branch)."""
    m = ee_mat[:rows].T  # (9, rows)
    quat = np.zeros((4, ee_mat.shape[0]))
    q = quat[:, :rows]
    # mju_mat2Quat's branches in its order: (test, the largest component, the three others from
    # mat entries (a, b, sign of b) as 0.25 (mat[a] +- mat[b]) / largest, and where they go).
    branches = (
        (0, (1, 1, 1), ((7, 5, -1), (2, 6, -1), (3, 1, -1)), (1, 2, 3)),
        (1, (1, -1, -1), ((7, 5, -1), (1, 3, 1), (2, 6, 1)), (0, 2, 3)),
        (2, (-1, 1, -1), ((2, 6, -1), (1, 3, 1), (5, 7, 1)), (0, 1, 3)),
        (3, (-1, -1, 1), ((3, 1, -1), (2, 6, 1), (5, 7, 1)), (0, 1, 2)),
    )
    trace = m[0] + m[4] + m[8]
    tests = (trace > 0, (m[0] > m[4]) & (m[0] > m[8]), m[4] > m[8], np.ones(rows, bool))
    left = np.ones(rows, bool)
    for test, (big, signs, others, where) in zip(tests, branches, strict=True):
        pick = np.flatnonzero(left & test)
        left &= ~test
        sub = m[:, pick]  # only the rows this branch converts
        largest = 0.5 * np.sqrt(1.0 + signs[0] * sub[0] + signs[1] * sub[4] + signs[2] * sub[8])
        q[big, pick] = largest
        for (a, b, sign), i in zip(others, where, strict=True):
            q[i, pick] = 0.25 * (sub[a] + sign * sub[b]) / largest
    norm = np.sqrt((q[0] * q[0] + q[1] * q[1]) + (q[2] * q[2] + q[3] * q[3]))  # mju_normalize4's
    scale = np.where(np.abs(norm - 1.0) > MINVAL, 1.0 / np.where(norm < MINVAL, 1.0, norm), 1.0)
    q *= scale
    q[:, norm < MINVAL] = np.array([[1.0], [0.0], [0.0], [0.0]])
    return quat.T.copy()


def close_loop_log(
    log: dict,
    ee_mat: np.ndarray,
    refs: tuple[np.ndarray, np.ndarray, np.ndarray],
    rows: int,
    diverged_k: int | None,
    divergence: str | None,
) -> dict:
    """The tail every per-step loop (rigid and plant) ends its log with: end-effector quaternions
    from the logged rotation matrices, the reference rows it tracked, where and why it stopped."""
    log.update(ee_quat=ee_quaternions(ee_mat, rows), q_ref=refs[0], qd_ref=refs[1], qdd_ref=refs[2])
    log.update(rows=rows, diverged_k=diverged_k, divergence=divergence)
    return log


@dataclass(frozen=True)
class SimLog:
    """The state of one run at every control step (row k is time `t[k]`).

    Attributes:
        t: simulated time (T,) in s, starting at 0.
        q, qd, qdd: LINK-side joint position (rad), velocity (rad/s) and
            acceleration (rad/s^2, MuJoCo's `data.qacc`), each (T, dof): where the arm
            really is. On an elastic joint (`[plant]` joint_stiffness) the link angle is
            the motor hinge's plus the deflection hinge's; what the controller measured
            (motor side, noise, quantisation) is not logged here.
        q_ref, qd_ref, qdd_ref: the reference the controller was given, (T, dof)
            (for online generators this is what they produced in closed loop).
        tau: torque applied on the MOTOR side after saturation, lag and delay (T, dof) in N m.
        ee_pos: end-effector site position (T, 3) in m, world frame.
        ee_quat: end-effector site orientation (T, 4), unit (w, x, y, z).
        body_pos: every body's world position (P, nbody, 3) at the rows `body_rows`, for
            recordings; float32 (`BODY_POSE_DTYPE`).
        body_quat: every body's world orientation (P, nbody, 4), (w, x, y, z); float32.
        diverged_at: simulated time (s) at which MuJoCo reported instability,
            or None; the log is truncated there.
        divergence: MuJoCo's warning text when it diverged, else None.
        wall_time_s: wall-clock time of the whole loop, reference to log; of runs simulated in
            lockstep (`simulate_many`), this run's share of the batch's, by rows.
        q_motor, qd_motor: MOTOR-side joint position (rad) and velocity (rad/s), (T, dof):
            the motor hinge of an elastic joint (deflection = q - q_motor). `simulate` of a
            rigid arm gives the very arrays `q` and `qd`; None (a log built by hand) means
            the same: a rigid arm, motor and link one.
        body_rows: the rows of `t` the body poses are at (P,), increasing; None: every row
            (P = T). The run path keeps them at `POSE_RATE_HZ` (`kept_pose_rows`).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    tau: np.ndarray
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    diverged_at: float | None
    divergence: str | None
    wall_time_s: float
    q_motor: np.ndarray | None = None
    qd_motor: np.ndarray | None = None
    body_rows: np.ndarray | None = None

    @property
    def steps(self) -> int:
        """Logged samples: the state at t_0 and after each control step, so one more than the
        steps taken (a 2.5 s run at 1 ms: 2501)."""
        return int(self.t.shape[0])

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def steps_per_s(self) -> float:
        """Simulated control steps (samples after the first) per wall-clock second."""
        return max(self.steps - 1, 0) / self.wall_time_s if self.wall_time_s > 0 else float("inf")
