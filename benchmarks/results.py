"""The results format of the benchmark: one row per episode, as JSON lines or CSV.

A row is a flat mapping of columns (:data:`ROW_COLUMNS`; a grid whose cells set more env
keywords has them after ``com_offset``, :func:`row_columns`). Typed, it is a
:class:`ResultRow`: the cell's identity (controller, env id, env keywords, faces, step
limit, seed) and an :class:`Outcome` (the columns :data:`OUTCOMES`). The columns mean:

==================  =============================================================================
column              meaning
==================  =============================================================================
controller          controller name (``benchmarks.registry.CONTROLLERS``)
env_id              Gymnasium id
prism ... com_offset  the env keywords of the cell (None: not passed, the env's default holds)
faces               faces to roll: target relative to initial face, in rolling order (GraspRoll-v0:
                    from the table face; which face lands on the palm is the grasp's choice)
max_episode_steps   time limit override (None: the registered one)
seed                reset seed
success             ``info["is_success"]`` of the last step
steps               env steps taken
time_to_success     simulated time (s) when success was declared (at-rest time included), or None
final_face          ``info["resting_face"]`` of the last step
faces_rolled        net faces rolled in rolling order, counted step by step (backward: minus)
overshoot           faces_rolled - faces: + overshot, - fell short, 0 on target
end_reason          "sim_unstable", "success", "dropped" or "truncated" (first that applies), or
                    "unreachable" for an episode skipped before running
sim_unstable        the simulation diverged (``info["sim_unstable"]`` on some step): never a success
wall_seconds        wall-clock time of the episode (the only column that is not reproducible)
==================  =============================================================================

A skipped episode's row (a face pair the roll's plan rules out, or a prism the controller's
grasp cannot hold) has ``end_reason`` "unreachable" and the reason (the plan's, or
"no_grasp") in the extra column :data:`SKIP_COLUMN`.

Files: a ``.csv`` file has a header of the columns, None as an empty field and sequences as
JSON; any other file is JSON lines (one object a line). :func:`read_results` is the one
reader of both; :func:`open_results` opens either or both and appends rows, each written, flushed
and ``os.fsync``-ed as it comes, so that a run killed at any moment leaves a readable file (at
worst with an incomplete last line, which the reader drops with a note on stderr).
:func:`finished_rows` is what a resumed run reads back. An episode is identified by every
column except the outcomes (:func:`episode_key`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import sys
from collections.abc import Collection, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import IO, Any

import numpy as np

from benchmarks.grid import Cell
from palm_roll_env.prism import PrismSpec

__all__ = [
    "END_REASONS",
    "KWARG_COLUMNS",
    "OUTCOMES",
    "OUTCOME_COLUMNS",
    "ROW_COLUMNS",
    "SKIP_COLUMN",
    "UNREACHABLE",
    "EndReason",
    "Finished",
    "Outcome",
    "ResultRow",
    "ResultsFormat",
    "ResultsWriter",
    "cell_key",
    "csv_cell",
    "csv_value",
    "episode_key",
    "finished_rows",
    "json_line",
    "note",
    "open_results",
    "read_results",
    "row_columns",
    "skip_summary",
]


@dataclass(frozen=True)
class Outcome:
    """The outcome columns of an episode's row, in row order (see the module's table)."""

    success: bool
    steps: int
    time_to_success: float | None
    final_face: int
    faces_rolled: int
    overshoot: int | None
    end_reason: str
    sim_unstable: bool
    wall_seconds: float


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
OUTCOMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Outcome))
#: The column of a skipped episode's row that holds the plan's reason (not in other rows).
SKIP_COLUMN = "unreachable_reason"


class EndReason(Enum):
    """Why an episode ended: the ``end_reason`` column (its value)."""

    SUCCESS = "success"
    DROPPED = "dropped"
    SIM_UNSTABLE = "sim_unstable"
    TRUNCATED = "truncated"
    #: Skipped before running: the roll's plan rules the face pair out.
    UNREACHABLE = "unreachable"


#: The end_reason of a skipped episode.
UNREACHABLE = EndReason.UNREACHABLE.value
OUTCOME_COLUMNS: frozenset[str] = frozenset((*OUTCOMES, SKIP_COLUMN))
#: The identifying columns other than the env keywords, in row order after them.
_CELL_TAIL: tuple[str, ...] = ("faces", "max_episode_steps", "seed")
#: The columns of a row, for a grid whose cells set no other env keyword.
ROW_COLUMNS: tuple[str, ...] = ("controller", "env_id", *KWARG_COLUMNS, *_CELL_TAIL, *OUTCOMES)
END_REASONS: tuple[str, ...] = tuple(reason.value for reason in EndReason)


def row_columns(extra_kwargs: Sequence[str] = (), skips: bool = False) -> tuple[str, ...]:
    """:data:`ROW_COLUMNS` with the env keywords ``extra_kwargs`` after ``com_offset`` (and
    :data:`SKIP_COLUMN` at the end when ``skips``)."""
    extra = [name for name in extra_kwargs if name not in ROW_COLUMNS]
    at = ROW_COLUMNS.index("com_offset") + 1
    tail = (SKIP_COLUMN,) if skips else ()
    return (*ROW_COLUMNS[:at], *extra, *ROW_COLUMNS[at:], *tail)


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


@dataclass(frozen=True)
class ResultRow:
    """One episode's row, typed: which episode it is, and its :class:`Outcome`.

    Args:
        controller: The controller's name.
        env_id: The Gymnasium id.
        env_kwargs: Column -> plain (JSON-ready) value of the env keywords: those of
            :data:`KWARG_COLUMNS` (None: not passed), then the cell's others in its order.
        faces: Faces to roll.
        max_episode_steps: The time limit override (None: the registered one).
        seed: The reset seed.
        outcome: How the episode went.
        unreachable_reason: The roll plan's reason for a skipped episode, else None.
    """

    controller: str
    env_id: str
    env_kwargs: Mapping[str, Any]
    faces: int
    max_episode_steps: int | None
    seed: int
    outcome: Outcome
    unreachable_reason: str | None = field(default=None)

    @classmethod
    def of(
        cls, cell: Cell, seed: int, outcome: Outcome, unreachable_reason: str | None = None
    ) -> ResultRow:
        """The row of ``cell`` run from ``seed``."""
        return cls(
            cell.controller,
            cell.env_id,
            _cell_kwargs(cell),
            cell.faces,
            cell.max_episode_steps,
            int(seed),
            outcome,
            unreachable_reason,
        )

    def as_dict(self) -> dict[str, Any]:
        """The row as the files hold it: the columns in row order."""
        row = _identity(
            self.controller,
            self.env_id,
            self.env_kwargs,
            self.faces,
            self.max_episode_steps,
            self.seed,
        )
        row.update(dataclasses.asdict(self.outcome))
        if self.unreachable_reason is not None:
            row[SKIP_COLUMN] = self.unreachable_reason
        return row


def _cell_kwargs(cell: Cell) -> dict[str, Any]:
    kwargs = cell.kwargs
    out = {name: _plain(kwargs.get(name)) for name in KWARG_COLUMNS}
    out.update({name: _plain(v) for name, v in kwargs.items() if name not in KWARG_COLUMNS})
    return out


def _identity(
    controller: str,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    faces: int,
    max_episode_steps: int | None,
    seed: int,
) -> dict[str, Any]:
    """The identifying columns of a row, in row order."""
    row: dict[str, Any] = {"controller": controller, "env_id": env_id, **env_kwargs}
    row.update(faces=faces, max_episode_steps=max_episode_steps, seed=seed)
    return row


def json_line(row: Mapping[str, Any]) -> str:
    """A row as one JSON line (no newline)."""
    return json.dumps(row, default=repr)


def episode_key(row: Mapping[str, Any]) -> str:
    """The identity of a row's episode: its columns except :data:`OUTCOME_COLUMNS`, as JSON."""
    return json.dumps(
        {k: v for k, v in row.items() if k not in OUTCOME_COLUMNS}, sort_keys=True, default=repr
    )


def cell_key(cell: Cell, seed: int) -> str:
    """The :func:`episode_key` of (cell, seed)'s row, as it reads back from a file."""
    kwargs = _cell_kwargs(cell)
    row = _identity(
        cell.controller, cell.env_id, kwargs, cell.faces, cell.max_episode_steps, int(seed)
    )
    # Through JSON and back, so that it compares equal to the key of the row read from a file.
    return episode_key(json.loads(json_line(row)))


def skip_summary(rows: Sequence[Mapping[str, Any]]) -> str:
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
        f"skipped {total} episode(s) of {len(configs)} configuration(s) that the roll plan "
        f"rules out or no grasp holds: {by_reason}"
    )


# --- CSV cells ------------------------------------------------------------------------------
_BOOLS = {"True": True, "False": False, "true": True, "false": False}


def csv_cell(value: Any) -> Any:
    """A row value as a CSV cell: None empty, sequences as JSON."""
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return value


def csv_value(text: str) -> Any:
    """A CSV field back to the value it was written from (the inverse of :func:`csv_cell`)."""
    if text == "":
        return None
    if text in _BOOLS:
        return _BOOLS[text]
    if text.startswith("["):
        return json.loads(text)
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


# --- reading --------------------------------------------------------------------------------
class ResultsFormat(Enum):
    """How a results file is written."""

    JSONL = "jsonl"
    CSV = "csv"

    @classmethod
    def of(cls, path: Path) -> ResultsFormat:
        """The format of ``path`` by its suffix: ``.csv``, or ``.jsonl``/``.json``/``.ndjson``.

        Raises:
            ValueError: another suffix.
        """
        suffix = path.suffix.lower()
        if suffix == ".csv":
            return cls.CSV
        if suffix in (".jsonl", ".json", ".ndjson"):
            return cls.JSONL
        raise ValueError(f"results file {str(path)!r} must end in .jsonl or .csv")


def note(message: str) -> None:
    """``note: message`` on stderr (what a reader of the files is told)."""
    print(f"note: {message}", file=sys.stderr, flush=True)


def _check_row(row: Any, where: str) -> dict[str, Any]:
    if not isinstance(row, dict):
        raise ValueError(
            f"{where} is not a results row: a JSON object with the columns of "
            f"benchmarks.results.ROW_COLUMNS was expected, got {type(row).__name__}"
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
                note(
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
    """Rows of a CSV results file and the byte length of its complete part."""
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path} is not a text (CSV) results file: {exc}") from None
    keep = len(text)
    if text and not text.endswith("\n"):
        cut = text.rfind("\n") + 1
        if cut > 0:
            note(f"{path}: dropped an incomplete last line (a run cut short while writing it)")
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
        row = {k: csv_value(v) for k, v in zip(header, record, strict=True)}
        rows.append(_check_row(row, f"{path}:{number}"))
    return rows, len(text[:keep].encode("utf-8"))


def _read(path: Path, kind: ResultsFormat) -> tuple[list[dict[str, Any]], int]:
    return _read_csv(path) if kind is ResultsFormat.CSV else _read_jsonl(path)


def read_results(
    path: str | os.PathLike[str], kind: ResultsFormat | None = None
) -> list[dict[str, Any]]:
    """The rows of a results file (``kind``: by the file's suffix when None).

    Every row must have the columns of :data:`ROW_COLUMNS`; an incomplete last line (a run
    killed while writing it) is dropped with a note on stderr.

    Raises:
        ValueError: the file is missing, of another suffix, corrupt, or not a results file of
            this version; the message names the file and line.
    """
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"results file {str(file)!r} does not exist")
    return _read(file, ResultsFormat.of(file) if kind is None else kind)[0]


@dataclass(frozen=True)
class Finished:
    """What a resumed run finds in its results file (:func:`finished_rows`).

    Args:
        rows: The rows of the grid's episodes already there, first of each, in file order.
        keys: Their :func:`episode_key`.
        source: The file read; None when it does not exist yet.
        length: The byte length of its complete part (an incomplete last line excluded).
    """

    rows: list[dict[str, Any]]
    keys: frozenset[str]
    source: Path | None
    length: int


def finished_rows(source: Path, kind: ResultsFormat, wanted: Collection[str]) -> Finished:
    """The rows of ``source`` to keep when resuming a grid whose episodes' keys are ``wanted``.

    Raises:
        ValueError: the file is corrupt, or holds an episode not in ``wanted`` (another grid).
    """
    if not source.exists():
        return Finished([], frozenset(), None, 0)
    if not source.is_file():
        raise ValueError(f"results file {str(source)!r} is not a file")
    rows, length = _read(source, kind)
    kept: list[dict[str, Any]] = []
    keys: set[str] = set()
    foreign: list[dict[str, Any]] = []
    for row in rows:
        key = episode_key(row)
        if key not in wanted:
            foreign.append(row)
        elif key not in keys:
            keys.add(key)
            kept.append(row)
    if foreign:
        first = foreign[0]
        raise ValueError(
            f"{source} holds {len(foreign)} episode(s) that are not in this grid (first: "
            f"{first['controller']} {first.get('prism')} seed {first['seed']}); resume with the "
            "grid options that wrote it, or write to another file"
        )
    if len(kept) < len(rows):
        note(f"{source}: {len(rows) - len(kept)} duplicate row(s) ignored")
    return Finished(kept, frozenset(keys), source, length)


# --- writing --------------------------------------------------------------------------------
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


class ResultsWriter:
    """Appends rows to the open results files of a run (:func:`open_results` makes one).

    Args:
        jsonl: The open JSON-lines file, or None.
        csv_file: The open CSV file (its header written), or None.
        columns: The CSV columns.
    """

    def __init__(
        self, jsonl: IO[str] | None, csv_file: IO[str] | None, columns: Sequence[str]
    ) -> None:
        self.columns = tuple(columns)
        self._json = jsonl
        self._csv = csv_file
        self._csv_rows = (
            None
            if csv_file is None
            else csv.DictWriter(csv_file, fieldnames=self.columns, extrasaction="ignore")
        )

    def write_header(self) -> None:
        """The CSV header."""
        if self._csv_rows is not None:
            self._csv_rows.writeheader()

    def write(self, row: Mapping[str, Any], sync: bool = True) -> None:
        """Append ``row`` to each file; flushed and fsynced unless ``sync`` is False."""
        if self._json is not None:
            self._json.write(json_line(row) + "\n")
        if self._csv_rows is not None:
            self._csv_rows.writerow({k: csv_cell(row.get(k)) for k in self.columns})
        if sync:
            self.sync()

    def sync(self) -> None:
        """Flush and fsync each file."""
        for handle in (self._json, self._csv):
            if handle is not None:
                _sync(handle)


@contextmanager
def open_results(
    jsonl: Path | None,
    csv_path: Path | None,
    columns: Sequence[str],
    previous: Sequence[Mapping[str, Any]] = (),
    continue_at: int | None = None,
) -> Iterator[ResultsWriter]:
    """The results files of a run, open for appending rows (closed on leaving the block).

    Opening writes the rows already finished (``previous``): the JSON-lines file is continued
    after its first ``continue_at`` bytes (it holds ``previous``; an incomplete last line is
    cut off), or, when ``continue_at`` is None, written afresh; the CSV is always written
    afresh (header ``columns``, :func:`row_columns`). Each file is synced once opened.

    Args:
        jsonl: The JSON-lines file, or None.
        csv_path: The CSV file, or None.
        columns: The CSV header.
        previous: Rows already finished, written first.
        continue_at: Continue ``jsonl`` after this many bytes; None writes it afresh.
    """
    with ExitStack() as stack:
        json_handle = csv_handle = None
        if jsonl is not None:
            jsonl.parent.mkdir(parents=True, exist_ok=True)
            if continue_at is not None:
                os.truncate(jsonl, continue_at)  # drop an incomplete last line
                json_handle = stack.enter_context(open(jsonl, "a", encoding="utf-8"))
                if continue_at and not _ends_with_newline(jsonl):
                    json_handle.write("\n")  # a complete last row that lost only its newline
            else:
                json_handle = stack.enter_context(open(jsonl, "w", encoding="utf-8"))
                for row in previous:  # resuming from the CSV: the JSON lines mirror it
                    json_handle.write(json_line(row) + "\n")
            _sync(json_handle)
            _sync_dir(jsonl)
        if csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            csv_handle = stack.enter_context(open(csv_path, "w", encoding="utf-8", newline=""))
            rewrite = ResultsWriter(None, csv_handle, columns)
            rewrite.write_header()
            for row in previous:
                rewrite.write(row, sync=False)
            _sync(csv_handle)
            _sync_dir(csv_path)
        yield ResultsWriter(json_handle, csv_handle, columns)
