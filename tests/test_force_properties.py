"""Property tests of the force distribution (eq. 11) on random contact sets in 3-D.

Complements tests/test_force_distribution.py (contacts on the faces of a cube) with contacts
anywhere around the centre of mass, normals in any direction:

* feasible sets -- wrenches made of forces strictly inside the friction pyramids -- are always
  solved, meet the wrench and stay in the cones, at an objective no worse than the forces the
  wrench was made of;
* infeasible sets -- every friction cone inside one open half-space, a wrench pulling out of
  it -- always raise ForceDistributionError;
* any input whatsoever gives a solution or a ValueError (ForceDistributionError is one), never
  another exception or a non-finite force;
* the solution does not depend on where the object is (translating points and centre of mass).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from controllers.force_distribution import (
    ContactForces,
    ForceDistributionError,
    default_force_scale,
    solve_contact_forces,
)

PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
W1, W2 = 50.0, 1.0
COS8 = math.cos(math.pi / 8)  # the 8-facet pyramid's inscribed circle, relative to the cone

UNIT = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: float(np.linalg.norm(v)) > 0.1
)


def _unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _perpendicular(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    basis = np.linalg.svd(n[None, :])[2][1:]
    return basis[0], basis[1]


def _objective(forces: np.ndarray, normals: np.ndarray, rho: float) -> float:
    """The convex objective (C) of the module docstring, constant dropped."""
    return float(
        (W2 + W1 / (2 * rho**2)) * np.sum(forces * forces)
        - (W1 / rho) * np.sum(np.einsum("ij,ij->i", normals, forces))
    )


def _wrench(points: np.ndarray, forces: np.ndarray, com: np.ndarray) -> np.ndarray:
    return np.concatenate([forces.sum(axis=0), np.cross(points - com, forces).sum(axis=0)])


def _check_solution(
    points: np.ndarray,
    normals: np.ndarray,
    com: np.ndarray,
    wrench: np.ndarray,
    mu: float,
    result: ContactForces,
) -> None:
    f = np.asarray(result.forces)
    assert np.all(np.isfinite(f))
    length = float(np.mean(np.linalg.norm(points - com, axis=1))) or 1.0
    got = _wrench(points, f, com)
    scale = np.linalg.norm(np.concatenate([wrench[:3], wrench[3:] / length]))
    err = np.concatenate([got[:3] - wrench[:3], (got[3:] - wrench[3:]) / length])
    assert np.linalg.norm(err) <= 1e-5 * max(scale, 1e-9)
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    a = np.einsum("ij,ij->i", f, n)
    tangential = np.linalg.norm(f - a[:, None] * n, axis=1)
    assert np.all(a >= -1e-9 * max(1.0, float(np.max(np.abs(f)))))
    assert np.all(tangential <= mu * a + 1e-8 * max(1.0, float(np.max(np.abs(f)))))


@st.composite
def grasp(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1-6 contact points 1-5 cm from a random centre of mass, normals roughly inward."""
    n = draw(st.integers(1, 6))
    com = np.array(draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)))
    points, normals = [], []
    for _ in range(n):
        direction = _unit(draw(UNIT))
        radius = draw(st.floats(0.01, 0.05))
        tilt = _unit(draw(UNIT))
        # Inward normal, tilted up to ~45 deg off the radial direction.
        normal = _unit(-direction + draw(st.floats(0.0, 0.7)) * tilt)
        assume(float(normal @ -direction) > 0.2)
        points.append(com + radius * direction)
        normals.append(normal)
    return np.array(points), np.array(normals), com


@PROPERTY
@given(contacts=grasp(), data=st.data(), mu=st.floats(0.1, 2.0))
def test_wrenches_of_forces_inside_the_cones_are_met_at_no_greater_cost(
    contacts: tuple[np.ndarray, np.ndarray, np.ndarray], data: st.DataObject, mu: float
) -> None:
    points, normals, com = contacts
    n = len(points)
    forces = np.zeros((n, 3))
    for i in range(n):
        a = data.draw(st.floats(0.1, 20.0))
        ratio = data.draw(st.floats(0.0, 0.95))
        angle = data.draw(st.floats(0.0, 2 * math.pi))
        t1, t2 = _perpendicular(normals[i])
        radial = math.cos(angle) * t1 + math.sin(angle) * t2
        forces[i] = a * normals[i] + ratio * mu * COS8 * a * radial
    wrench = _wrench(points, forces, com)
    result = solve_contact_forces(points, normals, com, wrench, mu, w1=W1, w2=W2)
    _check_solution(points, normals, com, wrench, mu, result)
    # The constructed forces are feasible, so the optimum costs no more than they do.
    rho = result.force_scale
    assert rho == pytest.approx(
        default_force_scale(wrench, n, float(np.mean(np.linalg.norm(points - com, axis=1))))
    )
    made = _objective(forces, normals, rho)
    best = _objective(np.asarray(result.forces), normals, rho)
    assert best <= made + 1e-6 * max(1.0, abs(made))


@PROPERTY
@given(
    axis=UNIT,
    count=st.integers(1, 6),
    data=st.data(),
    pull=st.floats(0.1, 50.0),
    sideways=st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3),
    torque=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
)
def test_cones_in_one_half_space_cannot_pull_out_of_it(
    axis: list[float],
    count: int,
    data: st.DataObject,
    pull: float,
    sideways: list[float],
    torque: list[float],
) -> None:
    d = _unit(axis)
    # Normals within 30 deg of d and cones narrower than 55 deg: every cone lies in d . f > 0.
    mu = data.draw(st.floats(0.02, math.tan(math.radians(55))))
    points, normals = [], []
    for _ in range(count):
        t1, t2 = _perpendicular(d)
        off = data.draw(st.floats(0.0, math.tan(math.radians(30))))
        angle = data.draw(st.floats(0.0, 2 * math.pi))
        normals.append(_unit(d + off * (math.cos(angle) * t1 + math.sin(angle) * t2)))
        points.append(np.array(data.draw(st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3))))
    side = np.array(sideways) - np.dot(sideways, d) * d
    wrench = np.concatenate([side - pull * d, torque])
    with pytest.raises(ForceDistributionError):
        solve_contact_forces(np.array(points), np.array(normals), np.zeros(3), wrench, mu)


ANY = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, 1e300]),
)


@PROPERTY
@given(
    n=st.integers(0, 5),
    data=st.data(),
    mu=st.one_of(st.floats(0.01, 3.0), ANY),
    degenerate=st.booleans(),
)
def test_any_contact_set_gives_forces_or_a_value_error(
    n: int, data: st.DataObject, mu: float, degenerate: bool
) -> None:
    """Coincident points, equal or opposite normals, huge or tiny wrenches, bad numbers."""
    coordinate = st.one_of(st.floats(-0.05, 0.05), st.just(0.0)) if not degenerate else ANY
    points = np.array(
        data.draw(st.lists(st.tuples(coordinate, coordinate, coordinate), min_size=n, max_size=n))
    ).reshape(-1, 3)
    normals = np.array(
        data.draw(
            st.lists(
                st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), min_size=n
            ).filter(lambda v: len(v) == n)
        )
    ).reshape(-1, 3)
    wrench = np.array(
        data.draw(st.lists(st.one_of(st.floats(-100, 100), ANY), min_size=6, max_size=6))
    )
    try:
        result = solve_contact_forces(points, normals, np.zeros(3), wrench, mu)
    except ValueError as error:  # ForceDistributionError included
        assert str(error)
        return
    assert np.all(np.isfinite(result.forces))
    assert result.residual <= 1e-6


@PROPERTY
@given(contacts=grasp(), shift=st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
def test_moving_the_whole_grasp_does_not_change_the_forces(
    contacts: tuple[np.ndarray, np.ndarray, np.ndarray], shift: list[float]
) -> None:
    points, normals, com = contacts
    wrench = np.array([0.0, 0.0, 4.9, 0.01, -0.02, 0.005])
    try:
        here = solve_contact_forces(points, normals, com, wrench, 1.0)
    except ForceDistributionError:
        with pytest.raises(ForceDistributionError):
            solve_contact_forces(points + shift, normals, com + shift, wrench, 1.0)
        return
    there = solve_contact_forces(points + shift, normals, com + shift, wrench, 1.0)
    scale = max(1.0, float(np.max(np.abs(here.forces))))
    np.testing.assert_allclose(there.forces, here.forces, atol=1e-5 * scale)
