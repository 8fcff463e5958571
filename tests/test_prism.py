"""Tests of palm_roll_env.prism: validation, mass properties, faces, cycles, convex pieces."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import integrate

from palm_roll_env.prism import CycleGeometry, PrismSpec

A = 0.02  # half-edge of the test cube (m)
CUBE = [(-A, -A), (A, -A), (A, A), (-A, A)]
# A random-ish convex pentagon, CCW in (y, z), and its prism with a COM offset.
PENTAGON = [(-0.021, -0.013), (0.004, -0.025), (0.027, -0.002), (0.011, 0.024), (-0.018, 0.017)]
L_SHAPE = [(0.0, 0.0), (0.04, 0.0), (0.04, 0.01), (0.01, 0.01), (0.01, 0.03), (0.0, 0.03)]


def rot2(angle: float) -> np.ndarray:
    """Rotation of (y, z) by ``angle`` from +y toward +z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def pentagon_prism() -> PrismSpec:
    return PrismSpec(PENTAGON, length=0.03, mass=0.2, com_offset=(0.001, 0.002, -0.001))


# ---------------------------------------------------------------- mass properties


def triangle_moments_by_quadrature(tri: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Area, centroid and central second moments of a triangle by scipy quadrature.

    Duffy map of the unit square onto the triangle: p = a + u (b - a) + u v (c - b), with
    Jacobian u |det(b - a, c - b)|.
    """
    a, b, c = tri
    jac = abs(np.linalg.det(np.column_stack([b - a, c - b])))

    def integral(f):
        def integrand(v, u):
            p = a + u * (b - a) + u * v * (c - b)
            return f(p[0], p[1]) * u * jac

        return integrate.dblquad(integrand, 0.0, 1.0, 0.0, 1.0, epsabs=0.0, epsrel=1e-11)[0]

    area = integral(lambda y, z: 1.0)
    cy = integral(lambda y, z: y) / area
    cz = integral(lambda y, z: z) / area
    syy = integral(lambda y, z: (y - cy) ** 2)
    szz = integral(lambda y, z: (z - cz) ** 2)
    syz = integral(lambda y, z: (y - cy) * (z - cz))
    return area, np.array([cy, cz]), np.array([[syy, syz], [syz, szz]])


def test_triangle_mass_properties_match_numerical_quadrature() -> None:
    tri = np.array([(0.003, -0.01), (0.031, 0.004), (-0.008, 0.022)])
    length, mass = 0.05, 0.3
    spec = PrismSpec(tri, length=length, mass=mass)
    area, centroid, s = triangle_moments_by_quadrature(tri)
    assert spec.area == pytest.approx(area, rel=1e-10)
    np.testing.assert_allclose(spec.centroid, centroid, rtol=0, atol=1e-12)
    rho_l = mass / area
    axial = mass * length**2 / 12.0
    expected = np.array(
        [
            [rho_l * (s[0, 0] + s[1, 1]), 0.0, 0.0],
            [0.0, axial + rho_l * s[1, 1], -rho_l * s[0, 1]],
            [0.0, -rho_l * s[0, 1], axial + rho_l * s[0, 0]],
        ]
    )
    np.testing.assert_allclose(spec.inertia, expected, rtol=0, atol=1e-9 * np.max(expected))


def test_rectangle_prism_inertia_matches_a_fine_grid_of_point_masses() -> None:
    # Off-centre rectangle 30 x 12 mm, length 50 mm; the midpoint grid sums r^2 dm cell by cell.
    y0, y1, z0, z1, length, mass = 0.005, 0.035, -0.004, 0.008, 0.05, 0.4
    spec = PrismSpec([(y0, z0), (y1, z0), (y1, z1), (y0, z1)], length=length, mass=mass)
    n = 80
    xs = (np.arange(n) + 0.5) / n * length - length / 2
    ys = y0 + (np.arange(n) + 0.5) / n * (y1 - y0)
    zs = z0 + (np.arange(n) + 0.5) / n * (z1 - z0)
    x, y, z = np.meshgrid(xs, ys, zs, indexing="ij")
    r = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1) - spec.com
    dm = mass / r.shape[0]
    grid = dm * (np.sum(r * r) * np.eye(3) - r.T @ r)
    np.testing.assert_allclose(spec.inertia, grid, rtol=0, atol=1e-3 * np.max(grid))


def test_mass_properties_do_not_depend_on_which_vertex_comes_first() -> None:
    base = pentagon_prism()
    shifted = base.with_changes(vertices=PENTAGON[2:] + PENTAGON[:2])
    np.testing.assert_allclose(shifted.inertia, base.inertia, rtol=1e-12, atol=0)
    np.testing.assert_allclose(shifted.com, base.com, rtol=1e-12, atol=0)


def test_translating_the_cross_section_moves_the_centroid_but_not_the_inertia() -> None:
    base = pentagon_prism()
    moved = base.with_changes(vertices=[(y + 1.0, z - 2.0) for y, z in PENTAGON])
    np.testing.assert_allclose(moved.centroid, base.centroid + np.array([1.0, -2.0]), atol=1e-12)
    np.testing.assert_allclose(moved.inertia, base.inertia, rtol=1e-6, atol=0)


def test_com_offset_shifts_the_inertia_by_the_parallel_axis_theorem() -> None:
    d = np.array([0.001, 0.002, -0.001])
    spec = pentagon_prism()
    homogeneous = spec.with_changes(com_offset=(0.0, 0.0, 0.0))
    np.testing.assert_allclose(homogeneous.inertia, spec.inertia_about_centroid)
    expected = spec.inertia_about_centroid - spec.mass * (d @ d * np.eye(3) - np.outer(d, d))
    np.testing.assert_allclose(spec.inertia, expected, rtol=1e-14, atol=0)
    np.testing.assert_allclose(spec.com, np.array([0.0, *spec.centroid]) + d)
    np.testing.assert_allclose(spec.inertia, spec.inertia.T)


def test_principal_inertia_rebuilds_the_full_tensor() -> None:
    spec = pentagon_prism()
    moments, quat = spec.principal_inertia()
    w, x, y, z = quat
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(rot @ np.diag(moments) @ rot.T, spec.inertia, atol=1e-16)
    assert np.all(np.diff(moments) >= 0)
    assert spec.fullinertia == pytest.approx(
        [spec.inertia[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    )


def test_with_changes_replaces_a_field_and_validates_again() -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    heavier = spec.with_changes(mass=1.0)
    assert heavier.mass == 1.0
    np.testing.assert_allclose(heavier.inertia, 2 * spec.inertia)
    with pytest.raises(ValueError, match="mass"):
        spec.with_changes(mass=-1.0)


def test_spec_is_hashable_and_stores_plain_tuples() -> None:
    spec = PrismSpec(np.array(CUBE), length=0.04, mass=0.5)
    assert spec.vertices == tuple(CUBE)
    assert isinstance(spec.vertices[0][0], float)
    assert hash(spec) == hash(PrismSpec(CUBE, length=0.04, mass=0.5))
    with pytest.raises(ValueError):
        spec.inertia[0, 0] = 1.0  # cached arrays are read-only


# ---------------------------------------------------------------- hull and faces


def test_hull_drops_collinear_points_and_is_counter_clockwise() -> None:
    square_with_midpoints = [(-A, -A), (0, -A), (A, -A), (A, 0), (A, A), (-A, A)]
    spec = PrismSpec(square_with_midpoints, length=0.04, mass=0.5)
    hull = spec.hull_vertices
    assert hull.shape == (4, 2)
    assert {tuple(p) for p in hull} == set(CUBE)
    assert shapely.Polygon(hull).exterior.is_ccw


def test_cube_faces_follow_the_documented_rolling_order() -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    faces = spec.faces
    assert [f.index for f in faces] == [0, 1, 2, 3]
    # E3 (normal -y), E2 (+z), E1 (+y), E0 (-z).
    np.testing.assert_allclose([f.normal for f in faces], [(-1, 0), (0, 1), (1, 0), (0, -1)])
    np.testing.assert_allclose(faces[0].r0, (-A, -A))
    np.testing.assert_allclose(faces[0].r1, (-A, A))
    np.testing.assert_allclose(faces[1].r0, (-A, A))
    np.testing.assert_allclose(faces[1].r1, (A, A))
    for f in faces:
        assert f.length == pytest.approx(2 * A)
    assert spec.resting_orientation(0) == pytest.approx(0.0)
    assert spec.resting_orientation(1) == pytest.approx(math.pi / 2)
    assert spec.resting_orientation(2) == pytest.approx(math.pi)
    assert spec.resting_orientation(3) == pytest.approx(-math.pi / 2)


def test_trapezoid_rolls_from_the_long_base_over_the_plus_z_leg_to_the_short_base() -> None:
    # Long base 50 mm on y = 0 (normal -y), short base 30 mm at y = 35 mm.
    trap = [(0.0, 0.025), (0.0, -0.025), (0.035, -0.015), (0.035, 0.015)]
    spec = PrismSpec(trap, length=0.04, mass=0.4)
    faces = spec.faces
    np.testing.assert_allclose(faces[0].r0, (0.0, -0.025))
    np.testing.assert_allclose(faces[0].r1, (0.0, 0.025))
    np.testing.assert_allclose(faces[1].r1, (0.035, 0.015))  # the +z leg
    np.testing.assert_allclose(faces[2].normal, (1.0, 0.0))  # the short base
    np.testing.assert_allclose(faces[3].r1, (0.0, -0.025))  # the -z leg closes the loop
    assert faces[1].normal[1] > 0 and faces[3].normal[1] < 0


@pytest.mark.parametrize("vertices", [CUBE, PENTAGON, L_SHAPE], ids=["cube", "pentagon", "l-shape"])
def test_faces_are_the_hull_edges_linked_head_to_tail(vertices) -> None:
    spec = PrismSpec(vertices, length=0.04, mass=0.5)
    faces = spec.faces
    assert len(faces) == len(spec.hull_vertices) == spec.n_faces
    for i, f in enumerate(faces):
        np.testing.assert_allclose(f.r1, faces[(i + 1) % len(faces)].r0)
        edge = f.r1 - f.r0
        assert f.length == pytest.approx(np.linalg.norm(edge))
        assert f.normal @ edge == pytest.approx(0.0, abs=1e-15)
        assert np.linalg.norm(f.normal) == pytest.approx(1.0)
        # outward: every hull vertex is on the inner side of the face's line
        assert np.all((spec.hull_vertices - f.r0) @ f.normal <= 1e-15)


@pytest.mark.parametrize("vertices", [CUBE, PENTAGON, L_SHAPE])
def test_face_zero_has_the_normal_closest_to_minus_y(vertices) -> None:
    spec = PrismSpec(vertices, length=0.04, mass=0.5)
    angles = [math.acos(np.clip(-f.normal[0], -1, 1)) for f in spec.faces]
    assert angles[0] == pytest.approx(min(angles), abs=1e-12)
    assert abs(spec.resting_orientation(0)) == pytest.approx(angles[0])


def test_a_vertex_pointing_down_makes_face_zero_the_one_reached_rolling_toward_plus_z() -> None:
    diamond = [(-A, 0.0), (0.0, -A), (A, 0.0), (0.0, A)]
    spec = PrismSpec(diamond, length=0.04, mass=0.5)
    assert spec.resting_orientation(0) == pytest.approx(math.pi / 4)
    np.testing.assert_allclose(spec.faces[0].r0, (-A, 0.0))
    np.testing.assert_allclose(spec.faces[0].r1, (0.0, A))


@pytest.mark.parametrize("vertices", [CUBE, PENTAGON, L_SHAPE])
def test_rolling_about_r1_lands_on_the_next_face(vertices) -> None:
    spec = PrismSpec(vertices, length=0.04, mass=0.5)
    faces, hull = spec.faces, spec.hull_vertices
    for i, f in enumerate(faces):
        nxt = faces[(i + 1) % len(faces)]
        rest = rot2(spec.resting_orientation(i))
        placed = hull @ rest.T
        pivot = rest @ f.r1
        start = rest @ f.r0
        assert np.all(placed[:, 0] >= pivot[0] - 1e-15)  # resting on face i, r1 on the palm
        assert start[0] == pytest.approx(pivot[0], abs=1e-15)  # r0 on the palm too
        assert pivot[1] > start[1]  # r1 is the +z end of the face: the pivot toward +z
        # The roll is the positive turn taking face i+1's outward normal onto face i's.
        turn = math.atan2(
            float(nxt.normal[0] * f.normal[1] - nxt.normal[1] * f.normal[0]),
            float(f.normal @ nxt.normal),
        )
        assert 0.0 < turn < math.pi
        rolled = (placed - pivot) @ rot2(turn).T + pivot
        np.testing.assert_allclose(rot2(turn) @ rest @ nxt.normal, (-1.0, 0.0), atol=1e-12)
        assert np.all(rolled[:, 0] >= pivot[0] - 1e-15)  # still above the palm line
        on_palm = np.isclose(rolled[:, 0], pivot[0], atol=1e-15, rtol=0)
        assert on_palm.sum() == 2  # face i+1 lies on the palm
        step = spec.resting_orientation(nxt.index) - spec.resting_orientation(i) - turn
        assert math.remainder(step, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_resting_height_and_origin_put_the_face_on_the_palm_under_the_spot() -> None:
    spec = pentagon_prism()
    for i in range(spec.n_faces):
        alpha = spec.resting_orientation(i)
        c, s = math.cos(alpha), math.sin(alpha)
        rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        origin = spec.resting_origin(i, spot=(0.003, -0.01))
        corners = spec.vertices3d() @ rot.T + origin
        assert corners[:, 1].min() == pytest.approx(0.0, abs=1e-15)
        com = rot @ spec.com + origin
        np.testing.assert_allclose(com[[0, 2]], (0.003, -0.01), atol=1e-15)
        assert com[1] == pytest.approx(spec.resting_height(i))


def test_face_index_out_of_range_is_rejected_naming_face() -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    for bad in (4, -1, 1.0):
        with pytest.raises(ValueError, match="face"):
            spec.resting_orientation(bad)


# ---------------------------------------------------------------- contact cycles


def test_cube_cycle_has_45_degree_angles_and_half_diagonal_arms() -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    for i in range(4):
        g = spec.cycle_geometry(i)
        assert isinstance(g, CycleGeometry)
        assert g.d0 == pytest.approx(A * math.sqrt(2))
        assert g.d1 == pytest.approx(A * math.sqrt(2))
        assert g.phi0 == pytest.approx(math.pi / 4)
        assert g.phi1 == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("theta", [-0.3, 0.0, 0.2, 0.5, 1.0])
def test_com_heights_on_a_tilted_palm_follow_eqs_1_and_3(theta) -> None:
    spec = pentagon_prism()
    x = spec.com_yz
    for i, f in enumerate(spec.faces):
        g = spec.cycle_geometry(i)
        # Rest on face i, then tilt the palm by theta (a positive turn about x sends +z down).
        world = rot2(theta) @ rot2(spec.resting_orientation(i))
        h0 = (world @ (x - f.r0))[0]
        h1 = (world @ (x - f.r1))[0]
        assert h0 == pytest.approx(g.d0 * math.sin(g.phi0 - theta), abs=1e-15)
        assert h1 == pytest.approx(g.d1 * math.sin(g.phi1 + theta), abs=1e-15)
        assert 0 < g.phi0 < math.pi and 0 < g.phi1 < math.pi
        assert g.d0 * math.sin(g.phi0) == pytest.approx(spec.resting_height(i))


def test_an_obtuse_triangle_cannot_rest_on_a_face_its_com_overhangs() -> None:
    # C projects onto line AB 30 mm behind A (|AB| = 10 mm): the centroid overhangs A.
    tri = [(0.0, 0.0), (0.01, 0.0), (-0.03, 0.01)]
    spec = PrismSpec(tri, length=0.04, mass=0.2)
    stable = [spec.is_stable(i) for i in range(3)]
    phis = [spec.cycle_geometry(i) for i in range(3)]
    assert stable.count(False) == 1
    for s, g in zip(stable, phis, strict=True):
        assert s == (g.phi0 < math.pi / 2 and g.phi1 < math.pi / 2)


# ---------------------------------------------------------------- convex pieces and meshes


def assert_pieces_tile(spec: PrismSpec, pieces: list[np.ndarray]) -> None:
    polys = [shapely.Polygon(p) for p in pieces]
    total = sum(p.area for p in polys)
    assert total == pytest.approx(spec.area, rel=1e-12)
    assert shapely.union_all(polys).symmetric_difference(spec.polygon).area <= 1e-12 * spec.area
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            assert polys[i].intersection(polys[j]).area <= 1e-12 * spec.area
    for p in pieces:
        assert p.ndim == 2 and p.shape[1] == 2 and len(p) >= 3
        edges = np.roll(p, -1, axis=0) - p
        turns = (
            edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
            - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        )
        assert np.all(turns > 0)  # strictly convex and CCW


def test_convex_polygon_is_its_own_single_piece() -> None:
    spec = pentagon_prism()
    assert spec.is_convex
    pieces = spec.convex_pieces()
    assert len(pieces) == 1
    np.testing.assert_allclose(pieces[0], spec.hull_vertices)


def test_l_shape_splits_into_two_convex_pieces() -> None:
    spec = PrismSpec(L_SHAPE, length=0.04, mass=0.2)
    assert not spec.is_convex
    pieces = spec.convex_pieces()
    assert len(pieces) == 2
    assert_pieces_tile(spec, pieces)


def test_star_pieces_are_convex_and_cover_exactly_its_area() -> None:
    star = [
        ((0.03 if k % 2 == 0 else 0.014) * math.cos(k * math.pi / 5),
         (0.03 if k % 2 == 0 else 0.014) * math.sin(k * math.pi / 5))
        for k in range(10)
    ]  # fmt: skip
    spec = PrismSpec(star, length=0.04, mass=0.3)
    assert not spec.is_convex
    pieces = spec.convex_pieces()
    assert 2 <= len(pieces) <= 6
    assert_pieces_tile(spec, pieces)


def test_vertices3d_are_the_polygon_at_both_ends() -> None:
    spec = pentagon_prism()
    corners = spec.vertices3d()
    n = len(PENTAGON)
    assert corners.shape == (2 * n, 3)
    np.testing.assert_allclose(corners[:n, 0], -0.015)
    np.testing.assert_allclose(corners[n:, 0], 0.015)
    np.testing.assert_allclose(corners[:n, 1:], PENTAGON)
    np.testing.assert_allclose(corners[n:, 1:], PENTAGON)


def test_end_tilt_slants_only_the_plus_x_end() -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    piece = spec.convex_pieces()[0]
    mesh = spec.mesh_of_piece(piece, end_tilt=0.1)
    k = len(piece)
    assert mesh.shape == (2 * k, 3)
    np.testing.assert_allclose(mesh[:k, 0], -0.02)
    np.testing.assert_allclose(mesh[k:, 0], 0.02 + piece[:, 1] * math.tan(0.1))
    np.testing.assert_allclose(spec.mesh_of_piece(piece), spec._extrude(piece, 0.0))


@pytest.mark.parametrize("tilt", [0.5, -0.5, 0.7, math.nan])
def test_end_tilt_of_half_a_radian_or_more_is_rejected(tilt) -> None:
    spec = PrismSpec(CUBE, length=0.04, mass=0.5)
    with pytest.raises(ValueError, match="end_tilt"):
        spec.mesh_of_piece(spec.convex_pieces()[0], end_tilt=tilt)


# ---------------------------------------------------------------- validation

BAD_INPUTS = {
    "fewer than three vertices": (dict(vertices=[(0, 0), (1, 0)]), "vertices"),
    "self-intersecting bow-tie": (dict(vertices=[(0, 0), (1, 1), (1, 0), (0, 1)]), "vertices"),
    "collinear, zero area": (dict(vertices=[(0, 0), (0.01, 0), (0.02, 0)]), "vertices"),
    "clockwise": (dict(vertices=CUBE[::-1]), "clockwise"),
    "repeated consecutive vertex": (dict(vertices=[*CUBE, CUBE[0]]), "vertices"),
    "wrong shape": (dict(vertices=[(0, 0, 0), (1, 0, 0), (0, 1, 0)]), "vertices"),
    "ragged vertices": (dict(vertices=[(0, 0), (1,), (0, 1)]), "vertices"),
    "NaN vertex": (dict(vertices=[(0, 0), (0.01, math.nan), (0, 0.01)]), "vertices"),
    "inf vertex": (dict(vertices=[(0, 0), (math.inf, 0), (0, 0.01)]), "vertices"),
    "zero length": (dict(length=0.0), "length"),
    "negative length": (dict(length=-0.04), "length"),
    "NaN length": (dict(length=math.nan), "length"),
    "zero mass": (dict(mass=0.0), "mass"),
    "negative mass": (dict(mass=-0.5), "mass"),
    "inf mass": (dict(mass=math.inf), "mass"),
    "non-numeric mass": (dict(mass="heavy"), "mass"),
    "zero friction": (dict(friction=0.0), "friction"),
    "negative friction": (dict(friction=-1.0), "friction"),
    "NaN friction": (dict(friction=math.nan), "friction"),
    "com outside hull in y-z": (dict(com_offset=(0.0, 0.03, 0.0)), "com_offset"),
    "com on the hull boundary": (dict(com_offset=(0.0, A, 0.0)), "com_offset"),
    "com beyond the ends in x": (dict(com_offset=(0.021, 0.0, 0.0)), "com_offset"),
    "NaN com": (dict(com_offset=(0.0, math.nan, 0.0)), "com_offset"),
    "inf com": (dict(com_offset=(math.inf, 0.0, 0.0)), "com_offset"),
    "com wrong shape": (dict(com_offset=(0.0, 0.0)), "com_offset"),
    "name not a string": (dict(name=3), "name"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_bad_input_raises_value_error_naming_the_field(case) -> None:
    changes, field = BAD_INPUTS[case]
    kwargs = dict(vertices=CUBE, length=0.04, mass=0.5) | changes
    with pytest.raises(ValueError, match=field):
        PrismSpec(**kwargs)


def test_clockwise_message_says_how_to_fix_it() -> None:
    with pytest.raises(ValueError, match=r"give them counter-clockwise in \(y, z\)"):
        PrismSpec(CUBE[::-1], length=0.04, mass=0.5)


def test_a_vertex_a_hair_off_another_edge_is_rejected_before_the_scene_is_built() -> None:
    # Simple in exact arithmetic (vertex 1 is 1e-237 m below edge 2-3), but one of its convex
    # pieces has no area and MuJoCo refuses its mesh; found by the property test.
    vertices = ((0.0, -0.0625), (0.0, -1.1271351876151908e-237), (0.0625, 0.0), (-0.0625, 0.0))
    with pytest.raises(ValueError, match=r"vertex 1 lies within .* of edge 2-3"):
        PrismSpec(vertices, length=0.0625, mass=1.0)


def test_an_offset_that_breaks_the_inertia_is_rejected_naming_com_offset() -> None:
    # A long thin slab: moving the COM 4.9 mm of its 5 mm half-thickness off the centroid
    # makes the parallel-axis correction larger than the moment about the thin direction.
    slab = [(-0.005, -0.05), (0.005, -0.05), (0.005, 0.05), (-0.005, 0.05)]
    with pytest.raises(ValueError, match=r"com_offset.*not positive definite"):
        PrismSpec(slab, length=0.001, mass=0.5, com_offset=(0.0, 0.0049, 0.049))


def test_an_offset_that_breaks_the_triangle_inequality_is_rejected_naming_com_offset() -> None:
    # 40 mm cube, I0 = m e^2 / 6 per axis; d = dz along z gives (I0 - m dz^2, I0 - m dz^2, I0),
    # positive for dz < e / sqrt(6) = 16.3 mm but 2 (I0 - m dz^2) < I0 for dz > e / sqrt(12).
    with pytest.raises(ValueError, match=r"com_offset.*triangle inequality"):
        PrismSpec(CUBE, length=0.04, mass=0.5, com_offset=(0.0, 0.0, 0.015))
    PrismSpec(CUBE, length=0.04, mass=0.5, com_offset=(0.0, 0.0, 0.011))  # e / sqrt(12) = 11.5


# ---------------------------------------------------------------- property test


@st.composite
def star_shaped_polygons(draw) -> list[tuple[float, float]]:
    """Simple CCW polygons: sorted distinct angles around the origin, radii 5-40 mm."""
    n = draw(st.integers(min_value=3, max_value=12))
    gaps = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    total = sum(gaps)
    # Every angular gap below pi keeps the origin inside and the polygon simple.
    assume(max(gaps) < 0.45 * total)
    start = draw(st.floats(0.0, 2 * math.pi))
    radii = draw(st.lists(st.floats(0.005, 0.04), min_size=n, max_size=n))
    angles = start + np.cumsum([0.0, *gaps[:-1]]) / total * (2 * math.pi)
    return [(r * math.cos(t), r * math.sin(t)) for r, t in zip(radii, angles, strict=True)]


@settings(max_examples=60, deadline=None)
@given(star_shaped_polygons(), st.floats(0.01, 0.1), st.floats(0.1, 1.0))
def test_random_star_shaped_prisms_are_tiled_and_physical(vertices, length, mass) -> None:
    spec = PrismSpec(vertices, length=length, mass=mass)
    assert_pieces_tile(spec, spec.convex_pieces())
    moments = np.linalg.eigvalsh(spec.inertia)
    assert moments[0] > 0
    assert moments[0] + moments[1] >= moments[2] * (1 - 1e-12)
    assert len(spec.faces) == len(spec.hull_vertices)
    assert spec.polygon.area == pytest.approx(spec.area, rel=1e-12)
