"""Success plots of a results file."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

from benchmarks.plots import plot_success


def _rows() -> list[dict]:
    rows = []
    for controller, rate in (("expert", 1.0), ("naive", 0.0)):
        for noise in (0.0, 0.005):
            for mass in (0.1, 1.0):
                rows.append(
                    {
                        "controller": controller,
                        "vision_noise_std": noise,
                        "mass": mass,
                        "friction": 1.5,
                        "prism": "cube",
                        "success": rate > 0.5,
                    }
                )
    return rows


def test_the_plot_has_one_panel_per_varying_axis(tmp_path: Path) -> None:
    path = plot_success(_rows(), tmp_path / "success.png")
    width, height = Image.open(path).size
    # Noise and mass vary, friction and shape do not: two panels side by side.
    assert width > 1.8 * height


def test_plotting_no_rows_is_a_value_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no rows"):
        plot_success([], tmp_path / "x.png")
