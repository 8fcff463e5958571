"""Property tests of PrismSpec validation: a random polygon is either rejected with ValueError or
builds a scene that simulates 100 physics steps (0.1 s, the prism resting on the palm-up
hand) with finite state.

Nothing else may happen: no other exception type, no NaN, no MuJoCo divergence warning.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from palm_roll_env.prism import PrismSpec
from palm_roll_env.sim import HandSim

PROPERTY = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
DIVERGENCE = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)

#: Sizes (m) of objects that fit a hand: 5 mm to 8 cm across.
SCALE = st.floats(0.005, 0.08)
FINITE = st.floats(-1.0, 1.0)
ANY_FLOAT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.01, 1e-12, float("nan"), float("inf")]),
)


@st.composite
def star_shaped(draw: st.DrawFn) -> list[tuple[float, float]]:
    """A simple CCW polygon: vertices at increasing angles about an inner point, random radii.

    Consecutive angles differ by at least a tenth of their mean gap and by less than pi, so the
    polygon is simple and counter-clockwise (it may be non-convex).
    """
    n = draw(st.integers(3, 9))
    scale = draw(SCALE)
    weights = draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n))
    gaps = [2 * math.pi * w / sum(weights) for w in weights]
    assume(max(gaps) < 0.95 * math.pi)
    start = draw(st.floats(0.0, 2 * math.pi))
    angles = [start + sum(gaps[:k]) for k in range(n)]
    radii = draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n))
    centre = draw(st.tuples(FINITE, FINITE))
    return [
        (scale * (0.2 * centre[0] + r * math.cos(a)), scale * (0.2 * centre[1] + r * math.sin(a)))
        for a, r in zip(angles, radii, strict=True)
    ]


@st.composite
def scattered(draw: st.DrawFn) -> list[tuple[float, float]]:
    """Arbitrary points: often clockwise, self-intersecting, collinear or repeated."""
    n = draw(st.integers(0, 8))
    scale = draw(SCALE)
    grid = st.integers(-4, 4).map(lambda k: k / 4.0)  # coarse: ties and collinear points
    coordinate = st.one_of(FINITE, grid)
    points = draw(st.lists(st.tuples(coordinate, coordinate), min_size=n, max_size=n))
    return [(scale * y, scale * z) for y, z in points]


@st.composite
def malformed(draw: st.DrawFn) -> Any:
    """Vertex data of the wrong shape or with non-finite numbers."""
    return draw(
        st.one_of(
            st.lists(st.tuples(ANY_FLOAT, ANY_FLOAT), min_size=3, max_size=5),
            st.lists(st.tuples(FINITE, FINITE, FINITE), min_size=3, max_size=4),
            st.lists(FINITE, max_size=6),
            st.just([]),
            st.just("square"),
            st.just([(0.0, 0.0), (0.01, "a"), (0.0, 0.01)]),
        )
    )


VERTICES = st.one_of(star_shaped(), star_shaped(), scattered(), malformed())


def simulate(spec: PrismSpec) -> None:
    """Put the prism on the palm-up hand and run 100 physics steps; assert a healthy state."""
    sim = HandSim(spec)
    try:
        sim.reset_palm_up()
        sim.place_on_palm(0, spot=(0.0, -0.02))
        for _ in range(100):
            sim.step(1)
        data = sim.data
        assert np.all(np.isfinite(data.qpos)), "qpos is not finite"
        assert np.all(np.isfinite(data.qvel)), "qvel is not finite"
        diverged = [w.name for w in DIVERGENCE if data.warning[int(w)].number]
        assert not diverged, f"MuJoCo warned {diverged}"
    finally:
        sim.close()


@PROPERTY
@given(
    vertices=VERTICES,
    length=st.one_of(SCALE, ANY_FLOAT),
    mass=st.one_of(st.floats(0.02, 2.0), ANY_FLOAT),
    friction=st.one_of(st.floats(0.3, 2.0), ANY_FLOAT),
    offset=st.one_of(
        st.just((0.0, 0.0, 0.0)),
        st.tuples(*[st.floats(-0.004, 0.004)] * 3),
        st.tuples(ANY_FLOAT, ANY_FLOAT),
    ),
)
def test_a_random_prism_is_rejected_with_value_error_or_simulates_cleanly(
    vertices: Any, length: float, mass: float, friction: float, offset: Any
) -> None:
    try:
        spec = PrismSpec(vertices, length=length, mass=mass, com_offset=offset, friction=friction)
    except ValueError as error:
        assert str(error)  # a message, naming what was wrong
        return
    simulate(spec)


@PROPERTY
@given(vertices=star_shaped(), length=SCALE, mass=st.floats(0.02, 2.0))
def test_every_star_shaped_ccw_polygon_is_accepted_and_simulates(
    vertices: list[tuple[float, float]], length: float, mass: float
) -> None:
    """Sorted angles give a simple CCW polygon; only degenerate ones may be refused."""
    try:
        spec = PrismSpec(vertices, length=length, mass=mass)
    except ValueError as error:
        # Only near-degenerate draws (coincident or collinear vertices) may be refused.
        message = str(error)
        assert any(
            word in message for word in ("coincide", "collinear", "near-zero", "valid polygon")
        ), message
        return
    assert spec.area > 0
    simulate(spec)


@PROPERTY
@given(vertices=star_shaped())
def test_reversing_a_polygon_is_refused_as_clockwise(vertices: list[tuple[float, float]]) -> None:
    try:
        PrismSpec(vertices, length=0.04, mass=0.5)
    except ValueError:
        return
    try:
        PrismSpec(vertices[::-1], length=0.04, mass=0.5)
    except ValueError as error:
        assert "clockwise" in str(error)
    else:  # pragma: no cover - the property fails
        raise AssertionError("a clockwise polygon was accepted")
