"""The energy model of Section IV against MuJoCo: a cube rolled over one edge on a fixed palm.

The experiment is :func:`benchmarks.epsilon_calibration.measure_cycle` (it drives
:class:`~palm_roll_env.sim.HandSim` directly): the palm is held at a tilt ``theta`` by the arm
mount's ``mount_tilt`` joint, the cube starts at the apex of the cycle landing on face 1 (centre
of mass vertically above the pivot ``r0`` in the world frame) with a push of
``E0 = 1e-4 J``, and the kinetic energy (eq. 5, true velocities, full inertia) is followed at
1 ms. ``E-`` is the rigid-pivot energy on the last step before the landing vertex reaches the
palm plane: the kinetic energy plus the potential the rigid model still has to release,
``m g d0 [sin(phi0 - theta - psi) - sin(phi0 - theta)]`` for the remaining turn ``psi <= 0``.

Tolerance of eq. 1, ``E- = E0 + m g d0 (1 - sin(phi0 - theta))``: **5 % relative**. Measured
(cube, theta = 10/20/30 deg, m = 0.1/1.0 kg): -2.9 % ... +1.2 %. The deviations are physical:

* soft contacts: the pivot edge sinks 0.3-0.6 mm into the palm and the palm itself (a servoed
  arm mount of finite mass) gives way, more so under 1 kg (the tilt joint yields 0.05 deg
  against 0.006 deg under 0.1 kg), which lowers ``E-`` by up to 3 %; the raw kinetic energy
  at the touch misses the last part of the turn (the landing vertex touches while the pivot is
  sunk) and is 0.6-7.5 % below eq. 1;
* pivot slip: at steep tilts the pivot creeps downhill (1.6 mm at 30 deg), releasing
  ``m g s sin(theta)`` more than eq. 1 assumes.

``E+`` is the rigid-pivot energy at the end of the lifting phase (the largest turn about ``r1``,
or the next apex), see :mod:`benchmarks.epsilon_calibration`. MuJoCo's effective epsilon for
the cube is 0.08-0.17 against the impact model's 1/16: the landing vertex sinks about 1.8 mm and
the soft contact returns part of that energy, and the ratio grows with the tilt and the mass.
"""

from __future__ import annotations

import math

import pytest

import benchmarks.epsilon_calibration as calibration
from benchmarks.epsilon_calibration import (
    calibrate_epsilon,
    calibration_cache_key,
    cycle_tilt_limit,
    measure_cycle,
)
from controllers.epsilon import EpsilonCache, resolve_epsilon
from palm_roll_env.catalogue import get_prism
from palm_roll_env.sim import HandSim

#: Relative tolerance of eq. 1 against the simulated E- (see the module docstring).
EQ1_TOLERANCE = 0.05
#: The raw kinetic energy at the touch may fall this far below eq. 1 (soft-contact sinking).
RAW_TOLERANCE = 0.12

TILTS_DEG = (10.0, 20.0, 30.0)
MASSES = (0.1, 1.0)


@pytest.fixture(scope="module")
def cube_cycles() -> dict[tuple[float, float], calibration.CycleMeasurement]:
    out = {}
    for mass in MASSES:
        prism = get_prism("cube").with_changes(mass=mass)
        sim = HandSim(prism)
        for deg in TILTS_DEG:
            out[(mass, deg)] = measure_cycle(prism, 1, math.radians(deg), sim=sim)
    return out


@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize("deg", TILTS_DEG)
def test_drop_energy_matches_eq1(
    cube_cycles: dict[tuple[float, float], calibration.CycleMeasurement], mass: float, deg: float
) -> None:
    c = cube_cycles[(mass, deg)]
    assert c.e0 == pytest.approx(1e-4)
    assert c.e_minus == pytest.approx(c.e_minus_model, rel=EQ1_TOLERANCE)
    assert c.e_minus_model * (1.0 - RAW_TOLERANCE) <= c.e_minus_raw <= c.e_minus * 1.001
    assert abs(c.pivot_slip) < 3e-3  # the pivot holds to within a few millimetres


@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize("deg", TILTS_DEG)
def test_cube_effective_epsilon(
    cube_cycles: dict[tuple[float, float], calibration.CycleMeasurement], mass: float, deg: float
) -> None:
    c = cube_cycles[(mass, deg)]
    # MuJoCo keeps more than the rigid, no-bounce impact model's 1/16, but far less than
    # the paper's DART value 0.5.
    assert 1.0 / 16.0 <= c.epsilon <= 0.2
    assert c.passed_apex == (deg == 30.0)  # lift cost at 30 deg is below 1/16 E-


def test_cube_epsilon_does_not_depend_on_the_face() -> None:
    prism = get_prism("cube")
    sim = HandSim(prism)
    values = [measure_cycle(prism, i, math.radians(20.0), sim=sim).epsilon for i in range(4)]
    assert max(values) - min(values) < 1e-3


def test_measure_cycle_rejects_bad_values() -> None:
    prism = get_prism("cube")
    with pytest.raises(ValueError, match="tilt"):
        measure_cycle(prism, 1, math.radians(50.0))
    with pytest.raises(ValueError, match="tilt"):
        measure_cycle(prism, 1, math.nan)
    with pytest.raises(ValueError, match="e0"):
        measure_cycle(prism, 1, 0.2, e0=0.0)
    with pytest.raises(ValueError, match="face"):
        measure_cycle(prism, 4, 0.2)
    with pytest.raises(ValueError, match="sim"):
        measure_cycle(prism, 1, 0.2, sim=HandSim(get_prism("star")))


def test_cycle_tilt_limit() -> None:
    assert cycle_tilt_limit(get_prism("cube"), 0) == pytest.approx(math.pi / 4)
    offset = get_prism("cube_offset_com")
    # Landing on face 1 needs the apex of face 0's cycle too (tip-over 31 deg).
    assert math.degrees(cycle_tilt_limit(offset, 1)) == pytest.approx(31.0, abs=0.1)


def test_calibrate_epsilon_and_cache(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    prism = get_prism("trapezoid")
    cache = EpsilonCache(tmp_path / "eps.json")
    first = calibrate_epsilon(prism, cache=cache)
    assert not first.from_cache
    assert 0.0 < first.epsilon < 1.0
    assert len(first.per_face) == prism.n_faces == len(first.impact)
    assert all(0.0 <= v < 1.0 for v in first.per_face)
    assert len(first.cycles) == 3 * prism.n_faces
    # Face 0 (the long base) stops the trapezoid, as the impact model says (epsilon 0).
    assert first.impact[0] == 0.0
    assert first.per_face[0] < 0.05
    assert first.key == calibration_cache_key(prism)
    assert cache.get(first.key) == pytest.approx(first.epsilon)
    assert resolve_epsilon("calibrated", cache=cache, key=first.key) == pytest.approx(first.epsilon)

    def no_simulation(*args: object, **kwargs: object) -> None:
        raise AssertionError("a cached calibration must not simulate")

    monkeypatch.setattr(calibration, "measure_cycle", no_simulation)
    monkeypatch.setattr(calibration, "HandSim", no_simulation)
    second = calibrate_epsilon(prism, cache=EpsilonCache(tmp_path / "eps.json"))
    assert second.from_cache
    assert second.cycles == ()
    assert second.epsilon == pytest.approx(first.epsilon)
    assert second.per_face == pytest.approx(first.per_face)
    # Another mass is another key: it would have to simulate.
    with pytest.raises(AssertionError, match="must not simulate"):
        calibrate_epsilon(prism.with_changes(mass=1.0), cache=cache)


def test_calibration_key_ignores_the_name_only() -> None:
    cube = get_prism("cube")
    assert calibration_cache_key(cube) == calibration_cache_key(cube.with_changes(name="x"))
    for changed in (
        cube.with_changes(mass=0.6),
        cube.with_changes(friction=1.0),
        cube.with_changes(length=0.05),
        cube.with_changes(com_offset=(0.0, 0.001, 0.0)),
    ):
        assert calibration_cache_key(changed) != calibration_cache_key(cube)
    assert calibration_cache_key(cube, seed=1) != calibration_cache_key(cube)
    assert calibration_cache_key(cube, tilts=(0.2,)) != calibration_cache_key(cube)


def test_calibrate_epsilon_rejects_bad_values() -> None:
    cube = get_prism("cube")
    with pytest.raises(ValueError, match="seed"):
        calibrate_epsilon(cube, seed=-1)
    with pytest.raises(ValueError, match="tilts"):
        calibrate_epsilon(cube, tilts=(math.radians(60.0),))


def test_calibrate_epsilon_with_explicit_tilts_and_seed() -> None:
    result = calibrate_epsilon(get_prism("star"), tilts=(0.15, 0.3, 1.2), seed=3)
    assert len(result.cycles) == 2 * 5  # 1.2 rad is beyond every face's limit
    assert 0.15 < result.epsilon < 0.4
