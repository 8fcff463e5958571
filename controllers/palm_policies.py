"""The palm-only policies of Section IV: the energy-based expert and the naive tilt baseline.

Both follow stable-baselines3's policy contract,
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``,
on single or batched (``VecEnv``) observations, so that
``stable_baselines3.common.evaluation.evaluate_policy`` scores them as it scores PPO. They keep
one :class:`~controllers.cycle_tracking.CycleTracker` per environment of the batch and forget it
where ``episode_start`` is True.

They are built from an environment (``PalmExpert(env)``) but read from it only the object's
prior (``env.unwrapped.prior``), the control period, and how a palm tilt maps to an action
(``env.unwrapped.tilt_action``); they act only through actions and see only observations.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from controllers.cycle_tracking import CycleEvent, CycleTracker
from controllers.epsilon import EpsilonModel, impact_epsilon, resolve_epsilon
from controllers.palm_tilt import (
    TiltMargins,
    allowed_tilt_range,
    naive_tilt,
    tilt_for_next_cycle,
    tip_over_tilt,
)
from palm_roll_env.constants import GRAVITY

__all__ = ["NaiveTilt", "PalmExpert", "TiltPolicy"]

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


class TiltPolicy:
    """Base of the palm policies: one palm tilt per contact cycle, through the env's actions.

    Args:
        env: The environment (wrapped or not) the policy will act in.
        velocity_window: Poses differenced for velocities (see CycleTracker).
    """

    def __init__(self, env: gym.Env[Any, Any], velocity_window: int = 15) -> None:
        base = env.unwrapped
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
        self._single_action = self._a0.shape == (1,)
        self._a0_item = float(self._a0[0]) if self._single_action else 0.0
        self._slope_item = float(self._slope[0]) if self._single_action else 0.0
        self._memory: list[dict[str, Any] | None] = []
        #: Stop an object that rolls past the target and roll it back (PalmExpert's choice).
        self.roll_back = False

    # --- the SB3 contract ------------------------------------------------------------------
    def predict(
        self,
        observation: Mapping[str, NDArray[np.float64]],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions for one observation or a batch (leading axis), as SB3 policies give them."""
        obs = observation["observation"]
        observation["desired_goal"]  # read, as below, though a running episode keeps its goal
        if (
            type(obs) is np.ndarray
            and obs.ndim == 1
            and obs.dtype == np.float64
            and len(self._memory) == 1
            and self._memory[0] is not None
            and (episode_start is None or not np.asarray(episode_start, bool).reshape(-1)[0])
        ):
            # One observation of an episode under way: the general path below, without its
            # array bookkeeping (same checks of episode_start, same arithmetic).
            return self._action(self.tilt(self._memory[0], obs)), None
        obs = np.asarray(obs, dtype=np.float64)
        goals = np.asarray(observation["desired_goal"], dtype=np.float64)
        single = obs.ndim == 1
        obs, goals = np.atleast_2d(obs), np.atleast_2d(goals)
        n = len(obs)
        if len(self._memory) != n:
            self._memory = [None] * n
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool)
        actions = np.empty((n, len(self._a0)), dtype=np.float32)
        for i in range(n):
            if starts.reshape(-1)[i] or self._memory[i] is None:
                self._memory[i] = self.new_episode(goals[i])
            theta = self.tilt(self._memory[i], obs[i])
            actions[i] = np.clip(self._a0 + theta * self._slope, -1.0, 1.0)
        return (actions[0] if single else actions), None

    def _action(self, theta: float) -> NDArray[np.float32]:
        """``np.clip(a0 + theta * slope, -1, 1)`` as float32, for one environment."""
        if self._single_action:
            # The same two roundings as NumPy's elementwise multiply and add; NaN stays NaN.
            x = self._a0_item + theta * self._slope_item
            x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
            return np.array([x], dtype=np.float32)
        return np.clip(self._a0 + theta * self._slope, -1.0, 1.0).astype(np.float32)

    def reset(self) -> None:
        """Forget every episode (the next predict starts afresh)."""
        self._memory = []

    def episode_log(self, index: int = 0) -> list[tuple[float, CycleEvent, float]]:
        """The cycles of environment ``index``'s episode: (estimated energy, event, tilt)."""
        if index >= len(self._memory) or self._memory[index] is None:
            return []
        return list(self._memory[index]["log"])

    # --- per-episode memory ----------------------------------------------------------------
    def new_episode(self, desired_goal: NDArray[np.float64]) -> dict[str, Any]:
        """The memory of a new episode whose goal is ``desired_goal`` (its target face)."""
        angle = math.atan2(desired_goal[1], desired_goal[0])
        gaps = np.abs(np.angle(np.exp(1j * (self._orientations - angle))))
        return {
            "tracker": CycleTracker(self.prior, self.dt, self.velocity_window),
            "target": int(np.argmin(gaps)),
            "theta": 0.0,
            "stalled": 0.0,
            "restarts": 0,
            "log": [],
        }

    def tilt(self, memory: dict[str, Any], observation: NDArray[np.float64]) -> float:
        """The palm tilt (rad) for one observation vector, updating the episode's ``memory``."""
        tracker: CycleTracker = memory["tracker"]
        event = tracker.update(observation)
        state = tracker.state
        assert state is not None  # update() always sets it
        target = memory["target"]
        # Done once the tracker is on the target face and the object rests on it; an object
        # that stopped short elsewhere (the tracker ran ahead of it) is tipped again.
        done = tracker.base_face == target and state.resting_face == target
        if event is None and not done:
            v0, v1, v2 = state.velocity.tolist()
            speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # np.linalg.norm
            still = speed < STALL_SPEED + STALL_NOISE * tracker.speed_noise
            memory["stalled"] = memory["stalled"] + self.dt if still else 0.0
            if memory["stalled"] >= STALL_TIME and state.resting_face != target:
                memory["stalled"] = 0.0
                memory["restarts"] += 1
                past = state.resting_face == (target + 1) % self.n_faces
                event = tracker.restart(backward=self.roll_back and past)
        if event is not None:
            if event.first and event.landing_face == target:
                memory["theta"] = 0.0  # already resting on the target
            elif self.roll_back and not event.first and self._stops_here(event, target):
                memory["theta"] = 0.0
            else:
                memory["theta"] = self._cycle_tilt(
                    event, target, state.palm_tilt, memory["restarts"]
                )
            memory["log"].append((state.kinetic_energy, event, memory["theta"]))
        return memory["theta"]

    def _stops_here(self, event: CycleEvent, target: int) -> bool:
        """Whether a cycle under way calls for a flat palm (the most braking) at once.

        Rolling on past the target (it lands on the face after it) or rolling back (it lands
        on the face before): the palm is laid flat to stop the object; once it rests one face
        past the target it is rolled back (see :attr:`roll_back`).
        """
        return event.backward or event.landing_face == (target + 1) % self.n_faces

    def _cycle_tilt(
        self, event: CycleEvent, target: int, tilt_now: float, restarts: int = 0
    ) -> float:
        """The palm tilt (rad) for the cycle that starts with ``event``.

        ``restarts`` counts the times the episode's object stopped short and was tipped again.
        """
        raise NotImplementedError


class PalmExpert(TiltPolicy):
    """The paper's palm controller (Section IV): the energy-based tilt of each contact cycle.

    At the start of every contact cycle it solves eqs. 4-8 for the smallest tilt that carries
    the object over the next apex, or, on the cycle that lands on the target face, for a tilt
    that stops it there (E1 < 0); see :func:`controllers.palm_tilt.tilt_for_next_cycle`.
    An object that stops short of the target (it stood still for STALL_TIME) is tipped again
    from where it rests by the first-cycle rule, each restart RETRY_TIP_STEP further past the
    tip-over tilt (within the friction bound).

    Args:
        env: The environment.
        epsilon: The impact coefficient of eq. 2: ``"calibrated"`` (default: measured in this
            expert's own closed loop, :func:`controllers.epsilon_loop.calibrate_epsilon_in_loop`,
            a few seconds the first time for an object, then cached), ``"impact"`` (the
            rigid-impact model of each landing edge, 1/16 for a cube), ``"paper"`` (the
            paper's constant 0.5) or a number in [0, 1].
        epsilon_value: For ``epsilon="calibrated"``, the value to use instead of calibrating:
            one number, or one per landing face.
        margins: Margins of the tilt rule.
        velocity_window: Poses differenced for velocities.
        roll_back: Lay the palm flat when the object rolls on past the target, and once it
            rests one face too far, tip it back toward the wrist (a negative tilt, just past
            its backward tip-over) onto the target. False rolls on forward, as the paper's
            palm controller does (its fingers catch an overshoot).
        stop_at: Which stopping tilt the last cycle takes among those with E1 < 0:
            ``"flat"`` (default) the one nearest a flat palm, the most braking;
            ``"nearest"`` the one nearest the palm's present tilt, so that the palm has little
            to move before the object lands.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        epsilon: str | float = "calibrated",
        epsilon_value: float | Sequence[float] | None = None,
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
        if isinstance(epsilon, (int, float)) and not isinstance(epsilon, bool):
            if not 0.0 <= float(epsilon) <= 1.0:
                raise ValueError(f"epsilon={epsilon!r} is not allowed; give a number in [0, 1]")
            self.epsilons = [float(epsilon)] * self.n_faces
        elif epsilon == EpsilonModel.CALIBRATED.value:
            if epsilon_value is None:
                from controllers.epsilon_loop import calibrate_epsilon_in_loop

                epsilon_value = calibrate_epsilon_in_loop(prism).per_face
            values = np.atleast_1d(np.asarray(epsilon_value, dtype=float))
            if values.size == 1:
                values = np.full(self.n_faces, float(values[0]))
            if values.shape != (self.n_faces,) or not np.all((values >= 0) & (values <= 1)):
                raise ValueError(
                    f"epsilon_value={epsilon_value!r} is not allowed; give one number in [0, 1] "
                    f"or {self.n_faces}, one per face"
                )
            self.epsilons = [float(v) for v in values]
        elif epsilon == EpsilonModel.IMPACT.value:
            x = prism.com_yz
            self.epsilons = [
                impact_epsilon(prism.mass, float(prism.inertia[0, 0]), f.r0, f.r1, x)
                for f in prism.faces
            ]
        else:
            self.epsilons = [resolve_epsilon(epsilon)] * self.n_faces
        self.epsilon = epsilon

    def _cycle_tilt(
        self, event: CycleEvent, target: int, tilt_now: float, restarts: int = 0
    ) -> float:
        face = event.landing_face
        last = not event.first and face == target
        margins = self.margins
        if event.first and restarts:
            # The object stopped short: tipping it again as before may only bring it back
            # to the same stop (it crept over the apex and laying the palm flat rolled it
            # back), so each restart tips it RETRY_TIP_STEP further.
            tip = min(margins.tip_margin + restarts * RETRY_TIP_STEP, 0.25 * math.pi)
            margins = replace(margins, tip_margin=tip)
        if event.backward:
            # Tipping back over r0 (the first cycle of a roll toward the wrist): the mirror of
            # eq. 8 at rest, just past the tip-over tilt pi/2 - phi0, within friction.
            phi0 = self.prism.cycle_geometry(face).phi0
            reach = allowed_tilt_range(self.mu, margins)[1]
            return -min(tip_over_tilt(phi0) + margins.tip_margin, reach)
        if last and self.stop_at == "nearest":
            rest = min(max(tilt_now, margins.theta_min), margins.theta_max)
            margins = replace(margins, rest_tilt=rest)
        decision = tilt_for_next_cycle(
            self.prism.cycle_geometry(face),
            max(event.energy, 0.0),
            self.epsilons[face],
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
        self, event: CycleEvent, target: int, tilt_now: float, restarts: int = 0
    ) -> float:
        if not event.first and event.landing_face == target:
            return 0.0
        phi1 = self.prism.cycle_geometry(event.landing_face).phi1
        return naive_tilt(phi1, self.margin, mu=self.mu)
