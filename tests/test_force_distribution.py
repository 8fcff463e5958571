"""Eqs. 9-11: desired wrench and the contact-force distribution (controllers.force_distribution)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers.force_distribution import (
    ContactForces,
    ForceDistributionError,
    desired_force,
    desired_torque,
    desired_wrench,
    solve_contact_forces,
)

HALF = 0.02  # half edge of the 40 mm cube, m
MASS = 0.5  # kg
G = 9.81
COM = np.zeros(3)
MU = 1.0
TOL = 1e-6


# --------------------------------------------------------------------------------------------
# helpers (independent of the module under test)
# --------------------------------------------------------------------------------------------


def face_contact(axis: int, sign: float, s: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    """A point on the cube face ``x[axis] = sign * HALF`` and the inward normal there."""
    others = [k for k in range(3) if k != axis]
    p = np.zeros(3)
    p[axis] = sign * HALF
    p[others[0]] = s * HALF
    p[others[1]] = t * HALF
    n = np.zeros(3)
    n[axis] = -sign
    return p, n


def total_wrench(points: np.ndarray, forces: np.ndarray, com: np.ndarray) -> np.ndarray:
    return np.concatenate([forces.sum(axis=0), np.cross(points - com, forces).sum(axis=0)])


def assert_wrench_met(points: np.ndarray, result: ContactForces, wrench: np.ndarray) -> None:
    """Force and torque each within 1e-6 of the request, relative to the wrench's size
    (torques measured in newtons through the lever ``HALF``)."""
    got = total_wrench(points, np.asarray(result.forces), COM)
    scale = np.linalg.norm(np.concatenate([wrench[:3], wrench[3:] / HALF]))
    assert np.linalg.norm(got[:3] - wrench[:3]) <= TOL * scale
    assert np.linalg.norm(got[3:] - wrench[3:]) <= TOL * scale * HALF
    assert result.residual <= TOL


def assert_in_friction_cones(result: ContactForces, normals: np.ndarray, mu: float) -> None:
    f = np.asarray(result.forces)
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    a = np.einsum("ij,ij->i", f, n)
    tangential = np.linalg.norm(f - a[:, None] * n, axis=1)
    np.testing.assert_allclose(result.normal_parts, a, atol=1e-12)
    assert np.all(a >= -1e-12)
    assert np.all(tangential <= mu * a + 1e-9)


def gravity_wrench(torque: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0, 0.0, MASS * G], torque])


def random_grasp(rng: np.random.Generator, n_contacts: int) -> tuple[np.ndarray, np.ndarray]:
    """Thumb on -y, middle and ring on +y, further contacts on random faces (the paper's grasp)."""
    contacts = [
        face_contact(1, -1.0, *rng.uniform(-0.5, 0.5, 2)),
        face_contact(1, +1.0, *rng.uniform(-0.8, -0.2, 1), *rng.uniform(-0.5, 0.5, 1)),
        face_contact(1, +1.0, *rng.uniform(0.2, 0.8, 1), *rng.uniform(-0.5, 0.5, 1)),
    ]
    for _ in range(n_contacts - 3):
        axis = int(rng.integers(0, 3))
        sign = float(rng.choice([-1.0, 1.0]))
        contacts.append(face_contact(axis, sign, *rng.uniform(-0.8, 0.8, 2)))
    points = np.array([c[0] for c in contacts])
    normals = np.array([c[1] for c in contacts])
    return points, normals


# --------------------------------------------------------------------------------------------
# eqs. 9 and 10
# --------------------------------------------------------------------------------------------


def test_eq9_force_is_the_gain_times_the_position_error() -> None:
    np.testing.assert_allclose(desired_force([0.1, 0.0, 0.2], [0.2, 0.3, 0.2], 5.0), [0.5, 1.5, 0])


def test_eq10_torque_for_perpendicular_directions_is_ko_half_pi_about_their_normal() -> None:
    np.testing.assert_allclose(desired_torque([1, 0, 0], [0, 1, 0], 2.0), [0, 0, math.pi])


def test_eq10_normalises_the_directions_and_uses_their_angle() -> None:
    # v = x, v_bar = (x + y) (not unit): alpha = pi/4, v x v_bar (unit) = sin(pi/4) z.
    tau = desired_torque([3.0, 0, 0], [1.0, 1.0, 0], 4.0)
    np.testing.assert_allclose(tau, [0, 0, 4.0 * (math.pi / 4) * math.sin(math.pi / 4)])


def test_eq10_torque_vanishes_for_parallel_directions() -> None:
    np.testing.assert_allclose(desired_torque([0, 0, 2], [0, 0, 5], 3.0), np.zeros(3))


def test_eq10_antiparallel_directions_give_ko_pi_about_an_axis_perpendicular_to_v() -> None:
    v = np.array([0.3, -0.4, 0.5])
    tau = desired_torque(v, -2.0 * v, 1.5)
    assert np.linalg.norm(tau) == pytest.approx(1.5 * math.pi)
    assert abs(np.dot(tau, v)) < 1e-12
    np.testing.assert_array_equal(tau, desired_torque(v, -v, 1.5))  # deterministic


def test_eq10_near_antiparallel_torque_follows_the_formula() -> None:
    eps = 1e-3
    v_bar = np.array([-math.cos(eps), math.sin(eps), 0.0])
    tau = desired_torque([1, 0, 0], v_bar, 1.0)
    np.testing.assert_allclose(tau, [0, 0, (math.pi - eps) * math.sin(eps)], rtol=1e-12)


def test_desired_wrench_returns_eq9_and_eq10_together() -> None:
    force, torque = desired_wrench([0, 0, 0], [0, 0, 0.1], [1, 0, 0], [0, 0, 1], 10.0, 0.5)
    np.testing.assert_allclose(force, [0, 0, 1.0])
    np.testing.assert_allclose(torque, [0, -0.5 * math.pi / 2, 0])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"u": [0, 0], "u_desired": [0, 0, 0], "kp": 1.0}, "u"),
        ({"u": [0, 0, 0], "u_desired": [0, np.nan, 0], "kp": 1.0}, "u_desired"),
        ({"u": [0, 0, 0], "u_desired": [0, 0, 0], "kp": -1.0}, "kp"),
    ],
)
def test_eq9_rejects_bad_arguments_by_name(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        desired_force(**kwargs)


def test_eq10_rejects_a_zero_direction_by_name() -> None:
    with pytest.raises(ValueError, match="v_desired"):
        desired_torque([1, 0, 0], [0, 0, 0], 1.0)


# --------------------------------------------------------------------------------------------
# eq. 11: feasible grasps
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_forces_carry_half_a_kilo_and_a_small_torque_on_random_cube_grasps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    points, normals = random_grasp(rng, n_contacts=3 + seed % 3)
    wrench = gravity_wrench(rng.uniform(-0.01, 0.01, 3))
    result = solve_contact_forces(points, normals, COM, wrench, MU)
    assert result.solver_status in ("Solved", "AlmostSolved")
    assert_wrench_met(points, result, wrench)
    assert_in_friction_cones(result, normals, MU)


def test_wrench_may_be_given_as_a_force_torque_pair() -> None:
    points, normals = random_grasp(np.random.default_rng(7), 4)
    wrench = gravity_wrench(np.array([0.002, -0.001, 0.0]))
    split = solve_contact_forces(points, normals, COM, (wrench[:3], wrench[3:]), MU)
    flat = solve_contact_forces(points, normals, COM, wrench, MU)
    np.testing.assert_allclose(split.forces, flat.forces, atol=1e-9)


def test_a_symmetric_pinch_shares_the_weight_and_squeezes_along_the_normals() -> None:
    p0, n0 = face_contact(1, -1.0, 0.0, 0.0)
    p1, n1 = face_contact(1, +1.0, 0.0, 0.0)
    points, normals = np.array([p0, p1]), np.array([n0, n1])
    result = solve_contact_forces(points, normals, COM, gravity_wrench(np.zeros(3)), 1.5)
    f = np.asarray(result.forces)
    np.testing.assert_allclose(f[:, 2], [MASS * G / 2] * 2, rtol=1e-7)
    assert result.normal_parts[0] == pytest.approx(result.normal_parts[1], rel=1e-7)
    assert result.normal_parts[0] > 0.5  # a real squeeze, not only the friction-cone minimum


def test_the_alignment_weight_increases_the_squeeze_towards_the_normals() -> None:
    points, normals = random_grasp(np.random.default_rng(3), 4)
    wrench = gravity_wrench(np.zeros(3))
    aligned = solve_contact_forces(points, normals, COM, wrench, MU, w1=50.0)
    plain = solve_contact_forces(points, normals, COM, wrench, MU, w1=0.0)

    def mean_angle(res: ContactForces) -> float:
        f = np.asarray(res.forces)
        return float(np.mean(np.arccos(res.normal_parts / np.linalg.norm(f, axis=1))))

    assert mean_angle(aligned) < mean_angle(plain)
    assert np.sum(aligned.normal_parts) > np.sum(plain.normal_parts)


def test_normals_are_normalised_before_use() -> None:
    points, normals = random_grasp(np.random.default_rng(11), 4)
    wrench = gravity_wrench(np.array([0.0, 0.003, 0.0]))
    unit = solve_contact_forces(points, normals, COM, wrench, MU)
    scaled = solve_contact_forces(points, 3.0 * normals, COM, wrench, MU)
    np.testing.assert_allclose(unit.forces, scaled.forces, atol=1e-8)


def test_a_zero_wrench_needs_no_force() -> None:
    points, normals = random_grasp(np.random.default_rng(0), 3)
    result = solve_contact_forces(points, normals, COM, np.zeros(6), MU)
    np.testing.assert_array_equal(result.forces, np.zeros((3, 3)))
    assert result.solver_status == "zero_wrench"


def test_result_arrays_are_read_only() -> None:
    points, normals = random_grasp(np.random.default_rng(0), 3)
    result = solve_contact_forces(points, normals, COM, gravity_wrench(np.zeros(3)), MU)
    with pytest.raises(ValueError):
        result.forces[0, 0] = 1.0


# --------------------------------------------------------------------------------------------
# eq. 11: infeasible problems are reported
# --------------------------------------------------------------------------------------------


def test_contacts_on_one_face_cannot_pull_the_object_and_say_so() -> None:
    contacts = [face_contact(2, +1.0, s, t) for s, t in [(-0.5, -0.5), (0.5, -0.5), (0.0, 0.6)]]
    points = np.array([c[0] for c in contacts])
    normals = np.array([c[1] for c in contacts])  # all -z: they can only push down
    with pytest.raises(ForceDistributionError, match="infeasible"):
        solve_contact_forces(points, normals, COM, gravity_wrench(np.zeros(3)), MU)


def test_tiny_friction_cannot_carry_a_tangential_load() -> None:
    points, normals = random_grasp(np.random.default_rng(1), 3)  # all normals along +-y
    with pytest.raises(ForceDistributionError, match="infeasible"):
        solve_contact_forces(points, normals, COM, gravity_wrench(np.zeros(3)), 1e-3)


def test_force_distribution_error_is_a_value_error() -> None:
    assert issubclass(ForceDistributionError, ValueError)


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"points": np.zeros((3, 2))}, "points"),
        ({"normals": np.zeros((2, 3)) + 1.0}, "normals"),
        ({"normals": np.zeros((3, 3))}, "normals"),
        ({"com": [0.0, 0.0]}, "com"),
        ({"wrench": np.zeros(5)}, "wrench"),
        ({"wrench": [np.inf, 0, 0, 0, 0, 0]}, "wrench"),
        ({"mu": 0.0}, "mu"),
        ({"mu": float("nan")}, "mu"),
        ({"mu": 1e-300}, "mu"),  # its 1/mu forces overflowed (found by Hypothesis)
        ({"points": np.full((3, 3), np.nan)}, "points"),
    ],
)
def test_malformed_inputs_are_rejected_naming_the_argument(change: dict, name: str) -> None:
    points, normals = random_grasp(np.random.default_rng(0), 3)
    args: dict[str, Any] = {
        "points": points,
        "normals": normals,
        "com": COM,
        "wrench": gravity_wrench(np.zeros(3)),
        "mu": MU,
    }
    args.update(change)
    with pytest.raises(ValueError, match=name) as info:
        solve_contact_forces(**args)
    assert not isinstance(info.value, ForceDistributionError)


# --------------------------------------------------------------------------------------------
# eq. 11: properties
# --------------------------------------------------------------------------------------------

FACES = st.tuples(st.integers(0, 2), st.sampled_from([-1.0, 1.0]))
ON_FACE = st.floats(-0.95, 0.95)
CONTACT = st.tuples(FACES, ON_FACE, ON_FACE)
PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def build(contacts: list) -> tuple[np.ndarray, np.ndarray]:
    pairs = [face_contact(axis, sign, s, t) for (axis, sign), s, t in contacts]
    return np.array([p for p, _ in pairs]), np.array([n for _, n in pairs])


@PROPERTY
@given(
    contacts=st.lists(CONTACT, min_size=1, max_size=6),
    data=st.data(),
    mu=st.floats(0.2, 2.0),
)
def test_wrenches_made_of_friction_cone_forces_are_reproduced(
    contacts: list, data: st.DataObject, mu: float
) -> None:
    points, normals = build(contacts)
    n = len(contacts)
    # Forces strictly inside the solver's 8-facet pyramid (its inscribed circle has radius
    # mu cos(pi/8) a): a_i in [0.1, 10] N, |t_i| <= 0.95 mu cos(pi/8) a_i.
    a = np.array(data.draw(st.lists(st.floats(0.1, 10.0), min_size=n, max_size=n)))
    ratio = np.array(data.draw(st.lists(st.floats(0.0, 0.95), min_size=n, max_size=n)))
    angle = np.array(data.draw(st.lists(st.floats(0.0, 2 * math.pi), min_size=n, max_size=n)))
    forces = np.zeros((n, 3))
    for i in range(n):
        tangent = np.linalg.svd(normals[i][None, :])[2][1:]  # two unit vectors orthogonal to n
        radial = math.cos(angle[i]) * tangent[0] + math.sin(angle[i]) * tangent[1]
        forces[i] = a[i] * normals[i] + ratio[i] * mu * math.cos(math.pi / 8) * a[i] * radial
    wrench = total_wrench(points, forces, COM)
    result = solve_contact_forces(points, normals, COM, wrench, mu)
    assert_wrench_met(points, result, wrench)
    assert_in_friction_cones(result, normals, mu)


@PROPERTY
@given(
    face=FACES,
    spots=st.lists(st.tuples(ON_FACE, ON_FACE), min_size=1, max_size=5),
    pull=st.floats(0.1, 20.0),
    other=st.lists(st.floats(-10.0, 10.0), min_size=5, max_size=5),
    mu=st.floats(0.05, 2.0),
)
def test_contacts_on_one_face_asked_to_pull_always_raise(
    face: tuple[int, float], spots: list, pull: float, other: list, mu: float
) -> None:
    points, normals = build([(face, s, t) for s, t in spots])
    wrench = np.array([other[0], other[1], other[2], other[3] * 0.01, other[4] * 0.01, 0.0])
    wrench[:3] -= np.dot(wrench[:3], normals[0]) * normals[0]
    wrench[:3] -= pull * normals[0]  # every contact pushes along normals[0]; this pulls
    with pytest.raises(ForceDistributionError):
        solve_contact_forces(points, normals, COM, wrench, mu)


@PROPERTY
@given(
    contacts=st.lists(CONTACT, min_size=1, max_size=6),
    wrench=st.lists(st.floats(-10.0, 10.0), min_size=6, max_size=6),
    mu=st.floats(0.05, 2.0),
)
def test_any_grasp_either_meets_the_wrench_or_raises_force_distribution_error(
    contacts: list, wrench: list, mu: float
) -> None:
    points, normals = build(contacts)
    w = np.array(wrench) * np.array([1, 1, 1, 0.02, 0.02, 0.02])
    try:
        result = solve_contact_forces(points, normals, COM, w, mu)
    except ForceDistributionError:
        return
    assert_wrench_met(points, result, w)
    assert_in_friction_cones(result, normals, mu)
