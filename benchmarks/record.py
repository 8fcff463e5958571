"""Record controller rollouts (the palm expert by default) as a Minari dataset.

::

    palm-roll-bench record --dataset-id palmroll/cube-expert-v0 --episodes 100 --seed 0
    python -c "import minari; print(minari.load_dataset('palmroll/cube-expert-v0'))"

:func:`record_expert_dataset` plays ``episodes`` episodes of the controller (made by
:func:`benchmarks.registry.make_controller`, so any registered controller works) from resets with
seeds ``seed, seed + 1, ...``, collects each into a Minari ``EpisodeBuffer`` and writes them with
``minari.create_dataset_from_buffers`` under ``$MINARI_DATASETS_PATH`` (default
``~/.minari/datasets``). Each episode keeps its reset seed (:func:`episode_seeds`), so
``env.reset(seed=...)`` and the recorded actions replay it exactly: the simulator is
deterministic for a seed. The environment's spec goes in too, so
``dataset.recover_environment()`` rebuilds it (after ``import palm_roll_env``).

Minari needs a storage backend: ``pip install "minari[hdf5]"`` (the default format here).
Minari's ``DataCollector`` wrapper would do the same but imports jax for every step
(``minari[create]``, some hundreds of MB); the buffers written here are what it writes.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np

import palm_roll_env  # noqa: F401  (registers the environments)
from benchmarks.arguments import count, json_object, non_negative_int, run_alone
from benchmarks.grid import DEFAULT_ENV_ID
from benchmarks.registry import check_controller, controller_names, make_controller
from benchmarks.rollout import Step, rollout

__all__ = [
    "DATA_FORMATS",
    "DEFAULT_DATASET_ID",
    "add_parser",
    "check_data_format",
    "check_dataset_id",
    "episode_seeds",
    "record_expert_dataset",
    "run",
]

DEFAULT_DATASET_ID = "palmroll/cube-expert-v0"
#: Minari storage format -> the module it needs and the extra that brings it.
DATA_FORMATS: dict[str, tuple[str, str]] = {
    "hdf5": ("h5py", "minari[hdf5]"),
    "arrow": ("pyarrow", "minari[arrow]"),
}


def _minari() -> Any:
    try:
        import minari
    except ImportError:
        raise ImportError(
            "recording needs minari with a storage backend: pip install 'minari[hdf5]'"
        ) from None
    return minari


def check_dataset_id(dataset_id: str) -> None:
    """Raise ValueError unless ``dataset_id`` is a Minari id ``(namespace/)name-v<version>``.

    Minari itself checks the id only after it has made the dataset's directory, and takes an id
    without a version until it fails on it, leaving a directory that breaks ``minari list
    local``; this check runs before anything is written.
    """
    from minari.utils import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # TypeError: no version (Minari 0.5 fails on int(None))
        raise ValueError(
            f"dataset id {dataset_id!r} is not a Minari id: give (namespace/)name-v<version>, "
            f"e.g. {DEFAULT_DATASET_ID!r}"
        ) from None


def check_data_format(data_format: str) -> None:
    """Raise ValueError for an unknown format, ImportError if its storage is not installed."""
    if data_format not in DATA_FORMATS:
        raise ValueError(
            f"data format {data_format!r} is unknown; choose one of {', '.join(DATA_FORMATS)}"
        )
    module, extra = DATA_FORMATS[data_format]
    try:
        importlib.import_module(module)
    except ImportError:
        raise ImportError(
            f"data format {data_format!r} needs {module}, which is not installed: "
            f"pip install '{extra}'"
        ) from None


def _dataset_root() -> Path:
    """Minari's datasets directory (``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``), found
    without creating it (Minari's own lookup creates it)."""
    path = os.environ.get("MINARI_DATASETS_PATH")
    return Path(path) if path is not None else Path.home() / ".minari" / "datasets"


def _remove_new(paths: Sequence[Path], existed: Sequence[bool]) -> None:
    """Delete the paths of ``paths`` that did not exist before (a failed write's leftovers)."""
    for path, was in zip(paths, existed, strict=True):
        if not was and path.exists():
            shutil.rmtree(path, ignore_errors=True)


def record_expert_dataset(
    dataset_id: str = DEFAULT_DATASET_ID,
    env_id: str = DEFAULT_ENV_ID,
    env_kwargs: Mapping[str, Any] | None = None,
    episodes: int = 10,
    seed: int = 0,
    controller: str = "expert",
    *,
    max_episode_steps: int | None = None,
    data_format: str = "hdf5",
    record_infos: bool = False,
    author: str | None = "palm-roll-env",
    description: str | None = None,
    overwrite: bool = False,
    progress: IO[str] | None = None,
) -> Any:
    """Play ``episodes`` episodes of ``controller`` and save them as Minari dataset ``dataset_id``.

    Args:
        dataset_id: ``(namespace/)name-v<version>``, e.g. ``"palmroll/cube-expert-v0"``.
        env_id: Gymnasium id.
        env_kwargs: ``gymnasium.make`` keywords (JSON-ready values: they go in the env spec).
        episodes: Episodes to record.
        seed: Episode i resets with ``seed + i``.
        controller: A name of :data:`benchmarks.registry.CONTROLLERS`.
        max_episode_steps: Override of the registered time limit.
        data_format: Minari storage, ``"hdf5"`` (needs h5py) or ``"arrow"`` (needs pyarrow).
        record_infos: Store the step infos as well.
        author: Dataset author.
        description: Dataset description; a default names controller, env and seeds.
        overwrite: Delete an existing local dataset of that id first.
        progress: Where to write one line per recorded episode (None: nowhere).

    Returns:
        The ``minari.MinariDataset`` just written.

    Raises:
        ValueError: A bad argument (dataset id, format, controller, environment keywords) or
            an existing dataset without ``overwrite``; checked before anything is written.
        ImportError: Minari or the format's storage is not installed.
        gymnasium.error.Error: ``env_id`` is not registered.
    """
    minari = _minari()
    from minari.data_collector import EpisodeBuffer

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes={episodes!r} must be an integer >= 1")
    if seed < 0:
        raise ValueError(f"seed={seed!r} must be >= 0")
    check_dataset_id(dataset_id)
    check_data_format(data_format)
    check_controller(controller)
    gym.spec(env_id)
    kwargs = dict(env_kwargs or {})
    root = _dataset_root()
    exists = (root / dataset_id).exists()
    if exists and not overwrite:
        raise ValueError(
            f"a local dataset {dataset_id!r} exists already ({root / dataset_id}); "
            "give another id or pass overwrite (--overwrite)"
        )
    env = gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
    try:
        buffers = []
        successes = 0
        for i in range(episodes):
            episode = _play(env, controller, seed + i, record_infos)
            successes += bool(episode["success"])
            if progress is not None:
                print(
                    f"episode {i + 1}/{episodes}: seed {seed + i}, "
                    f"{len(episode['actions'])} steps, "
                    f"success {'yes' if episode['success'] else 'no'}",
                    file=progress,
                    flush=True,
                )
            buffers.append(
                EpisodeBuffer(
                    id=i,
                    seed=seed + i,
                    observations=episode["observations"],
                    actions=episode["actions"],
                    rewards=episode["rewards"],
                    terminations=episode["terminations"],
                    truncations=episode["truncations"],
                    infos=episode["infos"],
                )
            )
        text = description or (
            f"{episodes} episodes of controller {controller!r} on {env_id} {kwargs}, "
            f"reset seeds {seed}..{seed + episodes - 1}; {successes} successes."
        )
        if exists:  # overwrite: the episodes are played, replace the old dataset now
            shutil.rmtree(root / dataset_id)
        # What a failed write would leave: the dataset's directory, a namespace made for it.
        made = [root, *(root / p for p in Path(dataset_id).parents if str(p) != ".")]
        made.append(root / dataset_id)
        existed = [p.exists() for p in made]
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*author_email.*", category=UserWarning)
            try:
                dataset = minari.create_dataset_from_buffers(
                    dataset_id,
                    buffers,
                    env=env,
                    eval_env=env.spec,
                    algorithm_name=controller,
                    author=author,
                    code_permalink="benchmarks/record.py",
                    description=text,
                    data_format=data_format,
                )
            except BaseException:
                _remove_new(made[::-1], existed[::-1])
                raise
    finally:
        env.close()
    return dataset


def _play(env: gym.Env[Any, Any], controller: str, seed: int, record_infos: bool) -> dict[str, Any]:
    """One episode of ``controller`` from ``env.reset(seed=seed)``, as Minari buffer lists."""
    observations: dict[str, list[Any]] = {}
    infos: dict[str, list[Any]] = {}
    actions: list[Any] = []
    rewards: list[float] = []
    terminations: list[bool] = []
    truncations: list[bool] = []

    def keep(step: Step) -> None:
        for key, value in step.observation.items():
            observations.setdefault(key, []).append(np.array(value))
        for key, value in step.info.items():
            infos.setdefault(key, []).append(value)
        if step.index == 0:
            return  # the reset: an observation and an info, no transition
        actions.append(np.array(step.action, dtype=env.action_space.dtype))
        rewards.append(step.reward)
        terminations.append(step.terminated)
        truncations.append(step.truncated)

    episode = rollout(env, lambda env: make_controller(controller, env), seed, on_step=keep)
    return {
        "observations": observations,
        "actions": actions,
        "rewards": rewards,
        "terminations": terminations,
        "truncations": truncations,
        "infos": infos if record_infos else {},
        "success": bool(episode.final_info.get("is_success", False)),
    }


def episode_seeds(dataset: Any) -> list[int | None]:
    """The reset seed of every episode of a Minari dataset, in episode order."""
    ids = [int(i) for i in dataset.episode_indices]
    return [m.get("seed") for m in dataset.storage.get_episode_metadata(ids)]


# --- command line ---------------------------------------------------------------------------


def add_parser(subparsers: Any) -> None:
    """Add the ``record`` subcommand to an argparse ``subparsers`` object."""
    parser = subparsers.add_parser(
        "record",
        help="record controller rollouts as a Minari dataset",
        description="Record rollouts of a controller (default: the palm expert) as a Minari "
        "dataset under $MINARI_DATASETS_PATH (default ~/.minari/datasets). The arguments are "
        "checked before anything is written.",
    )
    parser.add_argument(
        "--dataset-id",
        default=DEFAULT_DATASET_ID,
        metavar="ID",
        help=f"Minari id, (namespace/)name-v<version> (default {DEFAULT_DATASET_ID})",
    )
    parser.add_argument(
        "--env-id", default=DEFAULT_ENV_ID, help=f"environment id (default {DEFAULT_ENV_ID})"
    )
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default={"prism": "cube", "initial_face": 0, "target_face": 2},
        metavar="JSON",
        help="gymnasium.make keywords as JSON (default: cube, face 0 -> 2)",
    )
    parser.add_argument(
        "--episodes", type=count, default=10, metavar="N", help="episodes to record (10)"
    )
    parser.add_argument(
        "--seed",
        type=non_negative_int,
        default=0,
        metavar="S",
        help="first reset seed; episode i resets with S + i (0)",
    )
    parser.add_argument(
        "--controller",
        default="expert",
        metavar="NAME",
        help=f"the controller recorded: {', '.join(controller_names())} (default expert)",
    )
    parser.add_argument(
        "--data-format",
        choices=tuple(DATA_FORMATS),
        default="hdf5",
        help="Minari storage: hdf5 (needs h5py) or arrow (needs pyarrow) (default hdf5)",
    )
    parser.add_argument("--record-infos", action="store_true", help="store the step infos too")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace a local dataset of that id"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the ``record`` subcommand; exit status."""
    try:
        dataset = record_expert_dataset(
            args.dataset_id,
            args.env_id,
            args.env_kwargs,
            args.episodes,
            args.seed,
            args.controller,
            data_format=args.data_format,
            record_infos=args.record_infos,
            overwrite=args.overwrite,
            progress=None if args.quiet else sys.stderr,
        )
    except (ValueError, ImportError, gym.error.Error) as exc:
        print(f"palm-roll-bench record: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps "
        f"({dataset.spec.data_path})"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.record ...`` (the ``record`` subcommand alone)."""
    return run_alone("record", add_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
