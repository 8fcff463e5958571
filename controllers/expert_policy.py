"""The paper's whole controller as one scripted policy: grasp, turn, release, roll, correct.

:class:`ExpertPolicy` picks a prism off the table with the palm-down hand, turns palm-up,
drops the object on the palm and rolls it to the target face with the palm expert's tilt,
the fingers correcting its overshoot and deviation (paper Sections IV and V). It is a state
machine over the :class:`Phase` members, in this order:

1. ``YAW`` -- the palm-down hand turns so that its x-axis runs along the object's joining
   edges; the object's corners are averaged meanwhile and the grasp is planned from them
   (:func:`controllers.grasp.plan_grasp`: the thumb on one face, the middle and ring
   fingers on the opposing one).
2. ``APPROACH`` (the open pre-grasp above the planned pose), ``DESCEND``, ``CLOSE`` (the
   fingers close on the faces and the holding torques of eqs. 9-12 ramp up), ``LIFT``,
   ``TURN`` (180 degrees about the forearm, to palm-up).
3. ``TRANSPORT`` -- the drop spot is planned from the roll that follows
   (:func:`controllers.drop_plan.plan_drop_spot`: nearer the fingertips before a roll toward
   the wrist); eq. 9's desired centre of mass moves along a hand-frame path toward it
   (:mod:`controllers.transport`), eq. 10 turns the face the object will land on
   toward the palm, and the palm tilts fingertips-up; the fingers release the object as soon
   as its predicted landing is within the config's ``drop_tolerance`` of the drop spot, or
   after the time-out.
4. ``RELEASE`` -- the four fingers straighten at once and the thumb's base swings away while
   the hand slides along its palm plane by what the transport left over; the palm levels
   during the fall unless the held object is turned toward the next face
   (:meth:`ExpertPolicy.keeps_tilt`).
5. ``SETTLE`` -- the palm levels until the object rests on it; when the object is seen
   wholly before the knuckle line as it lands, the four fingers rise at their knuckles
   (J3), a wall against which an object that rolls on from its landing rolls back onto
   the palm.
6. ``ALIGN`` -- the four fingers' knuckle joints lie flat again, and the middle and ring
   fingers' side joints J4, splayed apart by the grasp,
   return to straight, so that the straight fingers beyond the knuckles make one support
   again (splayed, they left a gap under the hand's middle into which an object rolled over
   the knuckles sank and tumbled off sideways), and the thumb lies down flat in the palm
   plane (raised, it touched an object rolled toward the wrist, which then counted as held).
7. ``ROLL`` -- the palm expert's tilt each contact cycle
   (:class:`controllers.palm_policies.PalmExpert`; :class:`ShortestRollExpert` starts the
   roll in the direction over the fewest faces that fits the hand), with the finger corrections
   (:mod:`controllers.finger_corrections`) until the object rests on the target face. Among
   them the cup (:meth:`ExpertPolicy.cup_bend`): on each leg toward the fingertips whose
   target lies before the fingers' middle joints, the four fingers curl there, and an object
   that rolls on past the target stops against them instead of running off the fingertips;
   they straighten once it has come to rest.

``REGRASP`` -- when the object is seen still on the table at the end of ``LIFT`` (the grasp
   did not lift it), or back on it during ``TURN`` or ``TRANSPORT`` (it fell out), the hand
   opens, rises and turns palm-down again, and the episode starts over at ``YAW``, which
   turns the hand's x axis along the object's as seen (a fallen object may lie turned about
   the vertical): the object's pose is averaged anew and the grasp planned from it. Only
   while the new lift can end before GraspRoll-v0's table time limit (the config's
   ``regrasp_deadline``), at most ``max_regrasps`` times (:meth:`ExpertPolicy.can_regrasp`).

Each phase has one handler method: it reads the observation and the episode's state
(:class:`ExpertEpisode`), returns the joint targets to command and the next phase
(:class:`PhaseStep`), and :meth:`ExpertPolicy.decide` calls the one of the present phase.
The tuning is :class:`controllers.expert_config.ExpertConfig`. On PalmRoll-v0 the episode
starts at ``ROLL``; in PalmRoll-v0's default ``action_mode="tilt"`` (a one-number action) it
acts through ``env.unwrapped.tilt_action``: the palm expert's tilt alone, without the finger
corrections, which that mode cannot command. What the tuning came from:
``docs/notes/full_expert.md``.

It follows stable-baselines3's ``predict`` contract on single or batched observations, reads
only the observations and ``env.unwrapped.prior`` (plus the control period, the drop spot
argument and, on PalmRoll, the action map ``tilt_action``), and acts through the full-mode
action (or, in tilt mode, the tilt action).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from controllers.cycle_tracking import CycleTracker
from controllers.drop_plan import DropPlan, plan_drop_spot, shortest_roll
from controllers.env_view import roll_env_view
from controllers.episode_batch import EpisodePolicy
from controllers.expert_config import DEFAULT_EXPERT_CONFIG, ExpertConfig
from controllers.finger_corrections import (
    PUSH_ANGLE,
    correction_finger,
    cup_fits,
    deviation_about_y,
    over_fingers,
    overshoot_bend,
)
from controllers.grasp import GraspPlan, NoGraspError, grasp_pairs, holding_torques, plan_grasp
from controllers.hand_kinematics import FINGER_JOINTS, HandKinematics
from controllers.palm_policies import PalmExpert, TiltEpisode, seems_still
from controllers.palm_tilt import energy_after_cycle
from controllers.transport import (
    TransportPath,
    landing_point,
    plan_transport,
    reached_drop,
    release_slide,
)
from controllers.vision_filter import CornerAverage, HeldCorners
from palm_roll_env.constants import ARM_JOINTS, FINGERS, GRAVITY, HAND_JOINTS, TABLE_TOP_Z
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.roll_plan import RollDirection
from palm_roll_env.vision import PoseEstimator

__all__ = [
    "ExpertEpisode",
    "ExpertPolicy",
    "Phase",
    "PhaseStep",
    "ReleaseCause",
    "ShortestRollExpert",
]

FloatArray = NDArray[np.float64]
Joints = dict[str, float]

_ARM = {j: i for i, j in enumerate(ARM_JOINTS)}


def _four_fingers(numbers: str) -> tuple[str, ...]:
    """The first, middle, ring and little fingers' joints J<n>, n in ``numbers``."""
    return tuple(j for j in HAND_JOINTS if j[:2] in FINGERS[:4] and j[-1] in numbers)


#: The four fingers' flexion joints J1-J3, straightened at the release.
_FINGER_FLEXION = _four_fingers("123")
#: The thumb's joints: laid flat in the palm plane (as PalmRoll-v0 starts) once the object rests.
_THUMB = tuple(j for j in HAND_JOINTS if j.startswith("TH"))
#: The four fingers' side joints J4 (the grasp splays the middle and ring fingers' apart).
_SIDE_JOINTS = _four_fingers("4")
#: The four fingers' middle joints J2: curled as a cup while the object rolls.
_MIDDLE_JOINTS = _four_fingers("2")
#: The four fingers' knuckle joints J3: raised as a wall while the dropped object settles.
_KNUCKLES = _four_fingers("3")


class Phase(str, Enum):
    """The phases of the full expert, in the order they run (module docstring)."""

    YAW = "yaw"
    APPROACH = "approach"
    DESCEND = "descend"
    CLOSE = "close"
    LIFT = "lift"
    TURN = "turn"
    TRANSPORT = "transport"
    RELEASE = "release"
    SETTLE = "settle"
    ALIGN = "align"
    ROLL = "roll"
    #: Not in the order: entered from LIFT, TURN or TRANSPORT when the object is seen on the
    #: table; it leads back to YAW.
    REGRASP = "regrasp"


class ReleaseCause(str, Enum):
    """Why the transport released the object."""

    #: The predicted landing was within the config's ``drop_tolerance`` of the drop spot.
    REACHED = "reached"
    #: The transport's time-out; the hand slides during the release to make up the rest.
    TIMEOUT = "timeout"


@dataclass
class RollCup:
    """The fingers' cup over one leg of the roll (:meth:`ExpertPolicy.cup_bend`).

    A leg begins with each first cycle the palm expert logs (the roll's start and every
    restart).

    Attributes:
        legs: The palm expert's first cycles counted so far (a new one starts a new leg).
        up: Whether the cup stands in this leg (None: not decided yet).
        face: The face the object was seen resting on as the leg began.
        still: Time (s) the object has been seen still after leaving that face.
        lowering: Time (s) since the cup began to lower (None: it has not).
    """

    legs: int = 0
    up: bool | None = None
    face: int = -1
    still: float = 0.0
    lowering: float | None = None


@dataclass
class ExpertEpisode:
    """The state of one episode of :class:`ExpertPolicy` (hand frame: shared/DESIGN.md).

    Attributes:
        phase: The present phase.
        t: Time (s) since the present phase began.
        start: Joint targets (arm-mount and hand joint names, rad or m) at the present
            phase's start: the scripted phases blend from them.
        targets: The joint targets commanded last.
        goal: The episode's desired goal (the target face's (cos, sin)).
        palm: The palm expert's episode (:class:`~controllers.palm_policies.TiltEpisode`); renewed
            when the object has settled on the palm.
        table: Running mean of the corners of the object on the table (``YAW``).
        held: Filter of the held object's corners in the palm frame.
        plan: The grasp, planned at the end of ``YAW``.
        held_corners: Hand-frame filtered corners of the held object (last grip step).
        held_com: Hand-frame centre of mass of the held object (last grip step).
        held_rot: The held object's orientation in the palm frame (last grip step).
        drop_spot: Hand (x, z) of the drop spot (m): GraspRoll-v0's ``drop_spot`` argument,
            else, with ``config.plan_drop_spot`` (the default), planned at the first
            ``TRANSPORT`` step from the roll that follows
            (:func:`controllers.drop_plan.plan_drop_spot`), else the config's.
        drop_plan: That plan (None: the spot was given, or not planned yet).
        transport: The transport path, planned at the first ``TRANSPORT`` step.
        drop_tilt: Palm tilt (rad) of the transport (negative raises the fingertips).
        landing: Predicted hand (x, z) landing of the held object (last transport step).
        released_by: Why the transport released the object (None before).
        slide: Hand-frame slide (m) of the hand during the release.
        keep_tilt: Whether the palm keeps its drop tilt through the landing.
        rest: Time (s) the dropped object has been seen still in ``SETTLE``.
        wall: Whether the fingers rise as a wall in ``SETTLE`` (decided at its first step:
            the object seen wholly before the knuckle line); None before.
        settle_tracker: The tracker whose velocity estimate ``SETTLE`` judges rest by
            (:func:`controllers.palm_policies.seems_still`); None before its first step.
        bend: Overshoot bend (rad) of the four fingers' J3 while rolling.
        push: The finger pushing against a deviation while rolling (None: none).
        still: Time (s) the object has rested on the target face while rolling.
        settled_at: The palm expert's cycle count when the object was judged settled on the
            target face (the corrections stay off until another cycle starts); None before.
        clock: Time (s) since the episode began.
        home: The joint targets at the episode's start (the open, palm-down hand), to which
            ``REGRASP`` opens the hand.
        regrasps: How many times the episode has regrasped.
        failed_pairs: The (finger, thumb) faces of the grasps that did not hold; a regrasp
            takes another pair while one fits (:func:`controllers.grasp.choose_grasp_faces`).
        seen_on_table: Time (s) the object has been seen on the table in a row, in ``TURN``
            and ``TRANSPORT``.
        gave_up: A regrasp found no grasp: the hand stays where it is.
        yaw_goal: The mount yaw (rad) ``YAW`` turns to: None is pi (the table's start, the
            joining edges along world y); a regrasp's ``YAW`` sets it at its first step from
            the object's seen pose (:meth:`ExpertPolicy.yaw_along_edges`).
        cup: The fingers' cup while rolling (:meth:`ExpertPolicy.cup_bend`).
    """

    phase: Phase
    start: Joints
    goal: FloatArray
    palm: TiltEpisode
    t: float = 0.0
    targets: Joints = field(default_factory=dict)
    table: CornerAverage = field(default_factory=CornerAverage)
    held: HeldCorners = field(default_factory=HeldCorners)
    plan: GraspPlan | None = None
    drop_spot: tuple[float, float] = DEFAULT_EXPERT_CONFIG.drop_spot
    drop_plan: DropPlan | None = None
    held_corners: FloatArray | None = None
    held_com: FloatArray | None = None
    held_rot: FloatArray | None = None
    transport: TransportPath | None = None
    drop_tilt: float = 0.0
    landing: FloatArray | None = None
    released_by: ReleaseCause | None = None
    slide: FloatArray = field(default_factory=lambda: np.zeros(3))
    keep_tilt: bool = True
    rest: float = 0.0
    wall: bool | None = None
    settle_tracker: CycleTracker | None = None
    bend: float = 0.0
    push: str | None = None
    still: float = 0.0
    settled_at: int | None = None
    clock: float = 0.0
    home: Joints = field(default_factory=dict)
    regrasps: int = 0
    failed_pairs: list[tuple[int, int]] = field(default_factory=list)
    seen_on_table: float = 0.0
    gave_up: bool = False
    yaw_goal: float | None = None
    cup: RollCup = field(default_factory=RollCup)

    def enter(self, phase: Phase, start: Mapping[str, float]) -> None:
        """Begin ``phase`` at time 0, its blends starting from the joint targets ``start``."""
        self.phase = phase
        self.t = 0.0
        self.start = dict(start)

    def forget_grasp(self, held_gain: float) -> None:
        """Drop what the last grasp knew (its plan, the filters, the transport) for a new
        one, keeping its pair of faces among those that did not hold; the regrasp count goes
        up by one."""
        if self.plan is not None:
            self.failed_pairs.append(self.plan.faces)
        self.table = CornerAverage()
        self.held = HeldCorners(held_gain)
        self.plan = None
        self.held_corners = None
        self.held_com = None
        self.held_rot = None
        self.transport = None
        self.drop_plan = None
        self.landing = None
        self.released_by = None
        self.seen_on_table = 0.0
        self.yaw_goal = None
        self.regrasps += 1


@dataclass(frozen=True)
class PhaseStep:
    """What a phase handler decides for one control step.

    Attributes:
        targets: Joint targets to command now (every arm-mount and hand joint).
        next_phase: The phase the next step runs; None stays in the present one.
        next_start: Joint targets the next phase's blends start from (None: ``targets``);
            the gripping phases start the next one from their targets without the holding
            torques' offsets.
    """

    targets: Joints
    next_phase: Phase | None = None
    next_start: Joints | None = None


class ShortestRollExpert(PalmExpert):
    """The palm expert that starts each roll in the direction over the fewest faces.

    :meth:`roll_direction` without a preferred direction (the plan at a roll's start) takes
    :func:`controllers.drop_plan.shortest_roll`: of the directions that fit the hand, the one
    over fewer faces, forward on a tie; the drop spot is planned for the same roll. A restart
    during the roll (given a preferred direction) and a start from which no direction fits
    keep :class:`~controllers.palm_policies.PalmExpert`'s rule. On the catalogue's prisms
    both rules choose alike from every landing face and spot in the drop's reach.
    """

    def roll_direction(
        self,
        face: int,
        target: int,
        spot: tuple[float, float] | None = None,
        prefer: int | None = None,
    ) -> int:
        """+1 toward the fingertips, -1 toward the wrist (see the class docstring)."""
        if prefer is None and face != target:
            try:
                plan = shortest_roll(self.prism, face, target, spot)
            except ValueError:  # a spot the plan refuses: the palm expert's tip test
                plan = None
            if plan is not None and plan.reachable:
                return plan.direction.sign
        return super().roll_direction(face, target, spot, prefer)


def _smooth(s: float) -> float:
    """Smooth 0..1 ramp (cubic)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _blend(a: Mapping[str, float], b: Mapping[str, float], s: float) -> Joints:
    return {k: a[k] + s * (b.get(k, a[k]) - a[k]) for k in a}


class ExpertPolicy(EpisodePolicy[ExpertEpisode]):
    """Grasp, turn, drop and roll: the paper's expert over all phases.

    Args:
        env: The environment (GraspRoll-v0 or PalmRoll-v0, wrapped or not). In
            ``action_mode="tilt"`` (PalmRoll-v0's default) only the roll is possible: the
            policy commands the palm tilt and the fingers hold their pose.
        corrections: Whether the fingers correct overshoot and deviation while rolling
            (full action mode only).
        epsilon: Impact coefficient model of the palm expert (see PalmExpert).
        grip_force: Force scale (N) of the grasp's squeeze while the object is held
            (``CLOSE`` to ``TRANSPORT``): the ``grip`` of
            :func:`controllers.grasp.holding_torques`, the weight eq. 11 gives to contact
            forces along the contact normals on top of the wrench that carries the object
            (eqs. 9-10 plus its weight); it ramps from 0 during ``CLOSE``. On the rough 1 kg
            cube of Fig. 8, 12, 20 and 30 N let it turn in the grasp alike
            (``docs/notes/full_expert.md``).
        config: The expert's tuning (default :data:`DEFAULT_EXPERT_CONFIG`).

    Raises:
        ValueError: The environment's action is neither the full action (one entry per
            actuator) nor the one-number tilt action.

    :meth:`predict` raises :class:`controllers.grasp.NoGraspError` (a ``ValueError`` naming
    the prism's widths and the thumb-finger span) when a palm-down episode starts with a
    prism no two opposing faces of which fit the span, or, at the end of ``YAW``, when no
    pair that does lies across the hand as the object rests on the table (after a regrasp
    it gives up instead: the hand stays where it is).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        corrections: bool = True,
        epsilon: str | float | Sequence[float] = "online",
        grip_force: float = 12.0,
        config: ExpertConfig = DEFAULT_EXPERT_CONFIG,
    ) -> None:
        super().__init__()
        base = roll_env_view(env)
        self.config = config
        self.prior = base.prior
        self.prism = self.prior.prism
        #: Object-frame outward normals of the faces (rolling order).
        self._normals = np.array([[0.0, f.normal[0], f.normal[1]] for f in self.prism.faces])
        self.dt = float(base.dt)
        self.corrections = corrections
        self.layout = ObservationLayout(len(self.prior.tracked_corners))
        #: The rigid fit of the prior's tracked corners (the object's pose from the vision).
        self._pose = PoseEstimator(self.prior.tracked_corners)
        self.kin = HandKinematics()
        self.palm = ShortestRollExpert(env, epsilon=epsilon)
        self.grip_force = grip_force
        self._kp = dict(zip(self.kin.actuated_joints, self.kin.kp.tolist(), strict=True))
        spot = getattr(base, "drop_spot", None)
        #: The drop spot given (GraspRoll-v0's ``drop_spot``), else the config's default.
        self.drop_spot: tuple[float, float] = tuple(config.drop_spot if spot is None else spot)
        #: Whether each episode plans its drop spot from the roll that follows (no spot given
        #: and ``config.plan_drop_spot``).
        self.plans_drop = spot is None and config.plan_drop_spot
        shape = tuple(base.action_space.shape or ())
        n_full = len(self.kin.ctrl_mid)
        if shape not in ((n_full,), (1,)):
            raise ValueError(
                f"ExpertPolicy needs action_mode='full' (action shape ({n_full},)) or, on "
                f"PalmRoll-v0, action_mode='tilt' (shape (1,)); this environment takes {shape}"
            )
        #: Tilt mode: the one-number action of ``env.unwrapped.tilt_action``; roll only.
        self._tilt_only = shape == (1,)
        self._action_width = shape[0]
        self._tilt_action = base.tilt_action if self._tilt_only else None
        self._handlers: dict[Phase, Callable[[ExpertEpisode, FloatArray], PhaseStep]] = {
            Phase.YAW: self._yaw,
            Phase.APPROACH: self._approach,
            Phase.DESCEND: self._descend,
            Phase.CLOSE: self._close,
            Phase.LIFT: self._lift,
            Phase.TURN: self._turn,
            Phase.TRANSPORT: self._transport,
            Phase.RELEASE: self._release,
            Phase.SETTLE: self._settle,
            Phase.ALIGN: self._align,
            Phase.ROLL: self._roll,
            Phase.REGRASP: self._regrasp,
        }

    # --- the SB3 contract (EpisodePolicy) -------------------------------------------------
    def _start_episode(self, observation: FloatArray, desired_goal: FloatArray) -> ExpertEpisode:
        return self.new_episode(observation, desired_goal)

    def _act(self, episode: ExpertEpisode, obs: FloatArray) -> NDArray[np.float32]:
        """One environment's action: every actuator's target, or the tilt alone in tilt mode."""
        return self._tilt_act(episode, obs) if self._tilt_only else self._full_act(episode, obs)

    def phase(self, index: int = 0) -> Phase | None:
        """The present phase of environment ``index`` (None before its first step)."""
        episode = self.episode(index)
        return None if episode is None else episode.phase

    def new_episode(self, observation: FloatArray, goal: FloatArray) -> ExpertEpisode:
        """The state of a new episode starting at ``observation`` (one, not a batch), whose
        desired goal is ``goal``: ``YAW`` on the palm-down hand (GraspRoll), ``ROLL`` on the
        palm-up one (PalmRoll).

        Raises:
            NoGraspError: Palm-down, and no two opposing faces of the prism fit the
                thumb-finger span (``config.grasp_span``).
        """
        blocks = self.layout.blocks
        arm = observation[blocks["arm_qpos"]].copy()
        hand = observation[blocks["hand_qpos"]].copy()
        joints = dict(zip(ARM_JOINTS, arm.tolist(), strict=True))
        joints.update(zip(HAND_JOINTS, hand.tolist(), strict=True))
        palm_down = abs(arm[_ARM["mount_roll"]]) > 0.5 * math.pi
        if palm_down:
            pairs = grasp_pairs(self.prism, span=self.config.grasp_span)
            if all(p.rejection is not None for p in pairs):
                raise NoGraspError(self.prism, pairs, self.config.grasp_span)
        return ExpertEpisode(
            phase=Phase.YAW if palm_down else Phase.ROLL,
            start=joints,
            targets=dict(joints),
            home=dict(joints),
            goal=goal.copy(),
            palm=self.palm.new_episode(goal),
            held=HeldCorners(self.config.held_gain),
            drop_spot=self.drop_spot,
        )

    # --- the state machine -----------------------------------------------------------------
    def decide(self, episode: ExpertEpisode, observation: FloatArray) -> PhaseStep:
        """The step of the present phase's handler: its joint targets and the next phase.

        It updates what the phase keeps in ``episode`` (the grasp plan, the filters, the
        transport, ...) but neither advances its clock nor enters the next phase
        (:meth:`predict` does both).
        """
        return self._handlers[episode.phase](episode, observation)

    def _full_act(self, episode: ExpertEpisode, obs: FloatArray) -> NDArray[np.float32]:
        episode.t += self.dt
        episode.clock += self.dt
        step = self.decide(episode, obs)
        if step.next_phase is not None:
            start = step.targets if step.next_start is None else step.next_start
            episode.enter(step.next_phase, start)
        episode.targets = step.targets
        return self.kin.action_from_ctrl(self.kin.ctrl_from_joints(step.targets))

    def _tilt_act(self, episode: ExpertEpisode, obs: FloatArray) -> NDArray[np.float32]:
        """Tilt mode: the palm expert's tilt as the one-number action (the fingers hold)."""
        if episode.phase is not Phase.ROLL:
            raise ValueError(
                "ExpertPolicy in action_mode='tilt' can only roll an object on the palm-up "
                "hand (PalmRoll-v0); the grasp needs action_mode='full'"
            )
        episode.t += self.dt
        return self._tilt_action(self.palm.tilt(episode.palm, obs))  # type: ignore[misc]

    def _object_pose(self, obs: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self._pose.pose(self.layout.vision(obs))

    def _corners_in_hand(self, obs: FloatArray) -> FloatArray:
        """The vision's corners (k, 3) in the hand frame."""
        palm_pos, palm_rot = self.layout.palm_pose(obs)
        return (palm_rot.T @ (self.layout.vision(obs) - palm_pos).T).T

    def _yaw(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Turn the palm-down hand about the vertical; at the end plan the grasp from the
        corners averaged meanwhile (the object rests on the table)."""
        if ep.yaw_goal is None and ep.regrasps > 0:
            ep.yaw_goal = self.yaw_along_edges(obs)
        yaw = math.pi if ep.yaw_goal is None else ep.yaw_goal
        goal = {**ep.start, "mount_yaw": yaw}
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.yaw_time))
        ep.table.add(self.layout.vision(obs))
        if ep.t < self.config.yaw_time or ep.gave_up:
            return PhaseStep(target)
        pos, rot = self._pose.pose(ep.table.mean())
        arm = np.array([target[j] for j in ARM_JOINTS])
        cfg = self.config
        if ep.regrasps > 0 and abs(float(rot[2, 0])) > math.sin(cfg.regrasp_edge_tilt):
            ep.gave_up = True  # fallen onto an end face: no grasp keeps the edges along hand x
            return PhaseStep(target)
        try:
            ep.plan = plan_grasp(
                self.kin,
                self.prism,
                pos,
                rot,
                arm,
                squeeze=cfg.grasp_squeeze,
                thumb_squeeze=cfg.thumb_squeeze,
                depth=cfg.grasp_depth,
                span=cfg.grasp_span,
                avoid=ep.failed_pairs,
            )
        except NoGraspError:
            if ep.regrasps == 0:
                raise
            ep.gave_up = True  # fallen onto a face no grasp fits: nothing more to do
            return PhaseStep(target)
        return PhaseStep(target, Phase.APPROACH)

    def _toward_grasp(self, ep: ExpertEpisode, goal: Mapping[str, float], time: float) -> Joints:
        """The blend from the phase's start to the hand pose ``goal`` over ``time`` (s)."""
        return _blend(ep.start, {**ep.start, **goal}, _smooth(ep.t / time))

    def _planned(self, ep: ExpertEpisode) -> GraspPlan:
        if ep.plan is None:
            raise ValueError(f"phase {ep.phase.value!r} needs the grasp plan of the yaw phase")
        return ep.plan

    def _approach(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Move to the open pre-grasp, ``approach_height`` above the planned pose."""
        goal = dict(self._planned(ep).open_joints)
        goal["mount_z"] += self.config.approach_height
        target = self._toward_grasp(ep, goal, self.config.approach_time)
        done = ep.t >= self.config.approach_time
        return PhaseStep(target, Phase.DESCEND if done else None)

    def _descend(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Lower the open hand onto the planned pose."""
        target = self._toward_grasp(ep, self._planned(ep).open_joints, self.config.descend_time)
        done = ep.t >= self.config.descend_time
        return PhaseStep(target, Phase.CLOSE if done else None)

    def _close(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Close the fingers onto the faces, the holding torques ramping up meanwhile."""
        time = self.config.close_time
        target = self._toward_grasp(ep, self._planned(ep).joints, time)
        gripped = self._grip(ep, obs, target, _smooth(ep.t / time))
        return PhaseStep(gripped, Phase.LIFT if ep.t >= time else None, target)

    def _lift(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Lift the held object ``lift_height`` off the table."""
        goal = {**ep.start, "mount_z": ep.start["mount_z"] + self.config.lift_height}
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.lift_time))
        done = ep.t >= self.config.lift_time
        gripped = self._grip(ep, obs, target, 1.0)
        if not done:
            return PhaseStep(gripped)
        lifted = not self.seen_on_table(obs)
        after = Phase.TURN if lifted or not self.can_regrasp(ep) else Phase.REGRASP
        return PhaseStep(gripped, after, target)

    def _turn(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Turn the hand palm-up (mount roll to 0) holding the object."""
        goal = {**ep.start, "mount_roll": 0.0}
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.turn_time))
        done = ep.t >= self.config.turn_time
        gripped = self._grip(ep, obs, target, 1.0)
        if self._fallen(ep, obs):
            return PhaseStep(gripped, Phase.REGRASP, target)
        return PhaseStep(gripped, Phase.TRANSPORT if done else None, target)

    def _transport(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Carry the object along the transport path (planned at the first step) while the
        palm tilts to the drop tilt; release at the drop location or the time-out."""
        path = self._plan_transport(ep, obs) if ep.transport is None else ep.transport
        goal = {**ep.start, "mount_tilt": ep.drop_tilt}
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.transport_time))
        length = self._path_length(ep.t)
        target.update(path.joints_at(length))
        gripped = self._grip(ep, obs, target, 1.0, path.com_at(length))
        if self._fallen(ep, obs):
            return PhaseStep(gripped, Phase.REGRASP, target)
        if not self._release_now(ep, obs, path):
            return PhaseStep(gripped)
        ep.keep_tilt = self.keeps_tilt(ep)
        return PhaseStep(gripped, Phase.RELEASE, target)

    def _release(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Straighten the four fingers at once and swing the thumb's base away, the side
        joints J4 staying put, while the hand slides along its palm plane by the release
        slide; the palm levels meanwhile unless it keeps its tilt (:meth:`keeps_tilt`)."""
        goal = dict(ep.start)
        for j in _FINGER_FLEXION:
            goal[j] = 0.0
        goal["THJ5"] = self.config.thumb_release
        if not ep.keep_tilt:
            goal["mount_tilt"] = 0.0
        for j, d in zip(("mount_x", "mount_y", "mount_z"), ep.slide, strict=True):
            goal[j] = ep.start[j] + float(d)
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.release_time))
        done = ep.t >= self.config.release_time
        return PhaseStep(target, Phase.SETTLE if done else None)

    def _regrasp(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Open the hand (its joints back to the episode's start), rise by the config's
        ``regrasp_rise`` and turn palm-down level again (:meth:`regrasp_time`); then forget
        the grasp and start over at ``YAW``."""
        cfg = self.config
        goal = {**ep.start, **{j: ep.home[j] for j in HAND_JOINTS}}
        goal.update(
            mount_roll=ep.home["mount_roll"],
            mount_tilt=ep.home["mount_tilt"],
            mount_z=ep.start["mount_z"] + cfg.regrasp_rise,
        )
        time = self.regrasp_time(ep.start["mount_roll"], ep.home["mount_roll"])
        target = _blend(ep.start, goal, _smooth(ep.t / time))
        if ep.t < time:
            return PhaseStep(target)
        ep.forget_grasp(cfg.held_gain)
        return PhaseStep(target, Phase.YAW)

    def yaw_along_edges(self, obs: FloatArray) -> float:
        """The mount yaw (rad) that turns the palm-down hand's x axis along the object's x
        axis as seen (its joining edges, the same way round: the palm expert tracks the
        faces in the object's order, and the grasp's x-alignment too). A fallen object may
        lie turned about the vertical. The turn from the observed mount yaw is the shortest;
        one that would pass the joint's range by less than the config's
        ``regrasp_yaw_slack`` stops at the range's end, a longer one goes round the other
        way; one smaller than ``regrasp_yaw_deadband`` is not made (the present yaw)."""
        _, rot = self._object_pose(obs)
        _, palm_rot = self.layout.palm_pose(obs)
        yaw = float(obs[self.layout.blocks["arm_qpos"]][_ARM["mount_yaw"]])
        edge, hand_x = rot[:, 0], palm_rot[:, 0]
        turn = math.atan2(float(edge[1]), float(edge[0])) - math.atan2(
            float(hand_x[1]), float(hand_x[0])
        )
        turn = math.remainder(turn, 2.0 * math.pi)
        if abs(turn) < self.config.regrasp_yaw_deadband:
            return yaw  # turned less than the noise of one reading: as the first grasp
        return self.yaw_goal(yaw, turn, self.config.regrasp_yaw_slack)

    @staticmethod
    def yaw_goal(yaw: float, turn: float, slack: float) -> float:
        """The mount yaw within its range (+-pi) that turns the hand by ``turn`` (rad, taken
        the short way round) from ``yaw``: at the range's end when the turn passes it by at
        most ``slack``, else the same orientation reached the other way round."""
        goal = yaw + math.remainder(turn, 2.0 * math.pi)
        limit = math.pi
        if abs(goal) <= limit:
            return goal
        if abs(goal) - limit <= slack:
            return math.copysign(limit, goal)
        return goal - math.copysign(2.0 * math.pi, goal)

    def regrasp_time(self, roll: float, home_roll: float) -> float:
        """Duration (s) of ``REGRASP`` from a hand at mount roll ``roll`` back to the
        palm-down ``home_roll``: the config's ``regrasp_time``, plus ``turn_time`` in
        proportion to the roll back (a whole turn for a palm-up hand)."""
        cfg = self.config
        return cfg.regrasp_time + cfg.turn_time * abs(roll - home_roll) / math.pi

    def seen_on_table(self, obs: FloatArray) -> bool:
        """Whether the object is seen on the table: the lowest corner of the pose fitted to
        the vision's corners is less than the config's ``table_clearance`` above the table
        top."""
        pos, rot = self._object_pose(obs)
        lowest = float(np.min((self.prism.vertices3d() @ rot.T + pos)[:, 2]))
        return lowest < TABLE_TOP_Z + self.config.table_clearance

    def can_regrasp(self, ep: ExpertEpisode) -> bool:
        """Whether the episode may regrasp now: fewer than ``max_regrasps`` so far, and the
        regrasp, a new ``YAW`` and the grasp up to the end of its ``LIFT`` would be over by
        the config's ``regrasp_deadline`` (GraspRoll-v0 fails an object that still touches
        the table after 10 s)."""
        cfg = self.config
        if ep.regrasps >= cfg.max_regrasps or not ep.home:
            return False
        phases = (cfg.yaw_time, cfg.approach_time, cfg.descend_time, cfg.close_time)
        roll = ep.targets.get("mount_roll", ep.home["mount_roll"])
        needed = self.regrasp_time(roll, ep.home["mount_roll"]) + sum(phases) + cfg.lift_time
        return ep.clock + needed <= cfg.regrasp_deadline

    def _fallen(self, ep: ExpertEpisode, obs: FloatArray) -> bool:
        """``TURN`` and ``TRANSPORT``: whether the object has been seen on the table for the
        config's ``table_seen_time`` in a row and the episode may regrasp."""
        if self.seen_on_table(obs):
            ep.seen_on_table += self.dt
        else:
            ep.seen_on_table = 0.0
        seen = ep.seen_on_table + 1e-9 >= self.config.table_seen_time  # sums of dt round down
        return seen and self.can_regrasp(ep)

    def _settle(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Level the palm (if it kept its tilt through the landing) until the object has been
        seen still for ``settle_time`` (or ``settle_timeout``); then the fingers align.

        Still is the palm expert's stall test (:func:`controllers.palm_policies.seems_still`
        at ``settle_speed``) on a tracker of its own: under vision noise its velocity is
        differenced over a window and the noise's own speed allowed (one reading's speed at
        5 mm is about 0.7 m/s, which ran every noisy settle to its time-out).

        When the object is seen wholly before the knuckle line at the first step, as it
        lands (:func:`controllers.finger_corrections.over_fingers` of the vision estimate),
        the four fingers' knuckle joints J3 rise by the config's ``landing_wall`` meanwhile:
        the family's nearly round prisms rolled on from their landing over the knuckles and
        the fingers (decided later, the fingers rose too late; docs/notes/full_expert.md).
        Tilted fingertips-up, the palm tipped a landed trapezoid back onto its leg (face 1),
        from where the roll overshot the target face.
        """
        cfg = self.config
        goal = {**ep.start, "mount_tilt": 0.0}
        target = _blend(ep.start, goal, _smooth(ep.t / cfg.level_time))
        if ep.wall is None:
            ep.wall = cfg.landing_wall > 0.0 and not over_fingers(self._corners_in_hand(obs))
        if ep.wall:
            rise = cfg.landing_wall * _smooth(ep.t / cfg.landing_wall_time)
            for j in _KNUCKLES:
                target[j] = ep.start[j] + rise
        if ep.settle_tracker is None:
            ep.settle_tracker = self.palm.new_tracker()
        ep.settle_tracker.update(obs)
        still = seems_still(ep.settle_tracker, cfg.settle_speed)
        ep.rest = ep.rest + self.dt if still else 0.0
        if ep.rest < cfg.settle_time and ep.t <= cfg.settle_timeout:
            return PhaseStep(target)
        return PhaseStep(target, Phase.ALIGN)

    def _align(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """Bring the side joints J4 of the fingers back to straight, lower the knuckle joints
        J3 (raised as a wall in ``SETTLE``) and lay the thumb flat (every thumb joint at 0,
        PalmRoll-v0's start) over ``align_time`` while the object rests on the palm; then the
        palm expert starts anew."""
        goal = {**ep.start, **{j: 0.0 for j in _SIDE_JOINTS + _KNUCKLES + _THUMB}}
        target = _blend(ep.start, goal, _smooth(ep.t / self.config.align_time))
        if ep.t < self.config.align_time:
            return PhaseStep(target)
        ep.palm = self.palm.new_episode(ep.goal)
        return PhaseStep(target, Phase.ROLL)

    def _roll(self, ep: ExpertEpisode, obs: FloatArray) -> PhaseStep:
        """The palm expert's tilt; the finger corrections (overshoot bend, deviation push)
        until the object rests on the target face; no push while the object lies over the
        fingers (:func:`controllers.finger_corrections.over_fingers`)."""
        palm = ep.palm
        target = dict(ep.start)
        target["mount_tilt"] = self.palm.tilt(palm, obs)
        if not self.corrections:
            return PhaseStep(target)
        cup = self.cup_bend(ep, obs)
        if cup > 0.0:
            for j in _MIDDLE_JOINTS:
                target[j] = ep.start.get(j, 0.0) + cup
        tracker = palm.tracker
        if self._settled(ep, tracker, palm.target):
            # On the target face and still: the corrections are over. Bent or pushing fingers
            # would keep touching the object (it would count as held, never as resting).
            ep.bend = 0.0
            ep.push = None
            return PhaseStep(target)
        log = palm.log
        if log:
            _, event, theta = log[-1]
            face = event.landing_face
            last = not event.first and not event.backward and face == palm.target
            # Overshoot: eqs. 1-3 at the stopping tilt still carry the object over the next
            # apex (E1 > 0). The bend answers the cycle under way: a restart or a new cycle
            # straightens the fingers again (bent, they wall the object in).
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
            ep.bend = overshoot_bend(carried, last)
        for f in ("FF", "MF", "RF", "LF"):
            target[f"{f}J3"] = ep.start.get(f"{f}J3", 0.0) + ep.bend
        state = tracker.state
        if state is not None:
            rot_in_hand = state.palm_rot.T @ state.rot
            corners = self._corners_in_hand(obs)
            choice = None
            if not over_fingers(corners):
                choice = correction_finger(deviation_about_y(rot_in_hand), corners)
            ep.push = None if choice is None else choice[0]
            if ep.push is not None:
                target[f"{ep.push}J3"] = target[f"{ep.push}J3"] + PUSH_ANGLE
        return PhaseStep(target)

    def cup_bend(self, ep: ExpertEpisode, obs: FloatArray) -> float:
        """The bend (rad) of the four fingers' middle joints J2 in this step of the roll.

        At each leg's first step (the roll's start, and each restart of the palm expert) the
        cup is raised by the config's ``roll_cup`` when the leg goes toward the fingertips and
        the roll planned from the object's seen face and spot over the fewest faces
        (:func:`controllers.drop_plan.shortest_roll`) leaves room for it
        (:func:`controllers.finger_corrections.cup_fits`): the curled fingers stop an object
        that rolls on past the target before it runs off the fingertips. Once the object,
        having left the leg's first face, has been seen still for ``roll_cup_hold``, the cup
        lowers over ``roll_cup_lower_time`` (an object resting against it counts as held).
        A leg toward the wrist has none.
        """
        cfg = self.config
        palm = ep.palm
        state = palm.tracker.state
        if state is None or cfg.roll_cup <= 0.0:
            return 0.0
        cup = ep.cup
        # Every first cycle is logged: the roll's start, then one per restart.
        legs = 1 + palm.restarts if palm.log else 0
        if legs != cup.legs:
            cup = ep.cup = RollCup(legs=legs)
        face = int(state.resting_face)
        if cup.up is None:
            cup.face = face
            cup.up = False
            forward = not palm.log[-1].event.backward if palm.log else palm.direction == 1
            if forward and face != palm.target:
                spot = self.palm.observed_spot(palm.tracker, obs)
                try:
                    plan = shortest_roll(self.prism, face, int(palm.target), spot)
                except ValueError:  # a spot the plan refuses: no cup
                    plan = None
                if plan is not None and plan.reachable:
                    cup.up = cup_fits(plan.direction, plan.contact_extent)
        if not cup.up:
            return 0.0
        if cup.lowering is None:
            moved = face != cup.face or bool(palm.log and not palm.log[-1].event.first)
            cup.still = cup.still + self.dt if seems_still(palm.tracker) and moved else 0.0
            if cup.still + 1e-9 >= cfg.roll_cup_hold:
                cup.lowering = 0.0
            return cfg.roll_cup
        cup.lowering += self.dt
        left = 1.0 - _smooth(cup.lowering / cfg.roll_cup_lower_time)
        if left <= 0.0:
            cup.up = False
        return cfg.roll_cup * left

    # --- holding, transport and release ----------------------------------------------------
    def _grip(
        self,
        ep: ExpertEpisode,
        obs: FloatArray,
        target: Joints,
        scale: float,
        com_desired_hand: FloatArray | None = None,
    ) -> Joints:
        """Add the holding torques of eqs. 9-12 to the finger targets: ctrl = q + tau / kp.

        ``scale`` multiplies ``grip_force``. ``com_desired_hand`` is eq. 9's desired position
        ``u_bar`` in the hand frame (the transport path's point); None holds the object where
        it is (``u_bar = u``). While transporting, eq. 10's desired direction is the palm's
        inward normal and ``v`` the outward normal of the face the object will land on (it
        should land flat). Updates the episode's held-object estimates.
        """
        blocks = self.layout.blocks
        self.kin.set_joints(obs[blocks["hand_qpos"]], obs[blocks["arm_qpos"]])
        palm_pos, palm_rot = self.layout.palm_pose(obs)
        corners = ep.held.update(self.layout.vision(obs), palm_pos, palm_rot)
        pos, rot = self._pose.pose(corners)
        com = pos + rot @ self.prism.com
        ep.held_corners = (palm_rot.T @ (corners - palm_pos).T).T
        ep.held_com = palm_rot.T @ (com - palm_pos)
        ep.held_rot = palm_rot.T @ rot
        com_desired, v, v_desired = com, rot[:, 1], rot[:, 1]
        if com_desired_hand is not None:
            com_desired = palm_pos + palm_rot @ com_desired_hand
            v = rot @ self._landing_normal(rot, palm_rot)
            v_desired = -palm_rot[:, 1]
        torques = holding_torques(
            self.kin,
            self._planned(ep),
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

    def held_deviation(self, episode: ExpertEpisode) -> tuple[int, float]:
        """The held object's landing face (the face turned most toward the palm) and the angle
        (rad) about hand x by which the target face is turned past lying flat on the palm,
        toward the next face (positive) or the one before (negative), from the filtered
        vision estimate in the palm frame. (-1, 0.0) before any estimate."""
        rot = episode.held_rot
        if rot is None:
            return -1, 0.0
        face = self._face_toward(rot, np.array([0.0, -1.0, 0.0]))  # rot: in the palm frame
        alpha = math.atan2(float(rot[2, 1]), float(rot[1, 1]))
        target = self.prism.resting_orientation(int(episode.palm.target))
        return face, math.remainder(alpha - target, 2.0 * math.pi)

    def keeps_tilt(self, episode: ExpertEpisode) -> bool:
        """Whether the palm keeps its fingertips-up drop tilt through the landing.

        Only when the held object lands on the target face or the next one and the target face
        is turned toward the next face by more than the config's ``keep_tilt_deviation``: the
        tilt then turns it back onto the target face (the star, held about 30-35 deg turned,
        next to the apex between the two faces). Held nearly flat or turned back (the
        trapezoid about +5 deg, the 1 kg cube down to -14 deg) the tilt tipped the landed
        object back onto the face before it, and the palm levels during the fall.
        """
        face, deviation = self.held_deviation(episode)
        target = int(episode.palm.target)
        near = face in (target, (target + 1) % self.prism.n_faces)
        return near and deviation > self.config.keep_tilt_deviation

    def _path_length(self, t: float) -> float:
        """Length (m) along the transport path the desired centre of mass has reached at ``t``."""
        return self.config.transport_speed * t

    def _held(self, ep: ExpertEpisode) -> tuple[FloatArray, FloatArray]:
        if ep.held_corners is None or ep.held_com is None:
            raise ValueError(f"phase {ep.phase.value!r} needs the held object's estimate")
        return ep.held_corners, ep.held_com

    def _plan_transport(self, ep: ExpertEpisode, obs: FloatArray) -> TransportPath:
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
        plan = self._planned(ep)
        fingers = {j: ep.start[j] for f in plan.points for j in FINGER_JOINTS[f]}
        self.kin.set_named(fingers)
        palm_pos, palm_rot = self.kin.palm_pose()
        tips = {f: palm_rot.T @ (self.kin.tip(f) - palm_pos) for f in plan.points}
        corners, com = self._held(ep)
        cfg = self.config
        if self.plans_drop:
            landing_face, _ = self.held_deviation(ep)
            ep.drop_plan = plan_drop_spot(
                self.prism, landing_face, int(ep.palm.target), self.drop_spot, cfg.drop_reach
            )
            ep.drop_spot = ep.drop_plan.spot
        goal = np.array([ep.drop_spot[0], com[1], ep.drop_spot[1]])
        path = plan_transport(
            self.kin,
            tips,
            fingers,
            com,
            goal,
            step=cfg.transport_step,
            tolerance=cfg.transport_ik_tolerance,
        )
        ep.transport = path
        ep.drop_tilt = self._drop_tilt(corners, path.end, ep.drop_spot)
        return path

    def _drop_tilt(self, corners: FloatArray, end: FloatArray, spot: tuple[float, float]) -> float:
        """Palm tilt (rad; negative raises the fingertips) at which the object, released at
        the transport path's end and falling straight down, lands with its centre of mass
        above the drop spot.

        The held object's lowest corner is ``gap`` above the palm; tilted by ``-a`` it falls
        ``gap`` along the palm normal and ``gap * tan(a)`` toward the wrist, so
        ``tan(a) = (z_end - z_drop) / gap``, limited to the config's ``drop_tilt`` (never
        toward the fingertips).
        """
        gap = max(float(np.min(corners[:, 1])), 1e-3)
        shift = float(end[2]) - spot[1]
        return -min(max(math.atan2(shift, gap), 0.0), self.config.drop_tilt)

    def _release_now(self, ep: ExpertEpisode, obs: FloatArray, path: TransportPath) -> bool:
        """The release test of the transport: the object's predicted landing (vision estimate,
        falling straight down from where it is held now) is within the config's
        ``drop_tolerance`` of the drop spot, or the time-out: ``transport_timeout`` after the
        path and the tilt. At the time-out the release slide makes up the rest.
        """
        cfg = self.config
        corners, com = self._held(ep)
        _, palm_rot = self.layout.palm_pose(obs)
        gap = max(float(np.min(corners[:, 1])), 0.0)
        landing = landing_point(com, gap, palm_rot.T @ np.array([0.0, 0.0, -1.0]))
        ep.landing = landing
        if reached_drop(landing, ep.drop_spot, cfg.drop_tolerance):
            ep.released_by = ReleaseCause.REACHED
            return True
        done = max(path.length / cfg.transport_speed, cfg.transport_time)
        if ep.t >= done + cfg.transport_timeout:
            ep.released_by = ReleaseCause.TIMEOUT
            roll = None if ep.drop_plan is None else ep.drop_plan.roll
            slide = release_slide(
                landing,
                ep.drop_spot,
                gain=cfg.release_slide_gain,
                limit=cfg.release_slide_max,
                toward_wrist=roll is not None and roll.direction is RollDirection.BACKWARD,
            )
            ep.slide = palm_rot @ slide
            return True
        return False

    def _settled(self, ep: ExpertEpisode, tracker: Any, target: int) -> bool:
        """Whether the object has rested on the target face for ``settled_time`` (vision only).

        Rest is judged as the palm expert judges a stall
        (:func:`controllers.palm_policies.seems_still`). Once settled it stays so until the palm
        expert logs another cycle (straightening the fingers may jostle the object a little).
        """
        cycles = len(ep.palm.log)
        if ep.settled_at == cycles:
            return True  # stays over until the palm expert starts another cycle
        state = tracker.state
        if state is None or tracker.base_face != target or state.resting_face != target:
            ep.still = 0.0
            return False
        if seems_still(tracker):
            ep.still += self.palm.dt
        else:
            ep.still = 0.0
        if ep.still >= self.config.settled_time:
            ep.settled_at = cycles
            return True
        return False
