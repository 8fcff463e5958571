"""The vision sensor and the pose estimate controllers make from it (palm_roll_env.vision)."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import palm_roll_env  # noqa: F401
from palm_roll_env.catalogue import get_prism, prism_names
from palm_roll_env.vision import VisionSensor, estimate_pose, spread_corners

CUBE_CORNERS = get_prism("cube").vertices3d()


def random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    rot = Rotation.random(random_state=rng).as_matrix()
    pos = rng.uniform(-1.0, 1.0, size=3)
    return pos, rot


@pytest.mark.parametrize("k", range(3, 9))
def test_estimate_pose_recovers_a_random_pose_exactly_without_noise(k: int) -> None:
    rng = np.random.default_rng(k)
    model = CUBE_CORNERS[spread_corners(CUBE_CORNERS, k)]
    for _ in range(20):
        pos, rot = random_pose(rng)
        est_pos, est_rot = estimate_pose(model, model @ rot.T + pos)
        np.testing.assert_allclose(est_pos, pos, atol=1e-9)
        np.testing.assert_allclose(est_rot, rot, atol=1e-9)
        np.testing.assert_allclose(est_rot @ est_rot.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(est_rot) == pytest.approx(1.0)


@settings(max_examples=50, deadline=None)
@given(
    prism=st.sampled_from(prism_names()),
    k=st.integers(3, 8),
    seed=st.integers(0, 2**32 - 1),
)
def test_estimate_pose_is_exact_for_every_catalogue_prism(prism: str, k: int, seed: int) -> None:
    corners = get_prism(prism).vertices3d()
    model = corners[spread_corners(corners, k)]
    pos, rot = random_pose(np.random.default_rng(seed))
    est_pos, est_rot = estimate_pose(model, model @ rot.T + pos)
    np.testing.assert_allclose(est_pos, pos, atol=1e-9)
    np.testing.assert_allclose(est_rot, rot, atol=1e-9)


def _rms_position_error(noise_std: float, k: int, trials: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    sensor = VisionSensor(CUBE_CORNERS, k, noise_std)
    errors = []
    for _ in range(trials):
        pos, rot = random_pose(rng)
        est_pos, _ = estimate_pose(sensor.model_points, sensor.measure(pos, rot, rng))
        errors.append(est_pos - pos)
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.mark.parametrize("k", [3, 8])
def test_the_position_error_scales_with_the_noise(k: int) -> None:
    small = _rms_position_error(0.0005, k, trials=1500, seed=1)
    large = _rms_position_error(0.005, k, trials=1500, seed=2)
    assert large / small == pytest.approx(10.0, rel=0.1)
    # Per axis the error is at least that of the mean of k noisy points, and not much more
    # than one point's noise.
    for std, rms in ((0.0005, small), (0.005, large)):
        assert 0.9 * std / np.sqrt(k) < rms < 2.0 * std


def test_more_tracked_corners_give_a_better_position_estimate() -> None:
    assert _rms_position_error(0.002, 8, 1500, seed=3) < _rms_position_error(0.002, 3, 1500, 4)


@pytest.mark.parametrize("prism", prism_names())
def test_spread_corners_gives_distinct_non_collinear_corners_starting_at_corner_0(
    prism: str,
) -> None:
    corners = get_prism(prism).vertices3d()
    for count in range(3, len(corners) + 1):
        chosen = spread_corners(corners, count)
        assert chosen.dtype == np.intp
        assert len(chosen) == count
        assert len(set(chosen.tolist())) == count
        assert chosen[0] == 0
        points = corners[chosen]
        for a, b, c in itertools.combinations(points, 3):
            area = np.linalg.norm(np.cross(b - a, c - a))
            assert area > 1e-6, (prism, count)
    # The second corner is the farthest from corner 0.
    distances = np.linalg.norm(corners - corners[0], axis=1)
    assert distances[spread_corners(corners, 3)[1]] == distances.max()


def test_spread_corners_is_a_prefix_of_the_larger_choices() -> None:
    full = spread_corners(CUBE_CORNERS, 8)
    for count in range(3, 8):
        np.testing.assert_array_equal(spread_corners(CUBE_CORNERS, count), full[:count])


@pytest.mark.parametrize("count", [2, 0, -1, 9])
def test_spread_corners_refuses_a_count_outside_3_to_n(count: int) -> None:
    with pytest.raises(ValueError, match="vision_vertices"):
        spread_corners(CUBE_CORNERS, count)


GOOD = CUBE_CORNERS[:4]


@pytest.mark.parametrize(
    ("model", "observed"),
    [
        pytest.param(GOOD[:2], GOOD[:2], id="two-points"),
        pytest.param(GOOD, GOOD[:3], id="count-mismatch"),
        pytest.param(GOOD[:, :2], GOOD[:, :2], id="two-columns"),
        pytest.param(GOOD.ravel(), GOOD.ravel(), id="flat"),
        pytest.param(GOOD, np.where(np.eye(4, 3, dtype=bool), np.nan, GOOD), id="nan"),
        pytest.param(np.full((4, 3), np.inf), GOOD, id="inf"),
    ],
)
def test_estimate_pose_refuses_bad_inputs(model: np.ndarray, observed: np.ndarray) -> None:
    with pytest.raises(ValueError, match="estimate_pose"):
        estimate_pose(model, observed)


@pytest.mark.parametrize("std", [-0.001, np.nan, np.inf])
def test_a_vision_sensor_refuses_a_bad_noise_std(std: float) -> None:
    with pytest.raises(ValueError, match="vision_noise_std"):
        VisionSensor(CUBE_CORNERS, 3, std)
    sensor = VisionSensor(CUBE_CORNERS, 3, 0.0)
    with pytest.raises(ValueError, match="vision_noise_std"):
        sensor.noise_std = std
    assert sensor.noise_std == 0.0


def test_a_vision_sensor_refuses_too_many_corners() -> None:
    with pytest.raises(ValueError, match="vision_vertices"):
        VisionSensor(CUBE_CORNERS, 9, 0.0)


@pytest.mark.parametrize("std", [0.001, 0.004])
def test_the_measurement_noise_has_the_set_standard_deviation(std: float) -> None:
    sensor = VisionSensor(CUBE_CORNERS, 5, std)
    rng = np.random.default_rng(12)
    pos, rot = random_pose(rng)
    exact = sensor.model_points @ rot.T + pos
    residuals = np.array([sensor.measure(pos, rot, rng) - exact for _ in range(2000)])
    assert residuals.shape == (2000, 5, 3)
    assert residuals.std() == pytest.approx(std, rel=0.1)
    assert abs(residuals.mean()) < 0.05 * std
    # Independent per coordinate: each coordinate has the same spread.
    np.testing.assert_allclose(residuals.reshape(2000, -1).std(axis=0), std, rtol=0.15)


def test_measurements_are_exact_without_noise_and_reproducible_with_it() -> None:
    pos, rot = random_pose(np.random.default_rng(0))
    quiet = VisionSensor(CUBE_CORNERS, 4, 0.0)
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    expected = quiet.model_points @ rot.T + pos
    np.testing.assert_allclose(quiet.measure(pos, rot, rng), expected, rtol=0, atol=1e-12)
    assert rng.bit_generator.state == state, "no noise, no draws"
    noisy = VisionSensor(CUBE_CORNERS, 4, 0.002)
    first = noisy.measure(pos, rot, np.random.default_rng(9))
    second = noisy.measure(pos, rot, np.random.default_rng(9))
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, quiet.measure(pos, rot, rng))


def test_the_sensor_tracks_the_spread_corners() -> None:
    sensor = VisionSensor(CUBE_CORNERS, 6, 0.0)
    np.testing.assert_array_equal(sensor.indices, spread_corners(CUBE_CORNERS, 6))
    np.testing.assert_array_equal(sensor.model_points, CUBE_CORNERS[sensor.indices])


@pytest.mark.parametrize("noise", [0.0, 0.002])
@pytest.mark.parametrize("vertices", [3, 5])
def test_the_achieved_goal_is_the_roll_angle_of_the_vision_blocks_fit(
    noise: float, vertices: int
) -> None:
    # With a noiseless sensor the env reads the angle from the true orientation, which the
    # fit of the exact corners gives back: the same goal to rounding either way.
    env = gym.make("PalmRoll-v0", vision_noise_std=noise, vision_vertices=vertices)
    u = env.unwrapped
    obs, _ = env.reset(seed=4)
    for step in range(40):
        obs, *_ = env.step(u.tilt_action(0.4 * np.sin(step / 6.0)))
        block = u.observation_layout.vision(obs["observation"])
        _, rot = estimate_pose(u.sensor.model_points, block)
        _, palm = u.sim.palm_pose()
        in_hand = palm.T @ rot
        angle = np.arctan2(in_hand[2, 1], in_hand[1, 1])
        np.testing.assert_allclose(
            obs["achieved_goal"], [np.cos(angle), np.sin(angle)], rtol=0, atol=1e-12
        )
    env.close()
