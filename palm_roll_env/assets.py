"""Where the MJCF files of ``assets/`` are, in a source checkout and in an installed package.

A wheel carries the top-level ``assets/`` folder as ``palm_roll_env/assets`` (see
``pyproject.toml``); a source checkout keeps it beside the package. :func:`asset_path` looks in
the installed place first and falls back to the checkout.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["HAND_XML", "SCENE_XML", "asset_dir", "asset_path"]

HAND_XML = "shadow_hand.xml"
SCENE_XML = "scene.xml"

_PACKAGE_DIR = Path(__file__).resolve().parent
_CANDIDATES = (_PACKAGE_DIR / "assets", _PACKAGE_DIR.parent / "assets")


def asset_dir() -> Path:
    """The folder holding the MJCF files.

    Raises:
        FileNotFoundError: neither the installed nor the checkout folder holds the scene.
    """
    for candidate in _CANDIDATES:
        if (candidate / SCENE_XML).is_file():
            return candidate
    searched = ", ".join(str(c) for c in _CANDIDATES)
    raise FileNotFoundError(f"palm_roll_env assets not found; looked for {SCENE_XML} in {searched}")


def asset_path(name: str) -> Path:
    """The path of the asset file ``name`` (e.g. ``"scene.xml"``).

    Raises:
        FileNotFoundError: there is no such file among the assets.
    """
    path = asset_dir() / name
    if not path.is_file():
        available = sorted(p.name for p in asset_dir().iterdir() if p.is_file())
        raise FileNotFoundError(f"no asset named {name!r}; available: {', '.join(available)}")
    return path
