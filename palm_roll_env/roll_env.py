"""The machinery shared by PalmRoll-v0 and GraspRoll-v0: arguments, actions, observations, reward.

:class:`RollEnv` is a thin base in the manner of Gymnasium's ``MujocoEnv``: it validates the
keyword arguments, owns a :class:`~palm_roll_env.sim.HandSim`, maps actions onto the actuators,
builds the goal-conditioned observation from the vision sensor, computes the reward and the
episode's end, and keeps the simulation healthy. The two tasks differ only in their starting
state and in what counts as a failure; they fill in the hooks :meth:`RollEnv._reset_task` and
:meth:`RollEnv._task_failure`. Their class docstrings are the specification.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from enum import Enum
from typing import Any, ClassVar, NoReturn, cast

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from numpy.typing import NDArray

from palm_roll_env.catalogue import prism_names
from palm_roll_env.constants import ARM_JOINTS, SUPPORT_END
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.perturbation import Perturbation, PerturbationProcess
from palm_roll_env.prior import ObjectPrior
from palm_roll_env.prism import PrismSpec
from palm_roll_env.prism_family import prism_by_name
from palm_roll_env.randomization import Randomization, Variation, sample_variation
from palm_roll_env.rendering import RENDER_MODES, camera_index, camera_names, has_display
from palm_roll_env.roll_plan import (
    RollDirection,
    RollPlan,
    UnreachableReason,
    UnreachableRollError,
    roll_plan,
)
from palm_roll_env.scene import ShapeVariation
from palm_roll_env.sim import HandSim, as_index
from palm_roll_env.validation import finite_number, integer
from palm_roll_env.vision import PoseEstimator, VisionSensor

__all__ = [
    "AT_REST_ANGULAR_SPEED",
    "AT_REST_SPEED",
    "AT_REST_TIME",
    "CYCLE_TILT_RANGE",
    "GOAL_TOLERANCE",
    "RESET_OPTIONS",
    "SHAPING_WEIGHT",
    "CycleEnd",
    "RewardType",
    "RollEnv",
    "goal_distance",
    "prior_prism",
    "reward_of_terms",
    "reward_terms_of",
    "simulated_object",
]

#: The object counts as at rest below this centre-of-mass speed (m/s) ...
AT_REST_SPEED = 0.01
#: ... and this angular speed (rad/s) ...
AT_REST_ANGULAR_SPEED = 0.2
#: ... held for this long (s).
AT_REST_TIME = 0.2
#: The observed goal is reached when the estimated roll angle is within this (rad) of the
#: target face's.
GOAL_TOLERANCE = 0.35
#: Reward weights: distance term per step, success bonus (paid only while the object is at
#: rest near the goal), penalty for losing the object (more than the distance term of a whole
#: episode). Why these: docs/notes/env_tuning.md.
DISTANCE_WEIGHT = 0.002
SUCCESS_BONUS = 10.0
DROP_PENALTY = 10.0
#: Weight of the potential Phi = -SHAPING_WEIGHT * delta / pi of the "dense" reward (its shaping
#: term over a whole half-turn roll sums to about this).
SHAPING_WEIGHT = 2.0
#: Cycle mode: the palm tilts (rad) that the action's -1 and +1 command (0 to 60 deg, the
#: paper's reach; see PalmRollEnv's Action Space).
CYCLE_TILT_RANGE = (0.0, math.radians(60.0))
#: Cycle mode: the centre of mass counts as past a pivot's vertical this far beyond it (m).
CYCLE_APEX_MARGIN = 1e-4
#: The keys ``reset(options=...)`` accepts.
RESET_OPTIONS = ("initial_face", "target_face", "random_faces")


class RewardType(str, Enum):
    """The reward a RollEnv pays (``reward_type``; see PalmRollEnv's Rewards)."""

    #: The distance term, the success bonus and the drop penalty (the default).
    DEFAULT = "default"
    #: The success bonus and the drop penalty only.
    SPARSE = "sparse"
    #: The sparse terms plus potential-based shaping on the remaining roll angle.
    DENSE = "dense"


class CycleEnd(str, Enum):
    """Why a cycle-mode step ended (``info["cycle_end"]``; RESET in the info of a reset)."""

    #: No cycle yet: the info of ``reset``.
    RESET = "reset"

    #: The centre of mass passed the vertical through the next pivot (r1 of the base face):
    #: the next contact cycle starts.
    APEX = "apex"
    #: It passed back over the base face's other end r0 (the object rolled toward the wrist).
    APEX_BACKWARD = "apex_backward"
    #: The palm reached the commanded tilt and the object then stayed at rest for AT_REST_TIME.
    REST = "rest"
    #: The episode ended: success, the object lost, or the simulation diverged.
    TERMINATED = "terminated"
    #: The cycle reached ``cycle_max_steps`` env steps.
    CAP = "cap"
    #: The episode reached ``cycle_step_limit`` env steps (truncated).
    TIME_LIMIT = "time_limit"


#: MuJoCo warnings that mean the simulation diverged or was reset by MuJoCo itself.
_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)
_DIVERGENCE_INDEX = tuple(int(w) for w in _DIVERGENCE_WARNINGS)
#: The mount tilt actuator's index among the env's actuators.
_TILT = ARM_JOINTS.index("mount_tilt")
_SLIDE_X = ARM_JOINTS.index("mount_x")
_SLIDE_Z = ARM_JOINTS.index("mount_z")


def goal_distance(achieved: Any, desired: Any) -> Any:
    """The angle (rad, in [0, pi]) between achieved and desired goals (cos, sin) of the roll
    angle: floats for one pair given as two float pairs (``math.atan2``, as the step computes
    it), arrays for arrays of goals (shape (..., 2))."""
    if isinstance(achieved, np.ndarray) or isinstance(desired, np.ndarray):
        cos = np.sum(achieved * desired, axis=-1)
        sin = achieved[..., 0] * desired[..., 1] - achieved[..., 1] * desired[..., 0]
        return np.abs(np.arctan2(sin, cos))
    (a0, a1), (d0, d1) = achieved, desired
    return abs(math.atan2(a0 * d1 - a1 * d0, a0 * d0 + a1 * d1))


def reward_terms_of(
    distance: Any,
    at_rest: Any,
    dropped: Any,
    reward_type: RewardType = RewardType.DEFAULT,
    gamma: float = 0.99,
    previous_distance: Any = None,
) -> dict[str, Any]:
    """The reward's terms (PalmRollEnv's Rewards) from the goal angle ``distance``
    (:func:`goal_distance`), for one transition (floats and bools) or a batch (arrays).

    ``"default"``: the distance term, the success bonus (near the goal and at rest, not
    dropped) and the drop penalty; ``"sparse"``: the bonus and the penalty; ``"dense"``: those
    two and the shaping ``gamma Phi(distance) - Phi(previous_distance)`` of the potential
    ``Phi = -SHAPING_WEIGHT * distance / pi``. The reward is the sum of the terms
    (:func:`reward_of_terms`).
    """
    kept = ~dropped if isinstance(dropped, np.ndarray) else not dropped
    near = distance < GOAL_TOLERANCE
    terms = {
        "reward_distance": (
            -DISTANCE_WEIGHT * distance / math.pi
            if reward_type is RewardType.DEFAULT
            else distance * 0.0
        ),
        "reward_success": SUCCESS_BONUS * (near & at_rest & kept),
        "reward_drop": -DROP_PENALTY * dropped,
    }
    if reward_type is RewardType.DENSE:
        if previous_distance is None:
            raise ValueError(
                "the dense reward needs info['previous_achieved_goal'] (the step's info carries it)"
            )
        scale = -SHAPING_WEIGHT / math.pi
        terms["reward_shaping"] = gamma * scale * distance - scale * previous_distance
    return terms


def reward_of_terms(terms: Mapping[str, Any]) -> Any:
    """The reward: the sum of its terms (:func:`reward_terms_of`)."""
    total = terms["reward_distance"] + terms["reward_success"] + terms["reward_drop"]
    if "reward_shaping" in terms:
        total = total + terms["reward_shaping"]
    return total


def simulated_object(
    prism: str | PrismSpec,
    mass: float | None = None,
    friction: float | None = None,
    com_offset: Sequence[float] | None = None,
) -> PrismSpec:
    """The object an env of these arguments simulates (before any randomisation).

    Its ``prior`` (without ``prior_mass``) is this prism too, so that a controller's per-prism
    preparation can be done without building the env.

    Raises:
        ValueError: an argument is not allowed (the env's own messages).
    """
    base = RollEnv._resolve_prism(prism)
    changes: dict[str, Any] = {}
    if mass is not None:
        changes["mass"] = finite_number("mass", mass, 0.0, strict=True)
    if friction is not None:
        changes["friction"] = finite_number("friction", friction, 0.0, strict=True)
    if com_offset is not None:
        try:
            changes["com_offset"] = tuple(float(v) for v in com_offset)
        except (TypeError, ValueError):
            raise ValueError(
                f"com_offset={com_offset!r} is not allowed; give three numbers (m) or None"
            ) from None
    try:
        return base.with_changes(**changes) if changes else base
    except ValueError as error:
        raise ValueError(f"invalid object arguments: {error}") from None


def prior_prism(simulated: PrismSpec, prior_mass: float | None = None) -> PrismSpec:
    """The prism of an env's ``prior`` when it simulates ``simulated`` (``prior_mass``: the mass
    the prior claims, None for the true one)."""
    return simulated if prior_mass is None else simulated.with_changes(mass=prior_mass)


def _refuse_non_finite(a: NDArray[np.floating[Any]]) -> NoReturn:
    """Raise the ValueError of an action with NaN or infinite entries, naming them."""
    bad = np.flatnonzero(~np.isfinite(a))
    raise ValueError(
        f"action entries {bad.tolist()} are not finite ({a[bad].tolist()}); "
        "give finite numbers (they are clipped to [-1, 1])"
    )


class RollEnv(gym.Env[dict[str, NDArray[np.float64]], NDArray[np.float32]], EzPickle):
    """Base of the rolling environments; see :class:`~palm_roll_env.palm_roll.PalmRollEnv`."""

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES)}  # noqa: RUF012 (gym.Env's)
    #: The scene camera ``render()`` uses when no camera is named.
    default_camera: ClassVar[str] = "side"
    #: Action modes a task accepts.
    action_modes: ClassVar[tuple[str, ...]] = ("full", "tilt")
    #: Largest distance (m) of the object's centre of mass from the palm centre on the hand.
    off_hand_distance: ClassVar[float] = 0.15

    def __init__(
        self,
        prism: str | PrismSpec = "cube",
        initial_face: int = 0,
        target_face: int = 2,
        mass: float | None = None,
        friction: float | None = None,
        com_offset: Sequence[float] | None = None,
        vision_noise_std: float = 0.0,
        vision_vertices: int = 3,
        frame_skip: int = 10,
        randomize: Randomization | Mapping[str, Any] | None = None,
        action_mode: str = "tilt",
        drop_spot: tuple[float, float] | None = None,
        max_tilt_rate: float = 3.0,
        tilt_axis: float = 0.0,
        rough_faces: float = 0.0,
        end_tilt: float = 0.0,
        prior_mass: float | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str | None = None,
        perturbation: Perturbation | Mapping[str, Any] | None = None,
        require_reachable: bool = True,
        roll_direction: str | RollDirection | None = None,
        camera_name: str | None = None,
        camera_id: int | None = None,
        reward_type: str = "default",
        reward_gamma: float = 0.99,
        random_faces: bool = False,
        cycle_max_steps: int = 300,
        cycle_step_limit: int = 500,
    ) -> None:
        EzPickle.__init__(
            self,
            prism=prism,
            initial_face=initial_face,
            target_face=target_face,
            mass=mass,
            friction=friction,
            com_offset=com_offset,
            vision_noise_std=vision_noise_std,
            vision_vertices=vision_vertices,
            frame_skip=frame_skip,
            randomize=randomize,
            action_mode=action_mode,
            drop_spot=drop_spot,
            max_tilt_rate=max_tilt_rate,
            tilt_axis=tilt_axis,
            rough_faces=rough_faces,
            end_tilt=end_tilt,
            prior_mass=prior_mass,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
            perturbation=perturbation,
            require_reachable=require_reachable,
            roll_direction=roll_direction,
            camera_name=camera_name,
            camera_id=camera_id,
            reward_type=reward_type,
            reward_gamma=reward_gamma,
            random_faces=random_faces,
            cycle_max_steps=cycle_max_steps,
            cycle_step_limit=cycle_step_limit,
        )
        self._base_prism = simulated_object(prism, mass, friction, com_offset)
        #: The faces of the current episode (the constructor's unless reset's options or
        #: random_faces chose others).
        self.initial_face, self.target_face = self._check_face_pair(initial_face, target_face)
        #: The constructor's pair, used by a reset that does not choose one.
        self._default_faces = (self.initial_face, self.target_face)
        if not isinstance(random_faces, (bool, np.bool_)):
            raise ValueError(f"random_faces={random_faces!r} is not allowed; give True or False")
        self.random_faces = bool(random_faces)
        try:
            self.reward_type = RewardType(reward_type)
        except ValueError:
            raise ValueError(
                f"reward_type={reward_type!r} is not allowed; choose one of "
                f"{[t.value for t in RewardType]}"
            ) from None
        self.reward_gamma = finite_number("reward_gamma", reward_gamma, 0.0)
        if self.reward_gamma > 1.0:
            raise ValueError(f"reward_gamma={reward_gamma!r} is not allowed; give one in [0, 1]")
        self.cycle_max_steps = integer("cycle_max_steps", cycle_max_steps)
        self.cycle_step_limit = integer("cycle_step_limit", cycle_step_limit)
        self.frame_skip = integer("frame_skip", frame_skip)
        self._vision_noise_std = finite_number("vision_noise_std", vision_noise_std, 0.0)
        self.vision_vertices = integer("vision_vertices", vision_vertices, minimum=3)
        self.randomization = Randomization.from_any(randomize)
        if action_mode not in self.action_modes:
            raise ValueError(
                f"action_mode={action_mode!r} is not allowed here; "
                f"choose one of {self.action_modes}"
            )
        self.action_mode = action_mode
        self.drop_spot: tuple[float, float] | None = None
        if drop_spot is not None:
            try:
                spot = tuple(float(v) for v in drop_spot)
            except (TypeError, ValueError):
                spot = ()
            # z up to the straight fingers' end: a backward roll's start lies on them.
            ok = len(spot) == 2 and all(math.isfinite(v) for v in spot)
            if not (ok and abs(spot[0]) < 0.1 and -0.1 < spot[1] < SUPPORT_END):
                raise ValueError(
                    f"drop_spot={drop_spot!r} is not allowed; give hand-frame (x, z) with "
                    f"|x| < 0.1 m and -0.1 < z < {SUPPORT_END} m, or None for the default"
                )
            self.drop_spot = (float(spot[0]), float(spot[1]))
        if not isinstance(require_reachable, bool):
            raise ValueError(f"require_reachable={require_reachable!r} is not allowed; give a bool")
        #: Whether an unreachable face pair raises (False: the plan is kept, reason and all).
        self.require_reachable = require_reachable
        #: The rolling direction asked for (None: the plan chooses).
        self.roll_direction = self.checked_direction(roll_direction)
        #: The plan of the roll (palm_roll_env.roll_plan); None where the task decides the
        #: face the roll starts from during the episode (GraspRoll-v0's grasp).
        self.roll_plan: RollPlan | None = self._plan_roll(self.initial_face, self.target_face)
        self.max_tilt_rate = finite_number("max_tilt_rate", max_tilt_rate, 0.0, strict=True)
        self.tilt_axis = finite_number("tilt_axis", tilt_axis, -0.1)
        if self.tilt_axis > 0.15:
            raise ValueError(
                f"tilt_axis={tilt_axis!r} is not allowed; give a hand z in [-0.1, 0.15] m"
            )
        self.shape_variation = ShapeVariation(rough_faces=rough_faces, end_tilt=end_tilt)
        self._prior_mass = (
            None
            if prior_mass is None
            else finite_number("prior_mass", prior_mass, 0.0, strict=True)
        )
        # "human" opens MuJoCo's viewer, which needs a display; without one it is not offered.
        display = has_display()
        modes = [mode for mode in RENDER_MODES if display or mode != "human"]
        if render_mode is not None and render_mode not in modes:
            raise ValueError(
                f"render_mode={render_mode!r} is not allowed here; choose None or one of {modes}"
                + ("" if display else " ('human' needs a display)")
            )
        self.render_mode = render_mode
        self.width = integer("width", width)
        self.height = integer("height", height)
        if camera is not None and camera_name is not None and camera != camera_name:
            raise ValueError(
                f"camera={camera!r} and camera_name={camera_name!r} differ; camera is another "
                "name of camera_name, give one of them"
            )
        camera_name = camera_name if camera_name is not None else camera
        #: Random force pulses on the object (None: none); see palm_roll_env.perturbation.
        self.perturbation = Perturbation.from_any(perturbation)

        self.sim = HandSim(self._base_prism, self.shape_variation)
        self.sensor = VisionSensor(
            self._base_prism.vertices3d(), self.vision_vertices, self._vision_noise_std
        )
        #: Index of the camera render() uses (-1: MuJoCo's free camera), and its name (None
        #: for the free camera); ``camera`` is the same name, under the argument's old name.
        self.camera_id = camera_index(self.sim.model, camera_name, camera_id, self.default_camera)
        self.camera_name = None if self.camera_id < 0 else camera_names(self.model)[self.camera_id]
        self.camera = self.camera_name
        self.dt = self.sim.model.opt.timestep * self.frame_skip
        self.metadata = {**self.metadata, "render_modes": modes, "render_fps": round(1.0 / self.dt)}
        self._prism = self._base_prism
        self._object_model = self._snapshot_object_model()
        self._tilt_step = self.max_tilt_rate * self.dt
        self._perturber = (
            None if self.perturbation is None else PerturbationProcess(self.perturbation, self.dt)
        )
        self._perturbation_force = np.zeros(3)
        self._ctrl_mid = 0.5 * (self.sim.ctrl_low + self.sim.ctrl_high)
        self._ctrl_half = 0.5 * (self.sim.ctrl_high - self.sim.ctrl_low)
        self._target_angle = self._base_prism.resting_orientation(self.target_face)
        self._viewer: Any = None

        n_act = len(self.sim.actuator_ids) if action_mode == "full" else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._cycle = action_mode == "cycle"
        #: Where each block sits in the observation vector (cycle mode adds the vision's
        #: finite-difference velocity).
        self.observation_layout = ObservationLayout(
            self.vision_vertices, vision_velocity=self._cycle
        )
        n_obs = self.observation_layout.size
        # Gymnasium types spaces.Dict as a space of dict[str, Any].
        self.observation_space = cast(
            "spaces.Space[dict[str, NDArray[np.float64]]]",
            spaces.Dict(
                {
                    "observation": spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64),
                    "achieved_goal": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64),
                    "desired_goal": spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64),
                }
            ),
        )
        self._last_obs: dict[str, NDArray[np.float64]] | None = None
        self._hold_ctrl = self.sim.home_ctrl.copy()
        self._tilt_target = float(self._hold_ctrl[_TILT])
        self._rest_steps = 0
        self._steps = 0
        self._warnings_seen = 0
        #: Cycle mode: the face whose cycle comes next (the env's own count, from the true
        #: state) and the vision frame before the last one.
        self._cycle_face = self.initial_face
        self._previous_vision: NDArray[np.float64] | None = None
        self._prepare_step_path()

    def _prepare_step_path(self) -> None:
        """Everything the step path reads, looked up once: views, indices, buffers, constants.

        The step does no name lookups; it builds the observation from these views with a few
        NumPy calls and works the small readings (roll angle, resting face, energy, tilt) out
        in Python floats, which agree with the matrix formulas to rounding.
        """
        sim = self.sim
        data = sim.data
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        self._warning_number = data.warning.number
        self._hand_qpos = as_index(sim.hand_qpos)
        self._hand_qvel = as_index(sim.hand_qvel)
        self._arm_qpos = as_index(sim.arm_qpos)
        #: Where the env's actuators (ARM_ACTUATORS, then HAND_ACTUATORS) sit in MuJoCo's ctrl.
        self._actuators = as_index(sim.actuator_ids)
        self._tilt_id = int(sim.actuator_ids[_TILT])
        self._slide_x_id = int(sim.actuator_ids[_SLIDE_X])
        self._slide_z_id = int(sim.actuator_ids[_SLIDE_Z])
        self._tilt_mid = float(self._ctrl_mid[_TILT])
        self._full = self.action_mode == "full"
        self._action_shape = self.action_space.shape
        #: The prism whose inertia _inertia_rows holds (upper triangle, object frame).
        self._inertia_of: PrismSpec | None = None
        self._inertia_rows = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        self._object_mass = 0.0
        self._data = data
        self._tilt_half = float(self._ctrl_half[_TILT])
        indices = (self._hand_qpos, self._hand_qvel, self._arm_qpos)
        #: The joint blocks of the observation, as views when their indices are consecutive.
        self._joint_views = (
            (data.qpos[indices[0]], data.qvel[indices[1]], data.qpos[indices[2]])
            if all(isinstance(i, slice) for i in indices)
            else None
        )
        self._pose_estimator = PoseEstimator(self.sensor.model_points)
        #: The palm's orientation (a flat view) and its quaternion for the observation.
        self._palm_xmat = data.site_xmat[sim.palm_site]
        self._palm_quat = np.zeros(4)
        #: The obs dict _get_obs made last and its achieved goal as floats.
        self._achieved_of: dict[str, NDArray[np.float64]] | None = None
        self._achieved = (1.0, 0.0)
        self._desired_goal = np.array([math.cos(self._target_angle), math.sin(self._target_angle)])
        self._desired = (float(self._desired_goal[0]), float(self._desired_goal[1]))
        cls = type(self)
        #: No subclass changes the reward rule: the step works the terms out in floats and
        #: sums them.
        self._own_reward_rule = (
            cls.compute_reward is RollEnv.compute_reward
            and cls.reward_terms is RollEnv.reward_terms
        )
        self._vision_slice = self.observation_layout.blocks["vision"]

    # --- arguments -------------------------------------------------------------------------
    @staticmethod
    def _resolve_prism(prism: str | PrismSpec) -> PrismSpec:
        if isinstance(prism, PrismSpec):
            return prism
        if isinstance(prism, str):
            return prism_by_name(prism)
        raise ValueError(
            f"prism={prism!r} is not allowed; give a PrismSpec, one of {list(prism_names())} "
            "or a family name family:<seed>:<index>"
        )

    #: The plan's reasons for which this task refuses a face pair (all of them here).
    refused_reasons: ClassVar[frozenset[UnreachableReason]] = frozenset(UnreachableReason)
    #: Whether the task keeps the plan as ``roll_plan`` (False: the roll starts from a face
    #: the episode decides, as GraspRoll-v0's grasp does).
    plans_roll: ClassVar[bool] = True

    @staticmethod
    def checked_direction(value: str | RollDirection | None) -> RollDirection | None:
        """``roll_direction`` as a :class:`RollDirection` (``"forward"``, ``"backward"``)."""
        if value is None or isinstance(value, RollDirection):
            return value
        names = {d.name.lower(): d for d in RollDirection}
        if isinstance(value, str) and value.lower() in names:
            return names[value.lower()]
        raise ValueError(
            f"roll_direction={value!r} is not allowed; give 'forward', 'backward' or None"
        )

    @classmethod
    def plan_face_pair(
        cls,
        prism: PrismSpec,
        initial_face: int,
        target_face: int,
        drop_spot: tuple[float, float] | None = None,
        roll_direction: str | RollDirection | None = None,
    ) -> RollPlan:
        """The plan this task judges a face pair by (it never raises for an unreachable one);
        :meth:`refuses` says whether the task would refuse it. The benchmark grid asks it
        without building the env."""
        direction = cls.checked_direction(roll_direction)
        return roll_plan(prism, initial_face, target_face, drop_spot, direction=direction)

    @classmethod
    def refuses(cls, plan: RollPlan) -> bool:
        """Whether this task refuses the face pair of ``plan`` (when ``require_reachable``)."""
        return plan.reason in cls.refused_reasons

    def _plan_roll(self, initial_face: int, target_face: int) -> RollPlan | None:
        """The plan of rolling the (unrandomised) object from ``initial_face`` to
        ``target_face``, from ``drop_spot`` (None: the plan's default start spot), in
        ``roll_direction`` (None: the plan's choice); None for a task that does not plan.

        Every change of the face pair goes through here (the constructor, reset options);
        the caller keeps the result as ``self.roll_plan``.

        Raises:
            UnreachableRollError: (a ValueError) the task refuses the pair
                (:meth:`refuses`) and ``require_reachable`` is True; its message names the
                reason and the numbers.
        """
        plan = self.plan_face_pair(
            self._base_prism, initial_face, target_face, self.drop_spot, self.roll_direction
        )
        if self.require_reachable and self.refuses(plan):
            raise UnreachableRollError(plan)
        return plan if self.plans_roll else None

    def _check_face_pair(self, initial_face: Any, target_face: Any) -> tuple[int, int]:
        """The (initial, target) face pair as ints, after every check an episode's pair must
        pass (the constructor's, ``reset(options=...)``'s and each ``random_faces`` draw).

        Raises:
            ValueError: a face is not an integer index of the prism's faces.
        """
        base = self._base_prism
        n = base.n_faces
        for name, face in (("initial_face", initial_face), ("target_face", target_face)):
            if isinstance(face, bool) or not isinstance(face, (int, np.integer)):
                raise ValueError(f"{name}={face!r} is not allowed; give a face index in 0..{n - 1}")
            if not 0 <= face < n:
                raise ValueError(
                    f"{name}={face!r} is out of range; {base.name} has faces 0..{n - 1}"
                )
        return int(initial_face), int(target_face)

    def _random_face_pair(self) -> tuple[int, int]:
        """A pair drawn uniformly (``self.np_random``) from the pairs of two different faces
        the prism can rest on (``PrismSpec.is_stable``) that pass :meth:`_check_face_pair`."""
        base = self._base_prism
        pairs = getattr(self, "_random_pairs", None)
        if pairs is None:
            stable = [f for f in range(base.n_faces) if base.is_stable(f)]
            pairs = []
            for i in stable:
                for t in stable:
                    if i == t:
                        continue
                    try:
                        pairs.append(self._check_face_pair(i, t))
                        self._plan_roll(i, t)  # the plan may rule the pair out
                    except ValueError:
                        if pairs and pairs[-1] == (i, t):
                            pairs.pop()
            self._random_pairs = pairs
        if not pairs:
            raise ValueError(f"{base.name} has no pair of faces to roll between")
        return pairs[int(self.np_random.integers(len(pairs)))]

    def _set_faces(self, initial_face: int, target_face: int) -> None:
        """Make (initial_face, target_face) the episode's pair, with the goal and the roll
        plan it implies (:meth:`_plan_roll` raises for a pair the task refuses)."""
        if (initial_face, target_face) != (self.initial_face, self.target_face):
            self.roll_plan = self._plan_roll(initial_face, target_face)
        self.initial_face, self.target_face = initial_face, target_face
        self._target_angle = self._base_prism.resting_orientation(target_face)
        self._desired_goal = np.array([math.cos(self._target_angle), math.sin(self._target_angle)])
        self._desired = (float(self._desired_goal[0]), float(self._desired_goal[1]))

    def _faces_of_options(self, options: Mapping[str, Any] | None) -> tuple[int, int]:
        """The episode's face pair by the reset's ``options`` (see the Starting State)."""
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise ValueError(f"options={options!r} is not allowed; give a dict or None")
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"reset options {unknown} are unknown; allowed: {', '.join(RESET_OPTIONS)}"
            )
        random_faces = options.get("random_faces", self.random_faces)
        if not isinstance(random_faces, (bool, np.bool_)):
            raise ValueError(f"random_faces={random_faces!r} is not allowed; give True or False")
        chosen = "initial_face" in options or "target_face" in options
        if random_faces and chosen:
            raise ValueError(
                "reset options: give initial_face/target_face or random_faces=True, not both"
            )
        if random_faces:
            return self._random_face_pair()
        initial, target = self._default_faces
        return self._check_face_pair(
            options.get("initial_face", initial), options.get("target_face", target)
        )

    # --- public attributes -----------------------------------------------------------------
    @property
    def faces(self) -> tuple[Any, ...]:
        """The resting faces in rolling order: rolling toward +z from face i lands on i+1."""
        return self._prism.faces

    @property
    def prior(self) -> ObjectPrior:
        """The object model a controller may assume known (the paper's assumption 2)."""
        prism = prior_prism(self._prism, self._prior_mass)
        return ObjectPrior(prism=prism, tracked_corners=self.sensor.model_points.copy())

    @property
    def simulated_prism(self) -> PrismSpec:
        """The prism simulated in the current episode (after randomisation)."""
        return self._prism

    @property
    def vision_noise_std(self) -> float:
        """Standard deviation (m) of the vision noise in the current episode."""
        return self.sensor.noise_std

    def tilt_action(self, theta: float) -> NDArray[np.float32]:
        """The action that commands the palm tilt ``theta`` (rad, clipped to the tilt range).

        In ``"tilt"`` mode it is the one-number action; in ``"full"`` mode every other actuator
        holds the episode's starting pose (it needs a reset first there); in ``"cycle"`` mode it
        is the cycle's action (``theta`` clipped to :data:`CYCLE_TILT_RANGE`).
        """
        i = _TILT
        if self._cycle:
            lo, hi = CYCLE_TILT_RANGE
            a_cycle = min(max(2.0 * (float(theta) - lo) / (hi - lo) - 1.0, -1.0), 1.0)
            return np.array([a_cycle], dtype=np.float32)
        a_tilt = np.clip((theta - self._ctrl_mid[i]) / self._ctrl_half[i], -1.0, 1.0)
        if self.action_mode == "tilt":
            return np.array([a_tilt], dtype=np.float32)
        action = np.clip((self._hold_ctrl - self._ctrl_mid) / self._ctrl_half, -1.0, 1.0)
        action[i] = a_tilt
        return action.astype(np.float32)

    # --- randomisation ---------------------------------------------------------------------
    def _snapshot_object_model(self) -> dict[str, NDArray[np.float64]]:
        m, body, geoms = self.sim.model, self.sim.object_body, self.sim.object_friction_geoms
        return {
            "body_mass": m.body_mass[body].copy(),
            "body_inertia": m.body_inertia[body].copy(),
            "body_ipos": m.body_ipos[body].copy(),
            "body_iquat": m.body_iquat[body].copy(),
            "geom_friction": m.geom_friction[geoms].copy(),
        }

    def _apply_variation(self, variation: Variation) -> None:
        """Write the drawn mass, friction and centre of mass into the compiled model."""
        changes: dict[str, Any] = {}
        if variation.mass is not None:
            changes["mass"] = variation.mass
        if variation.friction is not None:
            changes["friction"] = variation.friction
        if variation.com_offset is not None:
            changes["com_offset"] = tuple(
                b + d
                for b, d in zip(self._base_prism.com_offset, variation.com_offset, strict=True)
            )
        self._prism = self._base_prism.with_changes(**changes) if changes else self._base_prism
        m, body, geoms = self.sim.model, self.sim.object_body, self.sim.object_friction_geoms
        moments, quat = self._prism.principal_inertia()
        m.body_mass[body] = self._prism.mass
        m.body_inertia[body] = moments
        m.body_iquat[body] = quat
        m.body_ipos[body] = self._prism.com
        m.geom_friction[geoms, 0] = self._prism.friction
        self.sim.prism = self._prism
        noise = variation.vision_noise_std
        self.sensor.noise_std = self._vision_noise_std if noise is None else noise

    # --- gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float64]], dict[str, Any]]:
        super().reset(seed=seed)
        variation = sample_variation(self.randomization, self.np_random)
        self._set_faces(*self._faces_of_options(options))
        self._apply_variation(variation)
        # mj_setConst works in data (it overwrites qpos): run it before placing anything.
        mujoco.mj_setConst(self.sim.model, self.sim.data)
        self.sim.reset_palm_up()
        self._reset_task(variation)
        mujoco.mj_forward(self.sim.model, self.sim.data)
        self._hold_ctrl = self.sim.data.ctrl[self.sim.actuator_ids].copy()
        self._tilt_target = float(self._hold_ctrl[_TILT])
        self._rest_steps = 0
        self._steps = 0
        self._warnings_seen = self._divergence_count()
        if self._perturber is not None:
            self._perturber.reset()  # reset_palm_up cleared xfrc_applied
        self._perturbation_force = np.zeros(3)
        self._cycle_face = self.initial_face
        obs = self._get_obs()
        self._last_obs = obs
        info = self._get_info(obs, unstable=False, dropped=False)
        if self._cycle:
            # At rest: the frame "before" the first one is the first one (zero velocity).
            self._previous_vision = obs["observation"][self._vision_slice].copy()
            obs = self._cycle_obs(obs, self._previous_vision)
            # The keys of a cycle's info, so that every info of an episode has the same keys.
            info.update(
                cycle_end=CycleEnd.RESET.value,
                cycle_face=self._cycle_face,
                cycle_tilt=info["palm_tilt"],
                cycle_env_steps=0,
                cycle_physics_steps=0,
                episode_env_steps=0,
            )
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[dict[str, NDArray[np.float64]], float, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        if self._cycle:
            return self._cycle_step(action)
        shape = self._action_shape
        a: NDArray[np.floating[Any]]
        if type(action) is np.ndarray and action.shape == shape:
            a = action  # _apply_action reads it and never writes to it
        else:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
            if a.shape != shape:
                raise ValueError(f"action has shape {a.shape}; this environment takes {shape}")
        obs, reward, terminated, info = self._physics_step(a)
        return obs, reward, terminated, False, info

    def _physics_step(
        self, a: NDArray[np.floating[Any]]
    ) -> tuple[dict[str, NDArray[np.float64]], float, bool, dict[str, Any]]:
        """One env step of a checked action ``a``: obs, reward, terminated, info."""
        previous = self._last_obs
        assert previous is not None  # step() refused a step before reset()
        self._apply_action(a)
        sim = self.sim
        if self._perturber is not None:
            self._perturbation_force = self._perturber.apply(
                sim.data, sim.object_body, self.np_random
            )
        sim.step(self.frame_skip)
        self._steps += 1
        unstable = self._diverged()
        sim.begin_readout()
        try:
            if unstable:
                obs = self._copy_obs(previous)
            else:
                obs = self._get_obs()
                self._last_obs = obs
            dropped = not unstable and self._task_failure()
            info = self._get_info(
                obs, unstable=unstable, dropped=dropped, previous=previous["achieved_goal"]
            )
        finally:
            sim.end_readout()
        if self._own_reward_rule:
            reward = float(reward_of_terms(info))
        else:
            reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(unstable or dropped or info["is_success"]), info

    # --- cycle mode ------------------------------------------------------------------------
    def cycle_tilt(self, action: NDArray[np.floating[Any]] | Sequence[float]) -> float:
        """The palm tilt (rad) a cycle-mode action commands: -1 .. 1 onto CYCLE_TILT_RANGE
        linearly (clipped; NaN is refused)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,):
            raise ValueError(f"action has shape {a.shape}; this environment takes (1,)")
        x = float(a[0])
        if math.isnan(x):
            raise ValueError("action is NaN; give a number in [-1, 1]")
        x = min(max(x, -1.0), 1.0)
        lo, hi = CYCLE_TILT_RANGE
        return lo + 0.5 * (x + 1.0) * (hi - lo)

    def _cycle_obs(
        self, obs: dict[str, NDArray[np.float64]], previous_vision: NDArray[np.float64]
    ) -> dict[str, NDArray[np.float64]]:
        """The cycle-mode observation: ``obs`` with the vision's finite-difference velocity
        ``(vision - previous_vision) / dt`` appended."""
        vision = obs["observation"][self._vision_slice]
        return {
            "observation": np.concatenate(
                (obs["observation"], (vision - previous_vision) / self.dt)
            ),
            "achieved_goal": obs["achieved_goal"].copy(),
            "desired_goal": obs["desired_goal"].copy(),
        }

    def _past_pivot(self, face: int, forward: bool) -> bool:
        """Whether the true centre of mass is past the vertical through ``face``'s pivot:
        ``r1`` along the horizontal of hand +z (``forward``), or ``r0`` the other way, by
        :data:`CYCLE_APEX_MARGIN`."""
        sim = self.sim
        palm, _, obj, pos = sim.frames()
        f = self._prism.faces[face]
        y, z = (f.r1 if forward else f.r0).tolist()
        com = sim.object_com.tolist()
        d0 = com[0] - (pos[0] + obj[1] * y + obj[2] * z)
        d1 = com[1] - (pos[1] + obj[4] * y + obj[5] * z)
        z0, z1 = palm[2], palm[5]
        norm = math.hypot(z0, z1)
        if norm < 1e-9:
            return False
        ahead = (d0 * z0 + d1 * z1) / norm
        return ahead > CYCLE_APEX_MARGIN if forward else ahead < -CYCLE_APEX_MARGIN

    def _cycle_step(
        self, action: NDArray[np.floating[Any]]
    ) -> tuple[dict[str, NDArray[np.float64]], float, bool, bool, dict[str, Any]]:
        """One contact cycle: hold the commanded tilt (rate-limited) until the cycle ends."""
        theta = self.cycle_tilt(action)
        assert self._last_obs is not None and self._previous_vision is not None
        start = self._last_obs["achieved_goal"].copy()
        x = (theta - self._tilt_mid) / self._tilt_half
        inner = np.array([min(max(x, -1.0), 1.0)])
        goal = self._tilt_mid + float(inner[0]) * self._tilt_half
        n = self._prism.n_faces
        face = self._cycle_face
        steps = settled = 0
        previous_vision = self._previous_vision
        while True:
            previous_vision = self._last_obs["observation"][self._vision_slice].copy()
            obs, _, terminated, info = self._physics_step(inner)
            steps += 1
            v = info["object_velocity"]
            speed = math.sqrt(float(v[0] ** 2 + v[1] ** 2 + v[2] ** 2))
            spin = math.sqrt(float(v[3] ** 2 + v[4] ** 2 + v[5] ** 2))
            resting = speed < AT_REST_SPEED and spin < AT_REST_ANGULAR_SPEED and info["on_hand"]
            reached = abs(self._tilt_target - goal) < 1e-9
            settled = settled + 1 if (resting and reached) else 0
            end: CycleEnd | None = None
            if terminated:
                end = CycleEnd.TERMINATED
            elif self._past_pivot(face, forward=True):
                face, end = (face + 1) % n, CycleEnd.APEX
            elif self._past_pivot(face, forward=False):
                face, end = (face - 1) % n, CycleEnd.APEX_BACKWARD
            elif settled * self.dt >= AT_REST_TIME:
                face, end = int(info["resting_face"]), CycleEnd.REST
            elif steps >= self.cycle_max_steps:
                end = CycleEnd.CAP
            if self._steps >= self.cycle_step_limit and end is None:
                end = CycleEnd.TIME_LIMIT
            if end is not None:
                break
        self._cycle_face = face
        self._previous_vision = previous_vision
        truncated = end is CycleEnd.TIME_LIMIT or (
            not terminated and self._steps >= self.cycle_step_limit
        )
        # The reward of the transition: the reward terms at its end, shaped (reward "dense")
        # from the achieved goal at its start.
        if self.reward_type is RewardType.DENSE:
            info["previous_achieved_goal"] = start
        info.update(self.reward_terms(obs["achieved_goal"], obs["desired_goal"], info))
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        info.update(
            cycle_end=end.value,
            cycle_face=face,
            cycle_tilt=theta,
            cycle_env_steps=steps,
            cycle_physics_steps=steps * self.frame_skip,
            episode_env_steps=self._steps,
        )
        return self._cycle_obs(obs, previous_vision), reward, terminated, truncated, info

    def _apply_action(self, a: NDArray[np.floating[Any]]) -> None:
        """Write the controls of action ``a`` (clipped to [-1, 1], mapped linearly onto the
        control ranges); ``a`` is kept. A NaN or infinite entry raises ValueError naming the
        entries (nothing is written)."""
        tilt_step = self._tilt_step
        if self._full:
            if not math.isfinite(sum(a.tolist())):  # a NaN or infinite entry makes it so
                _refuse_non_finite(a)
            ctrl = np.minimum(np.maximum(a, -1.0), 1.0) * self._ctrl_half + self._ctrl_mid
            change = float(ctrl[_TILT]) - self._tilt_target
            self._tilt_target += -tilt_step if change < -tilt_step else min(change, tilt_step)
            ctrl[_TILT] = self._tilt_target
            self._ctrl[self._actuators] = ctrl
            return
        # "tilt": every other actuator holds the episode's starting pose, which reset left in
        # ctrl (and a restored state brings back); only the tilt, and the mount's slides for a
        # tilt_axis, change.
        x = float(a[0])
        if not math.isfinite(x):
            _refuse_non_finite(a)
        x = min(max(x, -1.0), 1.0)
        # The tilt target moves toward the command at most max_tilt_rate: a step change of the
        # tilt slams the palm and throws the object.
        change = self._tilt_mid + x * self._tilt_half - self._tilt_target
        self._tilt_target += -tilt_step if change < -tilt_step else min(change, tilt_step)
        hold = self._hold_ctrl
        ctrl = self._ctrl
        ctrl[self._tilt_id] = self._tilt_target
        if self.tilt_axis:
            # Turn about the line at hand z = tilt_axis instead of the mount's hinge (through
            # the palm centre): slide the mount so that line stays put in the world. From the
            # palm-up pose, hand z = world x and a tilt t sends it to (cos t, 0, -sin t).
            axis, tilt = self.tilt_axis, self._tilt_target
            ctrl[self._slide_x_id] = hold[_SLIDE_X] + axis * (1.0 - math.cos(tilt))
            ctrl[self._slide_z_id] = hold[_SLIDE_Z] + axis * math.sin(tilt)

    # --- hooks for the tasks ---------------------------------------------------------------
    def _reset_task(self, variation: Variation) -> None:
        """Put hand and object in the task's starting state (after reset_palm_up)."""
        raise NotImplementedError

    def _task_failure(self) -> bool:
        """Whether the object is lost for this task (off the hand, on the floor, ...)."""
        raise NotImplementedError

    # --- observation -----------------------------------------------------------------------
    def _get_obs(self) -> dict[str, NDArray[np.float64]]:
        sim = self.sim
        palm, _, obj, obj_pos = sim.frames()
        sensor = self.sensor
        noisy = sensor.noise_std != 0.0
        # The generator is read only for a noisy measurement.
        vision = sensor.measure_flat(obj, obj_pos, self.np_random if noisy else None)
        # The roll angle about the hand x-axis, atan2(R_hand[2, 1], R_hand[1, 1]) of the object's
        # orientation in the hand R_hand = palm_rot.T @ est_rot, from the estimate's y column.
        # A noiseless sensor's corners are the object's own, so their fit gives its orientation
        # back (to rounding, about 1e-16), and the angle is read from that orientation instead.
        if noisy:
            _, r01, _, _, r11, _, _, r21, _ = self._pose_estimator.rotation_floats(vision)
        else:
            r01, r11, r21 = obj[1], obj[4], obj[7]
        _, p01, p02, _, p11, p12, _, p21, p22 = palm
        angle = math.atan2(p02 * r01 + p12 * r11 + p22 * r21, p01 * r01 + p11 * r11 + p21 * r21)
        joints = self._joint_views
        if joints is None:
            joints = (
                self._qpos[self._hand_qpos],
                self._qvel[self._hand_qvel],
                self._qpos[self._arm_qpos],
            )
        palm_quat = self._palm_quat
        mujoco.mju_mat2Quat(palm_quat, self._palm_xmat)
        observation = np.concatenate(
            (vision, joints[0], joints[1], joints[2], sim.palm_position, palm_quat)
        )
        achieved = (math.cos(angle), math.sin(angle))
        # Fresh arrays, handed out as they are: the env keeps this dict only to return a copy
        # of it should the next step diverge.
        obs = {
            "observation": observation,
            "achieved_goal": np.array(achieved),
            "desired_goal": self._desired_goal.copy(),
        }
        # The achieved goal as floats, for the reward terms of the info of this obs.
        self._achieved_of, self._achieved = obs, achieved
        return obs

    @staticmethod
    def _copy_obs(obs: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
        return {key: value.copy() for key, value in obs.items()}

    # --- reward ----------------------------------------------------------------------------
    def compute_reward(
        self,
        achieved_goal: NDArray[np.float64],
        desired_goal: NDArray[np.float64],
        info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | NDArray[Any],
    ) -> NDArray[np.float64] | float:
        """The reward for reaching ``achieved_goal`` when ``desired_goal`` is wanted.

        Works on single goals (shape (2,)) and on batches (shape (n, 2)) with a matching
        sequence of info dicts, as hindsight experience replay calls it. The reward is the sum
        of the terms of :meth:`reward_terms`.
        """
        return reward_of_terms(self.reward_terms(achieved_goal, desired_goal, info))

    def reward_terms(
        self,
        achieved_goal: NDArray[np.float64],
        desired_goal: NDArray[np.float64],
        info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | NDArray[Any],
    ) -> dict[str, Any]:
        """The reward's terms (see the class docstring); floats for a single goal.

        Reads ``info["at_rest"]``, ``info["dropped"]`` and, for the "dense" reward,
        ``info["previous_achieved_goal"]``.
        """
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        dense = self.reward_type is RewardType.DENSE
        if achieved.ndim == 1 and desired.ndim == 1 and isinstance(info, Mapping):
            goal = desired.tolist()
            previous = info.get("previous_achieved_goal") if dense else None
            before = (
                None if previous is None else goal_distance(np.asarray(previous).tolist(), goal)
            )
            terms = reward_terms_of(
                goal_distance(achieved.tolist(), goal),
                bool(info.get("at_rest", False)),
                bool(info.get("dropped", False)),
                self.reward_type,
                self.reward_gamma,
                before,
            )
            return {key: float(value) for key, value in terms.items()}
        infos = [info] if isinstance(info, Mapping) else list(info)
        at_rest = np.array([bool(i.get("at_rest", False)) for i in infos])
        dropped = np.array([bool(i.get("dropped", False)) for i in infos])
        previous_distance = None
        if dense:
            previous = np.array(
                [i.get("previous_achieved_goal", (math.nan, math.nan)) for i in infos],
                dtype=np.float64,
            )
            if not np.isnan(previous).any():
                previous_distance = goal_distance(
                    previous[0] if isinstance(info, Mapping) else previous, desired
                )
        if isinstance(info, Mapping):
            at_rest, dropped = at_rest[0], dropped[0]
        return reward_terms_of(
            goal_distance(achieved, desired),
            at_rest,
            dropped,
            self.reward_type,
            self.reward_gamma,
            previous_distance,
        )

    def potential(
        self, achieved_goal: NDArray[np.float64], desired_goal: NDArray[np.float64]
    ) -> NDArray[np.float64] | float:
        """Phi = -SHAPING_WEIGHT * delta / pi, delta the angle (rad, in [0, pi]) between the
        goals: the remaining roll angle of the "dense" reward (single goals or batches)."""
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        phi = -SHAPING_WEIGHT * goal_distance(achieved, desired) / math.pi
        return float(phi) if np.ndim(phi) == 0 else phi

    # --- info: the true state, for evaluation ----------------------------------------------
    def _get_info(
        self,
        obs: dict[str, NDArray[np.float64]],
        *,
        unstable: bool,
        dropped: bool,
        previous: NDArray[np.float64] | None = None,
    ) -> dict[str, Any]:
        sim = self.sim
        # Both orientations as floats, read once per step, for the face, the energy, the tilt.
        palm, _, obj, obj_pos = sim.frames()
        quat = sim.object_quat.copy()  # MuJoCo's own, from which xmat was made
        w0, w1, w2, v0, v1, v2 = sim.object_cvel.tolist()  # angular, then linear
        velocity = np.array([v0, v1, v2, w0, w1, w2])
        speed_sq = v0 * v0 + v1 * v1 + v2 * v2
        speed = math.sqrt(speed_sq)
        spin = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        face = sim.resting_face()
        contacts, on_table, on_floor, held = sim.contact_summary()
        # Resting on the hand: supported from below by the palm or the straight fingers only,
        # not held by a finger from the side, not touching the table.
        on_hand = contacts > 0 and not (held or on_table or on_floor)
        resting = speed < AT_REST_SPEED and spin < AT_REST_ANGULAR_SPEED
        self._rest_steps = self._rest_steps + 1 if resting and on_hand else 0
        at_rest = self._rest_steps * self.dt >= AT_REST_TIME
        unstable, dropped = bool(unstable), bool(dropped)
        success = at_rest and face == self.target_face and not unstable and not dropped
        energy = self._kinetic_energy(speed_sq, (w0, w1, w2), obj)
        # The palm's tilt: the angle of hand +z (the third column) below the horizontal (the
        # paper's theta).
        tilt = math.atan2(-palm[8], math.hypot(palm[2], palm[5]))
        pos = sim.object_position.copy()
        # A NaN or inf in the velocity or the orientation reaches the energy; nan_to_num leaves
        # finite arrays as they are, so testing a sum is enough (obj_pos: pos, as floats; the
        # quaternion is finite when the rotation it comes from, obj, is).
        if unstable or not (math.isfinite(energy) and math.isfinite(sum(obj_pos) + sum(obj))):
            pos, quat, velocity = np.nan_to_num(pos), np.nan_to_num(quat), np.nan_to_num(velocity)
        info: dict[str, Any] = {
            "object_pos": pos,
            "object_quat": quat,
            "object_velocity": velocity,
            "resting_face": face,
            "kinetic_energy": energy if math.isfinite(energy) else float(np.nan_to_num(energy)),
            "palm_tilt": tilt if math.isfinite(tilt) else float(np.nan_to_num(tilt)),
            "contact_count": contacts,
            "on_hand": on_hand,
            "at_rest": at_rest,
            "dropped": dropped,
            "sim_unstable": unstable,
            "is_success": success,
            "time": self._data.time,
            "perturbation_force": self._perturbation_force.copy(),
        }
        if self.reward_type is RewardType.DENSE:
            # The achieved goal of the step before (of this one at reset: no progress).
            info["previous_achieved_goal"] = (
                obs["achieved_goal"].copy() if previous is None else previous.copy()
            )
        if self._own_reward_rule:
            # The terms from the floats the step already has (what reward_terms gives).
            achieved = self._achieved if obs is self._achieved_of else obs["achieved_goal"].tolist()
            before = None
            if self.reward_type is RewardType.DENSE:
                before = goal_distance(info["previous_achieved_goal"].tolist(), self._desired)
            terms = reward_terms_of(
                goal_distance(achieved, self._desired),
                at_rest,
                dropped,
                self.reward_type,
                self.reward_gamma,
                before,
            )
            info.update(terms)  # floats, from floats
        else:
            info.update(self.reward_terms(obs["achieved_goal"], obs["desired_goal"], info))
        return info

    def _kinetic_energy(
        self,
        speed_sq: float,
        angular: tuple[float, float, float],
        rot: list[float] | None = None,
    ) -> float:
        """Eq. 5 on the true state: 1/2 (m v^2 + w^T I w), I the world-frame inertia.

        ``w^T (R I_body R^T) w`` is taken as ``b^T I_body b`` with ``b = R^T w``, the angular
        velocity in the object frame (the same number, fewer operations). ``rot``: the object's
        orientation's 9 entries row by row, if already read.
        """
        w0, w1, w2 = angular
        prism = self._prism
        if prism is not self._inertia_of:  # a new episode's object: its inertia, as floats
            (i00, i01, i02), (_, i11, i12), (_, _, i22) = prism.inertia.tolist()
            self._inertia_of, self._inertia_rows = prism, ((i00, i01, i02), (i11, i12, i22))
            self._object_mass = prism.mass
        if rot is None:
            rot = self.sim.frames()[2]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        b0 = r00 * w0 + r10 * w1 + r20 * w2
        b1 = r01 * w0 + r11 * w1 + r21 * w2
        b2 = r02 * w0 + r12 * w1 + r22 * w2
        (i00, i01, i02), (i11, i12, i22) = self._inertia_rows
        spin = i00 * b0 * b0 + i11 * b1 * b1 + i22 * b2 * b2
        spin += 2.0 * (i01 * b0 * b1 + i02 * b0 * b2 + i12 * b1 * b2)
        return 0.5 * (self._object_mass * speed_sq + spin)

    # --- simulation health -----------------------------------------------------------------
    def _divergence_count(self) -> int:
        numbers = self._warning_number.tolist()
        i, j, k = _DIVERGENCE_INDEX
        return numbers[i] + numbers[j] + numbers[k]

    def _diverged(self) -> bool:
        """Whether MuJoCo warned of divergence since the last check, or the state is not finite.

        Checked once per env step, after all of its physics steps. MuJoCo checks qpos, qvel
        and qacc itself at the start of every physics step (the warnings); what it has not
        checked is the last step's integration, whose qpos is finite when qvel is (the qpos
        it started from was checked), so testing qvel is enough.
        """
        count = self._divergence_count()
        diverged = count > self._warnings_seen
        self._warnings_seen = count
        # The sum is not finite when some entry is NaN or infinite (or when they are so large
        # that it overflows, far beyond MuJoCo's own limit, mjMAXVAL = 1e10).
        return diverged or not math.isfinite(sum(self._qvel.tolist()))

    # --- rendering -------------------------------------------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model being stepped (as ``gymnasium.envs.mujoco.MujocoEnv.model``)."""
        return self.sim.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data being stepped (as ``gymnasium.envs.mujoco.MujocoEnv.data``)."""
        return self.sim.data

    def render(self) -> Any:
        """A frame of ``render_mode`` from the env's camera (``camera_name`` / ``camera_id``).

        ``"rgb_array"``: (height, width, 3) uint8. ``"depth_array"``: (height, width) float32,
        the depth in metres along the camera's view axis. ``"rgbd_tuple"``: both, from one
        drawing. ``"human"``: updates MuJoCo's viewer window, returns None. Without a render
        mode it warns (as Gymnasium's environments do) and returns None.
        """
        mode = self.render_mode
        if mode is None:
            env_id = "PalmRoll-v0" if self.spec is None else self.spec.id
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                f'e.g. gym.make("{env_id}", render_mode="rgb_array")'
            )
            return None
        if mode == "human":
            if self._viewer is None:
                import mujoco.viewer

                self._viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            self._viewer.sync()
            return None
        renderer = self.sim.renderer(self.width, self.height)
        rgb, depth = renderer.render(
            self.sim.data,
            self.camera_id,
            rgb=mode != "depth_array",
            depth=mode != "rgb_array",
        )
        if mode == "rgb_array":
            return rgb
        if mode == "depth_array":
            return depth
        return rgb, depth

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self.sim.close()

    # --- pickling: the arguments and the full state ----------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = EzPickle.__getstate__(self)
        if self._last_obs is not None:
            sim = self.sim
            size = mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_INTEGRATION)
            physics = np.empty(size)
            mujoco.mj_getState(sim.model, sim.data, physics, mujoco.mjtState.mjSTATE_INTEGRATION)
            state["_episode"] = {
                "physics": physics,
                "object_model": self._snapshot_object_model(),
                "prism": self._prism,
                "noise": self.sensor.noise_std,
                "rng": self.np_random.bit_generator.state,
                "rng_seed": self._np_random_seed,
                "last_obs": self._copy_obs(self._last_obs),
                "rest_steps": self._rest_steps,
                "steps": self._steps,
                "tilt_target": self._tilt_target,
                "hold_ctrl": self._hold_ctrl.copy(),
                "warnings_seen": self._warnings_seen,
                "perturbation": (None if self._perturber is None else self._perturber.get_state()),
                "perturbation_force": self._perturbation_force.copy(),
                "faces": (self.initial_face, self.target_face),
                "cycle_face": self._cycle_face,
                "previous_vision": (
                    None if self._previous_vision is None else self._previous_vision.copy()
                ),
            }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        episode = state.pop("_episode", None)
        EzPickle.__setstate__(self, state)
        if episode is None:
            return
        sim = self.sim
        m, body, geoms = sim.model, sim.object_body, sim.object_friction_geoms
        for key, value in episode["object_model"].items():
            if key == "geom_friction":
                m.geom_friction[geoms] = value
            else:
                getattr(m, key)[body] = value
        self._prism = episode["prism"]
        sim.prism = self._prism
        self.sensor.noise_std = episode["noise"]
        mujoco.mj_setConst(m, sim.data)
        mujoco.mj_setState(m, sim.data, episode["physics"], mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, sim.data)
        self._np_random = np.random.Generator(np.random.PCG64())
        self._np_random.bit_generator.state = episode["rng"]
        self._np_random_seed = episode["rng_seed"]
        self._last_obs = episode["last_obs"]
        self._rest_steps = episode["rest_steps"]
        self._steps = episode["steps"]
        self._tilt_target = episode["tilt_target"]
        self._hold_ctrl = episode["hold_ctrl"]
        self._warnings_seen = episode["warnings_seen"]
        if self._perturber is not None and episode.get("perturbation") is not None:
            self._perturber.set_state(episode["perturbation"])
        self._perturbation_force = np.array(episode.get("perturbation_force", np.zeros(3)))
        self._set_faces(*episode.get("faces", self._default_faces))
        self._cycle_face = episode.get("cycle_face", self.initial_face)
        self._previous_vision = episode.get("previous_vision")
