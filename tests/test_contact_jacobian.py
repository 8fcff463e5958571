"""Eq. 12: contact Jacobians and the Jacobian-transpose map (controllers.contact_jacobian)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.contact_jacobian import (
    actuated_torques,
    contact_jacobian,
    dof_indices,
    joint_torques,
)

ARM_XML = """
<mujoco>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
      <body name="link2" pos="0.1 0 0">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.08 0 0" size="0.01"/>
        <body name="link3" pos="0.08 0 0">
          <joint name="j3" type="hinge" axis="1 0 1"/>
          <geom type="capsule" fromto="0 0 0 0.05 0.01 0" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

H = 1e-6
HAND_XML = Path(__file__).resolve().parents[1] / "assets" / "shadow_hand.xml"


@pytest.fixture(scope="module")
def hand() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(HAND_XML))


def world_point(data: mujoco.MjData, body: int, local: np.ndarray) -> np.ndarray:
    return data.xpos[body] + data.xmat[body].reshape(3, 3) @ local


def check_jacobian_by_finite_differences(
    model: mujoco.MjModel, body: int, local: np.ndarray, rng: np.random.Generator
) -> None:
    data = mujoco.MjData(model)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    limited = model.jnt_limited.astype(bool)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, model.nq)
        q[limited] = rng.uniform(lo[limited], hi[limited])
        dq = rng.normal(size=model.nv)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        p0 = world_point(data, body, local)
        jac = contact_jacobian(model, data, body, p0)
        moved = []
        for sign in (+1.0, -1.0):
            data.qpos[:] = q + sign * H * dq  # nq == nv: hinges and slides only
            mujoco.mj_kinematics(model, data)
            moved.append(world_point(data, body, local))
        finite_difference = (moved[0] - moved[1]) / (2 * H)
        np.testing.assert_allclose(jac @ dq, finite_difference, atol=1e-7 * np.linalg.norm(dq))


def test_arm_jacobian_matches_finite_differences_of_a_point_on_the_last_link() -> None:
    model = mujoco.MjModel.from_xml_string(ARM_XML)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link3")
    check_jacobian_by_finite_differences(
        model, body, np.array([0.05, 0.01, 0.003]), np.random.default_rng(0)
    )


@pytest.mark.parametrize("finger", ["ff", "mf", "th"])
def test_hand_jacobian_matches_finite_differences_at_a_fingertip(
    hand: mujoco.MjModel, finger: str
) -> None:
    model = hand
    assert model.nq == model.nv
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{finger}_tip")
    body = int(model.site_bodyid[site])
    local = model.site_pos[site] + np.array([0.003, -0.002, 0.001])  # near the tip's pad
    check_jacobian_by_finite_differences(model, body, local, np.random.default_rng(1))


def test_joint_torques_are_the_sum_of_jacobian_transposes_times_forces() -> None:
    model = mujoco.MjModel.from_xml_string(ARM_XML)
    data = mujoco.MjData(model)
    data.qpos[:] = [0.3, -0.5, 0.8]
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(2)
    bodies = [2, 3, 3]
    points = [world_point(data, b, rng.uniform(-0.02, 0.02, 3)) for b in bodies]
    jacs = [contact_jacobian(model, data, b, p) for b, p in zip(bodies, points, strict=True)]
    forces = rng.normal(size=(3, 3))
    tau = joint_torques(jacs, forces)
    expected = sum(j.T @ f for j, f in zip(jacs, forces, strict=True))
    np.testing.assert_allclose(tau, expected, atol=1e-14)
    # MuJoCo's own force-to-qfrc map agrees.
    reference = np.zeros(model.nv)
    for b, p, f in zip(bodies, points, forces, strict=True):
        mujoco.mj_applyFT(model, data, f, np.zeros(3), p, b, reference)
    np.testing.assert_allclose(tau, reference, atol=1e-12)


def test_actuated_torques_pick_the_hand_joints_dofs(hand: mujoco.MjModel) -> None:
    model = hand
    dofs = dof_indices(model, ["FFJ3", "FFJ2", "THJ1"])
    tau = np.arange(model.nv, dtype=float)
    np.testing.assert_array_equal(actuated_torques(tau, dofs), tau[dofs])
    assert len(set(dofs.tolist())) == 3


def test_bad_arguments_are_rejected() -> None:
    model = mujoco.MjModel.from_xml_string(ARM_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with pytest.raises(ValueError, match="body_id"):
        contact_jacobian(model, data, model.nbody, np.zeros(3))
    with pytest.raises(ValueError, match="point"):
        contact_jacobian(model, data, 1, np.zeros(2))
    with pytest.raises(ValueError, match="forces"):
        joint_torques(np.zeros((2, 3, model.nv)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="jacobians"):
        joint_torques(np.zeros((2, 6, model.nv)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="dofs"):
        actuated_torques(np.zeros(model.nv), [model.nv])
    with pytest.raises(ValueError, match="joint_names"):
        dof_indices(model, ["nope"])
