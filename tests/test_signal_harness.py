"""Issue 23: SIGINT (a terminal's Ctrl-C, to the whole process group) and SIGTERM (to the process) at the points
of ``run``, ``sweep`` (in this process and on local Dask workers) and ``paper`` where a stop used to go wrong.

At every point: the exit status is 130 or 143; the record (``run.json``, ``campaign.json``) is whole and says
how the command ended; every results file holds exactly one run's rows, ending where its ``run.json`` says.
The points are chosen, not many: during stepping (one and two stepping processes), while the report is written,
during an in-process case (then ``--resume``), while local Dask workers start, during a case on local workers
and on a remote scheduler, between the last case and the tables, and during the paper's runs. Real processes,
FMUs and signals; no timing is asserted.
"""

import json
import time
from pathlib import Path

import pytest

from hardening_support import ROOT, cli, lag_ssp
from orchestrator.termination import child_pids, children_by_parent
from signal_support import EXPECTED, assert_one_run, finish, record, send, start, status_of, wait_until

#: 300 000 base steps of two Lag FMUs: a second or two of stepping, and a report that takes about as long.
LONG_STOP = 3000.0


@pytest.fixture(scope="module")
def long_lags(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("long") / "long.ssp", name="long", stop=LONG_STOP)


# -- run ------------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("how, processes", [("SIGINT", "1"), ("SIGTERM", "1"), ("SIGINT", "2"), ("SIGTERM", "2")])
def test_a_signal_while_stepping_stops_the_run_with_its_rows_and_record(long_lags, tmp_path, how, processes):
    out = tmp_path / "out"
    child = start("run", long_lags, "--out", out, "--quiet", "--processes", processes, cwd=tmp_path)
    wait_until(child, lambda: status_of(out / "run.json") == "running", "run.json saying running")
    time.sleep(0.3)  # into the stepping (the record says running once the instances are initialised)
    send(child, how)
    status, _, stderr = finish(child)
    code, reason = EXPECTED[how]
    assert status == code, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    info = assert_one_run(out)
    assert info["status"] == "interrupted" and info["error"] == reason
    assert 0 < info["end_time"] < LONG_STOP
    assert f"run interrupted at t = {info['end_time']:g} s: {reason}" in stderr


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_a_signal_while_the_report_is_written_is_recorded_as_its_error(long_lags, tmp_path, how):
    # Before: exit 130, but run.json said completed with no report_error (and a report could be left half written).
    out = tmp_path / "out"
    child = start("run", long_lags, "--out", out, "--quiet", cwd=tmp_path)
    wait_until(child, lambda: status_of(out / "run.json") == "completed", "run.json saying completed")
    send(child, how)  # the final record is written: the report is being made from the results
    status, _, stderr = finish(child)
    code, reason = EXPECTED[how]
    assert status == code, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    info = assert_one_run(out)
    assert info["status"] == "completed" and info["end_time"] == LONG_STOP
    assert info["report_error"] == f"not written: {reason} while it was being written"
    assert not (out / "report.html").exists() and not (out / "metrics.json").exists()
    assert f"run completed; {info['report_error']}" in stderr


# -- sweep ----------------------------------------------------------------------------------------------------------

GRID = ("--grid", "first.tau=0.1,0.2,0.3")


def campaign_state(out):
    rows = [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]
    return json.loads((out / "campaign.json").read_text()), rows


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_a_signal_during_an_in_process_case_stops_the_campaign_and_resume_runs_that_case(long_lags, tmp_path, how):
    # Before: the case was recorded failed (or "fmi2GetReal returned fatal"), the campaign ran on to "done" and
    # exit 1; --resume never ran the case again; with --keep-results its results.csv held rows of two runs.
    out = tmp_path / "out"
    child = start("sweep", long_lags, *GRID, "--workers", "0", "--keep-results", "--out", out, "--quiet",
                  cwd=tmp_path)
    wait_until(child, lambda: status_of(out / "campaign.json") == "running", "campaign.json saying running")
    time.sleep(0.3)  # the first case is being set up or stepped (it steps for a second or more)
    send(child, how)
    status, _, stderr = finish(child)
    code, reason = EXPECTED[how]
    assert status == code, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    info, rows = campaign_state(out)
    assert info["status"] == "interrupted" and info["stopped_by"] == reason
    assert [(row["case_id"], row["status"], row["error"]) for row in rows] == [("0000", "interrupted", reason)]
    assert info["cases_done"] == 0 and info["cases_interrupted"] == 1
    assert (out / "metrics.csv").is_file() and not (out / "report.html").exists()
    kept = assert_one_run(out / "runs" / "0000")
    assert kept["status"] == "interrupted" and kept["end_time"] < LONG_STOP
    assert "continue with --resume" in stderr

    again = cli("sweep", long_lags, *GRID, "--workers", "0", "--keep-results", "--out", out, "--resume", "--quiet",
                cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    info, rows = campaign_state(out)
    assert info["status"] == "done" and info["cases_completed"] == 3
    latest = {row["case_id"]: row["status"] for row in rows}
    assert latest == {"0000": "completed", "0001": "completed", "0002": "completed"}
    for case in ("0000", "0001", "0002"):
        kept = assert_one_run(out / "runs" / case)
        assert kept["status"] == "completed" and kept["base_steps"] == 300_000


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_a_signal_during_a_dask_case_records_the_running_cases_as_interrupted(long_lags, tmp_path, how):
    out = tmp_path / "out"
    child = start("sweep", long_lags, *GRID, "--workers", "1", "--keep-results", "--out", out, "--quiet",
                  cwd=tmp_path)
    wait_until(child, lambda: status_of(out / "campaign.json") == "running", "campaign.json saying running")
    time.sleep(1.0)  # the bundle sent, the first case running on the worker
    send(child, how)
    status, _, stderr = finish(child)
    code, reason = EXPECTED[how]
    assert status == code, stderr
    # A worker that took the group's SIGINT used to print its own KeyboardInterrupt traceback here.
    assert "Traceback" not in stderr and "leaked semaphore" not in stderr, stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    info, rows = campaign_state(out)
    assert info["status"] == "interrupted" and info["stopped_by"] == reason
    statuses = [row["status"] for row in rows]
    assert set(statuses) <= {"completed", "interrupted"} and "interrupted" in statuses, rows
    assert all(row["error"] == reason for row in rows if row["status"] == "interrupted")
    for row in rows:
        if row["status"] == "completed":
            assert assert_one_run(out / "runs" / row["case_id"])["base_steps"] == 300_000


def python_children(pid):
    """The descendants of ``pid`` that run Python (Dask's processes), not tools such as ldconfig."""
    found = []
    for child in child_pids(pid):
        try:
            command = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
        except OSError:
            continue
        if "python" in Path(command).name:
            found.append(child)
    return found


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_a_signal_while_dask_starts_ends_the_sweep_and_its_worker_processes(long_lags, tmp_path, how):
    out = tmp_path / "out"
    child = start("sweep", long_lags, *GRID, "--workers", "2", "--out", out, "--quiet", cwd=tmp_path)
    # A Python child: Dask's worker processes. Not any child: while the sweep still imports, fmpy runs
    # ldconfig, and a signal then comes before the command has its handlers (the default way out, a traceback).
    wait_until(child, lambda: python_children(child.pid), "a Python process started by the sweep (Dask's)")
    started = set(child_pids(child.pid))
    send(child, how)
    status, _, stderr = finish(child)
    assert status == EXPECTED[how][0], stderr
    assert stderr.strip() == {"SIGINT": "interrupted", "SIGTERM": "terminated (SIGTERM)"}[how]
    assert not (out / "campaign.json").exists()  # nothing of the campaign was written yet
    time.sleep(0.5)  # the exit of a process and its removal from the process table are not one event
    alive = [pid for pid in started if Path(f"/proc/{pid}").exists() and "zombie" not in process_state(pid)]
    assert alive == [], alive


def process_state(pid):
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].splitlines()[0].lower()
    except (OSError, IndexError):
        return "zombie"


def test_sigterm_during_a_case_on_a_remote_scheduler_records_it_as_interrupted(long_lags, tmp_path):
    """``--scheduler``: a cluster of another process (here this test's); its worker finishes the case it is in."""
    import logging

    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    try:
        out = tmp_path / "out"
        child = start("sweep", long_lags, *GRID, "--scheduler", cluster.scheduler_address, "--out", out, "--quiet",
                      cwd=tmp_path)
        wait_until(child, lambda: status_of(out / "campaign.json") == "running", "campaign.json saying running")
        time.sleep(1.0)  # the bundle sent, the first case running on the remote worker
        send(child, "SIGTERM")
        status, _, stderr = finish(child)
        assert status == 143, stderr
        assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
        info, rows = campaign_state(out)
        assert info["status"] == "interrupted" and info["stopped_by"] == "terminated (SIGTERM)"
        assert "interrupted" in [row["status"] for row in rows], rows
        with Client(cluster) as client:  # the cluster outlives the campaign, and takes the next one
            assert len(client.scheduler_info()["workers"]) == 1
    finally:
        cluster.close()


def test_sigterm_between_the_last_case_and_the_tables_writes_them_and_says_interrupted(test_fmus, tmp_path):
    # Before: campaign.json stayed "running", with no tables and no report.
    short = lag_ssp(test_fmus["Lag"], tmp_path / "short.ssp", name="short", stop=0.5)
    out = tmp_path / "out"
    child = start("sweep", short, *GRID, "--workers", "1", "--out", out, "--quiet", cwd=tmp_path)

    def every_case_recorded():
        table = out / "cases.jsonl"
        return table.exists() and table.read_bytes().count(b"\n") == 3

    wait_until(child, every_case_recorded, "three rows in cases.jsonl")
    send(child, "SIGTERM")  # the cluster is being closed: the tables and campaign.json are next
    status, _, stderr = finish(child)
    assert status == 143, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    info, rows = campaign_state(out)
    assert info["status"] == "interrupted" and info["stopped_by"] == "terminated (SIGTERM)"
    assert info["cases_completed"] == 3 and [row["status"] for row in rows] == ["completed"] * 3
    assert len((out / "metrics.csv").read_text().splitlines()) == 4
    assert not (out / "report.html").exists()
    again = cli("sweep", short, *GRID, "--workers", "0", "--out", out, "--resume", "--quiet", cwd=tmp_path)
    assert again.returncode == 0 and json.loads((out / "campaign.json").read_text())["status"] == "done"
    assert (out / "report.html").is_file()


# -- paper ----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_a_signal_during_the_papers_runs_stops_them_all_with_their_records(ssp_dir, tmp_path, how):
    # Before: SIGTERM killed the paper at once and left its runs stepping on, their run.json saying running.
    out = tmp_path / "paper"
    child = start("paper", "--out", out, "--ssp-dir", ssp_dir, "--stop-time-scale", "0.5", "--quiet", cwd=ROOT)
    wait_until(child, lambda: any(status_of(path) == "running" for path in out.glob("*/run.json")),
               "a paper run stepping")
    time.sleep(0.3)
    send(child, how)
    status, _, stderr = finish(child)
    code, _ = EXPECTED[how]
    assert status == code, stderr
    assert "Traceback" not in stderr, stderr
    records = {path.parent.name: record(path) for path in out.glob("*/run.json")}
    assert records and all(info is not None for info in records.values()), records
    # SIGTERM reaches the runs from the paper; a terminal's Ctrl-C reaches them directly as well.
    reasons = {"interrupted (Ctrl-C)", "terminated (SIGTERM)"} if how == "SIGINT" else {"terminated (SIGTERM)"}
    for name, info in records.items():
        assert info["status"] in ("interrupted", "completed"), (name, info["status"], info.get("error"))
        if info["status"] == "interrupted":
            assert info["error"] in reasons, (name, info["error"])
        assert_one_run(out / name, start_time=info["start_time"])
    assert "interrupted" in [info["status"] for info in records.values()]


def test_the_children_a_signal_is_passed_on_to_are_found_both_ways():
    import os
    import subprocess

    child = subprocess.Popen(["sleep", "60"])
    try:
        assert child.pid in child_pids() and child.pid in children_by_parent(os.getpid())
        assert os.getpid() not in child_pids() and child_pids(child.pid) == []
    finally:
        child.kill()
        child.wait()
