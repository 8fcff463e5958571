"""The robot's own kinematics: a private MuJoCo model of the hand on its arm mount.

The expert policy never reads the simulator of an environment. It knows the robot, though:
:class:`HandKinematics` loads ``assets/shadow_hand.xml`` into a model of its own, sets its joint
positions from the *observed* encoder readings, and gives fingertip positions, Jacobians, a
damped least-squares inverse kinematics, and the map between actuator targets and actions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from palm_roll_env.assets import asset_path
from palm_roll_env.constants import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    COUPLED_JOINTS,
    FINGERS,
    FINGERTIP_SITES,
    HAND_ACTUATORS,
    HAND_JOINTS,
    PALM_SITE,
)

__all__ = ["HandKinematics", "damped_least_squares_step"]

FloatArray = NDArray[np.float64]

#: The joints each finger's inverse kinematics may move (J1 follows J2 through the coupling).
FINGER_JOINTS: Mapping[str, tuple[str, ...]] = {
    "FF": ("FFJ4", "FFJ3", "FFJ2"),
    "MF": ("MFJ4", "MFJ3", "MFJ2"),
    "RF": ("RFJ4", "RFJ3", "RFJ2"),
    "LF": ("LFJ5", "LFJ4", "LFJ3", "LFJ2"),
    "TH": ("THJ5", "THJ4", "THJ3", "THJ2", "THJ1"),
}


def damped_least_squares_step(
    jacobian: FloatArray, error: FloatArray, damping: float
) -> FloatArray:
    """One damped least-squares step ``dq = J^T (J J^T + lambda^2 I)^-1 e``."""
    jjt = jacobian @ jacobian.T
    return jacobian.T @ np.linalg.solve(jjt + damping**2 * np.eye(len(jjt)), error)


class HandKinematics:
    """Kinematics of the hand and arm mount, from a private copy of the robot model."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(asset_path("shadow_hand.xml")))
        self.data = mujoco.MjData(self.model)
        m = self.model
        joint = mujoco.mjtObj.mjOBJ_JOINT
        self._hand_qpos = np.array(
            [m.jnt_qposadr[mujoco.mj_name2id(m, joint, j)] for j in HAND_JOINTS]
        )
        self._arm_qpos = np.array(
            [m.jnt_qposadr[mujoco.mj_name2id(m, joint, j)] for j in ARM_JOINTS]
        )
        self._dof = {
            j: int(m.jnt_dofadr[mujoco.mj_name2id(m, joint, j)]) for j in ARM_JOINTS + HAND_JOINTS
        }
        self._qadr = {
            j: int(m.jnt_qposadr[mujoco.mj_name2id(m, joint, j)]) for j in ARM_JOINTS + HAND_JOINTS
        }
        self._range = {
            j: m.jnt_range[mujoco.mj_name2id(m, joint, j)].copy() for j in ARM_JOINTS + HAND_JOINTS
        }
        self._followers = {lead: follow for follow, lead in COUPLED_JOINTS}
        self._sites = {
            f: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
            for f, s in zip(FINGERS, FINGERTIP_SITES, strict=True)
        }
        self._palm_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, PALM_SITE)
        actuator = mujoco.mjtObj.mjOBJ_ACTUATOR
        names = ARM_ACTUATORS + HAND_ACTUATORS
        ids = [mujoco.mj_name2id(m, actuator, a) for a in names]
        low, high = m.actuator_ctrlrange[ids, 0], m.actuator_ctrlrange[ids, 1]
        #: Mid and half range of the env's actuators, in the env's action order.
        self.ctrl_mid = 0.5 * (low + high)
        self.ctrl_half = 0.5 * (high - low)
        #: Servo stiffness kp of each actuator, in the env's action order.
        self.kp = m.actuator_gainprm[ids, 0].copy()
        #: The joint each actuator drives (its first joint), in action order.
        self.actuated_joints: tuple[str, ...] = tuple(
            mujoco.mj_id2name(m, joint, int(m.actuator_trnid[i, 0])) for i in ids
        )

    # --- state ---------------------------------------------------------------------------
    def set_joints(self, hand_qpos: FloatArray, arm_qpos: FloatArray) -> None:
        """Set the model's joints to the observed positions and update the kinematics."""
        self.data.qpos[self._hand_qpos] = hand_qpos
        self.data.qpos[self._arm_qpos] = arm_qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def joint_vector(self) -> dict[str, float]:
        """The model's present joint positions by name."""
        return {j: float(self.data.qpos[a]) for j, a in self._qadr.items()}

    def set_named(self, joints: Mapping[str, float]) -> None:
        """Set some joints by name (coupled J1 follow their J2) and update the kinematics."""
        for name, value in joints.items():
            self.data.qpos[self._qadr[name]] = value
            if name in self._followers:
                self.data.qpos[self._qadr[self._followers[name]]] = value
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def tip(self, finger: str) -> FloatArray:
        """World position of a fingertip site."""
        return self.data.site_xpos[self._sites[finger]].copy()

    def palm_pose(self) -> tuple[FloatArray, FloatArray]:
        """World position and orientation of the hand frame."""
        s = self._palm_site
        return self.data.site_xpos[s].copy(), self.data.site_xmat[s].reshape(3, 3).copy()

    def tip_jacobian(self, finger: str, joints: Sequence[str]) -> FloatArray:
        """(3, len(joints)) Jacobian of a fingertip; a J2 column includes its coupled J1."""
        jacp = np.zeros((3, self.model.nv))
        site = self._sites[finger]
        mujoco.mj_jacSite(self.model, self.data, jacp, None, site)
        cols = []
        for j in joints:
            col = jacp[:, self._dof[j]].copy()
            if j in self._followers:
                col += jacp[:, self._dof[self._followers[j]]]
            cols.append(col)
        return np.stack(cols, axis=1)

    # --- inverse kinematics ------------------------------------------------------------
    def solve_ik(
        self,
        targets: Mapping[str, FloatArray],
        joints: Sequence[str],
        start: Mapping[str, float],
        iterations: int = 200,
        damping: float = 0.01,
        posture_weight: float = 0.02,
    ) -> tuple[dict[str, float], float]:
        """Damped least-squares IK: fingertip sites onto world targets, over ``joints``.

        Joints not in ``joints`` keep their present values. A small pull toward ``start``
        keeps the solution near the given posture. Returns the joint values and the largest
        remaining tip error (m).
        """
        q = {j: float(start.get(j, self.data.qpos[self._qadr[j]])) for j in joints}
        fingers = list(targets)
        worst = np.inf
        for _ in range(iterations):
            self.set_named(q)
            errors = np.concatenate([targets[f] - self.tip(f) for f in fingers])
            worst = float(np.max(np.linalg.norm(errors.reshape(-1, 3), axis=1)))
            if worst < 5e-4:
                break
            jac = np.concatenate([self.tip_jacobian(f, joints) for f in fingers])
            q0 = np.array([start.get(j, q[j]) for j in joints])
            qv = np.array([q[j] for j in joints])
            # Augmented system: tip errors and a weak posture term.
            a = np.vstack([jac, posture_weight * np.eye(len(joints))])
            b = np.concatenate([errors, posture_weight * (q0 - qv) * 0.1])
            dq = damped_least_squares_step(a, b, damping)
            for k, j in enumerate(joints):
                low, high = self._range[j]
                q[j] = float(np.clip(q[j] + dq[k], low, high))
        self.set_named(q)
        return q, worst

    # --- actions -------------------------------------------------------------------------
    def action_from_ctrl(self, ctrl: FloatArray) -> NDArray[np.float32]:
        """The full-mode action for actuator targets ``ctrl`` (action order): (ctrl - mid)/half."""
        return np.clip((ctrl - self.ctrl_mid) / self.ctrl_half, -1.0, 1.0).astype(np.float32)

    def ctrl_from_joints(self, joints: Mapping[str, float]) -> FloatArray:
        """Actuator targets (action order) holding the given joint positions."""
        return np.array([joints[j] for j in self.actuated_joints])
