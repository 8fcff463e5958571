"""Grasp planning and force-controlled holding by the fingers (paper Section V).

* :func:`grasp_pairs` lists the prism's pairs of opposing faces -- edges of the convex hull of
  its cross-section (a non-convex prism is held on its hull faces) whose outward normals are
  within :data:`OPPOSING_TOLERANCE` of antiparallel -- with their widths, and
  :func:`choose_grasp_faces` the pair the grasp uses for an object orientation: across the
  hand and its width within the thumb-finger span :data:`GRASP_SPAN`, the two faces facing
  each other over most of their length (:data:`MIN_OVERLAP`). When no pair qualifies
  it raises :class:`NoGraspError` (a ``ValueError``) naming the widths, why each pair fails,
  and the span. A hull face over a concavity (the star's) is held all the same: the
  fingertip presses into the notch against the two sides.
* :func:`plan_grasp` places contact points on the chosen faces (the thumb on one, the middle
  and ring fingers on the other) so that the joining edges stay along the hand x-axis, and
  turns them into a hand pose by damped least-squares inverse kinematics over the arm-mount
  slides and the finger joints.
* :func:`holding_torques` is the transport controller: the desired wrench of eqs. 9-10
  (:func:`controllers.force_distribution.desired_wrench`), the contact forces of eq. 11
  (:func:`controllers.force_distribution.solve_contact_forces`, qpsolvers + Clarabel) and the
  joint torques of eq. 12 (:func:`controllers.contact_jacobian.joint_torques`).
* :func:`servo_targets_for_torques` realises joint torques through the position servos:
  ``ctrl = q_ref + tau / kp``.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from controllers.contact_jacobian import joint_torques
from controllers.expert_config import DEFAULT_EXPERT_CONFIG
from controllers.force_distribution import (
    ForceDistributionError,
    desired_wrench,
    solve_contact_forces,
)
from controllers.hand_kinematics import FINGER_JOINTS, HandKinematics
from palm_roll_env.constants import GRAVITY
from palm_roll_env.poses import object_pose_on_palm
from palm_roll_env.prism import PrismSpec

__all__ = [
    "GRASP_SPAN",
    "MIN_OVERLAP",
    "OPPOSING_TOLERANCE",
    "FacePair",
    "GraspPlan",
    "NoGraspError",
    "PairRejection",
    "TableGrasp",
    "choose_grasp_faces",
    "grasp_pairs",
    "holding_torques",
    "landing_face",
    "plan_grasp",
    "servo_targets_for_torques",
    "table_grasp",
]

FloatArray = NDArray[np.float64]

#: Radius (m) of the distal phalanges' capsules: fingertip sites sit this far off the surface.
TIP_RADIUS = 0.008
#: Fingers of the grasp, opposing the thumb.
GRASP_FINGERS = ("MF", "RF", "TH")
#: The thumb-finger span (m) of the Shadow hand's grasp: the least and largest distance
#: between two opposing faces it holds (where it was measured: ExpertConfig.grasp_span).
GRASP_SPAN = DEFAULT_EXPERT_CONFIG.grasp_span
#: Two hull faces oppose when one's outward normal is within this angle (rad) of the other's
#: inward normal. The catalogue's star is held on faces 36 deg from antiparallel and its
#: trapezoid on legs 32 deg from it; at 45 deg each contact normal is at most 22.5 deg off the
#: pinch line, inside the friction cone of any friction coefficient above 0.42.
OPPOSING_TOLERANCE = math.radians(45.0)
#: The pinch line of a usable pair is within this angle (rad) of the hand's z axis (the
#: thumb-finger direction of the palm-down hand over the table).
ACROSS_TOLERANCE = math.radians(50.0)
#: The grasp keeps a pair only if its two faces face each other over at least this share of
#: the shorter one (:attr:`FacePair.overlap`), while another pair does better: held on two
#: faces that barely face each other, the thumb presses below the fingers and the object
#: turns out of the grasp in the lift (docs/notes/full_expert.md). Every catalogue pair faces
#: fully.
MIN_OVERLAP = 0.5
#: A starting posture of the grasp IK with the fingers bent at the middle joints, so that the
#: solution holds the object close to the palm. It does not hold the cube when lifting (the
#: fingertips meet the faces end-on): kept for experiments, not the default.
CLOSE_POSTURE = {
    "MFJ3": 0.1,
    "MFJ2": 1.2,
    "RFJ3": 0.1,
    "RFJ2": 1.2,
    "THJ5": 0.3,
    "THJ4": 1.2,
    "THJ3": 0.2,
    "THJ2": 0.7,
    "THJ1": 1.1,
}
#: The default starting posture of the grasp IK: the object is held about 5 cm off the palm
#: (the expert lowers it with the fingers before releasing it).
FAR_POSTURE = {
    "MFJ3": 1.0,
    "MFJ2": 0.5,
    "RFJ3": 1.0,
    "RFJ2": 0.5,
    "THJ5": 0.5,
    "THJ4": 1.2,
    "THJ3": 0.2,
    "THJ2": 0.0,
    "THJ1": 0.2,
}


@dataclass(frozen=True)
class GraspPlan:
    """A planned grasp: faces, world contact points and normals, and the hand pose.

    Attributes:
        faces: (finger face, thumb face): the middle and ring fingers hold the first.
        contacts: World points on the faces (inside them) the fingers are placed
            at, one per finger.
        points: World points the fingertips are aimed at: the contacts moved ``depth`` away
            from the palm (:func:`plan_grasp`).
        normals: World inward normals of the faces at the contacts.
        normals_hand: The same in the hand frame.
        joints: The hand pose of the tight grasp (arm-mount slides and finger joints).
        open_joints: The open pre-grasp.
        error: The inverse kinematics' largest fingertip error (m).
    """

    faces: tuple[int, int]
    points: dict[str, FloatArray]
    normals: dict[str, FloatArray]
    normals_hand: dict[str, FloatArray]
    joints: dict[str, float]
    open_joints: dict[str, float]
    error: float
    contacts: dict[str, FloatArray]


class PairRejection(str, Enum):
    """Why a pair of opposing faces does not take the grasp (:class:`FacePair`)."""

    #: The pinch line between the faces is more than ACROSS_TOLERANCE off the hand's z axis
    #: (e.g. the faces on the table and on top).
    NOT_ACROSS = "not across the hand"
    #: The faces are further apart than the thumb-finger span.
    TOO_WIDE = "wider than the span"
    #: The faces are closer than the span's lower end.
    TOO_NARROW = "narrower than the span"


@dataclass(frozen=True)
class FacePair:
    """Two opposing hull faces of a prism and what the grasp makes of them.

    Attributes:
        finger: Face of the middle and ring fingers (facing toward the fingertips).
        thumb: Face of the thumb.
        width: Distance (m) between the two faces' middles along the pinch line.
        opening: Angle (rad) between the finger face's outward normal and the thumb face's
            inward normal (0: parallel faces).
        across: Cosine of the angle between the pinch line and the hand's z axis (1 when no
            orientation is given).
        rejection: Why the grasp cannot use the pair; None when it can.
        overlap: Share (0-1) of the shorter face that faces the other: both faces projected
            onto the line across the pinch line (in the cross-section), the length common to
            both over the shorter projection. 1 for parallel faces one over the other; near 0
            when the pinch line meets one face only at its end.
    """

    finger: int
    thumb: int
    width: float
    opening: float
    across: float
    rejection: PairRejection | None
    overlap: float = 1.0

    def describe(self) -> str:
        """One line: the faces, their width, and why they fail (if they do)."""
        why = "" if self.rejection is None else f" ({self.rejection.value})"
        return f"faces {self.finger}/{self.thumb} {1000.0 * self.width:.1f} mm{why}"


class NoGraspError(ValueError):
    """No pair of opposing faces of the prism fits the hand.

    Attributes:
        pairs: Every pair of opposing faces considered, each with why it fails.
        span: The thumb-finger span (m) the widths were held against.
    """

    def __init__(self, prism: PrismSpec, pairs: list[FacePair], span: tuple[float, float]):
        self.pairs = pairs
        self.span = span
        name = prism.name or "the prism"
        reach = f"{1000.0 * span[0]:.0f}-{1000.0 * span[1]:.0f} mm"
        if not pairs:
            detail = (
                f"no two of its {prism.n_faces} hull faces are within "
                f"{math.degrees(OPPOSING_TOLERANCE):.0f} deg of opposing"
            )
        else:
            detail = "its opposing faces: " + "; ".join(p.describe() for p in pairs)
        super().__init__(
            f"no grasp of {name}: {detail}; the hand's thumb-finger span is {reach} "
            "(controllers.grasp.GRASP_SPAN)"
        )


def grasp_pairs(
    prism: PrismSpec,
    rot: FloatArray | None = None,
    axis: FloatArray | None = None,
    span: tuple[float, float] = GRASP_SPAN,
    tolerance: float = OPPOSING_TOLERANCE,
) -> list[FacePair]:
    """Every pair of opposing hull faces of ``prism`` and the grasp's verdict on it.

    With an object orientation ``rot`` and the hand's z axis ``axis`` (world) the finger face
    is the one of the two facing more along ``axis`` and the pair must lie across the hand;
    without them (the pair in face order) only the width and the span count.
    """
    oriented = rot is not None and axis is not None
    normals = np.array([f.normal for f in prism.faces])
    middles = [0.5 * (f.r0 + f.r1) for f in prism.faces]
    pairs = []
    for i in range(prism.n_faces):
        for j in range(i + 1, prism.n_faces):
            cos_open = float(normals[i] @ -normals[j])
            if cos_open < math.cos(tolerance):
                continue
            pinch = normals[i] - normals[j]
            pinch = pinch / np.linalg.norm(pinch)
            finger, thumb, across = i, j, 1.0
            if oriented:
                across = float((rot @ np.array([0.0, *pinch])) @ axis)
                if across < 0.0:
                    finger, thumb, across = j, i, -across
            width = float((middles[i] - middles[j]) @ pinch)
            rejection = None
            if across < math.cos(ACROSS_TOLERANCE):
                rejection = PairRejection.NOT_ACROSS
            elif width > span[1]:
                rejection = PairRejection.TOO_WIDE
            elif width < span[0]:
                rejection = PairRejection.TOO_NARROW
            opening = math.acos(min(cos_open, 1.0))
            overlap = _facing_share(prism, i, j, pinch)
            pairs.append(FacePair(finger, thumb, width, opening, across, rejection, overlap))
    return pairs


def _facing_share(prism: PrismSpec, a: int, b: int, pinch: FloatArray) -> float:
    """:attr:`FacePair.overlap` of faces ``a`` and ``b`` whose pinch line is ``pinch``."""
    across = np.array([-pinch[1], pinch[0]])
    spans = []
    for face in (prism.faces[a], prism.faces[b]):
        ends = sorted((float(face.r0 @ across), float(face.r1 @ across)))
        spans.append(ends)
    common = min(spans[0][1], spans[1][1]) - max(spans[0][0], spans[1][0])
    shorter = min(hi - lo for lo, hi in spans)
    return max(common, 0.0) / shorter if shorter > 0.0 else 0.0


def choose_grasp_faces(
    prism: PrismSpec,
    rot: FloatArray,
    axis: FloatArray,
    span: tuple[float, float] = GRASP_SPAN,
    tolerance: float = OPPOSING_TOLERANCE,
    avoid: Collection[tuple[int, int]] = (),
) -> tuple[int, int]:
    """The opposing faces the grasp uses on an object of orientation ``rot`` (world).

    The face facing most along the hand's z axis ``axis`` and the one facing most against it
    (world outward normals), when :func:`grasp_pairs` accepts that pair; else, of the pairs it
    accepts, the one with the largest ``(n_finger - n_thumb) . axis`` (the first in face order
    on a tie). When the two faces of that choice face each other over less than
    :data:`MIN_OVERLAP` of the shorter one, the accepted pair that faces most instead, if it
    faces more.

    The pairs in ``avoid`` (either way round: a regrasp's grasps that did not hold) are
    left out while another pair is accepted.

    Returns (finger face, thumb face): the middle and ring fingers go on the first.

    Raises:
        NoGraspError: No pair of opposing faces is across the hand and fits the span (the
            message lists the pairs' widths and the span).
    """
    pairs = grasp_pairs(prism, rot, axis, span, tolerance)
    usable = [p for p in pairs if p.rejection is None]
    if not usable:
        raise NoGraspError(prism, pairs, span)
    avoided = {frozenset(pair) for pair in avoid}
    untried = [p for p in usable if frozenset((p.finger, p.thumb)) not in avoided]
    usable = untried or usable
    normals = np.array([rot @ np.array([0.0, f.normal[0], f.normal[1]]) for f in prism.faces])
    along = normals @ axis
    extreme = (int(np.argmax(along)), int(np.argmin(along)))
    chosen = next((p for p in usable if (p.finger, p.thumb) == extreme), None)
    if chosen is None:
        chosen = max(usable, key=lambda p: float(along[p.finger] - along[p.thumb]))
    if chosen.overlap < MIN_OVERLAP:
        facing = max(usable, key=lambda p: p.overlap)
        if facing.overlap > chosen.overlap:
            chosen = facing
    return chosen.finger, chosen.thumb


#: The frame :func:`table_grasp` places the object on the table in: x along the joining edges,
#: y up, as on a palm-up hand; in it the palm-down hand over the object after the expert's
#: ``YAW`` (GraspRoll-v0) points its fingertips (hand z) along -z and its palm normal down.
_TABLE_UP = np.array([0.0, 1.0, 0.0])
_TABLE_TIPS = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class TableGrasp:
    """The grasp of a prism resting on a face of the table under the palm-down hand.

    Attributes:
        table_face: The face the prism rests on on the table.
        faces: (finger face, thumb face) :func:`choose_grasp_faces` takes there.
        landing_face: The face turned toward the palm (the one on top on the table): the
            face the held object is turned to land on when the hand is palm-up, where the
            roll after the drop starts.
    """

    table_face: int
    faces: tuple[int, int]
    landing_face: int


def table_grasp(
    prism: PrismSpec,
    table_face: int,
    span: tuple[float, float] = GRASP_SPAN,
    tolerance: float = OPPOSING_TOLERANCE,
) -> TableGrasp:
    """The grasp of ``prism`` resting unturned on ``table_face`` under the palm-down hand whose
    x axis runs along its joining edges (GraspRoll-v0 after the expert's ``YAW``): the faces
    :func:`choose_grasp_faces` takes and the face that lands on the palm.

    Raises:
        NoGraspError: No pair of opposing faces is across the hand there and fits ``span``
            (the expert's ``YAW`` would raise the same).
        ValueError: ``table_face`` is not a face of the prism.
    """
    rot = _table_rotation(prism, table_face)
    faces = choose_grasp_faces(prism, rot, _TABLE_TIPS, span, tolerance)
    return TableGrasp(int(table_face), faces, landing_face(prism, table_face))


def landing_face(prism: PrismSpec, table_face: int) -> int:
    """The face of ``prism`` resting on ``table_face`` on the table that is turned toward the
    palm-down hand above it (the one facing most upward): the grasp holds it toward the palm
    and the transport turns it to land on the palm (eq. 10), where the roll after the drop
    starts.

    Raises:
        ValueError: ``table_face`` is not a face of the prism.
    """
    rot = _table_rotation(prism, table_face)
    normals = np.array([rot @ np.array([0.0, f.normal[0], f.normal[1]]) for f in prism.faces])
    return int(np.argmax(normals @ _TABLE_UP))


def _table_rotation(prism: PrismSpec, table_face: int) -> FloatArray:
    """The orientation of ``prism`` resting unturned on ``table_face`` in the table frame."""
    if isinstance(table_face, bool) or not 0 <= table_face < prism.n_faces:
        raise ValueError(
            f"table_face={table_face!r} is not a face of the prism (0-{prism.n_faces - 1})"
        )
    _, rot = object_pose_on_palm(prism, int(table_face), np.zeros(3), np.eye(3))
    return rot


def _face_point(prism: PrismSpec, face: int, pos: FloatArray, rot: FloatArray) -> FloatArray:
    """World position of the middle of a face (at the prism's mid-length)."""
    f = prism.faces[face]
    mid = 0.5 * (f.r0 + f.r1)
    return pos + rot @ np.array([0.0, mid[0], mid[1]])


def _face_depth(
    prism: PrismSpec,
    face: int,
    pos: FloatArray,
    rot: FloatArray,
    away: FloatArray,
    depth: float,
) -> FloatArray:
    """Shift (world) of a contact point from the face's middle, ``depth`` away from the palm.

    ``away`` is the palm normal pointing away from the palm (toward the table when the hand is
    palm-down). On a face that faces up or sideways the shift is ``depth * away`` (a fingertip
    aimed below the face's end slides down the face to the table). On a face that overhangs
    the table (its outward normal has a component along ``away``, like the star's lower
    faces), a fingertip aimed there meets the table beside the face, not the face: the point
    is moved along the face instead, and only so far that the fingertip's capsule (radius
    TIP_RADIUS, centred TIP_RADIUS out along the outward normal) stays clear of the table,
    i.e. of the object's lowest point along ``away``.
    """
    f = prism.faces[face]
    outward = rot @ np.array([0.0, f.normal[0], f.normal[1]])
    overhang = float(outward @ away)
    if overhang <= 1e-6:
        return depth * away
    along = rot @ np.array([0.0, *(f.r1 - f.r0)])
    along = along / np.linalg.norm(along)
    if along @ away < 0.0:
        along = -along
    mid = _face_point(prism, face, pos, rot)
    lowest = float(np.max((prism.vertices3d() @ rot.T + pos) @ away))
    # Height of the aimed point above the table (along -away) must stay >= R (1 + overhang).
    room = lowest - float(mid @ away) - TIP_RADIUS * (1.0 + overhang)
    s = min(depth / float(along @ away), max(room, 0.0) / float(along @ away))
    return s * along


def plan_grasp(
    kin: HandKinematics,
    prism: PrismSpec,
    pos: FloatArray,
    rot: FloatArray,
    arm: FloatArray,
    squeeze: float = 0.004,
    opening: float = 0.02,
    thumb_squeeze: float | None = None,
    posture: dict[str, float] | None = None,
    depth: float = 0.0,
    span: tuple[float, float] = GRASP_SPAN,
    avoid: Collection[tuple[int, int]] = (),
) -> GraspPlan:
    """Contact points on two opposing faces (:func:`choose_grasp_faces`) and the hand pose
    reaching them.

    Args:
        kin: The robot's kinematics (its joints are changed).
        prism: The object model.
        pos, rot: Estimated world pose of the object frame.
        arm: Present arm-mount joints (the yaw and roll are kept; the slides are solved for).
        squeeze: How far (m) inside the faces the fingertips are aimed (grip by servo stiffness).
        thumb_squeeze: The same for the thumb (None: ``squeeze``).
        opening: How far (m) outside the faces the fingertips are for the open pre-grasp.
        posture: Starting posture of the IK (default FAR_POSTURE).
        depth: How far (m) beyond the contacts, away from the palm along its normal, the
            fingertips are aimed.
        span: The thumb-finger span (m), see :data:`GRASP_SPAN`.
        avoid: Pairs of faces not to take while another fits (:func:`choose_grasp_faces`).

    Raises:
        NoGraspError: No pair of opposing faces fits the hand (:func:`choose_grasp_faces`).
    """
    posture = dict(FAR_POSTURE if posture is None else posture)
    kin.set_joints(np.zeros(24), arm)
    _, palm_rot = kin.palm_pose()
    toward_tips = palm_rot[:, 2]
    finger_face, thumb_face = choose_grasp_faces(prism, rot, toward_tips, span, avoid=avoid)
    edge = rot[:, 0]  # the joining edges: kept along the hand x-axis
    points: dict[str, FloatArray] = {}
    contacts: dict[str, FloatArray] = {}
    normals: dict[str, FloatArray] = {}
    spread = min(0.01, 0.25 * prism.length)
    for finger, face, shift in (
        ("MF", finger_face, spread),
        ("RF", finger_face, -spread),
        ("TH", thumb_face, 0.0),
    ):
        f = prism.faces[face]
        outward = rot @ np.array([0.0, f.normal[0], f.normal[1]])
        side = float(np.sign(edge @ palm_rot[:, 0])) or 1.0
        contacts[finger] = _face_point(prism, face, pos, rot) + side * shift * edge
        points[finger] = contacts[finger] + _face_depth(
            prism, face, pos, rot, palm_rot[:, 1], depth
        )
        normals[finger] = -outward

    def targets(offset: float, thumb: float | None = None) -> dict[str, FloatArray]:
        offsets = {f: offset if f != "TH" or thumb is None else thumb for f in points}
        return {f: points[f] - normals[f] * (TIP_RADIUS + offsets[f]) for f in points}

    joints = (
        "mount_x",
        "mount_y",
        "mount_z",
        *(j for f in GRASP_FINGERS for j in FINGER_JOINTS[f]),
    )
    start = {
        "mount_x": float(arm[0]),
        "mount_y": float(arm[1]),
        "mount_z": float(arm[2]),
        **posture,
    }
    solved, error = kin.solve_ik(targets(0.0), joints, start, iterations=400)
    slides = {j: solved[j] for j in ("mount_x", "mount_y", "mount_z")}
    finger_joints = tuple(j for j in joints if not j.startswith("mount"))
    thumb_in = squeeze if thumb_squeeze is None else thumb_squeeze
    tight, _ = kin.solve_ik(targets(-squeeze, -thumb_in), finger_joints, {**solved}, iterations=200)
    kin.set_named(slides)
    wide, _ = kin.solve_ik(targets(opening), finger_joints, {**solved}, iterations=200)
    return GraspPlan(
        faces=(finger_face, thumb_face),
        points=points,
        normals=normals,
        normals_hand={f: palm_rot.T @ n for f, n in normals.items()},
        joints={**slides, **{j: tight[j] for j in finger_joints}},
        open_joints={**slides, **{j: wide[j] for j in finger_joints}},
        error=error,
        contacts=contacts,
    )


def holding_torques(
    kin: HandKinematics,
    plan: GraspPlan,
    com: FloatArray,
    com_desired: FloatArray,
    v: FloatArray,
    v_desired: FloatArray,
    mass: float,
    mu: float,
    grip: float,
    kp: float = 30.0,
    ko: float = 0.5,
) -> dict[str, float]:
    """Joint torques holding the object: eqs. 9-10, then eq. 11, then eq. 12.

    The contact points are the fingertips' present positions pushed onto the object by the
    tip radius; the contact normals are the planned ones carried along with the hand. The
    desired force adds gravity compensation ``m g`` to eq. 9's feedback; ``grip`` (N) is the
    force scale of eq. 11's normal-alignment term (the squeeze).
    """
    force, torque = desired_wrench(com, com_desired, v, v_desired, kp, ko)
    force = force + np.array([0.0, 0.0, mass * GRAVITY])
    fingers = list(plan.points)
    _, palm_rot = kin.palm_pose()
    normals = np.array([palm_rot @ plan.normals_hand[f] for f in fingers])
    points = np.array([kin.tip(f) + normals[i] * TIP_RADIUS for i, f in enumerate(fingers)])
    try:
        result = solve_contact_forces(
            points, normals, com, np.concatenate([force, torque]), mu, force_scale=grip
        )
        forces = result.forces
    except ForceDistributionError:
        forces = grip * normals
    out: dict[str, float] = {}
    for i, f in enumerate(fingers):
        joints = FINGER_JOINTS[f]
        jac = kin.tip_jacobian(f, joints)
        tau = joint_torques(jac[None], forces[i][None])
        out.update({j: float(t) for j, t in zip(joints, tau, strict=True)})
    return out


def servo_targets_for_torques(
    q_ref: dict[str, float], torques: dict[str, float], kp: dict[str, float]
) -> dict[str, float]:
    """Position-servo targets realising joint torques: ``ctrl = q_ref + tau / kp``."""
    return {j: q_ref[j] + torques.get(j, 0.0) / kp[j] for j in q_ref}
