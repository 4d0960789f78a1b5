"""The shipped robot models and their loading: kinematics, dynamics, actuation, sidecars."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajsim.robot_spec import ROBOTS_DIR, find_robot, known_robots
from trajsim.sim.robot import load_robot, robot_mjspec

ROBOTS = ("jaco", "panda", "planar2", "ur5e")
PI = np.pi

JOINTS = {
    "panda": [f"joint{i}" for i in range(1, 8)],
    "ur5e": [f"joint{i}" for i in range(1, 7)],
    "planar2": ["joint1", "joint2"],
    "jaco": [f"joint_{i}" for i in range(1, 7)],
}

# The published tables of reference/robots.md (and dm_control's jaco_arm.py / jaco_arm.xml),
# typed in again here so a slip in a sidecar shows up as a difference.
PUBLISHED = {
    "panda": {
        "position_lower": [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
        "position_upper": [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        "velocity": [2.1750] * 4 + [2.6100] * 3,
        "acceleration": [15, 7.5, 10, 12.5, 15, 20, 20],
        "jerk": [7500, 3750, 5000, 6250, 7500, 10000, 10000],
        "torque": [87] * 4 + [12] * 3,
    },
    "ur5e": {
        "position_lower": [-2 * PI] * 6,
        "position_upper": [2 * PI] * 6,
        "velocity": [np.deg2rad(180.0)] * 6,
        "torque": [150] * 3 + [28] * 3,
    },
    "jaco": {
        "position_lower": [-np.inf, 0.820305, 0.331613, -np.inf, -np.inf, -np.inf],
        "position_upper": [np.inf, 5.462881, 5.951573, np.inf, np.inf, np.inf],
        "velocity": [np.deg2rad(36.0)] * 3 + [np.deg2rad(48.0)] * 3,
        "torque": [30.5] * 3 + [6.8] * 3,
    },
}

# Gaz et al., RA-L 2019, link masses 1..7 (kg).
GAZ_MASSES_KG = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]


@pytest.fixture(scope="module")
def robots():
    return {name: load_robot(name) for name in ROBOTS}


def _configs(name: str):
    """A hypothesis strategy of configurations inside the robot's position limits."""
    limits = find_robot(name).limits
    lower = np.maximum(limits.position_lower, -PI)
    upper = np.minimum(limits.position_upper, PI)
    return st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in zip(lower, upper, strict=True)])


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    i, j = {"x": (1, 2), "z": (0, 1)}[axis]
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def _trans(axis: str, dist: float) -> np.ndarray:
    T = np.eye(4)
    T["xyz".index(axis), 3] = dist
    return T


def _site_pose(robot, q) -> tuple[np.ndarray, np.ndarray]:
    data = mujoco.MjData(robot.model)
    data.qpos[robot.qpos_adr] = q
    mujoco.mj_kinematics(robot.model, data)
    return data.site_xpos[robot.ee_site_id].copy(), data.site_xmat[robot.ee_site_id].reshape(3, 3).copy()


def test_known_robots_are_the_shipped_four():
    assert known_robots() == list(ROBOTS)


@pytest.mark.parametrize("name", ROBOTS)
def test_model_loads_with_joints_in_order_and_one_motor_each(robots, name):
    robot = robots[name]
    model = robot.model
    assert robot.spec.joint_names == tuple(JOINTS[name])
    assert robot.dof == model.njnt == model.nv == model.nu == len(JOINTS[name])
    for k, joint in enumerate(JOINTS[name]):
        assert model.joint(model.actuator_trnid[k, 0]).name == joint
        assert model.actuator_gear[k, 0] == 1.0
        tau = robot.limits.torque[k]
        np.testing.assert_array_equal(model.actuator_ctrlrange[k], [-tau, tau])
        np.testing.assert_array_equal(model.jnt_actfrcrange[model.joint(joint).id], [-tau, tau])
        assert model.actuator_ctrllimited[k] and model.jnt_actfrclimited[model.joint(joint).id]
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert robot.ee_site_id >= 0
    for source in ("position", "velocity", "acceleration", "jerk", "torque", "home"):
        assert robot.spec.sources[source].strip()


@pytest.mark.parametrize("name", ROBOTS)
def test_home_inside_limits_and_the_model_starts_there(robots, name):
    robot = robots[name]
    lim = robot.limits
    assert np.all(lim.position_lower < robot.home) and np.all(robot.home < lim.position_upper)
    np.testing.assert_array_equal(robot.home_data().qpos[robot.qpos_adr], robot.home)
    data = mujoco.MjData(robot.model)
    mujoco.mj_resetDataKeyframe(robot.model, data, robot.model.key("home").id)
    np.testing.assert_array_equal(data.qpos[robot.qpos_adr], robot.home)
    np.testing.assert_array_equal(robot.model.qpos0, 0.0)  # hinge angles are measured from qpos0


@pytest.mark.parametrize("name", ["panda", "ur5e", "jaco"])
def test_limits_equal_the_published_table(name):
    limits = find_robot(name).limits
    for kind, values in PUBLISHED[name].items():
        np.testing.assert_allclose(getattr(limits, kind), values, rtol=1e-12, err_msg=f"{name} {kind}")


@pytest.mark.parametrize("name", ["panda", "ur5e", "jaco"])
def test_mjcf_joint_ranges_agree_with_the_sidecar(robots, name):
    robot = robots[name]
    for k, joint in enumerate(robot.spec.joint_names):
        jid = robot.model.joint(joint).id
        if robot.model.jnt_limited[jid]:
            np.testing.assert_allclose(
                robot.model.jnt_range[jid], [robot.limits.position_lower[k], robot.limits.position_upper[k]]
            )
        else:
            assert np.isinf(robot.limits.position_lower[k]) and np.isinf(robot.limits.position_upper[k])


def test_jaco_all_zeros_violates_joints_2_and_3():
    contains = find_robot("jaco").limits.contains(np.zeros(6))
    assert contains.tolist() == [True, False, False, True, True, True]


@settings(max_examples=25, deadline=None)
@given(q=_configs("panda"))
def test_panda_site_matches_modified_dh(robots, q):
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0]
    alpha = [0, -PI / 2, PI / 2, PI / 2, -PI / 2, PI / 2, PI / 2]
    T = np.eye(4)
    for i in range(7):  # Craig: T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)
        T = T @ _rot("x", alpha[i]) @ _trans("x", a[i]) @ _rot("z", q[i]) @ _trans("z", d[i])
    T = T @ _trans("z", 0.107)
    pos, rot = _site_pose(robots["panda"], q)
    np.testing.assert_allclose(pos, T[:3, 3], atol=1e-9)
    np.testing.assert_allclose(rot, T[:3, :3], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(q=_configs("ur5e"))
def test_ur5e_site_matches_standard_dh(robots, q):
    d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
    a = [0, -0.425, -0.3922, 0, 0, 0]
    alpha = [PI / 2, 0, 0, PI / 2, -PI / 2, 0]
    T = np.eye(4)
    for i in range(6):  # T_i = RotZ(q_i) TransZ(d_i) TransX(a_i) RotX(alpha_i)
        T = T @ _rot("z", q[i]) @ _trans("z", d[i]) @ _trans("x", a[i]) @ _rot("x", alpha[i])
    pos, rot = _site_pose(robots["ur5e"], q)
    np.testing.assert_allclose(pos, T[:3, 3], atol=1e-9)
    np.testing.assert_allclose(rot, T[:3, :3], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(q=_configs("planar2"))
def test_planar2_tip_and_gravity_torque_are_analytic(robots, q):
    q1, q2 = q
    robot = robots["planar2"]
    pos, _ = _site_pose(robot, q)
    expected = [np.cos(q1) + np.cos(q1 + q2), 0.0, 2.5 + np.sin(q1) + np.sin(q1 + q2)]
    np.testing.assert_allclose(pos, expected, atol=1e-12)
    # Holding torque of two uniform 1 kg, 1 m rods: g (m1 l1/2 + m2 l1) cos q1 + g m2 l2/2 cos(q1+q2).
    g = 9.81
    tau_expected = [g * (1.5 * np.cos(q1) + 0.5 * np.cos(q1 + q2)), g * 0.5 * np.cos(q1 + q2)]
    data = mujoco.MjData(robot.model)
    data.qpos[robot.qpos_adr] = q
    mujoco.mj_forward(robot.model, data)
    np.testing.assert_allclose(data.qfrc_bias[robot.dof_adr], tau_expected, atol=1e-10)
    data.qacc[:] = 0.0
    mujoco.mj_inverse(robot.model, data)
    np.testing.assert_allclose(data.qfrc_inverse[robot.dof_adr], tau_expected, atol=1e-10)


def test_planar2_mass_matrix_is_analytic(robots):
    robot = robots["planar2"]
    q2 = 0.7
    data = mujoco.MjData(robot.model)
    data.qpos[robot.qpos_adr] = [0.3, q2]
    mujoco.mj_forward(robot.model, data)
    M = np.zeros((2, 2))
    mujoco.mj_fullM(robot.model, data, M)
    # Uniform rods (m = l = 1, I = 1/12 about the COM): M11 = 5/3 + cos q2, M12 = 1/3 + cos(q2)/2, M22 = 1/3.
    expected = [[5 / 3 + np.cos(q2), 1 / 3 + np.cos(q2) / 2], [1 / 3 + np.cos(q2) / 2, 1 / 3]]
    np.testing.assert_allclose(M, expected, atol=1e-5)  # 1e-6 rod-axis inertia is the only extra


def test_panda_mass_is_the_sum_of_gaz_link_masses(robots):
    model = robots["panda"].model
    assert mujoco.mj_getTotalmass(model) == pytest.approx(sum(GAZ_MASSES_KG), rel=1e-12)
    masses = [model.body(f"link{i}").mass[0] for i in range(1, 8)]
    np.testing.assert_allclose(masses, GAZ_MASSES_KG, rtol=1e-12)
    assert model.body("link0").id > 0  # a scenario can push `link7` and find `link0` by name


@pytest.mark.parametrize("name", ROBOTS)
def test_ctrl_is_joint_torque_and_saturates_at_the_limit(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(3)
    data = mujoco.MjData(robot.model)
    tau_max = robot.limits.torque
    ctrl = rng.uniform(-tau_max, tau_max)
    data.ctrl[:] = ctrl
    mujoco.mj_forward(robot.model, data)
    np.testing.assert_allclose(data.qfrc_actuator[robot.dof_adr], ctrl, rtol=1e-12)
    data.ctrl[:] = 3.0 * tau_max
    mujoco.mj_forward(robot.model, data)
    np.testing.assert_allclose(data.qfrc_actuator[robot.dof_adr], tau_max, rtol=1e-12)


def test_total_actuator_force_saturates_per_joint(robots):
    """A variant with a second motor on each joint still cannot exceed the torque limit."""
    robot = robots["panda"]
    spec = robot_mjspec(robot.spec)
    for name in robot.spec.joint_names:
        spec.add_actuator(
            name=f"extra_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrlrange=[-100, 100]
        )
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[: robot.dof] = robot.limits.torque
    data.ctrl[robot.dof :] = 50.0
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator, robot.limits.torque, rtol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_no_contacts_anywhere_and_gravity_compensation_holds(robots, name):
    robot = robots[name]
    model = robot.model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lower = np.maximum(robot.limits.position_lower, -PI)
    upper = np.minimum(robot.limits.position_upper, PI)
    for _ in range(20):
        data.qpos[robot.qpos_adr] = rng.uniform(lower, upper)
        mujoco.mj_forward(model, data)
        assert data.ncon == 0
    data = robot.home_data()
    for _ in range(300):  # ctrl = bias torque: the arm must stay at home (no hidden forces)
        mujoco.mj_forward(model, data)
        data.ctrl[:] = data.qfrc_bias[robot.dof_adr]
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos[robot.qpos_adr], robot.home, atol=1e-4)


def test_load_by_relative_path_and_home_override(tmp_path):
    spec = find_robot("panda/panda.xml", base_dir=ROBOTS_DIR)
    assert spec.mjcf == ROBOTS_DIR / "panda" / "panda.xml" and spec.dof == 7
    assert find_robot(str(ROBOTS_DIR / "ur5e")).name == "ur5e"
    home = [0.1, 0.2]
    robot = load_robot("planar2/planar2.xml", base_dir=ROBOTS_DIR, home=home)
    np.testing.assert_array_equal(robot.home, home)
    np.testing.assert_array_equal(robot.home_data().qpos[robot.qpos_adr], home)
    key = robot.model.key("home").id
    np.testing.assert_array_equal(robot.model.key_qpos[key, robot.qpos_adr], home)
    with pytest.raises(ValueError, match=r"`home`: joint2 = 4\.0 is outside its limits"):
        load_robot("planar2", home=[0.0, 4.0])


def test_robot_spec_does_not_import_mujoco():
    code = "import sys, trajsim.robot_spec as r; r.find_robot('jaco'); print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# --- error messages ---------------------------------------------------------------------------


def _copy_planar2(tmp_path: Path) -> Path:
    folder = tmp_path / "arm"
    shutil.copytree(ROBOTS_DIR / "planar2", folder)
    return folder


def _edit_sidecar(folder: Path, old: str, new: str) -> None:
    sidecar = folder / "robot.toml"
    text = sidecar.read_text()
    assert old in text
    sidecar.write_text(text.replace(old, new, 1))


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown robot 'pandas'; known robots: jaco, panda, planar2, ur5e"):
        find_robot("pandas")


def test_missing_file_and_missing_sidecar(tmp_path):
    with pytest.raises(ValueError, match=r"robot 'nope\.xml': file .*nope\.xml does not exist"):
        find_robot("nope.xml", base_dir=tmp_path)
    (tmp_path / "lonely.xml").write_text("<mujoco/>")
    with pytest.raises(ValueError, match=r"no sidecar .*robot\.toml .*robots/README\.md"):
        find_robot("lonely.xml", base_dir=tmp_path)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("velocity = 5.0", "velocity = [5.0]", r"`limits\.velocity`: must be a number or 2 numbers"),
        ("velocity = 5.0", "velocity = -5.0", r"`velocity` limits must be positive"),
        ("velocity = 5.0\n", "", r"`limits\.velocity`: missing"),
        ('ee_site = "ee"', "ee_site = 3", r"`ee_site`: must be a site name"),
        ("home = [0.0, 0.0]", "home = [0.0, 3.2]", r"`home`: joint2 = 3\.2 is outside its limits"),
        ("home = [0.0, 0.0]", "home = [0.0]", r"`home`: must be 2 numbers"),
        ('joints = ["joint1", "joint2"]', 'joints = ["joint1", "joint1"]', r"`joints`: names must be unique"),
        ('mjcf = "planar2.xml"', 'mjcf = "missing.xml"', r"`mjcf`: file .*missing\.xml does not exist"),
        (
            'mjcf = "planar2.xml"',
            'mjcf = "package:no_such_pkg_xyz/a.xml"',
            r"`mjcf`: package 'no_such_pkg_xyz'",
        ),
        ("[sources]", "[sources]\njerk = ''", r"not valid TOML"),
        ('jerk = "Chosen', 'jerk_x = "Chosen', r"`sources\.jerk`: must cite"),
        ("[limits]", 'colour = "red"\n[limits]', r"`colour`: unknown key"),
    ],
)
def test_bad_sidecar_names_file_and_field(tmp_path, old, new, message):
    folder = _copy_planar2(tmp_path)
    _edit_sidecar(folder, old, new)
    with pytest.raises(ValueError, match=message) as info:
        find_robot(str(folder))
    assert str(folder / "robot.toml") in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('joints = ["joint1", "joint2"]', 'joints = ["joint1", "elbow"]', r"no joint 'elbow'"),
        ('ee_site = "ee"', 'ee_site = "tool"', r"no site 'tool'"),
        (
            "torque = [50.0, 20.0]",
            "torque = [50.0, 25.0]",
            r"actuator 1 \('joint2'\) needs ctrlrange = \+-25\.0",
        ),
        ("position_upper = 3.141592653589793", "position_upper = 3.0", r"joint 'joint1' range"),
    ],
)
def test_sidecar_that_disagrees_with_the_mjcf_is_refused(tmp_path, old, new, message):
    folder = _copy_planar2(tmp_path)
    _edit_sidecar(folder, old, new)
    with pytest.raises(ValueError, match=message):
        load_robot(str(folder))


def test_model_without_motors_is_refused(tmp_path):
    folder = _copy_planar2(tmp_path)
    xml = (folder / "planar2.xml").read_text()
    start, end = xml.index("<actuator>"), xml.index("</actuator>") + len("</actuator>")
    (folder / "planar2.xml").write_text(xml[:start] + xml[end:])
    with pytest.raises(ValueError, match=r"has 0 actuators; needs one torque actuator per joint \(2\)"):
        load_robot(str(folder / "planar2.xml"))


def test_mjcf_that_mujoco_rejects_gives_one_line(tmp_path):
    folder = _copy_planar2(tmp_path)
    xml = (folder / "planar2.xml").read_text()
    (folder / "planar2.xml").write_text(xml.replace('ctrlrange="-20 20"', 'ctrlrange="20 -20"'))
    with pytest.raises(ValueError, match=r"robot 'planar2': MuJoCo cannot (read|compile)") as info:
        load_robot(str(folder / "planar2.xml"))
    assert "\n" not in str(info.value)


def test_a_robot_folder_beside_the_scenario_is_found_by_its_name(tmp_path) -> None:
    """`model = "myarm"` with ./myarm/robot.toml next to the scenario (it said "unknown robot")."""
    import shutil

    from trajsim.robot_spec import ROBOTS_DIR, find_robot

    shutil.copytree(ROBOTS_DIR / "planar2", tmp_path / "myarm")
    spec = find_robot("myarm", tmp_path)
    assert spec.joint_names == ("joint1", "joint2")
    with pytest.raises(ValueError, match="unknown robot 'myarm'"):
        find_robot("myarm", tmp_path / "elsewhere")
