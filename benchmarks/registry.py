"""The controller registry: name -> how to build the controller from its env, and a description.

:data:`CONTROLLERS` holds the built-in controllers (the palm experts, the naive tilt, the full
grasp-and-roll expert) in registration order; :func:`register_controller` adds more. The
shipped RL baselines (``ppo``, ``sac``, ``bc``) register themselves when
:mod:`benchmarks.baselines` is imported, which the ``benchmarks`` package does on import (as
Gymnasium registers its environments when ``gymnasium.envs`` is imported), so that every
``benchmarks`` module and the command line see them. Registration happens in the process
that registers: evaluation workers are forked from it by default, so they see it too, and the
Ray backend ships its registrations with the tasks.

A controller's factory is called with the env of an episode (``factory(env) -> policy``); the
policy has stable-baselines3's ``predict`` and a ``reset`` (:class:`Policy`).
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym

from palm_roll_env.prism import PrismSpec

__all__ = [
    "CONTROLLERS",
    "NO_GRASP",
    "ControllerSpec",
    "ControllerUnavailableError",
    "Policy",
    "PolicyFactory",
    "calibrated_epsilon",
    "check_controller",
    "controller_env_kwargs",
    "controller_names",
    "controller_spec",
    "grasp_refusal",
    "make_controller",
    "register_controller",
]


@runtime_checkable
class Policy(Protocol):
    """What the evaluation needs of a controller: stable-baselines3's ``predict``, ``reset``."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]: ...

    def reset(self) -> None: ...


PolicyFactory = Callable[[gym.Env[Any, Any]], Policy]


class ControllerUnavailableError(ValueError):
    """A registered controller cannot be built here (a missing optional piece)."""


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller: how to build it from an env, and whether it can be built here.

    Args:
        factory: ``factory(env) -> policy``.
        description: One line for ``--help`` and reports.
        check: Raises :class:`ControllerUnavailableError` when the controller cannot be built
            in this installation; None when it always can.
        prepare: ``prepare(prior)`` does, in this process, the work the controller caches per
            process for an env whose object's prior is the prism ``prior`` (a calibration,
            say), so that evaluation workers forked afterwards inherit it instead of each doing
            it again (:func:`benchmarks.grid.prepare_controllers`); None when there is none.
        env_kwargs: ``gymnasium.make`` keywords the controller's environment needs, as
            ``(name, value)`` pairs, laid over every cell's (``(("action_mode", "cycle"),)``
            for a controller that acts through cycle actions).
        refuses: ``refuses(env_id, prior, env_kwargs)`` names why the controller cannot
            attempt a task before running it (``"no_grasp"``: the full expert's grasp planner
            finds no grasp of the prism on its table face), or None when it can; the grid
            skips such cells and counts them by reason (:meth:`benchmarks.grid.Cell.skip_reason`).
    """

    factory: PolicyFactory
    description: str
    check: Callable[[], None] | None = None
    prepare: Callable[[PrismSpec], None] | None = None
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    refuses: Callable[[str, PrismSpec, Mapping[str, Any]], str | None] | None = None


def _calibration_function() -> Callable[[PrismSpec], Any]:
    """``benchmarks.epsilon_loop.calibrate_epsilon_in_loop``, imported when first needed."""
    try:
        module = importlib.import_module("benchmarks.epsilon_loop")
        return module.calibrate_epsilon_in_loop  # type: ignore[no-any-return]
    except (ImportError, AttributeError) as exc:
        raise ControllerUnavailableError(
            "controller 'expert-calibrated' needs "
            "benchmarks.epsilon_loop.calibrate_epsilon_in_loop, which is not available "
            f"({exc})"
        ) from None


@functools.lru_cache(maxsize=64)
def calibrated_epsilon(prism: PrismSpec) -> tuple[float, ...]:
    """The simulator-calibrated epsilon of each landing face of ``prism`` (cached per process).

    Calls ``benchmarks.epsilon_loop.calibrate_epsilon_in_loop(prism)`` (the epsilon that makes
    eqs. 1-3 predict the expert's own apexes), which keeps its own cache on disk.

    Raises:
        ControllerUnavailableError: if the calibration module is not available.
    """
    return tuple(_calibration_function()(prism).per_face)


def _prepare_calibrated(prior: PrismSpec) -> None:
    """The calibration :func:`_expert_calibrated` asks for in an env of object ``prior``."""
    try:
        calibrated_epsilon(prior)
    except ValueError:  # ControllerUnavailableError: the episodes say so
        return


def _expert(epsilon: str) -> PolicyFactory:
    def factory(env: gym.Env[Any, Any]) -> Policy:
        from controllers.palm_policies import PalmExpert

        return PalmExpert(env, epsilon=epsilon)

    return factory


def _expert_calibrated(env: gym.Env[Any, Any]) -> Policy:
    from controllers.palm_policies import PalmExpert

    value = calibrated_epsilon(env.unwrapped.prior.prism)  # type: ignore[attr-defined]
    return PalmExpert(env, epsilon=value)


def _full_expert(corrections: bool) -> PolicyFactory:
    def factory(env: gym.Env[Any, Any]) -> Policy:
        from controllers.expert_policy import ExpertPolicy

        return ExpertPolicy(env, corrections=corrections)

    return factory


#: The skip reason of a GraspRoll-v0 task whose prism the full expert's grasp cannot hold.
NO_GRASP = "no_grasp"


def grasp_refusal(env_id: str, prior: PrismSpec, env_kwargs: Mapping[str, Any]) -> str | None:
    """:data:`NO_GRASP` when the full expert would start palm-down over the table
    (GraspRoll-v0) and its grasp planner finds no pair of opposing faces across the hand and
    within its span as the prism rests on its initial face
    (:func:`controllers.grasp.table_grasp`)."""
    if env_id != "GraspRoll-v0":
        return None
    from controllers.expert_config import DEFAULT_EXPERT_CONFIG
    from controllers.grasp import NoGraspError, table_grasp

    try:
        table_grasp(prior, int(env_kwargs.get("initial_face", 0)), DEFAULT_EXPERT_CONFIG.grasp_span)
    except NoGraspError:
        return NO_GRASP
    except ValueError:  # not a face of the prism: the env says so when it is made
        return None
    return None


def _naive(env: gym.Env[Any, Any]) -> Policy:
    from controllers.palm_policies import NaiveTilt

    return NaiveTilt(env)


def _cycle_expert(env: gym.Env[Any, Any]) -> Policy:
    from controllers.cycle_expert import CycleExpert

    value = calibrated_epsilon(env.unwrapped.prior.prism)  # type: ignore[attr-defined]
    return CycleExpert(env, epsilon="calibrated", epsilon_value=value)


def _check_calibration() -> None:
    _calibration_function()


#: name -> controller; extend with :func:`register_controller`.
CONTROLLERS: dict[str, ControllerSpec] = {
    "expert": ControllerSpec(
        _expert("online"), "PalmExpert, epsilon learned online from the episode (the default)"
    ),
    "expert-calibrated": ControllerSpec(
        _expert_calibrated,
        "PalmExpert, epsilon calibrated offline in its own closed loop (benchmarks.epsilon_loop)",
        _check_calibration,
        _prepare_calibrated,
    ),
    "expert-impact": ControllerSpec(
        _expert("impact"), "PalmExpert, rigid-impact epsilon (1/16 for a cube)"
    ),
    "expert-paper": ControllerSpec(_expert("paper"), "PalmExpert, the paper's epsilon 0.5"),
    "naive": ControllerSpec(_naive, "NaiveTilt: each cycle tilt just above 90 deg - phi1"),
    "expert-cycle": ControllerSpec(
        _cycle_expert,
        "CycleExpert: the paper's rule through cycle actions (action_mode='cycle')",
        _check_calibration,
        _prepare_calibrated,
        (("action_mode", "cycle"),),
    ),
    # The full expert rolls with PalmExpert's online epsilon (its default).
    "expert-grasp": ControllerSpec(
        _full_expert(True),
        "ExpertPolicy: grasp, turn, release, roll, finger corrections",
        refuses=grasp_refusal,
    ),
    "expert-grasp-nocorr": ControllerSpec(
        _full_expert(False),
        "ExpertPolicy with the finger corrections switched off",
        refuses=grasp_refusal,
    ),
}


def register_controller(
    name: str,
    factory: PolicyFactory,
    description: str = "",
    check: Callable[[], None] | None = None,
    *,
    replace: bool = False,
    prepare: Callable[[PrismSpec], None] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    refuses: Callable[[str, PrismSpec, Mapping[str, Any]], str | None] | None = None,
) -> None:
    """Add controller ``name`` (``factory(env) -> policy``) to :data:`CONTROLLERS`;
    ``env_kwargs``: the env keywords it needs; ``refuses``: which tasks it skips (see
    :class:`ControllerSpec`; a variant of the full expert passes :func:`grasp_refusal`)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"controller name must be a non-empty string, got {name!r}")
    if name in CONTROLLERS and not replace:
        raise ValueError(f"controller {name!r} is already registered (pass replace=True)")
    pairs = tuple(sorted((env_kwargs or {}).items()))
    CONTROLLERS[name] = ControllerSpec(factory, description, check, prepare, pairs, refuses)


def controller_env_kwargs(name: str) -> dict[str, Any]:
    """The ``gymnasium.make`` keywords controller ``name`` needs (laid over a cell's)."""
    return dict(controller_spec(name).env_kwargs)


def controller_names() -> tuple[str, ...]:
    """The registered controller names, in registration order."""
    return tuple(CONTROLLERS)


def controller_spec(name: str) -> ControllerSpec:
    """The registration of controller ``name``.

    Raises:
        ValueError: ``name`` is not registered; the message lists the names that are.
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ValueError(
            f"controller {name!r} is unknown; choose from {', '.join(CONTROLLERS)}"
        ) from None


def check_controller(name: str) -> None:
    """Raise ValueError if ``name`` is unknown, ControllerUnavailableError if not buildable."""
    spec = controller_spec(name)
    if spec.check is not None:
        spec.check()


def make_controller(name: str, env: gym.Env[Any, Any]) -> Policy:
    """Build controller ``name`` for ``env``."""
    return controller_spec(name).factory(env)
