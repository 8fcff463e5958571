"""Scene building: the object's body, its convex pieces and the relaxed-assumption options."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import OBJECT_BODY, PALM_GEOM
from palm_roll_env.scene import ShapeVariation, build_model


def _object_geoms(model: mujoco.MjModel, kind: mujoco.mjtGeom) -> list[int]:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and int(model.geom_type[g]) == int(kind)
    ]


def test_the_object_carries_the_mass_properties_of_its_spec() -> None:
    prism = get_prism("cube_offset_com")
    model = build_model(prism)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    assert model.body_mass[body] == pytest.approx(prism.mass)
    np.testing.assert_allclose(model.body_ipos[body], prism.com, atol=1e-12)
    moments, _ = prism.principal_inertia()
    np.testing.assert_allclose(np.sort(model.body_inertia[body]), np.sort(moments), rtol=1e-9)


def test_the_object_has_torsional_friction_but_its_contacts_with_the_palm_do_not() -> None:
    # The priority-1 object's condim (4: sliding and torsional) governs its contacts with the
    # fingers; the priority-2 palm box, with the object's friction and softness, keeps the
    # palm's contacts at condim 3 (sliding only: the paper's roll on the palm).
    prism = get_prism("star")
    model = build_model(prism, ShapeVariation(rough_faces=0.001))
    pieces = _object_geoms(model, mujoco.mjtGeom.mjGEOM_MESH)
    bumps = _object_geoms(model, mujoco.mjtGeom.mjGEOM_SPHERE)
    palm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, PALM_GEOM)
    for g in pieces + bumps:
        assert (int(model.geom_condim[g]), int(model.geom_priority[g])) == (4, 1)
    assert (int(model.geom_condim[palm]), int(model.geom_priority[palm])) == (3, 2)
    np.testing.assert_array_equal(model.geom_friction[palm], model.geom_friction[pieces[0]])
    np.testing.assert_array_equal(model.geom_solref[palm], model.geom_solref[pieces[0]])
    assert model.geom_friction[palm][0] == prism.friction


def test_a_non_convex_prism_is_built_from_one_mesh_per_convex_piece() -> None:
    prism = get_prism("star")
    model = build_model(prism)
    meshes = _object_geoms(model, mujoco.mjtGeom.mjGEOM_MESH)
    assert len(meshes) == len(prism.convex_pieces()) > 1


def test_rough_faces_add_seeded_bumps_that_protrude_from_the_faces() -> None:
    prism = get_prism("cube")
    variation = ShapeVariation(rough_faces=0.001, bumps_per_face=3, seed=4)
    model = build_model(prism, variation)
    bumps = _object_geoms(model, mujoco.mjtGeom.mjGEOM_SPHERE)
    assert len(bumps) == 3 * prism.n_faces
    again = build_model(prism, variation)
    np.testing.assert_array_equal(model.geom_pos[bumps], again.geom_pos[bumps])
    # Every bump reaches beyond the face it sits on by at most the roughness.
    for g in bumps:
        centre, radius = model.geom_pos[g][1:], model.geom_size[g][0]
        reach = max(float(centre @ f.normal - f.r0 @ f.normal) + radius for f in prism.faces)
        assert 0.0 < reach <= 0.001 + 1e-12


def test_non_parallel_ends_tilt_the_plus_x_end_face() -> None:
    prism = get_prism("cube")
    model = build_model(prism, ShapeVariation(end_tilt=0.1))
    geom = _object_geoms(model, mujoco.mjtGeom.mjGEOM_MESH)[0]
    mesh = model.geom_dataid[geom]
    start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    # MuJoCo stores mesh vertices in the mesh's own frame; bring them into the object frame.
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom])
    vertices = model.mesh_vert[start : start + count] @ rot.reshape(3, 3).T + model.geom_pos[geom]
    plus_end = vertices[vertices[:, 0] > 0]
    assert np.ptp(plus_end[:, 0]) == pytest.approx(prism.length * np.tan(0.1), rel=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"rough_faces": -0.001}, "rough_faces"),
        ({"rough_faces": 0.01}, "rough_faces"),
        ({"rough_faces": float("nan")}, "rough_faces"),
        ({"bumps_per_face": 0}, "bumps_per_face"),
        ({"end_tilt": 0.6}, "end_tilt"),
        ({"end_tilt": float("inf")}, "end_tilt"),
    ],
)
def test_bad_shape_variations_raise_value_errors_naming_the_field(
    kwargs: dict[str, float], field: str
) -> None:
    with pytest.raises(ValueError, match=field):
        ShapeVariation(**kwargs)
