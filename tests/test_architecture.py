"""The three packages' public faces and the direction of their imports."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("palm_roll_env", "controllers", "benchmarks")


@pytest.mark.parametrize("package", PACKAGES)
def test_a_star_import_gives_every_name_of_the_package_all(package: str) -> None:
    namespace: dict[str, object] = {}
    exec(f"from {package} import *", namespace)
    exported = set(importlib.import_module(package).__all__)
    assert exported, f"{package}.__all__ is empty"
    assert exported <= set(namespace), exported - set(namespace)


@pytest.mark.parametrize("package", PACKAGES)
def test_each_package_ships_a_py_typed_marker(package: str) -> None:
    module = importlib.import_module(package)
    assert module.__file__ is not None
    assert (Path(module.__file__).parent / "py.typed").is_file()


def test_the_import_linter_contracts_of_pyproject_are_kept() -> None:
    from importlinter.cli import lint_imports

    status = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True)
    assert status == 0, "import-linter found a broken contract (run `lint-imports` to see it)"


def test_the_layers_contract_names_the_three_floors_top_down() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = [c["layers"] for c in config["contracts"] if c["type"] == "layers"]
    assert layers == [["benchmarks", "controllers", "palm_roll_env"]]
