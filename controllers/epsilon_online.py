"""Epsilon of eq. 2 learned while the object rolls, from the cycles already seen in the episode.

Every landing's energy before and after is observable: E0 and E1, the kinetic energies at the
apexes that start and end a contact cycle, are eq. 5 on the finite differences of the vision
estimate (the cycle tracker measures them), and the energy exchanged with gravity in between is
eqs. 1 and 3 of the cycle's geometry and tilt. So one cycle gives one sample of eq. 2::

    E- = E0 + m g d0 (1 - sin(phi0 - theta))          (eq. 1)
    E+ = E1 + m g d1 (1 - sin(phi1 + theta))          (eq. 3)
    epsilon = E+ / E-                                  (eq. 2)

A cycle after which the object did not reach the next apex (it fell back onto the landing face)
has E1 < 0 in the model: it gives only an upper bound, the value with E1 = 0.

The prior and the update rule
-----------------------------
Epsilon differs from face to face through the geometry (the rigid-impact model
:func:`controllers.epsilon.impact_epsilon`, 1/16 for a cube), and from the rigid model through
the contact (MuJoCo's soft contact gives back part of the impact: 0.18-0.20 for the cube in
the expert's loop). Both are kept apart by writing each face's epsilon as the rigid model's
energy *loss* scaled by one factor ``c`` shared by all faces of the object::

    epsilon_f(c) = 1 - c (1 - impact_f)

``c = 1`` is the rigid model; the prior is :data:`PRIOR_LOSS` (0.86, from the catalogue cubes'
closed-loop calibration, ``benchmarks.epsilon_loop``). A sample ``s`` of face ``f`` gives the
factor ``c_s = (1 - s) / (1 - impact_f)`` (faces whose rigid model loses almost nothing,
``1 - impact_f < MIN_LOSS``, say nothing about ``c`` and are skipped). The estimate is the mean
of the prior, counted :data:`PRIOR_WEIGHT` times, and of the samples' factors::

    c = (PRIOR_WEIGHT * PRIOR_LOSS + sum c_s) / (PRIOR_WEIGHT + n)

clipped to ``[0, 1 / (1 - min impact_f)]`` so that every face's epsilon stays in [0, 1]. An
upper bound ``b`` counts as a sample only where the present estimate of its face is above
it (the object stopped short where the estimate said it would pass: the estimate was too high;
where it agrees, the bound says nothing). Pure Python: the controller updates it once a cycle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from controllers.palm_tilt import CycleLike, drop_energy_gain, lift_energy_cost

__all__ = [
    "MIN_LOSS",
    "PRIOR_LOSS",
    "PRIOR_WEIGHT",
    "OnlineEpsilon",
    "epsilon_sample",
]

#: The prior's factor on the rigid-impact loss (see the module docstring).
PRIOR_LOSS = 0.86
#: How many samples the prior counts for.
PRIOR_WEIGHT = 1.0
#: Faces whose rigid-impact loss ``1 - impact`` is below this are not used to learn the factor.
MIN_LOSS = 0.05


def epsilon_sample(
    geometry: CycleLike,
    theta: float,
    e0: float,
    e1: float | None,
    mass: float,
    g: float,
) -> float | None:
    """One cycle's epsilon, eq. 2 with eqs. 1 and 3: ``(E1 + lift cost) / (E0 + drop gain)``.

    ``e1`` is the kinetic energy at the next apex (J), None when the object did not reach it
    (the result is then the upper bound with ``E1 = 0``). ``theta`` is the palm tilt of the
    cycle (rad); outside the range where eqs. 1 and 3 describe a dropping and a lifting phase
    (``phi0 - theta < pi/2``, ``phi1 + theta <= pi/2``) there is no sample: None. Clipped to
    [0, 1].
    """
    if not (geometry.phi0 - theta < 0.5 * math.pi and geometry.phi1 + theta <= 0.5 * math.pi):
        return None
    if not -0.5 * math.pi < theta < 0.5 * math.pi:
        return None
    gain = drop_energy_gain(geometry.d0, geometry.phi0, theta, mass, g)
    cost = lift_energy_cost(geometry.d1, geometry.phi1, theta, mass, g)
    before = max(e0, 0.0) + gain
    if not before > 0.0 or not math.isfinite(before):
        return None
    after = (0.0 if e1 is None else max(e1, 0.0)) + cost
    return min(max(after / before, 0.0), 1.0)


@dataclass
class OnlineEpsilon:
    """The per-face epsilon of one episode, refined with each cycle (module docstring).

    Args:
        impact: The rigid-impact epsilon of each landing face (rolling order), each in [0, 1].
        prior_loss: The prior factor on the rigid loss, >= 0.
        prior_weight: How many samples the prior counts for, > 0.
    """

    impact: Sequence[float]
    prior_loss: float = PRIOR_LOSS
    prior_weight: float = PRIOR_WEIGHT
    factors: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        values = [float(v) for v in self.impact]
        if not values or not all(0.0 <= v <= 1.0 for v in values):
            raise ValueError(f"impact={list(self.impact)!r} must be one epsilon in [0, 1] per face")
        if not (math.isfinite(self.prior_loss) and self.prior_loss >= 0.0):
            raise ValueError(f"prior_loss={self.prior_loss!r} must be a finite number >= 0")
        if not (math.isfinite(self.prior_weight) and self.prior_weight > 0.0):
            raise ValueError(f"prior_weight={self.prior_weight!r} must be a finite number > 0")
        self.impact = tuple(values)
        most = max(1.0 - v for v in values)
        self._c_max = math.inf if most <= 0.0 else 1.0 / most

    @property
    def loss_factor(self) -> float:
        """The present factor ``c`` on the rigid-impact loss."""
        total = self.prior_weight * self.prior_loss + sum(self.factors)
        c = total / (self.prior_weight + len(self.factors))
        return min(max(c, 0.0), self._c_max)

    def epsilon(self, face: int) -> float:
        """The present epsilon of landing face ``face``: ``1 - c (1 - impact_face)``."""
        return min(max(1.0 - self.loss_factor * (1.0 - self.impact[face]), 0.0), 1.0)

    @property
    def per_face(self) -> tuple[float, ...]:
        """The present epsilon of every face."""
        return tuple(self.epsilon(f) for f in range(len(self.impact)))

    def update(self, face: int, sample: float | None, upper_bound: bool = False) -> None:
        """Take one cycle's sample (:func:`epsilon_sample`) of landing face ``face``.

        ``upper_bound``: the object did not reach the next apex; the sample counts only if it
        is below the present estimate of ``face``. None is ignored.
        """
        if sample is None or not math.isfinite(sample):
            return
        loss = 1.0 - self.impact[face]
        if loss < MIN_LOSS:
            return
        if upper_bound and sample >= self.epsilon(face):
            return
        self.factors.append((1.0 - min(max(sample, 0.0), 1.0)) / loss)
