"""One episode of a policy in an environment: the loop every benchmark tool shares.

:func:`rollout` resets the env with a seed (and reset options), takes the policy (or builds
it from the env after the reset, when given a factory: a controller may read the object's
prior drawn there), calls its ``reset``, then ``predict``/``step`` until the env terminates
or truncates the episode or a step limit is reached, and returns an :class:`EpisodeSummary`.
``predict`` is called as stable-baselines3 calls it: ``predict(obs, None, np.array([first
step]), deterministic=True)``.

An ``on_step`` callback sees the reset (a :class:`Step` of index 0, no action) and every
step, as the env returned it; a tool that must look between ``predict`` and ``step`` wraps
its policy instead.

The summary's outcome follows the palm-roll envs' ``info``: ``resting_face`` each step (the
faces rolled are counted step by step, the shortest way round), ``is_success``, ``dropped``
and ``sim_unstable``; a diverged simulation is never a success.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.registry import Policy, PolicyFactory
from benchmarks.results import EndReason

__all__ = ["EpisodeSummary", "RandomActions", "Step", "StepCallback", "rollout"]


@dataclass(frozen=True)
class Step:
    """One step of an episode as the env returned it; index 0 is the reset (no action).

    Args:
        index: Steps taken so far (0: the reset).
        action: The action stepped (None for the reset).
        observation: The observation after it.
        reward: Its reward (0 for the reset).
        terminated: The env ended the episode.
        truncated: The env truncated the episode (its time limit).
        info: The env's info.
    """

    index: int
    action: Any
    observation: Any
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


StepCallback = Callable[[Step], None]


@dataclass(frozen=True)
class EpisodeSummary:
    """How an episode went.

    Args:
        steps: Env steps taken.
        success: ``info["is_success"]`` of the last step, unless the simulation diverged.
        end_reason: The first of sim_unstable, success, dropped, truncated that applies.
        sim_unstable: ``info["sim_unstable"]`` on the reset or some step.
        time_to_success: Simulated time (s) of the last step when a success, else None.
        final_face: ``info["resting_face"]`` of the last step.
        faces_rolled: Net faces rolled in rolling order, counted step by step.
        total_reward: The sum of the rewards.
        terminated: The env terminated the episode.
        truncated: The env truncated it (its time limit); neither: the rollout's step limit.
        final_observation: The last observation.
        final_info: The last info.
        wall_seconds: Wall-clock time of the episode, reset and policy construction included.
    """

    steps: int
    success: bool
    end_reason: EndReason
    sim_unstable: bool
    time_to_success: float | None
    final_face: int
    faces_rolled: int
    total_reward: float
    terminated: bool
    truncated: bool
    final_observation: Any
    final_info: dict[str, Any]
    wall_seconds: float


class RandomActions:
    """A policy of random actions, whatever the observation.

    Args:
        space: The action space: its ``sample()`` gives the actions (seed the space to
            repeat them) unless ``sample`` is given.
        sample: ``sample() -> action`` instead (a generator of one's own).
    """

    def __init__(self, space: gym.Space[Any], sample: Callable[[], Any] | None = None) -> None:
        self.space = space
        self.sample = space.sample if sample is None else sample

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> tuple[Any, None]:
        """A random action (whatever the observation, state, episode start)."""
        return self.sample(), None

    def reset(self) -> None:
        """Nothing to forget."""


def _face_step(previous: int, face: int, n: int) -> int:
    """Signed faces rolled between two readings of the resting face (shortest way round)."""
    delta = (face - previous) % n
    return delta - n if delta > n // 2 else delta


def _end_reason(success: bool, unstable: bool, info: dict[str, Any]) -> EndReason:
    if unstable:
        return EndReason.SIM_UNSTABLE
    if success:
        return EndReason.SUCCESS
    if info["dropped"]:
        return EndReason.DROPPED
    return EndReason.TRUNCATED


def rollout(
    env: gym.Env[Any, Any],
    policy: Policy | PolicyFactory,
    seed: int | None,
    *,
    options: dict[str, Any] | None = None,
    on_step: StepCallback | None = None,
    max_steps: int | None = None,
) -> EpisodeSummary:
    """Play one episode from ``env.reset(seed=seed, options=options)``.

    Args:
        env: A palm-roll environment (its info has ``resting_face``, ``is_success``,
            ``dropped``); it is left as the episode ended it, open.
        policy: The policy (reset before the episode), or a factory ``make_policy(env) ->
            policy`` called after the reset.
        seed: The reset seed.
        options: The reset options.
        on_step: Called with the reset and with every step.
        max_steps: Stop after this many steps if the env has not ended the episode (None:
            only the env ends it).

    Raises:
        ValueError: ``max_steps`` below 1.
    """
    if max_steps is not None and (isinstance(max_steps, bool) or max_steps < 1):
        raise ValueError(f"max_steps={max_steps!r} must be an integer >= 1 or None")
    start = time.perf_counter()
    obs, info = env.reset(seed=seed, options=options)
    if not isinstance(policy, Policy):
        policy = policy(env)
    policy.reset()
    if on_step is not None:
        on_step(Step(0, None, obs, 0.0, False, False, info))
    n_faces = env.unwrapped.simulated_prism.n_faces  # type: ignore[attr-defined]
    face = int(info["resting_face"])
    rolled = steps = 0
    total = 0.0
    unstable = bool(info.get("sim_unstable", False))
    terminated = truncated = unstable
    while not (terminated or truncated):
        action, _ = policy.predict(obs, None, np.array([steps == 0]), deterministic=True)
        obs, reward, ended, cut, info = env.step(action)
        terminated, truncated = bool(ended), bool(cut)
        steps += 1
        total += float(reward)
        new_face = int(info["resting_face"])
        rolled += _face_step(face, new_face, n_faces)
        face = new_face
        unstable = unstable or bool(info.get("sim_unstable", False))
        if on_step is not None:
            on_step(
                Step(steps, action, obs, float(reward), bool(terminated), bool(truncated), info)
            )
        if max_steps is not None and steps >= max_steps:
            break
    # A diverged simulation is a failure whatever else the info says.
    success = bool(info["is_success"]) and not unstable
    return EpisodeSummary(
        steps=steps,
        success=success,
        end_reason=_end_reason(success, unstable, info),
        sim_unstable=unstable,
        time_to_success=float(info["time"]) if success else None,
        final_face=face,
        faces_rolled=rolled,
        total_reward=total,
        terminated=terminated,
        truncated=truncated,
        final_observation=obs,
        final_info=info,
        wall_seconds=time.perf_counter() - start,
    )
