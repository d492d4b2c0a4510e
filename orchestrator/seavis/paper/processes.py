"""Child processes of the paper reproduction: every run and the linearisation check get their own interpreter.

A child process per job keeps each FMU loaded once per interpreter, and lets the
linearisation check import the model cores from ``components/`` (which are not
installed with the orchestrator: they travel inside the FMUs) without touching
this interpreter's ``sys.path`` or module cache.
"""

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

#: The repository checkout this package runs from.
ROOT = Path(__file__).resolve().parents[3]
#: The design and model code (``seavis_design``, ``seavis_core``); on a child's path only.
COMPONENTS = ROOT / "components"


@dataclass(frozen=True)
class ChildResult:
    """How one child process ended.

    Attributes
    ----------
    returncode : int
        Its exit status.
    stderr : str
        The last 2000 characters of its standard error, stripped.
    wall_s : float
        Wall-clock time from start to end [s].
    """

    returncode: int
    stderr: str
    wall_s: float

    def last_line(self):
        """The last line of ``stderr`` ("" if there is none)."""
        lines = self.stderr.splitlines()
        return lines[-1] if lines else ""


def child_environment(paths):
    """This process's environment with ``paths`` first on ``PYTHONPATH``.

    Parameters
    ----------
    paths : sequence of path-like
        Folders to put before any ``PYTHONPATH`` already set.

    Returns
    -------
    dict
        The environment for :func:`subprocess.run`.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(p) for p in paths] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH")
                                                                   else []))
    return env


def run_python(arguments, paths):
    """Run ``python <arguments>`` (this interpreter) with ``paths`` first on its ``PYTHONPATH``.

    Parameters
    ----------
    arguments : sequence of str
        Arguments after the interpreter, e.g. ``["-m", "orchestrator", "run", ...]``.
    paths : sequence of path-like
        Folders the child imports from (see :func:`child_environment`).

    Returns
    -------
    ChildResult
    """
    started = time.monotonic()
    done = subprocess.run([sys.executable, *arguments], capture_output=True, text=True,
                          env=child_environment(paths))
    return ChildResult(done.returncode, done.stderr.strip()[-2000:], time.monotonic() - started)


def report_child(name, result, quiet):
    """One progress line on standard error: ``  name: exit N, T s`` and the last error line of a failure."""
    if not quiet:
        print(f"  {name}: exit {result.returncode}, {result.wall_s:.1f} s" +
              (f": {result.last_line()}" if result.returncode and result.stderr else ""), file=sys.stderr)
