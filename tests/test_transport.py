"""Transport to the drop location (Section V): the path, the release test, the landing."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from controllers.expert_config import DEFAULT_EXPERT_CONFIG
from controllers.expert_policy import ExpertPolicy, Phase, ReleaseCause
from controllers.grasp import FAR_POSTURE
from controllers.hand_kinematics import HandKinematics
from controllers.transport import landing_point, plan_transport, reached_drop, release_slide

RELEASE_SLIDE_MAX = DEFAULT_EXPERT_CONFIG.release_slide_max
TRANSPORT_IK_TOLERANCE = DEFAULT_EXPERT_CONFIG.transport_ik_tolerance

FINGERS = ("MF", "RF", "TH")


@pytest.fixture(scope="module")
def hand() -> tuple[HandKinematics, dict[str, np.ndarray], dict[str, float], np.ndarray]:
    """The kinematics in the grasp IK's far posture, its fingertips and a held object's com."""
    kin = HandKinematics()
    kin.set_joints(np.zeros(24), np.zeros(6))
    kin.set_named(FAR_POSTURE)
    joints = kin.joint_vector()
    palm_pos, palm_rot = kin.palm_pose()
    tips = {f: palm_rot.T @ (kin.tip(f) - palm_pos) for f in FINGERS}
    com = 0.5 * (tips["MF"] + tips["TH"])
    return kin, tips, joints, com


def test_the_desired_com_path_ends_at_a_reachable_drop_location(hand) -> None:  # type: ignore[no-untyped-def]
    kin, tips, joints, com = hand
    goal = com + np.array([0.0, -0.01, 0.0])  # 1 cm toward the palm: inside the workspace
    path = plan_transport(kin, tips, joints, com, goal)
    assert path.complete
    np.testing.assert_allclose(path.com_at(0.0), com)
    np.testing.assert_allclose(path.com_at(path.length), goal, atol=1e-12)
    np.testing.assert_allclose(path.com_at(10.0), goal, atol=1e-12)  # clipped to the end
    assert np.all(path.errors <= TRANSPORT_IK_TOLERANCE)
    # The fingers follow: at the end the IK puts each fingertip 1 cm lower.
    kin.set_named(path.joints_at(path.length))
    palm_pos, palm_rot = kin.palm_pose()
    for f in FINGERS:
        moved = palm_rot.T @ (kin.tip(f) - palm_pos) - tips[f]
        np.testing.assert_allclose(moved, [0.0, -0.01, 0.0], atol=TRANSPORT_IK_TOLERANCE)


def test_the_path_ends_at_the_edge_of_the_fingers_workspace(hand) -> None:  # type: ignore[no-untyped-def]
    kin, tips, joints, com = hand
    goal = com + np.array([0.0, 0.0, -0.10])  # 10 cm toward the wrist: the thumb cannot
    path = plan_transport(kin, tips, joints, com, goal)
    assert not path.complete
    assert 0.0 < path.length < 0.10
    assert np.all(path.errors <= TRANSPORT_IK_TOLERANCE)
    np.testing.assert_allclose(path.end, com + path.length * np.array([0.0, 0.0, -1.0]))


def test_plan_transport_rejects_a_bad_step(hand) -> None:  # type: ignore[no-untyped-def]
    kin, tips, joints, com = hand
    with pytest.raises(ValueError, match="step=0"):
        plan_transport(kin, tips, joints, com, com, step=0.0)


def test_landing_point_falls_straight_down() -> None:
    com = np.array([0.01, 0.05, 0.03])
    np.testing.assert_allclose(landing_point(com, 0.03, np.array([0.0, -1.0, 0.0])), [0.01, 0.03])
    # Fingertips raised by a: gravity has a -z part in the hand frame; the landing moves
    # gap * tan(a) toward the wrist.
    a = 0.15
    down = np.array([0.0, -math.cos(a), -math.sin(a)])
    np.testing.assert_allclose(
        landing_point(com, 0.03, down), [0.01, 0.03 - 0.03 * math.tan(a)], atol=1e-12
    )
    with pytest.raises(ValueError, match="does not point into the palm"):
        landing_point(com, 0.03, np.array([0.0, 1.0, 0.0]))


def test_reached_drop_is_a_tolerance_in_the_palm_plane() -> None:
    assert reached_drop(np.array([0.001, 0.021]), (0.0, 0.02), 0.003)
    assert not reached_drop(np.array([0.0, 0.025]), (0.0, 0.02), 0.003)


def test_release_slide_covers_the_rest_toward_the_spot_up_to_its_limit() -> None:
    np.testing.assert_allclose(release_slide(np.array([0.0, 0.02]), (0.0, 0.02)), 0.0)
    slide = release_slide(np.array([0.0, 0.03]), (0.0, 0.02), gain=0.5, limit=0.1)
    np.testing.assert_allclose(slide, [0.0, 0.0, 0.02])
    # A landing short of the spot (toward the wrist) is not pulled forward.
    np.testing.assert_allclose(release_slide(np.array([0.0, 0.0]), (0.0, 0.02)), 0.0)
    far = release_slide(np.array([0.05, 0.2]), (0.0, 0.02))
    assert np.linalg.norm(far) == pytest.approx(RELEASE_SLIDE_MAX)
    with pytest.raises(ValueError, match="gain=0"):
        release_slide(np.array([0.0, 0.03]), (0.0, 0.02), gain=0.0)


def _run_to_transport(env: gym.Env, policy: ExpertPolicy) -> dict:  # type: ignore[type-arg]
    obs, _ = env.reset(seed=0)
    start = True
    while policy.phase() is not Phase.TRANSPORT:
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, *_ = env.step(action)
    return obs


@pytest.mark.slow
def test_the_release_triggers_when_the_object_reaches_the_drop_location() -> None:
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="cube", mass=1.0)
    policy = ExpertPolicy(env, epsilon="impact")
    obs = _run_to_transport(env, policy)
    action, _ = policy.predict(obs)  # the first transport step predicts the landing
    obs, *_ = env.step(action)
    episode = policy.episode(0)
    assert episode is not None and episode.released_by is None
    # The spot where the held object would land now: the transport has reached it.
    assert episode.landing is not None
    episode.drop_spot = (float(episode.landing[0]), float(episode.landing[1]))
    policy.predict(obs)
    assert episode.released_by is ReleaseCause.REACHED and policy.phase() is Phase.RELEASE
    env.close()

    # A spot far out of reach: the fingers carry it as far as they can, then the time-out.
    env = gym.make("palm_roll_env:GraspRoll-v0", prism="cube", mass=1.0)
    policy = ExpertPolicy(env, epsilon="impact")
    obs = _run_to_transport(env, policy)
    episode = policy.episode(0)
    assert episode is not None
    episode.drop_spot = (0.0, -0.04)
    steps = 0
    while policy.phase() is Phase.TRANSPORT:
        action, _ = policy.predict(obs)
        obs, *_ = env.step(action)
        steps += 1
    assert episode.released_by is ReleaseCause.TIMEOUT and steps > 1
    assert np.linalg.norm(episode.slide) == pytest.approx(RELEASE_SLIDE_MAX)
    env.close()


@pytest.mark.slow
def test_a_grasp_roll_episode_lands_near_the_drop_spot() -> None:
    from benchmarks.tools.landing import landing_of_episode

    landing = landing_of_episode(0, prism="cube", mass=1.0)
    assert landing.com_hand is not None and landing.success
    # Measured 4-8 mm for the 1 kg cube (mostly across the palm, toward the thumb).
    assert landing.error is not None and landing.error < 0.015
    assert landing.error_z is not None and abs(landing.error_z) < 0.01


def test_before_a_roll_toward_the_wrist_the_release_slides_the_hand_toward_the_wrist() -> None:
    # The landing is 1 cm short of a spot nearer the fingertips: only a backward roll's
    # release makes up for it (the hand moves toward the wrist, -z, the object lands further
    # toward the fingertips); otherwise it is left (a forward roll has the room).
    short = np.array([0.0, 0.04])
    assert release_slide(short, (0.0, 0.05))[2] == 0.0
    slide = release_slide(short, (0.0, 0.05), gain=0.5, toward_wrist=True)
    np.testing.assert_allclose(slide, [0.0, 0.0, -0.02])
