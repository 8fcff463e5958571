"""Train a baseline on PalmRoll-v0 or GraspRoll-v0: PPO, SAC (stable-baselines3) or BC.

::

    palm-roll-bench train --algo ppo --steps 20000 --seed 0 --out-dir runs/ppo \
        --env-kwargs '{"action_mode": "cycle", "reward_type": "dense"}' --tensorboard runs/tb
    palm-roll-bench train --algo sac --env-id PalmRoll-v0 --steps 60000 --seed 0 \
        --env-kwargs '{"prism": "cube", "initial_face": 0, "target_face": 2}' \
        --out-dir runs/sac --checkpoint-every 20000
    palm-roll-bench record --controller expert-cycle --episodes 200 \
        --env-kwargs '{"action_mode": "cycle"}' --dataset-id palmroll/cube-cycle-expert-v0
    palm-roll-bench train --algo bc --dataset-id palmroll/cube-cycle-expert-v0 --steps 3000 \
        --env-kwargs '{"action_mode": "cycle"}' --out-dir runs/bc

:func:`train` writes, under ``out_dir``, for the run name ``<algo>_<env>`` (``ppo_palmroll``):

- ``<name>.zip``: the SB3 model (``PPO.load`` / ``SAC.load``; a ``bc`` model is a PPO policy);
- ``<name>_best.zip``: the model at its best periodic evaluation (when evaluations ran);
- ``<name>.json``: metadata -- the command that reproduces the run, seed, step budget,
  env id and keywords, the hyperparameters (:mod:`benchmarks.rl_config`), package versions,
  wall time, env steps, the machine's load average, the success rates;
- ``<name>_curve.csv``: one row per training episode (transitions and env steps at its end,
  return, length, success, wall time), from the ``Monitor`` wrapper's episode records;
- ``<name>_eval.csv``: the learning curve -- every ``eval_every`` transitions, the success rate
  of the deterministic policy over ``eval_episodes`` fixed seeds, against transitions, env
  steps (physics steps / ``frame_skip``; in cycle mode many per transition) and wall time;
- ``<name>_curve.png``: both curves against env steps and against wall time;
- optionally TensorBoard logs (``tensorboard``, needs the ``tensorboard`` package) and
  checkpoints every ``checkpoint_every`` steps (``checkpoints/``).

Training steps ``n_envs`` environments (:mod:`benchmarks.rl_config`) in a ``SubprocVecEnv``, one
process each (both cores of a 2-core machine for 2 envs), and prints a progress line every
``progress_every`` seconds. Each process keeps to one torch thread. Domain randomisation is an
env keyword: ``--env-kwargs '{"randomize": {"mass": [0.1, 1.0], ...}}'``
(:class:`palm_roll_env.randomization.Randomization`); :data:`COMPARISON_RANDOMIZATION` spans the
comparison grid's variations.

Runs are reproducible from the seed on the same machine and library versions (model, env
resets and action spaces are seeded; SubprocVecEnv steps the envs in lock step).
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
from benchmarks.arguments import count, json_object, non_negative_int, run_alone
from benchmarks.baselines import SB3Policy
from benchmarks.grid import DEFAULT_ENV_ID
from benchmarks.rl_config import ALGOS, RLConfig, get_config
from benchmarks.rollout import rollout

__all__ = [
    "COMPARISON_RANDOMIZATION",
    "CURVE_COLUMNS",
    "EVAL_COLUMNS",
    "TrainResult",
    "add_parser",
    "plot_curve",
    "run",
    "run_name",
    "train",
]

#: The columns of the training-curve CSV.
CURVE_COLUMNS: tuple[str, ...] = (
    "episode",
    "timesteps",
    "env_steps",
    "reward",
    "length",
    "success",
    "wall",
)
#: The columns of the learning-curve CSV (periodic deterministic evaluations).
EVAL_COLUMNS: tuple[str, ...] = (
    "timesteps",
    "env_steps",
    "wall",
    "success_rate",
    "mean_reward",
    "episodes",
)
#: Reset seeds of the periodic evaluations: EVAL_SEED, EVAL_SEED + 1, ... (apart from training's).
EVAL_SEED = 100_000
#: Domain randomisation over the comparison grid's span (benchmarks.grid.comparison_grid):
#: mass 0.1-1.0 kg, friction 1.0-1.5, vision noise 0-8 mm, and a centre-of-mass offset of up to
#: 2 mm (the grid's COM variations are of that size).
COMPARISON_RANDOMIZATION: dict[str, Any] = {
    "mass": [0.1, 1.0],
    "friction": [1.0, 1.5],
    "vision_noise_std": [0.0, 0.008],
    "com_offset": 0.002,
}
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
    dataset_id: str | None = None,
    her: bool = False,
    max_wall: float | None = None,
) -> str:
    """The ``palm-roll-bench train`` command line that makes this run."""
    words = ["palm-roll-bench", "train", "--algo", algo, "--env-id", env_id]
    if env_kwargs:
        words += ["--env-kwargs", json.dumps(dict(env_kwargs), sort_keys=True)]
    words += ["--steps", str(steps), "--seed", str(seed), "--out-dir", str(out_dir)]
    if dataset_id is not None:
        words += ["--dataset-id", dataset_id]
    if her:
        words += ["--her"]
    if max_wall is not None:
        words += ["--max-wall", f"{max_wall:g}"]
    if tensorboard is not None:
        words += ["--tensorboard", str(tensorboard)]
    if checkpoint_every is not None:
        words += ["--checkpoint-every", str(checkpoint_every)]
    return shlex.join(words)


def _episode_env_steps(info: Mapping[str, Any], length: int) -> int:
    """Env steps of an episode that ended with ``info``: cycle mode counts them itself."""
    return int(info.get("episode_env_steps", length))


def _evaluate(
    model: Any, env: gym.Env[Any, Any], episodes: int, seed: int = EVAL_SEED
) -> tuple[float, float]:
    """Success rate and mean return of ``model``'s deterministic policy from ``episodes``
    resets with seeds ``seed, seed + 1, ...`` (a diverged simulation is no success)."""
    policy = SB3Policy(model, env)
    runs = [rollout(env, policy, seed + i) for i in range(episodes)]
    return (
        sum(run.success for run in runs) / episodes,
        sum(run.total_reward for run in runs) / episodes,
    )


def _curve_callback(
    path: Path,
    *,
    eval_path: Path | None = None,
    eval_env: gym.Env[Any, Any] | None = None,
    eval_every: int = 0,
    eval_episodes: int = 10,
    best_path: Path | None = None,
    progress_every: float = 30.0,
    label: str = "",
    stream: IO[str] | None = None,
    max_wall: float | None = None,
) -> Any:
    """An SB3 callback: one CSV row per finished training episode, periodic deterministic
    evaluations (the learning curve; the best model is saved to ``best_path``), and a progress
    line every ``progress_every`` seconds; it stops the training after ``max_wall`` seconds."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, Any]] = []
            self.evals: list[dict[str, Any]] = []
            self.env_steps = 0
            self.best = -1.0
            self._handles: list[IO[str]] = []
            self._writer: Any = None
            self._eval_writer: Any = None
            self._start = time.perf_counter()
            self._last_print = self._start
            self._next_eval = eval_every

        @property
        def evaluates(self) -> bool:
            """Whether the training is evaluated periodically (an evaluation file is open)."""
            return self._eval_writer is not None

        def _open(self, file: Path, columns: tuple[str, ...]) -> Any:
            handle = open(file, "w", encoding="utf-8", newline="")  # noqa: SIM115
            self._handles.append(handle)
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            return writer

        def _on_training_start(self) -> None:
            self._writer = self._open(path, CURVE_COLUMNS)
            if eval_path is not None and eval_env is not None and eval_every > 0:
                self._eval_writer = self._open(eval_path, EVAL_COLUMNS)
            self._start = self._last_print = time.perf_counter()

        def _flush(self) -> None:
            for handle in self._handles:
                handle.flush()

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                self.env_steps += int(info.get("cycle_env_steps", 1))
                episode = info.get("episode")
                if episode is None:
                    continue
                row = {
                    "episode": len(self.rows) + 1,
                    "timesteps": int(self.num_timesteps),
                    "env_steps": self.env_steps,
                    "reward": round(float(episode["r"]), 4),
                    "length": int(episode["l"]),
                    "success": int(bool(info.get("is_success", False))),
                    "wall": round(time.perf_counter() - self._start, 2),
                }
                self.rows.append(row)
                self._writer.writerow(row)
                self._flush()
            if self._eval_writer is not None and self.num_timesteps >= self._next_eval:
                self._next_eval += eval_every
                self.evaluate()
            now = time.perf_counter()
            if progress_every and now - self._last_print >= progress_every:
                self._last_print = now
                self.progress(now)
            if max_wall is not None and now - self._start >= max_wall:
                self.progress(now)
                return False  # the wall-time budget is spent: SB3 stops learning
            return True

        def evaluate(self) -> None:
            assert eval_env is not None
            rate, reward = _evaluate(self.model, eval_env, eval_episodes)
            row = {
                "timesteps": int(self.num_timesteps),
                "env_steps": self.env_steps,
                "wall": round(time.perf_counter() - self._start, 2),
                "success_rate": round(rate, 3),
                "mean_reward": round(reward, 3),
                "episodes": eval_episodes,
            }
            self.evals.append(row)
            self._eval_writer.writerow(row)
            self._flush()
            if best_path is not None and rate >= self.best:
                self.best = rate
                self.model.save(best_path)

        def progress(self, now: float) -> None:
            last = self.rows[-SUCCESS_WINDOW:]
            rate = sum(r["success"] for r in last) / len(last) if last else 0.0
            evals = f", eval success {self.evals[-1]['success_rate']:.2f}" if self.evals else ""
            wall = now - self._start
            print(
                f"{label}: {self.num_timesteps} transitions, {self.env_steps} env steps, "
                f"{len(self.rows)} episodes, training success {rate:.2f} (last {len(last)})"
                f"{evals}, {wall:.0f} s ({self.env_steps / max(wall, 1e-9):.0f} env steps/s)",
                file=stream or sys.stdout,
                flush=True,
            )

        def _on_training_end(self) -> None:
            if self._eval_writer is not None and (
                not self.evals or self.evals[-1]["timesteps"] != self.num_timesteps
            ):
                self.evaluate()
            for handle in self._handles:
                handle.close()
            self._handles = []

    return CurveCallback()


def _make_vec_env(
    env_id: str, env_kwargs: Mapping[str, Any], n_envs: int, seed: int, subprocess: bool = True
) -> Any:
    """``n_envs`` monitored envs: a SubprocVecEnv (one process each) for more than one."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cycle = env_kwargs.get("action_mode") == "cycle"
    keywords = ("is_success", "episode_env_steps") if cycle else ("is_success",)

    def factory(index: int) -> Any:
        def make() -> gym.Env[Any, Any]:
            import torch

            from palm_roll_env.registration import register_envs

            register_envs()  # a subprocess started afresh (forkserver) has not imported them
            torch.set_num_threads(1)
            env = gym.make(env_id, **env_kwargs)
            env = Monitor(env, info_keywords=keywords)
            env.action_space.seed(seed + index)
            return env

        return make

    factories = [factory(i) for i in range(n_envs)]
    vec = SubprocVecEnv(factories) if subprocess and n_envs > 1 else DummyVecEnv(factories)
    vec.seed(seed)
    return vec


def plot_curve(
    curve_csv: str | os.PathLike[str],
    png: str | os.PathLike[str],
    title: str = "",
    window: int = SUCCESS_WINDOW,
    eval_csv: str | os.PathLike[str] | None = None,
) -> None:
    """Draw the learning curve: the success rate of the periodic evaluations (``eval_csv``)
    and the running success rate of the training episodes, against env steps (left) and wall
    time (right), above the episode return."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(curve_csv, encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    evals: list[dict[str, str]] = []
    if eval_csv is not None and Path(eval_csv).is_file():
        with open(eval_csv, encoding="utf-8") as handle:
            evals = list(csv.DictReader(handle))
    fig, axes = plt.subplots(2, 2, sharey="row", figsize=(10, 6))
    for column, (key, label) in enumerate((("env_steps", "env steps"), ("wall", "wall time (s)"))):
        ax_s, ax_r = axes[0, column], axes[1, column]
        if rows:
            x = np.array([float(r.get(key) or r["timesteps"]) for r in rows])
            reward = np.array([float(r["reward"]) for r in rows])
            success = np.array([float(r["success"]) for r in rows])
            k = max(1, min(window, len(rows)))
            kernel = np.ones(k) / k
            ax_r.plot(x, reward, ".", color="0.7", markersize=2, label="episode")
            ax_r.plot(x[k - 1 :], np.convolve(reward, kernel, mode="valid"), color="C0")
            ax_s.plot(
                x[k - 1 :],
                np.convolve(success, kernel, mode="valid"),
                color="C2",
                label=f"training episodes (mean of {k})",
            )
        if evals:
            ex = [float(e[key]) for e in evals]
            ey = [float(e["success_rate"]) for e in evals]
            ax_s.plot(ex, ey, "o-", color="C3", markersize=3, label="deterministic evaluation")
        ax_s.set_ylim(-0.05, 1.05)
        ax_r.set_xlabel(label)
        ax_s.legend(loc="upper left", fontsize=8)
    axes[0, 0].set_ylabel("success rate")
    axes[1, 0].set_ylabel("episode return")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def _bc_samples(dataset_id: str) -> tuple[dict[str, np.ndarray[Any, Any]], np.ndarray[Any, Any]]:
    """The (observation, action) pairs of Minari dataset ``dataset_id``: each episode's
    observations but its last, stacked per key, and its actions."""
    try:
        import minari
    except ImportError:
        raise ValueError(
            "bc needs minari with a storage backend: pip install 'minari[hdf5]'"
        ) from None
    try:
        dataset = minari.load_dataset(dataset_id)
    except Exception as exc:  # minari raises several kinds for a missing dataset
        raise ValueError(
            f"dataset {dataset_id!r} cannot be loaded ({exc}); record one with "
            "`palm-roll-bench record --dataset-id ...`"
        ) from None
    observations: dict[str, list[Any]] = {}
    actions: list[Any] = []
    for episode in dataset.iterate_episodes():
        for key, value in episode.observations.items():
            observations.setdefault(key, []).append(np.asarray(value)[:-1])
        actions.append(np.asarray(episode.actions))
    if not actions:
        raise ValueError(f"dataset {dataset_id!r} has no episodes")
    return {k: np.concatenate(v) for k, v in observations.items()}, np.concatenate(actions)


def _fit_bc(
    model: Any,
    observations: Mapping[str, np.ndarray[Any, Any]],
    actions: np.ndarray[Any, Any],
    steps: int,
    seed: int,
    batch_size: int,
    learning_rate: float,
    callback: Any,
) -> None:
    """Behaviour cloning: fit the mean action of ``model``'s policy to ``actions`` (mean
    squared error, Adam, ``steps`` batches drawn with ``seed``), evaluating as the callback
    says (its ``evaluate`` every ``steps // 10``)."""
    import torch

    policy = model.policy
    policy.set_training_mode(True)
    optimiser = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    rng = np.random.default_rng(seed)
    n = len(actions)
    target = torch.as_tensor(actions, dtype=torch.float32)
    inputs = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in observations.items()}
    every = max(1, steps // 10)
    callback.init_callback(model)
    callback.on_training_start(locals(), globals())
    for step in range(1, steps + 1):
        index = torch.as_tensor(rng.integers(n, size=min(batch_size, n)))
        batch = {k: v[index] for k, v in inputs.items()}
        mean = policy.get_distribution(batch).distribution.mean
        loss = torch.mean((mean - target[index]) ** 2)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        model.num_timesteps = step
        callback.num_timesteps = step
        if step % every == 0 and callback.evaluates:
            policy.set_training_mode(False)
            callback.evaluate()
            policy.set_training_mode(True)
    policy.set_training_mode(False)
    callback.on_training_end()


def _console_logger(verbose: int) -> Any:
    """An SB3 logger that prints to stdout when ``verbose`` and writes no files."""
    from stable_baselines3.common.logger import HumanOutputFormat, Logger

    return Logger(folder=None, output_formats=[HumanOutputFormat(sys.stdout)] if verbose else [])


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
    dataset_id: str | None = None,
    her: bool = False,
    eval_every: int | None = None,
    eval_episodes: int = 10,
    progress_every: float = 30.0,
    max_wall: float | None = None,
) -> TrainResult:
    """Train ``algo`` on ``env_id`` for ``steps`` steps; write model, metadata and curves.

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"bc"``.
        env_id: Gymnasium id; ``gymnasium.make(env_id, **env_kwargs)``.
        env_kwargs: Env keywords (JSON-ready values); ``action_mode="cycle"`` picks the cycle
            configs of :mod:`benchmarks.rl_config`.
        steps: Step budget: transitions (``total_timesteps``; PPO rounds up to whole rollouts;
            one per contact cycle in cycle mode), or gradient steps for ``bc``.
        seed: Seed of the model (``seed=``), the envs' resets and action spaces.
        out_dir: Directory of the outputs (made if missing).
        tensorboard: TensorBoard log directory, or None.
        checkpoint_every: Save a checkpoint every this many steps (``out_dir/checkpoints``).
        config: Override of :func:`benchmarks.rl_config.get_config` (tests use small ones).
        verbose: SB3 verbosity.
        plot: Draw ``<name>_curve.png``.
        dataset_id: ``bc``: the Minari dataset of demonstrations (``palm-roll-bench record``).
        her: ``sac``: hindsight relabelling (SB3's ``HerReplayBuffer``, future strategy, 4 goals
            per transition); the env's ``compute_reward`` recomputes the rewards.
        eval_every: Evaluate the deterministic policy every this many steps (the learning
            curve); None: a tenth of ``steps``; 0: never.
        eval_episodes: Episodes per evaluation (seeds EVAL_SEED, EVAL_SEED + 1, ...).
        progress_every: Seconds between progress lines (0: none).
        max_wall: Stop learning after this many seconds of wall time (the steps done are in
            the metadata), None: run the whole budget.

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
    if algo == "bc" and dataset_id is None:
        raise ValueError("bc needs --dataset-id: a Minari dataset of expert demonstrations")
    if her and algo != "sac":
        raise ValueError(f"her is for sac, not {algo}")
    if tensorboard is not None:
        try:
            import tensorboard as _tb  # noqa: F401
        except ImportError:
            raise ValueError(
                "--tensorboard needs the tensorboard package (pip install tensorboard)"
            ) from None
    env_kwargs = dict(env_kwargs or {})
    mode = env_kwargs.get("action_mode")
    cfg = get_config(algo, env_id, mode) if config is None else config
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = run_name(algo, env_id)
    command = _command(
        algo,
        env_id,
        env_kwargs,
        steps,
        seed,
        out,
        tensorboard,
        checkpoint_every,
        dataset_id,
        her,
        max_wall,
    )
    every = max(1, steps // 10) if eval_every is None else int(eval_every)
    load_start = os.getloadavg()

    torch.set_num_threads(1)
    n_envs = 1 if algo == "bc" else cfg.n_envs
    vec = _make_vec_env(env_id, env_kwargs, n_envs, seed)
    eval_env = gym.make(env_id, **env_kwargs) if every > 0 else None
    hyper = dict(cfg.hyperparameters)
    bc_batch = int(hyper.pop("batch_size", 64)) if algo == "bc" else 0
    bc_rate = float(hyper.pop("learning_rate", 1e-3)) if algo == "bc" else 0.0
    if her:
        from stable_baselines3 import HerReplayBuffer

        hyper["replay_buffer_class"] = HerReplayBuffer
        # The rewards read the info (at rest, dropped, the previous achieved goal): HER must
        # keep each transition's info to recompute them (copy_info_dict).
        hyper["replay_buffer_kwargs"] = {
            "n_sampled_goal": 4,
            "goal_selection_strategy": "future",
            "copy_info_dict": True,
        }
    cls = {"ppo": PPO, "sac": SAC, "bc": PPO}[algo]
    model = cls(
        cfg.policy,
        vec,
        seed=seed,
        verbose=verbose,
        device="cpu",
        tensorboard_log=None if tensorboard is None else str(tensorboard),
        **hyper,
    )
    if tensorboard is None:
        # SB3's default logger makes an empty tempdir/SB3-<time> folder on every learn().
        model.set_logger(_console_logger(verbose))
    curve_path = out / f"{name}_curve.csv"
    eval_path = out / f"{name}_eval.csv"
    best_path = out / f"{name}_best.zip"
    curve = _curve_callback(
        curve_path,
        eval_path=eval_path,
        eval_env=eval_env,
        eval_every=every,
        eval_episodes=eval_episodes,
        best_path=best_path if algo != "bc" else None,
        progress_every=progress_every,
        label=name,
        max_wall=max_wall,
    )
    callbacks: list[Any] = [curve]
    if checkpoint_every is not None:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, checkpoint_every // n_envs),
                save_path=str(out / "checkpoints"),
                name_prefix=name,
            )
        )
    start = time.perf_counter()
    samples = 0
    if algo == "bc":
        assert dataset_id is not None
        observations, actions = _bc_samples(dataset_id)
        samples = len(actions)
        _fit_bc(model, observations, actions, steps, seed, bc_batch, bc_rate, curve)
    else:
        model.learn(total_timesteps=steps, callback=CallbackList(callbacks), tb_log_name=name)
    wall = time.perf_counter() - start
    model_path = out / f"{name}.zip"
    model.save(model_path)
    vec.close()
    if eval_env is not None:
        eval_env.close()

    rows = curve.rows
    last = rows[-SUCCESS_WINDOW:]
    evals = curve.evals
    meta = TrainResult(
        name=name,
        algo=algo,
        env_id=env_id,
        env_kwargs=env_kwargs,
        seed=seed,
        steps=steps,
        timesteps_done=int(model.num_timesteps),
        env_steps_done=int(curve.env_steps),
        episodes=len(rows),
        wall_seconds=round(wall, 1),
        steps_per_second=round(model.num_timesteps / wall, 1) if wall > 0 else None,
        env_steps_per_second=round(curve.env_steps / wall, 1) if wall > 0 else None,
        final_success_rate=(
            round(sum(r["success"] for r in last) / len(last), 3) if last else None
        ),
        final_mean_reward=(round(float(np.mean([r["reward"] for r in last])), 3) if last else None),
        success_window=SUCCESS_WINDOW,
        final_eval_success_rate=evals[-1]["success_rate"] if evals else None,
        best_eval_success_rate=max(e["success_rate"] for e in evals) if evals else None,
        eval_episodes=eval_episodes if evals else None,
        her=her,
        max_wall=max_wall,
        dataset_id=dataset_id,
        bc_samples=samples if algo == "bc" else None,
        load_average_start=[round(v, 2) for v in load_start],
        load_average_end=[round(v, 2) for v in os.getloadavg()],
        command=command,
        argv=shlex.join(sys.argv),
        config=cfg.as_dict(),
        torch_threads=torch.get_num_threads(),
        versions=_versions(),
        git_commit=_git_commit(),
        created=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        model=model_path.name,
        best_model=best_path.name if best_path.is_file() else None,
        curve_csv=curve_path.name,
        eval_csv=eval_path.name if evals else None,
        tensorboard=None if tensorboard is None else str(tensorboard),
        checkpoints=None if checkpoint_every is None else str(out / "checkpoints"),
    )
    if plot:
        png = out / f"{name}_curve.png"
        plot_curve(
            curve_path,
            png,
            title=f"{algo.upper()} on {env_id} {mode or ''}, seed {seed}",
            eval_csv=eval_path if evals else None,
        )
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
        help="train a PPO, SAC or BC baseline (stable-baselines3)",
        description="Train a PPO, SAC or BC baseline; writes <algo>_<env>.zip, .json, curves.",
    )
    parser.add_argument("--algo", choices=ALGOS, required=True, help="the learner")
    parser.add_argument(
        "--env-id", default=DEFAULT_ENV_ID, help=f"environment id (default {DEFAULT_ENV_ID})"
    )
    parser.add_argument(
        "--env-kwargs", type=json_object, default={}, help="gymnasium.make keywords as JSON"
    )
    parser.add_argument(
        "--steps",
        type=count,
        default=100_000,
        help="step budget: transitions (one per contact cycle in cycle mode); bc: gradient steps",
    )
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
    parser.add_argument(
        "--dataset-id", default=None, help="bc: Minari dataset of demonstrations (record)"
    )
    parser.add_argument("--her", action="store_true", help="sac: hindsight relabelling")
    parser.add_argument(
        "--eval-every",
        type=non_negative_int,
        default=None,
        metavar="STEPS",
        help="evaluate every STEPS (default: a tenth of --steps; 0: never)",
    )
    parser.add_argument(
        "--eval-episodes", type=count, default=10, help="episodes per evaluation (default 10)"
    )
    parser.add_argument(
        "--progress-every",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="seconds between progress lines (default 30; 0: quiet)",
    )
    parser.add_argument(
        "--max-wall",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop learning after this wall time (the budget of a comparison)",
    )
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
            dataset_id=args.dataset_id,
            her=args.her,
            eval_every=args.eval_every,
            eval_episodes=args.eval_episodes,
            progress_every=args.progress_every,
            max_wall=args.max_wall,
        )
    except (ValueError, gym.error.Error) as exc:
        print(f"palm-roll-bench train: {exc}", file=sys.stderr)
        return 2
    print(
        f"{meta['name']}: {meta['timesteps_done']} steps in {meta['wall_seconds']} s "
        f"({meta['steps_per_second']}/s), {meta['env_steps_done']} env steps, "
        f"{meta['episodes']} episodes, final success rate {meta['final_success_rate']}, "
        f"evaluation {meta['final_eval_success_rate']} (best {meta['best_eval_success_rate']}) "
        f"-> {Path(args.out_dir) / meta['model']}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.train ...`` (the ``train`` subcommand alone)."""
    return run_alone("train", add_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
