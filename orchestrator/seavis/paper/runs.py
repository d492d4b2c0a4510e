"""The experiments' results read back from ``<out>/<name>/`` (``results.csv`` and ``run.json``)."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from ...errors import InputError
from ...results.read import load_series, read_json_object
from ..icd import ENVIRONMENT, TIME
from .experiments import Experiment
from .studies import EXPERIMENTS

#: The disturbed stretch [m] of the ledges course when a run's parameters do not say (the scenarios' default).
DEFAULT_DISTURBANCE_RANGE = (52.0, 148.0)


@dataclass
class Run:
    """One experiment's results.

    Attributes
    ----------
    experiment : Experiment
    series : dict of ndarray or None
        ``results.csv`` as columns (SI units); None if the run left no usable results.
    info : dict
        Its ``run.json`` (empty if there is none).
    """

    experiment: Experiment
    series: Optional[dict]
    info: dict = field(default_factory=dict)

    @property
    def label(self):
        """How figures and tables name the run: its controller."""
        return self.experiment.controller

    @property
    def status(self):
        """``run.json``'s status ("completed", "failed", ...), or "missing" without results."""
        if self.series is None:
            return "missing"
        return self.info.get("status", "unknown")

    def parameter(self, instance, name, default=None):
        """The value of parameter ``instance.name`` in ``run.json``, or ``default``."""
        return self.info.get("parameters", {}).get(instance, {}).get(name, default)

    def disturbance_range(self):
        """``(x_start, x_end)`` [m] of the disturbed stretch of the track."""
        lo, hi = DEFAULT_DISTURBANCE_RANGE
        return (float(self.parameter(ENVIRONMENT, "disturbance_x_start", lo)),
                float(self.parameter(ENVIRONMENT, "disturbance_x_end", hi)))


def load_run(folder, experiment):
    """One :class:`Run` from ``folder``; an empty, cut or one-row ``results.csv`` counts as no results."""
    folder = Path(folder)
    info = read_json_object(folder / "run.json")  # broken: one line naming the file, exit 2
    series = None
    if (folder / "results.csv").is_file():
        try:
            series = load_series(folder / "results.csv")
        except InputError:  # an unreadable table is a missing run, and the report says so
            series = None
        if series is not None and len(series.get(TIME, ())) < 2:
            series = None
    return Run(experiment, series, info)


def load_runs(out, experiments=EXPERIMENTS):
    """``{name: Run}`` for ``experiments`` (default: every study's) in ``out`` (missing results: ``series=None``)."""
    return {e.name: load_run(Path(out) / e.name, e) for e in experiments}
