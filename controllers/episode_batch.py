"""The scripted policies' episodes, one per environment of a batch, for SB3's ``predict``.

stable-baselines3 calls ``predict(observation, state, episode_start, deterministic)`` with one
observation or a batch of them (a leading axis, one row per environment of a ``VecEnv``) and
flags in ``episode_start`` the environments whose episode has just begun. A scripted policy
keeps one episode state per environment: :class:`EpisodeBatch` holds them, starts a new one
where an episode starts (or the batch changes size) and turns each row into its action;
:class:`EpisodePolicy` is the base of the scripted experts that gives them ``predict``,
``reset`` and ``episode`` on top of it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["EpisodeBatch", "EpisodePolicy"]

E = TypeVar("E")
FloatArray = NDArray[np.float64]


class EpisodeBatch(Generic[E]):
    """One episode state per environment of a batch.

    Args:
        start: The state of a new episode from its first observation vector and its
            ``desired_goal``.
    """

    def __init__(self, start: Callable[[FloatArray, FloatArray], E]) -> None:
        self._start = start
        self._episodes: list[E | None] = []

    def actions(
        self,
        observation: Mapping[str, ArrayLike],
        episode_start: ArrayLike | None,
        act: Callable[[E, FloatArray], ArrayLike],
        width: int,
    ) -> NDArray[np.float32]:
        """The actions (``width`` each) of one observation or a batch, as SB3 policies give them.

        ``act(episode, observation_vector)`` gives one environment's action and updates its
        episode. A single observation gives a single action, a batch a batch.
        """
        obs = np.asarray(observation["observation"], dtype=np.float64)
        goals = np.asarray(observation["desired_goal"], dtype=np.float64)
        single = obs.ndim == 1
        obs, goals = np.atleast_2d(obs), np.atleast_2d(goals)
        n = len(obs)
        if len(self._episodes) != n:
            self._episodes = [None] * n
        if episode_start is None:
            starts = np.zeros(n, bool)
        else:
            starts = np.asarray(episode_start, bool).reshape(-1)
        actions = np.empty((n, width), dtype=np.float32)
        for i in range(n):
            episode = self._episodes[i]
            if starts[i] or episode is None:
                episode = self._episodes[i] = self._start(obs[i], goals[i])
            actions[i] = act(episode, obs[i])
        return actions[0] if single else actions

    def episode(self, index: int = 0) -> E | None:
        """The state of environment ``index``'s episode (None before its first step)."""
        return self._episodes[index] if index < len(self._episodes) else None

    def reset(self) -> None:
        """Forget every episode (the next call starts afresh)."""
        self._episodes = []


class EpisodePolicy(Generic[E]):
    """Base of the scripted experts: stable-baselines3's policy contract over an
    :class:`EpisodeBatch`.

    A subclass calls ``super().__init__()`` and says how an episode starts
    (:meth:`_start_episode`), what it does at each observation (:meth:`_act`) and how wide
    its action is (:attr:`_action_width`).
    """

    #: Entries of one action.
    _action_width: int = 1

    def __init__(self) -> None:
        self._batch: EpisodeBatch[E] = EpisodeBatch(self._start_episode)

    def predict(
        self,
        observation: Mapping[str, ArrayLike],
        state: Any = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions for one observation or a batch (leading axis), as SB3 policies give them;
        a scripted policy has no recurrent state and is deterministic."""
        return self._batch.actions(observation, episode_start, self._act, self._action_width), None

    def reset(self) -> None:
        """Forget every episode (the next predict starts afresh)."""
        self._batch.reset()

    def episode(self, index: int = 0) -> E | None:
        """The state of environment ``index``'s episode (None before its first step)."""
        return self._batch.episode(index)

    def _start_episode(self, observation: FloatArray, desired_goal: FloatArray) -> E:
        """The state of a new episode from its first observation vector and goal."""
        raise NotImplementedError

    def _act(self, episode: E, observation: FloatArray) -> ArrayLike:
        """One environment's action for ``observation``, updating ``episode``."""
        raise NotImplementedError
