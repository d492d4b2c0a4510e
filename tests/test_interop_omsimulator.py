"""OpenModelica's OMSimulator: the ``omsimulator`` dialect, and our FMUs and SSPs run in OMSimulator itself.

Two groups of tests (docs/INTEROP.md section 3):

* **The dialect writer** (:mod:`orchestrator.ssp.omsimulator`), without
  OMSimulator, so CI exercises it: the ``org.openmodelica`` system annotation
  is the first one, no component has annotations, Strings are left out when
  they equal the FMU's default and refused otherwise, FMPy validates the
  archive, our reader reads it back, and libcosim runs it (all components at
  the base step) exactly like our master at a single rate.
* **OMSimulator itself**, where it is installed: ``OMSIMULATOR_HOME`` is its
  install prefix (``bin/OMSimulator``, ``lib/x86_64-linux-gnu/OMSimulator``).
  Every project FMU alone in the command line and through the Python API;
  ``ledges.ssp`` unchanged through the Python API and its dialect archive
  through the command line; the results compared with our master run at a
  single rate (OMSimulator steps every component at the system's one step).
  Without ``OMSIMULATOR_HOME`` these skip and say why.

Measured here (OMSimulator v3.0.0-114, commit acb56d9d): OMSimulator's CSV
(12 significant digits) equals our master's single-rate results within
5e-12 relative on every column and row, except two rows where the tools
differ by design: the first row of the sensors' outputs (OMSimulator, like
libcosim, initialises all instances together) and OMSimulator's extra row at
the stop time (we take the first row per time point). The tolerance is
:data:`TOLERANCE`.

Since the controllers keep their own 50 Hz rate whatever step a master gives them (issue 24.1), our master
at a single rate computes exactly the ICD's system (tested here without OMSimulator), and OMSimulator's runs
at one 5 ms step are compared with our master at the ICD's rates through OMSimulator's ``.mat`` result file
(every value at full precision): equal bit for bit up to the first time point where OMSimulator's
accumulated time (``t += 0.005``) differs from ours, within the issue's 1e-9 after it (measured 2026-12-22 with
v3.0.0-114: 5.6e-13 over 3 s, 3.0e-11 over the 25 s course), but for the sensors' first row.

OMSimulator runs in child processes: its command line is one anyway, and a
child keeps its FMU instances (and the abort at exit pythonfmu's finalisers
sometimes cause in C hosts, docs/INTEROP.md section 0) out of pytest.
"""

import csv
import json
import os
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from conftest import FMU_NAMES

from orchestrator.errors import InputError
from orchestrator.observer import matv4
from orchestrator.run.execution import Execution
from orchestrator.observer.observers import MemoryObserver
from orchestrator.ssp import read_system
from orchestrator.ssp.omsimulator import (OMS_NS, OPENMODELICA_ANNOTATION, main, omsimulator_dialect,
                                          omsimulator_system, with_openmodelica_annotation)
from orchestrator.ssp.validate import NS
from orchestrator.model.system import Component, Connection, Connector, System

H = 0.005              #: s, the base step of the project's systems
STOP = 3.0             #: s simulated per system comparison (the controller acts from t = 1 s)
FMU_STOP = 1.0         #: s simulated per FMU alone
#: Relative to max(1, |value|): OMSimulator writes 12 significant digits; measured differences are <= 5e-12.
TOLERANCE = 1e-10
SSD = "SystemStructure.ssd"
SYSTEMS = ("ledges", "ledges_pid")  #: compared with OMSimulator (both have a controller at 50 Hz in the ICD)


def q(prefix, name):
    return f"{{{OMS_NS if prefix == 'oms' else NS[prefix]}}}{name}"


def archive_ssd(path):
    with zipfile.ZipFile(path) as archive:
        return etree.fromstring(archive.read(SSD))


def single_rate(system):
    """``system`` with every component at the base step: what OMSimulator runs."""
    return replace(system, components=[replace(c, step_size=None) for c in system.components])


def run_ours(system, stop):
    """Our master's results of ``system`` (in memory): ``{column: array}``."""
    execution = Execution(system)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run(stop)
    assert outcome.ok, outcome.error
    return memory.series()


@pytest.fixture(scope="module")
def dialect(ssp_dir, tmp_path_factory):
    """``ledges.ssp`` in the OMSimulator dialect: the :class:`OmsimulatorArchive`."""
    return omsimulator_dialect(ssp_dir / "ledges.ssp", tmp_path_factory.mktemp("dialect") / "ledges_omsim.ssp")


@pytest.fixture(scope="module")
def ours_single_rate(ssp_dir):
    """System name -> our master's run of its archive with the controller at the base step, for STOP seconds."""
    return {name: run_ours(single_rate(read_system(ssp_dir / f"{name}.ssp")), STOP) for name in SYSTEMS}


def assert_same(ours, theirs, columns, skip_first_row=()):
    """Every column of ``columns`` agrees to TOLERANCE on the rows both have; returns the largest difference."""
    n = len(ours["time"])
    assert len(theirs["time"]) == n, (len(theirs["time"]), n)
    assert np.abs(theirs["time"] - ours["time"]).max() < 1e-12
    worst = 0.0
    for column in columns:
        first = 1 if column in skip_first_row else 0
        a, b = ours[column][first:], theirs[column][first:]
        difference = np.abs(a - b) / np.maximum(1.0, np.abs(a))
        worst = max(worst, float(difference.max()))
        assert difference.max() <= TOLERANCE, (column, int(difference.argmax()) + first, a[difference.argmax()],
                                               b[difference.argmax()])
    return worst


# -- the dialect writer, without OMSimulator ----------------------------------------------------------------------

def test_the_system_annotation_is_first_and_says_the_base_step(dialect):
    root = archive_ssd(dialect.path)
    system = root.find("ssd:System", NS)
    assert system[-1].tag == q("ssd", "Annotations")  # the schema puts a system's annotations last
    first = system[-1][0]
    assert first.tag == q("ssc", "Annotation") and first.get("type") == OPENMODELICA_ANNOTATION
    master = first.find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", {"oms": OMS_NS})
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.005"}
    assert root.nsmap["oms"] == OMS_NS  # OMSimulator compares the oms: prefix literally


def test_no_component_has_annotations_so_all_step_at_the_base_step(dialect, ssp_dir):
    root = archive_ssd(dialect.path)
    assert root.findall("ssd:System/ssd:Elements/ssd:Component/ssd:Annotations", NS) == []
    assert dialect.base_step_instances == {"controller": 0.02}
    assert dialect.notes()[0].startswith("controller steps at the base step 0.005 s instead of 0.02 s")
    original = archive_ssd(ssp_dir / "ledges.ssp")
    assert original.findall(".//osp:StepSizeHint", NS)  # the shipped archive has the hint; the dialect drops it
    assert root.findall(".//osp:StepSizeHint", NS) == []


def test_strings_equal_to_the_defaults_are_left_out(dialect, ssp_dir):
    root = archive_ssd(dialect.path)
    assert root.findall(".//ssc:String", NS) == []
    with zipfile.ZipFile(dialect.path) as archive:
        ssv = [etree.fromstring(archive.read(name)) for name in archive.namelist() if name.endswith(".ssv")]
    assert ssv and all(s.findall(".//ssv:String", NS) == [] for s in ssv)
    original = read_system(ssp_dir / "ledges.ssp")
    strings = sorted(f"{c.name}.{k}" for c in original.components for k, v in c.parameters.items()
                     if isinstance(v, str))
    assert strings and sorted(dialect.left_out) == strings  # ledges binds profile and speed_mode at their defaults


def test_everything_else_is_the_shipped_system(dialect, ssp_dir):
    original = read_system(ssp_dir / "ledges.ssp")
    written = read_system(dialect.path)
    assert written.connections == original.connections
    assert (written.base_step, written.start_time, written.stop_time) == (H, original.start_time, original.stop_time)
    for mine, theirs in zip(written.components, original.components):
        assert mine.name == theirs.name and mine.source == theirs.source and mine.step_size is None
        assert mine.parameters == {k: v for k, v in theirs.parameters.items() if not isinstance(v, str)}
        assert mine.connectors == [c for c in theirs.connectors if c.type != "String"]
    with zipfile.ZipFile(dialect.path) as new, zipfile.ZipFile(ssp_dir / "ledges.ssp") as old:
        fmus = sorted(n for n in old.namelist() if n.endswith(".fmu"))
        assert fmus == sorted(n for n in new.namelist() if n.endswith(".fmu"))
        assert all(new.read(n) == old.read(n) for n in fmus)


def test_fmpy_validates_the_dialect(dialect):
    system = read_ssd(str(dialect.path), validate=True)
    assert system.system.name == "ledges"


def test_the_output_is_deterministic(dialect, ssp_dir, tmp_path):
    again = omsimulator_dialect(ssp_dir / "ledges.ssp", tmp_path / "again.ssp")
    assert again.path.read_bytes() == dialect.path.read_bytes()


def test_libcosim_runs_the_dialect_like_our_master_at_one_rate(dialect, tmp_path):
    pytest.importorskip("libcosimpy")
    from interop import run_libcosim_isolated

    run = run_libcosim_isolated(dialect.path, tmp_path / "libcosim", stop_time=1.0)
    assert set(run.step_sizes.values()) == {H}  # the controller too
    ours = run_ours(read_system(dialect.path), 1.0)
    columns = [c for c in ours if c != "time" and not c.startswith("sensors.")]
    for column in columns:  # plant and controller: the same exchanges at one rate, so bit-identical
        assert np.array_equal(run.series[column], ours[column]), column


def test_non_default_strings_are_refused_one_line_each(ssp_dir, tmp_path):
    out = tmp_path / "gain_schedule_omsim.ssp"
    with pytest.raises(InputError) as caught:
        omsimulator_dialect(ssp_dir / "gain_schedule.ssp", out)
    lines = caught.value.lines()
    names = sorted(p.element for p in caught.value.problems)
    assert names == ["environment.altitude_steps", "environment.profile", "environment.speed_mode"]
    profile = next(line for line in lines if ": environment.profile:" in line)
    assert profile.startswith(f"{ssp_dir / 'gain_schedule.ssp'} (resources/environment.ssv): environment.profile: ")
    assert "'flat' differs from the FMU's default 'ledges'" in profile
    assert "inst.setValue(CRef('gain_schedule', 'environment', 'profile'), 'flat')" in profile
    assert not out.exists()


def test_string_connections_are_refused_and_unused_string_connectors_left_out():
    strings = [Connector("label", "output", "String"), Connector("spare", "output", "String"),
               Connector("y", "output")]
    system = System("s", [Component("a", Path("a.fmu"), connectors=strings, step_size=0.2,
                                    parameters={"gain": 2.0, "mode": "fast"}),
                          Component("b", Path("b.fmu"), connectors=[Connector("label", "input", "String")])],
                    [Connection("a", "label", "b", "label")], base_step=0.1)
    with pytest.raises(InputError) as caught:
        omsimulator_system(system, {})
    assert [p.element for p in caught.value.problems] == ["connection a.label -> b.label", "a.mode"]
    system.connections = []
    with pytest.raises(InputError):  # no FMU description: the String's default is unknown, so it is refused
        omsimulator_system(system, {})
    system.components[0].parameters = {"gain": 2.0}
    copy, stepped, left_out = omsimulator_system(system, {})
    assert stepped == {"a": 0.2} and left_out == ("a.label", "a.spare", "b.label")
    assert [c.name for c in copy.components[0].connectors] == ["y"] and copy.components[0].step_size is None
    assert system.components[0].step_size == 0.2  # the caller's system is unchanged


def test_an_existing_openmodelica_annotation_is_replaced_and_others_kept(dialect):
    with zipfile.ZipFile(dialect.path) as archive:
        ssd = archive.read(SSD)
    foreign = b'<ssc:Annotation type="com.example"><x xmlns="urn:example"/></ssc:Annotation>'
    edited = ssd.replace(b"</ssd:Annotations>\n  </ssd:System>", foreign + b"</ssd:Annotations>\n  </ssd:System>")
    assert edited != ssd
    again = etree.fromstring(with_openmodelica_annotation(edited, 0.01))
    annotations = again.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    assert [a.get("type") for a in annotations] == [OPENMODELICA_ANNOTATION, "com.example"]
    assert again.find(".//oms:FixedStepMaster", {"oms": OMS_NS}).get("stepSize") == "0.01"
    assert with_openmodelica_annotation(ssd, H) == ssd  # writing it twice changes nothing


def test_the_command(ssp_dir, tmp_path, capsys):
    assert main([str(ssp_dir / "ledges.ssp"), "--out", str(tmp_path / "l.ssp")]) == 0
    assert "controller steps at the base step" in capsys.readouterr().out
    assert main([str(ssp_dir / "gain_schedule.ssp"), "--out", str(tmp_path / "g.ssp")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 3
    assert main([str(ssp_dir / "ledges.ssp"), "--out", str(tmp_path / "l.zip")]) == 2


# -- OMSimulator itself ---------------------------------------------------------------------------------------------

class OMSimulatorInstall:
    """An OMSimulator installation and the environments its command line and Python API need."""

    def __init__(self, home):
        self.home = Path(home)
        self.cli = self.home / "bin" / "OMSimulator"
        self.python_path = self.home / "lib" / "x86_64-linux-gnu"

    def problem(self):
        """Why this installation cannot be used here, or ``None``."""
        if not self.cli.is_file():
            return f"OMSIMULATOR_HOME={self.home} has no bin/OMSimulator"
        if not (self.python_path / "OMSimulator" / "__init__.py").is_file():
            return f"OMSIMULATOR_HOME={self.home} has no lib/x86_64-linux-gnu/OMSimulator (the Python package)"
        if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
            return "this Python has no shared libpython to preload into OMSimulator's command line"
        version = subprocess.run([str(self.cli), "--version"], env=self.cli_env(), capture_output=True, text=True)
        if version.returncode != 0 or "OMSimulator v" not in version.stdout:
            return f"{self.cli} --version failed: {version.stdout}{version.stderr}"
        self.version = version.stdout.strip()
        probe = self.python("import OMSimulator; print(OMSimulator.__version__)")
        if probe.returncode != 0:
            return f"the OMSimulator Python package does not import: {probe.stderr.strip()[-300:]}"
        return None

    def cli_env(self):
        """A C++ host of our FMUs: libpython preloaded, numpy on the embedded interpreter's path."""
        libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
        return {**os.environ, "LD_PRELOAD": str(libpython), "PYTHONPATH": sysconfig.get_paths()["purelib"]}

    def run_cli(self, *arguments, cwd):
        return subprocess.run([str(self.cli), *map(str, arguments)], env=self.cli_env(), cwd=cwd,
                              capture_output=True, text=True, timeout=600)

    def python(self, code, arguments=None, cwd=None):
        """Run ``code`` in a child Python (ours: numpy, lxml) with the OMSimulator package; ``arguments`` on stdin."""
        env = {**os.environ, "PYTHONPATH": str(self.python_path)}
        env.pop("LD_PRELOAD", None)  # a Python host has libpython already
        return subprocess.run([sys.executable, "-c", code], input=json.dumps(arguments), env=env, cwd=cwd,
                              capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def oms():
    home = os.environ.get("OMSIMULATOR_HOME")
    if not home:
        pytest.skip("OMSimulator not configured: set OMSIMULATOR_HOME to its install prefix "
                    "(bin/OMSimulator, lib/x86_64-linux-gnu/OMSimulator)")
    install = OMSimulatorInstall(home)
    reason = install.problem()
    if reason:
        pytest.skip(reason)
    return install


def error_lines(text):
    return [line for line in text.splitlines() if line.lstrip().startswith("error:")]


def read_oms_csv(path, prefix=""):
    """OMSimulator's CSV as ``{column: array}``: the first row per time point, ``prefix`` removed from names.

    With ``--emitEvents=false`` OMSimulator writes one row per communication
    point and one more at the stop time; the first one is the step's result.
    """
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    header = [name.strip() for name in rows[0]]
    header = [name[len(prefix):] if prefix and name.startswith(prefix) else name for name in header]
    kept, seen = [], set()
    for row in rows[1:]:
        if row and row[0].strip() not in seen:
            seen.add(row[0].strip())
            kept.append([float(value) for value in row])
    data = np.array(kept)
    return {name: data[:, i] for i, name in enumerate(header)}


def read_oms_mat(path, prefix=""):
    """OMSimulator's ``.mat`` result file (full precision) as ``{column: array}``, ``prefix`` removed from names.

    Like :func:`read_oms_csv`, the first row per communication point (``round(t / H)``): OMSimulator's time is
    accumulated, so its extra row at the stop time is a step of a few 1e-14 s to it.
    """
    layout = matv4.read_layout(path)
    rows = matv4.read_rows(path, layout, 0, layout["data_2"][1])
    points = np.round(rows[:, 0] / H)
    first = np.concatenate([[True], np.diff(points) != 0])
    return {name.removeprefix(prefix): sign * rows[first, row]
            for name, matrix, row, sign in matv4.column_sources(layout) if matrix == 2}  # data_1: parameters


def accumulated_time(steps):
    """OMSimulator's communication points: ``t += H`` from 0, ``steps`` times."""
    times, t = [0.0], 0.0
    for _ in range(steps):
        t += H
        times.append(t)
    return np.array(times)


def assert_icd_rates(ours, theirs):
    """OMSimulator at one 5 ms step against our master at the ICD's rates.

    OMSimulator passes its accumulated time (``t += H``, SystemWC's fixed-step ``doStep``) where our master
    passes exact decimals; our FMUs integrate over the step they are given, and the environment's speed
    ramp is a function of time. So every column is equal bit for bit up to the first time point where the
    two times differ, and within the issue's 1e-9 after it. The sensors' first row differs by design
    (OMSimulator initialises all instances together, docs/INTEROP.md section 3.5).
    """
    steps = len(ours["time"]) - 1
    assert np.array_equal(theirs["time"], accumulated_time(steps))
    assert np.abs(theirs["time"] - ours["time"]).max() < 1e-13
    split = int(np.argmax(theirs["time"] != ours["time"]))
    assert split == 6  # 0.005 added six times is 0.030000000000000002
    for column in outputs(ours):
        first = 1 if column.startswith("sensors.") else 0
        a, b = ours[column][first:], theirs[column][first:]
        assert np.array_equal(a[:split - first], b[:split - first]), column
        difference = np.abs(a - b) / np.maximum(1.0, np.abs(a))
        assert difference.max() <= ICD_RATES_TOLERANCE, (column, int(difference.argmax()) + first)


def outputs(columns):
    return [c for c in columns if c != "time"]


def test_omsimulator_version(oms):
    assert oms.version.startswith("OMSimulator v3.")


@pytest.fixture(scope="module")
def fmus_alone(fmu_dir):
    """FMU name -> our master's run of that FMU alone (inputs at their start values), FMU_STOP seconds."""
    runs = {}
    for name in FMU_NAMES:
        system = System(f"{name}_alone", [Component(name, fmu_dir / f"{name}.fmu")], [], base_step=H,
                        stop_time=FMU_STOP)
        runs[name] = run_ours(system, FMU_STOP)
    return runs


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_fmu_alone_in_the_cli(oms, fmu_dir, fmus_alone, name, tmp_path):
    run = oms.run_cli(f"--stopTime={FMU_STOP}", f"--stepSize={H}", "--resultFile=alone.csv", "--emitEvents=false",
                      fmu_dir / f"{name}.fmu", cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert error_lines(run.stdout + run.stderr) == []
    theirs = read_oms_csv(tmp_path / "alone.csv", prefix=f"{name}.")
    ours = {column.split(".", 1)[-1] if column != "time" else column: values
            for column, values in fmus_alone[name].items()}
    assert_same(ours, theirs, outputs(ours))


PYTHON_FMU = textwrap.dedent('''
    import json, os, sys
    from OMSimulator import FMU
    path, name, stop, step, variables, out = json.loads(sys.stdin.read())
    fmu = FMU(path, instanceName=name)
    fmu.instantiate(); fmu.setResultFile("alone_py.csv"); fmu.setStopTime(stop); fmu.setStepSize(step)
    fmu.initialize(); fmu.simulate()
    values = {v: fmu.getValue(v) for v in variables}
    fmu.terminate(); fmu.delete()
    with open(out, "w") as handle:
        json.dump(values, handle)
    sys.stdout.flush(); os._exit(0)  # the results are written; skip pythonfmu's finalisers (docs/INTEROP.md 0.3)
''')


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_fmu_alone_through_the_python_api(oms, fmu_dir, fmus_alone, name, tmp_path):
    ours = fmus_alone[name]
    variables = [c.split(".", 1)[1] for c in outputs(ours)]
    run = oms.python(PYTHON_FMU, [str(fmu_dir / f"{name}.fmu"), name, FMU_STOP, H, variables,
                                      str(tmp_path / "values.json")], tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    values = json.loads((tmp_path / "values.json").read_text())
    assert ours["time"][-1] == FMU_STOP
    for variable in variables:  # read through the API: full double precision
        expected = ours[f"{name}.{variable}"][-1]
        assert abs(values[variable] - expected) <= 1e-12 * max(1.0, abs(expected)), (variable, values[variable],
                                                                                      expected)


PYTHON_SSP = textwrap.dedent('''
    import json, os, sys
    from OMSimulator import SSP, Capi
    path, stop, step, result = json.loads(sys.stdin.read())
    Capi.setCommandLineOption("--emitEvents=false")  # one result row per communication point
    model = SSP(path, temp_dir="oms-temp")
    inst = model.instantiate()
    inst.setResultFile(result)
    inst.setStopTime(stop)
    inst.setFixedStepSize(step)  # the Python API reads no step from the SSD (default 1e-3)
    inst.initialize(); inst.simulate(); inst.terminate(); inst.delete()
    sys.stdout.flush(); os._exit(0)
''')


@pytest.mark.parametrize("name", SYSTEMS)
def test_ledges_unchanged_through_the_python_api(oms, ssp_dir, ours_single_rate, name, tmp_path):
    run = oms.python(PYTHON_SSP, [str(ssp_dir / f"{name}.ssp"), STOP, H, "py.csv"], tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert error_lines(run.stdout + run.stderr) == []
    ours = ours_single_rate[name]
    theirs = read_oms_csv(tmp_path / "py.csv", prefix=f"{name}.")
    assert set(outputs(ours)) <= set(theirs)
    sensors = [c for c in ours if c.startswith("sensors.")]
    assert_same(ours, theirs, outputs(ours), skip_first_row=sensors)


@pytest.mark.parametrize("name", SYSTEMS)
def test_ledges_dialect_in_the_cli(oms, ssp_dir, ours_single_rate, name, tmp_path):
    archive = omsimulator_dialect(ssp_dir / f"{name}.ssp", tmp_path / f"{name}_omsim.ssp").path
    run = oms.run_cli(f"--stopTime={STOP}", "--resultFile=cli.csv", "--stripRoot=true", "--emitEvents=false",
                      archive, cwd=tmp_path)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log
    assert error_lines(log) == []
    assert "Alg. loop" not in log  # every output of our FMUs declares dependencies=""
    ours = ours_single_rate[name]
    theirs = read_oms_csv(tmp_path / "cli.csv")
    sensors = [c for c in ours if c.startswith("sensors.")]
    assert_same(ours, theirs, outputs(ours), skip_first_row=sensors)


@pytest.fixture(scope="module")
def ours_icd_rates(ssp_dir):
    """System name -> our master's run of its archive as shipped (the controller at 0.02 s), for STOP seconds."""
    return {name: run_ours(read_system(ssp_dir / f"{name}.ssp"), STOP) for name in SYSTEMS}


#: Relative to max(1, |value|): the issue's acceptance bound for a single-rate master against the ICD's rates.
ICD_RATES_TOLERANCE = 1e-9


@pytest.mark.parametrize("name", SYSTEMS)
def test_our_master_at_one_rate_computes_the_icd_rates(ours_single_rate, ours_icd_rates, name):
    """The controller keeps its own rate: stepped at the base step, every output equals the shipped system's."""
    single, icd = ours_single_rate[name], ours_icd_rates[name]
    assert set(single) == set(icd) and "controller.u_port" in icd
    for column in icd:
        assert (single[column] == icd[column]).all(), (column, int((single[column] != icd[column]).argmax()))


@pytest.mark.parametrize("name", SYSTEMS)
def test_python_api_on_the_unchanged_archive_gives_the_icd_rates(oms, ssp_dir, ours_icd_rates, name, tmp_path):
    run = oms.python(PYTHON_SSP, [str(ssp_dir / f"{name}.ssp"), STOP, H, "py.mat"], tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    ours = ours_icd_rates[name]
    theirs = read_oms_mat(tmp_path / "py.mat", prefix=f"{name}.")
    assert set(outputs(ours)) <= set(theirs)
    assert_icd_rates(ours, theirs)


@pytest.mark.parametrize("name", SYSTEMS)
def test_cli_on_the_dialect_gives_the_icd_rates(oms, ssp_dir, ours_icd_rates, name, tmp_path):
    archive = omsimulator_dialect(ssp_dir / f"{name}.ssp", tmp_path / f"{name}_omsim.ssp").path
    run = oms.run_cli(f"--stopTime={STOP}", "--resultFile=cli.mat", "--stripRoot=true", "--emitEvents=false",
                      archive, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    ours = ours_icd_rates[name]
    theirs = read_oms_mat(tmp_path / "cli.mat")
    assert set(outputs(ours)) <= set(theirs)
    assert_icd_rates(ours, theirs)


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_fmi3_systems_give_the_icd_rates_in_the_python_api_and_the_cli(oms, ssp3_dir, ours_icd_rates, name,
                                                                            tmp_path):
    """``ssp/fmi3`` (the FMI 3.0 builds): unchanged through the Python API, its dialect through the command
    line, the same results as the FMI 2.0 systems against our master (OMSimulator records each instance's
    ``time`` too: FMI 3.0's independent variable)."""
    ours = ours_icd_rates[name]
    run = oms.python(PYTHON_SSP, [str(ssp3_dir / f"{name}.ssp"), STOP, H, "py.mat"], tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    through_python = read_oms_mat(tmp_path / "py.mat", prefix=f"{name}.")
    archive = omsimulator_dialect(ssp3_dir / f"{name}.ssp", tmp_path / f"{name}_omsim.ssp").path
    run = oms.run_cli(f"--stopTime={STOP}", "--resultFile=cli.mat", "--stripRoot=true", "--emitEvents=false",
                      archive, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert error_lines(run.stdout + run.stderr) == []
    through_cli = read_oms_mat(tmp_path / "cli.mat")
    instances = {column.split(".")[0] for column in outputs(ours)}
    for theirs in (through_python, through_cli):
        assert set(outputs(ours)) | {f"{instance}.time" for instance in instances} <= set(theirs)
        assert_icd_rates(ours, theirs)


def test_the_cli_refuses_the_unchanged_archive(oms, ssp_dir, tmp_path):
    """Why the dialect exists: OMSimulator's importer needs the system annotation first and refuses the
    controller's component annotation (its step-size hint), wherever it stands."""
    run = oms.run_cli("--stopTime=0.01", "--resultFile=x.csv", ssp_dir / "ledges.ssp", cwd=tmp_path)
    log = run.stdout + run.stderr
    assert run.returncode != 0
    first = archive_ssd(ssp_dir / "ledges.ssp").find("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    if first is not None and first.get("type") == OPENMODELICA_ANNOTATION:
        assert 'Unexpected tag "ssd:Annotations"' in log
    else:
        assert "[NewSystem] internal error" in log


PYTHON_STRING = textwrap.dedent('''
    import json, os, sys
    from OMSimulator import SSP, CRef, Capi
    path, stop, step, result, value = json.loads(sys.stdin.read())
    Capi.setCommandLineOption("--emitEvents=false")
    inst = SSP(path, temp_dir="oms-temp").instantiate()
    if value is not None:
        inst.setValue(CRef("ledges", "environment", "speed_mode"), value)  # what the dialect's refusal advises
    inst.setResultFile(result); inst.setStopTime(stop); inst.setFixedStepSize(step)
    inst.initialize(); inst.simulate(); inst.terminate(); inst.delete()
    sys.stdout.flush(); os._exit(0)
''')


def test_a_string_set_after_instantiate_is_applied(oms, dialect, tmp_path):
    """The advice of the refusal: OMSimulator applies a String set after instantiate(), not one in an .ssv."""
    speeds = {}
    for value in (None, "accelerate"):
        result = f"speed_{value}.csv"
        run = oms.python(PYTHON_STRING, [str(dialect.path), 1.0, H, result, value], tmp_path)
        assert run.returncode == 0, run.stdout + run.stderr
        speeds[value] = read_oms_csv(tmp_path / result, prefix="ledges.")["environment.U"]
    system = read_system(dialect.path)
    system.component("environment").parameters["speed_mode"] = "accelerate"
    ours = run_ours(system, 1.0)["environment.U"]
    assert np.abs(speeds["accelerate"] - ours).max() <= TOLERANCE * max(1.0, np.abs(ours).max())
    assert speeds["accelerate"][-1] < 1.0 < speeds[None][-1]  # without it: the default ramp, 0 -> 5 m/s in 1 s
