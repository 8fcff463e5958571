"""Finger corrections while the object rolls on the palm (paper Section V, Fig. 5).

* Overshoot: on the last contact cycle, if the energy left after the landing ``E+`` is
  positive, the four fingers bend by a small angle (10 deg) to catch the object
  (:func:`overshoot_bend`).
* Deviation about the hand y-axis: the object's joining edges should stay along hand x. When
  they turn about the palm normal, a finger pushes one of the two extreme points of the object
  along x so as to turn it back (:func:`deviation_about_y`, :func:`correction_finger`), only
  while the whole object lies on the palm (:func:`over_fingers`): a finger bent under an object
  that lies over the knuckles lifts that side of it instead of pushing it.
* The cup (not in the paper): on a roll toward the fingertips whose target lies before the
  fingers' middle joints, the four fingers curl at their middle joints J2 (:func:`cup_fits`),
  so that an object rolling on past the target stops against the curled fingers instead of
  running off the fingertips.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from palm_roll_env.constants import PALM_LENGTH
from palm_roll_env.roll_plan import RollDirection

__all__ = [
    "BEND_ANGLE",
    "CUP_LINE",
    "PUSH_ANGLE",
    "correction_finger",
    "cup_fits",
    "deviation_about_y",
    "over_fingers",
    "overshoot_bend",
]

FloatArray = NDArray[np.float64]

#: The bend of the four fingers against an overshoot (rad): the paper's 10 degrees.
BEND_ANGLE = math.radians(10.0)
#: How far (rad, J3) past its pose the correcting finger is bent to push against a deviation
#: about the hand y-axis ("bend forward until it strikes the object", Section V); the position
#: servo presses with the part of it the object stops. 30 deg shoved the 0.1 kg trapezoid off
#: the side of the palm (GraspRoll, 18/20 and 16/20 with 5 mm noise; 20/20 and 19/20 at 15).
PUSH_ANGLE = math.radians(15.0)
#: Hand-frame x of the four fingers' knuckles (m): FF, MF, RF, LF.
KNUCKLE_X = {"FF": 0.033, "MF": 0.011, "RF": -0.011, "LF": -0.033}
#: Hand-frame z of the knuckle line (m): the palm's fingertip-side edge.
KNUCKLE_Z = 0.5 * PALM_LENGTH
#: Hand-frame z (m) before which the fingers curled at their middle joints J2 leave the
#: support free: the joints lie at 9.45 cm, and the curled middle phalanges rise from about a
#: centimetre before them (the joint axis lies 1.1 cm below the support).
CUP_LINE = 0.085


def cup_fits(direction: RollDirection, contact_extent: tuple[float, float]) -> bool:
    """Whether a leg of the roll leaves room for the cup: toward the fingertips, with the faces
    it rests or lands on up to the target (``contact_extent``, their hand-z interval,
    :attr:`palm_roll_env.roll_plan.RollPlan.contact_extent`) ending before :data:`CUP_LINE`.
    The curled fingers then stand only where the planned roll does not go, and stop what
    rolls on past the target (why: docs/notes/grasp_roll_after_drop.md).
    """
    return direction is RollDirection.FORWARD and float(contact_extent[1]) < CUP_LINE


def overshoot_bend(energy_past_apex: float, last_cycle: bool) -> float:
    """The bend (rad) of the four fingers' J3 on the last cycle: 10 deg on an overshoot.

    The paper's overshoot test "E+ > 0" (Section V): ``energy_past_apex`` is the kinetic
    energy the cycle would still carry over the next apex at the stopping tilt (``E1`` of
    eqs. 1-3); positive, the palm alone cannot stop the object on the target face.
    """
    return BEND_ANGLE if last_cycle and energy_past_apex > 0.0 else 0.0


def deviation_about_y(rot_in_hand: FloatArray) -> float:
    """Angle (rad) of the object's x axis (joining edges) from the hand x-axis about hand y.

    Positive when the object's x has turned from hand +x toward hand -z.
    """
    ex = rot_in_hand[:, 0]
    if ex[0] < 0.0:
        ex = -ex
    return math.atan2(-ex[2], ex[0])


def over_fingers(corners_in_hand: FloatArray) -> bool:
    """Whether some corner of the object (hand frame, ``(k, 3)``) lies beyond the knuckle line,
    over the straight fingers.

    A finger bent at J3 there rises under the object: on the star landed over the knuckles
    (GraspRoll-v0, face 0 to 3, 0.5 kg, seed 0) the pushes of the ring and little fingers
    tipped it sideways off the target face and it tumbled; without them it came to rest
    (docs/notes/full_expert.md).
    """
    return bool(np.max(np.asarray(corners_in_hand)[:, 2]) > KNUCKLE_Z)


def correction_finger(
    deviation: float, corners_in_hand: FloatArray, threshold: float = math.radians(5.0)
) -> tuple[str, float] | None:
    """The finger that turns the object back, and the hand x of the point it pushes.

    A finger pushes toward hand -z (it bends forward from the fingertip end). Pushing a point at
    hand x = px toward -z gives a torque about +y of sign ``-px``... so to undo a positive
    deviation (object x turned toward -z, i.e. a rotation about +y) the push goes at the
    extreme point of largest x when it lies on the fingertip side. The extreme point along x
    on the required side is chosen and the finger whose knuckle is nearest to it pushes.
    Returns None below ``threshold``.
    """
    if abs(deviation) < threshold:
        return None
    xs = corners_in_hand[:, 0]
    zs = corners_in_hand[:, 2]
    # The point must be on the fingertip side of the object (largest z among the extremes).
    point = int(np.argmax(xs)) if deviation > 0.0 else int(np.argmin(xs))
    px = float(xs[point])
    del zs
    finger = min(KNUCKLE_X, key=lambda f: abs(KNUCKLE_X[f] - px))
    return finger, px
