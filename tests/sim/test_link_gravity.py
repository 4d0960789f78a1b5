"""`LinkGravity`: a joint_impedance's gravity for runs in lockstep, read off the plant's own
kinematics, against ``mj_rne`` at rest on the controller's model (the Panda, a payload on the
plant only, and small arms with what the Panda lacks); and the models `link_gravity_applies`
must refuse."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest
from mujoco.batch import Batch

from trajsim.plant.config import PlantConfig, resolve_plant
from trajsim.plant.link_gravity import LinkGravity, link_gravity_applies
from trajsim.plant.model import apply_plant, copy_qpos0, plant_index
from trajsim.plant.run import _plant_model
from trajsim.sim import Payload, load_robot
from trajsim.sim.disturbances import add_payloads


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def rne_at_rest(nominal: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(n, nv): g(q) as `plant_loop` computes it, `mj_rne` at rest after the kinematics."""
    data, out = mujoco.MjData(nominal), np.zeros((qpos.shape[0], nominal.nv))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(nominal, data)
        mujoco.mj_comPos(nominal, data)
        mujoco.mj_rne(nominal, data, 0, out[i])
    return out


def link_gravity(model, nominal, index, motor, deflection, scale) -> np.ndarray:
    """`LinkGravity` on a batch of `model` at motor angles plus deflections, the plant's stages
    computed as the lockstep's steps compute them (velocities random: gravity must not read them)."""
    batch = Batch(model, nsim=motor.shape[0], nthread=1, persistent=True)
    gravity = LinkGravity(batch, model, nominal, index.defl_jnt, scale)  # bound before the call that fills it
    batch.qpos[:, index.motor_qpos], batch.qpos[:, index.defl_qpos] = motor, deflection
    batch.qvel[:] = np.random.default_rng(2).normal(0.0, 1.0, batch.qvel.shape)
    batch.forward(None, mujoco.mjtStage.mjSTAGE_VEL)
    return gravity().copy()


@pytest.mark.parametrize("payloads", [[], [Payload("link5", 2.0, np.array([0.05, -0.02, 0.1]))]])
def test_the_pandas_gravity_from_the_plant_is_mj_rne_at_rest_on_the_controllers_model(panda, payloads):
    """The realistic Panda (links turned by motor plus deflection), a payload the controller does not
    know merged into a body, at random poses, scaled per joint."""
    where = str(panda.spec.sidecar)
    plant = resolve_plant({"preset": "realistic"}, panda.spec.plant, dof=panda.dof, timestep_s=0.001,
                          where="t.toml", robot_where=where)  # fmt: skip
    model = add_payloads(_plant_model(panda, plant, 0.001), payloads)
    index = plant_index(model, panda.spec.joint_names)
    assert link_gravity_applies(model, panda.model, index)
    rng = np.random.default_rng(5)
    lo, hi = panda.spec.limits.position_lower, panda.spec.limits.position_upper
    motor, deflection = rng.uniform(lo, hi, (40, panda.dof)), rng.normal(0.0, 0.05, (40, panda.dof))
    scale = rng.uniform(0.5, 2.0, panda.dof)
    got = link_gravity(model, panda.model, index, motor, deflection, scale)
    want = rne_at_rest(panda.model, motor + deflection)
    np.testing.assert_allclose(got, scale * want, rtol=0.0, atol=1e-12 * np.abs(want).max())
    assert np.abs(want).max() > 1.0  # gravity is on
    if payloads:  # the plant's own gravity is another: the controller's model is what is read
        assert not np.array_equal(model.body_mass, panda.model.body_mass)


def small_arm(*, joint_pos="0 0 0", ref="0", gravity="0 0 -9.81", flags="", fixed_mid=False, hinges=1):
    """(controller's model, plant model, joint names): a three-body arm, `hinges` hinges in its
    middle body, a fixed hand at the tip and, with `fixed_mid`, a fixed flange mid-chain."""
    axes = (("a", "0 1 0"), ("b", "1 0 0"))[:hinges]
    middle = "".join(f'<joint name="j2{c}" axis="{a}" pos="{joint_pos}" ref="{ref}"/>' for c, a in axes)
    xml = f"""<mujoco><option gravity="{gravity}">{flags}</option><worldbody>
      <body name="b1" pos="0 0 0.1"><joint name="j1" axis="0 0 1" pos="{joint_pos}" ref="{ref}"/>
        <geom size=".05" mass="2" pos="0.1 0 0.05"/>
        {'<body name="flange" pos="0 0 0.1"><geom size=".02" mass="0.3"/>' if fixed_mid else ""}
        <body name="b2" pos="0.3 0 0.1" quat="0.7 0.7 0 0">{middle}
          <geom type="capsule" fromto="0 0 0 0.3 0.1 0" size=".03" mass="1.5"/>
          <body name="b3" pos="0.3 0.1 0"><joint name="j3" axis="1 1 0" pos="{joint_pos}" ref="{ref}"/>
            <geom size=".04" mass="1" pos="0.1 0 0"/>
            <body name="hand" pos="0.05 0 0.2" quat="0.9 0.1 0.2 0.1"><geom size=".03" mass="0.7"/></body>
          </body>
        </body>{"</body>" if fixed_mid else ""}
      </body></worldbody></mujoco>"""
    names = ("j1", *(f"j2{c}" for c in "ab"[:hinges]), "j3")
    specs = [mujoco.MjSpec.from_string(xml) for _ in range(2)]
    for spec in specs:
        for name in names:
            motor = spec.add_actuator()
            motor.target, motor.trntype = name, mujoco.mjtTrn.mjTRN_JOINT
    nominal = specs[0].compile()
    dof = len(names)
    stiff, one = np.full(dof, 500.0), np.ones(dof)
    gears = PlantConfig(joint_stiffness=stiff, joint_damping=one, motor_inertia=0.1 * one)
    apply_plant(specs[1], names, gears, 0.001)
    model = specs[1].compile()
    copy_qpos0(model, nominal, names)
    return nominal, model, names


@pytest.mark.parametrize(
    "arm",
    [
        {},
        {"joint_pos": "0.05 -0.02 0.03"},  # anchors off the body origins
        {"ref": "0.3"},  # qpos0 away from zero
        {"gravity": "2 -1 -9"},  # tilted
        {"fixed_mid": True},  # a fixed body between two joints
        {"flags": '<flag gravity="disable"/>'},
    ],
    ids=["chain", "joint-offsets", "zero-angles", "tilted-gravity", "fixed-body", "no-gravity"],
)
@pytest.mark.parametrize("payload", [False, True])
def test_a_small_arms_gravity_from_the_plant_is_mj_rne_at_rest(arm, payload):
    """What the Panda lacks (joint offsets, qpos0, tilted gravity, a fixed body, gravity off), with
    and without a payload the controller does not know on the last link."""
    nominal, model, names = small_arm(**arm)
    if payload:
        model = add_payloads(model, [Payload("b3", 0.8, np.array([0.02, -0.01, 0.03]))])
    index = plant_index(model, names)
    assert link_gravity_applies(model, nominal, index)
    rng = np.random.default_rng(1)
    motor, deflection = rng.uniform(-2.0, 2.0, (20, len(names))), rng.normal(0.0, 0.05, (20, len(names)))
    got = link_gravity(model, nominal, index, motor, deflection, np.ones(len(names)))
    want = rne_at_rest(nominal, motor + deflection)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12 * max(np.abs(want).max(), 1.0))
    assert (np.abs(want).max() > 0.1) == ("flags" not in arm)  # gravity on, or off


def test_gravity_from_the_plant_needs_the_controllers_bodies_where_the_plant_has_them(panda):
    """`link_gravity_applies` refuses a controller's model placed or shaped otherwise than the plant
    (a link moved or turned, a joint's axis, anchor or zero angle, a slide, a body the plant lacks,
    joints the plant's link side lacks); those runs go one by one."""
    where = str(panda.spec.sidecar)
    plant = resolve_plant({"preset": "realistic"}, panda.spec.plant, dof=panda.dof, timestep_s=0.001,
                          where="t.toml", robot_where=where)  # fmt: skip
    model = _plant_model(panda, plant, 0.001)
    index = plant_index(model, panda.spec.joint_names)
    assert link_gravity_applies(model, panda.model, index)

    def edited(field: str, row: int, change) -> mujoco.MjModel:
        out = copy.copy(panda.model)
        getattr(out, field)[row] = change(getattr(out, field)[row])
        return out

    for field, row, change in (
        ("body_pos", 3, lambda v: v + np.array([0.0, 0.0, 0.01])),
        ("body_quat", 3, lambda v: np.array([0.0, 1.0, 0.0, 0.0])),
        ("jnt_axis", 2, lambda v: -v),
        ("jnt_pos", 2, lambda v: v + 0.01),
        ("qpos0", 2, lambda v: v + 0.1),
        ("jnt_type", 2, lambda v: int(mujoco.mjtJoint.mjJNT_SLIDE)),
    ):
        assert not link_gravity_applies(model, edited(field, row, change), index), field
    short = dataclasses.replace(index, defl_jnt=index.defl_jnt[:-1])
    assert not link_gravity_applies(model, panda.model, short)
    assert not link_gravity_applies(model, model, index)  # the plant's 14 hinges, not the arm's 7
    _, arm_plant, names = small_arm()
    flanged = small_arm(fixed_mid=True)[0]  # a body the plant does not have
    assert not link_gravity_applies(arm_plant, flanged, plant_index(arm_plant, names))


def test_a_body_with_two_hinges_is_refused():
    """A body with two hinges gets its deflection hinges after both motor hinges, so the plant turns
    it by R(a) R(b) R(da) R(db), not the controller's R(a + da) R(b + db): refused, the runs go one by
    one (what `LinkGravity` would read there is tens of percent off)."""
    nominal, model, names = small_arm(hinges=2)
    index = plant_index(model, names)
    assert not link_gravity_applies(model, nominal, index)
