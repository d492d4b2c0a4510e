"""``python -m orchestrator paper``: both studies, the ablations and the linearisation check, then the report."""

from pathlib import Path

from ...errors import InputError, Problem
from ...results.folder import ResultsFolder
from .ablations import ABLATIONS, ablation_experiments
from .experiments import run_experiments
from .linearisation import LINEARISATION_FILE, run_linearisation
from .matched import matched_experiments
from .page import PaperReport, write_index
from .processes import COMPONENTS
from .reference_logs import DEFAULT_LOG_FOLDER, load_reference_logs
from .runs import load_runs
from .studies import EXPERIMENTS, PHYSICAL, PID_ROLE, STUDIES
from .tuning import read_tuning


def study_tunings(ssp_dir):
    """``{study name: Tuning}``: the PID tuning record of each study tuned here, read from the PID FMU in its PID
    system (a study not tuned here has its record measured on its runs: :func:`~.page.study_tuning`)."""
    return {s.name: read_tuning(Path(ssp_dir) / f"{s.system(PID_ROLE)}.ssp", s.plant) for s in STUDIES if s.tuned}


def reproduce(out="reports/paper", ssp_dir="ssp", stop_time_scale=1.0, jobs=None, quiet=False, run=True,
              components=COMPONENTS, ablations=ABLATIONS, reference_logs=DEFAULT_LOG_FOLDER) -> PaperReport:
    """Run both studies and the ablations into ``out`` and write ``out/index.html``.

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
    ablations : sequence of Ablation
        The ablations to run (default: all).
    reference_logs : path-like
        Folder of the reference's logged runs (read at run time, compared with the published study);
        a folder without them gives a page that says so.

    Returns
    -------
    PaperReport

    Raises
    ------
    InputError
        A system is missing, or (``run`` false) ``out`` holds no results.
    """
    out = Path(out)
    tunings = study_tunings(ssp_dir)
    extra, skipped = ablation_experiments(tunings[PHYSICAL.name], ablations)
    matched = matched_experiments()
    experiments = list(EXPERIMENTS) + matched + extra
    # The paper's folder like a run's: refused on a pseudo file system, under a file or with foreign files,
    # and locked while written; each run replaces its own subfolder (clean=False).
    members = ([e.name for e in EXPERIMENTS] + [e.name for e in matched] + [a.folder for a in ABLATIONS]
               + ["index.html", "claims.json", LINEARISATION_FILE])
    with ResultsFolder(out, members, "--out", overwrite=True, clean=False):
        records = run_experiments(out, experiments, ssp_dir, stop_time_scale, jobs, quiet) if run else None
        runs = load_runs(out, experiments)
        if not run and all(r.series is None for r in runs.values()):
            raise InputError([Problem(str(out), "-", "holds no results of the paper's runs",
                                      "run `python -m orchestrator paper` without --no-run first")])
        failure = ""
        if run or not (out / LINEARISATION_FILE).is_file():
            check = run_linearisation(out, components, quiet)
            if check.returncode:
                failure = f"exit {check.returncode}: {check.last_line()}"
        return write_index(out, runs, tunings, records, ablations, skipped, linear_failure=failure,
                           reference_logs=load_reference_logs(reference_logs))
