"""Poses of the object relative to the hand: placing it on the palm, reading the hand frame.

The hand frame is the site :data:`~palm_roll_env.constants.PALM_SITE` (x across the palm,
y the palm normal, z toward the fingertips). An object resting on face ``f`` of its prism on the
palm has its x axis along the hand's x and is turned about x by the angle of
:meth:`PrismSpec.resting_orientation`, which brings the face's outward normal onto -y.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from palm_roll_env.prism import PrismSpec

__all__ = [
    "fingertip_side_reach",
    "object_pose_on_palm",
    "pose_to_qpos",
    "rotation_about_x",
    "wrist_side_reach",
]


def rotation_about_x(angle: float) -> NDArray[np.float64]:
    """The 3x3 rotation by ``angle`` (rad) about +x (from +y toward +z)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def object_pose_on_palm(
    prism: PrismSpec,
    face: int,
    palm_pos: NDArray[np.float64],
    palm_rot: NDArray[np.float64],
    spot: tuple[float, float] = (0.0, 0.0),
    clearance: float = 0.0,
    yaw: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World pose of the object resting on ``face`` with its centre of mass above ``spot``.

    Args:
        prism: The object.
        face: Index of the resting face (rolling order, :attr:`PrismSpec.faces`).
        palm_pos: World position of the hand frame's origin (the palm-surface centre).
        palm_rot: World orientation of the hand frame (3x3, columns are its axes).
        spot: Hand-frame (x, z) of the point on the palm below the centre of mass.
        clearance: Gap (m) left between the face and the palm along the palm normal.
        yaw: Turn (rad) of the object about the palm normal through its centre of mass; 0
            keeps its x axis along the hand's x.

    Returns:
        The world position of the object frame's origin and its 3x3 world orientation.
    """
    rot_in_hand = rotation_about_x(prism.resting_orientation(face))
    origin = prism.resting_origin(face, spot) + np.array([0.0, clearance, 0.0])
    if yaw:
        turn = Rotation.from_rotvec([0.0, yaw, 0.0]).as_matrix()
        com = origin + rot_in_hand @ prism.com
        rot_in_hand = turn @ rot_in_hand
        origin = com - rot_in_hand @ prism.com
    return palm_pos + palm_rot @ origin, palm_rot @ rot_in_hand


def wrist_side_reach(prism: PrismSpec, face: int) -> float:
    """How far (m) the object reaches from its centre of mass toward the wrist (hand -z).

    The object rests on ``face`` (unturned, as :func:`object_pose_on_palm` with ``yaw`` 0
    puts it); the answer is the centre of mass's hand z minus the smallest hand z of the
    cross-section's corners, so an object above the spot ``(x, z)`` covers the palm from
    ``z - wrist_side_reach`` toward the fingertips.
    """
    angle = prism.resting_orientation(face)
    c, s = np.cos(angle), np.sin(angle)
    # Hand z of a point (y, z) of the cross-section turned by the resting rotation.
    corners_z = s * prism.hull_vertices[:, 0] + c * prism.hull_vertices[:, 1]
    com_z = s * prism.com_yz[0] + c * prism.com_yz[1]
    return float(com_z - corners_z.min())


def fingertip_side_reach(prism: PrismSpec, face: int) -> float:
    """How far (m) the object reaches from its centre of mass toward the fingertips (hand +z).

    The mirror of :func:`wrist_side_reach`: the largest hand z of the cross-section's corners
    minus the centre of mass's, the object resting unturned on ``face``.
    """
    angle = prism.resting_orientation(face)
    c, s = np.cos(angle), np.sin(angle)
    corners_z = s * prism.hull_vertices[:, 0] + c * prism.hull_vertices[:, 1]
    com_z = s * prism.com_yz[0] + c * prism.com_yz[1]
    return float(corners_z.max() - com_z)


def pose_to_qpos(pos: NDArray[np.float64], rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 7 free-joint coordinates (position, quaternion w x y z) of a world pose."""
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return np.concatenate([pos, [w, x, y, z]])


def resting_face(prism: PrismSpec, rot_in_hand: NDArray[np.float64]) -> int:
    """The face whose outward normal points most nearly into the palm (hand -y).

    Args:
        prism: The object.
        rot_in_hand: Orientation of the object frame in the hand frame (3x3).

    Returns:
        The index of that face in rolling order.
    """
    normals = np.array([[0.0, f.normal[0], f.normal[1]] for f in prism.faces])
    down = normals @ rot_in_hand.T
    return int(np.argmin(down[:, 1]))
