"""Argument types shared by the ``palm-roll-bench`` subcommands.

Each turns one command-line string into a value or raises ``argparse.ArgumentTypeError`` with
a message naming what is allowed, which argparse prints as one line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

__all__ = [
    "count",
    "int_at_least",
    "json_object",
    "non_negative_int",
    "number",
    "positive",
    "run_alone",
]


def int_at_least(low: int) -> Callable[[str], int]:
    """A type accepting integers >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {value}")
        return value

    return parse


#: Integers >= 1 (counts of seeds, workers, steps, episodes).
count = int_at_least(1)
#: Integers >= 0 (seeds).
non_negative_int = int_at_least(0)


def number(text: str) -> float:
    """Any float."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def positive(text: str) -> float:
    """A finite float > 0."""
    value = number(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def json_object(text: str) -> dict[str, Any]:
    """A JSON object (keyword arguments, e.g. ``'{"prism": "cube"}'``)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON: {exc}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError('give a JSON object, e.g. \'{"prism": "cube"}\'')
    return value


def run_alone(
    command: str, add_parser: Callable[[Any], Any], argv: Sequence[str] | None = None
) -> int:
    """``python -m benchmarks.<module> ...``: subcommand ``command`` alone; its exit status.

    ``add_parser(subparsers)`` adds the subcommand (with ``func=run`` as its default);
    ``argv`` defaults to ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(prog="palm-roll-bench")
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_parser(subparsers)
    args = parser.parse_args([command, *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))
