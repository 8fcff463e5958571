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
end_reason          "sim_unstable", "success", "dropped" or "truncated" (first that applies), or
                    "unreachable" for an episode skipped before running (see below)
sim_unstable        the simulation diverged (``info["sim_unstable"]`` on some step): never a success
wall_seconds        wall-clock time of the episode (the only column that is not reproducible)
==================  =============================================================================

Cells whose face pair the roll's plan rules out (:meth:`benchmarks.grid.Cell.refusal`, the
env would raise ``UnreachableRollError``) are not run: :func:`run_grid` writes a row for each
of their (cell, seed) episodes at once with ``end_reason`` "unreachable", the plan's reason in
the extra column ``unreachable_reason`` (:data:`SKIP_COLUMN`; absent from other rows),
``success`` False, no steps, and counts them by reason on the progress stream
(:func:`skip_summary`); the report leaves them out of the success rates and counts them
apart.

:func:`run_grid` runs every episode of a grid, in a process pool when ``workers > 1`` (each
worker builds its own environments and keeps the last few it used, one per cell), writing each
row to JSON lines and/or CSV as it finishes. The same (cell, seed) gives the same row, wall
time aside.

Results files are durable: each row is written, flushed and ``os.fsync``-ed as its episode
finishes, so a run killed at any moment loses at most the episodes in flight and leaves a
readable file (at worst with an incomplete last line). ``run_grid(..., resume=True)`` (the
CLI's ``--resume``) reads the file back (:func:`read_results`), drops an incomplete last line
with a note on stderr, refuses a corrupt file or one of another grid with a ValueError, skips
the (cell, seed) episodes it holds and appends the others. An episode is identified by every
column except the outcomes (:data:`OUTCOME_COLUMNS`).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import multiprocessing
import os
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.grid import (
    Cell,
    Grid,
    controller_env_kwargs,
    make_controller,
    prepare_controllers,
)
from palm_roll_env.prism import PrismSpec

__all__ = [
    "END_REASONS",
    "KWARG_COLUMNS",
    "OUTCOMES",
    "OUTCOME_COLUMNS",
    "ROW_COLUMNS",
    "SKIP_COLUMN",
    "UNREACHABLE",
    "EpisodeError",
    "Progress",
    "csv_cell",
    "episode_key",
    "make_env",
    "read_results",
    "row_columns",
    "run_episode",
    "run_grid",
    "skip_summary",
    "skipped_row",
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
#: The columns that are outcomes of an episode, in row order; the others identify it (cell and
#: seed).
OUTCOMES: tuple[str, ...] = (
    "success",
    "steps",
    "time_to_success",
    "final_face",
    "faces_rolled",
    "overshoot",
    "end_reason",
    "sim_unstable",
    "wall_seconds",
)
#: The column of a skipped episode's row that holds the plan's reason (not in other rows).
SKIP_COLUMN = "unreachable_reason"
#: The end_reason of a skipped episode.
UNREACHABLE = "unreachable"
OUTCOME_COLUMNS: frozenset[str] = frozenset((*OUTCOMES, SKIP_COLUMN))
#: The columns of a row, for a grid whose cells set no other env keyword.
ROW_COLUMNS: tuple[str, ...] = (
    "controller",
    "env_id",
    *KWARG_COLUMNS,
    "faces",
    "max_episode_steps",
    "seed",
    *OUTCOMES,
)
END_REASONS: tuple[str, ...] = ("success", "dropped", "sim_unstable", "truncated", UNREACHABLE)
#: Workers keep at most this many environments (the most recently used cells).
ENV_CACHE_SIZE = 4
#: A pool work item holds at most the tasks left over this many times the workers.
BATCH_SHARE = 2


class EpisodeError(RuntimeError):
    """An episode of the grid failed; the message names the cell and seed and the cause."""


StepCallback = Callable[[dict[str, Any]], None]


def row_columns(extra_kwargs: Sequence[str] = (), skips: bool = False) -> tuple[str, ...]:
    """:data:`ROW_COLUMNS` with the env keywords ``extra_kwargs`` after ``com_offset`` (and
    :data:`SKIP_COLUMN` at the end when ``skips``)."""
    extra = [name for name in extra_kwargs if name not in ROW_COLUMNS]
    at = ROW_COLUMNS.index("com_offset") + 1
    tail = (SKIP_COLUMN,) if skips else ()
    return (*ROW_COLUMNS[:at], *extra, *ROW_COLUMNS[at:], *tail)


def skipped_row(cell: Cell, seed: int) -> dict[str, Any] | None:
    """The row of an episode skipped because its face pair is unreachable; None when the
    cell's env accepts the pair (:meth:`benchmarks.grid.Cell.refusal`)."""
    plan = cell.refusal()
    if plan is None or plan.reason is None:
        return None
    row = _identity(cell, seed)
    row.update(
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
    row[SKIP_COLUMN] = plan.reason.value
    return row


def skip_summary(rows: Sequence[dict[str, Any]]) -> str:
    """One line counting the skipped episodes of ``rows`` by reason ("" when none)."""
    counts: dict[str, int] = {}
    configs: set[str] = set()
    for row in rows:
        if row.get("end_reason") == UNREACHABLE:
            reason = str(row.get(SKIP_COLUMN))
            counts[reason] = counts.get(reason, 0) + 1
            configs.add(json.dumps({k: v for k, v in row.items() if k != "seed"}, default=repr))
    if not counts:
        return ""
    total = sum(counts.values())
    by_reason = ", ".join(f"{reason} {n}" for reason, n in sorted(counts.items()))
    return (
        f"skipped {total} episode(s) of {len(configs)} configuration(s) whose face pair the "
        f"roll plan rules out: {by_reason}"
    )


def make_env(cell: Cell) -> gym.Env[Any, Any]:
    """``gymnasium.make`` of the cell's environment, with the keywords its controller needs
    (:func:`benchmarks.grid.controller_env_kwargs`: cycle mode, say) laid over the cell's."""
    kwargs = {**cell.kwargs, **controller_env_kwargs(cell.controller)}
    return gym.make(cell.env_id, max_episode_steps=cell.max_episode_steps, **kwargs)


def _plain(value: Any) -> Any:
    """A JSON-ready form of an env keyword value."""
    if isinstance(value, PrismSpec):
        return value.name or "custom"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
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
        unstable = bool(info.get("sim_unstable", False))
        terminated = truncated = unstable
        success_time: float | None = None
        while not (terminated or truncated):
            action, _ = policy.predict(obs, None, np.array([steps == 0]), deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            new_face = int(info["resting_face"])
            rolled += _face_step(face, new_face, n_faces)
            face = new_face
            unstable = unstable or bool(info.get("sim_unstable", False))
            if on_step is not None:
                on_step(info)
        # A diverged simulation is a failure whatever else the info says.
        success = bool(info["is_success"]) and not unstable
        if success:
            success_time = float(info["time"])
        if unstable:
            reason = "sim_unstable"
        elif success:
            reason = "success"
        elif info["dropped"]:
            reason = "dropped"
        else:
            reason = "truncated"
        wall = time.perf_counter() - start
    finally:
        if own:
            env.close()
    row = _identity(cell, seed)
    row.update(
        success=success,
        steps=steps,
        time_to_success=success_time,
        final_face=face,
        faces_rolled=rolled,
        overshoot=rolled - cell.faces,
        end_reason=reason,
        sim_unstable=unstable,
        wall_seconds=round(wall, 4),
    )
    return row


def _identity(cell: Cell, seed: int) -> dict[str, Any]:
    """The identifying columns of the row of (cell, seed), in row order."""
    kwargs = cell.kwargs
    row: dict[str, Any] = {"controller": cell.controller, "env_id": cell.env_id}
    row.update({name: _plain(kwargs.get(name)) for name in KWARG_COLUMNS})
    row.update({name: _plain(v) for name, v in kwargs.items() if name not in KWARG_COLUMNS})
    row.update(faces=cell.faces, max_episode_steps=cell.max_episode_steps, seed=int(seed))
    return row


def _dumps(value: Any) -> str:
    return json.dumps(value, default=repr)


def episode_key(row: dict[str, Any]) -> str:
    """The identity of a row's episode: its columns except :data:`OUTCOME_COLUMNS`, as JSON."""
    return json.dumps(
        {k: v for k, v in row.items() if k not in OUTCOME_COLUMNS}, sort_keys=True, default=repr
    )


def _task_key(cell: Cell, seed: int) -> str:
    # Through JSON and back, so that it compares equal to the key of the row read from a file.
    return episode_key(json.loads(_dumps(_identity(cell, seed))))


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


def csv_cell(value: Any) -> Any:
    """A row value as a CSV cell: None empty, sequences as JSON."""
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return value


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


# --- results files ----------------------------------------------------------------------------
def _note(message: str) -> None:
    print(f"note: {message}", file=sys.stderr, flush=True)


def _check_row(row: Any, where: str) -> dict[str, Any]:
    if not isinstance(row, dict):
        raise ValueError(
            f"{where} is not a results row: a JSON object with the columns of "
            f"benchmarks.evaluate.ROW_COLUMNS was expected, got {type(row).__name__}"
        )
    missing = [c for c in ROW_COLUMNS if c not in row]
    if missing:
        shown = ", ".join(missing[:4]) + (", ..." if len(missing) > 4 else "")
        raise ValueError(
            f"{where} is not a results row of this version: it lacks the columns "
            f"{shown} ({len(missing)} of {len(ROW_COLUMNS)}; a foreign file, or one written "
            "by another version)"
        )
    if not isinstance(row["controller"], str) or not isinstance(row["success"], bool):
        raise ValueError(f"{where}: 'controller' must be a string and 'success' true or false")
    seed = row["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{where}: 'seed' must be an integer >= 0, got {seed!r}")
    return row


def _read_jsonl(path: Path) -> tuple[list[dict[str, Any]], int]:
    """Rows of a JSON-lines results file and the byte length of its complete part."""
    data = path.read_bytes()
    rows: list[dict[str, Any]] = []
    offset = 0
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, 1):
        last = number == len(lines)
        if last and not raw:
            break  # the file ends with a newline
        where = f"{path}:{number}"
        try:
            text = raw.decode("utf-8")
            row = json.loads(text) if text.strip() else None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            if last:  # no newline after it: the write of this row was cut short
                _note(
                    f"{where}: dropped an incomplete last line ({len(raw)} bytes; a run cut "
                    "short while writing it)"
                )
                break
            raise ValueError(f"{where} is not a JSON line ({exc}); not a results file?") from None
        if row is not None:
            rows.append(_check_row(row, where))
        offset += len(raw) + (0 if last else 1)
    return rows, offset


def _read_csv(path: Path) -> tuple[list[dict[str, Any]], int]:
    from benchmarks.report import _csv_value

    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path} is not a text (CSV) results file: {exc}") from None
    keep = len(text)
    if text and not text.endswith("\n"):
        cut = text.rfind("\n") + 1
        if cut > 0:
            _note(f"{path}: dropped an incomplete last line (a run cut short while writing it)")
            keep = cut
    reader = csv.reader(io.StringIO(text[:keep], newline=""))
    try:
        records = list(reader)
    except csv.Error as exc:
        raise ValueError(f"{path} is not a CSV results file: {exc}") from None
    if not records:
        return [], 0
    header = records[0]
    missing = [c for c in ROW_COLUMNS if c not in header]
    if missing:
        raise ValueError(
            f"{path}:1 is not the header of a results file of this version: it lacks the "
            f"columns {', '.join(missing)}"
        )
    rows = []
    for number, record in enumerate(records[1:], 2):
        if len(record) != len(header):
            raise ValueError(
                f"{path}:{number} has {len(record)} fields; the header has {len(header)}"
            )
        row = {k: _csv_value(v) for k, v in zip(header, record, strict=True)}
        rows.append(_check_row(row, f"{path}:{number}"))
    return rows, len(text[:keep].encode("utf-8"))


def read_results(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a results file written by :func:`run_grid` (``.jsonl`` or ``.csv``).

    Every row must be an object with the columns of :data:`ROW_COLUMNS`; an incomplete last
    line (a run killed while writing it) is dropped with a note on stderr.

    Raises:
        ValueError: the file is missing, corrupt, or not a results file of this version; the
            message names the file and line.
    """
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"results file {str(file)!r} does not exist")
    return _read_results(file)[0]


def _read_results(file: Path) -> tuple[list[dict[str, Any]], int]:
    if file.suffix.lower() == ".csv":
        return _read_csv(file)
    return _read_jsonl(file)


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as handle:
        handle.seek(-1, os.SEEK_END)
        return handle.read(1) == b"\n"


def _sync(handle: IO[str]) -> None:
    handle.flush()
    os.fsync(handle.fileno())


def _sync_dir(path: Path) -> None:
    """Make the file's directory entry durable too (best effort: not every OS can)."""
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _resume_rows(
    grid: Grid, jsonl: Path | None, csv_file: Path | None
) -> tuple[list[dict[str, Any]], set[str], Path | None, int]:
    """The rows already finished: (rows, their keys, the file read, its complete length)."""
    source = jsonl if jsonl is not None else csv_file
    if source is None:
        raise ValueError("resume needs a results file: give jsonl (--out) or csv_path (--csv)")
    if not source.exists():
        return [], set(), None, 0
    if not source.is_file():
        raise ValueError(f"results file {str(source)!r} is not a file")
    rows, length = _read_results(source)
    wanted = {_task_key(cell, seed) for cell, seed in grid.episodes()}
    kept: list[dict[str, Any]] = []
    keys: set[str] = set()
    foreign = 0
    for row in rows:
        key = episode_key(row)
        if key not in wanted:
            foreign += 1
            if foreign == 1:
                first = row
            continue
        if key in keys:
            continue
        keys.add(key)
        kept.append(row)
    if foreign:
        raise ValueError(
            f"{source} holds {foreign} episode(s) that are not in this grid (first: "
            f"{first['controller']} {first.get('prism')} seed {first['seed']}); resume with the "
            "grid options that wrote it, or write to another file"
        )
    if len(kept) < len(rows):
        _note(f"{source}: {len(rows) - len(kept)} duplicate row(s) ignored")
    return kept, keys, source, length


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
    refused = {cell for cell in grid.cells if cell.refusal() is not None}
    columns = row_columns(grid.kwarg_names(), skips=bool(refused))
    rows: list[dict[str, Any]] = []
    tasks = grid.episodes()
    source: Path | None = None
    length = 0
    if resume:
        rows, finished, source, length = _resume_rows(grid, json_file, csv_file)
        tasks = [(c, s) for c, s in tasks if _task_key(c, s) not in finished]
        if rows:
            _note(
                f"resuming: {len(rows)} of {len(grid)} episodes are in {source}; "
                f"running the other {len(tasks)}"
            )
    skipped = [row for c, s in tasks if c in refused for row in [skipped_row(c, s)] if row]
    tasks = [(c, s) for c, s in tasks if c not in refused]
    meter = Progress(len(tasks), progress)
    with ExitStack() as stack:
        out_json = out_csv = None
        if json_file is not None:
            json_file.parent.mkdir(parents=True, exist_ok=True)
            if source == json_file:
                os.truncate(json_file, length)  # drop an incomplete last line
                out_json = stack.enter_context(open(json_file, "a", encoding="utf-8"))
                if length and not _ends_with_newline(json_file):
                    out_json.write("\n")  # a complete last row that lost only its newline
            else:
                out_json = stack.enter_context(open(json_file, "w", encoding="utf-8"))
                for row in rows:  # resuming from the CSV: the JSON lines mirror it
                    out_json.write(_dumps(row) + "\n")
            _sync(out_json)
            _sync_dir(json_file)
        if csv_file is not None:
            csv_file.parent.mkdir(parents=True, exist_ok=True)
            # Written afresh from the rows kept (the CSV mirrors the JSON lines when resuming).
            handle = stack.enter_context(open(csv_file, "w", encoding="utf-8", newline=""))
            out_csv = (handle, csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore"))
            out_csv[1].writeheader()
            for row in rows:
                out_csv[1].writerow({k: csv_cell(row.get(k)) for k in columns})
            _sync(handle)
            _sync_dir(csv_file)
        for row in skipped:  # the face pairs the plan rules out: written, not run
            rows.append(row)
            if out_json is not None:
                out_json.write(_dumps(row) + "\n")
            if out_csv is not None:
                out_csv[1].writerow({k: csv_cell(row.get(k)) for k in columns})
        if skipped:
            for handle in (out_json, out_csv[0] if out_csv is not None else None):
                if handle is not None:
                    _sync(handle)
            if progress is not None:
                progress.write(skip_summary(skipped) + "\n")
                progress.flush()
        for row in _iter_rows(tasks, workers, start_method) if tasks else ():
            rows.append(row)
            if out_json is not None:
                out_json.write(_dumps(row) + "\n")
                _sync(out_json)
            if out_csv is not None:
                out_csv[1].writerow({k: csv_cell(row.get(k)) for k in columns})
                _sync(out_csv[0])
            meter.update(row)
    return rows
