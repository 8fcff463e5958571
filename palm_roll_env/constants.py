"""Names and default dimensions of the model: the one place they are written down.

Everything that names a joint, an actuator, a body, a site or a camera of the MJCF files in
``assets/`` reads it from here, so that the step path never spells a name or an index.

Frames (shared/DESIGN.md, paper Fig. 2):

* **Hand frame** -- the site :data:`PALM_SITE`: origin at the centre of the palm's flat front
  surface, **x** across the palm (toward the thumb side), **y** the palm normal (out of the
  palm), **z** toward the fingertips.
* **World** -- z up; the table top is the plane ``z = TABLE_TOP_Z``. With every arm-mount joint
  and the wrist at zero the hand is palm-up: hand x = world +y, hand y = world +z,
  hand z = world +x, and the palm-surface centre is at :data:`HAND_HOME_POS`.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "ACTUATED_HAND_JOINTS",
    "ARM_ACTUATORS",
    "ARM_JOINTS",
    "CAMERAS",
    "COUPLED_JOINTS",
    "DEFAULT_FRICTION",
    "FINGERS",
    "FINGERTIP_SITES",
    "GRAVITY",
    "HAND_ACTUATORS",
    "HAND_COLLISION_GROUP",
    "HAND_HOME_POS",
    "HAND_JOINTS",
    "HAND_VISUAL_GROUP",
    "OBJECT_BODY",
    "OBJECT_JOINT",
    "PALM_BODY",
    "PALM_GEOM",
    "PALM_LENGTH",
    "PALM_SITE",
    "PALM_SURFACE_TOLERANCE",
    "PALM_THICKNESS",
    "PALM_WIDTH",
    "PLAN_MAX_TILT",
    "START_EDGE_GAP",
    "STRAIGHT_FINGER_LENGTH",
    "SUPPORT_END",
    "SUPPORT_START",
    "TABLE_GEOM",
    "TABLE_TOP_Z",
    "TIMESTEP",
]

#: Physics timestep (s): the paper's 1000 Hz.
TIMESTEP: Final[float] = 0.001
#: Magnitude of gravity (m/s^2).
GRAVITY: Final[float] = 9.81
#: Object-hand friction coefficient used unless told otherwise (the paper's 1.5).
DEFAULT_FRICTION: Final[float] = 1.5

# --- the arm mount: 6 actuated degrees of freedom carrying the hand -----------------------
#: Mount joints, base to hand: three slides along world x, y, z; a yaw about world z; a roll
#: about the forearm axis (hand z; pi turns palm-up into palm-down); the tilt about the hand
#: x-axis (positive sends the fingertips, +z, downhill: the paper's theta).
ARM_JOINTS: Final[tuple[str, ...]] = (
    "mount_x",
    "mount_y",
    "mount_z",
    "mount_yaw",
    "mount_roll",
    "mount_tilt",
)
#: One position actuator per mount joint, same order.
ARM_ACTUATORS: Final[tuple[str, ...]] = tuple(f"A_{j}" for j in ARM_JOINTS)

# --- the Shadow Dexterous Hand --------------------------------------------------------------
FINGERS: Final[tuple[str, ...]] = ("FF", "MF", "RF", "LF", "TH")

#: The hand's 24 joints, named as Shadow names them.
HAND_JOINTS: Final[tuple[str, ...]] = (
    "WRJ2",
    "WRJ1",
    "FFJ4",
    "FFJ3",
    "FFJ2",
    "FFJ1",
    "MFJ4",
    "MFJ3",
    "MFJ2",
    "MFJ1",
    "RFJ4",
    "RFJ3",
    "RFJ2",
    "RFJ1",
    "LFJ5",
    "LFJ4",
    "LFJ3",
    "LFJ2",
    "LFJ1",
    "THJ5",
    "THJ4",
    "THJ3",
    "THJ2",
    "THJ1",
)
#: J1 follows J2 on each of the four fingers (an equality constraint standing in for the real
#: hand's underactuated distal coupling): (J1, J2) pairs.
COUPLED_JOINTS: Final[tuple[tuple[str, str], ...]] = (
    ("FFJ1", "FFJ2"),
    ("MFJ1", "MFJ2"),
    ("RFJ1", "RFJ2"),
    ("LFJ1", "LFJ2"),
)
#: The joints an actuator drives directly (each J1 follows its J2 through the coupling).
ACTUATED_HAND_JOINTS: Final[tuple[str, ...]] = tuple(
    j for j in HAND_JOINTS if j not in {"FFJ1", "MFJ1", "RFJ1", "LFJ1"}
)
#: The hand's 20 position actuators, one per joint of ACTUATED_HAND_JOINTS, same order;
#: ``A_FFJ0`` and its kin drive a finger's coupled J2+J1 pair (Shadow's "J0").
HAND_ACTUATORS: Final[tuple[str, ...]] = (
    "A_WRJ2",
    "A_WRJ1",
    "A_FFJ4",
    "A_FFJ3",
    "A_FFJ0",
    "A_MFJ4",
    "A_MFJ3",
    "A_MFJ0",
    "A_RFJ4",
    "A_RFJ3",
    "A_RFJ0",
    "A_LFJ5",
    "A_LFJ4",
    "A_LFJ3",
    "A_LFJ0",
    "A_THJ5",
    "A_THJ4",
    "A_THJ3",
    "A_THJ2",
    "A_THJ1",
)

PALM_BODY: Final[str] = "palm"
#: The palm's collision box; its +y face is the flat palm surface.
PALM_GEOM: Final[str] = "palm_collision"
#: Geom group of the hand's visual-only geoms (no contact, no mass), drawn in pictures ...
HAND_VISUAL_GROUP: Final[int] = 1
#: ... and of its collision geoms, which pictures (groups 0-2) do not draw.
HAND_COLLISION_GROUP: Final[int] = 3
#: The hand frame (see module docstring).
PALM_SITE: Final[str] = "palm_center"
#: Fingertip sites, one per finger, in FINGERS order.
FINGERTIP_SITES: Final[tuple[str, ...]] = ("ff_tip", "mf_tip", "rf_tip", "lf_tip", "th_tip")

#: A hand contact this far (m) above the palm plane touches the object from the side or from
#: above (a grasp, a finger correction), not from below.
PALM_SURFACE_TOLERANCE: Final[float] = 0.005
#: Palm dimensions (m): knuckle to wrist, width, thickness.
PALM_LENGTH: Final[float] = 0.099
PALM_WIDTH: Final[float] = 0.084
PALM_THICKNESS: Final[float] = 0.022
#: Gap (m) the default start spot of PalmRoll-v0 leaves between the object's wrist-side edge
#: and the palm's wrist edge (hand z = -PALM_LENGTH / 2): the seeded shift of the spot and the
#: turn of the object stay clear of the edge, with the most room left to roll (why 2.5 mm:
#: docs/notes/env_tuning.md).
START_EDGE_GAP: Final[float] = 0.0025
#: Length (m) of the straight fingers' support beyond the knuckles (hand z = PALM_LENGTH / 2):
#: proximal 45 + middle 25 + distal 18 mm of assets/shadow_hand.xml, to the end of the distal
#: capsule's axis. Beyond it the 8 mm capsule's rounded tip (to +8 mm) curves away. The finger
#: capsules' tops lie 1-3 mm below the palm plane (radii 10, 9, 8 mm about an axis 11 mm
#: below it), so an object crossing the knuckles drops that much.
STRAIGHT_FINGER_LENGTH: Final[float] = 0.088
#: Hand-z interval (m) on which the palm-up hand with straight fingers supports an object: from
#: the palm's wrist edge (behind it there is nothing until the wrist, 2.7 cm further) to the
#: end of the straight fingers' flat support. palm_roll_env.roll_plan keeps every roll in it.
SUPPORT_START: Final[float] = -0.5 * PALM_LENGTH
SUPPORT_END: Final[float] = 0.5 * PALM_LENGTH + STRAIGHT_FINGER_LENGTH
#: Largest palm tilt magnitude (rad) a roll may need (palm_roll_env.roll_plan): the 60 degrees
#: of the reachable range the design asks for, which the palm expert uses as its cap (its
#: ``theta_max``); the mount's tilt hinge itself turns to pi/2.
PLAN_MAX_TILT: Final[float] = 1.0471975511965976

# --- scene ----------------------------------------------------------------------------------
#: World height of the table top (m).
TABLE_TOP_Z: Final[float] = 0.40
#: The table's collision box; its top face is the table surface.
TABLE_GEOM: Final[str] = "table_top"
#: World position of the palm-surface centre with every mount joint at zero (palm-up).
HAND_HOME_POS: Final[tuple[float, float, float]] = (0.0, 0.0, 0.60)
#: Cameras of assets/scene.xml.
CAMERAS: Final[tuple[str, ...]] = ("overview", "side", "follow")

#: Names the scene builder gives the object.
OBJECT_BODY: Final[str] = "object"
OBJECT_JOINT: Final[str] = "object_free"
