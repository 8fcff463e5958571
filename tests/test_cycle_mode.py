"""PalmRoll-v0's cycle action mode, reset options and reward options, and the cycle expert."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.registry import calibrated_epsilon
from controllers.cycle_expert import CycleExpert, CycleStart
from palm_roll_env.roll_env import (
    CYCLE_TILT_RANGE,
    DROP_PENALTY,
    SHAPING_WEIGHT,
    SUCCESS_BONUS,
    CycleEnd,
)

CUBE = {"prism": "cube", "initial_face": 0, "target_face": 2}


def _cycle_env(**kwargs: object) -> gym.Env:
    return gym.make("PalmRoll-v0", action_mode="cycle", **{**CUBE, **kwargs})


# --- cycle mode -----------------------------------------------------------------------------
@pytest.mark.parametrize("reward_type", ["default", "dense"])
def test_check_env_passes_in_cycle_mode(reward_type: str) -> None:
    env = _cycle_env(reward_type=reward_type)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_a_cycle_action_maps_onto_the_documented_tilt_range() -> None:
    env = _cycle_env()
    base = env.unwrapped
    lo, hi = CYCLE_TILT_RANGE
    assert base.cycle_tilt(np.array([-1.0])) == lo
    assert base.cycle_tilt(np.array([1.0])) == pytest.approx(hi)
    assert base.cycle_tilt(np.array([5.0])) == pytest.approx(hi)
    assert base.cycle_tilt(base.tilt_action(math.radians(40))) == pytest.approx(
        math.radians(40), abs=1e-6
    )
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan], dtype=np.float32))
    env.close()


def test_a_cycle_ends_at_the_next_apex_and_reports_its_steps() -> None:
    env = _cycle_env()
    obs, info = env.reset(seed=0)
    assert info["cycle_face"] == 0
    layout = env.unwrapped.observation_layout
    assert obs["observation"].shape == (layout.size,)
    np.testing.assert_array_equal(obs["observation"][layout.blocks["vision_velocity"]], 0.0)
    obs, _, terminated, truncated, info = env.step(env.unwrapped.tilt_action(math.radians(50)))
    assert info["cycle_end"] == CycleEnd.APEX.value and info["cycle_face"] == 1
    assert not (terminated or truncated)
    assert info["cycle_physics_steps"] == info["cycle_env_steps"] * env.unwrapped.frame_skip
    assert info["episode_env_steps"] == info["cycle_env_steps"] > 1
    # Past the apex the object moves: the corners' finite-difference velocity says so.
    assert np.abs(obs["observation"][layout.blocks["vision_velocity"]]).max() > 0.01
    env.close()


def test_a_tilt_too_small_to_tip_ends_the_cycle_at_rest() -> None:
    env = _cycle_env()
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.unwrapped.tilt_action(math.radians(10)))
    assert info["cycle_end"] == CycleEnd.REST.value and info["resting_face"] == 0
    # The palm reached the tilt, then the object rested AT_REST_TIME (20 steps at 10 ms).
    assert info["palm_tilt"] == pytest.approx(math.radians(10), abs=0.01)
    env.close()


def test_cycle_mode_truncates_at_its_step_limit() -> None:
    env = _cycle_env(cycle_step_limit=30)
    env.reset(seed=0)
    truncated, steps = False, 0
    while not truncated:
        _, _, terminated, truncated, info = env.step(env.unwrapped.tilt_action(0.0))
        assert not terminated
        steps += 1
    assert info["episode_env_steps"] >= 30 and steps == 2
    env.close()


# --- the expert through cycle actions -------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_cycle_expert_rolls_the_cube_two_faces(seed: int) -> None:
    env = _cycle_env()
    expert = CycleExpert(env, epsilon_value=calibrated_epsilon(env.unwrapped.prior.prism))
    obs, _ = env.reset(seed=seed)
    done, first = False, True
    while not done:
        action, _ = expert.predict(obs, episode_start=np.array([first]))
        first = False
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert info["is_success"] and info["resting_face"] == 2
    log = expert.episode_log()
    assert log[0].start is CycleStart.FIRST and log[-1].start is CycleStart.LAST
    env.close()


def test_the_cycle_expert_refuses_a_tilt_mode_env_and_a_missing_epsilon() -> None:
    env = gym.make("PalmRoll-v0", **CUBE)
    with pytest.raises(ValueError, match="cycle"):
        CycleExpert(env)
    env.close()
    env = _cycle_env()
    with pytest.raises(ValueError, match="epsilon_value"):
        CycleExpert(env)
    env.close()


# --- reset options --------------------------------------------------------------------------
def test_reset_options_set_the_face_pair_of_one_episode() -> None:
    env = gym.make("PalmRoll-v0", **CUBE)
    base = env.unwrapped
    obs, info = env.reset(seed=0, options={"initial_face": 1, "target_face": 3})
    assert info["resting_face"] == 1 and (base.initial_face, base.target_face) == (1, 3)
    angle = base.simulated_prism.resting_orientation(3)
    np.testing.assert_allclose(obs["desired_goal"], [math.cos(angle), math.sin(angle)])
    obs, info = env.reset(seed=0)
    assert info["resting_face"] == 0 and base.target_face == 2
    env.close()


def test_random_faces_draw_a_valid_pair_at_each_reset() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", random_faces=True)
    base = env.unwrapped
    pairs = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        pair = (base.initial_face, base.target_face)
        assert pair[0] != pair[1] and info["resting_face"] == pair[0]
        pairs.add(pair)
    assert len(pairs) > 3
    env.reset(seed=3)
    again = (base.initial_face, base.target_face)
    env.reset(seed=3)
    assert (base.initial_face, base.target_face) == again
    env.close()
    plain = gym.make("PalmRoll-v0", prism="cube")
    plain.reset(seed=0, options={"random_faces": True})
    assert plain.unwrapped.initial_face != plain.unwrapped.target_face
    plain.close()


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"target": 2}, "unknown"),
        ({"target_face": 9}, "out of range"),
        ({"initial_face": 1.5}, "not allowed"),
        ({"random_faces": True, "target_face": 1}, "not both"),
        ({"random_faces": "yes"}, "True or False"),
    ],
)
def test_bad_reset_options_raise(options: dict[str, object], match: str) -> None:
    env = gym.make("PalmRoll-v0", **CUBE)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)
    env.close()


# --- reward options -------------------------------------------------------------------------
def test_the_dense_reward_is_its_potential_difference_plus_the_sparse_terms() -> None:
    gamma = 0.9
    env = gym.make("PalmRoll-v0", reward_type="dense", reward_gamma=gamma, **CUBE)
    base = env.unwrapped
    obs, _ = env.reset(seed=0)
    rewards, infos, achieved = [], [], []
    for t in range(160):
        tilt = 0.85 if t < 40 else 0.0
        previous = obs["achieved_goal"].copy()
        obs, reward, terminated, truncated, info = env.step(base.tilt_action(tilt))
        np.testing.assert_array_equal(info["previous_achieved_goal"], previous)
        sparse = SUCCESS_BONUS * info["is_success"] - DROP_PENALTY * info["dropped"]
        shaping = gamma * base.potential(obs["achieved_goal"], obs["desired_goal"])
        shaping -= base.potential(previous, obs["desired_goal"])
        assert reward == pytest.approx(sparse + shaping, abs=1e-12)
        assert info["reward_distance"] == 0.0
        assert base.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
        rewards.append(reward)
        infos.append(info)
        achieved.append(obs["achieved_goal"])
        if terminated or truncated:
            break
    assert any(r > 0.01 for r in rewards)  # the roll toward the goal is paid on the way
    batch = base.compute_reward(
        np.array(achieved), np.tile(obs["desired_goal"], (len(infos), 1)), infos
    )
    np.testing.assert_allclose(batch, rewards, atol=1e-12)
    phi = base.potential(np.array([1.0, 0.0]), np.array([-1.0, 0.0]))
    assert phi == pytest.approx(-SHAPING_WEIGHT)
    env.close()


def test_the_sparse_reward_pays_only_success_and_drop() -> None:
    env = gym.make("PalmRoll-v0", reward_type="sparse", **CUBE)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.unwrapped.tilt_action(0.2))
    assert reward == 0.0 and info["reward_distance"] == 0.0 and "reward_shaping" not in info
    env.close()
    with pytest.raises(ValueError, match="reward_type"):
        gym.make("PalmRoll-v0", reward_type="shaped")


def test_a_cycle_transition_is_paid_by_the_terms_at_its_end() -> None:
    env = _cycle_env(reward_type="dense")
    base = env.unwrapped
    obs, _ = env.reset(seed=0)
    start = obs["achieved_goal"].copy()
    obs, reward, _, _, info = env.step(base.tilt_action(math.radians(50)))
    np.testing.assert_array_equal(info["previous_achieved_goal"], start)
    shaping = base.reward_gamma * base.potential(obs["achieved_goal"], obs["desired_goal"])
    shaping -= base.potential(start, obs["desired_goal"])
    # On a palm tilted past 45 deg the cube passes the apex having barely turned on the palm.
    assert reward == pytest.approx(shaping, abs=1e-12) and info["cycle_end"] == "apex"
    env.close()
