"""The online epsilon of eq. 2: one sample per cycle, and the shared loss factor it refines."""

from __future__ import annotations

import math

import pytest

from controllers.epsilon_online import (
    PRIOR_LOSS,
    OnlineEpsilon,
    epsilon_sample,
)
from controllers.palm_tilt import energy_after_cycle
from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import GRAVITY

CUBE = get_prism("cube")
CUBE_CYCLE = CUBE.cycle_geometry(1)


@pytest.mark.parametrize("epsilon", [0.2, 0.6, 0.9])
def test_a_sample_inverts_eqs_1_to_3_of_the_cycle_it_comes_from(epsilon: float) -> None:
    theta, e0 = 0.3, 0.05
    e1 = energy_after_cycle(e0, CUBE_CYCLE, theta, epsilon, CUBE.mass, GRAVITY)
    assert e1 > 0.0  # it reached the next apex
    sample = epsilon_sample(CUBE_CYCLE, theta, e0, e1, CUBE.mass, GRAVITY)
    assert sample == pytest.approx(epsilon)


def test_a_cycle_that_fell_back_gives_the_bound_with_no_energy_at_the_next_apex() -> None:
    theta, e0 = 0.3, 0.004
    bound = epsilon_sample(CUBE_CYCLE, theta, e0, None, CUBE.mass, GRAVITY)
    assert bound is not None
    at_bound = energy_after_cycle(e0, CUBE_CYCLE, theta, bound, CUBE.mass, GRAVITY)
    assert at_bound == pytest.approx(0.0, abs=1e-12)


def test_a_tilt_past_the_tip_over_gives_no_sample() -> None:
    past_tip = 0.5 * math.pi - CUBE_CYCLE.phi1 + 0.01
    assert epsilon_sample(CUBE_CYCLE, past_tip, 0.0, 0.01, CUBE.mass, GRAVITY) is None


def test_the_prior_scales_the_rigid_impact_loss_and_samples_move_it() -> None:
    online = OnlineEpsilon([1 / 16] * 4)
    assert online.epsilon(0) == pytest.approx(1 - PRIOR_LOSS * 15 / 16)
    online.update(2, 0.5)  # a bouncier landing than the prior says
    assert online.loss_factor == pytest.approx((PRIOR_LOSS + 0.5 / (15 / 16)) / 2)
    # One factor for all faces: what face 2 showed holds for face 0 too.
    assert online.epsilon(0) == online.epsilon(2) > 1 - PRIOR_LOSS * 15 / 16


def test_faces_with_different_geometry_share_the_factor_not_the_value() -> None:
    online = OnlineEpsilon([0.0, 0.5])
    online.update(0, 0.2)
    c = online.loss_factor
    assert online.per_face == pytest.approx((1 - c, 1 - 0.5 * c))


def test_an_upper_bound_counts_only_where_the_estimate_is_above_it() -> None:
    online = OnlineEpsilon([1 / 16] * 4)
    prior = online.epsilon(1)
    online.update(1, prior + 0.1, upper_bound=True)
    assert online.factors == [] and online.epsilon(1) == prior
    online.update(1, prior - 0.1, upper_bound=True)
    assert len(online.factors) == 1 and online.epsilon(1) < prior


def test_faces_whose_rigid_model_loses_nothing_teach_nothing() -> None:
    online = OnlineEpsilon([0.99, 0.1])
    online.update(0, 0.2)
    online.update(1, None)
    assert online.factors == []


def test_every_epsilon_stays_in_the_unit_interval() -> None:
    online = OnlineEpsilon([0.0, 0.9])
    for _ in range(5):
        online.update(1, 0.0)  # ten times the prior's loss
    assert all(0.0 <= e <= 1.0 for e in online.per_face)
    assert online.epsilon(0) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"impact": []}, "one epsilon in"),
        ({"impact": [1.5]}, "one epsilon in"),
        ({"impact": [0.1], "prior_loss": -1.0}, "prior_loss"),
        ({"impact": [0.1], "prior_weight": 0.0}, "prior_weight"),
    ],
)
def test_bad_estimator_arguments_are_refused_by_name(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        OnlineEpsilon(**kwargs)
