"""python -m hrc --help and each subcommand's --help: plain text, every option explained (with its
default, or marked required), and one example command line that the parser accepts."""
from __future__ import annotations

import argparse
import contextlib
import io
import subprocess
import sys
from pathlib import Path

import pytest

from hrc import __main__ as cli

ROOT = Path(__file__).resolve().parent.parent


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


SUBCOMMANDS = sorted(_subparsers())


def _help(argv) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exc:
        cli.main([*argv, "--help"])
    assert exc.value.code == 0
    return out.getvalue()


def test_all_subcommands_covered():
    assert SUBCOMMANDS == ["analyze", "calibrate", "figures", "fit-vref", "play", "power", "sensitivity", "study",
                           "trial"]


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_subcommand_help(name):
    text = _help([name])
    assert "``" not in text
    sub = _subparsers()[name]
    for action in sub._actions:
        if not action.option_strings:
            continue
        assert action.help and action.help.strip() and action.help is not argparse.SUPPRESS, action.option_strings
        assert "``" not in action.help
        for opt in action.option_strings:
            assert opt in text
        if action.option_strings == ["-h", "--help"]:
            continue
        if action.required:
            assert "required" in action.help, action.option_strings
        elif action.default is None:                            # the help says what None means
            assert "(default:" in action.help, action.option_strings
        else:                                                   # the formatter shows the default
            assert f"(default: {action.default})" in " ".join(text.split()), action.option_strings
    _check_example(text, name)


def test_top_level_help_subprocess():
    proc = subprocess.run([sys.executable, "-m", "hrc", "--help"], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert proc.returncode == 0 and proc.stderr == ""
    assert "``" not in proc.stdout
    for name in SUBCOMMANDS:
        assert name in proc.stdout
    _check_example(proc.stdout, None)


def _check_example(text: str, name: str | None) -> None:
    """An "Example:" line, followed by one command line that the parser accepts."""
    lines = text.rstrip().splitlines()
    assert "Example:" in lines, text
    example = lines[lines.index("Example:") + 1].split()
    assert example[:3] == ["python", "-m", "hrc"], example
    if name is not None:
        assert example[3] == name
    args = cli.parser().parse_args(example[3:])                 # a valid command line
    assert callable(args.func)
