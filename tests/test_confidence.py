"""The Wilson interval of a success rate, and the report's totals by noise level."""

from __future__ import annotations

import math
from typing import Any

import pytest

from benchmarks.confidence import wilson_interval
from benchmarks.report import outcome_summary, report_text, success_table


def test_the_wilson_interval_matches_the_textbook_values() -> None:
    # 18 of 20 and 0 of 10 at 95 % (e.g. Newcombe 1998, Table I, method 3).
    low, high = wilson_interval(18, 20)
    assert (round(low, 3), round(high, 3)) == (0.699, 0.972)
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and round(high, 3) == 0.278


def test_the_wilson_interval_holds_the_rate_and_narrows_with_more_episodes() -> None:
    for successes, episodes in ((1, 4), (30, 60), (59, 60), (60, 60)):
        low, high = wilson_interval(successes, episodes)
        assert 0.0 <= low <= successes / episodes <= high <= 1.0
    few = wilson_interval(9, 10)
    many = wilson_interval(90, 100)
    assert many[1] - many[0] < few[1] - few[0]
    narrow = wilson_interval(9, 10, z=1.0)
    assert few[0] < narrow[0] and narrow[1] < few[1]


@pytest.mark.parametrize(
    ("successes", "episodes", "z"),
    [(1, 0, 1.96), (3, 2, 1.96), (-1, 2, 1.96), (1.0, 2, 1.96), (True, 2, 1.96), (1, 2, 0.0)],
)
def test_the_wilson_interval_refuses_counts_that_are_not_a_rate(
    successes: Any, episodes: Any, z: float
) -> None:
    with pytest.raises(ValueError, match="not allowed"):
        wilson_interval(successes, episodes, z)


def _row(controller: str, noise: float, end: str) -> dict[str, Any]:
    return {
        "controller": controller,
        "prism": "cube",
        "faces": 1,
        "vision_noise_std": noise,
        "seed": 0,
        "success": end == "success",
        "end_reason": end,
    }


def test_the_summary_totals_each_controller_at_each_noise_level_with_its_failures() -> None:
    rows = [_row("naive", 0.0, e) for e in ("success", "success", "dropped", "truncated")]
    rows += [_row("naive", 0.005, e) for e in ("success", "dropped", "dropped")]
    rows += [_row("expert", 0.0, "success")]
    rows += [_row("expert", 0.0, "unreachable")]  # skipped: not in the totals
    lines = outcome_summary(rows).strip().splitlines()
    assert lines[0] == (
        "| controller | noise (m) | success (95 % interval) | dropped | truncated | sim_unstable |"
    )
    low, high = wilson_interval(2, 4)
    assert lines[2:] == [
        "| expert | 0 | 1/1 (100%), 21-100% |" + " 0 | 0 | 0 |",
        f"| naive | 0 | 2/4 (50%), {100 * low:.0f}-{100 * high:.0f}% | 1 | 1 | 0 |",
        "| naive | 0.005 | 1/3 (33%), 6-79% | 2 | 0 | 0 |",
    ]
    assert math.isclose(low, 1.0 - high)


def test_the_report_text_is_the_table_then_the_summary_and_the_table_alone_when_nothing_ran() -> (
    None
):
    rows = [_row("naive", 0.0, "success"), _row("naive", 0.0, "dropped")]
    assert report_text(rows) == success_table(rows) + "\n" + outcome_summary(rows)
    skipped = [_row("naive", 0.0, "unreachable") | {"unreachable_reason": "no_grasp"}]
    assert report_text(skipped) == success_table(skipped)
    with pytest.raises(ValueError, match="no result rows that ran"):
        outcome_summary(skipped)
