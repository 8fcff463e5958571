"""Reliability: durable results files and --resume, divergence reported as failure, force
pulses on the object (palm_roll_env.perturbation), bad input refused with a clear message.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from benchmarks import evaluate, results
from benchmarks.evaluate import run_episode, run_grid
from benchmarks.grid import Cell, Grid, product_grid
from benchmarks.results import ROW_COLUMNS, episode_key, read_results
from palm_roll_env.catalogue import prism_names
from palm_roll_env.palm_roll import PalmRollEnv
from palm_roll_env.perturbation import Perturbation, PerturbationProcess

ROOT = Path(__file__).resolve().parents[1]
#: Step limit of the episodes here (0.6 s of simulation).
STEPS = 60
#: The evaluate command with --resume (until palm-roll-bench evaluate has it).
EVALUATE = [sys.executable, "-m", "benchmarks.cli", "evaluate"]
#: The grid of the kill-and-resume test: 12 episodes.
KILL_ARGS = ["--controllers", "naive", "--faces", "1", "2", "--seeds", "6", "--max-steps", "150"]


def _small_grid() -> Grid:
    return product_grid(["naive"], faces=[1, 2], seeds=2, max_episode_steps=STEPS)


def _outcomes(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """key -> row without the wall time; asserts each episode appears once."""
    out: dict[str, dict[str, Any]] = {}
    for row in rows:
        key = episode_key(row)
        assert key not in out, f"episode twice: {key}"
        out[key] = {k: v for k, v in row.items() if k != "wall_seconds"}
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict[str, Any]], Path]:
    """An uninterrupted run of the small grid: its rows and its file."""
    path = tmp_path_factory.mktemp("reference") / "r.jsonl"
    rows = run_grid(_small_grid(), 1, jsonl=path, progress=None)
    return rows, path


# --- 1. no lost results -------------------------------------------------------------------------
def test_rows_carry_the_sim_unstable_column(reference: tuple[list[dict[str, Any]], Path]) -> None:
    rows, path = reference
    assert "sim_unstable" in ROW_COLUMNS
    for row in rows:
        assert tuple(row) == ROW_COLUMNS
        assert row["sim_unstable"] is False
    assert read_results(path) == rows


def test_every_row_is_flushed_and_synced_as_it_finishes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[int] = []
    real_fsync = os.fsync
    monkeypatch.setattr(results.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    path = tmp_path / "r.jsonl"
    lines_at_sync: list[int] = []
    real_sync = results._sync

    def sync(handle: Any) -> None:
        real_sync(handle)
        lines_at_sync.append(len(path.read_text().splitlines()))

    monkeypatch.setattr(results, "_sync", sync)
    run_grid(_small_grid(), 1, jsonl=path, progress=None)
    # One sync when the file is opened, then one per row, each after that row is on disk.
    assert lines_at_sync == [0, 1, 2, 3, 4]
    assert len(synced) >= 5


def test_resuming_a_finished_run_runs_nothing_and_leaves_the_file_alone(
    reference: tuple[list[dict[str, Any]], Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rows, path = reference
    copy = tmp_path / "r.jsonl"
    copy.write_bytes(path.read_bytes())

    def no_episode(task: Any) -> None:
        raise AssertionError(f"episode {task} was run again")

    monkeypatch.setattr(evaluate, "_cached_episode", no_episode)
    again = run_grid(_small_grid(), 1, jsonl=copy, progress=None, resume=True)
    assert again == rows
    assert copy.read_bytes() == path.read_bytes()


def test_resume_drops_an_incomplete_last_line_and_runs_only_what_is_missing(
    reference: tuple[list[dict[str, Any]], Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    rows, path = reference
    lines = path.read_text().splitlines(keepends=True)
    partial = tmp_path / "r.jsonl"
    partial.write_text(lines[0] + lines[1][: len(lines[1]) // 2])  # killed while writing row 2
    csv_path = tmp_path / "r.csv"
    resumed = run_grid(
        _small_grid(), 1, jsonl=partial, csv_path=csv_path, progress=None, resume=True
    )
    err = capsys.readouterr().err
    assert "incomplete last line" in err and "r.jsonl:2" in err
    assert _outcomes(resumed) == _outcomes(rows)
    on_disk = read_results(partial)
    assert _outcomes(on_disk) == _outcomes(rows)
    assert on_disk[0] == rows[0]  # appended, not rewritten
    assert _outcomes(read_results(csv_path)) == _outcomes(rows)  # the CSV mirrors it


def test_resume_keeps_a_complete_last_row_that_lost_only_its_newline(
    reference: tuple[list[dict[str, Any]], Path], tmp_path: Path
) -> None:
    rows, path = reference
    lines = path.read_text().splitlines()
    cut = tmp_path / "r.jsonl"
    cut.write_text(lines[0] + "\n" + lines[1])
    run_grid(_small_grid(), 1, jsonl=cut, progress=None, resume=True)
    on_disk = read_results(cut)
    assert _outcomes(on_disk) == _outcomes(rows)
    assert on_disk[:2] == rows[:2]


def test_resume_from_a_csv_file_alone(
    reference: tuple[list[dict[str, Any]], Path], tmp_path: Path
) -> None:
    rows, _ = reference
    csv_path = tmp_path / "r.csv"
    run_grid(Grid(_small_grid().cells[:1], (0, 1)), 1, csv_path=csv_path, progress=None)
    resumed = run_grid(_small_grid(), 1, csv_path=csv_path, progress=None, resume=True)
    assert _outcomes(resumed) == _outcomes(rows)
    assert _outcomes(read_results(csv_path)) == _outcomes(rows)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        pytest.param(b'{"a": 1}\n', "lacks the columns", id="foreign-object"),
        pytest.param(b"[1, 2, 3]\n", "not a results row", id="json-array"),
        pytest.param(b"hello\n{}\n", r"r\.jsonl:1 is not a JSON line", id="text"),
        pytest.param(b"\xff\xfe\x00garbage\n\x00\n", "not a JSON line", id="binary"),
    ],
)
def test_a_corrupt_or_foreign_results_file_is_a_clear_value_error(
    tmp_path: Path, content: bytes, message: str
) -> None:
    path = tmp_path / "r.jsonl"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        run_grid(_small_grid(), 1, jsonl=path, progress=None, resume=True)
    with pytest.raises(ValueError, match=message):
        read_results(path)
    assert path.read_bytes() == content  # nothing was overwritten


def test_a_corrupt_line_in_the_middle_is_refused_naming_its_line(
    reference: tuple[list[dict[str, Any]], Path], tmp_path: Path
) -> None:
    _, path = reference
    lines = path.read_text().splitlines(keepends=True)
    bad = tmp_path / "r.jsonl"
    bad.write_text(lines[0] + lines[1][:20] + "\n" + lines[2])
    with pytest.raises(ValueError, match=r"r\.jsonl:2 is not a JSON line"):
        read_results(bad)


def test_resuming_with_the_file_of_another_grid_is_refused(
    reference: tuple[list[dict[str, Any]], Path], tmp_path: Path
) -> None:
    _, path = reference
    other = product_grid(["naive"], faces=[3], seeds=2, max_episode_steps=STEPS)
    with pytest.raises(ValueError, match="not in this grid"):
        run_grid(other, 1, jsonl=path, progress=None, resume=True)


def test_a_bad_results_file_ends_the_command_with_one_line(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text('{"not": "a results row"}\n')
    done = subprocess.run(
        [*EVALUATE, *KILL_ARGS, "--out", str(path), "--resume", "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "lacks the columns" in lines[0] and "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": 0}, "workers=0"),
        ({"resume": "yes"}, "resume='yes'"),
        ({"resume": True}, "resume needs a results file"),
    ],
)
def test_run_grid_rejects_bad_arguments(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        run_grid(_small_grid(), progress=None, **kwargs)


def _rows_in(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


@pytest.mark.slow
def test_a_run_killed_part_way_resumes_to_the_rows_of_an_uninterrupted_run(
    tmp_path: Path,
) -> None:
    out = tmp_path / "killed.jsonl"
    command = [*EVALUATE, *KILL_ARGS, "--out", str(out)]
    proc = subprocess.Popen(
        [*command, "--workers", "2", "--quiet"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 240
        while _rows_in(out) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, "the run ended before it could be killed"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the parent and its pool workers
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    before = read_results(out)  # readable, an incomplete last line at worst
    assert 3 <= len(before) < 12

    done = subprocess.run(
        [*command, "--resume", "--quiet"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    after = read_results(out)
    assert len(after) == 12
    assert after[: len(before)] == before  # appended, nothing finished was run again

    grid = product_grid(["naive"], faces=[1, 2], seeds=6, max_episode_steps=150)
    uninterrupted = run_grid(grid, 1, progress=None)
    assert _outcomes(after) == _outcomes(uninterrupted)


# --- 2. divergence is a failure -------------------------------------------------------------------
class DivergingPalmRoll(PalmRollEnv):
    """PalmRoll-v0 whose simulation is blown up by a huge force on every body at step 3."""

    def step(self, action: Any) -> Any:
        if self._steps == 3:
            self.sim.data.xfrc_applied[:] = 1e30
        return super().step(action)


class ClaimsSuccess(gym.Wrapper):
    """A broken env: claims success on the step its simulation diverges."""

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.env.unwrapped._steps == 2:
            info = {**info, "sim_unstable": True, "is_success": True}
            terminated = True
        return obs, reward, terminated, truncated, info


if "DivergingPalmRoll-v0" not in gym.registry:
    gym.register("DivergingPalmRoll-v0", entry_point=DivergingPalmRoll, max_episode_steps=500)


def test_a_diverged_simulation_is_reported_as_a_failure() -> None:
    cell = Cell.make("naive", "DivergingPalmRoll-v0", prism="cube", target_face=1)
    row = run_episode(cell, 0)
    assert row["sim_unstable"] is True
    assert row["end_reason"] == "sim_unstable"
    assert row["success"] is False and row["time_to_success"] is None
    assert row["steps"] == 4


def test_divergence_is_never_counted_as_a_success_even_if_the_env_claims_it() -> None:
    cell = Cell.make("naive", prism="cube", target_face=1, max_episode_steps=STEPS)
    env = ClaimsSuccess(evaluate.make_env(cell))
    try:
        row = run_episode(cell, 0, env=env)
    finally:
        env.close()
    assert row["success"] is False
    assert row["end_reason"] == "sim_unstable" and row["sim_unstable"] is True


# --- 3. the perturbation itself -----------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "shown"),
    [
        ({"force": 0.0}, "force=0.0"),
        ({"force": -1.0}, "force=-1.0"),
        ({"force": math.nan}, "force=nan"),
        ({"force": math.inf}, "force=inf"),
        ({"force": "strong"}, "force='strong'"),
        ({"force": True}, "force=True"),
        ({"probability": 0.0}, "probability=0.0"),
        ({"probability": 1.5}, "probability=1.5"),
        ({"mean_interval": 0.0}, "mean_interval=0.0"),
        ({"mean_interval": -2}, "mean_interval=-2"),
        ({"probability": 0.1, "mean_interval": 1.0}, "give one of them"),
        ({"duration": 0}, "duration=0"),
        ({"duration": 2.5}, "duration=2.5"),
        ({"duration": True}, "duration=True"),
    ],
)
def test_a_bad_perturbation_is_refused_naming_the_value(kwargs: dict[str, Any], shown: str) -> None:
    with pytest.raises(ValueError, match=shown.replace("(", r"\(").replace(".", r"\.")):
        Perturbation(**kwargs)


@pytest.mark.parametrize(
    ("value", "message"),
    [(3.0, "perturbation=3.0"), ({"strength": 1}, "unknown keys"), ([1, 2], "perturbation=")],
)
def test_from_any_refuses_what_is_not_a_perturbation(value: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Perturbation.from_any(value)


def test_from_any_accepts_none_an_instance_and_a_dict() -> None:
    assert Perturbation.from_any(None) is None
    pulse = Perturbation(force=3.0, probability=0.2)
    assert Perturbation.from_any(pulse) is pulse
    assert Perturbation.from_any({"force": 3.0, "probability": 0.2}) == pulse
    assert hash(pulse) == hash(Perturbation(force=3, probability=0.2))  # usable in grid cells


def test_the_onset_probability_follows_the_mean_interval() -> None:
    assert Perturbation().onset_probability(0.01) == pytest.approx(1 - math.exp(-0.01 / 0.5))
    assert Perturbation(mean_interval=2.0).onset_probability(0.01) == pytest.approx(
        1 - math.exp(-0.005)
    )
    assert Perturbation(probability=0.3).onset_probability(0.01) == 0.3


def test_pulses_have_the_documented_magnitude_duration_and_rate() -> None:
    process = PerturbationProcess(Perturbation(force=4.0, probability=0.05, duration=3), 0.01)
    rng = np.random.default_rng(0)
    forces = np.array([process.sample(rng) for _ in range(40_000)])
    norms = np.linalg.norm(forces, axis=1)
    on = norms > 0
    np.testing.assert_allclose(norms[on], 4.0)
    # Every pulse lasts exactly 3 steps with one direction.
    starts = np.flatnonzero(on & ~np.roll(on, 1))
    ends = np.flatnonzero(on & ~np.roll(on, -1))
    lengths = ends - starts + 1
    assert set(lengths.tolist()) <= {3, 6, 9, 12}  # back-to-back pulses join up
    for start in starts[:50]:
        np.testing.assert_array_equal(forces[start], forces[start + 2])
    # Onsets: a chance of 0.05 at each idle step -> about 1/(1/0.05 + 3) pulses per step.
    pulses = on.sum() / 3
    assert pulses / len(forces) == pytest.approx(1 / (1 / 0.05 + 3), rel=0.08)
    # Directions are uniform on the sphere: their mean is near zero.
    directions = forces[starts] / 4.0
    assert np.linalg.norm(directions.mean(axis=0)) < 0.1


def test_the_same_generator_state_gives_the_same_pulses() -> None:
    def pulses(seed: int) -> np.ndarray:
        process = PerturbationProcess(Perturbation(force=1.0, probability=0.2), 0.01)
        rng = np.random.default_rng(seed)
        return np.array([process.sample(rng) for _ in range(500)])

    np.testing.assert_array_equal(pulses(5), pulses(5))
    assert not np.array_equal(pulses(5), pulses(6))


def test_apply_writes_the_force_on_the_object_body_only() -> None:
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='a'><freejoint/><geom size='0.01'/></body>"
        "<body name='b' pos='1 0 0'><freejoint/><geom size='0.01'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    process = PerturbationProcess(Perturbation(force=2.0, probability=1.0, duration=2), 0.01)
    rng = np.random.default_rng(1)
    force = process.apply(data, 2, rng)
    np.testing.assert_array_equal(data.xfrc_applied[2, :3], force)
    assert np.linalg.norm(force) == pytest.approx(2.0)
    assert not data.xfrc_applied[1].any() and not data.xfrc_applied[2, 3:].any()
    process.reset()
    assert not process.active


# --- 4. the perturbation in the envs (needs the roll_env.py patch) -------------------------------
def test_info_has_a_zero_perturbation_force_by_default() -> None:
    env = gym.make("PalmRoll-v0")
    try:
        _, info = env.reset(seed=0)
        np.testing.assert_array_equal(info["perturbation_force"], np.zeros(3))
        _, _, _, _, info = env.step(env.action_space.sample())
        np.testing.assert_array_equal(info["perturbation_force"], np.zeros(3))
    finally:
        env.close()


def _forces(env: gym.Env, steps: int) -> np.ndarray:
    out = []
    for _ in range(steps):
        *_, terminated, truncated, info = env.step(env.unwrapped.tilt_action(0.0))
        out.append(info["perturbation_force"])
        if terminated or truncated:
            break
    return np.array(out)


def test_pulses_are_seeded_applied_and_recorded() -> None:
    pulse = Perturbation(force=1.5, probability=0.2, duration=2)
    envs = [gym.make("PalmRoll-v0", perturbation=pulse) for _ in range(2)]
    try:
        for env in envs:
            env.reset(seed=3)
        first = _forces(envs[0], 60)
        np.testing.assert_array_equal(first, _forces(envs[1], 60))
        norms = np.linalg.norm(first, axis=1)
        assert set(np.round(norms, 9).tolist()) == {0.0, 1.5}
        u = envs[0].unwrapped
        np.testing.assert_array_equal(u.sim.data.xfrc_applied[u.sim.object_body, :3], first[-1])
        envs[0].reset(seed=4)
        assert not np.array_equal(_forces(envs[0], 60), first)
    finally:
        for env in envs:
            env.close()


def test_a_pickled_env_continues_the_same_pulses() -> None:
    env = gym.make("PalmRoll-v0", perturbation={"force": 1.0, "probability": 0.3}).unwrapped
    env.reset(seed=0)
    _forces(env, 7)
    clone = pickle.loads(pickle.dumps(env))
    try:
        np.testing.assert_array_equal(_forces(env, 30), _forces(clone, 30))
    finally:
        env.close()
        clone.close()


@pytest.mark.parametrize(
    "value", [{"force": -1.0}, 5.0, {"power": 1.0}], ids=["negative", "number", "key"]
)
def test_a_bad_perturbation_keyword_is_a_value_error(value: Any) -> None:
    with pytest.raises(ValueError, match="perturbation"):
        PalmRollEnv(perturbation=value)


def test_an_object_knocked_off_the_hand_ends_the_episode_cleanly() -> None:
    env = gym.make("PalmRoll-v0", perturbation=Perturbation(force=300.0, probability=1.0))
    try:
        env.reset(seed=0)
        for _ in range(200):
            obs, reward, terminated, truncated, info = env.step(env.unwrapped.tilt_action(0.0))
            if terminated or truncated:
                break
        assert terminated and (info["dropped"] or info["sim_unstable"])
        assert not info["is_success"]
        assert np.isfinite(reward) and all(np.all(np.isfinite(v)) for v in obs.values())
    finally:
        env.close()


def test_divergence_from_a_huge_pulse_is_a_failing_row() -> None:
    cell = Cell.make(
        "naive",
        prism="cube",
        target_face=1,
        perturbation=Perturbation(force=1e30, probability=1.0),
        max_episode_steps=STEPS,
    )
    row = run_episode(cell, 0)
    assert row["end_reason"] == "sim_unstable" and row["success"] is False
    assert row["sim_unstable"] is True
    assert row["perturbation"] == {
        "force": 1e30,
        "probability": 1.0,
        "mean_interval": None,
        "duration": 5,
    }
    json.dumps(row)  # the row stays writable


@pytest.mark.slow
@pytest.mark.parametrize("prism", prism_names())
def test_10000_random_steps_with_perturbations_stay_finite(prism: str) -> None:
    env = gym.make(
        "PalmRoll-v0",
        prism=prism,
        action_mode="full",
        perturbation=Perturbation(force=5.0, mean_interval=0.2),
        disable_env_checker=True,
        require_reachable=False,  # the trapezoid's default pair: random actions, no roll
    )
    try:
        env.action_space.seed(0)
        env.reset(seed=0)
        pulses = 0
        for _ in range(10_000):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert np.isfinite(reward)
            assert all(np.all(np.isfinite(v)) for v in obs.values())
            pulses += bool(np.any(info["perturbation_force"]))
            if terminated or truncated:
                env.reset()
        assert pulses > 0
    finally:
        env.close()
