"""Grasp planning and force-controlled holding by the fingers (paper Section V).

* :func:`plan_grasp` picks two opposing non-base faces of the prism (the thumb on one, the
  middle and ring fingers on the other), places contact points on them so that the joining
  edges stay along the hand x-axis, and turns the contact points into a hand pose by damped
  least-squares inverse kinematics over the arm-mount slides and the finger joints.
* :func:`holding_torques` is the transport controller: the desired wrench of eqs. 9-10
  (:func:`controllers.force_distribution.desired_wrench`), the contact forces of eq. 11
  (:func:`controllers.force_distribution.solve_contact_forces`, qpsolvers + Clarabel) and the
  joint torques of eq. 12 (:func:`controllers.contact_jacobian.joint_torques`).
* :func:`servo_targets_for_torques` realises joint torques through the position servos:
  ``ctrl = q_ref + tau / kp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controllers.contact_jacobian import joint_torques
from controllers.force_distribution import (
    ForceDistributionError,
    desired_wrench,
    solve_contact_forces,
)
from controllers.hand_kinematics import FINGER_JOINTS, HandKinematics
from palm_roll_env.constants import GRAVITY
from palm_roll_env.prism import PrismSpec

__all__ = [
    "GraspPlan",
    "choose_grasp_faces",
    "holding_torques",
    "plan_grasp",
    "servo_targets_for_torques",
]

FloatArray = NDArray[np.float64]

#: Radius (m) of the distal phalanges' capsules: fingertip sites sit this far off the surface.
TIP_RADIUS = 0.008
#: Fingers of the grasp, opposing the thumb.
GRASP_FINGERS = ("MF", "RF", "TH")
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
    """A planned grasp: faces, world contact points and normals, and the hand pose."""

    faces: tuple[int, int]
    points: dict[str, FloatArray]
    normals: dict[str, FloatArray]
    normals_hand: dict[str, FloatArray]
    joints: dict[str, float]
    open_joints: dict[str, float]
    error: float


def choose_grasp_faces(prism: PrismSpec, rot: FloatArray, axis: FloatArray) -> tuple[int, int]:
    """Two opposing non-base faces: the one facing most along ``axis`` and the one facing most
    against it (world outward normals from the object orientation ``rot``).

    Returns (finger face, thumb face): the middle and ring fingers go on the first.
    """
    normals = np.array([rot @ np.array([0.0, f.normal[0], f.normal[1]]) for f in prism.faces])
    along = normals @ axis
    return int(np.argmax(along)), int(np.argmin(along))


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
    posture: dict[str, float] | None = None,
    depth: float = 0.0,
) -> GraspPlan:
    """Contact points on two opposing non-base faces and the hand pose reaching them.

    Args:
        kin: The robot's kinematics (its joints are changed).
        prism: The object model.
        pos, rot: Estimated world pose of the object frame.
        arm: Present arm-mount joints (the yaw and roll are kept; the slides are solved for).
        squeeze: How far (m) inside the faces the fingertips are aimed (grip by servo stiffness).
        opening: How far (m) outside the faces the fingertips are for the open pre-grasp.
        posture: Starting posture of the IK (default FAR_POSTURE).
        depth: How far (m) beyond the faces' middles, away from the palm along its normal,
            the contact points are aimed.
    """
    posture = dict(FAR_POSTURE if posture is None else posture)
    kin.set_joints(np.zeros(24), arm)
    _, palm_rot = kin.palm_pose()
    toward_tips = palm_rot[:, 2]
    finger_face, thumb_face = choose_grasp_faces(prism, rot, toward_tips)
    edge = rot[:, 0]  # the joining edges: kept along the hand x-axis
    points: dict[str, FloatArray] = {}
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
        points[finger] = (
            _face_point(prism, face, pos, rot)
            + side * shift * edge
            + _face_depth(prism, face, pos, rot, palm_rot[:, 1], depth)
        )
        normals[finger] = -outward

    def targets(offset: float) -> dict[str, FloatArray]:
        return {f: points[f] - normals[f] * (TIP_RADIUS + offset) for f in points}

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
    tight, _ = kin.solve_ik(targets(-squeeze), finger_joints, {**solved}, iterations=200)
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
