"""Checks of user-given numbers: each returns the value as the type it should have, or raises a
ValueError that names the argument, its value and what is allowed.

The environments, the prisms, the randomisation and the perturbations take their numbers
through these, and so do the controllers' equations and solvers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["finite_array", "finite_number", "integer"]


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


def finite_array(name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """``value`` as a float array of ``shape`` (None: any length >= 1 along that axis), if all
    its entries are finite.

    Raises:
        ValueError: ``value`` is not numeric, has another shape, or holds NaN or inf.
    """
    wanted = str(tuple("n" if n is None else n for n in shape)).replace("'", "")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}={value!r} is not numeric; give an array of shape {wanted}"
        ) from None
    fits = arr.ndim == len(shape) and all(
        (size >= 1 if n is None else size == n) for size, n in zip(arr.shape, shape, strict=True)
    )
    if not fits:
        raise ValueError(f"{name} has shape {arr.shape}; give an array of shape {wanted}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()!r} holds NaN or inf; give finite numbers")
    return arr
