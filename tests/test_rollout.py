"""The shared rollout: one episode of a policy, its summary, the steps a callback sees."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from benchmarks.evaluate import run_episode
from benchmarks.grid import Cell
from benchmarks.registry import make_controller
from benchmarks.results import EndReason
from benchmarks.rollout import RandomActions, Step, rollout

#: Episode step limit of the tests (0.6 s of simulation).
STEPS = 60


class Counting(RandomActions):
    """Random actions that count their resets."""

    def __init__(self, space: Any) -> None:
        super().__init__(space)
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1


@pytest.fixture
def env() -> Any:
    made = gym.make("PalmRoll-v0", target_face=1, max_episode_steps=STEPS)
    yield made
    made.close()


def test_the_summary_is_the_evaluation_rows_outcome(env: gym.Env[Any, Any]) -> None:
    cell = Cell.make("expert", prism="cube", target_face=1, max_episode_steps=STEPS)
    row = run_episode(cell, 4)
    episode = rollout(env, lambda e: make_controller("expert", e), 4)
    assert episode.steps == row["steps"] and episode.success == row["success"]
    assert episode.end_reason.value == row["end_reason"]
    assert episode.final_face == row["final_face"]
    assert episode.faces_rolled == row["faces_rolled"]


def test_the_callback_sees_the_reset_then_every_step(env: gym.Env[Any, Any]) -> None:
    env.action_space.seed(0)
    seen: list[Step] = []
    episode = rollout(env, RandomActions(env.action_space), 0, on_step=seen.append)
    assert [s.index for s in seen] == list(range(episode.steps + 1))
    assert seen[0].action is None and seen[0].reward == 0.0
    assert all(s.action is not None for s in seen[1:])
    assert seen[-1].terminated or seen[-1].truncated
    assert episode.total_reward == pytest.approx(sum(s.reward for s in seen))
    assert episode.final_info is seen[-1].info


def test_a_step_limit_ends_the_episode_early_as_truncated(env: gym.Env[Any, Any]) -> None:
    policy = Counting(env.action_space)
    episode = rollout(env, policy, 0, max_steps=5)
    assert episode.steps == 5
    assert not (episode.terminated or episode.truncated)
    assert episode.end_reason is EndReason.TRUNCATED
    assert policy.resets == 1


class CountingResets(gym.Wrapper):  # type: ignore[type-arg]
    """An env that counts its resets."""

    resets = 0

    def reset(self, **kwargs: Any) -> Any:
        self.resets += 1
        return super().reset(**kwargs)


def test_a_factory_is_called_once_after_the_reset(env: gym.Env[Any, Any]) -> None:
    counted = CountingResets(env)
    resets_seen: list[int] = []

    def factory(e: gym.Env[Any, Any]) -> Counting:
        resets_seen.append(counted.resets)
        return Counting(e.action_space)

    rollout(counted, factory, 0, max_steps=3)
    assert resets_seen == [1]


def test_a_step_limit_below_one_is_refused(env: gym.Env[Any, Any]) -> None:
    with pytest.raises(ValueError, match="max_steps=0"):
        rollout(env, RandomActions(env.action_space), 0, max_steps=0)


class ConstantModel:
    """A stand-in for a stable-baselines3 model: the same action whatever it sees."""

    def __init__(self, env: gym.Env[Any, Any], value: float) -> None:
        self.observation_space, self.action_space = env.observation_space, env.action_space
        self.value = value

    def predict(self, observation: Any, **kwargs: Any) -> tuple[Any, None]:
        return np.full(self.action_space.shape, self.value, dtype=np.float32), None


def test_the_training_evaluation_is_rollouts_of_the_models_policy(
    env: gym.Env[Any, Any],
) -> None:
    from benchmarks.baselines import SB3Policy
    from benchmarks.train import _evaluate

    model = ConstantModel(env, 0.3)
    rate, mean_return = _evaluate(model, env, episodes=2, seed=5)
    runs = [rollout(env, SB3Policy(model, env), seed) for seed in (5, 6)]
    assert rate == sum(run.success for run in runs) / 2
    assert mean_return == pytest.approx(sum(run.total_reward for run in runs) / 2)
    assert mean_return != 0.0


def test_the_cycle_window_plays_its_rules_through_the_rollout() -> None:
    from benchmarks.cycle_window import play

    env = gym.make("PalmRoll-v0", action_mode="cycle", target_face=2, max_episode_steps=300)
    try:
        flat = play(env, math.radians(45.0), "flat", seed=0)
        constant = play(env, math.radians(45.0), "constant", seed=0)
        with pytest.raises(ValueError, match="rule='steep' is not allowed"):
            play(env, 0.7, "steep", seed=0)
    finally:
        env.close()
    for success, cycles in (flat, constant):
        assert isinstance(success, bool)
        assert cycles >= 1
