"""The simulated hand and object: one model, one data, and the index arrays to read them fast.

:class:`HandSim` is what the environments and the demo step. It compiles the scene for a prism
once, looks every name up once (joints, actuators, sites, geoms: the names of
:mod:`palm_roll_env.constants`), and from then on reads and writes MuJoCo's arrays through
precomputed index arrays only, so that nothing in the step path spells a name.

The environments read the state several times per step (contacts for the reward, the success
test and the task's failure test, say). Between :meth:`HandSim.begin_readout` and
:meth:`HandSim.end_readout` the object's contacts are worked out once and reused; outside such
a bracket every call reads MuJoCo's data afresh. The readings of one step work on the few
numbers they need as Python floats (a handful of contacts, a 3x3 rotation), which costs less
than NumPy calls on such small arrays; they agree with the matrix formulas to rounding.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import cast

import mujoco
import numpy as np
from numpy.typing import NDArray

from palm_roll_env.constants import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    HAND_ACTUATORS,
    HAND_JOINTS,
    OBJECT_BODY,
    OBJECT_JOINT,
    PALM_GEOM,
    PALM_SITE,
    PALM_SURFACE_TOLERANCE,
)
from palm_roll_env.poses import object_pose_on_palm, pose_to_qpos
from palm_roll_env.prism import PrismSpec
from palm_roll_env.rendering import OffscreenRenderer, camera_index
from palm_roll_env.scene import ShapeVariation, build_model

__all__ = ["ContactSummary", "Frames", "HandSim"]


#: The palm's and the object's world frames as Python floats, as :meth:`HandSim.frames` reads
#: them: (palm rotation, palm position, object rotation, object position), each rotation the
#: 9 entries of the 3x3 matrix, row by row.
Frames = tuple[list[float], list[float], list[float], list[float]]
#: The object's contacts, as :meth:`HandSim.contact_summary` reads them: (contacts with the
#: hand, touches the table, touches the floor, held by a finger or the thumb).
ContactSummary = tuple[int, bool, bool, bool]


def as_index(ids: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """``ids`` as a slice when they are consecutive (a view, not a copy, when indexing)."""
    ids = np.asarray(ids, dtype=np.intp)
    if ids.size and np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size)):
        return slice(int(ids[0]), int(ids[0]) + int(ids.size))
    return ids


def _below_palm_plane(
    model: mujoco.MjModel, geom: int, site: int, touching: NDArray[np.intp]
) -> bool:
    """Whether ``geom`` is a box on the body of the palm's ``site`` all of whose corners lie at
    or below the palm plane (hand y <= 0, the site's frame), and which makes contacts with the
    ``touching`` geoms only where they overlap (no contact margin, no explicit pairs)."""
    if (
        int(model.geom_type[geom]) != int(mujoco.mjtGeom.mjGEOM_BOX)
        or model.geom_margin[geom] != 0.0
        or np.any(model.geom_margin[touching] != 0.0)
        or model.npair != 0
        or (model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_OVERRIDE) and model.opt.o_margin)
        or model.site_bodyid[site] != model.geom_bodyid[geom]
    ):
        return False
    geom_rot, site_rot = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(geom_rot, model.geom_quat[geom])
    mujoco.mju_quat2Mat(site_rot, model.site_quat[site])
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    corners = model.geom_pos[geom] + (signs * model.geom_size[geom]) @ geom_rot.reshape(3, 3).T
    in_hand = (corners - model.site_pos[site]) @ site_rot.reshape(3, 3)
    return bool(np.all(in_hand[:, 1] <= 1e-9))


def _read_only(view: NDArray[np.float64]) -> NDArray[np.float64]:
    """A read-only view of ``view`` (which itself stays writable)."""
    out = view.view()
    out.flags.writeable = False
    return out


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: tuple[str, ...]) -> NDArray[np.intp]:
    ids = np.array([mujoco.mj_name2id(model, kind, name) for name in names], dtype=np.intp)
    missing = [name for name, i in zip(names, ids, strict=True) if i < 0]
    if missing:
        raise ValueError(f"the model lacks {kind.name[6:].lower()}s named {missing}")
    return ids


class HandSim:
    """The hand, its arm mount, the table and one prism, compiled and ready to step.

    Args:
        prism: The simulated object.
        variation: Departures of the simulated object from the ideal prism (Fig. 8).

    Attributes:
        model, data: MuJoCo's model and data.
        prism: The simulated object.
        actuator_ids: Actuators in the order arm mount (6) then hand (20), as in
            :data:`~palm_roll_env.constants.ARM_ACTUATORS` and ``HAND_ACTUATORS``.
        arm_qpos, hand_qpos, hand_qvel: qpos/qvel addresses of the mount and hand joints.
    """

    def __init__(self, prism: PrismSpec, variation: ShapeVariation | None = None) -> None:
        #: Inside a readout bracket: the contact summary and contacts worked out so far.
        self._reading = False
        self._summary: ContactSummary | None = None
        self._contacts: tuple[NDArray[np.intp], NDArray[np.float64]] | None = None
        self._frames: Frames | None = None
        self.prism = prism
        self.variation = variation or ShapeVariation()
        self.model = build_model(prism, self.variation)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.actuator_ids = _ids(m, mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_ACTUATORS + HAND_ACTUATORS)
        arm_joints = _ids(m, mujoco.mjtObj.mjOBJ_JOINT, ARM_JOINTS)
        hand_joints = _ids(m, mujoco.mjtObj.mjOBJ_JOINT, HAND_JOINTS)
        self.arm_qpos = m.jnt_qposadr[arm_joints]
        self.arm_qvel = m.jnt_dofadr[arm_joints]
        self.hand_qpos = m.jnt_qposadr[hand_joints]
        self.hand_qvel = m.jnt_dofadr[hand_joints]
        self.palm_site = int(_ids(m, mujoco.mjtObj.mjOBJ_SITE, (PALM_SITE,))[0])
        self.palm_geom = int(_ids(m, mujoco.mjtObj.mjOBJ_GEOM, (PALM_GEOM,))[0])
        self.object_body = int(_ids(m, mujoco.mjtObj.mjOBJ_BODY, (OBJECT_BODY,))[0])
        object_joint = int(_ids(m, mujoco.mjtObj.mjOBJ_JOINT, (OBJECT_JOINT,))[0])
        self.object_qpos = int(m.jnt_qposadr[object_joint])
        self.object_qvel = int(m.jnt_dofadr[object_joint])
        self.object_geoms = np.flatnonzero(m.geom_bodyid == self.object_body)
        #: The geoms whose sliding friction is the object's: its own and the palm's box, which
        #: takes the object's contacts with the palm (palm_roll_env.scene).
        self.object_friction_geoms = np.append(self.object_geoms, self.palm_geom)
        self._is_object_geom = np.zeros(m.ngeom, dtype=bool)
        self._is_object_geom[self.object_geoms] = True
        # Geoms welded to the world (the floor, the table's body) are the environment.
        static = m.body_weldid[m.geom_bodyid] == 0
        planes = m.geom_type == int(mujoco.mjtGeom.mjGEOM_PLANE)
        self._is_floor_geom = static & planes
        self._is_table_geom = static & ~planes
        self._is_hand_geom = ~static & ~self._is_object_geom
        # The same classes as plain sets, for the few contacts of one step.
        self._object_geom_set = frozenset(self.object_geoms.tolist())
        self._hand_geom_set = frozenset(np.flatnonzero(self._is_hand_geom).tolist())
        self._table_geom_set = frozenset(np.flatnonzero(self._is_table_geom).tolist())
        self._floor_geom_set = frozenset(np.flatnonzero(self._is_floor_geom).tolist())
        #: The hand geom whose contacts need no height test for "held" (-1: none): the palm's
        #: box, if it lies below the palm plane and touches without margin.
        flat = _below_palm_plane(m, self.palm_geom, self.palm_site, self.object_geoms)
        self._flat_palm_geom = self.palm_geom if flat else -1
        self.ctrl_low = m.actuator_ctrlrange[self.actuator_ids, 0].copy()
        self.ctrl_high = m.actuator_ctrlrange[self.actuator_ids, 1].copy()
        #: Control vector of the palm-up home pose (every joint target at 0, within range).
        self.home_ctrl = np.clip(0.0, self.ctrl_low, self.ctrl_high)
        self._renderer: OffscreenRenderer | None = None
        # Views into MuJoCo's arrays: they follow the state and live as long as self.data.
        d = self.data
        self._palm_pos = d.site_xpos[self.palm_site]
        self._palm_rot = d.site_xmat[self.palm_site].reshape(3, 3)
        self._palm_rot_t = self._palm_rot.T
        self._object_pos = d.xpos[self.object_body]
        self._object_rot = d.xmat[self.object_body].reshape(3, 3)
        self._object_com = d.xipos[self.object_body]
        #: The orientations as flat 9-vectors (tolist gives the 9 floats row by row).
        self._palm_xmat = d.site_xmat[self.palm_site]
        self._object_xmat = d.xmat[self.object_body]
        body = self.object_body
        if m.body_rootid[body] != body or np.any(m.body_parentid[body + 1 :] == body):
            raise RuntimeError("the scene's object must be a root body without children")
        # Read-only views for the public properties.
        self._object_quat_view = _read_only(d.xquat[body])
        self._object_cvel_view = _read_only(d.cvel[body])
        self._object_com_view = _read_only(self._object_com)
        self._palm_pos_view = _read_only(self._palm_pos)
        self._object_pos_view = _read_only(self._object_pos)
        #: MuJoCo's contact list of this data: the bindings hold one for the data's lifetime
        #: (``d.contact is d.contact``) and its fields follow ncon, so it is looked up once.
        self._contact_list = d.contact
        self._body_type = int(mujoco.mjtObj.mjOBJ_BODY)
        self._velocity_order = np.array([3, 4, 5, 0, 1, 2], dtype=np.intp)

    # --- the simulated object -------------------------------------------------------------
    @property
    def prism(self) -> PrismSpec:
        """The simulated object."""
        return self._prism

    @prism.setter
    def prism(self, prism: PrismSpec) -> None:
        self._prism = prism
        #: Outward face normals in the object frame, rolling order (for resting_face).
        self._normals = np.array([[0.0, f.normal[0], f.normal[1]] for f in prism.faces])
        self._normal_rows = [(float(f.normal[0]), float(f.normal[1])) for f in prism.faces]

    # --- a readout of one state -----------------------------------------------------------
    def begin_readout(self) -> None:
        """Reuse what is worked out from the state until :meth:`end_readout` (same state)."""
        self._reading = True
        self._summary = self._contacts = self._frames = None

    def end_readout(self) -> None:
        """Read MuJoCo's data afresh again at every call."""
        self._reading = False
        self._summary = self._contacts = self._frames = None

    def frames(self) -> Frames:
        """The palm's and the object's orientation (9 entries, row by row) and position, as
        floats. Read once per readout bracket (the step's readings all start from them),
        afresh outside one."""
        found = self._frames
        if found is None:
            found = (
                self._palm_xmat.tolist(),
                self._palm_pos.tolist(),
                self._object_xmat.tolist(),
                self._object_pos.tolist(),
            )
            if self._reading:
                self._frames = found
        return found

    def _state_changed(self) -> None:
        self._summary = self._contacts = self._frames = None

    # --- state --------------------------------------------------------------------------
    def reset_palm_up(self) -> None:
        """Reset to the palm-up home pose with the actuators holding it."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[self.actuator_ids] = self.home_ctrl
        mujoco.mj_forward(self.model, self.data)
        self._state_changed()

    def pose_arm(self, targets: NDArray[np.float64]) -> None:
        """Put the arm mount at ``targets`` (one value per ARM_JOINTS entry) and hold it there.

        Sets the joint positions and the mount actuators' targets alike, with zero velocity,
        so that the hand starts at rest in that pose.
        """
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (len(ARM_JOINTS),):
            raise ValueError(
                f"arm targets have shape {targets.shape}; give {len(ARM_JOINTS)} values, "
                f"one per joint of {ARM_JOINTS}"
            )
        self.data.qpos[self.arm_qpos] = targets
        self.data.qvel[self.arm_qvel] = 0.0
        self.data.ctrl[self.actuator_ids[: len(ARM_JOINTS)]] = targets
        mujoco.mj_forward(self.model, self.data)
        self._state_changed()

    def place_on_palm(
        self,
        face: int,
        spot: tuple[float, float] = (0.0, 0.0),
        clearance: float = 0.0,
        yaw: float = 0.0,
    ) -> None:
        """Put the object at rest on ``face`` above ``spot`` (hand-frame x, z) of the palm.

        ``yaw`` turns it about the palm normal (rad); see :func:`object_pose_on_palm`.
        """
        pos, rot = object_pose_on_palm(
            self.prism, face, *self.palm_pose(), spot=spot, clearance=clearance, yaw=yaw
        )
        self.set_object_pose(pos, rot)

    def set_object_pose(self, pos: NDArray[np.float64], rot: NDArray[np.float64]) -> None:
        """Set the object's world pose and zero its velocity."""
        self.data.qpos[self.object_qpos : self.object_qpos + 7] = pose_to_qpos(pos, rot)
        self.data.qvel[self.object_qvel : self.object_qvel + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._state_changed()

    def step(self, nstep: int = 1) -> None:
        """Advance the physics ``nstep`` timesteps (one call into MuJoCo, no Python per step)."""
        mujoco.mj_step(self.model, self.data, nstep)
        self._state_changed()

    # --- reading ------------------------------------------------------------------------
    @property
    def palm_position(self) -> NDArray[np.float64]:
        """World position (3,) of the hand frame's origin: a read-only view that follows the
        state."""
        return self._palm_pos_view

    @property
    def object_position(self) -> NDArray[np.float64]:
        """World position (3,) of the object frame's origin: a read-only view."""
        return self._object_pos_view

    @property
    def object_quat(self) -> NDArray[np.float64]:
        """MuJoCo's world orientation (4,) of the object, quaternion (w, x, y, z), from which
        its rotation matrix is made: a read-only view."""
        return self._object_quat_view

    @property
    def object_com(self) -> NDArray[np.float64]:
        """World position (3,) of the object's centre of mass: a read-only view."""
        return self._object_com_view

    @property
    def object_cvel(self) -> NDArray[np.float64]:
        """MuJoCo's velocity (6,) of the object, angular then linear, at its centre of mass: a
        read-only view.

        MuJoCo expresses ``cvel`` at the centre of mass of the body's subtree; the object is a
        body of its own (a free joint, no children), so that is its own centre of mass (to
        rounding, ~1e-17 m), and this is what ``mj_objectVelocity`` gives for it (to ~1e-15),
        without a call into the bindings. :meth:`object_velocity` is that call.
        """
        return self._object_cvel_view

    def palm_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position and 3x3 orientation of the hand frame."""
        return (
            self.data.site_xpos[self.palm_site].copy(),
            self.data.site_xmat[self.palm_site].reshape(3, 3).copy(),
        )

    def object_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position and 3x3 orientation of the object frame."""
        return (
            self.data.xpos[self.object_body].copy(),
            self.data.xmat[self.object_body].reshape(3, 3).copy(),
        )

    def palm_pose_view(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`palm_pose` as views into MuJoCo's data: no copies, do not write to them."""
        return self._palm_pos, self._palm_rot

    def object_pose_view(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`object_pose` as views into MuJoCo's data: no copies, do not write to them."""
        return self._object_pos, self._object_rot

    def com_in_hand(self) -> NDArray[np.float64]:
        """The object's centre of mass in the hand frame."""
        return self._palm_rot_t @ (self._object_com - self._palm_pos)

    def com_distance(self) -> float:
        """Distance (m) of the object's centre of mass from the palm centre (``|com_in_hand|``)."""
        return math.dist(self._object_com.tolist(), self.frames()[1])

    def object_rot_in_hand(self) -> NDArray[np.float64]:
        """Orientation of the object frame in the hand frame."""
        return self._palm_rot_t @ self._object_rot

    def resting_face(self) -> int:
        """The face of the object that points most nearly into the palm.

        See :func:`palm_roll_env.poses.resting_face`; the face normals are kept per prism. Face
        f's outward normal (0, ny, nz) in the object frame has the hand-y component
        ``ny u1 + nz u2`` with ``u = R_object^T n_palm``; the first face with the least wins.
        """
        palm, _, obj, _ = self.frames()
        _, o01, o02, _, o11, o12, _, o21, o22 = obj
        n0, n1, n2 = palm[1], palm[4], palm[7]  # hand +y: the palm rotation's second column
        u1 = o01 * n0 + o11 * n1 + o21 * n2
        u2 = o02 * n0 + o12 * n1 + o22 * n2
        best, lowest = 0, math.inf
        for face, (ny, nz) in enumerate(self._normal_rows):
            down = ny * u1 + nz * u2
            if down < lowest:
                best, lowest = face, down
        return best

    def object_velocity(self) -> NDArray[np.float64]:
        """World linear velocity of the object's centre of mass and its angular velocity."""
        out = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, self._body_type, self.object_body, out, 0)
        return out[self._velocity_order]

    def _object_contacts(self) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Other geoms touching the object, and the signed distances of those contacts."""
        if self._reading:
            found = self._contacts
            if found is None:
                found = self._contacts = self._read_object_contacts()
            return found
        return self._read_object_contacts()

    def _read_object_contacts(self) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        contact = self._contact_list  # its fields have ncon rows
        geoms = contact.geom
        mine = self._is_object_geom[geoms]
        touching = mine[:, 0] ^ mine[:, 1]
        other = np.where(mine[:, 0], geoms[:, 1], geoms[:, 0])[touching]
        return other, contact.dist[touching]

    def contact_summary(self) -> ContactSummary:
        """The object's contacts with the hand, the table and the floor, and whether it is held.

        Read once per readout bracket, afresh outside one. Held: some hand contact lies more
        than :data:`PALM_SURFACE_TOLERANCE` above the palm plane (hand y), i.e. a finger or
        the thumb touches it from the side or from above. A contact with the scene's palm box
        is never that high: it lies where the two geoms overlap, so at most its penetration
        depth (well under a millimetre) above the box, whose top face is the palm plane. Only
        the other hand contacts are read for their height (all of them, should the box not lie
        below the plane: see _below_palm_plane).
        """
        found = self._summary
        if found is not None:
            return found
        count = 0
        raised: list[int] = []  # hand contacts that may lie above the palm plane
        flat_palm = self._flat_palm_geom
        table = floor = False
        # The contact list has ncon rows (none: an empty scan; asking for ncon first would
        # cost one more call into the bindings).
        contact = self._contact_list
        mine = self._object_geom_set
        hand_geoms, table_geoms = self._hand_geom_set, self._table_geom_set
        for i, (g1, g2) in enumerate(contact.geom.tolist()):
            if g1 in mine:
                if g2 in mine:
                    continue
                other = g2
            elif g2 in mine:
                other = g1
            else:
                continue
            if other in hand_geoms:
                count += 1
                if other != flat_palm:
                    raised.append(i)
            elif other in table_geoms:
                table = True
            elif other in self._floor_geom_set:
                floor = True
        held = False
        if raised:
            # Height of each hand contact above the palm plane: (p - palm) . n_palm.
            palm, (x, y, z), _, _ = self.frames()
            n0, n1, n2 = palm[1], palm[4], palm[7]  # hand +y: the rotation's second column
            points = contact.pos.tolist()
            for i in raised:
                p0, p1, p2 = points[i]
                if (p0 - x) * n0 + (p1 - y) * n1 + (p2 - z) * n2 > PALM_SURFACE_TOLERANCE:
                    held = True
                    break
        summary = (count, table, floor, held)
        if self._reading:
            self._summary = summary
        return summary

    def hand_contact_count(self) -> int:
        """Number of contacts between the object and the hand (palm or fingers)."""
        return self.contact_summary()[0]

    def object_touches_world(self) -> tuple[bool, bool]:
        """Whether the object touches (the table, the floor)."""
        _, table, floor, _ = self.contact_summary()
        return table, floor

    def object_touches_palm(self) -> bool:
        """Whether any contact joins the object and the palm's collision box."""
        other, dist = self._object_contacts()
        return bool(np.any((other == self.palm_geom) & (dist <= 1e-4)))

    def object_penetration(self) -> float:
        """Deepest penetration (m, >= 0) of the object into anything it touches."""
        _, dist = self._object_contacts()
        return float(max(0.0, -dist.min())) if dist.size else 0.0

    def warning_count(self) -> int:
        """How many MuJoCo warnings were raised since the last reset."""
        return int(sum(w.number for w in self.data.warning))

    # --- pictures -----------------------------------------------------------------------
    def renderer(self, width: int = 640, height: int = 480) -> OffscreenRenderer:
        """The offscreen renderer of this model at ``width`` x ``height`` (made on first use,
        remade when the size changes)."""
        current = self._renderer
        if current is None or (current.width, current.height) != (width, height):
            self.close()
            current = self._renderer = OffscreenRenderer(self.model, width, height)
        return current

    def render(self, camera: str | int, width: int = 640, height: int = 480) -> NDArray[np.uint8]:
        """An RGB image (height, width, 3) from the camera of that name or index."""
        index = camera_index(self.model, camera, None, "") if isinstance(camera, str) else camera
        rgb, _ = self.renderer(width, height).render(self.data, index)
        return cast(NDArray[np.uint8], rgb)

    def save_picture(self, path: Path, cameras: tuple[str, ...] = ("side", "overview")) -> None:
        """Write the named cameras' views side by side to a PNG file."""
        from PIL import Image

        frames = [self.render(camera) for camera in cameras]
        Image.fromarray(np.concatenate(frames, axis=1)).save(path)

    def close(self) -> None:
        """Free the renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
