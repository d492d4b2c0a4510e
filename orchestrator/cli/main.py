"""Command line: ``python -m orchestrator COMMAND …`` (also installed as a console script, see pyproject.toml).

Exit status: 0 success; 1 a run failed (results up to the failure are kept);
2 bad input (one line per problem: file, element, what to do); 130 Ctrl-C;
143 SIGTERM.
"""

import argparse
import contextlib
import shutil
import signal
import sys
from pathlib import Path

from ..run.application import installed_applications
from .command_line import (Number, OneLineParser, guard_standard_output, os_reason, path_problems, read_numbers,
                           report_output_failure, shown_path, text_problem)
from ..errors import InputError, MasterError, Problem
from .exit_status import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED, EXIT_TERMINATED
from ..run.overrides import overrides_from
from ..observer.progress import add_progress_option, progress_wanted
from ..termination import SignalStop


def program_name(argv0=None):
    """How the user called us: the console script's own name, else ``python -m orchestrator``."""
    name = Path(argv0 if argv0 is not None else sys.argv[0]).name
    return name if name and name not in ("__main__.py", "-c", "") and not name.endswith(".py") else "python -m orchestrator"


def _parser():
    from .. import __version__

    parser = OneLineParser(
        prog=program_name(),
        description="Fixed-step multi-rate co-simulation master for SSP systems of FMI 2.0 and 3.0 co-simulation FMUs: "
                    "run systems, compare runs, sweep parameters; installed applications add their own commands.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    _add_run_parser(sub)

    compare = sub.add_parser("compare", help="one report setting several results folders side by side",
                             description="Write one report that sets the results folders side by side (the "
                                         "report of the first folder's application, if every folder has its "
                                         "columns, else the generic one).")
    compare.add_argument("folders", nargs="+", help="results folders written by `run`")
    compare.add_argument("--out", default="reports/compare", help="output folder (default: reports/compare)")
    compare.add_argument("--overwrite", action="store_true", help="replace an earlier comparison in the folder")
    compare.add_argument("--label", action="append", metavar="NAME",
                         help="how the report names a folder's run: one per folder, in their order (repeatable; "
                              "default: each run's system name)")

    check = sub.add_parser("check", help="validate a system without running it (exit 2 on problems)",
                           description="Read and validate a system and load every FMU far enough to know that it "
                                       "can be instantiated, without running it; every problem is one line, "
                                       "exit 2.")
    check.add_argument("system")
    check.add_argument("--fmu-dir", default="fmus", help="for an SSP folder or .ssd: where to find FMUs")

    describe = sub.add_parser("describe", help="list an FMU's variables with units",
                              description="List an FMU's variables: causality, type, name, start value, unit and "
                                          "description.")
    describe.add_argument("fmu")
    _add_export_parser(sub)
    _add_sweep_parser(sub)
    commands = dict(COMMANDS)
    for application in installed_applications():
        commands.update(application.add_commands(sub))
    return parser, commands


def build_parser():
    """The command line's parser and ``{command: handler}``, with every installed application's commands."""
    return _parser()


def _add_run_parser(sub):
    run = sub.add_parser("run", help="run a system (.ssp archive, .ssd file or unpacked folder)",
                         description="Run a system with the fixed-step multi-rate master and write its results "
                                     "(results.csv, results.parquet or results.mat), run.json, report.html and, "
                                     "for a system an installed application knows, metrics.json.")
    run.add_argument("system", help="an .ssp archive, a SystemStructure.ssd file or an unpacked SSP folder")
    run.add_argument("--out", help="results folder (default: reports/<system name>/, the name made safe)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the results of an earlier run in the folder (default: refuse a used folder)")
    run.add_argument("--param", action="append", default=[], metavar="INSTANCE.NAME=VALUE",
                     help="override a parameter, e.g. --param lag.tau=0.5 (repeatable)")
    run.add_argument("--start-time", metavar="T",
                     help="start time [s] (default: the SSD's DefaultExperiment); the stop time must be a whole "
                          "number of base steps after it")
    run.add_argument("--stop-time", metavar="T", help="stop time [s] (default: the SSD's DefaultExperiment)")
    run.add_argument("--format", default="csv", dest="results_format", metavar="{csv,parquet,mat}",
                     help="results file: results.csv (default), results.parquet (units in the fields' metadata) "
                          "or results.mat (the OpenModelica/Dymola result layout, for OMEdit and DyMat)")
    run.add_argument("--output-interval", metavar="S",
                     help="record every S seconds, a whole multiple of the base step (default: every base step)")
    run.add_argument("--output-variables", action="extend", nargs="+", metavar="NAME",
                     help="record only these INSTANCE.VARIABLE columns (and time); repeatable; give SYSTEM "
                          "before this option")
    run.add_argument("--quiet", action="store_true", help="no summary and, unless --progress is given, no progress")
    add_progress_option(run, "simulated time, speed against real time and ETA")
    run.add_argument("--no-report", action="store_true", help="write the results file and run.json only")
    run.add_argument("--fmu-dir", default="fmus",
                     help="for an SSP folder or .ssd: where to find FMUs by file name (default: fmus)")
    run.add_argument("--processes", default="1", metavar="N",
                     help="step the instances in N processes, forked after initialisation and split by the time "
                          "each takes in the first second (default 1; same results; for a long run on a machine "
                          "with N free cores, not inside a campaign). Only for FMUs that start no threads and hold "
                          "no files or sockets, e.g. pythonfmu's (docs/MASTER.md)")


def _add_sweep_parser(sub):
    sweep = sub.add_parser(
        "sweep", help="Monte Carlo / parameter sweep of one or more systems on Dask (see docs/CLUSTER.md)",
        description="Run every case of SYSTEM(s) x --grid x --seeds as an independent co-simulation on Dask "
                    "(local worker processes by default, any cluster with --scheduler) and write metrics.parquet, "
                    "metrics.csv, campaign.json and report.html.")
    sweep.add_argument("systems", nargs="+", metavar="SYSTEM",
                       help="one or more systems (.ssp, .ssd or SSP folder); several are one more swept dimension")
    sweep.add_argument("--seeds", metavar="N",
                       help="N replicates per grid point; replicate k sets every seed parameter to a seed derived "
                            "from --base-seed, k and the parameter name (default: the SSP's seeds, one run)")
    sweep.add_argument("--base-seed", default="0", metavar="B", help="base of the derived seeds (default 0)")
    sweep.add_argument("--seed-param", action="extend", nargs="+", default=[], metavar="INSTANCE.PARAM",
                       help="parameters set per replicate (default: every parameter named 'seed', e.g. "
                            "every instance's seed)")
    sweep.add_argument("--grid", action="append", default=[], metavar="INSTANCE.PARAM=V1,V2,...",
                       help="sweep a parameter over values (repeatable; the cases are the product)")
    sweep.add_argument("--param", action="append", default=[], metavar="INSTANCE.NAME=VALUE",
                       help="fixed override for every case (repeatable)")
    sweep.add_argument("--workers", default="2", metavar="N",
                       help="local worker processes (default 2; 0 = run the cases one by one in this process)")
    sweep.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="use a running Dask scheduler instead of local workers (--workers is then ignored)")
    sweep.add_argument("--keep-results", action="store_true",
                       help="also write every run's results.csv and run.json under OUT/runs/<case id>/")
    sweep.add_argument("--resume", action="store_true", help="keep the cases already done in OUT; run the rest")
    sweep.add_argument("--out", help="output folder (default: reports/<system names>_sweep/)")
    sweep.add_argument("--stop-time", metavar="T", help="stop time [s] (default: each SSD's DefaultExperiment)")
    sweep.add_argument("--quiet", action="store_true",
                       help="no summary and, unless --progress is given, no progress")
    add_progress_option(sweep, "Dask's start and dashboard address, then cases done, cases per minute and ETA")
    sweep.add_argument("--fmu-dir", default="fmus", help="for an SSP folder or .ssd: where to find FMUs")


@contextlib.contextmanager
def loaded_system(path, fmu_dir="fmus"):
    """Read and validate a system; :class:`InputError` lists every problem found.

    An archive is extracted into a temporary folder that is removed afterwards.
    For an unpacked folder or an ``.ssd``, FMUs missing at their ``source`` path
    are looked up by file name in ``fmu_dir``.
    """
    from ..fmi.probe import temporary_folder
    from ..ssp import read_system

    if not Path(path).exists():
        raise InputError([Problem(path, "-", "no such file or folder; give an .ssp, an .ssd or an SSP folder "
                                             "(run `make fmus` to build ssp/*.ssp)")])
    work_dir = temporary_folder("orchestrator_ssp_")
    try:
        yield read_system(path, work_dir=work_dir, fmu_dir=fmu_dir if Path(fmu_dir).is_dir() else None)
    finally:
        shutil.rmtree(work_dir, ignore_errors=True)


def cmd_run(args):
    from ..observer.result_formats import RESULT_FILES
    from ..results.folder import safe_name
    from ..run.runner import FolderOptions, RecordingOptions, RunTimes, SteppingOptions, run_system

    from ..algorithm.process_split import MAX_PROCESSES

    overrides = overrides_from(args.param)
    numbers = read_numbers(args, {**RUN_NUMBERS, "--processes": Number("whole", 1, MAX_PROCESSES, example="2")})
    start, stop, interval = (numbers[option] for option in ("--start-time", "--stop-time", "--output-interval"))
    processes = numbers["--processes"]
    with loaded_system(args.system, args.fmu_dir) as system:
        out = Path(args.out) if args.out else Path("reports") / safe_name(system.name)
        outcome, out = run_system(
            system, out, overrides, times=RunTimes(start, stop),
            recording=RecordingOptions(args.results_format, interval, args.output_variables),
            stepping=SteppingOptions(processes=processes),
            folder=FolderOptions(args.overwrite, "--out" if args.out else "results folder"),
            progress=progress_wanted(args), report=not args.no_report)
    results = RESULT_FILES[args.results_format]
    if outcome.status == "completed" and not outcome.report_error:
        if not args.quiet:
            simulated = outcome.end_time - (system.start_time if start is None else start)
            rtf = simulated / outcome.wall_time if outcome.wall_time else float("inf")
            print(f"{system.name}: {outcome.steps} steps to t = {outcome.end_time:g} s in "
                  f"{outcome.wall_time:.2f} s ({rtf:.0f}x real time); {results} in {out}/")
        return EXIT_OK
    if outcome.status == "completed":
        print(f"{system.name}: run completed; {outcome.report_error}; {results} and run.json are in {out}/",
              file=sys.stderr)
        return SIGNAL_STATUS.get(outcome.signal, EXIT_RUN_FAILED)
    print(f"{system.name}: run {outcome.status} at t = {outcome.end_time:g} s: {outcome.error}; "
          f"results up to then are in {out}/", file=sys.stderr)
    if outcome.status == "interrupted":
        return SIGNAL_STATUS.get(outcome.signal, EXIT_INTERRUPTED)
    return EXIT_RUN_FAILED


#: The exit status of a command that a signal stopped (the outcome's ``signal``).
SIGNAL_STATUS = {signal.SIGTERM: EXIT_TERMINATED, signal.SIGINT: EXIT_INTERRUPTED}


#: The numeric options of ``run`` and ``sweep``: each read and checked before anything runs (command_line.Number).
RUN_NUMBERS = {"--start-time": Number("seconds", example="0"), "--stop-time": Number("seconds", example="0.5"),
               # read here; recording.interval_steps says what else it must be (positive, on the time grid)
               "--output-interval": Number("seconds", example="0.02", finite=False)}
#: Local Dask workers one campaign may start, and cases one campaign may hold.
MAX_WORKERS, MAX_SEEDS = 256, 1_000_000
SWEEP_NUMBERS = {"--stop-time": Number("seconds", 0.0, above=True, example="0.5"),
                 "--seeds": Number("whole", 1, MAX_SEEDS, example="50"),
                 "--base-seed": Number("whole", -2 ** 63, 2 ** 63 - 1, example="0"),
                 "--workers": Number("whole", 0, MAX_WORKERS, example="2")}


#: Every option and argument of any command that names a path (its ``dest``), and how problems name it.
PATH_OPTIONS = {"system": "SYSTEM", "systems": "SYSTEM", "fmu": "FMU", "folders": "FOLDER", "out": "--out",
                "fmu_dir": "--fmu-dir", "fmus": "--fmus", "sources": "--sources", "ssp_dir": "--ssp-dir",
                "reference_logs": "--reference-logs"}


def cmd_compare(args):
    from ..run.application import GENERIC, application_named
    from ..results.read import read_run
    from ..results.folder import ResultsFolder

    out = Path(args.out)
    given = args.label
    if given is not None and len(given) != len(args.folders):
        raise InputError([Problem("--label", f"{len(given)} given", f"there are {len(args.folders)} folders",
                                  "give one --label per folder, in the folders' order, or none")])
    undecodable = [problem for problem in (text_problem("--label", label) for label in given or ()) if problem]
    if undecodable:
        raise InputError(undecodable[:1])
    twice = sorted({label for label in given or () if given.count(label) > 1})
    if twice:
        raise InputError([Problem("--label", repr(twice[0]), "is given twice", "give each folder its own label")])
    problems = [Problem("--out", str(out), f"is the results folder {folder} being compared; writing the "
                        "comparison there would replace its own report", "choose another --out")
                for folder in args.folders if Path(folder).resolve() == out.resolve()]
    if problems:
        raise InputError(problems)
    folder = ResultsFolder(out, ("report.html",), "--out", args.overwrite)
    folder.check()
    runs = read_run_folders(args.folders, read_run)
    labels = [run.label for run in runs]
    for i, run in enumerate(runs):
        run.folder = Path(args.folders[i])  # RunData has no field for it; the report links to its files
        if given:
            run.label = given[i]
        elif labels.count(run.label) > 1:  # same system twice: tell them apart by folder
            run.label = f"{run.label} ({Path(args.folders[i]).name})"
    # Every row goes to the report: its figures keep every extreme (orchestrator.report.svgplot), its differences are exact.
    application = application_named(runs[0].info.get("application", GENERIC.name))
    if not all(application.applies_to_columns(run.series) for run in runs):
        application = GENERIC
    with folder:
        try:
            path = application.write_report(out / "report.html", runs)
        except OSError as error:
            (out / "report.html").unlink(missing_ok=True)
            raise InputError([Problem("--out", str(out / "report.html"), f"cannot be written: {error.strerror}",
                                      "choose a folder you can write to")]) from None
    print(f"comparison report: {path}")
    return EXIT_OK


def read_run_folders(folders, read_run):
    """Every folder read with ``read_run``; :class:`InputError` with the problems of all of them."""
    runs, problems = [], []
    for folder in folders:
        try:
            runs.append(read_run(folder))
        except InputError as error:
            problems.extend(error.problems)
    if problems:
        raise InputError(problems)
    return runs


def cmd_check(args):
    from fmpy import read_model_description

    from ..run.execution import component_file
    from ..fmi.probe import probe_fmus

    with loaded_system(args.system, args.fmu_dir) as system:
        # Valid on paper is not enough: load and instantiate every FMU (in child processes, see orchestrator.fmi.probe).
        probe_fmus((c.fmu, component_file(system, c), c.name,
                    read_model_description(str(c.fmu)).coSimulation.modelIdentifier) for c in system.components)
        print(f"{args.system}: system '{system.name}' is valid ({len(system.components)} components, "
              f"{len(system.connections)} connections)")
    return EXIT_OK


def cmd_describe(args):
    from ..fmi.slave import describe_fmu

    if not Path(args.fmu).is_file():
        raise InputError([Problem(args.fmu, "-", "no such FMU file")])
    print(describe_fmu(args.fmu))  # read with the hardened archive and XML readers
    return EXIT_OK


def cmd_sweep(args):
    from ..campaign import (CAMPAIGN_FILE, CASES_FILE, RUNS_DIR, TABLE_CSV, TABLE_PARQUET, Campaign, default_out_dir,
                           label_systems, parse_options, run_campaign)
    from ..results.folder import ResultsFolder

    # Numbers are read here, not by argparse, whose complaint would be the whole usage text; every problem of
    # the options is then reported at once.
    problems = []
    try:
        numbers = read_numbers(args, SWEEP_NUMBERS)
    except InputError as error:
        problems += error.problems
    try:
        grid, fixed, seed_params = parse_options(args.grid, args.param, args.seed_param)
    except InputError as error:
        problems += error.problems
    if problems:
        raise InputError(problems)
    workers = numbers["--workers"]
    with contextlib.ExitStack() as stack:  # archives are extracted into temporary folders, removed at the end
        systems = [stack.enter_context(loaded_system(path, args.fmu_dir)) for path in args.systems]
        campaign = Campaign(label_systems(systems, args.systems), grid, fixed, numbers["--seeds"],
                            numbers["--base-seed"], seed_params, numbers["--stop-time"])
        out = Path(args.out) if args.out else default_out_dir(campaign)
        # One campaign at a time per folder; the campaign manages (and resumes from) its own files.
        members = (CASES_FILE, CAMPAIGN_FILE, TABLE_PARQUET, TABLE_CSV, RUNS_DIR, "report.html")
        folder = stack.enter_context(ResultsFolder(out, members, "--out" if args.out else "results folder",
                                                   overwrite=True, clean=False))
        # Ctrl-C and SIGTERM are handled inside: the running case is stopped and recorded, the files written whole.
        result = run_campaign(campaign, folder.path, workers=workers, scheduler=args.scheduler,
                              keep_results=args.keep_results, resume=args.resume, progress=progress_wanted(args))
    info = result.info
    if result.interrupted:
        terminated = "SIGTERM" in (result.stopped_by or "")
        print(f"campaign {'terminated (SIGTERM)' if terminated else 'interrupted'}: "
              f"{info['cases_done']} of {info['cases']} cases done in {out}/; continue with --resume", file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    if not args.quiet:
        rate = info["timing"]["runs_per_minute"]
        print(f"campaign: {info['cases']} cases ({result.ran} run, {result.skipped} resumed), "
              f"{info['cases_completed']} completed, {info['cases_failed']} failed, {info['cases_lost']} lost"
              + (f"; {rate:g} runs/min" if rate else "") + f"; results in {out}/")
    if result.failed:
        print(f"campaign: {len(result.failed)} case(s) did not complete; see {out}/report.html", file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK




def _add_export_parser(sub):
    export = sub.add_parser(
        "export", help="write a system described in Python as an .ssp for other masters (see docs/INTEROP.md)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write a system built in Python as an SSP 1.0 archive (SSD, .ssv parameter sets, FMUs)\n"
                    "in the form libcosim, FMPy and our master read.",
        epilog="NAME is either\n"
               "  a system an installed application registers by name (see docs/INTEROP.md), or\n"
               "  FILE.py[:FUNCTION]  a Python file whose FUNCTION (default: system) returns an\n"
               "                      orchestrator.model.system.System, an orchestrator.ssp.builder.SystemBuilder\n"
               "                      (built here) or an object an installed application turns into one;\n"
               "                      it is called as FUNCTION(fmu_dir=Path(--fmus)) if it has an fmu_dir\n"
               "                      parameter, else as FUNCTION().\n"
               "The system is checked first (FMUs, connectors, units, step sizes, algebraic loops); every\n"
               "problem is reported and nothing is written (exit 2).\n\n"
               "example:\n"
               "  python -m orchestrator export my_system.py:make --out my_system.ssp --sources my_system/\n"
               "  python -m orchestrator export my_system.py:make --out my_system_omsim.ssp --dialect omsimulator")
    export.add_argument("name", metavar="NAME", help="a registered system name or FILE.py[:FUNCTION] (see below)")
    export.add_argument("--out", required=True, metavar="FILE.ssp", help="the archive to write")
    export.add_argument("--fmus", default="fmus", help="folder with the built FMUs (default: fmus)")
    export.add_argument("--sources", metavar="DIR",
                        help="also write the human-readable SystemStructure.ssd and resources/*.ssv into DIR")
    export.add_argument("--dialect", choices=("omsimulator",),
                        help="write the archive in the form another tool imports: omsimulator = OpenModelica's "
                             "OMSimulator and OMEdit (every component at the base step; docs/INTEROP.md section 3)")


def cmd_export(args):
    from .export import export_system, load_system_description

    system = load_system_description(args.name, args.fmus)
    path = export_system(system, args.out, sources=args.sources, dialect=args.dialect)
    print(f"wrote {path} (system '{system.name}': {len(system.components)} components, "
          f"{len(system.connections)} connections)")
    slower = [c.name for c in system.components if c.step_size is not None]
    if args.dialect == "omsimulator" and slower:
        print(f"  for OMSimulator every component steps at the base step {system.base_step!r} s, "
              f"also {', '.join(slower)}")
    return EXIT_OK


COMMANDS = {"run": cmd_run, "compare": cmd_compare, "check": cmd_check, "describe": cmd_describe,
            "sweep": cmd_sweep, "export": cmd_export}


def main(argv=None):
    """Run one command; return its exit status (see :mod:`orchestrator.cli.exit_status`).

    Called without ``argv`` (``python -m orchestrator``, the console script)
    the process then ends here, with that status, through :func:`end_process`.
    """
    status = _main(argv)
    if argv is None:
        end_process(status)
    return status


def unknown_command(word, commands):
    """The one-line complaint about ``word``, a command that does not exist, naming the closest commands."""
    import difflib

    close = difflib.get_close_matches(word, sorted(commands), n=3, cutoff=0.5)
    hint = f"did you mean {' or '.join(repr(name) for name in close)}?" if close else \
        f"commands: {', '.join(sorted(commands))}"
    return f"{program_name()}: unknown command {word!r}; {hint}"


def _main(argv):
    # Standard output that fails (full, closed, an encoding without a path's letters) does not change the
    # status: what the command did is its exit status, the failure one line on stderr (command_line).
    guard = guard_standard_output()
    try:
        return _command(argv)
    finally:
        report_output_failure(guard, program_name())
        if guard is not None and sys.stdout is guard:
            sys.stdout = guard.stream


def _command(argv):
    parser, commands = _parser()
    first = (sys.argv[1:] if argv is None else argv)[:1]
    if first and not first[0].startswith("-") and first[0] not in commands:  # argparse would list every choice
        print(unknown_command(first[0], commands), file=sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)
    try:
        problems = path_problems(args, PATH_OPTIONS)  # what the OS would refuse, named by its option
        if problems:
            raise InputError(problems)
        # SIGTERM like Ctrl-C wherever a command has not taken the signals itself (termination.SignalStop):
        # nothing is being written there, and the status is then 143, not a process killed without a word.
        with SignalStop() as signals, signals.raising():
            return commands[args.command](args)
    except InputError as error:
        for line in error.lines():
            print(line, file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as error:  # a path the checks above and the command's own did not foresee: still one line
        where = shown_path(error.filename) if error.filename is not None else "a file"
        print(f"{program_name()} {args.command}: {where}: {os_reason(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MasterError as error:
        print(str(error), file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt as interruption:
        from ..termination import Terminated

        if isinstance(interruption, Terminated):
            print("terminated (SIGTERM)", file=sys.stderr)
            return EXIT_TERMINATED
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def end_process(status):
    """End the process like a program that has written its results: exit handlers run, then ``os._exit``.

    Finalising the interpreter is skipped on purpose: it is where a process
    that ran pythonfmu FMUs aborted now and then ("corrupted double-linked
    list", exit 134) after every result had been written. The cause, a
    reference pythonfmu releases without owning it, is balanced by
    :func:`orchestrator.fmi.slave.balance_pythonfmu_globals`; this keeps the exit
    status right for any other FMU that corrupts the heap on its way out
    (docs/MASTER.md, "Exit status"). Every file the master writes is closed
    before this point; standard output and error are flushed here.
    """
    import atexit
    import os

    try:
        atexit._run_exitfuncs()  # noqa: SLF001 - the handlers (temporary folders) must still run
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - a closed pipe must not change the status
                pass
        os._exit(status)
