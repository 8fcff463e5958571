"""The palm policies: SB3's predict contract, vision-only tracking, and rolling a cube."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.epsilon_loop import calibrate_epsilon_in_loop
from controllers import NaiveTilt, PalmExpert
from controllers.cycle_tracking import CycleEvent, CycleTracker, ObjectState
from controllers.epsilon import EpsilonCache
from controllers.palm_policies import (
    FLICK_GAP,
    FLICK_SHARE,
    REST_MARGIN,
    RETRY_TIP_STEP,
    RIDE_SHARE,
    STALL_NOISE,
    STALL_SPEED,
)
from controllers.palm_tilt import allowed_tilt_range
from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import SUPPORT_END, SUPPORT_START
from palm_roll_env.prism_family import random_prism
from palm_roll_env.roll_plan import roll_plan

#: The closed-loop epsilon of the 0.5 kg cube is about 0.17; a fixed value keeps tests fast.
CUBE_EPSILON = 0.17


def _episode(env: gym.Env, policy: PalmExpert | NaiveTilt, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    start = True
    while True:
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info


@pytest.mark.parametrize("mode", ["tilt", "full"])
def test_the_expert_rolls_a_cube_one_face_in_either_action_mode(mode: str) -> None:
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=1, action_mode=mode)
    policy = PalmExpert(env, epsilon=CUBE_EPSILON)
    info = _episode(env, policy, seed=0)
    assert info["is_success"], info
    log = policy.episode_log()
    assert log[0][1].first and log[0][1].landing_face == 0
    assert [event.landing_face for _, event, _ in log[1:]] == [1]


def test_the_expert_rolls_a_cube_two_faces_with_one_tilt_per_cycle() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=2)
    policy = PalmExpert(env, epsilon=CUBE_EPSILON)
    info = _episode(env, policy, seed=1)
    assert info["is_success"]
    tilts = [theta for _, _, theta in policy.episode_log()]
    # First cycle: just past the cube's 45 degree tip-over (its energy carries the cube over
    # the next apex; no flick); last cycle: palm laid flat.
    assert np.degrees(tilts[0]) == pytest.approx(45.0 + np.degrees(0.05), abs=1e-6)
    assert tilts[-1] == 0.0
    assert 0.0 < tilts[1] < tilts[0]


def test_predict_takes_batches_and_forgets_an_episode_at_episode_start() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", target_face=1)
    policy = PalmExpert(env, epsilon="paper")
    obs, _ = env.reset(seed=0)
    batch = {key: np.stack([value, value]) for key, value in obs.items()}
    actions, state = policy.predict(batch, episode_start=np.array([True, True]))
    assert actions.shape == (2, 1) and actions.dtype == np.float32 and state is None
    first = policy.episode(0)
    policy.predict(batch, episode_start=np.array([False, True]))
    assert policy.episode(0) is first and policy.episode(1) is not first
    single, _ = policy.predict(obs, episode_start=np.array([True]))
    assert single.shape == (1,)


def test_evaluate_policy_scores_the_expert_as_it_scores_an_sb3_model() -> None:
    kwargs = {"prism": "cube", "initial_face": 0, "target_face": 1}
    venv = make_vec_env("PalmRoll-v0", n_envs=2, seed=0, env_kwargs=kwargs)
    policy = PalmExpert(gym.make("PalmRoll-v0", **kwargs), epsilon="impact")
    rewards, lengths = evaluate_policy(policy, venv, n_eval_episodes=2, return_episode_rewards=True)
    assert len(rewards) == 2 and all(n < 500 for n in lengths)


def test_the_naive_baseline_tips_every_cycle_just_past_ninety_minus_phi1() -> None:
    env = gym.make("PalmRoll-v0", prism="star", initial_face=0, target_face=2)
    policy = NaiveTilt(env, margin=0.05)
    _episode(env, policy, seed=0)
    tilts = [theta for _, event, theta in policy.episode_log() if event.landing_face != 2]
    phi1 = get_prism("star").cycle_geometry(0).phi1
    assert all(t == pytest.approx(np.pi / 2 - phi1 + 0.05) for t in tilts)


def test_the_tracker_uses_the_observation_only() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", vision_vertices=4)
    obs, _ = env.reset(seed=3)
    tracker = CycleTracker(env.unwrapped.prior, env.unwrapped.dt)
    event = tracker.update(obs["observation"].copy())
    assert event is not None and event.first and event.landing_face == 0
    state = tracker.state
    com_true = env.unwrapped.sim.data.xipos[env.unwrapped.sim.object_body]
    np.testing.assert_allclose(state.com, com_true, atol=1e-9)  # no noise: exact estimate
    assert state.kinetic_energy == 0.0


def test_bad_expert_arguments_raise_value_errors_naming_them() -> None:
    env = gym.make("PalmRoll-v0")
    with pytest.raises(ValueError, match="epsilon"):
        PalmExpert(env, epsilon=1.5)
    with pytest.raises(ValueError, match="one per face"):
        PalmExpert(env, epsilon=[0.1, 0.2])
    with pytest.raises(ValueError, match="as data"):
        PalmExpert(env, epsilon="calibrated")
    with pytest.raises(ValueError, match="stop_at"):
        PalmExpert(env, stop_at="never")
    with pytest.raises(ValueError, match="model must be one of"):
        PalmExpert(env, epsilon="bogus")


def test_the_closed_loop_calibration_is_cached(tmp_path) -> None:
    cache = EpsilonCache(tmp_path / "eps.json")
    prism = get_prism("cube")
    first = calibrate_epsilon_in_loop(prism, iterations=1, cache=cache)
    assert not first.from_cache and len(first.per_face) == 4
    assert all(0.0 < e < 1.0 for e in first.per_face)
    assert sum(len(s) for s in first.samples) > 0
    again = calibrate_epsilon_in_loop(prism, iterations=1, cache=cache)
    assert again.from_cache and again.per_face == pytest.approx(first.per_face)


def test_each_restart_of_a_roll_that_fell_short_tips_the_object_further() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=2)
    policy = PalmExpert(env, epsilon=CUBE_EPSILON)
    event = CycleEvent(landing_face=1, first=True, energy=0.0)
    # From a palm already tilted (no run-up for the flick of the first tip).
    tilts = [policy._cycle_tilt(event, 2, 0.7, restarts=n) for n in range(4)]
    tip_over = np.pi / 4  # the cube's
    assert tilts[0] == pytest.approx(tip_over + policy.margins.tip_margin)
    np.testing.assert_allclose(np.diff(tilts[:3]), RETRY_TIP_STEP)
    # ... and never past the friction bound (atan(1.5) = 56.3 deg).
    cap = allowed_tilt_range(policy.mu, policy.margins)[1]
    assert tilts[0] + 3 * RETRY_TIP_STEP > cap
    assert tilts[3] == pytest.approx(cap)
    # Rolling on from a moving start is not a restart: the extra margin is for tipping only.
    moving = CycleEvent(landing_face=1, first=False, energy=0.01)
    assert policy._cycle_tilt(moving, 3, 0.3, restarts=2) == policy._cycle_tilt(moving, 3, 0.3)


def test_an_object_rolled_one_face_too_far_is_stopped_and_rolled_back() -> None:
    # The rigid-impact epsilon (1/16) tilts too steeply for this hand: the cube rolls past
    # the target. With roll_back the expert lays the palm flat, then tips the cube back
    # toward the wrist (a negative tilt) onto the target; without, it rolls on and is lost.
    outcomes = {}
    for roll_back in (True, False):
        env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=2, mass=0.5)
        policy = PalmExpert(env, epsilon="impact", roll_back=roll_back)
        info = _episode(env, policy, seed=0)
        outcomes[roll_back] = (info, policy.episode_log())
    info, log = outcomes[True]
    assert info["is_success"]
    backward = [(event, theta) for _, event, theta in log if event.backward]
    assert backward and backward[0][0].first and backward[0][0].landing_face == 3
    # Tipped back toward the wrist: a negative tilt near the cube's 45 degree tip-over (the
    # flick of a palm turning from flat tips it below).
    assert -np.pi / 4 - 0.25 < backward[0][1] < -np.pi / 4 + 0.2
    assert all(theta == 0.0 for event, theta in backward if not event.first)
    info, log = outcomes[False]
    assert not info["is_success"]
    assert not any(event.backward for _, event, _ in log)


def test_a_backward_restart_follows_the_cycles_toward_the_wrist() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=1, target_face=0)
    tracker = CycleTracker(env.unwrapped.prior, env.unwrapped.dt)
    obs, _ = env.reset(seed=0)
    assert tracker.update(obs["observation"]).landing_face == 1
    event = tracker.restart(backward=True)
    assert event.first and event.backward and event.landing_face == 1
    events = []
    for _ in range(60):
        obs, *_ = env.step(env.unwrapped.tilt_action(-np.radians(50.0)))
        found = tracker.update(obs["observation"])
        if found is not None:
            events.append(found)
    assert events and events[0].backward and not events[0].first
    assert events[0].landing_face == 0


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_the_tracker_knows_how_fast_its_noise_makes_a_resting_object_seem(noise: float) -> None:
    env = gym.make("PalmRoll-v0", prism="cube", vision_noise_std=noise)
    tracker = CycleTracker(env.unwrapped.prior, env.unwrapped.dt)
    obs, _ = env.reset(seed=0)
    speeds = []
    for step in range(150):
        tracker.update(obs["observation"])
        if step > 20:
            speeds.append(float(np.linalg.norm(tracker.state.velocity)))
        obs, *_ = env.step(env.unwrapped.tilt_action(0.0))
    rms = float(np.sqrt(np.mean(np.square(speeds))))
    if noise == 0.0:
        assert tracker.speed_noise < 1e-6 and rms < 1e-3
    else:
        # 5 mm of noise makes a still cube seem to move at about 5 cm/s.
        assert tracker.speed_noise == pytest.approx(rms, rel=0.2)
        assert max(speeds) < STALL_SPEED + STALL_NOISE * tracker.speed_noise


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    convex=st.booleans(),
    data=st.data(),
    noise=st.sampled_from([0.0, 0.005]),
)
def test_the_expert_runs_on_any_prism_and_reachable_pair_without_raising(
    seed: int, convex: bool, data: st.DataObject, noise: float
) -> None:
    prism = random_prism(np.random.default_rng(seed), convex=convex)
    stable = [f for f in range(prism.n_faces) if prism.is_stable(f)]
    start = data.draw(st.sampled_from(stable), label="initial_face")
    target = data.draw(st.sampled_from(stable), label="target_face")
    assume(roll_plan(prism, start, target).reachable)
    env = gym.make(
        "PalmRoll-v0",
        prism=prism,
        initial_face=start,
        target_face=target,
        vision_noise_std=noise,
    )
    policy = PalmExpert(env)  # the constructor only reads the prior
    obs, _ = env.reset(seed=seed % 1000)
    for _ in range(50):
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert policy.episode_log()  # at least the first cycle was planned
    env.close()


def test_a_one_face_roll_tips_the_cube_with_the_palms_own_turn() -> None:
    # Eq. 8 with FLICK_SHARE of the energy 1/2 (Ic + m d1^2) rate^2 the palm's turn gives the
    # cube: below its 45 degree tip-over, so that the palm is flatter when it lands.
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=1)
    policy = PalmExpert(env)
    info = _episode(env, policy, seed=1)
    assert info["is_success"]
    prism = policy.prism
    d1 = prism.cycle_geometry(0).d1
    pivot_inertia = env.unwrapped.prior.inertia_x + prism.mass * d1**2
    flick = FLICK_SHARE * 0.5 * pivot_inertia * env.unwrapped.max_tilt_rate**2
    expected = np.arcsin(1.0 - flick / (prism.mass * 9.81 * d1)) - np.pi / 4
    first = policy.episode_log()[0]
    assert first[1].first and first[2] == pytest.approx(expected, abs=1e-9)
    assert np.pi / 4 - 0.2 < first[2] < np.pi / 4


def test_with_noisy_vision_the_first_tip_is_not_the_flick_but_just_past_the_tip_over() -> None:
    # On a noisy estimate the flick's short margin tips too early or not at all: the first
    # tip of the one-face roll goes past the cube's 45 degree tip-over instead.
    env = gym.make(
        "PalmRoll-v0", prism="cube", initial_face=0, target_face=1, vision_noise_std=0.005
    )
    policy = PalmExpert(env)
    _episode(env, policy, seed=1)
    first = policy.episode_log()[0]
    assert first[1].first and first[2] > np.pi / 4


def test_a_target_behind_the_start_is_reached_rolling_toward_the_wrist() -> None:
    # The plan rolls backward when the forward roll does not fit: from the cube's face 1 to
    # face 0 forward is three faces (120 mm), backward one.
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=1, target_face=0)
    policy = PalmExpert(env)
    plan = roll_plan(policy.prism, 1, 0, (0.0, 0.03))
    assert plan.reachable and plan.direction.sign == -1
    assert policy.roll_direction(1, 0, (0.0, 0.03)) == -1
    assert policy.roll_direction(0, 1, (0.0, -0.027)) == 1


def test_an_object_off_the_support_is_rolled_back_toward_its_middle() -> None:
    # Beyond the palm's wrist edge (or the fingers' end) no plan fits; the fallback rolls
    # toward the middle of the support, whichever way the restart would have preferred.
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=2)
    policy = PalmExpert(env)
    wrist, tips = (0.0, SUPPORT_START - 0.02), (0.0, SUPPORT_END + 0.02)
    assert not roll_plan(policy.prism, 0, 2, wrist).reachable
    assert not roll_plan(policy.prism, 0, 2, tips).reachable
    assert policy.roll_direction(0, 2, wrist, prefer=-1) == 1
    assert policy.roll_direction(0, 2, tips, prefer=1) == -1


def test_a_backward_cycle_is_the_forward_cycle_mirrored() -> None:
    env = gym.make("PalmRoll-v0", prism="trapezoid", initial_face=1, target_face=3)
    policy = PalmExpert(env, epsilon="impact")
    forward = policy.geometry(1, 1)
    backward = policy.geometry(1, -1)
    assert (backward.d0, backward.d1) == (forward.d1, forward.d0)
    assert (backward.phi0, backward.phi1) == (forward.phi1, forward.phi0)
    # Tipping back from rest: just past pi/2 - phi0 of the resting face, as a negative tilt.
    event = CycleEvent(landing_face=1, first=True, energy=0.0, backward=True)
    tilt = policy._cycle_tilt(event, 0, 0.8, restarts=1)
    assert tilt > np.pi / 2 - forward.phi0


def test_the_online_expert_refines_its_epsilon_from_the_cycles_it_sees() -> None:
    env = gym.make("PalmRoll-v0", prism="cube", initial_face=0, target_face=3)
    policy = PalmExpert(env)
    info = _episode(env, policy, seed=0)
    episode = policy.episode(0)
    assert episode is not None
    online = episode.epsilon
    assert online.factors  # at least one landing was learned from
    assert info["is_success"]
    prior = PalmExpert(env).epsilons[0]
    assert online.epsilon(0) != prior


def test_the_palm_starts_down_during_a_lift_only_toward_a_face_that_tips_more_easily() -> None:
    cube = PalmExpert(gym.make("PalmRoll-v0", prism="cube", target_face=2))
    assert not any(cube.anticipates(face, sign) for face in range(4) for sign in (1, -1))
    family = PalmExpert(gym.make("PalmRoll-v0", prism="family:2026:13", target_face=1))
    tips = [np.pi / 2 - family.geometry(f, 1).phi1 for f in range(family.n_faces)]
    for face in range(family.n_faces):
        nxt = family.next_resting_face(face, 1)
        assert family.anticipates(face, 1) == (tips[nxt] < tips[face] - FLICK_GAP)
    assert any(family.anticipates(face, 1) for face in range(family.n_faces))


def _turning_state(policy: PalmExpert, face: int, psi: float, rate: float) -> ObjectState:
    """The object turned ``psi`` about the pivot off ``face`` at ``rate`` (rad/s, about hand
    x), on a palm whose frame is the world's."""
    angle = policy._orientations[face] + psi
    c, s = np.cos(angle), np.sin(angle)
    return ObjectState(
        origin=np.zeros(3),
        com=np.zeros(3),
        rot=np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]),
        palm_rot=np.eye(3),
        velocity=np.zeros(3),
        angular_velocity=np.array([rate, 0.0, 0.0]),
        kinetic_energy=0.0,
        resting_face=face,
        palm_tilt=0.5,
    )


def test_the_palm_turns_back_while_the_object_still_turns_with_it_once_a_flick_carries_it() -> None:
    # Not yet lifted off the face (psi below TIP_START), turning at 3 rad/s: eq. 8 with
    # RIDE_SHARE of 1/2 (Ic + m d1^2) w^2 gives the least tilt that still tips it over.
    policy = PalmExpert(gym.make("PalmRoll-v0", prism="cube", target_face=1))
    cycle = CycleEvent(landing_face=0, first=True, energy=0.0)
    g = policy.geometry(0, 1)
    rate = 3.0
    energy = RIDE_SHARE * 0.5 * (policy._inertia_x + policy.prism.mass * g.d1**2) * rate**2
    lift = 1.0 - energy / (policy.prism.mass * 9.81 * g.d1)
    expected = np.arcsin(lift) - g.phi1
    tilt = policy._tipping_tilt(_turning_state(policy, 0, 0.0, rate), cycle, 0.7)
    assert tilt == pytest.approx(expected, abs=1e-6)
    assert 0.0 < tilt < np.pi / 4
    # Not turning toward the apex: the cycle's tilt stays.
    assert policy._tipping_tilt(_turning_state(policy, 0, 0.0, -rate), cycle, 0.7) == 0.7


def test_the_last_cycle_keeps_the_rest_margin_from_a_nearly_unstable_targets_tip_over() -> None:
    # Face 2 of family:2026:17 tips back over its wrist-side end 0.03 rad from flat: resting
    # there the palm leans REST_MARGIN toward its other end (a flat palm let the landing's
    # rebound rock the object back over).
    policy = PalmExpert(
        gym.make("PalmRoll-v0", prism="family:2026:17", initial_face=1, target_face=2)
    )
    g = policy.geometry(2, 1)
    back_tip, forward_tip = np.pi / 2 - g.phi0, np.pi / 2 - g.phi1
    assert back_tip < 0.05 and forward_tip - REST_MARGIN > REST_MARGIN - back_tip
    event = CycleEvent(landing_face=2, first=False, energy=0.0)
    tilt = policy._cycle_tilt(event, 2, 0.5)
    assert tilt == pytest.approx(REST_MARGIN - back_tip, abs=1e-9)


def test_an_object_rolled_two_faces_past_the_target_is_braked_flat_and_rolled_back() -> None:
    # family:2026:0 tips off face 0 only at 0.98 rad and lands on the target face 1 with the
    # palm still steep: it rolls on over faces 2 and 3. The palm lies flat on each face past
    # the target (not the energy rule's roll on round to the target), and once the object
    # rests on face 3 it is tipped back toward the wrist, not on forward.
    env = gym.make(
        "PalmRoll-v0",
        prism="family:2026:0",
        initial_face=0,
        target_face=1,
        roll_direction="forward",
    )
    policy = PalmExpert(env)
    info = _episode(env, policy, seed=0)
    log = [(event, theta) for _, event, theta in policy.episode_log()]
    restart = next(k for k, (event, _) in enumerate(log) if k and event.first)
    rolled = log[1:restart]
    assert [event.landing_face for event, _ in rolled] == [1, 2, 3]
    assert all(theta == 0.0 for event, theta in rolled if event.landing_face != 1)
    assert log[restart][0].backward and log[restart][0].landing_face == 3
    assert info["is_success"]
