"""The 3D views' camera frames the whole arm."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trajsim.recording.blueprint import body_box, eye_pose, overview_aspect

TAN_HALF_FOV_Y = np.tan(np.deg2rad(55.0) / 2)  # Rerun's 3D views: 55 degrees vertically


def _result(body_pos: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(log=SimpleNamespace(steps=body_pos.shape[0], body_pos=body_pos))


@given(
    seed=st.integers(0, 2**32 - 1),
    reach=st.floats(0.05, 3.0),
    offset=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    aspect=st.floats(0.25, 3.0),
)
def test_every_body_lies_inside_the_view(seed: int, reach: float, offset, aspect: float) -> None:
    """Projected as Rerun's perspective eye does (vertical field of view, the pane's aspect
    ratio widening or narrowing it sideways), every body origin lies inside the pane."""
    rng = np.random.default_rng(seed)
    logs = [_result(np.asarray(offset) + reach * rng.uniform(-1, 1, (50, 9, 3))) for _ in range(2)]
    position, target = eye_pose(logs, aspect)
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    points = np.concatenate([r.log.body_pos.reshape(-1, 3) for r in logs] + [np.zeros((1, 3))])
    rays = points - position
    depth = rays @ forward
    assert depth.min() > 0.0  # all in front of the eye
    assert np.abs(rays @ right / depth).max() < TAN_HALF_FOV_Y * aspect
    assert np.abs(rays @ up / depth).max() < TAN_HALF_FOV_Y
    # and close enough that the arm is not a speck: the box spans at least a fifth of the view
    # across its narrower side
    size = np.ptp(points, axis=0).max()
    across = 2 * TAN_HALF_FOV_Y * min(aspect, 1.0) * np.linalg.norm(target - position)
    assert size / across > 1 / 5


def test_a_narrow_pane_backs_the_eye_off_and_a_wide_one_does_not_need_to() -> None:
    arm = [_result(np.random.default_rng(0).uniform([-0.1, -0.5, 0.0], [0.6, 0.5, 0.9], (40, 9, 3)))]
    distance = {a: np.linalg.norm(np.subtract(*eye_pose(arm, a))) for a in (0.4, 1.0, 2.0)}
    assert distance[0.4] > 1.5 * distance[1.0]
    assert distance[2.0] <= distance[1.0]
    # four planners and the documents side by side at 1280 px: panes about half as wide as tall
    assert 0.4 < overview_aspect(5, 4 / 5) < 0.6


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
