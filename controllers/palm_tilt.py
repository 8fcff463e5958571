"""The palm tilt controller of Section IV: energy of a contact cycle and the tilt that rolls on.

Pure functions of numbers; nothing here knows MuJoCo or the environment.

Conventions
-----------
* Angles in radians. ``theta`` is the palm tilt, positive when the rolling direction goes
  downhill.
* A contact cycle has the landing edge ``e = (r0, r1)``: the cycle starts with the centre of
  mass ``x`` directly above the pivot ``r0`` (the apex), the object drops about ``r0`` until
  ``e`` lands (dropping phase), loses energy in the impact (colliding phase) and lifts about
  ``r1`` until ``x`` is directly above ``r1`` (lifting phase, the next apex).
  ``d0 = |x - r0|``, ``d1 = |x - r1|``; ``phi0`` and ``phi1`` are the triangle's angles at
  ``r0`` and ``r1``.
* ``E0`` is the kinetic energy at the apex that starts the cycle, ``E1`` the one at the next
  apex (negative ``E1``: the object does not reach it and falls back onto ``e``).

Model of one cycle (eqs. 1-3) and its validity range
----------------------------------------------------
Divided by ``m g`` the cycle's outcome is a harmonic function of the tilt (eqs. 4, 6, 7)::

    E1(theta) / (m g) = A sin(theta) + B cos(theta) - C = k sin(theta + varphi) - C.

The model describes a real dropping phase only while ``phi0 - theta < pi/2`` and a real lifting
phase only while ``phi1 + theta <= pi/2``: at the *tip-over tilt* ``pi/2 - phi1`` the centre of
mass lands exactly above ``r1`` and for larger tilts it lands beyond ``r1``, so the object
rolls on whatever its energy (this is the naive rule of Section IV). On the valid range
``(phi0 - pi/2, pi/2 - phi1]`` ``E1`` is strictly increasing in ``theta``: its derivative
``m g (d1 cos(phi1 + theta) + eps d0 cos(phi0 - theta))`` has two non-negative terms, the first
one positive except at the tip-over tilt, where the second is ``eps d0 sin(phi0 + phi1) >= 0``.
Hence "the smallest tilt that keeps rolling" is the first root of eq. 6a, the closed form
``arcsin(C/k) - varphi`` on its rising branch (see :func:`harmonic_inequality_intervals`).

The decision (:func:`tilt_for_next_cycle`)
------------------------------------------
* Intermediate cycle: the smallest tilt with ``E1 >= energy_margin * m g d1`` (the object
  passes the next apex with a little kinetic energy, as conservatively as possible, the paper's
  point). If that energy cannot be reached below the tip-over tilt, the object is rolled on by
  tipping it: ``pi/2 - phi1 + tip_margin``.
* First cycle (the object rests on ``e``; eq. 8): the same with eq. 8 for ``E1``. At rest
  (``E0 = 0``) eq. 8 demands exactly the tip-over tilt, so with a positive energy margin the
  answer is ``pi/2 - phi1 + tip_margin`` (45 degrees plus the margin for a cube).
* Last cycle (the object must stop on the landing face ``e``): the tilt with
  ``E1 <= -stop_margin * m g d1`` closest to ``rest_tilt`` (default 0, a flat palm, which takes
  the least energy out of gravity in the dropping phase and adds the most lifting cost, so it
  stops the object best and leaves it resting stably on ``e``).
* Allowed tilts: ``[theta_min, min(theta_max, atan(mu) - friction_margin)]`` (Section VII,
  ``tan(theta) <= mu``). A flat palm is always friction-safe, so the friction cap never goes
  below 0.
* Status: ``"feasible"`` -- the condition picks a tilt inside the range; ``"always"`` -- every
  tilt in the range satisfies the condition, the preferred end is taken (the range minimum for
  rolling on); ``"never"`` -- no tilt in the range satisfies it: rolling on takes the range
  maximum (the friction limit, the most energy the palm can give), stopping takes the range
  minimum (the least). The caller should treat ``"never"`` as a warning (fingers must help).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from palm_roll_env.validation import finite_number

__all__ = [
    "CycleKind",
    "CycleLike",
    "TiltDecision",
    "TiltMargins",
    "TiltStatus",
    "allowed_tilt_range",
    "drop_energy_gain",
    "energy_after_cycle",
    "energy_after_first_cycle",
    "first_cycle_coefficients",
    "friction_tilt_limit",
    "harmonic_form",
    "harmonic_inequality_intervals",
    "kinetic_energy",
    "lift_energy_cost",
    "naive_tilt",
    "tilt_coefficients",
    "tilt_for_next_cycle",
    "tip_over_tilt",
]

_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


class CycleLike(Protocol):
    """Anything carrying a contact cycle's triangle (e.g. ``palm_roll_env.prism.CycleGeometry``).

    ``d0 = |x - r0|``, ``d1 = |x - r1|`` in metres; ``phi0``, ``phi1`` the triangle's angles at
    ``r0`` and ``r1`` in radians.
    """

    @property
    def d0(self) -> float: ...

    @property
    def d1(self) -> float: ...

    @property
    def phi0(self) -> float: ...

    @property
    def phi1(self) -> float: ...


class TiltStatus(str, Enum):
    """How the tilt of a :class:`TiltDecision` was found (see the module docstring)."""

    FEASIBLE = "feasible"
    ALWAYS = "always"
    NEVER = "never"


class CycleKind(str, Enum):
    """Which rule of Section IV a decision used."""

    FIRST = "first"
    INTERMEDIATE = "intermediate"
    LAST = "last"


# --------------------------------------------------------------------------------------------
# validation helpers


def _finite(name: str, value: float) -> float:
    return finite_number(name, value)


def _positive(name: str, value: float) -> float:
    return finite_number(name, value, 0.0, strict=True)


def _non_negative(name: str, value: float) -> float:
    return finite_number(name, value, 0.0)


def _epsilon(value: float) -> float:
    out = _finite("epsilon", value)
    if not 0.0 <= out <= 1.0:
        raise ValueError(f"epsilon must lie in [0, 1] (eq. 2), got {value!r}")
    return out


def _tilt(name: str, value: float) -> float:
    out = _finite(name, value)
    if not -_HALF_PI < out < _HALF_PI:
        raise ValueError(f"{name} must lie in (-pi/2, pi/2) rad, got {value!r}")
    return out


def _angle(name: str, value: float) -> float:
    out = _finite(name, value)
    if not 0.0 < out < math.pi:
        raise ValueError(f"{name} must lie in (0, pi) rad (an angle of a triangle), got {value!r}")
    return out


def _geometry(geometry: CycleLike) -> tuple[float, float, float, float]:
    try:
        raw = (geometry.d0, geometry.d1, geometry.phi0, geometry.phi1)
    except AttributeError:
        raise ValueError(
            f"geometry must have attributes d0, d1, phi0, phi1, got {geometry!r}"
        ) from None
    d0 = _positive("geometry.d0", raw[0])
    d1 = _positive("geometry.d1", raw[1])
    phi0 = _angle("geometry.phi0", raw[2])
    phi1 = _angle("geometry.phi1", raw[3])
    if phi0 + phi1 >= math.pi:
        raise ValueError(
            f"geometry.phi0 + geometry.phi1 must be < pi (a triangle), got {phi0 + phi1!r}"
        )
    return d0, d1, phi0, phi1


# --------------------------------------------------------------------------------------------
# the equations


def kinetic_energy(mass: float, inertia_x: float, v: ArrayLike, omega: float) -> float:
    """Kinetic energy of the rolling polygon, eq. 5: ``E = 1/2 (m |v|^2 + I omega^2)``.

    Planar rolling: ``inertia_x`` is the moment of inertia about the axis through the centre
    of mass parallel to the prism's x axis (kg m^2), ``omega`` the rotation rate about that
    axis (rad/s), ``v`` the centre-of-mass velocity, a scalar speed or a vector (m/s).
    """
    m = _positive("mass", mass)
    inertia = _non_negative("inertia_x", inertia_x)
    w = _finite("omega", omega)
    vel = np.asarray(v, dtype=float)
    if vel.ndim > 1:
        raise ValueError(f"v must be a scalar or a 1-D vector, got shape {vel.shape}")
    if not np.all(np.isfinite(vel)):
        raise ValueError(f"v must be finite, got {v!r}")
    speed_sq = float(np.dot(vel.ravel(), vel.ravel()))
    return 0.5 * (m * speed_sq + inertia * w * w)


def drop_energy_gain(d0: float, phi0: float, theta: float, mass: float, g: float) -> float:
    """Energy gained in the dropping phase, eq. 1: ``E- - E0 = m g d0 (1 - sin(phi0 - theta))``.

    The centre of mass falls from ``d0`` above ``r0`` (the apex) to ``d0 sin(phi0 - theta)``
    when the edge ``e`` lands on the palm tilted by ``theta``.
    """
    d0 = _non_negative("d0", d0)
    phi0 = _angle("phi0", phi0)
    theta = _tilt("theta", theta)
    return _positive("mass", mass) * _positive("g", g) * d0 * (1.0 - math.sin(phi0 - theta))


def lift_energy_cost(d1: float, phi1: float, theta: float, mass: float, g: float) -> float:
    """Energy spent in the lifting phase, eq. 3: ``E+ - E1 = m g d1 (1 - sin(phi1 + theta))``.

    The centre of mass rises from ``d1 sin(phi1 + theta)`` above ``r1`` (edge ``e`` on the
    palm) to ``d1`` (the next apex). Valid while ``phi1 + theta <= pi/2``; beyond, the centre of
    mass lands past ``r1`` and no lifting happens (see :func:`tip_over_tilt`).
    """
    d1 = _positive("d1", d1)
    phi1 = _angle("phi1", phi1)
    theta = _tilt("theta", theta)
    return _positive("mass", mass) * _positive("g", g) * d1 * (1.0 - math.sin(phi1 + theta))


def energy_after_cycle(
    E0: float, geometry: CycleLike, theta: float, epsilon: float, mass: float, g: float
) -> float:
    """Kinetic energy at the next apex of an intermediate or last cycle, eqs. 1-3 composed.

    ``E- = E0 + m g d0 (1 - sin(phi0 - theta))`` (eq. 1), ``E+ = epsilon E-`` (eq. 2),
    ``E1 = E+ - m g d1 (1 - sin(phi1 + theta))`` (eq. 3). Negative ``E1``: the object does not
    reach the next apex. Joules.
    """
    d0, d1, phi0, phi1 = _geometry(geometry)
    e0 = _non_negative("E0", E0)
    eps = _epsilon(epsilon)
    e_minus = e0 + drop_energy_gain(d0, phi0, theta, mass, g)
    return eps * e_minus - lift_energy_cost(d1, phi1, theta, mass, g)


def energy_after_first_cycle(
    E0: float, geometry: CycleLike, theta: float, mass: float, g: float
) -> float:
    """Kinetic energy at the first apex, eq. 8: ``E1 = E0 - m g d1 (1 - sin(phi1 + theta))``.

    The object starts resting on ``e`` (both ``r0`` and ``r1`` touch the palm), so there is no
    dropping or colliding phase; eq. 8, ``d1 sin(phi1 + theta) >= d1 - E0/(m g)``, is
    ``E1 >= 0``. Only ``d1`` and ``phi1`` of ``geometry`` are used. Joules.
    """
    _, d1, _, phi1 = _geometry(geometry)
    return _non_negative("E0", E0) - lift_energy_cost(d1, phi1, theta, mass, g)


def tilt_coefficients(
    d0: float,
    d1: float,
    phi0: float,
    phi1: float,
    epsilon: float,
    E0: float,
    mass: float,
    g: float,
) -> tuple[float, float, float]:
    """Coefficients of the continue-rolling condition, eqs. 4 and 6b-6d.

    Eq. 4, ``d1 sin(phi1 + theta) - eps d0 sin(phi0 - theta) >= d1 - eps d0 - eps E0/(m g)``,
    is eq. 6a, ``A sin(theta) + B cos(theta) >= C``, with

    * ``A = d1 cos(phi1) + eps d0 cos(phi0)`` (6b),
    * ``B = d1 sin(phi1) - eps d0 sin(phi0)`` (6c),
    * ``C = d1 - eps d0 - eps E0 / (m g)`` (6d),

    and ``E1 = m g (A sin(theta) + B cos(theta) - C)`` exactly (eqs. 1-3). ``d0 = 0`` with
    ``epsilon = 1`` is the first cycle (eq. 8, :func:`first_cycle_coefficients`).
    """
    d0 = _non_negative("d0", d0)
    d1 = _positive("d1", d1)
    phi0 = _angle("phi0", phi0)
    phi1 = _angle("phi1", phi1)
    eps = _epsilon(epsilon)
    e0 = _non_negative("E0", E0)
    mg = _positive("mass", mass) * _positive("g", g)
    a = d1 * math.cos(phi1) + eps * d0 * math.cos(phi0)
    b = d1 * math.sin(phi1) - eps * d0 * math.sin(phi0)
    c = d1 - eps * d0 - eps * e0 / mg
    return a, b, c


def first_cycle_coefficients(
    d1: float, phi1: float, E0: float, mass: float, g: float
) -> tuple[float, float, float]:
    """Eq. 8 as eq. 6a: ``A = d1 cos(phi1)``, ``B = d1 sin(phi1)``, ``C = d1 - E0/(m g)``.

    Eq. 8 is eq. 4 without the dropping and colliding phases, i.e. with ``d0 = 0`` and
    ``epsilon = 1``, which is how it is computed here (no second copy of the formula).
    """
    return tilt_coefficients(0.0, d1, _HALF_PI, phi1, 1.0, E0, mass, g)


def harmonic_form(A: float, B: float) -> tuple[float, float]:
    """Amplitude and phase of eq. 7: ``A sin(theta) + B cos(theta) = k sin(theta + varphi)``.

    ``k = sqrt(A^2 + B^2)`` and ``varphi`` is the unique angle with ``-pi < varphi <= pi``,
    ``sin(varphi) = B/k`` and ``cos(varphi) = A/k``. ``A = B = 0`` has no phase: ValueError.
    """
    a = _finite("A", A)
    b = _finite("B", B)
    k = math.hypot(a, b)
    if k == 0.0:
        raise ValueError("A and B are both 0: eq. 7 has no phase; need A**2 + B**2 > 0")
    varphi = math.atan2(b, a)
    if varphi <= -math.pi:  # atan2(-0.0, negative) is -pi; eq. 7 wants the half-open (-pi, pi]
        varphi += _TWO_PI
    return k, varphi


def _merge(intervals: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return tuple(merged)


def harmonic_inequality_intervals(
    A: float, B: float, C: float, lo: float, hi: float
) -> tuple[tuple[float, float], ...]:
    """Solve eq. 6a on a range: ``{theta in [lo, hi] : A sin(theta) + B cos(theta) >= C}``.

    By eq. 7 the set is ``{theta : sin(theta + varphi) >= C/k}``: for ``-1 < C/k <= 1`` it is
    the arcs ``[arcsin(C/k) - varphi, pi - arcsin(C/k) - varphi] + 2 pi n`` (the first end is
    the root on the rising branch, the closed form of the smallest tilt), everything for
    ``C/k <= -1`` and nothing for ``C/k > 1``. Returned as sorted, disjoint closed intervals
    (possibly single points) clipped to ``[lo, hi]``; empty if none.
    """
    a, b, c = _finite("A", A), _finite("B", B), _finite("C", C)
    lo, hi = _finite("lo", lo), _finite("hi", hi)
    if lo > hi:
        raise ValueError(f"lo must be <= hi, got lo={lo!r}, hi={hi!r}")
    if a == 0.0 and b == 0.0:
        return ((lo, hi),) if c <= 0.0 else ()
    k, varphi = harmonic_form(a, b)
    ratio = c / k
    if ratio <= -1.0:
        return ((lo, hi),)
    if ratio > 1.0:
        return ()
    rise = math.asin(ratio) - varphi
    fall = math.pi - math.asin(ratio) - varphi
    pieces: list[tuple[float, float]] = []
    n_first = math.floor((lo - fall) / _TWO_PI)
    n_last = math.ceil((hi - rise) / _TWO_PI)
    for n in range(n_first, n_last + 1):
        start = max(lo, rise + n * _TWO_PI)
        end = min(hi, fall + n * _TWO_PI)
        if start <= end:
            pieces.append((start, end))
    return _merge(pieces)


def friction_tilt_limit(mu: float) -> float:
    """Largest tilt friction allows (Section VII): ``tan(theta) <= mu``, i.e. ``atan(mu)``."""
    return math.atan(_positive("mu", mu))


def tip_over_tilt(phi1: float) -> float:
    """Tilt ``pi/2 - phi1`` at which the centre of mass lands directly above ``r1``.

    From here on the object rolls over ``r1`` whatever its energy (Section IV's naive rule
    ``theta > 90 deg - phi1``); eq. 3 holds only below it.
    """
    return _HALF_PI - _angle("phi1", phi1)


def naive_tilt(
    phi1: float, margin: float = 0.05, *, mu: float | None = None, friction_margin: float = 0.0
) -> float:
    """Section IV's naive baseline: ``theta = (pi/2 - phi1) + margin``, just above 90 deg - phi1.

    The centre of mass is not supported by the landing edge, so the object rolls on -- but the
    rule ignores the dynamics: every cycle adds energy, the rolling keeps accelerating and is
    hard to stop. With ``mu`` given the tilt is clipped to ``atan(mu) - friction_margin``
    (never below a flat palm).
    """
    theta = tip_over_tilt(phi1) + _non_negative("margin", margin)
    if mu is not None:
        cap = max(0.0, friction_tilt_limit(mu) - _non_negative("friction_margin", friction_margin))
        theta = min(theta, cap)
    return theta


# --------------------------------------------------------------------------------------------
# the decision


@dataclass(frozen=True)
class TiltMargins:
    """Margins and bounds of :func:`tilt_for_next_cycle`.

    Attributes:
        energy_margin: rolling on requires ``E1 >= energy_margin * m g d1`` -- the kinetic
            energy left at the next apex as a fraction of ``m g d1`` (dimensionless, so the
            same value serves 0.1 kg and 1 kg objects of any size; 0.05 is the energy of
            lifting the centre of mass by 5 % of ``d1``). In [0, 1].
        stop_margin: the last cycle requires ``E1 <= -stop_margin * m g d1`` (the object falls
            short of the next apex by at least this much). In [0, 1].
        tip_margin: radians past the tip-over tilt ``pi/2 - phi1`` used when the energy margin
            cannot be reached below it (e.g. the first cycle at rest). In [0, pi/4].
        friction_margin: radians kept below the friction limit ``atan(mu)``. In [0, pi/4].
            Default 0: the bound itself, as Section VII states it (``tan(theta) <= mu``). With
            mu = 1.0 the bound is the cube's tip-over tilt (45 deg), and the cube tips from
            rest only with the kick of the palm stopping there; 0.05 rad below it the palm
            grid's two-face cube rolls at mu = 1.0 succeeded in 45-50 % of the episodes
            against 90-100 % at the bound.
        theta_min: smallest tilt (rad), in (-pi/2, pi/2). Negative: the palm may brake a
            rolling object by tilting its rolling direction uphill (friction bounds it too).
        theta_max: largest tilt the hand reaches (rad), in [theta_min, pi/2); default 60 deg.
        rest_tilt: preferred tilt of the last cycle (rad), in (-pi/2, pi/2); default 0, a
            flat palm, which stops the object best.
    """

    energy_margin: float = 0.05
    stop_margin: float = 0.05
    tip_margin: float = 0.05
    friction_margin: float = 0.0
    theta_min: float = 0.0
    theta_max: float = field(default=math.radians(60.0))
    rest_tilt: float = 0.0

    def __post_init__(self) -> None:
        for name in ("energy_margin", "stop_margin"):
            value = _finite(name, getattr(self, name))
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1] (a fraction of m g d1), got {value!r}")
        for name in ("tip_margin", "friction_margin"):
            value = _finite(name, getattr(self, name))
            if not 0.0 <= value <= 0.25 * math.pi:
                raise ValueError(f"{name} must lie in [0, pi/4] rad, got {value!r}")
        value = _finite("theta_max", self.theta_max)
        if not 0.0 <= value < _HALF_PI:
            raise ValueError(f"theta_max must lie in [0, pi/2) rad, got {value!r}")
        for name in ("theta_min", "rest_tilt"):
            value = _finite(name, getattr(self, name))
            if not -_HALF_PI < value < _HALF_PI:
                raise ValueError(f"{name} must lie in (-pi/2, pi/2) rad, got {value!r}")
        if self.theta_max < self.theta_min:
            raise ValueError(
                f"theta_max must be >= theta_min, got theta_max={self.theta_max!r}, "
                f"theta_min={self.theta_min!r}"
            )


@dataclass(frozen=True)
class TiltDecision:
    """The tilt chosen for one contact cycle.

    Attributes:
        theta: the commanded tilt (rad).
        status: feasible / always / never (module docstring).
        kind: which rule was used (first, intermediate, last cycle).
        predicted_energy: ``E1`` of the model (eqs. 1-3, or eq. 8) at ``theta`` (J). Past the
            tip-over tilt the model no longer describes a lifting phase; see ``tips_over``.
        target_energy: the threshold on ``E1`` (J): ``+energy_margin m g d1`` to roll on,
            ``-stop_margin m g d1`` to stop.
        feasible: the tilts in ``tilt_range`` meeting the condition, as sorted disjoint closed
            intervals; empty when ``status`` is never.
        tilt_range: the allowed ``(lo, hi)`` after friction and reach.
        tips_over: ``phi1 + theta >= pi/2``: the centre of mass lands at or past ``r1``.
    """

    theta: float
    status: TiltStatus
    kind: CycleKind
    predicted_energy: float
    target_energy: float
    feasible: tuple[tuple[float, float], ...]
    tilt_range: tuple[float, float]
    tips_over: bool

    @property
    def ok(self) -> bool:
        """True unless the condition could not be met in the allowed range."""
        return self.status is not TiltStatus.NEVER


def allowed_tilt_range(mu: float, margins: TiltMargins) -> tuple[float, float]:
    """``[max(theta_min, -cap), min(theta_max, cap)]``, ``cap = max(0, atan(mu) - margin)``.

    ``margin`` is ``margins.friction_margin``.

    Friction bounds an uphill (negative) tilt as it bounds a downhill one. ValueError if
    friction forbids even ``theta_min``.
    """
    cap = max(0.0, friction_tilt_limit(mu) - margins.friction_margin)
    hi = min(margins.theta_max, cap)
    if hi < margins.theta_min:
        raise ValueError(
            f"mu={mu!r} allows tilts up to {cap!r} rad after friction_margin="
            f"{margins.friction_margin!r}, below theta_min={margins.theta_min!r}; lower "
            "theta_min or friction_margin"
        )
    return max(margins.theta_min, -cap), hi


def tilt_for_next_cycle(
    geometry: CycleLike,
    E0: float,
    epsilon: float,
    mass: float,
    g: float,
    mu: float,
    *,
    first_cycle: bool,
    last_cycle: bool,
    margins: TiltMargins | None = None,
) -> TiltDecision:
    """Tilt of the palm for the contact cycle that starts now (Section IV, eqs. 4-8).

    ``E0`` is the kinetic energy at the start of the cycle (eq. 5, J), ``epsilon`` the impact
    coefficient (eq. 2), ``mu`` the object-palm friction coefficient (Section VII). The rules,
    margins and statuses are those of the module docstring; ``epsilon`` is ignored on the first
    cycle. A cycle cannot be first and last at once (a one-face roll is a first cycle followed
    by a last cycle).
    """
    if first_cycle and last_cycle:
        raise ValueError(
            "first_cycle and last_cycle are both True; a cycle is first (lift off the resting "
            "face, eq. 8) or last (stop on the landing face), not both"
        )
    margins = TiltMargins() if margins is None else margins
    d0, d1, phi0, phi1 = _geometry(geometry)
    e0 = _non_negative("E0", E0)
    eps = _epsilon(epsilon)
    mg = _positive("mass", mass) * _positive("g", g)
    lo, hi = allowed_tilt_range(mu, margins)
    tip = tip_over_tilt(phi1)

    if first_cycle:
        kind = CycleKind.FIRST
        a, b, c = first_cycle_coefficients(d1, phi1, e0, mass, g)
    else:
        kind = CycleKind.LAST if last_cycle else CycleKind.INTERMEDIATE
        a, b, c = tilt_coefficients(d0, d1, phi0, phi1, eps, e0, mass, g)

    def predicted(theta: float) -> float:
        if first_cycle:
            return energy_after_first_cycle(e0, geometry, theta, mass, g)
        return energy_after_cycle(e0, geometry, theta, eps, mass, g)

    valid_hi = min(hi, tip)  # eq. 3 describes a lifting phase only up to the tip-over tilt
    if last_cycle:
        target = -margins.stop_margin * mg * d1
        # E1 <= target  <=>  -A sin - B cos >= -(C + target/mg): the paper's negated condition
        stop = (
            harmonic_inequality_intervals(-a, -b, -(c + target / mg), lo, valid_hi)
            if lo <= valid_hi
            else ()
        )
        if not stop:
            theta, status = lo, TiltStatus.NEVER
        else:
            theta = min(
                (float(np.clip(margins.rest_tilt, s, e)) for s, e in stop),
                key=lambda t: abs(t - margins.rest_tilt),
            )
            status = TiltStatus.ALWAYS if stop == ((lo, hi),) else TiltStatus.FEASIBLE
        feasible = stop
    else:
        target = margins.energy_margin * mg * d1
        energy = (
            harmonic_inequality_intervals(a, b, c + target / mg, lo, valid_hi)
            if lo <= valid_hi
            else ()
        )
        # At and past the tip-over tilt the object rolls on with at least E1(tip) (= E+, or E0
        # on the first cycle); when that is below the target, tip it by tip_margin.
        e_tip = mg * (a * math.sin(tip) + b * math.cos(tip) - c)
        tip_start = max(lo, tip if e_tip >= target else tip + margins.tip_margin)
        tipping = ((tip_start, hi),) if tip_start <= hi else ()
        feasible = _merge(energy + tipping)
        if not feasible:
            theta, status = hi, TiltStatus.NEVER
        else:
            theta = feasible[0][0]
            status = TiltStatus.ALWAYS if feasible == ((lo, hi),) else TiltStatus.FEASIBLE
    return TiltDecision(
        theta=theta,
        status=status,
        kind=kind,
        predicted_energy=predicted(theta),
        target_energy=target,
        feasible=feasible,
        tilt_range=(lo, hi),
        tips_over=theta >= tip,
    )
