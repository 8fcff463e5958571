"""Shared test set-up: headless rendering and the repository root."""

from __future__ import annotations

import os
from pathlib import Path

# Rendering without a display goes through EGL; it must be chosen before mujoco is imported.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]

# Calibrations the tests trigger are cached per test session, not in the user's home.
if "PALM_ROLL_CACHE" not in os.environ:
    import tempfile

    os.environ["PALM_ROLL_CACHE"] = tempfile.mkdtemp(prefix="palm-roll-cache-")
