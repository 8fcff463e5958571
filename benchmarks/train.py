"""Train a PPO or SAC baseline (stable-baselines3) on PalmRoll-v0 or GraspRoll-v0.

::

    palm-roll-bench train --algo ppo --steps 500000 --seed 0 --out-dir runs/ppo
    palm-roll-bench train --algo sac --env-id PalmRoll-v0 --steps 60000 --seed 0 \\
        --env-kwargs '{"prism": "cube", "initial_face": 0, "target_face": 2}' \\
        --out-dir runs/sac --tensorboard runs/tb --checkpoint-every 20000

:func:`train` writes, under ``out_dir``, for the run name ``<algo>_<env>`` (``ppo_palmroll``):

- ``<name>.zip``: the SB3 model (``PPO.load`` / ``SAC.load``);
- ``<name>.json``: metadata -- the command that reproduces the run, seed, step budget,
  env id and keywords, the hyperparameters (:mod:`benchmarks.rl_config`), package versions,
  wall time, the success rate of the last episodes;
- ``<name>_curve.csv``: one row per training episode (timesteps at its end, return, length,
  success), from the ``Monitor`` wrapper's episode records;
- ``<name>_curve.png``: the curve (return and a running success rate over timesteps);
- optionally TensorBoard logs (``tensorboard``, needs the ``tensorboard`` package) and
  checkpoints every ``checkpoint_every`` steps (``checkpoints/``).

Each trainer keeps to one core (``torch.set_num_threads(1)``).
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.arguments import count, json_object, non_negative_int
from benchmarks.grid import DEFAULT_ENV_ID
from benchmarks.rl_config import ALGOS, RLConfig, get_config

__all__ = [
    "CURVE_COLUMNS",
    "TrainResult",
    "add_parser",
    "plot_curve",
    "run",
    "run_name",
    "train",
]

#: The columns of the training-curve CSV.
CURVE_COLUMNS: tuple[str, ...] = ("episode", "timesteps", "reward", "length", "success", "wall")
#: Episodes averaged for the success rate reported at the end (and in the plot).
SUCCESS_WINDOW = 50
#: Versions recorded in the metadata.
_PACKAGES = ("palm-roll-env", "stable-baselines3", "torch", "gymnasium", "mujoco", "numpy")


def run_name(algo: str, env_id: str) -> str:
    """``ppo_palmroll`` for (``"ppo"``, ``"PalmRoll-v0"``): the file stem of a run."""
    bare = env_id.split(":", 1)[-1].split("-v", 1)[0]
    return f"{algo.lower()}_{bare.lower()}"


class TrainResult(dict[str, Any]):
    """The metadata of a finished run (also written as ``<name>.json``); paths as strings."""


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        done = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if done.returncode != 0:
        return None
    dirty = subprocess.run(
        ["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True, timeout=5
    )
    return done.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def _command(
    algo: str,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    steps: int,
    seed: int,
    out_dir: Path,
    tensorboard: str | os.PathLike[str] | None,
    checkpoint_every: int | None,
) -> str:
    """The ``palm-roll-bench train`` command line that makes this run."""
    words = ["palm-roll-bench", "train", "--algo", algo, "--env-id", env_id]
    if env_kwargs:
        words += ["--env-kwargs", json.dumps(dict(env_kwargs), sort_keys=True)]
    words += ["--steps", str(steps), "--seed", str(seed), "--out-dir", str(out_dir)]
    if tensorboard is not None:
        words += ["--tensorboard", str(tensorboard)]
    if checkpoint_every is not None:
        words += ["--checkpoint-every", str(checkpoint_every)]
    return shlex.join(words)


def _curve_callback(path: Path) -> Any:
    """An SB3 callback writing one CSV row per finished training episode."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, Any]] = []
            self._handle: IO[str] | None = None
            self._writer: Any = None
            self._start = time.perf_counter()

        def _on_training_start(self) -> None:
            self._handle = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115
            self._writer = csv.DictWriter(self._handle, fieldnames=CURVE_COLUMNS)
            self._writer.writeheader()
            self._start = time.perf_counter()

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                episode = info.get("episode")
                if episode is None:
                    continue
                row = {
                    "episode": len(self.rows) + 1,
                    "timesteps": int(self.num_timesteps),
                    "reward": round(float(episode["r"]), 4),
                    "length": int(episode["l"]),
                    "success": int(bool(info.get("is_success", False))),
                    "wall": round(time.perf_counter() - self._start, 2),
                }
                self.rows.append(row)
                self._writer.writerow(row)
                assert self._handle is not None
                self._handle.flush()
            return True

        def _on_training_end(self) -> None:
            if self._handle is not None:
                self._handle.close()
                self._handle = None

    return CurveCallback()


def _make_vec_env(env_id: str, env_kwargs: Mapping[str, Any], n_envs: int, seed: int) -> Any:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def factory(index: int) -> Any:
        def make() -> gym.Env[Any, Any]:
            env = gym.make(env_id, **env_kwargs)
            env = Monitor(env, info_keywords=("is_success",))
            env.action_space.seed(seed + index)
            return env

        return make

    vec = DummyVecEnv([factory(i) for i in range(n_envs)])
    vec.seed(seed)
    return vec


def plot_curve(
    curve_csv: str | os.PathLike[str],
    png: str | os.PathLike[str],
    title: str = "",
    window: int = SUCCESS_WINDOW,
) -> None:
    """Draw the training curve of ``curve_csv``: episode return and running success rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(curve_csv, encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    steps = np.array([float(r["timesteps"]) for r in rows])
    reward = np.array([float(r["reward"]) for r in rows])
    success = np.array([float(r["success"]) for r in rows])
    fig, (ax_r, ax_s) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    if len(rows):
        k = max(1, min(window, len(rows)))
        kernel = np.ones(k) / k
        smooth_r = np.convolve(reward, kernel, mode="valid")
        smooth_s = np.convolve(success, kernel, mode="valid")
        ax_r.plot(steps, reward, ".", color="0.7", markersize=2, label="episode")
        ax_r.plot(steps[k - 1 :], smooth_r, color="C0", label=f"mean of {k}")
        ax_s.plot(steps[k - 1 :], smooth_s, color="C2")
    ax_r.set_ylabel("episode return")
    ax_r.legend(loc="lower right", fontsize=8)
    ax_s.set_ylabel(f"success rate ({window} ep.)")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_xlabel("timesteps")
    if title:
        ax_r.set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def train(
    algo: str,
    env_id: str = DEFAULT_ENV_ID,
    env_kwargs: Mapping[str, Any] | None = None,
    steps: int = 100_000,
    seed: int = 0,
    out_dir: str | os.PathLike[str] = ".",
    tensorboard: str | os.PathLike[str] | None = None,
    checkpoint_every: int | None = None,
    *,
    config: RLConfig | None = None,
    verbose: int = 0,
    plot: bool = True,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` for ``steps`` env steps; write model, metadata and curve.

    Args:
        algo: ``"ppo"`` or ``"sac"``.
        env_id: Gymnasium id; ``gymnasium.make(env_id, **env_kwargs)``.
        env_kwargs: Env keywords (JSON-ready values).
        steps: Step budget (``total_timesteps``; PPO rounds up to whole rollouts).
        seed: Seed of the model (``seed=``), the envs' resets and action spaces.
        out_dir: Directory of the outputs (made if missing).
        tensorboard: TensorBoard log directory, or None.
        checkpoint_every: Save a checkpoint every this many steps (``out_dir/checkpoints``).
        config: Override of :func:`benchmarks.rl_config.get_config` (tests use small ones).
        verbose: SB3 verbosity.
        plot: Draw ``<name>_curve.png``.

    Returns:
        The metadata (also written to ``<name>.json``), with the paths of the outputs.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    algo = algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"algorithm {algo!r} is unknown; choose from {', '.join(ALGOS)}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps={steps!r} must be an integer >= 1")
    if checkpoint_every is not None and checkpoint_every < 1:
        raise ValueError(f"checkpoint_every={checkpoint_every!r} must be >= 1")
    if tensorboard is not None:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ValueError(
                "--tensorboard needs the tensorboard package (pip install tensorboard)"
            ) from None
    env_kwargs = dict(env_kwargs or {})
    cfg = get_config(algo, env_id) if config is None else config
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = run_name(algo, env_id)
    command = _command(algo, env_id, env_kwargs, steps, seed, out, tensorboard, checkpoint_every)

    torch.set_num_threads(1)
    vec = _make_vec_env(env_id, env_kwargs, cfg.n_envs, seed)
    cls = {"ppo": PPO, "sac": SAC}[algo]
    model = cls(
        cfg.policy,
        vec,
        seed=seed,
        verbose=verbose,
        device="cpu",
        tensorboard_log=None if tensorboard is None else str(tensorboard),
        **cfg.hyperparameters,
    )
    curve_path = out / f"{name}_curve.csv"
    curve = _curve_callback(curve_path)
    callbacks: list[Any] = [curve]
    if checkpoint_every is not None:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, checkpoint_every // cfg.n_envs),
                save_path=str(out / "checkpoints"),
                name_prefix=name,
            )
        )
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=CallbackList(callbacks), tb_log_name=name)
    wall = time.perf_counter() - start
    model_path = out / f"{name}.zip"
    model.save(model_path)
    vec.close()

    rows = curve.rows
    last = rows[-SUCCESS_WINDOW:]
    meta = TrainResult(
        name=name,
        algo=algo,
        env_id=env_id,
        env_kwargs=env_kwargs,
        seed=seed,
        steps=steps,
        timesteps_done=int(model.num_timesteps),
        episodes=len(rows),
        wall_seconds=round(wall, 1),
        steps_per_second=round(model.num_timesteps / wall, 1) if wall > 0 else None,
        final_success_rate=(
            round(sum(r["success"] for r in last) / len(last), 3) if last else None
        ),
        final_mean_reward=(round(float(np.mean([r["reward"] for r in last])), 3) if last else None),
        success_window=SUCCESS_WINDOW,
        command=command,
        argv=shlex.join(sys.argv),
        config=cfg.as_dict(),
        torch_threads=torch.get_num_threads(),
        versions=_versions(),
        git_commit=_git_commit(),
        created=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        model=model_path.name,
        curve_csv=curve_path.name,
        tensorboard=None if tensorboard is None else str(tensorboard),
        checkpoints=None if checkpoint_every is None else str(out / "checkpoints"),
    )
    if plot:
        png = out / f"{name}_curve.png"
        plot_curve(curve_path, png, title=f"{algo.upper()} on {env_id}, seed {seed}")
        meta["curve_png"] = png.name
    with open(out / f"{name}.json", "w", encoding="utf-8") as handle:
        json.dump(meta, handle, indent=2)
        handle.write("\n")
    return meta


# --- command line ---------------------------------------------------------------------------


def add_parser(subparsers: Any) -> None:
    """Add the ``train`` subcommand to an argparse ``subparsers`` object."""
    parser = subparsers.add_parser(
        "train",
        help="train a PPO or SAC baseline (stable-baselines3)",
        description="Train a PPO or SAC baseline; writes <algo>_<env>.zip, .json, _curve.csv/png.",
    )
    parser.add_argument("--algo", choices=ALGOS, required=True, help="the learner")
    parser.add_argument(
        "--env-id", default=DEFAULT_ENV_ID, help=f"environment id (default {DEFAULT_ENV_ID})"
    )
    parser.add_argument(
        "--env-kwargs", type=json_object, default={}, help="gymnasium.make keywords as JSON"
    )
    parser.add_argument("--steps", type=count, default=100_000, help="env step budget")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="training seed (0)")
    parser.add_argument("--out-dir", default="runs", help="output directory (default: runs)")
    parser.add_argument("--tensorboard", default=None, help="TensorBoard log directory")
    parser.add_argument(
        "--checkpoint-every",
        type=count,
        default=None,
        metavar="STEPS",
        help="save a checkpoint every STEPS env steps (default: none)",
    )
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the ``train`` subcommand; exit status."""
    try:
        meta = train(
            args.algo,
            args.env_id,
            args.env_kwargs,
            args.steps,
            args.seed,
            args.out_dir,
            tensorboard=args.tensorboard,
            checkpoint_every=args.checkpoint_every,
            verbose=args.verbose,
        )
    except (ValueError, gym.error.Error) as exc:
        print(f"palm-roll-bench train: {exc}", file=sys.stderr)
        return 2
    print(
        f"{meta['name']}: {meta['timesteps_done']} steps in {meta['wall_seconds']} s "
        f"({meta['steps_per_second']}/s), {meta['episodes']} episodes, final success rate "
        f"{meta['final_success_rate']} -> {Path(args.out_dir) / meta['model']}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.train ...`` (the ``train`` subcommand alone)."""
    parser = argparse.ArgumentParser(prog="palm-roll-bench")
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_parser(subparsers)
    args = parser.parse_args(["train", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
