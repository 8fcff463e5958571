"""The speed benchmark and the fast paths of the step: behaviour only, never timings."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import palm_roll_env  # noqa: F401
from benchmarks.cli import main
from benchmarks.tools.perf import (
    JSON_KEYS,
    TARGETS,
    PerfConfig,
    format_report,
    measure_force_distribution,
)
from controllers.cycle_tracking import rotation_vector
from controllers.expert_policy import ExpertPolicy
from palm_roll_env.constants import ARM_JOINTS, PALM_SURFACE_TOLERANCE
from palm_roll_env.observation import ObservationLayout
from palm_roll_env.sim import _below_palm_plane
from palm_roll_env.vision import PoseEstimator, estimate_pose

ENV_KEYS = {
    "raw_physics_steps_per_s",
    "unwrapped_physics_steps_per_s",
    "make_physics_steps_per_s",
    "unwrapped_ratio",
    "make_ratio",
    "real_time_factor_make",
    "same_trajectory",
    "frame_skip",
    "env_steps",
}


def test_perf_command_writes_json_with_the_documented_keys(tmp_path: Path) -> None:
    out = tmp_path / "perf.json"
    argv = ["perf", "--quick", "--quiet", "--out", str(out), "--envs", "PalmRoll-v0"]
    argv += ["--sections", "envs", "expert", "force", "--controller", "expert-impact"]
    assert main(argv) == 0
    result = json.loads(out.read_text())
    assert tuple(result) == JSON_KEYS
    env = result["envs"]["PalmRoll-v0"]
    assert set(env) >= ENV_KEYS
    assert env["same_trajectory"] is True  # the raw replay is the env's own trajectory
    assert env["frame_skip"] == 10
    assert env["raw_physics_steps_per_s"] > 0 and env["make_ratio"] > 0
    # The workload is cut into episodes of at most episode_steps, each replayed three ways
    # back to back in every round; the ratio is the median of those replays.
    assert env["episode_steps"] == PerfConfig.quick().episode_steps
    assert env["episodes"] >= env["env_steps"] / env["episode_steps"]
    assert env["pairs"] == env["episodes"] * env["rounds"]
    q25, q50, q75 = env["unwrapped_ratio_quartiles"]
    assert q25 <= q50 <= q75 and q50 == pytest.approx(env["unwrapped_ratio"])
    expert = result["expert"]
    assert {"predict_us_median", "predict_us_p95", "predict_overhead"} <= set(expert)
    assert "available" in result["force_distribution"]
    assert set(result["ratios"]) == {
        "PalmRoll-v0/unwrapped",
        "PalmRoll-v0/make",
        "PalmRoll-v0/real_time_factor_make",
        "expert/predict_overhead",
    }
    for name, target in result["targets"].items():
        assert name in TARGETS
        assert set(target) == {"value", "target", "kind", "met"}


def test_perf_vector_and_grid_sections_run(tmp_path: Path) -> None:
    out = tmp_path / "perf.json"
    argv = ["perf", "--quick", "--quiet", "--out", str(out), "--sections", "vector", "grid"]
    assert main([*argv, "--controller", "expert-impact"]) == 0
    result = json.loads(out.read_text())
    assert set(result["vector"]["results"]) == {"sync_1", "sync_2", "async_1", "async_2"}
    grid = result["grid"]
    assert grid["workers_1"]["episodes_per_s"] > 0 and grid["workers_2"]["episodes_per_s"] > 0
    assert "grid/speedup_2_workers" in result["ratios"]


def test_a_missing_force_solver_is_reported_not_available(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "controllers.force_distribution", None)
    found = measure_force_distribution(PerfConfig.quick())
    assert found["available"] is False
    report = format_report(
        {
            "machine": {
                "processor": "x",
                "cpu_count": 1,
                "python": "3",
                "mujoco": "m",
                "numpy": "n",
            },
            "envs": {},
            "force_distribution": found,
            "targets": {},
        }
    )
    assert "not available" in report


def test_perf_refuses_an_unknown_controller(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["perf", "--quick", "--controller", "nobody"]) == 2
    assert "nobody" in capsys.readouterr().err


# --- the fast paths compute what the plain formulas compute (to rounding) ---------------------
def _scipy_pose(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p_mean, q_mean = p.mean(axis=0), q.mean(axis=0)
    rotation, _ = Rotation.align_vectors(q - q_mean, p - p_mean)
    rot = rotation.as_matrix()
    return q_mean - rot @ p_mean, rot


def test_the_pose_fit_is_scipys_kabsch_to_rounding() -> None:
    rng = np.random.default_rng(0)
    for i in range(300):
        p = rng.normal(size=(3 + i % 4, 3)) * 0.03
        if i % 5 == 1:
            p[:, 2] = 0.01  # coplanar corners of more than three: the closed form too
        turn = Rotation.random(random_state=i).as_matrix()
        q = p @ turn.T + rng.normal(size=3) + rng.normal(size=p.shape) * 0.001 * (i % 3)
        expected = _scipy_pose(p, q)
        for got in (estimate_pose(p, q), PoseEstimator(p).pose(q)):
            np.testing.assert_allclose(got[0], expected[0], rtol=0, atol=1e-11)
            np.testing.assert_allclose(got[1], expected[1], rtol=0, atol=1e-11)
        np.testing.assert_allclose(PoseEstimator(p).rotation(q), expected[1], rtol=0, atol=1e-11)


def test_the_fit_of_a_sensors_corners_is_a_rotation_equal_to_scipys() -> None:
    from palm_roll_env import VisionSensor
    from palm_roll_env.catalogue import get_prism

    rng = np.random.default_rng(4)
    for name in ("cube", "star", "trapezoid"):
        for count in (3, 4, 6):
            sensor = VisionSensor(get_prism(name).vertices3d(), count, 0.0)
            p = sensor.model_points
            for i in range(50):
                turn = Rotation.random(random_state=i).as_matrix()
                q = p @ turn.T + [0.1, 0.0, 0.6] + rng.normal(size=p.shape) * 0.002 * (i % 2)
                rot = PoseEstimator(p).rotation(q)
                np.testing.assert_allclose(rot, _scipy_pose(p, q)[1], rtol=0, atol=1e-14)
                np.testing.assert_allclose(rot @ rot.T, np.eye(3), rtol=0, atol=1e-14)
                assert np.linalg.det(rot) > 0.0


def test_the_pose_fit_keeps_scipys_warning_and_errors() -> None:
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    with pytest.warns(UserWarning, match="not uniquely"):
        estimate_pose(line, line + 1.0)
    with pytest.raises(ValueError, match="NaN or inf"):
        PoseEstimator(line + np.eye(3)).pose(np.full((3, 3), np.nan))


def test_rotation_vector_is_scipys_to_rounding() -> None:
    rng = np.random.default_rng(1)
    for i in range(300):
        a = Rotation.random(random_state=rng).as_matrix()
        b = a @ Rotation.from_rotvec(rng.normal(size=3) * 10.0 ** -(i % 7)).as_matrix()
        matrix = b @ a.T
        if i % 10 == 0:
            matrix = matrix + rng.normal(size=(3, 3)) * 1e-8  # SciPy re-orthogonalises
        expected = Rotation.from_matrix(matrix).as_rotvec()
        np.testing.assert_allclose(rotation_vector(matrix), expected, rtol=1e-12, atol=1e-15)


def test_the_observation_layout_is_unchanged() -> None:
    layout = ObservationLayout(3)
    names = ["vision", "hand_qpos", "hand_qvel", "arm_qpos", "palm_pos", "palm_quat"]
    assert list(layout.blocks) == names
    assert layout.size == 70
    layout.blocks["vision"] = slice(0, 1)  # a copy: the layout does not change
    assert layout.blocks["vision"] == slice(0, 9)


def test_the_step_reuses_no_array_it_returns() -> None:
    env = gym.make("PalmRoll-v0")
    env.reset(seed=0)
    obs, _, _, _, info2 = env.step(env.unwrapped.tilt_action(0.0))
    obs2, _, _, _, info3 = env.step(env.unwrapped.tilt_action(0.0))
    for key in obs:
        assert not np.shares_memory(obs[key], obs2[key])
    assert not np.shares_memory(info2["object_pos"], info3["object_pos"])
    assert not np.shares_memory(info2["object_velocity"], info3["object_velocity"])
    env.close()


def test_a_full_action_maps_the_clipped_action_onto_the_control_ranges() -> None:
    env = gym.make("GraspRoll-v0", action_mode="full")
    env.reset(seed=0)
    sim = env.unwrapped.sim
    low, high = sim.model.actuator_ctrlrange[sim.actuator_ids].T
    tilt = ARM_JOINTS.index("mount_tilt")  # rate-limited: it moves toward its command
    others = np.arange(len(low)) != tilt
    rng = np.random.default_rng(3)
    for scale in (0.5, 1.0, 3.0):  # within the range, at its edge, clipped
        action = (scale * rng.uniform(-1, 1, len(low))).astype(np.float32)
        env.step(action)
        x = np.clip(action.astype(np.float64), -1.0, 1.0)
        expected = low + (x + 1.0) / 2.0 * (high - low)
        written = sim.data.ctrl[sim.actuator_ids]
        np.testing.assert_allclose(written[others], expected[others], rtol=0, atol=1e-12)
    env.close()


def test_a_mutated_observation_does_not_change_the_one_returned_after_a_divergence() -> None:
    env = gym.make("PalmRoll-v0")
    env.reset(seed=0)
    obs, *_ = env.step(env.unwrapped.tilt_action(0.0))
    kept = {key: value.copy() for key, value in obs.items()}
    for value in obs.values():
        value[:] = 7.0  # the caller's arrays are its own ...
    env.unwrapped.sim.data.qvel[:] = np.nan
    again, _, terminated, _, info = env.step(env.unwrapped.tilt_action(0.0))
    assert terminated and info["sim_unstable"]
    for key in kept:  # ... but the env kept what it returned, and returns a copy of it
        np.testing.assert_array_equal(again[key], obs[key])
        assert not np.shares_memory(again[key], obs[key])
    env.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, "inf-pair", 1e308], ids=str)
def test_the_health_check_flags_a_non_finite_velocity_left_by_the_last_integration(
    bad: float | str,
) -> None:
    """What MuJoCo has not checked yet (the last physics step's result) is tested by the env."""
    env = gym.make("PalmRoll-v0").unwrapped
    env.reset(seed=0)
    env.step(env.tilt_action(0.0))
    qvel = env.sim.data.qvel
    assert not env._diverged()  # healthy, and no new MuJoCo warning
    if bad == "inf-pair":  # infinities of both signs, which a sum could cancel only to NaN
        qvel[0], qvel[-1] = np.inf, -np.inf
    elif bad == 1e308:  # finite entries too large to add up: far past MuJoCo's mjMAXVAL
        qvel[:2] = 1e308
    else:
        qvel[len(qvel) // 2] = bad
    assert env._diverged()
    qvel[:] = 0.0
    assert not env._diverged()
    env.close()


def test_the_contact_summary_is_the_height_rule_on_every_hand_contact() -> None:
    """The summary skips the height of palm-box contacts; over a grasp, a transport and a roll
    it still equals the rule applied to every hand contact, and palm contacts lie flat."""
    env = gym.make("GraspRoll-v0")
    sim = env.unwrapped.sim
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    held = on_palm = 0
    for step in range(700):
        action = policy.predict(obs, None, np.array([step == 0]), deterministic=True)[0]
        obs, _, terminated, truncated, _ = env.step(action)
        n = sim.data.ncon
        geoms, points = sim.data.contact.geom[:n], sim.data.contact.pos[:n]
        mine = sim._is_object_geom[geoms]
        one = mine[:, 0] != mine[:, 1]
        other = np.where(mine[:, 0], geoms[:, 1], geoms[:, 0])
        hand = one & sim._is_hand_geom[other]
        palm_pos, palm_rot = sim.palm_pose()
        height = (points - palm_pos) @ palm_rot[:, 1]
        expected = (
            int(hand.sum()),
            bool(np.any(one & sim._is_table_geom[other])),
            bool(np.any(one & sim._is_floor_geom[other])),
            bool(np.any(hand & (height > PALM_SURFACE_TOLERANCE))),
        )
        assert sim.contact_summary() == expected, f"step {step}"
        palm = hand & (other == sim.palm_geom)
        assert np.all(height[palm] <= 1e-3)
        held += expected[3]
        on_palm += bool(palm.any())
        if terminated or truncated:
            break
    assert held > 50 and on_palm > 10, "the rollout grasped and laid the object on the palm"
    env.close()


def test_only_a_palm_box_below_the_palm_plane_without_margin_skips_the_height_test() -> None:
    sim = gym.make("PalmRoll-v0").unwrapped.sim
    model, palm, site = sim.model, sim.palm_geom, sim.palm_site
    assert sim._flat_palm_geom == palm
    assert _below_palm_plane(model, palm, site, sim.object_geoms)
    model.geom_size[palm, 1] += 0.001  # its top face 1 mm above the palm plane
    assert not _below_palm_plane(model, palm, site, sim.object_geoms)
    model.geom_size[palm, 1] -= 0.001
    model.geom_margin[sim.object_geoms[0]] = 0.002  # contacts 2 mm apart
    assert not _below_palm_plane(model, palm, site, sim.object_geoms)
    model.geom_margin[sim.object_geoms[0]] = 0.0
    assert not _below_palm_plane(model, int(sim.object_geoms[0]), site, sim.object_geoms)


def test_the_infos_true_velocity_and_quaternion_are_mujocos() -> None:
    env = gym.make("PalmRoll-v0", com_offset=(0.004, -0.003, 0.002))
    env.reset(seed=1)
    sim = env.unwrapped.sim
    for _ in range(40):  # tip the cube over (an offset centre of mass, a moving object)
        _, _, terminated, truncated, info = env.step(env.unwrapped.tilt_action(0.9))
        assert not (terminated or truncated)
        # cvel at the object's own centre of mass, against mj_objectVelocity (angular first).
        expected = sim.object_velocity()
        np.testing.assert_allclose(info["object_velocity"], expected, rtol=0, atol=1e-12)
        # The quaternion is the body's, the rotation of its xmat (up to the sign).
        rot = Rotation.from_quat(info["object_quat"], scalar_first=True).as_matrix()
        np.testing.assert_allclose(rot, sim.object_pose()[1], rtol=0, atol=1e-12)
    assert np.abs(info["object_velocity"]).max() > 1e-3  # the check saw a moving object
    env.close()


def test_a_single_observation_gets_the_batch_paths_actions() -> None:
    from benchmarks.registry import make_controller

    env = gym.make("PalmRoll-v0", target_face=2, vision_noise_std=0.001)
    single = make_controller("expert-impact", env)
    batch = make_controller("expert-impact", env)
    obs, _ = env.reset(seed=1)
    for t in range(120):
        start = np.array([t == 0])
        action, _ = single.predict(obs, None, start)
        batched, _ = batch.predict({k: v[None] for k, v in obs.items()}, None, start)
        assert action.dtype == np.float32 and action.shape == (1,)
        assert action.tobytes() == batched[0].tobytes()
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert single.episode_log() == batch.episode_log()
    env.close()
