"""The paper's runs as data, and running them (each ``python -m orchestrator run`` in its own process).

An :class:`Experiment` is one run: a packed system, optional parameter overrides (an ablation is
a physical system with overrides) and a stop time. The studies that group them
(:mod:`.studies`) and the ablations (:mod:`.ablations`) are lists of experiments; the report,
the runs table and the loading follow those lists, so a new run is one more entry.
"""

import os
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ...errors import InputError, Problem
from .processes import ROOT, report_child, run_python

#: Files of a results folder; removed before a run so that the report never shows an older one.
RESULT_FILES = ("results.csv", "run.json", "metrics.json", "report.html")


@dataclass(frozen=True)
class Experiment:
    """One run: the system ``<ssp_dir>/<system>.ssp`` run for ``stop_time`` into ``<out>/<name>/``.

    Attributes
    ----------
    name : str
        The results folder's name (unique among all runs of the command).
    group : str
        Name of the :class:`Group` (figure) the run is drawn in ("" for none).
    controller : str
        How the figures and tables label the run ("LQR", "PID").
    stop_time : float
        Simulated time [s].
    figure : str
        The paper's figure the run reproduces.
    role : str
        The part it plays in its study's claims: the name of the physical study's run it
        corresponds to (``"ledges"``, ``"ledges_pid"``, ...); default: ``name``.
    system : str
        The packed system's name (default: ``name``).
    overrides : tuple of (str, str, object)
        ``(instance, parameter, value)`` passed as ``--param instance.parameter=value``.
    report : bool
        Write the run's own ``report.html`` and ``metrics.json`` (false: ``--no-report``, faster).
    """

    name: str
    group: str
    controller: str
    stop_time: float
    figure: str
    role: str = ""
    system: str = ""
    overrides: tuple = ()
    report: bool = True

    @property
    def role_name(self):
        """The run's role in its study (:attr:`role`, or :attr:`name`)."""
        return self.role or self.name

    @property
    def system_name(self):
        """The packed system run (:attr:`system`, or :attr:`name`)."""
        return self.system or self.name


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
        The figure: ``"course"`` (along the ledges track), ``"gain_schedule"`` (over time, with the
        reference-step table) or ``"step"`` (one reference step over time).
    disturbed : bool
        Whether the runs meet disturbances (the figure then shades the disturbed window and plots them).
    """

    name: str
    title: str
    caption: str
    kind: str
    disturbed: bool = False


GROUPS = (
    Group("nominal", "Nominal comparison (Sec. V-B)", "LQR and PID, no disturbances", "course"),
    Group("disturbed", "Robustness to disturbances (Sec. V-C)", "LQR and PID, same draws", "course", disturbed=True),
    Group("gain_schedule", "Gain scheduling (Sec. V-D)", "LQR and PID while accelerating 0 → 5 m/s",
          "gain_schedule"),
    Group("tuning", "The tuning experiment (Sec. V)", "a 0.5 m altitude-reference step on flat terrain at 5 m/s",
          "step"),
)
GROUP_TITLES = {group.name: group.title for group in GROUPS}


def parameter_text(value):
    """``value`` as the command line's ``--param`` reads it (booleans as ``true``/``false``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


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
    arguments = ["-m", "orchestrator", "run", str(Path(ssp_dir) / f"{experiment.system_name}.ssp"),
                 "--out", str(folder), "--overwrite", "--stop-time", repr(float(stop_time)), "--quiet"]
    for instance, parameter, value in experiment.overrides:
        arguments += ["--param", f"{instance}.{parameter}={parameter_text(value)}"]
    if not experiment.report:
        arguments.append("--no-report")
    result = run_python(arguments, [ROOT])
    report_child(experiment.name, result, quiet)
    return {"name": experiment.name, "exit": result.returncode, "wall_s": round(result.wall_s, 2),
            "stderr": result.stderr}


def run_experiments(out, experiments, ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False):
    """Run ``experiments`` into ``out/<name>/``, ``jobs`` at a time.

    Parameters
    ----------
    out : path-like
        Output folder.
    experiments : sequence of Experiment
    ssp_dir : path-like
        Folder of the packed systems.
    stop_time_scale : float
        Multiplies every stop time (quick checks; the claims then mostly become "not comparable").
    jobs : int, optional
        Runs at a time (default 2, or 1 on one CPU).
    quiet : bool
        No progress on standard error.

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
    systems = sorted({e.system_name for e in experiments})
    missing = [Problem(str(ssp_dir / f"{name}.ssp"), "file", "does not exist",
                       "run `make fmus` (builds the FMUs and every ssp/<name>.ssp)")
               for name in systems if not (ssp_dir / f"{name}.ssp").is_file()]
    if missing:
        raise InputError(missing)
    if not stop_time_scale > 0:
        raise InputError([Problem("--stop-time-scale", str(stop_time_scale), "must be > 0")])
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or min(2, os.cpu_count() or 1)
    if not quiet:
        print(f"paper: {len(experiments)} runs ({jobs} at a time) into {out}/", file=sys.stderr)
    # Longest first, so that two at a time the last runs are short ones and both workers end together.
    order = sorted(range(len(experiments)), key=lambda i: -experiments[i].stop_time)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        done = dict(zip(order, pool.map(
            lambda i: run_one(experiments[i], ssp_dir, out, experiments[i].stop_time * stop_time_scale, quiet),
            order)))
    return [done[i] for i in range(len(experiments))]
