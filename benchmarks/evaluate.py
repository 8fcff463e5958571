"""Run the episodes of a grid and turn each into one result row.

:func:`run_episode` plays one (cell, seed): ``gymnasium.make(cell.env_id, **cell.kwargs)``,
``policy = make_controller(cell.controller, env)``, then predict/step (``episode_start``
True on the first step) until the episode terminates or is truncated. The row it returns has
the columns of :data:`benchmarks.results.ROW_COLUMNS` (the cell's extra env keywords go after
``com_offset``; the table of :mod:`benchmarks.results` says what each means).

Cells whose face pair the roll's plan rules out (:meth:`benchmarks.grid.Cell.refusal`, the
env would raise ``UnreachableRollError``) or whose controller cannot attempt the task (the
full expert's grasp planner finds no grasp: "no_grasp", :meth:`benchmarks.grid.Cell.skip_reason`)
are not run: :func:`run_grid` writes a row for each
of their (cell, seed) episodes at once with ``end_reason`` "unreachable", the plan's reason in
the extra column ``unreachable_reason`` (:data:`SKIP_COLUMN`; absent from other rows),
``success`` False, no steps, and counts them by reason on the progress stream
(:func:`benchmarks.results.skip_summary`); the report leaves them out of the success rates
and counts them apart.

:func:`run_grid` runs every episode of a grid, in a process pool when ``workers > 1`` (each
worker builds its own environments and keeps the last few it used, one per cell), writing each
row to JSON lines and/or CSV as it finishes. The same (cell, seed) gives the same row, wall
time aside.

Results files are durable: each row is written, flushed and ``os.fsync``-ed as its episode
finishes, so a run killed at any moment loses at most the episodes in flight and leaves a
readable file (at worst with an incomplete last line). ``run_grid(..., resume=True)`` (the
CLI's ``--resume``) reads the file back (:func:`benchmarks.results.finished_rows`), drops an
incomplete last line with a note on stderr, refuses a corrupt file or one of another grid with
a ValueError, skips the (cell, seed) episodes it holds and appends the others. An episode is
identified by every column except the outcomes (:func:`benchmarks.results.episode_key`).
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import gymnasium as gym

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.grid import Cell, Grid, prepare_controllers
from benchmarks.registry import controller_env_kwargs, make_controller
from benchmarks.results import (
    UNREACHABLE,
    Finished,
    Outcome,
    ResultRow,
    ResultsFormat,
    cell_key,
    finished_rows,
    note,
    open_results,
    row_columns,
    skip_summary,
)
from benchmarks.rollout import rollout

__all__ = [
    "EpisodeError",
    "Progress",
    "make_env",
    "run_episode",
    "run_grid",
    "skipped_row",
]

#: Workers keep at most this many environments (the most recently used cells).
ENV_CACHE_SIZE = 4
#: A pool work item holds at most the tasks left over this many times the workers.
BATCH_SHARE = 2


class EpisodeError(RuntimeError):
    """An episode of the grid failed; the message names the cell and seed and the cause."""


#: ``on_step(info)`` of :func:`run_episode`: the info of the reset and of every step.
InfoCallback = Callable[[dict[str, Any]], None]


def skipped_row(cell: Cell, seed: int) -> dict[str, Any] | None:
    """The row of an episode skipped before running (its face pair unreachable, or no grasp
    of its prism); None when the cell runs (:meth:`benchmarks.grid.Cell.skip_reason`)."""
    reason = cell.skip_reason()
    if reason is None:
        return None
    outcome = Outcome(
        success=False,
        steps=0,
        time_to_success=None,
        final_face=int(cell.kwargs.get("initial_face", 0)),
        faces_rolled=0,
        overshoot=None,
        end_reason=UNREACHABLE,
        sim_unstable=False,
        wall_seconds=0.0,
    )
    return ResultRow.of(cell, seed, outcome, reason).as_dict()


def make_env(cell: Cell) -> gym.Env[Any, Any]:
    """``gymnasium.make`` of the cell's environment, with the keywords its controller needs
    (:func:`benchmarks.registry.controller_env_kwargs`: cycle mode, say) laid over the cell's."""
    kwargs = {**cell.kwargs, **controller_env_kwargs(cell.controller)}
    return gym.make(cell.env_id, max_episode_steps=cell.max_episode_steps, **kwargs)


def run_episode(
    cell: Cell,
    seed: int,
    *,
    env: gym.Env[Any, Any] | None = None,
    on_step: InfoCallback | None = None,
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
    watch = None if on_step is None else (lambda step: on_step(step.info))
    try:
        episode = rollout(
            env, lambda env: make_controller(cell.controller, env), int(seed), on_step=watch
        )
    finally:
        if own:
            env.close()
    outcome = Outcome(
        success=episode.success,
        steps=episode.steps,
        time_to_success=episode.time_to_success,
        final_face=episode.final_face,
        faces_rolled=episode.faces_rolled,
        overshoot=episode.faces_rolled - cell.faces,
        end_reason=episode.end_reason.value,
        sim_unstable=episode.sim_unstable,
        wall_seconds=round(episode.wall_seconds, 4),
    )
    return ResultRow.of(cell, seed, outcome).as_dict()


# --- the pool -------------------------------------------------------------------------------
#: Per-process environment cache of the workers: cell -> env, least recently used first,
#: at most ENV_CACHE_SIZE of them (the others are closed, so long grids do not grow memory).
_ENVS: OrderedDict[Cell, gym.Env[Any, Any]] = OrderedDict()


def _cached_env(cell: Cell) -> gym.Env[Any, Any]:
    env = _ENVS.get(cell)
    if env is not None:
        _ENVS.move_to_end(cell)
        return env
    while len(_ENVS) >= ENV_CACHE_SIZE:
        _, old = _ENVS.popitem(last=False)
        old.close()
    env = _ENVS[cell] = make_env(cell)
    return env


def _cached_episode(task: tuple[Cell, int]) -> dict[str, Any]:
    cell, seed = task
    try:
        env = _cached_env(cell)
        return run_episode(cell, seed, env=env)
    except Exception as exc:
        broken = _ENVS.pop(cell, None)  # its state is unknown now: make a fresh one next time
        if broken is not None:
            with contextlib.suppress(Exception):  # closing a broken env is best effort
                broken.close()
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


def _iter_rows(
    tasks: list[tuple[Cell, int]], workers: int, start_method: str | None
) -> Iterator[dict[str, Any]]:
    if workers == 1:
        try:
            for task in tasks:
                yield _cached_episode(task)
        finally:
            _close_cached()
        return
    method = start_method or ("fork" if "fork" in multiprocessing.get_all_start_methods() else None)
    context = multiprocessing.get_context(method)
    if context.get_start_method() == "fork":
        # Calibrations and the like once, here: the workers forked below inherit them.
        prepare_controllers(cell for cell, _ in tasks)
    with context.Pool(workers) as pool:
        for rows in pool.imap_unordered(_cached_batch, _batches(tasks, workers)):
            yield from rows


def _batches(tasks: Sequence[tuple[Cell, int]], workers: int) -> list[list[tuple[Cell, int]]]:
    """``tasks`` (cell-major) cut into the pool's work items, in order.

    A batch never spans two cells, so a worker runs it on one cached env, and its size is
    the tasks left over :data:`BATCH_SHARE` x ``workers``, rounded up (guided scheduling):
    large batches first, single episodes at the end, so that the workers finish together
    instead of one running a last large chunk while the others idle.
    """
    out: list[list[tuple[Cell, int]]] = []
    start, total = 0, len(tasks)
    while start < total:
        size = -(-(total - start) // (BATCH_SHARE * workers))
        cell = tasks[start][0]
        stop = start + 1
        while stop < total and stop - start < size and tasks[stop][0] == cell:
            stop += 1
        out.append(list(tasks[start:stop]))
        start = stop
    return out


def _cached_batch(batch: list[tuple[Cell, int]]) -> list[dict[str, Any]]:
    return [_cached_episode(task) for task in batch]


def run_grid(
    grid: Grid,
    workers: int = 1,
    *,
    jsonl: str | os.PathLike[str] | None = None,
    csv_path: str | os.PathLike[str] | None = None,
    progress: IO[str] | None = sys.stderr,
    start_method: str | None = None,
    resume: bool = False,
) -> list[dict[str, Any]]:
    """Run every episode of ``grid``; the rows in the order they finished.

    Args:
        grid: The cells and seeds.
        workers: Processes (1 runs in this process).
        jsonl: Write each row as a JSON line here as it finishes (flushed and synced; the file
            is overwritten unless ``resume``).
        csv_path: Write each row to this CSV file too (header :func:`row_columns`).
        progress: Stream of the progress line; None for silence.
        start_method: multiprocessing start method; default ``"fork"`` where available.
        resume: Continue the run in ``jsonl`` (or ``csv_path`` when there is no ``jsonl``):
            skip the (cell, seed) episodes it already holds, append the others. The rows
            returned are the file's, then the new ones. A missing file starts afresh.

    Raises:
        ValueError: bad arguments; with ``resume``, a corrupt file or one of another grid.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers={workers!r} must be an integer >= 1")
    if not isinstance(resume, bool):
        raise ValueError(f"resume={resume!r} must be True or False")
    if not isinstance(grid, Grid):
        raise ValueError(f"grid={grid!r} is not a benchmarks.grid.Grid")
    json_file = None if jsonl is None else Path(jsonl)
    csv_file = None if csv_path is None else Path(csv_path)
    if json_file is not None and csv_file is not None and json_file.resolve() == csv_file.resolve():
        raise ValueError(f"the JSON-lines and CSV results files are the same file: {json_file}")
    refused = {cell for cell in grid.cells if cell.skip_reason() is not None}
    columns = row_columns(grid.kwarg_names(), skips=bool(refused))
    tasks = grid.episodes()
    finished = Finished([], frozenset(), None, 0)
    if resume:
        if json_file is not None:
            source, kind = json_file, ResultsFormat.JSONL
        elif csv_file is not None:
            source, kind = csv_file, ResultsFormat.CSV
        else:
            raise ValueError("resume needs a results file: give jsonl (--out) or csv_path (--csv)")
        finished = finished_rows(source, kind, {cell_key(c, s) for c, s in tasks})
        tasks = [(c, s) for c, s in tasks if cell_key(c, s) not in finished.keys]
        if finished.rows:
            note(
                f"resuming: {len(finished.rows)} of {len(grid)} episodes are in "
                f"{finished.source}; running the other {len(tasks)}"
            )
    rows = list(finished.rows)
    skipped = [row for c, s in tasks if c in refused for row in [skipped_row(c, s)] if row]
    tasks = [(c, s) for c, s in tasks if c not in refused]
    meter = Progress(len(tasks), progress)
    same_file = json_file is not None and finished.source == json_file
    with open_results(
        json_file, csv_file, columns, rows, finished.length if same_file else None
    ) as out:
        for row in skipped:  # the face pairs the plan rules out: written, not run
            rows.append(row)
            out.write(row, sync=False)
        if skipped:
            out.sync()
            if progress is not None:
                progress.write(skip_summary(skipped) + "\n")
                progress.flush()
        for row in _iter_rows(tasks, workers, start_method) if tasks else ():
            rows.append(row)
            out.write(row)
            meter.update(row)
    return rows
