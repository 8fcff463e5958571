"""The soak benchmark: a long run of one environment, watching its memory.

::

    palm-roll-bench soak --steps 200000 --render-every 100
    python -m benchmarks.tools.soak --steps 200000        (the same, before ``soak`` is wired in)

One ``PalmRoll-v0`` (``render_mode="rgb_array"``) takes ``--steps`` seeded random actions,
resetting whenever an episode ends, rendering every ``--render-every``-th step and solving one
force distribution (:func:`controllers.force_distribution.solve_contact_forces`) every
``--solve-every``-th step; ``--remake-every`` closes and makes the env anew every so many
episodes (0: never). Every observation, reward and numeric info value must stay finite.

Memory is the resident set size (``VmRSS`` of ``/proc/self/status``, Linux). The baseline is
taken after ``--warmup`` steps (the first render sets up the GL context, the first solve
loads the solver, allocator pools fill up); the figure reported is the growth from there to
the end, with the peak and a least-squares slope (MB per 100,000 steps) over the samples.
The run fails (exit status 1) when the growth exceeds ``--limit-mb`` (50) or a value is not
finite.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.arguments import int_at_least, positive
from benchmarks.rollout import RandomActions, Step, rollout
from palm_roll_env.catalogue import prism_names

__all__ = ["SoakResult", "add_parser", "main", "rss_mb", "run", "soak"]

_STATUS = Path("/proc/self/status")


def rss_mb() -> float:
    """The resident set size of this process (MB, from ``VmRSS`` of /proc/self/status)."""
    try:
        text = _STATUS.read_text(encoding="ascii")
    except OSError as exc:
        raise OSError(f"cannot read {_STATUS} (the soak needs Linux's /proc): {exc}") from None
    for line in text.splitlines():
        if line.startswith("VmRSS:"):
            parts = line.split()
            return float(parts[1]) / 1024.0 if parts[2].lower() == "kb" else float(parts[1])
    raise OSError(f"{_STATUS} has no VmRSS line")


@dataclass
class SoakResult:
    """What a soak run measured."""

    steps: int
    episodes: int
    renders: int
    solves: int
    remakes: int
    seconds: float
    baseline_mb: float
    final_mb: float
    peak_mb: float
    #: (step, RSS MB) samples after the warm-up.
    samples: list[tuple[int, float]] = field(default_factory=list)
    non_finite: int = 0
    #: RSS after the env was closed (MB).
    after_close_mb: float = math.nan

    @property
    def growth_mb(self) -> float:
        """RSS at the end minus RSS after the warm-up (MB)."""
        return self.final_mb - self.baseline_mb

    @property
    def slope_mb_per_100k(self) -> float:
        """Least-squares slope of the RSS samples (MB per 100,000 steps); 0 with < 2 samples."""
        if len(self.samples) < 2:
            return 0.0
        x = np.array([s for s, _ in self.samples], dtype=float)
        y = np.array([m for _, m in self.samples], dtype=float)
        if np.ptp(x) == 0:
            return 0.0
        return float(np.polyfit(x, y, 1)[0]) * 1e5

    def summary(self, limit_mb: float) -> str:
        """One line: the figure and the verdict."""
        verdict = "OK" if self.growth_mb <= limit_mb and self.non_finite == 0 else "FAIL"
        return (
            f"soak: {self.steps} steps, {self.episodes} episodes, {self.renders} renders, "
            f"{self.solves} solves, {self.remakes} remakes in {self.seconds:.0f} s; "
            f"RSS {self.baseline_mb:.1f} MB after warm-up -> {self.final_mb:.1f} MB at the end "
            f"(peak {self.peak_mb:.1f} MB, {self.after_close_mb:.1f} MB closed): "
            f"growth {self.growth_mb:+.1f} MB "
            f"(limit {limit_mb:g} MB), slope {self.slope_mb_per_100k:+.2f} MB/100k steps, "
            f"{self.non_finite} non-finite values: {verdict}"
        )


def _finite(obs: dict[str, Any], reward: float, info: dict[str, Any]) -> bool:
    if not math.isfinite(float(reward)):
        return False
    if not all(np.all(np.isfinite(v)) for v in obs.values()):
        return False
    for value in info.values():
        if isinstance(value, (float, np.floating, np.ndarray)) and not np.all(np.isfinite(value)):
            return False
    return True


def _grasp() -> tuple[Any, ...]:
    """A fixed three-finger grasp of the 40 mm cube carrying its weight (for the solver)."""
    h = 0.02
    points = np.array([[0.0, -h, 0.0], [0.005, h, -0.005], [-0.005, h, 0.005]])
    normals = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0]])
    wrench = np.array([0.0, 0.0, 0.5 * 9.81, 0.0, 0.0, 0.0])
    return points, normals, np.zeros(3), wrench, 1.0


def soak(
    steps: int = 200_000,
    *,
    render_every: int = 100,
    solve_every: int = 100,
    remake_every: int = 0,
    warmup: int = 2_000,
    samples: int = 20,
    prism: str = "cube",
    action_mode: str = "full",
    width: int = 640,
    height: int = 480,
    perturbation_force: float | None = None,
    seed: int = 0,
    progress: Any = None,
) -> SoakResult:
    """Run the soak (see the module docstring); what it measured.

    ``perturbation_force`` switches on :class:`palm_roll_env.perturbation.Perturbation`
    pulses of that magnitude (the env's ``perturbation`` keyword).
    """
    for name, value, low in (
        ("steps", steps, 1),
        ("render_every", render_every, 0),
        ("solve_every", solve_every, 0),
        ("remake_every", remake_every, 0),
        ("warmup", warmup, 0),
        ("samples", samples, 1),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name}={value!r} is not allowed; give an integer >= {low}")
    if warmup >= steps:
        raise ValueError(f"warmup={warmup} must be below steps={steps}")
    if prism not in prism_names():
        raise ValueError(f"prism {prism!r} is unknown; choose from {', '.join(prism_names())}")
    kwargs: dict[str, Any] = {
        "prism": prism,
        "action_mode": action_mode,
        "render_mode": "rgb_array" if render_every else None,
        "width": width,
        "height": height,
        # Random actions roll nothing: a default face pair the plan rules out (the
        # trapezoid's wide base) is soaked too.
        "require_reachable": False,
    }
    if perturbation_force is not None:
        from palm_roll_env.perturbation import Perturbation

        kwargs["perturbation"] = Perturbation(force=perturbation_force)
    solve = None
    grasp = _grasp()
    if solve_every:
        from controllers.force_distribution import solve_contact_forces

        solve = solve_contact_forces

    def make() -> gym.Env[Any, Any]:
        return gym.make("PalmRoll-v0", disable_env_checker=True, **kwargs)

    env = make()
    env.action_space.seed(seed)
    episodes = renders = solves = remakes = non_finite = 0
    episodes_since_make = 0
    every = max(1, (steps - warmup) // samples)
    baseline = peak = 0.0
    trace: list[tuple[int, float]] = []
    done = 0  # steps taken
    start = time.perf_counter()

    def watch(now: Step) -> None:
        nonlocal done, non_finite, renders, solves, baseline, peak
        if now.index == 0:
            return  # the reset
        done += 1
        if not _finite(now.observation, now.reward, now.info):
            non_finite += 1
        if render_every and done % render_every == 0:
            frame = env.render()
            renders += 1
            del frame
        if solve is not None and done % solve_every == 0:
            solve(*grasp)
            solves += 1
        if done == warmup:
            baseline = peak = rss_mb()
            trace.append((done, baseline))
        elif done > warmup and (done - warmup) % every == 0:
            rss = rss_mb()
            peak = max(peak, rss)
            trace.append((done, rss))
            if progress is not None:
                print(
                    f"soak: step {done}/{steps}, RSS {rss:.1f} MB "
                    f"({rss - baseline:+.1f} MB), {time.perf_counter() - start:.0f} s",
                    file=progress,
                    flush=True,
                )

    try:
        while done < steps:
            episode = rollout(
                env,
                lambda env: RandomActions(env.action_space),
                seed + episodes,
                on_step=watch,
                max_steps=steps - done,
            )
            if not (episode.terminated or episode.truncated):
                break  # the step budget ended the run mid-episode
            episodes += 1
            episodes_since_make += 1
            if remake_every and episodes_since_make >= remake_every:
                env.close()
                env = make()
                env.action_space.seed(seed + episodes)
                remakes += 1
                episodes_since_make = 0
        final = rss_mb()  # with the env still open: the figure compares like with like
    finally:
        env.close()
    closed = rss_mb()
    return SoakResult(
        steps=steps,
        episodes=episodes,
        renders=renders,
        solves=solves,
        remakes=remakes,
        seconds=time.perf_counter() - start,
        baseline_mb=baseline,
        final_mb=final,
        peak_mb=max(peak, final),
        samples=trace,
        non_finite=non_finite,
        after_close_mb=closed,
    )


# --- command line ---------------------------------------------------------------------------


def _configure(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument(
        "--steps", type=int_at_least(1), default=200_000, metavar="N", help="env steps (200000)"
    )
    parser.add_argument(
        "--render-every", type=int_at_least(0), default=100, metavar="N", help="0: no rendering"
    )
    parser.add_argument(
        "--solve-every", type=int_at_least(0), default=100, metavar="N", help="0: no solves"
    )
    parser.add_argument(
        "--remake-every", type=int_at_least(0), default=0, metavar="EPISODES", help="0: never"
    )
    parser.add_argument(
        "--warmup",
        type=int_at_least(0),
        default=2_000,
        metavar="N",
        help="steps before the memory baseline (2000)",
    )
    parser.add_argument(
        "--prism", choices=prism_names(), default="cube", help="catalogue prism (cube)"
    )
    parser.add_argument(
        "--action-mode", choices=("full", "tilt"), default="full", help="env action mode (full)"
    )
    parser.add_argument(
        "--perturbation-force", type=positive, metavar="N", help="force pulses of N newtons"
    )
    parser.add_argument("--seed", type=int_at_least(0), default=0, help="first reset seed (0)")
    parser.add_argument(
        "--limit-mb",
        type=positive,
        default=50.0,
        metavar="MB",
        help="memory growth above which the soak fails (50)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``soak`` subcommand to an argparse ``add_subparsers()`` object."""
    parser = subparsers.add_parser(
        "soak", help="long run of one env with resets and rendering; reports memory growth"
    )
    return _configure(parser)


def run(args: argparse.Namespace) -> None:
    """Run the soak of parsed ``args``; print the figure; exit status 1 when it fails."""
    if args.warmup >= args.steps:
        raise ValueError(f"--warmup {args.warmup} must be below --steps {args.steps}")
    result = soak(
        args.steps,
        render_every=args.render_every,
        solve_every=args.solve_every,
        remake_every=args.remake_every,
        warmup=args.warmup,
        prism=args.prism,
        action_mode=args.action_mode,
        perturbation_force=args.perturbation_force,
        seed=args.seed,
        progress=None if args.quiet else sys.stderr,
    )
    print(result.summary(args.limit_mb))
    if result.growth_mb > args.limit_mb or result.non_finite:
        raise SystemExit(1)


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: {message} (see --help)", file=sys.stderr)
        raise SystemExit(2)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.tools.soak``: the soak subcommand on its own."""
    parser = _configure(_OneLineParser(prog="python -m benchmarks.tools.soak"))
    args = parser.parse_args(argv)
    try:
        run(args)
    except ValueError as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
