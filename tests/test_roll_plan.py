"""roll_plan on hand-computed cases, each unreachable one with its documented reason."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import (
    PALM_LENGTH,
    PLAN_MAX_TILT,
    START_EDGE_GAP,
    STRAIGHT_FINGER_LENGTH,
    SUPPORT_END,
    SUPPORT_START,
)
from palm_roll_env.prism import PrismSpec
from palm_roll_env.prism_family import prism_family
from palm_roll_env.roll_plan import (
    RollDirection,
    UnreachableReason,
    UnreachableRollError,
    check_reachable,
    default_start_spot,
    roll_plan,
)

FORWARD, BACKWARD = RollDirection.FORWARD, RollDirection.BACKWARD

#: 20 mm across (hand y at rest on face 0), 50 mm tall: faces 0, 2 are the 50 mm long sides,
#: faces 1, 3 the 20 mm narrow ends.
RECTANGLE = PrismSpec(
    [(-0.01, -0.025), (0.01, -0.025), (0.01, 0.025), (-0.01, 0.025)],
    length=0.04,
    mass=0.3,
    name="rectangle",
)
#: A 70 mm square: rolled two faces (either way) it needs 3 x 70 = 210 mm of support, more
#: than the hand's 187 mm (less the 2.5 mm start gap).
BIG_SQUARE = PrismSpec(
    [(-0.035, -0.035), (0.035, -0.035), (0.035, 0.035), (-0.035, 0.035)],
    length=0.045,
    mass=0.5,
    name="big_square",
)


def _chamfered_hexagon() -> PrismSpec:
    """A regular hexagon (circumradius 25 mm) with one corner cut off askew: the short cut
    face (face 3) is a hull edge the centre of mass does not project onto."""
    corners = np.array(
        [(0.025 * math.cos(k * math.pi / 3), 0.025 * math.sin(k * math.pi / 3)) for k in range(6)]
    )
    p = corners[0] + 0.3 * (corners[5] - corners[0])
    q = corners[0] + 0.03 * (corners[1] - corners[0])
    return PrismSpec([p, q, *corners[1:]], length=0.04, mass=0.3, name="chamfered_hexagon")


HEXAGON = _chamfered_hexagon()


def test_the_support_is_the_palm_and_the_straight_fingers_of_the_model() -> None:
    from palm_roll_env.sim import HandSim

    model = HandSim(get_prism("cube")).model
    for finger in ("ff", "mf", "rf", "lf"):
        # Capsule half-lengths: the straight finger's segments, knuckle to the distal's end.
        parts = ("proximal", "middle", "distal")
        length = sum(2.0 * model.geom(f"{finger}{part}_collision").size[1] for part in parts)
        assert length == pytest.approx(STRAIGHT_FINGER_LENGTH, abs=1e-9)
    assert model.geom("palm_collision").size[2] == pytest.approx(0.5 * PALM_LENGTH)
    assert SUPPORT_START == -0.5 * PALM_LENGTH
    assert abs(SUPPORT_END - (0.5 * PALM_LENGTH + STRAIGHT_FINGER_LENGTH)) < 1e-12


@pytest.mark.parametrize("initial", range(4))
@pytest.mark.parametrize("target", range(4))
def test_a_cube_reaches_every_face_forward_moving_the_contact_40_mm_per_face(
    initial: int, target: int
) -> None:
    cube = get_prism("cube")
    plan = roll_plan(cube, initial, target)
    faces = (target - initial) % 4
    assert plan.reachable and plan.reason is None
    assert plan.direction is FORWARD
    assert plan.n_cycles == faces
    assert plan.distance == pytest.approx(0.040 * faces)
    assert all(c.distance == pytest.approx(0.040) for c in plan.cycles)
    assert all(c.tip_over_tilt == pytest.approx(math.pi / 4) for c in plan.cycles)
    assert not any(c.passes_over for c in plan.cycles)
    # Its wrist-side edge starts START_EDGE_GAP inside the palm's wrist edge.
    assert plan.spot == pytest.approx((0.0, -0.0495 + 0.0025 + 0.020))
    assert plan.contact_extent == pytest.approx((-0.047, -0.007 + 0.040 * faces))


def test_a_cube_rolled_backward_starts_near_the_fingertips_and_moves_toward_the_wrist() -> None:
    cube = get_prism("cube")
    plan = roll_plan(cube, 0, 1, direction=BACKWARD)
    # 0 -> 3 -> 2 -> 1 backward: three faces, 120 mm.
    assert plan.reachable
    assert [(c.pivot_face, c.landing_face) for c in plan.cycles] == [(0, 3), (3, 2), (2, 1)]
    assert plan.distance == pytest.approx(0.120)
    assert plan.spot[1] == pytest.approx(SUPPORT_END - START_EDGE_GAP - 0.020)
    assert plan.contact_extent[1] == pytest.approx(SUPPORT_END - START_EDGE_GAP)
    assert plan.contact_extent[0] == pytest.approx(SUPPORT_END - START_EDGE_GAP - 0.160)


def test_the_plan_rolls_backward_when_forward_runs_off_the_fingertips_and_backward_fits() -> None:
    cube = get_prism("cube")
    spot = (0.0, 0.10)
    forward = roll_plan(cube, 0, 2, spot, direction=FORWARD)
    assert forward.reason is UnreachableReason.TOO_LONG
    assert forward.contact_extent == pytest.approx((0.08, 0.20))
    chosen = roll_plan(cube, 0, 2, spot)
    assert chosen.reachable and chosen.direction is BACKWARD
    assert chosen.contact_extent == pytest.approx((0.0, 0.12))


def test_a_roll_longer_than_the_hand_is_too_long_in_both_directions() -> None:
    plan = roll_plan(BIG_SQUARE, 0, 2)
    assert not plan.reachable
    assert plan.reason is UnreachableReason.TOO_LONG
    assert "too_long" in plan.message and "backward" in plan.message
    assert roll_plan(BIG_SQUARE, 0, 2, direction=BACKWARD).reason is UnreachableReason.TOO_LONG
    # One face (140 mm) fits; three forward do not, one backward does (0 -> 3).
    assert roll_plan(BIG_SQUARE, 0, 1).reachable
    assert roll_plan(BIG_SQUARE, 0, 3, direction=FORWARD).reason is UnreachableReason.TOO_LONG
    assert roll_plan(BIG_SQUARE, 0, 3).direction is BACKWARD


def test_a_flat_rectangle_tips_off_its_long_side_only_beyond_the_friction_bound() -> None:
    # Resting on a narrow end (face 1) it tips at atan(10 / 25) = 21.8 deg onto a long side;
    # from the long side only at atan(25 / 10) = 68.2 deg, beyond atan(1.5) = 56.3 deg.
    one = roll_plan(RECTANGLE, 1, 2)
    assert one.reachable
    assert one.cycles[0].tip_over_tilt == pytest.approx(math.atan(10 / 25))
    assert one.distance == pytest.approx(0.050)
    two = roll_plan(RECTANGLE, 1, 3)
    assert two.reason is UnreachableReason.BEYOND_FRICTION
    assert two.cycles[1].tip_over_tilt == pytest.approx(math.atan(25 / 10))
    assert "68.2 deg" in two.message and "56.3 deg" in two.message


def test_a_small_friction_coefficient_rules_out_the_cube_and_mu_one_is_allowed() -> None:
    cube = get_prism("cube")
    assert roll_plan(cube, 0, 1, friction=0.9).reason is UnreachableReason.BEYOND_FRICTION
    # mu = 1: the bound equals the 45 deg tip-over; the palm grid rolls it (at the bound).
    assert roll_plan(cube, 0, 2, friction=1.0).reachable


def test_a_tip_over_beyond_the_tilt_range_is_ruled_out_when_friction_allows_it() -> None:
    plan = roll_plan(RECTANGLE, 0, 1, friction=5.0)
    assert plan.reason is UnreachableReason.BEYOND_TILT_RANGE
    assert plan.max_tilt == PLAN_MAX_TILT
    assert roll_plan(RECTANGLE, 0, 1, friction=5.0, max_tilt=math.pi / 2).reachable


def test_a_face_the_prism_cannot_rest_on_is_neither_a_start_nor_a_target_but_is_passed_over() -> (
    None
):
    assert not HEXAGON.is_stable(3)
    start = roll_plan(HEXAGON, 3, 5)
    assert start.reason is UnreachableReason.INITIAL_FACE_UNSTABLE
    assert "face 3" in start.message
    target = roll_plan(HEXAGON, 1, 3)
    assert target.reason is UnreachableReason.TARGET_FACE_UNSTABLE
    passing = roll_plan(HEXAGON, 2, 4)
    assert passing.reachable
    assert [(c.pivot_face, c.landing_face, c.passes_over) for c in passing.cycles] == [
        (2, 3, True),
        (3, 4, False),
    ]
    assert passing.stops == (4,)
    assert passing.distance == pytest.approx(HEXAGON.faces[3].length + HEXAGON.faces[4].length)


def test_the_same_face_as_start_and_target_is_reachable_with_no_cycle() -> None:
    plan = roll_plan(get_prism("star"), 2, 2)
    assert plan.reachable and plan.cycles == () and plan.distance == 0.0


def test_a_start_spot_off_the_hand_is_reported() -> None:
    plan = roll_plan(get_prism("cube"), 0, 1, (0.0, -0.06))
    assert plan.reason is UnreachableReason.START_OFF_SUPPORT


def test_check_reachable_raises_a_value_error_that_carries_the_plan() -> None:
    plan = roll_plan(RECTANGLE, 1, 3)
    with pytest.raises(UnreachableRollError, match="beyond_friction") as caught:
        check_reachable(plan)
    assert isinstance(caught.value, ValueError)
    assert caught.value.plan is plan
    assert caught.value.reason is UnreachableReason.BEYOND_FRICTION
    fine = roll_plan(RECTANGLE, 1, 2)
    assert check_reachable(fine) is fine


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"initial_face": 4}, "out of range"),
        ({"target_face": 1.0}, "face index"),
        ({"spot": (0.0,)}, "spot"),
        ({"friction": 0.0}, "friction"),
        ({"max_tilt": 2.0}, "max_tilt"),
        ({"direction": 1}, "RollDirection"),
    ],
)
def test_roll_plan_rejects_bad_arguments_naming_them(kwargs: dict, match: str) -> None:
    args = {"initial_face": 0, "target_face": 1, **kwargs}
    with pytest.raises(ValueError, match=match):
        roll_plan(get_prism("cube"), **args)


def test_the_default_start_spot_of_a_forward_roll_is_palm_rolls_default() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    for name in ("cube", "trapezoid", "star", "cube_offset_com"):
        prism = get_prism(name)
        for face in range(prism.n_faces):
            assert default_start_spot(prism, face) == PalmRollEnv.default_drop_spot(prism, face)


def test_the_swept_extent_contains_the_contact_extent_and_the_corners_swinging_over() -> None:
    trapezoid = get_prism("trapezoid")
    plan = roll_plan(trapezoid, 1, 3)
    lo, hi = plan.swept_z()
    assert lo <= plan.contact_extent[0] + 1e-12 and hi >= plan.contact_extent[1] - 1e-12
    # A cube's top corner swings onto exactly the end of its next face, either way.
    for direction in RollDirection:
        cube = roll_plan(get_prism("cube"), 0, 2, direction=direction)
        assert cube.swept_z() == pytest.approx(cube.contact_extent)
    # The star's points swing past its faces' ends: 11 mm behind the start.
    star = roll_plan(get_prism("star"), 1, 3)
    assert star.swept_z()[0] < star.contact_extent[0] - 0.005


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    convex=st.sampled_from([None, True, False]),
    initial=st.integers(0, 31),
    target=st.integers(0, 31),
    direction=st.sampled_from([None, FORWARD, BACKWARD]),
)
def test_roll_plan_never_raises_on_family_prisms_and_its_reachable_cycles_land_on_the_target(
    seed: int, convex: bool | None, initial: int, target: int, direction: RollDirection | None
) -> None:
    prism = prism_family(seed, 1, convex=convex)[0]
    initial, target = initial % prism.n_faces, target % prism.n_faces
    plan = roll_plan(prism, initial, target, direction=direction)
    assert plan.reachable == (plan.reason is None)
    assert plan.message
    assert plan.distance == pytest.approx(sum(c.distance for c in plan.cycles))
    if not plan.reachable:
        return
    assert prism.is_stable(initial) and prism.is_stable(target)
    faces = [initial, *(c.landing_face for c in plan.cycles)]
    assert faces[-1] == target
    assert [c.pivot_face for c in plan.cycles] == faces[:-1]
    for cycle in plan.cycles:
        assert (cycle.landing_face - cycle.pivot_face) % prism.n_faces == (
            plan.direction.sign % prism.n_faces
        )
        assert cycle.passes_over == (not prism.is_stable(cycle.landing_face))
        assert 0.0 <= cycle.tip_over_tilt <= min(plan.friction_bound, plan.max_tilt) + 1e-9
    assert SUPPORT_START <= plan.contact_extent[0] < plan.contact_extent[1] <= SUPPORT_END


# --- the environments ---------------------------------------------------------------------
def test_palm_roll_raises_on_an_unreachable_pair_naming_the_reason() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    with pytest.raises(UnreachableRollError, match="beyond_friction") as caught:
        PalmRollEnv(prism=RECTANGLE, initial_face=1, target_face=3)
    assert caught.value.reason is UnreachableReason.BEYOND_FRICTION
    with pytest.raises(ValueError, match="initial_face_unstable"):
        PalmRollEnv(prism=HEXAGON, initial_face=3, target_face=5)
    with pytest.raises(ValueError, match="too_long"):
        PalmRollEnv(prism=BIG_SQUARE, initial_face=0, target_face=2)


def test_palm_roll_exposes_its_plan_and_starts_a_backward_roll_near_the_fingertips() -> None:
    from palm_roll_env.palm_roll import DROP_JITTER, PalmRollEnv

    env = PalmRollEnv(prism="cube_offset_com", initial_face=0, target_face=3)
    plan = env.roll_plan
    # Forward (0 -> 1 -> 2 -> 3) needs a 59 deg tip-over off face 1; backward is one face.
    assert plan is not None and plan.reachable and plan.direction is BACKWARD
    assert plan.n_cycles == 1
    env.reset(seed=0)
    assert env.sim.com_in_hand()[2] == pytest.approx(plan.spot[1], abs=DROP_JITTER + 1e-4)
    assert plan.spot[1] > 0.5 * PALM_LENGTH  # on the straight fingers
    env.close()


def test_the_default_cube_episode_keeps_its_forward_plan_and_start_spot() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    env = PalmRollEnv()
    assert env.roll_plan is not None and env.roll_plan.direction is FORWARD
    assert env.roll_plan.spot == PalmRollEnv.default_drop_spot(get_prism("cube"), 0)
    assert env.roll_plan.distance == pytest.approx(0.080)
    env.close()


def test_an_unreachable_pair_runs_when_asked_to_and_keeps_its_reason() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    env = PalmRollEnv(prism="cube", friction=0.3, require_reachable=False)
    assert env.roll_plan is not None
    assert env.roll_plan.reason is UnreachableReason.BEYOND_FRICTION
    env.close()


def test_grasp_roll_checks_only_that_the_prism_rests_on_its_faces() -> None:
    from palm_roll_env.grasp_roll import GraspRollEnv

    with pytest.raises(UnreachableRollError, match="target_face_unstable"):
        GraspRollEnv(prism=HEXAGON, initial_face=0, target_face=3)
    # The landing face comes from the grasp: no plan, and no length or friction check.
    env = GraspRollEnv(prism="trapezoid", initial_face=0, target_face=2)
    assert env.roll_plan is None
    env.close()


def test_palm_roll_rolls_in_the_direction_asked_for_or_refuses_it() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    env = PalmRollEnv(prism="cube", initial_face=0, target_face=3, roll_direction="backward")
    assert env.roll_plan is not None and env.roll_plan.direction is BACKWARD
    assert env.roll_plan.n_cycles == 1
    env.close()
    with pytest.raises(UnreachableRollError, match="forward"):
        PalmRollEnv(prism="cube_offset_com", initial_face=0, target_face=3, roll_direction=FORWARD)
    with pytest.raises(ValueError, match="roll_direction"):
        PalmRollEnv(roll_direction="sideways")


def test_a_family_prism_name_makes_an_env_of_that_prism() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    prism = prism_family(5, 1)[0]
    face = next(f for f in range(prism.n_faces) if prism.is_stable(f))
    env = PalmRollEnv(prism=prism.name, initial_face=face, target_face=face)
    assert env.simulated_prism == prism
    env.close()


def test_a_start_spot_on_the_straight_fingers_may_be_given() -> None:
    from palm_roll_env.palm_roll import PalmRollEnv

    env = PalmRollEnv(prism="cube", initial_face=0, target_face=2, drop_spot=(0.0, 0.115))
    assert env.roll_plan is not None and env.roll_plan.direction is BACKWARD
    env.close()
    with pytest.raises(ValueError, match="drop_spot"):
        PalmRollEnv(drop_spot=(0.0, 0.14))
