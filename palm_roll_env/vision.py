"""The vision sensor of the paper's assumption 3, and the pose it lets a controller estimate.

The sensor reports the world positions of ``k >= 3`` of the prism's corners, each coordinate
corrupted by independent Gaussian noise of standard deviation ``noise_std`` (m), as in the
paper's Section VI. Which corners it tracks is fixed when it is made: a farthest-point choice
over the corners, starting from corner 0, which spreads them over both end faces so that any
three are never collinear.

:func:`estimate_pose` recovers the object's pose from such a measurement by the least-squares
rigid fit of the known corner positions (Kabsch on centred point sets, as
:meth:`scipy.spatial.transform.Rotation.align_vectors` computes it). It is what controllers use;
they never see the simulator's true pose. :class:`PoseEstimator` is the same fit for one fixed
set of model points, prepared once.

The tracked corners of the default sensor (any three, or more on one face) are coplanar, and
then the fit has a closed form with no SVD (:func:`planar_rotation`), which the step path of the
environments and the controllers use. Other point sets go through SciPy.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

__all__ = [
    "PoseEstimator",
    "VisionSensor",
    "estimate_pose",
    "matrix_to_quat",
    "planar_rotation",
    "spread_corners",
]

#: Centred model points whose smallest singular value is below this share of the largest are
#: coplanar (the closed-form fit); three points always are.
_COPLANAR = 1e-9
#: The closed-form fit hands over to SciPy when det(C^T C) / trace(C^T C)^2 is below this,
#: i.e. the observed points are close to collinear (ratio of singular values below ~1e-8).
_WELL_POSED = 1e-16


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
    return PoseEstimator(p).pose(q)


def _scipy_fit(
    model_points: NDArray[np.float64], observed: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The fit through SciPy's ``Rotation.align_vectors`` (the reference the fast paths follow).

    For the points the fast paths leave to SciPy: it warns on degenerate sets and raises on
    non-finite points (with estimate_pose's message).
    """
    p = np.asarray(model_points, dtype=float)
    q = np.asarray(observed, dtype=float)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        raise ValueError("estimate_pose got NaN or inf among the points")
    p_mean, q_mean = p.mean(axis=0), q.mean(axis=0)
    rotation, _ = Rotation.align_vectors(q - q_mean, p - p_mean)
    rot = rotation.as_matrix()
    return q_mean - rot @ p_mean, rot


def matrix_to_quat(m: list[list[float]]) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of an orthogonal 3x3 matrix, SciPy's ``from_matrix``."""
    x, y, z, w = Rotation.from_matrix(m).as_quat().tolist()
    return x, y, z, w


def planar_rotation(
    coords: list[list[float]],
    basis: tuple[list[float], list[float], list[float]],
    observed: list[float],
    mean: tuple[float, float, float] | None = None,
) -> tuple[float, ...] | None:
    """The Kabsch rotation of coplanar model points in closed form, its 9 entries row by row.

    ``coords`` are the centred model points' coordinates ``a_i`` in an orthonormal basis
    ``(e1, e2)`` of their plane, ``basis`` is ``(e1, e2, n)`` with ``n = e1 x e2``,
    ``observed`` the observed points flat (x0, y0, z0, x1, ...) and ``mean`` their mean, if
    known. The images ``R e1, R e2`` are the orthonormal polar factor ``C (C^T C)^(-1/2)`` of
    ``C = sum_i (q_i - mean q) a_i^T``, the 2x2 inverse square root in closed form, and
    ``R n = R e1 x R e2``; then ``R = [R e1, R e2, R n] [e1, e2, n]^T``. That is SciPy's
    rotation in exact arithmetic; in floating point the two agree to rounding (about 1e-15).

    Returns None when the points are not finite or the observed ones are close to collinear
    (leave those to SciPy, for its warning and errors).
    """
    k = len(coords)
    if mean is None:
        x = y = z = 0.0
        for i in range(0, 3 * k, 3):
            x += observed[i]
            y += observed[i + 1]
            z += observed[i + 2]
        mean = (x / k, y / k, z / k)
    mx, my, mz = mean
    # C = sum_i (q_i - mean q) a_i^T, by its two columns c and d.
    c0 = c1 = c2 = d0 = d1 = d2 = 0.0
    for i, (a1, a2) in enumerate(coords):
        qx, qy, qz = observed[3 * i] - mx, observed[3 * i + 1] - my, observed[3 * i + 2] - mz
        c0 += qx * a1
        c1 += qy * a1
        c2 += qz * a1
        d0 += qx * a2
        d1 += qy * a2
        d2 += qz * a2
    # G = C^T C; G^(-1/2) = adj(G + sI) / (s t), s = sqrt(det G), t = sqrt(tr G + 2 s).
    gcc = c0 * c0 + c1 * c1 + c2 * c2
    gdd = d0 * d0 + d1 * d1 + d2 * d2
    gcd = c0 * d0 + c1 * d1 + c2 * d2
    det = gcc * gdd - gcd * gcd
    trace = gcc + gdd
    if not det > _WELL_POSED * trace * trace:  # also False for NaN
        return None
    s = math.sqrt(det)
    f = 1.0 / (s * math.sqrt(trace + 2.0 * s))
    hcc, hdd, hcd = (gdd + s) * f, (gcc + s) * f, gcd * f
    u = (c0 * hcc - d0 * hcd, c1 * hcc - d1 * hcd, c2 * hcc - d2 * hcd)  # R e1
    v = (d0 * hdd - c0 * hcd, d1 * hdd - c1 * hcd, d2 * hdd - c2 * hcd)  # R e2
    w = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    (e10, e11, e12), (e20, e21, e22), (n0, n1, n2) = basis
    rot: list[float] = []
    for ui, vi, wi in zip(u, v, w, strict=True):
        rot += (
            ui * e10 + vi * e20 + wi * n0,
            ui * e11 + vi * e21 + wi * n1,
            ui * e12 + vi * e22 + wi * n2,
        )
    return tuple(rot)


class PoseEstimator:
    """:func:`estimate_pose` for one fixed set of model points, prepared once.

    ``rotation(observed)`` and ``pose(observed)`` give what ``estimate_pose(model_points,
    observed)`` gives, without re-checking the shapes (the caller guarantees a (k, 3) or flat
    (3k,) float array); non-finite points still raise its ValueError. ``rotation_floats`` and
    ``pose_floats`` give the same numbers as Python floats, for callers that go on in float
    arithmetic. Coplanar model points (the plane's basis found once) take
    :func:`planar_rotation`, others SciPy's ``align_vectors``.
    """

    def __init__(self, model_points: NDArray[np.float64]) -> None:
        p = np.array(model_points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3 or not np.all(np.isfinite(p)):
            raise ValueError(
                f"PoseEstimator needs finite (k, 3) model points with k >= 3, {p.shape}"
            )
        p.flags.writeable = False
        self.model_points = p
        self._p_mean = p.mean(axis=0)
        self._p_mean_floats = tuple(self._p_mean.tolist())
        self._shape = p.shape
        #: Coplanar points: their plane coordinates (a_i1, a_i2) and the basis e1, e2, n.
        self._plane: (
            tuple[list[list[float]], tuple[list[float], list[float], list[float]]] | None
        ) = None
        centred = p - self._p_mean
        _, s, vh = np.linalg.svd(centred)
        if s[0] > 0.0 and s[2] <= _COPLANAR * s[0]:
            e1, e2 = vh[0], vh[1]
            coords = np.stack((centred @ e1, centred @ e2), axis=1)
            basis = (e1.tolist(), e2.tolist(), np.cross(e1, e2).tolist())
            self._plane = (coords.tolist(), basis)

    def _fit(
        self, observed: NDArray[np.float64], mean: tuple[float, float, float] | None
    ) -> tuple[float, ...] | None:
        """The rotation's 9 entries row by row; None: leave it to SciPy."""
        if self._plane is None or observed.size != 3 * self._shape[0]:
            return None
        coords, basis = self._plane
        return planar_rotation(coords, basis, observed.ravel().tolist(), mean)

    def rotation_floats(self, observed: NDArray[np.float64]) -> tuple[float, ...]:
        """The fitted rotation's 9 entries, row by row, as floats (what :meth:`rotation` holds)."""
        rot = self._fit(observed, None)
        if rot is None:
            q = observed.reshape(self._shape)
            return tuple(_scipy_fit(self.model_points, q)[1].ravel().tolist())
        return rot

    def pose_floats(
        self, observed: NDArray[np.float64]
    ) -> tuple[tuple[float, float, float], tuple[float, ...]]:
        """The fitted position (x, y, z) and rotation (9 entries, row by row) as floats.

        The position is ``mean(q) - R mean(p)``; :meth:`pose` gives the same numbers as arrays.
        """
        rows = cast("list[list[float]]", observed.reshape(self._shape).tolist())
        x = y = z = 0.0
        for qx, qy, qz in rows:
            x += qx
            y += qy
            z += qz
        k = len(rows)
        mx, my, mz = x / k, y / k, z / k
        rot = self._fit(observed, (mx, my, mz))
        if rot is None:
            _, matrix = _scipy_fit(self.model_points, observed.reshape(self._shape))
            rot = tuple(matrix.ravel().tolist())
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        p0, p1, p2 = self._p_mean_floats
        return (
            mx - (r00 * p0 + r01 * p1 + r02 * p2),
            my - (r10 * p0 + r11 * p1 + r12 * p2),
            mz - (r20 * p0 + r21 * p1 + r22 * p2),
        ), rot

    def rotation(self, observed: NDArray[np.float64]) -> NDArray[np.float64]:
        """The fitted 3x3 rotation."""
        return np.array(self.rotation_floats(observed)).reshape(3, 3)

    def pose(
        self, observed: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The fitted position and 3x3 rotation."""
        origin, rot = self.pose_floats(observed)
        return np.array(origin), np.array(rot).reshape(3, 3)


class VisionSensor:
    """Noisy world positions of a fixed set of the object's corners.

    Args:
        corners: (m, 3) object-frame positions of all of the prism's corners.
        count: How many corners the sensor tracks (3 <= count <= m).
        noise_std: Standard deviation (m) of the Gaussian noise on each coordinate (>= 0).

    Attributes:
        indices: Which corners are tracked.
        model_points: Their (count, 3) object-frame positions (read-only).
    """

    def __init__(self, corners: NDArray[np.float64], count: int, noise_std: float) -> None:
        self.indices = spread_corners(np.asarray(corners, dtype=float), count)
        self.model_points = np.asarray(corners, dtype=float)[self.indices]
        self.model_points.flags.writeable = False
        #: The rows of model_points as floats.
        self._rows = [tuple(row) for row in self.model_points.tolist()]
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
        flat = self.measure_flat(rot.ravel().tolist(), pos.tolist(), rng)
        return flat.reshape(-1, 3)

    def measure_flat(
        self, rot: list[float], pos: list[float], rng: np.random.Generator | None
    ) -> NDArray[np.float64]:
        """:meth:`measure` flat, (3 count,), from the rotation's 9 entries row by row and the
        position as floats (as :meth:`HandSim.frames` gives them): the same numbers and the
        same draws from ``rng``, which is read only when there is noise, and may be None then.
        """
        # model_points @ rot.T + pos, in floats (a few dozen products: no BLAS call).
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        x, y, z = pos
        exact: list[float] = []
        for px, py, pz in self._rows:
            exact += (
                r00 * px + r01 * py + r02 * pz + x,
                r10 * px + r11 * py + r12 * pz + y,
                r20 * px + r21 * py + r22 * pz + z,
            )
        flat = np.array(exact)
        if self._noise_std == 0.0:
            return flat
        assert rng is not None, "a noisy measurement needs its random generator"
        flat += rng.normal(0.0, self._noise_std, size=(len(self._rows), 3)).ravel()
        return flat
