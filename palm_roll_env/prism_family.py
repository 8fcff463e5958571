"""A seeded procedural family of prisms: convex hulls of random points and star-shaped polygons.

:func:`random_prism` draws one prism of a :class:`PrismFamily` from a NumPy generator;
:func:`prism_family` draws ``n`` of them from a family seed, prism ``i`` from its own stream
(``numpy.random.default_rng([seed, i])``), so the i-th prism of a seed does not depend on
``n``. Family prisms are named ``family:<seed>:<index>`` (``family-convex:...`` and
``family-nonconvex:...`` when the kind is fixed); :func:`prism_by_name` turns such a name, or a
catalogue name, back into the prism, which is how benchmark results files refer to them.

How one prism is drawn (the ranges are the :class:`PrismFamily` fields):

* **Kind.** ``convex=None`` draws either kind with equal odds.
* **Convex.** ``k`` vertices (``n_vertices``) at sorted random angles on the unit circle, each
  gap at least a third of the mean ``2 pi / k``: points in convex position, so the
  cross-section is their convex hull, with exactly ``k`` vertices.
* **Star-shaped, non-convex.** ``k`` vertices (``star_vertices``) at sorted random angles
  (same gap rule), at radii drawn from ``star_radius``; drawn again until the polygon is not
  convex. Sorted angles about the origin make the polygon simple.
* **Aspect.** The polygon is scaled along a random direction by a factor drawn from
  ``aspect``, then turned by a random angle (which face is face 0 is random). A polygon
  whose width (the least extent over all directions) is less than ``aspect[0]`` times its
  diameter -- a sliver -- is drawn again, so every prism's width over diameter lies in
  ``[aspect[0], 1]``.
* **Size.** Scaled so its diameter (largest distance between two vertices) is ``size``
  (drawn), and translated so its area centroid is the origin, as the catalogue's prisms.
* **Mass, COM.** ``mass`` uniform; a centre-of-mass offset uniform in ``[-com_offset,
  +com_offset]`` along the object's y and z (none along x); ``length`` and ``friction``
  fixed. A draw the prism validation rejects (an offset outside the hull) is drawn again.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import DEFAULT_FRICTION
from palm_roll_env.prism import PrismSpec
from palm_roll_env.validation import integer

__all__ = [
    "FAMILY_NAME_PATTERN",
    "PrismFamily",
    "family_name",
    "prism_by_name",
    "prism_family",
    "random_prism",
    "width_over_diameter",
]

#: How many draws :func:`random_prism` tries before it gives up (it never needed more than a
#: few; the bound turns a family that cannot be drawn into an error instead of a hang).
_MAX_DRAWS = 1000
#: Smallest angular gap between consecutive vertices, as a fraction of the mean gap 2 pi / k.
_MIN_GAP_FRACTION = 1.0 / 3.0
#: Names of family prisms: ``family[-convex|-nonconvex]:<seed>:<index>``.
FAMILY_NAME_PATTERN = re.compile(r"^family(?:-(convex|nonconvex))?:(\d+):(\d+)$")


def _range(name: str, value: tuple[float, float], low: float, high: float) -> None:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} must be a (min, max) pair of numbers") from None
    if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
        raise ValueError(f"{name}={value!r} is not allowed; give {low} <= min <= max <= {high}")


def _int_range(name: str, value: tuple[int, int], low: int, high: int) -> None:
    ok = (
        isinstance(value, tuple)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
        and low <= value[0] <= value[1] <= high
    )
    if not ok:
        raise ValueError(
            f"{name}={value!r} is not allowed; give integers {low} <= min <= max <= {high}"
        )


@dataclass(frozen=True)
class PrismFamily:
    """The ranges a family's prisms are drawn from (each ``(min, max)``, uniform).

    Attributes:
        size: Diameter of the cross-section (largest distance between two vertices), m.
        length: Prism length along its x axis (m), the same for every prism.
        n_vertices: Vertices of a convex cross-section (in 3..12).
        star_vertices: Vertices of a star-shaped, non-convex cross-section (in 4..16).
        star_radius: Radii of a star-shaped polygon's vertices, as fractions of the largest
            (in (0, 1]).
        aspect: Scale factor of the stretch; its lower end is also the least width over
            diameter a prism may have (in (0, 1]).
        mass: Mass (kg).
        com_offset: Largest centre-of-mass offset along y and along z (m).
        friction: Object-hand friction coefficient, the same for every prism.
    """

    size: tuple[float, float] = (0.030, 0.054)
    length: float = 0.045
    n_vertices: tuple[int, int] = (4, 8)
    star_vertices: tuple[int, int] = (6, 10)
    star_radius: tuple[float, float] = (0.5, 1.0)
    aspect: tuple[float, float] = (0.6, 1.0)
    mass: tuple[float, float] = (0.1, 1.0)
    com_offset: float = 0.002
    friction: float = DEFAULT_FRICTION

    def __post_init__(self) -> None:
        _range("size", self.size, 1e-3, 0.5)
        _int_range("n_vertices", self.n_vertices, 3, 12)
        _int_range("star_vertices", self.star_vertices, 4, 16)
        _range("star_radius", self.star_radius, 1e-3, 1.0)
        _range("aspect", self.aspect, 0.05, 1.0)
        _range("mass", self.mass, 1e-3, 10.0)
        for name, value, low, high in (
            ("length", self.length, 1e-3, 0.5),
            ("friction", self.friction, 1e-3, 10.0),
            ("com_offset", self.com_offset, 0.0, 0.05),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name}={value!r} must be a number")
            if not (math.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name}={value!r} is not allowed; give {low} <= {name} <= {high}")


def _angles(rng: np.random.Generator, k: int) -> np.ndarray:
    """``k`` sorted angles in [0, 2 pi), consecutive gaps (cyclic) >= a third of 2 pi / k."""
    mean = 2.0 * math.pi / k
    gaps = _MIN_GAP_FRACTION * mean + rng.dirichlet(np.ones(k)) * (1.0 - _MIN_GAP_FRACTION) * (
        2.0 * math.pi
    )
    return float(rng.uniform(0.0, 2.0 * math.pi)) + np.concatenate([[0.0], np.cumsum(gaps[:-1])])


def _shape(rng: np.random.Generator, family: PrismFamily, convex: bool) -> np.ndarray:
    """A unit-sized CCW polygon (k, 2) of the requested kind, before scaling and placing."""
    if convex:
        k = int(rng.integers(family.n_vertices[0], family.n_vertices[1] + 1))
        radii = np.ones(k)
    else:
        k = int(rng.integers(family.star_vertices[0], family.star_vertices[1] + 1))
        radii = rng.uniform(family.star_radius[0], family.star_radius[1], size=k)
    angles = _angles(rng, k)
    pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    # Stretch along a random direction u: the extent along u over the one across it = aspect.
    aspect = float(rng.uniform(*family.aspect))
    turn = float(rng.uniform(0.0, math.pi))
    u = np.array([math.cos(turn), math.sin(turn)])
    along = pts @ u
    pts = pts + np.outer(along * (aspect - 1.0), u)
    spin = float(rng.uniform(0.0, 2.0 * math.pi))
    c, s = math.cos(spin), math.sin(spin)
    return pts @ np.array([[c, s], [-s, c]])


def _diameter(pts: np.ndarray) -> float:
    diff = pts[:, None, :] - pts[None, :, :]
    return float(np.max(np.linalg.norm(diff, axis=-1)))


def _pairs(pts: np.ndarray) -> tuple[tuple[float, float], ...]:
    """An (n, 2) array of (y, z) vertices as PrismSpec stores them."""
    return tuple((float(y), float(z)) for y, z in pts)


def width_over_diameter(pts: np.ndarray) -> float:
    """The polygon's width (least extent over all directions, found across its convex hull's
    edges) over its diameter (largest distance between two vertices)."""
    hull = PrismSpec(_pairs(pts), length=0.045, mass=0.5).hull_vertices
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
    extents = (hull @ normals.T).max(axis=0) - (hull @ normals.T).min(axis=0)
    return float(extents.min()) / _diameter(hull)


def random_prism(
    rng: np.random.Generator,
    family: PrismFamily | None = None,
    convex: bool | None = None,
    *,
    name: str = "random",
) -> PrismSpec:
    """One prism of ``family`` drawn from ``rng`` (see the module docstring for how).

    Args:
        rng: The generator (seeded by the caller; the same state gives the same prism).
        family: The ranges; None: :class:`PrismFamily` defaults.
        convex: True for a convex cross-section, False for a star-shaped non-convex one,
            None for either with equal odds.
        name: The prism's name.

    Raises:
        ValueError: ``convex`` is not a bool or None, or no valid prism came out of
            :data:`_MAX_DRAWS` draws (a family whose ranges admit none).
    """
    family = PrismFamily() if family is None else family
    if convex is not None and not isinstance(convex, bool):
        raise ValueError(f"convex={convex!r} is not allowed; give True, False or None")
    kind = bool(rng.integers(2)) if convex is None else convex
    last_error = ""
    for _ in range(_MAX_DRAWS):
        pts = _shape(rng, family, kind)
        size = float(rng.uniform(*family.size))
        pts = pts * (size / _diameter(pts))
        mass = float(rng.uniform(*family.mass))
        offset = rng.uniform(-family.com_offset, family.com_offset, size=2)
        try:
            raw = PrismSpec(_pairs(pts), length=family.length, mass=mass)
            if raw.is_convex != kind:
                last_error = "the polygon came out of the wrong kind"
                continue
            if width_over_diameter(pts) < family.aspect[0]:
                last_error = f"a sliver (width over diameter below {family.aspect[0]})"
                continue
            return PrismSpec(
                _pairs(pts - raw.centroid),
                length=family.length,
                mass=mass,
                friction=family.friction,
                com_offset=(0.0, float(offset[0]), float(offset[1])),
                name=name,
            )
        except ValueError as error:
            last_error = str(error)
    raise ValueError(
        f"no valid prism in {_MAX_DRAWS} draws of {family!r} (convex={convex!r}); "
        f"last: {last_error}"
    )


def family_name(seed: int, index: int, convex: bool | None = None) -> str:
    """The name of prism ``index`` of the default family drawn from ``seed``."""
    kind = "" if convex is None else ("-convex" if convex else "-nonconvex")
    return f"family{kind}:{int(seed)}:{int(index)}"


def _member(seed: int, index: int, family: PrismFamily | None, convex: bool | None) -> PrismSpec:
    custom = family is not None and family != PrismFamily()
    name = family_name(seed, index, convex)
    return random_prism(
        np.random.default_rng([seed, index]),
        family,
        convex,
        name=f"custom-{name}" if custom else name,
    )


def prism_family(
    seed: int, n: int, family: PrismFamily | None = None, convex: bool | None = None
) -> list[PrismSpec]:
    """``n`` prisms of ``family`` from the family seed ``seed`` (prism i from its own stream).

    With the default family the prisms are named by :func:`family_name`, which
    :func:`prism_by_name` resolves; with another family ``custom-family...`` (not resolvable).
    """
    seed = integer("seed", seed, minimum=0)
    n = integer("n", n, minimum=0)
    return [_member(seed, i, family, convex) for i in range(n)]


def prism_by_name(name: str) -> PrismSpec:
    """The prism a name stands for: a catalogue name, or a family name ``family:<seed>:<i>``.

    Raises:
        ValueError: an unknown name (the message lists what is allowed).
    """
    if isinstance(name, str):
        match = FAMILY_NAME_PATTERN.match(name)
        if match:
            kind, seed, index = match.groups()
            convex = None if kind is None else kind == "convex"
            return _member(int(seed), int(index), None, convex)
        if name.startswith("family") or name.startswith("custom-family"):
            raise ValueError(
                f"prism name {name!r} is not a resolvable family name; give "
                "family:<seed>:<index> (or family-convex:/family-nonconvex:), integers >= 0, "
                "of the default PrismFamily"
            )
    try:
        return get_prism(name)
    except ValueError as error:
        raise ValueError(f"{error}, or a family name family:<seed>:<index>") from None
