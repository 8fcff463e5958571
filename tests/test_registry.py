"""The controller registry: the built-in names, and the baselines registered without a cycle."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.registry import CONTROLLERS, controller_names, controller_spec

ROOT = Path(__file__).resolve().parents[1]
BUILT_IN = (
    "expert",
    "expert-calibrated",
    "expert-impact",
    "expert-paper",
    "naive",
    "expert-cycle",
    "expert-grasp",
    "expert-grasp-nocorr",
)


def test_the_built_in_controllers_come_first_then_the_baselines() -> None:
    names = controller_names()
    assert names[: len(BUILT_IN)] == BUILT_IN
    assert {"ppo", "sac", "bc"} <= set(names[len(BUILT_IN) :])


def test_importing_the_registry_alone_registers_the_baselines() -> None:
    code = "import benchmarks.registry as r; print(' '.join(r.controller_names()))"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert done.stdout.split()[-3:] == ["ppo", "sac", "bc"]


def test_an_unknown_controller_is_refused_listing_the_known_ones() -> None:
    with pytest.raises(ValueError, match="'nope' is unknown; choose from expert, "):
        controller_spec("nope")


def test_every_controller_has_a_description() -> None:
    assert all(spec.description for spec in CONTROLLERS.values())
