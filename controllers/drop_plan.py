"""Where on the palm to drop the object, from the roll that follows (issue 17).

The paper's drop location is "predefined in the coordinate frame of the hand"; here it is
chosen per task. The grasp fixes the face the object lands on (the face on top on the table
faces the palm after the turn), so what is left to choose is the spot along the rolling
direction, hand z. :func:`plan_drop_spot` tries spots in the range the transport and the
release can bring the landing to, plans the palm roll from each as the palm expert will
(:func:`palm_roll_env.roll_plan.roll_plan`, its direction chosen by the plan: forward when
that fits the hand, else backward), and keeps the spot that leaves the most support beyond
the target face in the direction rolled: the room an overshoot has before the object leaves
the hand. A forward roll so starts as near the wrist as the range allows, a backward one as
near the fingertips.

Hand frame (shared/DESIGN.md): x across the palm, z toward the fingertips; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from palm_roll_env.constants import SUPPORT_END, SUPPORT_START
from palm_roll_env.prism import PrismSpec
from palm_roll_env.roll_plan import RollDirection, RollPlan, roll_plan

__all__ = ["DropPlan", "plan_drop_spot", "shortest_roll"]


@dataclass(frozen=True)
class DropPlan:
    """A drop spot chosen from the roll that follows.

    Attributes:
        spot: Hand (x, z) of the point on the palm below the released object's centre of
            mass (m).
        roll: The palm roll planned from there (None when the object lands on the target).
        margin: Support (m) left beyond the target face in the direction rolled (inf: no roll;
            negative or None-plan cases do not occur: an unreachable roll keeps the default).
    """

    spot: tuple[float, float]
    roll: RollPlan | None
    margin: float


def _margin(plan: RollPlan) -> float:
    """Support (m) beyond the target face's footprint in the direction rolled."""
    lo, hi = plan.contact_extent
    if plan.direction is RollDirection.FORWARD:
        return SUPPORT_END - hi
    return lo - SUPPORT_START


def shortest_roll(
    prism: PrismSpec, face: int, target: int, spot: tuple[float, float] | None
) -> RollPlan:
    """The palm roll from ``face`` to ``target`` over the fewest faces that fits the hand.

    Both directions are planned from ``spot`` (hand x, z of the centre of mass; None: the
    plan's default start); of the reachable ones the one with fewer contact cycles, forward
    on a tie. When neither is reachable, :func:`palm_roll_env.roll_plan.roll_plan`'s own
    choice (its message says why). The palm expert's own rule (forward whenever that fits)
    rolls many-faced prisms a long way forward where a few faces back would do, and long
    rolls run off the fingertips (docs/notes/full_expert.md).

    Raises:
        ValueError: ``roll_plan`` refuses the arguments (a face out of range, a bad spot).
    """
    plans = [roll_plan(prism, face, target, spot, direction=d) for d in RollDirection]
    reachable = [p for p in plans if p.reachable]
    if not reachable:
        return roll_plan(prism, face, target, spot)
    return min(reachable, key=lambda p: (p.n_cycles, p.direction is not RollDirection.FORWARD))


def plan_drop_spot(
    prism: PrismSpec,
    landing_face: int,
    target_face: int,
    default: tuple[float, float],
    reach: tuple[float, float],
    step: float = 0.005,
) -> DropPlan:
    """The drop spot for a roll from ``landing_face`` to ``target_face``
    (:func:`shortest_roll` from each spot tried).

    Args:
        prism: The object (the prior's).
        landing_face: The face the object will land on.
        target_face: The face it must come to rest on.
        default: The spot used when no roll follows or no spot in ``reach`` gives a
            reachable roll (hand x, z; m).
        reach: The hand-z interval (m) of spots the transport and the release can bring the
            landing to; the spots tried are spaced ``step`` from its wrist-side end, at the
            default's x.
        step: Spacing (m) of the spots tried, > 0.

    Raises:
        ValueError: ``reach`` is not a (low, high) pair with low <= high, or ``step`` <= 0.
    """
    low, high = (float(v) for v in reach)
    if not low <= high:
        raise ValueError(f"reach={reach!r} is not allowed; give (low, high) with low <= high (m)")
    if not step > 0.0:
        raise ValueError(f"step={step!r} is not allowed; give a spacing > 0 (m)")
    if landing_face == target_face:
        return DropPlan(spot=default, roll=None, margin=float("inf"))
    best: DropPlan | None = None
    for z in np.arange(low, high + 0.5 * step, step):
        spot = (float(default[0]), float(min(z, high)))
        plan = shortest_roll(prism, landing_face, target_face, spot)
        if not plan.reachable:
            continue
        margin = _margin(plan)
        if best is None or margin > best.margin:
            best = DropPlan(spot=spot, roll=plan, margin=margin)
    if best is None:
        return DropPlan(spot=default, roll=None, margin=float("-inf"))
    return best
