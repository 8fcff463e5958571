"""Tests of the impact coefficient epsilon of eq. 2: paper constant, impact model, calibration."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controllers.epsilon import (
    PAPER_EPSILON,
    EpsilonCache,
    EpsilonModel,
    epsilon_cache_key,
    fit_epsilon,
    impact_epsilon,
    resolve_epsilon,
)


def rectangle(width: float, height: float, mass: float):
    """Homogeneous rectangle centred at the origin: Ic and its lower-left/lower-right corners."""
    ic = mass * (width**2 + height**2) / 12.0
    return ic, np.array([-width / 2, -height / 2]), np.array([width / 2, -height / 2])


def cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def direct_epsilon(mass, ic, r0, r1, x) -> float:
    """E+/E- from first principles: turn about r0 at unit rate, conserve H about r1."""
    r0, r1, x = (np.asarray(p, dtype=float) for p in (r0, r1, x))
    omega_minus = 1.0
    v_minus = omega_minus * np.array([-(x - r0)[1], (x - r0)[0]])  # k x (x - r0)
    h_about_r1 = ic * omega_minus + mass * cross(x - r1, v_minus)
    omega_plus = h_about_r1 / (ic + mass * float(np.dot(x - r1, x - r1)))
    e_minus = 0.5 * ic * omega_minus**2 + 0.5 * mass * float(np.dot(v_minus, v_minus))
    v_plus = omega_plus * np.array([-(x - r1)[1], (x - r1)[0]])
    e_plus = 0.5 * ic * omega_plus**2 + 0.5 * mass * float(np.dot(v_plus, v_plus))
    return e_plus / e_minus


def test_paper_epsilon_is_one_half():
    assert PAPER_EPSILON == 0.5
    assert resolve_epsilon("paper") == 0.5
    assert resolve_epsilon(EpsilonModel.PAPER) == 0.5


@pytest.mark.parametrize("side", [0.02, 0.04, 0.1])
@pytest.mark.parametrize("mass", [0.1, 1.0])
def test_impact_epsilon_of_a_homogeneous_cube_is_one_sixteenth(side, mass):
    # Ic = m a^2/6, (x - r0).(x - r1) = 0, d0^2 = d1^2 = a^2/2:
    # eps = (m a^2/6)^2 / (m a^2/6 + m a^2/2)^2 = (1/6)^2 / (2/3)^2 = 1/16
    ic, r0, r1 = rectangle(side, side, mass)
    assert ic == pytest.approx(mass * side**2 / 6)
    assert impact_epsilon(mass, ic, r0, r1, [0.0, 0.0]) == pytest.approx(1 / 16)


@pytest.mark.parametrize(
    ("width", "height"),
    [(0.04, 0.06), (0.03, 0.08), (0.05, 0.04), (0.02, 0.02)],
)
def test_impact_epsilon_of_a_rectangle_matches_angular_momentum(width, height):
    mass = 0.3
    ic, r0, r1 = rectangle(width, height, mass)
    expected = direct_epsilon(mass, ic, r0, r1, [0.0, 0.0])
    assert impact_epsilon(mass, ic, r0, r1, [0.0, 0.0]) == pytest.approx(expected)
    assert 0.0 < expected < 1.0


def test_impact_epsilon_with_an_offset_centre_of_mass_matches_angular_momentum():
    mass, ic = 1.0, 2.5e-4
    r0, r1, x = [0.0, 0.0], [0.04, 0.0], [0.015, 0.025]
    assert impact_epsilon(mass, ic, r0, r1, x) == pytest.approx(direct_epsilon(mass, ic, r0, r1, x))


@given(
    st.floats(0.0, 2 * math.pi),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_impact_epsilon_does_not_depend_on_the_frame(angle, dy, dz):
    mass = 0.5
    ic, r0, r1 = rectangle(0.03, 0.05, mass)
    x = np.zeros(2)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    shift = np.array([dy, dz])
    moved = [rot @ p + shift for p in (r0, r1, x)]
    assert impact_epsilon(mass, ic, *moved) == pytest.approx(impact_epsilon(mass, ic, r0, r1, x))


def test_a_flat_plank_landing_on_its_long_face_stops_dead():
    # Ic + m p = m (a^2 + b^2)/12 - m a^2/4 + m b^2/4 < 0 when a^2 > 2 b^2: H about r1 would
    # reverse the rotation; both ends stick instead, epsilon = 0
    mass = 0.2
    ic, r0, r1 = rectangle(0.1, 0.02, mass)
    assert impact_epsilon(mass, ic, r0, r1, [0.0, 0.0]) == 0.0


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0, 1e-4, [0, 0], [1, 0], [0.5, 0.5]), "mass"),
        ((1.0, -1e-4, [0, 0], [1, 0], [0.5, 0.5]), "inertia_com"),
        ((1.0, 1e-4, [0, 0, 0], [1, 0], [0.5, 0.5]), "r0"),
        ((1.0, 1e-4, [0, 0], [math.nan, 0], [0.5, 0.5]), "r1"),
        ((1.0, 1e-4, [0, 0], [1, 0], [0.5, 0.0]), "x="),
        ((1.0, 1e-4, [1, 0], [1, 0], [0.5, 0.5]), "r0 and r1"),
    ],
)
def test_impact_epsilon_rejects_bad_input_by_name(args, name):
    with pytest.raises(ValueError, match=name):
        impact_epsilon(*args)


def test_resolve_impact_model_passes_the_geometry_through():
    ic, r0, r1 = rectangle(0.04, 0.04, 0.1)
    assert resolve_epsilon("impact", mass=0.1, inertia_com=ic, r0=r0, r1=r1, x=[0, 0]) == (
        pytest.approx(1 / 16)
    )
    with pytest.raises(ValueError, match="inertia_com, x"):
        resolve_epsilon("impact", mass=0.1, r0=r0, r1=r1)


def test_fit_epsilon_recovers_a_known_slope():
    e_minus = [0.01, 0.02, 0.05, 0.1]
    assert fit_epsilon(e_minus, [0.0625 * e for e in e_minus]) == pytest.approx(0.0625)
    rng = np.random.default_rng(0)
    noisy_minus = rng.uniform(0.001, 0.1, size=200)
    noisy_plus = 0.3 * noisy_minus + rng.normal(0.0, 1e-4, size=200).clip(-0.0003, None)
    assert fit_epsilon(noisy_minus, noisy_plus.clip(0.0, None)) == pytest.approx(0.3, abs=2e-3)
    assert fit_epsilon([0.5], [0.2]) == pytest.approx(0.4)


@pytest.mark.parametrize(
    ("e_minus", "e_plus", "message"),
    [
        ([0.1, 0.2], [0.05], "same length"),
        ([], [], r"e_minus has shape \(0,\); give an array of shape \(n,\)"),
        ([-0.1], [0.05], "e_minus must be >= 0"),
        ([0.1], [-0.05], "e_plus must be >= 0"),
        ([math.inf], [0.05], "e_minus=.inf. holds NaN or inf"),
        ([0.1], [math.nan], "e_plus=.nan. holds NaN or inf"),
        ([0.0, 0.0], [0.0, 0.0], "e_minus must not be all zero"),
        ([0.1], [0.2], "exceeds 1"),
        ([[0.1]], [[0.05]], r"e_minus has shape \(1, 1\)"),
    ],
)
def test_fit_epsilon_rejects_bad_input_by_name(e_minus, e_plus, message):
    with pytest.raises(ValueError, match=message):
        fit_epsilon(e_minus, e_plus)


def test_cache_round_trips_and_keeps_other_entries(tmp_path):
    path = tmp_path / "sub" / "epsilon.json"
    cache = EpsilonCache(path)
    assert cache.get("cube") is None
    cache.put("cube", 0.07)
    cache.put("prism", 0.2)
    assert EpsilonCache(path).get("cube") == 0.07
    assert EpsilonCache(path).get("prism") == 0.2
    assert json.loads(path.read_text()) == {"cube": 0.07, "prism": 0.2}
    assert [p.name for p in path.parent.iterdir()] == ["epsilon.json"]  # no temporary left


def test_cache_rejects_bad_values_keys_and_files(tmp_path):
    cache = EpsilonCache(tmp_path / "epsilon.json")
    with pytest.raises(ValueError, match="value"):
        cache.put("cube", 1.5)
    with pytest.raises(ValueError, match="key"):
        cache.put("", 0.1)
    (tmp_path / "epsilon.json").write_text("{not json")
    with pytest.raises(ValueError, match="unreadable"):
        cache.get("cube")
    (tmp_path / "epsilon.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="JSON object"):
        cache.get("cube")


def test_cache_key_is_stable_and_order_independent():
    a = epsilon_cache_key({"shape": "cube", "side": 0.04, "mass": 0.1})
    b = epsilon_cache_key({"mass": 0.1, "side": 0.04, "shape": "cube"})
    assert a == b
    assert len(a) == 64
    assert a != epsilon_cache_key({"shape": "cube", "side": 0.05, "mass": 0.1})
    with pytest.raises(ValueError, match="spec"):
        epsilon_cache_key({"side": math.nan})


def test_resolve_calibrated_reads_the_cache_and_says_when_it_is_missing(tmp_path):
    cache = EpsilonCache(tmp_path / "epsilon.json")
    key = epsilon_cache_key({"shape": "cube"})
    with pytest.raises(ValueError, match="not calibrated yet"):
        resolve_epsilon("calibrated", cache=cache, key=key)
    cache.put(key, 0.08)
    assert resolve_epsilon(EpsilonModel.CALIBRATED, cache=cache, key=key) == 0.08
    with pytest.raises(ValueError, match="cache and key"):
        resolve_epsilon("calibrated", cache=cache)


def test_resolve_rejects_an_unknown_model():
    with pytest.raises(
        ValueError, match="model must be one of 'paper', 'impact', 'online', 'calibrated'"
    ):
        resolve_epsilon("dart")
