"""The batched inverse dynamics (`trajsim.sim.batch_inverse`) against MuJoCo's own `mj_inverse`,
row by row: on every shipped robot, on trees that exercise each branch of the kinematics (slides,
offset hinges, several joints in one body, branches, welded bodies, inertial frames), with
damping, springs and armature, across joint limits, and on models it must leave to MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.robot_spec import ROBOTS_DIR
from trajsim.sim import batch_inverse, load_robot
from trajsim.sim.batch_inverse import inverse_rows, unbatchable

ROBOTS = sorted(p.name for p in ROBOTS_DIR.iterdir() if (p / "robot.toml").exists())


@pytest.fixture(autouse=True)
def batch_every_size(monkeypatch):
    """The batch for any number of rows: these tests check its arithmetic on a few rows."""
    monkeypatch.setattr(batch_inverse, "MIN_ROWS", 1)


# A tree with what the shipped arms do not have: a branch, a slide, a hinge off its body's origin,
# two joints in one body (off its origin, and at it), a welded body, rotated body and inertial
# frames, damping, springs with a reference angle (qpos0 != 0), armature, and limits.
TREE = """
<mujoco>
  <option gravity="0.3 -0.2 -9.81"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="base" pos="0.1 0 0.2" quat="0.9 0.1 0.3 0.2">
      <joint name="j0" type="hinge" axis="0 0 1" damping="0.7" armature="0.05" range="-2 2"/>
      <inertial pos="0.01 0.02 0.05" quat="0.8 0.2 0.1 0.4" mass="2" diaginertia="0.02 0.03 0.04"/>
      <body name="slider" pos="0.2 0 0.1">
        <joint name="s0" type="slide" axis="1 0.5 0" stiffness="30" springref="0.05" range="-0.3 0.3"/>
        <inertial pos="0 0.03 0" mass="0.8" fullinertia="0.01 0.012 0.009 0.001 -0.002 0.0015"/>
        <body name="wrist" pos="0 0.1 0.2">
          <joint name="h1" type="hinge" axis="0 1 0" pos="0.03 0 -0.02" ref="0.3" damping="0.2"/>
          <joint name="h2" type="hinge" axis="1 0 1" pos="0 0.01 0"/>
          <geom type="capsule" size="0.02 0.1" mass="0.5"/>
          <body name="welded" pos="0 0 0.15" quat="0.7 0 0.7 0">
            <geom type="box" size="0.03 0.02 0.01" mass="0.3"/>
            <body name="tip" pos="0.05 0 0">
              <joint name="s1" type="slide" axis="0 0 1" stiffness="5" armature="0.2"/>
              <joint name="h3" type="hinge" axis="0 1 0" pos="0.01 0 0.02" range="-1 1"/>
              <geom type="sphere" size="0.02" pos="0.02 0 0" mass="0.2"/>
              <site name="tool" pos="0.03 0.01 0.02"/>
            </body>
          </body>
        </body>
      </body>
      <body name="branch" pos="-0.1 0.05 0">
        <joint name="b0" type="hinge" axis="0 1 0" pos="0 0 0.04"/>
        <geom type="capsule" size="0.015 0.08" fromto="0 0 0 -0.15 0 0" mass="0.4"/>
        <body name="gimbal" pos="-0.15 0 0">
          <joint name="g0" type="hinge" axis="1 0 0"/>
          <joint name="g1" type="hinge" axis="0 0 1"/>
          <geom type="box" size="0.02 0.03 0.04" pos="0 0.02 0.01" mass="0.25"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def mujoco_rows(model, qpos, qvel, qacc, site=None):
    """`mj_inverse` row by row, the g(q) bias at rest and a site's position: the reference."""
    data = mujoco.MjData(model)
    n = qpos.shape[0]
    tau, grav, path = np.empty((n, model.nv)), np.empty((n, model.nv)), np.empty((n, 3))
    for k in range(n):
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos[k], qvel[k], qacc[k]
        mujoco.mj_inverse(model, data)
        tau[k] = data.qfrc_inverse
        path[k] = data.site_xpos[site] if site is not None else 0.0
        data.qvel[:] = 0.0
        mujoco.mj_comVel(model, data)
        mujoco.mj_rne(model, data, 0, grav[k])
    return tau, grav, path


def states(model, n, rng, inside=True):
    """(qpos, qvel, qacc) rows: angles within each limited joint's range (or anywhere in +-3)."""
    lo = np.where(model.jnt_limited, model.jnt_range[:, 0], -3.0)
    hi = np.where(model.jnt_limited, model.jnt_range[:, 1], 3.0)
    if not inside:
        lo, hi = lo - 0.05, hi + 0.05
    qpos = lo + (hi - lo) * rng.uniform(0.02, 0.98, (n, model.nq))
    return qpos, rng.normal(0.0, 1.5, (n, model.nv)), rng.normal(0.0, 8.0, (n, model.nv))


def assert_matches(model, qpos, qvel, qacc, site=None, by_mujoco=None):
    """The batch equals `mj_inverse`, having computed what it claims: every row but those on a
    joint limit (`by_mujoco`: how many rows MuJoCo must have computed, when not that)."""
    got = inverse_rows(model, qpos, qvel, qacc, gravity=True, site=site)
    if by_mujoco is None:
        by_mujoco = (
            int(np.sum(batch_inverse._limit_active(model, qpos))) if unbatchable(model) is None else len(qpos)
        )
    assert got.by_mj_inverse == by_mujoco
    tau, grav, path = mujoco_rows(model, qpos, qvel, qacc, site)
    scale = 1e-11 * (1.0 + np.abs(tau).max())
    np.testing.assert_allclose(got.qfrc, tau, rtol=0, atol=scale)
    np.testing.assert_allclose(got.gravity, grav, rtol=0, atol=scale)
    if site is not None:
        np.testing.assert_allclose(got.site_xpos, path, rtol=0, atol=1e-12)
    return got


@pytest.mark.parametrize("name", ROBOTS)
def test_every_shipped_robot_reads_what_mj_inverse_reads(name):
    robot = load_robot(name)
    rng = np.random.default_rng(5)
    assert_matches(robot.model, *states(robot.model, 200, rng), site=robot.ee_site_id)


def test_the_shipped_arms_are_batched():
    """The speed is where the runs are: the arms trajsim simulates most take the batch (the jaco's
    friction loss is a constraint, which only MuJoCo's solver gives)."""
    for name in ("panda", "ur5e", "planar2"):
        assert unbatchable(load_robot(name).model) is None, name
    assert unbatchable(load_robot("jaco").model) == "friction loss"


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), speed=st.floats(0.0, 4.0), n=st.integers(1, 40))
def test_a_tree_of_every_joint_kind_reads_what_mj_inverse_reads(seed, speed, n):
    model = mujoco.MjModel.from_xml_string(TREE)
    assert unbatchable(model) is None
    qpos, qvel, qacc = states(model, n, np.random.default_rng(seed))
    assert_matches(model, qpos, speed * qvel, qacc, site=model.site("tool").id)


def test_rows_on_a_joint_limit_are_mujocos_with_its_constraint_force():
    model = mujoco.MjModel.from_xml_string(TREE)
    rng = np.random.default_rng(2)
    qpos, qvel, qacc = states(model, 300, rng, inside=False)
    limited = model.jnt_limited.astype(bool)
    lo, hi = model.jnt_range[limited, 0], model.jnt_range[limited, 1]
    beyond = np.any(
        (qpos[:, model.jnt_qposadr[limited]] < lo) | (qpos[:, model.jnt_qposadr[limited]] > hi), axis=1
    )
    assert 0 < beyond.sum() < 300
    got = assert_matches(model, qpos, qvel, qacc, by_mujoco=int(beyond.sum()))
    assert got.constrained
    assert not inverse_rows(model, *states(model, 50, rng)).constrained


def test_chunks_join_without_a_seam(monkeypatch):
    model = mujoco.MjModel.from_xml_string(TREE)
    monkeypatch.setattr(batch_inverse, "CHUNK", 7)
    assert_matches(model, *states(model, 45, np.random.default_rng(9)))


def test_disabled_gravity_springs_and_dampers_are_left_out_as_mujoco_leaves_them():
    model = mujoco.MjModel.from_xml_string(TREE)
    off = mujoco.mjtDisableBit
    model.opt.disableflags = int(off.mjDSBL_GRAVITY | off.mjDSBL_SPRING | off.mjDSBL_DAMPER)
    assert_matches(model, *states(model, 30, np.random.default_rng(4)))


@pytest.mark.parametrize(
    ("edit", "why"),
    [
        ('<joint name="j0" type="hinge"', '<joint name="j0" type="ball"'),
        ('damping="0.7"', 'damping="0.7" frictionloss="0.3"'),
        ('mass="0.4"/>', 'mass="0.4" contype="1" conaffinity="1"/>'),
        ('<body name="branch"', '<body name="branch" gravcomp="0.5"'),
    ],
    ids=["a ball or free joint", "friction loss", "geoms that can collide", "gravity compensation"],
)
def test_what_it_does_not_cover_is_named_and_left_to_mj_inverse(edit, why, request):
    xml = TREE.replace(edit, why)
    if "ball" in why:
        xml = xml.replace('range="-2 2"', "")
    model = mujoco.MjModel.from_xml_string(xml)
    assert unbatchable(model) == request.node.callspec.id
    rng = np.random.default_rng(1)
    qpos = np.tile(model.qpos0, (20, 1)) + 0.1 * rng.standard_normal((20, model.nq))
    if model.jnt_type[0] == mujoco.mjtJoint.mjJNT_BALL:
        qpos[:, :4] /= np.linalg.norm(qpos[:, :4], axis=1, keepdims=True)
    assert_matches(model, qpos, rng.normal(0, 1, (20, model.nv)), rng.normal(0, 5, (20, model.nv)))


def test_a_force_the_batch_does_not_know_sends_the_whole_batch_to_mujoco(monkeypatch):
    """The guard: were `unbatchable` to miss a feature (here gravity compensation), the first row's
    check against `mj_inverse` catches it and every row is MuJoCo's."""
    xml = TREE.replace('<body name="branch"', '<body name="branch" gravcomp="1"')
    model = mujoco.MjModel.from_xml_string(xml)
    monkeypatch.setattr(batch_inverse, "unbatchable", lambda model: None)
    assert_matches(model, *states(model, 25, np.random.default_rng(6)), by_mujoco=25)


def test_fewer_rows_than_the_batch_pays_for_go_to_mj_inverse(monkeypatch):
    robot = load_robot("panda")
    rng = np.random.default_rng(4)
    n = 3
    qpos = robot.home + rng.uniform(-0.3, 0.3, (n, robot.model.nq))
    qvel, qacc = rng.normal(size=(2, n, robot.model.nv))
    monkeypatch.setattr(batch_inverse, "MIN_ROWS", n + 1)
    assert inverse_rows(robot.model, qpos, qvel, qacc).by_mj_inverse == n
    monkeypatch.setattr(batch_inverse, "MIN_ROWS", n)
    assert inverse_rows(robot.model, qpos, qvel, qacc).by_mj_inverse == 0
