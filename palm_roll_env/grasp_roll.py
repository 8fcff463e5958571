"""GraspRoll-v0: pick a prism off the table, bring it onto the palm and roll it to a face."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from palm_roll_env.constants import ARM_JOINTS, HAND_HOME_POS, TABLE_TOP_Z
from palm_roll_env.poses import object_pose_on_palm
from palm_roll_env.randomization import Variation
from palm_roll_env.roll_env import RollEnv
from palm_roll_env.roll_plan import UnreachableReason

__all__ = ["GraspRollEnv"]

#: World (x, y) of the object's centre of mass on the table at the start.
TABLE_SPOT = (0.0, 0.0)
#: Height (m) of the palm surface above the top of the object at the start.
HAND_CLEARANCE = 0.06
#: Seeded perturbation of the object's start on the table: shift (m) and turn (rad).
TABLE_JITTER = 0.003
TABLE_ANGLE_JITTER = 0.05
#: The object must have left the table by this time (s).
TABLE_TIME_LIMIT = 10.0
#: The table frame used to place the object: x = world y, y = world z (up), z = world x, like
#: the palm-up hand frame, so that the object's x axis lies along world y.
_TABLE_FRAME = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class GraspRollEnv(RollEnv):
    """
    ## Description

    The paper's whole task: a prism rests on ``initial_face`` on the table; the Shadow
    Dexterous Hand, palm-down above it on its 6-DOF arm mount, must grasp it, turn palm-up,
    drop it on the palm and roll it until it rests on ``target_face`` on the palm
    (``controllers.ExpertPolicy`` runs the paper's grasp, transport, roll and corrections).

    Everything not listed below is as in :class:`~palm_roll_env.palm_roll.PalmRollEnv`:
    frames, observation (the vision block, joint positions and velocities, palm pose; goals as
    (cos, sin) of the roll angle about the hand x-axis, relative to the palm), reward terms,
    ``info`` keys, arguments.

    ## Action Space

    ``"full"`` only (the default here): a ``Box(-1, 1, (26,), float32)`` of position targets
    for the 6 arm-mount and 20 hand actuators, mapped linearly onto their control ranges, in
    the order of the PalmRoll-v0 table. Entries beyond [-1, 1] are clipped; a NaN or infinite
    entry raises ValueError naming it.

    ## Starting State

    The object rests on ``initial_face`` on the table (top at z = 0.40 m) with its centre of
    mass above world (x, y) = (0, 0) and its joining edges along world y, shifted by up to
    3 mm and turned by up to 0.05 rad about the vertical (seeded). The hand is palm-down
    (``mount_roll`` = pi) with its palm surface 6 cm above the top of the object, fingers
    straight, the actuators holding that pose.

    ## The roll's plan

    The face the object lands on comes from the grasp, so the constructor checks only that
    the prism can rest on ``initial_face`` (on the table) and on ``target_face``
    (:class:`~palm_roll_env.roll_plan.UnreachableRollError`, a ``ValueError``, otherwise);
    ``env.unwrapped.roll_plan`` is None. A controller plans the palm roll once the object has
    landed (:func:`palm_roll_env.roll_plan.roll_plan`).

    ## Episode End

    Termination: success as in PalmRoll-v0 (at rest on ``target_face``, resting on the palm
    side of the hand, released: an object still held by the fingers does not count);
    failure when the object touches the floor, is still touching the table after 10 s, or
    its centre of mass is more than 0.35 m from the palm centre (``info["dropped"]``); or when
    the simulation diverges (``info["sim_unstable"]``). Truncation: 2000 steps (20 s).

    ## Arguments

    Those of PalmRoll-v0, with ``action_mode`` default ``"full"`` (the only mode) and
    ``camera_name`` default ``"follow"`` (the camera that rides with the hand, so that the
    grasp under the palm-down hand, the turn palm-up, the drop and the roll stay in view; the
    fixed ``side`` camera is at the palm-up hand's height and does not see the table);
    ``drop_spot`` is the hand (x, z) on the palm below which the expert releases the object,
    and None (the default) leaves the spot to the controller (``controllers.ExpertPolicy``
    chooses it from the roll that follows: hand (0, 0.02 m), the nearest to the wrist its
    transport reaches, before a roll toward the fingertips, nearer the fingertips before one
    toward the wrist; ``ExpertConfig(plan_drop_spot=False)`` keeps (0, 0.02 m) always); ``roll_direction`` must be None (the controller
    plans the roll once the object has landed).
    ``reward_type``, ``reward_gamma``, ``random_faces`` and the reset options of the face pair
    work as in PalmRoll-v0 (its Rewards and Goals sections); there is no ``"cycle"`` mode, whose
    cycles start on the palm.

    ## Version History

    - v0: initial version.
    """

    action_modes: ClassVar[tuple[str, ...]] = ("full",)
    default_camera: ClassVar[str] = "follow"
    off_hand_distance: ClassVar[float] = 0.35
    #: The grasp decides the face the roll starts from: only the faces' stability is checked.
    refused_reasons: ClassVar[frozenset[UnreachableReason]] = frozenset(
        {UnreachableReason.INITIAL_FACE_UNSTABLE, UnreachableReason.TARGET_FACE_UNSTABLE}
    )
    plans_roll: ClassVar[bool] = False

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("action_mode", "full")
        if kwargs.get("roll_direction") is not None:
            raise ValueError(
                f"roll_direction={kwargs['roll_direction']!r} is not allowed in GraspRoll-v0: "
                "the grasp decides where the roll starts; give None"
            )
        super().__init__(**kwargs)

    def _reset_task(self, variation: Variation) -> None:
        rng = self.np_random
        prism = self._prism
        dx, dy = rng.uniform(-TABLE_JITTER, TABLE_JITTER, size=2)
        yaw = float(rng.uniform(-TABLE_ANGLE_JITTER, TABLE_ANGLE_JITTER))
        origin = np.array([TABLE_SPOT[0] + dx, TABLE_SPOT[1] + dy, TABLE_TOP_Z])
        pos, rot = object_pose_on_palm(prism, self.initial_face, origin, _TABLE_FRAME, yaw=yaw)
        top = float(np.max((prism.vertices3d() @ rot.T + pos)[:, 2]))
        arm = np.zeros(len(ARM_JOINTS))
        arm[ARM_JOINTS.index("mount_x")] = origin[0] - HAND_HOME_POS[0]
        arm[ARM_JOINTS.index("mount_y")] = origin[1] - HAND_HOME_POS[1]
        arm[ARM_JOINTS.index("mount_z")] = top + HAND_CLEARANCE - HAND_HOME_POS[2]
        arm[ARM_JOINTS.index("mount_roll")] = math.pi
        self.sim.pose_arm(arm)
        self.sim.set_object_pose(pos, rot)

    def _task_failure(self) -> bool:
        sim = self.sim
        on_table, on_floor = sim.object_touches_world()
        far = sim.com_distance() > self.off_hand_distance
        late = on_table and sim.data.time > TABLE_TIME_LIMIT
        return on_floor or far or late
