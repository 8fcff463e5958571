"""Contact-cycle tracking from the vision estimate only (paper Section IV).

A :class:`CycleTracker` turns each observation into an estimate of the object's state -- its
pose by the rigid fit of the known corners (:func:`palm_roll_env.vision.estimate_pose`), its
velocities by finite differences of consecutive estimated poses, its kinetic energy by eq. 5 --
and follows the contact cycles:

* the **pivot** is the hull vertex of the face the object rolls off that leads in the rolling
  direction: ``r1`` rolling toward the fingertips (hand +z), ``r0`` rolling toward the wrist;
* a **new cycle** starts when the centre of mass passes the apex, i.e. crosses the vertical
  through the pivot, moving down the rolling direction; its landing edge is the next face and
  its ``E0`` is the kinetic energy estimated at that moment;
* the **resting face** is the face whose outward normal points most nearly into the palm.

It never reads the simulator; it sees the observation vector and the prior.

It runs once per control step, so its arithmetic is kept cheap: the rigid fit is
:class:`palm_roll_env.vision.PoseEstimator` (what ``estimate_pose`` computes, prepared once,
given as Python floats), and the rest -- the centre of mass, the finite differences, the
rotation vector of the change of orientation (SciPy's ``Rotation.from_matrix(...).as_rotvec()``
written out; SciPy itself takes over for a matrix that is not clearly a rotation), eq. 5, the
resting face and the apex test -- is float arithmetic on a handful of 3-vectors and 3x3
matrices, which agrees with the matrix formulas to rounding.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from controllers.palm_tilt import kinetic_energy
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.prior import ObjectPrior
from palm_roll_env.vision import PoseEstimator, matrix_to_quat

__all__ = ["CycleEvent", "CycleTracker", "ObjectState", "rotation_vector"]


def rotation_vector(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Rotation.from_matrix(matrix).as_rotvec()``, bit for bit, for a 3x3 rotation matrix.

    Matrices that are not clearly proper and orthogonal (where SciPy re-orthogonalises or
    raises) go to SciPy.
    """
    found = _rotation_vector_floats(tuple(matrix.ravel().tolist()))
    if found is None:
        return Rotation.from_matrix(matrix).as_rotvec()  # type: ignore[no-any-return]
    return np.array(found)


def _rotation_vector_floats(m: tuple[float, ...]) -> tuple[float, float, float] | None:
    """:func:`rotation_vector` of the 9 entries ``m`` (row by row); None: ask SciPy."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    det = m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
    det += m02 * (m10 * m21 - m11 * m20)
    # SciPy keeps a matrix whose Gram matrix is the identity within 1e-12 (else it takes the
    # SVD's nearest rotation); 1e-13 here leaves a margin for the order of the sums.
    off = max(
        abs(m00 * m10 + m01 * m11 + m02 * m12),
        abs(m00 * m20 + m01 * m21 + m02 * m22),
        abs(m10 * m20 + m11 * m21 + m12 * m22),
    )
    diag = max(
        abs(m00 * m00 + m01 * m01 + m02 * m02 - 1.0),
        abs(m10 * m10 + m11 * m11 + m12 * m12 - 1.0),
        abs(m20 * m20 + m21 * m21 + m22 * m22 - 1.0),
    )
    if not (det > 0.5 and off <= 1e-13 and diag <= 1e-6):
        return None
    x, y, z, w = matrix_to_quat([[m00, m01, m02], [m10, m11, m12], [m20, m21, m22]])
    if w < 0 or (w == 0 and (x < 0 or (x == 0 and (y < 0 or (y == 0 and z < 0))))):
        x, y, z, w = -x, -y, -z, -w
    angle = 2 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:  # SciPy's small-angle series
        angle2 = angle * angle
        scale = 2 + angle2 / 12 + 7 * angle2 * angle2 / 2880
    else:
        scale = angle / math.sin(angle / 2)
    return scale * x, scale * y, scale * z


_new_object = object.__new__

#: The centre of mass must be this far (m) past the vertical through the pivot to count as
#: past the apex (hysteresis against noise).
APEX_MARGIN = 0.0005
#: Below this fit residual (m, RMS per coordinate) the vision counts as noise-free and the
#: velocities are the paper's two-pose finite difference; above it they are differenced over
#: the whole window.
NOISE_FREE_RMS = 2e-4
#: Observations at the start of an episode over which the residual is averaged.
NOISE_SAMPLES = 10


@dataclass(frozen=True)
class ObjectState:
    """The object's state estimated from one observation (world frame unless said)."""

    origin: NDArray[np.float64]
    com: NDArray[np.float64]
    rot: NDArray[np.float64]
    palm_rot: NDArray[np.float64]
    velocity: NDArray[np.float64]
    angular_velocity: NDArray[np.float64]
    kinetic_energy: float
    resting_face: int
    palm_tilt: float


@dataclass(frozen=True)
class CycleEvent:
    """A contact cycle that starts now.

    Attributes:
        landing_face: The face that will land (the cycle's edge e); for the first cycle the
            face the object rests on.
        first: True for the first cycle (both ends of e already on the palm, eq. 8).
        energy: E0, the kinetic energy (J) estimated at the start of the cycle (eq. 5).
        backward: True for a roll toward the wrist (hand -z), over the resting face's ``r0``
            onto the face before it (see :meth:`CycleTracker.restart`).
    """

    landing_face: int
    first: bool
    energy: float
    backward: bool = False


class CycleTracker:
    """Follows the contact cycles of one episode from its observations.

    Args:
        prior: The object model (geometry, mass, inertia, tracked corners).
        dt: Time (s) between observations.
        direction: The rolling direction the episode starts with: +1 toward the fingertips
            (hand +z, over each face's ``r1``), -1 toward the wrist (over each face's ``r0``);
            :meth:`restart` may change it.
        velocity_window: Poses over which velocities are differenced (first and last) when the
            vision is noisy; noise-free vision (fit residual below NOISE_FREE_RMS) uses the
            paper's finite difference of the current and previous poses. The default 15
            (0.14 s at 100 Hz) averages out noise: with 5 mm noise a two-pose difference makes
            velocities of about 0.7 m/s out of nothing, E0 and the stall test meaningless, and
            the expert rolled the cube two faces in 0 of 10 seeds against 8 of 10 with 10 poses;
            without noise the long window lags and costs three-face rolls.
    """

    def __init__(
        self, prior: ObjectPrior, dt: float, velocity_window: int = 15, direction: int = 1
    ) -> None:
        if velocity_window < 2:
            raise ValueError(f"velocity_window={velocity_window!r} must be an integer >= 2")
        if direction not in (1, -1):
            raise ValueError(f"direction={direction!r} is not allowed; give +1 or -1")
        self._start_direction = direction
        self.prior = prior
        self.dt = dt
        self.layout = ObservationLayout(len(prior.tracked_corners))
        self._window = velocity_window
        prism = prior.prism
        self._normals = np.array([[0.0, f.normal[0], f.normal[1]] for f in prism.faces])
        self._pivots = np.array([[0.0, f.r1[0], f.r1[1]] for f in prism.faces])
        self._com = prism.com
        self._com_floats = tuple(prism.com.tolist())
        self._normal_rows = [(float(f.normal[0]), float(f.normal[1])) for f in prism.faces]
        self._pivot_rows = self._pivots.tolist()
        # Rolling backward the object turns about the resting face's other end, r0.
        self._back_pivot_rows = [[0.0, float(f.r0[0]), float(f.r0[1])] for f in prism.faces]
        self._corners = cast("list[list[float]]", prior.tracked_corners.tolist())
        #: The last estimate in floats: origin, com, rotation (9, row by row), palm rows.
        self._floats: tuple[Any, ...] | None = None
        self._pose = PoseEstimator(prior.tracked_corners)
        self._vision = self.layout.blocks["vision"]
        self._vision_shape = (len(prior.tracked_corners), 3)
        # kinetic_energy checks its arguments; with a valid prior, eq. 5 is computed inline
        # (the same operations) and the checks run only for a non-finite estimate.
        self._mass = float(prism.mass)
        self._inertia_x = float(prior.inertia_x)
        try:
            kinetic_energy(self._mass, self._inertia_x, np.zeros(3), 0.0)
            self._inline_energy = True
        except ValueError:
            self._inline_energy = False
        self.reset()

    def reset(self) -> None:
        """Forget the episode."""
        #: (centre of mass, rotation's 9 entries row by row) of the last poses, as floats.
        self._poses: deque[tuple[tuple[float, float, float], tuple[float, ...]]] = deque(
            maxlen=self._window
        )
        self.base_face: int | None = None
        self.state: ObjectState | None = None
        self.cycles = 0
        #: +1 while rolling toward the fingertips (hand +z), -1 toward the wrist.
        self.direction = self._start_direction
        self._noise_sq = 0.0
        self._noise_samples = 0

    @property
    def noise_free(self) -> bool:
        """Whether the vision counts as noise-free (fit residual below NOISE_FREE_RMS)."""
        return self._noise_sq <= NOISE_FREE_RMS * NOISE_FREE_RMS

    @property
    def speed_noise(self) -> float:
        """RMS speed (m/s) the centre-of-mass velocity estimate shows for an object at rest.

        From the vision noise estimated over the episode's first observations: the fit
        residual's mean square per coordinate ``r2``, differenced over the velocity window,
        ``sqrt(6 r2) / span`` (measured at rest within 3 % for 2-8 mm noise); 0 until then.
        """
        if not self._poses:
            return 0.0
        noisy = self._noise_sq > NOISE_FREE_RMS * NOISE_FREE_RMS
        span = ((self._window if noisy else 2) - 1) * self.dt
        return math.sqrt(6.0 * self._noise_sq) / span

    def update(self, observation: NDArray[np.float64]) -> CycleEvent | None:
        """Take one observation; return the cycle that starts with it, if one does."""
        state = self._estimate(observation)
        self.state = state
        if self.base_face is None:
            self.base_face = state.resting_face
            self.cycles = 1
            return CycleEvent(
                landing_face=self.base_face,
                first=True,
                energy=state.kinetic_energy,
                backward=self.direction < 0,
            )
        if self._past_apex(state, self.base_face):
            n = len(self._normals)
            self.base_face = (self.base_face + self.direction) % n
            self.cycles += 1
            return CycleEvent(
                landing_face=self.base_face,
                first=False,
                energy=state.kinetic_energy,
                backward=self.direction < 0,
            )
        return None

    def restart(self, backward: bool = False) -> CycleEvent:
        """A first cycle from the face the object rests on now (after it stopped short).

        With ``backward`` the object is to roll toward the wrist (hand -z): over the resting
        face's ``r0`` onto the face before it in rolling order, e.g. back from one face too
        far; the tracker then follows the cycles in that direction.
        """
        if self.state is None:
            raise RuntimeError("restart() needs an update() first")
        self.base_face = self.state.resting_face
        self.direction = -1 if backward else 1
        self.cycles += 1
        return CycleEvent(
            landing_face=self.base_face,
            first=True,
            energy=self.state.kinetic_energy,
            backward=backward,
        )

    def _estimate(self, observation: NDArray[np.float64]) -> ObjectState:
        # In Python floats throughout (a handful of 3-vectors and 3x3 matrices: cheaper than
        # NumPy calls on them); the state's arrays are made at the end.
        observed = observation[self._vision].reshape(self._vision_shape)
        origin, rot = self._pose.pose_floats(observed)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        o0, o1, o2 = origin
        # How far the corners sit from the fitted rigid pose, averaged over the episode's first
        # NOISE_SAMPLES observations: the vision noise, which decides how many poses the
        # velocities are differenced over (the noise of an episode does not change).
        if self._noise_samples < NOISE_SAMPLES:
            total = 0.0
            rows = cast("list[list[float]]", observed.tolist())
            for (qx, qy, qz), (px, py, pz) in zip(rows, self._corners, strict=True):
                ex = qx - (r00 * px + r01 * py + r02 * pz + o0)
                ey = qy - (r10 * px + r11 * py + r12 * pz + o1)
                ez = qz - (r20 * px + r21 * py + r22 * pz + o2)
                total += ex * ex + ey * ey + ez * ez
            self._noise_samples += 1
            mean_sq = total / (3 * len(self._corners))
            self._noise_sq += (mean_sq - self._noise_sq) / self._noise_samples
        rows = self.layout.palm_rotation_rows(observation)
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = rows
        c0, c1, c2 = self._com_floats
        com = (
            o0 + (r00 * c0 + r01 * c1 + r02 * c2),
            o1 + (r10 * c0 + r11 * c1 + r12 * c2),
            o2 + (r20 * c0 + r21 * c1 + r22 * c2),
        )
        poses = self._poses
        poses.append((com, rot))
        noisy = self._noise_sq > NOISE_FREE_RMS * NOISE_FREE_RMS
        first = 0 if noisy else max(len(poses) - 2, 0)
        (f0, f1, f2), f = poses[first]
        span = (len(poses) - 1 - first) * self.dt
        if span > 0:
            velocity = ((com[0] - f0) / span, (com[1] - f1) / span, (com[2] - f2) / span)
            # The change of orientation rot @ first_rot.T and its rotation vector.
            a00, a01, a02, a10, a11, a12, a20, a21, a22 = f
            change = (
                r00 * a00 + r01 * a01 + r02 * a02,
                r00 * a10 + r01 * a11 + r02 * a12,
                r00 * a20 + r01 * a21 + r02 * a22,
                r10 * a00 + r11 * a01 + r12 * a02,
                r10 * a10 + r11 * a11 + r12 * a12,
                r10 * a20 + r11 * a21 + r12 * a22,
                r20 * a00 + r21 * a01 + r22 * a02,
                r20 * a10 + r21 * a11 + r22 * a12,
                r20 * a20 + r21 * a21 + r22 * a22,
            )
            turn = _rotation_vector_floats(change)
            if turn is None:
                turn = tuple(rotation_vector(np.array(change).reshape(3, 3)).tolist())
            omega = (turn[0] / span, turn[1] / span, turn[2] / span)
        else:
            velocity, omega = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        # Eq. 5 for the planar roll: the spin about the hand x-axis, the moment about it.
        spin = omega[0] * p00 + omega[1] * p10 + omega[2] * p20
        v0, v1, v2 = velocity
        speed_sq = v0 * v0 + v1 * v1 + v2 * v2
        if self._inline_energy and math.isfinite(speed_sq) and math.isfinite(spin):
            energy = 0.5 * (self._mass * speed_sq + self._inertia_x * spin * spin)
        else:
            energy = kinetic_energy(self._mass, self._inertia_x, np.array(velocity), spin)
        # The resting face: face normals (0, ny, nz) against u = rot^T (hand y); the least wins.
        u1 = r01 * p01 + r11 * p11 + r21 * p21
        u2 = r02 * p01 + r12 * p11 + r22 * p21
        face, lowest = 0, math.inf
        for index, (ny, nz) in enumerate(self._normal_rows):
            down = ny * u1 + nz * u2
            if down < lowest:
                face, lowest = index, down
        tilt = math.atan2(-p22, math.hypot(p02, p12))  # hand +z
        self._floats = (origin, com, rot, rows)
        # ObjectState(...) without the frozen dataclass's per-field object.__setattr__.
        state = _new_object(ObjectState)
        state.__dict__.update(
            origin=np.array(origin),
            com=np.array(com),
            rot=np.array(rot).reshape(3, 3),
            palm_rot=np.array(rows),
            velocity=np.array(velocity),
            angular_velocity=np.array(omega),
            kinetic_energy=float(energy),
            resting_face=face,
            palm_tilt=tilt,
        )
        return state

    def _past_apex(self, state: ObjectState, face: int) -> bool:
        """Whether the centre of mass is past the vertical through ``face``'s pivot.

        The pivot is ``r1`` rolling toward the fingertips, ``r0`` rolling back toward the
        wrist; past means further along the rolling direction (hand +z or -z, projected on
        the horizontal) than the pivot, by :data:`APEX_MARGIN`.
        """
        if state is self.state and self._floats is not None:
            origin, com, rot, rows = self._floats
        else:
            origin, com = state.origin.tolist(), state.com.tolist()
            rot, rows = tuple(state.rot.ravel().tolist()), state.palm_rot.tolist()
        _, r01, r02, _, r11, r12, _, _, _ = rot
        forward = self.direction > 0
        _, y, z = (self._pivot_rows if forward else self._back_pivot_rows)[face]
        # The pivot's world position, origin + rot @ (0, y, z), and hand +z on the horizontal.
        d0 = com[0] - (origin[0] + (r01 * y + r02 * z))
        d1 = com[1] - (origin[1] + (r11 * y + r12 * z))
        z0, z1 = rows[0][2], rows[1][2]
        norm = math.sqrt(z0 * z0 + z1 * z1)
        if norm < 1e-9:
            return False
        ahead = (d0 * z0 + d1 * z1) / norm
        return ahead > APEX_MARGIN if forward else ahead < -APEX_MARGIN
