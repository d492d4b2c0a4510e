"""The project's error types.

Two kinds of failure reach the user:

* :class:`InputError` -- something the user gave us is wrong: a file, an XML
  element, a parameter, a command-line value. It carries *all* the problems
  found in one pass as a list of :class:`Problem`, each of which renders as one
  line ``FILE: ELEMENT: what is wrong; what to do``. The CLI prints each
  problem on its own line and exits with status 2.
* :class:`RunError` -- the inputs were accepted but the run failed (an FMU
  returned an error status, a value became NaN, ...).

Both derive from :class:`MasterError`, so ``except MasterError`` catches every
error the project raises on purpose; anything else is a bug.
"""

from dataclasses import dataclass
from os import PathLike
from typing import Iterable, Optional, Union


class MasterError(Exception):
    """Base class of the errors the master raises on purpose."""


def _one_line(text):
    return " ".join(str(text).split())


@dataclass(frozen=True)
class Problem:
    """One thing wrong with the user's input.

    Parameters
    ----------
    file : str or path
        The file (or command-line option) the problem is in. For a file inside
        an archive: ``"ssp/ledges.ssp (resources/ROTV.fmu)"``.
    element : str
        The element inside the file: an XML element with its identifying
        attributes and line, a variable ``instance.name``, a zip entry ...
    message : str
        What is wrong and, after a ``;``, what to do about it.
    hint : str, optional
        What to do, if not already part of ``message``.
    """

    file: Union[str, PathLike]
    element: str
    message: str
    hint: str = ""

    def __str__(self):
        text = f"{self.file}: {self.element}: {self.message}"
        if self.hint:
            text += f"; {self.hint}"
        return _one_line(text)


class InputError(MasterError):
    """Bad user input: one or more :class:`Problem`.

    ``str(error)`` is the problems, one per line. ``error.problems`` is the list.
    """

    def __init__(self, problems: Iterable[Problem]):
        self.problems = list(problems)
        if not self.problems:
            raise ValueError("InputError needs at least one Problem")
        super().__init__("\n".join(str(problem) for problem in self.problems))

    @classmethod
    def single(cls, file, element, message, hint=""):
        """An :class:`InputError` with one :class:`Problem`."""
        return cls([Problem(file, element, message, hint)])

    def lines(self):
        """The problems rendered one per line (what the CLI prints)."""
        return [str(problem) for problem in self.problems]


class RunError(MasterError):
    """A failure during a co-simulation run.

    Parameters
    ----------
    message : str
        What failed, naming the instance and, where known, the time.
    instance : str, optional
        The instance that failed.
    variable : str, optional
        The variable concerned, if any.
    time : float, optional
        Simulation time of the failure [s].
    """

    def __init__(self, message, *, instance: Optional[str] = None, variable: Optional[str] = None,
                 time: Optional[float] = None):
        self.instance = instance
        self.variable = variable
        self.time = time
        super().__init__(message)
