"""Tests of the palm tilt controller (paper Section IV, eqs. 1-8, and the friction bound)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controllers.palm_tilt import (
    CycleKind,
    TiltMargins,
    TiltStatus,
    allowed_tilt_range,
    drop_energy_gain,
    energy_after_cycle,
    energy_after_first_cycle,
    first_cycle_coefficients,
    friction_tilt_limit,
    harmonic_form,
    harmonic_inequality_intervals,
    kinetic_energy,
    lift_energy_cost,
    naive_tilt,
    tilt_coefficients,
    tilt_for_next_cycle,
    tip_over_tilt,
)

G = 9.81
MASS = 0.1
SIDE = 0.04  # a 40 mm cube
D_CUBE = SIDE / math.sqrt(2.0)
QUARTER = math.pi / 4.0
NO_MARGINS = TiltMargins(energy_margin=0.0, stop_margin=0.0, tip_margin=0.0, friction_margin=0.0)
#: The defaults with 0.05 rad kept below the friction bound (the default keeps none).
FRICTION_MARGIN = TiltMargins(friction_margin=0.05)


@dataclass(frozen=True)
class Cycle:
    d0: float
    d1: float
    phi0: float
    phi1: float


CUBE = Cycle(D_CUBE, D_CUBE, QUARTER, QUARTER)


def bisect_root(f, lo: float, hi: float, iterations: int = 200) -> float:
    """Root of an increasing f on [lo, hi] with f(lo) < 0 <= f(hi)."""
    assert f(lo) < 0.0 <= f(hi)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return hi


def decide(geometry=CUBE, E0=0.0, epsilon=0.5, mu=1.5, *, first=False, last=False, margins=None):
    return tilt_for_next_cycle(
        geometry,
        E0,
        epsilon,
        MASS,
        G,
        mu,
        first_cycle=first,
        last_cycle=last,
        margins=margins,
    )


acute = st.floats(min_value=0.15, max_value=1.4)
lengths = st.floats(min_value=0.005, max_value=0.2)
epsilons = st.floats(min_value=0.0, max_value=1.0)


@st.composite
def triangles(draw):
    phi0 = draw(acute)
    phi1 = draw(st.floats(min_value=0.15, max_value=min(1.4, math.pi - phi0 - 0.2)))
    return Cycle(draw(lengths), draw(lengths), phi0, phi1)


# ---------------------------------------------------------------------------------- eq. 5


def test_kinetic_energy_adds_translation_and_rotation():
    # 1/2 (0.2 * (3^2 + 4^2) + 0.01 * 2^2) = 1/2 (5 + 0.04) = 2.52
    assert kinetic_energy(0.2, 0.01, [3.0, 4.0], 2.0) == pytest.approx(2.52)
    assert kinetic_energy(0.2, 0.01, np.array([0.0, 3.0, 4.0]), -2.0) == pytest.approx(2.52)
    assert kinetic_energy(0.2, 0.01, 5.0, 0.0) == pytest.approx(2.5)


def test_kinetic_energy_rejects_bad_mass_and_velocity():
    with pytest.raises(ValueError, match="mass"):
        kinetic_energy(0.0, 0.01, [1.0], 1.0)
    with pytest.raises(ValueError, match="v must be finite"):
        kinetic_energy(1.0, 0.01, [math.nan, 0.0], 1.0)
    with pytest.raises(ValueError, match="inertia_x"):
        kinetic_energy(1.0, -1.0, [0.0], 1.0)


# ------------------------------------------------------------------------------ eqs. 1-3, 8


def test_drop_gain_is_a_full_fall_of_d0_when_the_tilt_equals_phi0():
    # sin(phi0 - theta) = 0: the centre of mass falls from d0 to the palm line through r0
    assert drop_energy_gain(0.03, 0.6, 0.6, 2.0, G) == pytest.approx(2.0 * G * 0.03)
    # at the apex orientation (phi0 - theta = pi/2) nothing is gained
    assert drop_energy_gain(0.03, math.pi / 2 - 0.1, -0.1, 2.0, G) == pytest.approx(0.0)


def test_lift_cost_vanishes_at_the_tip_over_tilt():
    theta = tip_over_tilt(0.5)
    assert theta == pytest.approx(math.pi / 2 - 0.5)
    assert lift_energy_cost(0.03, 0.5, theta, 1.0, G) == pytest.approx(0.0, abs=1e-15)
    # flat palm, cube: lift d1 (1 - sin 45 deg)
    assert lift_energy_cost(D_CUBE, QUARTER, 0.0, MASS, G) == pytest.approx(
        MASS * G * D_CUBE * (1 - math.sqrt(0.5))
    )


def test_energy_after_cycle_composes_drop_impact_and_lift():
    theta, eps, e0 = 0.2, 0.3, 0.004
    gain = drop_energy_gain(CUBE.d0, CUBE.phi0, theta, MASS, G)
    cost = lift_energy_cost(CUBE.d1, CUBE.phi1, theta, MASS, G)
    assert energy_after_cycle(e0, CUBE, theta, eps, MASS, G) == pytest.approx(
        eps * (e0 + gain) - cost
    )


def test_first_cycle_energy_is_eq_8():
    theta, e0 = 0.3, 0.002
    expected = e0 - MASS * G * D_CUBE * (1 - math.sin(QUARTER + theta))
    assert energy_after_first_cycle(e0, CUBE, theta, MASS, G) == pytest.approx(expected)


@given(triangles(), epsilons, st.floats(0.0, 0.05), st.floats(0.0, 1.2))
def test_energy_after_cycle_equals_mg_times_the_eq_6_form(geometry, eps, e0, theta):
    a, b, c = tilt_coefficients(
        geometry.d0, geometry.d1, geometry.phi0, geometry.phi1, eps, e0, MASS, G
    )
    direct = energy_after_cycle(e0, geometry, theta, eps, MASS, G)
    via_6 = MASS * G * (a * math.sin(theta) + b * math.cos(theta) - c)
    assert direct == pytest.approx(via_6, abs=1e-12)


@given(triangles(), st.floats(0.0, 0.05), st.floats(0.0, 1.2))
def test_first_cycle_coefficients_reproduce_eq_8(geometry, e0, theta):
    a, b, c = first_cycle_coefficients(geometry.d1, geometry.phi1, e0, MASS, G)
    direct = energy_after_first_cycle(e0, geometry, theta, MASS, G)
    assert direct == pytest.approx(MASS * G * (a * math.sin(theta) + b * math.cos(theta) - c))


@given(triangles(), epsilons, st.floats(0.0, 0.05))
def test_energy_after_cycle_increases_with_tilt_on_the_valid_range(geometry, eps, e0):
    # valid range: the dropping phase exists (phi0 - theta < pi/2) up to the tip-over tilt
    lo = max(0.0, geometry.phi0 - math.pi / 2)
    hi = tip_over_tilt(geometry.phi1)
    thetas = np.linspace(lo, hi, 50)
    energies = [energy_after_cycle(e0, geometry, float(t), eps, MASS, G) for t in thetas]
    assert np.all(np.diff(energies) >= -1e-15)
    first = [energy_after_first_cycle(e0, geometry, float(t), MASS, G) for t in thetas]
    assert np.all(np.diff(first) >= -1e-15)


# ------------------------------------------------------------------------ eqs. 6 and 7, cube


def test_cube_coefficients_by_hand_for_the_paper_epsilon():
    # d = a/sqrt(2), phi = 45 deg, eps = 1/2, E0 = 0:
    # A = d cos45 (1 + eps) = 3a/4, B = d sin45 (1 - eps) = a/4, C = d (1 - eps) = a/(2 sqrt 2)
    a, b, c = tilt_coefficients(D_CUBE, D_CUBE, QUARTER, QUARTER, 0.5, 0.0, MASS, G)
    assert a == pytest.approx(0.75 * SIDE)
    assert b == pytest.approx(0.25 * SIDE)
    assert c == pytest.approx(SIDE / (2 * math.sqrt(2)))


def test_cube_coefficients_by_hand_for_the_impact_epsilon():
    # eps = 1/16: A = 17a/32, B = 15a/32, C = 15a/(16 sqrt 2)
    a, b, c = tilt_coefficients(D_CUBE, D_CUBE, QUARTER, QUARTER, 1 / 16, 0.0, MASS, G)
    assert a == pytest.approx(17 * SIDE / 32)
    assert b == pytest.approx(15 * SIDE / 32)
    assert c == pytest.approx(15 * SIDE / (16 * math.sqrt(2)))


def test_kinetic_energy_at_start_lowers_c_by_eps_e0_over_mg():
    _, _, c0 = tilt_coefficients(D_CUBE, D_CUBE, QUARTER, QUARTER, 0.5, 0.0, MASS, G)
    _, _, c1 = tilt_coefficients(D_CUBE, D_CUBE, QUARTER, QUARTER, 0.5, 0.01, MASS, G)
    assert c0 - c1 == pytest.approx(0.5 * 0.01 / (MASS * G))


@pytest.mark.parametrize(
    ("epsilon", "theta_deg"),
    [
        # E1 = 0 for the cube: eps (1 - cos u) = 1 - sin u with u = 45 deg + theta. With
        # t = tan(u/2): 2 eps t^2 = (1 - t)^2, t = 1 / (1 + sqrt(2 eps)).
        # eps = 1/2: t = 1/2, u = 2 atan(1/2) = 53.130 deg, theta = atan(1/7) = 8.130 deg
        # (eq. 7: k = a sqrt(5/8), varphi = atan(1/3), C/k = 1/sqrt 5,
        #  theta = atan(1/2) - atan(1/3) = atan(1/7)).
        (0.5, math.degrees(math.atan(1 / 7))),
        # eps = 1/16: t = 1/(1 + 1/(2 sqrt 2)) = 0.738796, u = 72.914 deg, theta = 27.914 deg
        # (eq. 7: k = a sqrt(514)/32, varphi = atan(15/17) = 41.424 deg, C/k = 30/sqrt(1028)).
        (1 / 16, 27.9137),
    ],
)
def test_cube_smallest_rolling_tilt_by_hand(epsilon, theta_deg):
    decision = decide(epsilon=epsilon, margins=NO_MARGINS)
    assert decision.status is TiltStatus.FEASIBLE
    assert math.degrees(decision.theta) == pytest.approx(theta_deg, abs=1e-4)
    t = 1 / (1 + math.sqrt(2 * epsilon))
    assert decision.theta == pytest.approx(2 * math.atan(t) - QUARTER)
    # cross-check against a bisection of E1(theta) = 0
    root = bisect_root(lambda th: energy_after_cycle(0.0, CUBE, th, epsilon, MASS, G), 0.0, 0.78)
    assert decision.theta == pytest.approx(root, abs=1e-12)


@given(triangles(), epsilons, st.floats(0.0, 0.02))
def test_closed_form_tilt_matches_bisection(geometry, eps, e0):
    decision = tilt_for_next_cycle(
        geometry, e0, eps, MASS, G, 1.5, first_cycle=False, last_cycle=False, margins=NO_MARGINS
    )
    lo = decision.tilt_range[0]
    tip = min(tip_over_tilt(geometry.phi1), decision.tilt_range[1])

    def f(th):
        return energy_after_cycle(e0, geometry, th, eps, MASS, G)

    scale = MASS * G * geometry.d1
    if decision.status is TiltStatus.FEASIBLE and f(lo) < 0.0 < f(tip) and decision.theta < tip:
        root = bisect_root(f, lo, tip)
        # arcsin is ill-conditioned near 1, so compare tilts loosely and energies tightly
        assert decision.theta == pytest.approx(root, abs=1e-7)
        assert abs(f(decision.theta)) <= 1e-12 * scale


def test_returned_tilt_leaves_exactly_the_energy_margin():
    # (the margin must stay below E+ at the tip-over tilt, eps m g d0 = m g d1 / 16)
    margins = TiltMargins(energy_margin=0.03)
    decision = decide(epsilon=1 / 16, margins=margins)
    assert decision.status is TiltStatus.FEASIBLE
    assert not decision.tips_over
    target = 0.03 * MASS * G * D_CUBE
    assert decision.target_energy == pytest.approx(target)
    assert energy_after_cycle(0.0, CUBE, decision.theta, 1 / 16, MASS, G) == pytest.approx(target)
    assert decision.predicted_energy == pytest.approx(target)
    # and any smaller tilt falls short of it
    assert energy_after_cycle(0.0, CUBE, decision.theta - 1e-3, 1 / 16, MASS, G) < target
    assert decision.feasible == ((decision.theta, decision.tilt_range[1]),)


def test_larger_energy_margin_asks_for_a_larger_tilt():
    small = decide(epsilon=1 / 16, margins=TiltMargins(energy_margin=0.01))
    large = decide(epsilon=1 / 16, margins=TiltMargins(energy_margin=0.05))
    assert small.theta < large.theta


def test_large_start_energy_rolls_on_at_the_minimum_tilt():
    # E0 = 1 J on a 0.1 kg cube: E1(0) = eps (E0 + gain) - cost >> margin
    decision = decide(E0=1.0, epsilon=0.5)
    assert decision.status is TiltStatus.ALWAYS
    assert decision.theta == 0.0
    assert decision.predicted_energy > decision.target_energy
    assert decision.feasible == (decision.tilt_range,)


def test_unreachable_apex_is_flagged_never_and_takes_the_friction_limit():
    # a long d1, almost no energy kept in the impact, and mu = 0.3 (atan = 16.7 deg):
    # the tip-over tilt 70 deg is far beyond friction, the energy never suffices
    geometry = Cycle(d0=0.01, d1=0.05, phi0=math.radians(60), phi1=math.radians(20))
    decision = decide(geometry, epsilon=0.01, mu=0.3, margins=FRICTION_MARGIN)
    assert decision.status is TiltStatus.NEVER
    assert not decision.ok
    assert decision.feasible == ()
    assert decision.theta == pytest.approx(math.atan(0.3) - 0.05)
    assert decision.theta == decision.tilt_range[1]
    assert decision.predicted_energy < 0.0


def test_tipping_is_used_when_the_energy_margin_needs_more_than_the_tip_over_tilt():
    # eps = 0: nothing survives the impact, so E1 >= margin > 0 is impossible below the
    # tip-over tilt (E1 there is E+ = 0); the object is rolled on by tipping it
    decision = decide(epsilon=0.0)
    assert decision.status is TiltStatus.FEASIBLE
    assert decision.theta == pytest.approx(QUARTER + 0.05)
    assert decision.tips_over


# ------------------------------------------------------------------------ first cycle, eq. 8


def test_first_cycle_at_rest_needs_the_centre_of_mass_over_the_pivot():
    # d1 sin(phi1 + theta) >= d1 - 0  =>  sin(45 deg + theta) >= 1  =>  theta >= 45 deg
    decision = decide(first=True, margins=NO_MARGINS)
    assert decision.kind is CycleKind.FIRST
    assert decision.status is TiltStatus.FEASIBLE
    assert math.degrees(decision.theta) == pytest.approx(45.0)
    assert decision.predicted_energy == pytest.approx(0.0, abs=1e-15)


def test_first_cycle_at_rest_with_margins_tips_past_45_degrees():
    decision = decide(first=True)
    assert decision.status is TiltStatus.FEASIBLE
    assert decision.theta == pytest.approx(QUARTER + TiltMargins().tip_margin)
    assert decision.tips_over


def test_first_cycle_ignores_epsilon():
    assert decide(first=True, epsilon=0.0).theta == decide(first=True, epsilon=1.0).theta


def test_first_cycle_with_a_push_solves_eq_8_with_the_margin():
    # E0 = 0.1 m g d1, margin 0.05 m g d1: 1 - sin(45 deg + theta) <= 0.05
    e0 = 0.1 * MASS * G * D_CUBE
    decision = decide(E0=e0, first=True)
    assert decision.status is TiltStatus.FEASIBLE
    assert decision.theta == pytest.approx(math.asin(0.95) - QUARTER)
    assert energy_after_first_cycle(e0, CUBE, decision.theta, MASS, G) == pytest.approx(
        0.05 * MASS * G * D_CUBE
    )


def test_first_cycle_at_rest_with_mu_one_is_infeasible_under_the_friction_margin():
    # atan(1) = 45 deg is exactly the tilt the cube needs; a 0.05 rad friction margin forbids it
    decision = decide(first=True, mu=1.0, margins=FRICTION_MARGIN)
    assert decision.status is TiltStatus.NEVER
    assert decision.theta == pytest.approx(QUARTER - 0.05)
    # without margins the friction limit itself is allowed (tan(theta) <= mu is not strict)
    exact = decide(first=True, mu=1.0, margins=NO_MARGINS)
    assert exact.status is TiltStatus.FEASIBLE
    assert exact.theta == pytest.approx(QUARTER)
    # the default margins keep the bound but want tip_margin past 45 deg: never, at the bound
    default = decide(first=True, mu=1.0)
    assert default.status is TiltStatus.NEVER
    assert default.theta == pytest.approx(QUARTER)
    # a small push at release makes it feasible below the margin:
    # E0 >= m g d1 (1 - sin(45 deg + hi)) + margin
    hi = QUARTER - 0.05
    e0 = MASS * G * D_CUBE * ((1 - math.sin(QUARTER + hi)) + 0.05) * 1.01
    pushed = decide(E0=e0, first=True, mu=1.0, margins=FRICTION_MARGIN)
    assert pushed.status is TiltStatus.FEASIBLE
    assert pushed.theta <= hi


# ------------------------------------------------------------------------------- last cycle


def test_last_cycle_stops_the_object_on_the_landing_face():
    decision = decide(E0=0.001, epsilon=1 / 16, last=True)
    assert decision.kind is CycleKind.LAST
    assert decision.status is TiltStatus.FEASIBLE
    assert decision.theta == 0.0  # the default rest tilt: a flat palm
    assert decision.predicted_energy < 0.0
    assert decision.predicted_energy <= decision.target_energy
    assert decision.target_energy == pytest.approx(-0.05 * MASS * G * D_CUBE)


def test_last_cycle_prefers_the_rest_tilt_but_keeps_the_stop_margin():
    base = decide(E0=0.001, epsilon=1 / 16, last=True)
    (_, end) = base.feasible[0]
    inside = decide(E0=0.001, epsilon=1 / 16, last=True, margins=TiltMargins(rest_tilt=0.5 * end))
    assert inside.theta == pytest.approx(0.5 * end)
    beyond = decide(E0=0.001, epsilon=1 / 16, last=True, margins=TiltMargins(rest_tilt=1.2))
    assert beyond.theta == pytest.approx(end)
    # the end of the stop set is where E1 equals -stop_margin m g d1
    assert energy_after_cycle(0.001, CUBE, end, 1 / 16, MASS, G) == pytest.approx(
        base.target_energy
    )


def test_last_cycle_that_cannot_stop_is_flagged_never_at_the_minimum_tilt():
    decision = decide(E0=1.0, epsilon=0.5, last=True)
    assert decision.status is TiltStatus.NEVER
    assert decision.theta == 0.0
    assert decision.predicted_energy > 0.0


def test_last_cycle_with_every_tilt_stopping_is_always():
    # eps = 0: nothing survives the impact; E1 = -m g d1 (1 - sin(45 deg + theta)) <= -0.05 m g d1
    # for theta <= asin(0.95) - 45 deg = 26.8 deg, so every tilt up to 0.4 rad stops it
    narrow = TiltMargins(theta_max=0.4)
    decision = decide(epsilon=0.0, last=True, margins=narrow)
    assert decision.status is TiltStatus.ALWAYS
    assert decision.theta == 0.0


def test_a_cycle_cannot_be_first_and_last():
    with pytest.raises(ValueError, match="first_cycle and last_cycle"):
        decide(first=True, last=True)


# --------------------------------------------------------------------------- eq. 7 in general


@given(
    st.floats(-10, 10, allow_nan=False),
    st.floats(-10, 10, allow_nan=False),
    st.floats(-7, 7, allow_nan=False),
)
def test_harmonic_form_reproduces_the_linear_combination(a, b, theta):
    if math.hypot(a, b) < 1e-9:
        return
    k, varphi = harmonic_form(a, b)
    assert -math.pi < varphi <= math.pi
    assert k == pytest.approx(math.hypot(a, b))
    assert math.sin(varphi) == pytest.approx(b / k, abs=1e-12)
    assert math.cos(varphi) == pytest.approx(a / k, abs=1e-12)
    lhs = a * math.sin(theta) + b * math.cos(theta)
    assert lhs == pytest.approx(k * math.sin(theta + varphi), abs=1e-9)


def test_harmonic_form_phase_is_pi_not_minus_pi_on_the_negative_axis():
    assert harmonic_form(-1.0, -0.0) == (1.0, math.pi)
    assert harmonic_form(-1.0, 0.0) == (1.0, math.pi)


def test_harmonic_form_without_amplitude_is_rejected():
    with pytest.raises(ValueError, match="A and B"):
        harmonic_form(0.0, 0.0)


@given(
    st.floats(-2, 2, allow_nan=False),
    st.floats(-2, 2, allow_nan=False),
    st.floats(-3, 3, allow_nan=False),
    st.floats(-4, 4, allow_nan=False),
    st.floats(0, 5, allow_nan=False),
)
def test_inequality_intervals_agree_with_a_dense_grid(a, b, c, lo, width):
    hi = lo + width
    intervals = harmonic_inequality_intervals(a, b, c, lo, hi)
    for (s0, e0), (s1, _) in itertools.pairwise(intervals):
        assert s0 <= e0 < s1
    for theta in np.linspace(lo, hi, 301):
        value = a * math.sin(theta) + b * math.cos(theta) - c
        inside = any(s - 1e-9 <= theta <= e + 1e-9 for s, e in intervals)
        if value > 1e-7:
            assert inside
        elif value < -1e-7:
            assert not inside


def test_inequality_can_split_into_two_intervals_on_a_wide_range():
    # sin(theta) >= -0.9 fails only around -pi/2 (mod 2 pi)
    intervals = harmonic_inequality_intervals(1.0, 0.0, -0.9, -3.0, 0.0)
    assert len(intervals) == 2
    assert intervals[0][0] == -3.0
    assert intervals[1][1] == 0.0


# --------------------------------------------------------------------- friction and the range


def test_friction_bound_is_atan_mu():
    assert math.degrees(friction_tilt_limit(1.5)) == pytest.approx(56.3099, abs=1e-4)
    assert math.degrees(friction_tilt_limit(1.0)) == pytest.approx(45.0)
    with pytest.raises(ValueError, match="mu"):
        friction_tilt_limit(0.0)


def test_allowed_range_is_capped_by_reach_and_friction():
    margins = FRICTION_MARGIN
    assert allowed_tilt_range(1.5, margins) == pytest.approx((0.0, math.atan(1.5) - 0.05))
    assert allowed_tilt_range(1.5, TiltMargins()) == pytest.approx((0.0, math.atan(1.5)))
    assert allowed_tilt_range(100.0, margins) == pytest.approx((0.0, math.radians(60)))
    # a flat palm is friction-safe whatever mu
    assert allowed_tilt_range(0.01, margins) == (0.0, 0.0)
    with pytest.raises(ValueError, match="theta_min"):
        allowed_tilt_range(0.01, TiltMargins(theta_min=0.1))


# ---------------------------------------------------------------------------- naive baseline


def test_naive_tilt_is_just_past_90_degrees_minus_phi1():
    assert naive_tilt(QUARTER) == pytest.approx(QUARTER + 0.05)
    assert naive_tilt(math.radians(60), margin=0.0) == pytest.approx(math.radians(30))
    assert naive_tilt(QUARTER, mu=1.0) == pytest.approx(QUARTER)  # clipped at atan(1)
    assert naive_tilt(QUARTER, mu=1.0, friction_margin=0.05) == pytest.approx(QUARTER - 0.05)


# -------------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"energy_margin": -0.1}, "energy_margin"),
        ({"stop_margin": 2.0}, "stop_margin"),
        ({"tip_margin": math.nan}, "tip_margin"),
        ({"friction_margin": 1.0}, "friction_margin"),
        ({"theta_min": -2.0}, "theta_min"),
        ({"theta_max": 2.0}, "theta_max"),
        ({"theta_min": 0.5, "theta_max": 0.4}, "theta_max"),
        ({"rest_tilt": -2.0}, "rest_tilt"),
    ],
)
def test_bad_margins_are_rejected_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        TiltMargins(**kwargs)


@pytest.mark.parametrize(
    ("geometry", "name"),
    [
        (Cycle(0.0, D_CUBE, QUARTER, QUARTER), "geometry.d0"),
        (Cycle(D_CUBE, -1.0, QUARTER, QUARTER), "geometry.d1"),
        (Cycle(D_CUBE, D_CUBE, 0.0, QUARTER), "geometry.phi0"),
        (Cycle(D_CUBE, D_CUBE, QUARTER, math.inf), "geometry.phi1"),
        (Cycle(D_CUBE, D_CUBE, 2.0, 1.2), "phi0 \\+ geometry.phi1"),
    ],
)
def test_bad_geometry_is_rejected_by_name(geometry, name):
    with pytest.raises(ValueError, match=name):
        decide(geometry)


def test_geometry_without_the_four_attributes_is_rejected():
    with pytest.raises(ValueError, match="d0, d1, phi0, phi1"):
        energy_after_cycle(0.0, object(), 0.1, 0.5, MASS, G)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"E0": -1.0}, "E0"),
        ({"epsilon": 1.5}, "epsilon"),
        ({"mu": -1.0}, "mu"),
    ],
)
def test_bad_decision_inputs_are_rejected_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        decide(**kwargs)


def test_bad_mass_and_gravity_are_rejected_by_name():
    with pytest.raises(ValueError, match="mass"):
        tilt_coefficients(0.1, 0.1, 0.5, 0.5, 0.5, 0.0, 0.0, G)
    with pytest.raises(ValueError, match=r"g=-9\.81 is not allowed"):
        lift_energy_cost(0.1, 0.5, 0.1, 1.0, -G)
    with pytest.raises(ValueError, match="theta"):
        drop_energy_gain(0.1, 0.5, 2.0, 1.0, G)
