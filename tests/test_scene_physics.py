"""The physics of the scene: an object rests on the palm, and does not slip on a tilted palm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from palm_roll_env.catalogue import get_prism
from palm_roll_env.constants import ARM_JOINTS
from palm_roll_env.sim import HandSim

TILT = ARM_JOINTS.index("mount_tilt")


def _drop(mass: float, seconds: float = 2.0) -> tuple[float, float, HandSim]:
    """Release the cube 5 mm above the palm; its drift after landing and deepest penetration."""
    sim = HandSim(get_prism("cube").with_changes(mass=mass))
    sim.reset_palm_up()
    sim.place_on_palm(0, clearance=0.005)
    penetration = 0.0
    for _ in range(200):  # fall, land and settle for 0.2 s
        sim.step()
        penetration = max(penetration, sim.object_penetration())
    start = sim.com_in_hand()
    for _ in range(round(seconds * 1000)):
        sim.step()
        penetration = max(penetration, sim.object_penetration())
    drift = float(np.linalg.norm(sim.com_in_hand() - start))
    return drift, penetration, sim


@pytest.mark.parametrize("mass", [0.1, 1.0])
def test_a_cube_on_the_palm_up_hand_stays_put_for_two_seconds(mass: float) -> None:
    drift, penetration, sim = _drop(mass)
    assert sim.object_touches_palm()
    assert sim.resting_face() == 0
    assert drift < 1e-3, f"drift {drift * 1e3:.3f} mm"
    assert penetration < 1e-3, f"penetration {penetration * 1e3:.3f} mm"
    assert sim.warning_count() == 0


def _creep_on_tilted_palm(friction: float, tilt: float, mass: float = 0.5) -> float:
    """Speed (m/s) at which the cube creeps down a palm held at ``tilt``, after settling."""
    sim = HandSim(get_prism("cube").with_changes(mass=mass, friction=friction))
    sim.reset_palm_up()
    arm = np.zeros(len(ARM_JOINTS))
    arm[TILT] = tilt
    sim.pose_arm(arm)
    sim.place_on_palm(0, clearance=0.0005)
    sim.step(300)
    start = sim.com_in_hand()
    sim.step(1000)
    assert sim.warning_count() == 0
    return float(np.linalg.norm(sim.com_in_hand() - start)) / 1.0


@pytest.mark.parametrize(
    ("friction", "tilt_deg"), [(1.5, 40.0), (1.0, 35.0), (0.5, 20.0), (1.5, 10.0)]
)
def test_a_cube_does_not_slide_on_a_palm_tilted_below_the_friction_angle(
    friction: float, tilt_deg: float
) -> None:
    tilt = math.radians(tilt_deg)
    assert math.tan(tilt) < friction
    creep = _creep_on_tilted_palm(friction, tilt)
    assert creep < 1e-3, f"creep {creep * 1e3:.3f} mm/s"


def test_a_cube_slides_on_a_palm_tilted_beyond_the_friction_angle() -> None:
    # The check above could pass with a palm that never tilted; this one shows it tilts.
    creep = _creep_on_tilted_palm(0.3, math.radians(25.0))
    assert creep > 0.05
