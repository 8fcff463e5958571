"""Controllers for palm-roll-env: the paper's palm controller and its baselines.

They see only what an environment observes and the object's prior (``env.unwrapped.prior``);
they never read the simulator's state.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from controllers.cycle_tracking import CycleEvent, CycleTracker, ObjectState
from controllers.env_view import RollEnvView
from controllers.epsilon import PAPER_EPSILON, EpsilonModel, impact_epsilon
from controllers.expert_config import ExpertConfig
from controllers.palm_policies import NaiveTilt, PalmExpert, TiltPolicy
from controllers.palm_tilt import TiltDecision, TiltMargins, tilt_for_next_cycle

if TYPE_CHECKING:
    from controllers.expert_policy import ExpertPolicy

__all__ = [
    "PAPER_EPSILON",
    "CycleEvent",
    "CycleTracker",
    "EpsilonModel",
    "ExpertConfig",
    "ExpertPolicy",
    "NaiveTilt",
    "ObjectState",
    "PalmExpert",
    "RollEnvView",
    "TiltDecision",
    "TiltMargins",
    "TiltPolicy",
    "impact_epsilon",
    "tilt_for_next_cycle",
]


def __getattr__(name: str) -> Any:
    """``ExpertPolicy`` is imported when first asked for (it pulls in qpsolvers and Clarabel)."""
    if name == "ExpertPolicy":
        from controllers.expert_policy import ExpertPolicy

        return ExpertPolicy
    raise AttributeError(f"module 'controllers' has no attribute {name!r}")
