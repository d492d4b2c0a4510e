"""Issue 13, where results go and what they contain: real CLI processes, crafted SSDs, locks, signals, tmpfs.

1. results never escape their folder (a hostile system name);
2. a results folder never mixes two runs (refused unless --overwrite; a killed run's record says so);
3. two processes never write one folder at once (the second gets exit 2);
5. full disks and unwritable places (tmpfs mounts; skipped when not root).
"""

import fcntl
import json
import os
import signal
import subprocess
from pathlib import Path

import pytest

from hardening_support import (cli, cli_command, cli_env, data_lines, edit_text, lag_folder, lag_ssp, refused)
from orchestrator.observer.observers import BLOCK_ROWS
from orchestrator.results.folder import safe_name


@pytest.fixture(scope="module")
def lags(test_fmus, tmp_path_factory):
    """A short two-lag system (0.2 s in 20 steps)."""
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("lags") / "lags.ssp")


@pytest.fixture(scope="module")
def long_lags(test_fmus, tmp_path_factory):
    """A two-lag system that runs until it is stopped (1e6 s in steps of 0.01 s)."""
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("long") / "long.ssp", name="long", stop=1e6)


def everything_below(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


# -- 1. results never escape their folder ----------------------------------------------------------------------

@pytest.mark.parametrize("name", ["../../escaped", "/tmp/absolute_escape", "..", ".hidden/../../x", "a/b\\c",
                                  "<script>", "ünï côdé"])
def test_a_hostile_system_name_cannot_place_results_outside_reports(test_fmus, tmp_path, name):
    ssd = lag_folder(test_fmus["Lag"], tmp_path / "work" / "system")
    edit_text(ssd, 'name="lags"', f'name="{name.replace("<", "&lt;")}"')
    done = cli("run", ssd.parent, "--quiet", cwd=tmp_path / "work")
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "work" / "reports").iterdir()
    assert folder.name == safe_name(name) and "/" not in folder.name and not folder.name.startswith(".")
    assert json.loads((folder / "run.json").read_text())["system"] == name  # the name itself is kept as data
    assert everything_below(tmp_path) == sorted(
        ["work", "work/reports", f"work/reports/{folder.name}"] + [f"work/reports/{folder.name}/{f}" for f in
                                                                   ("report.html", "results.csv", "run.json")]
        + ["work/system"] + [f"work/system/{p}" for p in everything_below(tmp_path / "work" / "system")])
    for escape in (tmp_path / "escaped", tmp_path.parent / "escaped", Path("/tmp/absolute_escape"), tmp_path / "x"):
        assert not escape.exists()


def test_safe_name_keeps_one_path_component():
    for name in ["../../x", "/etc/passwd", "..", ".", "", "a/../b", "\x00", "x" * 500, "C:\\w"]:
        safe = safe_name(name)
        assert safe and "/" not in safe and "\\" not in safe and not safe.startswith(".") and len(safe) <= 100
    assert safe_name("ledges") == "ledges" and safe_name("ledges_pid-2.v1") == "ledges_pid-2.v1"


# -- 2. a results folder never mixes two runs ------------------------------------------------------------------

def test_a_used_folder_is_refused_and_kept_unless_overwrite(lags, tmp_path):
    out = tmp_path / "out"
    assert cli("run", lags, "--out", out, "--quiet", cwd=tmp_path).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"results.csv", "run.json", "report.html"}
    refused(cli("run", lags, "--out", out, "--quiet", "--no-report", cwd=tmp_path), "--out", out, "--overwrite")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    done = cli("run", lags, "--out", out, "--quiet", "--no-report", "--overwrite", "--stop-time", "0.1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "run.json"]  # no old report beside them
    info = json.loads((out / "run.json").read_text())
    assert info["stop_time"] == 0.1 and len(data_lines(out / "results.csv")) == 11


def test_overwrite_never_removes_what_no_run_wrote(lags, tmp_path):
    out = tmp_path / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    refused(cli("run", lags, "--out", out, "--overwrite", "--quiet", cwd=tmp_path), "thesis.tex", "not empty")
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]


def test_a_killed_run_leaves_a_record_that_says_it_was_running(long_lags, lags, tmp_path):
    out = tmp_path / "out"
    child = subprocess.Popen(cli_command("run", long_lags, "--out", out, "--quiet"), cwd=tmp_path, env=cli_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for_rows(out / "results.csv", 2 * BLOCK_ROWS, child)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "running" and info["pid"] == child.pid and info["system"] == "long"
    assert len(data_lines(out / "results.csv")) % BLOCK_ROWS == 0  # whole blocks only
    # The folder is recognisably one run's: a rerun replaces it whole, only when asked to.
    refused(cli("run", lags, "--out", out, "--quiet", cwd=tmp_path), "earlier run")
    assert cli("run", lags, "--out", out, "--quiet", "--overwrite", cwd=tmp_path).returncode == 0
    assert json.loads((out / "run.json").read_text())["system"] == "lags"
    assert len(data_lines(out / "results.csv")) == 21


def _wait_for_rows(csv_path, rows, child):
    """Until ``csv_path`` holds at least ``rows`` data rows (the child must still be running)."""
    import time

    while True:
        assert child.poll() is None, child.stderr.read().decode()
        if csv_path.exists() and csv_path.read_bytes().count(b"\n") > rows:
            return
        time.sleep(0.05)


# -- 3. two processes never write one folder at once -----------------------------------------------------------

def test_a_folder_locked_by_another_process_is_refused(lags, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(["python3", "-c", "import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDONLY); "
                               "fcntl.flock(fd, fcntl.LOCK_EX); print('locked', flush=True); sys.stdin.read()",
                               str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        refused(cli("run", lags, "--out", out, "--quiet", cwd=tmp_path), "--out", out, "another process")
        assert list(out.iterdir()) == []
    finally:
        holder.communicate("")
    assert cli("run", lags, "--out", out, "--quiet", cwd=tmp_path).returncode == 0


def test_a_second_run_into_a_running_runs_folder_gets_exit_2_and_the_first_is_whole(long_lags, lags, tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen(cli_command("run", long_lags, "--out", out, "--quiet", "--no-report"), cwd=tmp_path,
                             env=cli_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_for_rows(out / "results.csv", BLOCK_ROWS, first)
        for extra in ([], ["--overwrite"]):
            line = refused(cli("run", lags, "--out", out, "--quiet", *extra, cwd=tmp_path), "another process")
            assert f"pid {first.pid}" in line
    finally:
        first.send_signal(signal.SIGTERM)
        _, stderr = first.communicate()
    assert first.returncode == 143, stderr
    info = json.loads((out / "run.json").read_text())
    assert info["system"] == "long" and info["status"] == "interrupted"
    times = [float(line.split(",", 1)[0]) for line in data_lines(out / "results.csv")]
    assert times == sorted(times) and len(set(times)) == len(times) and len(times) == info["base_steps"] + 1


def test_the_lock_is_released_when_the_run_ends(lags, tmp_path):
    out = tmp_path / "out"
    assert cli("run", lags, "--out", out, "--quiet", cwd=tmp_path).returncode == 0
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # raises if the finished run still held it
    finally:
        os.close(fd)


# -- 5. full disks and unwritable places -----------------------------------------------------------------------



def test_a_full_disk_stops_the_run_with_whole_blocks_and_a_record_of_why(test_fmus, tmpfs, tmp_path):
    ssp = lag_ssp(test_fmus["Lag"], tmp_path / "big.ssp", name="big", stop=1000.0, base_step=0.001)
    out = tmpfs / "out"
    done = cli("run", ssp, "--out", out, cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "disk is full" in done.stderr and str(out / "results.csv") in done.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "disk is full" in info["error"]
    rows = data_lines(out / "results.csv")
    assert rows and len(rows) % BLOCK_ROWS == 0
    last = float(rows[-1].split(",", 1)[0])
    assert f"t = {last!r} s" in info["error"]
    if (out / "report.html").exists():  # the report of the rows kept, if it fitted: never a torn one
        assert (out / "report.html").read_text(encoding="utf-8").endswith("</html>\n")


def test_a_read_only_place_is_exit_2_naming_it_and_leaves_no_folder(lags, tmpfs, tmp_path):
    (tmpfs / "empty").mkdir()
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    for out in (tmpfs / "new" / "deeper", tmpfs / "empty"):
        refused(cli("run", lags, "--out", out, "--quiet", cwd=tmp_path), out, "read-only")
    assert everything_below(tmpfs) == ["empty"]


def test_a_disk_too_full_for_the_record_is_exit_2_and_leaves_no_folder(lags, tmpfs, tmp_path):
    (tmpfs / "filler").write_bytes(b"\0" * (1024 * 1024 - 4096))
    while True:  # fill the rest, block by block
        try:
            with open(tmpfs / "filler", "ab") as handle:
                handle.write(b"\0" * 4096)
        except OSError:
            break
    out = tmpfs / "a" / "b"
    refused(cli("run", lags, "--out", out, "--quiet", cwd=tmp_path), out, "disk is full")
    assert everything_below(tmpfs) == ["filler"]


@pytest.mark.parametrize("where", ["file", "under_file", "proc", "dev"])
def test_an_out_that_is_no_folder_is_exit_2_naming_it(lags, tmp_path, where):
    (tmp_path / "afile").write_text("x")
    out = {"file": tmp_path / "afile", "under_file": tmp_path / "afile" / "sub", "proc": Path("/proc/self/results"),
           "dev": Path("/dev/null")}[where]
    refused(cli("run", lags, "--out", out, "--quiet", cwd=tmp_path), "--out", out)
    assert (tmp_path / "afile").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


# -- the same for a campaign (sweep) ----------------------------------------------------------------------------

def test_a_sweep_of_a_hostile_system_name_stays_in_reports_and_locks_its_folder(test_fmus, tmp_path):
    ssd = lag_folder(test_fmus["Lag"], tmp_path / "work" / "system")
    edit_text(ssd, 'name="lags"', 'name="../../escaped"')
    done = cli("sweep", ssd.parent, "--workers", "0", "--quiet", cwd=tmp_path / "work")
    assert done.returncode == 0, done.stderr
    (folder,) = (tmp_path / "work" / "reports").iterdir()
    assert folder.name == "escaped_sweep" and (folder / "campaign.json").is_file()
    assert not (tmp_path / "escaped_sweep").exists() and not (tmp_path.parent / "escaped_sweep").exists()
    holder = subprocess.Popen(["python3", "-c", "import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDONLY); "
                               "fcntl.flock(fd, fcntl.LOCK_EX); print('locked', flush=True); sys.stdin.read()",
                               str(folder)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
        refused(cli("sweep", ssd.parent, "--workers", "0", "--quiet", "--resume", cwd=tmp_path / "work"),
                "another process")
        assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    finally:
        holder.communicate("")
