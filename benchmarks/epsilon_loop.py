"""Epsilon of eq. 2 calibrated in the closed loop the palm expert runs.

The apex-drop experiment of :mod:`benchmarks.epsilon_calibration` measures one impact on a palm
held still. In the expert's own loop the palm is still moving toward the cycle's tilt while the
object drops (the tilt is rate-limited), and that motion, the soft contacts and the fingers'
give change how much energy survives a landing. This calibration measures the epsilon that
makes eqs. 1-3 predict the expert's next apex:

1. Start from the apex-drop values of :func:`~benchmarks.epsilon_calibration.calibrate_epsilon`.
   Run :class:`~controllers.palm_policies.PalmExpert` on PalmRoll-v0 (no vision noise) from
   every face of the prism, rolling as far as the palm allows (n - 1 faces), with the current
   per-face epsilons.
2. For every intermediate cycle landing on face f with tilt theta, whose successor started too
   (the object passed the next apex), solve eqs. 1-3 for epsilon with the estimated energies at
   the two apexes: ``eps = (E1 + m g d1 (1 - sin(phi1 + theta))) / (E0 + m g d0 (1 - sin(phi0 -
   theta)))``. A cycle after which the object stopped short on f (the expert tipped it again
   from there) did not reach the next apex: E1 < 0, so its epsilon lies below the value with
   E1 = 0, and that bound is its sample. Leaving such cycles out keeps only the landings that
   happened to keep the most energy: for the 0.1 kg cube (samples from 0.1 to 0.7) the median
   of the passed cycles alone planned intermediate tilts that stopped short on every face.
3. Take the median per face of the samples of all rounds so far, pooled over the faces with
   the same cycle geometry (:func:`alike_faces`; faces without a sample keep their value), and
   repeat. Each episode of the calibration has its own seed (round and starting face), so
   that a symmetric prism's starting faces are not one episode repeated.

It uses only what the expert sees (observations and the prior): no simulator state. The
result is cached per object and setting.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import astuple, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.rollout import rollout
from controllers.epsilon import EpsilonCache, epsilon_cache_key
from controllers.palm_tilt import drop_energy_gain, lift_energy_cost
from palm_roll_env.constants import GRAVITY
from palm_roll_env.prism import PrismSpec

__all__ = [
    "LOOP_CALIBRATION_VERSION",
    "LoopCalibration",
    "alike_faces",
    "calibrate_epsilon_in_loop",
    "default_cache",
]

#: Changes whenever the procedure changes, so that stale cache entries are not used.
LOOP_CALIBRATION_VERSION = "closed-loop/13"
#: Cycle geometries equal to this many decimals (m, rad) count as the same landing.
GEOMETRY_DECIMALS = 9


@dataclass(frozen=True)
class LoopCalibration:
    """Result of :func:`calibrate_epsilon_in_loop`.

    Attributes:
        per_face: Epsilon of each landing face (rolling order).
        samples: Per face, the epsilon samples of all rounds.
        from_cache: Whether the values were read from the cache.
    """

    per_face: tuple[float, ...]
    samples: tuple[tuple[float, ...], ...]
    from_cache: bool


def default_cache() -> EpsilonCache:
    """The cache file ``$PALM_ROLL_CACHE/epsilon.json`` (default ``~/.cache/palm-roll-env``)."""
    root = Path(os.environ.get("PALM_ROLL_CACHE", Path.home() / ".cache" / "palm-roll-env"))
    return EpsilonCache(root / "epsilon.json")


def _key(prism: PrismSpec, env_kwargs: dict[str, Any], iterations: int) -> str:
    fields = {
        "vertices": [list(v) for v in prism.vertices],
        "length": prism.length,
        "mass": prism.mass,
        "com_offset": list(prism.com_offset),
        "friction": prism.friction,
        "env": {k: env_kwargs[k] for k in sorted(env_kwargs)},
        "iterations": iterations,
        "version": LOOP_CALIBRATION_VERSION,
    }
    return epsilon_cache_key(fields)


def _samples_from_log(prism: PrismSpec, log: list[Any]) -> list[tuple[int, float]]:
    """(face, epsilon) of every intermediate cycle: passed (its successor started at the next
    apex) or stopped short (the successor is a restart from the same face; E1 = 0 bound)."""
    out = []
    for (energy0, event, theta), (energy1, successor, _) in itertools.pairwise(log):
        del energy0, energy1
        if event.first or event.backward or successor.backward:
            continue  # eqs. 1-3 of a forward cycle that landed
        face = event.landing_face
        if successor.first:
            if successor.landing_face != face:
                continue
            carried = 0.0  # stopped short of the next apex: E1 < 0
        elif successor.landing_face == (face + 1) % prism.n_faces:
            carried = max(successor.energy, 0.0)
        else:
            continue
        g = prism.cycle_geometry(face)
        gain = drop_energy_gain(g.d0, g.phi0, theta, prism.mass, GRAVITY)
        cost = lift_energy_cost(g.d1, g.phi1, theta, prism.mass, GRAVITY)
        denominator = max(event.energy, 0.0) + gain
        if denominator > 0:
            out.append((face, (carried + cost) / denominator))
    return out


def alike_faces(prism: PrismSpec) -> list[list[int]]:
    """For each landing face, the faces with the same cycle geometry (itself included).

    Their landings are the same impact (eq. 2's epsilon depends only on the landing edge, the
    centre of mass and the inertia), so they pool their samples: the four faces of a cube
    share one epsilon instead of four medians of a few samples each.
    """
    shapes = [
        tuple(round(v, GEOMETRY_DECIMALS) for v in astuple(prism.cycle_geometry(f)))
        for f in range(prism.n_faces)
    ]
    return [[j for j, other in enumerate(shapes) if other == shape] for shape in shapes]


def calibrate_epsilon_in_loop(
    prism: PrismSpec,
    *,
    iterations: int = 3,
    seeds: int = 1,
    cache: EpsilonCache | None = None,
    **env_kwargs: Any,
) -> LoopCalibration:
    """Per-face epsilon that makes eqs. 1-3 predict the palm expert's apexes; see the module.

    Args:
        prism: The object (mass and friction included) the expert will roll.
        iterations: Rounds of run-and-refit.
        seeds: Episodes per starting face and round.
        cache: Where results are kept; None uses :func:`default_cache`.
        env_kwargs: Further PalmRoll-v0 arguments of the setting (e.g. ``max_tilt_rate``).

    Raises:
        ValueError: ``iterations`` or ``seeds`` below 1.
    """
    from controllers.palm_policies import PalmExpert

    if iterations < 1 or seeds < 1:
        raise ValueError(f"iterations={iterations!r} and seeds={seeds!r} must both be >= 1")
    cache = cache or default_cache()
    key = _key(prism, env_kwargs, iterations)
    face_keys = [f"{key}/face{i}" for i in range(prism.n_faces)]
    cached = [cache.get(k) for k in face_keys]
    if all(v is not None for v in cached):
        return LoopCalibration(tuple(float(v) for v in cached if v is not None), (), True)
    from benchmarks.epsilon_calibration import calibrate_epsilon

    epsilons = np.array(calibrate_epsilon(prism, cache=cache).per_face, dtype=float)
    n = prism.n_faces
    samples: list[list[float]] = [[] for _ in range(n)]
    alike = alike_faces(prism)
    for round_ in range(iterations):
        for start in range(n):
            env = gym.make(
                "PalmRoll-v0",
                prism=prism,
                initial_face=start,
                target_face=(start + n - 1) % n,
                # Every face forward, also past a tip-over the roll plan rules out (the
                # episodes are samples of the cycles, not rolls that must succeed).
                roll_direction="forward",
                require_reachable=False,
                **env_kwargs,
            )
            policy = PalmExpert(env, epsilon=[float(v) for v in epsilons])
            for k in range(seeds):
                rollout(env, policy, (round_ * n + start) * seeds + k)
                for face, value in _samples_from_log(prism, policy.episode_log()):
                    samples[face].append(value)
            env.close()
        for face in range(n):
            pooled = [v for other in alike[face] for v in samples[other]]
            if pooled:
                epsilons[face] = float(np.clip(np.median(pooled), 0.0, 1.0))
    for key, value in zip(face_keys, epsilons, strict=True):
        cache.put(key, float(value))
    return LoopCalibration(
        tuple(float(v) for v in epsilons), tuple(tuple(s) for s in samples), False
    )
