"""The full expert's tuning: grasp, transport, release and the scripted phases' timing.

:class:`ExpertConfig` gathers every number :class:`controllers.expert_policy.ExpertPolicy`
(and the transport it plans, :mod:`controllers.transport`) is tuned by, each with what it
does and, where it was measured, what was measured (``docs/notes/full_expert.md`` holds the
experiments). ``ExpertPolicy(env, config=ExpertConfig(grasp_depth=0.02))`` changes one.

Hand frame throughout (shared/DESIGN.md): x across the palm, y the palm normal, z toward the
fingertips; SI units, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from palm_roll_env.grasp_roll import TABLE_TIME_LIMIT

__all__ = ["DEFAULT_EXPERT_CONFIG", "ExpertConfig"]


@dataclass(frozen=True)
class ExpertConfig:
    """The tuning of the full expert (:class:`controllers.expert_policy.ExpertPolicy`).

    Attributes:
        grasp_depth: How far (m) beyond the joining faces' middles, away from the palm along
            its normal, the grasp's contact points are aimed (the fingertips' capsules touch
            above the aimed point). A grasp at the faces' middles held the object about 1 cm
            above its centre of mass and a 1 kg cube swung about the grasp axis in the turn;
            at 12 mm the 1 kg trapezoid fell out during the turn (0/20); 25 mm holds it.
        grasp_squeeze: How far (m) inside the faces the tight grasp aims the middle and ring
            fingers: the squeeze of the position servos (:func:`controllers.grasp.plan_grasp`).
        thumb_squeeze: The same for the thumb, whose inverse kinematics often ends a few mm
            short of the planned contact (THJ3 and THJ4 at their limits); deeper squeezes
            were measured in docs/notes/full_expert.md ("The grasp's hold").
        grasp_span: The thumb-finger span (m): the least and largest distance between two
            opposing faces the grasp takes (:func:`controllers.grasp.choose_grasp_faces`).
            Measured on rectangles 30 mm tall and 40 mm long, 0.1 and 1 kg, seeds 0 and 1,
            still held off the table when the release begins: 14 to 65 mm wide 4/4 each;
            10 mm 3/4, 6 mm 0/4; 70 mm 2/4, 80 mm and more 0/4.
        held_gain: Weight of a new vision reading in the filter of the held object's corners
            (palm frame, :class:`controllers.vision_filter.HeldCorners`).
        drop_spot: Default drop spot: hand (x, z) of the point on the palm below the released
            object's centre of mass (GraspRoll-v0's ``drop_spot`` argument overrides it). The
            nearest to the wrist the transport reaches: the grasp holds the object over the
            knuckles (hand z ~5.5 cm) and the fingers cannot carry it; the tilt and the
            release slide bring it back about 3.5 cm. From here a two-face cube roll (8 cm)
            ends at hand z 10 cm, on the straight fingers (they reach to ~14.5 cm).
        plan_drop_spot: Whether the expert, when no drop spot is given, plans it from the
            roll that follows (:func:`controllers.drop_plan.plan_drop_spot`) instead of using
            ``drop_spot``: the same spot before a roll toward the fingertips, the fingertip
            end of ``drop_reach`` before one toward the wrist. On the catalogue's one-face rolls
            after the drop (cube, trapezoid, star, 0.5 kg, faces 1 and 3, 4 seeds, with the
            fingers aligned before the roll) 24/24 against 22/24 with the fixed spot
            (docs/notes/full_expert.md).
        drop_reach: Hand-z interval (m) of the drop spots planned among: from ``drop_spot``'s
            z, the nearest to the wrist the transport reaches, to 3.5 cm. Aimed at 5 cm the
            star landed on the knuckle line in 2 of 4 seeds and fell off sideways; aimed at
            3.5 cm it landed on the palm (4 of 4) with room for the roll toward the wrist.
        drop_tilt: Largest palm tilt (rad, fingertips up) used during the transport to bring
            the falling object onto the drop spot; the object falls about 4 cm and 0.15 rad
            moves its landing about 6 mm toward the wrist. At 0.3 rad the star slid off toward
            the wrist, at 0.6 rad the cube and the star slid or rolled off.
        keep_tilt_deviation: The palm keeps its drop tilt through the landing only when the
            held object's target face is turned more than this (rad) toward the next face
            (``ExpertPolicy.keeps_tilt``); otherwise it levels during the fall.
        thumb_release: Thumb base THJ5 (rad) at the release: swung away from the palm so the
            upright thumb, holding the object's wrist-side face, no longer stops it.
        transport_step: Spacing (m) of the transport path's waypoints, at which the fingers'
            inverse kinematics is solved (:func:`controllers.transport.plan_transport`).
        transport_ik_tolerance: The transport path ends at the first waypoint the fingers' IK
            misses by more than this (m): the edge of the fingers' workspace.
        transport_speed: Speed (m/s) at which eq. 9's desired centre of mass moves along the
            transport path.
        drop_tolerance: The fingers release the object once its predicted landing (hand x, z)
            is this close (m) to the drop spot.
        transport_timeout: Time (s) the transport waits, after the path and the palm tilt are
            done, for the object to reach the drop location before it releases it anyway.
        release_slide_gain: Landing shift (m) per metre the hand slides along its palm plane
            while releasing the object (:func:`controllers.transport.release_slide`); less
            than 1 because the opening fingers drag the object along for the first few ms
            (measured 0.5-0.6 for the 0.1 kg cube, 0.7 for the 1 kg cube, 0.7-1.2 the star).
        release_slide_max: Longest slide (m) of the release: at 6 cm the 1 kg star tipped
            over, at 4 cm it did not.
        yaw_time, approach_time, descend_time, close_time, lift_time, turn_time: Durations (s)
            of the scripted phases of the same names.
        transport_time: Duration (s) of the palm's tilt to ``drop_tilt`` in the transport
            (the transport itself lasts until the release test or its time-out).
        release_time: Duration (s) of the release (fingers straighten, hand slides).
        level_time: Duration (s) in which the palm levels again while the object settles.
        align_time: Duration (s) in which the fingers' side joints straighten and the thumb
            lies down after the object has settled on the palm (``ALIGN``).
        landing_wall: Bend (rad) of the four fingers' knuckle joints J3 while the dropped
            object settles, when it is seen wholly before the knuckle line as ``SETTLE``
            begins (the object about to land): the raised fingers wall the palm's fingertip
            edge, and an object that rolls on from its landing (the family's nearly round
            prisms rolled one to four faces toward the fingertips) rolls back onto the palm;
            ``ALIGN`` lowers them. 0 switches it off (the measurements:
            docs/notes/full_expert.md).
        landing_wall_time: Duration (s) of the fingers' rise to ``landing_wall``.
        roll_cup: Bend (rad) of the four fingers' middle joints J2 on a leg of the roll
            toward the fingertips whose target lies before them
            (:meth:`controllers.expert_policy.ExpertPolicy.cup_bend`): the curled fingers stop
            an object that rolls on past the target. 0 switches it off
            (docs/notes/grasp_roll_after_drop.md).
        roll_cup_hold: The cup lowers once the object, having rolled, has been seen still
            this long (s) ...
        roll_cup_lower_time: ... over this long (s).
        approach_height: Height (m) of the open pre-grasp above the grasp pose.
        lift_height: Height (m) of the lift off the table.
        settle_speed: The dropped object is settled on the palm below this estimated speed
            (m/s; raised by the vision noise's own, :func:`controllers.palm_policies.seems_still`)
            held for ``settle_time`` (s) ...
        settle_time: ... (see ``settle_speed``).
        settle_timeout: ... or after this long (s) in the settle phase anyway.
        settled_time: Time (s) the object must rest on the target face before the finger
            corrections stop.
        table_clearance: The object is seen on the table while the lowest corner of its
            estimated pose is less than this (m) above the table top (the held object is
            ``lift_height`` above it at the end of ``LIFT``).
        table_seen_time: During ``TURN`` and ``TRANSPORT`` the object must be seen on the
            table this long (s) before the expert regrasps (a noisy reading is no fall).
        regrasp_time: Duration (s) of ``REGRASP`` (the hand opens and rises) when the hand is
            palm-down; a partly turned hand takes ``turn_time`` in proportion to its roll
            back to palm-down on top.
        regrasp_rise: Height (m) the hand rises in ``REGRASP``.
        max_regrasps: How many times an episode regrasps at most.
        regrasp_yaw_slack: A regrasp's ``YAW`` that would turn the hand past the mount
            yaw's range (+-pi; the first grasp is at pi) by less than this (rad) stops at
            the range's end rather than going round the other way
            (``ExpertPolicy.yaw_along_edges``).
        regrasp_yaw_deadband: A regrasp's ``YAW`` keeps the present yaw when the object is
            seen turned less than this (rad) from the hand's x axis: the turn is read from
            one vision reading, whose error at 5 mm noise (several degrees) misaligned the
            hand on objects that had hardly turned (family:2026:13, 2 of 6 lost).
        regrasp_edge_tilt: A regrasp gives up on an object whose joining edges are seen
            tilted more than this (rad) out of the horizontal (fallen onto an end face, where
            the grasp, which keeps the edges along the hand's x axis, has no pose).
        regrasp_deadline: Episode time (s) by which a regrasp's lift must be over:
            GraspRoll-v0 fails an episode whose object still touches the table after 10 s.
    """

    grasp_depth: float = 0.025
    grasp_squeeze: float = 0.004
    thumb_squeeze: float = 0.004
    grasp_span: tuple[float, float] = (0.012, 0.065)
    held_gain: float = 0.1
    drop_spot: tuple[float, float] = (0.0, 0.02)
    plan_drop_spot: bool = True
    drop_reach: tuple[float, float] = (0.02, 0.035)
    drop_tilt: float = 0.15
    keep_tilt_deviation: float = math.radians(15.0)
    thumb_release: float = -1.0
    transport_step: float = 0.002
    transport_ik_tolerance: float = 0.0015
    transport_speed: float = 0.05
    drop_tolerance: float = 0.003
    transport_timeout: float = 0.3
    release_slide_gain: float = 0.6
    release_slide_max: float = 0.04
    yaw_time: float = 0.6
    approach_time: float = 0.8
    descend_time: float = 0.6
    close_time: float = 0.5
    lift_time: float = 0.8
    turn_time: float = 1.6
    transport_time: float = 0.4
    release_time: float = 0.1
    level_time: float = 0.3
    align_time: float = 0.3
    landing_wall: float = 0.5
    landing_wall_time: float = 0.05
    roll_cup: float = 1.2
    roll_cup_hold: float = 0.2
    roll_cup_lower_time: float = 1.0
    approach_height: float = 0.04
    lift_height: float = 0.10
    settle_speed: float = 0.01
    settle_time: float = 0.3
    settle_timeout: float = 3.0
    settled_time: float = 0.1
    table_clearance: float = 0.03
    table_seen_time: float = 0.1
    regrasp_time: float = 0.5
    regrasp_rise: float = 0.06
    max_regrasps: int = 2
    regrasp_yaw_slack: float = 0.15
    regrasp_yaw_deadband: float = math.radians(15.0)
    regrasp_edge_tilt: float = math.radians(30.0)
    regrasp_deadline: float = TABLE_TIME_LIMIT

    def __post_init__(self) -> None:
        for name in (
            "yaw_time",
            "approach_time",
            "descend_time",
            "close_time",
            "lift_time",
            "turn_time",
            "transport_time",
            "release_time",
            "level_time",
            "align_time",
            "landing_wall_time",
            "roll_cup_lower_time",
            "regrasp_time",
            "transport_step",
            "transport_speed",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ExpertConfig.{name} must be a finite number > 0, got {value!r}")
        for name in (
            "grasp_depth",
            "grasp_squeeze",
            "thumb_squeeze",
            "landing_wall",
            "roll_cup",
            "roll_cup_hold",
            "drop_tilt",
            "transport_ik_tolerance",
            "drop_tolerance",
            "transport_timeout",
            "release_slide_max",
            "settle_timeout",
            "settled_time",
            "settle_time",
            "table_clearance",
            "table_seen_time",
            "regrasp_rise",
            "regrasp_deadline",
            "regrasp_edge_tilt",
            "regrasp_yaw_slack",
            "regrasp_yaw_deadband",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"ExpertConfig.{name} must be a finite number >= 0, got {value!r}")
        if isinstance(self.max_regrasps, bool) or not (
            isinstance(self.max_regrasps, int) and self.max_regrasps >= 0
        ):
            raise ValueError(
                f"ExpertConfig.max_regrasps must be an integer >= 0, got {self.max_regrasps!r}"
            )
        if not 0.0 < self.held_gain <= 1.0:
            raise ValueError(f"ExpertConfig.held_gain must be in (0, 1], got {self.held_gain!r}")
        low, high = self.grasp_span
        if not (math.isfinite(high) and 0.0 <= low < high):
            raise ValueError(
                f"ExpertConfig.grasp_span must be a (least, largest) pair of distances (m), "
                f"0 <= least < largest; got {self.grasp_span!r}"
            )
        if len(self.drop_spot) != 2:
            raise ValueError(
                f"ExpertConfig.drop_spot must be a hand (x, z) pair, got {self.drop_spot!r}"
            )


#: The tuning the expert uses unless told otherwise.
DEFAULT_EXPERT_CONFIG = ExpertConfig()
