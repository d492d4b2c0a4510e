"""``python -m orchestrator paper``: run the experiments and the linearisation check, then write the report."""

from pathlib import Path

from ...errors import InputError, Problem
from .experiments import run_experiments
from .linearisation import LINEARISATION_FILE, run_linearisation
from .page import PaperReport, write_index
from .processes import COMPONENTS
from .runs import load_runs


def reproduce(out="reports/paper", ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False, run=True,
              components=COMPONENTS) -> PaperReport:
    """Run the experiments into ``out`` and write ``out/index.html``.

    Parameters
    ----------
    out, ssp_dir : path-like
        Output folder; folder of the packed systems.
    stop_time_scale : float
        Multiplies every stop time.
    jobs : int, optional
        Runs at a time.
    quiet : bool
        No progress on standard error.
    run : bool
        False: reuse the results already in ``out`` (the linearisation check runs only if its file is missing).
    components : path-like
        Where the linearisation check's ``seavis_design`` and ``seavis_core`` are.

    Returns
    -------
    PaperReport

    Raises
    ------
    InputError
        A system is missing, or (``run`` false) ``out`` holds no results.
    """
    out = Path(out)
    records = run_experiments(out, ssp_dir, stop_time_scale, jobs, quiet) if run else None
    runs = load_runs(out)
    if not run and all(r.series is None for r in runs.values()):
        raise InputError([Problem(str(out), "-", "holds no results of the paper's runs",
                                  "run `python -m orchestrator paper` without --no-run first")])
    failure = ""
    if run or not (out / LINEARISATION_FILE).is_file():
        check = run_linearisation(out, components, quiet)
        if check.returncode:
            failure = f"exit {check.returncode}: {check.last_line()}"
    return write_index(out, runs, records, linear_failure=failure)
