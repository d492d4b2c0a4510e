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
import sys
import time as wallclock
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ..errors import InputError, Problem
from .table import (CAMPAIGN_FILE, CASES_FILE, COMPLETED, FAILED, LOST, RUNS_DIR, CaseLog, build_frame, case_row,
                    write_case_files, write_tables)
from .worker import make_bundle, one_line, probe_worker, run_case

#: Default number of local worker processes.
DEFAULT_WORKERS = 2
#: Seconds to wait for a scheduler to answer / for its first worker.
CONNECT_TIMEOUT = 10.0
WORKER_TIMEOUT = 60.0


def connect(workers=DEFAULT_WORKERS, scheduler=None):
    """A Dask client: an embedded LocalCluster of ``workers`` processes, or a remote scheduler.

    Returns
    -------
    tuple
        ``(client, description, close)``: ``description`` goes into
        ``campaign.json``, ``close()`` ends what was started.

    Raises
    ------
    InputError
        Naming ``--scheduler`` when it cannot be reached or has no usable workers.
    """
    import logging

    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        client = Client(cluster)

        def close():
            client.close()
            cluster.close()

        return client, {"kind": "local", "address": cluster.scheduler_address, "workers": workers,
                        "threads_per_worker": 1}, close
    from ..scheduler_check import ANSWER_TIMEOUT_S, check_scheduler

    # Not a Dask scheduler (silent, or talking something else): one line within seconds, before Dask waits.
    check_scheduler(scheduler, timeout=min(ANSWER_TIMEOUT_S, CONNECT_TIMEOUT))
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
    return client, remote_description(client, scheduler), client.close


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
            "threads_per_worker": sorted(threads),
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

    @property
    def failed(self):
        """The rows that did not complete (failed or lost)."""
        return [row for row in self.rows if row["status"] != COMPLETED]


class Recorder:
    """Turns each finished case into a row: ``cases.jsonl``, kept results, the progress bar."""

    def __init__(self, campaign, out_dir, log, keep_results, bar=None):
        self.campaign, self.out_dir, self.log, self.keep_results, self.bar = campaign, out_dir, log, keep_results, bar
        self.ran = 0
        #: Seconds from the start until the cases began (connecting, shipping the bundle); set by :func:`run_cases`.
        self.setup_time = 0.0

    def __call__(self, case, result):
        row = case_row(self.campaign, case, result)
        if self.keep_results and "csv_gz" in result:
            write_case_files(self.out_dir, case, result, row)
        self.log.add(row)
        self.ran += 1
        if self.bar is not None:
            self.bar.update(1)


def progress_bar(total, initial, enabled):
    """A tqdm bar over cases on stderr, or None."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="case", file=sys.stderr, leave=False, desc="campaign")


def previous_campaign(campaign, out_dir, resume):
    """``campaign.json`` of the campaign to resume in ``out_dir``, or None for a fresh one.

    Raises :class:`InputError` when ``out_dir`` holds a different campaign.
    """
    path = Path(out_dir) / CAMPAIGN_FILE
    if not (resume and path.exists()):
        return None
    previous = json.loads(path.read_text())
    if previous.get("digest") != campaign.digest():
        definition = campaign.definition()
        changed = [key for key in definition if previous.get("definition", {}).get(key) != definition[key]]
        raise InputError([Problem("--resume", str(out_dir),
                                  f"holds a different campaign (changed: {', '.join(changed) or 'FMUs'}); give "
                                  f"the same systems and options, or another --out, or drop --resume")])
    return previous


def cluster_for(todo, client, workers, scheduler):
    """``(client or None, cluster description, close or None)`` for the cases left to do."""
    if not todo:
        return client, {"kind": "none (all cases done)", "workers": 0}, None
    if client is not None:
        return client, {"kind": "given", "address": client.scheduler.address,
                        "workers": len(client.scheduler_info()["workers"])}, None
    if workers == 0 and scheduler is None:
        return None, {"kind": "in-process", "workers": 0, "threads_per_worker": 1}, None
    return connect(workers, scheduler)


def run_cases(campaign, todo, client, keep_results, record, began):
    """Run ``todo`` in this process (``client`` None) or on Dask, recording each case with ``record``.

    ``record.setup_time`` is set to the seconds since ``began`` (a
    ``perf_counter`` value) when the first case is handed out.
    """
    stop_times = {i: campaign.stop_time_of(i) for i in range(len(campaign.systems))}
    bundle = make_bundle(campaign)
    if client is None:
        record.setup_time = wallclock.perf_counter() - began
        for case in todo:
            record(case, run_case(bundle, case.payload(stop_times[case.system]), keep_results))
        return
    # Once to every worker, not once per task: the tasks refer to it by key.
    bundle_future = client.scatter(bundle, broadcast=True, hash=False)
    record.setup_time = wallclock.perf_counter() - began
    run_on_dask(client, bundle_future, todo, stop_times, keep_results, record)


def run_on_dask(client, bundle_future, todo, stop_times, keep_results, record):
    """Submit one task per case (the bundle already on every worker); record rows as they complete."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # keys unique on a scheduler shared by several campaigns
    pending = {}
    try:
        for case in todo:
            future = client.submit(run_case, bundle_future, case.payload(stop_times[case.system]), keep_results,
                                   key=f"campaign-case-{token}-{case.case_id}", pure=False)
            pending[future.key] = (future, case)
        for future in as_completed([f for f, _ in pending.values()]):
            _, case = pending.pop(future.key)
            try:
                result = future.result()
            except Exception as error:  # the worker died (KilledWorker), its data was lost, ...
                result = {"status": LOST, "error": one_line(f"{type(error).__name__}: {error}"),
                          "end_time_s": None, "wall_time_s": math.nan, "metrics": {}}
            record(case, result)
            future.release()
    finally:
        for future, _ in pending.values():
            future.cancel()
        bundle_future.release()


def timing_of(frame, ran, wall, setup):
    """The ``timing`` entry of ``campaign.json`` (s, runs per minute)."""
    run_wall = wall - setup
    return {"wall_time_s": round(wall, 3), "setup_time_s": round(setup, 3), "run_time_s": round(run_wall, 3),
            "runs_per_minute": round(ran / run_wall * 60, 2) if ran and run_wall > 0 else None,
            "mean_case_wall_time_s": round(float(frame["wall_time_s"].mean()), 3) if len(frame) else None}


def write_info(path, info):
    """Write ``campaign.json``."""
    Path(path).write_text(json.dumps(info, indent=2, default=str) + "\n")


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
        Progress bar over cases (default: only when stderr is a terminal).
    report : bool
        Also write ``report.html``.

    Returns
    -------
    CampaignResult
    """
    campaign.check()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = campaign.cases()
    by_id = {case.case_id: case for case in cases}
    previous = previous_campaign(campaign, out_dir, resume)
    done_rows = CaseLog.read(out_dir / CASES_FILE) if previous is not None else {}
    done = {cid for cid, row in done_rows.items() if cid in by_id and row.get("status") in (COMPLETED, FAILED)}
    todo = [case for case in cases if case.case_id not in done]
    began = wallclock.perf_counter()
    # Connect before touching OUT: an unreachable scheduler is bad input, and leaves OUT as it was.
    client, cluster, close = cluster_for(todo, client, workers, scheduler)
    if previous is None:
        shutil.rmtree(out_dir / RUNS_DIR, ignore_errors=True)
    log = CaseLog(out_dir / CASES_FILE, fresh=previous is None)
    info = {"digest": campaign.digest(), "definition": campaign.definition(), "status": "running",
            "cases": len(cases), "started": now(), "versions": versions(), "host": platform.node(),
            "cpu_count": os.cpu_count(), **info_for_report(campaign)}
    write_info(out_dir / CAMPAIGN_FILE, info)
    bar = progress_bar(len(cases), len(cases) - len(todo), sys.stderr.isatty() if progress is None else progress)
    record = Recorder(campaign, out_dir, log, keep_results, bar)
    interrupted = False
    try:
        if todo:
            run_cases(campaign, todo, client, keep_results, record, began)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        log.close()
        if close is not None:
            close()
    wall = wallclock.perf_counter() - began
    rows = [row for cid, row in {**done_rows, **log.rows}.items() if cid in by_id]
    frame = build_frame(rows, campaign)
    write_tables(frame, out_dir)
    finish_info(info, previous, frame, interrupted=interrupted, complete=len(rows) == len(cases), cluster=cluster,
                ran=record.ran, skipped=len(cases) - len(todo),
                timing=timing_of(frame, record.ran, wall, record.setup_time), keep_results=keep_results)
    write_info(out_dir / CAMPAIGN_FILE, info)
    if report and len(frame):
        from .report import write_campaign_report  # matplotlib: not on the workers, which import this package

        write_campaign_report(out_dir, frame=frame, info=info)
    return CampaignResult(out_dir, frame.to_dict("records"), record.ran, len(cases) - len(todo), info, interrupted)


def finish_info(info, previous, frame, interrupted, complete, cluster, ran, skipped, timing, keep_results):
    """Complete ``campaign.json`` (``info``, in place) with how this invocation ended and its history."""
    statuses = frame["status"] if "status" in frame else ()  # no case recorded yet: an empty table
    counts = {status: int(sum(value == status for value in statuses)) for status in (COMPLETED, FAILED, LOST)}
    info.update({
        "status": "interrupted" if interrupted else ("done" if complete else "incomplete"),
        "finished": now(), "cluster": cluster, "cases_run": ran, "cases_skipped": skipped,
        "cases_done": len(frame), **{f"cases_{k}": v for k, v in counts.items()},
        "timing": timing, "keep_results": keep_results,
    })
    history = previous.get("invocations", []) if previous is not None else []
    info["invocations"] = history + [{key: info[key] for key in ("started", "finished", "status", "cluster",
                                                                  "cases_run", "cases_skipped", "timing")}]
