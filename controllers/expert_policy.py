"""The paper's whole controller as one scripted policy: grasp, turn, release, roll, correct.

:class:`ExpertPolicy` is a state machine over the phases of Section V and IV:

``yaw`` (turn the palm-down hand so that its x-axis runs along the object's joining edges),
``approach`` (the open pre-grasp above the planned hand pose), ``descend``, ``close``,
``lift``, ``turn`` (180 degrees about the forearm to palm-up), ``transport`` (carry the
object toward the drop location, :mod:`controllers.transport`: eq. 9's desired position
``u_bar`` moves along a straight hand-frame path to the drop spot's (x, z) at the holding
height, the finger joint references follow the path's inverse kinematics and eqs. 9-12's
contact forces are the correction on top; eq. 10 turns the face the object will land on
toward the palm; meanwhile the palm tilts fingertips-up; the fingers release as soon as the
object's predicted landing is within TRANSPORT_DROP_TOLERANCE of the drop spot, or after
TRANSPORT_TIMEOUT), ``release`` (straighten the four fingers at once and swing the thumb's
base THJ5 out of the way, the fingers' side joints J4 staying where they are, while the hand
slides along its palm plane by what the transport left over, and levels the palm unless the
held object is turned toward the next face, :meth:`ExpertPolicy._keep_tilt`), ``settle``
(the palm levels again) and ``roll`` (the palm expert's tilt each contact cycle, with the finger
corrections). On PalmRoll-v0 it starts at ``roll``; in PalmRoll-v0's default
``action_mode="tilt"`` (a one-number action) it acts through ``env.unwrapped.tilt_action``:
the palm expert's tilt alone, without the finger corrections, which that mode cannot command.

What the transport learned (GraspRoll-v0, face 0 to 2; ``palm-roll-bench landing``):

* The fingers cannot carry the object: the grasp holds it with the middle and ring fingers'
  side joints MFJ4/RFJ4 and the thumb's THJ4 at their limits, and the Shadow thumb's tip does
  not reach below hand z ~ 2 cm, so the path ends after 0-2 mm. The object is held over the
  knuckles (hand z ~ 5.5 cm) whatever the drop spot.
* What moves the landing is the palm tilt (fingertips up, at most GRASP_DROP_TILT: about
  1 cm) and a slide of the hand toward its fingertips during the release (the released object
  falls straight down and lands further back; at most RELEASE_SLIDE_MAX, about 2.4 cm). The
  landing is within about 1-2.5 cm of the default drop spot (0, 2 cm), mostly across the palm
  (toward the thumb); along the rolling direction within about 1 cm.
* Levelling the palm during the fall instead of after the landing let the star (held turned
  about 30 deg in the grasp) land on the next face (smooth star 0.1 kg 4/5, 1 kg with noise
  3/5); keeping the tilt through the landing tipped the rough, end-tilted trapezoid of Fig. 8
  (held about +5 deg turned) back onto its leg, face 1, from where the palm expert rolled it
  back and forth past the target until the time limit (Fig. 8 trapezoid 4/40). Which one is
  observable before the release: the held target face's turn about hand x past lying flat
  (:meth:`ExpertPolicy.held_deviation`, from the filtered vision estimate; the star reads
  about +35 deg, next to the apex with the next face; measured on the true state the Fig. 8
  trapezoid is turned +4 to +8 deg, the 1 kg cube -15 to -3). The tilt turns a face turned
  toward the next face back onto the target, and tips one held flat or turned back onto the
  face before it; it is kept through the landing only beyond KEEP_TILT_DEVIATION (15 deg)
  toward the next face, and the palm levels during the fall otherwise (20 seeds: Fig. 8
  trapezoid 40/40 on and off, every star cell 20/20 as before). The turn is measured from
  the target face, not the nearest one: the star's estimate lies within a degree of the
  apex and the nearest face flips between seeds.
* The Fig. 8 1 kg cube does not tip back: on the rough faces it turns about the grasp's
  pinch axis (hand z) during the turn, 25-40 deg in the 15 of 20 seeds that fail (about
  22 deg in two that succeed; grip force 12, 20 or 30 N the same), falls onto the edge of an
  end face, and comes to rest standing on that end face, which no palm tilt about hand x
  rolls (the tracker's resting face then flickers). That is the grasp, not the release, and
  is left as it is.
* The landing face is fixed by the grasp: after the turn the face that was on top on the
  table faces the palm (face 2 from face 0 on the cube), so a roll follows the drop only when
  it tips the object or the target face is another.

What the release learned from rendered episodes (cube, 0.1 and 1 kg):

* Opening every joint slowly swept the thumb across the palm and pushed a light object off
  the hand; the thumb therefore stays put.
* Opening the side joints J4 of the splayed middle and ring fingers swept them under the
  object and tipped it over sideways; they stay put too.
* Lowering the held object toward the palm by finger inverse kinematics lost the ring finger's
  contact and tilted the object; a quick release from the transport height (about 4 cm) lets
  the fingers straighten before the object lands, so it lands flat on the palm.
* A grasp at the faces' middles held the object about 1 cm above its centre of mass (palm-down)
  and a 1 kg cube swung about the grasp axis while the hand turned; the contacts are aimed
  GRASP_DEPTH deeper. At 12 mm the 1 kg trapezoid (held on its legs, which narrow toward the
  palm) lost the ring finger's contact in the lift, turned about the middle finger-thumb line
  and fell out during the turn (0/20); 25 mm holds it (10/10 in a 10-seed sweep of 0, 12, 20,
  25, 30, 35 mm).
* With 5 mm vision noise a grasp planned from one reading missed the cube by millimetres; the
  plan uses the corners averaged over the ``yaw`` phase (the object lies still meanwhile) and
  the holding forces the corners filtered in the palm frame
  (:mod:`controllers.vision_filter`).

It follows stable-baselines3's ``predict`` contract on single or batched observations, reads
only the observations and ``env.unwrapped.prior`` (plus the control period and, on PalmRoll,
the action map ``tilt_action``), and acts through the full-mode action (or, in tilt mode,
the tilt action).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from controllers.finger_corrections import (
    PUSH_ANGLE,
    correction_finger,
    deviation_about_y,
    overshoot_bend,
)
from controllers.grasp import GraspPlan, holding_torques, plan_grasp
from controllers.hand_kinematics import FINGER_JOINTS, HandKinematics
from controllers.palm_policies import STALL_NOISE, STALL_SPEED, PalmExpert
from controllers.palm_tilt import energy_after_cycle
from controllers.transport import (
    TransportPath,
    landing_point,
    plan_transport,
    reached_drop,
    release_slide,
)
from controllers.vision_filter import CornerAverage, HeldCorners
from palm_roll_env.constants import (
    ARM_JOINTS,
    GRASP_DEPTH,
    GRASP_DROP_SPOT,
    GRASP_DROP_TILT,
    GRASP_THUMB_RELEASE,
    GRAVITY,
    HAND_JOINTS,
    HELD_GAIN,
    TRANSPORT_DROP_TOLERANCE,
    TRANSPORT_SPEED,
    TRANSPORT_TIMEOUT,
)
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.vision import estimate_pose

__all__ = ["ExpertPolicy"]

FloatArray = NDArray[np.float64]

_ARM = {j: i for i, j in enumerate(ARM_JOINTS)}
#: Durations (s) of the scripted phases.
PHASE_TIME = {
    "yaw": 0.6,
    "approach": 0.8,
    "descend": 0.6,
    "close": 0.5,
    "lift": 0.8,
    "turn": 1.6,
    "transport": 0.4,
    "release": 0.1,
    "level": 0.3,
}
#: Height (m) of the pre-grasp above the grasp pose, and of the lift.
APPROACH_HEIGHT = 0.04
LIFT_HEIGHT = 0.10
#: The object is settled on the palm below this estimated speed (m/s) for SETTLE_TIME (s).
SETTLE_SPEED = 0.01
SETTLE_TIME = 0.3
#: Time (s) the object must rest on the target face before the finger corrections stop.
SETTLED_TIME = 0.1
#: The palm keeps its drop tilt through the landing only when the held object's target face
#: is turned more than this (rad) toward the next face (ExpertPolicy._keep_tilt).
KEEP_TILT_DEVIATION = math.radians(15.0)


def _smooth(s: float) -> float:
    """Smooth 0..1 ramp (cubic)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


class ExpertPolicy:
    """Grasp, turn, drop and roll: the paper's expert over all phases.

    Args:
        env: The environment (GraspRoll-v0 or PalmRoll-v0, wrapped or not). In
            ``action_mode="tilt"`` (PalmRoll-v0's default) only the roll is possible: the
            policy commands the palm tilt and the fingers hold their pose.
        corrections: Whether the fingers correct overshoot and deviation while rolling
            (full action mode only).
        epsilon: Impact coefficient model of the palm expert (see PalmExpert).
        grip_force: Grip force (N) of the holding torques of eqs. 9-12 while grasped.

    Raises:
        ValueError: The environment's action is neither the full action (one entry per
            actuator) nor the one-number tilt action.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        corrections: bool = True,
        epsilon: str | float | Sequence[float] = "online",
        grip_force: float = 12.0,
    ) -> None:
        base = env.unwrapped
        self.prior = base.prior
        self.prism = self.prior.prism
        #: Object-frame outward normals of the faces (rolling order).
        self._normals = np.array([[0.0, f.normal[0], f.normal[1]] for f in self.prism.faces])
        self.dt = float(base.dt)
        self.corrections = corrections
        self.layout = ObservationLayout(len(self.prior.tracked_corners))
        self.kin = HandKinematics()
        self.palm = PalmExpert(env, epsilon=epsilon)
        self.grip_force = grip_force
        self._kp = dict(zip(self.kin.actuated_joints, self.kin.kp.tolist(), strict=True))
        self._memory: list[dict[str, Any] | None] = []
        spot = getattr(base, "drop_spot", None)
        self.drop_spot = tuple(GRASP_DROP_SPOT if spot is None else spot)
        shape = tuple(base.action_space.shape or ())
        n_full = len(self.kin.ctrl_mid)
        if shape not in ((n_full,), (1,)):
            raise ValueError(
                f"ExpertPolicy needs action_mode='full' (action shape ({n_full},)) or, on "
                f"PalmRoll-v0, action_mode='tilt' (shape (1,)); this environment takes {shape}"
            )
        #: Tilt mode: the one-number action of ``env.unwrapped.tilt_action``; roll only.
        self._tilt_only = shape == (1,)
        self._tilt_action = base.tilt_action if self._tilt_only else None

    # --- the SB3 contract ------------------------------------------------------------------
    def predict(
        self,
        observation: Mapping[str, NDArray[np.float64]],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions for one observation or a batch (leading axis), as SB3 policies give them."""
        obs = np.asarray(observation["observation"], dtype=np.float64)
        goals = np.asarray(observation["desired_goal"], dtype=np.float64)
        single = obs.ndim == 1
        obs, goals = np.atleast_2d(obs), np.atleast_2d(goals)
        n = len(obs)
        if len(self._memory) != n:
            self._memory = [None] * n
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool)
        width = 1 if self._tilt_only else len(self.kin.ctrl_mid)
        actions = np.empty((n, width), dtype=np.float32)
        for i in range(n):
            if starts.reshape(-1)[i] or self._memory[i] is None:
                self._memory[i] = self._new_memory(obs[i], goals[i])
            if self._tilt_only:
                actions[i] = self._tilt_act(self._memory[i], obs[i])
            else:
                actions[i] = self._act(self._memory[i], obs[i])
        return (actions[0] if single else actions), None

    def reset(self) -> None:
        """Forget every episode."""
        self._memory = []

    def phase(self, index: int = 0) -> str | None:
        """The present phase of environment ``index``."""
        if index >= len(self._memory) or self._memory[index] is None:
            return None
        return str(self._memory[index]["phase"])

    # --- memory ----------------------------------------------------------------------------
    def _new_memory(self, obs: FloatArray, goal: FloatArray) -> dict[str, Any]:
        blocks = self.layout.blocks
        arm = obs[blocks["arm_qpos"]].copy()
        hand = obs[blocks["hand_qpos"]].copy()
        joints = dict(zip(ARM_JOINTS, arm.tolist(), strict=True))
        joints.update(zip(HAND_JOINTS, hand.tolist(), strict=True))
        return {
            # Palm-down at the start (mount roll near pi): GraspRoll; palm-up: PalmRoll.
            "phase": "yaw" if abs(arm[_ARM["mount_roll"]]) > 0.5 * math.pi else "roll",
            "t": 0.0,
            "start_arm": arm,
            "from": joints,
            "plan": None,
            "palm": self.palm.new_episode(goal),
            "goal": goal.copy(),
            "rest": 0.0,
            "last_com": None,
            "hold": joints,
            "bend": 0.0,
            "push": None,
            "table": CornerAverage(),
            "held": HeldCorners(HELD_GAIN),
            "held_hand": None,
            "transport": None,
            "drop_tilt": 0.0,
            "landing": None,
            "released_by": None,
            "slide": np.zeros(3),
            "held_rot": None,
            "keep_tilt": True,
        }

    def _object_pose(self, obs: FloatArray) -> tuple[FloatArray, FloatArray]:
        return estimate_pose(self.prior.tracked_corners, self.layout.vision(obs))

    def _next(self, memory: dict[str, Any], phase: str, joints: dict[str, float]) -> None:
        memory["phase"] = phase
        memory["t"] = 0.0
        memory["from"] = dict(joints)

    def _tilt_act(self, memory: dict[str, Any], obs: FloatArray) -> NDArray[np.float32]:
        """Tilt mode: the palm expert's tilt as the one-number action (the fingers hold)."""
        if memory["phase"] != "roll":
            raise ValueError(
                "ExpertPolicy in action_mode='tilt' can only roll an object on the palm-up "
                "hand (PalmRoll-v0); the grasp needs action_mode='full'"
            )
        memory["t"] += self.dt
        return self._tilt_action(self.palm.tilt(memory["palm"], obs))  # type: ignore[misc]

    # --- the state machine -----------------------------------------------------------------
    def _act(self, memory: dict[str, Any], obs: FloatArray) -> NDArray[np.float32]:
        memory["t"] += self.dt
        phase = memory["phase"]
        t = memory["t"]
        start = memory["from"]
        target = dict(start)
        if phase == "yaw":
            target["mount_yaw"] = math.pi
            s = _smooth(t / PHASE_TIME["yaw"])
            target = _blend(start, target, s)
            # The object rests on the table meanwhile: average its corners for the plan.
            memory["table"].add(self.layout.vision(obs))
            if t >= PHASE_TIME["yaw"]:
                corners = memory["table"].mean()
                pos, rot = estimate_pose(self.prior.tracked_corners, corners)
                arm = np.array([target[j] for j in ARM_JOINTS])
                plan = plan_grasp(self.kin, self.prism, pos, rot, arm, depth=GRASP_DEPTH)
                memory["plan"] = plan
                self._next(memory, "approach", target)
        elif phase in ("approach", "descend", "close"):
            plan: GraspPlan = memory["plan"]
            goal = dict(plan.open_joints) if phase != "close" else dict(plan.joints)
            if phase == "approach":
                goal["mount_z"] += APPROACH_HEIGHT
            goal_full = {**start, **goal}
            target = _blend(start, goal_full, _smooth(t / PHASE_TIME[phase]))
            if t >= PHASE_TIME[phase]:
                nxt = {"approach": "descend", "descend": "close", "close": "lift"}[phase]
                self._next(memory, nxt, target)
        elif phase == "lift":
            goal = dict(start)
            goal["mount_z"] += LIFT_HEIGHT
            target = _blend(start, goal, _smooth(t / PHASE_TIME["lift"]))
            if t >= PHASE_TIME["lift"]:
                self._next(memory, "turn", target)
        elif phase == "turn":
            goal = dict(start)
            goal["mount_roll"] = 0.0
            target = _blend(start, goal, _smooth(t / PHASE_TIME["turn"]))
            if t >= PHASE_TIME["turn"]:
                self._next(memory, "transport", target)
        elif phase == "transport":
            if memory["transport"] is None:
                self._plan_transport(memory, obs, start)
            path: TransportPath = memory["transport"]
            goal = dict(start)
            goal["mount_tilt"] = memory["drop_tilt"]
            target = _blend(start, goal, _smooth(t / PHASE_TIME["transport"]))
            target.update(path.joints_at(self._path_length(t)))
        elif phase == "release":
            goal = dict(start)
            for j in HAND_JOINTS:
                if j[:2] in ("FF", "MF", "RF", "LF") and j[-1] in "123":
                    goal[j] = 0.0
            goal["THJ5"] = GRASP_THUMB_RELEASE
            # The hand slides along its palm plane meanwhile (controllers.transport.
            # release_slide); the palm keeps its tilt until the object has landed when the tilt
            # turns the landing face toward the palm (_keep_tilt), else it levels meanwhile.
            if not memory["keep_tilt"]:
                goal["mount_tilt"] = 0.0
            for j, d in zip(("mount_x", "mount_y", "mount_z"), memory["slide"], strict=True):
                goal[j] = start[j] + float(d)
            target = _blend(start, goal, _smooth(t / PHASE_TIME["release"]))
            if t >= PHASE_TIME["release"]:
                self._next(memory, "settle", target)
        elif phase == "settle":
            # The palm levels again (if it kept its tilt through the landing): tilted
            # fingertips-up, it tipped a landed trapezoid back onto its leg (face 1), from where
            # the roll overshot the target face.
            goal = dict(start)
            goal["mount_tilt"] = 0.0
            target = _blend(start, goal, _smooth(t / PHASE_TIME["level"]))
            pos, _ = self._object_pose(obs)
            last = memory["last_com"]
            memory["last_com"] = pos
            speed = 0.0 if last is None else float(np.linalg.norm(pos - last)) / self.dt
            memory["rest"] = memory["rest"] + self.dt if speed < SETTLE_SPEED else 0.0
            if memory["rest"] >= SETTLE_TIME or t > 3.0:
                memory["palm"] = self.palm.new_episode(memory["goal"])
                self._next(memory, "roll", target)
        if phase in ("close", "lift", "turn", "transport"):
            scale = _smooth(t / PHASE_TIME["close"]) if phase == "close" else 1.0
            desired = None
            if phase == "transport":
                desired = memory["transport"].com_at(self._path_length(t))
            hold = dict(target)
            target = self._grip(memory, obs, target, scale, desired)
            if phase == "transport" and self._release_now(memory, obs, t):
                memory["keep_tilt"] = self._keep_tilt(memory)
                self._next(memory, "release", hold)
        if phase == "roll":
            target = self._roll(memory, obs, start)
        memory["hold"] = target
        return self.kin.action_from_ctrl(self.kin.ctrl_from_joints(target))

    def _grip(
        self,
        memory: dict[str, Any],
        obs: FloatArray,
        target: dict[str, float],
        scale: float,
        com_desired_hand: FloatArray | None = None,
    ) -> dict[str, float]:
        """Add the holding torques of eqs. 9-12 to the finger targets: ctrl = q + tau / kp.

        ``com_desired_hand`` is eq. 9's desired position ``u_bar`` in the hand frame (the
        transport path's point); None holds the object where it is (``u_bar = u``). While
        transporting, eq. 10's desired direction is the palm's inward normal and ``v`` the
        outward normal of the face the object will land on (it should land flat).
        """
        blocks = self.layout.blocks
        self.kin.set_joints(obs[blocks["hand_qpos"]], obs[blocks["arm_qpos"]])
        palm_pos, palm_rot = self.layout.palm_pose(obs)
        held: HeldCorners = memory["held"]
        corners = held.update(self.layout.vision(obs), palm_pos, palm_rot)
        pos, rot = estimate_pose(self.prior.tracked_corners, corners)
        com = pos + rot @ self.prism.com
        memory["held_hand"] = (palm_rot.T @ (corners - palm_pos).T).T, palm_rot.T @ (com - palm_pos)
        memory["held_rot"] = palm_rot.T @ rot
        com_desired, v, v_desired = com, rot[:, 1], rot[:, 1]
        if com_desired_hand is not None:
            com_desired = palm_pos + palm_rot @ com_desired_hand
            v = rot @ self._landing_normal(rot, palm_rot)
            v_desired = -palm_rot[:, 1]
        torques = holding_torques(
            self.kin,
            memory["plan"],
            com,
            com_desired,
            v,
            v_desired,
            self.prism.mass,
            self.prism.friction,
            grip=self.grip_force * scale,
        )
        out = dict(target)
        for j, tau in torques.items():
            out[j] = out[j] + tau / self._kp[j]
        return out

    def _face_toward(self, rot: FloatArray, into_palm: FloatArray) -> int:
        """The face of an object of orientation ``rot`` turned most along ``into_palm`` (the
        palm's inward normal, in the frame ``rot`` is given in): the face it would land on."""
        return int(np.argmax(self._normals @ (rot.T @ into_palm)))

    def _landing_normal(self, rot: FloatArray, palm_rot: FloatArray) -> FloatArray:
        """Object-frame outward normal of the face turned most toward the palm."""
        return self._normals[self._face_toward(rot, -palm_rot[:, 1])]

    def held_deviation(self, memory: dict[str, Any]) -> tuple[int, float]:
        """The held object's landing face (the face turned most toward the palm) and the angle
        (rad) about hand x by which the target face is turned past lying flat on the palm,
        toward the next face (positive) or the one before (negative), from the filtered
        vision estimate in the palm frame. (-1, 0.0) before any estimate."""
        rot = memory["held_rot"]
        if rot is None:
            return -1, 0.0
        face = self._face_toward(rot, np.array([0.0, -1.0, 0.0]))  # rot: in the palm frame
        alpha = math.atan2(float(rot[2, 1]), float(rot[1, 1]))
        target = self.prism.resting_orientation(int(memory["palm"]["target"]))
        return face, math.remainder(alpha - target, 2.0 * math.pi)

    def _keep_tilt(self, memory: dict[str, Any]) -> bool:
        """Whether the palm keeps its fingertips-up drop tilt through the landing.

        Only when the held object lands on the target face or the next one and the target face
        is turned toward the next face by more than KEEP_TILT_DEVIATION: the tilt then turns
        it back onto the target face (the star, held about 30-35 deg turned, next to the apex
        between the two faces). Held nearly flat or turned back (the trapezoid about +5 deg,
        the 1 kg cube down to -14 deg) the tilt tipped the landed object back onto the face
        before it, and the palm levels during the fall.
        """
        face, deviation = self.held_deviation(memory)
        target = int(memory["palm"]["target"])
        near = face in (target, (target + 1) % self.prism.n_faces)
        return near and deviation > KEEP_TILT_DEVIATION

    def _path_length(self, t: float) -> float:
        """Length (m) along the transport path the desired centre of mass has reached at ``t``."""
        return TRANSPORT_SPEED * t

    def _plan_transport(
        self, memory: dict[str, Any], obs: FloatArray, start: dict[str, float]
    ) -> None:
        """The transport path (:func:`controllers.transport.plan_transport`) from where the
        grasp holds the object to the drop location, and the palm tilt at the release.

        The drop location is the drop spot's hand (x, z) at the holding height. The grasp's
        fingertip targets (the tight grasp, inside the faces) are carried along with the
        object. Where the fingers' workspace ends the path short, the palm tilts fingertips-up
        so that the object, falling straight down from the path's end, lands nearer the
        spot (:meth:`_drop_tilt`).
        """
        blocks = self.layout.blocks
        self.kin.set_joints(obs[blocks["hand_qpos"]], obs[blocks["arm_qpos"]])
        plan: GraspPlan = memory["plan"]
        fingers = {j: start[j] for f in plan.points for j in FINGER_JOINTS[f]}
        self.kin.set_named(fingers)
        palm_pos, palm_rot = self.kin.palm_pose()
        tips = {f: palm_rot.T @ (self.kin.tip(f) - palm_pos) for f in plan.points}
        corners, com = memory["held_hand"]
        goal = np.array([self.drop_spot[0], com[1], self.drop_spot[1]])
        path = plan_transport(self.kin, tips, fingers, com, goal)
        memory["transport"] = path
        memory["drop_tilt"] = self._drop_tilt(corners, com, path.end)

    def _drop_tilt(self, corners: FloatArray, com: FloatArray, end: FloatArray) -> float:
        """Palm tilt (rad; negative raises the fingertips) at which the object, released at
        the transport path's end and falling straight down, lands with its centre of mass
        above the drop spot.

        The held object's lowest corner is ``gap`` above the palm; tilted by ``-a`` it falls
        ``gap`` along the palm normal and ``gap * tan(a)`` toward the wrist, so
        ``tan(a) = (z_end - z_drop) / gap``, limited to GRASP_DROP_TILT (never toward the
        fingertips).
        """
        gap = max(float(np.min(corners[:, 1])), 1e-3)
        shift = float(end[2]) - self.drop_spot[1]
        return -min(max(math.atan2(shift, gap), 0.0), GRASP_DROP_TILT)

    def _release_now(self, memory: dict[str, Any], obs: FloatArray, t: float) -> bool:
        """The release test of the transport: the object's predicted landing (vision estimate,
        falling straight down from where it is held now) is within TRANSPORT_DROP_TOLERANCE
        of the drop spot, or the time-out: TRANSPORT_TIMEOUT after the path and the tilt.
        """
        corners, com = memory["held_hand"]
        _, palm_rot = self.layout.palm_pose(obs)
        gap = max(float(np.min(corners[:, 1])), 0.0)
        landing = landing_point(com, gap, palm_rot.T @ np.array([0.0, 0.0, -1.0]))
        memory["landing"] = landing
        if reached_drop(landing, self.drop_spot, TRANSPORT_DROP_TOLERANCE):
            memory["released_by"] = "reached"
            return True
        path: TransportPath = memory["transport"]
        done = max(path.length / TRANSPORT_SPEED, PHASE_TIME["transport"])
        if t >= done + TRANSPORT_TIMEOUT:
            memory["released_by"] = "timeout"
            memory["slide"] = palm_rot @ release_slide(landing, self.drop_spot)
            return True
        return False

    def _settled(self, memory: dict[str, Any], tracker: Any, target: int) -> bool:
        """Whether the object has rested on the target face for SETTLED_TIME (vision only).

        Rest is judged as the palm expert judges a stall: estimated speed below STALL_SPEED
        raised by the vision noise's own speed. Once settled it stays so until the palm
        expert logs another cycle (straightening the fingers may jostle the object a little).
        """
        cycles = len(memory["palm"]["log"])
        if memory.get("settled_at") == cycles:
            return True  # stays over until the palm expert starts another cycle
        state = tracker.state
        if state is None or tracker.base_face != target or state.resting_face != target:
            memory["still"] = 0.0
            return False
        speed = float(np.linalg.norm(state.velocity))
        if speed < STALL_SPEED + STALL_NOISE * tracker.speed_noise:
            memory["still"] = memory.get("still", 0.0) + self.palm.dt
        else:
            memory["still"] = 0.0
        if memory["still"] >= SETTLED_TIME:
            memory["settled_at"] = cycles
            return True
        return False

    def _roll(self, memory: dict[str, Any], obs: FloatArray, start: dict[str, float]) -> dict:
        palm = memory["palm"]
        theta = self.palm.tilt(palm, obs)
        target = dict(start)
        target["mount_tilt"] = theta
        tracker = palm["tracker"]
        if self.corrections and self._settled(memory, tracker, palm["target"]):
            # On the target face and still: the corrections are over. Bent or pushing fingers
            # would keep touching the object (it would count as held, never as resting).
            memory["bend"] = 0.0
            memory["push"] = None
        elif self.corrections:
            log = palm["log"]
            if log:
                _, event, theta = log[-1]
                face = event.landing_face
                last = not event.first and not event.backward and face == palm["target"]
                # Overshoot: eqs. 1-3 at the stopping tilt still carry the object over the
                # next apex (E1 > 0). The bend answers the cycle under way: a restart or a new
                # cycle straightens the fingers again (bent, they wall the object in).
                carried = -math.inf
                if last:
                    prism = self.palm.prism
                    carried = energy_after_cycle(
                        max(event.energy, 0.0),
                        prism.cycle_geometry(face),
                        theta,
                        self.palm.epsilon_estimate(palm, face),
                        prism.mass,
                        GRAVITY,
                    )
                memory["bend"] = overshoot_bend(carried, last)
            for f in ("FF", "MF", "RF", "LF"):
                target[f"{f}J3"] = start.get(f"{f}J3", 0.0) + memory["bend"]
            state = tracker.state
            if state is not None:
                rot_in_hand = state.palm_rot.T @ state.rot
                corners = (
                    state.palm_rot.T
                    @ (self.layout.vision(obs) - obs[self.layout.blocks["palm_pos"]]).T
                ).T
                choice = correction_finger(deviation_about_y(rot_in_hand), corners)
                if choice is not None:
                    finger, _ = choice
                    target[f"{finger}J3"] = target[f"{finger}J3"] + PUSH_ANGLE
                    memory["push"] = finger
        return target


def _blend(a: dict[str, float], b: dict[str, float], s: float) -> dict[str, float]:
    return {k: a[k] + s * (b.get(k, a[k]) - a[k]) for k in a}
