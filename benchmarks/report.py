"""The success-rate tables of a benchmark run, in markdown.

One table row per configuration (prism, faces to roll, mass, friction, vision noise, and any
other env keyword that varies in the results), one column per controller, side by side
(registration order), then a row of totals; a cell reads ``successes/episodes (rate)``, and
"-" in a configuration column means the keyword was not passed (the prism's own value).
Episodes skipped because the roll's plan rules their face pair out (``end_reason``
"unreachable") are left out of the rates and counted by reason in a line under the table.
A second table (:func:`outcome_summary`) totals each controller at each vision-noise level,
the level an issue's bars are stated at, with the success rate's 95 % interval and the
failures by ``end_reason``; :func:`report_text` is the two together, as the CLI prints them.
Rows come from :func:`benchmarks.evaluate.run_grid` or from its results file
(:func:`benchmarks.results.read_results`: JSON lines or CSV).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from benchmarks.confidence import wilson_interval
from benchmarks.registry import controller_names
from benchmarks.results import (
    OUTCOME_COLUMNS,
    UNREACHABLE,
    EndReason,
    read_results,
    skip_summary,
)

__all__ = ["outcome_summary", "report_text", "success_table", "write_report"]

#: Configuration columns always shown, with their headers.
_SHOWN: tuple[tuple[str, str], ...] = (
    ("prism", "prism"),
    ("faces", "faces"),
    ("mass", "mass (kg)"),
    ("friction", "friction"),
    ("vision_noise_std", "noise (m)"),
)
#: Columns that are outcomes or bookkeeping, never part of a configuration.
_OUTCOMES = OUTCOME_COLUMNS | {"controller", "seed"}


def _key(value: Any) -> Any:
    """A hashable, sortable form of a configuration value (None sorts first)."""
    if isinstance(value, list):
        value = tuple(value)
    if value is None:
        return (0, "")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (1, value)
    return (2, str(value))


def _text(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_text(v) for v in value) + ")"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def success_table(rows: Iterable[Mapping[str, Any]]) -> str:
    """The markdown success-rate table of ``rows`` (skipped episodes counted under it)."""
    rows = list(rows)
    if not rows:
        raise ValueError("no result rows to report")
    skipped = [dict(row) for row in rows if row.get("end_reason") == UNREACHABLE]
    note = f"\n{skip_summary(skipped)}; they are not in the rates.\n" if skipped else ""
    rows = [row for row in rows if row.get("end_reason") != UNREACHABLE]
    if not rows:
        return note.lstrip("\n")
    columns = list(dict.fromkeys(k for row in rows for k in row if k not in _OUTCOMES))
    shown = dict(_SHOWN)
    label_columns = [c for c, _ in _SHOWN]
    for column in columns:
        if column not in shown and _splits(rows, label_columns, column):
            label_columns.append(column)
    config_columns = [c for c in columns if c not in label_columns] + label_columns
    controllers = _controller_order(rows)

    tally: dict[tuple[Any, ...], dict[str, list[int]]] = {}
    labels: dict[tuple[Any, ...], list[str]] = {}
    for row in rows:
        key = tuple(_key(row.get(c)) for c in config_columns)
        counts = tally.setdefault(key, {}).setdefault(str(row["controller"]), [0, 0])
        counts[0] += bool(row["success"])
        counts[1] += 1
        labels[key] = [_text(row.get(c)) for c in label_columns]
    # Sort by the shown columns first, then by the rest of the configuration.
    order = [config_columns.index(c) for c in label_columns]
    keys = sorted(tally, key=lambda k: ([k[i] for i in order], k))

    header = [shown.get(c, c) for c in label_columns] + controllers
    lines = [
        "| " + " | ".join(header) + " |",
        "|"
        + "|".join("---" for _ in label_columns)
        + "|"
        + "|".join("--:" for _ in controllers)
        + "|",
    ]
    totals = {c: [0, 0] for c in controllers}
    for key in keys:
        cells = []
        for controller in controllers:
            got = tally[key].get(controller)
            if got is None:
                cells.append("")
                continue
            totals[controller][0] += got[0]
            totals[controller][1] += got[1]
            cells.append(_rate(got))
        lines.append("| " + " | ".join(labels[key] + cells) + " |")
    lines.append(
        "| "
        + " | ".join(
            ["**all**"] + [""] * (len(label_columns) - 1) + [_rate(totals[c]) for c in controllers]
        )
        + " |"
    )
    return "\n".join(lines) + "\n" + note


#: The failures :func:`outcome_summary` counts, in column order.
_FAILURES: tuple[EndReason, ...] = (
    EndReason.DROPPED,
    EndReason.TRUNCATED,
    EndReason.SIM_UNSTABLE,
)


def outcome_summary(rows: Iterable[Mapping[str, Any]]) -> str:
    """The markdown table of ``rows`` by controller and vision noise: successes with their
    95 % Wilson interval (:func:`benchmarks.confidence.wilson_interval`) and the failures by
    ``end_reason``; skipped episodes are left out, as in :func:`success_table`.

    Raises:
        ValueError: ``rows`` holds no episode that ran.
    """
    ran = [row for row in rows if row.get("end_reason") != UNREACHABLE]
    if not ran:
        raise ValueError("no result rows that ran to summarize")
    rank = {name: i for i, name in enumerate(_controller_order(ran))}
    groups: dict[tuple[str, Any], list[Mapping[str, Any]]] = {}
    for row in ran:
        groups.setdefault((str(row["controller"]), row.get("vision_noise_std")), []).append(row)
    header = ["controller", "noise (m)", "success (95 % interval)"]
    header += [reason.value for reason in _FAILURES]
    lines = [
        "| " + " | ".join(header) + " |",
        "|---|---|" + "--:|" * (len(header) - 2),
    ]
    for (controller, noise), group in sorted(
        groups.items(), key=lambda item: (rank[item[0][0]], _key(item[0][1]))
    ):
        successes = sum(bool(row["success"]) for row in group)
        low, high = wilson_interval(successes, len(group))
        ends = [row.get("end_reason") for row in group]
        cells = [
            controller,
            _text(noise),
            f"{_rate((successes, len(group)))}, {100 * low:.0f}-{100 * high:.0f}%",
            *(str(ends.count(reason.value)) for reason in _FAILURES),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _controller_order(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The controllers of ``rows``: the registered ones in registration order, then any
    others by name."""
    present = {str(row["controller"]) for row in rows}
    known = [name for name in controller_names() if name in present]
    return known + sorted(present - set(known))


def _splits(rows: Sequence[Mapping[str, Any]], by: Sequence[str], column: str) -> bool:
    """Whether ``column`` takes two values among rows that agree on the columns ``by``."""
    seen: dict[tuple[Any, ...], Any] = {}
    for row in rows:
        group = tuple(_key(row.get(c)) for c in by)
        value = _key(row.get(column))
        if seen.setdefault(group, value) != value:
            return True
    return False


def _rate(counts: Sequence[int]) -> str:
    successes, episodes = counts
    return f"{successes}/{episodes} ({100.0 * successes / episodes:.0f}%)"


def report_text(rows: Iterable[Mapping[str, Any]]) -> str:
    """:func:`success_table`, then :func:`outcome_summary` when any episode ran."""
    rows = list(rows)
    text = success_table(rows)
    if any(row.get("end_reason") != UNREACHABLE for row in rows):
        text += "\n" + outcome_summary(rows)
    return text


def write_report(results: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> str:
    """The tables of a results file (:func:`report_text`); also written to ``out`` when
    given."""
    table = report_text(read_results(results))
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(table, encoding="utf-8")
    return table
