"""The SeaVis application's subcommands: ``build-ssp`` and ``paper``."""

import os
import signal
import sys
from pathlib import Path

from ..cli.command_line import Number, path_problem, read_numbers, shown_path
from ..errors import InputError, Problem
from ..cli.exit_status import EXIT_OK, EXIT_RUN_FAILED
from ..observer.progress import add_progress_option, progress_wanted
from ..termination import SignalStop, forward_to_children


def cmd_build_ssp(args):
    from .scenarios import build_all

    for path in build_all(fmu_dir=args.fmus, ssp_dir=args.ssp_dir):
        print(f"wrote {path}")
    return EXIT_OK


def _add_paper_parser(sub):
    paper = sub.add_parser(
        "paper", help="reproduce the paper's Sec. V in two studies (as published, physical) and ablations, in one "
                      "report (see docs/PAPER.md)",
        description="Run the nominal, disturbed and gain-scheduling systems with LQR and PID on the reference's "
                    "linear plant (as published: the paper_* systems) and on the nonlinear ROTV (physical), and the "
                    "ablation runs of the physical designs, into OUT/<name>/, and write OUT/index.html: the "
                    "paper's figures, every claim beside each study's measurement with a verdict and the cause "
                    "of each failure, the verdicts the ablations flip, the actuation of every run, the "
                    "linearisation check and every difference from the paper.")
    paper.add_argument("--out", default="reports/paper", help="output folder (default: reports/paper)")
    paper.add_argument("--ssp-dir", default="ssp", help="folder with the packed systems (default: ssp)")
    paper.add_argument("--stop-time-scale", default="1", metavar="S",
                       help="multiply every run's stop time by S (quick checks; most claims then become "
                            "'not comparable')")
    paper.add_argument("--jobs", metavar="N", help="runs at a time, 1 to 64 (default: 2, or 1 on one CPU)")
    paper.add_argument("--reference-logs", metavar="DIR",
                       help="folder with the reference's logged 5 m/s runs, under the file names of "
                            "shared/reference/logs/README.md (lqr_ledges_5ms.csv, ...), compared with the published "
                            "study; default: ../shared/reference/logs where it exists (the page says when none are "
                            "found)")
    paper.add_argument("--no-run", action="store_true", help="rebuild index.html from the results already in OUT")
    paper.add_argument("--quiet", action="store_true", help="no summary and, unless --progress is given, no progress")
    add_progress_option(paper, "the number of runs, then one line per run as it ends (exit status, wall time)",
                        shown_as="plain lines, on a terminal too")


#: The paper's numeric options, checked before anything runs (one line each, exit 2).
PAPER_NUMBERS = {"--stop-time-scale": Number("factor", 0.0, 1000.0, above=True, example="0.1"),
                 "--jobs": Number("whole", 1, 64, example="2")}


def reference_logs_folder(option):
    """The folder ``--reference-logs`` names (it must be a folder), or the default folder (which may not exist)."""
    from .paper.reference_logs import DEFAULT_LOG_FOLDER

    if option is None:
        return DEFAULT_LOG_FOLDER
    problem = path_problem("--reference-logs", option)
    if problem is None and not os.path.isdir(option):
        problem = Problem("--reference-logs", shown_path(option), "is not a folder",
                          "give the folder that holds lqr_ledges_5ms.csv and the other logs")
    if problem is not None:
        raise InputError([problem])
    return Path(option)


def cmd_paper(args):
    from .paper import reproduce

    numbers = read_numbers(args, PAPER_NUMBERS)
    logs = reference_logs_folder(args.reference_logs)
    # The runs are child processes: a signal is passed on to them as SIGTERM (each stops after its base step
    # and records it; a Ctrl-C that reached them too is not doubled), and the wait for them ends at once.
    with SignalStop(on_signal=lambda signum: forward_to_children(signal.SIGTERM)) as stop, stop.raising():
        result = reproduce(args.out, args.ssp_dir, numbers["--stop-time-scale"], numbers["--jobs"],
                           not progress_wanted(args), run=not args.no_run, reference_logs=logs)
    if not args.quiet:
        print(f"paper: {result.summary_line()}; report {result.path}")
    failed = [name for name, run in result.runs.items() if run.status != "completed"]
    if failed:
        print(f"paper: run(s) not completed: {', '.join(failed)} (see {args.out}/<name>/run.json)", file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK



def add_commands(sub):
    """Add ``build-ssp`` and ``paper`` to the CLI's subparsers; return their handlers."""
    build = sub.add_parser("build-ssp", help="write ssp/<name>/ sources and pack ssp/<name>.ssp archives",
                           description="Write every SeaVis system of orchestrator/seavis/scenarios.py as its "
                                       "human-readable sources ssp/<name>/ (SystemStructure.ssd, resources/*.ssv) "
                                       "and pack ssp/<name>.ssp with the FMUs of --fmus.")
    build.add_argument("--fmus", default="fmus", help="folder with the built FMUs (default: fmus)")
    build.add_argument("--ssp-dir", default="ssp", help="where to write (default: ssp)")
    _add_paper_parser(sub)
    return {"build-ssp": cmd_build_ssp, "paper": cmd_paper}
