"""palm-roll-bench fails in one line and leaves nothing behind; its options explain themselves."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

from benchmarks.cli import _build_parser, _version, main

#: A bad command line (after the subcommand's own options) and the words its line must hold.
FAILURES = [
    pytest.param(
        ["record", "--dataset-id", "foo", "--episodes", "1"], "not a Minari id", id="dataset-id"
    ),
    pytest.param(
        ["record", "--dataset-id", "palmroll/x-v0", "--env-id", "Foo-v0", "--episodes", "1"],
        "Foo",
        id="record-env-id",
    ),
    pytest.param(
        ["record", "--dataset-id", "palmroll/x-v0", "--controller", "foo", "--episodes", "1"],
        "controller 'foo' is unknown",
        id="record-controller",
    ),
    pytest.param(
        ["record", "--dataset-id", "palmroll/x-v0", "--env-kwargs", '{"prism": "foo"}'],
        "prism 'foo'",
        id="record-prism",
    ),
    pytest.param(["perf", "--envs", "Foo-v0", "--quick"], "invalid choice: 'Foo-v0'", id="perf"),
    pytest.param(["perf", "--controller", "foo", "--quick"], "unknown", id="perf-controller"),
    pytest.param(
        ["evaluate", "--prisms", "foo", "--seeds", "1"], "prism 'foo' is unknown", id="prism"
    ),
    pytest.param(
        ["evaluate", "--controllers", "foo", "--seeds", "1"], "controller 'foo'", id="controller"
    ),
    pytest.param(["evaluate", "--faces", "9", "--seeds", "1"], "faces: 9", id="faces"),
    pytest.param(["evaluate", "--faces", "0"], "integer >= 1", id="faces-zero"),
    pytest.param(["evaluate", "--env-id", "Foo-v0", "--seeds", "1"], "Foo", id="env-id"),
    pytest.param(
        ["evaluate", "--env-kwargs", '{"bogus": 1}', "--seeds", "1", "--csv", "a/b/r.csv"],
        "bogus",
        id="env-kwargs",
    ),
    pytest.param(["evaluate", "--seeds", "x"], "not an integer", id="seeds"),
    pytest.param(["report", "--results", "none.jsonl"], "does not exist", id="report"),
    pytest.param(["fig7", "--controller", "foo"], "controller 'foo'", id="fig7"),
    pytest.param(["landing", "--prisms", "foo", "--seeds", "1"], "prism 'foo'", id="landing"),
    pytest.param(["demo", "--controller", "foo"], "controller 'foo'", id="demo"),
    pytest.param(["soak", "--prism", "foo"], "invalid choice", id="soak"),
    pytest.param(["train", "--algo", "foo"], "invalid choice", id="train"),
    pytest.param(["nonsense"], "invalid choice", id="command"),
]


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.fixture
def scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory with Minari's datasets inside it."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path


@pytest.mark.parametrize(("argv", "words"), FAILURES)
def test_each_cli_failure_is_one_line_and_leaves_the_folder_as_it_was(
    argv: list[str], words: str, scratch: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _listing(scratch)
    status = main(argv)
    err = capsys.readouterr().err
    assert status in (1, 2)
    assert len(err.splitlines()) == 1, err
    assert words in err
    assert "Traceback" not in err
    assert _listing(scratch) == before


def test_record_refuses_the_arrow_format_without_pyarrow_before_writing(
    scratch: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow raises ImportError
    status = main(["record", "--data-format", "arrow", "--episodes", "1"])
    err = capsys.readouterr().err
    assert status == 2 and len(err.splitlines()) == 1
    assert "needs pyarrow" in err and "minari[arrow]" in err
    assert _listing(scratch) == []


@pytest.mark.slow
def test_record_writes_a_dataset_with_a_progress_line_per_episode_and_refuses_to_clobber_it(
    scratch: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["record", "--dataset-id", "palmroll/test-cli-v0", "--episodes", "2"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert (
        err.splitlines() == [line for line in err.splitlines() if line.startswith("episode ")]
        and len(err.splitlines()) == 2
    )
    assert "episode 2/2: seed 1" in err and "2 episodes" in out
    before = _listing(scratch)
    assert main([*argv, "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "exists already" in err
    assert _listing(scratch) == before
    assert main([*argv, "--episodes", "1", "--overwrite", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "1 episodes" in out


@pytest.mark.slow
def test_fig7_says_which_case_it_is_running(
    scratch: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["fig7", "--max-steps", "3", "--out", "fig.png"]) == 0
    err = capsys.readouterr().err
    assert [line.split(":")[0] for line in err.splitlines()] == [
        "fig7 case 1/3",
        "fig7 case 2/3",
        "fig7 case 3/3",
    ]
    assert (scratch / "fig.png").is_file()


@pytest.mark.slow
def test_expert_grasp_runs_on_palm_roll_in_its_default_tilt_mode(
    scratch: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["evaluate", "--controllers", "expert-grasp", "--seeds", "1", "--quiet"]
    assert main([*argv, "--out", "r.jsonl"]) == 0
    assert "| 1/1 (100%) |" in capsys.readouterr().out


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"palm-roll-bench {_version()}"
    assert _version()[0].isdigit()


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = _build_parser()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(commands.choices)


@pytest.mark.parametrize("command", sorted(_subcommands()))
def test_every_option_has_help_text_and_lists_its_choices(command: str) -> None:
    for action in _subcommands()[command]._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        name = "/".join(action.option_strings)
        assert action.help, f"{command} {name} has no help text"
        if action.choices is not None and action.metavar is not None:
            # A metavar hides argparse's {a,b} list: the help must name the choices.
            missing = [c for c in action.choices if str(c) not in action.help]
            assert not missing, f"{command} {name}'s help does not list {missing}"
