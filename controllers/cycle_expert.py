"""The paper's palm controller acting through cycle actions (PalmRoll-v0 ``action_mode="cycle"``).

Section IV sends "only one command to the robotic hand per contact cycle"; in cycle mode the
environment itself holds each command until the cycle ends, so the controller's whole job is
the decision at each cycle's start: from the observation it estimates the object's pose (the
rigid fit of the tracked corners), its velocity and kinetic energy (eq. 5, from the
observation's finite-difference corner velocities), which cycle starts (the apex just passed,
or a rest), and commands the tilt of :func:`controllers.palm_tilt.tilt_for_next_cycle` for that
cycle's geometry (``prior.prism.cycle_geometry``).

Which cycle starts, from the estimate alone: the controller keeps the face whose cycle came
last (at the episode's start, the face the object rests on). If the centre of mass is past the
vertical through that face's ``r1`` (hand +z), the object has just passed the apex: the next
face is landing (an intermediate cycle, or the last one when it is the target). If it is past
``r0`` the other way, the object rolled back: the palm is laid flat. Otherwise the object is at
rest (or the cycle hit its cap): a first cycle from the face it rests on (eq. 8), each restart
``RETRY_TIP_STEP`` further past the tip-over tilt, as :class:`controllers.PalmExpert` does. An
object that lands one face past the target is stopped with a flat palm (cycle actions roll only
toward the fingertips: tilts 0-60 deg).

It follows stable-baselines3's ``predict`` contract on single or batched observations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from controllers.env_view import roll_env_view
from controllers.episode_batch import EpisodePolicy
from controllers.epsilon import EpsilonModel, impact_epsilon, resolve_epsilon
from controllers.palm_policies import RETRY_TIP_STEP, goal_face
from controllers.palm_tilt import TiltMargins, kinetic_energy, tilt_for_next_cycle
from palm_roll_env.constants import GRAVITY
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.vision import PoseEstimator

__all__ = [
    "CycleDecision",
    "CycleEpisode",
    "CycleExpert",
    "CycleStart",
    "EstimatedState",
]


@dataclass(frozen=True)
class EstimatedState:
    """The object's state as the controller estimates it from one cycle-mode observation."""

    #: How far (m) the centre of mass is past the vertical through each face's ``r1``, along
    #: the horizontal of hand +z (negative: before it), and past each face's ``r0``.
    past_r1: tuple[float, ...]
    past_r0: tuple[float, ...]
    #: Eq. 5: kinetic energy (J) from the finite-difference velocities.
    kinetic_energy: float
    #: The face whose outward normal points most nearly into the palm.
    resting_face: int
    #: The palm's tilt (rad), from the observed hand orientation.
    palm_tilt: float


class CycleStart(str, Enum):
    """What the controller sees starting: the cycle rule it applies."""

    FIRST = "first"
    INTERMEDIATE = "intermediate"
    LAST = "last"
    BACKWARD = "backward"
    OVERSHOOT = "overshoot"
    DONE = "done"


@dataclass(frozen=True)
class CycleDecision:
    """One decision: the cycle seen starting, the face it lands on, E0 and the tilt (rad)."""

    start: CycleStart
    face: int
    energy: float
    theta: float


@dataclass
class CycleEpisode:
    """What the cycle expert keeps of one environment's episode: the target face, the face
    whose cycle came last (None before the first decision), the restarts of rolls that fell
    short and the decisions so far."""

    target: int
    face: int | None = None
    restarts: int = 0
    log: list[CycleDecision] = field(default_factory=list)


class CycleExpert(EpisodePolicy[CycleEpisode]):
    """The paper's palm controller (Section IV) choosing one tilt per cycle-mode action.

    Args:
        env: A PalmRoll-v0 environment (wrapped or not) in ``action_mode="cycle"``.
        epsilon: The impact coefficient of eq. 2: ``"calibrated"`` (default: the values of
            ``epsilon_value``, measured offline in the tilt-mode expert's closed loop by
            ``benchmarks.registry.calibrated_epsilon``), ``"impact"`` (the rigid-impact model:
            1/16 for a cube, too little here: 0 of 5 two-face rolls), ``"paper"`` or a number
            in [0, 1].
        epsilon_value: For ``"calibrated"``: one value, or one per face (required).
        margins: Margins of the tilt rule.
        first_tilt: A fixed tilt (rad) for the episode's first cycle instead of eq. 8's (to
            probe the width of its window); None: the rule's.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        epsilon: str | float = "calibrated",
        epsilon_value: float | Sequence[float] | None = None,
        margins: TiltMargins | None = None,
        first_tilt: float | None = None,
    ) -> None:
        super().__init__()
        base = roll_env_view(env)
        if getattr(base, "action_mode", None) != "cycle":
            raise ValueError(
                f"CycleExpert acts through cycle actions; this environment's action_mode is "
                f"{getattr(base, 'action_mode', None)!r} (make it with action_mode='cycle')"
            )
        self.prior = base.prior
        self.prism = self.prior.prism
        self.dt = float(base.dt)
        self.mu = self.prism.friction
        self.margins = margins or TiltMargins()
        self.first_tilt = first_tilt
        self.n_faces = self.prism.n_faces
        self.layout = ObservationLayout(len(self.prior.tracked_corners), vision_velocity=True)
        self._vision = self.layout.blocks["vision"]
        self._velocity = self.layout.blocks["vision_velocity"]
        self._pose = PoseEstimator(self.prior.tracked_corners)
        self._orientations = np.array(
            [self.prism.resting_orientation(f) for f in range(self.n_faces)]
        )
        # The action is affine in the tilt: a(theta) = a0 + theta * slope.
        self._a0 = float(base.tilt_action(0.0)[0])
        self._slope = (float(base.tilt_action(0.1)[0]) - self._a0) / 0.1
        self.epsilons = self._epsilons(epsilon, epsilon_value)

    def _epsilons(
        self, epsilon: str | float, epsilon_value: float | Sequence[float] | None
    ) -> list[float]:
        prism, n = self.prism, self.n_faces
        if isinstance(epsilon, bool):
            raise ValueError(
                f"epsilon={epsilon!r} is not allowed; give a number in [0, 1] or a name"
            )
        if isinstance(epsilon, (int, float)):
            if not 0.0 <= float(epsilon) <= 1.0:
                raise ValueError(f"epsilon={epsilon!r} is not allowed; give a number in [0, 1]")
            return [float(epsilon)] * n
        if epsilon == EpsilonModel.CALIBRATED.value:
            if epsilon_value is None:
                raise ValueError(
                    "epsilon='calibrated' needs epsilon_value: the calibration runs episodes, "
                    "which is benchmarks' work (benchmarks.registry.calibrated_epsilon(prism) "
                    "gives it; the grid's 'expert-cycle' passes it)"
                )
            values = np.atleast_1d(np.asarray(epsilon_value, dtype=float))
            if values.size == 1:
                values = np.full(n, float(values[0]))
            if values.shape != (n,) or not np.all((values >= 0) & (values <= 1)):
                raise ValueError(
                    f"epsilon_value={epsilon_value!r} is not allowed; give one number in [0, 1] "
                    f"or {n}, one per face"
                )
            return [float(v) for v in values]
        if epsilon == EpsilonModel.IMPACT.value:
            x = prism.com_yz
            inertia = float(prism.inertia[0, 0])
            return [impact_epsilon(prism.mass, inertia, f.r0, f.r1, x) for f in prism.faces]
        return [resolve_epsilon(epsilon)] * n

    # --- the SB3 contract (EpisodePolicy) -------------------------------------------------
    def _start_episode(
        self, observation: NDArray[np.float64], desired_goal: NDArray[np.float64]
    ) -> CycleEpisode:
        return self.new_episode(desired_goal)

    def _act(self, episode: CycleEpisode, observation: NDArray[np.float64]) -> float:
        theta = self.decide(episode, observation).theta
        return min(max(self._a0 + theta * self._slope, -1.0), 1.0)

    def episode_log(self, index: int = 0) -> list[CycleDecision]:
        """The decisions of environment ``index``'s episode."""
        episode = self._batch.episode(index)
        return [] if episode is None else list(episode.log)

    # --- the decision ----------------------------------------------------------------------
    def new_episode(self, desired_goal: NDArray[np.float64]) -> CycleEpisode:
        """The state of a new episode whose goal is ``desired_goal`` (its target face)."""
        return CycleEpisode(target=goal_face(self._orientations, desired_goal))

    def estimate(self, observation: NDArray[np.float64]) -> EstimatedState:
        """The object's state from one cycle-mode observation vector (eq. 5 for the energy)."""
        vision = observation[self._vision].reshape(-1, 3)
        previous = vision - self.dt * observation[self._velocity].reshape(-1, 3)
        palm = np.array(self.layout.palm_rotation_rows(observation))
        com_now, angle_now, rot = self._com_and_angle(vision, palm)
        com_before, angle_before, _ = self._com_and_angle(previous, palm)
        velocity = (com_now - com_before) / self.dt
        spin = math.remainder(angle_now - angle_before, 2.0 * math.pi) / self.dt
        energy = kinetic_energy(self.prism.mass, self.prior.inertia_x, velocity, spin)
        # The apex tests: the centre of mass against the vertical through a pivot, along the
        # horizontal of hand +z (the world's x-y components of the hand's z column).
        horizontal = np.array([palm[0, 2], palm[1, 2], 0.0])
        horizontal /= max(float(np.linalg.norm(horizontal)), 1e-12)
        origin = com_now - rot @ self.prism.com
        past_r0, past_r1 = [], []
        for f in self.prism.faces:
            past_r0.append(float((com_now - origin - rot @ (0.0, *f.r0)) @ horizontal))
            past_r1.append(float((com_now - origin - rot @ (0.0, *f.r1)) @ horizontal))
        # Resting face: the face normal (object frame) most nearly along -hand y.
        down = rot.T @ palm[:, 1]
        face = int(
            np.argmin([f.normal[0] * down[1] + f.normal[1] * down[2] for f in self.prism.faces])
        )
        tilt = math.atan2(-palm[2, 2], math.hypot(palm[0, 2], palm[1, 2]))
        return EstimatedState(
            past_r1=tuple(past_r1),
            past_r0=tuple(past_r0),
            kinetic_energy=float(energy),
            resting_face=face,
            palm_tilt=tilt,
        )

    def _com_and_angle(
        self, vision: NDArray[np.float64], palm: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
        origin, rot_floats = self._pose.pose_floats(vision)
        rot = np.array(rot_floats).reshape(3, 3)
        com = np.array(origin) + rot @ self.prism.com
        in_hand = palm.T @ rot
        return com, math.atan2(in_hand[2, 1], in_hand[1, 1]), rot

    def decide(self, episode: CycleEpisode, observation: NDArray[np.float64]) -> CycleDecision:
        """The tilt for the cycle that starts with ``observation``, updating ``episode``."""
        state = self.estimate(observation)
        target, face = episode.target, episode.face
        n = self.n_faces
        if face is not None and state.past_r1[face] > 0.0:
            face = (face + 1) % n
            if face == target:
                start = CycleStart.LAST
            elif face == (target + 1) % n:
                start = CycleStart.OVERSHOOT
            else:
                start = CycleStart.INTERMEDIATE
        elif face is not None and state.past_r0[face] < 0.0:
            face, start = (face - 1) % n, CycleStart.BACKWARD
        else:
            if face is not None:
                episode.restarts += 1
            face = state.resting_face
            start = CycleStart.DONE if face == target else CycleStart.FIRST
        episode.face = face
        theta = self._tilt(start, face, state.kinetic_energy, episode.restarts, not episode.log)
        decision = CycleDecision(start, face, state.kinetic_energy, theta)
        episode.log.append(decision)
        return decision

    def _tilt(
        self, start: CycleStart, face: int, energy: float, restarts: int, first: bool
    ) -> float:
        """The tilt (rad) of the paper's rule for a cycle of kind ``start`` on ``face``."""
        if start in (CycleStart.BACKWARD, CycleStart.OVERSHOOT, CycleStart.DONE):
            return 0.0  # a flat palm stops the object best
        if start is CycleStart.FIRST and first and self.first_tilt is not None:
            return float(self.first_tilt)
        margins = self.margins
        if start is CycleStart.FIRST and restarts:
            tip = min(margins.tip_margin + restarts * RETRY_TIP_STEP, 0.25 * math.pi)
            margins = replace(margins, tip_margin=tip)
        decision = tilt_for_next_cycle(
            self.prism.cycle_geometry(face),
            max(energy, 0.0),
            self.epsilons[face],
            self.prism.mass,
            GRAVITY,
            self.mu,
            first_cycle=start is CycleStart.FIRST,
            last_cycle=start is CycleStart.LAST,
            margins=margins,
        )
        return decision.theta
