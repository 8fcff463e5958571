"""The shipped baselines as controllers of the evaluation grid: ``"ppo"``, ``"sac"``, ``"bc"``.

Importing this module (the ``benchmarks`` package does) registers them in
:data:`benchmarks.registry.CONTROLLERS`; each loads
``benchmarks/models/<algo>_palmroll.zip`` (made by :mod:`benchmarks.train`; the command, seed,
budget and learning curves sit next to it as ``<algo>_palmroll.json`` / ``_curve.csv`` /
``_eval.csv`` / ``_curve.png``). ``bc`` is behaviour cloning of the cycle-mode expert: an SB3
PPO policy fitted to demonstrations, loaded with ``PPO.load``. The controllers' check raises
:class:`~benchmarks.registry.ControllerUnavailableError` when the model file or stable-baselines3
is missing, so ``evaluate`` reports them as unavailable instead of failing mid-grid.

Each model acts in the action mode it was trained in: the ``action_mode`` of the env keywords
in its ``.json`` (``"cycle"`` for the shipped ones: one tilt per contact cycle), which the grid
lays over every cell's keywords (:attr:`benchmarks.registry.ControllerSpec.env_kwargs`). They act
in any PalmRoll-v0 configuration with those spaces (another prism, mass, friction, noise), and
refuse an environment whose spaces differ.

Any other model file becomes a controller with :func:`register_model`::

    register_model("ppo-mine", "runs/ppo_palmroll.zip")
"""

from __future__ import annotations

import functools
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.registry import ControllerUnavailableError, Policy, register_controller

__all__ = [
    "BASELINES",
    "INTERFACE_KWARGS",
    "MODELS_DIR",
    "SB3Policy",
    "interface_kwargs",
    "load_model",
    "model_path",
    "register_baselines",
    "register_model",
]

#: The folder of the shipped models.
MODELS_DIR = Path(__file__).resolve().parent / "models"
#: controller name -> (SB3 algorithm that loads it, file name in :data:`MODELS_DIR`).
BASELINES: dict[str, tuple[str, str]] = {
    "ppo": ("ppo", "ppo_palmroll.zip"),
    "sac": ("sac", "sac_palmroll.zip"),
    "bc": ("ppo", "bc_palmroll.zip"),
}
#: The env keywords that shape a model's spaces, taken from its metadata file.
INTERFACE_KWARGS = ("action_mode", "vision_vertices")


def model_path(name: str, models_dir: str | os.PathLike[str] | None = None) -> Path:
    """The file of shipped baseline ``name`` (``"ppo"``, ``"sac"`` or ``"bc"``)."""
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
    """``PPO.load(path)`` / ``SAC.load(path)`` on the CPU, cached per process.

    An off-policy model is loaded without its replay buffer (one slot of a plain one): acting
    needs none, and a model trained with ``HerReplayBuffer`` would otherwise need its env.
    """
    import torch

    torch.set_num_threads(1)
    custom: dict[str, Any] = {}
    if algo.lower() == "sac":
        custom = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}
    return _algorithm_class(algo).load(path, device="cpu", custom_objects=custom)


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
                f"this environment takes {env.action_space} (use the model's action_mode)"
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


def interface_kwargs(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The env keywords of :data:`INTERFACE_KWARGS` a model was trained with, from the
    ``.json`` beside it (``{}``: none, or no metadata file: the default tilt mode)."""
    meta = Path(path).with_suffix(".json")
    if not meta.is_file():
        return {}
    try:
        kwargs = json.loads(meta.read_text(encoding="utf-8")).get("env_kwargs", {})
    except (OSError, ValueError):
        return {}
    return {k: kwargs[k] for k in INTERFACE_KWARGS if k in kwargs}


def register_model(
    name: str,
    path: str | os.PathLike[str],
    algo: str | None = None,
    description: str = "",
    *,
    replace: bool = False,
    env_kwargs: dict[str, Any] | None = None,
) -> None:
    """Register the SB3 model file ``path`` as controller ``name``.

    Args:
        name: The controller name.
        path: The ``.zip`` written by ``model.save`` (:func:`benchmarks.train.train`).
        algo: ``"ppo"`` or ``"sac"`` (the class that loads it); None takes it from the file
            name's first word (``bc`` files load as PPO).
        description: For ``--help``; a default names the file.
        replace: Replace an existing registration of ``name``.
        env_kwargs: The env keywords the model needs (``{"action_mode": "cycle"}``); None
            reads them from the ``.json`` beside the model (:func:`interface_kwargs`).
    """
    file = Path(path).resolve()
    kind = (algo or file.stem.split("_", 1)[0]).lower()
    kind = "ppo" if kind == "bc" else kind
    needs = interface_kwargs(file) if env_kwargs is None else dict(env_kwargs)

    def factory(env: gym.Env[Any, Any]) -> Policy:
        _check(kind, file)
        return SB3Policy(load_model(kind, str(file)), env)

    register_controller(
        name,
        factory,
        description or f"{kind.upper()} (stable-baselines3) from {file.name}",
        functools.partial(_check, kind, file),
        replace=replace,
        env_kwargs=needs,
    )


def register_baselines(models_dir: str | os.PathLike[str] | None = None) -> None:
    """(Re-)register the shipped ``"ppo"``, ``"sac"`` and ``"bc"`` controllers from
    ``models_dir``."""
    for name, (algo, _) in BASELINES.items():
        path = model_path(name, models_dir)
        mode = interface_kwargs(path).get("action_mode", "tilt")
        what = "behaviour cloning" if name == "bc" else "baseline"
        register_model(
            name,
            path,
            algo,
            f"{name.upper()} {what} (stable-baselines3, {mode} action) from {path.name}",
            replace=True,
        )


register_baselines()
