"""The robot's acceptance check against hand-computed differences and libfranka's documented rules."""

from __future__ import annotations

import numpy as np
import pytest

from trajsim.interface.accept import (
    ACCEPTED,
    check_command,
    check_reference_limits,
    check_torque,
    cycle_times,
)
from trajsim.robot_spec import find_robot

PANDA = find_robot("panda")
UR5E = find_robot("ur5e")
NAMES = PANDA.joint_names
HOME = PANDA.home
DT = 1e-3
GOAL = HOME + np.array([1.0, 0.385, 0.5, 0.556, 0.4, 0.529, -0.685])
T = 1.0


def quintic(t: np.ndarray) -> np.ndarray:
    s = t / T
    return HOME + (GOAL - HOME) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]


def stream_1khz() -> np.ndarray:
    return np.arange(int(T * 1000) + 1) * DT


def linear_100hz() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic's 100 Hz waypoints, linearly interpolated to 1 kHz (a client's upsampling)."""
    t_wp = np.arange(101) * 0.01
    wp = quintic(t_wp)
    t = stream_1khz()
    q = np.column_stack([np.interp(t, t_wp, wp[:, j]) for j in range(7)])
    return q, t_wp, wp


@pytest.mark.parametrize("name", ["fer", "fr3", "fr3_si59"])
def test_quintic_of_the_move_is_accepted(name: str) -> None:
    verdict = check_command(quintic(stream_1khz()), PANDA.interfaces[name], NAMES, start=HOME)
    assert verdict.result == ACCEPTED and verdict.samples == 1001


@pytest.mark.parametrize("name", ["fr3", "fr3_si59"])
def test_100hz_waypoints_linearly_interpolated_are_rejected_at_the_first_knot_whose_jerk_breaks(
    name: str,
) -> None:
    """Between knots the 1 kHz command moves at the segment's constant velocity; across knot k
    the velocity steps by dv = (wp[k+1] - 2 wp[k] + wp[k-1]) / 0.01, so the differenced
    acceleration is dv / dt on one cycle and the jerk dv / dt^2: the robot's jerk check (5000 on
    the FR3) fails first at the first knot where |dv| / dt^2 > 5000, one cycle after it."""
    profile = PANDA.interfaces[name]
    q, t_wp, wp = linear_100hz()
    verdict = check_command(q, profile, NAMES, start=HOME)
    seg_v = np.diff(wp, axis=0) / 0.01
    dv = np.diff(np.vstack([np.zeros((1, 7)), seg_v]), axis=0)  # at knots 0 (from rest) .. 99
    jerk = dv / DT**2
    # the acceleration dv / dt stays under 10 where the jerk first breaks 5000 (dv < 5e-3 rad/s)
    k, j = np.argwhere(np.abs(jerk) > 5000.0)[0]
    assert verdict.result == "joint_motion_generator_acceleration_discontinuity"
    assert verdict.joint == NAMES[j] and verdict.quantity == "jerk"
    assert verdict.time_s == pytest.approx(t_wp[k] + DT, abs=1e-12)
    assert verdict.value == pytest.approx(jerk[k, j], rel=1e-6)
    assert verdict.limit == 5000.0


def test_a_velocity_step_from_rest_is_a_velocity_discontinuity_of_dv_over_dt() -> None:
    """Moving off at 1 rad/s from rest: a = 1 / 1e-3 = 1000 rad/s^2 on the first cycle, over
    FR3's 10: libfranka's name for an acceleration beyond its limit."""
    q = np.repeat(HOME[None], 50, axis=0)
    q[:, 0] += np.arange(50) * DT * 1.0
    verdict = check_command(q, PANDA.interfaces["fr3"], NAMES, start=HOME)
    assert verdict.result == "joint_motion_generator_velocity_discontinuity"
    assert (verdict.joint, verdict.quantity, verdict.time_s) == ("joint1", "acceleration", DT)
    assert verdict.value == pytest.approx(1000.0, rel=1e-9)


def test_ending_in_motion_breaks_the_end_condition() -> None:
    """A command that stops at 0.5 rad/s: the robot holds the last command, so the velocity drops
    by 0.5 in one cycle, a = -500 rad/s^2 right after the end."""
    n = 200
    t = np.arange(n) * DT
    # from rest with a = 5 rad/s^2 (within limits), up to 0.5 rad/s at t = 0.1 s, then constant
    v = np.minimum(5.0 * t, 0.5)
    q = np.repeat(HOME[None], n, axis=0)
    q[:, 0] += np.concatenate([[0.0], np.cumsum(v[1:] * DT)])
    verdict = check_command(q, PANDA.interfaces["fr3"], NAMES, start=HOME)
    assert verdict.result == "joint_motion_generator_velocity_discontinuity"
    assert verdict.time_s == pytest.approx(n * DT, abs=1e-12)  # the cycle after the last command
    assert verdict.value == pytest.approx(-0.5 / DT, rel=1e-6)


def test_a_start_away_from_the_robot_is_start_pose_invalid() -> None:
    q = quintic(stream_1khz()) + 0.01
    verdict = check_command(q, PANDA.interfaces["fer"], NAMES, start=HOME)
    assert verdict.result == "joint_position_motion_generator_start_pose_invalid"
    assert verdict.time_s == 0.0


def test_position_limit_of_the_profile_not_of_the_model() -> None:
    """joint1 to 2.8 rad: inside the Panda's 2.8973, beyond the FR3's 2.7437
    (control-parameters-joint-fr3.csv)."""
    t = np.arange(3001) * DT
    s = t / 3.0
    q = np.repeat(HOME[None], t.size, axis=0)
    q[:, 0] = 2.8 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    assert check_command(q, PANDA.interfaces["fer"], NAMES, start=HOME).accepted
    verdict = check_command(q, PANDA.interfaces["fr3"], NAMES, start=HOME)
    assert verdict.result == "joint_motion_generator_position_limits_violation"
    assert verdict.limit == 2.7437 and verdict.value > 2.7437


def test_position_dependent_velocity_limit_of_system_image_5_9() -> None:
    """dq_max(q) = min(2.62, max(0, -0.6599 + sqrt(2 * 6.0 * (2.9007 - q)))) for joint1
    (frankarobotics/docs): 1.91 rad/s at q = 2.35 rad. A move of joint1 from 1.6 to 2.6 rad in
    0.8 s peaks at 2.34 rad/s (allowed by the constant 2.62) and still runs faster than the
    bound on its way out: the newer profile rejects it, the older one accepts it."""
    t = np.arange(801) * DT
    s = t / 0.8
    q = np.repeat(HOME[None], t.size, axis=0)
    q[:, 0] = 1.6 + 1.0 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    start = q[0]
    assert check_command(q, PANDA.interfaces["fr3"], NAMES, start=start).accepted
    verdict = check_command(q, PANDA.interfaces["fr3_si59"], NAMES, start=start)
    assert verdict.result == "joint_motion_generator_velocity_limits_violation"
    k = round(verdict.time_s / DT)
    q_from = q[k - 1, 0]  # the bound at the pose the step starts from
    hand = min(2.62, max(0.0, -0.6599 + np.sqrt(max(0.0, 2 * 6.0 * (2.9007 - q_from)))))
    assert verdict.limit == pytest.approx(hand, rel=1e-12)
    assert verdict.value == pytest.approx((q[k, 0] - q[k - 1, 0]) / DT, rel=1e-12) and verdict.value > hand


def test_ur_servoj_ignores_a_target_beyond_20_rad_s_and_stops_on_one_beyond_the_speed_limit() -> None:
    profile = UR5E.interfaces["servoj"]
    names, home = UR5E.joint_names, UR5E.home
    jump = np.repeat(home[None], 10, axis=0)
    jump[5:, 2] += 0.05  # 0.05 rad in one 2 ms cycle: 25 rad/s implied
    verdict = check_command(jump, profile, names, start=home)
    assert (verdict.result, verdict.joint, verdict.time_s) == ("servoj_target_ignored", "joint3", 5 * 0.002)
    assert verdict.value == pytest.approx(25.0) and verdict.limit == 20.0
    fast = np.repeat(home[None], 10, axis=0)
    fast[5:, 2] += 0.01  # 5 rad/s implied: not ignored, beyond 180 deg/s
    verdict = check_command(fast, profile, names, start=home)
    assert verdict.result == "C204A3_invalid_setpoints" and verdict.limit == pytest.approx(np.pi)


def test_torque_rate_rule() -> None:
    """(tau_k - tau_{k-1}) / 1 ms within 1000 N m/s: 0.9 N m per cycle passes, 1.1 does not."""
    profile = PANDA.interfaces["fer"]
    ramp = np.outer(np.arange(20) * 0.9, np.ones(7))
    assert check_torque(ramp, profile, NAMES).accepted
    ramp[10:, 3] += 0.2  # that cycle steps 1.1 N m: 1100 N m/s
    verdict = check_torque(ramp, profile, NAMES)
    assert (verdict.result, verdict.joint, verdict.time_s) == (
        "controller_torque_discontinuity",
        "joint4",
        0.01,
    )
    assert verdict.value == pytest.approx(1100.0)


def test_cycle_times_reach_the_end_in_whole_cycles() -> None:
    t = cycle_times(0.0105, 1000.0)
    assert t.size == 12 and t[-1] == 0.0105 and np.allclose(np.diff(t[:-1]), 1e-3)


def test_a_jump_down_is_a_velocity_violation_at_its_cycle_against_the_lower_limit() -> None:
    """joint2 steps down 0.01 rad at cycle 5: v = -0.01 / 1 ms = -10 rad/s at t = 5 ms, beyond
    -2.175. The acceleration and jerk break at the same cycle; velocity is listed before them, so
    it is the verdict, and its limit is the bound it broke, the lower one."""
    profile = PANDA.interfaces["fer"]
    q = np.repeat(HOME[None], 20, axis=0)
    q[5:, 1] -= 0.01
    verdict = check_command(q, profile, NAMES, start=HOME)
    assert verdict.result == "joint_motion_generator_velocity_limits_violation"
    assert (verdict.joint, verdict.quantity) == ("joint2", "velocity")
    assert verdict.time_s == pytest.approx(5 * DT, abs=1e-12)
    assert verdict.value == pytest.approx(-0.01 / DT, rel=1e-9)
    assert verdict.limit == -profile.velocity[1]


def test_start_pose_invalid_names_the_joint_its_command_and_the_pose_it_stands_at() -> None:
    """q_c(0) off the measured pose on joint4 only, by 2e-6 rad (over the 1e-6 allowed): the
    verdict's value is the command there, its limit the pose the robot stands at."""
    q = quintic(stream_1khz())
    q[:, 3] += 2e-6
    verdict = check_command(q, PANDA.interfaces["fer"], NAMES, start=HOME)
    assert verdict.result == "joint_position_motion_generator_start_pose_invalid"
    assert (verdict.joint, verdict.time_s) == ("joint4", 0.0)
    assert verdict.value == HOME[3] + 2e-6 and verdict.limit == HOME[3]


def test_ur_servoj_judges_the_first_target_from_where_the_arm_stands() -> None:
    """The first target 0.05 rad from the arm's pose on joint3 implies 0.05 / 2 ms = 25 rad/s from
    there, over the 20 rad/s JOINT_IGNORE_SPEED: ignored at t = 0, though the stream itself holds still."""
    profile = UR5E.interfaces["servoj"]
    names, home = UR5E.joint_names, UR5E.home
    q = np.repeat(home[None], 10, axis=0)
    q[:, 2] += 0.05
    verdict = check_command(q, profile, names, start=home)
    assert (verdict.result, verdict.joint, verdict.time_s) == ("servoj_target_ignored", "joint3", 0.0)
    assert verdict.value == pytest.approx(25.0) and verdict.limit == 20.0
    assert check_command(q, profile, names, start=q[0]).accepted  # from that pose it holds still


def test_a_verdict_is_the_first_cycle_over_a_limit_and_says_the_worst_and_how_many() -> None:
    """A 10 % torque-rate step at 10 ms, a 60 % one at 15 ms: the robot stops at the first, the
    message also names the second, the worst, and the two cycles over the limit."""
    profile = PANDA.interfaces["fer"]
    tau = np.outer(np.arange(30) * 0.9, np.ones(7))
    tau[10:, 3] += 0.2  # 1.1 N m in one cycle: 1100 N m/s against 1000
    tau[15:, 1] += 0.7  # 1.6 N m: 1600 N m/s
    verdict = check_torque(tau, profile, NAMES)
    assert (verdict.joint, verdict.time_s, verdict.breaches) == ("joint4", 0.01, 2)
    worst = verdict.worst
    assert (worst.joint, worst.quantity, worst.time_s) == ("joint2", "torque_rate", 0.015)
    assert worst.limit == 1000.0
    assert worst.value == pytest.approx(1600.0) and worst.ratio == pytest.approx(0.6)
    said = "; 2 cycles over a limit, the worst joint2 torque_rate 1600 against 1000 (+60%) at t = 0.0150 s"
    assert said in verdict.describe()


def test_a_reference_over_its_limits_is_refused_for_its_worst_sample() -> None:
    """Grazing joint 1's velocity limit by 0.02 % at 0.1 s, joint 2's 38 % over for 5 samples
    from 0.4 s, joint 3's acceleration 20 % over at 0.6 s: the refusal quotes joint 2 (the
    largest excess relative to its limit), the 7 samples over a limit and the first's time."""
    t = np.arange(101) * 0.01
    q, qd, qdd, qddd = (np.zeros((101, 3)) for _ in range(4))
    qd[10, 0] = 2.1755
    qd[40:45, 1] = -3.0
    qdd[60, 2] = 18.0
    limits = {"velocity": np.full(3, 2.175), "acceleration": np.full(3, 15.0), "jerk": np.full(3, np.inf)}
    breach = check_reference_limits(t, (q, qd, qdd, qddd), np.full(3, -3.0), np.full(3, 3.0), limits,
                                    ("a", "b", "c"))  # fmt: skip
    assert (breach.joint, breach.quantity, breach.time_s, breach.value, breach.limit) == (
        "b", "velocity", 0.4, -3.0, -2.175)
    assert breach.ratio == pytest.approx(3.0 / 2.175 - 1.0)
    assert (breach.samples, breach.first_time_s) == (7, 0.1)
    assert breach.describe() == ("b velocity -3 rad/s beyond the limit -2.175 rad/s (by 0.825, +37.9%) "
                                 "at t = 0.4000 s, the worst of 7 samples beyond a limit, the first at "
                                 "t = 0.1000 s")  # fmt: skip
    qd[40:45, 1] = 0.0
    qdd[60, 2] = 0.0
    alone = check_reference_limits(t, (q, qd, qdd, qddd), np.full(3, -3.0), np.full(3, 3.0), limits,
                                   ("a", "b", "c"))  # fmt: skip
    assert (alone.joint, alone.samples) == ("a", 1) and "worst of" not in alone.describe()
