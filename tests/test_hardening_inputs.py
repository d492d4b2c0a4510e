"""Issue 13, inputs refused before anything runs (exit 2, one line each naming the file and element), and names
that break files: real crafted SSDs, FMUs and results folders through the CLI.

7. stop time and steps; 8. ``--param``; 9. ``check`` loads every FMU (and ``run`` never crashes);
10. names with commas, quotes, HTML, dots, line breaks and non-ASCII; 11. ``describe``, ``compare``, ``export``.
"""

import csv
import io
import json
import zipfile
from pathlib import Path

import pytest
from pythonfmu.builder import FmuBuilder

from hardening_support import cli, edit_text, lag_folder, lag_ssp, refused, remake_zip
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system

SOURCES = Path(__file__).resolve().parent / "fmu_sources"


@pytest.fixture(scope="module")
def lags(test_fmus, tmp_path_factory):
    return lag_ssp(test_fmus["Lag"], tmp_path_factory.mktemp("lags") / "lags.ssp")


def no_temporary_paths(text):
    assert "orchestrator_ssp_" not in text and "orchestrator_fmu_" not in text and "orchestrator_probe_" not in text


# -- 7. stop time and steps -----------------------------------------------------------------------------------

@pytest.mark.parametrize("value, words", [("nan", "not a finite number"), ("inf", "not a finite number"),
                                          ("-inf", "not a finite number"), ("-1", "not after the start time"),
                                          ("0", "not after the start time"),
                                          ("0.123", "not a whole number (it is not rounded); give 0.12 or 0.13")])
def test_a_bad_stop_time_option_is_refused(lags, tmp_path, value, words):
    line = refused(cli("run", lags, f"--stop-time={value}", "--out", tmp_path / "out", cwd=tmp_path), "--stop-time",
                   words)
    assert line.startswith("--stop-time: ")
    assert not (tmp_path / "out").exists()


def test_a_stop_time_off_the_grid_by_decimal_rounding_only_is_accepted(lags, tmp_path):
    done = cli("run", lags, "--stop-time", repr(0.1 + 0.2), "--out", tmp_path / "out", "--no-report", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "out" / "run.json").read_text())["base_steps"] == 30


@pytest.mark.parametrize("old, new, words", [
    ('stopTime="0.2"', 'stopTime="0.205"', ["ssd:DefaultExperiment", "stopTime", "not a whole number", "0.2 or 0.21"]),
    ('baseStepSize="0.01"', 'baseStepSize="1e-10"', ["osp:FixedStepAlgorithm", "base steps, more than"]),
    ('startTime="0.0" stopTime="0.2"', 'startTime="1e17" stopTime="100000000000000016"',
     ["osp:FixedStepAlgorithm", "does not advance time at t = 1e+17 s"]),
    ('stopTime="0.2"', 'stopTime="NaN"', ["ssd:DefaultExperiment", "not a finite number"]),
])
def test_bad_times_in_the_ssd_are_refused_by_check_and_run(test_fmus, tmp_path, old, new, words):
    ssd = lag_folder(test_fmus["Lag"], tmp_path / "system")
    edit_text(ssd, old, new)
    for command in (["check", ssd], ["run", ssd, "--out", tmp_path / "out"]):
        refused(cli(*command, cwd=tmp_path), ssd, *words)
    assert not (tmp_path / "out").exists()


# -- 8. --param ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("param, words", [
    ("first.y=2", ["(resources/Lag.fmu): --param first.y:", "causality output", "not a parameter", "tau"]),
    ("first.u=2", ["--param first.u:", "causality input", "not a parameter"]),
    ("first.taux=2", ["--param first.taux:", "no variable 'taux' (did you mean 'tau'?)"]),
    ("firts.tau=2", ["--param firts.tau:", "no instance 'firts'", "did you mean 'first'?"]),
    ("first.tau=abc", ["--param first.tau:", "'abc' is not a Real value"]),
    ("first.tau=nan", ["--param first.tau:", "not a finite number"]),
])
def test_a_param_that_is_not_a_settable_parameter_is_refused(lags, tmp_path, param, words):
    line = refused(cli("run", lags, "--param", param, "--out", tmp_path / "out", cwd=tmp_path), str(lags), *words)
    no_temporary_paths(line)
    assert not (tmp_path / "out").exists()


def test_every_bad_param_is_reported_at_once(lags, tmp_path):
    done = cli("run", lags, "--param", "first.y=1", "--param", "second.tauu=1", "--out", tmp_path / "o",
               cwd=tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 2
    no_temporary_paths(done.stderr)


# -- 9. check loads every FMU; run never crashes ---------------------------------------------------------------

def _broken(lag, folder, kind):
    edits = {
        "no_linux_binary": lambda n, d: None if n.startswith("binaries/linux64/") else d,
        "wrong_model_identifier": lambda n, d: d.replace(b'modelIdentifier="Lag"', b'modelIdentifier="Lagg"')
        if n == "modelDescription.xml" else d,
        "corrupt_library": lambda n, d: d[:4096] + b"\0" * (len(d) - 4096) if n.endswith(".so") else d,
        "missing_slave_script": lambda n, d: None if n == "resources/seavis_test_lag.py" else d,
        "broken_slave_script": lambda n, d: b"this is not python(\n" if n == "resources/seavis_test_lag.py" else d,
    }
    return remake_zip(lag, Path(folder) / f"{kind}.fmu", edits[kind])


@pytest.mark.parametrize("kind, words", [
    ("no_linux_binary", ["binaries/linux64", "no binary for this platform", "win64"]),
    ("wrong_model_identifier", ["modelIdentifier", "'Lagg'", "binaries/linux64/Lag.so"]),
    ("corrupt_library", ["first", "crashed (SIGSEGV)"]),
    ("missing_slave_script", ["first", "crashed (SIGSEGV)"]),
    ("broken_slave_script", ["first", "cannot be instantiated", "SyntaxError", "resources/seavis_test_lag.py"]),
])
def test_an_fmu_that_cannot_be_instantiated_fails_check_and_run_cleanly(test_fmus, tmp_path, kind, words):
    fmu = _broken(test_fmus["Lag"], tmp_path, kind)
    system = SystemBuilder("broken", stop_time=0.1, base_step=0.01).add("first", fmu).build()
    ssp = export_system(system, tmp_path / "broken.ssp")  # valid on paper: the model description is fine
    for command in (["check", ssp], ["run", ssp, "--out", tmp_path / "out"]):
        line = refused(cli(*command, cwd=tmp_path), f"{ssp} (resources/{kind}.fmu)", *words)
        no_temporary_paths(line)
    assert not (tmp_path / "out").exists()


def test_check_of_a_sound_system_still_passes(lags, tmp_path):
    done = cli("check", lags, cwd=tmp_path)
    assert done.returncode == 0 and "is valid" in done.stdout, done.stderr


# -- 10. names that break files ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def odd_names(tmp_path_factory):
    folder = tmp_path_factory.mktemp("odd")
    fmu = Path(FmuBuilder.build_FMU(SOURCES / "seavis_test_oddnames.py", dest=folder / "OddNames.fmu"))
    system = (SystemBuilder("odd <names> & ünïcode, \"quoted\"", stop_time=0.05, base_step=0.01)
              .add("größe-1", fmu).add("b", fmu).connect("größe-1.a,b", "b.u, v").build())
    return export_system(system, folder / "odd.ssp")


def test_hostile_output_names_are_written_correctly_everywhere(odd_names, tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("oddnames_source", SOURCES / "seavis_test_oddnames.py")
    source = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(source)
    NAMES = source.NAMES  # noqa: N806 - the FMU's own list of output names

    done = cli("run", odd_names, "--out", tmp_path / "out", "--quiet", cwd=tmp_path)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    out = tmp_path / "out"
    with open(out / "results.csv", encoding="utf-8", newline="") as handle:
        table = list(csv.reader(handle))
    shown = [" ".join(name.split()) for name in NAMES]  # XML attribute normalisation turns the line break into a space
    assert table[0] == ["time"] + [f"{i}.{n}" for i in ("größe-1", "b") for n in shown]
    rows = [[float(v) for v in row] for row in table[1:]]
    assert len(rows) == 6 and all(len(row) == 1 + 2 * len(NAMES) for row in rows)
    for row in rows[2:]:  # b's input is größe-1's first output (time) one step late: k * u + t
        t = row[0]
        assert row[1:1 + len(NAMES)] == pytest.approx([t] * len(NAMES))
        assert row[1 + len(NAMES):] == pytest.approx([k * (t - 0.01) + t for k in range(1, len(NAMES) + 1)])
    info = json.loads((out / "run.json").read_text(encoding="utf-8"))
    assert [c["name"] for c in info["columns"]] == table[0]
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "<b>bold</b>" not in page and "&lt;b&gt;bold&lt;/b&gt;&amp;amp;" in page
    assert "odd &lt;names&gt; &amp; ünïcode" in page and "Outputs of größe-1" in page


@pytest.mark.parametrize("old, new, words", [
    ('name="first"', 'name="fir.st"', ["ssd:Component 'fir.st'", "instance names are letters, digits"]),
    ('name="first"', 'name="a=b"', ["ssd:Component 'a=b'", "instance names"]),
    ('name="first"', 'name="two&#10;lines"', ["instance names"]),
    ('<ssd:Connector name="y" kind="output">', '<ssd:Connector name="y&#10;" kind="output">',
     ["ssd:Connector", "connector names hold no control characters"]),
])
def test_names_that_cannot_be_told_apart_again_are_refused_with_the_rule(test_fmus, tmp_path, old, new, words):
    ssd = lag_folder(test_fmus["Lag"], tmp_path / "system")
    text = ssd.read_text(encoding="utf-8").replace(old, new, 1)
    if old == 'name="first"':
        text = text.replace('startElement="first"', f'startElement="{new[6:-1]}"')
    ssd.write_text(text, encoding="utf-8")
    done = cli("check", ssd, cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert any(all(w in line for w in words) for line in done.stderr.splitlines()), done.stderr


# -- 11. describe, compare, export -------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["not_a_zip", "entity_attack", "no_model_description", "truncated"])
def test_describe_of_a_hostile_fmu_is_exit_2_in_one_line(test_fmus, tmp_path, kind):
    fmu = tmp_path / f"{kind}.fmu"
    lag = test_fmus["Lag"]
    if kind == "not_a_zip":
        fmu.write_bytes(b"MZ this is no zip" * 100)
    elif kind == "entity_attack":
        remake_zip(lag, fmu, lambda n, d: d.replace(b"<fmiModelDescription", b'<!DOCTYPE x [<!ENTITY a "aaaa">]>'
                                                    b"<fmiModelDescription", 1) if n == "modelDescription.xml" else d)
    elif kind == "no_model_description":
        remake_zip(lag, fmu, lambda n, d: None if n == "modelDescription.xml" else d)
    else:
        fmu.write_bytes(Path(lag).read_bytes()[:5000])
    refused(cli("describe", fmu, cwd=tmp_path), fmu)
    assert cli("describe", lag, cwd=tmp_path).returncode == 0


@pytest.fixture(scope="module")
def two_runs(lags, tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for name in ("a", "b"):
        assert cli("run", lags, "--out", root / name, "--quiet", cwd=root).returncode == 0
    return root


@pytest.mark.parametrize("damage, words", [
    (lambda f: (f / "results.csv").unlink(), ["results.csv", "is missing"]),
    (lambda f: (f / "results.csv").write_bytes(b"\xff\xfe\x00garbage,\n1,2,3\n\x00"), ["results.csv"]),
    (lambda f: (f / "results.csv").write_text("time,x\n0.0,abc\n"), ["results.csv", "not a results table"]),
    (lambda f: (f / "results.csv").write_text("x,time\n1,2\n"), ["results.csv", "does not start with 'time'"]),
    (lambda f: (f / "run.json").write_text("{broken"), ["run.json", "cannot be read as JSON"]),
    (lambda f: (f / "run.json").write_text("[1, 2]"), ["run.json", "not a JSON object"]),
    (lambda f: (f / "metrics.json").write_text("{" * 100000), ["metrics.json", "cannot be read as JSON"]),
])
def test_compare_of_a_damaged_results_folder_is_exit_2_naming_the_file(two_runs, tmp_path, damage, words):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(two_runs / "a", broken)
    damage(broken)
    refused(cli("compare", two_runs / "b", broken, "--out", tmp_path / "cmp", cwd=tmp_path), broken, *words)
    assert not (tmp_path / "cmp").exists()


def test_compare_never_writes_over_a_compared_folders_report(two_runs, tmp_path):
    b = two_runs / "b"
    before = (b / "report.html").read_bytes()
    refused(cli("compare", two_runs / "a", b, "--out", b, cwd=tmp_path), "--out", "its own report")
    refused(cli("compare", two_runs / "a", b, "--out", str(b) + "/", "--overwrite", cwd=tmp_path), "its own report")
    assert (b / "report.html").read_bytes() == before
    out = tmp_path / "cmp"
    assert cli("compare", two_runs / "a", b, "--out", out, cwd=tmp_path).returncode == 0
    refused(cli("compare", two_runs / "a", b, "--out", out, cwd=tmp_path), "--overwrite")
    assert cli("compare", two_runs / "a", b, "--out", out, "--overwrite", cwd=tmp_path).returncode == 0
    refused(cli("compare", two_runs / "a", b, "--out", b / "report.html" / "x", cwd=tmp_path), "under the file")


@pytest.mark.parametrize("where", ["proc", "folder", "under_file"])
def test_export_to_a_place_that_cannot_be_written_is_exit_2(test_fmus, tmp_path, where):
    user = tmp_path / "user_system.py"
    lag = str(test_fmus["Lag"])
    user.write_text("from orchestrator.ssp.builder import SystemBuilder\n\n\ndef system():\n"
                    f"    return SystemBuilder('mine', stop_time=1.0, base_step=0.01).add('a', {lag!r})\n")
    (tmp_path / "afile").write_text("x")
    (tmp_path / "folder.ssp").mkdir()
    out = {"proc": "/proc/self/x.ssp", "folder": tmp_path / "folder.ssp", "under_file": tmp_path / "afile" / "x.ssp"}
    refused(cli("export", f"{user}:system", "--out", out[where], cwd=tmp_path), "--out", out[where])
    assert cli("export", f"{user}:system", "--out", tmp_path / "ok.ssp", cwd=tmp_path).returncode == 0
    assert zipfile.is_zipfile(tmp_path / "ok.ssp")


def test_csv_header_quoting_round_trips_with_the_csv_module():
    from orchestrator.observer.observers import csv_header

    names = ["time", "a,b", 'q"q', "x\ny", "plain", "ü"]
    assert next(csv.reader(io.StringIO(csv_header(names)))) == names
    assert csv_header(["time", "a.b", "c_d"]) == "time,a.b,c_d\n"  # plain names: as before, byte for byte


def test_a_step_loop_variable_of_another_value_is_refused_in_one_line_before_anything_is_written(
        lags, tmp_path, monkeypatch):
    monkeypatch.setenv("ORCHESTRATOR_STEP_LOOP", "pyhton")
    line = refused(cli("run", lags, "--out", tmp_path / "out", cwd=tmp_path), "ORCHESTRATOR_STEP_LOOP", "'pyhton'")
    assert line == ("os.environ: ORCHESTRATOR_STEP_LOOP: 'pyhton' is neither 'native' nor 'python'; unset it, or set "
                    "it to 'python' for the Python loop")
    assert not (tmp_path / "out").exists()
