"""The benchmark of palm-roll-env: evaluation grids, result rows, success tables, Fig. 7.

The command line is ``palm-roll-bench`` (:mod:`benchmarks.cli`); the pieces are:

* :mod:`benchmarks.registry` -- the controllers by name (the RL baselines of
  :mod:`benchmarks.baselines` register when this package is imported);
* :mod:`benchmarks.grid` -- cells (controller x environment keywords) x seeds, the presets;
* :mod:`benchmarks.results` -- the results format: a row's columns, the files' reader and writer;
* :mod:`benchmarks.evaluate` -- one episode to one result row, a grid to a results file;
* :mod:`benchmarks.report` -- the markdown success-rate table;
* :mod:`benchmarks.fig7` -- the paper's Fig. 7, palm tilt over time.
"""

from __future__ import annotations

# The shipped RL baselines ("ppo", "sac", "bc") register themselves in the controller registry.
import benchmarks.baselines  # noqa: F401
from benchmarks.confidence import wilson_interval
from benchmarks.evaluate import EpisodeError, run_episode, run_grid
from benchmarks.fig7 import fig7, run_fig7
from benchmarks.grid import PRESETS, Cell, Grid, preset_grid, product_grid
from benchmarks.registry import (
    CONTROLLERS,
    ControllerUnavailableError,
    make_controller,
    register_controller,
)
from benchmarks.report import outcome_summary, success_table
from benchmarks.results import ROW_COLUMNS, ResultRow, read_results

__all__ = [
    "CONTROLLERS",
    "PRESETS",
    "ROW_COLUMNS",
    "Cell",
    "ControllerUnavailableError",
    "EpisodeError",
    "Grid",
    "ResultRow",
    "fig7",
    "make_controller",
    "outcome_summary",
    "preset_grid",
    "product_grid",
    "read_results",
    "register_controller",
    "run_episode",
    "run_fig7",
    "run_grid",
    "success_table",
    "wilson_interval",
]
