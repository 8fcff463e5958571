"""The MJCF model of the hand and the scene: names, ranges, frames and signs."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from palm_roll_env import constants

ASSETS = Path(__file__).parents[1] / "assets"
HAND_XML = ASSETS / "shadow_hand.xml"
SCENE_XML = ASSETS / "scene.xml"


@pytest.fixture(scope="module")
def hand() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(HAND_XML))


def _joint_id(model: mujoco.MjModel, name: str) -> int:
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert index >= 0, f"no joint {name}"
    return index


def _posed(model: mujoco.MjModel, **qpos: float) -> mujoco.MjData:
    data = mujoco.MjData(model)
    for name, value in qpos.items():
        data.qpos[model.jnt_qposadr[_joint_id(model, name)]] = value
    mujoco.mj_forward(model, data)
    return data


def _palm_frame(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, constants.PALM_SITE)
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy()


def _site_pos(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)].copy()


def _readme_ranges() -> dict[str, tuple[float, float]]:
    text = (ASSETS / "README.md").read_text()
    header = "| joint | min (deg) | max (deg) |"
    assert header in text
    lines = text[text.index(header) :].splitlines()[2:]
    ranges = {}
    for line in lines:
        match = re.fullmatch(r"\|\s*(\w+)\s*\|\s*(-?[\d.]+)\s*\|\s*(-?[\d.]+)\s*\|", line.strip())
        if match is None:
            break
        ranges[match[1]] = (float(match[2]), float(match[3]))
    return ranges


def test_the_hand_file_compiles_on_its_own(hand: mujoco.MjModel) -> None:
    assert hand.nu == len(constants.HAND_ACTUATORS) + len(constants.ARM_ACTUATORS)
    assert hand.opt.timestep == pytest.approx(constants.TIMESTEP)
    assert int(hand.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    assert int(hand.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)


def test_the_scene_compiles_from_path_and_from_spec() -> None:
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    for name in constants.CAMERAS:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) >= 0
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, constants.TABLE_GEOM)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    top = data.geom_xpos[table][2] + model.geom_size[table][2]
    assert top == pytest.approx(constants.TABLE_TOP_Z, abs=1e-9)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    body = spec.worldbody.add_body(name=constants.OBJECT_BODY)
    body.add_freejoint(name=constants.OBJECT_JOINT)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02])
    assert spec.compile().nq == model.nq + 7


def test_the_model_has_the_24_hand_joints_and_the_6_mount_joints(hand: mujoco.MjModel) -> None:
    names = [hand.joint(i).name for i in range(hand.njnt)]
    assert names == [*constants.ARM_JOINTS, *constants.HAND_JOINTS]
    for name in constants.HAND_JOINTS:
        assert int(hand.jnt_type[_joint_id(hand, name)]) == int(mujoco.mjtJoint.mjJNT_HINGE)
    kinds = [mujoco.mjtJoint.mjJNT_SLIDE] * 3 + [mujoco.mjtJoint.mjJNT_HINGE] * 3
    for name, kind in zip(constants.ARM_JOINTS, kinds, strict=True):
        assert int(hand.jnt_type[_joint_id(hand, name)]) == int(kind)


def test_the_actuators_are_the_20_hand_and_6_mount_servos(hand: mujoco.MjModel) -> None:
    names = [hand.actuator(i).name for i in range(hand.nu)]
    assert names == [*constants.HAND_ACTUATORS, *constants.ARM_ACTUATORS]
    driven = [*constants.ACTUATED_HAND_JOINTS, *constants.ARM_JOINTS]
    for index, joint in enumerate(driven):
        assert int(hand.actuator_trntype[index]) == int(mujoco.mjtTrn.mjTRN_JOINT)
        assert hand.actuator_trnid[index, 0] == _joint_id(hand, joint)
        np.testing.assert_allclose(
            hand.actuator_ctrlrange[index], hand.jnt_range[_joint_id(hand, joint)]
        )


def test_every_joint_range_matches_the_readme_table(hand: mujoco.MjModel) -> None:
    table = _readme_ranges()
    assert set(table) == set(constants.HAND_JOINTS)
    for name, (low, high) in table.items():
        np.testing.assert_allclose(
            hand.jnt_range[_joint_id(hand, name)], np.radians([low, high]), atol=1e-4
        )


def test_each_finger_j1_follows_its_j2(hand: mujoco.MjModel) -> None:
    pairs = set()
    for index in range(hand.neq):
        assert int(hand.eq_type[index]) == int(mujoco.mjtEq.mjEQ_JOINT)
        pairs.add((hand.joint(hand.eq_obj1id[index]).name, hand.joint(hand.eq_obj2id[index]).name))
        np.testing.assert_allclose(hand.eq_data[index, :5], [0, 1, 0, 0, 0])
    assert pairs == set(constants.COUPLED_JOINTS)


def test_at_home_the_hand_is_palm_up_at_the_home_position(hand: mujoco.MjModel) -> None:
    data = mujoco.MjData(hand)
    mujoco.mj_resetDataKeyframe(
        hand, data, mujoco.mj_name2id(hand, mujoco.mjtObj.mjOBJ_KEY, "home")
    )
    mujoco.mj_forward(hand, data)
    pos, rot = _palm_frame(hand, data)
    np.testing.assert_allclose(pos, constants.HAND_HOME_POS, atol=1e-9)
    np.testing.assert_allclose(rot, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-9)
    palm = mujoco.mj_name2id(hand, mujoco.mjtObj.mjOBJ_GEOM, constants.PALM_GEOM)
    assert hand.geom_bodyid[palm] == mujoco.mj_name2id(
        hand, mujoco.mjtObj.mjOBJ_BODY, constants.PALM_BODY
    )
    top = data.geom_xpos[palm][2] + hand.geom_size[palm][1]
    assert top == pytest.approx(constants.HAND_HOME_POS[2], abs=1e-9)


def test_positive_mount_tilt_lowers_the_fingertips(hand: mujoco.MjModel) -> None:
    level, tilted = _posed(hand), _posed(hand, mount_tilt=0.4)
    for tip in constants.FINGERTIP_SITES[:4]:
        assert _site_pos(hand, tilted, tip)[2] < _site_pos(hand, level, tip)[2] - 0.03
    np.testing.assert_allclose(_palm_frame(hand, tilted)[0], constants.HAND_HOME_POS, atol=1e-9)


def test_mount_roll_of_pi_turns_the_palm_down(hand: mujoco.MjModel) -> None:
    pos, rot = _palm_frame(hand, _posed(hand, mount_roll=np.pi))
    np.testing.assert_allclose(rot[:, 1], [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(pos, constants.HAND_HOME_POS, atol=1e-9)


@pytest.mark.parametrize("finger", ["FF", "MF", "RF", "LF"])
def test_positive_j3_flexion_moves_the_fingertip_toward_the_palm_normal(
    hand: mujoco.MjModel, finger: str
) -> None:
    tip = constants.FINGERTIP_SITES[constants.FINGERS.index(finger)]
    heights = []
    for angle in (0.0, 0.5):
        data = _posed(hand, **{f"{finger}J3": angle})
        pos, rot = _palm_frame(hand, data)
        heights.append((rot.T @ (_site_pos(hand, data, tip) - pos))[1])
    assert heights[1] > heights[0] + 0.02


def test_the_hand_holds_its_home_pose_under_gravity(hand: mujoco.MjModel) -> None:
    data = mujoco.MjData(hand)
    mujoco.mj_forward(hand, data)
    start = _palm_frame(hand, data)[0]
    data.ctrl[:] = 0.0
    mujoco.mj_step(hand, data, nstep=1000)
    assert np.linalg.norm(_palm_frame(hand, data)[0] - start) < 1e-3
    assert np.all(np.isfinite(data.qpos))
