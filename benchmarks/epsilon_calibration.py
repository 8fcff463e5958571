"""Epsilon of eq. 2 measured in the simulator: drop a prism from the apex of a contact cycle.

This is an **offline measurement**, not a controller: it builds its own
:class:`~palm_roll_env.sim.HandSim`, holds the palm at fixed tilts and reads the true state of
the object (the control loop itself never reads simulator state; it only uses the number this
procedure stores in an :class:`~controllers.epsilon.EpsilonCache`).

The experiment (one contact cycle landing on face ``i``, edge ``e = (r0, r1)``)
-------------------------------------------------------------------------------
1. The arm mount's ``mount_tilt`` joint holds the palm at the tilt ``theta`` (positive: hand +z
   downhill), every other joint at home.
2. The prism is put at the **apex** of the cycle: the resting orientation of face ``i - 1``
   turned about hand x about its pivot ``r0`` (``faces[i - 1].r1``) until the centre of mass is
   vertically above ``r0`` in the world (gravity) frame, ``r0`` on the palm plane. It gets a
   small push: angular velocity ``w`` about hand x toward +z with
   ``E0 = 1/2 (Ic + m d0^2) w^2`` (MuJoCo's free joint: linear velocity of the body origin in
   the world frame, ``v = w x (p - r0)``, then angular velocity in the body frame).
3. Simulated at the model's 1 ms step. The kinetic energy is eq. 5 on the true velocities,
   ``E = 1/2 m |v|^2 + 1/2 w^T I w`` (``I`` the world-frame inertia about the centre of mass).

Reading E- and E+ (rigid-pivot energies)
----------------------------------------
MuJoCo's contacts are soft: an edge carrying the prism sinks 0.3-1.8 mm into the palm, which is
comparable to the centre of mass's rise in a lifting phase (about 1 mm for a cube after a 1/16
impact). The centre-of-mass height is therefore a poor energy gauge. The energies are instead
the conserved quantities of the *rigid* pivot model, built from the kinetic energy and the
turn ``psi`` of the object about hand x relative to its resting orientation on face ``i``
(``psi < 0`` before landing, ``psi > 0`` while lifting about ``r1``)::

    dropping:  E-(t) = E(t) + m g d0 [sin(phi0 - theta - psi) - sin(phi0 - theta)],  psi <= 0
    lifting:   E+(t) = E(t) + m g d1 [sin(phi1 + theta + psi) - sin(phi1 + theta)],  psi >= 0

* ``E-`` is ``E-(t)`` on the last step before the landing vertex ``r1`` reaches the palm plane
  (hand y = 0). The raw kinetic energy at that step is kept too (``e_minus_raw``); eq. 1 predicts
  ``E- = E0 + m g d0 (1 - sin(phi0 - theta))``.
* ``E+`` is ``E+(t)`` where the lifting phase ends: at the largest ``psi`` after ``r0`` has
  lifted off the palm (the object stops and falls back) or when ``psi`` reaches the next apex
  ``pi/2 - phi1 - theta`` (it rolls on). This is the energy that decides, through eq. 3,
  whether the object passes the next apex -- what the tilt controller predicts. If ``r0`` never
  lifts off (the impact stops the object on ``e``) ``E+ = 0``.

``epsilon = E+ / E-`` per cycle; per face and overall the least-squares slope of
:func:`~controllers.epsilon.fit_epsilon`, ``sum(E- E+) / sum(E-^2)``.

What MuJoCo gives (palm-up Shadow hand; see tests/test_energy_physics.py): ``E-`` matches eq. 1
within 4 % for the catalogue prisms below 3/4 of the tilt limit, except where the pivot
slips (the trapezoid landing on its long base at 36 deg: 7 mm downhill, +10 %, which adds
``m g s sin(theta)``). ``E+ / E-`` is above the rigid impact model: 0.07-0.17 for the cube
(1/16), rising with the tilt and the mass, because the landing vertex sinks about 1.8 mm and
the soft contact gives part of that back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from controllers.epsilon import EpsilonCache, epsilon_cache_key, fit_epsilon, impact_epsilon
from controllers.palm_tilt import drop_energy_gain
from palm_roll_env.constants import ARM_JOINTS, GRAVITY
from palm_roll_env.poses import rotation_about_x
from palm_roll_env.prism import PrismSpec
from palm_roll_env.sim import HandSim

__all__ = [
    "CALIBRATION_VERSION",
    "DEFAULT_TILT_FRACTIONS",
    "PUSH_ENERGY",
    "CycleMeasurement",
    "EpsilonCalibration",
    "calibrate_epsilon",
    "calibration_cache_key",
    "cycle_tilt_limit",
    "measure_cycle",
]

#: Changes whenever the procedure changes, so that stale cache entries are not used.
CALIBRATION_VERSION: str = "apex-drop/1"
#: Default tilts of :func:`calibrate_epsilon`, as fractions of :func:`cycle_tilt_limit`.
DEFAULT_TILT_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.75)
#: Kinetic energy (J) of the push that starts the object off the apex.
PUSH_ENERGY: float = 1e-4
#: Hand-frame z (m) of the starting pivot on the palm (the landing face then lies toward +z).
PIVOT_Z: float = -0.01
#: Longest dropping phase (s) and longest lifting window after the landing (s).
MAX_DROP_TIME: float = 1.5
LIFT_WINDOW: float = 0.3
#: ``r0`` has lifted off the palm once it is this far (m) above the palm plane.
LIFT_OFF_HEIGHT: float = 2e-4

_TILT = ARM_JOINTS.index("mount_tilt")


@dataclass(frozen=True)
class CycleMeasurement:
    """One simulated contact cycle landing on ``face`` at palm tilt ``tilt`` (rad).

    Energies in joules (see the module docstring): ``e_minus`` and ``e_plus`` are the rigid-pivot
    energies just before the landing and at the end of the lifting phase; ``e_minus_raw`` the
    kinetic energy before the landing; ``e_minus_model = E0 + drop_energy_gain`` (eq. 1);
    ``passed_apex`` whether the object rolled on over the next apex; ``pivot_slip`` the hand-z
    displacement (m) of ``r0`` over the dropping phase (positive downhill).
    """

    face: int
    tilt: float
    mass: float
    e0: float
    e_minus: float
    e_minus_raw: float
    e_minus_model: float
    e_plus: float
    passed_apex: bool
    pivot_slip: float

    @property
    def epsilon(self) -> float:
        """``E+ / E-`` of this cycle (eq. 2)."""
        return self.e_plus / self.e_minus


@dataclass(frozen=True)
class EpsilonCalibration:
    """Result of :func:`calibrate_epsilon`.

    Attributes:
        epsilon: Least-squares epsilon over every measured cycle.
        per_face: Least-squares epsilon per landing face, rolling order.
        impact: :func:`~controllers.epsilon.impact_epsilon` per landing face, for comparison.
        key: Cache key of the overall value; face ``i`` is stored under ``f"{key}/face{i}"``.
        cycles: The measured cycles (empty when the result came from the cache).
        from_cache: Whether nothing was simulated.
    """

    epsilon: float
    per_face: tuple[float, ...]
    impact: tuple[float, ...]
    key: str
    cycles: tuple[CycleMeasurement, ...]
    from_cache: bool


def _rot2(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _face_index(prism: PrismSpec, face: int) -> int:
    if isinstance(face, bool) or not isinstance(face, (int, np.integer)):
        raise ValueError(f"face={face!r} must be an integer index in 0..{prism.n_faces - 1}")
    if not 0 <= face < prism.n_faces:
        raise ValueError(f"face={face!r} is out of range; allowed 0..{prism.n_faces - 1}")
    return int(face)


def cycle_tilt_limit(prism: PrismSpec, face: int) -> float:
    """Largest tilt (rad) at which the cycle landing on ``face`` has both of its apexes.

    ``min(pi/2 - phi1(face), pi/2 - phi1(face - 1))``: below the tip-over tilt of the cycle
    there is a lifting phase, and below the one of the previous cycle the starting apex (centre
    of mass above ``r0``) can be reached without pushing face ``face - 1`` into the palm.
    """
    i = _face_index(prism, face)
    here = prism.cycle_geometry(i).phi1
    before = prism.cycle_geometry((i - 1) % prism.n_faces).phi1
    return 0.5 * math.pi - max(here, before)


def _kinetic_energy(sim: HandSim, prism: PrismSpec) -> float:
    vel = sim.object_velocity()
    _, rot = sim.object_pose()
    inertia = rot @ prism.inertia @ rot.T
    v, w = vel[:3], vel[3:]
    return 0.5 * (prism.mass * float(v @ v) + float(w @ inertia @ w))


def measure_cycle(
    prism: PrismSpec,
    face: int,
    tilt: float,
    *,
    e0: float = PUSH_ENERGY,
    spot: tuple[float, float] = (0.0, PIVOT_Z),
    sim: HandSim | None = None,
) -> CycleMeasurement:
    """Simulate one contact cycle landing on ``face`` with the palm held at ``tilt`` (rad).

    See the module docstring for the set-up and for how ``E-`` and ``E+`` are read. ``spot`` is
    the hand (x, z) of the starting pivot: x of the centre of mass, z of ``r0``. ``sim`` (built
    for ``prism``) is reused when given.

    Raises:
        ValueError: ``tilt`` is not below :func:`cycle_tilt_limit` or not above
            ``phi0 - pi/2``; ``e0`` is not > 0; the landing never happened.
    """
    i = _face_index(prism, face)
    theta = float(tilt)
    geo = prism.cycle_geometry(i)
    limit = cycle_tilt_limit(prism, i)
    if not math.isfinite(theta) or not geo.phi0 - 0.5 * math.pi < theta < limit:
        raise ValueError(
            f"tilt={tilt!r} is outside ({geo.phi0 - 0.5 * math.pi:.4f}, {limit:.4f}) rad, the "
            f"tilts at which the cycle landing on face {i} has a dropping and a lifting phase"
        )
    if not math.isfinite(e0) or e0 <= 0.0:
        raise ValueError(f"e0={e0!r} must be finite and > 0 (J): the push off the apex")
    if sim is None:
        sim = HandSim(prism)
    elif sim.prism != prism:
        raise ValueError("sim was built for another prism; pass sim=None or a matching HandSim")
    m, g = prism.mass, GRAVITY
    prev = prism.faces[(i - 1) % prism.n_faces]
    land = prism.faces[i]

    sim.reset_palm_up()
    targets = np.zeros(len(ARM_JOINTS))
    targets[_TILT] = theta
    sim.pose_arm(targets)
    palm_pos, palm_rot = sim.palm_pose()
    up = palm_rot.T @ np.array([0.0, 0.0, 1.0])
    # Apex: turn the resting orientation of the previous face about its +z pivot r0 until the
    # centre of mass is straight above r0 in the world.
    rest = prism.resting_orientation(prev.index)
    lever = _rot2(rest) @ (prism.com_yz - land.r0)
    angle = rest + math.remainder(
        math.atan2(up[2], up[1]) - math.atan2(lever[1], lever[0]), 2.0 * math.pi
    )
    rot_in_hand = rotation_about_x(angle)
    origin = np.array([0.0, 0.0, spot[1]]) - rot_in_hand @ np.array([0.0, *land.r0])
    origin[0] = spot[0] - prism.com[0]
    corners = (
        rot_in_hand @ np.column_stack([np.zeros(len(prism.hull_vertices)), prism.hull_vertices]).T
    ).T + origin
    if float(corners[:, 1].min()) < -1e-9:
        raise ValueError(f"tilt={tilt!r}: the apex of the cycle landing on face {i} is unreachable")
    pos = palm_pos + palm_rot @ origin
    rot = palm_rot @ rot_in_hand
    sim.set_object_pose(pos, rot)
    d0 = float(np.linalg.norm(prism.com_yz - land.r0))
    rate = math.sqrt(2.0 * e0 / (prism.inertia[0, 0] + m * d0 * d0))
    omega = palm_rot[:, 0] * rate
    pivot = palm_pos + palm_rot @ np.array([0.0, 0.0, spot[1]])
    q = sim.object_qvel
    sim.data.qvel[q : q + 3] = np.cross(omega, pos - pivot)
    sim.data.qvel[q + 3 : q + 6] = rot.T @ omega
    mujoco.mj_forward(sim.model, sim.data)

    rest_land = prism.resting_orientation(i)
    r0_3 = np.array([0.0, *land.r0])
    r1_3 = np.array([0.0, *land.r1])

    def state() -> tuple[float, float, float, float]:
        """(kinetic energy, psi, hand y of r1, hand y of r0) now; the hand z of r0 is kept."""
        opos, orot = sim.object_pose()
        in_hand = palm_rot.T @ orot
        psi = math.remainder(math.atan2(in_hand[2, 1], in_hand[1, 1]) - rest_land, 2.0 * math.pi)
        y1 = float(palm_rot[:, 1] @ (opos + orot @ r1_3 - palm_pos))
        y0 = float(palm_rot[:, 1] @ (opos + orot @ r0_3 - palm_pos))
        return _kinetic_energy(sim, prism), psi, y1, y0

    def r0_z() -> float:
        opos, orot = sim.object_pose()
        return float(palm_rot[:, 2] @ (opos + orot @ r0_3 - palm_pos))

    drop_potential = m * g * geo.d0
    z_start = r0_z()
    dt = float(sim.model.opt.timestep)
    ke, psi, y1, _ = state()
    before: tuple[float, float] | None = None
    for _ in range(int(MAX_DROP_TIME / dt)):
        prev_ke, prev_psi = ke, psi
        z_before = r0_z()
        sim.step()
        ke, psi, y1, _ = state()
        if y1 <= 0.0:
            before = (prev_ke, prev_psi)
            break
    if before is None:
        raise ValueError(
            f"face {i} did not land within {MAX_DROP_TIME} s at tilt={tilt!r}; the object "
            "left the apex the wrong way or fell off"
        )
    e_minus_raw = before[0]
    turn = min(before[1], 0.0)
    e_minus = e_minus_raw + drop_potential * (
        math.sin(geo.phi0 - theta - turn) - math.sin(geo.phi0 - theta)
    )

    apex_turn = 0.5 * math.pi - geo.phi1 - theta
    lift_base = math.sin(geo.phi1 + theta)
    lifted = False
    best: tuple[float, float] | None = None  # (psi, E+(t)) at the largest psi so far
    passed = False
    for _ in range(int(LIFT_WINDOW / dt)):
        sim.step()
        ke, psi, _, y0 = state()
        lifted = lifted or y0 > LIFT_OFF_HEIGHT
        if not lifted:
            continue
        energy = ke + m * g * geo.d1 * (math.sin(geo.phi1 + theta + max(psi, 0.0)) - lift_base)
        if psi >= apex_turn:
            best, passed = (psi, energy), True
            break
        if best is None or psi > best[0]:
            best = (psi, energy)
        elif psi < best[0] - 1e-3:
            break  # falling back onto e
    e_plus = 0.0 if best is None else max(best[1], 0.0)
    return CycleMeasurement(
        face=i,
        tilt=theta,
        mass=m,
        e0=float(e0),
        e_minus=float(e_minus),
        e_minus_raw=float(e_minus_raw),
        e_minus_model=float(e0) + drop_energy_gain(geo.d0, geo.phi0, theta, m, g),
        e_plus=float(e_plus),
        passed_apex=passed,
        pivot_slip=z_before - z_start,
    )


def _tilts_for(prism: PrismSpec, face: int, tilts: Sequence[float] | None) -> list[float]:
    limit = cycle_tilt_limit(prism, face)
    low = prism.cycle_geometry(face).phi0 - 0.5 * math.pi
    if tilts is None:
        return [f * limit for f in DEFAULT_TILT_FRACTIONS]
    return [float(t) for t in tilts if low < float(t) < limit]


def calibration_cache_key(
    prism: PrismSpec, *, tilts: Sequence[float] | None = None, seed: int = 0
) -> str:
    """The :class:`EpsilonCache` key of :func:`calibrate_epsilon` for ``prism``.

    :func:`~controllers.epsilon.epsilon_cache_key` of the prism's defining fields (vertices,
    length, mass, com_offset, friction; not its name), the tilts (None: the default fractions),
    the seed, the push energy and :data:`CALIBRATION_VERSION`.
    """
    spec = {
        "procedure": CALIBRATION_VERSION,
        "vertices": [list(v) for v in prism.vertices],
        "length": prism.length,
        "mass": prism.mass,
        "com_offset": list(prism.com_offset),
        "friction": prism.friction,
        "tilts": None if tilts is None else [float(t) for t in tilts],
        "tilt_fractions": list(DEFAULT_TILT_FRACTIONS) if tilts is None else None,
        "push_energy": PUSH_ENERGY,
        "seed": int(seed),
    }
    return epsilon_cache_key(spec)


def calibrate_epsilon(
    prism: PrismSpec,
    *,
    tilts: Sequence[float] | None = None,
    cache: EpsilonCache | None = None,
    seed: int = 0,
) -> EpsilonCalibration:
    """Measure epsilon (eq. 2) of ``prism`` in the simulator; see the module docstring.

    An offline calibration: it simulates with :class:`~palm_roll_env.sim.HandSim` directly
    (controllers never read the simulator in their control loop). For every landing face it
    runs :func:`measure_cycle` at each tilt (rad) of ``tilts`` below that face's
    :func:`cycle_tilt_limit` -- by default at :data:`DEFAULT_TILT_FRACTIONS` of the limit --
    and fits ``epsilon = sum(E- E+) / sum(E-^2)`` per face and over all cycles.

    ``seed`` moves the starting spot on the palm by up to 2 mm (hand x and z), reproducibly.
    With a ``cache``, the overall value is stored under :func:`calibration_cache_key` and face
    ``i``'s under ``f"{key}/face{i}"``; a later call with the same prism, tilts and seed reads
    them back without simulating.

    Raises:
        ValueError: ``seed`` is not a non-negative integer, or some face has no tilt of
            ``tilts`` below its limit.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} must be a non-negative integer")
    key = calibration_cache_key(prism, tilts=tilts, seed=int(seed))
    impact = tuple(
        impact_epsilon(prism.mass, prism.inertia[0, 0], f.r0, f.r1, prism.com_yz)
        for f in prism.faces
    )
    face_keys = [f"{key}/face{i}" for i in range(prism.n_faces)]
    if cache is not None:
        overall = cache.get(key)
        per_face_cached = [cache.get(k) for k in face_keys]
        if overall is not None and all(v is not None for v in per_face_cached):
            return EpsilonCalibration(
                epsilon=overall,
                per_face=tuple(float(v) for v in per_face_cached if v is not None),
                impact=impact,
                key=key,
                cycles=(),
                from_cache=True,
            )
    plan = {i: _tilts_for(prism, i, tilts) for i in range(prism.n_faces)}
    empty = [i for i, t in plan.items() if not t]
    if empty:
        limits = {i: round(cycle_tilt_limit(prism, i), 4) for i in empty}
        raise ValueError(
            f"tilts={tilts!r} holds no tilt below the limit of faces {empty} (rad: {limits})"
        )
    rng = np.random.default_rng(int(seed))
    sim = HandSim(prism)
    cycles: list[CycleMeasurement] = []
    for i, face_tilts in plan.items():
        for theta in face_tilts:
            dx, dz = rng.uniform(-0.002, 0.002, size=2) if seed else (0.0, 0.0)
            spot = (float(dx), PIVOT_Z + float(dz))
            cycles.append(measure_cycle(prism, i, theta, spot=spot, sim=sim))
    per_face = tuple(
        fit_epsilon(
            [c.e_minus for c in cycles if c.face == i], [c.e_plus for c in cycles if c.face == i]
        )
        for i in range(prism.n_faces)
    )
    overall = fit_epsilon([c.e_minus for c in cycles], [c.e_plus for c in cycles])
    if cache is not None:
        for k, v in zip(face_keys, per_face, strict=True):
            cache.put(k, v)
        cache.put(key, overall)
    return EpsilonCalibration(
        epsilon=overall,
        per_face=per_face,
        impact=impact,
        key=key,
        cycles=tuple(cycles),
        from_cache=False,
    )
