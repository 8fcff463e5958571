"""Whether a palm roll from one face to another can be done on this hand, and if not, why.

:func:`roll_plan` decides it before an episode, from the prism's geometry alone (no
simulation): the sequence of contact cycles (paper Section IV) from ``initial_face`` to
``target_face`` in one rolling direction, the distance the contact travels, the tilt each
cycle needs to tip over from rest, and -- when the roll cannot be done -- the reason
(:class:`UnreachableReason`) and a message with the numbers.

The model (hand frame: z toward the fingertips; faces in rolling order,
:attr:`~palm_roll_env.prism.PrismSpec.faces`):

* **Direction.** :attr:`RollDirection.FORWARD` rolls toward the fingertips (hand +z, positive
  tilt): from face ``i`` over the vertex ``faces[i].r1`` onto face ``i + 1``.
  :attr:`RollDirection.BACKWARD` rolls toward the wrist (negative tilt): over ``faces[i].r0``
  onto face ``i - 1`` (indices mod n).
* **Cycles.** One :class:`RollCycle` per hull edge the object lands on, the target's included.
  A hull edge the prism cannot rest on (its centre of mass projects outside it,
  :meth:`~palm_roll_env.prism.PrismSpec.is_stable`) is passed over (``passes_over``), never a
  stop; the initial and the target face must be faces it rests on.
* **Tilt.** Resting on the pivot face, the object tips over the pivot vertex once the palm's
  tilt exceeds ``pi/2 - phi1`` (forward; ``phi1`` of
  :meth:`~palm_roll_env.prism.PrismSpec.cycle_geometry` of the pivot face) or ``pi/2 - phi0``
  (backward) -- Section IV's naive rule and eq. 8 with no kinetic energy. Every cycle must be
  passable so, from rest: the plan does not count on energy carried from the cycle before
  (with the small impact dissipation of this simulator, epsilon about 1/16 for a cube, little
  is carried). That tilt must stay below the friction bound ``atan(mu)`` (Section VII:
  ``tan(theta) <= mu``, beyond it the object slides before it tips) and below ``max_tilt``
  (:data:`~palm_roll_env.constants.PLAN_MAX_TILT`, 60 degrees). A tip-over tilt equal to a
  bound (within :data:`TILT_TOLERANCE`) is allowed: the palm stopping at the bound kicks the
  object over (the palm grid's two-face cube rolls at mu = 1.0, tip-over 45 deg = atan(1)).
* **Length.** Rolling without slipping, the face that lands next starts where the last
  pivot is: the contact advances by the landing face's length each cycle (40 mm per face for
  a 40 mm cube). Every face the object lands on must lie on the support, the hand-z interval
  ``[SUPPORT_START, SUPPORT_END]`` of the palm (from its wrist edge) and the straight fingers
  (to the end of their flat top; :mod:`palm_roll_env.constants`).
* **Start spot.** ``spot`` is the hand (x, z) of the centre of mass at the start. Its default
  (:func:`default_start_spot`) depends on the direction: the object's wrist-side edge
  :data:`~palm_roll_env.constants.START_EDGE_GAP` inside the palm's wrist edge for a forward
  roll (PalmRoll-v0's start, unchanged), its fingertip-side edge as far inside the end of the
  straight fingers for a backward one.

What the plan does not model: the controller's overshoot (an object rolled too fast rolls on
past the target), the sliding of soft contacts below the friction bound, and the fingers
bending under a heavy object; these are the controller's and the simulator's part.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np

from palm_roll_env.constants import (
    PLAN_MAX_TILT,
    START_EDGE_GAP,
    SUPPORT_END,
    SUPPORT_START,
)
from palm_roll_env.poses import fingertip_side_reach, wrist_side_reach
from palm_roll_env.prism import PrismSpec
from palm_roll_env.validation import finite_number

__all__ = [
    "TILT_TOLERANCE",
    "RollCycle",
    "RollDirection",
    "RollPlan",
    "UnreachableReason",
    "UnreachableRollError",
    "check_reachable",
    "default_start_spot",
    "roll_plan",
]

_MM = 1e3
#: A tip-over tilt counts as beyond a bound only when it exceeds it by more than this (rad).
TILT_TOLERANCE: float = 1e-9


class RollDirection(enum.Enum):
    """Which way the object rolls along the hand's z axis."""

    #: Toward the fingertips (hand +z), positive tilt: face i lands on face i + 1.
    FORWARD = 1
    #: Toward the wrist (hand -z), negative tilt: face i lands on face i - 1.
    BACKWARD = -1

    @property
    def sign(self) -> int:
        """+1 forward, -1 backward: the sign of the tilt and of the face-index step."""
        return int(self.value)


class UnreachableReason(enum.Enum):
    """Why :func:`roll_plan` rules a roll out (the value is the name used in reports)."""

    #: The initial face is a hull edge the prism cannot rest on (its centre of mass projects
    #: outside it): it cannot start there.
    INITIAL_FACE_UNSTABLE = "initial_face_unstable"
    #: The target face is a hull edge the prism cannot rest on: it cannot stop there.
    TARGET_FACE_UNSTABLE = "target_face_unstable"
    #: Some face the object lands on would lie beyond the support (palm and straight fingers),
    #: in the chosen direction (or, with the direction left to the plan, in both).
    TOO_LONG = "too_long"
    #: Some cycle tips over only at a tilt beyond ``atan(mu)``: the object slides first.
    BEYOND_FRICTION = "beyond_friction"
    #: Some cycle tips over only at a tilt beyond ``max_tilt``, the hand's tilt range.
    BEYOND_TILT_RANGE = "beyond_tilt_range"
    #: The object resting on the initial face at ``spot`` is not on the support at all.
    START_OFF_SUPPORT = "start_off_support"


@dataclass(frozen=True)
class RollCycle:
    """One contact cycle of a roll: from resting on ``pivot_face`` to landing on ``landing_face``.

    Attributes:
        pivot_face: The face the object rests on (or, passed over, touches) before the cycle.
        landing_face: The face it lands on at the cycle's end.
        passes_over: True when ``landing_face`` is a hull edge the prism cannot rest on; the
            object rolls on over it.
        tip_over_tilt: Tilt magnitude (rad, >= 0) beyond which the object resting on
            ``pivot_face`` tips over the pivot vertex toward ``landing_face``: ``pi/2 - phi1``
            forward, ``pi/2 - phi0`` backward. 0 when the centre of mass already projects past
            the pivot (a passed-over pivot face the object rolls off by itself).
        distance: How far (m) the contact travels along hand z in the cycle: the length of
            ``landing_face``.
    """

    pivot_face: int
    landing_face: int
    passes_over: bool
    tip_over_tilt: float
    distance: float


@dataclass(frozen=True)
class RollPlan:
    """The plan of one palm roll; see the module docstring for the model.

    Attributes:
        prism: The object.
        initial_face: The face it starts on.
        target_face: The face it must come to rest on.
        direction: The direction rolled (chosen by :func:`roll_plan` unless given).
        spot: Hand (x, z) of the centre of mass at the start (m).
        cycles: The contact cycles in order; empty when ``initial_face == target_face``.
        reachable: Whether the roll can be done on this hand.
        reason: Why not (None when reachable).
        message: What and why, with numbers, for people.
        distance: Total distance (m) the contact travels, the sum of the cycles'.
        contact_extent: Hand-z interval (m) covered by every face the object rests or lands
            on, from the start to the target face: what must lie on the support.
        support: The hand-z interval (m) of the support (palm and straight fingers).
        friction_bound: ``atan(mu)`` (rad), the largest tilt before the object slides.
        max_tilt: The tilt range limit used (rad).
    """

    prism: PrismSpec
    initial_face: int
    target_face: int
    direction: RollDirection
    spot: tuple[float, float]
    cycles: tuple[RollCycle, ...]
    reachable: bool
    reason: UnreachableReason | None
    message: str
    distance: float
    contact_extent: tuple[float, float]
    support: tuple[float, float]
    friction_bound: float
    max_tilt: float

    @property
    def n_cycles(self) -> int:
        """Number of contact cycles (hull edges landed on)."""
        return len(self.cycles)

    @property
    def stops(self) -> tuple[int, ...]:
        """The faces landed on that the object can rest on, in order (the target last)."""
        return tuple(c.landing_face for c in self.cycles if not c.passes_over)

    @property
    def largest_tip_over_tilt(self) -> float:
        """The largest tilt magnitude (rad) any cycle needs to tip over from rest (0: none)."""
        return max((c.tip_over_tilt for c in self.cycles), default=0.0)

    def swept_z(self, samples_per_cycle: int = 32) -> tuple[float, float]:
        """Hand-z interval (m) the whole cross-section sweeps over the roll, in the air included.

        The corners swing beyond the faces on the palm while the object pivots: each pivot's
        rotation is sampled at ``samples_per_cycle`` angles (and at its ends). Wider than
        :attr:`contact_extent`, which is what must lie on the support.
        """
        if samples_per_cycle < 1:
            raise ValueError(f"samples_per_cycle={samples_per_cycle!r}; give an integer >= 1")
        prism = self.prism
        lo, hi = math.inf, -math.inf
        z_rest = _footprints(prism, self.initial_face, self.spot[1], self.direction, self.cycles)
        faces = [self.initial_face, *(c.landing_face for c in self.cycles)]
        for k, face in enumerate(faces):
            lo, hi = _widen(lo, hi, _hull_z(prism, face, z_rest[k][0], 0.0, None))
            if k + 1 < len(faces):
                # Pivot about the leading vertex of this face toward the next.
                nxt = faces[k + 1]
                turn = prism.resting_orientation(nxt) - prism.resting_orientation(face)
                turn = math.remainder(turn, 2.0 * math.pi)
                pivot = z_rest[k][1] if self.direction is RollDirection.FORWARD else z_rest[k][0]
                for angle in np.linspace(0.0, turn, samples_per_cycle + 1):
                    zs = _hull_z(prism, face, z_rest[k][0], float(angle), pivot)
                    lo, hi = _widen(lo, hi, zs)
        return lo, hi


class UnreachableRollError(ValueError):
    """A roll the plan rules out; ``plan`` holds the :class:`RollPlan` (and its reason)."""

    def __init__(self, plan: RollPlan) -> None:
        super().__init__(plan.message)
        self.plan = plan

    @property
    def reason(self) -> UnreachableReason | None:
        """The plan's reason."""
        return self.plan.reason


def _widen(lo: float, hi: float, zs: np.ndarray) -> tuple[float, float]:
    return min(lo, float(zs.min())), max(hi, float(zs.max()))


def _face_offsets(prism: PrismSpec, face: int) -> tuple[float, float]:
    """(hand-z offset of the centre of mass from r0, face length), resting on ``face``."""
    f = prism.faces[face]
    edge = f.r1 - f.r0
    return float((prism.com_yz - f.r0) @ edge) / f.length, f.length


def _hull_z(
    prism: PrismSpec, face: int, z_r0: float, turn: float, pivot: float | None
) -> np.ndarray:
    """Hand z of the hull corners, resting on ``face`` with r0 at ``z_r0``, then turned by
    ``turn`` (rad, about x) about the contact point at hand z ``pivot`` on the palm."""
    f = prism.faces[face]
    a = prism.resting_orientation(face)
    c, s = math.cos(a), math.sin(a)
    rot = np.array([[c, -s], [s, c]])
    pts = (prism.hull_vertices - f.r0) @ rot.T  # hand (y, z) relative to r0 on the palm
    pts[:, 1] += z_r0
    if pivot is None or turn == 0.0:
        return pts[:, 1]
    ct, st = math.cos(turn), math.sin(turn)
    rel_y, rel_z = pts[:, 0], pts[:, 1] - pivot
    return pivot + st * rel_y + ct * rel_z


def _footprints(
    prism: PrismSpec,
    initial_face: int,
    spot_z: float,
    direction: RollDirection,
    cycles: tuple[RollCycle, ...],
) -> list[tuple[float, float]]:
    """Hand-z interval (r0 end, r1 end) of each face the object rests or lands on, in order."""
    offset, length = _face_offsets(prism, initial_face)
    lo = spot_z - offset
    out = [(lo, lo + length)]
    for cycle in cycles:
        length = prism.faces[cycle.landing_face].length
        # Forward the next face starts at the last one's r1 end; backward it ends at its r0.
        lo = out[-1][1] if direction is RollDirection.FORWARD else out[-1][0] - length
        out.append((lo, lo + length))
    return out


def default_start_spot(
    prism: PrismSpec, face: int, direction: RollDirection = RollDirection.FORWARD
) -> tuple[float, float]:
    """The start spot (hand x, z of the centre of mass) a roll in ``direction`` begins at.

    x = 0. Forward: z puts the object's wrist-side corner :data:`START_EDGE_GAP` inside the
    palm's wrist edge (PalmRoll-v0's default). Backward: z puts its fingertip-side corner as
    far inside the end of the straight fingers' support, leaving the whole hand behind it.
    """
    if direction is RollDirection.FORWARD:
        return 0.0, SUPPORT_START + START_EDGE_GAP + wrist_side_reach(prism, face)
    return 0.0, SUPPORT_END - START_EDGE_GAP - fingertip_side_reach(prism, face)


def _cycles(
    prism: PrismSpec, initial_face: int, target_face: int, direction: RollDirection
) -> tuple[RollCycle, ...]:
    n = prism.n_faces
    step = direction.sign
    cycles = []
    face = initial_face
    while face != target_face:
        landing = (face + step) % n
        geometry = prism.cycle_geometry(face)
        phi = geometry.phi1 if direction is RollDirection.FORWARD else geometry.phi0
        cycles.append(
            RollCycle(
                pivot_face=face,
                landing_face=landing,
                passes_over=not prism.is_stable(landing),
                tip_over_tilt=max(0.0, 0.5 * math.pi - phi),
                distance=prism.faces[landing].length,
            )
        )
        face = landing
    return tuple(cycles)


def _checked_spot(spot: object) -> tuple[float, float]:
    try:
        x, z = (float(v) for v in spot)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ValueError(f"spot={spot!r} is not allowed; give hand (x, z) in m, or None") from None
    if not (math.isfinite(x) and math.isfinite(z)):
        raise ValueError(f"spot={spot!r} is not finite; give hand (x, z) in m, or None")
    return x, z


def _one_direction(
    prism: PrismSpec,
    initial_face: int,
    target_face: int,
    spot: tuple[float, float] | None,
    direction: RollDirection,
    mu: float,
    max_tilt: float,
) -> RollPlan:
    where = default_start_spot(prism, initial_face, direction) if spot is None else spot
    cycles = _cycles(prism, initial_face, target_face, direction)
    prints = _footprints(prism, initial_face, where[1], direction, cycles)
    extent = (min(p[0] for p in prints), max(p[1] for p in prints))
    support = (SUPPORT_START, SUPPORT_END)
    bound = math.atan(mu)
    distance = float(sum(c.distance for c in cycles))
    name = prism.name or "prism"
    what = (
        f"{name} face {initial_face} -> {target_face} {direction.name.lower()} from hand "
        f"z = {where[1] * _MM:.1f} mm: {len(cycles)} cycle(s), the contact travels "
        f"{distance * _MM:.1f} mm"
    )
    reason: UnreachableReason | None = None
    why = ""
    start = prints[0]
    tips = [c for c in cycles if c.tip_over_tilt > bound + TILT_TOLERANCE]
    steep = [c for c in cycles if c.tip_over_tilt > max_tilt + TILT_TOLERANCE]
    if start[0] < support[0] or start[1] > support[1]:
        reason = UnreachableReason.START_OFF_SUPPORT
        why = (
            f"resting on face {initial_face} the object covers hand z "
            f"{start[0] * _MM:.1f}..{start[1] * _MM:.1f} mm, not within the support "
            f"{support[0] * _MM:.1f}..{support[1] * _MM:.1f} mm (palm and straight fingers)"
        )
    elif tips:
        c = tips[0]
        reason = UnreachableReason.BEYOND_FRICTION
        why = (
            f"tipping from face {c.pivot_face} onto {c.landing_face} needs a tilt above "
            f"{math.degrees(c.tip_over_tilt):.1f} deg, beyond the friction bound "
            f"atan(mu = {mu:g}) = {math.degrees(bound):.1f} deg: the object slides first"
        )
    elif steep:
        c = steep[0]
        reason = UnreachableReason.BEYOND_TILT_RANGE
        why = (
            f"tipping from face {c.pivot_face} onto {c.landing_face} needs a tilt above "
            f"{math.degrees(c.tip_over_tilt):.1f} deg, beyond the tilt range "
            f"{math.degrees(max_tilt):.1f} deg"
        )
    elif extent[0] < support[0] or extent[1] > support[1]:
        reason = UnreachableReason.TOO_LONG
        why = (
            f"the faces it lands on cover hand z {extent[0] * _MM:.1f}..{extent[1] * _MM:.1f} "
            f"mm, beyond the support {support[0] * _MM:.1f}..{support[1] * _MM:.1f} mm "
            "(palm and straight fingers)"
        )
    if reason is None:
        passed = [c.landing_face for c in cycles if c.passes_over]
        message = (
            f"reachable: {what}"
            + (f", passing over face(s) {passed}" if passed else "")
            + f"; largest tip-over tilt "
            f"{math.degrees(max((c.tip_over_tilt for c in cycles), default=0.0)):.1f} deg"
            f" (friction bound {math.degrees(bound):.1f} deg)"
        )
    else:
        message = f"unreachable ({reason.value}): {what}; {why}"
    return RollPlan(
        prism=prism,
        initial_face=initial_face,
        target_face=target_face,
        direction=direction,
        spot=(float(where[0]), float(where[1])),
        cycles=cycles,
        reachable=reason is None,
        reason=reason,
        message=message,
        distance=distance,
        contact_extent=extent,
        support=support,
        friction_bound=bound,
        max_tilt=max_tilt,
    )


def roll_plan(
    prism: PrismSpec,
    initial_face: int,
    target_face: int,
    spot: tuple[float, float] | None = None,
    *,
    direction: RollDirection | None = None,
    friction: float | None = None,
    max_tilt: float = PLAN_MAX_TILT,
) -> RollPlan:
    """The plan of rolling ``prism`` on the palm from ``initial_face`` to ``target_face``.

    Args:
        prism: The object.
        initial_face: The face it starts resting on (rolling order).
        target_face: The face it must come to rest on.
        spot: Hand (x, z) of its centre of mass at the start (m); None: the default start
            spot of the direction rolled (:func:`default_start_spot`).
        direction: The direction to roll; None lets the plan choose: forward when that is
            reachable, else backward when that is; when neither is, the forward plan (its
            message says why backward fails too).
        friction: The object-hand friction coefficient mu; None: the prism's.
        max_tilt: The largest tilt magnitude (rad) the hand may use, in (0, pi/2].

    Returns:
        The plan; ``plan.reachable`` says whether it can be done and ``plan.reason`` why not.
        It never raises for valid arguments (use :func:`check_reachable` to raise).

    Raises:
        ValueError: a face index out of range, a bad spot, friction or max_tilt, or a
            direction that is not a :class:`RollDirection`.
    """
    for label, face in (("initial_face", initial_face), ("target_face", target_face)):
        if isinstance(face, bool) or not isinstance(face, (int, np.integer)):
            raise ValueError(
                f"{label}={face!r} is not allowed; give a face index in 0..{prism.n_faces - 1}"
            )
        if not 0 <= face < prism.n_faces:
            raise ValueError(
                f"{label}={face!r} is out of range; {prism.name or 'the prism'} has faces "
                f"0..{prism.n_faces - 1}"
            )
    initial_face, target_face = int(initial_face), int(target_face)
    where = None if spot is None else _checked_spot(spot)
    mu = finite_number(
        "friction",
        prism.friction if friction is None else friction,
        0.0,
        strict=True,
        allowed="a finite mu > 0 or None",
    )
    tilt = finite_number("max_tilt", max_tilt, 0.0, strict=True, allowed="rad in (0, pi/2]")
    if tilt > 0.5 * math.pi:
        raise ValueError(f"max_tilt={max_tilt!r} is not allowed; give rad in (0, pi/2]")
    if direction is not None and not isinstance(direction, RollDirection):
        raise ValueError(
            f"direction={direction!r} is not allowed; give a RollDirection "
            f"({', '.join(d.name for d in RollDirection)}) or None"
        )

    chosen = RollDirection.FORWARD if direction is None else direction
    face_problem = _unstable_face(prism, initial_face, target_face)
    if face_problem is not None:
        reason, face = face_problem
        plan = _one_direction(prism, initial_face, target_face, where, chosen, mu, tilt)
        role = "start" if reason is UnreachableReason.INITIAL_FACE_UNSTABLE else "stop"
        t = prism.faces[face]
        return _replace(
            plan,
            reachable=False,
            reason=reason,
            message=(
                f"unreachable ({reason.value}): {prism.name or 'the prism'} cannot {role} on "
                f"face {face}: its centre of mass projects outside that face (length "
                f"{t.length * _MM:.1f} mm), so it tips over on a flat palm; faces it rests on: "
                f"{[f.index for f in prism.faces if prism.is_stable(f.index)]}"
            ),
        )
    forward = _one_direction(prism, initial_face, target_face, where, chosen, mu, tilt)
    if direction is not None or forward.reachable or initial_face == target_face:
        return forward
    backward = _one_direction(
        prism, initial_face, target_face, where, RollDirection.BACKWARD, mu, tilt
    )
    if backward.reachable:
        return backward
    return _replace(forward, message=f"{forward.message}; backward: {backward.message}")


def _unstable_face(
    prism: PrismSpec, initial_face: int, target_face: int
) -> tuple[UnreachableReason, int] | None:
    if not prism.is_stable(initial_face):
        return UnreachableReason.INITIAL_FACE_UNSTABLE, initial_face
    if not prism.is_stable(target_face):
        return UnreachableReason.TARGET_FACE_UNSTABLE, target_face
    return None


def _replace(plan: RollPlan, **changes: object) -> RollPlan:
    return dataclasses.replace(plan, **changes)  # type: ignore[arg-type]


def check_reachable(plan: RollPlan) -> RollPlan:
    """``plan`` itself when it is reachable.

    Raises:
        UnreachableRollError: the plan is not reachable (its message says why).
    """
    if not plan.reachable:
        raise UnreachableRollError(plan)
    return plan
