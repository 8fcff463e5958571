"""The grasp-generalization preset (family prisms on GraspRoll-v0), and how the grid skips and
counts the prisms the full expert's grasp cannot hold."""

from __future__ import annotations

import io
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.evaluate import run_grid
from benchmarks.grid import (
    GENERALIZATION_NOISE,
    Cell,
    Grid,
    grasp_generalization_grid,
    preset_grid,
)
from benchmarks.registry import CONTROLLERS, NO_GRASP, grasp_refusal, register_controller
from benchmarks.report import success_table
from benchmarks.results import SKIP_COLUMN, UNREACHABLE, read_results
from controllers.expert_policy import ExpertPolicy, Phase
from controllers.grasp import NoGraspError, landing_face, table_grasp
from palm_roll_env.prism_family import prism_by_name

#: A family prism whose only opposing faces lie along the vertical on the table (found by
#: :func:`controllers.grasp.table_grasp`; the expert's ``YAW`` raises NoGraspError on it).
NO_GRASP_PRISM = "family:0:2"


def _lowest_resting_face(name: str) -> int:
    prism = prism_by_name(name)
    return min(f for f in range(prism.n_faces) if prism.is_stable(f))


def test_the_preset_aims_each_family_prism_at_the_resting_faces_after_the_one_that_lands() -> None:
    grid = grasp_generalization_grid(family_seed=794260, family_size=4)
    assert {c.env_id for c in grid.cells} == {"GraspRoll-v0"}
    assert grid.controllers() == ("expert-grasp",)
    assert {c.kwargs["vision_noise_std"] for c in grid.cells} == set(GENERALIZATION_NOISE)
    assert all("roll_direction" not in c.kwargs for c in grid.cells)
    prisms = {c.kwargs["prism"] for c in grid.cells}
    assert prisms == {f"family:794260:{i}" for i in range(4)}
    for name in prisms:
        prism = prism_by_name(name)
        initial = _lowest_resting_face(name)
        landing = landing_face(prism, initial)
        cells = [c for c in grid.cells if c.kwargs["prism"] == name]
        assert {c.kwargs["initial_face"] for c in cells} == {initial}
        # The 1st, 2nd and 3rd face after the landing face that the prism rests on.
        after = [(landing + k) % prism.n_faces for k in range(1, prism.n_faces)]
        expected = [f for f in after if prism.is_stable(f)][:3]
        targets = [c.kwargs["target_face"] for c in cells if c.kwargs["vision_noise_std"] == 0]
        assert targets == expected


def test_the_landing_face_is_the_one_on_top_on_the_table() -> None:
    cube = prism_by_name("cube")
    assert [landing_face(cube, f) for f in range(4)] == [2, 3, 0, 1]
    assert table_grasp(cube, 0).faces == (3, 1)
    with pytest.raises(ValueError, match="table_face=4 is not a face"):
        landing_face(cube, 4)


@pytest.mark.parametrize("name", ["cube", "star", "family:2026:1"])
def test_the_table_grasp_is_the_one_the_expert_plans_at_the_end_of_its_yaw(name: str) -> None:
    face = _lowest_resting_face(name)
    env = gym.make("GraspRoll-v0", prism=name, initial_face=face, target_face=face)
    obs, _ = env.reset(seed=0)
    policy = ExpertPolicy(env)
    while policy.phase() in (None, Phase.YAW):
        action, _ = policy.predict(obs, episode_start=np.array([policy.phase() is None]))
        obs, *_ = env.step(action)
    episode = policy.episode(0)
    assert episode is not None and episode.plan is not None
    assert episode.plan.faces == table_grasp(prism_by_name(name), face).faces
    env.close()


def test_a_prism_no_grasp_holds_is_skipped_for_the_grasping_expert_only() -> None:
    face = _lowest_resting_face(NO_GRASP_PRISM)
    with pytest.raises(NoGraspError, match="not across the hand"):
        table_grasp(prism_by_name(NO_GRASP_PRISM), face)
    kwargs = {"prism": NO_GRASP_PRISM, "initial_face": face, "target_face": face}
    assert Cell.make("expert-grasp", "GraspRoll-v0", **kwargs).skip_reason() == NO_GRASP
    assert Cell.make("expert-grasp-nocorr", "GraspRoll-v0", **kwargs).skip_reason() == NO_GRASP
    # On the palm there is nothing to grasp; the palm expert never grasps.
    assert Cell.make("expert-grasp", "PalmRoll-v0", **kwargs).skip_reason() is None
    assert Cell.make("expert", "GraspRoll-v0", **kwargs).skip_reason() is None
    # A pair the roll's plan rules out keeps the plan's reason.
    trapezoid = Cell.make("naive", prism="trapezoid", initial_face=0, target_face=2)
    assert trapezoid.skip_reason() == "beyond_friction"


def test_a_registered_variant_of_the_full_expert_skips_what_its_grasp_refuses(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(CONTROLLERS, "variant", CONTROLLERS["expert-grasp"])
    face = _lowest_resting_face(NO_GRASP_PRISM)
    kwargs = {"prism": NO_GRASP_PRISM, "initial_face": face, "target_face": face}
    factory = CONTROLLERS["expert-grasp"].factory
    register_controller("variant", factory, replace=True)
    assert Cell.make("variant", "GraspRoll-v0", **kwargs).skip_reason() is None
    register_controller("variant", factory, replace=True, refuses=grasp_refusal)
    assert Cell.make("variant", "GraspRoll-v0", **kwargs).skip_reason() == NO_GRASP


def test_run_grid_skips_a_prism_no_grasp_holds_and_counts_it_by_its_reason(
    tmp_path: Path,
) -> None:
    face = _lowest_resting_face(NO_GRASP_PRISM)
    cells = (
        Cell.make(
            "expert-grasp",
            "GraspRoll-v0",
            max_episode_steps=3,
            prism=NO_GRASP_PRISM,
            initial_face=face,
            target_face=face,
        ),
        Cell.make("expert-grasp", "GraspRoll-v0", max_episode_steps=3, target_face=1),
    )
    path = tmp_path / "r.jsonl"
    stream = io.StringIO()
    rows = run_grid(Grid(cells, (0, 1)), jsonl=path, progress=stream)
    skipped = [r for r in rows if r["end_reason"] == UNREACHABLE]
    assert len(rows) == 4 and len(skipped) == 2
    assert {r["prism"] for r in skipped} == {NO_GRASP_PRISM}
    assert all(r[SKIP_COLUMN] == NO_GRASP and r["steps"] == 0 for r in skipped)
    assert all(r["steps"] == 3 for r in rows if r not in skipped)  # the cube ran
    assert f"{NO_GRASP} 2" in stream.getvalue()
    table = success_table(read_results(path))
    assert f"{NO_GRASP} 2" in table
    assert NO_GRASP_PRISM not in table.split("**all**")[0]


def test_the_cli_takes_the_family_options_with_the_grasp_preset(
    capsys: pytest.CaptureFixture[str],
) -> None:
    grid = preset_grid("grasp-generalization", family_seed=0, family_size=3)
    skipped = {c.kwargs["prism"] for c in grid.cells if c.skip_reason() == NO_GRASP}
    assert skipped == {NO_GRASP_PRISM}
    assert main(["evaluate", "--preset", "catalogue-faces", "--family-size", "3"]) == 2
    assert "--preset generalization or grasp-generalization" in capsys.readouterr().err
