"""The generalization preset, and how grids skip and count the pairs the roll plan rules out."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from benchmarks.cli import main
from benchmarks.evaluate import run_grid
from benchmarks.grid import GENERALIZATION_NOISE, Cell, Grid, generalization_grid, preset_grid
from benchmarks.report import success_table
from benchmarks.results import SKIP_COLUMN, UNREACHABLE, read_results
from palm_roll_env.prism_family import prism_by_name


def test_the_preset_rolls_family_prisms_to_their_next_resting_faces_both_ways() -> None:
    grid = generalization_grid(family_seed=7, family_size=3)
    assert {c.env_id for c in grid.cells} == {"PalmRoll-v0"}
    prisms = {c.kwargs["prism"] for c in grid.cells}
    assert prisms == {"family:7:0", "family:7:1", "family:7:2"}
    assert {c.kwargs["vision_noise_std"] for c in grid.cells} == set(GENERALIZATION_NOISE)
    assert {c.kwargs["roll_direction"] for c in grid.cells} == {"forward", "backward"}
    for name in prisms:
        prism = prism_by_name(name)
        cells = [c for c in grid.cells if c.kwargs["prism"] == name]
        assert len(cells) <= 12
        initial = min(f for f in range(prism.n_faces) if prism.is_stable(f))
        for cell in cells:
            kwargs = cell.kwargs
            assert kwargs["initial_face"] == initial
            assert kwargs["target_face"] != initial and prism.is_stable(kwargs["target_face"])
            # The faces column counts hull edges, negative toward the wrist.
            step = 1 if kwargs["roll_direction"] == "forward" else -1
            assert cell.faces * step > 0
            assert (initial + cell.faces) % prism.n_faces == kwargs["target_face"]


def test_the_preset_takes_a_family_seed_and_size_and_other_presets_do_not() -> None:
    grid = preset_grid("generalization", family_seed=3, family_size=2)
    assert {c.kwargs["prism"] for c in grid.cells} == {"family:3:0", "family:3:1"}
    assert grid.controllers() == ("expert",)
    with pytest.raises(ValueError, match="does not take family_seed"):
        preset_grid("palm", family_seed=3)


def test_the_palm_and_comparison_grids_have_no_pair_the_plan_rules_out() -> None:
    for name in ("palm", "comparison"):
        assert [c for c in preset_grid(name).cells if c.refusal() is not None] == []


def test_a_backward_cells_faces_are_negative() -> None:
    cell = Cell.make(
        "naive", prism="cube", initial_face=0, target_face=3, roll_direction="backward"
    )
    assert cell.faces == -1
    assert Cell.make("naive", prism="cube", initial_face=0, target_face=3).faces == 3


def _mixed_grid() -> Grid:
    cells = (
        Cell.make("naive", prism="cube", target_face=1, max_episode_steps=3),
        # The trapezoid on its wide base tips only at 57.3 deg, beyond atan(1.5).
        Cell.make("naive", prism="trapezoid", initial_face=0, target_face=2, max_episode_steps=3),
    )
    return Grid(cells, (0, 1))


def test_run_grid_skips_unreachable_pairs_writes_their_reason_and_counts_them(
    tmp_path: Path,
) -> None:
    path = tmp_path / "r.jsonl"
    stream = io.StringIO()
    rows = run_grid(_mixed_grid(), jsonl=path, csv_path=tmp_path / "r.csv", progress=stream)
    skipped = [r for r in rows if r["end_reason"] == UNREACHABLE]
    assert len(skipped) == 2 and {r["prism"] for r in skipped} == {"trapezoid"}
    assert all(r[SKIP_COLUMN] == "beyond_friction" and r["steps"] == 0 for r in skipped)
    assert all(SKIP_COLUMN not in r for r in rows if r not in skipped)
    assert "skipped 2 episode(s) of 1 configuration(s)" in stream.getvalue()
    assert "beyond_friction 2" in stream.getvalue()
    table = success_table(read_results(path))
    assert "trapezoid" not in table.split("**all**")[0]
    assert "/2 (" in table  # the two cube episodes only
    assert "beyond_friction 2" in table
    # The CSV round-trips the reason too.
    assert sum(r.get(SKIP_COLUMN) == "beyond_friction" for r in read_results(tmp_path / "r.csv"))
    # Resuming runs nothing more: the skipped rows are part of the results.
    again = run_grid(_mixed_grid(), jsonl=path, progress=None, resume=True)
    assert len(again) == 4
    assert len(path.read_text().splitlines()) == 4


def test_a_family_prism_round_trips_through_the_results_file(tmp_path: Path) -> None:
    prism = prism_by_name("family:2:0")
    face = min(f for f in range(prism.n_faces) if prism.is_stable(f))
    cell = Cell.make(
        "naive", prism="family:2:0", initial_face=face, target_face=face, max_episode_steps=2
    )
    path = tmp_path / "f.jsonl"
    run_grid(Grid((cell,), (0,)), jsonl=path, progress=None)
    row = json.loads(path.read_text().splitlines()[0])
    assert row["prism"] == "family:2:0"
    assert prism_by_name(row["prism"]) == prism
    assert len(run_grid(Grid((cell,), (0,)), jsonl=path, progress=None, resume=True)) == 1


def test_the_cli_takes_the_family_options_only_with_the_generalization_preset(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["evaluate", "--preset", "palm", "--family-seed", "3"]) == 2
    assert "--preset generalization" in capsys.readouterr().err


def test_the_catalogue_faces_preset_rolls_every_prism_from_every_face_it_rests_on() -> None:
    grid = preset_grid("catalogue-faces", seeds=1)
    for name in {c.kwargs["prism"] for c in grid.cells}:
        prism = prism_by_name(name)
        pairs = {
            (c.kwargs["initial_face"], c.kwargs["target_face"])
            for c in grid.cells
            if c.kwargs["prism"] == name
        }
        expected = {
            (i, (i + k) % prism.n_faces)
            for i in range(prism.n_faces)
            for k in (1, 2, 3)
            if k < prism.n_faces and prism.is_stable(i) and prism.is_stable((i + k) % prism.n_faces)
        }
        assert pairs == expected
    assert {c.kwargs["prism"] for c in grid.cells} >= {"cube", "star", "trapezoid"}


@pytest.mark.parametrize(
    ("argv", "seeds"),
    [
        (["--preset", "catalogue-faces"], (0, 1, 2, 3)),
        (["--preset", "palm"], tuple(range(10))),
        (["--preset", "catalogue-faces", "--seeds", "2", "--first-seed", "7"], (7, 8)),
        (["--prisms", "cube"], tuple(range(5))),
    ],
)
def test_the_cli_runs_a_preset_on_its_own_seeds_unless_seeds_are_given(
    argv: list[str], seeds: tuple[int, ...]
) -> None:
    from benchmarks.cli import _build_parser, _grid

    args = _build_parser().parse_args(["evaluate", *argv])
    assert _grid(args).seeds == seeds


def test_the_cli_refuses_a_first_seed_for_a_preset_without_a_seed_count(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["evaluate", "--preset", "palm", "--first-seed", "3"]) == 2
    assert "--first-seed with a preset needs --seeds N" in capsys.readouterr().err
