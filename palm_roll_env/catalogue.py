"""Named prisms covering the paper's cases: a cube, a trapezoid, a (non-convex) star, an offset COM.

Every cross-section is placed with its polygon centroid at the object-frame origin and with
face 0 (:attr:`~palm_roll_env.prism.PrismSpec.faces`) -- the face whose outward normal is -y --
as its bottom at the identity orientation. Dimensions in mm in the comments, SI in code.
Masses lie in 0.1-1.0 kg; friction is the paper's 1.5 unless stated.

=====================  ====================================================  ========  ======
name                   cross-section (y, z)                                  length    mass
=====================  ====================================================  ========  ======
``cube``               40 x 40 square                                        40 mm     0.5 kg
``cube_light``         as ``cube``                                           40 mm     0.1 kg
``cube_heavy``         as ``cube``                                           40 mm     1.0 kg
``cube_offset_com``    as ``cube``, COM moved by (0, +5, +5) mm              40 mm     0.5 kg
``trapezoid``          isosceles: bases 50 (bottom) and 30 mm, height 35 mm  40 mm     0.4 kg
``star``               five points, outer radius 30 mm, inner 14 mm          40 mm     0.3 kg
=====================  ====================================================  ========  ======

* ``cube_offset_com`` keeps the COM 15 mm or more inside every face's ends (|offset| = 5 mm
  against a 20 mm half-edge), so it rests stably on, and rolls across, all four faces; the
  cycles are asymmetric (phi0 != phi1) and the COM rests 25, 15, 15, 25 mm above faces 0-3.
* ``trapezoid``: its COM projects inside all four faces (bases and legs), so all four are stable.
* ``star``: its hull is the regular pentagon of the five points (edge 35.3 mm); the COM is at its
  centre, so it is stable on every hull face. Inner radius 14 mm < 30 cos 36 deg = 24.3 mm makes
  the cross-section non-convex (:meth:`~palm_roll_env.prism.PrismSpec.convex_pieces` gives
  several pieces).
"""

from __future__ import annotations

import math
import types
from collections.abc import Mapping

import numpy as np

from palm_roll_env.prism import PrismSpec

__all__ = ["CATALOGUE", "get_prism", "prism_names"]

_MM = 1e-3


def _centred(points: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """The polygon translated so its area centroid is at the origin (closed-form centroid)."""
    pts = np.asarray(points, dtype=float)
    q = np.roll(pts, -1, axis=0)
    c = pts[:, 0] * q[:, 1] - q[:, 0] * pts[:, 1]
    area = 0.5 * float(np.sum(c))
    centroid = np.array([np.sum((pts[:, 0] + q[:, 0]) * c), np.sum((pts[:, 1] + q[:, 1]) * c)])
    centroid /= 6.0 * area
    return tuple((float(y), float(z)) for y, z in pts - centroid)


def _square(edge: float) -> tuple[tuple[float, float], ...]:
    a = edge / 2.0
    return ((-a, -a), (a, -a), (a, a), (-a, a))


def _trapezoid(bottom: float, top: float, height: float) -> tuple[tuple[float, float], ...]:
    """Isosceles trapezoid: the ``bottom`` base on the -y side, the ``top`` base at +y."""
    return _centred(
        [
            (0.0, bottom / 2.0),
            (0.0, -bottom / 2.0),
            (height, -top / 2.0),
            (height, top / 2.0),
        ]
    )


def _star(points: int, outer: float, inner: float) -> tuple[tuple[float, float], ...]:
    """Star polygon, CCW in (y, z), one outer point on +y (so a hull edge faces -y when odd)."""
    out = []
    for k in range(2 * points):
        radius = outer if k % 2 == 0 else inner
        angle = k * math.pi / points
        out.append((radius * math.cos(angle), radius * math.sin(angle)))
    return tuple(out)


_CUBE = _square(40 * _MM)

CATALOGUE: Mapping[str, PrismSpec] = types.MappingProxyType(
    {
        "cube": PrismSpec(_CUBE, length=40 * _MM, mass=0.5, name="cube"),
        "cube_light": PrismSpec(_CUBE, length=40 * _MM, mass=0.1, name="cube_light"),
        "cube_heavy": PrismSpec(_CUBE, length=40 * _MM, mass=1.0, name="cube_heavy"),
        "cube_offset_com": PrismSpec(
            _CUBE,
            length=40 * _MM,
            mass=0.5,
            com_offset=(0.0, 5 * _MM, 5 * _MM),
            name="cube_offset_com",
        ),
        "trapezoid": PrismSpec(
            _trapezoid(50 * _MM, 30 * _MM, 35 * _MM), length=40 * _MM, mass=0.4, name="trapezoid"
        ),
        "star": PrismSpec(_star(5, 30 * _MM, 14 * _MM), length=40 * _MM, mass=0.3, name="star"),
    }
)
"""The named prisms (read-only mapping name -> :class:`~palm_roll_env.prism.PrismSpec`)."""


def prism_names() -> tuple[str, ...]:
    """The catalogue's names, sorted."""
    return tuple(sorted(CATALOGUE))


def get_prism(name: str) -> PrismSpec:
    """The catalogue prism called ``name``.

    Raises:
        ValueError: ``name`` is not in the catalogue (the message lists the names).
    """
    try:
        return CATALOGUE[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown prism {name!r}; choose one of: {', '.join(prism_names())}"
        ) from None
