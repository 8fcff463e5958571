"""The drop spot and the direction planned from the roll that follows (controllers.drop_plan)."""

from __future__ import annotations

import math

import pytest

from controllers.drop_plan import plan_drop_spot, shortest_roll
from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import SUPPORT_START
from palm_roll_env.prism_family import prism_by_name
from palm_roll_env.roll_plan import RollDirection, roll_plan

DEFAULT = (0.0, 0.02)
REACH = (0.02, 0.05)


@pytest.mark.parametrize("prism", ["cube", "trapezoid", "star"])
def test_a_roll_toward_the_wrist_is_dropped_nearest_the_fingertips(prism: str) -> None:
    # Landing on face 2, target face 1: one face toward the wrist (three the other way).
    plan = plan_drop_spot(get_prism(prism), 2, 1, DEFAULT, REACH)
    assert plan.spot == pytest.approx((0.0, 0.05))
    assert plan.roll is not None and plan.roll.direction is RollDirection.BACKWARD
    assert plan.roll.reachable
    assert plan.margin == pytest.approx(plan.roll.contact_extent[0] - SUPPORT_START)
    nearer_wrist = roll_plan(get_prism(prism), 2, 1, DEFAULT)
    assert plan.margin > nearer_wrist.contact_extent[0] - SUPPORT_START


@pytest.mark.parametrize("prism", ["cube", "trapezoid", "star"])
def test_a_roll_toward_the_fingertips_is_dropped_nearest_the_wrist(prism: str) -> None:
    plan = plan_drop_spot(get_prism(prism), 2, 3, DEFAULT, REACH)
    assert plan.spot == pytest.approx(DEFAULT)
    assert plan.roll is not None and plan.roll.direction is RollDirection.FORWARD


def test_without_a_roll_the_default_spot_is_kept() -> None:
    plan = plan_drop_spot(get_prism("cube"), 2, 2, DEFAULT, REACH)
    assert plan.spot == DEFAULT and plan.roll is None and plan.margin == math.inf


def test_when_no_spot_in_reach_gives_a_roll_the_default_is_kept() -> None:
    # Spots 20-25 cm along the hand lie beyond the fingers: no roll starts there.
    plan = plan_drop_spot(get_prism("cube"), 2, 1, DEFAULT, (0.20, 0.25))
    assert plan.spot == DEFAULT and plan.roll is None and plan.margin == -math.inf


def test_a_reach_that_is_not_an_interval_is_refused() -> None:
    with pytest.raises(ValueError, match=r"reach=\(0.05, 0.02\) is not allowed"):
        plan_drop_spot(get_prism("cube"), 2, 1, DEFAULT, (0.05, 0.02))
    with pytest.raises(ValueError, match=r"step=0.0 is not allowed"):
        plan_drop_spot(get_prism("cube"), 2, 1, DEFAULT, REACH, step=0.0)


def test_the_shortest_roll_goes_back_three_faces_rather_than_forward_five() -> None:
    # family:568948:3 (8 faces, face 2 unstable) from face 4 to face 1 at hand z 1.8 cm:
    # both ways fit the hand; the palm expert's own rule would roll forward over five faces.
    prism = prism_by_name("family:568948:3")
    spot = (0.0, 0.018)
    forward = roll_plan(prism, 4, 1, spot, direction=RollDirection.FORWARD)
    assert forward.reachable and forward.n_cycles == 5
    assert roll_plan(prism, 4, 1, spot).direction is RollDirection.FORWARD
    plan = shortest_roll(prism, 4, 1, spot)
    assert plan.reachable and plan.direction is RollDirection.BACKWARD and plan.n_cycles == 3


def test_the_shortest_roll_goes_forward_on_a_tie() -> None:
    # family:2026:0 from face 0 to face 2: two faces either way, both fit.
    prism = prism_by_name("family:2026:0")
    backward = roll_plan(prism, 0, 2, DEFAULT, direction=RollDirection.BACKWARD)
    assert backward.reachable and backward.n_cycles == 2
    plan = shortest_roll(prism, 0, 2, DEFAULT)
    assert plan.reachable and plan.direction is RollDirection.FORWARD and plan.n_cycles == 2


def test_the_shortest_roll_takes_the_only_direction_that_fits() -> None:
    # The cube from face 2 to face 1 at 2 cm: one face back; three forward run off the hand.
    plan = shortest_roll(get_prism("cube"), 2, 1, DEFAULT)
    assert plan.reachable and plan.direction is RollDirection.BACKWARD and plan.n_cycles == 1


def test_with_no_direction_that_fits_the_shortest_roll_is_the_plans_own_refusal() -> None:
    # The cube two faces from 13 cm along the hand: off the fingers either way.
    spot = (0.0, 0.13)
    plan = shortest_roll(get_prism("cube"), 2, 0, spot)
    assert not plan.reachable
    assert plan == roll_plan(get_prism("cube"), 2, 0, spot)
