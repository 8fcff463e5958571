"""Per-reset domain randomisation: the ranges, and one draw of them.

:class:`Randomization` holds the ranges an environment samples at every reset. Every field is
optional; None keeps the environment's fixed value. :func:`sample_variation` draws one
:class:`Variation` from a generator, so that the draw is reproducible from the reset seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = ["Randomization", "Variation", "sample_variation"]

Range = tuple[float, float]


def _check_range(name: str, value: Range | None, low: float, high: float | None = None) -> None:
    if value is None:
        return
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"randomize[{name!r}]={value!r} is not a (low, high) pair") from None
    limit = f"[{low}, {high}]" if high is not None else f">= {low}"
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi and lo >= low) or (
        high is not None and hi > high
    ):
        raise ValueError(
            f"randomize[{name!r}]={value!r} is not allowed; give low <= high with values {limit}"
        )


@dataclass(frozen=True)
class Randomization:
    """Ranges sampled uniformly at each reset.

    Attributes:
        mass: (low, high) object mass (kg), > 0.
        friction: (low, high) object friction coefficient, > 0.
        com_offset: Largest |offset| (m) of the centre of mass from the prism's own, drawn
            uniformly per axis in the y-z plane (rolling plane).
        vision_noise_std: (low, high) standard deviation (m) of the vision noise, >= 0.
        drop_position: Largest |shift| (m) of the drop spot along the palm (hand x and z).
        drop_angle: Largest |turn| (rad) of the object about the palm normal at the start.
    """

    mass: Range | None = None
    friction: Range | None = None
    com_offset: float | None = None
    vision_noise_std: Range | None = None
    drop_position: float | None = None
    drop_angle: float | None = None

    def __post_init__(self) -> None:
        _check_range("mass", self.mass, 1e-6)
        _check_range("friction", self.friction, 1e-6)
        _check_range("vision_noise_std", self.vision_noise_std, 0.0, 0.05)
        for name, high in (("com_offset", 0.02), ("drop_position", 0.03), ("drop_angle", 0.5)):
            value = getattr(self, name)
            if value is None:
                continue
            try:
                bound = float(value)
            except (TypeError, ValueError):
                bound = math.nan
            if not (math.isfinite(bound) and 0.0 <= bound <= high):
                raise ValueError(
                    f"randomize[{name!r}]={value!r} is not allowed; give a bound in [0, {high}]"
                )

    @classmethod
    def from_any(cls, value: Randomization | Mapping[str, Any] | None) -> Randomization:
        """Accept a Randomization, a mapping of its fields, or None (nothing randomised)."""
        if value is None:
            return cls()
        if isinstance(value, Randomization):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(
                f"randomize={value!r} is not allowed; give None, a Randomization or a dict"
            )
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(value) - known)
        if unknown:
            raise ValueError(
                f"randomize has unknown keys {unknown}; allowed: {', '.join(sorted(known))}"
            )
        kwargs: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in value.items()
        }
        return cls(**kwargs)


@dataclass(frozen=True)
class Variation:
    """One draw of :class:`Randomization`; None fields keep the environment's value."""

    mass: float | None = None
    friction: float | None = None
    com_offset: tuple[float, float, float] | None = None
    vision_noise_std: float | None = None
    drop_shift: tuple[float, float] = (0.0, 0.0)
    drop_angle: float = 0.0


def sample_variation(ranges: Randomization, rng: np.random.Generator) -> Variation:
    """Draw one :class:`Variation` from ``ranges``; fields without a range are not drawn."""

    def uniform(r: Range | None) -> float | None:
        return None if r is None else float(rng.uniform(r[0], r[1]))

    com = None
    if ranges.com_offset is not None:
        dy, dz = rng.uniform(-ranges.com_offset, ranges.com_offset, size=2)
        com = (0.0, float(dy), float(dz))
    shift = (0.0, 0.0)
    if ranges.drop_position is not None:
        dx, dz = rng.uniform(-ranges.drop_position, ranges.drop_position, size=2)
        shift = (float(dx), float(dz))
    angle = 0.0 if ranges.drop_angle is None else float(rng.uniform(-1, 1) * ranges.drop_angle)
    return Variation(
        mass=uniform(ranges.mass),
        friction=uniform(ranges.friction),
        com_offset=com,
        vision_noise_std=uniform(ranges.vision_noise_std),
        drop_shift=shift,
        drop_angle=angle,
    )
