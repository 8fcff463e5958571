"""The object model a controller may assume known (the paper's assumption 2).

The paper's controller knows the object's centre of mass, mass, moment of inertia and every
vertex and edge in the object frame; it also knows which corners its vision sensor tracks.
:class:`ObjectPrior` bundles exactly that. An environment's ``prior`` equals the simulated object
unless one of its documented model-mismatch options (rough faces, non-parallel ends, a wrong
prior mass) makes them differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from palm_roll_env.prism import PrismSpec

__all__ = ["ObjectPrior"]


@dataclass(frozen=True, eq=False)
class ObjectPrior:
    """What a controller knows of the object.

    Attributes:
        prism: The prism model (geometry, mass, centre of mass, inertia, friction).
        tracked_corners: (k, 3) object-frame positions of the corners the vision sensor
            reports, in the order of the observation's vertex block.
    """

    prism: PrismSpec
    tracked_corners: NDArray[np.float64]

    @property
    def inertia_x(self) -> float:
        """Moment of inertia (kg m^2) about the axis through the centre of mass along x."""
        return float(self.prism.inertia[0, 0])
