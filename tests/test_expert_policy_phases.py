"""ExpertPolicy's phase handlers, each on a constructed episode state: targets and next phase."""

from __future__ import annotations

import copy
import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from controllers import expert_policy
from controllers.expert_config import DEFAULT_EXPERT_CONFIG, ExpertConfig
from controllers.expert_policy import (
    ExpertEpisode,
    ExpertPolicy,
    Phase,
    PhaseStep,
    ReleaseCause,
)
from controllers.finger_corrections import PUSH_ANGLE
from controllers.hand_kinematics import FINGER_JOINTS
from controllers.palm_policies import PalmExpert
from palm_roll_env.constants import ARM_JOINTS, HAND_JOINTS

CFG = DEFAULT_EXPERT_CONFIG
GRASP_JOINTS = {j for f in ("MF", "RF", "TH") for j in FINGER_JOINTS[f]}


@pytest.fixture(scope="module")
def grasp() -> Any:
    """GraspRoll-v0 (cube), its expert and the first observation (palm-down, on the table)."""
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="cube")
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    yield env, policy, obs
    env.close()


@pytest.fixture(scope="module")
def palm() -> Any:
    """PalmRoll-v0 (cube, full action mode), its expert and the first observation."""
    env = gym.make("palm_roll_env:PalmRoll-v0", prism="cube", action_mode="full")
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    yield env, policy, obs
    env.close()


def _episode(policy: ExpertPolicy, obs: dict[str, np.ndarray]) -> ExpertEpisode:
    return policy.new_episode(obs["observation"], obs["desired_goal"])


def _planned(
    policy: ExpertPolicy, obs: dict[str, np.ndarray], phase: Phase, clock: float = 0.0
) -> ExpertEpisode:
    """An episode entering ``phase`` with the grasp planned (the yaw handler's last step),
    ``clock`` s into the episode."""
    episode = _episode(policy, obs)
    episode.t = CFG.yaw_time
    step = policy.decide(episode, obs["observation"])
    episode.enter(phase, step.targets)
    episode.clock = clock
    return episode


def _raised(policy: ExpertPolicy, obs: dict[str, np.ndarray], height: float) -> np.ndarray:
    """The observation vector with the object seen ``height`` above where it lies."""
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    vector[block] = (vector[block].reshape(-1, 3) + np.array([0.0, 0.0, height])).ravel()
    return vector


def _seen_turned(
    policy: ExpertPolicy, obs: dict[str, np.ndarray], rotation: np.ndarray
) -> np.ndarray:
    """The observation vector with the object seen turned by ``rotation`` (world 3x3) about
    the centre of its corners."""
    vector = obs["observation"].copy()
    block = policy.layout.blocks["vision"]
    corners = vector[block].reshape(-1, 3)
    centre = corners.mean(axis=0)
    vector[block] = ((corners - centre) @ rotation.T + centre).ravel()
    return vector


def test_a_new_episode_starts_at_yaw_palm_down_and_at_roll_palm_up(grasp: Any, palm: Any) -> None:
    for (_, policy, obs), phase in ((grasp, Phase.YAW), (palm, Phase.ROLL)):
        episode = _episode(policy, obs)
        assert episode.phase is phase and episode.t == 0.0 and episode.plan is None


def test_yaw_turns_the_hand_about_the_vertical_and_plans_the_grasp_at_its_end(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _episode(policy, obs)
    start_yaw = episode.start["mount_yaw"]
    episode.t = 0.5 * CFG.yaw_time
    halfway = policy.decide(episode, obs["observation"])
    assert halfway.next_phase is None and episode.plan is None
    assert start_yaw < halfway.targets["mount_yaw"] < math.pi
    episode.t = CFG.yaw_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.APPROACH and end.targets["mount_yaw"] == pytest.approx(math.pi)
    assert episode.plan is not None
    finger_face, thumb_face = episode.plan.faces
    normals = [np.array(policy.prism.faces[f].normal) for f in (finger_face, thumb_face)]
    assert float(normals[0] @ normals[1]) == pytest.approx(-1.0)  # the cube's opposing faces


def test_yaw_plans_the_grasp_with_the_configs_squeezes(
    grasp: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    env, _, obs = grasp
    seen: list[tuple[float, float]] = []
    original = expert_policy.plan_grasp

    def recording(*args: Any, **kwargs: Any) -> Any:
        seen.append((kwargs["squeeze"], kwargs["thumb_squeeze"]))
        return original(*args, **kwargs)

    monkeypatch.setattr(expert_policy, "plan_grasp", recording)
    plans = []
    for thumb in (CFG.grasp_squeeze, 0.012):
        config = ExpertConfig(thumb_squeeze=thumb)
        policy = ExpertPolicy(env, epsilon="impact", config=config)
        episode = _episode(policy, obs)
        episode.t = CFG.yaw_time
        policy.decide(episode, obs["observation"])
        plans.append(episode.plan)
    assert seen == [(CFG.grasp_squeeze, CFG.grasp_squeeze), (CFG.grasp_squeeze, 0.012)]
    # Only the thumb's tight pose goes deeper.
    first, second = plans
    assert first is not None and second is not None
    thumb = [j for j in first.joints if j.startswith("TH")]
    fingers = [j for j in first.joints if j[:2] in ("MF", "RF")]
    assert any(abs(first.joints[j] - second.joints[j]) > 1e-3 for j in thumb)
    assert all(first.joints[j] == pytest.approx(second.joints[j], abs=1e-6) for j in fingers)
    with pytest.raises(ValueError, match=r"ExpertConfig.thumb_squeeze must be .* >= 0"):
        ExpertConfig(thumb_squeeze=-0.001)


def test_approach_ends_at_the_open_pregrasp_above_the_planned_pose(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.APPROACH)
    assert episode.plan is not None
    begin = policy.decide(episode, obs["observation"])
    assert begin.next_phase is None and begin.targets == episode.start
    episode.t = CFG.approach_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.DESCEND
    for joint, value in episode.plan.open_joints.items():
        lift = CFG.approach_height if joint == "mount_z" else 0.0
        assert end.targets[joint] == pytest.approx(value + lift)


def test_descend_ends_at_the_open_planned_pose_and_starts_the_close(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.DESCEND)
    assert episode.plan is not None
    episode.t = CFG.descend_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.CLOSE
    for joint, value in episode.plan.open_joints.items():
        assert end.targets[joint] == pytest.approx(value)


def test_close_reaches_the_tight_grasp_and_adds_the_holding_torques_to_its_fingers(
    grasp: Any,
) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.CLOSE)
    assert episode.plan is not None and episode.held_com is None
    episode.t = CFG.close_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.LIFT and end.next_start is not None
    for joint, value in episode.plan.joints.items():
        assert end.next_start[joint] == pytest.approx(value)
    changed = {j for j in end.targets if end.targets[j] != end.next_start[j]}
    assert changed and changed <= GRASP_JOINTS
    assert episode.held_com is not None and episode.held_rot is not None


def test_lift_raises_the_hand_by_the_lift_height_holding_the_object(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.LIFT)
    z0 = episode.start["mount_z"]
    episode.t = 0.5 * CFG.lift_time
    halfway = policy.decide(episode, obs["observation"])
    assert halfway.next_phase is None
    assert halfway.targets["mount_z"] == pytest.approx(z0 + 0.5 * CFG.lift_height)
    episode.t = CFG.lift_time
    end = policy.decide(episode, _raised(policy, obs, CFG.lift_height))
    assert end.next_phase is Phase.TURN and end.next_start is not None
    assert end.next_start["mount_z"] == pytest.approx(z0 + CFG.lift_height)
    assert {j for j in end.targets if end.targets[j] != end.next_start[j]} <= GRASP_JOINTS


def test_turn_ends_palm_up_and_starts_the_transport(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.TURN)
    assert abs(episode.start["mount_roll"]) > 3.0  # palm-down
    episode.t = CFG.turn_time
    end = policy.decide(episode, _raised(policy, obs, CFG.lift_height))
    assert end.next_phase is Phase.TRANSPORT and end.next_start is not None
    assert end.next_start["mount_roll"] == pytest.approx(0.0)


@pytest.mark.parametrize("keep_tilt", [False, True])
def test_release_straightens_the_fingers_swings_the_thumb_and_slides_the_hand(
    grasp: Any, keep_tilt: bool
) -> None:
    _, policy, obs = grasp
    episode = _episode(policy, obs)
    start = {**episode.start, "mount_tilt": -0.15, "FFJ3": 0.8, "MFJ2": 0.6, "THJ5": 0.4}
    episode.enter(Phase.RELEASE, start)
    episode.slide = np.array([0.0, 0.0, 0.01])
    episode.keep_tilt = keep_tilt
    episode.t = CFG.release_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.SETTLE
    assert end.targets["FFJ3"] == 0.0 and end.targets["MFJ2"] == 0.0
    assert end.targets["THJ5"] == pytest.approx(CFG.thumb_release)
    assert end.targets["mount_z"] == pytest.approx(start["mount_z"] + 0.01)
    assert end.targets["mount_tilt"] == pytest.approx(-0.15 if keep_tilt else 0.0)
    assert end.targets["FFJ4"] == start["FFJ4"]  # the side joints stay put


def test_settle_levels_the_palm_and_hands_over_to_the_alignment_once_the_object_is_still(
    palm: Any,
) -> None:
    _, policy, obs = palm
    episode = _episode(policy, obs)
    episode.enter(Phase.SETTLE, {**episode.start, "mount_tilt": -0.1})
    old_palm = episode.palm
    episode.t = 0.5 * CFG.level_time
    first = policy.decide(episode, obs["observation"])  # one pose: no speed yet, still
    assert first.next_phase is None and -0.1 < first.targets["mount_tilt"] < 0.0
    assert episode.rest == pytest.approx(policy.dt)
    moved = _raised(policy, obs, 0.01)  # seen 1 cm higher a step later: moving
    assert policy.decide(episode, moved).next_phase is None and episode.rest == 0.0
    episode.rest = CFG.settle_time
    still = policy.decide(episode, moved)
    assert still.next_phase is Phase.ALIGN and episode.palm is old_palm


def test_settle_ends_under_vision_noise_once_the_object_rests(palm: Any) -> None:
    # Readings of the resting object scattered by 5 mm per corner: one reading's speed is
    # about 0.7 m/s, yet the settle ends within a second, not at its time-out.
    _, policy, obs = palm
    episode = _episode(policy, obs)
    episode.enter(Phase.SETTLE, episode.start)
    rng = np.random.default_rng(0)
    vision = policy.layout.blocks["vision"]
    steps = 0
    while True:
        vector = obs["observation"].copy()
        vector[vision] += rng.normal(0.0, 0.005, size=vector[vision].shape)
        steps += 1
        episode.t += policy.dt
        if policy.decide(episode, vector).next_phase is Phase.ALIGN:
            break
    assert steps * policy.dt < 1.0 < CFG.settle_timeout


def test_settle_gives_up_waiting_after_the_settle_timeout(palm: Any) -> None:
    _, policy, obs = palm
    episode = _episode(policy, obs)
    episode.enter(Phase.SETTLE, episode.start)
    episode.t = CFG.settle_timeout + policy.dt  # not yet seen still for settle_time
    assert policy.decide(episode, obs["observation"]).next_phase is Phase.ALIGN


def test_settle_raises_the_fingers_as_a_wall_when_the_object_lands_before_the_knuckles(
    palm: Any,
) -> None:
    env, policy, obs = palm  # the cube at PalmRoll-v0's start, near the palm's wrist edge
    episode = _episode(policy, obs)
    episode.enter(Phase.SETTLE, episode.start)
    episode.t = CFG.landing_wall_time
    step = policy.decide(episode, obs["observation"])
    assert episode.wall is True
    for f in ("FF", "MF", "RF", "LF"):
        assert step.targets[f"{f}J3"] == pytest.approx(episode.start[f"{f}J3"] + CFG.landing_wall)
    # Decided once: seen over the fingers later, the wall stays up until ALIGN.
    _, palm_rot = policy.layout.palm_pose(obs["observation"])
    beyond = _turned(env, obs["observation"], palm_rot @ np.array([0.0, 0.0, 0.08]))
    assert policy.decide(episode, beyond).targets["MFJ3"] == step.targets["MFJ3"]


def test_settle_raises_no_wall_under_an_object_over_the_fingers_or_when_switched_off(
    palm: Any,
) -> None:
    env, policy, obs = palm
    _, palm_rot = policy.layout.palm_pose(obs["observation"])
    beyond = _turned(env, obs["observation"], palm_rot @ np.array([0.0, 0.0, 0.08]))
    episode = _episode(policy, obs)
    episode.enter(Phase.SETTLE, episode.start)
    episode.t = CFG.landing_wall_time
    step = policy.decide(episode, beyond)
    assert episode.wall is False
    assert all(step.targets[f"{f}J3"] == episode.start[f"{f}J3"] for f in ("FF", "MF", "RF", "LF"))
    off = ExpertPolicy(env, epsilon="impact", config=ExpertConfig(landing_wall=0.0))
    quiet = _episode(off, obs)
    quiet.enter(Phase.SETTLE, quiet.start)
    quiet.t = CFG.landing_wall_time
    assert off.decide(quiet, obs["observation"]).targets["MFJ3"] == quiet.start["MFJ3"]
    assert quiet.wall is False


def test_align_lowers_the_raised_knuckles(palm: Any) -> None:
    _, policy, obs = palm
    episode = _episode(policy, obs)
    raised = {**episode.start, **{f"{f}J3": 0.5 for f in ("FF", "MF", "RF", "LF")}}
    episode.enter(Phase.ALIGN, raised)
    episode.t = 0.5 * CFG.align_time
    assert 0.0 < policy.decide(episode, obs["observation"]).targets["LFJ3"] < 0.5
    episode.t = CFG.align_time
    done = policy.decide(episode, obs["observation"])
    assert all(done.targets[f"{f}J3"] == 0.0 for f in ("FF", "MF", "RF", "LF"))


def test_align_straightens_the_splayed_side_joints_then_hands_over_to_a_new_roll(
    palm: Any,
) -> None:
    _, policy, obs = palm
    episode = _episode(policy, obs)
    splayed = {**episode.start, "MFJ4": -0.35, "RFJ4": 0.35, "THJ4": 1.2, "mount_tilt": 0.0}
    episode.enter(Phase.ALIGN, splayed)
    old_palm = episode.palm
    episode.t = 0.5 * CFG.align_time
    half = policy.decide(episode, obs["observation"])
    assert half.next_phase is None
    assert -0.35 < half.targets["MFJ4"] < 0.0 < half.targets["RFJ4"] < 0.35
    assert half.targets["MFJ3"] == splayed["MFJ3"] and half.targets["mount_tilt"] == 0.0
    episode.t = CFG.align_time
    done = policy.decide(episode, obs["observation"])
    assert done.next_phase is Phase.ROLL and episode.palm is not old_palm
    assert done.targets["MFJ4"] == 0.0 and done.targets["RFJ4"] == 0.0
    assert all(done.targets[j] == 0.0 for j in FINGER_JOINTS["TH"])  # the thumb lies flat


def test_roll_commands_the_palm_experts_tilt_and_stays_rolling(palm: Any) -> None:
    env, policy, obs = palm
    episode = _episode(policy, obs)
    step = policy.decide(episode, obs["observation"])
    reference = PalmExpert(env, epsilon="impact")
    theta = reference.tilt(reference.new_episode(obs["desired_goal"]), obs["observation"])
    assert step.next_phase is None and step.targets["mount_tilt"] == pytest.approx(theta)
    for f in ("FF", "MF", "RF", "LF"):  # no overshoot bend before a cycle
        assert step.targets[f"{f}J3"] == pytest.approx(episode.start[f"{f}J3"])


def _turned(env: Any, observation: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """``observation`` with the tracked corners turned 0.3 rad about world z (the palm-up
    palm's normal) around their centre and moved by ``shift`` (m, world)."""
    k = len(env.unwrapped.prior.tracked_corners)
    turned = observation.copy()
    corners = turned[: 3 * k].reshape(k, 3)
    centre = corners.mean(axis=0)
    c, s = math.cos(0.3), math.sin(0.3)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    turned[: 3 * k] = ((corners - centre) @ rot.T + centre + shift).ravel()
    return turned


def test_roll_pushes_with_a_finger_against_an_object_turned_about_the_palm_normal(
    palm: Any,
) -> None:
    env, policy, obs = palm
    turned = _turned(env, obs["observation"], np.zeros(3))
    episode = _episode(policy, obs)
    policy.decide(episode, obs["observation"])
    step = policy.decide(episode, turned)
    assert episode.push in ("FF", "MF", "RF", "LF")
    pushed = f"{episode.push}J3"
    assert step.targets[pushed] == pytest.approx(episode.start[pushed] + PUSH_ANGLE)
    off = ExpertPolicy(env, corrections=False, epsilon="impact")
    quiet = _episode(off, obs)
    off.decide(quiet, obs["observation"])
    step_off = off.decide(quiet, turned)
    assert quiet.push is None and step_off.targets[pushed] == quiet.start[pushed]


def test_roll_does_not_push_against_a_turned_object_that_lies_over_the_fingers(
    palm: Any,
) -> None:
    env, policy, obs = palm
    _, palm_rot = policy.layout.palm_pose(obs["observation"])
    beyond = palm_rot @ np.array([0.0, 0.0, 0.08])  # 8 cm toward the fingertips
    turned = _turned(env, obs["observation"], beyond)
    episode = _episode(policy, obs)
    policy.decide(episode, obs["observation"])
    step = policy.decide(episode, turned)
    assert episode.push is None
    for f in ("FF", "MF", "RF", "LF"):
        assert step.targets[f"{f}J3"] == pytest.approx(episode.start[f"{f}J3"] + episode.bend)


@pytest.fixture(scope="module")
def at_transport() -> Any:
    """The cube's episode run until the transport begins: env, observation, episode."""
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="cube", mass=1.0)
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    start = True
    while policy.phase() is not Phase.TRANSPORT:
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, *_ = env.step(action)
    episode = policy.episode(0)
    assert episode is not None and episode.transport is None
    yield env, obs, episode
    env.close()


def _transport_step(
    at_transport: Any, t: float, spot: tuple[float, float] | None = None, **config: Any
) -> tuple[ExpertEpisode, PhaseStep]:
    env, obs, episode = at_transport
    if spot is not None:
        config.setdefault("plan_drop_spot", False)  # a given spot, as GraspRoll's drop_spot
    policy = ExpertPolicy(env, epsilon="impact", config=ExpertConfig(**config))
    state = copy.deepcopy(episode)
    state.t = t
    if spot is not None:
        state.drop_spot = spot
    return state, policy.decide(state, obs["observation"])


@pytest.mark.slow
def test_transport_plans_its_path_and_tilts_the_palm_fingertips_up(at_transport: Any) -> None:
    state, step = _transport_step(at_transport, 0.5 * CFG.transport_time)
    assert state.transport is not None and state.landing is not None
    assert step.next_phase is None and state.released_by is None
    assert -CFG.drop_tilt <= state.drop_tilt <= 0.0
    assert state.drop_tilt <= step.targets["mount_tilt"] <= 0.0


@pytest.mark.slow
def test_transport_releases_when_the_landing_reaches_the_drop_spot(at_transport: Any) -> None:
    probe, _ = _transport_step(at_transport, CFG.transport_time)
    assert probe.landing is not None
    spot = tuple(float(v) for v in probe.landing)
    state, step = _transport_step(at_transport, CFG.transport_time, spot)
    assert step.next_phase is Phase.RELEASE and state.released_by is ReleaseCause.REACHED
    assert step.next_start is not None
    assert {j for j in step.targets if step.targets[j] != step.next_start[j]} <= GRASP_JOINTS


@pytest.mark.slow
def test_transport_releases_at_the_timeout_with_a_slide_toward_the_spot(at_transport: Any) -> None:
    state, step = _transport_step(at_transport, 10.0, (0.0, -0.04))
    assert step.next_phase is Phase.RELEASE and state.released_by is ReleaseCause.TIMEOUT
    assert 0.0 < float(np.linalg.norm(state.slide)) <= CFG.release_slide_max + 1e-12


@pytest.mark.slow
def test_transport_plans_the_drop_spot_from_the_roll_that_follows(at_transport: Any) -> None:
    # Held to land on face 2: with face 2 the target nothing rolls and the default spot stays;
    # with face 1 the roll goes toward the wrist and the spot moves toward the fingertips.
    fixed, _ = _transport_step(at_transport, 0.01, plan_drop_spot=False)
    assert fixed.drop_spot == CFG.drop_spot and fixed.drop_plan is None  # not planned
    state, _ = _transport_step(at_transport, 0.01)  # planned by default
    assert state.drop_spot == CFG.drop_spot and state.drop_plan is not None
    assert state.drop_plan.roll is None
    env, obs, episode = at_transport
    policy = ExpertPolicy(env, epsilon="impact")
    state = copy.deepcopy(episode)
    state.palm.target = 1
    state.t = 0.01
    policy.decide(state, obs["observation"])
    assert state.drop_plan is not None and state.drop_plan.roll is not None
    assert state.drop_plan.roll.direction.sign == -1
    assert state.drop_spot == pytest.approx((0.0, CFG.drop_reach[1]))


def test_the_config_refuses_a_phase_time_that_is_not_positive() -> None:
    with pytest.raises(ValueError, match=r"ExpertConfig.turn_time must be .* > 0, got -1.0"):
        ExpertConfig(turn_time=-1.0)
    with pytest.raises(ValueError, match=r"held_gain must be in \(0, 1\], got 0.0"):
        ExpertConfig(held_gain=0.0)


def test_the_roll_starts_over_the_fewest_faces_and_restarts_as_the_palm_expert_does() -> None:
    # family:568948:3 resting on face 4 at hand z 1.8 cm, target face 1: three faces back or
    # five forward, both fit; the palm expert's rule rolls forward.
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="family:568948:3", target_face=1)
    try:
        policy = ExpertPolicy(env, epsilon="impact")
        reference = PalmExpert(env, epsilon="impact")
        spot = (0.0, 0.018)
        assert reference.roll_direction(4, 1, spot) == 1
        assert policy.palm.roll_direction(4, 1, spot) == -1
        # A restart names the direction it prefers: the palm expert's rule decides.
        assert policy.palm.roll_direction(4, 1, spot, prefer=1) == 1
        assert policy.palm.roll_direction(1, 1, spot) == reference.roll_direction(1, 1, spot)
    finally:
        env.close()


# --- REGRASP: the object seen on the table after the lift, or back on it --------------------


def test_the_object_is_seen_on_the_table_only_while_it_lies_there(grasp: Any) -> None:
    _, policy, obs = grasp
    assert policy.seen_on_table(obs["observation"])
    assert not policy.seen_on_table(_raised(policy, obs, 2.0 * CFG.table_clearance))


def test_a_lift_that_leaves_the_object_on_the_table_regrasps(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.LIFT, clock=3.0)
    episode.t = CFG.lift_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.REGRASP and end.next_start is not None


def test_a_lift_that_raises_the_object_turns(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.LIFT, clock=3.0)
    episode.t = CFG.lift_time
    end = policy.decide(episode, _raised(policy, obs, CFG.lift_height))
    assert end.next_phase is Phase.TURN


@pytest.mark.parametrize(("clock", "regrasps"), [(9.0, 0), (3.0, CFG.max_regrasps)])
def test_no_regrasp_when_the_table_limit_is_too_near_or_the_regrasps_are_spent(
    grasp: Any, clock: float, regrasps: int
) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.LIFT, clock=3.0)
    episode.clock = clock
    episode.regrasps = regrasps
    assert not policy.can_regrasp(episode)
    episode.t = CFG.lift_time
    end = policy.decide(episode, obs["observation"])
    assert end.next_phase is Phase.TURN


def test_the_regrasp_deadline_counts_the_whole_new_grasp(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.LIFT, clock=3.0)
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
    episode = _planned(policy, obs, Phase.TURN, clock=3.0)
    steps = math.ceil(CFG.table_seen_time / policy.dt - 1e-9)
    for _ in range(steps - 1):
        episode.t += policy.dt
        assert policy.decide(episode, obs["observation"]).next_phase is None
    episode.t += policy.dt
    assert policy.decide(episode, obs["observation"]).next_phase is Phase.REGRASP


def test_a_single_reading_near_the_table_is_no_fall(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.TURN, clock=3.0)
    lifted = _raised(policy, obs, CFG.lift_height)
    for vector in (obs["observation"], lifted, obs["observation"], lifted):
        episode.t += policy.dt
        assert policy.decide(episode, vector).next_phase is None


def test_the_regrasp_opens_rises_turns_palm_down_and_starts_over_at_yaw(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.REGRASP, clock=3.0)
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


@pytest.mark.parametrize("prism", ["family:317382:12", "cube"])
def test_the_regrasp_takes_another_pair_of_faces_than_the_grasp_that_did_not_hold(
    prism: str,
) -> None:
    # family:317382:12 has four pairs across the hand and fell out of its first (docs/notes/
    # full_expert.md); the cube has one, which the regrasp takes again.
    env = gym.make("palm_roll_env:GraspRoll-v0", prism=prism)
    try:
        policy = ExpertPolicy(env, epsilon="impact")
        obs, _ = env.reset(seed=0)
        episode = _planned(policy, obs, Phase.YAW, clock=3.0)
        assert episode.plan is not None
        failed = episode.plan.faces
        episode.forget_grasp(CFG.held_gain)
        assert episode.failed_pairs == [failed]
        episode.t = CFG.yaw_time
        assert policy.decide(episode, obs["observation"]).next_phase is Phase.APPROACH
        assert episode.plan is not None
        assert (set(episode.plan.faces) != set(failed)) == (prism != "cube")
    finally:
        env.close()


def test_a_regrasp_gives_up_on_an_object_fallen_onto_an_end_face(grasp: Any) -> None:
    _, policy, obs = grasp
    episode = _planned(policy, obs, Phase.YAW, clock=3.0)
    episode.forget_grasp(CFG.held_gain)
    # Stand the cube up: its x axis (world y on the table) turned onto the vertical.
    turn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    vector = _seen_turned(policy, obs, turn)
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
    episode = _planned(policy, obs, Phase.YAW, clock=3.0)
    episode.forget_grasp(CFG.held_gain)
    c, s = math.cos(turn), math.sin(turn)
    vector = _seen_turned(policy, obs, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    episode.t = policy.dt
    policy.decide(episode, vector)
    assert episode.yaw_goal is not None and abs(episode.yaw_goal) <= math.pi
    _, rot = policy._pose.pose(vector[policy.layout.blocks["vision"]].reshape(-1, 3))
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
    arm = obs["observation"][policy.layout.blocks["arm_qpos"]]
    yaw = float(arm[ARM_JOINTS.index("mount_yaw")])
    band = CFG.regrasp_yaw_deadband
    for extra, expected in ((0.5 * band, yaw), (2.0 * band, None)):
        c, s = math.cos(math.pi + extra), math.sin(math.pi + extra)
        seen = _seen_turned(policy, obs, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
        goal = policy.yaw_along_edges(seen)
        if expected is not None:
            assert goal == pytest.approx(expected)
        else:
            assert abs(goal - yaw) > band


# --- ROLL: the fingers' cup -----------------------------------------------------------------


def _cube_roll(target: int, spot_z: float, config: ExpertConfig = CFG, corrections: bool = True):
    """PalmRoll-v0 (cube, full action) from face 0 at hand z ``spot_z`` to ``target``: the
    expert, its episode after the roll's first step, that step and the observation vector."""
    env = gym.make(
        "palm_roll_env:PalmRoll-v0",
        prism="cube",
        action_mode="full",
        target_face=target,
        drop_spot=(0.0, spot_z),
    )
    policy = ExpertPolicy(env, epsilon="impact", config=config, corrections=corrections)
    obs, _ = env.reset(seed=0)
    env.close()
    episode = _episode(policy, obs)
    step = policy.decide(episode, obs["observation"])
    return policy, episode, step, obs["observation"]


MIDDLE = tuple(f"{f}J2" for f in ("FF", "MF", "RF", "LF"))


def test_the_cup_curls_the_middle_joints_on_a_forward_roll_whose_target_lies_before_them() -> None:
    _, episode, step, _ = _cube_roll(1, 0.0)
    assert episode.palm.direction == 1 and episode.cup.up
    assert all(step.targets[j] == pytest.approx(CFG.roll_cup) for j in MIDDLE)
    for config, corrections in ((ExpertConfig(roll_cup=0.0), True), (CFG, False)):
        _, off, quiet, _ = _cube_roll(1, 0.0, config, corrections)
        assert all(quiet.targets[j] == pytest.approx(off.start[j]) for j in MIDDLE)


def test_no_cup_where_the_target_lies_beyond_it_or_the_roll_goes_toward_the_wrist() -> None:
    # One face forward from 7 cm ends beyond the middle joints; from 3 cm to face 3 the
    # fewest faces are one toward the wrist.
    for target, spot_z, direction in ((1, 0.07, 1), (3, 0.03, -1)):
        _, episode, step, _ = _cube_roll(target, spot_z)
        assert episode.palm.direction == direction and episode.cup.up is False
        assert all(step.targets[j] == pytest.approx(episode.start[j]) for j in MIDDLE)


def test_the_cup_lowers_once_the_rolled_object_is_still_and_not_before() -> None:
    policy, episode, _, observation = _cube_roll(1, 0.0)
    steps = round(CFG.roll_cup_hold / policy.dt)
    for _ in range(steps + 2):  # still, but on the face the leg began on: the cup stands
        step = policy.decide(episode, observation)
    assert episode.cup.lowering is None
    assert all(step.targets[j] == pytest.approx(CFG.roll_cup) for j in MIDDLE)
    policy, episode, _, observation = _cube_roll(1, 0.0)
    episode.cup.face = (episode.cup.face + 1) % 4  # as if it had rolled on and come to rest
    for _ in range(steps):
        policy.decide(episode, observation)
    assert episode.cup.lowering is not None
    step = policy.decide(episode, observation)
    assert all(0.0 < step.targets[j] < CFG.roll_cup for j in MIDDLE)
