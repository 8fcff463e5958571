"""Desired object wrench and its distribution over the finger contacts (Section V, eqs. 9-11).

Pure functions of numbers; nothing here knows MuJoCo or the environment.

Conventions
-----------
* World frame, SI units (m, N, N m, rad).
* ``f_i`` is the force that finger ``i`` applies *to the object* at the contact point ``p_i``;
  ``n_i`` is the contact normal pointing *into* the object, so a pushing finger has
  ``f_i . n_i > 0``.
* ``x`` is the object's centre of mass; torques are taken about ``x``.

Desired wrench (eqs. 9, 10)
---------------------------
``F = kp (u_desired - u)`` (:func:`desired_force`) and ``tau = ko alpha (v x v_desired)``
(:func:`desired_torque`), see there for the antiparallel case. :func:`desired_wrench` returns
both.

Force distribution (eq. 11) and its convex form
-----------------------------------------------
The paper solves::

    min_f  w1 sum_i -(f_i / |f_i|) . n_i  +  w2 sum_i |f_i|^2                        (11a)
    s.t.   sum_i f_i = F,   sum_i (p_i - x) x f_i = tau                              (11b)

The first term is non-convex (and undefined at ``f_i = 0``). :func:`solve_contact_forces`
solves the convex quadratic program that keeps its intent. With
``|f/|f| - n|^2 = 2 - 2 (f/|f|) . n`` the first term equals
``w1 sum_i (|f_i/|f_i| - n_i|^2 / 2 - 1)``: the distance of the force *direction* from the
normal. We freeze the magnitude ``|f_i|`` at a force scale ``rho`` (by default the mean force
per contact the wrench asks for, :func:`default_force_scale`) and measure the distance of
``f_i / rho`` from ``n_i`` instead::

    min_f  w1 sum_i |f_i/rho - n_i|^2 / 2  +  w2 sum_i |f_i|^2                         (C)
         = sum_i [ (w2 + w1/(2 rho^2)) |f_i|^2 - (w1/rho) n_i . f_i ]  + const
    s.t.   (11b) exactly, and  f_i in the friction pyramid P_i(mu).

(C) coincides with (11a) whenever ``|f_i| = rho``. Writing ``f_i = a_i n_i + t_i`` (normal part
``a_i``, tangential part ``t_i``) it penalises tangential parts (``|t_i|^2``, angle from the
normal), rewards the normal part up to ``rho`` (the squeeze the angle term of (11a) asks for)
and keeps magnitudes small -- forces close to the normals, small, with the total wrench met
exactly. Each force is the one nearest (in the least-squares sense) to the target
``rho w1 / (2 w2 rho^2 + w1) n_i`` that, together with the others, produces the wrench and
respects the cones. The objective is strictly convex, so the solution is unique.

Friction: the Coulomb cone ``|t_i| <= mu a_i`` is replaced by the pyramid with ``m`` facets
(default 8) *inscribed* in it: in the tangent basis ``(t1_i, t2_i)`` of contact ``i``::

    (cos(phi_k) t1_i + sin(phi_k) t2_i - mu cos(pi/m) n_i) . f_i <= 0,  phi_k = 2 pi k / m,

plus ``a_i = n_i . f_i >= 0``. The pyramid's vertices lie on the cone, so every force in it
satisfies the true cone (it gives up at most a factor ``cos(pi/m)`` of ``mu``, 7.6 % for
``m = 8``).

The QP is solved by Clarabel through qpsolvers, in scaled variables ``f / rho`` with the torque
rows of (11b) divided by the grasp's length scale ``L`` (mean ``|p_i - x|``) so that both
halves are in newtons. The relative residual of (11b) in these units,
``|W (A f - b)| / |W b|`` with ``W = diag(I, I/L)``, is checked after the solve (and after
lifting round-off violations of the cone, ~1e-12 relative, back into it, so that the returned
forces satisfy ``|t_i| <= mu a_i`` and ``a_i >= 0`` to rounding); an
infeasible problem (the contacts cannot produce the wrench inside their cones), a solver
failure or a residual above ``tol`` raises :class:`ForceDistributionError`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers
from numpy.typing import ArrayLike, NDArray

from palm_roll_env.validation import finite_array, finite_number

__all__ = [
    "ContactForces",
    "ForceDistributionError",
    "default_force_scale",
    "desired_force",
    "desired_torque",
    "desired_wrench",
    "friction_pyramid",
    "grasp_matrix",
    "skew",
    "solve_contact_forces",
    "tangent_basis",
]

FloatArray = NDArray[np.float64]

#: Relative residual of (11b) that :func:`solve_contact_forces` accepts by default.
DEFAULT_TOLERANCE = 1e-6

#: Clarabel settings: tighter than its defaults (1e-8) so that (11b) holds far below 1e-6.
_CLARABEL_SETTINGS: dict[str, Any] = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_ktratio": 1e-8,
    "max_iter": 100,
}

#: Below this ``|v x v_desired|`` (with ``v . v_desired < 0``) the directions are antiparallel.
_ANTIPARALLEL_SIN = 1e-12


class ForceDistributionError(ValueError):
    """The contact forces of eq. 11 could not be found: infeasible, solver failure or residual."""


@dataclass(frozen=True)
class ContactForces:
    """The solution of the force distribution (eq. 11).

    Attributes:
        forces: ``(n, 3)`` force applied to the object at each contact (world frame, N).
        normal_parts: ``(n,)`` normal components ``a_i = f_i . n_i >= 0`` (N).
        residual: relative residual of the wrench equality (11b), ``|W(Af - b)| / |W b|``
            with the torque rows divided by the grasp length ``L`` (0 for a zero wrench).
        solver_status: the solver's status (``"Solved"``, ``"AlmostSolved"``), or
            ``"zero_wrench"`` when no solve was needed.
        force_scale: the force scale ``rho`` of the convex objective (N).
    """

    forces: FloatArray
    normal_parts: FloatArray
    residual: float
    solver_status: str
    force_scale: float


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------


#: Largest force (N) or torque (N*m) component accepted: beyond it the problem is no grasp of a
#: hand-held object, and its squares overflow.
MAX_WRENCH = 1e6
#: Largest distance (m) of a contact from the centre of mass.
MAX_LEVER = 10.0
#: Smallest friction coefficient accepted: below it the cones are lines, the forces needed
#: to hold anything sideways grow as 1 / mu and overflow (mu = 1e-300 did).
MIN_FRICTION = 1e-6


def _unit(vector: FloatArray, name: str) -> FloatArray:
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise ValueError(f"{name} must be a non-zero vector, got {vector}")
    return vector / norm


# --------------------------------------------------------------------------------------------
# Eqs. 9 and 10
# --------------------------------------------------------------------------------------------


def desired_force(u: ArrayLike, u_desired: ArrayLike, kp: float) -> FloatArray:
    """Eq. 9: the desired total force on the object, ``F = kp (u_desired - u)``.

    Args:
        u: current object position ``u`` (3,), m.
        u_desired: desired object position ``u_bar`` (3,), m.
        kp: position gain ``k_p >= 0``, N/m.

    Returns:
        ``F`` (3,), N.
    """
    u_arr = finite_array("u", u, (3,))
    ud_arr = finite_array("u_desired", u_desired, (3,))
    gain = finite_number("kp", kp, 0.0)
    return gain * (ud_arr - u_arr)


def desired_torque(v: ArrayLike, v_desired: ArrayLike, ko: float) -> FloatArray:
    """Eq. 10: the desired total torque, ``tau = ko alpha (v x v_desired)``.

    ``v`` and ``v_desired`` (current and desired directions of a vector fixed in the object) are
    normalised first, and ``alpha = atan2(|v x v_desired|, v . v_desired)`` in ``[0, pi]`` is the
    angle between them, so ``|tau| = ko alpha sin(alpha)``, as the paper writes it.

    Parallel directions give ``tau = 0``. For antiparallel directions (``alpha = pi``) the
    cross product, and with it eq. 10, vanishes: an unstable equilibrium that would never turn
    the object. Defined behaviour here: when ``|v x v_desired| < 1e-12`` and
    ``v . v_desired < 0``, ``tau = ko pi e`` with ``e`` the unit axis perpendicular to ``v``
    given by :func:`tangent_basis` (its first vector; deterministic, depends only on ``v``).
    Any axis perpendicular to ``v`` turns ``v`` onto ``v_desired`` by ``pi``; the magnitude
    ``ko pi`` is that of the axis-angle law ``ko alpha`` at ``alpha = pi``. This is a
    discontinuity (the torque is ``~ko pi (pi - alpha)`` just short of antiparallel).

    Args:
        v: current direction ``v`` (3,), non-zero.
        v_desired: desired direction ``v_bar`` (3,), non-zero.
        ko: orientation gain ``k_o >= 0``, N m/rad.

    Returns:
        ``tau`` (3,), N m.
    """
    v_unit = _unit(finite_array("v", v, (3,)), "v")
    vd_unit = _unit(finite_array("v_desired", v_desired, (3,)), "v_desired")
    gain = finite_number("ko", ko, 0.0)
    cross = np.cross(v_unit, vd_unit)
    sin_alpha = float(np.linalg.norm(cross))
    cos_alpha = float(np.dot(v_unit, vd_unit))
    if sin_alpha < _ANTIPARALLEL_SIN and cos_alpha < 0.0:
        axis = tangent_basis(v_unit[None, :])[0][0]
        return gain * math.pi * axis
    alpha = math.atan2(sin_alpha, cos_alpha)
    return gain * alpha * cross


def desired_wrench(
    u: ArrayLike,
    u_desired: ArrayLike,
    v: ArrayLike,
    v_desired: ArrayLike,
    kp: float,
    ko: float,
) -> tuple[FloatArray, FloatArray]:
    """The desired force and torque of eqs. 9 and 10: ``(F, tau)``.

    See :func:`desired_force` (eq. 9) and :func:`desired_torque` (eq. 10, antiparallel case).
    The paper's feedback has no feed-forward term; add gravity compensation ``-m g`` to ``F``
    before distributing it if the fingers must carry the object.
    """
    return desired_force(u, u_desired, kp), desired_torque(v, v_desired, ko)


# --------------------------------------------------------------------------------------------
# Eq. 11
# --------------------------------------------------------------------------------------------


def skew(vector: ArrayLike) -> FloatArray:
    """``[r]_x``, the 3x3 matrix with ``[r]_x y = r x y``."""
    r = np.asarray(vector, dtype=float)
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def grasp_matrix(points: ArrayLike, com: ArrayLike) -> FloatArray:
    """The ``(6, 3n)`` matrix of eq. 11b: ``[I ... I; [p_1 - x]_x ... [p_n - x]_x]``.

    Times the stacked forces ``(f_1, ..., f_n)`` it gives the total force and the total torque
    about the centre of mass ``x``.
    """
    p = finite_array("points", points, (None, 3))
    x = finite_array("com", com, (3,))
    blocks = [np.vstack([np.eye(3), skew(pi - x)]) for pi in p]
    return np.hstack(blocks)


def tangent_basis(normals: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Orthonormal tangent vectors ``(t1, t2)``, each ``(n, 3)``, with ``(t1, t2, n)``
    right-handed.

    ``t1`` is ``n`` crossed with the coordinate axis least aligned with ``n``, normalised;
    ``t2 = n x t1``. The normals must be unit vectors.
    """
    n = np.asarray(normals, dtype=float)
    axes = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    t1 = np.cross(n, axes)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return t1, t2


def friction_pyramid(normal: FloatArray, mu: float, facets: int = 8) -> FloatArray:
    """Rows ``G`` (``(facets + 1, 3)``) with ``G f <= 0`` the pyramid inscribed in the cone
    ``|t| <= mu a`` about the unit normal ``normal``.

    Rows ``k < facets``: ``cos(phi_k) t1 + sin(phi_k) t2 - mu cos(pi/facets) n`` with
    ``phi_k = 2 pi k / facets``; the last row is ``-n`` (``a = n . f >= 0``). The pyramid's
    edges lie on the cone ``|t| = mu a``, so the pyramid is inside the cone.
    """
    t1, t2 = tangent_basis(normal[None, :])
    phi = 2.0 * math.pi * np.arange(facets) / facets
    rows = (
        np.cos(phi)[:, None] * t1[0]
        + np.sin(phi)[:, None] * t2[0]
        - mu * math.cos(math.pi / facets) * normal
    )
    return np.vstack([rows, -normal])


def _length_scale(points: FloatArray, com: FloatArray) -> float:
    lever = float(np.mean(np.linalg.norm(points - com, axis=1)))
    return lever if lever > 1e-9 else 1.0


def default_force_scale(wrench: ArrayLike, n_contacts: int, length_scale: float) -> float:
    """Default ``rho`` of the convex objective: the mean force per contact the wrench asks for,
    ``|(F, tau / L)| / n`` (N), with ``L`` the grasp's length scale (mean ``|p_i - x|``)."""
    w = np.asarray(wrench, dtype=float).reshape(6)
    return float(np.hypot(np.linalg.norm(w[:3]), np.linalg.norm(w[3:]) / length_scale)) / (
        n_contacts
    )


def solve_contact_forces(
    points: ArrayLike,
    normals: ArrayLike,
    com: ArrayLike,
    wrench: ArrayLike,
    mu: float,
    *,
    w1: float = 50.0,
    w2: float = 1.0,
    force_scale: float | None = None,
    friction_facets: int = 8,
    tol: float = DEFAULT_TOLERANCE,
) -> ContactForces:
    """Contact forces producing the wrench exactly: eq. 11 in the convex form (C).

    Solves (see the module docstring for the derivation)::

        min_f  sum_i [ (w2 + w1 / (2 rho^2)) |f_i|^2 - (w1 / rho) n_i . f_i ]
        s.t.   [I ... I; [p_1 - x]_x ... [p_n - x]_x] f = (F, tau)               (11b)
               f_i in the m-facet friction pyramid inscribed in |t_i| <= mu a_i, a_i >= 0

    i.e. ``w1 sum |f_i / rho - n_i|^2 / 2 + w2 sum |f_i|^2``: eq. 11a with ``|f_i|`` frozen
    at ``rho``.

    Args:
        points: ``(n, 3)`` contact points ``p_i`` (world, m).
        normals: ``(n, 3)`` contact normals ``n_i`` pointing into the object; normalised here
            (a zero normal is rejected).
        com: object centre of mass ``x`` (3,).
        wrench: ``(F, tau)`` as a pair of 3-vectors or one 6-vector (N, N m about ``x``).
        mu: friction coefficient, at least MIN_FRICTION.
        w1: weight of the normal-alignment term (paper: 50).
        w2: weight of the magnitude term (paper: 1).
        force_scale: ``rho`` (N); default :func:`default_force_scale`.
        friction_facets: facets ``m >= 3`` of the inscribed pyramid.
        tol: largest accepted relative residual of (11b).

    Returns:
        :class:`ContactForces`. A zero wrench with the default force scale returns zero forces
        without solving (the limit ``rho -> 0`` of (C)).

    Raises:
        ValueError: malformed inputs (the message names the argument).
        ForceDistributionError: the contacts cannot produce the wrench inside their friction
            pyramids (infeasible), the solver failed, or the residual of (11b) exceeds ``tol``.
    """
    p = finite_array("points", points, (None, 3))
    nrm = finite_array("normals", normals, (None, 3))
    n = p.shape[0]
    if nrm.shape[0] != n:
        raise ValueError(f"normals must have shape ({n}, 3) like points, got {nrm.shape}")
    norms = np.linalg.norm(nrm, axis=1)
    if np.any(norms < 1e-12):
        raise ValueError("normals must be non-zero vectors")
    nrm = nrm / norms[:, None]
    x = finite_array("com", com, (3,))
    w = np.asarray(wrench, dtype=float)
    if w.size != 6:
        raise ValueError(f"wrench must be (F, tau) or a 6-vector, got shape {w.shape}")
    w = w.reshape(6)
    if not np.all(np.isfinite(w)):
        raise ValueError("wrench must be finite")
    if np.max(np.abs(w)) > MAX_WRENCH:
        raise ValueError(
            f"wrench has a component of {np.max(np.abs(w)):.3g}; a hand exerts at most "
            f"{MAX_WRENCH:g} N or N*m"
        )
    lever = float(np.max(np.abs(p - x)))  # max-norm first: no overflow in the squares
    if lever > MAX_LEVER:
        raise ValueError(
            f"points lie up to {lever:.3g} m (per axis) from com; give contacts within "
            f"{MAX_LEVER:g} m of it"
        )
    friction = finite_number("mu", mu, 0.0, strict=True)
    if friction < MIN_FRICTION:
        raise ValueError(
            f"mu={friction!r} is not allowed; give a friction coefficient >= {MIN_FRICTION:g}"
        )
    weight1 = finite_number("w1", w1, 0.0)
    weight2 = finite_number("w2", w2, 0.0)
    if weight1 == 0.0 and weight2 == 0.0:
        raise ValueError("w1 and w2 must not both be 0")
    if not isinstance(friction_facets, (int, np.integer)) or friction_facets < 3:
        raise ValueError(f"friction_facets must be an integer >= 3, got {friction_facets!r}")
    tolerance = finite_number("tol", tol, 0.0, strict=True)

    length = _length_scale(p, x)
    if force_scale is None:
        rho = default_force_scale(w, n, length)
        if rho == 0.0:
            zeros = np.zeros((n, 3))
            return _result(zeros, nrm, 0.0, "zero_wrench", 0.0)
    else:
        rho = finite_number("force_scale", force_scale, 0.0, strict=True)

    # Scaled problem: y = f / rho; torque rows of (11b) divided by L (all rows in newtons).
    row_scale = np.concatenate([np.ones(3), np.full(3, 1.0 / length)])
    A = grasp_matrix(p, x) * row_scale[:, None]
    b = w * row_scale / rho
    quad = 2.0 * (weight2 * rho**2 + 0.5 * weight1)  # Hessian of rho^2 (w2 + w1/(2rho^2))|y|^2
    P = quad * np.eye(3 * n)
    q = -weight1 * nrm.reshape(-1)
    rows = friction_facets + 1
    G = np.zeros((rows * n, 3 * n))
    for i in range(n):
        G[rows * i : rows * (i + 1), 3 * i : 3 * i + 3] = friction_pyramid(
            nrm[i], friction, friction_facets
        )
    h = np.zeros(rows * n)

    problem = qpsolvers.Problem(P, q, G, h, A, b)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(problem, solver="clarabel", **_CLARABEL_SETTINGS)
    except Exception as exc:  # qpsolvers.ProblemError, Rust panics surfacing as exceptions
        raise ForceDistributionError(f"the QP solver failed: {exc}") from exc
    status = str(solution.extras.get("status", "unknown")).rsplit(".", 1)[-1]
    if status not in ("Solved", "AlmostSolved") or solution.x is None:
        reason = "infeasible: the contacts cannot produce the wrench inside their friction cones"
        if "Infeasible" not in status:
            reason = (
                "the QP solver did not converge (often a wrench at or beyond the limit of what "
                "the contacts can produce)"
            )
        raise ForceDistributionError(f"{reason} (solver status {status})")
    y = np.asarray(solution.x, dtype=float)
    if not np.all(np.isfinite(y)):
        raise ForceDistributionError(f"the QP solver returned non-finite forces (status {status})")

    cone = float(np.max(G @ y))
    if cone > tolerance * max(float(np.max(np.abs(y))), 1.0):
        raise ForceDistributionError(
            f"the friction pyramids are violated by {cone * rho:.3e} N (solver status {status})"
        )
    y = _lift_into_cones(y.reshape(n, 3), nrm, friction).reshape(-1)
    b_norm = float(np.linalg.norm(b))
    if b_norm > 0.0:
        residual = float(np.linalg.norm(A @ y - b)) / b_norm
    else:  # explicit force scale and a zero wrench: judge against the squeeze
        residual = float(np.linalg.norm(A @ y)) / max(float(np.linalg.norm(y)), 1.0)
    if residual > tolerance:
        raise ForceDistributionError(
            f"the wrench equality (11b) is not met: relative residual {residual:.3e} > "
            f"{tolerance:.1e} (solver status {status})"
        )
    return _result(y.reshape(n, 3) * rho, nrm, residual, status, rho)


def _lift_into_cones(forces: FloatArray, normals: FloatArray, mu: float) -> FloatArray:
    """Raise each normal part to ``max(a_i, |t_i| / mu)``.

    The interior-point solution can leave the pyramid by round-off (~1e-12 relative); this
    puts every force in the closed Coulomb cone with ``a_i >= 0`` exactly, changing it by no
    more than that round-off (the residual of (11b) is checked afterwards).
    """
    a = np.einsum("ij,ij->i", forces, normals)
    tangential = forces - a[:, None] * normals
    lifted = np.maximum(a, np.linalg.norm(tangential, axis=1) / mu)
    return tangential + lifted[:, None] * normals


def _result(
    forces: FloatArray, normals: FloatArray, residual: float, status: str, rho: float
) -> ContactForces:
    forces = np.array(forces, dtype=float)
    normal_parts = np.einsum("ij,ij->i", forces, normals)
    forces.setflags(write=False)
    normal_parts.setflags(write=False)
    return ContactForces(
        forces=forces,
        normal_parts=normal_parts,
        residual=residual,
        solver_status=status,
        force_scale=rho,
    )
