"""Issue 14, item 7: ``run --start-time``, ``--output-interval`` and ``--output-variables`` (as ``fmpy simulate``
has them), with "did you mean" for variable names; every bad value is one line naming the option, exit 2.

Recording every n-th step or a few columns changes what is written, never what is computed: the rows and columns
kept are those of the full run, bit for bit, in every format.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hardening_support import cli, refused
from orchestrator.algorithm.reference import ReferenceAlgorithm
from orchestrator.results.read import load_series
from orchestrator.run.runner import RecordingOptions, SteppingOptions, run_system
from orchestrator.ssp import read_system

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import chain  # noqa: E402  (benchmarks/chain.py: the lag chain)


def same_bits(a, b):
    return np.asarray(a, dtype=np.float64).tobytes() == np.asarray(b, dtype=np.float64).tobytes()


@pytest.fixture(scope="module")
def chain_ssp(test_fmus, tmp_path_factory):
    """The lag chain for 12 s (2400 base steps of 5 ms)."""
    return chain.write_chain_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("chain") / "chain.ssp", stop_time=12.0)


@pytest.fixture(scope="module")
def full_run(chain_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "out"
    done = cli("run", chain_ssp, "--out", out, "--quiet", "--no-report", cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return load_series(out)


def run(ssp, out, *options):
    done = cli("run", ssp, "--out", out, "--quiet", *options, cwd=Path(out).parent)
    assert done.returncode == 0, done.stderr
    return load_series(out), json.loads((Path(out) / "run.json").read_text())


@pytest.mark.parametrize("results_format", ["csv", "parquet", "mat"])
def test_output_interval_records_every_nth_row_of_the_full_run(chain_ssp, full_run, tmp_path, results_format):
    series, info = run(chain_ssp, tmp_path / "out", "--output-interval", "0.02", "--format", results_format)
    assert list(series) == list(full_run)
    assert len(series["time"]) == 601
    for name in full_run:
        assert same_bits(series[name], full_run[name][::4]), name
    assert info["output_interval"] == 0.02 and info["base_steps"] == 2400 and info["end_time"] == 12.0


@pytest.mark.parametrize("results_format", ["csv", "parquet", "mat"])
def test_output_variables_records_those_columns_of_the_full_run(chain_ssp, full_run, tmp_path, results_format):
    series, info = run(chain_ssp, tmp_path / "out", "--format", results_format,
                       "--output-variables", "lag3.y", "lag1.y", "--output-variables", "lag3.y")
    assert list(series) == ["time", "lag1.y", "lag3.y"]  # the system's column order, each column once
    for name in series:
        assert same_bits(series[name], full_run[name]), name
    assert info["output_variables"] == ["lag1.y", "lag3.y"]
    assert [column["name"] for column in info["columns"]] == ["time", "lag1.y", "lag3.y"]


def test_both_together_and_the_report_of_the_rows_kept(chain_ssp, full_run, tmp_path):
    done = cli("run", chain_ssp, "--output-variables", "lag2.y", "--output-interval", "0.1", "--out",
               tmp_path / "out", "--format", "parquet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    series = load_series(tmp_path / "out")
    assert list(series) == ["time", "lag2.y"] and same_bits(series["lag2.y"], full_run["lag2.y"][::20])
    assert (tmp_path / "out" / "report.html").read_text(encoding="utf-8").endswith("</html>\n")


def test_the_per_step_path_decimates_and_selects_alike(chain_ssp, full_run, tmp_path):
    """The plain reference algorithm hands observers one row at a time (observe), the compiled one blocks of rows
    (observe_rows, where built): the same rows and columns either way."""
    system = read_system(chain_ssp, work_dir=tmp_path / "work")
    for algorithm in (None, ReferenceAlgorithm):
        out = tmp_path / f"out_{algorithm is None}"
        outcome, _ = run_system(system, out, report=False, stepping=SteppingOptions(algorithm),
                                recording=RecordingOptions("mat", 0.015, ["lag2.y"]))
        assert outcome.ok
        series = load_series(out)
        assert same_bits(series["time"], full_run["time"][::3]) and same_bits(series["lag2.y"],
                                                                              full_run["lag2.y"][::3])


def test_start_time_moves_the_grid(chain_ssp, full_run, tmp_path):
    series, info = run(chain_ssp, tmp_path / "out", "--start-time", "1", "--stop-time", "3", "--no-report")
    assert info["start_time"] == 1.0 and info["base_steps"] == 400 and info["end_time"] == 3.0
    assert same_bits(series["time"], (1000 + 5 * np.arange(401)) / 1000)
    # A lag does not know the time: the same values as from 0, up to the rounding of the step sizes t_{k+1} - t_k.
    assert np.allclose(series["lag3.y"], full_run["lag3.y"][:401], rtol=1e-12, atol=0)
    series, info = run(chain_ssp, tmp_path / "out2", "--start-time", "10", "--no-report")
    assert info["start_time"] == 10.0 and info["base_steps"] == 400 and series["time"][-1] == 12.0


def test_the_ledges_report_falls_back_to_the_generic_one_without_the_applications_columns(ssp_dir, tmp_path):
    series, info = run(ssp_dir / "ledges.ssp", tmp_path / "out", "--stop-time", "2", "--output-variables",
                       "vehicle.z", "vehicle.theta", "--format", "mat")
    assert list(series) == ["time", "vehicle.z", "vehicle.theta"] and info["status"] == "completed"
    assert not (tmp_path / "out" / "metrics.json").exists()  # the generic report has no metrics
    assert "vehicle.theta" in (tmp_path / "out" / "report.html").read_text(encoding="utf-8")


def test_the_ledges_metrics_of_a_decimated_run(ssp_dir, tmp_path):
    series, info = run(ssp_dir / "ledges.ssp", tmp_path / "out", "--stop-time", "2", "--output-interval", "0.02")
    assert info["application"] != "generic" and len(series["time"]) == 101
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())


@pytest.mark.parametrize("options, words", [
    (["--output-interval", "0.0123"], ["--output-interval", "2.46 base steps", "not a whole number",
                                       "give 0.01 or 0.015"]),
    (["--output-interval", "0.001"], ["--output-interval", "give 0.005"]),
    (["--output-interval", "0"], ["--output-interval", "not a positive number"]),
    (["--output-interval", "nan"], ["--output-interval", "not a positive number"]),
    (["--output-interval", "abc"], ["--output-interval", "'abc'", "not a number of seconds"]),
    (["--output-variables", "lag1.yy"], ["--output-variables", "lag1.yy", "lag1 has no output 'yy'",
                                         "did you mean 'y'"]),
    (["--output-variables", "lagg1.y"], ["--output-variables", "no instance 'lagg1'", "did you mean 'lag1.y'"]),
    (["--output-variables", "lag1.tau"], ["--output-variables", "'tau' is a parameter Real variable of lag1",
                                          "not a recorded output"]),
    (["--output-variables", "y"], ["--output-variables", "is not INSTANCE.VARIABLE"]),
    (["--start-time", "0.0025"], ["--start-time", "not a whole number", "give 0 or 0.005"]),
    (["--start-time", "12"], ["--start-time", "not before the stop time 12.0 s"]),
    (["--start-time", "inf"], ["--start-time", "not a finite number"]),
    (["--start-time", "soon"], ["--start-time", "not a number of seconds"]),
    (["--start-time", "1", "--stop-time", "2.0025"], ["--stop-time", "not a whole number", "give 2 or 2.005"]),
    (["--format", "parqet"], ["--format", "'parqet'", "did you mean 'parquet'", "csv, parquet, mat"]),
])
def test_a_bad_option_is_one_line_naming_it_and_writes_nothing(chain_ssp, tmp_path, options, words):
    line = refused(cli("run", chain_ssp, *options, "--out", tmp_path / "out", cwd=tmp_path), *words)
    assert line.startswith(f"{words[0]}: ") or line.startswith(f"{chain_ssp}")
    assert not (tmp_path / "out").exists()


def test_every_unknown_variable_is_its_own_line(chain_ssp, tmp_path):
    done = cli("run", chain_ssp, "--output-variables", "lag1.x", "lag9.y", "lag2.y", "--out", tmp_path / "out",
               cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 2 and "lag1.x" in lines[0] and "lag9.y" in lines[1]


def test_the_help_names_the_options(tmp_path):
    done = cli("run", "--help", cwd=tmp_path)
    for option in ("--format", "--start-time", "--output-interval", "--output-variables", "results.parquet",
                   "results.mat", "OpenModelica"):
        assert option in done.stdout, option
