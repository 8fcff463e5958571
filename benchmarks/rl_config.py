"""Hyperparameters of the RL baselines, as data, apart from the environments.

:data:`RL_CONFIGS` maps ``(algo, env_id)`` to an :class:`RLConfig`: the stable-baselines3
policy name, the keyword arguments of the algorithm's constructor (``policy_kwargs`` included)
and the number of environments trained side by side (a ``DummyVecEnv``; one process, one core).
:func:`get_config` looks one up; :func:`benchmarks.train.train` is its only consumer.

Why these numbers:

- ``gamma`` is 0.999 for PalmRoll-v0: the +5 per step near the goal comes only after the roll
  (about 100 steps for the expert), and 0.999^100 = 0.9 keeps it in view (0.99^100 = 0.37).
  The expert's episode returns about +108 (+96 discounted at 0.999); tipping the object off
  the palm at once returns about -25, leaving it lying -500: the drop is a local optimum that
  exploration has to get past (see ``benchmarks/models/README.md``).
- PPO: four envs x 512 steps per rollout (2048 samples, four 500-step episodes), the small
  [64, 64] MLP of SB3's MuJoCo defaults; a 1-D tilt action needs no more.
- SAC: SB3's defaults, but a 200 k buffer (the 1 M default does not fit in the step budget
  anyway) and ``learning_starts`` of two episodes.
- Tilt-mode PPO explores with gSDE (``use_sde=True``, noise resampled every 16 steps): a
  state-dependent exploration noise held over many steps moves the palm by more than the
  few degrees of a per-step Gaussian random walk on a rate-limited tilt (issue 18).
- Cycle mode (``action_mode="cycle"``, :data:`CYCLE_CONFIGS`): one transition per contact
  cycle, a handful per episode, and each costs tens of env steps, so PPO updates often on
  short rollouts (2 envs x 64 cycles, learning rate 1e-3), ``gamma`` 0.99 (the success is a few
  transitions away; the env's ``reward_gamma`` for the dense reward is the same 0.99) and an
  initial policy noise of std 0.6 (18 deg of tilt; SB3's 1.0 is 30 deg, and with it a first
  run of 4 k cycles kept its mean tilt at 15-26 deg, succeeding only through the noise:
  50 % of its training episodes, 0 of 20 deterministic ones). SAC takes 8 gradient steps per
  cycle (learning rate 1e-3) after 256 random cycles: a cycle costs tens of env steps, a
  gradient step of the [64, 64] nets far less, and with one step per cycle a first run kept a
  deterministic policy that never tipped the cube (0 of 10) after 1.7 k cycles.
- ``bc`` fits the SB3 PPO policy (a [64, 64] MLP) to the recorded (observation, action) pairs by
  maximising the log-likelihood of the expert's actions with Adam; ``steps`` are gradient steps
  on batches of ``batch_size``.
- GraspRoll-v0 has only the 26-D ``"full"`` action and 2000-step episodes; the configs are
  given so that ``train`` runs on it, but no GraspRoll baseline is shipped.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

__all__ = ["ALGOS", "CYCLE_CONFIGS", "RL_CONFIGS", "RLConfig", "get_config"]

#: The algorithms :mod:`benchmarks.train` knows: stable-baselines3's PPO and SAC, and behaviour
#: cloning (``bc``: an SB3 PPO policy fitted to expert demonstrations by supervised learning).
ALGOS: tuple[str, ...] = ("ppo", "sac", "bc")


@dataclass(frozen=True)
class RLConfig:
    """How to train one algorithm on one environment.

    Args:
        policy: The SB3 policy name (``"MultiInputPolicy"`` for the Dict observations).
        n_envs: Environments stepped together in one ``DummyVecEnv``.
        hyperparameters: Keyword arguments of the SB3 algorithm's constructor.
    """

    policy: str = "MultiInputPolicy"
    n_envs: int = 1
    hyperparameters: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready copy (for the metadata file)."""
        return {
            "policy": self.policy,
            "n_envs": self.n_envs,
            "hyperparameters": copy.deepcopy(self.hyperparameters),
        }


_PPO_PALM = RLConfig(
    policy="MultiInputPolicy",
    n_envs=4,
    hyperparameters={
        "learning_rate": 3e-4,
        "n_steps": 512,
        "batch_size": 64,
        "n_epochs": 10,
        "gamma": 0.999,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
        "use_sde": True,
        "sde_sample_freq": 16,
        "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}},
    },
)

_SAC_PALM = RLConfig(
    policy="MultiInputPolicy",
    n_envs=1,
    hyperparameters={
        "learning_rate": 3e-4,
        "buffer_size": 200_000,
        "learning_starts": 1_000,
        "batch_size": 256,
        "tau": 0.005,
        "gamma": 0.999,
        "train_freq": 1,
        "gradient_steps": 1,
        "ent_coef": "auto",
        "policy_kwargs": {"net_arch": [256, 256]},
    },
)

_PPO_GRASP = RLConfig(
    policy="MultiInputPolicy",
    n_envs=2,
    hyperparameters={**_PPO_PALM.hyperparameters, "n_steps": 2048, "gamma": 0.999},
)

_SAC_GRASP = RLConfig(
    policy="MultiInputPolicy",
    n_envs=1,
    hyperparameters={**_SAC_PALM.hyperparameters, "learning_starts": 4_000},
)

_PPO_CYCLE = RLConfig(
    policy="MultiInputPolicy",
    n_envs=2,
    hyperparameters={
        "learning_rate": 1e-3,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 10,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
        "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "log_std_init": -0.5},
    },
)

_SAC_CYCLE = RLConfig(
    policy="MultiInputPolicy",
    n_envs=2,
    hyperparameters={
        "learning_rate": 1e-3,
        "buffer_size": 50_000,
        "learning_starts": 256,
        "batch_size": 128,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 8,
        "ent_coef": "auto",
        "policy_kwargs": {"net_arch": [64, 64]},
    },
)

_BC = RLConfig(
    policy="MultiInputPolicy",
    n_envs=1,
    hyperparameters={
        "learning_rate": 1e-3,
        "batch_size": 64,
        "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}},
    },
)

#: algo -> config in cycle mode (PalmRoll-v0, ``action_mode="cycle"``).
CYCLE_CONFIGS: dict[str, RLConfig] = {"ppo": _PPO_CYCLE, "sac": _SAC_CYCLE, "bc": _BC}

#: (algo, env_id) -> config.
RL_CONFIGS: dict[tuple[str, str], RLConfig] = {
    ("ppo", "PalmRoll-v0"): _PPO_PALM,
    ("sac", "PalmRoll-v0"): _SAC_PALM,
    ("ppo", "GraspRoll-v0"): _PPO_GRASP,
    ("sac", "GraspRoll-v0"): _SAC_GRASP,
    ("bc", "PalmRoll-v0"): _BC,
    ("bc", "GraspRoll-v0"): _BC,
}


def _bare_id(env_id: str) -> str:
    """``"palm_roll_env:PalmRoll-v0"`` -> ``"PalmRoll-v0"``."""
    return env_id.split(":", 1)[-1]


def get_config(algo: str, env_id: str, action_mode: str | None = None) -> RLConfig:
    """The config of ``algo`` on ``env_id`` (a deep copy: change it freely); with
    ``action_mode="cycle"`` the one of :data:`CYCLE_CONFIGS`.

    Raises:
        ValueError: for an unknown algorithm or an environment without a config.
    """
    algo = algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"algorithm {algo!r} is unknown; choose from {', '.join(ALGOS)}")
    if action_mode == "cycle":
        return copy.deepcopy(CYCLE_CONFIGS[algo])
    key = (algo, _bare_id(env_id))
    if key not in RL_CONFIGS:
        known = sorted({e for _, e in RL_CONFIGS})
        raise ValueError(f"no {algo} config for {env_id!r}; configs exist for {', '.join(known)}")
    return copy.deepcopy(RL_CONFIGS[key])
