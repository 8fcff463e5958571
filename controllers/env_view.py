"""What a controller may read of an environment: the typed face of ``env.unwrapped``.

Controllers see only observations and the object's prior. Besides those, an environment of
``palm_roll_env`` tells them its control period, its action space and how a palm tilt maps to
an action; and, as attributes read with ``getattr`` since not every environment has them, its
action mode, its palm's rate limit and its drop spot. :class:`RollEnvView` states the part
every controller needs, so that a type checker holds the controllers to it.
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from palm_roll_env.prior import ObjectPrior

__all__ = ["RollEnvView", "roll_env_view"]


class RollEnvView(Protocol):
    """The attributes of a rolling environment (``env.unwrapped``) that controllers read."""

    #: The object's prior: its prism and the corners the vision sensor tracks.
    prior: ObjectPrior
    #: Seconds per env step.
    dt: float
    #: The env's action space (its shape tells the action mode's width).
    action_space: gym.spaces.Space[Any]

    def tilt_action(self, theta: float) -> NDArray[np.float32]:
        """The action that commands the palm tilt ``theta`` (rad)."""
        ...


def roll_env_view(env: gym.Env[Any, Any]) -> RollEnvView:
    """``env.unwrapped``, typed as what a controller may read of it (no check at run time:
    a missing attribute raises AttributeError where it is read, as before)."""
    return cast(RollEnvView, env.unwrapped)
