"""The number checks of palm_roll_env.validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palm_roll_env.validation import finite_array, finite_number, integer


def test_an_integer_at_or_above_the_minimum_comes_back_as_an_int() -> None:
    assert integer("frame_skip", np.int64(3)) == 3
    assert type(integer("frame_skip", np.int64(3))) is int
    assert integer("seed", 0, minimum=0) == 0


@pytest.mark.parametrize("bad", [0, -2, True, 2.0, "3", None])
def test_an_integer_check_refuses_naming_the_argument_and_the_bound(bad: object) -> None:
    with pytest.raises(ValueError, match=r"frame_skip=.* is not allowed; give an integer >= 1"):
        integer("frame_skip", bad)


def test_a_finite_number_within_its_bound_comes_back_as_a_float() -> None:
    assert finite_number("mass", "0.5", 0.0, strict=True) == 0.5
    assert finite_number("reward_gamma", 0, 0.0) == 0.0
    assert finite_number("tilt_axis", -0.1, -0.1) == -0.1
    assert finite_number("end_tilt", -3.0) == -3.0  # no bound


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("heavy", r"mass='heavy' is not a number; give a finite number > 0.0"),
        (None, r"mass=None is not a number"),
        (0.0, r"mass=0.0 is not allowed; give a finite number > 0.0"),
        (math.nan, r"mass=nan is not allowed"),
        (math.inf, r"mass=inf is not allowed"),
        (True, r"mass=True is not allowed"),
    ],
)
def test_a_finite_number_check_refuses_naming_the_value_and_what_is_allowed(
    value: object, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        finite_number("mass", value, 0.0, strict=True)


def test_the_message_says_what_the_caller_allows() -> None:
    with pytest.raises(ValueError, match=r"force=-1 is not allowed; give a force > 0 \(N\)"):
        finite_number("force", -1, 0.0, strict=True, allowed="a force > 0 (N)")


def test_a_finite_array_of_the_asked_shape_comes_back_as_floats() -> None:
    point = finite_array("com", [1, 2, 3], (3,))
    assert point.dtype == np.float64
    assert point.tolist() == [1.0, 2.0, 3.0]
    assert finite_array("points", [[0, 0, 1], [0, 1, 0]], (None, 3)).shape == (2, 3)


@pytest.mark.parametrize(
    ("value", "shape", "message"),
    [
        ([1.0, 2.0], (3,), r"com has shape \(2,\); give an array of shape \(3,\)"),
        ([], (None, 3), r"com has shape \(0,\); give an array of shape \(n, 3\)"),
        (np.zeros((0, 3)), (None, 3), r"com has shape \(0, 3\); give an array of shape \(n, 3\)"),
        ([1.0, math.nan, 0.0], (3,), r"com=\[1.0, nan, 0.0\] holds NaN or inf"),
        (["a", "b", "c"], (3,), r"com=.* is not numeric"),
    ],
)
def test_a_finite_array_check_refuses_naming_the_argument_and_the_shape(
    value: object, shape: tuple[int | None, ...], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        finite_array("com", value, shape)
