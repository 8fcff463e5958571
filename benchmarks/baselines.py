"""The shipped RL baselines as controllers of the evaluation grid: ``"ppo"`` and ``"sac"``.

Importing this module registers them in :data:`benchmarks.grid.CONTROLLERS`; each loads
``benchmarks/models/<algo>_palmroll.zip`` (made by :mod:`benchmarks.train`; the command, seed,
budget and training curve sit next to it as ``<algo>_palmroll.json`` / ``_curve.csv`` /
``_curve.png``). The controllers' check raises
:class:`~benchmarks.grid.ControllerUnavailableError` when the model file or stable-baselines3
is missing, so ``evaluate`` reports them as unavailable instead of failing mid-grid.

Any other model file becomes a controller with :func:`register_model`::

    register_model("ppo-mine", "runs/ppo_palmroll.zip")

The models were trained in ``action_mode="tilt"`` on the default observation (3 tracked
corners); they act in any PalmRoll-v0 configuration with those spaces (another prism, mass,
friction, noise), and refuse an environment whose spaces differ.
"""

from __future__ import annotations

import functools
import os
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.grid import ControllerUnavailableError, Policy, register_controller

__all__ = [
    "BASELINES",
    "MODELS_DIR",
    "SB3Policy",
    "load_model",
    "model_path",
    "register_baselines",
    "register_model",
]

#: The folder of the shipped models.
MODELS_DIR = Path(__file__).resolve().parent / "models"
#: controller name -> (algorithm, file name in :data:`MODELS_DIR`).
BASELINES: dict[str, tuple[str, str]] = {
    "ppo": ("ppo", "ppo_palmroll.zip"),
    "sac": ("sac", "sac_palmroll.zip"),
}


def model_path(name: str, models_dir: str | os.PathLike[str] | None = None) -> Path:
    """The file of shipped baseline ``name`` (``"ppo"`` or ``"sac"``)."""
    try:
        _, filename = BASELINES[name]
    except KeyError:
        raise ValueError(
            f"baseline {name!r} is unknown; choose from {', '.join(BASELINES)}"
        ) from None
    return Path(MODELS_DIR if models_dir is None else models_dir) / filename


def _algorithm_class(algo: str) -> Any:
    try:
        import stable_baselines3
    except ImportError:
        raise ControllerUnavailableError(
            f"the {algo} baseline needs stable-baselines3 (pip install 'palm-roll-env[rl]')"
        ) from None
    try:
        return getattr(stable_baselines3, algo.upper())
    except AttributeError:
        raise ValueError(f"stable-baselines3 has no algorithm {algo!r}") from None


@functools.lru_cache(maxsize=16)
def load_model(algo: str, path: str) -> Any:
    """``PPO.load(path)`` / ``SAC.load(path)`` on the CPU, cached per process."""
    import torch

    torch.set_num_threads(1)
    return _algorithm_class(algo).load(path, device="cpu")


class SB3Policy:
    """A stable-baselines3 model as a grid controller (``predict`` + a no-op ``reset``).

    Args:
        model: The loaded SB3 model.
        env: The environment it will act in; its observation and action spaces must be the
            model's.
    """

    def __init__(self, model: Any, env: gym.Env[Any, Any]) -> None:
        if env.observation_space != model.observation_space:
            raise ValueError(
                f"the model was trained on observations {model.observation_space}, "
                f"this environment gives {env.observation_space}"
            )
        if env.action_space != model.action_space:
            raise ValueError(
                f"the model was trained on actions {model.action_space}, "
                f"this environment takes {env.action_space} (use action_mode='tilt')"
            )
        self.model = model

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray[Any, Any], Any]:
        """The model's action (a feed-forward policy: the state is passed through)."""
        action, state = self.model.predict(
            observation, state=state, episode_start=episode_start, deterministic=deterministic
        )
        return np.asarray(action, dtype=np.float32), state

    def reset(self) -> None:
        """Nothing to forget: the policies are feed-forward."""


def _check(algo: str, path: Path) -> None:
    _algorithm_class(algo)
    if not path.is_file():
        raise ControllerUnavailableError(
            f"the {algo} model {path} is missing (train one with `palm-roll-bench train "
            f"--algo {algo}` and copy it there, or reinstall the package)"
        )
    if not zipfile.is_zipfile(path):
        raise ControllerUnavailableError(
            f"{path} is not a model archive (a Git LFS pointer? run `git lfs pull`)"
        )


def register_model(
    name: str,
    path: str | os.PathLike[str],
    algo: str | None = None,
    description: str = "",
    *,
    replace: bool = False,
) -> None:
    """Register the SB3 model file ``path`` as controller ``name``.

    Args:
        name: The controller name.
        path: The ``.zip`` written by ``model.save`` (:func:`benchmarks.train.train`).
        algo: ``"ppo"`` or ``"sac"``; None takes it from the file name's first word.
        description: For ``--help``; a default names the file.
        replace: Replace an existing registration of ``name``.
    """
    file = Path(path).resolve()
    kind = (algo or file.stem.split("_", 1)[0]).lower()

    def factory(env: gym.Env[Any, Any]) -> Policy:
        _check(kind, file)
        return SB3Policy(load_model(kind, str(file)), env)

    register_controller(
        name,
        factory,
        description or f"{kind.upper()} (stable-baselines3) from {file.name}",
        functools.partial(_check, kind, file),
        replace=replace,
    )


def register_baselines(models_dir: str | os.PathLike[str] | None = None) -> None:
    """(Re-)register the shipped ``"ppo"`` and ``"sac"`` controllers from ``models_dir``."""
    for name, (algo, _) in BASELINES.items():
        path = model_path(name, models_dir)
        register_model(
            name,
            path,
            algo,
            f"{algo.upper()} baseline (stable-baselines3, tilt action) from {path.name}",
            replace=True,
        )


register_baselines()
