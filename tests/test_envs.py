"""The Gymnasium environments PalmRoll-v0 and GraspRoll-v0 (palm_roll_env.roll_env and tasks).

The class docstring of :class:`palm_roll_env.palm_roll.PalmRollEnv` is the specification; the
tests below pin the API contract (checkers, seeding, pickling, reward, rendering, argument
validation) and the behaviour the docstring promises (starting state, tilt action, episode end).
"""

from __future__ import annotations

import os
import pickle
import re
import subprocess
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import palm_roll_env
from palm_roll_env.catalogue import get_prism, prism_names
from palm_roll_env.constants import ARM_JOINTS, PALM_LENGTH, START_EDGE_GAP
from palm_roll_env.grasp_roll import GraspRollEnv
from palm_roll_env.palm_roll import DROP_JITTER, PalmRollEnv
from palm_roll_env.poses import wrist_side_reach
from palm_roll_env.roll_env import AT_REST_TIME, DISTANCE_WEIGHT, DROP_PENALTY, SUCCESS_BONUS
from palm_roll_env.roll_plan import RollDirection

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TILT = ARM_JOINTS.index("mount_tilt")

#: Warnings the environment checkers may raise; every other warning fails the checker tests.
ALLOWED_WARNINGS: tuple[str, ...] = (
    # The "observation" Box is unbounded on purpose: it holds world positions of the tracked
    # corners (noisy, and anywhere once the object falls), joint velocities and the palm pose,
    # none of which has a physical bound worth promising. Gymnasium's checker flags any
    # infinite Box bound as "probably too low/high".
    r"A Box observation space minimum value is -infinity",
    r"A Box observation space maximum value is infinity",
)
#: What stable-baselines3's checker prints to stdout (not a warning): it recognises the
#: goal-conditioned layout (compute_reward is defined), which is intended.
SB3_GOAL_ENV_NOTICE = "We detected your env to be a GoalEnv"

RANDOMIZE: dict[str, Any] = {
    "mass": (0.1, 1.0),
    "friction": (1.0, 1.5),
    "com_offset": 0.003,
    "vision_noise_std": (0.0, 0.005),
    "drop_position": 0.005,
    "drop_angle": 0.05,
}

#: (env id, keyword arguments) of the configurations the API tests run.
CONFIGS = [
    pytest.param("PalmRoll-v0", {"action_mode": "tilt"}, id="PalmRoll-tilt"),
    pytest.param("PalmRoll-v0", {"action_mode": "full"}, id="PalmRoll-full"),
    pytest.param("GraspRoll-v0", {}, id="GraspRoll-full"),
]


# --- helpers ----------------------------------------------------------------------------------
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


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Exact equality of (nested dicts/tuples/lists of) arrays and numbers."""
    if isinstance(a, dict):
        assert isinstance(b, dict), where
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        np.testing.assert_array_equal(a, b, err_msg=where)


def rollout(env: gym.Env, actions: np.ndarray, seed: int | None = None) -> list[Any]:
    """Every reset and step result of running ``actions``, resetting when an episode ends."""
    records: list[Any] = []
    if seed is not None:
        records.append(env.reset(seed=seed))
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        records.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            records.append(env.reset())
    return records


def random_actions(env: gym.Env, n: int, seed: int) -> np.ndarray:
    env.action_space.seed(seed)
    return np.array([env.action_space.sample() for _ in range(n)])


def numeric_values(info: dict[str, Any]) -> Iterator[tuple[str, np.ndarray]]:
    for key, value in info.items():
        if isinstance(value, (bool, int, float, np.ndarray, np.number)):
            yield key, np.asarray(value, dtype=float)


# --- 1. checkers and registration -------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["PalmRoll-v0", "GraspRoll-v0"])
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_both_env_checkers_pass_with_only_the_documented_warnings(
    env_id: str, render_mode: str | None, make: Callable[..., gym.Env], capsys: Any
) -> None:
    kwargs = {} if render_mode is None else {"render_mode": render_mode, "width": 64, "height": 48}
    env = make(env_id, **kwargs)
    with warnings.catch_warnings(record=True) as recorded:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)
    unexpected = [
        f"{w.category.__name__}: {w.message}"
        for w in recorded
        if not any(re.search(pattern, str(w.message)) for pattern in ALLOWED_WARNINGS)
    ]
    assert not unexpected, unexpected
    printed = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert printed, "stable-baselines3 should have recognised a goal-conditioned env"
    assert SB3_GOAL_ENV_NOTICE in printed[0]


def test_the_envs_are_registered_with_their_time_limits() -> None:
    assert gym.spec("PalmRoll-v0").max_episode_steps == 500
    assert gym.spec("GraspRoll-v0").max_episode_steps == 2000
    assert gym.spec("PalmRoll-v0").entry_point == "palm_roll_env.palm_roll:PalmRollEnv"
    assert isinstance(gym.make("GraspRoll-v0").unwrapped, GraspRollEnv)
    # Registering again is harmless.
    palm_roll_env.register_envs()
    assert gym.spec("PalmRoll-v0").max_episode_steps == 500


SUBPROCESS_SCRIPT = """
import sys
import gymnasium as gym
assert "palm_roll_env" not in sys.modules
for env_id in ("palm_roll_env:PalmRoll-v0", "palm_roll_env:GraspRoll-v0"):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    print(type(env.unwrapped).__name__, obs["observation"].shape, env.spec.max_episode_steps)
"""


def test_make_by_module_prefix_works_in_a_fresh_interpreter_without_importing_the_package() -> None:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    run = subprocess.run(
        [sys.executable, "-c", SUBPROCESS_SCRIPT],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        env=env,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[:2] == [
        "PalmRollEnv (70,) 500",
        "GraspRollEnv (70,) 2000",
    ], run.stdout


def test_a_palm_roll_episode_is_truncated_after_500_steps(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0", target_face=2)
    env.reset(seed=0)
    hold = env.unwrapped.tilt_action(0.0)
    for step in range(1, 501):
        _, _, terminated, truncated, _ = env.step(hold)
        assert not terminated
        assert truncated == (step == 500)


# --- 2. seeding -------------------------------------------------------------------------------
@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_two_envs_reset_with_the_same_seed_give_identical_200_step_rollouts(
    env_id: str, kwargs: dict[str, Any], make: Callable[..., gym.Env]
) -> None:
    # Vision noise makes the observation depend on the env's generator too.
    a = make(env_id, vision_noise_std=0.001, **kwargs)
    b = make(env_id, vision_noise_std=0.001, **kwargs)
    first = rollout(a, random_actions(a, 200, seed=11), seed=5)
    second = rollout(b, random_actions(b, 200, seed=11), seed=5)
    assert_same(first, second)
    assert len(first) > 200


def test_different_seeds_give_different_starts(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0")
    _, info0 = env.reset(seed=0)
    _, info1 = env.reset(seed=1)
    assert not np.array_equal(info0["object_pos"], info1["object_pos"])


# --- 3. pickling ------------------------------------------------------------------------------
@pytest.mark.parametrize("layer", ["made", "unwrapped"])
@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_a_pickled_and_restored_env_continues_identically(
    env_id: str, kwargs: dict[str, Any], layer: str, make: Callable[..., gym.Env]
) -> None:
    made = make(env_id, vision_noise_std=0.001, randomize={"mass": (0.3, 0.6)}, **kwargs)
    env = made if layer == "made" else made.unwrapped
    actions = random_actions(made, 150, seed=3)
    rollout(env, actions[:50], seed=9)
    restored = pickle.loads(pickle.dumps(env))
    try:
        assert type(restored) is type(env)
        assert restored.unwrapped.simulated_prism == env.unwrapped.simulated_prism
        assert_same(rollout(restored, actions[50:]), rollout(env, actions[50:]))
    finally:
        restored.close()


@pytest.mark.parametrize("layer", ["made", "unwrapped"])
def test_an_env_pickled_before_any_reset_restores_and_runs_like_a_fresh_one(
    layer: str, make: Callable[..., gym.Env]
) -> None:
    made = make("PalmRoll-v0", vision_noise_std=0.001, target_face=3)
    env = made if layer == "made" else made.unwrapped
    restored = pickle.loads(pickle.dumps(env))
    try:
        assert restored.unwrapped.target_face == 3
        actions = random_actions(made, 60, seed=4)
        assert_same(rollout(restored, actions, seed=2), rollout(env, actions, seed=2))
    finally:
        restored.close()


def test_a_pickled_made_env_keeps_its_time_limit_count(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0")
    env.reset(seed=0)
    hold = env.unwrapped.tilt_action(0.0)
    for _ in range(490):
        env.step(hold)
    restored = pickle.loads(pickle.dumps(env))
    try:
        ends = [restored.step(hold)[3] for _ in range(10)]
        assert ends == [False] * 9 + [True]
    finally:
        restored.close()


def test_reading_the_seed_of_a_restored_env_does_not_reseed_it(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", vision_noise_std=0.002).unwrapped
    env.reset(seed=7)
    restored = pickle.loads(pickle.dumps(env))
    try:
        # Gymnasium's Env.np_random_seed draws a fresh generator when _np_random_seed is None.
        assert restored.np_random_seed == env.np_random_seed == 7
        actions = random_actions(env, 20, seed=0)
        assert_same(rollout(restored, actions), rollout(env, actions))
    finally:
        restored.close()


# --- 4. resets do not depend on history --------------------------------------------------------
@pytest.mark.parametrize("randomize", [None, RANDOMIZE], ids=["fixed", "randomized"])
@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_a_seeded_reset_does_not_depend_on_earlier_episodes(
    env_id: str,
    kwargs: dict[str, Any],
    randomize: dict[str, Any] | None,
    make: Callable[..., gym.Env],
) -> None:
    fresh = make(env_id, randomize=randomize, **kwargs)
    used = make(env_id, randomize=randomize, **kwargs)
    for episode in range(3):
        used.reset(seed=100 + episode)
        for action in random_actions(used, 80, seed=episode):
            if any(used.step(action)[2:4]):
                break
    assert_same(used.reset(seed=7), fresh.reset(seed=7))
    a, b = fresh.unwrapped, used.unwrapped
    assert a.simulated_prism == b.simulated_prism
    assert a.vision_noise_std == b.vision_noise_std
    body = a.sim.object_body
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        np.testing.assert_array_equal(
            getattr(a.sim.model, field)[body], getattr(b.sim.model, field)[body]
        )
    np.testing.assert_array_equal(a.sim.model.geom_friction, b.sim.model.geom_friction)
    actions = random_actions(fresh, 30, seed=99)
    assert_same(rollout(fresh, actions), rollout(used, actions))


def test_randomisation_draws_a_new_simulated_object_at_each_seed(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", randomize=RANDOMIZE).unwrapped
    drawn = []
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        prism = env.simulated_prism
        model = env.sim.model
        assert model.body_mass[env.sim.object_body] == pytest.approx(prism.mass, abs=0.0)
        np.testing.assert_allclose(model.body_ipos[env.sim.object_body], prism.com, atol=1e-15)
        assert np.all(model.geom_friction[env.sim.object_friction_geoms, 0] == prism.friction)
        # The drawn centre of mass is the one simulated (MuJoCo's xipos), not just stored.
        pos, rot = env.sim.object_pose()
        np.testing.assert_allclose(env.sim.data.xipos[env.sim.object_body], pos + rot @ prism.com)
        assert 0.1 <= prism.mass <= 1.0
        assert 1.0 <= prism.friction <= 1.5
        assert 0.0 <= env.vision_noise_std <= 0.005
        offset = np.subtract(prism.com_offset, get_prism("cube").com_offset)
        assert np.all(np.abs(offset) <= 0.003)
        drawn.append((prism.mass, prism.friction, env.vision_noise_std))
    assert len({d[0] for d in drawn}) == 3
    assert len({d[1] for d in drawn}) == 3
    # The prior follows the simulated object (only prior_mass and shape variations differ).
    assert env.prior.prism == env.simulated_prism


def test_without_randomisation_every_reset_simulates_the_given_object(
    make: Callable[..., gym.Env],
) -> None:
    # At mu = 0.9 no face of the trapezoid tips before it slides: the plan is only kept.
    env = make(
        "PalmRoll-v0", prism="trapezoid", mass=0.7, friction=0.9, require_reachable=False
    ).unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        assert env.simulated_prism == get_prism("trapezoid").with_changes(mass=0.7, friction=0.9)
        assert env.sim.model.body_mass[env.sim.object_body] == 0.7


# --- 5. reward --------------------------------------------------------------------------------
def _collect_transitions(make: Callable[..., gym.Env]) -> list[tuple[Any, float, dict]]:
    """(obs, reward, info) of steps that include successes, drops and plain steps."""
    transitions = []
    # A cube held flat with target face 0 succeeds; with friction 0.3 (a roll the plan rules
    # out: it slides first) at full tilt it drops.
    slippery = {"friction": 0.3, "require_reachable": False}
    for kwargs, theta in (({"target_face": 0}, 0.0), (slippery, 10.0)):
        env = make("PalmRoll-v0", vision_noise_std=0.002, **kwargs)
        env.reset(seed=1)
        for _ in range(300):
            obs, reward, terminated, truncated, info = env.step(env.unwrapped.tilt_action(theta))
            transitions.append((obs, reward, info))
            if terminated or truncated:
                break
    # Random full actions, for varied goals.
    env = make("PalmRoll-v0", action_mode="full", vision_noise_std=0.002)
    env.reset(seed=2)
    for action in random_actions(env, 40, seed=2):
        obs, reward, terminated, truncated, info = env.step(action)
        transitions.append((obs, reward, info))
        if terminated or truncated:
            env.reset()
    return transitions


def test_the_reward_terms_sum_exactly_to_the_reward_and_compute_reward_reproduces_it(
    make: Callable[..., gym.Env],
) -> None:
    transitions = _collect_transitions(make)
    env = make("PalmRoll-v0").unwrapped
    for obs, reward, info in transitions:
        assert info["reward_distance"] + info["reward_success"] + info["reward_drop"] == reward
        assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
        assert -1.0 <= info["reward_distance"] <= 0.0
        assert info["reward_success"] in (0.0, SUCCESS_BONUS)
        assert info["reward_drop"] == (-DROP_PENALTY if info["dropped"] else 0.0)
    infos = [t[2] for t in transitions]
    # The collection must cover a success, a drop and plain steps.
    assert any(i["is_success"] for i in infos)
    assert any(i["dropped"] for i in infos)
    assert any(i["reward_success"] == 0.0 and not i["dropped"] for i in infos)


@pytest.mark.parametrize("info_kind", ["list", "array"])
def test_batched_compute_reward_matches_the_step_rewards_as_her_calls_it(
    info_kind: str, make: Callable[..., gym.Env]
) -> None:
    transitions = _collect_transitions(make)
    env = make("PalmRoll-v0").unwrapped
    achieved = np.stack([t[0]["achieved_goal"] for t in transitions])
    desired = np.stack([t[0]["desired_goal"] for t in transitions])
    infos: Any = [t[2] for t in transitions]
    if info_kind == "array":
        infos = np.array(infos, dtype=object)
    rewards = np.array([t[1] for t in transitions])
    batched = env.compute_reward(achieved, desired, infos)
    assert isinstance(batched, np.ndarray)
    assert batched.shape == (len(transitions),)
    # Vectorised arctan2 may differ from the scalar one in the last bit on some CPUs.
    np.testing.assert_allclose(batched, rewards, rtol=0, atol=1e-12)
    # Relabelling: the achieved goal as the desired one earns the bonus where the object was at
    # rest and not lost, and never a distance cost.
    relabelled = env.compute_reward(achieved, achieved, infos)
    drops = np.array([t[2]["dropped"] for t in transitions])
    rests = np.array([t[2]["at_rest"] for t in transitions])
    expected = SUCCESS_BONUS * (rests & ~drops) - DROP_PENALTY * drops
    np.testing.assert_allclose(relabelled, expected, atol=1e-12)


# --- 6. rendering -----------------------------------------------------------------------------
@pytest.mark.parametrize("camera", ["side", "overview"])
def test_a_rendered_frame_has_the_asked_size_and_shows_a_scene(
    camera: str, make: Callable[..., gym.Env]
) -> None:
    env = make("PalmRoll-v0", render_mode="rgb_array", width=320, height=240, camera=camera)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > 10.0
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    # The frame is a copy: drawing on it does not change the next one.
    frame[:] = 0
    assert env.render().std() > 10.0


def test_the_two_cameras_show_different_views(make: Callable[..., gym.Env]) -> None:
    frames = []
    for camera in ("side", "overview"):
        env = make("GraspRoll-v0", render_mode="rgb_array", width=96, height=72, camera=camera)
        env.reset(seed=0)
        frames.append(env.render().astype(float))
    assert np.abs(frames[0] - frames[1]).mean() > 5.0


def test_render_without_a_render_mode_returns_none(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert env.unwrapped.render() is None


# --- 7. numerical robustness ------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("prism", prism_names())
def test_2000_random_full_actions_keep_everything_finite(
    prism: str, make: Callable[..., gym.Env]
) -> None:
    env = make(
        "PalmRoll-v0",
        prism=prism,
        action_mode="full",
        vision_noise_std=0.001,
        require_reachable=False,
    )
    obs, info = env.reset(seed=0)
    episodes = 1
    for step, action in enumerate(random_actions(env, 2000, seed=1)):
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in obs.items():
            assert np.all(np.isfinite(value)), (step, key)
        assert np.isfinite(reward), step
        for key, value in numeric_values(info):
            assert np.all(np.isfinite(value)), (step, key)
        assert obs in env.observation_space, step
        if terminated or truncated:
            obs, info = env.reset()
            episodes += 1
    assert episodes > 1


# --- 8. argument validation -------------------------------------------------------------------
BAD_ARGUMENTS = [
    pytest.param(PalmRollEnv, {"prism": "banana"}, "prism", id="unknown-prism"),
    pytest.param(PalmRollEnv, {"prism": 3}, "prism", id="prism-not-a-name"),
    pytest.param(PalmRollEnv, {"initial_face": 99}, "initial_face", id="initial-face-99"),
    pytest.param(PalmRollEnv, {"target_face": -1}, "target_face", id="target-face-negative"),
    pytest.param(PalmRollEnv, {"prism": "star", "target_face": 5}, "target_face", id="star-5"),
    pytest.param(PalmRollEnv, {"initial_face": 1.0}, "initial_face", id="face-float"),
    pytest.param(PalmRollEnv, {"target_face": "2"}, "target_face", id="face-str"),
    pytest.param(PalmRollEnv, {"initial_face": True}, "initial_face", id="face-bool"),
    pytest.param(PalmRollEnv, {"vision_noise_std": -0.001}, "vision_noise_std", id="noise-neg"),
    pytest.param(PalmRollEnv, {"vision_noise_std": np.nan}, "vision_noise_std", id="noise-nan"),
    pytest.param(PalmRollEnv, {"vision_vertices": 2}, "vision_vertices", id="vertices-2"),
    pytest.param(PalmRollEnv, {"vision_vertices": 9}, "vision_vertices", id="vertices-9-cube"),
    pytest.param(PalmRollEnv, {"frame_skip": 0}, "frame_skip", id="frame-skip-0"),
    pytest.param(PalmRollEnv, {"frame_skip": 2.5}, "frame_skip", id="frame-skip-float"),
    pytest.param(PalmRollEnv, {"action_mode": "bogus"}, "action_mode", id="action-mode"),
    pytest.param(GraspRollEnv, {"action_mode": "tilt"}, "action_mode", id="grasp-tilt"),
    pytest.param(PalmRollEnv, {"camera": "nope"}, "camera", id="camera"),
    pytest.param(PalmRollEnv, {"render_mode": "bogus"}, "render_mode", id="render-bogus"),
    pytest.param(PalmRollEnv, {"width": 0}, "width", id="width-0"),
    pytest.param(PalmRollEnv, {"mass": -1}, "mass", id="mass-negative"),
    pytest.param(PalmRollEnv, {"mass": "heavy"}, "mass", id="mass-str"),
    pytest.param(PalmRollEnv, {"friction": 0}, "friction", id="friction-0"),
    pytest.param(PalmRollEnv, {"prior_mass": 0}, "prior_mass", id="prior-mass-0"),
    pytest.param(PalmRollEnv, {"max_tilt_rate": 0}, "max_tilt_rate", id="tilt-rate-0"),
    pytest.param(PalmRollEnv, {"rough_faces": -0.001}, "rough_faces", id="rough-negative"),
    pytest.param(PalmRollEnv, {"end_tilt": 1.0}, "end_tilt", id="end-tilt-1"),
    pytest.param(PalmRollEnv, {"com_offset": (0.0, 0.0)}, "com_offset", id="com-2-values"),
    pytest.param(PalmRollEnv, {"com_offset": (0.0, 0.1, 0.0)}, "com_offset", id="com-outside"),
    pytest.param(PalmRollEnv, {"com_offset": 0.005}, "com_offset", id="com-scalar"),
    pytest.param(PalmRollEnv, {"com_offset": ("a", 0, 0)}, "com_offset", id="com-str"),
    pytest.param(PalmRollEnv, {"randomize": {"colour": (0, 1)}}, "randomize", id="rand-key"),
    pytest.param(PalmRollEnv, {"randomize": {"mass": (1.0, 0.1)}}, "mass", id="rand-reversed"),
    pytest.param(PalmRollEnv, {"randomize": {"mass": 0.5}}, "mass", id="rand-not-pair"),
    pytest.param(PalmRollEnv, {"randomize": [("mass", (0.1, 1))]}, "randomize", id="rand-list"),
    pytest.param(
        PalmRollEnv, {"randomize": {"com_offset": (0.0, 0.003)}}, "com_offset", id="rand-com-pair"
    ),
    pytest.param(PalmRollEnv, {"drop_spot": (0.2, 0.0)}, "drop_spot", id="drop-spot-far"),
    pytest.param(PalmRollEnv, {"drop_spot": (0.0, 0.0, 0.0)}, "drop_spot", id="drop-spot-3"),
    pytest.param(PalmRollEnv, {"drop_spot": 0.01}, "drop_spot", id="drop-spot-scalar"),
    pytest.param(PalmRollEnv, {"drop_spot": ("a", 0.0)}, "drop_spot", id="drop-spot-str"),
]


@pytest.mark.parametrize(("cls", "kwargs", "name"), BAD_ARGUMENTS)
def test_a_bad_keyword_value_raises_a_value_error_naming_the_argument(
    cls: type, kwargs: dict[str, Any], name: str
) -> None:
    with pytest.raises(ValueError, match=re.escape(name)):
        cls(**kwargs)


def test_an_unknown_prism_error_lists_the_catalogue() -> None:
    with pytest.raises(ValueError) as error:
        PalmRollEnv(prism="banana")
    for name in prism_names():
        assert name in str(error.value)


def test_human_rendering_is_not_offered_without_a_display(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match=r"render_mode='human'.*display"):
        PalmRollEnv(render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match="render_mode"):
            gym.make("GraspRoll-v0", render_mode="human")
    env = PalmRollEnv(render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array", "depth_array", "rgbd_tuple"]
    assert env.metadata["render_fps"] == 100
    env.close()


def test_good_unusual_arguments_are_accepted(make: Callable[..., gym.Env]) -> None:
    env = make(
        "PalmRoll-v0",
        prism=get_prism("trapezoid"),
        initial_face=np.int64(1),
        target_face=np.int64(3),
        frame_skip=np.int32(5),
        randomize=palm_roll_env.Randomization(mass=(0.2, 0.3)),
        drop_spot=(0.005, -0.01),
        com_offset=[0.0, 0.001, 0.0],
    ).unwrapped
    assert (env.initial_face, env.target_face, env.frame_skip) == (1, 3, 5)
    assert env.dt == pytest.approx(0.005)
    env.reset(seed=0)
    assert 0.2 <= env.simulated_prism.mass <= 0.3


def test_step_before_reset_and_a_wrong_action_shape_are_refused() -> None:
    env = PalmRollEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(26, dtype=np.float32))
    env.close()


# --- 9. behaviour ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "corrupt",
    [
        pytest.param(lambda data: data.qvel.__setitem__(slice(None), 1e30), id="huge-qvel"),
        pytest.param(lambda data: data.qpos.__setitem__(slice(None), np.nan), id="nan-qpos"),
        pytest.param(
            lambda data: data.xfrc_applied.__setitem__(slice(None), 1e30), id="huge-force"
        ),
    ],
)
def test_a_diverged_simulation_ends_the_episode_with_the_last_healthy_observation(
    corrupt: Callable[[Any], None], make: Callable[..., gym.Env]
) -> None:
    env = make("PalmRoll-v0", vision_noise_std=0.001)
    env.reset(seed=0)
    for _ in range(5):
        last, *_ = env.step(env.unwrapped.tilt_action(0.0))
    corrupt(env.unwrapped.sim.data)
    obs, reward, terminated, _, info = env.step(env.unwrapped.tilt_action(0.0))
    assert info["sim_unstable"] is True
    assert terminated is True
    assert info["is_success"] is False
    assert info["dropped"] is False
    assert np.isfinite(reward)
    for key in obs:
        assert np.all(np.isfinite(obs[key]))
        np.testing.assert_array_equal(obs[key], last[key])
    for key, value in numeric_values(info):
        assert np.all(np.isfinite(value)), key
    # A reset brings back a healthy simulation.
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(env.unwrapped.tilt_action(0.0))
    assert not info["sim_unstable"]
    assert not terminated


def test_a_huge_full_action_is_clipped_and_a_non_finite_one_raises_naming_its_entries(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", action_mode="full")
    u = env.unwrapped
    env.reset(seed=0)
    sim = u.sim
    before = sim.data.ctrl.copy()
    action = np.zeros(26, dtype=np.float32)
    action[[3, 7]] = np.nan, np.inf
    with pytest.raises(ValueError, match=r"entries \[3, 7\] are not finite"):
        env.step(action)
    np.testing.assert_array_equal(sim.data.ctrl, before)  # nothing was written
    env.step(np.full(26, 1e6, dtype=np.float32))
    ctrl = sim.data.ctrl[sim.actuator_ids]
    others = np.arange(len(ctrl)) != TILT
    np.testing.assert_allclose(ctrl[others], sim.ctrl_high[others])
    # The tilt is rate-limited in full mode too (the docstring: "in both modes"): one step of
    # tilt from the level palm.
    assert ctrl[TILT] == pytest.approx(u.max_tilt_rate * u.dt)


def test_a_nan_tilt_action_raises(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"entries \[0\] are not finite \(\[nan\]\)"):
        env.step(np.array([np.nan], dtype=np.float32))


def test_the_tilt_action_in_full_mode_holds_the_starting_pose_of_every_other_actuator(
    make: Callable[..., gym.Env],
) -> None:
    for env_id in ("PalmRoll-v0", "GraspRoll-v0"):
        env = make(env_id, action_mode="full")
        u = env.unwrapped
        env.reset(seed=0)
        start = u.sim.data.ctrl[u.sim.actuator_ids].copy()
        action = u.tilt_action(0.2)
        assert action.shape == (26,) and action.dtype == np.float32
        for step in range(1, 6):
            env.step(action)
            ctrl = u.sim.data.ctrl[u.sim.actuator_ids]
            others = np.arange(len(ctrl)) != TILT
            np.testing.assert_allclose(ctrl[others], start[others], atol=1e-6)
            assert ctrl[TILT] == pytest.approx(start[TILT] + step * u.max_tilt_rate * u.dt)


def test_the_prior_equals_the_simulated_prism_by_default(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0", prism="cube_offset_com", vision_vertices=5).unwrapped
    env.reset(seed=0)
    prior, simulated = env.prior, env.simulated_prism
    assert prior.prism == simulated == get_prism("cube_offset_com")
    np.testing.assert_array_equal(prior.prism.vertices3d(), simulated.vertices3d())
    np.testing.assert_array_equal(prior.prism.com, simulated.com)
    np.testing.assert_array_equal(prior.prism.inertia, simulated.inertia)
    assert prior.prism.mass == simulated.mass
    np.testing.assert_array_equal(prior.tracked_corners, env.sensor.model_points)
    assert prior.tracked_corners.shape == (5, 3)
    assert prior.inertia_x == pytest.approx(simulated.inertia[0, 0])


def test_a_prior_mass_changes_only_what_the_prior_claims(make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0", prior_mass=0.2).unwrapped
    env.reset(seed=0)
    assert env.prior.prism.mass == 0.2
    assert env.simulated_prism.mass == 0.5
    assert env.sim.model.body_mass[env.sim.object_body] == 0.5
    np.testing.assert_array_equal(env.prior.prism.vertices3d(), env.simulated_prism.vertices3d())
    assert env.prior.prism != env.simulated_prism


def _object_geom_names(env: Any) -> list[str]:
    model = env.sim.model
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in env.sim.object_geoms]


def test_rough_faces_add_bumps_to_the_simulation_but_not_to_the_prior(
    make: Callable[..., gym.Env],
) -> None:
    smooth = make("PalmRoll-v0").unwrapped
    rough = make("PalmRoll-v0", rough_faces=0.002).unwrapped
    rough.reset(seed=0)
    assert rough.prior.prism == get_prism("cube")
    assert not any("bump" in name for name in _object_geom_names(smooth))
    bumps = [name for name in _object_geom_names(rough) if "bump" in name]
    assert len(bumps) == 4 * get_prism("cube").n_faces
    assert rough.sim.model.ngeom == smooth.sim.model.ngeom + len(bumps)


def test_a_tilted_end_face_changes_the_simulated_mesh_but_not_the_prior(
    make: Callable[..., gym.Env],
) -> None:
    straight = make("PalmRoll-v0").unwrapped
    tilted = make("PalmRoll-v0", end_tilt=0.1).unwrapped
    assert tilted.prior.prism == straight.prior.prism
    assert not np.allclose(tilted.sim.model.mesh_vert, straight.sim.model.mesh_vert)


@pytest.mark.parametrize("prism", prism_names())
def test_the_env_lists_one_face_per_prism_face(prism: str) -> None:
    env = PalmRollEnv(prism=prism, require_reachable=False)
    assert len(env.unwrapped.faces) == get_prism(prism).n_faces
    assert env.faces == get_prism(prism).faces
    env.close()


@pytest.mark.parametrize(("prism", "k"), [("cube", 3), ("cube", 4), ("cube", 8), ("star", 20)])
def test_the_observation_shape_follows_vision_vertices(
    prism: str, k: int, make: Callable[..., gym.Env]
) -> None:
    env = make("PalmRoll-v0", prism=prism, vision_vertices=k)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (3 * k + 61,)
    assert env.observation_space["observation"].shape == (3 * k + 61,)
    assert obs in env.observation_space
    # The vision block is the world position of the tracked corners (no noise here).
    u = env.unwrapped
    pos, rot = u.sim.object_pose()
    np.testing.assert_allclose(
        obs["observation"][: 3 * k].reshape(k, 3), u.prior.tracked_corners @ rot.T + pos, atol=1e-12
    )


def test_the_tilt_action_commands_the_tilt_and_the_palm_reaches_it(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", target_face=2)
    u = env.unwrapped
    env.reset(seed=0)
    action = u.tilt_action(0.3)
    assert action.shape == (1,) and action.dtype == np.float32
    for _ in range(150):  # 1.5 s
        *_, info = env.step(action)
    assert info["palm_tilt"] == pytest.approx(0.3, abs=0.02)
    assert u.sim.data.ctrl[u.sim.actuator_ids[TILT]] == pytest.approx(0.3, abs=1e-6)


def test_tilt_actions_beyond_the_range_are_clipped() -> None:
    env = PalmRollEnv()
    low, high = env.sim.ctrl_low[TILT], env.sim.ctrl_high[TILT]
    np.testing.assert_array_equal(env.tilt_action(100.0), [1.0])
    np.testing.assert_array_equal(env.tilt_action(-100.0), [-1.0])
    assert env.tilt_action(high)[0] == pytest.approx(1.0)
    assert env.tilt_action(low)[0] == pytest.approx(-1.0)
    env.close()


@pytest.mark.parametrize("rate", [3.0, 1.0])
def test_the_tilt_is_rate_limited(rate: float, make: Callable[..., gym.Env]) -> None:
    env = make("PalmRoll-v0", max_tilt_rate=rate)
    u = env.unwrapped
    env.reset(seed=0)
    limit = rate * u.dt
    *_, info = env.step(u.tilt_action(1.0))
    assert u.sim.data.ctrl[u.sim.actuator_ids[TILT]] == pytest.approx(limit)
    assert 0.0 < info["palm_tilt"] <= limit + 1e-3
    for step in range(2, 11):
        *_, info = env.step(u.tilt_action(1.0))
        assert u.sim.data.ctrl[u.sim.actuator_ids[TILT]] == pytest.approx(step * limit)
        assert info["palm_tilt"] <= step * limit + 1e-3
    # Commanding back toward flat is rate-limited too.
    before = u.sim.data.ctrl[u.sim.actuator_ids[TILT]]
    env.step(u.tilt_action(-1.0))
    assert u.sim.data.ctrl[u.sim.actuator_ids[TILT]] == pytest.approx(before - limit)


def test_tilt_mode_holds_every_other_actuator_at_the_palm_up_pose(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0")
    u = env.unwrapped
    env.reset(seed=0)
    held = u.sim.data.ctrl[u.sim.actuator_ids].copy()
    for _ in range(20):
        env.step(u.tilt_action(0.5))
    ctrl = u.sim.data.ctrl[u.sim.actuator_ids]
    others = np.arange(len(ctrl)) != TILT
    np.testing.assert_array_equal(ctrl[others], held[others])


@pytest.mark.parametrize(("prism", "face"), [("cube", 0), ("cube", 3), ("trapezoid", 1)])
def test_palm_roll_starts_at_rest_on_the_initial_face(
    prism: str, face: int, make: Callable[..., gym.Env]
) -> None:
    target = (face + 2) % get_prism(prism).n_faces
    env = make("PalmRoll-v0", prism=prism, initial_face=face, target_face=target)
    obs, info = env.reset(seed=4)
    assert info["resting_face"] == face
    np.testing.assert_array_equal(info["object_velocity"], np.zeros(6))
    assert info["kinetic_energy"] == 0.0
    assert info["palm_tilt"] == pytest.approx(0.0, abs=1e-9)
    assert not info["is_success"] and not info["dropped"] and not info["sim_unstable"]
    assert info["time"] == 0.0
    # The desired goal is the target face's resting angle.
    angle = get_prism(prism).resting_orientation(target)
    np.testing.assert_allclose(obs["desired_goal"], [np.cos(angle), np.sin(angle)], atol=1e-12)
    # It stays put on the flat palm, touching it.
    for _ in range(30):
        *_, info = env.step(env.unwrapped.tilt_action(0.0))
    assert info["resting_face"] == face
    assert info["on_hand"]
    assert info["at_rest"]


@pytest.mark.parametrize("prism", prism_names())
def test_the_default_start_puts_the_object_at_the_palms_wrist_edge(prism: str) -> None:
    spec = get_prism(prism)
    for face in range(spec.n_faces):
        # A forward roll's start, also where the plan rules the roll out.
        target = (face + 1) % spec.n_faces
        env = PalmRollEnv(
            prism=prism, initial_face=face, target_face=target, require_reachable=False
        )
        assert env.roll_plan is not None and env.roll_plan.direction is RollDirection.FORWARD
        env.reset(seed=face)
        sim = env.sim
        corners = np.array([[0.0, y, z] for y, z in spec.hull_vertices])
        palm_pos, palm_rot = sim.palm_pose()
        obj_pos, obj_rot = sim.object_pose()
        in_hand = (corners @ obj_rot.T + obj_pos - palm_pos) @ palm_rot
        # The wrist-most corner sits START_EDGE_GAP inside the palm's wrist edge, give or take
        # the seeded jitter of the spot and its turn, so the object starts wholly on the palm.
        back = float(in_hand[:, 2].min())
        assert back > -0.5 * PALM_LENGTH
        assert back == pytest.approx(-0.5 * PALM_LENGTH + START_EDGE_GAP, abs=DROP_JITTER + 5e-4)
        env.close()


def test_the_wrist_side_reach_of_a_cube_is_half_its_side_and_follows_its_centre_of_mass() -> None:
    cube = get_prism("cube")
    assert [wrist_side_reach(cube, f) for f in range(4)] == pytest.approx([0.02] * 4)
    shifted = cube.with_changes(com_offset=(0.0, 0.0, 0.005))  # 5 mm along object z
    reaches = [wrist_side_reach(shifted, f) for f in range(4)]
    assert sorted(reaches) == pytest.approx([0.015, 0.02, 0.02, 0.025])


def test_a_given_drop_spot_overrides_the_default() -> None:
    env = PalmRollEnv(drop_spot=(0.0, 0.01))
    env.reset(seed=0)
    assert env.sim.com_in_hand()[2] == pytest.approx(0.01, abs=DROP_JITTER + 1e-6)


def test_a_cube_on_a_flat_palm_never_succeeds_when_the_target_is_another_face(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", target_face=2)
    env.reset(seed=3)
    for _ in range(100):
        _, reward, terminated, _, info = env.step(env.unwrapped.tilt_action(0.0))
        assert info["resting_face"] == 0
        assert not info["is_success"] and not terminated
        assert info["reward_success"] == 0.0
        # Face 2 is half a turn away: the whole distance weight.
        assert reward == pytest.approx(-DISTANCE_WEIGHT, rel=0.05)


def test_a_cube_resting_on_the_target_face_succeeds_after_the_rest_time(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", target_face=0)
    env.reset(seed=3)
    dt = env.unwrapped.dt
    step = 0
    terminated = False
    while not terminated and step < 100:
        _, reward, terminated, _, info = env.step(env.unwrapped.tilt_action(0.0))
        step += 1
    assert info["is_success"] and info["at_rest"] and terminated
    assert AT_REST_TIME <= step * dt <= AT_REST_TIME + 5 * dt
    assert reward == pytest.approx(SUCCESS_BONUS, abs=0.05)


def test_a_steep_slippery_palm_drops_the_object_with_the_drop_penalty(
    make: Callable[..., gym.Env],
) -> None:
    env = make("PalmRoll-v0", friction=0.3, require_reachable=False)
    env.reset(seed=3)
    for _ in range(400):
        _, reward, terminated, truncated, info = env.step(env.unwrapped.tilt_action(10.0))
        if terminated or truncated:
            break
    assert terminated and info["dropped"]
    assert not info["is_success"]
    assert info["reward_drop"] == -DROP_PENALTY
    assert reward < -DROP_PENALTY + 1e-9


@pytest.mark.parametrize("env_id", ["PalmRoll-v0", "GraspRoll-v0"])
def test_an_object_moved_far_from_the_hand_counts_as_dropped(
    env_id: str, make: Callable[..., gym.Env]
) -> None:
    env = make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    u.sim.set_object_pose(np.array([1.0, 1.0, 1.0]), np.eye(3))
    _, reward, terminated, _, info = env.step(env.action_space.sample() * 0.0)
    assert info["dropped"] and terminated
    assert info["reward_drop"] == -DROP_PENALTY
    assert not info["is_success"]
    assert reward <= -DROP_PENALTY


def test_grasp_roll_starts_with_the_object_on_the_table_below_a_palm_down_hand(
    make: Callable[..., gym.Env],
) -> None:
    env = make("GraspRoll-v0", initial_face=1)
    _, info = env.reset(seed=0)
    u = env.unwrapped
    assert env.action_space.shape == (26,)
    palm_pos, palm_rot = u.sim.palm_pose()
    assert palm_rot[2, 1] == pytest.approx(-1.0, abs=1e-9)  # the palm normal points down
    top = float(np.max((u.simulated_prism.vertices3d() @ u.sim.object_pose()[1].T)[:, 2]))
    assert palm_pos[2] - (info["object_pos"][2] + top) == pytest.approx(0.06, abs=1e-6)
    np.testing.assert_array_equal(info["object_velocity"], np.zeros(6))
    # Holding the start pose, nothing falls and nothing ends for a while.
    hold = u.tilt_action(0.0)
    for _ in range(50):
        _, _, terminated, _, info = env.step(hold)
        assert not terminated
    assert not info["on_hand"] and not info["dropped"]
    assert np.linalg.norm(info["object_velocity"]) < 1e-6


def test_an_object_resting_on_the_table_touches_the_table_and_not_the_hand(
    make: Callable[..., gym.Env],
) -> None:
    env = make("GraspRoll-v0")
    u = env.unwrapped
    env.reset(seed=0)
    hold = u.tilt_action(0.0)
    for _ in range(50):
        *_, info = env.step(hold)
    assert u.sim.data.ncon > 0
    assert info["contact_count"] == 0, "the hand is well above the object"
    assert u.sim.object_touches_world() == (True, False)
    # Face 2 points up into the palm-down hand (the default target): still no success.
    assert info["resting_face"] == u.target_face == 2
    assert not info["on_hand"] and not info["at_rest"] and not info["is_success"]


def test_grasp_roll_fails_when_the_object_is_still_on_the_table_after_ten_seconds(
    make: Callable[..., gym.Env],
) -> None:
    env = make("GraspRoll-v0", frame_skip=50)
    u = env.unwrapped
    env.reset(seed=0)
    hold = u.tilt_action(0.0)
    ends = []
    for _ in range(205):  # 10.25 s
        _, _, terminated, _, info = env.step(hold)
        ends.append((terminated, info["dropped"], info["time"]))
        if terminated:
            break
    assert ends[-1][0] and ends[-1][1], ends[-1]
    assert ends[-1][2] == pytest.approx(10.0, abs=0.06)
