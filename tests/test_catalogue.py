"""Tests of palm_roll_env.catalogue: closed-form mass properties of the named prisms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palm_roll_env.catalogue import CATALOGUE, get_prism, prism_names

EDGE = 0.040  # cube edge (m)


def test_names_are_the_documented_ones_and_each_spec_carries_its_name() -> None:
    assert set(prism_names()) == {
        "cube",
        "cube_light",
        "cube_heavy",
        "cube_offset_com",
        "trapezoid",
        "star",
    }
    for name, spec in CATALOGUE.items():
        assert spec.name == name
        assert get_prism(name) is spec


def test_catalogue_is_read_only() -> None:
    with pytest.raises(TypeError):
        CATALOGUE["sphere"] = CATALOGUE["cube"]  # type: ignore[index]


def test_unknown_name_lists_the_choices() -> None:
    with pytest.raises(ValueError, match=r"unknown prism 'sphere'; choose one of: .*cube"):
        get_prism("sphere")


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_masses_are_within_a_tenth_and_one_kilogram_and_friction_is_the_papers(name) -> None:
    spec = CATALOGUE[name]
    assert 0.1 <= spec.mass <= 1.0
    assert spec.friction == 1.5


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_every_catalogue_prism_can_rest_on_every_hull_face(name) -> None:
    spec = CATALOGUE[name]
    assert all(spec.is_stable(i) for i in range(spec.n_faces))


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_face_zero_is_the_bottom_at_identity(name) -> None:
    spec = CATALOGUE[name]
    np.testing.assert_allclose(spec.faces[0].normal, (-1.0, 0.0), atol=1e-12)
    assert spec.resting_orientation(0) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", ["cube", "cube_light", "cube_heavy"])
def test_cube_inertia_is_m_a2_over_6_about_every_axis(name) -> None:
    spec = CATALOGUE[name]
    assert spec.area == pytest.approx(EDGE**2)
    assert spec.length == pytest.approx(EDGE)
    np.testing.assert_allclose(spec.com, 0.0, atol=1e-15)
    expected = spec.mass * (EDGE**2 + EDGE**2) / 12.0
    np.testing.assert_allclose(spec.inertia, expected * np.eye(3), rtol=0, atol=1e-12 * expected)
    assert spec.n_faces == 4 and spec.is_convex


def test_offset_com_cube_follows_the_parallel_axis_formula() -> None:
    spec = CATALOGUE["cube_offset_com"]
    d = np.array([0.0, 0.005, 0.005])
    np.testing.assert_allclose(spec.com, d, atol=1e-15)
    i0 = spec.mass * EDGE**2 / 6.0
    # I_com = I0 1 - m (|d|^2 1 - d d^T): Ixx = I0 - m (dy^2 + dz^2), Iyy = I0 - m dz^2,
    # Izz = I0 - m dy^2, Iyz = m dy dz.
    m = spec.mass
    expected = np.array(
        [
            [i0 - m * (d[1] ** 2 + d[2] ** 2), 0.0, 0.0],
            [0.0, i0 - m * d[2] ** 2, m * d[1] * d[2]],
            [0.0, m * d[1] * d[2], i0 - m * d[1] ** 2],
        ]
    )
    np.testing.assert_allclose(spec.inertia, expected, rtol=0, atol=1e-12 * i0)
    heights = [spec.resting_height(i) for i in range(4)]
    np.testing.assert_allclose(heights, [0.025, 0.015, 0.015, 0.025], atol=1e-15)
    g = spec.cycle_geometry(0)
    assert g.phi0 != pytest.approx(g.phi1)  # the offset makes the cycles asymmetric


def test_trapezoid_centroid_height_and_second_moments_match_closed_forms() -> None:
    spec = CATALOGUE["trapezoid"]
    b1, b2, h, length, m = 0.050, 0.030, 0.035, 0.040, spec.mass
    area = h * (b1 + b2) / 2.0
    assert spec.area == pytest.approx(area, rel=1e-12)
    assert spec.n_faces == 4 and spec.is_convex
    # Centroid height above the long base b1: h (b1 + 2 b2) / (3 (b1 + b2)).
    assert spec.resting_height(0) == pytest.approx(h * (b1 + 2 * b2) / (3 * (b1 + b2)))
    assert spec.faces[0].length == pytest.approx(b1)
    assert spec.faces[2].length == pytest.approx(b2)
    # Second moments of area about the centroid: about the axis parallel to the bases
    # (the distances are along y) h^3 (b1^2 + 4 b1 b2 + b2^2) / (36 (b1 + b2)); about the
    # symmetry axis (distances along z) h (b1 + b2) (b1^2 + b2^2) / 48.
    s_yy = h**3 * (b1**2 + 4 * b1 * b2 + b2**2) / (36 * (b1 + b2))
    s_zz = h * (b1 + b2) * (b1**2 + b2**2) / 48
    rho_l = m / area
    expected = np.diag(
        [
            rho_l * (s_yy + s_zz),
            m * length**2 / 12 + rho_l * s_zz,
            m * length**2 / 12 + rho_l * s_yy,
        ]
    )
    np.testing.assert_allclose(spec.inertia, expected, rtol=0, atol=1e-12 * expected.max())


def test_star_area_is_ten_centre_triangles_and_its_hull_is_a_pentagon() -> None:
    spec = CATALOGUE["star"]
    outer, inner = 0.030, 0.014
    # Ten triangles (centre, outer point, inner point), each with apex angle 36 degrees.
    area = 10 * 0.5 * outer * inner * math.sin(math.pi / 5)
    assert spec.area == pytest.approx(area, rel=1e-12)
    assert spec.mass / (spec.area * spec.length) == pytest.approx(spec.density)
    np.testing.assert_allclose(spec.com, 0.0, atol=1e-15)
    assert not spec.is_convex
    assert spec.n_faces == 5
    for f in spec.faces:
        assert f.length == pytest.approx(2 * outer * math.sin(math.pi / 5))
        assert spec.cycle_geometry(f.index).d0 == pytest.approx(outer)
    # Five-fold symmetry: the inertia about the centroid is isotropic in the y-z plane.
    i = spec.inertia
    assert i[1, 1] == pytest.approx(i[2, 2], rel=1e-12)
    assert i[1, 2] == pytest.approx(0.0, abs=1e-12 * i[1, 1])
    assert i[0, 0] == pytest.approx(2 * (i[1, 1] - spec.mass * spec.length**2 / 12), rel=1e-12)
    pieces = spec.convex_pieces()
    assert sum(abs(_area(p)) for p in pieces) == pytest.approx(area, rel=1e-12)


def _area(p: np.ndarray) -> float:
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
