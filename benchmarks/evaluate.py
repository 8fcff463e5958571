"""Run the episodes of a grid and turn each into one result row.

:func:`run_episode` plays one (cell, seed): ``gymnasium.make(cell.env_id, **cell.kwargs)``,
``policy = make_controller(cell.controller, env)``, then predict/step (``episode_start``
True on the first step) until the episode terminates or is truncated. The row it returns has
the columns of :data:`ROW_COLUMNS` (the cell's extra env keywords go after ``com_offset``):

==================  =============================================================================
column              meaning
==================  =============================================================================
controller          controller name (``benchmarks.grid.CONTROLLERS``)
env_id              Gymnasium id
prism ... com_offset  the env keywords of the cell (None: not passed, the env's default holds)
faces               faces to roll: target relative to initial face, in rolling order
max_episode_steps   time limit override (None: the registered one)
seed                reset seed
success             ``info["is_success"]`` of the last step
steps               env steps taken
time_to_success     simulated time (s) when success was declared (at-rest time included), or None
final_face          ``info["resting_face"]`` of the last step
faces_rolled        net faces rolled in rolling order, counted step by step (backward: minus)
overshoot           faces_rolled - faces: + overshot, - fell short, 0 on target
end_reason          "success", "dropped", "sim_unstable" or "truncated"
wall_seconds        wall-clock time of the episode (the only column that is not reproducible)
==================  =============================================================================

:func:`run_grid` runs every episode of a grid, in a process pool when ``workers > 1`` (each
worker builds its own environments and keeps one per cell), writing each row to JSON lines
and/or CSV as it finishes. The same (cell, seed) gives the same row, wall time aside.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.grid import Cell, Grid, make_controller
from palm_roll_env.prism import PrismSpec

__all__ = [
    "END_REASONS",
    "KWARG_COLUMNS",
    "ROW_COLUMNS",
    "EpisodeError",
    "Progress",
    "make_env",
    "row_columns",
    "run_episode",
    "run_grid",
]

#: Env keywords every row carries, None when the cell does not set them.
KWARG_COLUMNS: tuple[str, ...] = (
    "prism",
    "initial_face",
    "target_face",
    "mass",
    "friction",
    "vision_noise_std",
    "com_offset",
)
#: The columns of a row, for a grid whose cells set no other env keyword.
ROW_COLUMNS: tuple[str, ...] = (
    "controller",
    "env_id",
    *KWARG_COLUMNS,
    "faces",
    "max_episode_steps",
    "seed",
    "success",
    "steps",
    "time_to_success",
    "final_face",
    "faces_rolled",
    "overshoot",
    "end_reason",
    "wall_seconds",
)
END_REASONS: tuple[str, ...] = ("success", "dropped", "sim_unstable", "truncated")


class EpisodeError(RuntimeError):
    """An episode of the grid failed; the message names the cell and seed and the cause."""


StepCallback = Callable[[dict[str, Any]], None]


def row_columns(extra_kwargs: Sequence[str] = ()) -> tuple[str, ...]:
    """:data:`ROW_COLUMNS` with the env keywords ``extra_kwargs`` after ``com_offset``."""
    extra = [name for name in extra_kwargs if name not in ROW_COLUMNS]
    at = ROW_COLUMNS.index("com_offset") + 1
    return (*ROW_COLUMNS[:at], *extra, *ROW_COLUMNS[at:])


def make_env(cell: Cell) -> gym.Env[Any, Any]:
    """``gymnasium.make`` of the cell's environment."""
    return gym.make(cell.env_id, max_episode_steps=cell.max_episode_steps, **cell.kwargs)


def _plain(value: Any) -> Any:
    """A JSON-ready form of an env keyword value."""
    if isinstance(value, PrismSpec):
        return value.name or "custom"
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _face_step(previous: int, face: int, n: int) -> int:
    """Signed faces rolled between two readings of the resting face (shortest way round)."""
    delta = (face - previous) % n
    return delta - n if delta > n // 2 else delta


def run_episode(
    cell: Cell,
    seed: int,
    *,
    env: gym.Env[Any, Any] | None = None,
    on_step: StepCallback | None = None,
) -> dict[str, Any]:
    """Play one episode of ``cell`` from ``env.reset(seed=seed)``; the result row.

    Args:
        cell: What to run.
        seed: The reset seed.
        env: An environment made by :func:`make_env` for this cell, to reuse; None makes and
            closes one.
        on_step: Called with the ``info`` of the reset and of every step.
    """
    own = env is None
    if env is None:
        env = make_env(cell)
    try:
        start = time.perf_counter()
        obs, info = env.reset(seed=int(seed))
        policy = make_controller(cell.controller, env)
        policy.reset()
        if on_step is not None:
            on_step(info)
        n_faces = env.unwrapped.simulated_prism.n_faces  # type: ignore[attr-defined]
        face = int(info["resting_face"])
        rolled, steps = 0, 0
        terminated = truncated = False
        success_time: float | None = None
        while not (terminated or truncated):
            action, _ = policy.predict(obs, None, np.array([steps == 0]), deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            new_face = int(info["resting_face"])
            rolled += _face_step(face, new_face, n_faces)
            face = new_face
            if on_step is not None:
                on_step(info)
        success = bool(info["is_success"])
        if success:
            success_time = float(info["time"])
        if success:
            reason = "success"
        elif info["sim_unstable"]:
            reason = "sim_unstable"
        elif info["dropped"]:
            reason = "dropped"
        else:
            reason = "truncated"
        wall = time.perf_counter() - start
    finally:
        if own:
            env.close()
    kwargs = cell.kwargs
    row: dict[str, Any] = {"controller": cell.controller, "env_id": cell.env_id}
    row.update({name: _plain(kwargs.get(name)) for name in KWARG_COLUMNS})
    row.update({name: _plain(v) for name, v in kwargs.items() if name not in KWARG_COLUMNS})
    row.update(
        faces=cell.faces,
        max_episode_steps=cell.max_episode_steps,
        seed=int(seed),
        success=success,
        steps=steps,
        time_to_success=success_time,
        final_face=face,
        faces_rolled=rolled,
        overshoot=rolled - cell.faces,
        end_reason=reason,
        wall_seconds=round(wall, 4),
    )
    return row


# --- the pool -------------------------------------------------------------------------------
#: Per-process environment cache of the workers: cell -> env.
_ENVS: dict[Cell, gym.Env[Any, Any]] = {}


def _cached_episode(task: tuple[Cell, int]) -> dict[str, Any]:
    cell, seed = task
    env = _ENVS.get(cell)
    if env is None:
        env = _ENVS[cell] = make_env(cell)
    try:
        return run_episode(cell, seed, env=env)
    except Exception as exc:
        raise EpisodeError(
            f"episode {cell.controller} {cell.env_id} {cell.kwargs} seed {seed} failed: "
            f"{type(exc).__name__}: {exc}"
        ) from exc


def _close_cached() -> None:
    for env in _ENVS.values():
        env.close()
    _ENVS.clear()


class Progress:
    """A one-line progress report on a stream: done/total, rate, successes, time left."""

    def __init__(self, total: int, stream: IO[str] | None = None, label: str = "episodes"):
        self.total, self.done, self.successes = total, 0, 0
        self.stream = stream
        self.label = label
        self.start = time.perf_counter()
        self._tty = bool(stream is not None and stream.isatty())
        self._last_tenth = -1

    def update(self, row: dict[str, Any]) -> None:
        """Count one finished row and redraw the line."""
        self.done += 1
        self.successes += bool(row.get("success"))
        if self.stream is None:
            return
        tenth = (10 * self.done) // max(self.total, 1)
        if not self._tty and tenth == self._last_tenth and self.done != self.total:
            return  # into a file: one line per tenth
        self._last_tenth = tenth
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else math.inf
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        line = (
            f"{self.done}/{self.total} {self.label} ({100 * self.done // max(self.total, 1)}%), "
            f"{self.successes} successes, {rate:.1f}/s, {left:.0f} s left"
        )
        end = "" if self._tty and self.done != self.total else "\n"
        self.stream.write(("\r" + line + "\x1b[K" if self._tty else line) + end)
        self.stream.flush()


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return value


def _iter_rows(grid: Grid, workers: int, start_method: str | None) -> Iterator[dict[str, Any]]:
    tasks = grid.episodes()
    if workers == 1:
        try:
            for task in tasks:
                yield _cached_episode(task)
        finally:
            _close_cached()
        return
    method = start_method or ("fork" if "fork" in multiprocessing.get_all_start_methods() else None)
    context = multiprocessing.get_context(method)
    # Cell-major order keeps a worker on one cell for a while, so its cached env is reused.
    chunk = max(1, min(len(grid.seeds), len(tasks) // (4 * workers) or 1))
    with context.Pool(workers) as pool:
        yield from pool.imap_unordered(_cached_episode, tasks, chunksize=chunk)


def run_grid(
    grid: Grid,
    workers: int = 1,
    *,
    jsonl: str | os.PathLike[str] | None = None,
    csv_path: str | os.PathLike[str] | None = None,
    progress: IO[str] | None = sys.stderr,
    start_method: str | None = None,
) -> list[dict[str, Any]]:
    """Run every episode of ``grid``; the rows in the order they finished.

    Args:
        grid: The cells and seeds.
        workers: Processes (1 runs in this process).
        jsonl: Write each row as a JSON line here as it finishes (the file is overwritten).
        csv_path: Write each row to this CSV file too (header :func:`row_columns`).
        progress: Stream of the progress line; None for silence.
        start_method: multiprocessing start method; default ``"fork"`` where available.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers={workers!r} must be an integer >= 1")
    workers = min(workers, len(grid))
    columns = row_columns(grid.kwarg_names())
    rows: list[dict[str, Any]] = []
    meter = Progress(len(grid), progress)
    with ExitStack() as stack:
        out_json = out_csv = None
        if jsonl is not None:
            Path(jsonl).parent.mkdir(parents=True, exist_ok=True)
            out_json = stack.enter_context(open(jsonl, "w", encoding="utf-8"))
        if csv_path is not None:
            Path(csv_path).parent.mkdir(parents=True, exist_ok=True)
            handle = stack.enter_context(open(csv_path, "w", encoding="utf-8", newline=""))
            out_csv = (handle, csv.DictWriter(handle, fieldnames=columns))
            out_csv[1].writeheader()
        for row in _iter_rows(grid, workers, start_method):
            rows.append(row)
            if out_json is not None:
                out_json.write(json.dumps(row) + "\n")
                out_json.flush()
            if out_csv is not None:
                out_csv[1].writerow({k: _csv_value(row.get(k)) for k in columns})
                out_csv[0].flush()
            meter.update(row)
    return rows
