"""The three packages' public faces and the direction of their imports."""

from __future__ import annotations

import ast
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


def test_the_three_packages_type_check_with_mypy() -> None:
    from mypy import api

    stdout, stderr, status = api.run(
        ["--config-file", str(ROOT / "pyproject.toml"), *(str(ROOT / p) for p in PACKAGES)]
    )
    assert status == 0, f"mypy found errors:\n{stdout}{stderr}"


def test_the_layers_contract_names_the_three_floors_top_down() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = [c["layers"] for c in config["contracts"] if c["type"] == "layers"]
    assert layers == [["benchmarks", "controllers", "palm_roll_env"]]


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _own_private_names(tree: ast.Module) -> set[str]:
    """The private names the module's own classes define: methods, class attributes and the
    ``self.<name>`` / ``cls.<name>`` they assign."""
    names: set[str] = set()
    for cls in (node for node in ast.walk(tree) if isinstance(node, ast.ClassDef)):
        for node in ast.walk(cls):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names.add(node.name)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
            elif (
                isinstance(node, ast.Attribute)
                and isinstance(node.ctx, ast.Store)
                and isinstance(node.value, ast.Name)
                and node.value.id in ("self", "cls")
            ):
                names.add(node.attr)
    return {name for name in names if _is_private(name)}


def private_reads(source: str, own_classes_allowed: bool) -> list[tuple[int, str]]:
    """(line, expression) of the ``obj._name`` reads in ``source`` of an object other than
    ``self``, ``cls`` or ``super()``; with ``own_classes_allowed``, reads of a private name
    that a class of the same module defines (another instance of the module's own class) are
    not counted. A module's own module-level private names are plain names, never counted."""
    tree = ast.parse(source)
    own = _own_private_names(tree) if own_classes_allowed else set()
    found = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _is_private(node.attr)):
            continue
        owner = node.value
        if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
            continue
        if (
            isinstance(owner, ast.Call)
            and isinstance(owner.func, ast.Name)
            and owner.func.id == "super"
        ):
            continue
        if node.attr not in own:
            found.append((node.lineno, ast.unparse(node)))
    return sorted(found)


def _reads_in(package: str, own_classes_allowed: bool) -> list[tuple[str, int, str]]:
    return [
        (path.relative_to(ROOT).as_posix(), line, expression)
        for path in sorted((ROOT / package).rglob("*.py"))
        for line, expression in private_reads(path.read_text(encoding="utf-8"), own_classes_allowed)
    ]


@pytest.mark.parametrize("package", PACKAGES[1:])
def test_no_module_outside_palm_roll_env_reads_a_private_attribute_of_another_object(
    package: str,
) -> None:
    found = [
        f"{path}:{line}: {expression}"
        for path, line, expression in _reads_in(package, own_classes_allowed=False)
    ]
    assert not found, "\n".join(found)


def test_palm_roll_env_modules_read_no_private_attribute_of_another_modules_classes() -> None:
    found = [f"{p}:{n}: {e}" for p, n, e in _reads_in("palm_roll_env", own_classes_allowed=True)]
    assert not found, "\n".join(found)


def test_the_private_read_check_tells_another_objects_privates_from_its_own() -> None:
    source = (
        "class A:\n"
        "    def __init__(self):\n"
        "        self._mine = 1\n"
        "    def same(self, other):\n"
        "        return other._mine, self._mine, super()._base, type(self).__name__\n"
        "def f(sim):\n"
        "    return sim._object_com, _module_level\n"
    )
    assert private_reads(source, own_classes_allowed=True) == [(7, "sim._object_com")]
    assert private_reads(source, own_classes_allowed=False) == [
        (5, "other._mine"),
        (7, "sim._object_com"),
    ]
