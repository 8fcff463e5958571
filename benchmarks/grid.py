"""The evaluation grid: cells (controller x environment configuration) crossed with seeds.

A :class:`Cell` names a controller of :data:`benchmarks.registry.CONTROLLERS`, a Gymnasium
environment id and the keyword arguments given to ``gymnasium.make`` (``prism``,
``initial_face``, ``target_face``, ``mass``, ``friction``, ``vision_noise_std``,
``com_offset``, ...). A :class:`Grid` is a tuple of cells and a tuple of seeds; every cell runs
once per seed.

Grids come from lists per axis (:func:`product_grid`, a cartesian product, as the command
line builds them) or from a named preset (:data:`PRESETS`; ``"palm"`` is the paper's grid,
``"grasp-generalization"`` the family prisms on GraspRoll-v0).

The controllers are named in :mod:`benchmarks.registry`.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym
import numpy as np

from benchmarks.registry import controller_spec
from controllers.grasp import landing_face
from palm_roll_env.catalogue import prism_names
from palm_roll_env.prism import PrismSpec
from palm_roll_env.prism_family import family_name, prism_by_name
from palm_roll_env.roll_env import RollEnv, prior_prism, simulated_object
from palm_roll_env.roll_plan import RollDirection, RollPlan
from palm_roll_env.validation import integer

__all__ = [
    "COMPARISON_CONTROLLERS",
    "DEFAULT_ENV_ID",
    "GENERALIZATION_FAMILY_SEED",
    "GENERALIZATION_FAMILY_SIZE",
    "GENERALIZATION_NOISE",
    "GENERALIZATION_STOPS",
    "GRASP_ENV_ID",
    "GRASP_GENERALIZATION_CONTROLLERS",
    "PALM_CASES",
    "PALM_CONTROLLERS",
    "PALM_MASSES",
    "PRESETS",
    "PRESET_CONTROLLERS",
    "PRESET_OPTIONS",
    "Cell",
    "Grid",
    "catalogue_faces_grid",
    "comparison_grid",
    "generalization_grid",
    "grasp_generalization_grid",
    "palm_grid",
    "prepare_controllers",
    "preset_grid",
    "product_grid",
    "seed_list",
]

DEFAULT_ENV_ID = "PalmRoll-v0"
#: The environment of the grasp presets.
GRASP_ENV_ID = "GraspRoll-v0"


# --- cells and grids ------------------------------------------------------------------------
def prepare_controllers(cells: Iterable[Cell]) -> None:
    """Run the ``prepare`` of each distinct cell's controller with the prior of the cell's
    object (:attr:`benchmarks.registry.ControllerSpec.prepare`), unless the cell has none
    to know beforehand (:meth:`Cell.prior`)."""
    for cell in dict.fromkeys(cells):
        prepare = controller_spec(cell.controller).prepare
        prior = None if prepare is None else cell.prior()
        if prepare is not None and prior is not None:
            prepare(prior)


def _frozen(value: Any, name: str = "value") -> Any:
    """A hashable form of a keyword value: sequences and arrays become tuples."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v, name) for v in value)
    if isinstance(value, Mapping):
        raise ValueError(
            f"{name} is a mapping; cells must be hashable: give a frozen value "
            "(for randomize, palm_roll_env.Randomization(...))"
        )
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class Cell:
    """One configuration to evaluate: a controller in an environment.

    Args:
        controller: A name of :data:`benchmarks.registry.CONTROLLERS`.
        env_id: The Gymnasium id (``PalmRoll-v0`` or ``GraspRoll-v0``).
        env_kwargs: The ``gymnasium.make`` keyword arguments as sorted ``(name, value)``
            pairs (hashable); build cells with :meth:`make` to get this form.
        max_episode_steps: Override of the registered time limit; None keeps it.
    """

    controller: str
    env_id: str = DEFAULT_ENV_ID
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    max_episode_steps: int | None = None

    @classmethod
    def make(
        cls,
        controller: str,
        env_id: str = DEFAULT_ENV_ID,
        *,
        max_episode_steps: int | None = None,
        **env_kwargs: Any,
    ) -> Cell:
        """A cell from plain keyword arguments (lists become tuples, keys are sorted)."""
        controller_spec(controller)
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, numbers.Integral)
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps={max_episode_steps!r} must be an integer >= 1")
        kwargs = tuple(sorted((k, _frozen(v, f"env keyword {k!r}")) for k, v in env_kwargs.items()))
        return cls(
            controller,
            env_id,
            kwargs,
            None if max_episode_steps is None else int(max_episode_steps),
        )

    @property
    def kwargs(self) -> dict[str, Any]:
        """The ``gymnasium.make`` keyword arguments as a dict."""
        return dict(self.env_kwargs)

    def with_controller(self, controller: str) -> Cell:
        """The same configuration with another controller."""
        controller_spec(controller)
        return Cell(controller, self.env_id, self.env_kwargs, self.max_episode_steps)

    def prism_spec(self) -> PrismSpec:
        """The prism of the cell (``"cube"`` when the cell does not name one; a catalogue or a
        family name, :func:`palm_roll_env.prism_family.prism_by_name`)."""
        prism = self.kwargs.get("prism", "cube")
        return prism if isinstance(prism, PrismSpec) else prism_by_name(prism)

    def _roll_env_class(self) -> type[RollEnv] | None:
        """The class of the cell's env when it is a RollEnv, else None."""
        try:
            entry = gym.spec(self.env_id).entry_point
            env_class = gym.envs.registration.load_env_creator(entry)  # type: ignore[arg-type]
        except (gym.error.Error, AttributeError, ImportError, ValueError):
            return None
        if isinstance(env_class, type) and issubclass(env_class, RollEnv):
            return cast("type[RollEnv]", env_class)
        return None

    def simulated_object(self) -> PrismSpec:
        """The object the cell's env simulates (before any randomisation).

        Raises:
            ValueError: the env would refuse the arguments.
        """
        kwargs = self.kwargs
        return simulated_object(
            kwargs.get("prism", "cube"),
            kwargs.get("mass"),
            kwargs.get("friction"),
            kwargs.get("com_offset"),
        )

    def prior(self) -> PrismSpec | None:
        """The object's prior the cell's env gives its controller, worked out without building
        the env; None for a randomised cell (each episode's prior is the object drawn at its
        reset) or arguments the env refuses (the episode reports those)."""
        if self.kwargs.get("randomize") is not None:
            return None
        try:
            return prior_prism(self.simulated_object(), self.kwargs.get("prior_mass"))
        except ValueError:
            return None

    def roll_plan(self) -> RollPlan | None:
        """The plan the cell's env judges its face pair by, worked out without building the
        env (:meth:`RollEnv.plan_face_pair`); None when the env is no RollEnv or its
        arguments are invalid (the env will say so when it is made)."""
        env_class = self._roll_env_class()
        if env_class is None:
            return None
        kwargs = self.kwargs
        try:
            return env_class.plan_face_pair(
                self.simulated_object(),
                kwargs.get("initial_face", 0),
                kwargs.get("target_face", 2),
                kwargs.get("drop_spot"),
                kwargs.get("roll_direction"),
            )
        except ValueError:
            return None

    def refusal(self) -> RollPlan | None:
        """The plan for which the cell's env would refuse its face pair (raising
        ``UnreachableRollError``); None when it accepts it. The grid skips such cells."""
        if self.kwargs.get("require_reachable", True) is False:
            return None
        plan = self.roll_plan()
        env_class = self._roll_env_class()
        if plan is None or env_class is None:
            return None
        return plan if env_class.refuses(plan) else None

    def skip_reason(self) -> str | None:
        """Why the grid skips the cell before running it, or None: the reason of the plan for
        which its env refuses the face pair (:meth:`refusal`), else the reason its controller
        cannot attempt the task (:attr:`benchmarks.registry.ControllerSpec.refuses`:
        ``"no_grasp"`` when the full expert's grasp planner finds no grasp of the prism on its
        table face)."""
        plan = self.refusal()
        if plan is not None and plan.reason is not None:
            return plan.reason.value
        refuses = controller_spec(self.controller).refuses
        prior = None if refuses is None else self.prior()
        if refuses is None or prior is None:
            return None
        return refuses(self.env_id, prior, self.kwargs)

    @property
    def faces(self) -> int:
        """Faces to roll: the target relative to the initial face, in rolling order; negative
        for a roll toward the wrist (the hull edges the roll's plan lands on, passed-over ones
        included)."""
        kwargs = self.kwargs
        n = self.prism_spec().n_faces
        forward = (int(kwargs.get("target_face", 2)) - int(kwargs.get("initial_face", 0))) % n
        env_class = self._roll_env_class()
        plan = self.roll_plan() if env_class is not None and env_class.plans_roll else None
        if plan is not None and plan.direction is RollDirection.BACKWARD:
            return -plan.n_cycles
        return forward


def seed_list(seeds: int | Iterable[int], first: int = 0) -> tuple[int, ...]:
    """``seeds`` seeds ``first, first + 1, ...`` from a count, or the given seeds checked."""
    if isinstance(seeds, numbers.Integral) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds={seeds!r} must be a count >= 1")
        if first < 0:
            raise ValueError(f"first seed {first!r} must be >= 0")
        return tuple(range(int(first), int(first) + int(seeds)))
    out = tuple(seeds)  # type: ignore[arg-type]
    for seed in out:
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed {seed!r} must be an integer >= 0")
    if not out:
        raise ValueError("give at least one seed")
    return tuple(dict.fromkeys(int(s) for s in out))


@dataclass(frozen=True)
class Grid:
    """Cells crossed with seeds: ``len(grid)`` episodes, listed by :meth:`episodes`."""

    cells: tuple[Cell, ...]
    seeds: tuple[int, ...] = field(default=(0,))

    def __post_init__(self) -> None:
        if not self.cells:
            raise ValueError("a grid needs at least one cell")
        object.__setattr__(self, "cells", tuple(dict.fromkeys(self.cells)))
        object.__setattr__(self, "seeds", seed_list(self.seeds))

    def __len__(self) -> int:
        return len(self.cells) * len(self.seeds)

    def episodes(self) -> list[tuple[Cell, int]]:
        """Every (cell, seed), cell-major."""
        return [(cell, seed) for cell in self.cells for seed in self.seeds]

    def controllers(self) -> tuple[str, ...]:
        """The controllers of the grid, in order of first appearance."""
        return tuple(dict.fromkeys(cell.controller for cell in self.cells))

    def kwarg_names(self) -> tuple[str, ...]:
        """Every env keyword any cell sets, in order of first appearance."""
        names = (name for cell in self.cells for name, _ in cell.env_kwargs)
        return tuple(dict.fromkeys(names))

    def with_controllers(self, controllers: Sequence[str]) -> Grid:
        """The grid's configurations, each run by every controller of ``controllers``."""
        if not controllers:
            raise ValueError("give at least one controller")
        configs = dict.fromkeys(cell.with_controller(controllers[0]) for cell in self.cells)
        cells = tuple(cell.with_controller(c) for cell in configs for c in controllers)
        return Grid(cells, self.seeds)


def _unique(name: str, values: Iterable[Any]) -> list[Any]:
    out = list(dict.fromkeys(_frozen(v, name) for v in values))
    if not out:
        raise ValueError(f"{name} must list at least one value")
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _positive_or_none(name: str, values: Iterable[float | None]) -> list[float | None]:
    out = _unique(name, values)
    for value in out:
        if value is not None and not (_is_number(value) and value > 0):
            raise ValueError(f"{name}: {value!r} is not allowed; give numbers > 0")
    return [None if v is None else float(v) for v in out]


#: The ``gymnasium.make`` keywords :func:`product_grid`'s axes set.
_AXIS_KWARGS = (
    "prism",
    "initial_face",
    "target_face",
    "vision_noise_std",
    "mass",
    "friction",
    "com_offset",
)


def product_grid(
    controllers: Sequence[str] = ("expert",),
    prisms: Sequence[str] = ("cube",),
    faces: Sequence[int] = (2,),
    masses: Sequence[float | None] = (None,),
    frictions: Sequence[float | None] = (None,),
    noise: Sequence[float] = (0.0,),
    com_offsets: Sequence[Sequence[float] | None] = (None,),
    seeds: int | Iterable[int] = 1,
    *,
    env_id: str = DEFAULT_ENV_ID,
    initial_face: int = 0,
    max_episode_steps: int | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Grid:
    """The cartesian product of the axes, as the command line builds it.

    ``env_kwargs`` are further ``gymnasium.make`` keywords given to every cell (for instance
    ``{"rough_faces": 0.001, "end_tilt": 0.05}``, the paper's Fig. 8); they may not repeat a
    keyword an axis sets.

    ``faces`` counts the faces to roll: the target face is ``(initial_face + faces) mod n``
    for a prism of n faces, with ``1 <= faces < n``. A None mass, friction or COM offset keeps
    the prism's own (the keyword is not passed). ``seeds`` is a count (0, 1, ...) or a list.
    """
    controllers = _unique("controllers", controllers)
    for name in controllers:
        controller_spec(name)
    known = prism_names()
    prisms = _unique("prisms", prisms)
    for prism in prisms:
        try:
            prism_by_name(prism)
        except ValueError:
            raise ValueError(
                f"prism {prism!r} is unknown; choose from {', '.join(known)} or a family name "
                "family:<seed>:<index>"
            ) from None
    faces = _unique("faces", faces)
    masses = _positive_or_none("masses", masses)
    frictions = _positive_or_none("frictions", frictions)
    noise = _unique("noise", noise)
    for value in noise:
        if not (_is_number(value) and value >= 0):
            raise ValueError(f"noise: {value!r} is not allowed; give standard deviations >= 0 (m)")
    offsets = _unique("com_offsets", com_offsets)
    for offset in offsets:
        if offset is not None and len(offset) != 3:
            raise ValueError(f"com_offset {offset!r} must be 3 numbers (m) or None")
    if isinstance(initial_face, bool) or not isinstance(initial_face, numbers.Integral):
        raise ValueError(f"initial_face={initial_face!r} must be an integer")
    extra = dict(env_kwargs or {})
    taken = sorted(set(extra) & set(_AXIS_KWARGS))
    if taken:
        raise ValueError(f"env_kwargs {taken} are set by the grid's axes; use the axes instead")

    cells = []
    axes = itertools.product(prisms, faces, masses, frictions, noise, offsets, controllers)
    for prism, n_roll, mass, friction, std, offset, controller in axes:
        n = prism_by_name(prism).n_faces
        if isinstance(n_roll, bool) or not isinstance(n_roll, numbers.Integral):
            raise ValueError(f"faces: {n_roll!r} is not allowed; give integers")
        if not 1 <= n_roll < n:
            raise ValueError(f"faces: {n_roll} is not allowed for {prism!r}; give 1 to {n - 1}")
        if not 0 <= initial_face < n:
            raise ValueError(f"initial_face={initial_face} is not a face of {prism!r} (0-{n - 1})")
        kwargs: dict[str, Any] = {
            "prism": prism,
            "initial_face": int(initial_face),
            "target_face": (int(initial_face) + int(n_roll)) % n,
            "vision_noise_std": float(std),
        }
        optional = {"mass": mass, "friction": friction, "com_offset": offset}
        kwargs.update({k: v for k, v in optional.items() if v is not None})
        kwargs.update(extra)
        cells.append(Cell.make(controller, env_id, max_episode_steps=max_episode_steps, **kwargs))
    return Grid(tuple(cells), seed_list(seeds))


#: The paper's palm cases (Section VII): (prism, faces to roll, friction).
#: (prism, faces to roll, friction, initial face). The trapezoid starts on a leg (face 1): on
#: its wide base (face 0) it would tip over only at 57.3 deg, beyond the friction bound
#: atan(1.5) = 56.3 deg, so no palm tilt can start it rolling from there.
PALM_CASES: tuple[tuple[str, int, float, int], ...] = (
    ("cube", 1, 1.5, 0),
    ("cube", 2, 1.5, 0),
    ("cube", 3, 1.5, 0),
    ("trapezoid", 2, 1.5, 1),
    ("star", 2, 1.5, 0),
    ("cube_offset_com", 2, 1.5, 0),
    ("cube", 2, 1.0, 0),  # "smaller mu such as 1.0 ... rolling the cube twice"
)
#: The masses (kg) every palm case runs at ("mass ranging from 0.1kg to 1.0kg").
PALM_MASSES: tuple[float, ...] = (0.1, 0.5, 1.0)
PALM_CONTROLLERS: tuple[str, ...] = ("expert", "expert-impact", "expert-paper", "naive")


def palm_grid(
    controllers: Sequence[str] = PALM_CONTROLLERS,
    seeds: int | Iterable[int] = 10,
    *,
    max_episode_steps: int | None = None,
) -> Grid:
    """The paper's palm grid: :data:`PALM_CASES` x :data:`PALM_MASSES`, no vision noise.

    PalmRoll-v0 from each case's initial face; 7 cases x 3 masses = 21 configurations per
    controller.
    """
    cases = (
        {
            "prisms": [prism],
            "faces": [n_roll],
            "masses": PALM_MASSES,
            "frictions": [friction],
            "noise": [0.0],
            "initial_face": initial,
        }
        for prism, n_roll, friction, initial in PALM_CASES
    )
    return _joined(controllers, cases, seeds, max_episode_steps)


#: (prism, initial face) of the comparison grid, each rolled two faces (the trapezoid from a
#: leg, as in PALM_CASES).
COMPARISON_SHAPES: tuple[tuple[str, int], ...] = (("cube", 0), ("trapezoid", 1), ("star", 0))
COMPARISON_NOISE: tuple[float, ...] = (0.0, 0.002, 0.005, 0.008)
COMPARISON_MASSES: tuple[float, ...] = (0.1, 0.5, 1.0)
COMPARISON_FRICTIONS: tuple[float, ...] = (1.0, 1.5)
COMPARISON_CONTROLLERS: tuple[str, ...] = ("expert", "naive", "ppo", "sac")


def comparison_grid(
    controllers: Sequence[str] = COMPARISON_CONTROLLERS,
    seeds: int | Iterable[int] = 20,
    *,
    max_episode_steps: int | None = None,
) -> Grid:
    """The README's comparison on PalmRoll-v0: controllers x vision noise {0, 2, 5, 8 mm} x
    mass {0.1, 0.5, 1.0 kg} x friction {1.0, 1.5} x shape {cube, trapezoid, star}, two faces.
    """
    cases = (
        {
            "prisms": [prism],
            "faces": [2],
            "masses": COMPARISON_MASSES,
            "frictions": COMPARISON_FRICTIONS,
            "noise": COMPARISON_NOISE,
            "initial_face": initial,
        }
        for prism, initial in COMPARISON_SHAPES
    )
    return _joined(controllers, cases, seeds, max_episode_steps)


def _joined(
    controllers: Sequence[str],
    cases: Iterable[Mapping[str, Any]],
    seeds: int | Iterable[int],
    max_episode_steps: int | None,
) -> Grid:
    """The cells of :func:`product_grid` for each case's axes, one grid after the other."""
    grids = [
        product_grid(controllers, seeds=seeds, max_episode_steps=max_episode_steps, **case)
        for case in cases
    ]
    return Grid(tuple(cell for grid in grids for cell in grid.cells), grids[0].seeds)


#: The generalization preset's default family seed and size (prisms of
#: :class:`palm_roll_env.prism_family.PrismFamily`, never tuned on: give a fresh
#: ``family_seed`` for a measurement).
GENERALIZATION_FAMILY_SEED: int = 2026
GENERALIZATION_FAMILY_SIZE: int = 20
#: Faces each family prism is rolled: to the 1st, 2nd and 3rd face it can rest on, each way.
GENERALIZATION_STOPS: tuple[int, ...] = (1, 2, 3)
#: Vision noise (m) of the generalization preset.
GENERALIZATION_NOISE: tuple[float, ...] = (0.0, 0.005)


def _stop(prism: PrismSpec, initial: int, stops: int, direction: RollDirection) -> int | None:
    """The ``stops``-th face the prism can rest on from ``initial`` in ``direction`` (None
    when it comes back round to ``initial`` first)."""
    n = prism.n_faces
    face, found = initial, 0
    for _ in range(n):
        face = (face + direction.sign) % n
        if face == initial:
            return None
        if prism.is_stable(face):
            found += 1
            if found == stops:
                return face
    return None


def _family_starts(family_seed: int, family_size: int) -> list[tuple[str, PrismSpec, int]]:
    """(name, prism, initial face) of family prisms ``0 .. family_size - 1`` of
    ``family_seed``, each starting on the lowest-numbered face it can rest on."""
    family_size = integer("family_size", family_size, minimum=1)
    family_seed = integer("family_seed", family_seed, minimum=0)
    starts = []
    for index in range(family_size):
        name = family_name(family_seed, index)
        prism = prism_by_name(name)
        starts.append((name, prism, next(f for f in range(prism.n_faces) if prism.is_stable(f))))
    return starts


def generalization_grid(
    controllers: Sequence[str] = ("expert",),
    seeds: int | Iterable[int] = 1,
    *,
    max_episode_steps: int | None = None,
    family_seed: int = GENERALIZATION_FAMILY_SEED,
    family_size: int = GENERALIZATION_FAMILY_SIZE,
) -> Grid:
    """Prisms of the procedural family rolled 1, 2 and 3 faces, both ways, at 0 and 5 mm noise.

    PalmRoll-v0; prism i is ``family:<family_seed>:<i>`` (:mod:`palm_roll_env.prism_family`),
    i < ``family_size``; each starts on the lowest-numbered face it can rest on and is rolled
    to the 1st, 2nd and 3rd face it can rest on in each direction (``roll_direction``
    "forward" and "backward"; a target that comes back round to the start is not drawn), at
    each :data:`GENERALIZATION_NOISE`. Up to 12 configurations per prism and controller. The
    pairs the roll's plan rules out stay in the grid: :func:`benchmarks.evaluate.run_grid`
    skips them before running and counts them by reason.
    """
    starts = _family_starts(family_seed, family_size)
    controllers = _unique("controllers", controllers)
    cells = []
    for name, prism, initial in starts:
        for stops, direction, std, controller in itertools.product(
            GENERALIZATION_STOPS, RollDirection, GENERALIZATION_NOISE, controllers
        ):
            target = _stop(prism, initial, stops, direction)
            if target is None:
                continue
            cells.append(
                _roll_cell(
                    controller,
                    name,
                    initial,
                    target,
                    max_episode_steps,
                    roll_direction=direction.name.lower(),
                    vision_noise_std=float(std),
                )
            )
    return Grid(tuple(cells), seed_list(seeds))


#: The controller of the grasp-generalization preset.
GRASP_GENERALIZATION_CONTROLLERS: tuple[str, ...] = ("expert-grasp",)


def grasp_generalization_grid(
    controllers: Sequence[str] = GRASP_GENERALIZATION_CONTROLLERS,
    seeds: int | Iterable[int] = 1,
    *,
    max_episode_steps: int | None = None,
    family_seed: int = GENERALIZATION_FAMILY_SEED,
    family_size: int = GENERALIZATION_FAMILY_SIZE,
) -> Grid:
    """The generalization preset's family prisms on GraspRoll-v0: grasped off the table,
    dropped on the palm and rolled to the 1st, 2nd and 3rd face after the one that lands.

    Prism i is ``family:<family_seed>:<i>``, i < ``family_size``; each rests on the table on
    the lowest-numbered face it can rest on (``initial_face``). On GraspRoll-v0 that face is
    only the table's: the roll after the drop starts from the face the grasp turns toward the
    palm, the one on top on the table (:func:`controllers.grasp.landing_face`),
    and the targets are the 1st, 2nd and 3rd face after it (rolling order) that the prism can
    rest on (a target that comes back round to the landing face is not drawn); no
    ``roll_direction`` (GraspRoll-v0 refuses one: the expert plans the roll once the object
    has landed). Each at every :data:`GENERALIZATION_NOISE`: up to 6 configurations per prism
    and controller. A prism the expert's grasp planner cannot hold on its table face stays
    in the grid: :func:`benchmarks.evaluate.run_grid` skips it before running, counted as
    "no_grasp" (:meth:`Cell.skip_reason`).
    """
    starts = _family_starts(family_seed, family_size)
    controllers = _unique("controllers", controllers)
    cells = []
    for name, prism, initial in starts:
        landing = landing_face(prism, initial)
        for stops, std, controller in itertools.product(
            GENERALIZATION_STOPS, GENERALIZATION_NOISE, controllers
        ):
            target = _stop(prism, landing, stops, RollDirection.FORWARD)
            if target is None:
                continue
            cells.append(
                Cell.make(
                    controller,
                    GRASP_ENV_ID,
                    max_episode_steps=max_episode_steps,
                    prism=name,
                    initial_face=initial,
                    target_face=target,
                    vision_noise_std=float(std),
                )
            )
    return Grid(tuple(cells), seed_list(seeds))


#: Faces each catalogue prism is rolled by the catalogue-faces preset.
CATALOGUE_FACE_STEPS: tuple[int, ...] = (1, 2, 3)


def catalogue_faces_grid(
    controllers: Sequence[str] = ("expert",),
    seeds: int | Iterable[int] = 4,
    *,
    max_episode_steps: int | None = None,
) -> Grid:
    """Every catalogue prism rolled 1, 2 and 3 faces from every face it can rest on.

    PalmRoll-v0, no vision noise, the prism's own mass and friction; the target is
    ``(initial + k) mod n`` for k in :data:`CATALOGUE_FACE_STEPS` (k < n), kept only when the
    prism can rest on it; the direction is left to the roll's plan (the env's default). The
    pairs the plan rules out stay in the grid and are skipped (counted by reason) when run.
    """
    controllers = _unique("controllers", controllers)
    cells = []
    for name in prism_names():
        prism = prism_by_name(name)
        n = prism.n_faces
        for initial, steps, controller in itertools.product(
            range(n), CATALOGUE_FACE_STEPS, controllers
        ):
            target = (initial + steps) % n
            if steps >= n or not (prism.is_stable(initial) and prism.is_stable(target)):
                continue
            cells.append(_roll_cell(controller, name, initial, target, max_episode_steps))
    return Grid(tuple(cells), seed_list(seeds))


def _roll_cell(
    controller: str,
    prism: str,
    initial: int,
    target: int,
    max_episode_steps: int | None,
    **env_kwargs: Any,
) -> Cell:
    """The PalmRoll-v0 cell rolling ``prism`` from face ``initial`` to ``target``."""
    return Cell.make(
        controller,
        DEFAULT_ENV_ID,
        max_episode_steps=max_episode_steps,
        prism=prism,
        initial_face=initial,
        target_face=target,
        **env_kwargs,
    )


#: name -> grid builder ``(controllers, seeds, max_episode_steps=...) -> Grid``.
PRESETS: dict[str, Callable[..., Grid]] = {
    "palm": palm_grid,
    "comparison": comparison_grid,
    "generalization": generalization_grid,
    "grasp-generalization": grasp_generalization_grid,
    "catalogue-faces": catalogue_faces_grid,
}
PRESET_CONTROLLERS: dict[str, tuple[str, ...]] = {
    "palm": PALM_CONTROLLERS,
    "comparison": COMPARISON_CONTROLLERS,
    "generalization": ("expert",),
    "grasp-generalization": GRASP_GENERALIZATION_CONTROLLERS,
    "catalogue-faces": ("expert",),
}
#: Options only some presets take (``preset_grid(..., **options)``), by preset.
PRESET_OPTIONS: dict[str, tuple[str, ...]] = {
    "generalization": ("family_seed", "family_size"),
    "grasp-generalization": ("family_seed", "family_size"),
}


def preset_grid(
    name: str,
    controllers: Sequence[str] | None = None,
    seeds: int | Iterable[int] | None = None,
    *,
    max_episode_steps: int | None = None,
    **options: Any,
) -> Grid:
    """The preset grid ``name``, with its own controllers unless ``controllers`` is given, and
    its own seeds (its builder's default count) unless ``seeds`` is given.

    ``options`` go to the preset's builder; only those of :data:`PRESET_OPTIONS` are allowed
    (the generalization presets' ``family_seed`` and ``family_size``); a None one is dropped.
    """
    try:
        builder = PRESETS[name]
    except KeyError:
        raise ValueError(f"preset {name!r} is unknown; choose from {', '.join(PRESETS)}") from None
    given = {k: v for k, v in options.items() if v is not None}
    allowed = PRESET_OPTIONS.get(name, ())
    extra = sorted(set(given) - set(allowed))
    if extra:
        raise ValueError(
            f"preset {name!r} does not take {', '.join(extra)}; it takes "
            f"{', '.join(allowed) or 'no options'}"
        )
    chosen = PRESET_CONTROLLERS.get(name, ("expert",)) if controllers is None else controllers
    if seeds is not None:
        given["seeds"] = seeds
    return builder(chosen, max_episode_steps=max_episode_steps, **given)  # type: ignore[no-any-return]
