"""simulate vs bare MuJoCo on the same model, reference and steps: simulated steps per second.

pid_feedforward is compared with a bare Python `mj_inverse` loop over the reference plus one
`mujoco.rollout` of the same controls (target ratio >= 0.8); computed_torque with a bare
Python `mj_step` + `mj_inverse` loop (target >= 0.5). Best of a few repeats, in one run.

The realistic Panda (`[plant]`, trajsim/robots/panda/robot.toml) is measured the same way on its own
plant model: `plant_pid_feedforward` with what MuJoCo runs natively (elastic joints, coulomb
and viscous friction, lag, delay) against a bare rollout of that model (target >= 0.8), and
`plant_computed_torque` with the whole realistic preset (Gaz friction, noise, quantisation,
torque-rate limit: per-step Python) against a bare `mj_step` + `mj_inverse` loop on the same
plant (target >= 0.5). `plant_servo` and `plant_joint_impedance`, the robot's own controllers
on the whole realistic preset (per-step Python: Gaz friction, noise), against a bare Python
`mj_step` loop of the model each runs: `plant_servo_scenario` and `plant_joint_impedance_scenario`
a scenario's six runs in lockstep (`simulate_many`, as `trajsim run` runs them) against six bare
loops (target >= 0.5), and, for the record, `plant_servo` and `plant_joint_impedance` one run
alone, as earlier results.json measured them (no target: its per-step numpy calls are not shared,
`trajsim.plant.lockstep`).

`simulate` keeps the body poses at the recording's rate (`POSE_RATE_HZ`), as `trajsim run` does;
everything else it logs (angles, speeds, torques, the end effector) at every step. Each row
alternates its two timings, best of `REPEATS` each (`_best`).
"""

from __future__ import annotations

import json
from time import perf_counter

import mujoco
import mujoco.rollout
import numpy as np

from trajsim.plant.config import resolve_plant
from trajsim.plant.model import plant_index, set_initial_state
from trajsim.plant.run import _plant_model
from trajsim.robot_spec import ROBOTS_DIR
from trajsim.sim import ControllerConfig, load_robot, simulate, simulate_many
from trajsim.sim.log import POSE_RATE_HZ
from trajsim.sim.pid_rollout import pid_variant
from trajsim.sim.servo import servo_as_pid
from trajsim.trajectory import PiecewisePolynomial

DURATION_S, REPEATS = 10.0, 3
LOCKSTEP_SIZES = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
"""rad: the six moves a joint_impedance runs in lockstep, a scenario's six planners' worth."""


def _quintic(q0: np.ndarray, q1: np.ndarray, T: float) -> PiecewisePolynomial:
    h = q1 - q0
    c = np.zeros((6, 1, q0.size))
    c[0, 0], c[1, 0], c[2, 0], c[5, 0] = 6 * h / T**5, -15 * h / T**4, 10 * h / T**3, q0
    return PiecewisePolynomial([0.0, T], c)


def _run(robot, ref, controller, plant=None):
    """`simulate` as `trajsim run` calls it: the body poses at the recording's rate."""
    return simulate(robot, ref, controller, duration_s=DURATION_S, plant=plant, pose_rate_hz=POSE_RATE_HZ)


def _run_many(robot, refs, controller, plant):
    """`simulate_many` as `trajsim run` calls it for a scenario's planners."""
    durations = [DURATION_S] * len(refs)
    rate = POSE_RATE_HZ
    return simulate_many(robot, refs, controller, durations_s=durations, plant=plant, pose_rate_hz=rate)


def _best(sim, bare) -> tuple[float, float]:
    """(best simulate time, best peer time) of `REPEATS` pairs, the two alternated: this VM's speed
    drifts by tens of percent within a minute, and a ratio of two timings taken apart drifts with it."""
    t_sim, t_bare = [], []
    for _ in range(REPEATS):
        for fn, times in ((sim, t_sim), (bare, t_bare)):
            t0 = perf_counter()
            fn()
            times.append(perf_counter() - t0)
    return min(t_sim), min(t_bare)


def _bare_pid(robot, variant, ref_fn, kd: np.ndarray) -> None:
    """Sample, mj_inverse loop, one rollout: the irreducible work of the fast path."""
    s = ref_fn()
    m, nominal = variant.model, robot.model
    d = mujoco.MjData(nominal)
    n = s.q.shape[0]
    ff = np.empty_like(s.q)
    for k in range(n):
        d.qpos[:], d.qvel[:], d.qacc[:] = s.q[k], s.qd[k], s.qdd[k]
        mujoco.mj_inverse(nominal, d)
        ff[k] = d.qfrc_inverse
    control = np.zeros((1, n, m.nu))
    control[0][:, variant.motors] = ff + kd * s.qd
    control[0][:, variant.pids] = s.q
    data = mujoco.MjData(m)
    data.qpos[:] = s.q[0]
    state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.rollout.rollout(m, data, state0[None], control, nstep=n)


def _bare_ct(robot, ref_fn, kp: float, kd: float) -> None:
    """Sample, then the bare computed-torque loop: mj_inverse at the measured state, mj_step."""
    s = ref_fn()
    m = robot.model
    d, c = mujoco.MjData(m), mujoco.MjData(m)
    d.qpos[:] = s.q[0]
    q_ref, qd_ref, qdd_ref = s.q, s.qd, s.qdd
    for k in range(q_ref.shape[0]):
        c.qpos[:] = d.qpos
        c.qvel[:] = d.qvel
        c.qacc[:] = qdd_ref[k] + kp * (q_ref[k] - d.qpos) + kd * (qd_ref[k] - d.qvel)
        mujoco.mj_inverse(m, c)
        d.ctrl[:] = c.qfrc_inverse
        mujoco.mj_step(m, d)


def _bare_plant_pid(robot, variant, plant, ref_fn, kd: np.ndarray) -> None:
    """As `_bare_pid`, on the plant variant: motor-side start, everything else MuJoCo's."""
    s = ref_fn()
    m, nominal = variant.model, robot.model
    d = mujoco.MjData(nominal)
    n = s.q.shape[0]
    ff = np.empty_like(s.q)
    for k in range(n):
        d.qpos[:], d.qvel[:], d.qacc[:] = s.q[k], s.qd[k], s.qdd[k]
        mujoco.mj_inverse(nominal, d)
        ff[k] = d.qfrc_inverse
    control = np.zeros((1, n, m.nu))
    control[0][:, variant.motors] = ff + kd * s.qd
    control[0][:, variant.pids] = s.q
    data = mujoco.MjData(m)
    data.qpos[plant_index(m, robot.spec.joint_names).motor_qpos] = s.q[0]
    state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.rollout.rollout(m, data, state0[None], control, nstep=n)


def _bare_plant_ct(robot, model, plant, ref_fn, kp: float, kd: float) -> None:
    """The bare computed-torque loop on the plant model: motor side measured, nominal model inverted."""
    s = ref_fn()
    nominal = robot.model
    idx = plant_index(model, robot.spec.joint_names)
    d, c = mujoco.MjData(model), mujoco.MjData(nominal)
    set_initial_state(model, d, idx, plant, s.q[0], s.qd[0])
    mq, md = idx.motor_qpos, idx.motor_dof
    q_ref, qd_ref, qdd_ref = s.q, s.qd, s.qdd
    for k in range(q_ref.shape[0]):
        c.qpos[:] = d.qpos[mq]
        c.qvel[:] = d.qvel[md]
        c.qacc[:] = qdd_ref[k] + kp * (q_ref[k] - c.qpos) + kd * (qd_ref[k] - c.qvel)
        mujoco.mj_inverse(nominal, c)
        d.ctrl[:] = c.qfrc_inverse
        mujoco.mj_step(model, d)


def _bare_step(model, plant, robot, n: int) -> None:
    """The bare Python `mj_step` loop of a plant model: start at home, write a command, step."""
    idx = plant_index(model, robot.spec.joint_names)
    d = mujoco.MjData(model)
    set_initial_state(model, d, idx, plant, robot.home, np.zeros(robot.dof))
    ctrl = np.zeros(model.nu)
    for _ in range(n):
        d.ctrl[:] = ctrl
        mujoco.mj_step(model, d)


def _plant(robot, table: dict, h: float):
    return resolve_plant(
        table,
        robot.spec.plant,
        dof=robot.dof,
        timestep_s=h,
        where="bench_sim",
        robot_where=str(robot.spec.sidecar),
    )


def _row(n: int, t_sim: float, t_bare: float) -> dict:
    return {"sim_steps_per_s": n / t_sim, "bare_steps_per_s": n / t_bare, "ratio": t_bare / t_sim}


def main() -> dict:
    robot = load_robot("panda") if (ROBOTS_DIR / "panda").exists() else None
    if robot is None:
        raise SystemExit("trajsim/robots/panda is missing")
    h = robot.model.opt.timestep
    ref = _quintic(robot.home, robot.home + np.linspace(0.5, -0.5, robot.dof), DURATION_S)
    n = round(DURATION_S / h) + 1
    times = np.arange(n) * h

    def sample():
        return ref.sample(times)

    out: dict = {"robot": robot.name, "steps": n, "timestep_s": h}
    pid = ControllerConfig("pid_feedforward", kp=400.0, kd=40.0, ki=20.0)
    variant = pid_variant(robot, pid, h)  # compiled once, as every later run of the robot reuses it
    kd = pid.gains(robot.dof)[1]
    t_sim, t_bare = _best(lambda: _run(robot, ref, pid), lambda: _bare_pid(robot, variant, sample, kd))
    out["pid_feedforward"] = _row(n, t_sim, t_bare)

    ct = ControllerConfig("computed_torque", kp=400.0, kd=40.0)
    t_sim, t_bare = _best(lambda: _run(robot, ref, ct), lambda: _bare_ct(robot, sample, 400.0, 40.0))
    out["computed_torque"] = _row(n, t_sim, t_bare)

    native = {"preset": "realistic", "friction": "coulomb", "coulomb": 0.5, "viscous": 0.1}
    native |= {"sensor_noise": {}, "encoder_resolution": 0.0}
    native_plant = _plant(robot, native, h)
    native_plant = type(native_plant)(**{**native_plant.__dict__, "torque_rate_limit": None})
    assert not native_plant.per_step, native_plant
    pvariant = pid_variant(robot, pid, h, native_plant)
    t_sim, t_bare = _best(
        lambda: _run(robot, ref, pid, plant=native_plant),
        lambda: _bare_plant_pid(robot, pvariant, native_plant, sample, kd),
    )
    out["plant_pid_feedforward"] = _row(n, t_sim, t_bare)

    full = _plant(robot, {"preset": "realistic"}, h)
    pmodel = _plant_model(robot, full, h)
    t_sim, t_bare = _best(
        lambda: _run(robot, ref, ct, plant=full),
        lambda: _bare_plant_ct(robot, pmodel, full, sample, 400.0, 40.0),
    )
    out["plant_computed_torque"] = _row(n, t_sim, t_bare)

    # The robot's own controllers on the whole realistic preset against a bare mj_step loop of the
    # model each runs: the servo's PID variant (plant plus plugin actuators), the plain plant model.
    servo_pid = servo_as_pid(robot, robot.model, ControllerConfig("servo"), full, h)[0]
    servo_model = pid_variant(robot, servo_pid, h, full).model
    # The robot's own controllers run a scenario's planners in lockstep (`simulate_many`): six
    # moves, as the realistic scenarios compare, against six bare loops of the model each runs;
    # and one run alone, for the record.
    moves = [_quintic(robot.home, robot.home + np.linspace(a, -a, 7), DURATION_S) for a in LOCKSTEP_SIZES]
    for kind, model in (("servo", servo_model), ("joint_impedance", pmodel)):
        ctl = ControllerConfig(kind)
        t_sim, t_bare = _best(
            lambda ctl=ctl: _run_many(robot, moves, ctl, full),
            lambda model=model: [_bare_step(model, full, robot, n) for _ in moves],
        )
        out[f"plant_{kind}_scenario"] = _row(n * len(moves), t_sim, t_bare)
        t_sim, t_bare = _best(
            lambda ctl=ctl: _run(robot, ref, ctl, plant=full),
            lambda model=model: _bare_step(model, full, robot, n),
        )
        out[f"plant_{kind}"] = _row(n, t_sim, t_bare)  # the key's meaning of earlier results.json

    targets = (
        ("pid_feedforward", 0.8),
        ("computed_torque", 0.5),
        ("plant_pid_feedforward", 0.8),
        ("plant_computed_torque", 0.5),
        ("plant_servo_scenario", 0.5),
        ("plant_joint_impedance_scenario", 0.5),
    )
    for name, target in (*targets, ("plant_servo", None), ("plant_joint_impedance", None)):
        r = out[name]
        goal = "one run alone: no target" if target is None else f"target >= {target}"
        print(
            f"{name:30s} simulate {r['sim_steps_per_s']:9.0f} steps/s  "
            f"bare {r['bare_steps_per_s']:9.0f} steps/s  ratio {r['ratio']:.2f} ({goal})"
        )
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
