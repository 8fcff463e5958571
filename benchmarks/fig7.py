"""The paper's Fig. 7: the palm tilt over time while the expert rolls a cube two faces.

Three cases, as in the paper: a 1 kg cube (black solid line), a 0.1 kg cube (red dashed) and a
1 kg cube with an offset centre of mass (``cube_offset_com`` at 1 kg, blue dotted). Each runs
:class:`controllers.PalmExpert` (impact-model epsilon) in PalmRoll-v0 from face 0 to face 2;
``info["palm_tilt"]`` (converted to degrees) and ``info["time"]`` are recorded at the reset
and after every step.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from benchmarks.evaluate import run_episode
from benchmarks.grid import Cell

__all__ = ["FIG7_CASES", "Fig7Case", "Fig7Trace", "fig7", "plot_fig7", "run_fig7"]


@dataclass(frozen=True)
class Fig7Case:
    """One line of the figure: its label, PalmRoll-v0 keywords and matplotlib style."""

    label: str
    prism: str
    mass: float
    color: str
    linestyle: str


FIG7_CASES: tuple[Fig7Case, ...] = (
    Fig7Case("1 kg cube", "cube", 1.0, "black", "-"),
    Fig7Case("0.1 kg cube", "cube", 0.1, "red", "--"),
    Fig7Case("1 kg cube, offset COM", "cube_offset_com", 1.0, "blue", ":"),
)


@dataclass(frozen=True)
class Fig7Trace:
    """The recorded tilt of one case, and how its episode ended (a result row)."""

    case: Fig7Case
    time: tuple[float, ...]
    tilt_deg: tuple[float, ...]
    row: dict[str, Any]


def run_fig7(
    seed: int = 0,
    max_episode_steps: int | None = None,
    controller: str = "expert",
    progress: IO[str] | None = None,
) -> list[Fig7Trace]:
    """Run the three cases of Fig. 7 with ``controller`` (a grid controller); one trace each.

    ``progress``: where to write a line as each case starts (None: nowhere).
    """
    traces = []
    for number, case in enumerate(FIG7_CASES, start=1):
        if progress is not None:
            print(f"fig7 case {number}/{len(FIG7_CASES)}: {case.label}", file=progress, flush=True)
        cell = Cell.make(
            controller,
            "PalmRoll-v0",
            max_episode_steps=max_episode_steps,
            prism=case.prism,
            mass=case.mass,
            initial_face=0,
            target_face=2,
        )
        times: list[float] = []
        tilts: list[float] = []

        def record(info: dict[str, Any], times: list[float] = times, tilts: list[float] = tilts):
            times.append(float(info["time"]))
            tilts.append(math.degrees(float(info["palm_tilt"])))

        row = run_episode(cell, seed, on_step=record)
        traces.append(Fig7Trace(case, tuple(times), tuple(tilts), row))
    return traces


def plot_fig7(traces: list[Fig7Trace], out: str | os.PathLike[str]) -> Path:
    """Plot the traces to a PNG at ``out`` (matplotlib's Agg canvas, no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.0, 3.5), dpi=150)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for trace in traces:
        case = trace.case
        outcome = "success" if trace.row["success"] else trace.row["end_reason"]
        axes.plot(
            trace.time,
            trace.tilt_deg,
            color=case.color,
            linestyle=case.linestyle,
            linewidth=1.5,
            label=f"{case.label} ({outcome})",
        )
    axes.set_xlabel("time (s)")
    axes.set_ylabel("palm tilt θ (deg)")
    controllers = sorted({trace.row["controller"] for trace in traces})
    axes.set_title(f"Palm tilt rolling a cube two faces (paper Fig. 7), {', '.join(controllers)}")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="best", fontsize="small")
    figure.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png")
    return path


def fig7(
    out: str | os.PathLike[str] = "fig7.png",
    seed: int = 0,
    max_episode_steps: int | None = None,
    controller: str = "expert",
    progress: IO[str] | None = None,
) -> list[Fig7Trace]:
    """Run the three cases, write the PNG to ``out``; the traces."""
    traces = run_fig7(seed, max_episode_steps, controller, progress)
    plot_fig7(traces, out)
    return traces
