"""Success against each variation, per controller, as PNG plots of a results file.

For each variation axis that takes more than one value in the rows (vision noise, mass,
friction, shape), one panel: the success rate of every controller at each value of that axis,
over all the episodes at that value (the other axes pooled).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["AXES", "plot_success"]

#: (row column, axis label) of the panels, in order.
AXES: tuple[tuple[str, str], ...] = (
    ("vision_noise_std", "vision noise (m)"),
    ("mass", "mass (kg)"),
    ("friction", "friction"),
    ("prism", "shape"),
)


def _rates(rows: Iterable[Mapping[str, Any]], column: str) -> dict[str, dict[Any, float]]:
    """controller -> value of ``column`` -> success rate."""
    counts: dict[str, dict[Any, list[int]]] = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    for row in rows:
        tally = counts[str(row["controller"])][row.get(column)]
        tally[0] += bool(row["success"])
        tally[1] += 1
    return {c: {v: s / n for v, (s, n) in values.items()} for c, values in counts.items()}


def plot_success(rows: Sequence[Mapping[str, Any]], out: str | Path) -> Path:
    """Write the panels of :data:`AXES` that vary in ``rows`` to the PNG ``out``.

    Raises:
        ValueError: ``rows`` is empty.
    """
    if not rows:
        raise ValueError("no rows to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [(c, label) for c, label in AXES if len({row.get(c) for row in rows}) > 1]
    axes = axes or [AXES[0]]
    fig, panels = plt.subplots(1, len(axes), figsize=(4.2 * len(axes), 3.4), squeeze=False)
    for panel, (column, label) in zip(panels[0], axes, strict=True):
        for controller, by_value in _rates(rows, column).items():
            values = sorted(by_value, key=lambda v: (v is None, str(v) if column == "prism" else v))
            xs = [str(v) for v in values] if column == "prism" else values
            panel.plot(xs, [100 * by_value[v] for v in values], marker="o", label=controller)
        panel.set_xlabel(label)
        panel.set_ylabel("success (%)")
        panel.set_ylim(-5, 105)
        panel.grid(alpha=0.3)
    panels[0][0].legend(fontsize=8)
    fig.tight_layout()
    path = Path(out)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
