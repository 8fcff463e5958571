"""Checks of user-given numbers: each returns the value as the type it should have, or raises a
ValueError that names the argument, its value and what is allowed.

The environments, the prisms, the randomisation and the perturbations take their numbers
through these; ``controllers`` and ``benchmarks`` may use them too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["finite_number", "integer"]


def integer(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int, if it is an integer (not a bool) >= ``minimum``.

    Raises:
        ValueError: otherwise, naming ``name`` and the bound.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}={value!r} is not allowed; give an integer >= {minimum}")
    return int(value)


def finite_number(
    name: str,
    value: Any,
    minimum: float | None = None,
    *,
    strict: bool = False,
    allowed: str | None = None,
) -> float:
    """``value`` as a float, if it is a finite number (not a bool), ``>= minimum`` (``>`` with
    ``strict``; no bound for None).

    Args:
        name: The argument's name, as the error message spells it.
        value: What was given.
        minimum: The lower bound, or None.
        strict: Whether the bound itself is refused.
        allowed: What the message says is allowed (default: "a finite number" and the bound).

    Raises:
        ValueError: ``value`` is not a number, not finite, a bool or below the bound.
    """
    if allowed is None:
        bound = "" if minimum is None else (f" > {minimum}" if strict else f" >= {minimum}")
        allowed = f"a finite number{bound}"
    if isinstance(value, bool):
        raise ValueError(f"{name}={value!r} is not allowed; give {allowed}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; give {allowed}") from None
    ok = math.isfinite(number) and (
        minimum is None or (number > minimum if strict else number >= minimum)
    )
    if not ok:
        raise ValueError(f"{name}={value!r} is not allowed; give {allowed}")
    return number
