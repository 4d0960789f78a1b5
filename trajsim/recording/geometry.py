"""The arm in 3D for a Rerun recording: static geom shapes, body poses over time, end-effector paths.

Each MuJoCo body becomes the entity `{root}/arm/{body}` whose `Transform3D`
(world pose, from `SimLog.body_pos` / `body_quat`) is sent as columns on the
`sim_time` timeline. Each geom becomes a child `{root}/arm/{body}/{geom}_{id}` with
a static `Transform3D` holding its pose in the body frame (`model.geom_pos`,
`model.geom_quat`) and its shape at that child's origin, so Rerun's transform
hierarchy composes world <- body <- geom exactly as MuJoCo does.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from trajsim.recording.columns import TimeIndex, scalars_column, time_column, vectors_column
from trajsim.results import PoseReference
from trajsim.rotations import angle_between
from trajsim.sim.log import SimLog

_FRAME_AXIS_LENGTH_M = 0.05
_FRAME_COUNT = 6
_VISIBLE_GROUPS = 3  # MuJoCo's viewer shows geom groups 0-2; group 3+ are usually collision copies
ERROR_RGB = (120, 60, 160)  # end-effector errors: one colour, apart from the x/y/z axes
_AXIS_COLORS = np.array([[230, 40, 40], [40, 200, 40], [40, 80, 230]], dtype=np.uint8)


def entity_part(text: str) -> str:
    """`text` as one entity-path segment: characters other than letters, digits, `_-.` become `_`."""
    part = re.sub(r"[^A-Za-z0-9_.\-]", "_", text.strip())
    return part or "_"


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternions as Rerun's (x, y, z, w), along the last axis."""
    return np.asarray(quat_wxyz, dtype=float)[..., [1, 2, 3, 0]]


def body_names(model: mujoco.MjModel) -> list[str]:
    """Unique entity names of the model's bodies (unnamed ones become `body{i}`)."""
    names: list[str] = []
    for i in range(model.nbody):
        name = entity_part(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or f"body{i}")
        names.append(name if name not in names else f"{name}_{i}")
    return names


def _geom_rgba(model: mujoco.MjModel, geom_id: int) -> np.ndarray:
    """The geom's colour as RGBA bytes (its material's colour when it has one, as MuJoCo renders)."""
    matid = int(model.geom_matid[geom_id])
    rgba = model.mat_rgba[matid] if matid >= 0 else model.geom_rgba[geom_id]
    return np.clip(np.round(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def geom_shape(model: mujoco.MjModel, geom_id: int) -> rr.AsComponents | None:
    """The Rerun archetype of one geom, in the geom's own frame; None for kinds not drawn.

    MuJoCo centres capsules and cylinders on their frame along z with half-length
    `size[1]`; Rerun's `Capsules3D` starts at the origin and extends `length` along
    +z, so the capsule is shifted by -size[1]. `Cylinders3D` is centred like MuJoCo's.
    """
    kind = int(model.geom_type[geom_id])
    size = np.asarray(model.geom_size[geom_id], dtype=float)
    color = _geom_rgba(model, geom_id)
    g = mujoco.mjtGeom
    if kind == g.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if kind == g.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size[:3]], colors=[color], fill_mode="solid")
    if kind == g.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], colors=[color], fill_mode="solid")
    if kind == g.mjGEOM_CAPSULE:
        return rr.Capsules3D(
            lengths=[2.0 * size[1]], radii=[size[0]], translations=[[0.0, 0.0, -size[1]]], colors=[color]
        )
    if kind == g.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], colors=[color], fill_mode="solid")
    if kind == g.mjGEOM_PLANE:
        # Not drawn: the shipped floors are 4-6 m squares, and Rerun frames a 3D view on all it
        # shows, so the arm came out a few percent of the view; the view's own grid is the floor.
        return None
    if kind == g.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom_id])
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        return rr.Mesh3D(
            vertex_positions=model.mesh_vert[v0 : v0 + nv],
            triangle_indices=model.mesh_face[f0 : f0 + nf],
            albedo_factor=color,
        )
    return None  # height fields and SDFs: not needed for the shipped arms


def _drawn_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geoms to draw: those in the viewer's default groups, or all when none are."""
    visible = np.flatnonzero(model.geom_group < _VISIBLE_GROUPS)
    return visible if visible.size else np.arange(model.ngeom)


Geometry = list[tuple[str, tuple[rr.AsComponents, ...]]]
"""(entity path below `{root}/arm`, static archetypes) of each drawn geom and the world body."""


def arm_geometry(model: mujoco.MjModel) -> Geometry:
    """Every drawn geom as a child of its body's entity: pose in the body frame and shape.

    Built once per recording and logged under each planner's root, since
    building the archetypes (their Arrow conversion) costs more than logging them.
    """
    bodies = body_names(model)
    # The world body never moves: one static identity pose.
    out: Geometry = [(bodies[0], (rr.Transform3D(translation=[0.0, 0.0, 0.0]),))]
    for geom_id in _drawn_geoms(model):
        shape = geom_shape(model, int(geom_id))
        if shape is None:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geom_id)) or f"geom{geom_id}"
        path = f"{bodies[int(model.geom_bodyid[geom_id])]}/{entity_part(name)}_{geom_id}"
        pose = rr.Transform3D(
            translation=model.geom_pos[geom_id], quaternion=rr.Quaternion(xyzw=xyzw(model.geom_quat[geom_id]))
        )
        out.append((path, (pose, shape)))
    return out


def log_arm_geometry(rec: rr.RecordingStream, root: str, geometry: Geometry) -> None:
    """The static arm of `arm_geometry` under `{root}/arm`."""
    for path, archetypes in geometry:
        rec.log(f"{root}/arm/{path}", *archetypes, static=True)


def pose_rows(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Row indices thinning samples at times `t` to about `rate_hz`, keeping the first and last."""
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"`pose_rate_hz` must be positive and finite, got {rate_hz!r}")
    if t.size < 3:
        return np.arange(t.size)
    dt = float(np.median(np.diff(t)))
    stride = max(1, int(np.floor(1.0 / (rate_hz * dt) + 1e-9))) if dt > 0 else 1
    rows = np.arange(0, t.size, stride)
    return rows if rows[-1] == t.size - 1 else np.append(rows, t.size - 1)


def log_body_poses(
    rec: rr.RecordingStream, root: str, model: mujoco.MjModel, log: SimLog, rate_hz: float
) -> None:
    """Each moving body's world pose at about `rate_hz`, one `send_columns` per body.

    The viewer animates at display rate, so poses are thinned (1 kHz poses
    would triple the file for no visible difference); plots keep every sample.
    """
    if log.body_pos.shape[1:] != (model.nbody, 3) or log.body_quat.shape[1:] != (model.nbody, 4):
        raise ValueError(
            f"`log.body_pos` / `log.body_quat` must hold {model.nbody} bodies, "
            f"got shapes {log.body_pos.shape} and {log.body_quat.shape}"
        )
    t = log.t if log.body_rows is None else log.t[log.body_rows]  # the run path keeps 100 Hz
    rows = pose_rows(t, rate_hz)
    index = [time_column(t[rows])]
    pos = log.body_pos[rows]
    quat = xyzw(log.body_quat[rows])
    for b, name in enumerate(body_names(model)[1:], start=1):
        columns = [
            vectors_column(rr.Transform3D.descriptor_translation(), pos[:, b]),
            vectors_column(rr.Transform3D.descriptor_quaternion(), quat[:, b]),
        ]
        rec.send_columns(f"{root}/arm/{name}", indexes=index, columns=columns)


def log_ee(
    rec: rr.RecordingStream,
    root: str,
    log: SimLog,
    pose_ref: PoseReference | None,
    ref_path: np.ndarray | None,
    times: TimeIndex | None = None,
) -> tuple[bool, bool]:
    """End-effector paths (static line strips), position series (float64; x, y, z instances), frames,
    and the errors against the reference: `ee/position_error_m` (m) and, for a pose reference,
    `ee/orientation_error_rad` (the rotation angle between reference and simulation, rad).

    `times` shares time columns with the planner's other series. Returns which of the two
    error series it logged (the layout plots those only).
    """
    times = times or TimeIndex()
    rec.log(f"{root}/ee/path/actual", rr.LineStrips3D([log.ee_pos], colors=[[255, 140, 0]]), static=True)
    if ref_path is not None:
        rec.log(
            f"{root}/ee/path/reference", rr.LineStrips3D([ref_path], colors=[[60, 120, 255]]), static=True
        )
    # x, y, z as the 3 instances of one entity: one call and one row id per sample, not three.
    axes = rr.SeriesLines(colors=_AXIS_COLORS, names=["x", "y", "z"], widths=[1.5] * 3)
    rec.log(f"{root}/ee/position/actual", axes, static=True)
    rec.send_columns(f"{root}/ee/position/actual", times(log.t), scalars_column(log.ee_pos))
    # The reference position: the pose reference's, or a joint reference's forward kinematics
    # when it was measured at every logged sample.
    if pose_ref is not None:
        position = pose_ref.position
    elif ref_path is not None and ref_path.shape[0] == log.steps:
        position = ref_path
    else:
        return False, False
    n = min(position.shape[0], log.steps)
    index = times(log.t[:n])
    ref_axes = rr.SeriesLines(
        colors=_AXIS_COLORS // 2 + 127, names=["x ref", "y ref", "z ref"], widths=[1.0] * 3
    )
    rec.log(f"{root}/ee/position/ref", ref_axes, static=True)
    rec.send_columns(f"{root}/ee/position/ref", index, scalars_column(position[:n]))
    error_m = np.linalg.norm(position[:n] - log.ee_pos[:n], axis=1)
    rec.log(f"{root}/ee/position_error_m", _error_style("position error (m)"), static=True)
    rec.send_columns(f"{root}/ee/position_error_m", index, scalars_column(error_m))
    if pose_ref is None:
        return True, False
    angle_rad = angle_between(pose_ref.quaternion[:n], log.ee_quat[:n])
    rec.log(f"{root}/ee/orientation_error_rad", _error_style("orientation error (rad)"), static=True)
    rec.send_columns(f"{root}/ee/orientation_error_rad", index, scalars_column(angle_rad))
    rows = np.unique(np.linspace(0, n - 1, _FRAME_COUNT).astype(int))
    rot = Rotation.from_quat(pose_ref.quaternion[rows], scalar_first=True).as_matrix()  # (K, 3, 3)
    vectors = _FRAME_AXIS_LENGTH_M * np.swapaxes(rot, 1, 2).reshape(-1, 3)  # rows: x, y, z axes per frame
    origins = np.repeat(pose_ref.position[rows], 3, axis=0)
    colors = np.tile(_AXIS_COLORS, (rows.size, 1))
    rec.log(f"{root}/ee/frames", rr.Arrows3D(vectors=vectors, origins=origins, colors=colors), static=True)
    return True, True


def _error_style(name: str) -> rr.SeriesLines:
    return rr.SeriesLines(colors=[ERROR_RGB], names=[name], widths=[1.5])
