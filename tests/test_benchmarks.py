"""The benchmark machinery: grids, result rows, the results files, the table, Fig. 7, the CLI.

The episodes here are short (a step limit of a few seconds of simulation at most); the tests
check the plumbing and reproducibility, not the controllers' success rates.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from benchmarks import cli
from benchmarks.evaluate import run_episode, run_grid
from benchmarks.fig7 import FIG7_CASES, fig7
from benchmarks.grid import (
    PALM_CASES,
    PALM_MASSES,
    Cell,
    Grid,
    palm_grid,
    prepare_controllers,
    product_grid,
)
from benchmarks.registry import (
    CONTROLLERS,
    ControllerUnavailableError,
    calibrated_epsilon,
    register_controller,
)
from benchmarks.report import success_table
from benchmarks.results import END_REASONS, ROW_COLUMNS, read_results
from palm_roll_env.catalogue import get_prism

ROOT = Path(__file__).resolve().parents[1]
#: Episode step limit of the tests (1.5 s of simulation).
STEPS = 150


def _tiny_grid() -> Grid:
    """One configuration (cube, one face), expert and naive, two seeds."""
    return product_grid(["expert", "naive"], faces=[1], seeds=2, max_episode_steps=STEPS)


def _without_wall(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    keep = [{k: v for k, v in row.items() if k != "wall_seconds"} for row in rows]
    return sorted(keep, key=lambda row: (row["controller"], row["seed"]))


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict[str, Any]], Any]:
    out = tmp_path_factory.mktemp("serial")
    rows = run_grid(_tiny_grid(), 1, jsonl=out / "r.jsonl", csv_path=out / "r.csv", progress=None)
    return rows, out


def test_grid_is_the_cartesian_product_of_its_axes() -> None:
    grid = product_grid(
        ["expert", "naive"], prisms=["cube", "star"], faces=[1, 2], masses=[0.1, 1.0], seeds=3
    )
    assert len(grid.cells) == 2 * 2 * 2 * 2
    assert len(grid) == 16 * 3
    assert grid.seeds == (0, 1, 2)
    assert grid.controllers() == ("expert", "naive")
    star = next(c for c in grid.cells if c.kwargs["prism"] == "star" and c.faces == 2)
    assert star.kwargs["target_face"] == 2
    assert star.kwargs["initial_face"] == 0
    assert "friction" not in star.kwargs  # None keeps the prism's own


def test_palm_preset_holds_the_paper_cases_at_every_mass() -> None:
    grid = palm_grid(["expert", "naive"], seeds=2)
    assert len(grid.cells) == len(PALM_CASES) * len(PALM_MASSES) * 2
    configs = {
        (c.kwargs["prism"], c.faces, c.kwargs["mass"], c.kwargs["friction"]) for c in grid.cells
    }
    assert ("cube", 3, 0.1, 1.5) in configs
    assert ("star", 2, 1.0, 1.5) in configs
    assert ("cube_offset_com", 2, 0.5, 1.5) in configs
    assert ("cube", 2, 1.0, 1.0) in configs
    assert all(c.kwargs["vision_noise_std"] == 0.0 for c in grid.cells)
    assert all(c.env_id == "PalmRoll-v0" for c in grid.cells)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"controllers": ["bogus"]}, "controller 'bogus' is unknown"),
        ({"prisms": ["ball"]}, "prism 'ball' is unknown"),
        ({"faces": [4]}, "give 1 to 3"),
        ({"masses": [-0.1]}, "give numbers > 0"),
        ({"noise": [-1.0]}, ">= 0"),
        ({"seeds": 0}, "seeds=0"),
    ],
)
def test_grid_rejects_bad_axes_with_a_value_error(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        product_grid(**kwargs)


def test_registering_a_controller_twice_is_refused() -> None:
    with pytest.raises(ValueError, match="already registered"):
        register_controller("expert", CONTROLLERS["expert"].factory)


def test_calibrated_expert_says_clearly_when_calibration_is_missing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calibrated_epsilon.cache_clear()
    monkeypatch.setitem(sys.modules, "benchmarks.epsilon_loop", None)
    try:
        with pytest.raises(ControllerUnavailableError, match="calibrate_epsilon"):
            calibrated_epsilon(get_prism("cube"))
    finally:
        calibrated_epsilon.cache_clear()


def test_rows_have_the_documented_columns(serial_run: tuple[list[dict[str, Any]], Any]) -> None:
    rows, _ = serial_run
    assert len(rows) == 4
    for row in rows:
        assert tuple(row) == ROW_COLUMNS
        assert row["end_reason"] in END_REASONS
        assert row["success"] == (row["end_reason"] == "success")
        assert (row["time_to_success"] is None) != row["success"]
        assert row["overshoot"] == row["faces_rolled"] - row["faces"]
        assert 1 <= row["steps"] <= STEPS
        assert row["prism"] == "cube" and row["target_face"] == 1
    assert {row["controller"] for row in rows} == {"expert", "naive"}


def test_results_files_hold_every_row(serial_run: tuple[list[dict[str, Any]], Any]) -> None:
    rows, out = serial_run
    from_jsonl = read_results(out / "r.jsonl")
    from_csv = read_results(out / "r.csv")
    assert from_jsonl == rows
    assert _without_wall(from_csv) == _without_wall(rows)


def test_the_same_seed_gives_the_same_row() -> None:
    cell = Cell.make("expert", prism="cube", target_face=2, max_episode_steps=STEPS)
    first = run_episode(cell, 3)
    again = run_episode(cell, 3)
    first.pop("wall_seconds")
    again.pop("wall_seconds")
    assert first == again


def test_two_workers_give_the_rows_of_one(
    serial_run: tuple[list[dict[str, Any]], Any], tmp_path: Path
) -> None:
    rows, _ = serial_run
    stream = io.StringIO()
    parallel = run_grid(_tiny_grid(), 2, jsonl=tmp_path / "p.jsonl", progress=stream)
    assert _without_wall(parallel) == _without_wall(rows)
    assert len(read_results(tmp_path / "p.jsonl")) == 4
    assert "4/4 episodes" in stream.getvalue()


def test_report_puts_controllers_side_by_side(
    serial_run: tuple[list[dict[str, Any]], Any],
) -> None:
    rows, out = serial_run
    table = success_table(rows)
    lines = table.strip().splitlines()
    assert lines[0].startswith("| prism | faces |")
    assert lines[0].endswith("| expert | naive |")
    assert len(lines) == 2 + 1 + 1  # header, rule, one configuration, totals
    assert lines[2].startswith("| cube | 1 |")
    assert success_table(read_results(out / "r.csv")) == table


def test_report_rejects_an_unknown_file_type(tmp_path: Path) -> None:
    path = tmp_path / "r.txt"
    path.write_text("{}\n")
    with pytest.raises(ValueError, match=r"\.jsonl or \.csv"):
        read_results(path)


def test_cli_evaluate_then_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results.jsonl"
    argv = ["evaluate", "--controllers", "naive", "--faces", "1", "--seeds", "2"]
    argv += ["--max-steps", str(STEPS), "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert "| naive |" in printed
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 2
    assert cli.main(["report", "--results", str(out)]) == 0
    assert capsys.readouterr().out == printed


def test_cli_preset_cannot_be_combined_with_axes(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["evaluate", "--preset", "palm", "--prisms", "cube"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--preset palm fixes the grid" in err


def test_cli_bad_option_exits_non_zero_with_one_line() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.cli", "evaluate", "--seeds", "-1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode != 0
    assert done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "--seeds" in lines[0] and "Traceback" not in done.stderr


def test_fig7_writes_a_png_and_returns_the_traces(tmp_path: Path) -> None:
    path = tmp_path / "fig7.png"
    traces = fig7(path, max_episode_steps=40)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [t.case for t in traces] == list(FIG7_CASES)
    for trace in traces:
        assert len(trace.time) == len(trace.tilt_deg) == trace.row["steps"] + 1
        assert trace.time[0] == 0.0
        assert max(trace.tilt_deg) > 1.0  # the palm tilts, in degrees
    assert [(t.row["prism"], t.row["mass"]) for t in traces] == [
        ("cube", 1.0),
        ("cube", 0.1),
        ("cube_offset_com", 1.0),
    ]


def test_product_grid_gives_every_cell_the_extra_env_keywords() -> None:
    grid = product_grid(
        ["expert"], prisms=["cube", "star"], env_kwargs={"rough_faces": 0.001, "end_tilt": 0.05}
    )
    assert len(grid.cells) == 2
    for cell in grid.cells:
        assert cell.kwargs["rough_faces"] == 0.001 and cell.kwargs["end_tilt"] == 0.05
    assert {"rough_faces", "end_tilt"} <= set(grid.kwarg_names())


def test_product_grid_refuses_extra_env_keywords_its_axes_set() -> None:
    with pytest.raises(ValueError, match="mass"):
        product_grid(["expert"], env_kwargs={"mass": 1.0})


@pytest.mark.parametrize(
    ("cells", "seeds", "workers"), [(1, 1, 2), (2, 24, 2), (5, 7, 3), (3, 40, 4)]
)
def test_the_pool_batches_cover_the_tasks_in_order_one_cell_each_ending_in_single_episodes(
    cells: int, seeds: int, workers: int
) -> None:
    from benchmarks.evaluate import _batches

    masses = [0.1 * (i + 1) for i in range(cells)]
    grid = product_grid(["naive"], faces=[1], masses=masses, seeds=seeds)
    tasks = grid.episodes()
    batches = _batches(tasks, workers)
    assert [task for batch in batches for task in batch] == tasks
    assert all(len({cell for cell, _ in batch}) == 1 for batch in batches)
    # Guided: no batch holds more than the tasks left over 2 x workers (rounded up), so the
    # last ones are single episodes and the workers finish within about one episode.
    left = len(tasks)
    for batch in batches:
        assert 1 <= len(batch) <= -(-left // (2 * workers))
        left -= len(batch)
    assert len(batches[-1]) == 1


def test_controllers_are_prepared_once_per_distinct_cell(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[Any] = []
    monkeypatch.setitem(CONTROLLERS, "recorder", CONTROLLERS["naive"])
    register_controller("recorder", CONTROLLERS["naive"].factory, replace=True, prepare=seen.append)
    grid = product_grid(["recorder", "naive"], faces=[1, 2], seeds=3)
    prepare_controllers(cell for cell, _ in grid.episodes())
    assert seen == [cell.prior() for cell in grid.cells if cell.controller == "recorder"]


def test_preparing_the_calibrated_expert_calibrates_the_prior_its_env_will_ask_for(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import benchmarks.registry as registry
    from benchmarks.evaluate import make_env
    from palm_roll_env import Randomization

    asked: list[Any] = []
    monkeypatch.setattr(registry, "calibrated_epsilon", lambda prism: asked.append(prism))
    cells = [
        Cell.make("expert-calibrated", prism="cube", target_face=1),
        Cell.make("expert-calibrated", prism="cube", mass=0.3, friction=1.0, target_face=1),
        Cell.make(
            "expert-calibrated",
            prism="trapezoid",
            initial_face=1,
            target_face=3,
            com_offset=(0.0, 0.002, 0.0),
            prior_mass=0.2,
        ),
        Cell.make("expert-calibrated", prism="cube", randomize=Randomization(mass=(0.1, 0.2))),
        Cell.make("expert-calibrated", prism="cube", mass=-1.0),
    ]
    prepare_controllers(cells)
    expected = []
    for cell in cells[:3]:
        env = make_env(cell)
        expected.append(env.unwrapped.prior.prism)  # type: ignore[attr-defined]
        env.close()
    assert asked == expected  # not the randomised cell, nor the one the env refuses


def test_the_default_experts_need_no_offline_calibration(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import benchmarks.registry as registry

    asked: list[Any] = []
    monkeypatch.setattr(registry, "calibrated_epsilon", lambda prism: asked.append(prism))
    cell = Cell.make(
        "expert-grasp", "GraspRoll-v0", prism="star", mass=1.0, rough_faces=0.001, end_tilt=0.1
    )
    nocorr = Cell.make("expert-grasp-nocorr", "GraspRoll-v0", **dict(cell.kwargs))
    prepare_controllers([cell, nocorr, Cell.make("expert", prism="star")])
    assert asked == []  # they learn epsilon online
