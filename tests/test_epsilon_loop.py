"""The closed-loop epsilon calibration: its samples and the faces that pool them."""

from __future__ import annotations

import math

import pytest

from benchmarks.epsilon_loop import _samples_from_log, alike_faces
from controllers.cycle_tracking import CycleEvent
from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import GRAVITY


def _eps(prism, face: int, theta: float, e0: float, e1: float) -> float:
    """Eqs. 1-3 solved for epsilon by hand: (E1 + lift cost) / (E0 + drop gain)."""
    g = prism.cycle_geometry(face)
    m = prism.mass
    gain = m * GRAVITY * g.d0 * (1.0 - math.sin(g.phi0 - theta))
    cost = m * GRAVITY * g.d1 * (1.0 - math.sin(g.phi1 + theta))
    return (e1 + cost) / (e0 + gain)


def test_a_cycle_that_passed_the_next_apex_gives_its_epsilon() -> None:
    cube = get_prism("cube")
    log = [
        (0.0, CycleEvent(landing_face=0, first=True, energy=0.0), 0.84),
        (0.004, CycleEvent(landing_face=1, first=False, energy=0.004), 0.4),
        (0.002, CycleEvent(landing_face=2, first=False, energy=0.002), 0.0),
    ]
    samples = _samples_from_log(cube, log)
    # The first cycle has no landing: only the cycle landing on face 1 is a sample.
    assert samples == [(1, pytest.approx(_eps(cube, 1, 0.4, 0.004, 0.002)))]


def test_a_cycle_that_stopped_short_gives_the_bound_with_no_energy_left() -> None:
    cube = get_prism("cube")
    log = [
        (0.0, CycleEvent(landing_face=0, first=True, energy=0.0), 0.84),
        (0.004, CycleEvent(landing_face=1, first=False, energy=0.004), 0.3),
        # It stood still on face 1 and was tipped again from there: E1 < 0, eps below E1 = 0.
        (0.0, CycleEvent(landing_face=1, first=True, energy=1e-5), 0.89),
        (0.003, CycleEvent(landing_face=2, first=False, energy=0.003), 0.0),
    ]
    samples = _samples_from_log(cube, log)
    assert samples == [(1, pytest.approx(_eps(cube, 1, 0.3, 0.004, 0.0)))]
    bound = samples[0][1]
    # A pass with the same E0 and tilt needs more: its epsilon is above the bound.
    assert _eps(cube, 1, 0.3, 0.004, 0.001) > bound


def test_roll_back_cycles_and_restarts_elsewhere_give_no_sample() -> None:
    cube = get_prism("cube")
    log = [
        (0.004, CycleEvent(landing_face=2, first=False, energy=0.004), 0.3),
        (0.0, CycleEvent(landing_face=3, first=True, energy=0.0, backward=True), -0.79),
        (0.001, CycleEvent(landing_face=2, first=False, energy=0.001, backward=True), 0.0),
        (0.0, CycleEvent(landing_face=1, first=True, energy=0.0), 0.84),
    ]
    assert _samples_from_log(cube, log) == []


def test_faces_with_the_same_landing_pool_their_samples() -> None:
    assert alike_faces(get_prism("cube")) == [[0, 1, 2, 3]] * 4
    # Moving the centre of mass off the axis makes every landing different.
    assert alike_faces(get_prism("cube_offset_com")) == [[0], [1], [2], [3]]
    trapezoid = alike_faces(get_prism("trapezoid"))
    assert all(face in group for face, group in enumerate(trapezoid))
