"""A loaded robot: its `RobotSpec` and the MuJoCo model built from it."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from trajsim.limits import JointLimits
from trajsim.robot_spec import RobotSpec, check_home, find_robot


@dataclass(frozen=True)
class Robot:
    """A robot ready to simulate.

    Attributes:
        spec: the description it was loaded from.
        model: the MuJoCo model: one torque actuator per joint of
            `spec.joint_names`, in that order, so `data.ctrl` is joint torque.
    """

    spec: RobotSpec
    model: mujoco.MjModel

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dof(self) -> int:
        return self.spec.dof

    @property
    def limits(self) -> JointLimits:
        return self.spec.limits

    @property
    def home(self) -> np.ndarray:
        return self.spec.home

    @property
    def ee_site(self) -> str:
        return self.spec.ee_site

    @property
    def ee_site_id(self) -> int:
        return int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, self.spec.ee_site))

    @property
    def qpos_adr(self) -> np.ndarray:
        """qpos addresses of the joints, in reference order."""
        return np.array([self.model.joint(n).qposadr[0] for n in self.spec.joint_names])

    @property
    def dof_adr(self) -> np.ndarray:
        """qvel / qacc addresses of the joints, in reference order."""
        return np.array([self.model.joint(n).dofadr[0] for n in self.spec.joint_names])

    def home_data(self) -> mujoco.MjData:
        """A fresh `MjData` at the home configuration, at rest, with `mj_forward` done."""
        data = mujoco.MjData(self.model)
        data.qpos[self.qpos_adr] = self.spec.home
        mujoco.mj_forward(self.model, data)
        return data


def load_robot(
    name_or_path: str | RobotSpec, base_dir: Path | None = None, home: np.ndarray | None = None
) -> Robot:
    """Load a shipped robot (or an MJCF with a sidecar `robot.toml`) into MuJoCo.

    The model goes through `mujoco.MjSpec`, so the sidecar's `mjcf_edits` (torque actuators,
    no contacts, ...) apply before compiling. The keyframe "home" (added when the model has
    none) holds the home configuration: use `Robot.home_data()` or `mj_resetDataKeyframe`.
    `model.qpos0` is left as compiled: MuJoCo measures hinge angles from it
    (`mj_kinematics` turns a joint by `qpos - qpos0`), so moving it would move the kinematics.

    Args:
        name_or_path: as for `trajsim.robot_spec.find_robot`, or the `RobotSpec` it gave
            (so that a caller that has read the robot file does not read it again).
        base_dir: folder that relative paths resolve against.
        home: a configuration (rad) that replaces the sidecar's; must lie within the
            position limits, bounds included (`trajsim.limits.check_within`).

    Raises:
        ValueError: the robot cannot be found or read, MuJoCo cannot compile it, or the model
            lacks a joint, the end-effector site, or one torque actuator per joint in order.
    """
    spec = name_or_path if isinstance(name_or_path, RobotSpec) else find_robot(name_or_path, base_dir)
    if home is not None:
        home_arr = np.asarray(home, dtype=float)
        check_home(home_arr, spec.limits, f"robot {spec.name!r}: `home`")
        spec = replace(spec, home=home_arr)
    mj_spec = robot_mjspec(spec)
    try:
        model = mj_spec.compile()
    except ValueError as exc:
        raise ValueError(f"robot {spec.name!r}: MuJoCo cannot compile {spec.mjcf}: {_one_line(exc)}") from exc
    _check_model(model, spec)
    robot = Robot(spec=spec, model=model)
    model.key_qpos[model.key("home").id, robot.qpos_adr] = spec.home
    return robot


def robot_mjspec(spec: RobotSpec) -> mujoco.MjSpec:
    """The `MjSpec` that `load_robot` compiles: the MJCF with the sidecar's `mjcf_edits` applied.

    For building variant models (extra actuators, sensors, payloads). Its keyframe "home" holds
    `qpos0`, not the home configuration: `load_robot` writes that in after compiling.
    """
    mj_spec = _read_spec(spec)
    _apply_edits(mj_spec, spec)
    return mj_spec


def _read_spec(spec: RobotSpec) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(spec.mjcf))
    except ValueError as exc:
        raise ValueError(f"robot {spec.name!r}: MuJoCo cannot read {spec.mjcf}: {_one_line(exc)}") from exc


def _one_line(exc: Exception) -> str:
    """MuJoCo's messages span lines ("Error: ...", "Element name ..."); keep errors one line."""
    return "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def _apply_edits(mj_spec: mujoco.MjSpec, spec: RobotSpec) -> None:
    """Apply the sidecar's `mjcf_edits` (see `trajsim.robot_spec.MJCF_EDITS`)."""
    edits = set(spec.mjcf_edits)
    if "no_contacts" in edits:
        # Arm links overlap at the joints; contacts there would push the arm around.
        for geom in mj_spec.geoms:
            geom.contype = 0
            geom.conaffinity = 0
    if "sim_options" in edits:
        mj_spec.option.timestep = 0.001
        mj_spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if "floor" in edits:
        mj_spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[2.0, 2.0, 0.05],
            rgba=[0.2, 0.3, 0.4, 1.0],
            contype=0,
            conaffinity=0,
        )
        mj_spec.worldbody.add_light(name="top", pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0])
    if "torque_actuators" in edits:
        for name, tau_max in zip(spec.joint_names, spec.limits.torque, strict=True):
            joint = mj_spec.joint(name)
            if joint is None:
                raise ValueError(f"robot {spec.name!r}: {spec.mjcf} has no joint {name!r}")
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = [-tau_max, tau_max]
            # A plain <motor>: gain 1, no bias, no dynamics, so ctrl is the joint torque.
            mj_spec.add_actuator(
                name=name,
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gear=[1, 0, 0, 0, 0, 0],
                ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                ctrlrange=[-tau_max, tau_max],
            )
    if mj_spec.key("home") is None:
        # An empty keyframe takes qpos0; `load_robot` then writes the home joints into it.
        mj_spec.add_key(name="home")


def _check_model(model: mujoco.MjModel, spec: RobotSpec) -> None:
    """The compiled model must have the joints, the site, and motor k on joint k (gear 1)."""

    def bad(message: str) -> ValueError:
        return ValueError(f"robot {spec.name!r} ({spec.mjcf}): {message}")

    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    joint_ids = []
    for name in spec.joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise bad(f"no joint {name!r} (from `joints` in the sidecar)")
        if int(model.jnt_type[jid]) not in one_dof:
            raise bad(f"joint {name!r} must be a hinge or slide joint")
        joint_ids.append(jid)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, spec.ee_site) < 0:
        raise bad(f"no site {spec.ee_site!r} (from `ee_site` in the sidecar)")
    if model.nu < spec.dof:
        raise bad(f"has {model.nu} actuators; needs one torque actuator per joint ({spec.dof})")
    for k, (name, jid) in enumerate(zip(spec.joint_names, joint_ids, strict=True)):
        is_motor = (
            model.actuator_trntype[k] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[k, 0] == jid
            and model.actuator_dyntype[k] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[k] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_gainprm[k, 0] == 1.0
            and model.actuator_biastype[k] == mujoco.mjtBias.mjBIAS_NONE
            and model.actuator_gear[k, 0] == 1.0
        )
        if not is_motor:
            raise bad(f"actuator {k} must be a <motor> with gear 1 on joint {name!r}")
        tau_max = spec.limits.torque[k]
        ctrl_ok = np.allclose(model.actuator_ctrlrange[k], [-tau_max, tau_max])
        if not (model.actuator_ctrllimited[k] and ctrl_ok):
            raise bad(f"actuator {k} ({name!r}) needs ctrlrange = +-{tau_max} (limits.torque)")
        if model.jnt_limited[jid]:
            lo, hi = spec.limits.position_lower[k], spec.limits.position_upper[k]
            if not np.allclose(model.jnt_range[jid], [lo, hi], rtol=0.0, atol=1e-9):
                raise bad(f"joint {name!r} range {model.jnt_range[jid].tolist()} != limits [{lo}, {hi}]")
