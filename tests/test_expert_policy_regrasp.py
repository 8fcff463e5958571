"""ExpertPolicy's regrasp: the object seen on the table after the lift, or back on it."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from controllers.expert_config import DEFAULT_EXPERT_CONFIG, ExpertConfig
from controllers.expert_policy import ExpertEpisode, ExpertPolicy, Phase
from palm_roll_env.constants import ARM_JOINTS, HAND_JOINTS

CFG = DEFAULT_EXPERT_CONFIG


@pytest.fixture(scope="module")
def grasp() -> Any:
    """GraspRoll-v0 (cube), its expert and the first observation (the cube on the table)."""
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="cube")
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    yield env, policy, obs
    env.close()


def _raised(policy: ExpertPolicy, obs: dict[str, np.ndarray], height: float) -> np.ndarray:
    """The observation vector with the object seen ``height`` above where it lies."""
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    vector[block] = (vector[block].reshape(-1, 3) + np.array([0.0, 0.0, height])).ravel()
    return vector


def _at(policy: ExpertPolicy, obs: dict[str, np.ndarray], phase: Phase) -> ExpertEpisode:
    """An episode entering ``phase`` with the grasp planned (the yaw handler's last step)."""
    episode = policy.new_episode(obs["observation"], obs["desired_goal"])
    episode.t = CFG.yaw_time
    step = policy.decide(episode, obs["observation"])
    episode.enter(phase, step.targets)
    episode.clock = 3.0  # about where the first lift ends
    return episode


def test_the_object_is_seen_on_the_table_only_while_it_lies_there(grasp: Any) -> None:
    _, policy, obs = grasp
    assert policy.seen_on_table(obs["observation"])
    assert not policy.seen_on_table(_raised(policy, obs, 2.0 * CFG.table_clearance))


def test_a_lift_that_leaves_the_object_on_the_table_regrasps(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.LIFT)
    episode.t = CFG.lift_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.REGRASP and end.next_start is not None


def test_a_lift_that_raises_the_object_turns(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.LIFT)
    episode.t = CFG.lift_time
    end = policy.decide(episode, _raised(policy, obs, CFG.lift_height))
    assert end.next_phase is Phase.TURN


@pytest.mark.parametrize(("clock", "regrasps"), [(9.0, 0), (3.0, CFG.max_regrasps)])
def test_no_regrasp_when_the_table_limit_is_too_near_or_the_regrasps_are_spent(
    grasp: Any, clock: float, regrasps: int
) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.LIFT)
    episode.clock = clock
    episode.regrasps = regrasps
    assert not policy.can_regrasp(episode)
    episode.t = CFG.lift_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.TURN


def test_the_regrasp_deadline_counts_the_whole_new_grasp(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.LIFT)
    needed = (
        CFG.regrasp_time
        + CFG.yaw_time
        + CFG.approach_time
        + CFG.descend_time
        + CFG.close_time
        + CFG.lift_time
    )
    episode.clock = CFG.regrasp_deadline - needed - 0.01
    assert policy.can_regrasp(episode)
    episode.clock = CFG.regrasp_deadline - needed + 0.01
    assert not policy.can_regrasp(episode)


def test_a_fall_in_the_turn_regrasps_once_seen_on_the_table_long_enough(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.TURN)
    steps = math.ceil(CFG.table_seen_time / policy.dt - 1e-9)
    for _ in range(steps - 1):
        episode.t += policy.dt
        assert policy.decide(episode, obs["observation"]).next_phase is None
    episode.t += policy.dt
    assert policy.decide(episode, obs["observation"]).next_phase is Phase.REGRASP


def test_a_single_reading_near_the_table_is_no_fall(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.TURN)
    lifted = _raised(policy, obs, CFG.lift_height)
    for vector in (obs["observation"], lifted, obs["observation"], lifted):
        episode.t += policy.dt
        assert policy.decide(episode, vector).next_phase is None


def test_the_regrasp_opens_rises_turns_palm_down_and_starts_over_at_yaw(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.REGRASP)
    episode.start = {**episode.start, "mount_roll": 0.5 * math.pi, "THJ4": 1.2, "MFJ3": 1.0}
    z0 = episode.start["mount_z"]
    time = policy.regrasp_time(0.5 * math.pi, episode.home["mount_roll"])
    assert time == pytest.approx(CFG.regrasp_time + 0.5 * CFG.turn_time)
    episode.t = 0.5 * time
    assert policy.decide(episode, obs["observation"]).next_phase is None
    assert episode.plan is not None and episode.regrasps == 0
    episode.t = time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.YAW
    assert end.targets["mount_z"] == pytest.approx(z0 + CFG.regrasp_rise)
    assert end.targets["mount_roll"] == pytest.approx(episode.home["mount_roll"])
    for joint in HAND_JOINTS:
        assert end.targets[joint] == pytest.approx(episode.home[joint])
    assert episode.plan is None and episode.transport is None and episode.regrasps == 1
    assert episode.table.count == 0


def test_a_regrasp_gives_up_on_an_object_fallen_onto_an_end_face(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.YAW)
    episode.forget_grasp(CFG.held_gain)
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    corners = vector[block].reshape(-1, 3)
    centre = corners.mean(axis=0)
    # Stand the cube up: its x axis (world y on the table) turned onto the vertical.
    turn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    vector[block] = ((corners - centre) @ turn.T + centre).ravel()
    episode.t = CFG.yaw_time
    step = policy.decide(episode, vector)
    assert step.next_phase is None and episode.gave_up and episode.plan is None
    episode.t += policy.dt
    assert policy.decide(episode, vector).next_phase is None


def test_the_config_refuses_a_negative_or_fractional_regrasp_count() -> None:
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="max_regrasps"):
            ExpertConfig(max_regrasps=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("turn", [math.radians(70.0), math.radians(-35.0), math.radians(150.0)])
def test_a_regrasp_turns_the_hand_along_the_edges_of_an_object_turned_on_the_table(
    grasp: Any, turn: float
) -> None:
    _, policy, obs = grasp
    episode = _at(policy, obs, Phase.YAW)
    episode.forget_grasp(CFG.held_gain)
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    corners = vector[block].reshape(-1, 3)
    centre = corners.mean(axis=0)
    c, s = math.cos(turn), math.sin(turn)
    about_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    vector[block] = ((corners - centre) @ about_z.T + centre).ravel()
    episode.t = policy.dt
    policy.decide(episode, vector)
    assert episode.yaw_goal is not None and abs(episode.yaw_goal) <= math.pi
    _, rot = policy._pose.pose(vector[block].reshape(-1, 3))
    arm = vector[policy.layout.blocks["arm_qpos"]].copy()
    arm[ARM_JOINTS.index("mount_yaw")] = episode.yaw_goal
    policy.kin.set_joints(np.zeros(24), arm)
    _, palm_rot = policy.kin.palm_pose()
    assert float(palm_rot[:, 0] @ rot[:, 0]) == pytest.approx(1.0, abs=1e-6)  # same way round


def test_the_first_yaw_turns_to_the_tables_start_not_to_the_seen_edges(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = policy.new_episode(obs["observation"], obs["desired_goal"])
    episode.t = CFG.yaw_time
    step = policy.decide(episode, obs["observation"])
    assert episode.yaw_goal is None and step.targets["mount_yaw"] == pytest.approx(math.pi)


def test_a_regrasp_turn_just_past_the_yaw_range_stops_at_its_end() -> None:
    """From the first grasp's yaw pi a small turn beyond the range stops at pi, a larger one
    goes round the other way to the same orientation, one inside the range is taken."""
    slack = CFG.regrasp_yaw_slack
    assert ExpertPolicy.yaw_goal(math.pi, 0.5 * slack, slack) == pytest.approx(math.pi)
    assert ExpertPolicy.yaw_goal(math.pi, -0.3, slack) == pytest.approx(math.pi - 0.3)
    beyond = ExpertPolicy.yaw_goal(math.pi, 0.5, slack)
    assert beyond == pytest.approx(0.5 - math.pi)
    assert ExpertPolicy.yaw_goal(0.2, 2.0 * math.pi + 0.1, slack) == pytest.approx(0.3)


def test_a_regrasp_keeps_the_yaw_for_an_object_that_has_hardly_turned(grasp: Any) -> None:
    """The fixture's hand (yaw 0) has its x axis against the cube's: the cube turned by pi
    plus a little lies along it, by pi plus more than the dead band does not."""
    _, policy, obs = grasp
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    corners = vector[block].reshape(-1, 3)
    centre = corners.mean(axis=0)
    yaw = float(vector[policy.layout.blocks["arm_qpos"]][ARM_JOINTS.index("mount_yaw")])
    band = CFG.regrasp_yaw_deadband
    for extra, expected in ((0.5 * band, yaw), (2.0 * band, None)):
        c, s = math.cos(math.pi + extra), math.sin(math.pi + extra)
        about_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        seen = vector.copy()
        seen[block] = ((corners - centre) @ about_z.T + centre).ravel()
        goal = policy.yaw_along_edges(seen)
        if expected is not None:
            assert goal == pytest.approx(expected)
        else:
            assert abs(goal - yaw) > band
