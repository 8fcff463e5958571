"""RL baselines, Minari recording, the demo and the Ray backend (benchmarks.train and friends)."""

from __future__ import annotations

import csv
import json
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from benchmarks import baselines
from benchmarks.evaluate import run_episode, run_grid
from benchmarks.grid import Cell, product_grid
from benchmarks.registry import (
    CONTROLLERS,
    ControllerUnavailableError,
    check_controller,
    controller_env_kwargs,
)
from benchmarks.results import END_REASONS
from benchmarks.rl_config import RLConfig, get_config
from benchmarks.train import CURVE_COLUMNS, EVAL_COLUMNS, train

#: A short time limit keeps the tiny runs' episodes (and so their curves) short.
SHORT = {"prism": "cube", "initial_face": 0, "target_face": 2, "max_episode_steps": 64}
CUBE = {"prism": "cube", "initial_face": 0, "target_face": 2}


@pytest.fixture
def temporary_controllers() -> Iterator[list[str]]:
    """Names registered by a test; removed from CONTROLLERS afterwards."""
    names: list[str] = []
    yield names
    for name in names:
        CONTROLLERS.pop(name, None)


def _tiny(algo: str) -> RLConfig:
    if algo == "ppo":
        return RLConfig(
            n_envs=1,
            hyperparameters={
                "n_steps": 128,
                "batch_size": 64,
                "n_epochs": 1,
                "policy_kwargs": {"net_arch": [16]},
            },
        )
    return RLConfig(
        n_envs=1,
        hyperparameters={
            "learning_starts": 32,
            "batch_size": 32,
            "buffer_size": 1_000,
            "policy_kwargs": {"net_arch": [16]},
        },
    )


# --- config ---------------------------------------------------------------------------------
def test_configs_are_data_and_copies() -> None:
    config = get_config("PPO", "palm_roll_env:PalmRoll-v0")
    assert config.hyperparameters["gamma"] == 0.999
    config.hyperparameters["gamma"] = 0.5
    assert get_config("ppo", "PalmRoll-v0").hyperparameters["gamma"] == 0.999
    json.dumps(get_config("sac", "GraspRoll-v0").as_dict())
    with pytest.raises(ValueError, match="unknown"):
        get_config("dqn", "PalmRoll-v0")
    with pytest.raises(ValueError, match="no ppo config"):
        get_config("ppo", "CartPole-v1")
    assert get_config("ppo", "PalmRoll-v0").hyperparameters["use_sde"] is True
    assert get_config("sac", "PalmRoll-v0", "cycle").n_envs == 2


# --- train, then evaluate -------------------------------------------------------------------
@pytest.mark.parametrize(("algo", "steps"), [("ppo", 256), ("sac", 96)])
def test_tiny_training_saves_a_model_evaluate_loads(
    algo: str,
    steps: int,
    tmp_path: Path,
    temporary_controllers: list[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scratch = tmp_path / "tempdir"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    meta = train(
        algo,
        "PalmRoll-v0",
        SHORT,
        steps,
        seed=3,
        out_dir=tmp_path,
        config=_tiny(algo),
        eval_every=steps // 2,
        eval_episodes=1,
    )
    name = f"{algo}_palmroll"
    for suffix in (".zip", ".json", "_curve.csv", "_curve.png", "_eval.csv"):
        assert (tmp_path / f"{name}{suffix}").is_file(), suffix
    saved = json.loads((tmp_path / f"{name}.json").read_text())
    assert saved["seed"] == 3 and saved["steps"] == steps and saved["algo"] == algo
    assert saved["timesteps_done"] >= steps
    assert saved["command"].startswith(f"palm-roll-bench train --algo {algo} --env-id PalmRoll-v0")
    assert f"--steps {steps} --seed 3" in saved["command"]
    assert saved["versions"]["stable-baselines3"] and saved["torch_threads"] == 1
    assert meta["model"] == f"{name}.zip"
    assert list(scratch.glob("SB3-*")) == []  # no empty SB3-<time> log folder left behind
    with open(tmp_path / f"{name}_curve.csv", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert rows and tuple(rows[0]) == CURVE_COLUMNS
    assert all(int(r["length"]) <= 64 for r in rows)
    assert [int(r["timesteps"]) for r in rows] == sorted(int(r["timesteps"]) for r in rows)

    controller = f"{algo}-test"
    temporary_controllers.append(controller)
    baselines.register_model(controller, tmp_path / f"{name}.zip")
    check_controller(controller)
    cell = Cell.make(controller, "PalmRoll-v0", max_episode_steps=20, **CUBE)
    row = run_episode(cell, 0)
    assert row["controller"] == controller and 1 <= row["steps"] <= 20
    assert row == {**run_episode(cell, 0), "wall_seconds": row["wall_seconds"]}


CYCLE = {**CUBE, "action_mode": "cycle", "reward_type": "dense", "cycle_step_limit": 120}


@pytest.mark.parametrize(("algo", "her"), [("ppo", False), ("sac", True)])
def test_tiny_cycle_mode_training_saves_a_model_evaluate_loads(
    algo: str, her: bool, tmp_path: Path, temporary_controllers: list[str]
) -> None:
    config = _tiny(algo)
    config = RLConfig(n_envs=2, hyperparameters=config.hyperparameters)  # a SubprocVecEnv
    meta = train(
        algo,
        "PalmRoll-v0",
        CYCLE,
        64,
        seed=1,
        out_dir=tmp_path,
        config=config,
        her=her,
        eval_every=32,
        eval_episodes=1,
        progress_every=0,
    )
    assert meta["env_steps_done"] > meta["timesteps_done"] >= 64  # many env steps per cycle
    assert meta["her"] is her and ("--her" in meta["command"]) is her
    with open(tmp_path / f"{algo}_palmroll_eval.csv", encoding="utf-8") as handle:
        evals = list(csv.DictReader(handle))
    assert tuple(evals[0]) == EVAL_COLUMNS and len(evals) >= 2
    controller = f"{algo}-cycle-test"
    temporary_controllers.append(controller)
    baselines.register_model(controller, tmp_path / f"{algo}_palmroll.zip")
    assert controller_env_kwargs(controller) == {"action_mode": "cycle"}
    row = run_episode(Cell.make(controller, "PalmRoll-v0", **CUBE), 0)
    assert row["controller"] == controller and row["end_reason"] in END_REASONS


def test_bc_clones_recorded_cycle_expert_demonstrations(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, temporary_controllers: list[str]
) -> None:
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    from benchmarks.record import record_expert_dataset

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "data"))
    kwargs = {**CUBE, "action_mode": "cycle"}
    record_expert_dataset(
        "palmroll/test-cycle-v0", "PalmRoll-v0", kwargs, episodes=2, controller="expert-cycle"
    )
    meta = train(
        "bc",
        "PalmRoll-v0",
        kwargs,
        200,
        seed=0,
        out_dir=tmp_path,
        dataset_id="palmroll/test-cycle-v0",
        eval_every=100,
        eval_episodes=1,
    )
    assert meta["bc_samples"] >= 6 and "--dataset-id palmroll/test-cycle-v0" in meta["command"]
    controller = "bc-test"
    temporary_controllers.append(controller)
    baselines.register_model(controller, tmp_path / "bc_palmroll.zip")
    row = run_episode(Cell.make(controller, "PalmRoll-v0", **CUBE), 0)
    assert row["controller"] == controller and row["end_reason"] in END_REASONS


def test_train_rejects_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown"):
        train("a2c", out_dir=tmp_path)
    with pytest.raises(ValueError, match="steps"):
        train("ppo", steps=0, out_dir=tmp_path)
    with pytest.raises(ValueError, match="dataset"):
        train("bc", out_dir=tmp_path)
    with pytest.raises(ValueError, match="her"):
        train("ppo", her=True, out_dir=tmp_path)


# --- the shipped baselines ------------------------------------------------------------------
def test_baselines_are_registered_and_check_for_their_files(tmp_path: Path) -> None:
    assert {"ppo", "sac", "bc"} <= set(CONTROLLERS)
    try:
        baselines.register_baselines(tmp_path)  # an empty folder: no model files
        for name in ("ppo", "sac", "bc"):
            with pytest.raises(ControllerUnavailableError, match="missing"):
                check_controller(name)
        (tmp_path / "ppo_palmroll.zip").write_text("version https://git-lfs.github.com/spec/v1\n")
        with pytest.raises(ControllerUnavailableError, match="not a model archive"):
            check_controller("ppo")
    finally:
        baselines.register_baselines()


@pytest.mark.parametrize("name", ["ppo", "sac", "bc"])
def test_shipped_baseline_runs_an_episode(name: str) -> None:
    if not baselines.model_path(name).is_file():
        pytest.skip(f"{baselines.model_path(name)} is not shipped in this checkout")
    check_controller(name)
    meta = json.loads(baselines.model_path(name).with_suffix(".json").read_text())
    assert meta["algo"] == name and "command" in meta
    assert all(meta["env_kwargs"].get(k, v) == v for k, v in CUBE.items())
    row = run_episode(Cell.make(name, "PalmRoll-v0", max_episode_steps=50, **CUBE), 0)
    assert row["steps"] <= 50 and row["end_reason"] in ("success", "dropped", "truncated")


def test_a_model_refuses_other_spaces(tmp_path: Path, temporary_controllers: list[str]) -> None:
    train("ppo", "PalmRoll-v0", SHORT, 128, seed=0, out_dir=tmp_path, config=_tiny("ppo"))
    temporary_controllers.append("ppo-spaces")
    baselines.register_model("ppo-spaces", tmp_path / "ppo_palmroll.zip")
    cell = Cell.make("ppo-spaces", "PalmRoll-v0", action_mode="full", **CUBE)
    with pytest.raises(ValueError, match="trained on actions"):
        run_episode(cell, 0)


# --- Minari ---------------------------------------------------------------------------------
def test_recorded_dataset_loads_and_replays(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    import gymnasium as gym

    from benchmarks.record import episode_seeds, record_expert_dataset

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    record_expert_dataset("palmroll/test-expert-v0", "PalmRoll-v0", CUBE, episodes=2, seed=5)
    dataset = minari.load_dataset("palmroll/test-expert-v0")
    assert dataset.total_episodes == 2
    assert episode_seeds(dataset) == [5, 6]
    expected = [run_episode(Cell.make("expert", "PalmRoll-v0", **CUBE), s) for s in (5, 6)]
    episodes = list(dataset.iterate_episodes())
    assert [len(e) for e in episodes] == [r["steps"] for r in expected]
    assert dataset.total_steps == sum(r["steps"] for r in expected)

    env = gym.make("PalmRoll-v0", **CUBE)
    try:
        for episode, seed in zip(episodes, episode_seeds(dataset), strict=True):
            obs, _ = env.reset(seed=seed)
            recorded = episode.observations
            assert set(recorded) == set(obs)
            for key in obs:
                np.testing.assert_array_equal(recorded[key][0], obs[key])
            for t, action in enumerate(episode.actions):
                obs, reward, terminated, truncated, _ = env.step(action)
                for key in obs:
                    np.testing.assert_array_equal(recorded[key][t + 1], obs[key])
                assert reward == episode.rewards[t]
                assert terminated == episode.terminations[t]
                assert truncated == episode.truncations[t]
            assert episode.terminations[-1] or episode.truncations[-1]
    finally:
        env.close()
    recovered = dataset.recover_environment()
    assert recovered.spec is not None and recovered.spec.kwargs["target_face"] == 2
    recovered.close()


def test_record_refuses_an_existing_dataset_unless_told(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    from benchmarks.record import main

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    args = ["--dataset-id", "palmroll/cli-v0", "--episodes", "1", "--controller", "naive"]
    assert main(args) == 0
    assert main(args) == 2
    assert main([*args, "--overwrite"]) == 0


# --- the demo -------------------------------------------------------------------------------
@pytest.mark.slow
def test_demo_writes_a_gif_and_a_plot(tmp_path: Path) -> None:
    from benchmarks.demo import run_demo

    result = run_demo(
        video=tmp_path / "ep.gif",
        plot=tmp_path / "tilt.png",
        width=64,
        height=48,
        frame_every=10,
    )
    assert result.row["success"] and result.row["faces_rolled"] == 2
    assert result.video is not None and result.video.stat().st_size > 0
    assert result.plot is not None and result.plot.stat().st_size > 0
    assert len(result.times) == result.row["steps"] + 1
    text = result.summary()
    assert "faces rolled: 2 of 2" in text and "success: yes" in text


# --- Ray ------------------------------------------------------------------------------------
def _without_wall(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = [{k: v for k, v in r.items() if k != "wall_seconds"} for r in rows]
    return sorted(rows, key=lambda r: (r["controller"], r["seed"]))


@pytest.mark.slow
def test_ray_backend_gives_the_rows_of_the_pool(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    from benchmarks.ray_backend import _SOURCE_ROOT, run_grid_ray

    try:
        ray.init(
            num_cpus=2,
            include_dashboard=False,
            log_to_driver=False,
            runtime_env={"env_vars": {"PYTHONPATH": _SOURCE_ROOT}},
        )
    except Exception as exc:  # no shared memory, no ports, ...
        pytest.skip(f"a local Ray instance cannot start here: {type(exc).__name__}: {exc}")
    try:
        grid = product_grid(["expert", "naive"], seeds=[0, 1])
        rows = run_grid_ray(grid, jsonl=tmp_path / "ray.jsonl", progress=None)
        assert len(rows) == len(grid) == 4
        assert _without_wall(rows) == _without_wall(run_grid(grid, progress=None))
        lines = (tmp_path / "ray.jsonl").read_text().splitlines()
        assert _without_wall([json.loads(line) for line in lines]) == _without_wall(rows)
    finally:
        ray.shutdown()
