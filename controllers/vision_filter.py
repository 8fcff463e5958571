"""Filtering the vision sensor's corner positions where the object is known to keep still.

The sensor's noise is independent from one reading to the next (paper Section VI), so while the
object does not move relative to some frame, averaging its corners in that frame shrinks the
noise by the square root of the number of readings:

* :class:`CornerAverage` is the running mean of the corners in the world frame, for the object
  resting on the table before the grasp is planned (the hand turns above it meanwhile);
* :class:`HeldCorners` is an exponential filter of the corners in the palm frame, for the
  object held still by the fingers (the hand moves, the object moves with it).

Both return corners, from which :func:`palm_roll_env.vision.estimate_pose` gives the pose.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["CornerAverage", "HeldCorners"]

FloatArray = NDArray[np.float64]


def _corners(observed: FloatArray) -> FloatArray:
    q = np.asarray(observed, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3 or len(q) < 3:
        raise ValueError(f"corners of shape {q.shape!r} are not allowed; give (k, 3), k >= 3")
    return q


class CornerAverage:
    """Running mean of the corner readings of an object at rest (world frame)."""

    def __init__(self) -> None:
        self._sum: FloatArray | None = None
        self.count = 0

    def add(self, observed: FloatArray) -> None:
        """Add one reading, (k, 3) world positions of the tracked corners."""
        q = _corners(observed)
        if self._sum is not None and self._sum.shape != q.shape:
            raise ValueError(f"corners of shape {q.shape!r} do not match {self._sum.shape!r}")
        self._sum = q.copy() if self._sum is None else self._sum + q
        self.count += 1

    def mean(self) -> FloatArray:
        """The mean of the readings so far.

        Raises:
            ValueError: no reading has been added.
        """
        if self._sum is None:
            raise ValueError("CornerAverage.mean() with count=0: add a reading first")
        return self._sum / self.count


class HeldCorners:
    """Exponential filter of the corners in the palm frame, for an object held by the fingers.

    Each reading ``q`` (world) is taken to the palm frame, ``h = R_palm^T (q - p_palm)``, and
    filtered, ``h <- h + gain (h_new - h)``; the filtered corners are returned in the world
    frame of the present palm pose. The first reading starts the filter (or ``start``).

    Args:
        gain: Weight of a new reading, in (0, 1]; its steady noise is ``sqrt(gain / (2 - gain))``
            of the sensor's.
    """

    def __init__(self, gain: float = 0.1) -> None:
        if not 0.0 < gain <= 1.0:
            raise ValueError(f"gain={gain!r} is not allowed; give a number in (0, 1]")
        self.gain = gain
        self._hand: FloatArray | None = None

    def update(
        self, observed: FloatArray, palm_pos: FloatArray, palm_rot: FloatArray
    ) -> FloatArray:
        """Filter one reading; returns the filtered world corners."""
        q = _corners(observed)
        rot = np.asarray(palm_rot, dtype=float)
        pos = np.asarray(palm_pos, dtype=float)
        hand = (q - pos) @ rot
        if self._hand is None:
            self._hand = hand
        else:
            self._hand = self._hand + self.gain * (hand - self._hand)
        return self._hand @ rot.T + pos

    def start(self, observed: FloatArray, palm_pos: FloatArray, palm_rot: FloatArray) -> None:
        """Start the filter at the given (for instance averaged) world corners."""
        q = _corners(observed)
        rot = np.asarray(palm_rot, dtype=float)
        self._hand = (q - np.asarray(palm_pos, dtype=float)) @ rot
