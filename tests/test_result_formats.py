"""Issue 14, item 4: ``run --format csv|parquet|mat`` — the same values in each, with their units, read back by
readers made for each format (pyarrow for Parquet; DyMat and scipy.io.loadmat for OpenModelica's MAT layout).

Real CLI runs: the lag chain of the benchmarks (benchmarks/chain.py; three blocks and a part), the ledges course
for a short stop time (units from the FMUs), a run that fails mid-way, a full disk and a kill.
"""

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hardening_support import cli, cli_command, cli_env, lag_ssp
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system
from orchestrator.observer.matv4 import TIME_DESCRIPTION
from orchestrator.observer.observers import BLOCK_ROWS
from orchestrator.results.read import load_series

pq = pytest.importorskip("pyarrow.parquet")
DyMat = pytest.importorskip("DyMat")
scipy_io = pytest.importorskip("scipy.io")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import chain  # noqa: E402  (benchmarks/chain.py: the lag chain)

FORMATS = ("csv", "parquet", "mat")
FILES = {"csv": "results.csv", "parquet": "results.parquet", "mat": "results.mat"}


def csv_columns(path):
    """results.csv read with Python's own float() (independent of the master's reader): ``{name: array}``."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    names = lines[0].split(",")
    values = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return {name: values[:, i] for i, name in enumerate(names)}


def parquet_columns(path):
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def same_bits(a, b):
    return np.asarray(a, dtype=np.float64).tobytes() == np.asarray(b, dtype=np.float64).tobytes()


def run_formats(ssp, root, *options):
    """Run ``ssp`` once per format into ``root/<format>``; the folders."""
    folders = {}
    for name in FORMATS:
        folders[name] = root / name
        done = cli("run", ssp, "--out", folders[name], "--quiet", "--format", name, *options, cwd=root)
        assert done.returncode == 0, done.stderr
    return folders


@pytest.fixture(scope="module")
def chain_runs(test_fmus, tmp_path_factory):
    """The lag chain for 12 s (2401 rows: two whole blocks and a part), in every format."""
    root = tmp_path_factory.mktemp("chain")
    ssp = chain.write_chain_ssp(test_fmus["Lag"], root / "chain.ssp", stop_time=12.0)
    return run_formats(ssp, root)


@pytest.fixture(scope="module")
def ledges_runs(ssp_dir, tmp_path_factory):
    """ssp/ledges.ssp for 6 s (units from the FMUs, the application's metrics and report), in every format."""
    root = tmp_path_factory.mktemp("ledges")
    return run_formats(ssp_dir / "ledges.ssp", root, "--stop-time", "6")


@pytest.fixture(params=["chain", "ledges"])
def runs(request):
    return request.getfixturevalue(f"{request.param}_runs")


def test_each_format_writes_its_own_file_and_run_json_names_it(runs):
    for name, folder in runs.items():
        info = json.loads((folder / "run.json").read_text())
        assert info["results_file"] == FILES[name] and info["status"] == "completed"
        assert info["output_interval"] == info["base_step"] and info["output_variables"] is None
        assert {path.name for path in folder.iterdir()} & set(FILES.values()) == {FILES[name]}


def test_parquet_holds_the_csv_values_bit_for_bit(runs):
    expected = csv_columns(runs["csv"] / "results.csv")
    got = parquet_columns(runs["parquet"] / "results.parquet")
    assert list(got) == list(expected)
    for name in expected:
        assert same_bits(got[name], expected[name]), name


def test_parquet_fields_carry_run_json_units_descriptions_and_fmus(runs):
    info = json.loads((runs["parquet"] / "run.json").read_text())
    parquet = pq.ParquetFile(runs["parquet"] / "results.parquet")
    schema = parquet.schema_arrow
    assert schema.names == [column["name"] for column in info["columns"]]
    for column in info["columns"]:
        metadata = {k.decode(): v.decode() for k, v in schema.field(column["name"]).metadata.items()}
        assert metadata["unit"] == column["unit"] and metadata["description"] == column["description"]
        assert metadata.get("fmu") == column["fmu"]  # none for time
    assert schema.metadata[b"system"].decode() == info["system"]
    rows = parquet.metadata.num_rows
    assert rows == info["base_steps"] + 1
    assert parquet.num_row_groups == math.ceil(rows / BLOCK_ROWS)  # one row group per block of the observer


def test_ledges_columns_have_si_units_in_every_format(ledges_runs):
    info = json.loads((ledges_runs["parquet"] / "run.json").read_text())
    units = {column["name"]: column["unit"] for column in info["columns"]}
    assert units["time"] == "s" and units["vehicle.z"] == "m" and units["vehicle.theta"] == "rad"
    schema = pq.read_schema(ledges_runs["parquet"] / "results.parquet")
    assert schema.field("vehicle.z").metadata[b"unit"] == b"m"
    mat = DyMat.DyMatFile(str(ledges_runs["mat"] / "results.mat"))
    assert mat.description("vehicle.z").endswith(" [m]")


def test_dymat_reads_the_mat_file_with_the_csv_times_values_names_and_units(runs):
    expected = csv_columns(runs["csv"] / "results.csv")
    info = json.loads((runs["mat"] / "run.json").read_text())
    mat = DyMat.DyMatFile(str(runs["mat"] / "results.mat"))
    names = [column["name"] for column in info["columns"]]
    assert sorted(mat.names()) == sorted(names[1:])
    assert mat.blocks() == [2]
    values, time_name, time_description = mat.abscissa(2)
    assert time_name == "time" and time_description == TIME_DESCRIPTION and same_bits(values, expected["time"])
    for column in info["columns"][1:]:
        name = column["name"]
        assert same_bits(mat.data(name), expected[name]), name
        assert same_bits(mat.abscissa(name, valuesOnly=True), expected["time"])
        # OpenModelica's way: "description [unit]", the description alone when there is no unit.
        unit = column["unit"]
        assert mat.description(name) == (f"{column['description']} [{unit}]" if unit else column["description"])


def test_scipy_reads_the_openmodelica_layout(runs):
    expected = csv_columns(runs["csv"] / "results.csv")
    mat = scipy_io.loadmat(str(runs["mat"] / "results.mat"), chars_as_strings=False)
    assert list(k for k in mat if not k.startswith("__")) == ["Aclass", "name", "description", "dataInfo", "data_1",
                                                             "data_2"]
    assert ["".join(row).rstrip() for row in mat["Aclass"]] == ["Atrajectory", "1.1", "", "binTrans"]
    names = ["".join(column).rstrip() for column in zip(*mat["name"])]
    assert names == list(expected)
    info = mat["dataInfo"]
    assert info.shape == (4, len(names)) and list(info[:, 0]) == [0, 1, 0, -1]
    assert list(info[0, 1:]) == [2] * (len(names) - 1) and list(info[1, 1:]) == list(range(2, len(names) + 1))
    data = mat["data_2"]
    assert data.shape == (len(names), len(expected["time"]))
    for index, name in enumerate(names):
        assert same_bits(data[index], expected[name]), name
    assert same_bits(mat["data_1"], [[expected["time"][0], expected["time"][-1]]])


def test_load_series_reads_every_format_to_the_same_arrays(runs):
    expected = csv_columns(runs["csv"] / "results.csv")
    for name, folder in runs.items():
        for where in (folder, folder / FILES[name], folder / "results.csv"):  # results.csv: the folder's own file
            series = load_series(where)
            assert list(series) == list(expected), (name, where)
            assert all(same_bits(series[column], expected[column]) for column in expected), (name, where)


def test_the_report_and_metrics_are_the_same_for_every_format(ledges_runs):
    metrics = {name: (folder / "metrics.json").read_text() for name, folder in ledges_runs.items()}
    assert metrics["parquet"] == metrics["csv"] == metrics["mat"]
    for folder in ledges_runs.values():
        assert (folder / "report.html").read_text(encoding="utf-8").endswith("</html>\n")


def test_reading_results_imports_no_pandas(chain_runs):
    code = ("import sys\nfrom orchestrator.results.read import load_series\n"
            f"for folder in {[str(folder) for folder in chain_runs.values()]!r}:\n"
            "    assert len(load_series(folder)['time']) == 2401\n"
            "print(sorted(m for m in ('pandas', 'pyarrow') if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=cli_env(), cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["['pyarrow']"]  # pyarrow for the Parquet file only; never pandas


def test_overwrite_replaces_a_run_in_another_format(chain_runs, test_fmus, tmp_path):
    ssp = chain.write_chain_ssp(test_fmus["Lag"], tmp_path / "chain.ssp", stop_time=0.1)
    out = tmp_path / "out"
    assert cli("run", ssp, "--out", out, "--quiet", "--format", "mat", cwd=tmp_path).returncode == 0
    assert cli("run", ssp, "--out", out, "--quiet", "--format", "parquet", "--overwrite",
               cwd=tmp_path).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "results.parquet", "run.json"]


# -- runs that end early -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def failing_runs(test_fmus, tmp_path_factory):
    """lag -> faulty, whose output becomes NaN at t = 6.2 s: every format, exit 1."""
    root = tmp_path_factory.mktemp("failing")
    system = (SystemBuilder("failing", stop_time=20.0, base_step=0.005)
              .add("lag", test_fmus["Lag"], parameters={"tau": 0.1})
              .add("faulty", test_fmus["Faulty"], parameters={"mode": 3, "fail_at": 6.2})
              .connect("lag.y", "faulty.u").build())
    system.component("lag").parameters["u"] = 1.0
    ssp = export_system(system, root / "failing.ssp")
    folders = {}
    for name in FORMATS:
        folders[name] = root / name
        done = cli("run", ssp, "--out", folders[name], "--quiet", "--format", name, cwd=root)
        assert done.returncode == 1 and "failed" in done.stderr, done.stderr
    return folders


def test_a_run_that_fails_keeps_every_row_up_to_the_failure_in_a_valid_file(failing_runs):
    expected = csv_columns(failing_runs["csv"] / "results.csv")
    info = json.loads((failing_runs["csv"] / "run.json").read_text())
    assert info["status"] == "failed" and expected["time"][-1] == info["end_time"] < 6.3
    assert len(expected["time"]) % BLOCK_ROWS  # a part block: written at the failure
    got = parquet_columns(failing_runs["parquet"] / "results.parquet")
    assert all(same_bits(got[name], expected[name]) for name in expected)
    mat = DyMat.DyMatFile(str(failing_runs["mat"] / "results.mat"))
    assert same_bits(mat.abscissa(2, valuesOnly=True), expected["time"])
    assert all(same_bits(mat.data(name), expected[name]) for name in expected if name != "time")
    assert same_bits(scipy_io.loadmat(str(failing_runs["mat"] / "results.mat"))["data_1"],
                     [[0.0, expected["time"][-1]]])
    for name in ("parquet", "mat"):
        assert json.loads((failing_runs[name] / "run.json").read_text())["end_time"] == info["end_time"]


@pytest.mark.parametrize("results_format", ["parquet", "mat"])
def test_a_full_disk_leaves_a_readable_file_of_whole_blocks(test_fmus, tmpfs, tmp_path, results_format):
    ssp = lag_ssp(test_fmus["Lag"], tmp_path / "big.ssp", name="big", stop=1000.0, base_step=0.001)
    out = tmpfs / "out"
    done = cli("run", ssp, "--out", out, "--format", results_format, "--no-report", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    path = out / FILES[results_format]
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "disk is full" in done.stderr and str(path) in done.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and "disk is full" in info["error"]
    if results_format == "parquet":
        time_ = pq.read_table(path).column("time").to_numpy()
    else:
        time_ = DyMat.DyMatFile(str(path)).abscissa(2, valuesOnly=True)
    assert len(time_) >= BLOCK_ROWS and len(time_) % BLOCK_ROWS == 0
    assert same_bits(time_, np.arange(len(time_)) / 1000)  # t_k = k·h, exactly as the master computes it
    assert f"every row up to t = {float(time_[-1])!r} s" in info["error"]


def test_a_killed_mat_run_leaves_every_whole_block_readable(test_fmus, tmp_path):
    long_ssp = lag_ssp(test_fmus["Lag"], tmp_path / "long.ssp", name="long", stop=1e6)
    out = tmp_path / "out"
    path = out / "results.mat"
    child = subprocess.Popen(cli_command("run", long_ssp, "--out", out, "--quiet", "--format", "mat"), cwd=tmp_path,
                             env=cli_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not (path.exists() and path.stat().st_size > 3 * BLOCK_ROWS * 3 * 8):
            assert child.poll() is None and time.monotonic() < deadline, child.stderr.read()
            time.sleep(0.05)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    series = load_series(out)  # as OpenModelica's reader: the rows the header counts
    rows = len(series["time"])
    assert rows >= 2 * BLOCK_ROWS and rows % BLOCK_ROWS == 0
    assert same_bits(series["time"], np.arange(rows) / 100)


# -- OpenModelica's own reader ---------------------------------------------------------------------------------------

OMS_COMPARE = """
import json, sys
from OMSimulator import Capi
job = json.load(sys.stdin)
same = {name: Capi.compareSimulationResults(job["csv"], job["mat"], name, name, 0.0, 0.0) for name in job["names"]}
control = Capi.compareSimulationResults(job["csv"], job["mat"], job["names"][0], job["names"][-1], 0.0, 0.0)
print("RESULT " + json.dumps({"same": same, "control": control}), flush=True)
"""


def test_openmodelicas_reader_finds_the_csv_values_in_the_mat_file(runs):
    """OMSimulator's result reader (OpenModelica's MatReader) compares every series of the .mat with the CSV,
    tolerances 0; two different series are told apart (the comparison can fail). Where OMSIMULATOR_HOME is set."""
    import os

    home = os.environ.get("OMSIMULATOR_HOME")
    package = Path(home or "-") / "lib" / "x86_64-linux-gnu"
    if not home or not (package / "OMSimulator" / "__init__.py").is_file():
        pytest.skip("OMSimulator not configured: set OMSIMULATOR_HOME to its install prefix (docs/INTEROP.md, 3)")
    names = [c["name"] for c in json.loads((runs["mat"] / "run.json").read_text())["columns"][1:]]
    job = {"csv": str(runs["csv"] / "results.csv"), "mat": str(runs["mat"] / "results.mat"), "names": names}
    env = {**os.environ, "PYTHONPATH": str(package)}
    env.pop("LD_PRELOAD", None)
    done = subprocess.run([sys.executable, "-c", OMS_COMPARE], input=json.dumps(job), env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    (line,) = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]  # OMSimulator logs too
    result = json.loads(line[len("RESULT "):])
    assert result["same"] == {name: 1 for name in names} and result["control"] == 0


# -- long tables and compare ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("results_format", FORMATS)
def test_a_long_table_of_any_format_is_read_column_by_column_bit_for_bit(results_format, tmp_path, monkeypatch):
    """Above LAZY_ROWS rows load_series streams the file (CHUNK_ROWS rows or a row group at a time) into its
    column store; extreme exponents, -0.0 and the smallest subnormal come back as written."""
    from orchestrator.results import read as results
    from orchestrator.observer.result_formats import results_observer

    monkeypatch.setattr(results, "LAZY_ROWS", 3_000)
    monkeypatch.setattr(results, "CHUNK_ROWS", 700)
    rng = np.random.default_rng(14)
    data = rng.standard_normal((7_500, 6)) * 10.0 ** rng.integers(-300, 300, (7_500, 6))
    data[:, 0] = np.arange(len(data)) / 200
    data[5, 3], data[7, 4] = -0.0, 5e-324
    columns = [{"name": "time", "unit": "s", "description": "simulation time", "fmu": None}] + [
        {"name": f"inst.c,{k}", "unit": "m", "description": f"column {k}", "fmu": "x.fmu"} for k in range(1, 6)]
    path = tmp_path / FILES[results_format]
    observer = results_observer(results_format, path, columns, "long", 0.0)
    observer.start([c["name"] for c in columns], [])
    for first in range(0, len(data), 900):  # blocks as a run hands them over
        observer.observe_rows(data[first:first + 900])
    observer.finish()
    series = load_series(tmp_path)
    assert isinstance(series, results.ColumnSeries) and list(series) == [c["name"] for c in columns]
    for index, name in enumerate(series):
        assert same_bits(series[name], data[:, index]), name


def test_compare_sets_folders_of_different_formats_side_by_side(ledges_runs, tmp_path):
    done = cli("compare", ledges_runs["parquet"], ledges_runs["mat"], ledges_runs["csv"], "--out", tmp_path / "cmp",
               cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "cmp" / "report.html").read_text(encoding="utf-8").endswith("</html>\n")


@pytest.mark.parametrize("damage, words", [
    (lambda f: (f / "results.mat").write_bytes(b"not a mat file"), ["results.mat", "not a results table"]),
    (lambda f: (f / "results.mat").write_bytes((f / "results.mat").read_bytes()[:-100]),
     ["results.mat", "fewer bytes than its header"]),
    (lambda f: (f / "results.mat").unlink(), ["results.csv", "is missing", "results.mat"]),
])
def test_a_damaged_mat_file_is_one_line_naming_it(chain_runs, tmp_path, damage, words):
    import shutil

    from hardening_support import refused

    broken = tmp_path / "broken"
    shutil.copytree(chain_runs["mat"], broken)
    damage(broken)
    refused(cli("compare", chain_runs["csv"], broken, "--out", tmp_path / "cmp", cwd=tmp_path), broken, *words)


def test_a_parquet_file_without_its_footer_is_one_line_naming_it(chain_runs, tmp_path):
    import shutil

    from hardening_support import refused

    broken = tmp_path / "broken"
    shutil.copytree(chain_runs["parquet"], broken)
    (broken / "results.parquet").write_bytes((broken / "results.parquet").read_bytes()[:5000])  # a killed run's
    refused(cli("compare", chain_runs["csv"], broken, "--out", tmp_path / "cmp", cwd=tmp_path), broken,
            "results.parquet", "not a results table")
