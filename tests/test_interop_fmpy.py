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
