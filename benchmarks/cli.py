"""``palm-roll-bench``: evaluate controllers on a grid, report success rates, draw Fig. 7.

::

    palm-roll-bench evaluate --preset palm --seeds 10 --workers 8 --out results.jsonl
    palm-roll-bench evaluate --preset grasp-generalization --family-seed 7 --family-size 10
    palm-roll-bench evaluate --controllers expert naive --prisms cube star --faces 1 2 \\
        --masses 0.1 1.0 --seeds 5 --csv results.csv
    palm-roll-bench report --results results.jsonl [--out table.md]
    palm-roll-bench fig7 --out fig7.png
    palm-roll-bench perf --out perf.json [--quick]
    palm-roll-bench landing --prisms cube star --masses 0.1 1.0 --seeds 5
    palm-roll-bench --version

(``python -m benchmarks.cli`` is the same.) A bad option or argument ends the command with one
line on stderr and exit status 2; nothing is run and nothing is written. A failure while running
is one line and exit status 1 (``PALM_ROLL_BENCH_TRACEBACK=1`` shows the traceback); a
results file it created and left empty is removed.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any, NoReturn

import gymnasium as gym

from benchmarks import demo, record, train
from benchmarks.arguments import count, json_object, non_negative_int, number
from benchmarks.evaluate import EpisodeError
from benchmarks.fig7 import fig7
from benchmarks.grid import (
    DEFAULT_ENV_ID,
    GENERALIZATION_FAMILY_SEED,
    GENERALIZATION_FAMILY_SIZE,
    PRESET_CONTROLLERS,
    PRESET_OPTIONS,
    PRESETS,
    Grid,
    preset_grid,
    product_grid,
    seed_list,
)
from benchmarks.ray_backend import add_arguments as add_backend_arguments
from benchmarks.ray_backend import run_grid_backend
from benchmarks.registry import ControllerUnavailableError, check_controller, controller_names
from benchmarks.report import report_text, write_report
from benchmarks.results import read_results
from benchmarks.tools import landing, soak
from palm_roll_env.catalogue import prism_names
from palm_roll_env.registration import ENVIRONMENTS

__all__ = ["main"]

PROG = "palm-roll-bench"


class UsageError(Exception):
    """A bad command line; its message is the one line printed."""


class _Parser(argparse.ArgumentParser):
    """argparse, but an error is raised (one line later), not printed with the usage."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _version() -> str:
    """The installed distribution's version (the package's own when run from a checkout)."""
    try:
        return metadata.version("palm-roll-env")
    except metadata.PackageNotFoundError:
        from palm_roll_env import __version__

        return __version__


def _build_parser() -> _Parser:
    parser = _Parser(prog=PROG, description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {_version()}", help="print the version"
    )
    commands = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser, metavar="COMMAND"
    )
    envs = ", ".join(ENVIRONMENTS)

    ev = commands.add_parser("evaluate", help="run a grid of episodes, print the success table")
    ev.add_argument("--preset", choices=sorted(PRESETS), help="a named grid (fixes the axes)")
    ev.add_argument(
        "--controllers",
        nargs="+",
        metavar="NAME",
        help=f"controllers to run: {', '.join(controller_names())} (default: expert; a "
        "preset's own list with --preset)",
    )
    ev.add_argument(
        "--family-seed",
        type=non_negative_int,
        metavar="S",
        help=f"--preset generalization or grasp-generalization: family seed "
        f"({GENERALIZATION_FAMILY_SEED})",
    )
    ev.add_argument(
        "--family-size",
        type=count,
        metavar="N",
        help=f"--preset generalization or grasp-generalization: family prisms "
        f"({GENERALIZATION_FAMILY_SIZE})",
    )
    ev.add_argument(
        "--prisms",
        nargs="+",
        metavar="NAME",
        help=f"catalogue prisms: {', '.join(prism_names())}, or family:<seed>:<i> (default cube)",
    )
    ev.add_argument(
        "--faces",
        nargs="+",
        type=count,
        metavar="N",
        help="faces to roll from face 0, 1 to the prism's number of faces - 1 (default 2)",
    )
    ev.add_argument(
        "--masses", nargs="+", type=number, metavar="KG", help="object masses (the prism's)"
    )
    ev.add_argument(
        "--frictions", nargs="+", type=number, metavar="MU", help="friction (the prism's, 1.5)"
    )
    ev.add_argument(
        "--noise", nargs="+", type=number, metavar="M", help="vision noise std in m (0)"
    )
    ev.add_argument(
        "--env-id", default=DEFAULT_ENV_ID, help=f"environment id: {envs} ({DEFAULT_ENV_ID})"
    )
    ev.add_argument(
        "--env-kwargs",
        type=json_object,
        metavar="JSON",
        help="further gymnasium.make keywords for every cell, e.g. '{\"rough_faces\": 0.001}'",
    )
    ev.add_argument(
        "--seeds",
        type=count,
        metavar="N",
        help="seeds per cell (5; a preset's own: palm 10, comparison 20, generalization 1, "
        "grasp-generalization 1, catalogue-faces 4)",
    )
    ev.add_argument(
        "--first-seed", type=non_negative_int, default=0, metavar="S", help="first seed (0)"
    )
    ev.add_argument(
        "--max-steps", type=count, metavar="N", help="episode step limit (the registered one)"
    )
    ev.add_argument("--workers", type=count, default=1, metavar="N", help="processes (1)")
    add_backend_arguments(ev)
    ev.add_argument(
        "--out", type=Path, metavar="FILE", help="JSON-lines results (default results.jsonl)"
    )
    ev.add_argument("--csv", type=Path, metavar="FILE", help="CSV results as well")
    ev.add_argument("--quiet", action="store_true", help="no progress line")
    ev.add_argument(
        "--resume",
        action="store_true",
        help="continue the grid in --out (or --csv): skip the episodes already there",
    )

    rep = commands.add_parser("report", help="markdown success table of a results file")
    rep.add_argument("--results", type=Path, required=True, metavar="FILE", help=".jsonl or .csv")
    rep.add_argument("--out", type=Path, metavar="FILE", help="write the table here, not stdout")
    rep.add_argument(
        "--plots", type=Path, metavar="PNG", help="also plot success against each variation"
    )

    fig = commands.add_parser("fig7", help="the paper's Fig. 7 (palm tilt over time) as a PNG")
    fig.add_argument(
        "--out", type=Path, default=Path("fig7.png"), metavar="FILE", help="PNG (fig7.png)"
    )
    fig.add_argument(
        "--seed", type=non_negative_int, default=0, metavar="S", help="reset seed of each case (0)"
    )
    fig.add_argument(
        "--max-steps", type=count, metavar="N", help="episode step limit (the registered one)"
    )
    fig.add_argument(
        "--controller",
        default="expert",
        metavar="NAME",
        help=f"the controller drawn: {', '.join(controller_names())} (default expert)",
    )
    fig.add_argument("--quiet", action="store_true", help="no progress lines")
    perf = commands.add_parser(
        "perf", help="speed: physics vs env steps/s, vector envs, expert, grid (JSON)"
    )
    perf.add_argument(
        "--out", type=Path, default=Path("perf.json"), metavar="FILE", help="JSON (perf.json)"
    )
    perf.add_argument("--quick", action="store_true", help="a tiny run (seconds), no figures")
    perf.add_argument("--steps", type=count, metavar="N", help="env steps per round (1500)")
    perf.add_argument(
        "--episode-steps", type=count, metavar="N", help="longest workload episode (100)"
    )
    perf.add_argument("--repeats", type=count, metavar="N", help="interleaved rounds (7)")
    perf.add_argument(
        "--envs",
        nargs="+",
        choices=tuple(ENVIRONMENTS),
        metavar="ID",
        help=f"environments of the envs section: {envs} (default both)",
    )
    perf.add_argument("--vector-steps", type=count, metavar="N", help="vector env steps (600)")
    perf.add_argument(
        "--controller",
        metavar="NAME",
        help=f"the controller of the workload and the grid: {', '.join(controller_names())} "
        "(default expert)",
    )
    perf.add_argument(
        "--expert-episodes", type=count, metavar="N", help="episodes of predict timing (3)"
    )
    perf.add_argument("--force-calls", type=count, metavar="N", help="force solves timed (200)")
    perf.add_argument("--grid-seeds", type=count, metavar="N", help="seeds per grid cell (48)")
    perf.add_argument(
        "--grid-rounds", type=count, metavar="N", help="grid runs per worker count (2)"
    )
    perf.add_argument(
        "--sections",
        nargs="+",
        choices=("envs", "vector", "expert", "force", "grid"),
        help="what to measure: envs, vector, expert, force, grid (default all)",
    )
    perf.add_argument(
        "--clock",
        choices=("cpu", "wall"),
        help="clock of the one-process timings: cpu (this thread's CPU time, the default) or "
        "wall (wall time)",
    )
    perf.add_argument("--quiet", action="store_true", help="no progress lines")
    for module in (soak, train, record, demo, landing):
        module.add_parser(commands)
    return parser


_AXES = ("prisms", "faces", "masses", "frictions", "noise")


def _grid(args: argparse.Namespace) -> Grid:
    if args.preset is not None:
        given = [f"--{axis}" for axis in _AXES if getattr(args, axis) is not None]
        if args.env_id != DEFAULT_ENV_ID:
            given.append("--env-id")
        if args.env_kwargs is not None:
            given.append("--env-kwargs")
        if given:
            raise UsageError(
                f"{PROG} evaluate: --preset {args.preset} fixes the grid; drop {', '.join(given)}"
            )
        controllers = args.controllers
        if controllers is None:
            controllers = [c for c in PRESET_CONTROLLERS[args.preset] if _available(c)]
        else:
            _check(controllers)
        family = {"family_seed": args.family_seed, "family_size": args.family_size}
        family_presets = [name for name, opts in PRESET_OPTIONS.items() if "family_seed" in opts]
        if args.preset not in family_presets and any(v is not None for v in family.values()):
            raise UsageError(
                f"{PROG} evaluate: --family-seed and --family-size go with --preset "
                f"{' or '.join(family_presets)}"
            )
        if args.seeds is None and args.first_seed != 0:
            raise UsageError(f"{PROG} evaluate: --first-seed with a preset needs --seeds N")
        # Without --seeds, the preset's own count.
        seeds = None if args.seeds is None else seed_list(args.seeds, args.first_seed)
        return preset_grid(
            args.preset, controllers, seeds, max_episode_steps=args.max_steps, **family
        )
    controllers = args.controllers or ["expert"]
    _check(controllers)
    _check_env_id(args.env_id)
    return product_grid(
        controllers,
        prisms=args.prisms or ["cube"],
        faces=args.faces or [2],
        masses=args.masses or [None],
        frictions=args.frictions or [None],
        noise=args.noise or [0.0],
        seeds=seed_list(5 if args.seeds is None else args.seeds, args.first_seed),
        env_id=args.env_id,
        max_episode_steps=args.max_steps,
        env_kwargs=args.env_kwargs,
    )


def _check_env_id(env_id: str) -> None:
    try:
        gym.spec(env_id)
    except gym.error.Error as exc:
        raise UsageError(
            f"{PROG} evaluate: --env-id {env_id!r}: {exc} "
            f"(palm-roll-env registers {', '.join(ENVIRONMENTS)})"
        ) from None


def _holds_no_rows(path: Path) -> bool:
    """Whether a results file holds no result row (a CSV file: at most its header)."""
    with path.open("rb") as lines:
        return sum(1 for line in lines if line.strip()) <= (path.suffix.lower() == ".csv")


@contextmanager
def _removed_if_left_empty(paths: Sequence[Path | None]) -> Iterator[None]:
    """On a failure, delete the results files of ``paths`` the command created without rows,
    and the folders it made for them if they are left empty."""
    new = [p for p in paths if p is not None and not p.exists()]
    folders = {d for p in new for d in p.absolute().parents if not d.exists()}
    try:
        yield
    except BaseException:
        for path in new:
            if path.is_file() and _holds_no_rows(path):
                path.unlink()
        for folder in sorted(folders, key=lambda d: len(d.parts), reverse=True):
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()
        raise


def _check(controllers: Sequence[str]) -> None:
    for name in controllers:
        check_controller(name)


def _available(name: str) -> bool:
    """Whether a preset's controller can run here; if not, say so on stderr and skip it."""
    try:
        check_controller(name)
    except ControllerUnavailableError as exc:
        print(f"{PROG}: skipping {name}: {exc}", file=sys.stderr)
        return False
    return True


def _evaluate(args: argparse.Namespace) -> None:
    grid = _grid(args)
    out = args.out if args.out is not None or args.csv is not None else Path("results.jsonl")
    options: dict[str, Any] = {
        "jsonl": out,
        "csv_path": args.csv,
        "progress": None if args.quiet else sys.stderr,
    }
    if args.resume:
        if args.backend != "pool":
            raise ValueError("--resume works with --backend pool only")
        options["resume"] = True
    with _removed_if_left_empty([out, args.csv]):
        rows = run_grid_backend(
            grid, args.workers, backend=args.backend, ray_address=args.ray_address, **options
        )
    print(report_text(rows), end="")
    written = [str(p) for p in (out, args.csv) if p is not None]
    print(f"{len(rows)} episodes written to {' and '.join(written)}", file=sys.stderr)


def _report(args: argparse.Namespace) -> None:
    table = write_report(args.results, args.out)
    if args.plots is not None:
        from benchmarks.plots import plot_success

        print(f"wrote {plot_success(read_results(args.results), args.plots)}", file=sys.stderr)
    if args.out is None:
        print(table, end="")


def _fig7(args: argparse.Namespace) -> None:
    check_controller(args.controller)
    traces = fig7(
        args.out,
        seed=args.seed,
        max_episode_steps=args.max_steps,
        controller=args.controller,
        progress=None if args.quiet else sys.stderr,
    )
    for trace in traces:
        row = trace.row
        print(
            f"{trace.case.label}: {row['end_reason']} after {row['steps']} steps, "
            f"final face {row['final_face']}, peak tilt {max(trace.tilt_deg):.1f} deg"
        )
    print(f"wrote {args.out}")


def _perf(args: argparse.Namespace) -> None:
    from benchmarks.tools.perf import PerfConfig, format_report, run_perf, write_json

    changes = {
        name: getattr(args, name)
        for name in (
            "steps",
            "episode_steps",
            "repeats",
            "vector_steps",
            "controller",
            "expert_episodes",
            "force_calls",
            "grid_seeds",
            "grid_rounds",
            "clock",
        )
        if getattr(args, name) is not None
    }
    if args.envs is not None:
        changes["envs"] = tuple(args.envs)
    if args.sections is not None:
        changes["sections"] = tuple(args.sections)
    if "controller" in changes:
        check_controller(changes["controller"])
    config = PerfConfig.quick(**changes) if args.quick else PerfConfig(**changes)
    result = run_perf(config, progress=None if args.quiet else sys.stderr)
    print(format_report(result).rstrip("\n"))
    write_json(result, args.out)
    print(f"wrote {args.out}", file=sys.stderr)


def _say(message: str) -> None:
    """Print an error message on stderr as one line."""
    print(" ".join(message.split()), file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; the exit status (0, or 2 on a bad option or argument)."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
        commands = {
            "evaluate": _evaluate,
            "report": _report,
            "fig7": _fig7,
            "perf": _perf,
            "soak": soak.run,
        }
        if hasattr(args, "func"):  # train, record, demo, landing: run(args) -> exit status
            return int(args.func(args))
        commands[args.command](args)
    except UsageError as exc:
        _say(str(exc))
        return 2
    except (ValueError, ImportError, gym.error.Error) as exc:
        _say(f"{PROG}: error: {exc}")
        return 2
    except (EpisodeError, OSError) as exc:
        _say(f"{PROG}: error: {exc}")
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if os.environ.get("PALM_ROLL_BENCH_TRACEBACK"):
            raise
        _say(
            f"{PROG}: error: {type(exc).__name__}: {exc} "
            "(PALM_ROLL_BENCH_TRACEBACK=1 shows the traceback)"
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
