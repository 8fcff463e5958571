"""How wide is the window of first tilts that rolls the cube two faces in cycle mode?

::

    python -m benchmarks.cycle_window --seeds 5 --lo 30 --hi 60 --step 1

Plays PalmRoll-v0 in ``action_mode="cycle"`` (cube, face 0 to face 2 by default) with the
first cycle's tilt fixed at each value of the sweep, and two rules for the later cycles:

- ``rule``: :class:`controllers.cycle_expert.CycleExpert` (the paper's tilt rule) after the
  fixed first tilt;
- ``flat``: a flat palm (0) for every later cycle: the first tilt alone must roll the cube
  over exactly two apexes (the issue's one-tilt probe);
- ``constant``: the same tilt for every cycle.

With ``rule`` an object that did not tip is tipped again by the rule, so the line also gives
the mean number of cycles it took.

Prints one line per first tilt: the successes out of the seeds for each rule, and at the end
the tilts at which every seed succeeded.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.registry import Policy, calibrated_epsilon
from benchmarks.rollout import rollout
from controllers.cycle_expert import CycleExpert

__all__ = ["RULES", "main", "play", "sweep"]

#: The later-cycle rules of the sweep.
RULES: tuple[str, ...] = ("rule", "flat", "constant")


class _FixedTilts:
    """The first cycle at ``first_tilt``, then a flat palm (``constant=False``) or the same
    tilt for every later cycle."""

    def __init__(self, env: gym.Env[Any, Any], first_tilt: float, constant: bool) -> None:
        self._env, self._first_tilt, self._constant = env.unwrapped, first_tilt, constant
        self._cycles = 0

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> tuple[Any, None]:
        tilt = self._first_tilt if (self._constant or self._cycles == 0) else 0.0
        self._cycles += 1
        return self._env.tilt_action(tilt), None  # type: ignore[attr-defined]

    def reset(self) -> None:
        self._cycles = 0


def play(env: gym.Env[Any, Any], first_tilt: float, rule: str, seed: int) -> tuple[bool, int]:
    """One episode from ``reset(seed=seed)`` with the first cycle's tilt ``first_tilt`` (rad)
    and ``rule`` for the later ones; whether it succeeded, and its cycles."""
    if rule not in RULES:
        raise ValueError(f"rule={rule!r} is not allowed; choose one of {list(RULES)}")

    def policy(env: gym.Env[Any, Any]) -> Policy:
        if rule == "rule":
            value = calibrated_epsilon(env.unwrapped.prior.prism)  # type: ignore[attr-defined]
            return CycleExpert(env, epsilon_value=value, first_tilt=first_tilt)
        return _FixedTilts(env, first_tilt, constant=rule == "constant")

    summary = rollout(env, policy, seed)
    return summary.success, summary.steps


def sweep(
    tilts_deg: Sequence[float], seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None = None
) -> dict[str, dict[float, int]]:
    """Successes per rule and first tilt (deg) over ``seeds``."""
    kwargs = {"prism": "cube", "initial_face": 0, "target_face": 2, **(env_kwargs or {})}
    env = gym.make("PalmRoll-v0", action_mode="cycle", **kwargs)
    out: dict[str, dict[float, int]] = {rule: {} for rule in RULES}
    try:
        for tilt in tilts_deg:
            words = []
            for rule in RULES:
                runs = [play(env, math.radians(tilt), rule, s) for s in seeds]
                out[rule][tilt] = sum(ok for ok, _ in runs)
                cycles = float(np.mean([n for _, n in runs]))
                words.append(f"{rule} {out[rule][tilt]}/{len(seeds)} ({cycles:.1f} cycles)")
            print(f"first tilt {tilt:5.1f} deg: " + ", ".join(words), flush=True)
    finally:
        env.close()
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.cycle_window``."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.cycle_window")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--lo", type=float, default=30.0, help="first tilt (deg)")
    parser.add_argument("--hi", type=float, default=60.0)
    parser.add_argument("--step", type=float, default=1.0)
    args = parser.parse_args(argv)
    tilts = [float(t) for t in np.arange(args.lo, args.hi + 1e-9, args.step)]
    seeds = list(range(args.seeds))
    out = sweep(tilts, seeds)
    for rule in RULES:
        full = [t for t in tilts if out[rule][t] == len(seeds)]
        some = [t for t in tilts if out[rule][t] > 0]
        print(
            f"{rule}: every seed succeeds at {full or 'no tilt'}; some seed at {some or 'no tilt'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
