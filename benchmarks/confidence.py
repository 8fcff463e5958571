"""Confidence intervals of success rates measured on a finite number of episodes.

A benchmark cell of 20 seeds that succeeds 18 times measures a rate of 90 %, but its 95 %
interval runs from about 70 % to 97 %: the interval says how far the true rate may lie from
the measured one. The Wilson score interval (Wilson 1927) is used rather than the normal
approximation because it stays inside [0, 1] and keeps its coverage at rates near 0 or 1 and
at few episodes, which is where benchmark cells live.
"""

from __future__ import annotations

import math

__all__ = ["wilson_interval"]

#: The standard normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054


def wilson_interval(successes: int, episodes: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a success rate ``successes / episodes``.

    Args:
        successes: Successful episodes, 0 <= successes <= episodes.
        episodes: Episodes run, > 0.
        z: The standard normal quantile of the interval's level (:data:`Z_95`: 95 %), > 0.

    Raises:
        ValueError: The counts are not integers with 0 <= successes <= episodes and
            episodes > 0, or ``z`` is not a positive finite number.
    """
    for name, value in (("successes", successes), ("episodes", episodes)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name}={value!r} is not allowed; give an integer count")
    if episodes <= 0 or not 0 <= successes <= episodes:
        raise ValueError(
            f"successes={successes!r}, episodes={episodes!r} are not allowed; "
            "give episodes > 0 and 0 <= successes <= episodes"
        )
    if not (math.isfinite(z) and z > 0.0):
        raise ValueError(f"z={z!r} is not allowed; give a positive finite quantile")
    rate = successes / episodes
    z2 = z * z
    centre = (rate + z2 / (2 * episodes)) / (1 + z2 / episodes)
    half = (
        z / (1 + z2 / episodes) * math.sqrt(rate * (1 - rate) / episodes + z2 / (4 * episodes**2))
    )
    # At 0 or all successes the bound on that side is exactly 0 or 1 (rounding would miss it).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == episodes else min(1.0, centre + half)
    return low, high
