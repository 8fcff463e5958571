"""The package installs non-editably and finds its assets from outside the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import importlib.util, pathlib, sys
import palm_roll_env
from palm_roll_env.catalogue import get_prism
from palm_roll_env.scene import build_model
package = pathlib.Path(palm_roll_env.__file__).resolve()
assert pathlib.Path(sys.prefix).resolve() in package.parents, package
model = build_model(get_prism("star"))
for name in ("palm_roll_env", "controllers", "benchmarks"):
    origin = pathlib.Path(importlib.util.find_spec(name).origin)
    assert pathlib.Path(sys.prefix).resolve() in origin.resolve().parents, origin
    assert (origin.parent / "py.typed").is_file(), f"{name} ships no py.typed"
print(package)
print(model.nbody, model.njnt, model.nu)
"""


def _site_dirs() -> list[str]:
    """The running interpreter's site-packages directories (a venv's, and its base's if it
    sees them), in the order it searches them."""
    return [
        p
        for p in sys.path
        if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()
    ]


@pytest.mark.slow
def test_a_non_editable_install_builds_the_scene_from_another_folder(tmp_path: Path) -> None:
    env_dir = tmp_path / "venv"
    # The running interpreter's site packages provide the dependencies (already installed by
    # the test command), so this checks our packaging, not the network; the package itself goes
    # into the venv, whose own site-packages comes first. A venv's system_site_packages would
    # give the *base* interpreter's packages, not those of the venv running the tests.
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(purelib) / "running_interpreter.pth").write_text("\n".join(_site_dirs()) + "\n")
    install = subprocess.run(
        [
            str(python),
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--force-reinstall",
            "--quiet",
            str(ROOT),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert install.returncode == 0, install.stderr
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run(
        [str(python), "-c", SCRIPT],
        cwd=outside,
        capture_output=True,
        text=True,
        check=False,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    package_path, counts = run.stdout.strip().splitlines()[-2:]
    assert str(env_dir.resolve()) in package_path
    _nbody, njnt, nu = (int(v) for v in counts.split())
    assert nu == 26 and njnt == 31  # 6 mount + 24 hand joints + the object's free joint
