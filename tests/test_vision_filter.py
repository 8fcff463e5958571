"""The expert's corner filters: averaging shrinks the noise, the held filter follows the palm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controllers.vision_filter import CornerAverage, HeldCorners


def test_corner_average_shrinks_noise_by_square_root_of_count() -> None:
    rng = np.random.default_rng(0)
    true = rng.uniform(-0.02, 0.02, size=(5, 3))
    average = CornerAverage()
    for _ in range(400):
        average.add(true + rng.normal(0.0, 0.005, size=true.shape))
    assert average.count == 400
    assert np.std(average.mean() - true) < 0.005 / 10.0


def test_corner_average_raises_error_before_any_reading() -> None:
    with pytest.raises(ValueError, match="count=0"):
        CornerAverage().mean()


def test_corner_average_raises_error_if_shapes_change() -> None:
    average = CornerAverage()
    average.add(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"\(5, 3\)"):
        average.add(np.zeros((5, 3)))


def test_held_corners_follow_an_object_moving_with_the_palm() -> None:
    rng = np.random.default_rng(1)
    in_hand = rng.uniform(-0.02, 0.02, size=(5, 3))
    held = HeldCorners(gain=0.05)
    for k in range(300):
        rot = Rotation.from_rotvec([0.0, 0.0, 0.01 * k]).as_matrix()
        pos = np.array([0.001 * k, 0.0, 0.5])
        world = in_hand @ rot.T + pos
        out = held.update(world + rng.normal(0.0, 0.005, size=world.shape), pos, rot)
    assert np.std(out - world) < 0.0025


def test_held_corners_raise_error_on_gain_outside_unit_interval() -> None:
    with pytest.raises(ValueError, match=r"gain=0\.0"):
        HeldCorners(gain=0.0)
