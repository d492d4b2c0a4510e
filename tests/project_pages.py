"""Write every kind of page the project writes, from real runs, for :mod:`page_check` (``make check-pages``).

:func:`write_project_pages` runs the command line as a user does: ``run`` of
ssp/ledges.ssp and ssp/ledges_pid.ssp (their SeaVis run reports), ``compare``
of the two with ``--label`` (the SeaVis comparison), the generic report of the
same two folders (what a system no application knows gets, alone and side by
side), a small ``sweep`` (the campaign report) and, unless left out, ``paper``
at a tenth of its stop times (the paper's page).
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def orchestrator(*args, cwd=ROOT):
    """Run ``python -m orchestrator ARGS``; raise with its stderr when it fails."""
    done = subprocess.run([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise RuntimeError(f"orchestrator {' '.join(map(str, args))}: exit {done.returncode}: {done.stderr.strip()}")
    return done


def write_generic_reports(out, folders):
    """The generic report of ``folders`` alone (the first) and side by side: ``[run page, comparison page]``."""
    from orchestrator.report.generic import write_report
    from orchestrator.results.read import read_run

    runs = []
    for folder in folders:
        run = read_run(folder)
        run.folder = Path(folder)
        runs.append(run)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [write_report(out / "run.html", runs[:1]), write_report(out / "compare.html", runs)]


def write_project_pages(out, ssp_dir=ROOT / "ssp", stop_time=None, paper=True, sweep=True):
    """Write the pages into ``out``; return their paths.

    Parameters
    ----------
    out : path-like
        Folder for the results folders and pages (created; earlier pages are overwritten).
    ssp_dir : path-like
        Where ``ledges.ssp`` and ``ledges_pid.ssp`` (and, for ``paper``, every system of the paper) are.
    stop_time : float, optional
        Stop time [s] of the two runs (default: their systems' own).
    paper : bool
        Also run ``paper --stop-time-scale 0.1`` and check its page (about a minute).
    sweep : bool
        Also run a two-case ``sweep`` (3 s each) and check its campaign report.
    """
    out, ssp_dir = Path(out), Path(ssp_dir)
    stop = [] if stop_time is None else ["--stop-time", stop_time]
    folders = []
    for name in ("ledges", "ledges_pid"):
        orchestrator("run", ssp_dir / f"{name}.ssp", "--out", out / name, "--overwrite", "--quiet", *stop)
        folders.append(out / name)
    orchestrator("compare", *folders, "--label", "LQR", "--label", "PID", "--out", out / "compare", "--overwrite")
    pages = [out / "ledges" / "report.html", out / "ledges_pid" / "report.html", out / "compare" / "report.html"]
    pages += write_generic_reports(out / "generic", folders)
    if sweep:
        shutil.rmtree(out / "sweep", ignore_errors=True)  # a fresh campaign, not a resumed one
        orchestrator("sweep", ssp_dir / "ledges.ssp", "--seeds", 2, "--workers", 0, "--stop-time", 3, "--quiet",
                     "--out", out / "sweep")
        pages.append(out / "sweep" / "report.html")
    if paper:
        shutil.rmtree(out / "paper", ignore_errors=True)
        orchestrator("paper", "--out", out / "paper", "--ssp-dir", ssp_dir, "--stop-time-scale", 0.1, "--quiet")
        pages.append(out / "paper" / "index.html")
    return pages
