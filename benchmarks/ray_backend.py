"""Run the evaluation grid on a Ray cluster: the same rows as :func:`benchmarks.evaluate.run_grid`.

::

    palm-roll-bench evaluate --preset palm --backend ray                     # a local Ray
    ray start --head                                                        # or a cluster...
    palm-roll-bench evaluate --preset palm --backend ray --ray-address auto  # ...joined

:func:`run_grid_ray` splits the grid's episodes into batches of one cell and a few seeds, runs
each batch as a Ray task (one CPU) that keeps one environment per cell in its worker process,
and gathers the rows as they finish; the same (cell, seed) gives the same row as the process
pool, wall time aside. With ``address=None`` it starts a local Ray instance (and shuts it down
after); with an address (``"auto"``, ``"ray://host:10001"``) it joins that cluster, whose nodes
need this package installed. Controllers registered in this process (:func:`~benchmarks.registry
.register_controller`, e.g. :func:`benchmarks.baselines.register_model`) travel with the tasks.

Ray is optional: ``pip install ray``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from benchmarks.evaluate import (
    EpisodeError,
    Progress,
    run_episode,
    run_grid,
    skipped_row,
)
from benchmarks.grid import Cell, Grid
from benchmarks.registry import CONTROLLERS, ControllerSpec, register_controller
from benchmarks.results import open_results, row_columns

__all__ = ["add_arguments", "ray_available", "run_grid_backend", "run_grid_ray", "uses_ray"]

#: The folder that holds the ``benchmarks`` package (put on local Ray workers' PYTHONPATH).
_SOURCE_ROOT = str(Path(__file__).resolve().parent.parent)


def ray_available() -> bool:
    """Whether ``import ray`` works here."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ImportError("the Ray backend needs ray: pip install ray") from None
    return ray


# --- the worker side ------------------------------------------------------------------------
#: Per-worker-process environments: cell -> env (Ray reuses worker processes between tasks).
_WORKER_ENVS: dict[Cell, Any] = {}


def _run_batch(
    tasks: list[tuple[Cell, int]], controllers: dict[str, ControllerSpec]
) -> list[dict[str, Any]]:
    """Run ``tasks`` in this worker; the rows. Registers ``controllers`` the worker lacks."""
    import palm_roll_env  # noqa: F401  (registers the environments)
    from benchmarks.evaluate import make_env

    for name, spec in controllers.items():
        if name not in CONTROLLERS:
            register_controller(name, spec.factory, spec.description, spec.check)
    rows = []
    for cell, seed in tasks:
        skipped = skipped_row(cell, seed)  # a face pair the roll plan rules out: not run
        if skipped is not None:
            rows.append(skipped)
            continue
        env = _WORKER_ENVS.get(cell)
        if env is None:
            env = _WORKER_ENVS[cell] = make_env(cell)
        try:
            rows.append(run_episode(cell, seed, env=env))
        except Exception as exc:
            raise EpisodeError(
                f"episode {cell.controller} {cell.env_id} {cell.kwargs} seed {seed} failed: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
    return rows


# --- the driver side ------------------------------------------------------------------------
def _batches(grid: Grid, batch_size: int) -> list[list[tuple[Cell, int]]]:
    out = []
    for cell in grid.cells:
        seeds = list(grid.seeds)
        for start in range(0, len(seeds), batch_size):
            out.append([(cell, seed) for seed in seeds[start : start + batch_size]])
    return out


def _iter_rows(
    ray: Any, grid: Grid, batch_size: int, controllers: dict[str, ControllerSpec]
) -> Iterator[dict[str, Any]]:
    remote = ray.remote(num_cpus=1, max_retries=0)(_run_batch)
    specs = ray.put(controllers)
    pending = [remote.remote(batch, specs) for batch in _batches(grid, batch_size)]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            try:
                rows = ray.get(done[0])
            except ray.exceptions.RayTaskError as exc:
                cause = exc.as_instanceof_cause()
                if isinstance(cause, EpisodeError):
                    raise EpisodeError(str(cause).splitlines()[-1]) from exc
                raise
            yield from rows
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def run_grid_ray(
    grid: Grid,
    address: str | None = None,
    *,
    num_cpus: int | None = None,
    batch_size: int | None = None,
    jsonl: str | os.PathLike[str] | None = None,
    csv_path: str | os.PathLike[str] | None = None,
    progress: IO[str] | None = sys.stderr,
    runtime_env: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Run every episode of ``grid`` as Ray tasks; the rows in the order they finished.

    Args:
        grid: The cells and seeds.
        address: A Ray cluster to join (``"auto"``, ``"ray://head:10001"``); None uses the Ray
            already initialised in this process, or starts a local one (shut down afterwards).
        num_cpus: CPUs of a local instance this call starts (None: all).
        batch_size: Seeds per task (one cell each); None picks ``ceil(seeds / 4)`` up to 8.
        jsonl: Write each row as a JSON line here as it finishes (overwritten; each row
            flushed and synced, :func:`benchmarks.results.open_results`).
        csv_path: Write each row to this CSV file too.
        progress: Stream of the progress line; None for silence.
        runtime_env: Ray runtime environment of the job, when this call initialises Ray; by
            default a local instance gets this source tree on its workers' ``PYTHONPATH``.
    """
    ray = _import_ray()
    if batch_size is None:
        batch_size = max(1, min(8, -(-len(grid.seeds) // 4)))
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size={batch_size!r} must be an integer >= 1")
    started = False
    if not ray.is_initialized():
        if runtime_env is None and address is None:
            path = os.pathsep.join(p for p in (_SOURCE_ROOT, os.environ.get("PYTHONPATH")) if p)
            runtime_env = {"env_vars": {"PYTHONPATH": path}}
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address is None:
            options["num_cpus"] = num_cpus
        ray.init(address=address, runtime_env=runtime_env, **options)
        started = True
    controllers = {name: CONTROLLERS[name] for name in grid.controllers()}
    columns = row_columns(grid.kwarg_names(), skips=True)
    rows: list[dict[str, Any]] = []
    meter = Progress(len(grid), progress)
    try:
        json_file = None if jsonl is None else Path(jsonl)
        csv_file = None if csv_path is None else Path(csv_path)
        with open_results(json_file, csv_file, columns) as out:
            for row in _iter_rows(ray, grid, batch_size, controllers):
                rows.append(row)
                out.write(row)
                meter.update(row)
    finally:
        if started:
            ray.shutdown()
    return rows


# --- command line ---------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--backend {pool,ray}`` and ``--ray-address ADDR`` to the ``evaluate`` parser."""
    parser.add_argument(
        "--backend",
        choices=("pool", "ray"),
        default="pool",
        help="run episodes in a local process pool (default) or on Ray",
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="Ray cluster to join with --backend ray ('auto', 'ray://host:10001'); "
        "default: start a local Ray with --workers CPUs",
    )


def uses_ray(args: argparse.Namespace) -> bool:
    """Whether parsed ``evaluate`` arguments ask for the Ray backend."""
    return getattr(args, "backend", "pool") == "ray"


def run_grid_backend(
    grid: Grid,
    workers: int = 1,
    *,
    backend: str = "pool",
    ray_address: str | None = None,
    **kwargs: Any,
) -> list[dict[str, Any]]:
    """:func:`~benchmarks.evaluate.run_grid` (``"pool"``) or :func:`run_grid_ray` (``"ray"``).

    With Ray, ``workers`` is the CPU count of the local instance started when no
    ``ray_address`` is given. ``kwargs`` (``jsonl``, ``csv_path``, ``progress``) go to both.
    """
    if backend == "pool":
        if ray_address is not None:
            raise ValueError("--ray-address needs --backend ray")
        return run_grid(grid, workers, **kwargs)
    if backend == "ray":
        if not ray_available():
            raise ValueError("--backend ray needs ray: pip install ray")
        return run_grid_ray(grid, ray_address, num_cpus=workers, **kwargs)
    raise ValueError(f"backend {backend!r} is unknown; choose pool or ray")
