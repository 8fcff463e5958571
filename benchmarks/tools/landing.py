"""``palm-roll-bench landing``: where the full expert's released object comes to rest on the palm.

::

    palm-roll-bench landing --prisms cube trapezoid star --masses 0.1 1.0 --noise 0 0.005 \\
        --seeds 20

For each GraspRoll-v0 episode of ``expert-grasp`` (face 0 to 2 unless ``--env-kwargs`` says
otherwise) the landing is the object's true centre of mass in the hand frame when the expert
leaves its ``settle`` phase (the object came to rest after the release), or when the episode
ends during it. It is compared with the drop spot the expert aimed at (the env's
``drop_spot``, or the expert's default). The true state is read from the simulator here, in
the benchmark, never in the controller. One line per cell: mean and largest distance in the
palm plane (hand x, z) and along the rolling direction (hand z), how the release was
triggered (reached / time-out), the transport path length and the successes.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.arguments import count, json_object, non_negative_int
from benchmarks.rollout import Step, rollout

__all__ = ["Landing", "add_parser", "landing_of_episode", "run"]

#: Episode step limit of one landing measurement (the registered 2000).
MAX_STEPS = 2000


@dataclass(frozen=True)
class Landing:
    """One episode's landing.

    Attributes:
        com_hand: True hand-frame centre of mass at rest after the release (m), or None when
            the object never came to rest on the hand (lost in the grasp or the turn).
        spot: The drop spot aimed at, hand (x, z) (m).
        released_by: ``"reached"`` or ``"timeout"`` (None: never released).
        path_length: Length (m) of the fingers' transport path.
        success: The episode's verdict.
    """

    com_hand: np.ndarray | None
    spot: tuple[float, float]
    released_by: str | None
    path_length: float
    success: bool

    @property
    def error(self) -> float | None:
        """Distance (m) of the landing from the spot in the palm plane."""
        if self.com_hand is None:
            return None
        return float(np.hypot(self.com_hand[0] - self.spot[0], self.com_hand[2] - self.spot[1]))

    @property
    def error_z(self) -> float | None:
        """Signed landing error (m) along the rolling direction (hand z; + toward fingertips)."""
        return None if self.com_hand is None else float(self.com_hand[2] - self.spot[1])


def _true_com_hand(env: gym.Env[Any, Any]) -> np.ndarray:
    base: Any = env.unwrapped  # the simulator's true state: a benchmark tool's privilege
    sim = base.sim
    palm_pos, palm_rot = sim.palm_pose()
    com = np.asarray(sim.object_com, dtype=float)
    return np.asarray(palm_rot).T @ (com - np.asarray(palm_pos))


class _SettleWatch:
    """Where the object is when the expert leaves its ``settle`` phase (``on_step`` of a rollout).

    The phase seen after a step is the one the expert's predict of that step left; when the
    next step's predict ends ``settle``, the landing is the object as that predict saw it: the
    state after the step before, kept while the expert settles.
    """

    def __init__(self, policy: Any, env: gym.Env[Any, Any]) -> None:
        self.policy, self.env = policy, env
        self.landed: np.ndarray | None = None
        self._settling: np.ndarray | None = None  # the object after the last step, in settle

    def __call__(self, step: Step) -> None:
        if self.landed is not None:
            return
        if self.policy.phase() == "settle":
            self._settling = _true_com_hand(self.env)
        elif self._settling is not None:
            self.landed = self._settling  # the expert judged the object at rest


def landing_of_episode(seed: int, corrections: bool = True, **env_kwargs: Any) -> Landing:
    """Run one GraspRoll-v0 episode of the full expert and measure its landing."""
    from controllers.expert_policy import ExpertPolicy

    env = gym.make("palm_roll_env:GraspRoll-v0", **env_kwargs)
    policy = ExpertPolicy(env, corrections=corrections)
    watch = _SettleWatch(policy, env)
    summary = rollout(env, policy, seed, on_step=watch, max_steps=MAX_STEPS)
    info = summary.final_info
    landed = watch.landed
    ended = summary.terminated or summary.truncated
    if landed is None and ended and policy.phase() == "settle" and not info["dropped"]:
        landed = _true_com_hand(env)  # the episode ended while the object settled
    episode = policy.episode(0)
    path = None if episode is None else episode.transport
    cause = None if episode is None else episode.released_by
    result = Landing(
        com_hand=landed,
        spot=policy.drop_spot if episode is None else episode.drop_spot,
        released_by=None if cause is None else cause.value,
        path_length=0.0 if path is None else path.length,
        success=bool(info["is_success"]),
    )
    env.close()
    return result


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``landing`` subcommand to an argparse ``add_subparsers()`` object."""
    from palm_roll_env.catalogue import prism_names

    parser = subparsers.add_parser(
        "landing", help="where the full expert's released object comes to rest on the palm"
    )
    parser.add_argument(
        "--prisms",
        nargs="+",
        default=["cube", "trapezoid", "star"],
        metavar="NAME",
        help=f"catalogue prisms: {', '.join(prism_names())} (default cube trapezoid star)",
    )
    parser.add_argument(
        "--masses",
        nargs="+",
        type=float,
        default=[0.1, 1.0],
        metavar="KG",
        help="object masses in kg (0.1 1.0)",
    )
    parser.add_argument(
        "--noise", nargs="+", type=float, default=[0.0], metavar="M", help="vision noise std (0)"
    )
    parser.add_argument("--seeds", type=count, default=5, metavar="N", help="seeds per cell (5)")
    parser.add_argument(
        "--first-seed", type=non_negative_int, default=0, metavar="S", help="first seed (0)"
    )
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default=None,
        metavar="JSON",
        help="further GraspRoll-v0 keywords as JSON",
    )
    parser.add_argument(
        "--no-corrections", action="store_true", help="switch the finger corrections off"
    )
    parser.set_defaults(func=run)
    return parser


def _mm(values: Sequence[float]) -> str:
    return f"{1000 * float(np.mean(values)):.1f}/{1000 * float(np.max(values)):.1f}"


def run(args: argparse.Namespace) -> int:
    """Measure the landings of the parsed grid; print one line per cell and the total."""
    if args.seeds < 1:
        raise ValueError(f"--seeds {args.seeds} must be at least 1")
    extra = dict(args.env_kwargs or {})
    print(
        "prism      mass noise  n  landed  err mean/max mm  z mean mm  |z| max mm  "
        "reached  path mm  success"
    )
    every: list[float] = []
    for prism in args.prisms:
        for mass in args.masses:
            for std in args.noise:
                rows = [
                    landing_of_episode(
                        seed,
                        corrections=not args.no_corrections,
                        prism=prism,
                        mass=mass,
                        vision_noise_std=std,
                        **extra,
                    )
                    for seed in range(args.first_seed, args.first_seed + args.seeds)
                ]
                landed = [r for r in rows if r.error is not None]
                errors = [r.error for r in landed if r.error is not None]
                zs = [r.error_z for r in landed if r.error_z is not None]
                every += errors
                reached = sum(r.released_by == "reached" for r in rows)
                path = float(np.mean([r.path_length for r in rows]))
                wins = sum(r.success for r in rows)
                err = _mm(errors) if errors else "-"
                zmean = f"{1000 * float(np.mean(zs)):+.1f}" if zs else "-"
                zmax = f"{1000 * float(np.max(np.abs(zs))):.1f}" if zs else "-"
                print(
                    f"{prism:10s} {mass:4.1f} {std:5.3f} {len(rows):2d} {len(landed):6d}  "
                    f"{err:>15s}  {zmean:>9s}  {zmax:>10s}  {reached:7d}  {1000 * path:7.1f}  "
                    f"{wins}/{len(rows)}"
                )
    if every:
        mean, worst = 1000 * np.mean(every), 1000 * np.max(every)
        print(f"all: landing error mean {mean:.1f} mm, max {worst:.1f} mm")
    return 0
