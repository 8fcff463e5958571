"""Random external force pulses on the object, for robustness tests.

A :class:`Perturbation` describes the pulses: how often one starts (a chance per env step, or a
mean interval in seconds), how hard it pushes (``force``, N) and for how long (``duration``,
env steps). :class:`PerturbationProcess` plays it out in one environment: at each env step,
before the physics runs, :meth:`PerturbationProcess.apply` writes the current pulse into
``data.xfrc_applied`` of the object body (a world-frame force at the object's centre of mass;
no torque) and returns it. Every draw comes from the generator it is given -- the env's
``np_random`` -- so the pulses are reproducible from the reset seed.

Pulse onsets form a Bernoulli process per env step (probability ``p``; with ``mean_interval``
``T`` and env step ``dt``, ``p = 1 - exp(-dt / T)``, so onsets are Poisson in time with mean
gap ``T``). A pulse holds one direction, drawn uniformly on the unit sphere, and the magnitude
``force`` for ``duration`` env steps; no new pulse starts while one is on.

Magnitudes, for the catalogue's objects on the palm-up hand (weight ``m g``, friction 1.5):

=============  ===========================================================================
force (N)      effect
=============  ===========================================================================
0.5 - 1        a nudge: a tenth to a fifth of the 0.5-kg cube's weight (4.9 N)
2 (default)    a firm push: 50 ms of it (5 env steps) is an impulse of 0.1 N s; it cannot
               slide a resting 0.5-kg cube on a level palm (friction holds up to about
               1.5 m g = 7.4 N) but it disturbs a rolling one
10 - 20        slides or tips a resting cube; the 0.1-kg cube is thrown
50 and more    knocks the object off the hand (the episode ends as ``dropped``)
=============  ===========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from palm_roll_env.validation import finite_number

__all__ = [
    "DEFAULT_DURATION",
    "DEFAULT_FORCE",
    "DEFAULT_MEAN_INTERVAL",
    "Perturbation",
    "PerturbationProcess",
    "apply_perturbation",
]

#: Default pulse magnitude (N).
DEFAULT_FORCE = 2.0
#: Default mean time (s) between pulse onsets when neither rate is given.
DEFAULT_MEAN_INTERVAL = 0.5
#: Default pulse length (env steps; 50 ms at the default frame_skip of 10).
DEFAULT_DURATION = 5


@dataclass(frozen=True)
class Perturbation:
    """Random force pulses on the object (see the module docstring for magnitudes).

    Give at most one of ``probability`` and ``mean_interval``; with neither, pulses start on
    average every :data:`DEFAULT_MEAN_INTERVAL` s.

    Attributes:
        force: Magnitude of every pulse (N), finite and > 0.
        probability: Chance per env step that a pulse starts (when none is on), in (0, 1].
        mean_interval: Mean time (s) between pulse onsets, finite and > 0.
        duration: Env steps each pulse lasts, an integer >= 1.
    """

    force: float = DEFAULT_FORCE
    probability: float | None = None
    mean_interval: float | None = None
    duration: int = DEFAULT_DURATION

    def __post_init__(self) -> None:
        force = finite_number("perturbation force", self.force, allowed="a finite force > 0 (N)")
        if force <= 0.0:
            raise ValueError(
                f"perturbation force={self.force!r} is not allowed; give a finite force > 0 (N)"
            )
        object.__setattr__(self, "force", force)
        if self.probability is not None and self.mean_interval is not None:
            raise ValueError(
                f"perturbation probability={self.probability!r} and "
                f"mean_interval={self.mean_interval!r} were both given; give one of them"
            )
        if self.probability is not None:
            p = finite_number(
                "perturbation probability",
                self.probability,
                allowed="a chance per env step in (0, 1]",
            )
            if not 0.0 < p <= 1.0:
                raise ValueError(
                    f"perturbation probability={self.probability!r} is not allowed; "
                    "give a chance per env step in (0, 1]"
                )
            object.__setattr__(self, "probability", p)
        if self.mean_interval is not None:
            t = finite_number(
                "perturbation mean_interval", self.mean_interval, allowed="a finite time > 0 (s)"
            )
            if t <= 0.0:
                raise ValueError(
                    f"perturbation mean_interval={self.mean_interval!r} is not allowed; "
                    "give a finite time > 0 (s)"
                )
            object.__setattr__(self, "mean_interval", t)
        duration = self.duration
        if (
            isinstance(duration, bool)
            or not isinstance(duration, (int, np.integer))
            or duration < 1
        ):
            raise ValueError(
                f"perturbation duration={duration!r} is not allowed; give an integer >= 1 "
                "(env steps)"
            )
        object.__setattr__(self, "duration", int(duration))

    def onset_probability(self, dt: float) -> float:
        """The chance per env step of length ``dt`` (s) that a pulse starts."""
        if self.probability is not None:
            return self.probability
        interval = DEFAULT_MEAN_INTERVAL if self.mean_interval is None else self.mean_interval
        return -math.expm1(-float(dt) / interval)

    @classmethod
    def from_any(cls, value: Perturbation | Mapping[str, Any] | None) -> Perturbation | None:
        """Accept a Perturbation, a mapping of its fields, or None (no perturbation)."""
        if value is None or isinstance(value, Perturbation):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(
                f"perturbation={value!r} is not allowed; give None, a Perturbation or a dict "
                "of its fields (force, probability, mean_interval, duration)"
            )
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(value) - known)
        if unknown:
            raise ValueError(
                f"perturbation has unknown keys {unknown}; allowed: {', '.join(sorted(known))}"
            )
        return cls(**value)


class PerturbationProcess:
    """The pulses of one :class:`Perturbation` in one environment (env step ``dt`` s)."""

    def __init__(self, perturbation: Perturbation, dt: float) -> None:
        if not isinstance(perturbation, Perturbation):
            raise ValueError(f"perturbation={perturbation!r} is not a Perturbation")
        step = finite_number("perturbation dt", dt, allowed="a finite env step > 0 (s)")
        if step <= 0.0:
            raise ValueError(f"perturbation dt={dt!r} is not allowed; give an env step > 0 (s)")
        self.perturbation = perturbation
        self.onset = perturbation.onset_probability(step)
        self._force = np.zeros(3)
        self._left = 0

    def reset(self) -> None:
        """No pulse on (call at every env reset)."""
        self._force[:] = 0.0
        self._left = 0

    @property
    def active(self) -> bool:
        """Whether a pulse is on for the next env step."""
        return self._left > 0

    def sample(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """Advance one env step: the force (3,) to apply during it (zeros between pulses)."""
        if self._left == 0:
            self._force[:] = 0.0
            if rng.random() < self.onset:
                direction = rng.standard_normal(3)
                norm = math.sqrt(float(direction @ direction))
                while norm < 1e-12:  # pragma: no cover - probability zero
                    direction = rng.standard_normal(3)
                    norm = math.sqrt(float(direction @ direction))
                self._force[:] = direction * (self.perturbation.force / norm)
                self._left = self.perturbation.duration
        if self._left == 0:
            return np.zeros(3)
        self._left -= 1
        return self._force.copy()

    def apply(
        self, data: mujoco.MjData, body: int, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """:meth:`sample` one env step and write it to ``data.xfrc_applied[body]``; the force."""
        force = self.sample(rng)
        data.xfrc_applied[body, :3] = force
        data.xfrc_applied[body, 3:] = 0.0
        return force

    # --- pickling support for the env ----------------------------------------------------
    def get_state(self) -> tuple[list[float], int]:
        """The pulse in progress (force, steps left), for pickling."""
        return self._force.tolist(), self._left

    def set_state(self, state: tuple[list[float], int]) -> None:
        """Restore what :meth:`get_state` returned."""
        force, left = state
        self._force[:] = force
        self._left = int(left)


def apply_perturbation(
    process: PerturbationProcess,
    data: mujoco.MjData,
    body: int,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """One env step of ``process`` on ``body`` of ``data`` (:meth:`PerturbationProcess.apply`)."""
    return process.apply(data, body, rng)
