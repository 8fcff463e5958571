"""Speed of the environments against the physics underneath them, measured side by side.

``palm-roll-bench perf`` measures, in one run, on the same compiled model and the same machine:

* **raw physics**: ``mujoco.mj_step(model, data, nstep=frame_skip)`` replaying the very
  trajectory the environment runs (its controls, written before every call), the ceiling,
  on the environment's own ``MjData`` (two ``MjData`` of one model step at rates a few per
  cent apart, wherever their buffers land);
* **the environment**: ``env.unwrapped.step`` and the ``gymnasium.make`` env (its default
  wrappers) on the same actions from the same seeded resets, in physics steps per second
  (env steps x ``frame_skip``), and their ratio to the raw rate; the real-time factor
  (simulated seconds per wall second, one core);
* **vector envs**: ``SyncVectorEnv`` and ``AsyncVectorEnv`` of 1 and 2 environments on seeded
  random actions (autoresets included);
* **the expert**: the time of each ``predict`` call (median, p95) and its mean over an episode
  against the mean env step, and the force-distribution solve
  (``controllers.force_distribution.solve_contact_forces``) when it is importable;
* **the evaluation grid**: episodes per second with 1 and 2 worker processes.

Rates swing with whatever else the machine runs; ratios measured side by side do not, so
every comparison is made within one episode of the workload (at most ``episode_steps``
steps, a few tenths of a second): raw, unwrapped and ``make`` replay it back to back, their
order rotated from episode to episode and round to round, and the median of these
per-episode ratios over all episodes and rounds is reported (a disturbance of the machine
spoils the few episodes it falls on, not a whole round). The one-process
measurements (physics, env, expert) use this thread's CPU time by default (``clock="cpu"``:
time spent descheduled by other processes does not count; ``"wall"`` for wall-clock time); the
vector envs and the grid, which span processes, use wall-clock time. Only the steps are timed:
resets, recording and process start-up are not (the vector and grid rates include their
resets, as a user sees them).

The workload of ``PalmRoll-v0`` is the expert rolling the cube two faces (seeded episodes one
after the other, recorded once and replayed); that of ``GraspRoll-v0`` is seeded uniform
random actions. The result is printed as a table and written as JSON (:data:`JSON_KEYS`), with
the machine's load average before and after the run (``machine["load_average"]``,
``machine["load_average_after"]``).
"""

from __future__ import annotations

import functools
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.grid import product_grid
from benchmarks.registry import Policy, make_controller
from benchmarks.rollout import RandomActions, Step, rollout
from palm_roll_env.registration import ENVIRONMENTS

__all__ = [
    "ENV_IDS",
    "JSON_KEYS",
    "SECTIONS",
    "TARGETS",
    "PerfConfig",
    "format_report",
    "run_perf",
    "write_json",
]

#: Top-level keys of the JSON result.
JSON_KEYS: tuple[str, ...] = (
    "schema",
    "machine",
    "config",
    "envs",
    "vector",
    "expert",
    "force_distribution",
    "grid",
    "ratios",
    "targets",
)
#: The project's speed floors: ratio name -> (bound, "min" or "max"). The env step rate stays at
#: or above 0.85 of raw ``mj_step``, unwrapped and through ``gymnasium.make``.
TARGETS: dict[str, tuple[float, str]] = {
    "PalmRoll-v0/unwrapped": (0.85, "min"),
    "PalmRoll-v0/make": (0.85, "min"),
    "GraspRoll-v0/unwrapped": (0.85, "min"),
    "GraspRoll-v0/make": (0.85, "min"),
    "PalmRoll-v0/real_time_factor_make": (15.0, "min"),
    "expert/predict_overhead": (0.10, "max"),
    "grid/speedup_2_workers": (1.7, "min"),
}
SCHEMA = "palm-roll-perf/1"
#: The environments measured (palm-roll-env's own: the measurement reads their simulator).
ENV_IDS: tuple[str, ...] = tuple(ENVIRONMENTS)
#: What can be measured (``PerfConfig.sections``).
SECTIONS: tuple[str, ...] = ("envs", "vector", "expert", "force", "grid")
#: Clocks of the one-process measurements: this thread's CPU time, or wall-clock time.
CLOCKS: dict[str, Callable[[], float]] = {"cpu": time.thread_time, "wall": time.perf_counter}


@dataclass(frozen=True)
class PerfConfig:
    """Sizes of the measurement (the defaults take about two minutes on two cores)."""

    envs: tuple[str, ...] = ("PalmRoll-v0", "GraspRoll-v0")
    steps: int = 1500
    episode_steps: int = 100
    repeats: int = 7
    vector_env: str = "PalmRoll-v0"
    vector_steps: int = 600
    controller: str = "expert"
    expert_episodes: int = 3
    force_calls: int = 200
    grid_seeds: int = 48
    grid_rounds: int = 2
    seed: int = 0
    sections: tuple[str, ...] = SECTIONS
    clock: str = "cpu"

    def __post_init__(self) -> None:
        if self.clock not in CLOCKS:
            raise ValueError(f"clock={self.clock!r} is not allowed; choose one of {list(CLOCKS)}")
        for env_id in (*self.envs, self.vector_env):
            if env_id.removeprefix("palm_roll_env:") not in ENV_IDS:
                raise ValueError(
                    f"environment {env_id!r} is not measured; choose from {', '.join(ENV_IDS)}"
                )
        for section in self.sections:
            if section not in SECTIONS:
                raise ValueError(
                    f"section {section!r} is unknown; choose from {', '.join(SECTIONS)}"
                )

    @property
    def timer(self) -> Callable[[], float]:
        """The clock of the one-process measurements."""
        return CLOCKS[self.clock]

    @classmethod
    def quick(cls, **changes: Any) -> PerfConfig:
        """A tiny run (seconds): for tests and a first look, not for figures."""
        sizes: dict[str, Any] = dict(
            steps=40,
            episode_steps=20,
            repeats=1,
            vector_steps=10,
            expert_episodes=1,
            force_calls=3,
            grid_seeds=1,
            grid_rounds=1,
        )
        sizes.update(changes)
        return cls(**sizes)


# --- physics against env -------------------------------------------------------------------
@dataclass
class _Episode:
    seed: int
    actions: list[np.ndarray] = field(default_factory=list)
    ctrls: list[np.ndarray] = field(default_factory=list)
    start: Any = None  # MjData right after the reset
    final_qpos: np.ndarray | None = None


def _policy_for(env_id: str, config: PerfConfig, env: gym.Env[Any, Any]) -> Policy:
    """The workload's policy: the expert on PalmRoll, seeded random actions otherwise."""
    if env_id.endswith("PalmRoll-v0"):
        return make_controller(config.controller, env)
    rng, space = np.random.default_rng(config.seed), cast(spaces.Box, env.action_space)
    return RandomActions(space, lambda: rng.uniform(space.low, space.high).astype(space.dtype))


def _env_kwargs(env_id: str) -> dict[str, Any]:
    return {"target_face": 2} if env_id.endswith("PalmRoll-v0") else {}


def _record(env_id: str, config: PerfConfig) -> tuple[gym.Env[Any, Any], list[_Episode]]:
    """Play the workload once through ``gymnasium.make``; its episodes, to replay.

    Each episode ends where the env ends it or after ``config.episode_steps`` steps.
    """
    env = gym.make(env_id, **_env_kwargs(env_id))
    base = env.unwrapped
    policy = _policy_for(env_id, config, env)
    model, data = base.sim.model, base.sim.data  # type: ignore[attr-defined]
    episodes: list[_Episode] = []

    def keep(step: Step) -> None:
        episode = episodes[-1]
        if step.index == 0:  # right after the reset
            episode.start = mujoco.MjData(model)
            mujoco.mj_copyData(episode.start, model, data)
        else:
            episode.actions.append(np.array(step.action, copy=True))
            episode.ctrls.append(data.ctrl.copy())

    total, seed = 0, config.seed
    while total < config.steps:
        episodes.append(_Episode(seed))
        limit = min(config.episode_steps, config.steps - total)
        rollout(env, policy, seed, on_step=keep, max_steps=limit)
        total += len(episodes[-1].actions)
        episodes[-1].final_qpos = data.qpos.copy()
        seed += 1
    return env, episodes


def _time_raw(
    model: mujoco.MjModel,
    episodes: Sequence[_Episode],
    nstep: int,
    clock: Callable[[], float],
    data: mujoco.MjData | None = None,
) -> tuple[float, bool]:
    """Seconds of mj_step over the recorded trajectory, and whether it ends where the env did.

    A raw loop, not :func:`benchmarks.rollout.rollout`: it is the timed quantity itself, and
    the helper's per-step bookkeeping (faces, callbacks) would be timed with it.

    ``data``: the MjData to step, kept from round to round as the env keeps its own (a fresh
    one per round pays first touches of its arena that the env's long-lived data does not).
    """
    if data is None:
        data = mujoco.MjData(model)
    ctrl = data.ctrl
    step = mujoco.mj_step
    seconds, same = 0.0, True
    for episode in episodes:
        mujoco.mj_copyData(data, model, episode.start)
        start = clock()
        for c in episode.ctrls:
            ctrl[:] = c
            step(model, data, nstep)
        seconds += clock() - start
        final = episode.final_qpos
        same = same and final is not None and bool(np.array_equal(data.qpos, final))
    return seconds, same


def _time_env(
    env: gym.Env[Any, Any], episodes: Sequence[_Episode], clock: Callable[[], float]
) -> tuple[float, bool]:
    """Seconds of ``env.step`` over the recorded actions (resets not timed).

    A raw loop, not :func:`benchmarks.rollout.rollout`, for the reason of :func:`_time_raw`.
    """
    data = env.unwrapped.sim.data  # type: ignore[attr-defined]
    seconds, same = 0.0, True
    for episode in episodes:
        env.reset(seed=episode.seed)
        step = env.step
        start = clock()
        for action in episode.actions:
            step(action)
        seconds += clock() - start
        final = episode.final_qpos
        same = same and final is not None and bool(np.array_equal(data.qpos, final))
    return seconds, same


def _median(values: Sequence[float]) -> float:
    return float(statistics.median(values))


def _quartiles(values: Sequence[float]) -> list[float]:
    """The 25th, 50th and 75th percentiles."""
    return [float(q) for q in np.percentile(values, [25, 50, 75])]


def measure_env(env_id: str, config: PerfConfig) -> dict[str, Any]:
    """Raw physics, unwrapped and ``gymnasium.make`` rates of one environment, side by side.

    Ratios and overheads are medians over every (episode, round) of the three replays of that
    episode back to back; rates are medians over rounds of the round's summed times, and
    ``*_ratio_of_round_totals`` the ratio of those sums (the coarser estimate).
    """
    env, episodes = _record(env_id, config)
    base = env.unwrapped
    model = base.sim.model  # type: ignore[attr-defined]
    nstep = int(base.frame_skip)  # type: ignore[attr-defined]
    steps = sum(len(e.actions) for e in episodes)
    physics = steps * nstep
    clock = config.timer
    # The raw replays step the env's own MjData: two MjData of one model, stepped through the
    # same trajectory in one process, differ in speed by 2-7 % on this host (wherever their
    # buffers land), a difference the ratio would otherwise carry. The env's reset before each
    # of its replays restores everything a raw replay changed.
    raw_data = base.sim.data  # type: ignore[attr-defined]
    runners: dict[str, Callable[[_Episode], tuple[float, bool]]] = {
        "raw": lambda e: _time_raw(model, [e], nstep, clock, raw_data),
        "unwrapped": lambda e: _time_env(base, [e], clock),
        "make": lambda e: _time_env(env, [e], clock),
    }
    names = list(runners)
    envs = ("unwrapped", "make")
    totals: list[dict[str, float]] = []  # per round, for the rates
    ratios: dict[str, list[float]] = {name: [] for name in envs}  # per episode and round
    overheads: dict[str, list[float]] = {name: [] for name in envs}
    same = True
    for r in range(config.repeats):
        total = dict.fromkeys(names, 0.0)
        for i, episode in enumerate(episodes):
            k = (r + i) % 3
            seconds: dict[str, float] = {}
            for name in names[k:] + names[:k]:
                seconds[name], ok = runners[name](episode)
                same = same and ok
                total[name] += seconds[name]
            for name in envs:
                ratios[name].append(seconds["raw"] / seconds[name])
                extra = seconds[name] - seconds["raw"]
                overheads[name].append(extra / len(episode.actions) * 1e6)
        totals.append(total)
    env.close()
    rate = {name: _median([physics / t[name] for t in totals]) for name in names}
    ratio = {name: _median(ratios[name]) for name in envs}
    pooled = {name: _median([t["raw"] / t[name] for t in totals]) for name in envs}
    timestep = float(model.opt.timestep)
    overhead = {name: _median(overheads[name]) for name in envs}
    return {
        "workload": f"{config.controller} (seeded episodes)"
        if env_id.endswith("PalmRoll-v0")
        else "seeded uniform random actions",
        "env_steps": steps,
        "episodes": len(episodes),
        "episode_steps": config.episode_steps,
        "frame_skip": nstep,
        "timestep": timestep,
        "rounds": config.repeats,
        "pairs": len(ratios["unwrapped"]),
        "clock": config.clock,
        "same_trajectory": same,
        "raw_physics_steps_per_s": rate["raw"],
        "unwrapped_physics_steps_per_s": rate["unwrapped"],
        "make_physics_steps_per_s": rate["make"],
        "unwrapped_env_steps_per_s": rate["unwrapped"] / nstep,
        "make_env_steps_per_s": rate["make"] / nstep,
        "unwrapped_ratio": ratio["unwrapped"],
        "make_ratio": ratio["make"],
        "unwrapped_ratio_quartiles": _quartiles(ratios["unwrapped"]),
        "make_ratio_quartiles": _quartiles(ratios["make"]),
        "unwrapped_ratio_of_round_totals": pooled["unwrapped"],
        "make_ratio_of_round_totals": pooled["make"],
        "unwrapped_overhead_us_per_step": overhead["unwrapped"],
        "make_overhead_us_per_step": overhead["make"],
        "real_time_factor_raw": rate["raw"] * timestep,
        "real_time_factor_unwrapped": rate["unwrapped"] * timestep,
        "real_time_factor_make": rate["make"] * timestep,
    }


# --- vector envs ---------------------------------------------------------------------------
def measure_vector(config: PerfConfig, raw_rate: float | None) -> dict[str, Any]:
    """Sync and Async vector envs of 1 and 2 copies, seeded random actions, autoresets timed."""
    env_id = config.vector_env
    maker = functools.partial(gym.make, f"palm_roll_env:{env_id}")
    out: dict[str, Any] = {"env_id": env_id, "steps": config.vector_steps, "results": {}}
    for kind, cls in (("sync", gym.vector.SyncVectorEnv), ("async", gym.vector.AsyncVectorEnv)):
        for n in (1, 2):
            venv = cls([maker] * n)
            try:
                venv.reset(seed=config.seed)
                rng = np.random.default_rng(config.seed)
                space = cast(spaces.Box, venv.action_space)
                actions = [
                    rng.uniform(space.low, space.high).astype(space.dtype)
                    for _ in range(config.vector_steps + 1)
                ]
                venv.step(actions[0])
                start = time.perf_counter()
                for action in actions[1:]:
                    venv.step(action)
                seconds = time.perf_counter() - start
                frame_skip = int(venv.get_attr("frame_skip")[0])
                timestep = float(venv.get_attr("dt")[0]) / frame_skip
            finally:
                venv.close()
            physics = n * config.vector_steps * frame_skip / seconds
            out["results"][f"{kind}_{n}"] = {
                "num_envs": n,
                "env_steps_per_s": n * config.vector_steps / seconds,
                "physics_steps_per_s": physics,
                "ratio_to_raw": physics / raw_rate if raw_rate else None,
                "real_time_factor": physics * timestep,
            }
    return out


# --- the expert ----------------------------------------------------------------------------
def measure_expert(config: PerfConfig) -> dict[str, Any]:
    """Per-call predict time and its share of an env step, over whole episodes.

    A raw loop, not :func:`benchmarks.rollout.rollout`: it reads the clock between
    ``predict`` and ``step``, which the helper does not expose.
    """
    env = gym.make("PalmRoll-v0", target_face=2)
    policy = make_controller(config.controller, env)
    predict: list[float] = []
    steps: list[float] = []
    clock = config.timer
    for episode in range(config.expert_episodes):
        obs, _ = env.reset(seed=config.seed + episode)
        policy.reset()
        done, first = False, True
        while not done:
            t0 = clock()
            action, _ = policy.predict(obs, None, np.array([first]), deterministic=True)
            t1 = clock()
            obs, _, terminated, truncated, _ = env.step(action)
            t2 = clock()
            predict.append(t1 - t0)
            steps.append(t2 - t1)
            done, first = terminated or truncated, False
    env.close()
    us = np.array(predict) * 1e6
    return {
        "controller": config.controller,
        "clock": config.clock,
        "episodes": config.expert_episodes,
        "steps": len(predict),
        "predict_us_median": float(np.median(us)),
        "predict_us_p95": float(np.percentile(us, 95)),
        "predict_us_mean": float(us.mean()),
        "env_step_us_mean": float(np.mean(steps) * 1e6),
        "predict_overhead": float(np.sum(predict) / np.sum(steps)),
    }


def measure_force_distribution(config: PerfConfig) -> dict[str, Any]:
    """Time of ``solve_contact_forces`` on a three-finger grasp of the cube, if it exists."""
    try:
        from controllers.force_distribution import solve_contact_forces
    except Exception as exc:  # any reason it cannot be imported
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    # Thumb on one side face, two fingers on the other; lift 1 kg against gravity.
    points = np.array([[0.02, 0.0, 0.0], [-0.02, 0.008, 0.0], [-0.02, -0.008, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    wrench = np.array([0.0, 0.0, 9.81, 0.0, 0.0, 0.0])
    times: list[float] = []
    clock = config.timer
    try:
        for _ in range(config.force_calls):
            start = clock()
            solve_contact_forces(points, normals, np.zeros(3), wrench, 1.0)
            times.append(clock() - start)
    except Exception as exc:  # report, do not fail the benchmark
        return {"available": True, "error": f"{type(exc).__name__}: {exc}"}
    us = np.array(times) * 1e6
    return {
        "available": True,
        "problem": "3 contacts on a 40 mm cube, 1 kg lifted, mu 1",
        "calls": len(times),
        "clock": config.clock,
        "solve_us_median": float(np.median(us)),
        "solve_us_p95": float(np.percentile(us, 95)),
    }


# --- the evaluation grid -------------------------------------------------------------------
def measure_grid(config: PerfConfig) -> dict[str, Any]:
    """Episodes per second of an evaluation grid with 1 and 2 worker processes.

    The grid is the cube rolled one and two faces, ``grid_seeds`` seeds each, through
    :func:`benchmarks.evaluate.run_grid` as a user runs it (each run starts its own pool and
    its workers build their own environments); the time is that of the whole call. Each of
    ``grid_rounds`` rounds runs it with 1 and 2 workers, in the order 1, 2 then 2, 1 and so
    on, so that a drift in the machine's load weighs on both alike; the rates are of the
    summed times. The grid is large enough (96 episodes by default, about 5 s with one
    worker) that the fixed costs of a run (the pool's start, the env compiles) do not
    dominate it.
    """
    from benchmarks.evaluate import make_env, run_grid

    grid = product_grid([config.controller], prisms=["cube"], faces=[1, 2], seeds=config.grid_seeds)
    # Build each cell's controller once here: calibrations are cached per process, and the
    # workers are forked from this one, so neither run pays for them.
    for cell in grid.cells:
        env = make_env(cell)
        make_controller(cell.controller, env)
        env.close()
    out: dict[str, Any] = {
        "controller": config.controller,
        "episodes": len(grid),
        "rounds": config.grid_rounds,
    }
    seconds: dict[int, list[float]] = {1: [], 2: []}
    for r in range(config.grid_rounds):
        for workers in (1, 2) if r % 2 == 0 else (2, 1):
            start = time.perf_counter()
            run_grid(grid, workers, progress=None)
            seconds[workers].append(time.perf_counter() - start)
    for workers, times in seconds.items():
        total = sum(times)
        out[f"workers_{workers}"] = {
            "seconds": total,
            "seconds_per_round": times,
            "episodes_per_s": len(grid) * len(times) / total,
        }
    out["speedup_2_workers"] = (
        out["workers_2"]["episodes_per_s"] / out["workers_1"]["episodes_per_s"]
    )
    return out


# --- the whole run -------------------------------------------------------------------------
def _load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):  # not on every platform
        return None


def _machine() -> dict[str, Any]:
    return {
        "load_average": _load_average(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
    }


def _targets(ratios: dict[str, float | None]) -> dict[str, Any]:
    out = {}
    for name, (bound, kind) in TARGETS.items():
        value = ratios.get(name)
        met = None if value is None else (value >= bound if kind == "min" else value <= bound)
        out[name] = {"value": value, "target": bound, "kind": kind, "met": met}
    return out


def run_perf(config: PerfConfig, progress: IO[str] | None = None) -> dict[str, Any]:
    """Every measurement of ``config.sections``; the JSON-ready result (keys :data:`JSON_KEYS`)."""

    def say(text: str) -> None:
        if progress is not None:
            print(text, file=progress, flush=True)

    result: dict[str, Any] = {key: None for key in JSON_KEYS}
    result.update(schema=SCHEMA, machine=_machine(), config=asdict(config), envs={})
    ratios: dict[str, float | None] = {}
    if "envs" in config.sections:
        for env_id in config.envs:
            say(f"physics vs env: {env_id} ({config.steps} steps x {config.repeats} rounds)")
            found = measure_env(env_id, config)
            result["envs"][env_id] = found
            ratios[f"{env_id}/unwrapped"] = found["unwrapped_ratio"]
            ratios[f"{env_id}/make"] = found["make_ratio"]
            ratios[f"{env_id}/real_time_factor_make"] = found["real_time_factor_make"]
    if "vector" in config.sections:
        say(f"vector envs: {config.vector_env} ({config.vector_steps} steps)")
        raw = result["envs"].get(config.vector_env, {}).get("raw_physics_steps_per_s")
        result["vector"] = measure_vector(config, raw)
    if "expert" in config.sections:
        say(f"expert predict: {config.controller} ({config.expert_episodes} episodes)")
        result["expert"] = measure_expert(config)
        ratios["expert/predict_overhead"] = result["expert"]["predict_overhead"]
    if "force" in config.sections:
        say("force distribution solve")
        result["force_distribution"] = measure_force_distribution(config)
    if "grid" in config.sections:
        say(f"evaluation grid: {config.controller}, 1 and 2 workers")
        result["grid"] = measure_grid(config)
        ratios["grid/speedup_2_workers"] = result["grid"]["speedup_2_workers"]
    result["machine"]["load_average_after"] = _load_average()
    result["ratios"] = ratios
    result["targets"] = _targets(ratios)
    return result


def _fmt(value: float | None, digits: int = 0) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:,.{digits}f}"


def format_report(result: dict[str, Any]) -> str:
    """The result as the plain-text tables the command prints."""
    lines: list[str] = []
    machine = result["machine"]
    lines.append(
        f"palm-roll perf  ({machine['processor']}, {machine['cpu_count']} CPUs, "
        f"Python {machine['python']}, MuJoCo {machine['mujoco']}, NumPy {machine['numpy']})"
    )
    loads = machine.get("load_average"), machine.get("load_average_after")
    if loads[0] and loads[1]:
        lines.append(f"load average (1, 5, 15 min) before {loads[0]}, after {loads[1]}")
    if result["envs"]:
        lines.append("")
        lines.append(
            f"{'env':14s} {'physics steps/s':>16s} {'raw':>9s} {'unwrapped':>10s} "
            f"{'make':>9s} {'RTF make':>9s} {'overhead us/step':>17s}  same trajectory"
        )
        for env_id, e in result["envs"].items():
            lines.append(
                f"{env_id:14s} {'raw/unwr./make':>16s} {_fmt(e['raw_physics_steps_per_s']):>9s} "
                f"{_fmt(e['unwrapped_physics_steps_per_s']):>10s} "
                f"{_fmt(e['make_physics_steps_per_s']):>9s} "
                f"{_fmt(e['real_time_factor_make'], 1):>9s} "
                f"{_fmt(e['unwrapped_overhead_us_per_step'], 1):>8s} /"
                f"{_fmt(e['make_overhead_us_per_step'], 1):>7s}  {e['same_trajectory']}"
            )
            lines.append(
                f"{'':14s} {'ratio to raw':>16s} {'1.000':>9s} {e['unwrapped_ratio']:>10.3f} "
                f"{e['make_ratio']:>9.3f}   ({e['env_steps']} steps in episodes of <= "
                f"{e['episode_steps']}, {e['workload']}; median of {e['pairs']} episode replays "
                f"in {e['rounds']} rounds, {e['clock']} time)"
            )
    vector = result.get("vector")
    if vector:
        lines.append("")
        lines.append(f"vector envs ({vector['env_id']}, random actions, autoresets included)")
        for name, v in vector["results"].items():
            ratio = v["ratio_to_raw"]
            lines.append(
                f"  {name:8s} {_fmt(v['env_steps_per_s']):>7s} env steps/s  "
                f"{_fmt(v['physics_steps_per_s']):>8s} physics steps/s  "
                f"ratio to one raw core {_fmt(ratio, 3) if ratio is not None else '-'}"
            )
    expert = result.get("expert")
    if expert:
        lines.append("")
        lines.append(
            f"expert predict ({expert['controller']}): "
            f"median {expert['predict_us_median']:.1f} us, "
            f"p95 {expert['predict_us_p95']:.1f} us, mean {expert['predict_us_mean']:.1f} us "
            f"= {expert['predict_overhead']:.1%} of a mean env step "
            f"({expert['env_step_us_mean']:.0f} us, {expert['steps']} steps)"
        )
    force = result.get("force_distribution")
    if force is not None:
        if not force.get("available"):
            lines.append(f"force distribution solve: not available ({force.get('reason')})")
        elif "error" in force:
            lines.append(f"force distribution solve: failed ({force['error']})")
        else:
            lines.append(
                f"force distribution solve: median {force['solve_us_median']:.0f} us, "
                f"p95 {force['solve_us_p95']:.0f} us ({force['calls']} calls)"
            )
    grid = result.get("grid")
    if grid:
        lines.append(
            f"evaluation grid ({grid['controller']}, {grid['episodes']} episodes, "
            f"{grid.get('rounds', 1)} round(s)): "
            f"{grid['workers_1']['episodes_per_s']:.2f} episodes/s with 1 worker, "
            f"{grid['workers_2']['episodes_per_s']:.2f} with 2: x{grid['speedup_2_workers']:.2f}"
        )
        rounds = [grid[f"workers_{n}"].get("seconds_per_round") for n in (1, 2)]
        if all(rounds):
            one, two = (", ".join(f"{t:.2f}" for t in times) for times in rounds)
            lines.append(f"  wall time per run, s: 1 worker {one}; 2 workers {two}")
    if result["targets"]:
        lines.append("")
        lines.append("ratios against the targets")
        for name, t in result["targets"].items():
            if t["value"] is None:
                continue
            sign = ">=" if t["kind"] == "min" else "<="
            verdict = "met" if t["met"] else "NOT met"
            lines.append(f"  {name:36s} {t['value']:8.3f}  (target {sign} {t['target']}) {verdict}")
    return "\n".join(lines) + "\n"


def write_json(result: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """Write ``result`` as indented JSON (parents created)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, sort_keys=False) + "\n", encoding="utf-8")


if __name__ == "__main__":  # pragma: no cover
    found = run_perf(PerfConfig.quick(), progress=sys.stderr)
    print(format_report(found), end="")
