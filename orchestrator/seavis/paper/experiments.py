"""The paper's experiments as data, and running them (each ``python -m orchestrator run`` in its own process).

:data:`EXPERIMENTS` lists every run and :data:`GROUPS` the figures they are
drawn in; the report, the runs table and the loading follow these two tuples,
so a new run (another plant, an ablation) is one more entry.
"""

import os
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ...errors import InputError, Problem
from ..scenarios import DISTURBED_STOP_TIME, GAIN_SCHEDULE_STOP_TIME, PAPER_COURSE_STOP_TIME
from .processes import ROOT, report_child, run_python

#: Files of a results folder; removed before a run so that the report never shows an older one.
RESULT_FILES = ("results.csv", "run.json", "metrics.json", "report.html")


@dataclass(frozen=True)
class Experiment:
    """One run: the system ``<ssp_dir>/<name>.ssp`` run for ``stop_time`` into ``<out>/<name>/``.

    Attributes
    ----------
    name : str
        System name, also the results folder's name.
    group : str
        Name of the :class:`Group` (figure) the run is drawn in.
    controller : str
        How the figures and tables label the run ("LQR", "PID").
    stop_time : float
        Simulated time [s].
    figure : str
        The paper's figure the run reproduces.
    """

    name: str
    group: str
    controller: str
    stop_time: float
    figure: str


@dataclass(frozen=True)
class Group:
    """Runs drawn together in one figure of the report.

    Attributes
    ----------
    name : str
        The :attr:`Experiment.group` of its runs.
    title : str
        Section title, the paper's section in brackets.
    caption : str
        What the figure compares (appended to the title).
    kind : str
        The figure: ``"course"`` (along the ledges track) or ``"gain_schedule"`` (over time, with the
        reference-step table).
    disturbed : bool
        Whether the runs meet disturbances (the figure then shades the disturbed window and plots them).
    """

    name: str
    title: str
    caption: str
    kind: str
    disturbed: bool = False


EXPERIMENTS = (
    Experiment("ledges", "nominal", "LQR", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    Experiment("ledges_pid", "nominal", "PID", PAPER_COURSE_STOP_TIME, "Fig. Benchmark (Sec. V-B)"),
    Experiment("ledges_disturbed", "disturbed", "LQR", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    Experiment("ledges_disturbed_pid", "disturbed", "PID", DISTURBED_STOP_TIME, "Fig. test with noise (Sec. V-C)"),
    Experiment("gain_schedule", "gain_schedule", "LQR", GAIN_SCHEDULE_STOP_TIME, "Fig. gain scheduling (Sec. V-D)"),
    Experiment("gain_schedule_pid", "gain_schedule", "PID", GAIN_SCHEDULE_STOP_TIME,
               "Fig. gain scheduling (Sec. V-D)"),
)
GROUPS = (
    Group("nominal", "Nominal comparison (Sec. V-B)", "LQR and PID, no disturbances", "course"),
    Group("disturbed", "Robustness to disturbances (Sec. V-C)", "LQR and PID, same draws", "course", disturbed=True),
    Group("gain_schedule", "Gain scheduling (Sec. V-D)", "LQR and PID while accelerating 0 → 5 m/s",
          "gain_schedule"),
)
GROUP_TITLES = {group.name: group.title for group in GROUPS}


def members(group):
    """The experiments of ``group`` (a :class:`Group` or its name), in :data:`EXPERIMENTS` order."""
    name = getattr(group, "name", group)
    return [e for e in EXPERIMENTS if e.group == name]


def run_one(experiment, ssp_dir, out, stop_time, quiet):
    """Run one experiment in a child process into ``out/<name>/``.

    Parameters
    ----------
    experiment : Experiment
    ssp_dir, out : path-like
        Folder of the packed systems; the paper's output folder.
    stop_time : float
        Simulated time [s].
    quiet : bool
        No progress line.

    Returns
    -------
    dict
        ``name``, ``exit`` (status), ``wall_s`` [s], ``stderr`` (its last 2000 characters).
    """
    folder = Path(out) / experiment.name
    for stale in RESULT_FILES:
        (folder / stale).unlink(missing_ok=True)
    result = run_python(["-m", "orchestrator", "run", str(Path(ssp_dir) / f"{experiment.name}.ssp"),
                         "--out", str(folder), "--stop-time", repr(float(stop_time)), "--quiet"], [ROOT])
    report_child(experiment.name, result, quiet)
    return {"name": experiment.name, "exit": result.returncode, "wall_s": round(result.wall_s, 2),
            "stderr": result.stderr}


def run_experiments(out, ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False, experiments=EXPERIMENTS):
    """Run ``experiments`` into ``out/<name>/``, ``jobs`` at a time.

    Parameters
    ----------
    out, ssp_dir : path-like
        Output folder; folder of the packed systems.
    stop_time_scale : float
        Multiplies every stop time (quick checks; the claims then mostly become "not comparable").
    jobs : int, optional
        Runs at a time (default 2, or 1 on one CPU).
    quiet : bool
        No progress on standard error.
    experiments : sequence of Experiment

    Returns
    -------
    list of dict
        One record per run, as :func:`run_one` returns.

    Raises
    ------
    InputError
        A system is missing, or ``stop_time_scale`` is not positive.
    """
    out, ssp_dir = Path(out), Path(ssp_dir)
    missing = [Problem(str(ssp_dir / f"{e.name}.ssp"), "file", "does not exist",
                       "run `make fmus` (builds the FMUs and every ssp/<name>.ssp)")
               for e in experiments if not (ssp_dir / f"{e.name}.ssp").is_file()]
    if missing:
        raise InputError(missing)
    if not stop_time_scale > 0:
        raise InputError([Problem("--stop-time-scale", str(stop_time_scale), "must be > 0")])
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or min(2, os.cpu_count() or 1)
    if not quiet:
        print(f"paper: {len(experiments)} runs ({jobs} at a time) into {out}/", file=sys.stderr)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda e: run_one(e, ssp_dir, out, e.stop_time * stop_time_scale, quiet), experiments))
