"""The runner hands the report the rows it just recorded instead of reading the results file back.

Both must give the same metrics.json and report.html, byte for byte: the file
holds the same doubles (CSV's repr round-trips), so reading it back is only
slower. A run too long to hold (more rows than results.LAZY_ROWS) is still
read from the file.
"""

import shutil

import pytest

from orchestrator.run.runner import RecordingOptions, RunTimes, run_system, write_metrics_and_report
from orchestrator.ssp import read_system


@pytest.mark.parametrize("interval", [None, 0.02], ids=["every step", "every 4th step"])
def test_report_from_memory_equals_report_from_the_file(ssp_dir, tmp_path, interval):
    system = read_system(ssp_dir / "ledges.ssp", work_dir=tmp_path / "ssp")
    outcome, folder = run_system(system, tmp_path / "run", times=RunTimes(stop_time=3.0),
                                 recording=RecordingOptions(output_interval=interval), progress=False)
    assert outcome.ok
    again = tmp_path / "again"
    shutil.copytree(folder, again)
    (again / "metrics.json").unlink()
    (again / "report.html").unlink()
    write_metrics_and_report(again)
    assert (again / "metrics.json").read_bytes() == (folder / "metrics.json").read_bytes()
    assert (again / "report.html").read_bytes() == (folder / "report.html").read_bytes()


def test_the_runner_does_not_read_the_results_file_back(ssp_dir, tmp_path, monkeypatch):
    import orchestrator.results.read

    def refuse(*args, **kwargs):
        raise AssertionError("the results file was read back")

    system = read_system(ssp_dir / "ledges.ssp", work_dir=tmp_path / "ssp")
    monkeypatch.setattr(orchestrator.results.read, "load_series", refuse)
    outcome, folder = run_system(system, tmp_path / "run", times=RunTimes(stop_time=1.0), progress=False)
    assert outcome.ok and outcome.report_error is None
    assert (folder / "report.html").is_file() and (folder / "metrics.json").is_file()
