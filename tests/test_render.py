"""Rendering as Gymnasium's MuJoCo environments do it: model and data, cameras, depth, warnings,
EGL whatever was imported first, the following camera, and the hand's visual-only geoms."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import CAMERAS, HAND_COLLISION_GROUP, HAND_VISUAL_GROUP, PALM_SITE
from palm_roll_env.palm_roll import PalmRollEnv
from palm_roll_env.rendering import RENDER_MODES
from palm_roll_env.scene import build_spec
from tests.conftest import ROOT

SIZE = {"width": 64, "height": 48}


@pytest.fixture
def make() -> Iterator[Callable[..., gym.Env]]:
    """gymnasium.make, closing every environment made at the end of the test."""
    made: list[gym.Env] = []

    def _make(env_id: str = "PalmRoll-v0", **kwargs: Any) -> gym.Env:
        env = gym.make(env_id, **kwargs)
        made.append(env)
        return env

    yield _make
    for env in made:
        env.close()


@pytest.mark.parametrize("env_id", ["PalmRoll-v0", "GraspRoll-v0"])
def test_model_and_data_are_the_mujoco_structures_being_stepped(
    env_id: str, make: Callable[..., gym.Env]
) -> None:
    env = make(env_id)
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    assert isinstance(model, mujoco.MjModel)
    assert isinstance(data, mujoco.MjData)
    before = data.time
    qpos = data.qpos.copy()
    env.step(env.action_space.sample())
    assert data.time == pytest.approx(before + env.unwrapped.dt)
    assert not np.array_equal(qpos, data.qpos)
    # The same objects at every access, so that a caller may keep them.
    assert env.unwrapped.model is model and env.unwrapped.data is data
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object") >= 0


def test_metadata_lists_the_gymnasium_render_modes() -> None:
    env = PalmRollEnv()
    expected = [m for m in RENDER_MODES if m != "human" or os.environ.get("DISPLAY")]
    assert env.metadata["render_modes"] == expected
    assert {"rgb_array", "depth_array", "rgbd_tuple"} <= set(PalmRollEnv.metadata["render_modes"])


def test_camera_name_and_camera_id_pick_the_same_camera_and_camera_stays_an_alias(
    make: Callable[..., gym.Env],
) -> None:
    frames = {}
    for key, kwargs in {
        "name": {"camera_name": "overview"},
        "id": {"camera_id": CAMERAS.index("overview")},
        "alias": {"camera": "overview"},
        "other": {"camera_name": "side"},
    }.items():
        env = make("PalmRoll-v0", render_mode="rgb_array", **SIZE, **kwargs)
        env.reset(seed=0)
        frames[key] = env.render()
        assert env.unwrapped.camera_name == ("side" if key == "other" else "overview")
    np.testing.assert_array_equal(frames["name"], frames["id"])
    np.testing.assert_array_equal(frames["name"], frames["alias"])
    assert np.abs(frames["name"].astype(float) - frames["other"]).mean() > 5.0


def test_the_camera_ids_follow_the_camera_names_of_the_constants() -> None:
    env = PalmRollEnv()
    for index, name in enumerate(CAMERAS):
        assert mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_CAMERA, index) == name


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"camera_name": "top"}, r"camera_name='top' is not a camera.*'overview'.*'follow'"),
        ({"camera": "top"}, r"camera_name='top' is not a camera.*'side'"),
        ({"camera_id": 7}, r"camera_id=7 .*0: 'overview', 1: 'side', 2: 'follow'"),
        ({"camera_id": -2}, r"camera_id=-2"),
        ({"camera_id": "1"}, r"camera_id='1'"),
        ({"camera_name": "side", "camera_id": 1}, r"both given"),
        ({"camera": "side", "camera_name": "overview"}, r"camera='side' and camera_name"),
    ],
)
def test_a_bad_camera_raises_and_names_the_valid_ones(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PalmRollEnv(**kwargs)


def test_the_free_camera_renders_too(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0", render_mode="rgb_array", camera_id=-1, **SIZE)
    env.reset(seed=0)
    assert env.unwrapped.camera_name is None
    assert env.render().std() > 10.0


def test_depth_frames_are_metres_finite_positive_and_match_a_ray_cast(
    make: Callable[..., gym.Env],
) -> None:
    # Odd sizes: the centre pixel's ray is the camera's optical axis.
    env = make(
        "GraspRoll-v0", render_mode="depth_array", camera_name="overview", width=65, height=49
    )
    env.reset(seed=0)
    depth = env.render()
    assert depth.shape == (49, 65)
    assert depth.dtype == np.float32
    assert np.all(np.isfinite(depth)) and np.all(depth > 0.0)
    model, data = env.unwrapped.model, env.unwrapped.data
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview")
    axis = -data.cam_xmat[cam].reshape(3, 3)[:, 2]  # cameras look along their -z
    geom = np.array([-1], dtype=np.int32)
    drawn = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)  # the geom groups pictures show
    hit = mujoco.mj_ray(model, data, data.cam_xpos[cam], axis, drawn, 1, -1, geom)
    assert geom[0] >= 0
    assert depth[24, 32] == pytest.approx(hit, rel=1e-3)
    # Nearer things are nearer: the table under the hand is farther away than the hand.
    assert depth.min() < hit < depth.max()


def test_an_rgbd_tuple_is_the_rgb_frame_and_the_depth_frame_of_one_drawing(
    make: Callable[..., gym.Env],
) -> None:
    frames = {}
    for mode in ("rgb_array", "depth_array", "rgbd_tuple"):
        env = make("PalmRoll-v0", render_mode=mode, camera_name="follow", **SIZE)
        env.reset(seed=0)
        frames[mode] = env.render()
    rgb, depth = frames["rgbd_tuple"]
    np.testing.assert_array_equal(rgb, frames["rgb_array"])
    np.testing.assert_array_equal(depth, frames["depth_array"])


def test_render_without_a_render_mode_warns_and_returns_none(
    make: Callable[..., gym.Env],
) -> None:
    env = make("GraspRoll-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match=r'without specifying any render mode.*"GraspRoll-v0"'):
        assert env.unwrapped.render() is None


def test_rendering_works_headless_when_mujoco_was_imported_first(tmp_path) -> None:
    script = textwrap.dedent(
        """
        import mujoco  # before palm_roll_env, with neither MUJOCO_GL nor a display set
        import gymnasium as gym
        import palm_roll_env

        env = gym.make("PalmRoll-v0", render_mode="rgb_array", width=32, height=24)
        env.reset(seed=0)
        frame = env.render()
        print(frame.shape, float(frame.std()) > 5.0)
        """
    )
    clean = {
        k: v
        for k, v in os.environ.items()
        if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")
    }
    result = subprocess.run(
        [sys.executable, "-c", script],
        cwd=ROOT,
        env=clean,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["(24,", "32,", "3)", "True"]


def test_an_unknown_gl_backend_raises_an_error_that_says_what_to_set(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    env = PalmRollEnv(render_mode="rgb_array", **SIZE)
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match=r"MUJOCO_GL='vulkan'.*egl"):
        env.render()


def _palm_in_camera(env: gym.Env, camera: str) -> np.ndarray:
    model, data = env.unwrapped.model, env.unwrapped.data
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    palm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, PALM_SITE)
    rot = data.cam_xmat[cam].reshape(3, 3)
    return rot.T @ (data.site_xpos[palm] - data.cam_xpos[cam])


def test_the_follow_camera_keeps_the_palm_centre_where_it_is_in_the_picture(
    make: Callable[..., gym.Env],
) -> None:
    # Palm-up at home, and palm-down 6 cm above the cube on the table: the mount moved and
    # rolled the hand, the palm centre stays put in the follow camera's frame.
    palm_up = make("PalmRoll-v0")
    palm_up.reset(seed=0)
    palm_down = make("GraspRoll-v0")
    palm_down.reset(seed=0)
    up, down = _palm_in_camera(palm_up, "follow"), _palm_in_camera(palm_down, "follow")
    moved = _palm_in_camera(palm_up, "side") - _palm_in_camera(palm_down, "side")
    assert np.linalg.norm(moved) > 0.05  # the fixed side camera sees the palm move
    np.testing.assert_allclose(up, down, atol=2e-3)


# --- the hand's visual-only geoms -------------------------------------------------------------
def _hand_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geoms on bodies that move with the hand (not the world's, not the object's)."""
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    body = model.geom_bodyid
    return np.flatnonzero((model.body_weldid[body] != 0) & (body != obj))


def test_the_hand_visual_geoms_take_part_in_no_contact() -> None:
    model = PalmRollEnv().model
    hand = _hand_geoms(model)
    visual = hand[model.geom_group[hand] == HAND_VISUAL_GROUP]
    collision = hand[model.geom_group[hand] == HAND_COLLISION_GROUP]
    assert len(visual) > 40 and len(collision) == 17
    assert np.all(model.geom_contype[visual] == 0) and np.all(model.geom_conaffinity[visual] == 0)
    # Every hand geom that can touch anything is a collision geom, hidden in pictures.
    touching = hand[(model.geom_contype[hand] != 0) | (model.geom_conaffinity[hand] != 0)]
    np.testing.assert_array_equal(np.sort(touching), np.sort(collision))
    assert not any(model.geom_group[hand] == 0)


def test_the_hand_visual_geoms_add_no_mass_and_leave_the_physics_as_it_was() -> None:
    spec = build_spec(get_prism("cube"))
    full = spec.compile()
    for geom in [g for g in spec.geoms if g.group == HAND_VISUAL_GROUP]:
        spec.delete(geom)
    bare = spec.compile()
    assert bare.ngeom < full.ngeom - 40
    for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass"):
        np.testing.assert_array_equal(getattr(full, name), getattr(bare, name), err_msg=name)
    # The collision geoms, in the same order, with the same shapes and contact parameters.
    kept = [g for g in range(full.ngeom) if full.geom_group[g] != HAND_VISUAL_GROUP]
    for name in (
        "geom_type",
        "geom_size",
        "geom_pos",
        "geom_quat",
        "geom_friction",
        "geom_contype",
        "geom_conaffinity",
        "geom_solref",
        "geom_bodyid",
    ):
        np.testing.assert_array_equal(getattr(full, name)[kept], getattr(bare, name), err_msg=name)
    # The same steps from the same state: the palm-down hand pressed onto the table, the cube
    # (at the world origin) on the floor.
    states = []
    for model in (full, bare):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        for joint, value in (("mount_roll", np.pi), ("mount_z", -0.2)):
            data.qpos[model.joint(joint).qposadr[0]] = value
            data.ctrl[model.actuator(f"A_{joint}").id] = value - 0.01
        mujoco.mj_step(model, data, nstep=200)
        assert data.ncon >= 3  # hand-table and cube-floor contacts
        states.append(np.concatenate([data.qpos, data.qvel, data.qacc, [data.ncon]]))
    np.testing.assert_array_equal(states[0], states[1])


# --- the demo's files and summary ---------------------------------------------------------------
def test_the_demo_names_its_files_after_the_environment() -> None:
    from benchmarks.demo import default_files

    assert default_files("GraspRoll-v0") == ("grasp_roll_episode.gif", "grasp_roll_tilt.png")
    assert default_files("palm_roll_env:GraspRoll-v0")[0] == "grasp_roll_episode.gif"
    assert default_files("PalmRoll-v0") == ("palm_roll_episode.gif", "palm_roll_tilt.png")


def _grasp_result() -> Any:
    from benchmarks.demo import DemoResult

    row = {
        "controller": "expert-grasp",
        "env_id": "GraspRoll-v0",
        "prism": "cube",
        "initial_face": 0,
        "target_face": 3,
        "seed": 3,
        "faces_rolled": 1,
        "faces": 3,
        "final_face": 3,
        "success": True,
        "end_reason": "success",
        "steps": 7,
        "wall_seconds": 1.0,
        "time_to_success": 0.07,
    }
    # On the table (face 2 seen from the palm-down hand), lifted, held, landed on face 2, one
    # roll to face 3; the readings while held do not count as rolls.
    return DemoResult(
        row=row,
        times=[0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07],
        faces=[2, 2, 1, 2, 2, 2, 3, 3],
        heights=[0.42, 0.42, 0.45, 0.5, 0.6, 0.6, 0.6, 0.6],
        on_hand=[False, False, False, False, True, True, False, True],
        touching=[False, True, True, True, True, True, True, True],
        n_faces=4,
    )


def test_the_grasp_demo_summary_tells_the_phases_of_the_task() -> None:
    text = _grasp_result().summary()
    assert "faces rolled" not in text
    assert "on the table on face 0; lifted off it at 0.02 s" in text
    assert "resting on the palm from 0.04 s, on face 2" in text
    assert "rolled on the palm: 1 face (final face 3, target 3)" in text
    assert "success: yes" in text


def test_the_grasp_demo_summary_names_no_initial_face_when_the_env_has_none() -> None:
    result = _grasp_result()
    result.row["initial_face"] = None  # GraspRoll-v0's rows: the grasp picks the landing face
    text = result.summary()
    assert "None" not in text
    assert "(cube, face 3), seed 3:" in text
    assert "on the table; lifted off it at 0.02 s" in text


def test_an_mp4_without_the_video_extra_fails_in_one_line_before_the_episode(
    tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from benchmarks.cli import main

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import raises ImportError
    out = tmp_path / "episode.mp4"
    assert main(["demo", "--out", str(out), "--plot", str(tmp_path / "t.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "pip install 'palm-roll-env[video]'" in err
    assert list(tmp_path.iterdir()) == []


def test_an_mp4_is_written_through_imageio_ffmpeg(tmp_path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v3 as iio

    from benchmarks.demo import write_video

    frames = [np.full((49, 65, 3), 40 * i, dtype=np.uint8) for i in range(5)]
    path = write_video(frames, tmp_path / "clip.mp4", fps=25.0)
    video = iio.imread(path)
    assert video.shape == (5, 48, 64, 3)  # cropped to even sizes for H.264


def test_the_grasp_demo_pictures_the_grasp_the_turn_the_drop_the_roll_and_the_end() -> None:
    result = _grasp_result()
    result.tilts = [0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.1, 0.0]
    assert result.phase_steps() == [
        ("grasp", 2),
        ("turn palm-up", 3),
        ("drop: face 2", 4),
        ("roll", 5),
        ("end: face 3", 7),
    ]
