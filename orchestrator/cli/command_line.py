"""What every command's options and output share: one-line refusals, numbers checked up front, a safe stdout.

* :class:`OneLineParser` -- argparse, but a refused command line is one line
  naming the option (argparse's own ``error`` prints the whole usage first),
  and a negative number in exponent form (``--start-time -1e308``) is a
  value, not an unknown option.
* :func:`read_numbers` -- every numeric option read from its text and checked
  against its :class:`Number` rule before anything runs: a number at all,
  finite, inside its range (so an integer it implies fits); all problems at
  once, one line each.
* :func:`guard_standard_output` -- standard output that cannot be written (a
  full device, closed) or encoded (an ASCII locale and a non-ASCII path) no
  longer turns a finished command into a traceback with another exit status:
  characters the encoding lacks are written as escapes, and a write that
  fails is remembered and said in one line on standard error at the end
  (:func:`report_output_failure`).
"""

import argparse
import errno
import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Optional

from ..errors import InputError, Problem
from .exit_status import EXIT_BAD_INPUT

#: A negative number as a value: digits with an optional fraction and exponent, or -inf / -nan.
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose refusal is one line and exit status 2 (see the module doc)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse's own pattern takes -1e308 for an option; the values of our number options may be negative.
        self._negative_number_matcher = NEGATIVE_NUMBER

    def parse_args(self, args=None, namespace=None):
        # argparse reads ``--out=--`` as the value [] (it drops a "--"), which no command expects.
        for word in sys.argv[1:] if args is None else args:
            option, equals, value = str(word).partition("=")
            if equals and option.startswith("--") and value == "--":
                self.error(f"argument {option}: '--' is not a value")
        return super().parse_args(args, namespace)

    def error(self, message):
        text = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {text}; see {self.prog} --help\n")


@dataclass(frozen=True)
class Number:
    """How one numeric option is read and what it may hold.

    Attributes
    ----------
    kind : {"seconds", "whole", "factor"}
        A number of seconds (float), a whole number (int) or a plain factor (float).
    low, high : number, optional
        The least and greatest value allowed (inclusive), None for no bound.
    above : bool
        ``low`` itself is not allowed (the value must be greater).
    example : str
        A value to suggest.
    finite : bool
        Refuse infinity and NaN here (False: the command's own check says what the value must be).
    """

    kind: str
    low: Optional[float] = None
    high: Optional[float] = None
    above: bool = False
    example: str = "1"
    finite: bool = True

    def problem(self, option, text):
        """The :class:`Problem` of ``text`` as this option's value, or None; and the value read."""
        what = {"seconds": "a number of seconds", "whole": "a whole number", "factor": "a number"}[self.kind]
        shown = repr(text) if len(text) <= 40 else repr(text[:40]) + "…"
        try:
            value = int(text) if self.kind == "whole" else float(text)
        except (ValueError, OverflowError):  # int("1e3"), int of 5000 digits, float("x")
            return Problem(option, shown, f"is not {what}", f"give e.g. {self.example}"), None
        infinite = self.kind != "whole" and not math.isfinite(value)  # an int is finite (and may exceed any float)
        if infinite and self.finite:
            return Problem(option, shown, f"is not a finite {what[2:]}", f"give e.g. {self.example}"), None
        if infinite:
            return None, value
        if self.low is not None and (value < self.low or (self.above and value == self.low)) or \
                self.high is not None and value > self.high:
            return Problem(option, text if len(text) <= 40 else text[:40] + "…", f"must be {self.range_text()}",
                           f"give e.g. {self.example}"), None
        return None, value

    def range_text(self):
        """``"1 to 16"``, ``"greater than 0"``, ``"at least 0"`` ..."""
        def number(x):
            return f"{x:g}" if isinstance(x, float) else str(x)

        if self.low is not None and self.high is not None and not self.above:
            return f"{number(self.low)} to {number(self.high)}"
        parts = []
        if self.low is not None:
            parts.append(f"{'greater than' if self.above else 'at least'} {number(self.low)}")
        if self.high is not None:
            parts.append(f"at most {number(self.high)}")
        return " and ".join(parts)


def read_numbers(args, rules):
    """``{option: value or None}`` of the options ``rules`` names (``{"--stop-time": Number(...)}``).

    Raises
    ------
    InputError
        One line per option whose text is no such number or lies outside its range.
    """
    values, problems = {}, []
    for option, rule in rules.items():
        text = getattr(args, option.lstrip("-").replace("-", "_"))
        if text is None:
            values[option] = None
            continue
        problem, values[option] = rule.problem(option, str(text))
        if problem is not None:
            problems.append(problem)
    if problems:
        raise InputError(problems)
    return values


#: The longest name of one path component and the longest path Linux takes [bytes] (NAME_MAX, PATH_MAX - 1).
NAME_MAX, PATH_MAX = 255, 4095
#: What the errors the OS gives for a path mean, in a few words.
PATH_ERRORS = {errno.EACCES: "permission denied", errno.EPERM: "permission denied",
               errno.ENOTDIR: "a part of the path is a file, not a folder",
               errno.ELOOP: "it runs through a loop of symbolic links",
               errno.ENAMETOOLONG: "the path or a name in it is too long for the file system",
               errno.EROFS: "the file system is read-only", errno.ENOSPC: "the disk is full",
               errno.EDQUOT: "the disk quota is exceeded", errno.EIO: "an input/output error",
               errno.EISDIR: "it is a folder", errno.EEXIST: "it already exists", errno.EINVAL: "it is not valid",
               errno.ENOENT: "it does not exist"}


def shown_path(path, limit=80):
    """``path`` for a one-line message: at most ``limit`` characters, a long one cut with its length in bytes."""
    text = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    if len(text) <= limit:
        return text
    return f"{text[:limit // 2]}…{text[-limit // 4:]} ({len(os.fsencode(str(path)))} bytes)"


def text_problem(option, text):
    """Why ``text``, given as ``option``, cannot be written into a report (one :class:`Problem`), or None.

    The command line hands over bytes that are not UTF-8 as lone surrogates (Python's ``surrogateescape``);
    such a value cannot be written into a UTF-8 file, so it is refused before anything is written.
    """
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return Problem(option, shown_path(text), "is not UTF-8 text (bytes the locale could not decode)",
                       "give it in UTF-8")
    return None


def os_reason(error):
    """A few words for an :class:`OSError` of a path (permission denied, the path is too long ...)."""
    return PATH_ERRORS.get(getattr(error, "errno", None)) or getattr(error, "strerror", None) or str(error)


def path_problem(option, path):
    """Why ``path``, given as ``option``, cannot be used (one :class:`Problem`), or None.

    Checked without creating anything: a name longer than NAME_MAX bytes or a
    path longer than PATH_MAX, a NUL byte, and what looking the path up (and
    each existing folder above it) tells: permission denied, a file where a
    folder is needed, a loop of links. A path that does not exist yet is no
    problem here (the command says if it must exist).
    """
    text = str(path)
    shown = shown_path(text)
    if "\0" in text:
        return Problem(option, shown, "holds a NUL byte, which no path may hold", "give the path without it")
    raw = os.fsencode(text)
    longest = max((len(part) for part in raw.split(b"/")), default=0)
    if longest > NAME_MAX:
        return Problem(option, shown, f"has a name of {longest} bytes; a file or folder name may have at most "
                       f"{NAME_MAX}", "give a shorter name")
    if len(raw) > PATH_MAX:
        return Problem(option, shown, f"is {len(raw)} bytes long; a path may have at most {PATH_MAX}",
                       "give a shorter path")
    try:
        os.stat(raw)
    except (FileNotFoundError, NotADirectoryError):  # the command says what it needs (and names the file above)
        pass
    except OSError as error:
        return Problem(option, shown, f"cannot be used: {os_reason(error)}", "give a path you can use")
    return None


def path_problems(args, options):
    """The :func:`path_problem` of every path among ``args``' ``options`` (``{dest: how problems name it}``)."""
    problems = []
    for dest, option in options.items():
        value = getattr(args, dest, None)
        for path in value if isinstance(value, list) else [value]:
            if isinstance(path, str):
                problem = path_problem(option, path)
                if problem is not None:
                    problems.append(problem)
    return problems


class GuardedOutput:
    """A text stream in front of ``stream`` that never raises on write: the first failure is kept instead."""

    def __init__(self, stream):
        self.stream = stream
        #: The first :class:`OSError` or :class:`ValueError` (a closed file) a write or flush raised.
        self.failure = None

    def write(self, text):
        if self.failure is None:
            try:
                return self.stream.write(text)
            except (OSError, ValueError) as error:
                self.failure = error
        return len(text)

    def flush(self):
        if self.failure is None:
            try:
                self.stream.flush()
            except (OSError, ValueError) as error:
                self.failure = error

    def __getattr__(self, name):  # isatty, fileno, encoding ...: the stream's own
        return getattr(self.__dict__["stream"], name)


def guard_standard_output():
    """Put :class:`GuardedOutput` in front of ``sys.stdout`` (escapes for what its encoding lacks); return it.

    None when there is no standard output (it was closed when the process started).
    """
    stream = sys.stdout
    if stream is None:
        return None
    if isinstance(stream, GuardedOutput):
        return stream
    try:
        stream.reconfigure(errors="backslashreplace")  # an ASCII locale prints a non-ASCII path as escapes
    except (AttributeError, ValueError, OSError):
        pass
    guard = sys.stdout = GuardedOutput(stream)
    return guard


def report_output_failure(guard, program):
    """Flush ``guard``; if standard output failed, say so in one line on standard error (if it can take it)."""
    if guard is None:
        return
    guard.flush()
    if guard.failure is None:
        return
    error = guard.failure
    reason = getattr(error, "strerror", None) or str(error) or type(error).__name__
    try:
        print(f"{program}: cannot write to standard output: {reason}; the command's outcome is its exit status",
              file=sys.stderr)
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):
        pass
