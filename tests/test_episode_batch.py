"""EpisodeBatch: one episode state per environment of a batch, renewed where one starts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from controllers.episode_batch import EpisodeBatch, EpisodePolicy


@dataclass
class Counter:
    goal: float
    seen: list[float] = field(default_factory=list)


def _act(episode: Counter, observation: np.ndarray) -> list[float]:
    episode.seen.append(float(observation[0]))
    return [episode.goal, float(len(episode.seen))]


def _batch() -> EpisodeBatch[Counter]:
    return EpisodeBatch(lambda observation, goal: Counter(float(goal[0])))


def test_a_single_observation_gives_a_single_action_and_keeps_its_episode() -> None:
    batch = _batch()
    obs = {"observation": np.array([1.0]), "desired_goal": np.array([7.0])}
    first = batch.actions(obs, None, _act, 2)
    second = batch.actions(obs, None, _act, 2)
    assert first.shape == (2,) and first.dtype == np.float32
    assert second.tolist() == [7.0, 2.0]  # the same episode, its second step
    episode = batch.episode(0)
    assert episode is not None and episode.seen == [1.0, 1.0]


def test_episode_start_renews_only_the_flagged_environments() -> None:
    batch = _batch()
    obs = {"observation": np.array([[1.0], [2.0]]), "desired_goal": np.array([[3.0], [4.0]])}
    batch.actions(obs, np.array([True, True]), _act, 2)
    kept = batch.episode(0)
    actions = batch.actions(obs, np.array([False, True]), _act, 2)
    assert actions.shape == (2, 2)
    assert batch.episode(0) is kept and actions[:, 1].tolist() == [2.0, 1.0]


def test_a_batch_of_another_size_and_reset_start_afresh() -> None:
    batch = _batch()
    single = {"observation": np.array([1.0]), "desired_goal": np.array([3.0])}
    batch.actions(single, None, _act, 2)
    pair = {"observation": np.array([[1.0], [2.0]]), "desired_goal": np.array([[3.0], [4.0]])}
    assert batch.actions(pair, None, _act, 2)[:, 1].tolist() == [1.0, 1.0]
    batch.reset()
    assert batch.episode(0) is None and batch.episode(5) is None


def test_an_episode_policy_without_its_hooks_says_so() -> None:
    policy: EpisodePolicy[Counter] = EpisodePolicy()
    with pytest.raises(NotImplementedError):
        policy.predict({"observation": np.array([1.0]), "desired_goal": np.array([1.0])})
