"""The finger corrections' geometry: which finger pushes, and where pushing is left alone."""

from __future__ import annotations

import math

import numpy as np

from controllers.finger_corrections import (
    CUP_LINE,
    KNUCKLE_Z,
    correction_finger,
    cup_fits,
    over_fingers,
    overshoot_bend,
)
from palm_roll_env.roll_plan import RollDirection


def _square(z_centre: float, half: float = 0.02) -> np.ndarray:
    """Hand-frame corners of a 4 cm square footprint centred at hand (0, z_centre)."""
    return np.array(
        [[x, 0.0, z_centre + dz] for x in (-half, half) for dz in (-half, half)], dtype=float
    )


def test_an_object_wholly_on_the_palm_is_not_over_the_fingers() -> None:
    assert not over_fingers(_square(KNUCKLE_Z - 0.025))


def test_an_object_reaching_past_the_knuckle_line_is_over_the_fingers() -> None:
    assert over_fingers(_square(KNUCKLE_Z - 0.015))
    assert over_fingers(_square(KNUCKLE_Z + 0.04))


def test_the_finger_nearest_the_extreme_point_pushes_against_a_deviation() -> None:
    corners = _square(0.0) + np.array([0.03, 0.0, 0.0])
    finger, px = correction_finger(math.radians(10.0), corners)  # type: ignore[misc]
    assert finger == "FF" and px == np.max(corners[:, 0])
    assert correction_finger(math.radians(2.0), corners) is None


def test_the_overshoot_bend_acts_only_on_the_last_cycle_with_energy_past_the_apex() -> None:
    assert overshoot_bend(0.01, True) > 0.0
    assert overshoot_bend(0.01, False) == 0.0
    assert overshoot_bend(-0.01, True) == 0.0


def test_the_cup_fits_a_forward_leg_that_ends_before_the_middle_joints_only() -> None:
    assert cup_fits(RollDirection.FORWARD, (-0.02, CUP_LINE - 0.001))
    assert not cup_fits(RollDirection.FORWARD, (-0.02, CUP_LINE + 0.001))
    assert not cup_fits(RollDirection.BACKWARD, (-0.02, 0.03))
