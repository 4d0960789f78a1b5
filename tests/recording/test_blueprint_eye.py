"""The 3D views' camera frames the whole arm."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trajsim.recording.blueprint import body_box, eye_pose

HALF_FOV_RAD = np.deg2rad(25.0)  # Rerun's 3D views open at about 55 degrees vertically


def _result(body_pos: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(log=SimpleNamespace(steps=body_pos.shape[0], body_pos=body_pos))


@given(
    seed=st.integers(0, 2**32 - 1),
    reach=st.floats(0.05, 3.0),
    offset=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
)
def test_every_body_lies_inside_the_view(seed: int, reach: float, offset: tuple[float, float, float]) -> None:
    rng = np.random.default_rng(seed)
    logs = [_result(np.asarray(offset) + reach * rng.uniform(-1, 1, (50, 9, 3))) for _ in range(2)]
    position, target = eye_pose(logs)
    axis = (target - position) / np.linalg.norm(target - position)
    points = np.concatenate([r.log.body_pos.reshape(-1, 3) for r in logs] + [np.zeros((1, 3))])
    rays = points - position
    angle = np.arccos(np.clip(rays @ axis / np.linalg.norm(rays, axis=1), -1.0, 1.0))
    assert angle.max() < HALF_FOV_RAD
    # and close enough that the arm is not a speck: the box spans at least a fifth of the view
    size = np.ptp(points, axis=0).max()
    assert size / np.linalg.norm(target - position) > 2 * np.tan(HALF_FOV_RAD) / 5


def test_no_log_no_camera() -> None:
    assert eye_pose([SimpleNamespace(log=None)]) is None


@given(seed=st.integers(0, 2**32 - 1), poses=st.integers(1, 40), bodies=st.integers(1, 12))
def test_body_box_is_the_box_of_every_body_origin(seed: int, poses: int, bodies: int) -> None:
    """The time-first reduction gives exactly the box of the (P * nbody, 3) points."""
    body_pos = np.random.default_rng(seed).normal(size=(poses, bodies, 3)).astype(np.float32)
    lo, hi = body_box(SimpleNamespace(body_pos=body_pos))
    points = body_pos.reshape(-1, 3)
    np.testing.assert_array_equal(lo, points.min(axis=0))
    np.testing.assert_array_equal(hi, points.max(axis=0))
