"""Contact Jacobians and the Jacobian-transpose map of Section V (eq. 12).

The fingers exert the contact forces ``f_i`` of eq. 11 through joint torques
``tau_int = sum_i J_i^T f_i`` (eq. 12), ``J_i`` the translational Jacobian of the contact point
``p_i`` held fixed on the finger body that touches the object. This is quasi-static force
control: it neither compensates the fingers' own gravity and dynamics nor adds a feedback on
the realised contact force.

The functions read the kinematics already stored in ``mujoco.MjData``: call
``mujoco.mj_kinematics`` and ``mujoco.mj_comPos`` (or ``mujoco.mj_forward``) after changing
``qpos`` and before asking for a Jacobian.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from palm_roll_env.validation import finite_array

__all__ = [
    "actuated_torques",
    "contact_jacobian",
    "dof_indices",
    "joint_torques",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_ONE_DOF_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def contact_jacobian(
    model: mujoco.MjModel, data: mujoco.MjData, body_id: int, point: ArrayLike
) -> FloatArray:
    """Translational Jacobian ``J`` (``(3, nv)``) of a world point fixed on a body.

    ``J qdot`` is the world velocity of the material point of body ``body_id`` that is at the
    world position ``point`` now (``mujoco.mj_jac``). The kinematics in ``data`` must be
    current (``mj_kinematics`` + ``mj_comPos``, or ``mj_forward``).

    Args:
        model: the MuJoCo model.
        data: its data, with current kinematics.
        body_id: the body the point belongs to (``0 <= body_id < model.nbody``).
        point: world position (3,), m.

    Returns:
        ``J`` (3, nv).
    """
    if not 0 <= int(body_id) < model.nbody:
        raise ValueError(f"body_id must be in [0, {model.nbody}), got {body_id}")
    p = finite_array("point", point, (3,))
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jac(model, data, jacp, None, np.ascontiguousarray(p), int(body_id))
    return jacp


def joint_torques(jacobians: ArrayLike | Sequence[ArrayLike], forces: ArrayLike) -> FloatArray:
    """Eq. 12: generalised forces ``tau_int = sum_i J_i^T f_i`` (``(nv,)``).

    Args:
        jacobians: the ``n`` contact Jacobians, ``(n, 3, nv)`` (or a sequence of ``(3, nv)``).
        forces: the ``n`` contact forces ``f_i`` the fingers apply to the object, ``(n, 3)``
            (e.g. :attr:`controllers.force_distribution.ContactForces.forces`).

    Returns:
        ``tau_int`` (nv,), in the units of ``qfrc`` (N m for hinges, N for slides).
    """
    J = np.asarray(jacobians, dtype=float)
    f = np.asarray(forces, dtype=float)
    if J.ndim != 3 or J.shape[1] != 3:
        raise ValueError(f"jacobians must have shape (n, 3, nv), got {J.shape}")
    if f.shape != (J.shape[0], 3):
        raise ValueError(f"forces must have shape ({J.shape[0]}, 3), got {f.shape}")
    if not (np.all(np.isfinite(J)) and np.all(np.isfinite(f))):
        raise ValueError("jacobians and forces must be finite")
    return np.einsum("icv,ic->v", J, f)


def dof_indices(model: mujoco.MjModel, joint_names: Sequence[str]) -> IntArray:
    """The dof indices (into ``qvel``/``qfrc``) of named hinge or slide joints, in order."""
    out = []
    for name in joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"joint_names: no joint named {name!r}")
        if int(model.jnt_type[jid]) not in _ONE_DOF_JOINTS:
            raise ValueError(f"joint_names: {name!r} is not a hinge or slide joint")
        out.append(int(model.jnt_dofadr[jid]))
    return np.asarray(out, dtype=np.int64)


def actuated_torques(generalised_forces: ArrayLike, dofs: ArrayLike) -> FloatArray:
    """The entries of ``tau_int`` (``(nv,)``) at the actuated joints' dof indices ``dofs``.

    The forces on the other dofs (the wrist, the arm mount) are dropped: the fingers realise
    only their own share of eq. 12.
    """
    tau = np.asarray(generalised_forces, dtype=float)
    idx = np.asarray(dofs)
    if tau.ndim != 1:
        raise ValueError(f"generalised_forces must be a vector (nv,), got shape {tau.shape}")
    if idx.size == 0:
        return np.zeros(0)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError("dofs must be a 1-D array of integer dof indices")
    if idx.size and (idx.min() < 0 or idx.max() >= tau.size):
        raise ValueError(f"dofs must lie in [0, {tau.size}), got {idx.tolist()}")
    return tau[idx].copy()
