"""A results folder read back: ``results.csv`` as columns, with ``run.json`` and ``metrics.json``."""

import json
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError, Problem


@dataclass
class RunData:
    """One run's results.

    Attributes
    ----------
    label : str
        How reports name the run.
    series : dict of ndarray
        ``time`` and one column per ``instance.variable``, SI units.
    info : dict
        The run's ``run.json``.
    metrics : dict
        The run's ``metrics.json`` (empty when there is none).
    """

    label: str
    series: dict
    info: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


def load_series(csv_path):
    """Read a ``results.csv`` into ``{column: ndarray}``.

    Raises
    ------
    InputError
        The file is missing, unreadable, not a results table (no ``time``
        column first, a value that is not a number, rows of different lengths).
    """
    import pandas as pd

    csv_path = Path(csv_path)
    if not csv_path.is_file():
        raise InputError([Problem(csv_path.parent, csv_path.name, "is missing",
                                  "give a results folder written by `python -m orchestrator run`")])
    try:
        frame = pd.read_csv(csv_path, engine="c", dtype=float, encoding="utf-8")
    except (ValueError, OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        raise InputError([Problem(csv_path, "-", f"is not a results table: {_first_line(error)}",
                                  "rerun the system to write it again")]) from None
    if not len(frame.columns) or frame.columns[0] != "time" or len(set(frame.columns)) != len(frame.columns):
        raise InputError([Problem(csv_path, "header", "does not start with 'time' or names a column twice",
                                  "give a results.csv written by `python -m orchestrator run`")])
    return {name: frame[name].to_numpy(dtype=float) for name in frame.columns}


def _first_line(error):
    text = str(error).strip().splitlines()
    return text[0] if text else type(error).__name__


def read_json_object(path):
    """A JSON file holding an object (``{}`` when the file is missing); :class:`InputError` when it is broken."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        value = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError, RecursionError) as error:
        raise InputError([Problem(path, "-", f"cannot be read as JSON: {_first_line(error)}",
                                  "rerun the system to write it again")]) from None
    if not isinstance(value, dict):
        raise InputError([Problem(path, "-", "is not a JSON object", "rerun the system to write it again")])
    return value


def read_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run``, every problem as :class:`InputError`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError([Problem(folder, "-", "is not a folder", "give a results folder written by `run`")])
    problems = []
    parts = {}
    for key, read in (("info", lambda: read_json_object(folder / "run.json")),
                      ("metrics", lambda: read_json_object(folder / "metrics.json")),
                      ("series", lambda: load_series(folder / "results.csv"))):
        try:
            parts[key] = read()
        except InputError as error:
            problems.extend(error.problems)
    if problems:
        raise InputError(problems)
    info = parts["info"]
    name = info.get("system")
    return RunData(label or (name if isinstance(name, str) else folder.name), parts["series"], info,
                   parts["metrics"])


def load_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run`` (see :func:`read_run`)."""
    return read_run(folder, label)
