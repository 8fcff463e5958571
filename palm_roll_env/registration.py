"""Registration of the environments with Gymnasium, by string entry points."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ENVIRONMENTS", "register_envs"]

#: id -> (entry point, max_episode_steps)
ENVIRONMENTS: dict[str, tuple[str, int]] = {
    "PalmRoll-v0": ("palm_roll_env.palm_roll:PalmRollEnv", 500),
    "GraspRoll-v0": ("palm_roll_env.grasp_roll:GraspRollEnv", 2000),
}


def register_envs() -> None:
    """Register every environment of :data:`ENVIRONMENTS` that is not registered yet."""
    for env_id, (entry_point, steps) in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)
