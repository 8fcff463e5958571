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
set of model points, for the step path: it centres them once and skips the argument checks.

The fit runs in the step path of the environments and of the controllers, so it is written out
here rather than called through ``Rotation``. The tracked corners of the default sensor (any
three, or more on one face) are coplanar, and then the fit has a closed form with no SVD: with
``a_i`` the corners' coordinates in an orthonormal basis (e1, e2) of their plane (found once),
the images ``R e1, R e2`` are the orthonormal polar factor of ``C = sum_i (q_i - mean q) a_i^T``,
``C (C^T C)^(-1/2)``, the 2x2 inverse square root in closed form, and ``R n = R e1 x R e2`` for
the plane's normal n. That is the Kabsch rotation (SciPy's answer) in exact arithmetic; in
floating point the two agree to rounding (about 1e-15). Corners that are not coplanar go through
the SVD of the 3x3 cross-covariance and SciPy's quaternion round trip, written out. Degenerate
point sets (where SciPy warns that the rotation is not uniquely defined) and non-finite points
go through SciPy itself, for its warning and errors.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

try:  # NumPy's SVD kernel without the wrapper (argument checks, error-state context).
    from numpy.linalg import _umath_linalg

    _SVD = _umath_linalg.svd_f
except (ImportError, AttributeError):  # pragma: no cover - other NumPy layouts
    _SVD = None

__all__ = ["PoseEstimator", "VisionSensor", "estimate_pose", "quat_to_matrix", "spread_corners"]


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
    global _last_estimator
    estimator = _last_estimator
    if estimator is None or estimator._shape != p.shape or estimator._key != p.tobytes():
        estimator = _last_estimator = PoseEstimator(p)
    return estimator.pose(q)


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


def quat_to_matrix(x: float, y: float, z: float, w: float) -> list[list[float]]:
    """The 3x3 rotation of the unit quaternion (x, y, z, w), as SciPy's ``as_matrix``."""
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return [
        [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
        [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
        [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
    ]


def matrix_to_quat(m: list[list[float]]) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of an orthogonal 3x3 matrix, as SciPy computes it."""
    d0, d1, d2 = m[0][0], m[1][1], m[2][2]
    d3 = d0 + d1 + d2
    choice, top = 0, d0
    if d1 > top:
        choice, top = 1, d1
    if d2 > top:
        choice, top = 2, d2
    if d3 > top:
        choice = 3
    q = [0.0, 0.0, 0.0, 0.0]
    if choice != 3:
        i = choice
        j = (i + 1) % 3
        k = (j + 1) % 3
        q[i] = 1 - d3 + 2 * m[i][i]
        q[j] = m[j][i] + m[i][j]
        q[k] = m[k][i] + m[i][k]
        q[3] = m[k][j] - m[j][k]
    else:
        q[0] = m[2][1] - m[1][2]
        q[1] = m[0][2] - m[2][0]
        q[2] = m[1][0] - m[0][1]
        q[3] = 1 + d3
    x, y, z, w = q
    norm = math.sqrt((x * x + y * y + z * z) + w * w)
    return x / norm, y / norm, z / norm, w / norm


#: A closed-form fit kept in the memo: the estimator that made it and its frame.
_Frame = tuple["PoseEstimator", tuple[float, ...]]
#: The last fit of :class:`PoseEstimator`: (model points, observed points, rotation, frame):
#: two byte strings; the rotation's 9 entries (an immutable tuple; callers get arrays made from
#: it) or None; for the closed-form fit the estimator that made it with the images
#: ``R e1, R e2, R n`` of its plane's basis (9 floats), or None. The environment fits the
#: vision block of every observation and a controller fed that observation fits the same block
#: again; this one-entry memo of a pure function gives the second caller the first's rotation
#: instead of a second fit. The environment itself needs one column of the rotation, so it
#: leaves the rotation None and the frame in the memo; whoever asks for the whole rotation
#: composes it from the frame (the same expressions on the same basis, the same numbers) and
#: puts it in the memo.
_last_fit: tuple[bytes, bytes, tuple[float, ...] | None, _Frame | None] | None = None
#: The estimator :func:`estimate_pose` made last (it is called with the same model points).
_last_estimator: PoseEstimator | None = None
#: Centred model points whose smallest singular value is below this share of the largest are
#: coplanar (the closed-form fit); three points always are.
_COPLANAR = 1e-9
#: The closed-form fit hands over to the SVD when det(C^T C) / trace(C^T C)^2 is below this,
#: i.e. the observed points are close to collinear (ratio of singular values below ~1e-8).
_WELL_POSED = 1e-16


def _cross_covariance_of_three(
    values: list[float], coords: list[list[float]]
) -> tuple[float, float, float, float, float, float]:
    """The columns c, d of ``C = sum_i (q_i - mean q) a_i^T`` for three points, as
    :meth:`PoseEstimator._planar_frame`'s loops sum them (the same operations in the same
    order, from 0.0), without the loops' iterators: the step path's default sensor."""
    x0, y0, z0, x1, y1, z1, x2, y2, z2 = values
    mx = ((0.0 + x0) + x1 + x2) / 3
    my = ((0.0 + y0) + y1 + y2) / 3
    mz = ((0.0 + z0) + z1 + z2) / 3
    (a10, a20), (a11, a21), (a12, a22) = coords
    qx, qy, qz = x0 - mx, y0 - my, z0 - mz
    c0, c1, c2 = 0.0 + qx * a10, 0.0 + qy * a10, 0.0 + qz * a10
    d0, d1, d2 = 0.0 + qx * a20, 0.0 + qy * a20, 0.0 + qz * a20
    qx, qy, qz = x1 - mx, y1 - my, z1 - mz
    c0, c1, c2 = c0 + qx * a11, c1 + qy * a11, c2 + qz * a11
    d0, d1, d2 = d0 + qx * a21, d1 + qy * a21, d2 + qz * a21
    qx, qy, qz = x2 - mx, y2 - my, z2 - mz
    c0, c1, c2 = c0 + qx * a12, c1 + qy * a12, c2 + qz * a12
    d0, d1, d2 = d0 + qx * a22, d1 + qy * a22, d2 + qz * a22
    return c0, c1, c2, d0, d1, d2


class PoseEstimator:
    """:func:`estimate_pose` for one fixed set of model points, prepared once.

    ``rotation(observed)`` and ``pose(observed)`` give what ``estimate_pose(model_points,
    observed)`` gives, without re-checking the shapes (the caller guarantees a (k, 3) float
    array); non-finite points still raise its ValueError. ``rotation_floats`` and
    ``pose_floats`` give the same numbers as Python floats, for callers that go on in float
    arithmetic. Coplanar model points (the plane's
    basis found once) take the closed-form fit of the module docstring, others the SVD. The
    last rotation fitted (by any estimator of the same model points) is remembered, so fitting
    the same points twice in a row costs one fit.
    """

    def __init__(self, model_points: NDArray[np.float64]) -> None:
        p = np.array(model_points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3 or not np.all(np.isfinite(p)):
            raise ValueError(
                f"PoseEstimator needs finite (k, 3) model points with k >= 3, {p.shape}"
            )
        self.model_points = p
        self._p_mean = p.mean(axis=0)
        self._p_mean_floats = tuple(self._p_mean.tolist())
        self._p_centred = p - self._p_mean
        self._p_rows = self._p_centred.tolist()
        self._key = p.tobytes()
        self._shape = p.shape
        self._flat_shape = (p.size,)
        #: Coplanar points: their plane coordinates (a_i1, a_i2) and the basis e1, e2, n.
        self._plane: tuple[list[list[float]], list[float], list[float], list[float]] | None = None
        _, s, vh = np.linalg.svd(self._p_centred)
        if s[0] > 0.0 and s[2] <= _COPLANAR * s[0]:
            e1, e2 = vh[0], vh[1]
            normal = np.cross(e1, e2)
            coords = np.stack((self._p_centred @ e1, self._p_centred @ e2), axis=1)
            self._plane = (coords.tolist(), e1.tolist(), e2.tolist(), normal.tolist())

    def _fit(
        self, observed: NDArray[np.float64], mean: tuple[float, float, float] | None
    ) -> tuple[float, ...] | None:
        """The rotation's 9 entries row by row, from the memo when these points were the last
        ones fitted; None: leave it to SciPy. ``mean``: the observed points' mean, if known."""
        global _last_fit
        shape = observed.shape
        key = observed.tobytes() if shape == self._shape or shape == self._flat_shape else None
        last = _last_fit
        if key is not None and last is not None and last[1] == key and last[0] == self._key:
            return self._remembered(last)
        rot: tuple[float, ...] | None = None
        if self._plane is not None and key is not None:
            rot = self._planar_rotation(observed.ravel().tolist(), mean)
        if rot is None:
            q = observed.reshape(self._shape) if key is not None else observed
            q_mean = None if mean is None else np.array(mean)
            matrix = self._rotation(self._p_rows, q, q_mean)
            rot = None if matrix is None else tuple(matrix.ravel().tolist())
        if rot is not None and key is not None and observed.dtype == np.float64:
            _last_fit = (self._key, key, rot, None)
        return rot

    @staticmethod
    def _remembered(
        last: tuple[bytes, bytes, tuple[float, ...] | None, _Frame | None],
    ) -> tuple[float, ...]:
        """The rotation of the memo entry ``last``; composed from the frame by the estimator
        that fitted it (on its own basis), and remembered, when only the frame was kept."""
        global _last_fit
        rot = last[2]
        if rot is None:
            kept = last[3]
            assert kept is not None
            rot = kept[0]._compose(kept[1])
            _last_fit = (last[0], last[1], rot, kept)
        return rot

    def _rotation_of_flat(self, flat: NDArray[np.float64]) -> tuple[float, ...]:
        """:meth:`rotation_floats` of the points given as one flat (3k,) float64 vector (the
        observation's vision block, which the caller guarantees): the same numbers, remembered
        the same way, without the shape and dtype checks."""
        global _last_fit
        key = flat.tobytes()
        last = _last_fit
        if last is not None and last[1] == key and last[0] == self._key:
            return self._remembered(last)
        if self._plane is not None:
            frame = self._planar_frame(flat.tolist(), None)
            if frame is not None:
                rot = self._compose(frame)
                _last_fit = (self._key, key, rot, (self, frame))
                return rot
        return self.rotation_floats(flat.reshape(self._shape))

    def _second_column_of_flat(self, flat: NDArray[np.float64]) -> tuple[float, float, float]:
        """Column 1 of :meth:`_rotation_of_flat` (entries 1, 4, 7 of its 9): the same numbers.

        The closed-form fit works out this column only and remembers its frame, from which a
        later caller of the same points gets the whole rotation; other fits go through
        :meth:`_rotation_of_flat`.
        """
        global _last_fit
        key = flat.tobytes()
        last = _last_fit
        estimator: PoseEstimator = self
        frame: tuple[float, ...] | None = None
        if last is not None and last[1] == key and last[0] == self._key:
            kept = last[3]
            if kept is None:
                _, r01, _, _, r11, _, _, r21, _ = self._remembered(last)
                return r01, r11, r21
            estimator, frame = kept
        elif self._plane is not None:
            frame = self._planar_frame(flat.tolist(), None)
            if frame is not None:
                _last_fit = (self._key, key, None, (self, frame))
        if frame is None:
            _, r01, _, _, r11, _, _, r21, _ = self._rotation_of_flat(flat)
            return r01, r11, r21
        plane = estimator._plane
        assert plane is not None
        u0, u1, u2, v0, v1, v2, w0, w1, w2 = frame
        _, (_, e11, _), (_, e21, _), (_, n1, _) = plane
        return (
            u0 * e11 + v0 * e21 + w0 * n1,
            u1 * e11 + v1 * e21 + w1 * n1,
            u2 * e11 + v2 * e21 + w2 * n1,
        )

    def rotation_floats(self, observed: NDArray[np.float64]) -> tuple[float, ...]:
        """The fitted rotation's 9 entries, row by row, as floats (what :meth:`rotation` holds)."""
        rot = self._fit(observed, None)
        if rot is None:
            return tuple(_scipy_fit(self.model_points, observed)[1].ravel().tolist())
        return rot

    def pose_floats(
        self, observed: NDArray[np.float64]
    ) -> tuple[tuple[float, float, float], tuple[float, ...]]:
        """The fitted position (x, y, z) and rotation (9 entries, row by row) as floats.

        The position is ``mean(q) - R mean(p)``; :meth:`pose` gives the same numbers as arrays.
        """
        rows = observed.tolist()
        x = y = z = 0.0
        for qx, qy, qz in rows:
            x += qx
            y += qy
            z += qz
        k = len(rows)
        mx, my, mz = x / k, y / k, z / k
        rot = self._fit(observed, (mx, my, mz))
        if rot is None:
            origin, matrix = _scipy_fit(self.model_points, observed)
            return (*origin.tolist(),), tuple(matrix.ravel().tolist())  # type: ignore[return-value]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        p0, p1, p2 = self._p_mean_floats
        origin = (
            mx - (r00 * p0 + r01 * p1 + r02 * p2),
            my - (r10 * p0 + r11 * p1 + r12 * p2),
            mz - (r20 * p0 + r21 * p1 + r22 * p2),
        )
        return origin, rot

    def rotation(self, observed: NDArray[np.float64]) -> NDArray[np.float64]:
        """The fitted 3x3 rotation."""
        return np.array(self.rotation_floats(observed)).reshape(3, 3)

    def pose(
        self, observed: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The fitted position and 3x3 rotation."""
        origin, rot = self.pose_floats(observed)
        return np.array(origin), np.array(rot).reshape(3, 3)

    def _planar_rotation(
        self, values: list[float], mean: tuple[float, float, float] | None
    ) -> tuple[float, ...] | None:
        """The closed-form fit for coplanar model points (module docstring); None: use the SVD.

        ``values``: the observed points' coordinates, flat (x0, y0, z0, x1, ...). None when the
        points are not finite or the observed ones are close to collinear.
        """
        frame = self._planar_frame(values, mean)
        return None if frame is None else self._compose(frame)

    def _planar_frame(
        self, values: list[float], mean: tuple[float, float, float] | None
    ) -> tuple[float, ...] | None:
        """The closed-form fit's images ``R e1, R e2, R n`` of the plane's basis (9 floats, by
        vector); None as :meth:`_planar_rotation`. :meth:`_compose` makes the rotation."""
        plane = self._plane
        assert plane is not None
        coords = plane[0]
        if len(coords) == 3 and mean is None:  # the default sensor: the same sums, written out
            c0, c1, c2, d0, d1, d2 = _cross_covariance_of_three(values, coords)
            return self._frame_of(c0, c1, c2, d0, d1, d2)
        if mean is None:
            x = y = z = 0.0
            it = iter(values)
            for qx, qy, qz in zip(it, it, it, strict=True):
                x += qx
                y += qy
                z += qz
            k = len(coords)
            mx, my, mz = x / k, y / k, z / k
        else:
            mx, my, mz = mean
        # C = sum_i (q_i - mean q) a_i^T, by its two columns c and d.
        c0 = c1 = c2 = d0 = d1 = d2 = 0.0
        it = iter(values)
        for (a1, a2), qx, qy, qz in zip(coords, it, it, it, strict=True):
            qx -= mx
            qy -= my
            qz -= mz
            c0 += qx * a1
            c1 += qy * a1
            c2 += qz * a1
            d0 += qx * a2
            d1 += qy * a2
            d2 += qz * a2
        return self._frame_of(c0, c1, c2, d0, d1, d2)

    @staticmethod
    def _frame_of(
        c0: float, c1: float, c2: float, d0: float, d1: float, d2: float
    ) -> tuple[float, ...] | None:
        """:meth:`_planar_frame` from the columns c, d of the cross-covariance C."""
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
        hcc = (gdd + s) * f
        hdd = (gcc + s) * f
        hcd = gcd * f
        # R e1 = u, R e2 = v (the polar factor C G^(-1/2)), R n = u x v.
        u0, u1, u2 = c0 * hcc - d0 * hcd, c1 * hcc - d1 * hcd, c2 * hcc - d2 * hcd
        v0, v1, v2 = d0 * hdd - c0 * hcd, d1 * hdd - c1 * hcd, d2 * hdd - c2 * hcd
        w0, w1, w2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
        return u0, u1, u2, v0, v1, v2, w0, w1, w2

    def _compose(self, frame: tuple[float, ...]) -> tuple[float, ...]:
        """The rotation's 9 entries, row by row, from the frame of :meth:`_planar_frame`:
        ``R = [R e1, R e2, R n] [e1, e2, n]^T``."""
        plane = self._plane
        assert plane is not None
        _, (e10, e11, e12), (e20, e21, e22), (n0, n1, n2) = plane
        u0, u1, u2, v0, v1, v2, w0, w1, w2 = frame
        return (
            u0 * e10 + v0 * e20 + w0 * n0,
            u0 * e11 + v0 * e21 + w0 * n1,
            u0 * e12 + v0 * e22 + w0 * n2,
            u1 * e10 + v1 * e20 + w1 * n0,
            u1 * e11 + v1 * e21 + w1 * n1,
            u1 * e12 + v1 * e22 + w1 * n2,
            u2 * e10 + v2 * e20 + w2 * n0,
            u2 * e11 + v2 * e21 + w2 * n1,
            u2 * e12 + v2 * e22 + w2 * n2,
        )

    @staticmethod
    def _rotation(
        p_centred: list[list[float]],
        q: NDArray[np.float64],
        q_mean: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64] | None:
        """Kabsch on the centred sets as SciPy's ``align_vectors`` does it; None: ask SciPy.

        The cross-covariance ``einsum("ji,jk->ik", q - mean(q), p_centred)`` is summed here in
        floats in einsum's order (plain sums of products, no fused multiply-adds), the SVD and
        the product ``u @ vh`` are NumPy's (LAPACK, BLAS), and the quaternion round trip of
        SciPy's Cython code is repeated operation for operation. The mean of ``q`` is summed
        row after row, as ``np.add.reduce(q, 0)`` sums it, when ``q_mean`` is not given.
        """
        if _SVD is None:  # pragma: no cover - other NumPy layouts
            return None
        rows = q.tolist()
        k = len(rows)
        if q_mean is None:
            x, y, z = rows[0]
            for row in rows[1:]:
                x += row[0]
                y += row[1]
                z += row[2]
            mx, my, mz = x / k, y / k, z / k
        else:
            mx, my, mz = q_mean.tolist()
        b00 = b01 = b02 = b10 = b11 = b12 = b20 = b21 = b22 = 0.0
        for (qx, qy, qz), (px, py, pz) in zip(rows, p_centred, strict=True):
            qx -= mx
            qy -= my
            qz -= mz
            b00 += qx * px
            b01 += qx * py
            b02 += qx * pz
            b10 += qy * px
            b11 += qy * py
            b12 += qy * pz
            b20 += qz * px
            b21 += qz * py
            b22 += qz * pz
        if not math.isfinite(b00 + b01 + b02 + b10 + b11 + b12 + b20 + b21 + b22):
            return None  # SciPy raises on non-finite points
        u, s, vh = _SVD(np.array([b00, b01, b02, b10, b11, b12, b20, b21, b22]).reshape(3, 3))
        m = u.dot(vh).tolist()
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
        det = m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
        det += m02 * (m10 * m21 - m11 * m20)
        s0, s1, s2 = s.tolist()
        if det < 0:  # an improper rotation: flip the last singular direction
            s2 = -s2
            u[:, -1] = -u[:, -1]
            m = u.dot(vh).tolist()
        if not s1 + s2 >= 1e-16 * s0:
            return None  # degenerate (SciPy warns) or an SVD that did not converge
        x, y, z, w = matrix_to_quat(m)
        # quat_to_matrix, flat.
        x2, y2, z2, w2 = x * x, y * y, z * z, w * w
        xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
        return np.array(
            [
                x2 - y2 - z2 + w2,
                2 * (xy - zw),
                2 * (xz + yw),
                2 * (xy + zw),
                -x2 + y2 - z2 + w2,
                2 * (yz - xw),
                2 * (xz - yw),
                2 * (yz + xw),
                -x2 - y2 + z2 + w2,
            ]
        ).reshape(3, 3)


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
        #: The rows of model_points as float tuples, and the array they were read from.
        self._rows: tuple[tuple[float, ...], ...] = ()
        self._rows_of: NDArray[np.float64] | None = None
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
        flat = self._measure_flat(rot.ravel().tolist(), pos.tolist(), rng)
        return flat.reshape(-1, 3)

    def _measure_flat(
        self, rot: list[float], pos: list[float], rng: np.random.Generator | None
    ) -> NDArray[np.float64]:
        """:meth:`measure` flat, (3 count,), from the rotation's 9 entries row by row and the
        position as floats: the same numbers and the same draws from ``rng``, which is read
        only when there is noise, and may be None then."""
        points = self.model_points
        if points is not self._rows_of:  # model_points reassigned: its rows afresh
            self._rows, self._rows_of = tuple(map(tuple, points.tolist())), points
        # model_points @ rot.T + pos, in floats (a few dozen products: no BLAS call).
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        x, y, z = pos
        rows = self._rows
        if len(rows) == 3:  # the default sensor: the loop below, written out
            (px0, py0, pz0), (px1, py1, pz1), (px2, py2, pz2) = rows
            exact = [
                r00 * px0 + r01 * py0 + r02 * pz0 + x,
                r10 * px0 + r11 * py0 + r12 * pz0 + y,
                r20 * px0 + r21 * py0 + r22 * pz0 + z,
                r00 * px1 + r01 * py1 + r02 * pz1 + x,
                r10 * px1 + r11 * py1 + r12 * pz1 + y,
                r20 * px1 + r21 * py1 + r22 * pz1 + z,
                r00 * px2 + r01 * py2 + r02 * pz2 + x,
                r10 * px2 + r11 * py2 + r12 * pz2 + y,
                r20 * px2 + r21 * py2 + r22 * pz2 + z,
            ]
        else:
            exact = []
            for px, py, pz in rows:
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
