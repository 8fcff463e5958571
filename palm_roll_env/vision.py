"""The vision sensor of the paper's assumption 3, and the pose it lets a controller estimate.

The sensor reports the world positions of ``k >= 3`` of the prism's corners, each coordinate
corrupted by independent Gaussian noise of standard deviation ``noise_std`` (m), as in the
paper's Section VI. Which corners it tracks is fixed when it is made: a farthest-point choice
over the corners, starting from corner 0, which spreads them over both end faces so that any
three are never collinear.

:func:`estimate_pose` recovers the object's pose from such a measurement by the least-squares
rigid fit of the known corner positions (Kabsch, through
:meth:`scipy.spatial.transform.Rotation.align_vectors` on centred point sets). It is what
controllers use; they never see the simulator's true pose.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

__all__ = ["VisionSensor", "estimate_pose", "spread_corners"]


def spread_corners(corners: NDArray[np.float64], count: int) -> NDArray[np.intp]:
    """Indices of ``count`` corners chosen farthest-point first, starting at corner 0.

    Raises:
        ValueError: ``count`` is below 3 or above the number of corners.
    """
    n = len(corners)
    if not 3 <= count <= n:
        raise ValueError(f"vision_vertices={count!r} is not allowed; give an integer in [3, {n}]")
    chosen = [0]
    distance = np.linalg.norm(corners - corners[0], axis=1)
    while len(chosen) < count:
        nxt = int(np.argmax(distance))
        chosen.append(nxt)
        distance = np.minimum(distance, np.linalg.norm(corners - corners[nxt], axis=1))
    return np.array(chosen, dtype=np.intp)


def estimate_pose(
    model_points: NDArray[np.float64], observed: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares rigid pose (position, 3x3 rotation) mapping ``model_points`` onto ``observed``.

    Finds R, t minimising sum_i |R p_i + t - q_i|^2 for object-frame points p_i and their
    observed world positions q_i: R aligns the centred sets (Kabsch), t = mean(q) - R mean(p).

    Args:
        model_points: (k, 3) object-frame positions of the tracked corners, k >= 3.
        observed: (k, 3) measured world positions of the same corners.

    Raises:
        ValueError: the arrays are not both (k, 3) with k >= 3, or hold NaN or inf.
    """
    p = np.asarray(model_points, dtype=float)
    q = np.asarray(observed, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape != q.shape or len(p) < 3:
        raise ValueError(
            f"estimate_pose needs two (k, 3) arrays with k >= 3; got {p.shape} and {q.shape}"
        )
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        raise ValueError("estimate_pose got NaN or inf among the points")
    p_mean, q_mean = p.mean(axis=0), q.mean(axis=0)
    rotation, _ = Rotation.align_vectors(q - q_mean, p - p_mean)
    rot = rotation.as_matrix()
    return q_mean - rot @ p_mean, rot


class VisionSensor:
    """Noisy world positions of a fixed set of the object's corners.

    Args:
        corners: (m, 3) object-frame positions of all of the prism's corners.
        count: How many corners the sensor tracks (3 <= count <= m).
        noise_std: Standard deviation (m) of the Gaussian noise on each coordinate (>= 0).

    Attributes:
        indices: Which corners are tracked.
        model_points: Their (count, 3) object-frame positions.
    """

    def __init__(self, corners: NDArray[np.float64], count: int, noise_std: float) -> None:
        self.indices = spread_corners(np.asarray(corners, dtype=float), count)
        self.model_points = np.asarray(corners, dtype=float)[self.indices]
        self.noise_std = noise_std

    @property
    def noise_std(self) -> float:
        """Standard deviation (m) of the measurement noise."""
        return self._noise_std

    @noise_std.setter
    def noise_std(self, value: float) -> None:
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(
                f"vision_noise_std={value!r} is not allowed; give a standard deviation >= 0 m"
            )
        self._noise_std = float(value)

    def measure(
        self, pos: NDArray[np.float64], rot: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """World positions (count, 3) of the tracked corners of an object at pose (pos, rot)."""
        exact = self.model_points @ rot.T + pos
        if self._noise_std == 0.0:
            return exact
        return exact + rng.normal(0.0, self._noise_std, size=exact.shape)
