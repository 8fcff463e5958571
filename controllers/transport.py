"""Transport of the held object to the drop location in the hand frame (paper Section V).

"To move the object towards the dropping location, we control the amount of force that
fingers apply to the object [...] When the object reaches the dropping location, the fingers
release the object at once. The dropping location is predefined in the coordinate frame of
the hand."

* :func:`plan_transport` lays a straight path of the held object's centre of mass, in the
  hand frame, from where the grasp holds it to the drop location (the drop spot's hand
  (x, z) at the holding height), and solves the fingers' inverse kinematics at waypoints
  along it: the grasp's fingertip targets shifted with the object. The path ends where the
  fingers' workspace ends (a waypoint the IK misses by more than the config's
  ``transport_ik_tolerance``, :class:`controllers.expert_config.ExpertConfig`): the
  Shadow thumb, holding the object's wrist-side face, cannot follow it far toward the wrist.
* :class:`TransportPath` gives the desired centre of mass ``u_bar`` of eq. 9 and the finger
  joint references at a path length ``s``; the expert moves ``s`` along at its config's
  ``transport_speed`` and adds eqs. 9-12's holding torques about ``u_bar`` on top of the
  references.
* :func:`landing_point` predicts where the released object lands (falling straight down
  in the world onto the palm plane), and :func:`reached_drop` is the release test: the
  predicted landing within a tolerance of the drop spot.
* :func:`release_slide` is what works where the fingers cannot carry the object: the hand
  slides along its palm plane while it releases the object, which falls straight down and
  lands further back in the hand frame.

Hand frame throughout (shared/DESIGN.md): x across the palm, y the palm normal, z toward the
fingertips; SI units.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controllers.expert_config import DEFAULT_EXPERT_CONFIG
from controllers.hand_kinematics import FINGER_JOINTS, HandKinematics

__all__ = ["TransportPath", "landing_point", "plan_transport", "reached_drop", "release_slide"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TransportPath:
    """A planned transport: the object's path in the hand frame and the fingers' references.

    Attributes:
        start: Hand-frame centre of mass where the grasp holds the object (m).
        goal: Hand-frame drop location: the drop spot's (x, z) at the holding height (m).
        lengths: ``(k,)`` path length (m) from ``start`` of each waypoint, increasing from 0.
        joints: Finger joint references (rad) at each waypoint.
        errors: The IK's largest fingertip error (m) at each waypoint.
    """

    start: FloatArray
    goal: FloatArray
    lengths: FloatArray
    joints: tuple[dict[str, float], ...]
    errors: FloatArray

    @property
    def direction(self) -> FloatArray:
        """Unit vector (hand frame) from ``start`` to ``goal`` (zero if they coincide)."""
        d = self.goal - self.start
        n = float(np.linalg.norm(d))
        return d / n if n > 0.0 else np.zeros(3)

    @property
    def length(self) -> float:
        """Length (m) of the path the fingers can carry the object along."""
        return float(self.lengths[-1])

    @property
    def end(self) -> FloatArray:
        """Hand-frame centre of mass at the end of the reachable path."""
        return self.com_at(self.length)

    @property
    def complete(self) -> bool:
        """Whether the fingers reach the drop location itself."""
        return self.length >= float(np.linalg.norm(self.goal - self.start)) - 1e-9

    def com_at(self, s: float) -> FloatArray:
        """The desired centre of mass ``u_bar`` of eq. 9 (hand frame) at path length ``s``,
        clipped to the reachable path."""
        return self.start + min(max(s, 0.0), self.length) * self.direction

    def joints_at(self, s: float) -> dict[str, float]:
        """Finger joint references at path length ``s`` (linear between waypoints)."""
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.lengths, s, side="right")) - 1
        if k >= len(self.lengths) - 1:
            return dict(self.joints[-1])
        w = (s - self.lengths[k]) / (self.lengths[k + 1] - self.lengths[k])
        a, b = self.joints[k], self.joints[k + 1]
        return {j: a[j] + w * (b[j] - a[j]) for j in a}


def plan_transport(
    kin: HandKinematics,
    tips_hand: Mapping[str, FloatArray],
    joints: Mapping[str, float],
    start: FloatArray,
    goal: FloatArray,
    step: float = DEFAULT_EXPERT_CONFIG.transport_step,
    tolerance: float = DEFAULT_EXPERT_CONFIG.transport_ik_tolerance,
) -> TransportPath:
    """The object's straight path from ``start`` to ``goal`` and the fingers following it.

    Args:
        kin: The robot's kinematics, set to the present hand pose (its finger joints are
            changed; the arm and wrist joints are not).
        tips_hand: Hand-frame fingertip targets of the grasp (the held object at ``start``),
            one per grasping finger.
        joints: The fingers' joint references holding the object at ``start``.
        start, goal: Hand-frame centre of mass now and at the drop location (m).
        step: Spacing (m) of the waypoints along the path.
        tolerance: The path ends at the last waypoint whose IK misses no fingertip target
            by more than this (m).

    Raises:
        ValueError: A non-positive ``step`` or ``tolerance``, or no fingertip targets.
    """
    if not step > 0.0:
        raise ValueError(f"step={step!r} is not allowed; give a positive spacing (m)")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance={tolerance!r} is not allowed; give a positive error (m)")
    if not tips_hand:
        raise ValueError("tips_hand is empty; give the grasping fingers' targets")
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    fingers = list(tips_hand)
    names: Sequence[str] = tuple(j for f in fingers for j in FINGER_JOINTS[f])
    palm_pos, palm_rot = kin.palm_pose()
    total = float(np.linalg.norm(goal - start))
    direction = (goal - start) / total if total > 0.0 else np.zeros(3)
    count = int(np.ceil(total / step))
    lengths = [0.0]
    refs = [{j: float(joints[j]) for j in names}]
    errors = [0.0]
    for k in range(1, count + 1):
        s = min(k * step, total)
        shift = s * direction
        targets = {f: palm_pos + palm_rot @ (np.asarray(tips_hand[f]) + shift) for f in fingers}
        solved, error = kin.solve_ik(targets, names, refs[-1], iterations=200)
        if error > tolerance:
            break
        lengths.append(s)
        refs.append({j: float(solved[j]) for j in names})
        errors.append(error)
    if len(lengths) == 1:  # not one step reachable: a path of one point (a zero length)
        lengths.append(0.0 + 1e-12)
        refs.append(dict(refs[0]))
        errors.append(0.0)
    kin.set_named(refs[0])
    return TransportPath(
        start=start,
        goal=goal,
        lengths=np.array(lengths),
        joints=tuple(refs),
        errors=np.array(errors),
    )


def landing_point(com_hand: FloatArray, gap: float, down_hand: FloatArray) -> FloatArray:
    """Hand-frame (x, z) where a released object's centre of mass lands on the palm plane.

    The object falls straight down (world), along ``down_hand`` (gravity's direction in the
    hand frame, its y component negative on a palm facing up); its lowest point, ``gap``
    above the palm plane, reaches the plane after a fall of ``gap / -down_hand[1]``.

    Raises:
        ValueError: ``down_hand`` does not point into the palm (the palm does not face up).
    """
    down = np.asarray(down_hand, dtype=float)
    if not down[1] < 0.0:
        raise ValueError(f"down_hand={down.tolist()!r} does not point into the palm (y >= 0)")
    down = down / np.linalg.norm(down)
    fall = max(gap, 0.0) / -float(down[1])
    landed = np.asarray(com_hand, dtype=float) + fall * down
    return np.array([landed[0], landed[2]])


def reached_drop(landing: FloatArray, spot: Sequence[float], tolerance: float) -> bool:
    """Whether a predicted landing (hand x, z) is within ``tolerance`` (m) of the drop spot."""
    return float(np.hypot(landing[0] - spot[0], landing[1] - spot[1])) <= tolerance


def release_slide(
    landing: FloatArray,
    spot: Sequence[float],
    gain: float = DEFAULT_EXPERT_CONFIG.release_slide_gain,
    limit: float = DEFAULT_EXPERT_CONFIG.release_slide_max,
    toward_wrist: bool = False,
) -> FloatArray:
    """Hand-frame displacement (m) of the hand during the release that moves the landing of an
    object the fingers could not carry to the drop spot the rest of the way.

    The released object falls straight down; a hand moving by ``d`` along its palm plane
    meanwhile has it land ``d`` further back in the hand frame, less what the opening fingers
    drag along (``gain`` is the measured landing shift per slide length). The slide is
    ``(landing - spot) / gain`` in hand x, and in hand z toward the fingertips only (a
    landing short of the spot toward the wrist is left: a forward roll has the room) unless
    ``toward_wrist`` (a backward roll follows: the hand slides toward the wrist and the
    object lands nearer the fingertips), scaled down to a length of at most ``limit``.

    Raises:
        ValueError: A ``gain`` not in (0, 1] or a negative ``limit``.
    """
    if not 0.0 < gain <= 1.0:
        raise ValueError(f"gain={gain!r} is not allowed; give a landing shift per slide in (0, 1]")
    if not limit >= 0.0:
        raise ValueError(f"limit={limit!r} is not allowed; give a slide length >= 0 (m)")
    across = (float(landing[0]) - float(spot[0])) / gain
    along = (float(landing[1]) - float(spot[1])) / gain
    if not toward_wrist:
        along = max(along, 0.0)
    slide = np.array([across, 0.0, along])
    length = float(np.linalg.norm(slide))
    return slide if length <= limit else slide * (limit / length)
