"""Issue 13, campaigns: SIGTERM like Ctrl-C, --resume after a torn last line, a --scheduler that is none;
issue 14 item 7: a mistyped sweep variable or number is one line with the closest names.

Real processes: the CLI, a local Dask cluster, TCP servers that never answer
or answer with the wrong bytes, and signals.
"""

import json
import signal
import socket
import subprocess
import threading
import time

import pytest

from hardening_support import cli, cli_command, cli_env, lag_ssp, refused
from orchestrator.campaign.line_table import cut_torn_tail


@pytest.fixture(scope="module")
def lags(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("lags") / "lags.ssp")


# -- 14. --scheduler that is not a Dask scheduler ------------------------------------------------------------------

@pytest.fixture(params=["silent", "wrong_bytes"])
def not_a_scheduler(request):
    """A TCP server that accepts and then says nothing, or answers like a web server."""
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    connections, stop = [], threading.Event()

    def serve():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                connection, _ = server.accept()
            except OSError:
                continue
            connections.append(connection)
            if request.param == "wrong_bytes":
                connection.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 20)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    for connection in connections:
        connection.close()
    server.close()


def test_a_scheduler_address_that_is_no_scheduler_fails_in_one_line(lags, tmp_path, not_a_scheduler):
    # Without the check, the silent endpoint holds the sweep forever and the other ends in a traceback.
    done = cli("sweep", lags, "--scheduler", not_a_scheduler, "--out", tmp_path / "out", cwd=tmp_path, timeout=60)
    refused(done, "--scheduler", not_a_scheduler, "Dask scheduler")
    assert not (tmp_path / "out").exists()


# -- issue 14, item 7: sweep's names and numbers ---------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["--grid", "frist.tau=1,2"], ["--grid: frist.tau: system 'lags' has no instance 'frist' (did you mean 'first'?)",
                                   "; instances: first, second"]),
    (["--seeds", "2", "--seed-param", "secnd.tau"], ["--seed-param: secnd.tau:", "(did you mean 'second'?)"]),
    (["--param", "first.tauu=1"], ["--param: first.tauu: system 'lags': instance 'first' has no parameter 'tauu' "
                                   "(did you mean 'tau'?); its parameters: tau"]),
    (["--grid", "first.y=1,2"], ["--grid: first.y: system 'lags': 'y' is an output of 'first', not a parameter; "
                                 "its parameters: tau"]),
    (["--stop-time", "abc"], ["--stop-time: 'abc': is not a number of seconds; give e.g. 0.5"]),
    (["--workers", "two"], ["--workers: 'two': is not a whole number; give e.g. 2"]),
])
def test_a_bad_sweep_name_or_number_is_one_line_with_what_to_do(lags, tmp_path, argv, words):
    # Before: no suggestion for an instance or a non-parameter, "did you mean tau?" in other words than
    # run --param's, and argparse's usage text for --stop-time abc.
    done = cli("sweep", lags, "--workers", "0", *argv, "--out", tmp_path / "out", cwd=tmp_path)  # the last wins
    line = refused(done, *words)
    assert "`" not in line  # the FMU's few parameters are listed, not pointed to
    assert not (tmp_path / "out").exists()


# -- 13. --resume after a torn last line ---------------------------------------------------------------------------

def test_resume_after_a_torn_last_line_repairs_the_table(lags, tmp_path):
    out = tmp_path / "out"
    grid = ["--grid", "first.tau=0.1,0.2,0.3"]
    done = cli("sweep", lags, *grid, "--workers", "0", "--out", out, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = out / "cases.jsonl"
    lines = table.read_bytes().splitlines(keepends=True)
    assert len(lines) == 3
    torn_id = json.loads(lines[-1])["case_id"]
    table.write_bytes(b"".join(lines[:-1]) + lines[-1][:25])  # killed while appending the last row
    done = cli("sweep", lags, *grid, "--workers", "0", "--out", out, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(1 run, 2 resumed)" in done.stdout
    rows = [json.loads(line) for line in table.read_text().splitlines()]  # every line whole again
    assert sorted(row["case_id"] for row in rows) == sorted({row["case_id"] for row in rows})
    assert len(rows) == 3 and torn_id in {row["case_id"] for row in rows}
    again = cli("sweep", lags, *grid, "--workers", "0", "--out", out, "--resume", cwd=tmp_path)
    assert again.returncode == 0 and "(0 run, 3 resumed)" in again.stdout, again.stdout + again.stderr
    assert json.loads((out / "campaign.json").read_text())["cases_completed"] == 3


def test_cut_torn_tail(tmp_path):
    path = tmp_path / "t.jsonl"
    assert cut_torn_tail(path) == 0 and not path.exists()
    path.write_bytes(b'{"a": 1}\n{"b": 2}\n')
    assert cut_torn_tail(path) == 0 and path.read_bytes() == b'{"a": 1}\n{"b": 2}\n'
    path.write_bytes(b'{"a": 1}\n{"b": 2}\n{"c"')
    assert cut_torn_tail(path) == 4 and path.read_bytes() == b'{"a": 1}\n{"b": 2}\n'
    path.write_bytes(b"no newline at all" * 10000)
    assert cut_torn_tail(path) == 170000 and path.read_bytes() == b""


# -- 12. SIGTERM is handled like Ctrl-C ----------------------------------------------------------------------------

def test_sigterm_ends_a_campaign_like_ctrl_c(test_fmus, tmp_path):
    slow = lag_ssp(test_fmus["Lag"], tmp_path / "slow.ssp", name="slow", stop=3000.0)
    out = tmp_path / "out"
    taus = ",".join(f"0.{k}" for k in range(1, 9))
    child = subprocess.Popen(cli_command("sweep", slow, "--grid", f"first.tau={taus}", "--workers", "1", "--out", out,
                                         "--quiet"),
                             cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while True:  # until the campaign is under way: a case recorded, more to come
            assert child.poll() is None, child.communicate()
            if (out / "cases.jsonl").exists() and (out / "cases.jsonl").read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.1)
        child.send_signal(signal.SIGTERM)
        _, stderr = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 143, stderr
    assert "Traceback" not in stderr and "leaked semaphore" not in stderr, stderr
    info = json.loads((out / "campaign.json").read_text())
    assert info["status"] == "interrupted" and 1 <= info["cases_done"] < 8
    assert (out / "metrics.csv").is_file() and (out / "metrics.parquet").is_file()
