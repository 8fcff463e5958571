"""The layout of the ``observation`` vector, shared by the environments and the controllers.

=====================  ====================================================  =====
block                  content                                               size
=====================  ====================================================  =====
``vision``             world (x, y, z) of the k tracked corners (noisy)      3k
``hand_qpos``          hand joint positions, constants.HAND_JOINTS order     24
``hand_qvel``          hand joint velocities, same order                     24
``arm_qpos``           arm-mount joint positions, constants.ARM_JOINTS order 6
``palm_pos``           world position of the hand frame's origin             3
``palm_quat``          world orientation of the hand frame (w, x, y, z)      4
``vision_velocity``    cycle mode only: (vision - the vision one env step    3k
                       before) / dt, the corners' finite-difference velocity
=====================  ====================================================  =====
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from palm_roll_env.constants import ARM_JOINTS, HAND_JOINTS

__all__ = ["ObservationLayout"]


@dataclass(frozen=True)
class ObservationLayout:
    """Slices of the observation vector for ``vision_vertices`` = k tracked corners.

    ``vision_velocity``: the layout of cycle mode, which ends with the finite-difference
    velocity of the vision block (m/s).
    """

    vision_vertices: int
    vision_velocity: bool = False

    @property
    def blocks(self) -> dict[str, slice]:
        """Each block's slice, in order."""
        return dict(self._slices)

    @cached_property
    def _slices(self) -> dict[str, slice]:
        """The blocks' slices, worked out once (the step path reads them every step)."""
        sizes: tuple[tuple[str, int], ...] = (
            ("vision", 3 * self.vision_vertices),
            ("hand_qpos", len(HAND_JOINTS)),
            ("hand_qvel", len(HAND_JOINTS)),
            ("arm_qpos", len(ARM_JOINTS)),
            ("palm_pos", 3),
            ("palm_quat", 4),
        )
        if self.vision_velocity:
            sizes += (("vision_velocity", 3 * self.vision_vertices),)
        out, start = {}, 0
        for name, size in sizes:
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return list(self._slices.values())[-1].stop

    def vision(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        """The (k, 3) corner positions of one observation vector."""
        return observation[self._slices["vision"]].reshape(self.vision_vertices, 3)

    def palm_pose(
        self, observation: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position and 3x3 orientation of the hand frame."""
        rot = np.array(self.palm_rotation_rows(observation))
        return observation[self._slices["palm_pos"]].copy(), rot

    def palm_rotation_rows(self, observation: NDArray[np.float64]) -> list[list[float]]:
        """The hand frame's 3x3 orientation (as :meth:`palm_pose` gives it), as rows of floats."""
        w, x, y, z = observation[self._slices["palm_quat"]].tolist()
        return [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
