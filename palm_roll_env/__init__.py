"""palm-roll-env: a simulated Shadow Dexterous Hand that rolls prisms face over face on its palm.

Importing the package registers the Gymnasium environments ``PalmRoll-v0`` and
``GraspRoll-v0`` (also reachable as ``gymnasium.make("palm_roll_env:PalmRoll-v0")``), and
chooses EGL for headless rendering when no display is set.
"""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    # MuJoCo reads this when it is first imported: render headless through EGL.
    os.environ.setdefault("MUJOCO_GL", "egl")

from palm_roll_env.catalogue import CATALOGUE, get_prism, prism_names
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.perturbation import Perturbation
from palm_roll_env.prior import ObjectPrior
from palm_roll_env.prism import CycleGeometry, Face, PrismSpec
from palm_roll_env.randomization import Randomization
from palm_roll_env.registration import register_envs
from palm_roll_env.scene import ShapeVariation, build_model, build_spec
from palm_roll_env.vision import VisionSensor, estimate_pose

__all__ = [
    "CATALOGUE",
    "CycleGeometry",
    "Face",
    "ObjectPrior",
    "ObservationLayout",
    "Perturbation",
    "PrismSpec",
    "Randomization",
    "ShapeVariation",
    "VisionSensor",
    "build_model",
    "build_spec",
    "estimate_pose",
    "get_prism",
    "prism_names",
]

__version__ = "0.1.0"

register_envs()
