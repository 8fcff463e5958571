"""Scene building with :class:`mujoco.MjSpec`: hand + arm mount + table + one prism.

:func:`build_spec` loads ``assets/scene.xml`` (the hand of ``assets/shadow_hand.xml``, its arm
mount, the table, lights and cameras) and adds the object described by a
:class:`~palm_roll_env.prism.PrismSpec` as a free body named
:data:`~palm_roll_env.constants.OBJECT_BODY`:

* its mass, centre of mass and full inertia tensor come from the spec (explicit inertial), not
  from the geoms, so that a centre-of-mass offset is simulated as specified;
* its collision shape is one convex mesh per convex piece of the cross-section
  (:meth:`PrismSpec.convex_pieces`): MuJoCo collides a mesh as its convex hull, so a
  non-convex prism (the star) built from one mesh would be touched on its hull, not its shape;
* its geoms have contact ``priority`` 1, so the object's friction coefficient and contact
  softness are the ones used in every contact with the hand and the table (MuJoCo otherwise
  takes the larger friction of the two);
* its contacts have sliding and torsional friction (``condim`` 4): fingertips are soft pads
  whose contact patch resists a spin about the contact normal, and without it a pinch on two
  points lets the held object swing freely about the line through them (MuJoCo's default
  condim 3 has sliding friction only). The palm's box keeps condim 3 for its contacts with
  the object (its ``priority`` 2 with the object's friction and softness, which the
  environments keep equal to the object's): the paper's roll on the palm has no torsional
  friction, and giving the palm's contacts one cost the palm grid's cell at the friction bound
  (docs/notes/full_expert.md);
* its contacts are stiffer than MuJoCo's default (``solref`` time constant 5 ms instead of
  20 ms): a 40 mm cube dropped 5 mm onto the palm then sinks in by about 0.5 mm instead of
  2.2 mm, and rests on a face 0.01 mm deep instead of 0.16 mm (1 kg), closer to the rigid
  impacts of the paper's energy model. (An edge that carries the whole cube still sinks
  0.5-1.8 mm; MuJoCo's contacts stay soft.)

:class:`ShapeVariation` holds the paper's relaxed assumptions (Fig. 8): rough faces, made of
small seeded bumps on the joining faces, and slightly non-parallel end faces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from palm_roll_env.assets import SCENE_XML, asset_path
from palm_roll_env.constants import OBJECT_BODY, OBJECT_JOINT, PALM_GEOM
from palm_roll_env.prism import PrismSpec

__all__ = ["ShapeVariation", "build_model", "build_spec"]

#: The object's friction vector is (sliding, torsional, rolling); these are the last two.
_TORSIONAL_FRICTION = 0.005
_ROLLING_FRICTION = 0.0001
#: The object's contact dimensionality: sliding and torsional friction (the rolling
#: coefficient stays inactive; condim 6 would add it).
_OBJECT_CONDIM = 4
#: The palm box's: sliding friction only (module docstring).
_PALM_CONDIM = 3
#: Contact time constant (s) and damping ratio of the object's contacts.
_OBJECT_SOLREF = (0.005, 1.0)
#: Largest accepted bump height for rough faces (m).
_MAX_ROUGHNESS = 0.005


@dataclass(frozen=True)
class ShapeVariation:
    """Ways in which the simulated object departs from the ideal prism (paper Fig. 8).

    Attributes:
        rough_faces: Height (m) of the bumps that make the joining faces rough; 0 keeps them
            smooth. Each joining face carries ``bumps_per_face`` spherical bumps at seeded
            random places, protruding by up to this height. At most 5 mm.
        bumps_per_face: Bumps on each joining face when ``rough_faces`` > 0.
        end_tilt: Angle (rad) by which the +x end face is tilted about the object's y axis, so
            that the joining edges are no longer all of one length (Fig. 8a). Below 0.5.
        seed: Seed of the bump placement.
    """

    rough_faces: float = 0.0
    bumps_per_face: int = 4
    end_tilt: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rough_faces) and 0.0 <= self.rough_faces <= _MAX_ROUGHNESS):
            raise ValueError(
                f"rough_faces={self.rough_faces!r} is not allowed; give a bump height in "
                f"[0, {_MAX_ROUGHNESS}] m"
            )
        if int(self.bumps_per_face) != self.bumps_per_face or self.bumps_per_face < 1:
            raise ValueError(
                f"bumps_per_face={self.bumps_per_face!r} is not allowed; give an integer >= 1"
            )
        if not (math.isfinite(self.end_tilt) and abs(self.end_tilt) < 0.5):
            raise ValueError(
                f"end_tilt={self.end_tilt!r} is not allowed; give an angle in (-0.5, 0.5) rad"
            )

    @property
    def is_ideal(self) -> bool:
        """True when the object is the ideal prism of its spec."""
        return self.rough_faces == 0.0 and self.end_tilt == 0.0


def build_spec(prism: PrismSpec, variation: ShapeVariation | None = None) -> mujoco.MjSpec:
    """The scene of ``assets/scene.xml`` with ``prism`` added as a free body.

    The object body starts at the world origin; environments place it by setting the free
    joint's ``qpos``.

    Args:
        prism: The object.
        variation: Departures from the ideal prism; None is the ideal prism.

    Returns:
        An uncompiled spec; :func:`build_model` compiles it.
    """
    variation = variation or ShapeVariation()
    spec = mujoco.MjSpec.from_file(str(asset_path(SCENE_XML)))
    body = spec.worldbody.add_body(name=OBJECT_BODY)
    # Not a "simple" body: environments move its centre of mass (domain randomisation), and
    # MuJoCo's constants must then stay recomputable (mj_setConst).
    body.simple = 0
    body.add_freejoint(name=OBJECT_JOINT)
    body.mass = prism.mass
    body.ipos = prism.com
    inertia = prism.inertia
    body.fullinertia = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    body.explicitinertial = True
    friction = [prism.friction, _TORSIONAL_FRICTION, _ROLLING_FRICTION]
    for index, piece in enumerate(prism.convex_pieces()):
        vertices = prism.mesh_of_piece(piece, end_tilt=variation.end_tilt)
        mesh = spec.add_mesh(name=f"{OBJECT_BODY}_piece{index}")
        mesh.uservert = np.asarray(vertices, dtype=float).ravel().tolist()
        geom = body.add_geom(
            name=f"{OBJECT_BODY}_piece{index}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh.name,
            friction=friction,
            priority=1,
            condim=_OBJECT_CONDIM,
            solref=list(_OBJECT_SOLREF),
            density=0.0,
            rgba=[0.85, 0.45, 0.15, 1.0],
        )
        geom.group = 0
    if variation.rough_faces > 0.0:
        _add_bumps(body, prism, variation, friction)
    _palm_takes_object_contacts(spec, friction)
    _add_orientation_marker(body, prism)
    return spec


def _palm_takes_object_contacts(spec: mujoco.MjSpec, friction: list[float]) -> None:
    """Give the palm's box the object's friction and softness and a higher ``priority``, so
    that the object's contacts with the palm keep condim 3 while those with the rest of the
    hand take the object's condim 4."""
    palm = spec.geom(PALM_GEOM)
    palm.priority = 2
    palm.condim = _PALM_CONDIM
    palm.friction = list(friction)
    palm.solref = list(_OBJECT_SOLREF)


def _add_orientation_marker(body: mujoco.MjsBody, prism: PrismSpec) -> None:
    """Visual-only stripes on both end faces along the object's +z axis.

    The arrow of the paper's figures: it makes the object's orientation readable in pictures
    from either side. It has no mass and takes part in no contact.
    """
    hull = prism.hull_vertices
    centre = prism.com[1:]
    extent = 0.35 * float(np.min(np.linalg.norm(hull - centre, axis=1)))
    for side in (1.0, -1.0):
        body.add_geom(
            name=f"{OBJECT_BODY}_marker{'+' if side > 0 else '-'}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.0005, 0.1 * extent + 0.0005, extent],
            pos=[side * (prism.length / 2.0 + 0.0005), float(centre[0]), float(centre[1]) + extent],
            contype=0,
            conaffinity=0,
            density=0.0,
            rgba=[0.1, 0.1, 0.9, 1.0],
        )


def _add_bumps(
    body: mujoco.MjsBody, prism: PrismSpec, variation: ShapeVariation, friction: list[float]
) -> None:
    """Spherical bumps on the joining faces (the hull edges extruded along x)."""
    rng = np.random.default_rng(variation.seed)
    half = prism.length / 2.0
    for face in prism.faces:
        radius = min(0.25 * face.length, 0.004)
        for bump in range(variation.bumps_per_face):
            along = rng.uniform(0.15, 0.85)
            height = rng.uniform(0.5, 1.0) * variation.rough_faces
            point = face.r0 + along * (face.r1 - face.r0)
            # Centre inside the face so that the sphere protrudes by `height` beyond it.
            centre_yz = point + (height - radius) * face.normal
            x = rng.uniform(-0.8 * half, 0.8 * half)
            body.add_geom(
                name=f"{OBJECT_BODY}_bump{face.index}_{bump}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[radius, 0.0, 0.0],
                pos=[x, float(centre_yz[0]), float(centre_yz[1])],
                friction=friction,
                priority=1,
                condim=_OBJECT_CONDIM,
                solref=list(_OBJECT_SOLREF),
                density=0.0,
                rgba=[0.6, 0.3, 0.1, 1.0],
            )


def build_model(prism: PrismSpec, variation: ShapeVariation | None = None) -> mujoco.MjModel:
    """Compile the scene of :func:`build_spec` into a model.

    Raises:
        ValueError: MuJoCo rejected the scene; the message carries MuJoCo's reason.
    """
    spec = build_spec(prism, variation)
    try:
        return spec.compile()
    except Exception as error:  # MuJoCo raises a bare ValueError or RuntimeError
        name = prism.name or "the prism"
        raise ValueError(f"could not build the scene for {name}: {error}") from error
