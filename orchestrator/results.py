"""A results folder read back: ``results.csv`` as columns, with ``run.json`` and ``metrics.json``."""

import json
from dataclasses import dataclass, field
from pathlib import Path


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
    """Read a ``results.csv`` into ``{column: ndarray}``."""
    import pandas as pd

    frame = pd.read_csv(csv_path, engine="c")
    return {name: frame[name].to_numpy(dtype=float) for name in frame.columns}


def load_run(folder, label=None):
    """Load a results folder written by ``python -m orchestrator run``."""
    folder = Path(folder)
    info = json.loads((folder / "run.json").read_text()) if (folder / "run.json").exists() else {}
    metrics = json.loads((folder / "metrics.json").read_text()) if (folder / "metrics.json").exists() else {}
    return RunData(label or info.get("system", folder.name), load_series(folder / "results.csv"), info, metrics)
