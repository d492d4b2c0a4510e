"""Command-line conventions: --version, the program's own name, a close name for a mistyped command,
a description for every subcommand."""

import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator import __version__
from orchestrator.cli.main import _parser, main, program_name

ROOT = Path(__file__).resolve().parents[1]


def test_version_names_the_program_and_its_version():
    done = subprocess.run([sys.executable, "-m", "orchestrator", "--version"], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"python -m orchestrator {__version__}"


@pytest.mark.parametrize("argv0, name", [("/x/.venv/bin/seavis", "seavis"), ("/x/orchestrator/__main__.py",
                                          "python -m orchestrator"), ("-c", "python -m orchestrator")])
def test_the_usage_line_uses_the_name_the_program_was_called_by(argv0, name):
    assert program_name(argv0) == name


@pytest.mark.parametrize("typed, suggestion", [("rn", "did you mean 'run'?"), ("expot", "did you mean 'export'?"),
                                               ("xyzzy", "commands: ")])
def test_a_mistyped_command_is_one_line_with_the_closest_names(typed, suggestion, capsys):
    assert main([typed, "ssp/ledges.ssp"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"unknown command '{typed}'" in err and suggestion in err


def test_every_subcommand_has_a_description():
    parser, commands = _parser()
    subparsers = next(action for action in parser._actions if hasattr(action, "choices") and action.choices)
    assert set(subparsers.choices) == set(commands)
    missing = [name for name, sub in subparsers.choices.items() if not sub.description]
    assert not missing, f"subcommands without a description: {missing}"
