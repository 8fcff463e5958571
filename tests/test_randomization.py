"""Per-reset domain randomisation: the ranges and their draws (palm_roll_env.randomization)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from palm_roll_env.randomization import Randomization, Variation, sample_variation

FULL: dict[str, Any] = {
    "mass": (0.1, 1.0),
    "friction": (1.0, 1.5),
    "com_offset": 0.003,
    "vision_noise_std": (0.0, 0.005),
    "drop_position": 0.005,
    "drop_angle": 0.05,
}


def test_from_any_of_none_randomises_nothing() -> None:
    ranges = Randomization.from_any(None)
    assert ranges == Randomization()
    assert all(getattr(ranges, f.name) is None for f in dataclasses.fields(ranges))


def test_from_any_returns_an_instance_unchanged() -> None:
    ranges = Randomization(mass=(0.2, 0.4))
    assert Randomization.from_any(ranges) is ranges


def test_from_any_of_a_dict_sets_the_fields_and_turns_lists_into_tuples() -> None:
    ranges = Randomization.from_any({**FULL, "mass": [0.1, 1.0]})
    assert ranges == Randomization(**FULL)
    assert ranges.mass == (0.1, 1.0)
    assert isinstance(ranges.mass, tuple)
    assert Randomization.from_any({}) == Randomization()


@pytest.mark.parametrize("value", [[("mass", (0.1, 1.0))], "mass", 3, (0.1, 1.0)])
def test_from_any_refuses_what_is_not_none_an_instance_or_a_mapping(value: Any) -> None:
    with pytest.raises(ValueError, match="randomize"):
        Randomization.from_any(value)


def test_from_any_refuses_unknown_keys_and_lists_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match="colour") as error:
        Randomization.from_any({"mass": (0.1, 1.0), "colour": (0, 1)})
    for field in FULL:
        assert field in str(error.value)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass", (1.0, 0.1)),
        ("friction", (1.5, 1.0)),
        ("vision_noise_std", (0.005, 0.0)),
        ("mass", (-0.5, 1.0)),
        ("mass", (0.0, 1.0)),
        ("friction", (0.0, 0.5)),
        ("vision_noise_std", (-0.001, 0.002)),
        ("vision_noise_std", (0.0, 0.1)),
        ("mass", (0.1, np.inf)),
        ("mass", (np.nan, 1.0)),
        ("mass", 0.5),
        ("mass", (0.1, 0.5, 1.0)),
        ("mass", ("light", "heavy")),
        ("com_offset", -0.001),
        ("com_offset", 0.05),
        ("drop_position", -0.001),
        ("drop_position", 0.1),
        ("drop_angle", -0.1),
        ("drop_angle", 1.0),
        ("drop_angle", np.nan),
        # A (low, high) pair where a single bound is expected: a ValueError, not a TypeError.
        ("com_offset", (0.0, 0.003)),
        ("drop_position", (0.0, 0.005)),
        ("drop_angle", "wide"),
    ],
)
def test_bad_ranges_are_refused_naming_the_field(field: str, value: Any) -> None:
    with pytest.raises(ValueError, match=field):
        Randomization.from_any({field: value})
    with pytest.raises(ValueError, match=field):
        Randomization(**{field: value})


def test_an_empty_range_draws_nothing_from_the_generator() -> None:
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert sample_variation(Randomization(), rng) == Variation()
    assert rng.bit_generator.state == state


def test_a_degenerate_range_draws_its_single_value() -> None:
    variation = sample_variation(
        Randomization(mass=(0.3, 0.3), com_offset=0.0), np.random.default_rng(1)
    )
    assert variation.mass == 0.3
    assert variation.com_offset == (0.0, 0.0, 0.0)


def test_different_seeds_draw_different_variations() -> None:
    ranges = Randomization(**FULL)
    draws = {sample_variation(ranges, np.random.default_rng(seed)) for seed in range(10)}
    assert len(draws) == 10


ranges_strategy = st.builds(
    lambda mass, friction, com, noise, drop, angle: Randomization(
        mass=mass,
        friction=friction,
        com_offset=com,
        vision_noise_std=noise,
        drop_position=drop,
        drop_angle=angle,
    ),
    mass=st.none()
    | st.tuples(st.floats(0.01, 2.0), st.floats(0.0, 2.0)).map(lambda t: (t[0], t[0] + t[1])),
    friction=st.none()
    | st.tuples(st.floats(0.1, 2.0), st.floats(0.0, 1.0)).map(lambda t: (t[0], t[0] + t[1])),
    com=st.none() | st.floats(0.0, 0.02),
    noise=st.none()
    | st.tuples(st.floats(0.0, 0.02), st.floats(0.0, 0.03)).map(lambda t: (t[0], t[0] + t[1])),
    drop=st.none() | st.floats(0.0, 0.03),
    angle=st.none() | st.floats(0.0, 0.5),
)


@settings(max_examples=200, deadline=None)
@given(ranges=ranges_strategy, seed=st.integers(0, 2**63))
def test_sample_variation_is_reproducible_and_stays_within_the_ranges(
    ranges: Randomization, seed: int
) -> None:
    variation = sample_variation(ranges, np.random.default_rng(seed))
    assert sample_variation(ranges, np.random.default_rng(seed)) == variation
    for field in ("mass", "friction", "vision_noise_std"):
        bounds, value = getattr(ranges, field), getattr(variation, field)
        if bounds is None:
            assert value is None
        else:
            assert bounds[0] <= value <= bounds[1]
    if ranges.com_offset is None:
        assert variation.com_offset is None
    else:
        assert variation.com_offset[0] == 0.0  # only the rolling (y-z) plane
        assert max(abs(v) for v in variation.com_offset) <= ranges.com_offset
    bound = ranges.drop_position or 0.0
    assert all(abs(v) <= bound for v in variation.drop_shift)
    assert abs(variation.drop_angle) <= (ranges.drop_angle or 0.0)


def test_draws_cover_their_ranges() -> None:
    ranges = Randomization(**FULL)
    rng = np.random.default_rng(3)
    draws = [sample_variation(ranges, rng) for _ in range(2000)]
    masses = np.array([d.mass for d in draws])
    assert masses.min() < 0.15 and masses.max() > 0.95
    assert np.mean(masses) == pytest.approx(0.55, abs=0.03)
    angles = np.array([d.drop_angle for d in draws])
    assert angles.min() < -0.045 and angles.max() > 0.045
    shifts = np.array([d.drop_shift for d in draws])
    assert shifts.min() < -0.0045 and shifts.max() > 0.0045
