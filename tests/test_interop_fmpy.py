"""FMPy alone: our FMUs run with ``fmpy.simulate_fmu``; our SSDs and model descriptions are schema-valid.

* Every FMU in ``fmus/`` runs with ``fmpy.simulate_fmu`` straight from its
  ``.fmu`` file, all six one after the other in ONE fresh Python process. This
  once failed: pythonfmu FMUs share the host's interpreter, and the first FMU's
  copy of ``seavis_core`` (deleted with its temporary folder) was reused by the
  next. Each slave's import header fixes it; this is its regression test.
* The same FMU run twice from its ``.fmu`` file in one process: pythonfmu
  imports each slave script once per interpreter, so the second instance runs
  the first copy's module, whose folder fmpy has deleted. It works because every
  slave reads its data (seabed course, gain tables) through its own instance's
  resources folder. Running an extracted folder twice works too (second test).
* Every SSD (``ssp/<name>/SystemStructure.ssd`` and the one inside each
  ``.ssp``) parses with ``fmpy.ssp.ssd.read_ssd`` (which also validates it and
  its ``.ssv`` files) and validates against the SSP 1.0 schemas shipped with
  fmpy; every ``modelDescription.xml`` validates against the FMI 2.0 schema
  (``fmpy.validate_fmu``, plus the schema directly).
* ``fmpy.ssp.simulate_ssp``, which steps every FMU at one 5 ms step, gives our results at the ICD's rates
  within 1e-9 (the controllers keep their own 50 Hz rate), and the remaining difference is exactly its time
  arithmetic and its zero-started connectors (issue 24.1).
"""

import io
import json
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu
from lxml import etree

from conftest import FMU_NAMES

ICD_INSTANCES = ["environment", "vehicle", "sensors", "controller", "servos"]
SSP_SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
FMI2_SCHEMA = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
SYSTEMS = ("ledges", "ledges_pid")

#: Run in a fresh interpreter (-I: no user site, no PYTHONPATH, no components/ on the path).
ONE_PROCESS = textwrap.dedent("""
    import json, math, sys
    from fmpy import simulate_fmu
    fmus, repeat = json.loads(sys.argv[1]), int(sys.argv[2])
    report = []
    for round_ in range(repeat):
        for name, path in fmus.items():
            step = 0.02 if name in ("LQR", "PID") else 0.005
            try:
                result = simulate_fmu(path, stop_time=0.2, step_size=step, output_interval=step)
            except Exception as error:
                report.append([round_, name, None, f"{type(error).__name__}: {error}"])
                continue
            finite = all(math.isfinite(float(row[i])) for row in result for i in range(1, len(row)))
            report.append([round_, name, len(result), finite, list(result.dtype.names)])
    print(json.dumps(report), flush=True)
    # The results are out. Skip interpreter finalisation: once fmpy has unloaded pythonfmu 0.7 binaries
    # (simulate_fmu calls freeLibrary after each run), glibc sometimes aborts such a process at exit
    # ("corrupted double-linked list"; up to one in four, at times none). docs/INTEROP.md, section 0.
    import os
    os._exit(0)
""")


def _run_in_one_process(paths, repeat, cwd):
    command = [sys.executable, "-I", "-c", ONE_PROCESS, json.dumps(paths), str(repeat)]
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_every_fmu_runs_with_simulate_fmu_in_one_process(fmu_dir, tmp_path):
    paths = {name: str(fmu_dir / f"{name}.fmu") for name in FMU_NAMES}
    report = _run_in_one_process(paths, 1, tmp_path)
    assert [entry[1] for entry in report] == list(FMU_NAMES)
    for _, name, rows, finite, *columns in report:
        assert rows == (11 if name in ("LQR", "PID") else 41), (name, finite)
        assert finite is True, name
    outputs = {entry[1]: entry[4] for entry in report}
    assert "seabed_depth" in outputs["Environment"] and "z" in outputs["ROTV"]
    assert "u_port" in outputs["LQR"] and "u_port" in outputs["PID"] and "delta_port" in outputs["Servos"]
    assert "altitude_meas" in outputs["Sensors"]


def test_the_same_fmu_file_twice_in_one_process(fmu_dir, tmp_path):
    report = _run_in_one_process({"Environment": str(fmu_dir / "Environment.fmu")}, 2, tmp_path)
    assert [entry[2] for entry in report] == [41, 41], report


def test_the_same_extracted_fmu_twice_in_one_process(fmu_dir, tmp_path):
    """The workaround: extract once (fmpy.extract) and simulate the folder as often as needed."""
    paths = {}
    for name in FMU_NAMES:
        paths[name] = str(fmpy.extract(str(fmu_dir / f"{name}.fmu"), unzipdir=str(tmp_path / name)))
    report = _run_in_one_process(paths, 2, tmp_path)
    assert len(report) == 2 * len(FMU_NAMES)
    assert all(entry[2] in (11, 41) and entry[3] is True for entry in report), report


# -- model descriptions: FMI 2.0 schema ------------------------------------------

@pytest.mark.parametrize("name", FMU_NAMES)
def test_model_description_is_valid_fmi2(fmu_dir, name):
    path = fmu_dir / f"{name}.fmu"
    assert validate_fmu(str(path)) == []  # includes validation against the FMI 2.0 XML schema
    schema = etree.XMLSchema(file=str(FMI2_SCHEMA))
    with zipfile.ZipFile(path) as archive:
        root = etree.fromstring(archive.read("modelDescription.xml"))
    assert schema.validate(root), "\n".join(str(entry) for entry in schema.error_log)
    assert root.get("fmiVersion") == "2.0" and root.find("CoSimulation") is not None


# -- SSDs: fmpy's reader and the SSP 1.0 schemas -----------------------------------

def _validate(root, xsd):
    schema = etree.XMLSchema(file=str(SSP_SCHEMAS / xsd))
    assert schema.validate(root), "\n".join(str(entry) for entry in schema.error_log)


def _check_fmpy_ssd(ssd):
    assert [e.name for e in ssd.system.elements] == ICD_INSTANCES
    controller = next(e for e in ssd.system.elements if e.name == "controller")
    assert controller.source in ("resources/LQR.fmu", "resources/PID.fmu")
    bound = {e.name: e.parameterBindings[0].parameterValues[0] for e in ssd.system.elements if e.parameterBindings}
    x0 = next(p for p in bound["vehicle"].parameters if p.name == "x0")
    assert (x0.type, float(x0.value), x0.unit) == ("Real", 5.0, "m")
    assert len(ssd.system.connections) >= 30
    assert {u.name for u in ssd.units} >= {"m", "rad", "m/s", "N", "N.m"}


@pytest.mark.parametrize("name", SYSTEMS)
def test_ssd_in_the_archive_reads_with_fmpy_and_validates(ssp_dir, name):
    archive = ssp_dir / f"{name}.ssp"
    _check_fmpy_ssd(read_ssd(str(archive)))  # read_ssd validates the SSD and every .ssv it binds
    with zipfile.ZipFile(archive) as zf:
        _validate(etree.fromstring(zf.read("SystemStructure.ssd")), "SystemStructureDescription.xsd")
        for member in zf.namelist():
            if member.endswith(".ssv"):
                _validate(etree.fromstring(zf.read(member)), "SystemStructureParameterValues.xsd")


@pytest.mark.parametrize("name", SYSTEMS)
def test_ssd_sources_read_with_fmpy_and_validate(ssp_dir, name):
    folder = ssp_dir / name
    ssd_file = folder / "SystemStructure.ssd"
    _validate(etree.parse(str(ssd_file)).getroot(), "SystemStructureDescription.xsd")
    ssv_files = sorted((folder / "resources").glob("*.ssv"))
    assert {p.stem for p in ssv_files} == {"environment", "vehicle", "sensors", "controller"}
    for path in ssv_files:
        _validate(etree.parse(str(path)).getroot(), "SystemStructureParameterValues.xsd")
    # fmpy's read_ssd reads zip files only: give it the sources as an (in-memory) archive
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        zf.write(ssd_file, "SystemStructure.ssd")
        for path in ssv_files:
            zf.write(path, f"resources/{path.name}")
    _check_fmpy_ssd(read_ssd(buffer))


def documented_snippet(name, replacements=()):
    """The Python block after ``<!-- snippet: NAME -->`` in docs/INTEROP.md, paths adapted."""
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "INTEROP.md").read_text()
    code = re.search(r"<!-- snippet: %s -->\s*```python\n(.*?)```" % re.escape(name), text, re.S).group(1)
    for old, new in replacements:
        code = code.replace(old, new)
    return code


def test_documented_fmpy_snippet_runs(fmu_dir, tmp_path):
    code = documented_snippet("fmpy", [('"fmus/', f'"{fmu_dir}/')])
    done = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows, t, z, z_dot = done.stdout.split()
    assert (int(rows), float(t)) == (201, 1.0)
    assert 28.84 < float(z) < 29.5 and 0.0 < float(z_dot) < 1.0  # the documented "starts to dive"


# -- fmpy.ssp.simulate_ssp: a single-step master (issue 24.1) ----------------------------------------------------

#: Run in a fresh interpreter: ``simulate_ssp`` on an archive at one 5 ms step, and the same Jacobi loop built
#: from fmpy's own ``instantiate_fmu``/``do_step`` with our master's time points and an initial exchange (the
#: two things simulate_ssp does differently). Writes both to an ``.npz`` (``fmpy.*`` and ``exact.*`` columns).
SIMULATE_SSP = textwrap.dedent("""
    import os, sys
    import numpy as np
    from fmpy import extract
    from fmpy.ssp.simulation import add_path, do_step, instantiate_fmu, simulate_ssp
    from fmpy.ssp.ssd import find_components, find_connectors, get_connections, read_ssd
    path, stop, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    result = simulate_ssp(path, stop_time=stop, step_size=0.005)
    columns = {f"fmpy.{name}": result[name] for name in result.dtype.names}
    ssd = read_ssd(path)
    add_path(ssd.system)
    components, connectors = find_components(ssd.system), find_connectors(ssd.system)
    connections = get_connections(ssd.system)
    folder = extract(path)
    for connector in connectors:
        connector.value = 0.0
    for component in components:
        instantiate_fmu(component, folder, 0.0, stop, None)
        for connector in component.connectors:  # the initial exchange: outputs as initialisation left them
            if connector.kind == "output":
                connector.value = component.fmu.getReal([component.variables[connector.name].valueReference])[0]
    for start, end in connections:
        end.value = start.value
    rows = []
    for k in range(round(stop / 0.005)):
        t, t_next = (5 * k) / 1000, (5 * (k + 1)) / 1000   # our master's time points, exact decimals
        for component in components:
            do_step(component, t, t_next - t)
        for start, end in connections:
            end.value = start.value
        rows.append([connector.value for connector in connectors])
    for i, connector in enumerate(connectors):
        columns[f"exact.{connector.path}"] = np.array([row[i] for row in rows])
    np.savez(out, **columns)
    sys.stdout.flush(); os._exit(0)   # skip finalisation (pythonfmu 0.7's abort at exit, section 0)
""")

#: Relative to max(1, |value|): the issue's acceptance bound for a single-rate master at the ICD's rates.
SINGLE_STEP_TOLERANCE = 1e-9
#: Sensor outputs whose first step FMPy computes from zero inputs (it starts every connector at 0).
FIRST_ROW_ONLY = ("sensors.altitude_meas", "sensors.depth_meas")
SIMULATE_SSP_STOP = {"ledges": 25.0, "ledges_pid": 10.0}   #: s: the whole ledges course; 10 s of the PID


def _ours(ssp_path, stop):
    from orchestrator.run.execution import Execution
    from orchestrator.observer.observers import MemoryObserver
    from orchestrator.ssp import read_system

    execution = Execution(read_system(ssp_path))
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run(stop)
    assert outcome.ok, outcome.error
    return memory.series()


@pytest.fixture(scope="module")
def simulate_ssp_runs(ssp_dir, tmp_path_factory):
    """System name -> (our master's results at the ICD's rates, the runner's columns)."""
    import numpy as np

    runs = {}
    for name, stop in SIMULATE_SSP_STOP.items():
        out = tmp_path_factory.mktemp("simulate_ssp") / f"{name}.npz"
        done = subprocess.run([sys.executable, "-c", SIMULATE_SSP, str(ssp_dir / f"{name}.ssp"), repr(stop), str(out)],
                              capture_output=True, text=True, timeout=300, cwd=tmp_path_factory.getbasetemp())
        assert done.returncode == 0, done.stderr[-2000:]
        runs[name] = (_ours(ssp_dir / f"{name}.ssp", stop), dict(np.load(out)))
    return runs


def _relative(ours, theirs):
    import numpy as np

    return np.abs(ours - theirs) / np.maximum(1.0, np.abs(ours))


@pytest.mark.parametrize("name", SIMULATE_SSP_STOP)
def test_simulate_ssp_at_one_step_gives_our_results_at_the_icd_rates(simulate_ssp_runs, name):
    """FMPy's single-step helper runs the controller at 5 ms; keeping its own rate, it computes the ICD's system.

    FMPy's row ``i`` holds the values after the step from its time ``t_i``: our row ``i + 1``. Every output
    column agrees within 1e-9 relative (measured: at most 7.6e-12 over the whole ledges course, from FMPy's
    accumulated time, see the next test) but for the sensors' first row.
    """
    ours, runs = simulate_ssp_runs[name]
    n = len(ours["time"]) - 1
    assert len(runs["fmpy.time"]) >= n  # FMPy accumulates time and may step once more before the stop time
    assert abs(runs["fmpy.time"][:n] - ours["time"][:n]).max() < 1e-11
    outputs = [column for column in ours if column != "time"]
    assert {"controller.u_port", "servos.delta_port", "vehicle.z"} <= set(outputs)
    for column in outputs:
        difference = _relative(ours[column][1:], runs[f"fmpy.{column}"][:n])
        first = 1 if column in FIRST_ROW_ONLY else 0
        assert difference[first:].max() <= SINGLE_STEP_TOLERANCE, (column, int(difference[first:].argmax()))
    # Their first step took z = 0 and seabed_depth = 0 from FMPy's zero-started connectors (measured on ledges:
    # altitude 0.0004 m instead of 1.0004 m, depth -0.012 m instead of 28.83 m).
    for column in FIRST_ROW_ONLY:
        assert abs(ours[column][1] - runs[f"fmpy.{column}"][0]) > 0.99, column


@pytest.mark.parametrize("name", SIMULATE_SSP_STOP)
def test_simulate_ssp_differs_only_by_its_time_points_and_its_zero_start(simulate_ssp_runs, name):
    """The remaining difference, exactly: FMPy's loop with our time points and an initial exchange is our run.

    simulate_ssp accumulates ``time += step_size`` and passes the constant 0.005 s, where our master passes
    ``t_k = 5k/1000`` (exact decimals) and ``t_{k+1} - t_k``; and it starts every connector at 0 instead of the
    outputs initialisation left. With both changed, fmpy's own ``instantiate_fmu``/``do_step`` in the same
    Jacobi loop give our results bit for bit, every output column from the first step on.
    """
    ours, runs = simulate_ssp_runs[name]
    n = len(ours["time"]) - 1
    for column in (column for column in ours if column != "time"):
        exact, mine = runs[f"exact.{column}"], ours[column][1:]
        assert len(exact) == n
        assert (exact == mine).all(), (column, int((exact != mine).argmax()))
