"""The Quick-start job: drop a cube on the palm-up hand, simulate, report and take a picture.

Run it as ``palm-roll-demo`` (or ``python -m palm_roll_env.demo``). It builds the scene with the
catalogue's cube, holds the hand in its palm-up home pose, releases the cube 5 mm above the
palm's centre, simulates two seconds at 1 kHz and prints where the cube came to rest, how far it
drifted on the palm and how deep it ever sank into the palm. It writes a PNG of the side and
overview cameras.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["DropResult", "main", "simulate_drop"]


@dataclass(frozen=True)
class DropResult:
    """What happened to the object dropped on the palm.

    Attributes:
        seconds: Simulated time (s).
        resting_face: Face the object rests on at the end (rolling order).
        drift: Distance (m) the centre of mass moved along the palm after it first touched,
            measured in the hand frame.
        max_penetration: Deepest penetration (m) of the object into the palm or fingers.
        final_speed: Speed (m/s) of the centre of mass at the end.
        on_palm: Whether the object touches the palm at the end.
        sim_warnings: Count of MuJoCo warnings raised (0 means the simulation stayed healthy).
    """

    seconds: float
    resting_face: int
    drift: float
    max_penetration: float
    final_speed: float
    on_palm: bool
    sim_warnings: int


def simulate_drop(
    prism_name: str = "cube",
    seconds: float = 2.0,
    face: int = 0,
    mass: float | None = None,
    clearance: float = 0.005,
    image: Path | None = None,
) -> DropResult:
    """Drop the catalogue prism ``prism_name`` on the palm-up hand and simulate ``seconds``.

    Args:
        prism_name: A catalogue name (:func:`palm_roll_env.catalogue.prism_names`).
        seconds: Simulated time (s).
        face: The face the object is released onto.
        mass: Overrides the catalogue mass (kg).
        clearance: Height (m) of the release above the palm.
        image: Where to write a PNG of the final state; None writes nothing.
    """
    from palm_roll_env.catalogue import get_prism
    from palm_roll_env.sim import HandSim

    prism = get_prism(prism_name)
    if mass is not None:
        prism = prism.with_changes(mass=mass)
    sim = HandSim(prism)
    sim.reset_palm_up()
    sim.place_on_palm(face, clearance=clearance)
    touched_at: np.ndarray | None = None
    max_penetration = 0.0
    for _ in range(round(seconds / sim.model.opt.timestep)):
        sim.step()
        max_penetration = max(max_penetration, sim.object_penetration())
        if touched_at is None and sim.object_touches_palm():
            touched_at = sim.com_in_hand()
    final = sim.com_in_hand()
    drift = 0.0 if touched_at is None else float(np.linalg.norm((final - touched_at)[[0, 2]]))
    result = DropResult(
        seconds=float(sim.data.time),
        resting_face=sim.resting_face(),
        drift=drift,
        max_penetration=max_penetration,
        final_speed=float(np.linalg.norm(sim.object_velocity()[:3])),
        on_palm=sim.object_touches_palm(),
        sim_warnings=sim.warning_count(),
    )
    if image is not None:
        sim.save_picture(image)
    sim.close()
    return result


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point of ``palm-roll-demo``."""
    parser = argparse.ArgumentParser(prog="palm-roll-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--prism", default="cube", help="catalogue name of the object")
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated time (s)")
    parser.add_argument("--mass", type=float, default=None, help="object mass (kg)")
    parser.add_argument("--out", type=Path, default=Path("palm_roll_demo.png"), help="PNG path")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be positive, got {args.seconds}")
    os.environ.setdefault("MUJOCO_GL", "egl" if not os.environ.get("DISPLAY") else "glfw")
    try:
        result = simulate_drop(args.prism, args.seconds, mass=args.mass, image=args.out)
    except ValueError as error:
        print(f"palm-roll-demo: {error}", file=sys.stderr)
        return 2
    print(
        f"Dropped the {args.prism} 5 mm above the palm and simulated {result.seconds:.2f} s:\n"
        f"  resting on face {result.resting_face}, {'on' if result.on_palm else 'OFF'} the palm\n"
        f"  drift on the palm after landing: {result.drift * 1e3:.3f} mm\n"
        f"  deepest penetration: {result.max_penetration * 1e3:.3f} mm\n"
        f"  final speed: {result.final_speed * 1e3:.3f} mm/s\n"
        f"  simulator warnings: {result.sim_warnings}\n"
        f"Picture written to {args.out}"
    )
    return 0 if result.on_palm and result.sim_warnings == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
