"""Integer and Boolean connections end to end: a counter and a gate that talk in all three FMI types.

``Counter`` (tests/fmu_sources/seavis_test_counter.py) counts in an Integer,
says in a Boolean whether the count is odd and gives a Real level; ``Gate``
(seavis_test_gate.py) reads them and answers, among others, with a Boolean
``overflow`` fed back into the counter's ``reset``. So every type crosses a
connection, both ways, and changes the results. The system, written as an SSP,
is checked, run by every loop of our master (the C loop, the compiled Python
step, the plain reference loop, two processes), recorded in every format, and
run by FMPy (a plain fmpy loop) and by libcosim, with the same numbers.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pythonfmu.builder import FmuBuilder

from orchestrator.observer import matv4
from orchestrator.algorithm import native_loop
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.run.execution import Execution
from orchestrator.cli.export import export_system
from orchestrator.observer.observers import CsvObserver
from orchestrator.algorithm.reference import ReferenceAlgorithm
from orchestrator.results.read import load_series
from orchestrator.ssp import read_system

ROOT = Path(__file__).resolve().parents[1]
TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"

#: increment 1, limit 3: the count runs 1, 2, 3, 4, is reset twice (overflow seen at 3 and 4), and so on.
EXPECTED_CSV_HEAD = """\
time,counter.level,counter.count,counter.odd,gate.signed,gate.seen_count,gate.seen_flag,gate.doubled,gate.overflow
0.0,0.0,0,0,0.0,0.0,0.0,0,0
0.005,0.5,1,1,-0.0,0.0,0.0,0,0
0.01,1.0,2,0,0.5,1.0,1.0,2,0
0.015,1.5,3,1,-1.0,2.0,0.0,4,0
0.02,2.0,4,0,1.5,3.0,1.0,6,1
0.025,0.0,0,0,-2.0,4.0,0.0,8,1
0.03,0.0,0,0,-0.0,0.0,0.0,0,0
0.035,0.5,1,1,-0.0,0.0,0.0,0,0
"""
COLUMNS = EXPECTED_CSV_HEAD.splitlines()[0].split(",")
KINDS = {"counter.count": "Integer", "gate.doubled": "Integer", "counter.odd": "Boolean", "gate.overflow": "Boolean"}


@pytest.fixture(scope="module")
def counting(tmp_path_factory):
    """``(archive, Counter.fmu, Gate.fmu)``: the counting system as an SSP, 3 s at 200 Hz."""
    folder = tmp_path_factory.mktemp("counting")
    counter = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_counter.py", dest=folder / "Counter.fmu")
    gate = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_gate.py", dest=folder / "Gate.fmu")
    system = (SystemBuilder("counting", stop_time=3.0, base_step=0.005)
              .add("counter", counter, parameters={"increment": 1})
              .add("gate", gate, parameters={"limit": 3, "invert": False})
              .connect("counter.count", "gate.count_in").connect("counter.odd", "gate.flag_in")
              .connect("counter.level", "gate.level_in").connect("gate.overflow", "counter.reset").build())
    return export_system(system, folder / "counting.ssp"), Path(counter), Path(gate)


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def csv_bytes(system, tmp_path, name, **options):
    execution = Execution(system, **options)
    path = tmp_path / f"{name}.csv"
    execution.add_observer(CsvObserver(path))
    outcome = execution.run()
    assert outcome.ok, outcome.error
    return path.read_bytes()


def test_check_and_run_give_the_counting_results(counting, tmp_path):
    archive = counting[0]
    checked = cli("check", archive)
    assert checked.returncode == 0, checked.stderr
    assert "is valid (2 components, 4 connections)" in checked.stdout
    done = cli("run", archive, "--out", tmp_path / "run", "--quiet")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "run" / "results.csv").read_text()
    assert text.startswith(EXPECTED_CSV_HEAD)
    assert len(text.splitlines()) == 602
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["status"] == "completed" and [c["name"] for c in info["columns"]] == COLUMNS
    report = (tmp_path / "run" / "report.html").read_text()
    assert all(name in report for name in ("counter.count", "counter.odd", "gate.doubled", "gate.overflow"))


def test_every_loop_and_two_processes_give_the_same_bytes(counting, tmp_path):
    system = read_system(counting[0], work_dir=tmp_path / "unpacked")
    native = csv_bytes(system, tmp_path, "native", step_loop=native_loop.NATIVE)
    assert native.decode().startswith(EXPECTED_CSV_HEAD)
    assert csv_bytes(system, tmp_path, "python", step_loop=native_loop.PYTHON) == native
    assert csv_bytes(system, tmp_path, "reference", algorithm=ReferenceAlgorithm) == native
    done = cli("run", counting[0], "--processes", 2, "--out", tmp_path / "split", "--no-report", "--quiet")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "split" / "results.csv").read_bytes() == native
    split = json.loads((tmp_path / "split" / "run.json").read_text())["master"]
    assert split["processes"] == 2 and sorted(split["instances_by_process"]) == [["counter"], ["gate"]]


def test_parquet_and_mat_hold_the_same_values_with_their_types(counting, tmp_path):
    import pyarrow.parquet as pq

    for results_format in ("csv", "parquet", "mat"):
        done = cli("run", counting[0], "--stop-time", 0.2, "--format", results_format, "--out",
                   tmp_path / results_format, "--no-report", "--quiet")
        assert done.returncode == 0, done.stderr
    expected = load_series(tmp_path / "csv" / "results.csv")
    table = pq.read_table(tmp_path / "parquet" / "results.parquet")
    assert table.column_names == COLUMNS
    types = {name: str(table.schema.field(name).type) for name in COLUMNS}
    assert types == {name: {"Integer": "int32", "Boolean": "bool"}.get(KINDS.get(name), "double") for name in COLUMNS}
    assert table.column("counter.count").to_pylist()[:6] == [0, 1, 2, 3, 4, 0]
    assert table.column("gate.overflow").to_pylist()[:7] == [False] * 4 + [True, True, False]
    for name in COLUMNS:
        assert np.array(table.column(name).to_pylist(), dtype=float).tobytes() == expected[name].tobytes(), name
    # MAT v4 as OpenModelica writes it: every variable a double in data_2 (a Boolean 0 or 1).
    path = tmp_path / "mat" / "results.mat"
    layout = matv4.read_layout(path)
    assert layout["names"] == COLUMNS
    rows = matv4.read_rows(path, layout, 0, 41)
    for index, name in enumerate(COLUMNS):
        assert rows[:, index].tobytes() == expected[name].tobytes(), name
    assert set(rows[:, COLUMNS.index("counter.odd")]) == {0.0, 1.0}


def fmpy_loop(counter_fmu, gate_fmu, steps, h=0.005):
    """The counting system stepped by a plain fmpy loop: each tick's inputs from the previous tick's outputs."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    def instance(path, name):
        description = read_model_description(str(path))
        fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                        modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        return fmu, {v.name: v.valueReference for v in description.modelVariables}

    counter, cv = instance(counter_fmu, "counter")
    gate, gv = instance(gate_fmu, "gate")
    counter.setInteger([cv["increment"]], [1])
    gate.setInteger([gv["limit"]], [3])
    gate.setBoolean([gv["invert"]], [False])

    def outputs():
        level, = counter.getReal([cv["level"]])
        count, = counter.getInteger([cv["count"]])
        odd, = counter.getBoolean([cv["odd"]])
        signed, seen_count, seen_flag = gate.getReal([gv["signed"], gv["seen_count"], gv["seen_flag"]])
        doubled, = gate.getInteger([gv["doubled"]])
        overflow, = gate.getBoolean([gv["overflow"]])
        return [level, count, odd, signed, seen_count, seen_flag, doubled, overflow]

    def feed(values):
        level, count, odd, _, _, _, _, overflow = values
        counter.setBoolean([cv["reset"]], [bool(overflow)])
        gate.setInteger([gv["count_in"]], [int(count)])
        gate.setBoolean([gv["flag_in"]], [bool(odd)])
        gate.setReal([gv["level_in"]], [level])

    rows = []
    try:
        for fmu in (counter, gate):
            fmu.setupExperiment(startTime=0.0, stopTime=steps * h)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        values = outputs()
        rows.append([0.0] + values)
        for k in range(steps):
            feed(values)
            t, t1 = k * 5 / 1000, (k + 1) * 5 / 1000
            for fmu in (counter, gate):
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=t1 - t)
            values = outputs()
            rows.append([t1] + values)
    finally:
        for fmu in (counter, gate):
            fmu.terminate()
            fmu.fmi2FreeInstance(fmu.component)
    return np.array(rows, dtype=float)


def test_fmpy_gives_the_same_results(counting, tmp_path):
    archive, counter_fmu, gate_fmu = counting
    done = cli("run", archive, "--out", tmp_path / "ours", "--no-report", "--quiet")
    assert done.returncode == 0, done.stderr
    ours = load_series(tmp_path / "ours" / "results.csv")
    theirs = fmpy_loop(counter_fmu, gate_fmu, 600)
    for index, name in enumerate(COLUMNS):
        assert theirs[:, index].tobytes() == ours[name].tobytes(), name


def test_libcosim_gives_the_same_results(counting, tmp_path):
    pytest.importorskip("libcosimpy")
    from interop import run_libcosim_isolated

    archive = counting[0]
    done = cli("run", archive, "--out", tmp_path / "ours", "--no-report", "--quiet")
    assert done.returncode == 0, done.stderr
    ours = load_series(tmp_path / "ours" / "results.csv")
    theirs = run_libcosim_isolated(archive, tmp_path / "libcosim").series
    # libcosim's runs are read through its Real outputs: the gate's Reals repeat what it was given.
    reals = ["counter.level", "gate.signed", "gate.seen_count", "gate.seen_flag"]
    assert sorted(name for name in theirs if name != "time") == sorted(reals)
    assert theirs["time"].tolist() == ours["time"].tolist()
    for name in reals:
        assert theirs[name].tolist() == ours[name].tolist(), name
    assert 0 < ours["gate.seen_flag"].sum() < len(ours["time"])  # the Boolean does change


def with_string_connection(archive, path):
    """A copy of ``archive`` whose SSD also connects the counter's String output to the gate's String input
    (our exporter refuses to write one)."""
    import zipfile

    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(path, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b"</ssd:Connections>", b'<ssd:Connection startElement="counter" '
                                    b'startConnector="label" endElement="gate" endConnector="label_in"/>'
                                    b"</ssd:Connections>")
            target.writestr(item, data)
    return path


def test_a_string_connection_is_refused_in_one_line_naming_it(counting, tmp_path):
    archive = with_string_connection(counting[0], tmp_path / "labels.ssp")
    for command in ("check", "run"):
        done = cli(command, archive, "--out", tmp_path / "out") if command == "run" else cli(command, archive)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert lines == [f"{archive} (SystemStructure.ssd): ssd:Connection counter.label -> gate.label_in "
                         "(line 76): connects String connectors, "
                         "which this master does not exchange; remove the connection or set the value as a "
                         "parameter"]
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_string_connection_in_python_is_refused_before_any_instance_exists(counting):
    from orchestrator.errors import InputError
    from orchestrator.model.system import Connection

    system = read_system(counting[0])
    system.connections.append(Connection("counter", "label", "gate", "label_in"))
    with pytest.raises(InputError) as raised:
        Execution(system)
    assert [str(p) for p in raised.value.problems] == [
        f"{counting[0]}: connection counter.label -> gate.label_in: connects String variables, which this master "
        "does not exchange; remove the connection or set the value as a parameter"]


def test_a_campaign_sweeps_integer_and_boolean_parameters(counting, tmp_path):
    from orchestrator.campaign import Campaign, label_systems, parse_grid, run_campaign

    system = read_system(counting[0], work_dir=tmp_path / "unpacked")
    grid = parse_grid(["counter.increment=1,2", "gate.invert=true,false"])
    result = run_campaign(Campaign(label_systems([system]), grid=grid, stop_time=0.1), tmp_path / "campaign",
                          workers=0, keep_results=True, progress=False)
    assert result.ran == 4 and not result.failed
    runs = {case: load_series(tmp_path / "campaign" / "runs" / case / "results.csv")
            for case in ("0000", "0001", "0002", "0003")}
    # Case order: increment 1 (inverted, not inverted), then increment 2.
    assert runs["0000"]["counter.count"][:4].tolist() == [0, 1, 2, 3]
    assert runs["0002"]["counter.count"][:5].tolist() == [0, 2, 4, 6, 0]  # the gate saw 4 >= 3 at tick 2
    assert runs["0000"]["gate.seen_flag"][:4].tolist() == [0.0, 1.0, 0.0, 1.0]  # inverted
    assert runs["0001"]["gate.seen_flag"][:4].tolist() == [0.0, 0.0, 1.0, 0.0]


@pytest.mark.parametrize("grid, words", [
    ("counter.increment=1,1.5", "--grid: counter.increment: value 1.5: expected a whole number from -2147483648 to "
                                "2147483647"),
    ("counter.increment=1,3e9", "--grid: counter.increment: value 3000000000.0: expected a whole number from "
                                "-2147483648 to 2147483647"),
    ("gate.invert=true,maybe", "--grid: gate.invert: value 'maybe': expected true or false (or 1 or 0)"),
])
def test_a_campaign_refuses_values_that_do_not_fit_the_type(counting, tmp_path, grid, words):
    from orchestrator.campaign import Campaign, label_systems, parse_grid
    from orchestrator.errors import InputError

    system = read_system(counting[0], work_dir=tmp_path / "unpacked")
    with pytest.raises(InputError) as raised:
        Campaign(label_systems([system]), grid=parse_grid([grid])).check()
    assert [str(problem) for problem in raised.value.problems] == [words]


def live_counters():
    """Counter instances alive in this process (the slave module pythonfmu runs here; cycles collected first)."""
    import gc

    gc.collect()
    return sys.modules["seavis_test_counter"].Counter.live


def test_every_instance_is_freed_whatever_stops_the_set_up_or_the_run(counting, tmp_path):
    from orchestrator.errors import InputError
    from orchestrator.model.system import Connection

    system = read_system(counting[0], work_dir=tmp_path / "unpacked")
    assert Execution(system).run().ok
    before = live_counters()  # the run's instance is freed (later ones are counted against this)
    # The counter's FMU refuses a value the rules refuse, after both instances exist.
    system.component("counter").parameters["increment"] = 1.5
    with pytest.raises(InputError, match="cannot set Integer to 1.5: it is not a whole number"):
        Execution(system)
    assert live_counters() == before
    # A connection to a variable the gate does not have: found when the gate is made, the counter exists.
    system.component("counter").parameters["increment"] = 1
    system.connections.append(Connection("counter", "level", "gate", "no_such_input"))
    with pytest.raises(InputError, match="the FMU has no variable 'no_such_input'"):
        Execution(system)
    assert live_counters() == before
    system.connections.pop()
    # A run that fails (Ctrl-C while stepping) frees them too.
    execution = Execution(system)
    assert live_counters() == before + 1
    execution.stop_reason = "stopped by the test"
    assert execution.run().status == "interrupted"
    assert live_counters() == before


@pytest.mark.parametrize("owners", [None, [0, 1], [1, 0]], ids=["one process", "counter here", "counter there"])
def test_a_failed_fmi2GetInteger_ends_every_loop_alike_with_the_rows_kept(counting, tmp_path, monkeypatch, owners):
    from orchestrator.algorithm import process_split
    from orchestrator.observer.observers import MemoryObserver

    system = read_system(counting[0], work_dir=tmp_path / "unpacked")
    system.component("counter").parameters["fail_reading_at"] = 2  # count 1, 2, 3 with increment 1
    system.component("gate").parameters["limit"] = 10 ** 6  # no reset: the count is the step number
    runs = {}
    loops = {"native": {"step_loop": native_loop.NATIVE}, "python": {"step_loop": native_loop.PYTHON},
             "reference": {"algorithm": ReferenceAlgorithm}}
    if owners is not None:  # the first block is timed in one process: fail after the split
        system.component("counter").parameters["fail_reading_at"] = 250
        monkeypatch.setattr(process_split, "balance", lambda costs, n: owners)
        loops = {"native": {"step_loop": native_loop.NATIVE}, "split": {"processes": 2}}
    for name, options in loops.items():
        execution = Execution(system, **options)
        memory = MemoryObserver()
        execution.add_observer(memory)
        runs[name] = execution.run(), memory.series()
        if name == "split":
            names = ["counter", "gate"]
            assert execution.algorithm.instances_by_process() == [[names[i] for i in (0, 1) if owners[i] == p]
                                                                  for p in (0, 1)]
    failing_step = 1 if owners is None else 249
    for name, (outcome, series) in runs.items():
        assert outcome.status == "failed", name
        assert outcome.instance == "counter" and outcome.steps == failing_step, (name, outcome)
        # pythonfmu answers an exception in a getter with fmi2Fatal (the instance is then left alone, not freed)
        assert outcome.error == "counter: fmi2GetInteger returned fatal", (name, outcome.error)
        assert len(series["time"]) == failing_step + 1
        assert series["counter.count"].tolist() == list(range(failing_step + 1))


def test_selected_integer_and_boolean_columns_keep_their_types(counting, tmp_path):
    import pyarrow.parquet as pq

    for results_format in ("csv", "parquet"):
        done = cli("run", counting[0], "--stop-time", 0.02, "--format", results_format, "--output-interval", 0.01,
                   "--out", tmp_path / results_format, "--no-report", "--quiet",
                   "--output-variables", "gate.overflow", "counter.count")
        assert done.returncode == 0, done.stderr
    assert (tmp_path / "csv" / "results.csv").read_text() == ("time,counter.count,gate.overflow\n"
                                                              "0.0,0,0\n0.01,2,0\n0.02,4,1\n")
    table = pq.read_table(tmp_path / "parquet" / "results.parquet")
    assert [str(field.type) for field in table.schema] == ["double", "int32", "bool"]
    assert table.to_pydict() == {"time": [0.0, 0.01, 0.02], "counter.count": [0, 2, 4],
                                 "gate.overflow": [False, False, True]}


def test_a_real_into_an_integer_is_refused_before_any_instance_exists(counting):
    from orchestrator.errors import InputError
    from orchestrator.model.system import Connection

    system = read_system(counting[0])
    system.connections = [c for c in system.connections if c.end_connector != "count_in"]
    system.connections.append(Connection("counter", "level", "gate", "count_in"))
    with pytest.raises(InputError) as raised:
        Execution(system)
    assert [str(p) for p in raised.value.problems] == [
        f"{counting[0]}: connection counter.level -> gate.count_in: connects a Real to an Integer; "
        "connect variables of the same type"]


def test_a_string_output_is_not_a_recorded_column(counting, tmp_path):
    done = cli("run", counting[0], "--out", tmp_path / "out", "--output-variables", "counter.label")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "--output-variables: counter.label: 'label' is an output String variable of counter, not a recorded output "
        "(Real, Integer and Boolean outputs are recorded) (did you mean 'level'?); outputs of counter: level, count, "
        "odd"]
