"""Running a campaign on the client: connect to Dask, send the bundle once, record rows as cases finish.

:func:`run_campaign` checks the campaign, works out what is left to do
(``--resume``), connects (an embedded :class:`~distributed.LocalCluster` or a
remote scheduler), ships the :class:`~.worker.CampaignBundle` to every worker
once, submits one task per case, appends each finished row to
``cases.jsonl`` as it arrives and finally writes the tables,
``campaign.json`` and the report.
"""

import json
import math
import os
import platform
import shutil
import signal
import time as wallclock
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ..errors import InputError, MasterError, Problem
from ..observer.progress import CaseMeter, NoProgress, reporter, say
from ..results.folder import write_file_atomically
from ..termination import SignalStop
from .table import (CAMPAIGN_FILE, CASES_FILE, COMPLETED, DONE_STATUSES, FAILED, INTERRUPTED, LOST, RUNS_DIR, CaseLog,
                    build_frame, case_row, read_campaign_record, remove_partial_records, write_case_files,
                    write_tables)
from .worker import make_bundle, one_line, probe_worker, release_executions, run_case

#: Default number of local worker processes.
DEFAULT_WORKERS = 2
#: Seconds to wait for a scheduler to answer / for its first worker.
CONNECT_TIMEOUT = 10.0
WORKER_TIMEOUT = 60.0
#: Dask settings of the local workers: no statistical profiler, which samples every thread's stack every
#: 10 ms under the GIL and so slowed a ledges case, Python code in the FMUs, by about 10 % (0.75 → 0.67 s).
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
#: The module every local worker runs at its start (its ``dask_setup``: SIGINT ignored).
WORKER_PRELOAD = "orchestrator.campaign.worker"


def connect(workers=DEFAULT_WORKERS, scheduler=None, note=None):
    """A Dask client: an embedded LocalCluster of ``workers`` processes, or a remote scheduler.

    Parameters
    ----------
    workers : int
        Local worker processes (without ``scheduler``).
    scheduler : str, optional
        Address of a running scheduler.
    note : callable, optional
        ``note(text)`` is told what is happening while Dask starts: for a
        local cluster the dashboard address as soon as the scheduler is up and
        each worker as it joins; for a remote scheduler, once its workers are
        checked, the dashboard address and the number of workers.

    Returns
    -------
    tuple
        ``(client, description, close)``: ``description`` goes into
        ``campaign.json``, ``close()`` ends what was started.

    Raises
    ------
    InputError
        Naming ``--scheduler`` when it cannot be reached or has no usable workers.
    MasterError
        The local workers did not start within :data:`WORKER_TIMEOUT` seconds.
    """
    note = note or (lambda text: None)
    if scheduler is None:
        return local_cluster(workers, note)
    from .scheduler_check import ANSWER_TIMEOUT_S, check_scheduler

    # Nothing is noted before the checks: bad input stays one line on stderr.
    # Not a Dask scheduler (silent, or talking something else): one line within seconds, before Dask waits.
    check_scheduler(scheduler, timeout=min(ANSWER_TIMEOUT_S, CONNECT_TIMEOUT))
    from distributed import Client

    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise InputError([Problem("--scheduler", scheduler,
                                  f"cannot connect ({one_line(error, 200)}); start `dask scheduler` there and give "
                                  f"its address, e.g. tcp://host:8786, or drop --scheduler to use local workers")])
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except (TimeoutError, OSError) as error:
        client.close()
        raise InputError([Problem("--scheduler", scheduler,
                                  f"no worker joined within {WORKER_TIMEOUT:g} s ({type(error).__name__}); start "
                                  f"`dask worker {scheduler} --nthreads 1` on each node")])
    description = remote_description(client, scheduler)
    note(dashboard_line(client, local=False))
    note(f"Dask: {description['workers']} worker(s) of {scheduler} ready")
    return client, description, client.close


class FailedStartFilter:
    """A logging filter that drops the log of a Dask worker process that failed to start (see :func:`local_cluster`)."""

    def filter(self, record):
        error = record.exc_info[1] if record.exc_info else None
        while error is not None:
            if "failed to start" in str(error):
                return False
            error = error.__cause__ or error.__context__
        return "failed to start" not in record.getMessage()


def local_cluster(workers, note):
    """A LocalCluster of ``workers`` single-threaded processes: ``(client, description, close)`` (see :func:`connect`).

    The scheduler starts first, so that its dashboard address is known at
    once; the workers (a few seconds) are then reported as they join.
    """
    import logging

    from distributed import Client, LocalCluster

    began = wallclock.perf_counter()
    note(f"starting {workers} local Dask worker process{'es' if workers != 1 else ''}…")
    # Ctrl-C at a terminal reaches every process of the group: a worker would die of it mid-case, with
    # tracebacks on our stderr. The campaign stops its workers itself, so they ignore SIGINT (worker.dask_setup).
    # A worker process that fails to start (a Ctrl-C to the process group reaches it before it ignores SIGINT)
    # makes Dask's event loop log the failure with a traceback, from its own thread; the command says in one
    # line why it stops (interrupted, or "only N local Dask worker(s) started"), so that log is dropped.
    quiet = FailedStartFilter()
    loggers = [logging.getLogger(name) for name in ("tornado.application", "distributed.deploy.spec")]
    for logger in loggers:
        logger.addFilter(quiet)
    cluster = LocalCluster(n_workers=0, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR, config=LOCAL_WORKER_CONFIG, preload=[WORKER_PRELOAD])
    client = Client(cluster)

    def close():
        client.close()
        cluster.close()
        for logger in loggers:
            logger.removeFilter(quiet)

    try:
        note(dashboard_line(client, local=True))
        cluster.scale(workers)
        for joined in range(1, workers + 1):
            try:
                client.wait_for_workers(joined, timeout=WORKER_TIMEOUT)
            except (TimeoutError, OSError):
                raise MasterError(f"--workers {workers}: only {joined - 1} local Dask worker(s) started within "
                                  f"{WORKER_TIMEOUT:g} s; try fewer --workers, or --workers 0 to run in this "
                                  "process") from None
            note(f"Dask: worker {joined} of {workers} up ({wallclock.perf_counter() - began:.1f} s)")
    except BaseException:  # Ctrl-C while the workers start, too: no worker process is left behind
        close()
        raise
    return client, {"kind": "local", "address": cluster.scheduler_address, "workers": workers,
                    "threads_per_worker": 1, "dashboard": client.dashboard_link,
                    "worker_config": LOCAL_WORKER_CONFIG}, close


def dashboard_line(client, local):
    """``Dask dashboard: URL``, and what the page needs when this Python lacks bokeh (it serves the page)."""
    import importlib.util

    link = client.dashboard_link
    missing = local and importlib.util.find_spec("bokeh") is None
    return f"Dask dashboard: {link}" + (" (its plots need bokeh: pip install 'bokeh>=3.1.0')" if missing else "")


def remote_description(client, scheduler):
    """Probe every worker of a remote cluster; its description, or :class:`InputError` (client closed)."""
    try:
        probes = client.run(probe_worker)
    except Exception as error:
        client.close()
        raise InputError([Problem("--scheduler", scheduler,
                                  f"a worker cannot run campaign cases ({one_line(error, 200)}); install the project "
                                  f"(numpy, fmpy, dask distributed, `pip install -e .`) in every worker's Python")])
    problems = [Problem("--scheduler", f"{scheduler} (worker {address})",
                        f"runs on {p['system']} {p['machine']}; pythonfmu FMUs need a Linux x86_64 worker")
                for address, p in sorted(probes.items()) if (p["system"], p["machine"]) != ("Linux", "x86_64")]
    if problems:
        client.close()
        raise InputError(problems)
    info = client.scheduler_info()
    threads = {w["nthreads"] for w in info["workers"].values()}
    return {"kind": "remote", "address": scheduler, "workers": len(info["workers"]),
            "threads_per_worker": sorted(threads), "dashboard": client.dashboard_link,
            "worker_versions": sorted({f"python {p['python']}, fmpy {p['fmpy']}" for p in probes.values()})}


def versions():
    """Versions of Python and the packages a campaign's numbers depend on."""
    import fmpy
    import numpy

    found = {"python": platform.python_version(), "numpy": numpy.__version__, "fmpy": fmpy.__version__}
    try:
        import dask
        import distributed

        found.update(dask=dask.__version__, distributed=distributed.__version__)
    except ImportError:  # pragma: no cover - dask is a dependency
        pass
    return found


def now():
    """The time in UTC, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def info_for_report(campaign):
    """The parts of ``campaign.json`` the report and the rerun commands read."""
    return {
        "systems": [{"label": s.label, "name": s.system.name, "path": s.path,
                     "application": campaign.application_name(i),
                     "seed_params": [f"{a}.{b}" for a, b in campaign.seed_targets(i)]}
                    for i, s in enumerate(campaign.systems)],
        "grid": [{"param": axis.label, "values": list(axis.values)} for axis in campaign.grid],
        "fixed": {f"{i}.{n}": v for (i, n), v in campaign.fixed.items()},
        "seeds": campaign.seeds,
        "base_seed": campaign.base_seed,
        "stop_time": campaign.stop_time,
    }


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did: rows of the whole table, cases run and skipped, ``campaign.json``."""

    out_dir: Path
    rows: list
    ran: int
    skipped: int
    info: dict
    interrupted: bool = False
    #: ``"interrupted (Ctrl-C)"`` or ``"terminated (SIGTERM)"`` when a signal stopped the campaign.
    stopped_by: str = None

    @property
    def failed(self):
        """The rows that did not complete (failed or lost)."""
        return [row for row in self.rows if row["status"] != COMPLETED]


class Recorder:
    """Turns each finished case into a row: ``cases.jsonl``, kept results, progress.

    Parameters
    ----------
    campaign, out_dir, log, keep_results
        As :func:`run_campaign` has them.
    progress : bool or None
        As :func:`run_campaign`'s.
    done, total : int
        Cases done before this start (resumed) and in the whole campaign.
    """

    def __init__(self, campaign, out_dir, log, keep_results, progress=None, done=0, total=0):
        self.campaign, self.out_dir, self.log, self.keep_results = campaign, out_dir, log, keep_results
        self.progress, self.done = progress, done
        self.meter = CaseMeter("campaign", total, done)
        self.shown = NoProgress()
        self.ran = 0
        #: Seconds from the start until the cases began (connecting, shipping the bundle); set by :meth:`begin`.
        self.setup_time = 0.0
        #: Seconds from then to the last result so far.
        self.run_time = 0.0
        self._cases_began = None

    def say(self, text):
        """A status line on stderr (what is happening), unless progress is off."""
        say(text, self.progress)

    def begin(self, began):
        """The cases start now: the set-up time since ``began`` (a ``perf_counter`` value); progress from here."""
        self._cases_began = wallclock.perf_counter()
        self.setup_time = self._cases_began - began
        self.shown = reporter(self.meter, self.progress, initial=self.done)

    def __call__(self, case, result):
        row = case_row(self.campaign, case, result)
        if self.keep_results and "csv_gz" in result:
            write_case_files(self.out_dir, case, result, row)
        self.log.add(row)
        self.ran += 1
        self.done += 1
        self.run_time = wallclock.perf_counter() - self._cases_began
        if row["status"] != COMPLETED:
            self.meter.failed += 1
        self.shown.update(self.done)

    def end(self, interrupted=False):
        """The last progress line (none when ``interrupted``: the command says so), or the bar removed."""
        self.shown.close(None if interrupted else self.done)


def previous_campaign(campaign, out_dir, resume):
    """``campaign.json`` of the campaign to resume in ``out_dir``, or None for a fresh one.

    Raises :class:`InputError` when ``out_dir`` holds a different campaign.
    """
    path = Path(out_dir) / CAMPAIGN_FILE
    if not (resume and path.exists()):
        return None
    previous = read_campaign_record(path)
    if previous.get("digest") != campaign.digest():
        definition = campaign.definition()
        changed = [key for key in definition if previous.get("definition", {}).get(key) != definition[key]]
        raise InputError([Problem("--resume", str(out_dir),
                                  f"holds a different campaign (changed: {', '.join(changed) or 'FMUs'}); give "
                                  f"the same systems and options, or another --out, or drop --resume")])
    return previous


def cluster_for(todo, client, workers, scheduler, note=None):
    """``(client or None, cluster description, close or None)`` for the cases left to do.

    ``note``: see :func:`connect`.
    """
    if not todo:
        return client, {"kind": "none (all cases done)", "workers": 0}, None
    if client is not None:
        return client, {"kind": "given", "address": client.scheduler.address,
                        "workers": len(client.scheduler_info()["workers"]), "dashboard": client.dashboard_link}, None
    if workers == 0 and scheduler is None:
        return None, {"kind": "in-process", "workers": 0, "threads_per_worker": 1}, None
    return connect(workers, scheduler, note)


def run_cases(campaign, todo, client, keep_results, record, began, stop):
    """Run ``todo`` in this process (``client`` None) or on Dask, recording each case with ``record``.

    ``record.begin(began)`` (``began``: a ``perf_counter`` value) is called
    when the first case is handed out. ``stop`` (a :class:`~orchestrator.termination.SignalStop`): in this
    process a signal stops the running case after its current base step (recorded ``interrupted``) and
    no further case starts; with Dask it ends the wait at once (:func:`run_on_dask`).
    """
    stop_times = {i: campaign.stop_time_of(i) for i in range(len(campaign.systems))}
    bundle = make_bundle(campaign)
    if client is None:
        record.say(f"running {len(todo)} case(s) one after another in this process")
        record.begin(began)
        try:
            for case in todo:
                if stop.signum is not None:
                    break
                record(case, run_case(bundle, case.payload(stop_times[case.system]), keep_results,
                                      watch=stop.stopping))
        finally:
            release_executions()  # the instances this process kept between the cases
        return
    record.say(f"sending {len(bundle.systems)} system(s) and {len(bundle.blobs)} FMU(s) "
               f"({bundle.nbytes / 1e6:.1f} MB) to the workers, then {len(todo)} case(s)…")
    # Once to every worker, not once per task: the tasks refer to it by key.
    with stop.raising():
        bundle_future = client.scatter(bundle, broadcast=True, hash=False)
    record.begin(began)
    run_on_dask(client, bundle_future, todo, stop_times, keep_results, record, stop)


def run_on_dask(client, bundle_future, todo, stop_times, keep_results, record, stop):
    """Submit one task per case (the bundle already on every worker); record rows as they complete.

    A signal (``stop``) ends the wait at once: the cases then running on a worker are recorded
    ``interrupted`` (their workers are stopped with the cluster), the others are not recorded.
    """
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # keys unique on a scheduler shared by several campaigns
    pending = {}
    try:
        for case in todo:
            future = client.submit(run_case, bundle_future, case.payload(stop_times[case.system]), keep_results,
                                   key=f"campaign-case-{token}-{case.case_id}", pure=False)
            pending[future.key] = (future, case)
        finished = iter(as_completed([f for f, _ in pending.values()]))
        while True:
            with stop.raising():  # only waiting here: the row below is written whole
                future = next(finished, None)
            if future is None:
                break
            _, case = pending.pop(future.key)
            try:
                result = future.result()
            except Exception as error:  # the worker died (KilledWorker), its data was lost, ...
                result = {"status": LOST, "error": one_line(f"{type(error).__name__}: {error}"),
                          "end_time_s": None, "wall_time_s": math.nan, "metrics": {}}
            record(case, result)
            future.release()
    except KeyboardInterrupt:
        if stop.signum is None:  # not a signal SignalStop saw: let it end the campaign as it came
            raise
        running = running_keys(client)
        for key, (future, case) in list(pending.items()):
            if key in running:
                record(case, {"status": INTERRUPTED, "error": stop.reason, "end_time_s": None,
                              "wall_time_s": math.nan, "metrics": {}})
    finally:
        for future, _ in pending.values():
            future.cancel()
        bundle_future.release()


def running_keys(client):
    """The keys of the tasks the scheduler has on a worker now (empty if it cannot say)."""
    try:
        processing = client.processing()
    except Exception:  # noqa: BLE001 - a scheduler going away: nothing is known to be running
        return set()
    return {key for keys in processing.values() for key in keys}


def timing_of(frame, ran, wall, setup, run_wall):
    """The ``timing`` entry of ``campaign.json`` [s, runs per minute].

    ``run_wall``: from the first case handed out to the last result, so that
    ``runs_per_minute`` is the steady rate (the cluster's shut-down, the tables
    and the report are in ``wall_time_s`` only).
    """
    return {"wall_time_s": round(wall, 3), "setup_time_s": round(setup, 3), "run_time_s": round(run_wall, 3),
            "runs_per_minute": round(ran / run_wall * 60, 2) if ran and run_wall > 0 else None,
            "mean_case_wall_time_s": round(float(frame["wall_time_s"].mean()), 3) if len(frame) else None}


def write_info(path, info):
    """Write ``campaign.json`` atomically: a reader (``--resume``) finds the old record or the new, never a torn one."""
    write_file_atomically(path, json.dumps(info, indent=2, default=str) + "\n")


def run_campaign(campaign, out_dir, workers=DEFAULT_WORKERS, scheduler=None, client=None, keep_results=False,
                 resume=False, progress=None, report=True):
    """Run every case of ``campaign`` (skipping those done with ``resume``); write OUT.

    Parameters
    ----------
    campaign : Campaign
        Checked here (:meth:`~.definition.Campaign.check`).
    out_dir : str or Path
    workers : int
        Local worker processes; ``0`` runs the cases one after the other in this
        process (no Dask).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) instead of a local cluster.
    client : distributed.Client, optional
        Use this client (tests, notebooks); ``workers`` and ``scheduler`` are then ignored.
    keep_results : bool
        Also write ``OUT/runs/<case id>/results.csv`` (+ ``run.json``, ``metrics.json``).
    resume : bool
        Keep the rows of ``OUT/cases.jsonl`` (same campaign only) and run the others.
    progress : bool, optional
        False: nothing on stderr. Otherwise what Dask is doing while it starts
        (and its dashboard address), then the cases: a bar on a terminal, a
        plain line every few seconds elsewhere (:mod:`orchestrator.observer.progress`).
    report : bool
        Also write ``report.html``.

    Returns
    -------
    CampaignResult
    """
    campaign.check()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with SignalStop() as stop:
        return _run_campaign(campaign, out_dir, workers, scheduler, client, keep_results, resume, progress, report,
                             stop)


def _run_campaign(campaign, out_dir, workers, scheduler, client, keep_results, resume, progress, report, stop):
    """:func:`run_campaign`, SIGINT and SIGTERM handled by ``stop`` (:class:`~orchestrator.termination.SignalStop`).

    Signals are noted, not raised, wherever a record is being written; what
    only waits (Dask, the report) is stopped at once. However the cases end,
    the tables and ``campaign.json`` are written whole; after a signal the
    campaign's status is ``interrupted`` and the report is not written.
    """
    cases = campaign.cases()
    by_id = {case.case_id: case for case in cases}
    previous = previous_campaign(campaign, out_dir, resume)
    done_rows = CaseLog.read(out_dir / CASES_FILE, by_id) if previous is not None else {}
    done = {cid for cid, row in done_rows.items() if row["status"] in DONE_STATUSES}
    todo = [case for case in cases if case.case_id not in done]
    began = wallclock.perf_counter()
    # Connect before touching OUT: an unreachable scheduler is bad input, and leaves OUT as it was.
    record = Recorder(campaign, out_dir, None, keep_results, progress, len(cases) - len(todo), len(cases))
    with stop.raising():  # starting Dask only waits: Ctrl-C ends it at once, before OUT is touched
        client, cluster, close = cluster_for(todo, client, workers, scheduler, record.say)
    if previous is None:
        shutil.rmtree(out_dir / RUNS_DIR, ignore_errors=True)
    log = record.log = CaseLog(out_dir / CASES_FILE, fresh=previous is None)
    info = {"digest": campaign.digest(), "definition": campaign.definition(), "status": "running",
            "cases": len(cases), "started": now(), "versions": versions(), "host": platform.node(),
            "cpu_count": os.cpu_count(), **info_for_report(campaign)}
    unrecorded = None
    try:
        remove_partial_records(out_dir)  # a kill's leftovers: this process holds the folder's lock
        write_info(out_dir / CAMPAIGN_FILE, info)
        if todo:
            run_cases(campaign, todo, client, keep_results, record, began, stop)
    except KeyboardInterrupt:  # a second Ctrl-C, in the middle of a case: that case is not recorded
        stop.note(signal.SIGINT)
    except OSError as error:  # a row or a case's files cannot be written (the disk is full): stop here
        unrecorded = error
    finally:
        with stop.holding():  # from here on every signal is only noted: the records below are written whole
            record.end(stop.signum is not None)
            log.close()
            if close is not None:
                close()
    if unrecorded is not None:
        raise unrecorded_error(out_dir, unrecorded, len(log.rows))
    with stop.holding():
        wall = wallclock.perf_counter() - began
        rows = [row for cid, row in {**done_rows, **log.rows}.items() if cid in by_id]
        frame = build_frame(rows, campaign)
        write_tables(frame, out_dir)
        complete = sum(row["status"] in DONE_STATUSES for row in rows) == len(cases)

    def finish():
        with stop.holding():
            finish_info(info, previous, frame, interrupted=stop.signum is not None, complete=complete,
                        cluster=cluster, ran=record.ran, skipped=len(cases) - len(todo),
                        timing=timing_of(frame, record.ran, wall, record.setup_time, record.run_time),
                        keep_results=keep_results, stopped_by=stop.reason)
            write_info(out_dir / CAMPAIGN_FILE, info)
            if stop.signum is not None:  # a report of an earlier invocation would describe another table
                (out_dir / "report.html").unlink(missing_ok=True)

    finish()
    if report and len(frame) and stop.signum is None:
        from .report import write_campaign_report  # matplotlib: not on the workers, which import this package

        try:
            with stop.raising():  # only a page: a signal stops it at once, and the record says so
                write_campaign_report(out_dir, frame=frame, info=info)
        except KeyboardInterrupt:
            if stop.signum is None:
                raise
            finish()
    return CampaignResult(out_dir, frame.to_dict("records"), record.ran, len(cases) - len(todo), info,
                          stop.signum is not None, stop.reason)


def unrecorded_error(out_dir, error, recorded):
    """The one-line :class:`MasterError` of a campaign whose next row could not be written (``error``).

    Nothing more is written then: the tables and ``campaign.json`` would not fit either, and the previous
    ones are whole (they are replaced, never rewritten in place).
    """
    from ..observer.observers import os_reason

    where = error.filename or out_dir
    return MasterError(f"campaign: cannot record a case in {out_dir}/ ({where}: {os_reason(error)}); "
                       f"{recorded} case(s) of this start are in {CASES_FILE}; make room and continue with --resume")


def finish_info(info, previous, frame, interrupted, complete, cluster, ran, skipped, timing, keep_results,
                stopped_by=None):
    """Complete ``campaign.json`` (``info``, in place) with how this invocation ended and its history."""
    statuses = frame["status"] if "status" in frame else ()  # no case recorded yet: an empty table
    counts = {status: int(sum(value == status for value in statuses))
              for status in (COMPLETED, FAILED, LOST, INTERRUPTED)}
    info.update({
        "status": "interrupted" if interrupted else ("done" if complete else "incomplete"),
        "stopped_by": stopped_by,
        "finished": now(), "cluster": cluster, "cases_run": ran, "cases_skipped": skipped,
        "cases_done": counts[COMPLETED] + counts[FAILED], **{f"cases_{k}": v for k, v in counts.items()},
        "timing": timing, "keep_results": keep_results,
    })
    history = previous.get("invocations", []) if previous is not None else []
    info["invocations"] = history + [{key: info[key] for key in ("started", "finished", "status", "stopped_by",
                                                                  "cluster", "cases_run", "cases_skipped",
                                                                  "timing")}]
