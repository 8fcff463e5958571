"""The prism-shaped object: its cross-section, mass properties, resting faces and rolling order.

Object frame (paper Fig. 2a): the prism's joining edges are parallel to its **x** axis. Its
cross-section is a simple polygon given by ``vertices`` as (y, z) pairs in metres,
counter-clockwise, i.e. with positive shoelace area ``A = 1/2 sum_i (y_i z_{i+1} - y_{i+1} z_i)``,
extruded over ``x`` in ``[-length/2, +length/2]``.

On the palm the object's x lies along the hand's x and the rolling is planar in the hand's y-z
plane (hand y = palm normal, up on a horizontal palm; hand z = the rolling direction). The 2-D
problem is the convex hull of the cross-section rolling on a line (paper Section IV); its edges
are the resting *faces*, listed in **rolling order** (see :attr:`PrismSpec.faces`).

Angles about the object x axis are right-handed: a positive angle turns +y toward +z.

Everything here is pure geometry (numpy, scipy, shapely); nothing depends on MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from palm_roll_env.constants import DEFAULT_FRICTION
from palm_roll_env.validation import finite_number

__all__ = ["CycleGeometry", "Face", "PrismSpec"]

FloatArray = NDArray[np.float64]

#: Largest accepted tilt (rad) of the +x end face in :meth:`PrismSpec.mesh_of_piece`.
MAX_END_TILT: float = 0.5
#: Relative tolerance of the geometric predicates (collinearity, convexity, zero area), as a
#: Bounds of a hand-sized object: MuJoCo cannot build or keep stable a prism far outside them
#: (a 1e-136 kg mass has no positive inertia; friction 1e78 diverges).
MIN_MASS: float = 1e-3
MAX_MASS: float = 10.0
MAX_FRICTION: float = 10.0
#: Smallest and largest length and cross-section extent (m).
MIN_SIZE: float = 1e-3
MAX_SIZE: float = 0.5
#: fraction of the polygon's size (length tolerances) or of its size squared (areas, crosses).
_REL_TOL: float = 1e-9
#: Two faces whose normals are this close (rad) in angle to -y tie for face 0.
_TIE_TOL: float = 1e-9


def _readonly(array: FloatArray) -> FloatArray:
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class Face:
    """One resting face: an edge of the cross-section's convex hull (object y-z plane).

    Attributes:
        index: Position of the face in rolling order (0..n-1), see :attr:`PrismSpec.faces`.
        r0: (y, z) of the vertex shared with face ``index - 1``: the pivot at the start of the
            contact cycle that lands on this face.
        r1: (y, z) of the vertex shared with face ``index + 1``: the pivot the object turns about
            when it leaves this face rolling toward hand +z.
        normal: Outward unit normal (y, z) of the face.
        length: ``|r1 - r0|`` (m).

    The arrays are read-only. Faces compare by identity (they hold arrays).
    """

    index: int
    r0: FloatArray
    r1: FloatArray
    normal: FloatArray
    length: float


@dataclasses.dataclass(frozen=True)
class CycleGeometry:
    """The triangle (r0, r1, x) of one contact cycle (paper Fig. 3).

    For the landing edge e = (r0, r1) and the centre of mass x projected on the y-z plane:
    ``d0 = |x - r0|``, ``d1 = |x - r1|``; ``phi0`` is the angle at r0 between ``r1 - r0`` and
    ``x - r0``, ``phi1`` the angle at r1 between ``r0 - r1`` and ``x - r1`` (rad, in (0, pi)).

    With the palm tilted by theta (positive when the rolling direction, hand +z, goes downhill)
    and e on the palm, the height of x above r0 is ``d0 sin(phi0 - theta)`` and above r1 is
    ``d1 sin(phi1 + theta)`` -- the terms of the paper's eqs. 1 and 3.
    """

    d0: float
    d1: float
    phi0: float
    phi1: float


def _cross2(a: FloatArray, b: FloatArray) -> FloatArray:
    """z-component of the 2-D cross product ``a x b`` (broadcast over leading axes)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _vertex_near_other_edge(pts: NDArray[np.float64], tol: float) -> tuple[int, int] | None:
    """The first (vertex, edge start) whose distance is at most ``tol`` (m), edge ``j`` running
    from vertex ``j`` to ``j + 1`` and not one of the vertex's own two edges; None: none.

    A polygon can be simple in exact arithmetic with a vertex 1e-237 m off another edge: its
    convex pieces then include one of no area, whose mesh MuJoCo refuses (coplanar vertices).
    """
    n = len(pts)
    a, b = pts, np.roll(pts, -1, axis=0)
    ab = b - a
    length_sq = np.einsum("ij,ij->i", ab, ab)
    for k in range(n):
        t = np.clip(np.einsum("ij,ij->i", pts[k] - a, ab) / length_sq, 0.0, 1.0)
        distance = np.linalg.norm(a + t[:, None] * ab - pts[k], axis=1)
        distance[[k, (k - 1) % n]] = np.inf  # the vertex's own edges
        j = int(np.argmin(distance))
        if distance[j] <= tol:
            return k, j
    return None


def _signed_area(points: FloatArray) -> float:
    """Shoelace area ``1/2 sum (y_i z_{i+1} - y_{i+1} z_i)``; positive when counter-clockwise."""
    return 0.5 * float(np.sum(_cross2(points, np.roll(points, -1, axis=0))))


def _polygon_moments(points: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """Area, centroid and central second moments of a simple CCW polygon (closed form).

    With ``c_i = y_i z_{i+1} - y_{i+1} z_i`` (vertices taken relative to their mean, for
    round-off):

    * ``A = 1/2 sum c_i``; centroid ``(1/(6A) sum (y_i + y_{i+1}) c_i, 1/(6A) sum (z_i + z_{i+1})
      c_i)``;
    * ``int y^2 dA = 1/12 sum (y_i^2 + y_i y_{i+1} + y_{i+1}^2) c_i`` (same for z);
    * ``int y z dA = 1/24 sum (y_i z_{i+1} + 2 y_i z_i + 2 y_{i+1} z_{i+1} + y_{i+1} z_i) c_i``;

    then moved to the centroid by the parallel-axis theorem (``S' = S - A c c^T``).

    Returns:
        ``(A, centroid (2,), S (2, 2))`` with ``S = [[int y'^2, int y'z'], [int y'z', int z'^2]]``
        about the centroid.
    """
    ref = points.mean(axis=0)
    p = points - ref
    q = np.roll(p, -1, axis=0)
    y0, z0, y1, z1 = p[:, 0], p[:, 1], q[:, 0], q[:, 1]
    c = y0 * z1 - y1 * z0
    area = 0.5 * float(np.sum(c))
    cy = float(np.sum((y0 + y1) * c)) / (6.0 * area)
    cz = float(np.sum((z0 + z1) * c)) / (6.0 * area)
    syy = float(np.sum((y0 * y0 + y0 * y1 + y1 * y1) * c)) / 12.0
    szz = float(np.sum((z0 * z0 + z0 * z1 + z1 * z1) * c)) / 12.0
    syz = float(np.sum((y0 * z1 + 2.0 * y0 * z0 + 2.0 * y1 * z1 + y1 * z0) * c)) / 24.0
    second = np.array([[syy, syz], [syz, szz]]) - area * np.outer([cy, cz], [cy, cz])
    return area, np.array([cy, cz]) + ref, second


def _is_convex_ccw(points: FloatArray, tol: float) -> bool:
    """True when every turn of the closed CCW polyline is a left turn or straight (``>= -tol``)."""
    edges = np.roll(points, -1, axis=0) - points
    turns = _cross2(edges, np.roll(edges, -1, axis=0))
    return bool(np.all(turns >= -tol))


def _drop_collinear(points: FloatArray, tol: float) -> FloatArray:
    """Drop the vertices of a closed polyline where it goes straight on (``|cross| <= tol``)."""
    pts = points
    while len(pts) > 3:
        prev = np.roll(pts, 1, axis=0)
        nxt = np.roll(pts, -1, axis=0)
        turns = _cross2(pts - prev, nxt - pts)
        straight = np.flatnonzero(np.abs(turns) <= tol)
        if straight.size == 0:
            break
        pts = np.delete(pts, straight[0], axis=0)
    return pts


def _merge_pieces(a: list[int], b: list[int], u: int, v: int) -> list[int]:
    """Join two CCW index loops sharing the edge u->v in ``a`` (so v->u in ``b``)."""
    ia = a.index(v)
    ib = b.index(u)
    # a from v round to u, then b from u round to v, without repeating u and v.
    walk_a = [a[(ia + k) % len(a)] for k in range(len(a))]  # starts v ... ends u
    walk_b = [b[(ib + k) % len(b)] for k in range(len(b))]  # starts u ... ends v
    return walk_a + walk_b[1:-1]


def _edges(loop: list[int]) -> set[tuple[int, int]]:
    return {(loop[k], loop[(k + 1) % len(loop)]) for k in range(len(loop))}


def _hertel_mehlhorn(points: FloatArray, triangles: list[list[int]], tol: float) -> list[list[int]]:
    """Greedily merge CCW triangles across shared edges while the union stays convex.

    Hertel-Mehlhorn: start from a triangulation and remove an internal diagonal whenever the
    two pieces it separates form a convex polygon; the result has at most four times the
    minimum number of convex pieces.
    """
    pieces = [list(t) for t in triangles]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            edges_i = _edges(pieces[i])
            for j in range(i + 1, len(pieces)):
                shared = [(u, v) for (u, v) in edges_i if (v, u) in _edges(pieces[j])]
                if len(shared) != 1:
                    continue
                u, v = shared[0]
                candidate = _merge_pieces(pieces[i], pieces[j], u, v)
                if _is_convex_ccw(points[candidate], tol):
                    pieces[i] = candidate
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return pieces


@dataclasses.dataclass(frozen=True)
class PrismSpec:
    """A right prism: a simple polygonal cross-section in the object y-z plane extruded along x.

    Args:
        vertices: Cross-section polygon as (y, z) pairs (m), counter-clockwise (positive
            shoelace area), at least 3, no repeated consecutive vertices, not self-intersecting.
            Stored as a tuple of (float, float) tuples; :attr:`vertices_array` is the (n, 2) array.
        length: Extent along x (m), > 0; the prism spans ``x in [-length/2, length/2]``.
        mass: Total mass (kg), > 0.
        com_offset: Displacement (m, object frame) of the centre of mass from the geometric
            centroid ``(0, cy, cz)`` of the homogeneous prism. See :attr:`inertia` for the model.
        friction: Sliding friction coefficient of the object against the hand, > 0.
        name: Optional label (the catalogue sets it).

    The spec is immutable and hashable; derive variants with :meth:`with_changes` (a thin
    wrapper of :func:`dataclasses.replace`, which re-validates), e.g.
    ``spec.with_changes(mass=1.0)``. Derived quantities are computed once and cached; the
    arrays they return are read-only.

    Raises:
        ValueError: naming the offending field, when any input is malformed or unphysical.
    """

    vertices: tuple[tuple[float, float], ...]
    length: float
    mass: float
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float = DEFAULT_FRICTION
    name: str | None = None

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", self._checked_vertices(self.vertices))
        object.__setattr__(
            self,
            "length",
            finite_number("length", self.length, allowed="a positive length in metres"),
        )
        if not MIN_SIZE <= self.length <= MAX_SIZE:
            raise ValueError(
                f"length={self.length!r} is not allowed; give a length in [{MIN_SIZE}, "
                f"{MAX_SIZE}] m (a hand-sized object)"
            )
        object.__setattr__(
            self, "mass", finite_number("mass", self.mass, allowed="a positive mass in kg")
        )
        if not MIN_MASS <= self.mass <= MAX_MASS:
            raise ValueError(
                f"mass={self.mass!r} is not allowed; give a mass in [{MIN_MASS}, {MAX_MASS}] kg"
            )
        object.__setattr__(
            self,
            "friction",
            finite_number("friction", self.friction, allowed="a positive friction coefficient"),
        )
        if not 0.0 < self.friction <= MAX_FRICTION:
            raise ValueError(
                f"friction={self.friction!r} is not allowed; give a coefficient in "
                f"(0, {MAX_FRICTION}]"
            )
        object.__setattr__(self, "com_offset", self._checked_com_offset(self.com_offset))
        if self.name is not None and not isinstance(self.name, str):
            raise ValueError(f"name={self.name!r} must be a string or None")
        self._check_com()
        self._check_inertia()

    @staticmethod
    def _checked_vertices(vertices: Any) -> tuple[tuple[float, float], ...]:
        try:
            pts = np.asarray(vertices, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                "vertices must be a sequence of (y, z) pairs of numbers, shaped (n, 2)"
            ) from None
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(
                f"vertices has shape {pts.shape}; give (y, z) pairs, shaped (n, 2) with n >= 3"
            )
        n = pts.shape[0]
        if n < 3:
            raise ValueError(f"vertices has {n} points; a polygon needs at least 3 (y, z) pairs")
        if not np.all(np.isfinite(pts)):
            raise ValueError("vertices contain NaN or inf; give finite (y, z) coordinates (m)")
        scale = float(np.max(np.ptp(pts, axis=0)))
        if scale <= 0.0:
            raise ValueError("vertices all coincide; give a polygon of non-zero area")
        if not MIN_SIZE <= scale <= MAX_SIZE:
            raise ValueError(
                f"vertices span {scale!r} m; give a cross-section {MIN_SIZE}-{MAX_SIZE} m across"
            )
        gaps = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
        repeated = np.flatnonzero(gaps <= _REL_TOL * scale)
        if repeated.size:
            k = int(repeated[0])
            raise ValueError(
                f"vertices {k} and {(k + 1) % n} coincide; give each vertex once "
                "(and do not repeat the first vertex at the end)"
            )
        centred = pts - pts.mean(axis=0)
        singular = np.linalg.svd(centred, compute_uv=False)
        if singular[-1] <= _REL_TOL * singular[0]:
            raise ValueError("vertices are collinear: the polygon has zero area")
        near = _vertex_near_other_edge(pts, _REL_TOL * scale)
        if near is not None:
            k, j = near
            raise ValueError(
                f"vertex {k} lies within {_REL_TOL * scale:.3g} m of edge {j}-{(j + 1) % n}; "
                "give a simple polygon whose vertices keep clear of its other edges"
            )
        ring = shapely.LinearRing(pts)
        if not ring.is_simple:
            raise ValueError(
                "vertices form a self-intersecting polygon; give a simple polygon "
                "(edges meet only at shared consecutive vertices)"
            )
        area = _signed_area(pts)
        if abs(area) <= _REL_TOL * scale * scale:
            raise ValueError(f"vertices enclose a near-zero area ({area:.3g} m^2)")
        if area < 0.0:
            raise ValueError("vertices are clockwise; give them counter-clockwise in (y, z)")
        if not shapely.Polygon(pts).is_valid:
            reason = shapely.is_valid_reason(shapely.Polygon(pts))
            raise ValueError(f"vertices do not form a valid polygon: {reason}")
        return tuple((float(y), float(z)) for y, z in pts)

    @staticmethod
    def _checked_com_offset(offset: Any) -> tuple[float, float, float]:
        try:
            d = np.asarray(offset, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("com_offset must be three numbers (x, y, z) in metres") from None
        if d.shape != (3,):
            raise ValueError(f"com_offset has shape {d.shape}; give three numbers (x, y, z) (m)")
        if not np.all(np.isfinite(d)):
            raise ValueError("com_offset contains NaN or inf; give finite (x, y, z) (m)")
        return (float(d[0]), float(d[1]), float(d[2]))

    def _check_com(self) -> None:
        com = self.com
        if abs(com[0]) > self.length / 2.0:
            raise ValueError(
                f"com_offset x={self.com_offset[0]!r} puts the centre of mass outside the prism; "
                f"allowed |x| <= length/2 = {self.length / 2.0!r}"
            )
        hull = shapely.Polygon(self.hull_vertices)
        if not hull.contains(shapely.Point(com[1], com[2])):
            raise ValueError(
                f"com_offset={self.com_offset!r} puts the centre of mass (y, z) = "
                f"({com[1]:.6g}, {com[2]:.6g}) outside (or on) the cross-section's convex hull; "
                "it must lie strictly inside"
            )

    def _check_inertia(self) -> None:
        moments = np.linalg.eigvalsh(self.inertia)
        scale = float(np.max(np.abs(moments)))
        if moments[0] <= _REL_TOL * scale:
            raise ValueError(
                f"com_offset={self.com_offset!r} makes the inertia about the centre of mass "
                f"not positive definite (principal moments {moments}); reduce the offset"
            )
        if moments[0] + moments[1] < moments[2] * (1.0 - _REL_TOL):
            raise ValueError(
                f"com_offset={self.com_offset!r} makes the principal moments {moments} violate "
                "the triangle inequality (I1 + I2 >= I3); reduce the offset"
            )

    def with_changes(self, **changes: Any) -> PrismSpec:
        """A copy with the given fields replaced (``dataclasses.replace``; validated again)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ polygon
    @cached_property
    def vertices_array(self) -> FloatArray:
        """The cross-section vertices, (n, 2) array of (y, z), counter-clockwise."""
        return _readonly(np.array(self.vertices, dtype=float))

    @cached_property
    def polygon(self) -> shapely.Polygon:
        """The cross-section as a shapely polygon (coordinates (y, z))."""
        return shapely.Polygon(self.vertices_array)

    @cached_property
    def _scale(self) -> float:
        return float(np.max(np.ptp(self.vertices_array, axis=0)))

    @cached_property
    def is_convex(self) -> bool:
        """True when the cross-section is convex (straight angles allowed)."""
        tol = _REL_TOL * self._scale**2
        return _is_convex_ccw(self.vertices_array, tol)

    @cached_property
    def hull_vertices(self) -> FloatArray:
        """Vertices (h, 2) of the cross-section's convex hull, counter-clockwise, no collinear.

        From :class:`scipy.spatial.ConvexHull` (whose 2-D vertex order is counter-clockwise);
        any vertex at which the hull goes straight on is dropped.
        """
        pts = self.vertices_array
        hull = pts[ConvexHull(pts).vertices]
        if _signed_area(hull) < 0.0:
            hull = hull[::-1]
        return _readonly(np.ascontiguousarray(_drop_collinear(hull, _REL_TOL * self._scale**2)))

    # ------------------------------------------------------------------ mass properties
    @cached_property
    def _moments(self) -> tuple[float, FloatArray, FloatArray]:
        return _polygon_moments(self.vertices_array)

    @property
    def area(self) -> float:
        """Cross-section area A (m^2)."""
        return self._moments[0]

    @property
    def volume(self) -> float:
        """Volume ``A L`` (m^3)."""
        return self.area * self.length

    @property
    def density(self) -> float:
        """Density of the homogeneous prism ``rho = m / (A L)`` (kg/m^3)."""
        return self.mass / self.volume

    @cached_property
    def centroid(self) -> FloatArray:
        """Centroid (y, z) of the cross-section polygon (closed-form polygon formula)."""
        return _readonly(self._moments[1].copy())

    @cached_property
    def com(self) -> FloatArray:
        """Centre of mass (3,), object frame: ``(0, cy, cz) + com_offset``."""
        return _readonly(np.array([0.0, *self.centroid]) + np.array(self.com_offset))

    @property
    def com_yz(self) -> FloatArray:
        """The centre of mass projected on the y-z plane (the x of paper Fig. 3)."""
        return self.com[1:]

    @cached_property
    def inertia_about_centroid(self) -> FloatArray:
        """Inertia tensor (3x3) of the homogeneous prism about its centroid, object axes.

        With ``rho = m / (A L)`` and the cross-section moments about the centroid
        ``Syy = int y'^2 dA``, ``Szz = int z'^2 dA``, ``Syz = int y' z' dA``:

        * ``Ixx = rho L (Syy + Szz)``
        * ``Iyy = int (x^2 + z^2) dm = m L^2 / 12 + rho L Szz``
        * ``Izz = int (x^2 + y^2) dm = m L^2 / 12 + rho L Syy``
        * ``Iyz = -rho L Syz``, ``Ixy = Ixz = 0`` (the prism is symmetric in x).
        """
        s = self._moments[2]
        rho_l = self.mass / self.area
        axial = self.mass * self.length**2 / 12.0
        tensor = np.array(
            [
                [rho_l * (s[0, 0] + s[1, 1]), 0.0, 0.0],
                [0.0, axial + rho_l * s[1, 1], -rho_l * s[0, 1]],
                [0.0, -rho_l * s[0, 1], axial + rho_l * s[0, 0]],
            ]
        )
        return _readonly(tensor)

    @cached_property
    def inertia(self) -> FloatArray:
        """Inertia tensor (3x3) about the centre of mass, object axes -- MuJoCo's ``fullinertia``.

        Centre-of-mass offset model: the object keeps the homogeneous prism's inertia
        ``I_c`` about the geometric centroid (as if a small internal redistribution of mass moved
        the centre of mass by ``d = com_offset``), and the inertia about the shifted centre of
        mass follows from the parallel-axis theorem::

            I_com = I_c - m (|d|^2 I_3 - d d^T)

        With ``d = 0`` this is :attr:`inertia_about_centroid`. The constructor rejects offsets for
        which ``I_com`` is not positive definite or breaks the triangle inequality of the
        principal moments. Give it to MuJoCo as ``fullinertia`` (:attr:`fullinertia`) with
        ``ipos = com``, or use :meth:`principal_inertia`.
        """
        d = np.array(self.com_offset)
        shift = self.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        return _readonly(self.inertia_about_centroid - shift)

    @property
    def fullinertia(self) -> tuple[float, float, float, float, float, float]:
        """MuJoCo's ``fullinertia`` order: (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of :attr:`inertia`."""
        i = self.inertia
        return (
            float(i[0, 0]),
            float(i[1, 1]),
            float(i[2, 2]),
            float(i[0, 1]),
            float(i[0, 2]),
            float(i[1, 2]),
        )

    def principal_inertia(self) -> tuple[FloatArray, FloatArray]:
        """Principal moments and axes of :attr:`inertia` (MuJoCo's ``diaginertia`` + ``iquat``).

        ``inertia = R diag(moments) R^T`` with R a proper rotation (det +1) whose columns are the
        principal axes in the object frame.

        Returns:
            ``(moments (3,) ascending, quaternion (4,) w x y z of R)``.
        """
        moments, axes = np.linalg.eigh(self.inertia)
        if np.linalg.det(axes) < 0.0:
            axes[:, 2] = -axes[:, 2]
        x, y, z, w = Rotation.from_matrix(axes).as_quat()
        quat = np.array([w, x, y, z])
        return moments, quat if w >= 0.0 else -quat

    # ------------------------------------------------------------------ faces
    @cached_property
    def faces(self) -> tuple[Face, ...]:
        """The resting faces (convex-hull edges) in **rolling order**.

        Rolling toward hand +z pivots about the +z end of the face the prism rests on; the face
        that lands next is the hull edge on the other side of that vertex. Face ``i + 1`` (mod n)
        is the face rolled onto from face ``i``; ``faces[i].r1`` is the pivot of that roll
        (shared with face ``i + 1``) and ``faces[i].r0`` the other end (shared with face
        ``i - 1``). Each roll turns the object by a positive angle about x (the exterior angle
        of the hull at ``r1``), so the faces run **clockwise** in (y, z) numbers, i.e.
        counter-clockwise as seen from a camera looking along +x with the palm normal up.

        Reference: face 0 is the hull edge whose outward normal is closest in angle to the
        object's -y axis -- the face the prism rests on at the identity orientation. When two
        edges tie (within 1e-9 rad; a vertex points straight down), face 0 is the one reached
        first when rolling toward +z, i.e. the one whose :meth:`resting_orientation` is the
        positive angle.

        Example -- the cube with vertices (-a,-a), (a,-a), (a,a), (-a,a) (CCW in (y, z)) has
        edges E0: (-a,-a)->(a,-a) with outward normal -z, E1: normal +y, E2: normal +z,
        E3: normal -y. At identity it rests on E3; rolling toward +z pivots about (-a, a) and
        lands on E2 (a +90 deg turn about x maps +z onto -y). So the faces are
        E3, E2, E1, E0: face 0 = E3 with r0 = (-a,-a), r1 = (-a,a); face 1 = E2 with
        r0 = (-a,a), r1 = (a,a); face 2 = E1 (normal +y); face 3 = E0 (normal -z).
        """
        hull = self.hull_vertices
        h = len(hull)
        # CCW hull edge k runs hull[k] -> hull[k+1]; in rolling order it is traversed backwards:
        # r0 = hull[k+1], r1 = hull[k].
        starts = hull
        ends = np.roll(hull, -1, axis=0)
        direction = ends - starts
        lengths = np.linalg.norm(direction, axis=1)
        normals = np.stack([direction[:, 1], -direction[:, 0]], axis=1) / lengths[:, None]
        # Rotation putting each normal onto -y, wrapped to [0, 2 pi).
        beta = np.arctan2(normals[:, 1], normals[:, 0])
        alpha = np.mod(np.pi - beta, 2.0 * np.pi)
        distance = np.minimum(alpha, 2.0 * np.pi - alpha)
        best = float(np.min(distance))
        tied = np.flatnonzero(distance <= best + _TIE_TOL)
        # Tie: the smallest turn in rolling order, alpha in [0, 2 pi).
        k0 = int(tied[np.argmin(alpha[tied])])
        faces = []
        for i in range(h):
            k = (k0 - i) % h
            faces.append(
                Face(
                    index=i,
                    r0=_readonly(ends[k].copy()),
                    r1=_readonly(starts[k].copy()),
                    normal=_readonly(normals[k].copy()),
                    length=float(lengths[k]),
                )
            )
        return tuple(faces)

    @property
    def n_faces(self) -> int:
        """Number of resting faces (edges of the convex hull)."""
        return len(self.faces)

    def _face(self, face: int) -> Face:
        if isinstance(face, bool) or not isinstance(face, (int, np.integer)):
            raise ValueError(f"face={face!r} must be an integer index in 0..{self.n_faces - 1}")
        if not 0 <= face < self.n_faces:
            raise ValueError(f"face={face!r} is out of range; allowed 0..{self.n_faces - 1}")
        return self.faces[int(face)]

    def resting_orientation(self, face: int) -> float:
        """Angle alpha (rad, in (-pi, pi]) about object x that puts ``face`` on a horizontal palm.

        Positive alpha turns +y toward +z (right-handed about +x). The rotation
        ``R(alpha) = [[cos a, -sin a], [sin a, cos a]]`` acting on (y, z) maps the face's outward
        normal ``n = (cos b, sin b)`` onto -y: ``alpha = pi - b`` (wrapped). Going from face i to
        face i + 1 adds the hull's exterior angle at ``faces[i].r1`` (a positive turn).
        """
        n = self._face(face).normal
        alpha = math.pi - math.atan2(float(n[1]), float(n[0]))
        alpha = math.remainder(alpha, 2.0 * math.pi)
        return math.pi if alpha <= -math.pi else alpha

    def resting_quaternion(self, face: int) -> FloatArray:
        """Quaternion (w, x, y, z) of the rotation by :meth:`resting_orientation` about +x."""
        half = 0.5 * self.resting_orientation(face)
        return np.array([math.cos(half), math.sin(half), 0.0, 0.0])

    def resting_height(self, face: int) -> float:
        """Height of the centre of mass above the palm when resting on ``face``.

        The distance from the face's line to the centre of mass: ``-(x - r0) . n`` with n the
        outward unit normal (positive because the centre of mass is inside the hull).
        """
        f = self._face(face)
        return float(-(self.com_yz - f.r0) @ f.normal)

    def resting_origin(self, face: int, spot: tuple[float, float] = (0.0, 0.0)) -> FloatArray:
        """Hand-frame position (3,) of the object-frame origin when resting on ``face``.

        The object is turned by :meth:`resting_orientation` about x, its face lies on the palm
        plane (hand y = 0) and its centre of mass is above the palm point ``spot`` = hand
        (x, z). With ``R`` that rotation and ``p`` the origin: ``(R r0)_y + p_y = 0`` and
        ``(R com)_{x,z} + p_{x,z} = spot``.
        """
        f = self._face(face)
        a = self.resting_orientation(face)
        c, s = math.cos(a), math.sin(a)
        rot = np.array([[c, -s], [s, c]])
        com = rot @ self.com_yz
        return np.array(
            [
                float(spot[0]) - float(self.com[0]),
                -float((rot @ f.r0)[0]),
                float(spot[1]) - float(com[1]),
            ]
        )

    def cycle_geometry(self, face: int) -> CycleGeometry:
        """The triangle (r0, r1, x) of the contact cycle whose landing edge is ``face``.

        See :class:`CycleGeometry`. For the cube of edge 2a: ``d0 = d1 = a sqrt 2`` and
        ``phi0 = phi1 = pi/4``.
        """
        f = self._face(face)
        x = self.com_yz
        v0 = x - f.r0
        v1 = x - f.r1
        e = f.r1 - f.r0
        phi0 = math.atan2(abs(float(_cross2(e, v0))), float(e @ v0))
        phi1 = math.atan2(abs(float(_cross2(-e, v1))), float(-e @ v1))
        return CycleGeometry(
            d0=float(np.linalg.norm(v0)),
            d1=float(np.linalg.norm(v1)),
            phi0=phi0,
            phi1=phi1,
        )

    def is_stable(self, face: int) -> bool:
        """True when the centre of mass projects strictly inside ``face`` (phi0, phi1 < pi/2).

        Otherwise the prism cannot rest on that face on a horizontal palm: it tips over ``r0``
        or ``r1``.
        """
        f = self._face(face)
        e = f.r1 - f.r0
        t = float((self.com_yz - f.r0) @ e) / float(e @ e)
        tol = _REL_TOL
        return tol < t < 1.0 - tol

    # ------------------------------------------------------------------ pieces and meshes
    def convex_pieces(self) -> list[FloatArray]:
        """Convex CCW polygons (k, 2) covering the cross-section exactly, without overlap.

        A convex cross-section gives ``[hull_vertices]``. A non-convex one is triangulated with
        :func:`shapely.constrained_delaunay_triangles` (no new vertices) and the triangles are
        merged greedily while the union stays convex (Hertel-Mehlhorn), then straight-angle
        vertices are dropped.
        """
        if self.is_convex:
            return [self.hull_vertices.copy()]
        return [p.copy() for p in self._pieces]

    @cached_property
    def _pieces(self) -> tuple[FloatArray, ...]:
        pts = self.vertices_array
        lookup = {(y, z): k for k, (y, z) in enumerate(self.vertices)}
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(self.polygon))
        triangles: list[list[int]] = []
        for tri in tris:
            coords = np.asarray(tri.exterior.coords)[:3]
            loop = []
            for y, z in coords:
                key = (float(y), float(z))
                if key in lookup:
                    loop.append(lookup[key])
                else:  # pragma: no cover - GEOS returns the input coordinates
                    loop.append(int(np.argmin(np.linalg.norm(pts - [y, z], axis=1))))
            if _signed_area(pts[loop]) < 0.0:
                loop.reverse()
            triangles.append(loop)
        tol = _REL_TOL * self._scale**2
        pieces = _hertel_mehlhorn(pts, triangles, tol)
        return tuple(_readonly(np.ascontiguousarray(_drop_collinear(pts[p], tol))) for p in pieces)

    def vertices3d(self) -> FloatArray:
        """The 2n prism corners (object frame): the n vertices at ``x = -L/2``, then at ``+L/2``."""
        return self._extrude(self.vertices_array, 0.0)

    def mesh_of_piece(self, piece: ArrayLike, end_tilt: float = 0.0) -> FloatArray:
        """Vertices (2k, 3) of one extruded cross-section piece (k, 2): first x = -L/2, then +x end.

        ``end_tilt`` (rad) tilts the +x end face about the y axis (paper Fig. 8a, "slightly
        non-parallel joining edges"): at that end ``x = L/2 + z tan(end_tilt)``.

        Raises:
            ValueError: ``piece`` is not (k, 2) finite with k >= 3; ``|end_tilt| >= 0.5`` rad;
                or the tilt would fold the +x end past the -x end.
        """
        tilt = finite_number(
            "end_tilt", end_tilt, allowed=f"an angle in (-{MAX_END_TILT}, {MAX_END_TILT}) rad"
        )
        if abs(tilt) >= MAX_END_TILT:
            raise ValueError(
                f"end_tilt={tilt!r} is too large; allowed |end_tilt| < {MAX_END_TILT} rad"
            )
        pts = np.asarray(piece, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise ValueError(
                f"piece has shape {pts.shape}; give (y, z) pairs shaped (k, 2), k >= 3"
            )
        if not np.all(np.isfinite(pts)):
            raise ValueError("piece contains NaN or inf; give finite (y, z) coordinates")
        mesh = self._extrude(pts, tilt)
        k = len(pts)
        if np.any(mesh[k:, 0] <= mesh[:k, 0]):
            raise ValueError(
                f"end_tilt={tilt!r} folds the +x end face past the -x end for this piece; "
                "use a smaller tilt"
            )
        return mesh

    def _extrude(self, pts: FloatArray, tilt: float) -> FloatArray:
        half = self.length / 2.0
        k = len(pts)
        low = np.column_stack([np.full(k, -half), pts])
        high = np.column_stack([half + pts[:, 1] * math.tan(tilt), pts])
        return np.vstack([low, high])
