"""The drop spot planned from the roll that follows (controllers.drop_plan)."""

from __future__ import annotations

import math

import pytest

from controllers.drop_plan import plan_drop_spot
from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import SUPPORT_START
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
