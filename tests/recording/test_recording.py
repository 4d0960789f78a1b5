"""Rerun recordings: the file verifies, reads back with the expected entities, and places the arm right."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from _helpers import rrd_summary, verify_rrd
from hypothesis import given, settings
from hypothesis import strategies as st
from rerun.chunk import RrdReader
from scipy.spatial.transform import Rotation

from trajsim.limits import JointLimits
from trajsim.planners.polynomial import quintic
from trajsim.recording import record as recording
from trajsim.recording.columns import scalars_column, time_column, vectors_column
from trajsim.recording.geometry import body_names, entity_part, xyzw
from trajsim.results import Event, PlannerResult, PoseReference
from trajsim.robot_spec import RobotSpec
from trajsim.sim.controllers import ControllerConfig
from trajsim.sim.log import SimLog
from trajsim.sim.robot import Robot, load_robot
from trajsim.sim.simulation import simulate
from trajsim.task import JointTask
from trajsim.trajectory import Sample

MJCF = """
<mujoco model="test_arm">
  <option timestep="0.001"/>
  <asset>
    <mesh name="tetra" vertex="0 0 0  0.05 0 0  0 0.05 0  0 0 0.05"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" damping="0.1"/>
      <geom name="base" type="cylinder" size="0.05 0.05" pos="0 0 0.05" rgba="0.2 0.2 0.8 1"/>
      <body name="link2" pos="0 0 0.15" quat="0.9238795 0 0.3826834 0">
        <joint name="j2" type="hinge" axis="0 1 0" damping="0.1"/>
        <geom name="upper" type="capsule" size="0.03 0.1" pos="0 0 0.1" euler="0.3 0 0"/>
        <geom name="knob" type="ellipsoid" size="0.02 0.03 0.04" pos="0.04 0 0"/>
        <body name="link3" pos="0 0 0.2">
          <joint name="j3" type="hinge" axis="0 1 0" damping="0.1"/>
          <geom name="fore" type="box" size="0.02 0.03 0.1" pos="0 0 0.1" quat="0.98 0.1 0.1 0.1"/>
          <geom name="ball" type="sphere" size="0.03" pos="0 0 0.2"/>
          <geom name="tip" type="mesh" mesh="tetra" pos="0.01 0.02 0.22" euler="0.2 0.4 0.1"/>
          <site name="ee" pos="0 0 0.25"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1"/><motor joint="j2"/><motor joint="j3"/>
  </actuator>
</mujoco>
"""
JOINTS = ("j1", "j2", "j3")


@pytest.fixture(scope="module", autouse=True)
def _strict_rerun():
    # Rerun's default turns a bad logging call into a warning and drops the data; here it must raise.
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


@pytest.fixture(autouse=True)
def _no_analytics(monkeypatch: pytest.MonkeyPatch) -> None:
    # Rerun has no RERUN_ANALYTICS switch: its analytics pipeline stays off when `CI` is set
    # (re_analytics pipeline.rs), unless FORCE_RERUN_ANALYTICS is.
    monkeypatch.setenv("CI", "1")
    monkeypatch.delenv("FORCE_RERUN_ANALYTICS", raising=False)


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Robot:
    path = tmp_path_factory.mktemp("model") / "arm.xml"
    path.write_text(MJCF)
    limits = JointLimits(
        position_lower=[-2.0, -1.0, -1.5],
        position_upper=[2.0, 1.0, 1.5],
        velocity=[0.5, 5.0, 5.0],
        acceleration=[20.0, 20.0, 20.0],
        jerk=[np.inf] * 3,
        torque=[50.0] * 3,
    )
    spec = RobotSpec("test_arm", path, JOINTS, limits, np.zeros(3), "ee")
    return Robot(spec, mujoco.MjModel.from_xml_path(str(path)))


def _reference(t: np.ndarray) -> Sample:
    """A smooth rest-start reference with exact derivatives: q = a (1 - cos(w t))."""
    a, w = np.array([0.6, 0.4, -0.5]), np.array([2.0, 3.0, 4.0])
    s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))
    return Sample(t, a * (1.0 - c), a * w * s, a * w**2 * c, -a * w**3 * s)


def _simulate(robot: Robot, duration_s: float = 1.0) -> tuple[SimLog, Sample]:
    """Computed-torque tracking of `_reference` with plain mj_step, logging as the simulator does."""
    model, data = robot.model, mujoco.MjData(robot.model)
    dt = model.opt.timestep
    t = np.arange(round(duration_s / dt) + 1) * dt
    ref = _reference(t)
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("q", "qd", "qdd", "tau", "ee", "eq", "bp", "bq")}
    data.qpos[:] = ref.q[0]
    data.qvel[:] = ref.qd[0]
    mujoco.mj_forward(model, data)
    site = robot.ee_site_id
    for k in range(t.size):
        data.qacc[:] = ref.qdd[k] + 400.0 * (ref.q[k] - data.qpos) + 40.0 * (ref.qd[k] - data.qvel)
        mujoco.mj_inverse(model, data)
        tau = data.qfrc_inverse.copy()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[site])
        for key, value in (
            ("q", data.qpos),
            ("qd", data.qvel),
            ("tau", tau),
            ("ee", data.site_xpos[site]),
            ("eq", quat),
            ("bp", data.xpos),
            ("bq", data.xquat),
        ):
            rows[key].append(np.array(value, copy=True))
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        rows["qdd"].append(data.qacc.copy())
    arr = {k: np.array(v) for k, v in rows.items()}
    log = SimLog(
        t,
        arr["q"],
        arr["qd"],
        arr["qdd"],
        ref.q,
        ref.qd,
        ref.qdd,
        arr["tau"],
        arr["ee"],
        arr["eq"],
        arr["bp"],
        arr["bq"],
        None,
        None,
        0.1,
    )
    return log, ref


@pytest.fixture(scope="module")
def run(robot: Robot) -> tuple[SimLog, Sample]:
    return _simulate(robot)


def _results(run: tuple[SimLog, Sample]) -> list[PlannerResult]:
    log, ref = run
    pose = PoseReference(log.ee_pos + 0.001, log.ee_quat)
    ok = PlannerResult(
        "sine a",
        "sine",
        "ok",
        reference=ref,
        pose_reference=pose,
        log=log,
        events=(Event(0.3, "disturbance", "push on link3"),),
    )
    failed = PlannerResult("broken", "quintic", "failed", error="PlannerError: times not increasing")
    return [ok, failed]


def _read(path: Path) -> dict[str, list[pa.RecordBatch]]:
    """Record batches of the file's recording, by entity path."""
    by_entity: dict[str, list[pa.RecordBatch]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        by_entity.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return by_entity


def _column(batches: list[pa.RecordBatch], name: str) -> tuple[np.ndarray | None, list]:
    """(sim_time in s or None when static, list of per-row values) of component `name`, time-sorted."""
    times, values = [], []
    for b in batches:
        if name not in b.schema.names:
            continue
        values += b.column(name).to_pylist()
        if "sim_time" in b.schema.names:
            times += (b.column("sim_time").cast(pa.int64()).to_numpy() / 1e9).tolist()
    if not times:
        return None, values
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]

def _joints(
    data: dict[str, list[pa.RecordBatch]],
    base: str,
    which: str | None = None,
    joints: tuple[str, ...] = JOINTS,
) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time in s, values (T, len(joints)) or (T, len(joints), n)) of a per-joint series: entity
    `{base}/{joint}`, whose instance 0 is the reference and 1 the simulation (`which` "ref" or
    "actual"; the children `ref`/`actual` where they have different times); `which` None: all
    its instances (tracking error, limits)."""
    times, columns = None, []
    for joint in joints:
        entity, instance = f"{base}/{joint}", {"ref": 0, "actual": 1}.get(which or "")
        if which is not None and entity not in data:
            entity, instance = f"{entity}/{which}", 0
        t, rows = _column(data[entity], "Scalars:scalars")
        assert times is None or np.array_equal(t, times)  # every joint at the same times
        times = t
        rows = np.array(rows, dtype=float)
        columns.append(rows if instance is None else rows[:, instance])
    values = np.stack(columns, axis=1)
    return times, values[..., 0] if values.ndim == 3 and values.shape[2] == 1 else values


@pytest.fixture(scope="module")
def written(robot: Robot, run: tuple[SimLog, Sample], tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("CI", "1")  # module-scoped: the autouse fixture has not run yet
        recording.write_recording(
            path,
            scenario_name="test",
            robot=robot,
            results=_results(run),
            scenario_text="a sine",
            pose_rate_hz=1000.0,
            table_markdown="| a | b |\n|---|---|\n| 1 | 2 |",
        )
    return path, _read(path)


def test_file_verifies_with_rerun_cli(written) -> None:
    path, _ = written
    verify_rrd(path)


def test_entities_and_sample_counts(written, run, robot) -> None:
    _, data = written
    log, _ = run
    root = "/" + entity_part("sine a")
    for q in ("position", "velocity", "acceleration", "jerk"):  # reference and simulation on one entity
        assert {f"{root}/joints/{q}/{j}" for j in JOINTS} <= set(data)
    # the reference torque is computed at <= 1000 samples: children `ref` and `actual` apart
    assert {f"{root}/joints/torque/{j}/{w}" for j in JOINTS for w in ("ref", "actual")} <= set(data)
    # one row per logged sample, one entity per joint, the logged float64 values exactly
    for which, expected in (("actual", log.q), ("ref", log.q_ref)):
        t, values = _joints(data, f"{root}/joints/position", which)
        np.testing.assert_allclose(t, log.t, atol=1e-9)
        np.testing.assert_array_equal(values, expected)
    np.testing.assert_array_equal(_joints(data, f"{root}/joints/acceleration", "actual")[1], log.qdd)
    np.testing.assert_array_equal(_joints(data, f"{root}/joints/torque", "actual")[1], log.tau)
    # the reference jerk is the analytic one of `_reference` (q = a (1 - cos w t)), not a difference quotient
    _, jerk = _joints(data, f"{root}/joints/jerk", "ref")
    a, w = np.array([0.6, 0.4, -0.5]), np.array([2.0, 3.0, 4.0])
    np.testing.assert_allclose(jerk, -a * w**3 * np.sin(np.outer(log.t, w)), atol=1e-12)
    t, err = _joints(data, f"{root}/joints/tracking_error")
    assert len(err) == log.steps
    np.testing.assert_allclose(err, log.q_ref - log.q, atol=1e-12)
    # unlimited jerk draws no limit; a finite velocity limit is constant at +/- the limit over the run
    assert not any(e.startswith("/limits/jerk") for e in data)
    t, bounds = _joints(data, "/limits/velocity")
    np.testing.assert_allclose(t, [log.t[0], log.t[-1]], atol=1e-9)
    assert bounds.tolist() == [[[-0.5, 0.5], [-5.0, 5.0], [-5.0, 5.0]]] * 2
    # the rigid test arm has no motor side: no deflection series
    assert not any("/deflection" in e for e in data)
    for body in ("link1", "link2", "link3"):
        _, tr = _column(data[f"{root}/arm/{body}"], "Transform3D:translation")
        assert len(tr) == log.steps
    assert {"/scenario", "/metrics", f"{root}/ee/path/actual", f"{root}/ee/frames", "/broken/events"} <= set(
        data
    )
    assert not any(e.startswith("/broken/arm") or e.startswith("/broken/joints") for e in data)
    _, text = _column(data["/broken/events"], "TextLog:text")
    _, level = _column(data["/broken/events"], "TextLog:level")
    assert "times not increasing" in str(text) and "ERROR" in str(level)


def test_ee_path_equals_mujoco_site_positions(written, run, robot) -> None:
    _, data = written
    log, _ = run
    model, d = robot.model, mujoco.MjData(robot.model)
    expected = np.empty((log.steps, 3))
    for k in range(log.steps):
        d.qpos[robot.qpos_adr] = log.q[k]
        mujoco.mj_kinematics(model, d)
        expected[k] = d.site_xpos[robot.ee_site_id]
    root = "/" + entity_part("sine a")
    _, v = _column(data[f"{root}/ee/position/actual"], "Scalars:scalars")
    np.testing.assert_allclose(np.array(v), expected, rtol=0, atol=1e-9)  # instances x, y, z; float64
    _, v = _column(data[f"{root}/ee/position/ref"], "Scalars:scalars")
    np.testing.assert_allclose(np.array(v), log.ee_pos + 0.001, rtol=0, atol=1e-12)  # the fixture's reference
    _, err = _column(data[f"{root}/ee/position_error_m"], "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(err), np.sqrt(3) * 0.001, rtol=1e-9)
    _, strips = _column(data[f"{root}/ee/path/actual"], "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(strips[0][0]), expected, atol=1e-6)  # float32 storage


def _pose_at(data, entity: str, time_s: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Translation and (x, y, z, w) quaternion logged on `entity`, at `time_s` (None: static)."""
    t, tr = _column(data[entity], "Transform3D:translation")
    _, qu = _column(data[entity], "Transform3D:quaternion")
    k = 0 if t is None else int(np.argmin(np.abs(t - time_s)))
    return np.ravel(tr[k]), np.ravel(qu[k])


def _matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(quat_xyzw).as_matrix()


@pytest.mark.parametrize("k", [0, 377, 1000])
def test_body_transform_equals_mujoco_pose(written, run, robot, k: int) -> None:
    _, data = written
    log, _ = run
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = log.q[k]
    mujoco.mj_kinematics(robot.model, d)
    root = "/" + entity_part("sine a")
    for b, body in enumerate(("world", "link1", "link2", "link3")):
        if b == 0:
            continue
        tr, qu = _pose_at(data, f"{root}/arm/{body}", log.t[k])
        np.testing.assert_allclose(tr, d.xpos[b], atol=1e-6)
        # same rotation (a quaternion and its negative are one rotation)
        np.testing.assert_allclose(_matrix(qu), d.xmat[b].reshape(3, 3), atol=1e-6)


def _check_geoms(data, root: str, robot: Robot, q: np.ndarray, time_s: float) -> set[int]:
    """Compose logged body pose, geom pose and shape offsets; compare with MuJoCo's geom frames.

    Returns the geom types checked.
    """
    model, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = q
    mujoco.mj_kinematics(model, d)
    bodies = body_names(model)
    checked = set()
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b == 0 or model.geom_group[g] >= 3:
            continue
        name = entity_part(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}")
        bt, bq = _pose_at(data, f"{root}/arm/{bodies[b]}", time_s)
        gt, gq = _pose_at(data, f"{root}/arm/{bodies[b]}/{name}_{g}", None)
        R = _matrix(bq) @ _matrix(gq)
        origin = bt + _matrix(bq) @ gt
        xmat = d.geom_xmat[g].reshape(3, 3)
        entity = data[f"{root}/arm/{bodies[b]}/{name}_{g}"]
        kind = int(model.geom_type[g])
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            _, offsets = _column(entity, "Capsules3D:translations")
            _, lengths = _column(entity, "Capsules3D:lengths")
            start = origin + R @ np.ravel(offsets[0])
            end = start + R @ np.array([0, 0, np.ravel(lengths[0])[0]])
            half = model.geom_size[g][1]
            np.testing.assert_allclose(start, d.geom_xpos[g] - half * xmat[:, 2], atol=1e-6)
            np.testing.assert_allclose(end, d.geom_xpos[g] + half * xmat[:, 2], atol=1e-6)
        elif kind == mujoco.mjtGeom.mjGEOM_MESH:
            _, verts = _column(entity, "Mesh3D:vertex_positions")
            world = origin + np.array(verts[0]) @ R.T
            mesh = model.geom_dataid[g]
            local = model.mesh_vert[model.mesh_vertadr[mesh] :][: model.mesh_vertnum[mesh]]
            np.testing.assert_allclose(world, d.geom_xpos[g] + local @ xmat.T, atol=1e-5)
        else:
            np.testing.assert_allclose(origin, d.geom_xpos[g], atol=1e-6)
            np.testing.assert_allclose(R, xmat, atol=1e-6)
        checked.add(kind)
    return checked


def test_geoms_placed_where_mujoco_puts_them(written, run, robot) -> None:
    _, data = written
    log, _ = run
    k = 600
    root = "/" + entity_part("sine a")
    g = mujoco.mjtGeom
    kinds = {
        g.mjGEOM_BOX,
        g.mjGEOM_SPHERE,
        g.mjGEOM_CAPSULE,
        g.mjGEOM_CYLINDER,
        g.mjGEOM_ELLIPSOID,
        g.mjGEOM_MESH,
    }
    assert _check_geoms(data, root, robot, log.q[k], log.t[k]) == kinds
    # the tetrahedron's authored corner (0, 0, 0) is where the MJCF put it: link3 frame + geom pos
    d = mujoco.MjData(robot.model)
    d.qpos[robot.qpos_adr] = log.q[k]
    mujoco.mj_kinematics(robot.model, d)
    tip = d.xpos[3] + d.xmat[3].reshape(3, 3) @ np.array([0.01, 0.02, 0.22])
    bt, bq = _pose_at(data, f"{root}/arm/link3", log.t[k])
    mesh_id = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_GEOM, "tip")
    gt, gq = _pose_at(data, f"{root}/arm/link3/tip_{mesh_id}", None)
    _, verts = _column(data[f"{root}/arm/link3/tip_{mesh_id}"], "Mesh3D:vertex_positions")
    world = bt + _matrix(bq) @ gt + np.array(verts[0]) @ (_matrix(bq) @ _matrix(gq)).T
    assert np.min(np.linalg.norm(world - tip, axis=1)) < 1e-6


def test_jaco_meshes_recorded_and_placed(tmp_path) -> None:
    """The shipped Jaco (dm_control meshes), simulated by trajsim, recorded and checked against MuJoCo."""
    jaco = load_robot("jaco")
    task = JointTask(np.vstack([jaco.home, jaco.home + 0.2]), times=np.array([0.0, 0.2]))
    trajectory = quintic(task, JointLimits.unlimited(jaco.dof))
    log = simulate(jaco, trajectory, ControllerConfig(), duration_s=0.25)
    result = PlannerResult("q", "quintic", "ok", reference=trajectory.sample(np.minimum(log.t, 0.2)), log=log)
    path = recording.write_recording(tmp_path / "jaco.rrd", scenario_name="j", robot=jaco, results=[result])
    verify_rrd(path)
    data = _read(path)
    k = 150  # 100 Hz poses from a 1 kHz log: a logged row
    assert mujoco.mjtGeom.mjGEOM_MESH in _check_geoms(data, "/q", jaco, log.q[k], log.t[k])


def test_events_include_disturbance_first_violation_and_divergence(robot, run, tmp_path) -> None:
    log, ref = run
    cut = 800
    diverged = SimLog(
        *(
            getattr(log, f)[:cut]
            for f in (
                "t",
                "q",
                "qd",
                "qdd",
                "q_ref",
                "qd_ref",
                "qdd_ref",
                "tau",
                "ee_pos",
                "ee_quat",
                "body_pos",
                "body_quat",
            )
        ),
        float(log.t[cut - 1]),
        "Nan, Inf or huge value in QACC",
        0.1,
    )
    ref_cut = Sample(*(a[:cut] for a in (ref.t, ref.q, ref.qd, ref.qdd, ref.qddd)))
    result = PlannerResult(
        "d",
        "sine",
        "diverged",
        log=diverged,
        reference=ref_cut,
        events=(Event(0.25, "goal_change", "new goal"),),
    )
    path = recording.write_recording(tmp_path / "d.rrd", scenario_name="s", robot=robot, results=[result])
    t, text = _column(_read(path)["/d/events"], "TextLog:text")
    rows = list(zip(t.tolist(), [str(x) for x in text], strict=True))
    assert any("new goal" in v and abs(tt - 0.25) < 1e-9 for tt, v in rows)
    assert any("QACC" in v and abs(tt - log.t[cut - 1]) < 1e-9 for tt, v in rows)
    # j1's velocity limit 0.5 rad/s: the reference (0.6 * 2 sin 2t) first exceeds it where sin 2t = 0.5/1.2
    first = np.arcsin(0.5 / 1.2) / 2.0
    hits = [tt for tt, v in rows if "reference: j1 velocity" in v]
    assert len(hits) == 1 and first - 1e-3 <= hits[0] <= first + 1e-3


def test_failed_planner_only_still_verifies(robot, tmp_path) -> None:
    failed = PlannerResult("f", "cubic", "failed", error="boom")
    path = recording.write_recording(tmp_path / "f.rrd", scenario_name="s", robot=robot, results=[failed])
    verify_rrd(path)
    assert "/f/events" in _read(path)


def test_atomic_write_replaces_only_on_success(robot, run, tmp_path) -> None:
    target = tmp_path / "keep.rrd"
    target.write_bytes(b"old")
    log, _ = run
    bad_log = SimLog(
        log.t,
        log.q,
        log.qd,
        log.qdd,
        log.q_ref,
        log.qd_ref,
        log.qdd_ref,
        log.tau,
        log.ee_pos,
        log.ee_quat,
        log.body_pos[:, :2],
        log.body_quat[:, :2],
        None,
        None,
        0.1,
    )
    bad = PlannerResult("bad", "x", "ok", log=bad_log)
    with pytest.raises(ValueError, match="body_pos"):
        recording.write_recording(target, scenario_name="s", robot=robot, results=[bad])
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.rrd"]
    recording.write_recording(target, scenario_name="s", robot=robot, results=_results(run))
    assert target.read_bytes()[:3] != b"old" and target.stat().st_size > 1000
    plain = tmp_path / "plain"
    plain.write_bytes(b"")
    assert target.stat().st_mode == plain.stat().st_mode  # the umask's mode, not a temp file's 0600
    plain.unlink()
    assert [p.name for p in tmp_path.iterdir()] == ["keep.rrd"]


def test_colliding_labels_rejected(robot, tmp_path) -> None:
    results = [PlannerResult("a b", "x", "failed"), PlannerResult("a_b", "x", "failed")]
    with pytest.raises(ValueError, match="collide"):
        recording.write_recording(tmp_path / "c.rrd", scenario_name="s", robot=robot, results=results)
    assert list(tmp_path.iterdir()) == []


def _component_values(data: dict[str, list[pa.RecordBatch]]) -> dict[tuple[str, str], list]:
    """Every (entity, column) of a read recording with its time-sorted values, row ids left out."""
    out = {}
    for entity, batches in data.items():
        for name in {n for b in batches for n in b.schema.names}:
            if name not in ("sim_time", "rerun.controls.RowId", "RecordingInfo:start_time"):
                times, values = _column(batches, name)
                out[entity, name] = (None if times is None else times.tolist(), values)
    return out


def test_streamed_recording_equals_one_written_at_the_end(written, robot, run, tmp_path) -> None:
    # `trajsim run` adds each planner as it finishes; the file must hold what write_recording writes.
    path = tmp_path / "streamed.rrd"
    results = _results(run)
    with recording.Recording(
        path, scenario_name="test", robot=robot, scenario_text="a sine", pose_rate_hz=1000.0
    ) as streamed:
        for result in results:
            streamed.add(result)
            assert not path.exists()  # nothing at `path` until the recording is complete
        assert streamed.close("| a | b |\n|---|---|\n| 1 | 2 |") == path
    verify_rrd(path)
    _, at_the_end = written
    got, expected = _component_values(_read(path)), _component_values(at_the_end)
    assert sorted(got) == sorted(expected)
    differ = [key for key in expected if got[key] != expected[key]]  # not `==` on the dicts: huge diffs
    assert not differ, differ
    assert RrdReader(path).blueprints()


def test_recording_left_unclosed_leaves_no_file(robot, run, tmp_path) -> None:
    target = tmp_path / "keep.rrd"
    target.write_bytes(b"old")
    ok, failed = _results(run)
    with (
        pytest.raises(RuntimeError, match="planner crashed"),
        recording.Recording(target, scenario_name="s", robot=robot) as open_recording,
    ):
        open_recording.add(ok)
        raise RuntimeError("planner crashed")
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["keep.rrd"]
    with recording.Recording(target, scenario_name="s", robot=robot) as rec:
        rec.add(failed)
        with pytest.raises(ValueError, match="collides"):
            rec.add(PlannerResult("broken", "cubic", "failed"))
        rec.close()
        with pytest.raises(ValueError, match="closed"):
            rec.add(ok)
    verify_rrd(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.rrd"]


def test_colliding_labels_given_up_front_rejected_before_any_file(robot, tmp_path) -> None:
    with pytest.raises(ValueError, match="collide"):
        recording.Recording(tmp_path / "c.rrd", scenario_name="s", robot=robot, labels=["a b", "a_b"])
    assert list(tmp_path.iterdir()) == []


def test_view(tmp_path, monkeypatch, capsys) -> None:
    with pytest.raises(ValueError, match=r"missing\.rrd"):
        recording.view(tmp_path / "missing.rrd")
    csv = tmp_path / "r.csv"
    csv.write_text("t,q0\n0,0\n")
    with pytest.raises(ValueError, match=r"not a Rerun recording"):
        recording.view(csv)
    f = tmp_path / "r.rrd"
    f.write_bytes(b"RRF2 and the rest")
    monkeypatch.setattr(recording.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="no display") as refused:  # the CLI: exit 2, this one line
        recording.view(f)
    assert "\n" not in str(refused.value) and f"`trajsim view {f} --web`" in str(refused.value)
    assert capsys.readouterr().out == ""
    calls = []
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(
        recording.subprocess,
        "run",
        lambda argv, check: calls.append(argv) or subprocess.CompletedProcess(argv, 3),
    )
    assert recording.view(f) == 3
    assert calls == [[sys.executable, "-m", "rerun", str(f)]]
    # --web: the pinned CLI serves the file to a browser on the ports the printed address names
    # (the server's start and stop: tests/recording/test_view_stop.py, with a real one)
    def served(argv, env):
        calls.append(argv)
        assert env["RUST_LOG"] == "warn"
        return 0

    monkeypatch.setattr(recording, "_serve_until_stopped", served)
    assert recording.view(f, web=True) == 0
    argv = calls[-1]
    assert argv[0] == str(Path(sys.executable).with_name("rerun")) and argv[1] == "--serve-web"
    assert argv[-1] == str(f)
    web, grpc = argv[argv.index("--web-viewer-port") + 1], argv[argv.index("--port") + 1]
    printed = capsys.readouterr().out
    assert f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Frelay" in printed


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1))
def test_quaternion_order_matches_mujoco(v: list[float]) -> None:
    q = np.array(v) / np.linalg.norm(v)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q)
    np.testing.assert_allclose(Rotation.from_quat(xyzw(q)).as_matrix(), mat.reshape(3, 3), atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.text(max_size=20))
def test_entity_part_is_one_safe_segment(text: str) -> None:
    part = entity_part(text)
    assert part and "/" not in part and part.isascii() and entity_part(part) == part


def test_default_pose_rate_thins_3d_but_not_plots(robot, run, tmp_path) -> None:
    log, ref = run
    result = PlannerResult("p", "sine", "ok", reference=ref, log=log)
    path = recording.write_recording(tmp_path / "p.rrd", scenario_name="s", robot=robot, results=[result])
    data = _read(path)
    t_pose, tr = _column(data["/p/arm/link3"], "Transform3D:translation")
    t_plot, _ = _joints(data, "/p/joints/position", "actual")
    assert len(t_plot) == log.steps
    # 100 Hz from a 1 kHz log: every 10th sample, with the last one kept
    np.testing.assert_allclose(t_pose, log.t[::10], atol=1e-9)
    d = mujoco.MjData(robot.model)
    for k in (0, len(t_pose) // 2, len(t_pose) - 1):
        d.qpos[robot.qpos_adr] = log.q[round(t_pose[k] / 1e-3)]
        mujoco.mj_kinematics(robot.model, d)
        np.testing.assert_allclose(np.ravel(tr[k]), d.xpos[3], atol=1e-6)
    with pytest.raises(ValueError, match="pose_rate_hz"):
        recording.write_recording(
            tmp_path / "x.rrd", scenario_name="s", robot=robot, results=[result], pose_rate_hz=0.0
        )


def test_documents_blueprint_and_reference_frames(written, run) -> None:
    path, data = written
    log, _ = run
    assert RrdReader(path).blueprints(), "a default blueprint is stored with the recording"
    # Activated on opening, not only the default: the viewer would keep another run's layout.
    assert "make_active: true, make_default: true" in rrd_summary(path)
    _, text = _column(data["/metrics"], "TextDocument:text")
    _, media = _column(data["/metrics"], "TextDocument:media_type")
    assert text[0] == ["| a | b |\n|---|---|\n| 1 | 2 |"] and media[0] == ["text/markdown"]
    _, scenario = _column(data["/scenario"], "TextDocument:text")
    assert "a sine" in str(scenario[0])
    root = "/" + entity_part("sine a")
    _, vectors = _column(data[f"{root}/ee/frames"], "Arrows3D:vectors")
    _, origins = _column(data[f"{root}/ee/frames"], "Arrows3D:origins")
    vectors, origins = np.array(vectors[0]), np.array(origins[0])
    # first frame: the reference pose at t = 0 (position + 1 mm in the fixture), axes = rotation columns
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, log.ee_quat[0])
    np.testing.assert_allclose(origins[0], log.ee_pos[0] + 0.001, atol=1e-6)
    np.testing.assert_allclose(
        vectors[:3] / np.linalg.norm(vectors[:3], axis=1)[:, None], mat.reshape(3, 3).T, atol=1e-6
    )


def _joint_views(path: Path) -> list[tuple[str, list[str]]]:
    """(name, contents) of every per-joint time-series view of the recording's blueprint;
    and that no view maps or overrides a visualizer (each joint has its own entities)."""
    reader = RrdReader(path)
    views: dict[str, dict] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        parts = chunk.entity_path.split("/")
        if len(parts) < 3 or parts[1] != "view":
            continue
        batch, view = chunk.to_record_batch(), views.setdefault(parts[2], {})
        assert "VisualizerInstruction:component_map" not in batch.schema.names
        columns = (("name", "ViewBlueprint:display_name"), ("class", "ViewBlueprint:class_identifier"),
                   ("contents", "ViewContents:query"))  # fmt: skip
        for key, column in columns:
            if column in batch.schema.names:
                view[key] = batch.column(column).to_pylist()[-1]
    return [(v["name"][0], v["contents"]) for v in views.values()
            if v["class"] == ["TimeSeries"] and "/joints/" in str(v.get("contents"))]  # fmt: skip


def test_limits_only_where_limited_and_per_joint_views_show_their_joint(robot, run, tmp_path) -> None:
    log, ref = run
    limits = robot.limits.with_overrides({"jerk": [np.inf, 30.0, np.inf]})
    mixed = Robot(RobotSpec("test_arm", robot.spec.mjcf, JOINTS, limits, np.zeros(3), "ee"), robot.model)
    results = [PlannerResult(n, "sine", "ok", reference=ref, log=log) for n in ("a", "b")]
    path = recording.write_recording(tmp_path / "m.rrd", scenario_name="s", robot=mixed, results=results)
    data = _read(path)
    assert "/limits/jerk/j1" not in data and "/limits/jerk/j3" not in data  # unlimited joints: none
    _, j2 = _joints(data, "/limits/jerk", joints=("j2",))
    assert j2.tolist() == [[[-30.0, 30.0]]] * 2
    views = _joint_views(path)
    # a grid of one view per joint for each of 5 quantities and the tracking error
    assert sorted(name for name, _ in views) == sorted(JOINTS * 6)
    for name, contents in views:
        quantity = contents[0].split("/")[3]
        # each planner's series of this view's joint only (the entity and its children)
        assert contents[:2] == [f"/{p}/joints/{quantity}/{name}/**" for p in ("a", "b")], contents
        if quantity == "tracking_error":
            assert contents == contents[:2]
            continue
        # a limit is in a joint's plot exactly when that joint has it
        drawn = quantity != "jerk" or name == "j2"
        assert contents[2:] == ([f"/limits/{quantity}/{name}"] if drawn else [])
        for entity in contents[2:]:
            assert entity in data


def test_reference_torque_and_path_match_mujoco(robot, run, tmp_path) -> None:
    """Joint task (no pose reference): the drawn reference path is FK of q_ref, its torque mj_inverse's."""
    log, ref = run
    result = PlannerResult("p", "sine", "ok", reference=ref, log=log)
    data = _read(
        recording.write_recording(tmp_path / "r.rrd", scenario_name="s", robot=robot, results=[result])
    )
    t, tau = _joints(data, "/p/joints/torque", "ref")
    _, strips = _column(data["/p/ee/path/reference"], "LineStrips3D:strips")
    path = np.array(strips[0][0])
    rows = np.round(t / 1e-3).astype(int)
    # 1001 logged samples, thinned to the 1000-sample cap, first and last kept
    assert len(rows) == len(path) == 1000 and rows[0] == 0 and rows[-1] == log.steps - 1
    np.testing.assert_allclose(t, log.t[rows], atol=1e-9)
    # mj_inverse itself, one sample at a time on a fresh MjData of the robot's model
    d = mujoco.MjData(robot.model)
    expected = np.empty((len(rows), robot.dof))
    for k, r in enumerate(rows):
        d.qpos[robot.qpos_adr] = log.q_ref[r]
        d.qvel[robot.dof_adr] = log.qd_ref[r]
        d.qacc[robot.dof_adr] = log.qdd_ref[r]
        mujoco.mj_inverse(robot.model, d)
        expected[k] = d.qfrc_inverse[robot.dof_adr]
    assert np.abs(expected).max() > 1e-3  # a torque that moves, not a trivially matching zero
    np.testing.assert_allclose(np.array(tau), expected, rtol=0, atol=1e-9)
    for k in (0, len(rows) // 3, len(rows) - 1):
        d.qpos[robot.qpos_adr] = log.q_ref[rows[k]]
        mujoco.mj_kinematics(robot.model, d)
        np.testing.assert_allclose(path[k], d.site_xpos[robot.ee_site_id], atol=1e-6)  # float32 storage


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 40), st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_columns_match_rerun_helpers(rows: int, n: int, seed: int) -> None:
    """The hand-built columns are the Arrow arrays Rerun's own `columns` helpers build."""
    values = np.random.default_rng(seed).normal(size=(rows, n))
    (ours,) = scalars_column(values)
    (theirs,) = rr.Scalars.columns(scalars=values)
    assert ours.component_descriptor() == theirs.component_descriptor()
    assert ours.as_arrow_array().equals(theirs.as_arrow_array())
    if rows:
        xyz = values[:, :3] if n >= 3 else np.tile(values[:, :1], (1, 3))
        built = vectors_column(rr.Transform3D.descriptor_translation(), xyz)
        helper = next(iter(rr.Transform3D.columns(translation=xyz)))
        assert built.as_arrow_array().equals(helper.as_arrow_array())


def test_time_column_rounds_to_nanoseconds() -> None:
    t = np.arange(2001) * 1e-3
    nanos = time_column(t).as_arrow_array().cast(pa.int64()).to_numpy()
    assert np.array_equal(nanos, np.arange(2001) * 1_000_000)  # Rerun's own conversion truncates some


PLANAR2 = """
name = "p"
[robot]
model = "planar2"
[sim]
timestep = 0.002
settle = 0.1
{controller}
[task]
waypoints = [[0.0, 0.0], {goal}]
times = [0.0, {duration}]
[[planners]]
kind = "{kind}"
"""


def _record_planar2(
    tmp_path: Path, kind: str, goal: str, duration: float, controller: str = "", plant: str = ""
):
    """Run one planner's planar2 move from rest at 0 and record it: (robot, result, entities read back)."""
    from trajsim.pipeline.run import run_scenario
    from trajsim.scenario.parse import load_scenario

    scenario = tmp_path / "p.toml"
    text = PLANAR2.format(kind=kind, goal=goal, duration=duration, controller=controller)
    scenario.write_text(f"{text}\n{plant}\n")
    robot, result = run_scenario(load_scenario(scenario))
    r = result.planners[kind]
    path = recording.write_recording(tmp_path / "p.rrd", scenario_name="p", robot=robot, results=[r])
    return robot, r, _read(path)


def test_jerk_plots_show_what_the_table_measures(tmp_path) -> None:
    """A cubic stops with an acceleration step: the table counts it as jerk Δa/Δt, in the reference
    and in the simulation that follows it; the recording's jerk plots must show the same peaks."""
    _, r, data = _record_planar2(tmp_path, "cubic", "[0.4, 0.2]", 0.5)
    metrics = r.metrics
    for which, key in (("ref", "peak_jerk_ref_rad_s3"), ("actual", "peak_jerk_sim_rad_s3")):
        _, rows = _joints(data, "/cubic/joints/jerk", which, ("joint1", "joint2"))
        peak = float(np.max(np.abs(np.array(rows))))
        assert peak == pytest.approx(getattr(metrics, key), rel=1e-9), which
    # At the stop sample: the step Δa = 6 h / T^2 of joint 0 over one 2 ms step, plus the
    # polynomial's own jerk there, -12 h / T^3 (q = h (3 s^2 - 2 s^3), s = t / T).
    h, T, dt = 0.4, 0.5, 0.002
    assert metrics.peak_jerk_ref_rad_s3 == pytest.approx(6 * h / T**2 / dt - 12 * h / T**3, rel=1e-9)


def _view_origins(path: Path) -> dict[str, str]:
    """{view entity: its space origin} of the recording's blueprint."""
    reader = RrdReader(path)
    origins: dict[str, str] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins[chunk.entity_path] = batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
    return origins


def test_an_events_view_only_for_a_planner_with_events(robot, run, tmp_path) -> None:
    log, ref = run
    calm = Robot(RobotSpec("calm", robot.spec.mjcf, JOINTS, JointLimits.unlimited(3), np.zeros(3), "ee"),
                 robot.model)  # fmt: skip
    pushed = PlannerResult(
        "a", "sine", "ok", reference=ref, log=log, events=(Event(0.1, "disturbance", "push"),)
    )
    quiet = PlannerResult("b", "sine", "ok", reference=ref, log=log)
    path = recording.write_recording(
        tmp_path / "e.rrd", scenario_name="s", robot=calm, results=[pushed, quiet]
    )
    entities = set(_read(path))
    assert "/a/events" in entities and "/b/events" not in entities
    origins = set(_view_origins(path).values())
    assert "/a/events" in origins and "/b/events" not in origins  # no view of nothing
    assert {"/a", "/b", "/a/status", "/b/status"} <= origins


def test_a_joint_task_records_its_end_effector_reference(tmp_path) -> None:
    """The reference's forward kinematics at every sample, and the distance to it, as for poses."""
    soft = '[controller]\nkind = "pd_gravity"\nkp = 100.0\nkd = 10.0'
    robot, r, data = _record_planar2(tmp_path, "quintic", "[0.4, 0.2]", 0.5, soft)
    _, ref_rows = _column(data["/quintic/ee/position/ref"], "Scalars:scalars")
    _, error = _column(data["/quintic/ee/position_error_m"], "Scalars:scalars")
    # The reference's ee: MuJoCo's forward kinematics of q_ref, here, sample by sample.
    data_ = mujoco.MjData(robot.model)
    site = robot.model.site(robot.ee_site).id
    expected = []
    for q in r.reference.q:
        data_.qpos[robot.qpos_adr] = q
        mujoco.mj_kinematics(robot.model, data_)
        expected.append(data_.site_xpos[site].copy())
    np.testing.assert_allclose(np.array(ref_rows), np.array(expected), atol=1e-12)
    np.testing.assert_allclose(
        np.ravel(error), np.linalg.norm(np.array(expected) - r.log.ee_pos, axis=1), atol=1e-12
    )
    assert np.max(error) > 1e-4  # a soft PD lags: there is an error to see


def test_torque_saturation_is_an_event_at_its_first_sample(tmp_path) -> None:
    robot, r, data = _record_planar2(tmp_path, "quintic", "[1.5, 0.0]", 0.3)  # ~4x joint 1's torque
    times, texts = _column(data["/quintic/events"], "TextLog:text")
    saturated = [(t, x[0]) for t, x in zip(times, texts, strict=True) if "[saturation]" in x[0]]
    at = np.abs(r.log.tau) >= robot.limits.torque * (1 - 1e-12)  # MuJoCo clamped it to the limit
    first = {j: r.log.t[np.argmax(at[:, j])] for j in range(2) if at[:, j].any()}
    assert first, "the quintic must saturate a joint for this test"
    assert [t for t, _ in saturated] == pytest.approx(sorted(first.values()), abs=1e-9)
    assert "joint1 torque saturated at" in saturated[0][1]


def test_deflection_and_residual_window_per_joint_are_what_the_metrics_read(tmp_path) -> None:
    """Elastic planar2 ([plant] realistic): each joint's deflection is q - q_motor, and its window
    lines span the settle window at the least and greatest error there, whose widest gap over
    the joints is `residual_vibration_rad` (and the largest deflection `deflection_max_rad`)."""
    realistic = '[plant]\npreset = "realistic"'
    _, r, data = _record_planar2(tmp_path, "quintic", "[0.4, 0.2]", 0.4, plant=realistic)
    log, metrics, joints = r.log, r.metrics, ("joint1", "joint2")
    t, deflection = _joints(data, "/quintic/joints/deflection", joints=joints)
    np.testing.assert_allclose(t, log.t, atol=1e-9)
    np.testing.assert_array_equal(deflection, log.q - log.q_motor)
    assert np.abs(deflection).max() == pytest.approx(metrics.deflection_max_rad, rel=1e-12)
    assert metrics.deflection_max_rad > 1e-5  # elastic: there is a deflection to see
    k0 = int(np.searchsorted(log.t, 0.4 - 1e-9))  # the first sample at the reference's end (0.4 s)
    error = (log.q_ref - log.q)[k0:]
    spans = []
    for j, joint in enumerate(joints):
        t, rows = _column(data[f"/quintic/joints/tracking_error/{joint}/window"], "Scalars:scalars")
        np.testing.assert_allclose(t, [log.t[k0], log.t[-1]], atol=1e-9)
        assert rows == [[error[:, j].min(), error[:, j].max()]] * 2
        spans.append(rows[0][1] - rows[0][0])
    assert max(spans) == pytest.approx(metrics.residual_vibration_rad, rel=1e-12)
    assert metrics.residual_vibration_rad > 0.0


def test_a_rigid_arm_has_no_deflection_tab_an_elastic_one_has(robot, run) -> None:
    from trajsim.recording.blueprint import Logged, layout_tabs

    log, ref = run
    result = [PlannerResult("a", "sine", "ok", reference=ref, log=log)]
    names = [t.name for t in layout_tabs(robot, result)]
    assert "deflection" not in names and names[-2:] == ["tracking error", "end effector"]
    names = [t.name for t in layout_tabs(robot, result, {"a": Logged(deflection=True)})]
    assert names[-3:] == ["tracking error", "deflection", "end effector"]


def test_batched_layout_holds_the_components_rerun_logs(robot, run) -> None:
    """`layout_batch` names an archetype's components itself (once per class, for speed): every
    part of a real layout gives the same components, types and values as Rerun's own
    `as_component_batches`, so a Rerun release that renames one fails here, not in the viewer."""
    import rerun.blueprint as rrb

    from trajsim.recording import layout_batch
    from trajsim.recording.blueprint import build_blueprint

    parts: list = []

    class Keep:
        def log(self, path: str, entity, *extra, static: bool = False) -> None:
            parts.extend((entity, *extra))

    rrb.Blueprint._log_to_stream(build_blueprint(robot, _results(run)), Keep())
    archetypes = [p for p in parts if isinstance(p, rr.AsComponents)]
    assert len({type(p) for p in archetypes}) >= 5  # views, containers, properties: the fast path
    for part in parts:
        ours = [(c, a, t, v) for c, a, t, v in layout_batch._components(part) if v is not None]
        theirs = [
            (d.component, d.archetype, d.component_type, b.as_arrow_array())
            for b in (part.as_component_batches() if hasattr(part, "as_component_batches") else part)
            for d in [b.component_descriptor()]
        ]
        assert [x[:3] for x in ours] == [x[:3] for x in theirs], type(part).__name__
        assert all(o[3].equals(t[3]) for o, t in zip(ours, theirs, strict=True)), type(part).__name__


def _tab_names(path: Path) -> list[str]:
    """The names of the recording's tabs in the order its blueprint's Tabs container holds them."""
    reader = RrdReader(path)
    containers: dict[str, dict] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        if chunk.entity_path.startswith("/container/"):
            batch = chunk.to_record_batch()
            containers.setdefault(chunk.entity_path.removeprefix("/"), {}).update(
                {name.split(":")[1]: batch.column(name).to_pylist()[-1]
                 for name in batch.schema.names if name.startswith("ContainerBlueprint:")})  # fmt: skip
    (tabs,) = [c for c in containers.values() if c["container_kind"] == [1]]  # Rerun's ContainerKind.Tabs
    return [containers[child]["display_name"][0] for child in tabs["contents"]]


def test_the_file_holds_the_tabs_layout_tabs_says_in_order(robot, run, tmp_path) -> None:
    """What the viewer check is told (`Recording.tabs`) is what the file's layout holds, and an
    elastic planner adds its deflection tab where `TABS` puts it."""
    from trajsim.recording.blueprint import TABS

    log, ref = run
    for elastic in (False, True):
        logged = dataclasses.replace(log, q_motor=log.q + 1e-3, qd_motor=log.qd) if elastic else log
        result = PlannerResult("a", "sine", "ok", reference=ref, log=logged)
        rec = recording.Recording(tmp_path / f"{elastic}.rrd", scenario_name="s", robot=robot)
        rec.add(result)
        path = rec.close()
        names = _tab_names(path)
        assert names == [t.name for t in rec.tabs]
        assert names == [n for n in TABS if elastic or n != "deflection"]


def test_readme_lists_the_tabs_in_their_order() -> None:
    from trajsim.recording.blueprint import TABS

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    sentence = readme[readme.index("Its tabs, in order:") :].split("(`trajsim.recording.blueprint.TABS`)")[0]
    assert re.findall(r"`([^`]+)`", sentence) == list(TABS), sentence
