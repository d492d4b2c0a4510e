"""Issue 23, classes 2 and 3: records written whole and read as untrusted input; after a full disk a record says
what the results file holds.

Real files throughout: campaign records torn, emptied or replaced by other JSON before ``--resume``; a 1 MB tmpfs
(conftest's ``tmpfs``) that fills up under a run in each results format, in one and in two stepping processes.
"""

import json
import os

import numpy as np
import pytest

from hardening_support import cli, lag_ssp, refused
from orchestrator.results.read import load_series
from orchestrator.results.folder import write_file_atomically

GRID = ("--grid", "first.tau=0.1,0.2")


@pytest.fixture(scope="module")
def lags(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("lags") / "lags.ssp")


@pytest.fixture(scope="module")
def done_campaign(lags, tmp_path_factory):
    """A finished two-case campaign's folder (copied by each test that spoils it)."""
    out = tmp_path_factory.mktemp("campaign") / "out"
    done = cli("sweep", lags, *GRID, "--workers", "0", "--out", out, "--quiet", cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return out


def copy_of(folder, target):
    import shutil

    shutil.copytree(folder, target)
    return target


# -- class 2: campaign.json read as untrusted input ---------------------------------------------------------------

@pytest.mark.parametrize("content, words", [
    (b"", "is empty"),
    (b"   \n", "is empty"),
    (None, "is not JSON"),  # the first half of the real record: a kill or a full disk while writing in place
    (b"[1, 2, 3]\n", "holds a JSON list"),
    (b'"campaign"', "holds a JSON str"),
    (b'{"cases": 2}', "holds no campaign digest"),
    (b'{"digest": 7}', "holds no campaign digest"),
    (b'{"digest": "x", "definition": []}', "holds no campaign digest"),
    (b'{"digest": "x", "invocations": {}}', "holds invocations that are no list"),
    (b"\xff\xfe{}", "is not UTF-8 text"),
    (b"[" * 100_000 + b"]" * 100_000, "is JSON nested too deeply"),
])
def test_resume_from_a_spoiled_campaign_json_is_one_line_and_touches_nothing(done_campaign, lags, tmp_path, content,
                                                                            words):
    # Before: a JSONDecodeError traceback, or AttributeError when the file held a list.
    out = copy_of(done_campaign, tmp_path / "out")
    record = out / "campaign.json"
    spoiled = record.read_bytes()[:len(record.read_bytes()) // 2] if content is None else content
    record.write_bytes(spoiled)
    before = {path.name: path.read_bytes() for path in out.iterdir() if path.is_file()}
    done = cli("sweep", lags, *GRID, "--workers", "0", "--out", out, "--resume", cwd=tmp_path)
    line = refused(done, "--resume", str(record), words)
    assert line.endswith("give the --out of an earlier sweep, another --out, or drop --resume")
    assert {path.name: path.read_bytes() for path in out.iterdir() if path.is_file()} == before


def test_rows_of_cases_jsonl_that_are_no_rows_of_the_campaign_are_run_again(done_campaign, lags, tmp_path):
    out = copy_of(done_campaign, tmp_path / "out")
    table = out / "cases.jsonl"
    first, second = table.read_bytes().splitlines(keepends=True)
    row = json.loads(second)
    foreign = json.dumps({**row, "case_index": 7}).encode() + b"\n"  # case 0001's id, another campaign's index
    table.write_bytes(first + b"[1, 2]\n" + b"\xff\xfe not text\n" + b'{"case_id": 3}\n' + foreign)
    done = cli("sweep", lags, *GRID, "--workers", "0", "--out", out, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(1 run, 1 resumed)" in done.stdout
    info = json.loads((out / "campaign.json").read_text())
    assert info["status"] == "done" and info["cases_completed"] == 2
    frame = (out / "metrics.csv").read_text().splitlines()
    assert len(frame) == 3 and frame[1].startswith("0000,0,") and frame[2].startswith("0001,1,")


def test_a_partial_record_left_by_a_kill_does_not_make_the_folder_foreign(done_campaign, lags, tmp_path):
    out = copy_of(done_campaign, tmp_path / "out")
    (out / f".campaign.json.{os.getpid()}.partial").write_text('{"dige')  # killed before its rename
    done = cli("sweep", lags, *GRID, "--workers", "0", "--out", out, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(0 run, 2 resumed)" in done.stdout


# -- class 2: records written atomically --------------------------------------------------------------------------

def test_an_atomic_write_on_a_full_disk_keeps_the_old_file_whole_and_leaves_nothing(tmpfs):
    record = tmpfs / "campaign.json"
    write_file_atomically(record, '{"status": "running"}\n')
    assert record.read_text() == '{"status": "running"}\n'
    filler = tmpfs / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)  # the disk full, as a campaign's kept results can make it
    try:
        while os.write(fd, b"x" * 4096):
            pass
    except OSError as error:
        assert error.errno == 28
    finally:
        os.close(fd)
    with pytest.raises(OSError) as raised:
        write_file_atomically(record, '{"status": "done", "padding": "' + "y" * 100_000 + '"}\n')
    assert raised.value.errno == 28  # ENOSPC
    assert record.read_text() == '{"status": "running"}\n'  # written in place, it would now be torn
    assert sorted(path.name for path in tmpfs.iterdir()) == ["campaign.json", "filler"]
    filler.unlink()
    write_file_atomically(record, b'{"status": "done"}\n')
    assert json.loads(record.read_text()) == {"status": "done"}


# -- class 3: after a full disk, run.json says what the results file holds ---------------------------------------

@pytest.fixture(scope="module")
def long_lags(test_fmus, tmp_path_factory):
    # 300 000 rows: more than 1 MB in every format
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("long") / "long.ssp", name="long", stop=3000.0)


@pytest.mark.parametrize("results_format, processes, interval", [
    ("csv", "1", None), ("csv", "2", None), ("parquet", "1", None), ("parquet", "2", None),
    ("mat", "1", None), ("mat", "2", None), ("csv", "1", "0.05"),
])
def test_after_a_full_disk_run_json_ends_where_the_results_file_ends(long_lags, tmpfs, tmp_path, results_format,
                                                                     processes, interval):
    # Before: end_time and base_steps ran past the file's last row (15.0 s against 9.995 s).
    out = tmpfs / "out"
    extra = ("--output-interval", interval) if interval else ()
    done = cli("run", long_lags, "--out", out, "--format", results_format, "--processes", processes, "--quiet",
               *extra, cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "the disk is full" in done.stderr, done.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "the disk is full" in info["error"]
    times = load_series(out / info["results_file"])["time"]
    every = round(info["output_interval"] / info["base_step"])
    assert 0 < len(times) < 300_000 // every
    assert info["end_time"] == times[-1]
    assert info["base_steps"] == (len(times) - 1) * every
    np.testing.assert_allclose(np.diff(times), info["output_interval"], rtol=1e-6)
    assert f"it holds every row up to t = {float(times[-1])!r} s" in info["error"]


def test_a_campaign_that_fills_the_disk_stops_in_one_line_and_resumes(long_lags, tmpfs, tmp_path):
    # Kept results of 300 000 rows (13 MB a case) on a 1 MB disk: the first case's files cannot be written.
    out = tmpfs / "out"
    done = cli("sweep", long_lags, *GRID, "--workers", "0", "--keep-results", "--out", out, "--quiet", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert done.stderr.startswith(f"campaign: cannot record a case in {out}/ (")
    assert "the disk is full); 0 case(s) of this start are in cases.jsonl; make room and continue with --resume" \
        in done.stderr
    assert json.loads((out / "campaign.json").read_text())["status"] == "running"  # the last whole record
    assert not any(path.name.endswith(".partial") for path in out.rglob("*"))
    again = cli("sweep", long_lags, *GRID, "--workers", "0", "--out", out, "--resume", "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr  # without --keep-results it fits: the two cases run
    info = json.loads((out / "campaign.json").read_text())
    assert info["status"] == "done" and info["cases_completed"] == 2
