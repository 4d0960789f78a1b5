"""Runs in lockstep (`simulate_many`, `trajsim.plant.lockstep`) against the same runs one by one
(`simulate`, `trajsim.plant.loop`): every logged row, every run's own length, noise, body poses,
divergence; and the cases it must leave to `simulate`."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from trajsim.plant.config import resolve_plant
from trajsim.sim import ControllerConfig, Payload, Push, load_robot, simulate, simulate_many
from trajsim.sim.joint_impedance import impedance_plan, share_row_fn
from trajsim.sim.log import POSE_RATE_HZ
from trajsim.trajectory import PiecewisePolynomial

JI = ControllerConfig("joint_impedance")
# Relative to each field's largest value. A drive's rows are equal here bit for bit (the same
# MuJoCo steps, the same numpy operations in the same order); a joint_impedance's to rounding (its
# law regrouped, its gravity from the plant's kinematics): the accelerations, the widest, by up to
# 5e-12 over 10 s, and a sensed angle could round to the next encoder count where the two straddle
# a half count (about once in 10^9 updates: these tests make some 10^5). Six orders below the
# physics (1e-5 rad of sensor noise, a gravity term of 1e-3 N m and up).
ATOL = 1e-11


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture
def batches(monkeypatch) -> list[str]:
    """The lockstep loops `simulate_many` called, by name: a check that the runs did share a batch."""
    from trajsim.plant import run

    called: list[str] = []
    for name in ("impedance_lockstep", "drive_lockstep"):
        loop = getattr(run, name)

        def spy(*args, _loop=loop, _name=name, **kwargs):
            called.append(_name)
            return _loop(*args, **kwargs)

        monkeypatch.setattr(run, name, spy)
    return called


def plant_of(robot, table: dict):
    where = str(robot.spec.sidecar)
    return resolve_plant(
        table, robot.spec.plant, dof=robot.dof, timestep_s=0.001, where="t.toml", robot_where=where
    )


class _Online:
    """A trajectory fed row by row, as an online generator is (`trajsim.trajectory.OnlineGenerator`)."""

    def __init__(self, ref: PiecewisePolynomial) -> None:
        self._ref, self._t = ref, 0.0

    @property
    def duration(self) -> float:
        return self._ref.duration

    @property
    def dof(self) -> int:
        return self._ref.dof

    def reset(self) -> None:
        self._t = 0.0

    def step(self, dt: float, feedback=None):
        s = self._ref.sample(np.array([min(self._t, self._ref.duration)]))
        self._t += dt
        return s.q[0], s.qd[0], s.qdd[0]


def quintic(q0: np.ndarray, q1: np.ndarray, T: float) -> PiecewisePolynomial:
    h = q1 - q0
    c = np.zeros((6, 1, q0.size))
    c[0, 0], c[1, 0], c[2, 0], c[5, 0] = 6 * h / T**5, -15 * h / T**4, 10 * h / T**3, q0
    return PiecewisePolynomial([0.0, T], c)


def moves(panda) -> tuple[list[PiecewisePolynomial], list[float]]:
    """Three moves of different sizes and lengths, and run lengths that differ (their last rows
    and kept body poses fall on different steps)."""
    sizes = ((0.4, 0.5), (0.2, 0.3), (0.6, 0.6))
    refs = [quintic(panda.home, panda.home + np.linspace(a, -a, 7), T) for a, T in sizes]
    return refs, [0.6, 0.4555, 0.7123]


def assert_same_logs(one, many) -> None:
    assert len(one) == len(many)
    for a, b in zip(one, many, strict=True):
        for f in dataclasses.fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            if f.name == "wall_time_s":
                continue
            if isinstance(x, np.ndarray):
                assert x.shape == y.shape, f.name
                scale = max(1.0, np.abs(x).max()) if x.size else 1.0
                np.testing.assert_allclose(y, x, rtol=0.0, atol=ATOL * scale, err_msg=f.name)
            else:
                assert x == y, f.name


PLANTS = {
    "realistic": ({"preset": "realistic"}, POSE_RATE_HZ),
    "noise and quantisation off, every pose": (
        {"preset": "realistic", "sensor_noise": {}, "encoder_resolution": 0.0}, None),
    "coulomb friction": (
        {"preset": "realistic", "friction": "coulomb", "coulomb": 0.5, "viscous": 0.1}, 50.0),
    "control at 500 Hz (held 2 steps)": ({"preset": "realistic", "control_rate_hz": 500.0}, POSE_RATE_HZ),
}  # fmt: skip


@pytest.mark.parametrize(("table", "pose_rate"), PLANTS.values(), ids=PLANTS.keys())
def test_runs_in_lockstep_are_the_runs_one_by_one(panda, table, pose_rate, batches):
    plant = plant_of(panda, table)
    refs, durations = moves(panda)
    kw = {"plant": plant, "seed": 11, "pose_rate_hz": pose_rate}
    one = [simulate(panda, r, JI, duration_s=d, **kw) for r, d in zip(refs, durations, strict=True)]
    many = simulate_many(panda, refs, JI, durations_s=durations, **kw)
    assert_same_logs(one, many)
    assert [log.t.size for log in many] == [601, 457, 713]  # each its own length
    assert batches == ["impedance_lockstep"]


def test_pushes_and_payloads_are_every_runs(panda):
    plant = plant_of(panda, {"preset": "realistic"})
    refs, durations = moves(panda)
    push = Push("link5", np.array([0.0, 30.0, 0.0]), 0.2, 0.05, np.zeros(3), 0.01)
    kw = {"plant": plant, "seed": 2, "disturbances": [push, Payload("link7", 1.5, np.zeros(3))]}
    one = [simulate(panda, r, JI, duration_s=d, **kw) for r, d in zip(refs, durations, strict=True)]
    many = simulate_many(panda, refs, JI, durations_s=durations, **kw)
    assert_same_logs(one, many)
    quiet = simulate(panda, refs[0], JI, duration_s=durations[0], plant=plant, seed=2)
    assert np.abs(many[0].q - quiet.q).max() > 1e-3  # the push and the payload moved the arm


def test_a_run_that_diverges_stops_where_it_would_alone(panda):
    """A push MuJoCo cannot integrate (1e12 N) diverges the runs still going at 0.5 s, with
    MuJoCo's reason, and leaves the one that ended before it whole."""
    plant = plant_of(panda, {"preset": "realistic"})
    refs, durations = moves(panda)
    push = Push("link5", np.array([0.0, 1e12, 0.0]), 0.5, 0.05, np.zeros(3), 0.0)
    kw = {"plant": plant, "disturbances": [push]}
    one = [simulate(panda, r, JI, duration_s=d, **kw) for r, d in zip(refs, durations, strict=True)]
    assert [log.diverged for log in one] == [True, False, True]
    many = simulate_many(panda, refs, JI, durations_s=durations, **kw)
    assert_same_logs(one, many)
    assert many[0].divergence.startswith("mjWARN_BADQACC"), many[0].divergence


def test_the_others_run_on_after_one_diverges(panda):
    """A command MuJoCo refuses (NaN) from one run's law at its step 120, from another's at 300: each
    stops at its own step, as `plant_loop` alone stops it, and the third runs to its end."""
    from trajsim.plant.lockstep import impedance_lockstep
    from trajsim.plant.loop import plant_loop
    from trajsim.plant.model import plant_index
    from trajsim.plant.run import _plant_model
    from trajsim.sim.log import reference_samples

    plant = dataclasses.replace(plant_of(panda, {"preset": "realistic"}), torque_rate_limit=None)
    plan = impedance_plan(panda, panda.model, JI, plant, 0.001)
    model = _plant_model(panda, plant, 0.001)
    index = plant_index(model, panda.spec.joint_names)
    refs, durations = moves(panda)
    lengths = [round(d / 0.001) + 1 for d in durations]
    samples = [reference_samples(r, np.arange(m) * 0.001) for r, m in zip(refs, lengths, strict=True)]
    shares = [plan.reference_share(panda, *s) for s in samples]
    shares[0][120:, 2] = np.nan
    shares[2][300:, 5] = np.nan
    rows = [np.arange(m) for m in lengths]
    alone = [
        plant_loop(panda, model, plan.model, index, plant, JI, None, s, r, None, m, 0.001, 4, share, b,
                   impedance=plan)
        for s, r, m, share, b in zip(samples, refs, lengths, shares, rows, strict=True)
    ]
    together = impedance_lockstep(panda, model, index, plant, plan, samples, shares, None, 0.001, 4, rows)
    # The 1 ms delay line hands MuJoCo each command a step after the law computed it.
    assert [a["rows"] for a in alone] == [t["rows"] for t in together] == [121, lengths[1], 301]
    for a, t in zip(alone, together, strict=True):
        assert a["diverged_k"] == t["diverged_k"] and a["divergence"] == t["divergence"]
        for key in ("q", "qd", "qdd", "q_motor", "qd_motor", "tau", "ee_pos", "ee_quat", "q_ref", "qdd_ref"):
            want = a[key][: a["rows"]]
            scale = max(1.0, np.abs(want).max())
            np.testing.assert_allclose(t[key][: t["rows"]], want, rtol=0.0, atol=ATOL * scale, err_msg=key)
        kept = a["rows"]  # every row's poses, up to where the run stopped (float32)
        for key in ("body_pos", "body_quat"):
            np.testing.assert_allclose(t[key][:kept], a[key][:kept], rtol=0.0, atol=1e-6, err_msg=key)


DRIVES = [
    ControllerConfig("servo"),
    ControllerConfig("servo", ki=[50.0] * 7),
    ControllerConfig("pid_feedforward"),
]


@pytest.mark.parametrize("controller", DRIVES, ids=["servo", "servo P-PI", "pid_feedforward"])
def test_a_drives_runs_in_lockstep_are_its_runs_one_by_one(panda, controller, batches):
    """The servo's cascade as the motor PID (its integral in the plugin's state, one per run), and
    a user's PID under the robot's rules: the lean drive loop's numbers, run by run."""
    table = {"preset": "realistic"}
    if controller.kind == "pid_feedforward":  # the torque-rate limit needs the general loop: off
        table["torque_rate_limit"] = 0.0
    plant = plant_of(panda, table)
    refs, durations = moves(panda)
    push = Push("link5", np.array([0.0, 20.0, 0.0]), 0.2, 0.05, np.zeros(3), 0.01)
    kw = {"plant": plant, "seed": 7, "pose_rate_hz": POSE_RATE_HZ, "disturbances": [push]}
    one = [simulate(panda, r, controller, duration_s=d, **kw) for r, d in zip(refs, durations, strict=True)]
    many = simulate_many(panda, refs, controller, durations_s=durations, **kw)
    assert_same_logs(one, many)
    assert batches == ["drive_lockstep"]


NATIVE = {"preset": "realistic", "friction": "coulomb", "coulomb": 0.5, "viscous": 0.1, "sensor_noise": {},
          "encoder_resolution": 0.0}  # fmt: skip
ALONE = {
    "computed_torque": (ControllerConfig("computed_torque", kp=400.0, kd=40.0), {"preset": "realistic"}),
    "pid_feedforward, torque-rate limited": (ControllerConfig("pid_feedforward"), {"preset": "realistic"}),
    "servo on an all-native plant (one rollout)": (ControllerConfig("servo"), NATIVE),
    "joint_impedance on the rigid arm": (JI, None),
}


@pytest.mark.parametrize(("controller", "table"), ALONE.values(), ids=ALONE.keys())
def test_what_cannot_share_a_batch_runs_one_by_one(panda, batches, controller, table):
    """Each run `simulate`'s, and no batch: a law whose per-step loop has no lockstep, a plant
    MuJoCo runs natively, the ideal arm."""
    from trajsim.sim import shares_a_batch

    plant = None if table is None else plant_of(panda, table)
    refs, durations = moves(panda)
    pairs = zip(refs, durations, strict=True)
    one = [simulate(panda, r, controller, duration_s=d, plant=plant) for r, d in pairs]
    assert_same_logs(one, simulate_many(panda, refs, controller, durations_s=durations, plant=plant))
    assert batches == []
    assert not shares_a_batch(panda, controller, plant=plant)


def test_one_reference_or_an_online_one_runs_alone_and_bad_input_is_refused(panda, batches):
    from trajsim.sim import shares_a_batch

    plant = plant_of(panda, {"preset": "realistic"})
    refs, durations = moves(panda)
    assert shares_a_batch(panda, JI, plant=plant)
    single = simulate_many(panda, refs[:1], JI, durations_s=durations[:1], plant=plant)
    assert_same_logs([simulate(panda, refs[0], JI, duration_s=durations[0], plant=plant)], single)
    online = _Online(refs[1])
    mixed = simulate_many(panda, [refs[0], online], JI, durations_s=durations[:2], plant=plant)
    alone = [simulate(panda, refs[0], JI, duration_s=durations[0], plant=plant),
             simulate(panda, _Online(refs[1]), JI, duration_s=durations[1], plant=plant)]  # fmt: skip
    assert_same_logs(alone, mixed)
    assert batches == []
    with pytest.raises(ValueError, match="2 references but 3 durations"):
        simulate_many(panda, refs[:2], JI, durations_s=durations, plant=plant)
    with pytest.raises(ValueError, match="duration_s"):
        simulate_many(panda, refs, JI, durations_s=[0.5, -1.0, 0.5], plant=plant)


def test_an_online_rows_share_is_the_sampled_law_less_the_sag_rate(panda, monkeypatch):
    """`share_row_fn` (mj_inverse per row, for online generators) against `reference_share` over a
    whole reference (the batch, `trajsim.sim.batch_inverse`), less the one term a single row
    cannot have: D times the rate of the gear's static sag."""
    from trajsim.sim import batch_inverse

    monkeypatch.setattr(batch_inverse, "MIN_ROWS", 1)  # the whole reference by the batch
    plant = plant_of(panda, {"preset": "realistic"})
    plan = impedance_plan(panda, panda.model, JI, plant, 0.001)
    ref = quintic(panda.home, panda.home + 0.5, 0.8)
    t = np.arange(801) * 0.001
    q, qd, qdd = ref.derivatives(t, (0, 1, 2))
    whole = plan.reference_share(panda, q, qd, qdd)
    from trajsim.sim.dynamics import inverse_and_gravity

    static = inverse_and_gravity(plan.model, panda, q, qd, qdd)[1]
    sag_rate = np.gradient(static / plant.joint_stiffness, 0.001, axis=0)
    row = share_row_fn(plan, panda)
    rows = np.array([row(q[k], qd[k], qdd[k]) for k in range(t.size)])
    np.testing.assert_allclose(rows, whole - plan.damping * sag_rate, rtol=0.0, atol=1e-9)
    assert np.abs(plan.damping * sag_rate).max() > 1e-3  # the term left out is there to leave out
