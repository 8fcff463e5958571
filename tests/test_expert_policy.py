"""ExpertPolicy: the predict contract, no access to the simulator, a grasp episode, the switch."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from controllers.expert_policy import ExpertPolicy, Phase


class _NoSim:
    """A proxy of the unwrapped env whose simulator attributes (``sim``, ``model``, ``data``)
    raise."""

    def __init__(self, base: Any) -> None:
        object.__setattr__(self, "_base", base)

    def __getattr__(self, name: str) -> Any:
        if name in ("sim", "model", "data"):
            raise AssertionError(f"the controller read env.unwrapped.{name}")
        return getattr(object.__getattribute__(self, "_base"), name)


class _Wrapped:
    def __init__(self, env: gym.Env[Any, Any]) -> None:
        self.unwrapped = _NoSim(env.unwrapped)


def _make(**kwargs: Any) -> gym.Env[Any, Any]:
    return gym.make("palm_roll_env:GraspRoll-v0", prism="cube", **kwargs)


def test_predict_contract_batched_and_no_sim() -> None:
    env = _make()
    policy = ExpertPolicy(_Wrapped(env), epsilon="impact")  # type: ignore[arg-type]
    obs, _ = env.reset(seed=0)
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    actions, state = policy.predict(batch, episode_start=np.array([True, True]))
    assert actions.shape == (2, 26) and actions.dtype == np.float32 and state is None
    assert np.all(np.abs(actions) <= 1.0)
    single, _ = policy.predict(obs, episode_start=np.array([True]))
    assert single.shape == (26,)
    for _ in range(5):
        single, _ = policy.predict(obs)
        obs, *_ = env.step(single)
    env.close()


def test_corrections_switch_changes_behaviour() -> None:
    env = gym.make("palm_roll_env:PalmRoll-v0", prism="cube", action_mode="full")
    on = ExpertPolicy(env, corrections=True, epsilon="impact")
    off = ExpertPolicy(env, corrections=False, epsilon="impact")
    obs, _ = env.reset(seed=0)
    # An object turned about the palm normal: the correction finger bends, without it none.
    k = len(env.unwrapped.prior.tracked_corners)
    on.predict(obs, episode_start=np.array([True]))
    off.predict(obs, episode_start=np.array([True]))
    turned = {key: value.copy() for key, value in obs.items()}
    corners = turned["observation"][: 3 * k].reshape(k, 3)
    centre = corners.mean(axis=0)
    angle = 0.3
    rot = np.array(
        [[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0, 0, 1.0]]
    )
    turned["observation"][: 3 * k] = ((corners - centre) @ rot.T + centre).ravel()
    a_on, _ = on.predict(turned)
    a_off, _ = off.predict(turned)
    assert not np.allclose(a_on, a_off)
    env.close()


@pytest.mark.slow
def test_the_expert_picks_the_cube_off_the_table_and_rolls_it_to_the_target_face() -> None:
    # The full task on a seed that works: grasp, lift, turn palm-up, release, settle on
    # the palm on the target face (the 1 kg cube).
    env = _make(mass=1.0)
    policy = ExpertPolicy(_Wrapped(env), epsilon="impact")  # type: ignore[arg-type]
    obs, info = env.reset(seed=0)
    assert not info["on_hand"]
    start = True
    phases = []
    for _ in range(1200):
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if not phases or phases[-1] != policy.phase():
            phases.append(policy.phase())
        if terminated or truncated:
            break
    assert info["is_success"] and not info["dropped"], (info, phases)
    assert info["resting_face"] == 2 and info["on_hand"]
    assert {Phase.LIFT, Phase.TURN, Phase.TRANSPORT, Phase.RELEASE} <= set(phases)
    # Palm up: the hand's y axis (palm normal) points up.
    layout = env.unwrapped.observation_layout
    _, palm_rot = layout.palm_pose(obs["observation"])
    assert palm_rot[2, 1] > 0.9
    env.close()


def test_the_corrections_stop_once_the_object_rests_on_the_target_face() -> None:
    # With the corrections pushing on after the roll, a 0.1 kg cube resting on the target
    # face kept touching bent fingers and never counted as at rest (4 of 20 seeds succeeded).
    env = _make(mass=0.1, initial_face=0, target_face=2)
    policy = ExpertPolicy(env)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert info["is_success"], info
    episode = policy.episode(0)
    assert episode is not None and episode.bend == 0.0 and episode.push is None
    env.close()


@pytest.mark.parametrize(
    ("prism", "degrees", "keep"),
    [
        ("star", 30.0, True),
        ("star", 36.5, True),
        ("star", 5.0, False),
        ("trapezoid", 5.0, False),
        ("cube", -14.0, False),
    ],
)
def test_the_palm_keeps_its_drop_tilt_only_for_an_object_held_turned_toward_the_next_face(
    prism: str, degrees: float, keep: bool
) -> None:
    # The held object's landing face turned about hand x by `degrees` past lying flat on
    # face 2: the drop tilt is kept through the landing only when it is turned well toward
    # the next face (the star, held about 30 deg turned); else the palm levels in the fall.
    env = gym.make("palm_roll_env:GraspRoll-v0", prism=prism)
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    episode = policy.new_episode(obs["observation"], obs["desired_goal"])
    assert policy.held_deviation(episode) == (-1, 0.0) and policy.keeps_tilt(episode) is False
    a = policy.prism.resting_orientation(2) + np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    episode.held_rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    face, deviation = policy.held_deviation(episode)
    assert deviation == pytest.approx(np.radians(degrees))
    assert face == (2 if abs(degrees) < 36.0 else 3)
    assert policy.keeps_tilt(episode) is keep
    env.close()


def test_in_palm_rolls_default_tilt_mode_the_expert_rolls_the_cube_two_faces() -> None:
    env = gym.make("palm_roll_env:PalmRoll-v0", prism="cube", initial_face=0, target_face=2)
    assert env.unwrapped.action_mode == "tilt"
    policy = ExpertPolicy(_Wrapped(env))  # type: ignore[arg-type]
    obs, info = env.reset(seed=0)
    start, terminated, truncated = True, False, False
    while not (terminated or truncated):
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        assert action.shape == (1,) and action.dtype == np.float32
        start = False
        obs, _, terminated, truncated, info = env.step(action)
    assert policy.phase() is Phase.ROLL
    assert info["is_success"] and int(info["resting_face"]) == 2
    env.close()


def test_the_expert_refuses_an_action_that_is_neither_full_nor_tilt() -> None:
    env = gym.make("palm_roll_env:PalmRoll-v0", prism="cube")
    env.unwrapped.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    with pytest.raises(ValueError, match=r"action_mode='full'.*takes \(3,\)"):
        ExpertPolicy(env)
    env.close()
