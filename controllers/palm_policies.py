"""The palm-only policies of Section IV: the energy-based expert and the naive tilt baseline.

Both follow stable-baselines3's policy contract,
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``,
on single or batched (``VecEnv``) observations, so that
``stable_baselines3.common.evaluation.evaluate_policy`` scores them as it scores PPO. They keep
one :class:`~controllers.cycle_tracking.CycleTracker` per environment of the batch and forget it
where ``episode_start`` is True.

They are built from an environment (``PalmExpert(env)``) but read from it only the object's
prior (``env.unwrapped.prior``), the control period, how a palm tilt maps to an action
(``env.unwrapped.tilt_action``) and how fast the palm may turn (``max_tilt_rate``); they act
only through actions and see only observations. The roll's direction comes from
:func:`palm_roll_env.roll_plan.roll_plan` of the prior's prism, the observed resting face and
the observed spot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from controllers.cycle_tracking import CycleEvent, CycleTracker, ObjectState
from controllers.env_view import roll_env_view
from controllers.episode_batch import EpisodePolicy
from controllers.epsilon import EpsilonModel, impact_epsilon, resolve_epsilon
from controllers.epsilon_online import OnlineEpsilon, epsilon_sample
from controllers.palm_tilt import (
    TiltMargins,
    allowed_tilt_range,
    naive_tilt,
    tilt_for_next_cycle,
    tip_over_tilt,
)
from palm_roll_env.constants import GRAVITY, SUPPORT_END, SUPPORT_START
from palm_roll_env.prism import CycleGeometry
from palm_roll_env.roll_plan import RollDirection, RollPlan, roll_plan

__all__ = [
    "LoggedCycle",
    "NaiveTilt",
    "PalmExpert",
    "TiltEpisode",
    "TiltPolicy",
    "goal_face",
    "seems_still",
]

#: The object counts as stopped (for restarting a roll that fell short) below this estimated
#: speed (m/s), held for STALL_TIME (s).
STALL_SPEED = 0.01
STALL_TIME = 0.3
#: With noisy vision an object at rest seems to move: the stall speed is raised by this many
#: times the tracker's noise speed (CycleTracker.speed_noise, the RMS; at rest the estimate
#: stays below about twice it).
STALL_NOISE = 2.5
#: Extra tip margin (rad) per restart of a roll that fell short (see PalmExpert._cycle_tilt).
RETRY_TIP_STEP = 0.05
#: How near (rad) the palm must be to a cycle's tilt when the face lands for the online
#: epsilon to learn from the cycle (PalmExpert._learn).
LANDING_TILT_TOLERANCE = 0.1
#: Share of the palm's own turn's energy a tipping object is counted on to keep (see
#: PalmExpert._cycle_tilt).
FLICK_SHARE = 0.5
#: How much smaller (rad) the next face's tip-over must be for the flick (PalmExpert.flicks).
FLICK_GAP = 0.02
#: How far (rad) below the flick's tilt the palm must start for the flick rule.
FLICK_RUN = 0.2
#: Share of the energy a tipping object turns with that eq. 8 counts on, and how far (rad)
#: it must have turned about its pivot before the palm starts down (PalmExpert._tipping_tilt).
TIP_SHARE = 0.8
TIP_START = 0.02
#: The share counted on before that, while the object still turns with the palm: the palm
#: turns back as soon as a flick with that share of the energy lifts the object to the apex
#: (the palm's turn back lifts it off the face), instead of waiting for it to lift.
RIDE_SHARE = 0.3
#: How far (rad) the palm keeps from tipping the object off the target face it rests on:
#: the landing's rebound rocks a target face whose centre of mass lies near one end back
#: over that end (docs/notes/palm_expert_generalization.md).
REST_MARGIN = 0.4
#: Largest uphill tilt (rad) with which the palm brakes a rolling object (see
#: PalmExpert._cycle_tilt), and how far (rad) it stays from the tilt at which the landing
#: face would tip the object back over its other end.
MAX_BRAKE = 0.35
BRAKE_MARGIN = 0.1


def seems_still(tracker: CycleTracker, speed: float = STALL_SPEED) -> bool:
    """Whether the tracker's last estimate shows the object at rest: its speed below
    ``speed`` (m/s, default :data:`STALL_SPEED`) raised by :data:`STALL_NOISE` times the
    vision noise's own speed (``tracker.speed_noise``). False before the first observation."""
    state = tracker.state
    if state is None:
        return False
    v0, v1, v2 = state.velocity.tolist()
    seen = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # np.linalg.norm
    return seen < speed + STALL_NOISE * tracker.speed_noise


def goal_face(orientations: NDArray[np.float64], desired_goal: NDArray[np.float64]) -> int:
    """The face whose resting roll angle (``orientations``, rad) is nearest the goal's.

    ``desired_goal`` is (cos a, sin a) of the target roll angle a, as the envs give it.
    """
    angle = math.atan2(desired_goal[1], desired_goal[0])
    return int(np.argmin(np.abs(np.angle(np.exp(1j * (orientations - angle))))))


class LoggedCycle(NamedTuple):
    """One cycle of an episode's log: the object's estimated kinetic energy when the cycle
    started (J), the tracker's event and the palm tilt chosen for it (rad)."""

    energy: float
    event: CycleEvent
    tilt: float


@dataclass
class TiltEpisode:
    """What a palm policy keeps of one environment's episode.

    Attributes:
        tracker: The contact-cycle tracker of the object's pose estimates.
        target: The face the object must come to rest on.
        epsilon: The episode's online epsilon estimator (None: the policy's fixed epsilons).
        direction: +1 rolling toward the fingertips, -1 toward the wrist; None until the
            first observation is planned.
        theta: The palm tilt commanded now (rad).
        stalled: How long (s) the object has seemed at rest off the target.
        restarts: How often a roll that fell short was tipped again.
        log: The cycles so far.
        landing_tilt: The palm's tilt (rad) when the present cycle's face landed; None before
            it landed, inf when the palm left the cycle's tilt during the lift (no epsilon
            sample then).
        past_target: Whether the object has rolled past the target since the roll last
            started from rest (PalmExpert with ``roll_back``: a flat palm on every face then).
    """

    tracker: CycleTracker
    target: int
    epsilon: OnlineEpsilon | None
    direction: int | None = None
    theta: float = 0.0
    stalled: float = 0.0
    restarts: int = 0
    log: list[LoggedCycle] = field(default_factory=list)
    landing_tilt: float | None = None
    past_target: bool = False


class TiltPolicy(EpisodePolicy[TiltEpisode]):
    """Base of the palm policies: one palm tilt per contact cycle, through the env's actions.

    Args:
        env: The environment (wrapped or not) the policy will act in.
        velocity_window: Poses differenced for velocities (see CycleTracker).
    """

    def __init__(self, env: gym.Env[Any, Any], velocity_window: int = 15) -> None:
        super().__init__()
        base = roll_env_view(env)
        self.prior = base.prior
        self.prism = self.prior.prism
        self.dt = float(base.dt)
        self.mu = self.prism.friction
        self.velocity_window = velocity_window
        self.n_faces = self.prism.n_faces
        self._orientations = np.array(
            [self.prism.resting_orientation(f) for f in range(self.n_faces)]
        )
        # The action is affine in the tilt: a(theta) = a0 + theta * slope.
        self._a0 = np.asarray(base.tilt_action(0.0), dtype=np.float64)
        self._slope = np.asarray(base.tilt_action(0.1), dtype=np.float64) - self._a0
        self._slope /= 0.1
        self._action_width = len(self._a0)
        #: How fast the palm turns (rad/s): the env's rate limit of the tilt (its action).
        self.tilt_rate = float(getattr(base, "max_tilt_rate", 0.0))
        #: Stop an object that rolls past the target and roll it back (PalmExpert's choice).
        self.roll_back = False
        self._geometries = [self.prism.cycle_geometry(f) for f in range(self.n_faces)]
        self._inertia_x = float(self.prior.inertia_x)
        #: Fixed epsilon of each landing face (PalmExpert sets it; unused by NaiveTilt).
        self.epsilons = [0.0] * self.n_faces

    # --- the SB3 contract (EpisodePolicy) -------------------------------------------------
    def _start_episode(
        self, observation: NDArray[np.float64], desired_goal: NDArray[np.float64]
    ) -> TiltEpisode:
        return self.new_episode(desired_goal)

    def _act(self, episode: TiltEpisode, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        """The action of one environment: the tilt of :meth:`tilt` through the env's mapping."""
        return np.clip(self._a0 + self.tilt(episode, observation) * self._slope, -1.0, 1.0)

    def episode_log(self, index: int = 0) -> list[LoggedCycle]:
        """The cycles of environment ``index``'s episode: (estimated energy, event, tilt)."""
        episode = self._batch.episode(index)
        return [] if episode is None else list(episode.log)

    # --- per-episode state -----------------------------------------------------------------
    def new_tracker(self) -> CycleTracker:
        """A contact-cycle tracker of this policy's prior, control period and velocity window
        (each episode's; the full expert's settle judges rest by one too)."""
        return CycleTracker(self.prior, self.dt, self.velocity_window)

    def new_episode(self, desired_goal: NDArray[np.float64]) -> TiltEpisode:
        """The state of a new episode whose goal is ``desired_goal`` (its target face)."""
        return TiltEpisode(
            tracker=self.new_tracker(),
            target=goal_face(self._orientations, desired_goal),
            epsilon=self._episode_epsilon(),
        )

    def _episode_epsilon(self) -> OnlineEpsilon | None:
        """The episode's online epsilon estimator; None for a policy with fixed epsilons."""
        return None

    def epsilon_estimate(self, episode: TiltEpisode, face: int) -> float:
        """The epsilon (eq. 2) ``episode`` uses now for landing face ``face``."""
        online: OnlineEpsilon | None = episode.epsilon
        return self.epsilons[face] if online is None else online.epsilon(face)

    def roll_direction(
        self,
        face: int,
        target: int,
        spot: tuple[float, float] | None = None,
        prefer: int | None = None,
    ) -> int:
        """+1 to roll from ``face`` to ``target`` toward the fingertips, -1 toward the wrist.

        The plan of :func:`palm_roll_env.roll_plan.roll_plan` from the prior's prism, the face
        the object is seen resting on and its observed spot (hand x, z of the centre of mass):
        forward when that fits the hand, else backward when that does. ``prefer`` (a restart
        during the episode, e.g. back from one face past the target) is tried first. When no
        direction is reachable, the one in which every face tips over within the friction
        bound: toward the middle of the support first when ``spot`` is given (an object that
        rolled off the palm's wrist edge is rolled back onto it, not pushed further off), else
        ``prefer`` (else forward) first.
        """
        if face == target:
            return 1 if prefer is None else prefer
        order = [RollDirection(prefer)] if prefer is not None else []
        plan: RollPlan | None
        for direction in order:
            plan = roll_plan(self.prism, face, target, spot, direction=direction)
            if plan.reachable:
                return plan.direction.sign
        try:
            plan = roll_plan(self.prism, face, target, spot)
        except ValueError:  # a spot the plan refuses (e.g. not finite): tip test only
            plan = None
        if plan is not None and plan.reachable:
            return plan.direction.sign
        signs = (1, -1) if prefer is None else (prefer, -prefer)
        if spot is not None and math.isfinite(spot[1]):
            # No plan fits from here (e.g. the object rolled off the palm's wrist edge): roll
            # toward the middle of the support first, never further off it.
            toward_middle = 1 if spot[1] < 0.5 * (SUPPORT_START + SUPPORT_END) else -1
            signs = (toward_middle, -toward_middle)
        for sign in signs:
            if self._tips_within_reach(face, target, sign):
                return sign
        return signs[0]

    def _tips_within_reach(self, face: int, target: int, direction: int) -> bool:
        reach = allowed_tilt_range(self.mu, TiltMargins())[1]
        n = self.n_faces
        f = face
        for _ in range(n):
            if f == target:
                return True
            if self.prism.is_stable(f) and tip_over_tilt(self.geometry(f, direction).phi1) > reach:
                return False
            f = (f + direction) % n
        return True

    def observed_spot(
        self, tracker: CycleTracker, observation: NDArray[np.float64]
    ) -> tuple[float, float]:
        """Hand (x, z) of the estimated centre of mass: where on the palm the object is."""
        state = tracker.state
        assert state is not None
        palm = observation[tracker.layout.blocks["palm_pos"]]
        local = state.palm_rot.T @ (state.com - palm)
        return float(local[0]), float(local[2])

    def geometry(self, face: int, direction: int) -> CycleGeometry:
        """The cycle triangle of landing face ``face`` rolling in ``direction`` (+1 or -1).

        Rolling toward the wrist mirrors the cycle: the object drops about the face's ``r1``
        and lifts about its ``r0``, so ``d0, phi0`` and ``d1, phi1`` swap; with the tilt's sign
        flipped eqs. 1-8 hold as written.
        """
        g = self._geometries[face]
        if direction > 0:
            return g
        return CycleGeometry(d0=g.d1, d1=g.d0, phi0=g.phi1, phi1=g.phi0)

    def tilt(self, episode: TiltEpisode, observation: NDArray[np.float64]) -> float:
        """The palm tilt (rad) for one observation vector, updating ``episode``."""
        tracker: CycleTracker = episode.tracker
        event = tracker.update(observation)
        state = tracker.state
        assert state is not None  # update() always sets it
        target = episode.target
        if episode.direction is None:
            # The first observation: the plan, from the face the object is seen resting on.
            spot = self.observed_spot(tracker, observation)
            episode.direction = self.roll_direction(state.resting_face, target, spot)
            if episode.direction < 0:
                event = tracker.restart(backward=True)
        # Done once the tracker is on the target face and the object rests on it; an object
        # that stopped short elsewhere (the tracker ran ahead of it) is tipped again.
        done = tracker.base_face == target and state.resting_face == target
        if event is None and episode.landing_tilt is None and episode.log:
            under_way = episode.log[-1][1]
            if not under_way.first and state.resting_face == under_way.landing_face:
                episode.landing_tilt = state.palm_tilt
        if event is None and not done:
            episode.stalled = episode.stalled + self.dt if seems_still(tracker) else 0.0
            if episode.stalled >= STALL_TIME and state.resting_face != target:
                episode.stalled = 0.0
                episode.restarts += 1
                direction = episode.direction
                if self.roll_back:
                    # From where it rests now; past the target, back the other way first.
                    past = episode.past_target or (
                        state.resting_face == (target + direction) % self.n_faces
                    )
                    direction = self.roll_direction(
                        state.resting_face,
                        target,
                        self.observed_spot(tracker, observation),
                        prefer=-direction if past else direction,
                    )
                    episode.direction = direction
                event = tracker.restart(backward=direction < 0)
        if event is None and not done and episode.log and tracker.noise_free:
            _, under_way, theta = episode.log[-1]
            sign = -1 if under_way.backward else 1
            face = under_way.landing_face
            if (
                face != target
                and theta != 0.0
                and (
                    self.flicks(face, sign, target)
                    if under_way.first
                    else self.anticipates(face, sign)
                )
            ):
                episode.theta = self._tipping_tilt(state, under_way, theta)
                if episode.theta != theta:
                    episode.landing_tilt = math.inf  # no sample: the lift left the tilt
        if event is not None:
            self._learn(episode, event, state.resting_face)
            direction = -1 if event.backward else 1
            if event.first and event.landing_face == target:
                episode.theta = 0.0  # already resting on the target
            elif (
                self.roll_back
                and not event.first
                and (
                    episode.past_target or event.landing_face == (target + direction) % self.n_faces
                )
            ):
                # Past the target: a flat palm brakes the most, on every face until the object
                # stops (rolling on round to the target again runs off the hand).
                episode.theta = 0.0
                episode.past_target = True
            else:
                episode.theta = direction * self._cycle_tilt(
                    event,
                    target,
                    direction * state.palm_tilt,
                    episode.restarts,
                    self.epsilon_estimate(episode, event.landing_face),
                    tracker.noise_free,
                )
            if event.first:
                episode.past_target = False
            episode.log.append(LoggedCycle(state.kinetic_energy, event, episode.theta))
            episode.landing_tilt = None
        return episode.theta

    def flicks(self, face: int, direction: int, target: int) -> bool:
        """Whether tipping off ``face`` counts on the palm's own turn (PalmExpert's choice)."""
        return False

    def anticipates(self, face: int, direction: int) -> bool:
        """Whether the palm starts down toward the next cycle's tilt while the object lifts off
        the landing face ``face`` (PalmExpert's choice)."""
        return False

    def _tipping_tilt(self, state: ObjectState, cycle: CycleEvent, theta: float) -> float:
        """Eq. 8 again, while the object tips over its pivot: the least tilt that still lifts it
        to the apex with the energy it turns with now (no higher than the cycle's ``theta``).

        Turned by ``psi`` about its pivot r1 (relative to resting on the face) and turning at
        ``w``, the object reaches the apex over a palm at tilt ``t`` if
        ``TIP_SHARE * 1/2 (Ic + m d1^2) w^2 >= m g d1 (1 - sin(phi1 + t + psi))``: the palm
        need not wait for the apex to start down, and lands the object on the next face with
        the palm flatter. Before it has turned ``TIP_START`` (it still turns with the palm)
        the rule counts on ``RIDE_SHARE`` of that energy: the palm turns back as soon as that
        flick would carry the object over. Noise-free vision only (``psi`` is an angle of the
        pose estimate).
        """
        sign = -1 if cycle.backward else 1
        g = self.geometry(cycle.landing_face, sign)
        rot_in_hand = state.palm_rot.T @ state.rot
        turned = math.atan2(rot_in_hand[2, 1], rot_in_hand[1, 1])
        psi = sign * math.remainder(turned - self._orientations[cycle.landing_face], 2 * math.pi)
        w = sign * float(state.angular_velocity @ state.palm_rot[:, 0])
        if w <= 0.0:
            return theta
        share = TIP_SHARE if psi >= TIP_START else RIDE_SHARE
        mg_d1 = self.prism.mass * GRAVITY * g.d1
        energy = share * 0.5 * (self._inertia_x + self.prism.mass * g.d1**2) * w * w
        lift = 1.0 - energy / mg_d1
        if lift <= -1.0:
            return 0.0
        needed = max(math.asin(min(lift, 1.0)) - g.phi1 - psi, 0.0)
        return sign * min(needed, sign * theta)

    def _learn(self, episode: TiltEpisode, event: CycleEvent, resting_face: int) -> None:
        """Feed the online epsilon the cycle that ``event`` ends (see controllers.epsilon_online).

        A cycle under way that landed (not a first cycle) is followed by ``event``: the next
        cycle in the same direction (its E0 is the E1 of the cycle that ended) or a restart
        from the face it landed on (it did not reach the next apex: an upper bound). Eqs. 1-3
        describe the cycle at its tilt: the sample is taken only when the palm, seen when the
        face landed, was within LANDING_TILT_TOLERANCE of it (after a steep first tip the
        palm is still coming down when the object lands).
        """
        online: OnlineEpsilon | None = episode.epsilon
        if online is None or not episode.log:
            return
        _, previous, theta = episode.log[-1]
        if previous.first or (previous.backward != event.backward and not event.first):
            return
        landed = episode.landing_tilt
        if landed is None or abs(landed - theta) > LANDING_TILT_TOLERANCE:
            return  # the palm had not reached the cycle's tilt when the face landed
        face = previous.landing_face
        direction = -1 if previous.backward else 1
        stopped = event.first
        if stopped and resting_face != face:
            return
        expected = (face + direction) % self.n_faces
        if not stopped and event.landing_face != expected:
            return
        sample = epsilon_sample(
            self.geometry(face, direction),
            direction * theta,
            previous.energy,
            None if stopped else event.energy,
            self.prism.mass,
            GRAVITY,
        )
        online.update(face, sample, upper_bound=stopped)

    def _cycle_tilt(
        self,
        event: CycleEvent,
        target: int,
        tilt_now: float,
        restarts: int = 0,
        epsilon: float | None = None,
        noise_free: bool = True,
    ) -> float:
        """The palm tilt (rad) for the cycle that starts with ``event``, as a forward roll.

        For a roll toward the wrist the answer is that of the mirrored cycle (see
        :meth:`geometry`); the caller flips its sign, as it flipped ``tilt_now``'s.
        ``restarts`` counts the times the episode's object stopped short and was tipped again;
        ``epsilon`` is the landing face's present epsilon (None: the policy's fixed one);
        ``noise_free`` whether the vision counts as noise-free (``CycleTracker.noise_free``).
        """
        raise NotImplementedError


class PalmExpert(TiltPolicy):
    """The paper's palm controller (Section IV): the energy-based tilt of each contact cycle.

    At the start of every contact cycle it solves eqs. 4-8 for the smallest tilt that carries
    the object over the next apex, or, on the cycle that lands on the target face, for a tilt
    that stops it there (E1 < 0); see :func:`controllers.palm_tilt.tilt_for_next_cycle`.
    It rolls toward the fingertips, or toward the wrist (negative tilts, the mirrored cycles)
    when only that direction tips every face over within the friction bound
    (:meth:`roll_direction`, planned from the face the object is seen resting on).
    An object that stops short of the target (it stood still for STALL_TIME) is tipped again
    from where it rests by the first-cycle rule, each restart RETRY_TIP_STEP further past the
    tip-over tilt (within the friction bound).

    The constructor only reads the prior: it works on any prism, at once.

    Args:
        env: The environment.
        epsilon: The impact coefficient of eq. 2: ``"online"`` (default: learned from the
            episode's own cycles, starting from the rigid-impact model with a soft-contact
            prior, :class:`controllers.epsilon_online.OnlineEpsilon`), ``"impact"`` (the
            rigid-impact model of each landing edge, 1/16 for a cube), ``"paper"`` (the
            paper's constant 0.5), a number in [0, 1], or one number per face (e.g. values
            calibrated offline by ``benchmarks.epsilon_loop``).
        margins: Margins of the tilt rule.
        velocity_window: Poses differenced for velocities.
        roll_back: Lay the palm flat once the object rolls on past the target, on every face
            until it stops (rolling on round to the target again runs it off the hand), and
            once it rests past the target, tip it back the other way onto the target. False
            keeps rolling in the planned direction, as the paper's palm controller does (its
            fingers catch an overshoot).
        stop_at: Which stopping tilt the last cycle takes among those with E1 < 0:
            ``"flat"`` (default) the one nearest a flat palm, the most braking;
            ``"nearest"`` the one nearest the palm's present tilt, so that the palm has little
            to move before the object lands.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        epsilon: str | float | Sequence[float] = EpsilonModel.ONLINE.value,
        margins: TiltMargins | None = None,
        velocity_window: int = 15,
        stop_at: str = "flat",
        roll_back: bool = True,
    ) -> None:
        super().__init__(env, velocity_window)
        self.roll_back = roll_back
        self.margins = margins or TiltMargins()
        if stop_at not in ("nearest", "flat"):
            raise ValueError(f"stop_at={stop_at!r} is not allowed; choose 'nearest' or 'flat'")
        self.stop_at = stop_at
        prism = self.prism
        x = prism.com_yz
        inertia = float(prism.inertia[0, 0])
        #: The rigid-impact epsilon of each landing face (the online estimator's prior).
        self.impact_epsilons = [
            impact_epsilon(prism.mass, inertia, f.r0, f.r1, x) for f in prism.faces
        ]
        self.online = False
        if isinstance(epsilon, str):
            if epsilon == EpsilonModel.ONLINE.value:
                self.online = True
                self.epsilons = list(OnlineEpsilon(self.impact_epsilons).per_face)
            elif epsilon == EpsilonModel.IMPACT.value:
                self.epsilons = list(self.impact_epsilons)
            elif epsilon == EpsilonModel.CALIBRATED.value:
                raise ValueError(
                    "epsilon='calibrated' is not a model PalmExpert computes; pass the "
                    "calibrated values as data (one number or one per face), e.g. "
                    "benchmarks.epsilon_loop.calibrate_epsilon_in_loop(prism).per_face"
                )
            else:
                self.epsilons = [resolve_epsilon(epsilon)] * self.n_faces
        else:
            try:
                values = np.atleast_1d(np.asarray(epsilon, dtype=float))
            except (TypeError, ValueError):
                values = np.array([np.nan])
            if values.size == 1:
                values = np.full(self.n_faces, float(values[0]))
            if values.shape != (self.n_faces,) or not np.all((values >= 0) & (values <= 1)):
                raise ValueError(
                    f"epsilon={epsilon!r} is not allowed; give a model name ('online', "
                    f"'impact', 'paper'), a number in [0, 1] or {self.n_faces} of them, one "
                    "per face"
                )
            self.epsilons = [float(v) for v in values]
        self.epsilon = epsilon

    def _episode_epsilon(self) -> OnlineEpsilon | None:
        return OnlineEpsilon(self.impact_epsilons) if self.online else None

    def flicks(self, face: int, direction: int, target: int) -> bool:
        """Whether tipping off ``face`` (rolling in ``direction``) calls for the flick.

        When the next face the object can rest on is the target, or tips over at a smaller
        tilt (by FLICK_GAP), a palm tipped to this face's tip-over cannot come down in time for
        the object to stop there: the first tip then counts on the palm's own turn (eq. 8
        with its energy) and starts down while the object tips (see :meth:`_tipping_tilt`).
        Elsewhere (a cube rolled on over several faces) the steeper tip's energy carries the
        object over the next apexes; and not where this face tips over only at the friction
        bound (the cube at mu = 1.0: the flick tipped the 0.5 kg cube in 16 of 20 rolls).
        """
        here = tip_over_tilt(self.geometry(face, direction).phi1)
        nxt = self.next_resting_face(face, direction)
        there = tip_over_tilt(self.geometry(nxt, direction).phi1)
        cap = allowed_tilt_range(self.mu, self.margins)[1]
        if here >= cap - FLICK_GAP:
            return False  # at the friction bound the kick slips more than it tips (mu = 1)
        return nxt == target or there < here - FLICK_GAP

    def next_resting_face(self, face: int, direction: int) -> int:
        """The first face after ``face`` in ``direction`` that the prism can rest on."""
        n = self.n_faces
        nxt = (face + direction) % n
        for _ in range(n - 1):
            if self.prism.is_stable(nxt):
                break
            nxt = (nxt + direction) % n
        return nxt

    def anticipates(self, face: int, direction: int) -> bool:
        """Whether the palm starts down while the object lifts off the landing face ``face``.

        Where the next resting face tips over at a smaller tilt (by FLICK_GAP), the palm,
        limited to ``tilt_rate``, cannot come down between the apex and that face's landing:
        while the object lifts about its pivot the tilt follows eq. 8 with the energy it turns
        with (see :meth:`_tipping_tilt`). Not where the tip-overs are equal (the cube: there
        it carried too little energy over the later apexes).
        """
        here = tip_over_tilt(self.geometry(face, direction).phi1)
        nxt = self.next_resting_face(face, direction)
        return tip_over_tilt(self.geometry(nxt, direction).phi1) < here - FLICK_GAP

    def _cycle_tilt(
        self,
        event: CycleEvent,
        target: int,
        tilt_now: float,
        restarts: int = 0,
        epsilon: float | None = None,
        noise_free: bool = True,
    ) -> float:
        face = event.landing_face
        last = not event.first and face == target
        margins = self.margins
        geometry = self.geometry(face, -1 if event.backward else 1)
        if event.first and noise_free and self.flicks(face, -1 if event.backward else 1, target):
            # Eq. 8 with the energy the palm's own turn gives the object: resting on the face
            # it turns with the palm at the rate limit, and when the palm stops the object
            # keeps turning about its pivot r1, with 1/2 (Ic + m d1^2) rate^2 if it kept it
            # all (counted at FLICK_SHARE). It tips over below pi/2 - phi1 (0.13-0.15 rad
            # below it for the cube) and lands with the palm flatter. Only from a palm far
            # enough below that tilt to reach the rate limit on the way (FLICK_RUN), and only
            # with noise-free vision: on a noisy estimate the flick's short margin tips the
            # object too early or not at all (at 5 mm it cost the comparison grid's cube and
            # star about a sixth of their successes).
            flick = 0.5 * (self._inertia_x + self.prism.mass * geometry.d1**2)
            flick *= FLICK_SHARE * self.tilt_rate**2
            decision = tilt_for_next_cycle(
                geometry,
                max(event.energy, flick),
                1.0,
                self.prism.mass,
                GRAVITY,
                self.mu,
                first_cycle=True,
                last_cycle=False,
                margins=replace(margins, energy_margin=0.0),
            )
            if decision.theta - tilt_now >= FLICK_RUN:
                return decision.theta
        if event.first and restarts:
            # The object stopped short: tipping it again as before may only bring it back
            # to the same stop (it crept over the apex and laying the palm flat rolled it
            # back), so each restart tips it RETRY_TIP_STEP further.
            tip = min(margins.tip_margin + restarts * RETRY_TIP_STEP, 0.25 * math.pi)
            margins = replace(margins, tip_margin=tip)
        if not event.first:
            # A rolling object may be braked by tilting uphill (a round prism rolls on over
            # a flat palm), as far as the landing face keeps it from tipping back over its
            # other end: phi0 - theta < pi/2, the dropping phase of eq. 1.
            brake = min(MAX_BRAKE, 0.5 * math.pi - geometry.phi0 - BRAKE_MARGIN)
            margins = replace(margins, theta_min=min(margins.theta_min, -max(brake, 0.0)))
        if last:
            # The object is to rest on this face: a flat palm, unless the face is nearly
            # unstable on one side (its centre of mass near one end), where the palm keeps
            # REST_MARGIN from the tilt that would tip it over that end.
            forward_tip, backward_tip = tip_over_tilt(geometry.phi1), tip_over_tilt(geometry.phi0)
            lo, hi = -backward_tip + REST_MARGIN, forward_tip - REST_MARGIN
            rest = 0.0 if self.stop_at == "flat" else min(max(tilt_now, 0.0), margins.theta_max)
            rest = min(max(rest, lo), hi) if lo <= hi else 0.5 * (lo + hi)
            margins = replace(margins, rest_tilt=rest, theta_min=min(margins.theta_min, rest))
        decision = tilt_for_next_cycle(
            geometry,
            max(event.energy, 0.0),
            self.epsilons[face] if epsilon is None else epsilon,
            self.prism.mass,
            GRAVITY,
            self.mu,
            first_cycle=event.first,
            last_cycle=last,
            margins=margins,
        )
        return decision.theta


class NaiveTilt(TiltPolicy):
    """Section IV's naive baseline: each cycle, a tilt just above 90 deg - phi1.

    The object tips over every apex and keeps accelerating; once it lands on the target face
    the palm is laid flat to stop it.

    Args:
        env: The environment.
        margin: Radians above the tip-over tilt ``pi/2 - phi1``.
    """

    def __init__(self, env: gym.Env[Any, Any], margin: float = 0.05) -> None:
        super().__init__(env)
        self.margin = margin

    def _cycle_tilt(
        self,
        event: CycleEvent,
        target: int,
        tilt_now: float,
        restarts: int = 0,
        epsilon: float | None = None,
        noise_free: bool = True,
    ) -> float:
        if not event.first and event.landing_face == target:
            return 0.0
        phi1 = self.geometry(event.landing_face, -1 if event.backward else 1).phi1
        return naive_tilt(phi1, self.margin, mu=self.mu)
