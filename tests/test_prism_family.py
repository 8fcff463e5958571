"""The procedural prism family: seeded, within its documented ranges, both kinds, named."""

from __future__ import annotations

import numpy as np
import pytest

from palm_roll_env.catalogue import get_prism
from palm_roll_env.prism import PrismSpec
from palm_roll_env.prism_family import (
    PrismFamily,
    family_name,
    prism_by_name,
    prism_family,
    random_prism,
    width_over_diameter,
)

FAMILY = PrismFamily()


def _diameter(prism: PrismSpec) -> float:
    pts = prism.vertices_array
    return float(np.max(np.linalg.norm(pts[:, None] - pts[None], axis=-1)))


def test_the_same_seed_draws_the_same_prisms_and_another_seed_others() -> None:
    first = prism_family(11, 6)
    again = prism_family(11, 6)
    assert first == again
    other = prism_family(12, 6)
    assert all(a.vertices != b.vertices for a, b in zip(first, other, strict=True))
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    assert random_prism(rng_a) == random_prism(rng_b)


def test_a_family_member_does_not_depend_on_the_family_size() -> None:
    assert prism_family(3, 10)[4] == prism_family(3, 5)[4]


@pytest.mark.parametrize("convex", [True, False])
def test_family_prisms_lie_within_the_documented_ranges(convex: bool) -> None:
    for prism in prism_family(21, 40, convex=convex):
        assert prism.is_convex == convex
        low, high = FAMILY.n_vertices if convex else FAMILY.star_vertices
        assert low <= len(prism.vertices) <= high
        assert FAMILY.size[0] - 1e-12 <= _diameter(prism) <= FAMILY.size[1] + 1e-12
        assert prism.length == FAMILY.length
        assert FAMILY.mass[0] <= prism.mass <= FAMILY.mass[1]
        assert prism.friction == FAMILY.friction
        assert prism.com_offset[0] == 0.0
        assert max(abs(v) for v in prism.com_offset[1:]) <= FAMILY.com_offset
        # Placed like the catalogue's prisms: the polygon's centroid at the origin.
        assert np.allclose(prism.centroid, 0.0, atol=1e-12)
        assert any(prism.is_stable(f) for f in range(prism.n_faces))


def test_either_kind_is_drawn_when_the_kind_is_left_open() -> None:
    kinds = {p.is_convex for p in prism_family(0, 30)}
    assert kinds == {True, False}


def test_no_family_prism_is_a_sliver_and_their_widths_vary() -> None:
    ratios = [width_over_diameter(p.vertices_array) for p in prism_family(4, 40)]
    assert min(ratios) >= FAMILY.aspect[0]
    assert max(ratios) - min(ratios) > 0.15
    # A 20 x 50 mm rectangle: width 20 mm over a 53.9 mm diagonal.
    rectangle = np.array([(0.0, 0.0), (0.02, 0.0), (0.02, 0.05), (0.0, 0.05)])
    assert width_over_diameter(rectangle) == pytest.approx(0.02 / np.hypot(0.02, 0.05))


def test_family_names_resolve_to_the_same_prisms_and_catalogue_names_still_work() -> None:
    prisms = prism_family(9, 4)
    for index, prism in enumerate(prisms):
        assert prism.name == family_name(9, index) == f"family:9:{index}"
        assert prism_by_name(prism.name) == prism
    convex = prism_family(9, 2, convex=False)[1]
    assert convex.name == "family-nonconvex:9:1"
    assert prism_by_name(convex.name) == convex
    assert prism_by_name("cube") == get_prism("cube")


@pytest.mark.parametrize("name", ["family:x:1", "family:1", "custom-family:1:2", "sphere"])
def test_an_unknown_prism_name_is_rejected_naming_what_is_allowed(name: str) -> None:
    with pytest.raises(ValueError, match="family:<seed>:<index>"):
        prism_by_name(name)


def test_a_custom_family_names_its_prisms_apart() -> None:
    family = PrismFamily(mass=(0.2, 0.3))
    prism = prism_family(1, 1, family)[0]
    assert prism.name == "custom-family:1:0"
    assert 0.2 <= prism.mass <= 0.3


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"size": (0.05, 0.03)}, "size"),
        ({"n_vertices": (2, 5)}, "n_vertices"),
        ({"star_vertices": (6.0, 8)}, "star_vertices"),
        ({"mass": (0.0, 1.0)}, "mass"),
        ({"aspect": (0.5, 1.5)}, "aspect"),
        ({"friction": float("nan")}, "friction"),
        ({"com_offset": -0.001}, "com_offset"),
    ],
)
def test_a_family_with_a_bad_range_is_rejected(changes: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PrismFamily(**changes)


def test_random_prism_rejects_a_kind_that_is_not_a_bool() -> None:
    with pytest.raises(ValueError, match="convex"):
        random_prism(np.random.default_rng(0), convex="yes")  # type: ignore[arg-type]
