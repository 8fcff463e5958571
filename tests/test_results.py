"""The results format: the shipped results files read back as they were written."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from benchmarks.grid import Cell
from benchmarks.results import (
    ROW_COLUMNS,
    Outcome,
    ResultRow,
    ResultsFormat,
    cell_key,
    episode_key,
    open_results,
    read_results,
    row_columns,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "docs" / "results").glob("*.csv"))


def _outcome(**changes: object) -> Outcome:
    values: dict[str, object] = {
        "success": True,
        "steps": 12,
        "time_to_success": 0.5,
        "final_face": 2,
        "faces_rolled": 2,
        "overshoot": 0,
        "end_reason": "success",
        "sim_unstable": False,
        "wall_seconds": 0.25,
    }
    values.update(changes)
    return Outcome(**values)  # type: ignore[arg-type]


def test_the_shipped_results_files_are_there() -> None:
    assert len(SHIPPED) >= 6, SHIPPED


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_a_shipped_csv_reads_to_typed_rows_that_write_back_to_the_same_bytes(
    path: Path, tmp_path: Path
) -> None:
    rows = read_results(path)
    text = path.read_text(encoding="utf-8")
    header = next(csv.reader(io.StringIO(text)))
    assert len(rows) == text.count("\n") - 1
    for row in rows:
        assert list(row) == header
        assert isinstance(row["success"], bool) and isinstance(row["seed"], int)
        assert row["prism"] is None or isinstance(row["prism"], str)
    copy = tmp_path / path.name
    with open_results(None, copy, header) as out:
        for row in rows:
            out.write(row, sync=False)
    assert copy.read_bytes() == path.read_bytes()


def test_a_row_goes_through_json_lines_and_csv_unchanged(tmp_path: Path) -> None:
    cell = Cell.make("expert", prism="cube", target_face=2, mass=0.5, com_offset=(0.0, 0.01, 0.0))
    row = ResultRow.of(cell, 3, _outcome(time_to_success=None, overshoot=None)).as_dict()
    assert tuple(row) == ROW_COLUMNS
    jsonl, csv_path = tmp_path / "r.jsonl", tmp_path / "r.csv"
    with open_results(jsonl, csv_path, row_columns()) as out:
        out.write(row)
    assert read_results(jsonl) == [row]
    assert read_results(csv_path) == [row]
    assert episode_key(row) == cell_key(cell, 3)


def test_a_cells_other_env_keywords_come_after_com_offset() -> None:
    cell = Cell.make("expert", prism="cube", rough_faces=0.001)
    row = ResultRow.of(cell, 0, _outcome()).as_dict()
    assert tuple(row) == row_columns(["rough_faces"])
    assert row["rough_faces"] == 0.001 and row["mass"] is None


def test_a_skipped_row_carries_the_plans_reason_last() -> None:
    row = ResultRow.of(Cell.make("expert"), 0, _outcome(), "beyond_friction").as_dict()
    assert list(row)[-1] == "unreachable_reason"
    assert tuple(row) == row_columns(skips=True)


def test_a_file_of_another_suffix_is_refused_naming_the_allowed_ones(tmp_path: Path) -> None:
    path = tmp_path / "r.txt"
    path.write_text(json.dumps({"controller": "expert", "success": True}) + "\n")
    with pytest.raises(ValueError, match=r"\.jsonl or \.csv"):
        read_results(path)
    with pytest.raises(ValueError, match="lacks the columns"):
        read_results(path, ResultsFormat.JSONL)
