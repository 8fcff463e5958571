"""Grasp planning from the polygon: opposing hull faces within the thumb-finger span."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from controllers.expert_policy import ExpertPolicy
from controllers.grasp import (
    ACROSS_TOLERANCE,
    GRASP_SPAN,
    MIN_OVERLAP,
    OPPOSING_TOLERANCE,
    NoGraspError,
    PairRejection,
    grasp_pairs,
    plan_grasp,
)
from controllers.hand_kinematics import HandKinematics
from palm_roll_env.catalogue import get_prism, prism_names
from palm_roll_env.constants import ARM_JOINTS
from palm_roll_env.prism import PrismSpec
from palm_roll_env.prism_family import prism_by_name


def _regular(k: int, radius: float, turn: float) -> list[tuple[float, float]]:
    angles = turn + 2.0 * np.pi * np.arange(k) / k
    return [(radius * math.cos(a), radius * math.sin(a)) for a in angles]


def _rectangle(height: float, width: float) -> PrismSpec:
    h, w = 0.5 * height, 0.5 * width
    return PrismSpec([(-h, -w), (h, -w), (h, w), (-h, w)], length=0.04, mass=0.3)


HEXAGON = PrismSpec(_regular(6, 0.024, math.pi / 6.0), length=0.04, mass=0.4, name="hexagon")
RECTANGLE = _rectangle(0.03, 0.05).with_changes(name="rectangle")
#: Non-convex: a 4 cm square with a 2 cm square notch; its hull bridges the notch.
L_SHAPE = PrismSpec(
    [(-0.02, -0.02), (0.02, -0.02), (0.02, 0.0), (0.0, 0.0), (0.0, 0.02), (-0.02, 0.02)],
    length=0.04,
    mass=0.3,
    name="L",
)


def _plan_on_table(
    prism: PrismSpec | str, avoid: tuple[tuple[int, int], ...] = ()
) -> tuple[Any, PrismSpec, np.ndarray, np.ndarray]:
    """The grasp planned for ``prism`` resting on face 0 on the table, palm-down hand above,
    turned as the expert's yaw turns it (avoiding the pairs ``avoid``); with the object's
    true pose."""
    env = gym.make("palm_roll_env:GraspRoll-v0", prism=prism)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    pos, rot = base.sim.object_pose()
    arm = obs["observation"][base.observation_layout.blocks["arm_qpos"]].copy()
    arm[ARM_JOINTS.index("mount_yaw")] = math.pi
    spec = base.prior.prism
    kin = HandKinematics()
    plan = plan_grasp(kin, spec, pos, rot, arm, depth=0.025, avoid=avoid)
    kin.set_joints(np.zeros(24), arm)
    _, palm_rot = kin.palm_pose()
    env.close()
    return (
        plan,
        spec,
        rot.T @ (np.array([plan.contacts[f] for f in plan.contacts]) - pos).T,
        palm_rot,
    )


@pytest.mark.parametrize("prism", [HEXAGON, RECTANGLE, L_SHAPE, "star"], ids=lambda p: str(p))
def test_the_grasp_puts_its_contacts_on_opposing_faces_inside_the_hands_reach(
    prism: PrismSpec | str,
) -> None:
    plan, spec, local, palm_rot = _plan_on_table(prism)
    finger_face, thumb_face = plan.faces
    nf, nt = (np.asarray(spec.faces[k].normal) for k in plan.faces)
    assert math.acos(float(np.clip(nf @ -nt, -1.0, 1.0))) <= OPPOSING_TOLERANCE
    fingers = list(plan.contacts)
    for k, finger in enumerate(fingers):
        face = spec.faces[finger_face if finger != "TH" else thumb_face]
        x, yz = local[0, k], local[1:, k]
        along = float((yz - face.r0) @ (face.r1 - face.r0)) / face.length
        assert abs(float((yz - face.r0) @ face.normal)) < 1e-9  # on the face's plane
        assert 0.0 <= along <= face.length  # between its edges
        assert abs(x) <= 0.5 * spec.length
    pinch = plan.contacts["MF"] - plan.contacts["TH"]
    width = float(pinch @ palm_rot[:, 2])  # along the hand's z axis: fingers ahead, thumb behind
    assert GRASP_SPAN[0] <= width <= GRASP_SPAN[1]
    assert width / float(np.linalg.norm(pinch)) >= math.cos(ACROSS_TOLERANCE)
    assert plan.error < 0.015  # the IK reaches the aimed points (below the table top) closely


def test_the_hexagon_is_held_on_parallel_faces_not_on_two_faces_of_a_v() -> None:
    plan, spec, _, _ = _plan_on_table(HEXAGON)
    nf, nt = (np.asarray(spec.faces[k].normal) for k in plan.faces)
    assert float(nf @ nt) == pytest.approx(-1.0)


def test_the_catalogue_prisms_keep_their_grasp_faces() -> None:
    # The faces the planner chose before it looked at widths and parallelism (the
    # GraspRoll-v0 grid's grasps): the extremes along the hand's z axis.
    for name, faces in (("cube", (3, 1)), ("trapezoid", (3, 1)), ("star", (4, 1))):
        plan, *_ = _plan_on_table(name)
        assert plan.faces == faces, name


def test_the_pairs_of_a_rectangle_are_its_two_widths() -> None:
    pairs = grasp_pairs(RECTANGLE)
    assert sorted(round(p.width, 6) for p in pairs) == [0.03, 0.05]
    assert all(p.rejection is None and p.opening == pytest.approx(0.0) for p in pairs)
    wide = grasp_pairs(_rectangle(0.03, 0.09))
    assert {p.rejection for p in wide} == {None, PairRejection.TOO_WIDE}


def test_a_prism_too_wide_to_hold_raises_naming_its_widths_and_the_span() -> None:
    # 90 mm across the hand; its 30 mm pair stands upright on the table (not across).
    wide = _rectangle(0.03, 0.09).with_changes(name="wide")
    with pytest.raises(NoGraspError, match=r"no grasp of wide: .*90\.0 mm \(wider than the span\)"):
        _plan_on_table(wide)
    try:
        _plan_on_table(wide)
    except NoGraspError as error:
        assert isinstance(error, ValueError)
        assert "12-65 mm" in str(error) and "30.0 mm (not across the hand)" in str(error)
        reasons = {p.rejection for p in error.pairs}
        assert reasons == {PairRejection.TOO_WIDE, PairRejection.NOT_ACROSS}


def test_a_triangle_has_no_opposing_faces_and_the_error_says_so() -> None:
    triangle = PrismSpec(_regular(3, 0.025, -math.pi / 2.0), length=0.04, mass=0.3)
    assert grasp_pairs(triangle) == []
    with pytest.raises(NoGraspError, match=r"no two of its 3 hull faces are within 45 deg"):
        _plan_on_table(triangle)


def test_the_expert_refuses_at_the_first_step_a_prism_too_wide_every_way() -> None:
    big = _rectangle(0.07, 0.09).with_changes(name="big")
    env = gym.make("palm_roll_env:GraspRoll-v0", prism=big)
    policy = ExpertPolicy(env, epsilon="impact")
    obs, _ = env.reset(seed=0)
    with pytest.raises(NoGraspError, match=r"70\.0 mm \(wider.*90\.0 mm \(wider"):
        policy.predict(obs)
    env.close()


def test_the_non_convex_prism_is_held_on_its_hull_faces() -> None:
    plan, spec, _, _ = _plan_on_table(L_SHAPE)
    hull = {tuple(np.round(f.normal, 9)) for f in spec.faces}
    assert all(tuple(np.round(spec.faces[k].normal, 9)) in hull for k in plan.faces)
    assert spec.n_faces == 5 and not spec.is_convex  # the notch is bridged by one hull face


def test_a_pair_whose_faces_barely_face_each_other_has_a_small_overlap() -> None:
    # A parallelogram: its 2 cm bottom and top faces are parallel but shifted 1.8 cm apart
    # along themselves, so only 2 mm of either faces the other; the rectangle's faces fully.
    sheared = PrismSpec(
        [(0.0, 0.0), (0.02, 0.0), (0.038, 0.015), (0.018, 0.015)], length=0.04, mass=0.3
    )
    pairs = {frozenset((p.finger, p.thumb)): p for p in grasp_pairs(sheared)}
    bottom_top = pairs[frozenset((1, 3))]  # face 1 the top, face 3 the bottom
    assert bottom_top.opening == pytest.approx(0.0)
    assert bottom_top.overlap == pytest.approx(0.1)
    assert all(p.overlap == pytest.approx(1.0) for p in grasp_pairs(RECTANGLE))


def test_a_grasp_on_faces_that_barely_face_each_other_gives_way_to_one_that_faces() -> None:
    # family:2026:1 on face 0: the extremes along the hand, faces 1 and 4, face each other
    # over 42 % of the shorter (it fell out of that grasp in the turn); faces 2 and 5 fully.
    pairs = grasp_pairs(prism_by_name("family:2026:1"))
    old = next(p for p in pairs if {p.finger, p.thumb} == {1, 4})
    assert old.rejection is None and old.overlap < MIN_OVERLAP
    plan, spec, _, _ = _plan_on_table("family:2026:1")
    assert set(plan.faces) == {2, 5}
    chosen = next(p for p in grasp_pairs(spec) if {p.finger, p.thumb} == set(plan.faces))
    assert chosen.overlap == pytest.approx(1.0) and chosen.rejection is None


def test_every_catalogue_pair_faces_fully_so_the_overlap_rule_leaves_their_grasps() -> None:
    for name in prism_names():
        assert all(p.overlap == pytest.approx(1.0) for p in grasp_pairs(get_prism(name))), name


def test_a_regrasp_avoids_the_pairs_that_did_not_hold_while_another_fits() -> None:
    first, spec, _, _ = _plan_on_table(HEXAGON)
    second, _, _, _ = _plan_on_table(HEXAGON, avoid=(first.faces[::-1],))  # either way round
    assert set(second.faces) != set(first.faces)
    pair = next(p for p in grasp_pairs(spec) if {p.finger, p.thumb} == set(second.faces))
    assert pair.rejection is None
    # With every pair that fits avoided, the grasp takes its first choice again.
    fits = tuple((p.finger, p.thumb) for p in grasp_pairs(spec) if p.rejection is None)
    again, _, _, _ = _plan_on_table(HEXAGON, avoid=fits)
    assert again.faces == first.faces
