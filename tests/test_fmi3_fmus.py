"""The FMI 3.0 builds of our components (``make fmus3``: ``components/build_fmus.py --fmi 3``, pythonfmu3).

* Every FMU in ``fmus3/`` is an FMI 3.0 co-simulation FMU on which ``fmpy.validate_fmu`` finds no
  problem, and its model description validates against the FMI 3.0 schema that fmpy ships.
* Its variables are those of the FMI 2.0 build: the same names, types (``Real`` as ``Float64``),
  causality, variability, initial, start values, units, display units and descriptions, plus the
  independent ``time`` [s] that FMI 3.0 requires; the same unit definitions; the same outputs, none
  depending on an input.
* It carries the FMI 2.0 build's slave script, byte for byte as ``components/slaves/`` has it, and the
  same kit, beside a generated entry module whose class only subclasses the script's: one slave, two builds.
* ``fmpy.simulate_fmu`` runs each FMI 3.0 build and its FMI 2.0 build in one process with the same
  results, bit for bit; the Environment also from a start time other than 0, which pythonfmu3 does
  not pass to the slave (the kit takes it from the first step).
"""

import ast
import json
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu
from lxml import etree

from conftest import FMU_NAMES, ROOT

sys.path.insert(0, str(ROOT / "components"))
import build_fmus  # noqa: E402

FMI3_SCHEMA = Path(fmpy.__file__).parent / "schema" / "fmi3" / "fmi3ModelDescription.xsd"
#: FMI 2.0 type elements and the FMI 3.0 elements that declare the same variables.
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def _model_description(path):
    with zipfile.ZipFile(path) as archive:
        return etree.fromstring(archive.read("modelDescription.xml"))


def _variables(root):
    """``{name: {attribute: value}}`` of every model variable, FMI 2.0 types named as FMI 3.0's."""
    variables = {}
    for element in root.find("ModelVariables"):
        if element.tag == "ScalarVariable":  # FMI 2.0: the type is a child element
            typed = element[0]
            attributes = {**element.attrib, **typed.attrib, "type": FMI3_TYPE[typed.tag]}
        else:
            attributes = {**element.attrib, "type": element.tag}
            start = element.find("Start")  # FMI 3.0 String
            if start is not None:
                attributes["start"] = start.get("value")
        attributes.pop("valueReference")
        variables[attributes.pop("name")] = attributes
    return variables


def _units(root):
    """``{unit: (base unit exponents, display units)}`` of the unit definitions."""
    units = {}
    for unit in root.find("UnitDefinitions"):
        units[unit.get("name")] = (dict(unit.find("BaseUnit").attrib),
                                   [dict(display.attrib) for display in unit.findall("DisplayUnit")])
    return units


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_build_is_valid(fmu3_dir, name):
    path = fmu3_dir / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    root = _model_description(path)
    schema = etree.XMLSchema(file=str(FMI3_SCHEMA))
    assert schema.validate(root), "\n".join(str(entry) for entry in schema.error_log)
    assert root.get("fmiVersion") == "3.0" and root.get("modelName") == name
    cosimulation = root.find("CoSimulation")
    assert cosimulation.get("modelIdentifier") == name
    assert cosimulation.get("canHandleVariableCommunicationStepSize") == "true"
    assert cosimulation.get("needsExecutionTool") == "true"
    assert root.find("ModelExchange") is None


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_build_declares_the_fmi2_builds_variables(fmu_dir, fmu3_dir, name):
    fmi2 = _model_description(fmu_dir / f"{name}.fmu")
    fmi3 = _model_description(fmu3_dir / f"{name}.fmu")
    for attribute in ("description", "author", "license", "version"):
        assert fmi3.get(attribute) == fmi2.get(attribute) is not None, attribute
    variables2, variables3 = _variables(fmi2), _variables(fmi3)
    assert variables3.pop("time") == {"type": "Float64", "causality": "independent", "variability": "continuous",
                                      "unit": "s", "description": "simulation time"}
    assert list(variables3) == list(variables2)  # same order: value references one higher (time is 0)
    assert variables3 == variables2
    assert _units(fmi3) == {**_units(fmi2), "s": ({"s": "1"}, [])}
    outputs2 = [unknown.get("index") for unknown in fmi2.findall("ModelStructure/Outputs/Unknown")]
    names2 = list(variables2)
    assert [names2[int(index) - 1] for index in outputs2] == [
        n for n, attributes in variables2.items() if attributes["causality"] == "output"]
    vr_names3 = {element.get("valueReference"): element.get("name") for element in fmi3.find("ModelVariables")}
    outputs3 = fmi3.findall("ModelStructure/Output")
    assert [vr_names3[output.get("valueReference")] for output in outputs3] == [
        n for n, attributes in variables2.items() if attributes["causality"] == "output"]
    assert all(output.get("dependencies") == "" for output in outputs3)  # no direct feedthrough, as FMI 2.0's
    assert fmi3.find("ModelStructure/InitialUnknown") is None  # every output is initial="exact"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_build_carries_the_same_slave_script_and_kit(fmu_dir, fmu3_dir, name):
    script = build_fmus.FMUS[name].script
    entry, module = build_fmus.fmi3_modules(name)
    with zipfile.ZipFile(fmu3_dir / f"{name}.fmu") as fmi3, zipfile.ZipFile(fmu_dir / f"{name}.fmu") as fmi2:
        files3 = set(fmi3.namelist())
        assert fmi3.read("resources/slavemodule.txt").decode() == entry
        assert fmi3.read(f"resources/{script}") == (build_fmus.SLAVES / script).read_bytes()
        for kit in build_fmus.KIT:
            assert fmi3.read(f"resources/{kit}") == (build_fmus.SLAVES / kit).read_bytes()
        assert fmi3.read(f"resources/{build_fmus.FMI_VERSION_FILE}") == b"3.0\n"
        # The project's files are the FMI 2.0 build's (cores, compiled cores, data, gain tables), plus the entry.
        ours2 = {f for f in fmi2.namelist() if f.startswith("resources/") and not f.startswith("resources/pythonfmu/")}
        ours3 = {f for f in files3 if f.startswith("resources/") and not f.startswith("resources/pythonfmu3/")}
        assert ours3 - ours2 == {f"resources/{entry}.py", f"resources/__pycache__/{entry}.cpython-311.pyc",
                                 f"resources/{build_fmus.FMI_VERSION_FILE}"}
        assert ours2 - ours3 == set()
        tables = [f for f in ours2 if f.count("/") == 1 and f.endswith(".json")]  # the gain tables
        assert len(tables) == {"LQR": 3, "PID": 3}.get(name, 0)
        assert all(fmi3.read(f) == fmi2.read(f) for f in tables)
        tree = ast.parse(fmi3.read(f"resources/{entry}.py"))
    texts = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)}
    assert {module, script} <= texts  # the script beside the entry, imported under a name of its own
    classes = [node for node in tree.body if isinstance(node, ast.ClassDef)]
    assert len(classes) == 1 and classes[0].name == name
    assert [ast.unparse(base) for base in classes[0].bases] == [f"_script.{name}", "Fmi3Slave"]
    assert len(classes[0].body) == 1 and isinstance(classes[0].body[0].value, ast.Constant)  # a docstring only


def test_the_kit_reads_the_version_file_the_build_writes():
    kit = ast.parse((build_fmus.SLAVES / "seavis_slavekit.py").read_text(encoding="utf-8"))
    assigned = {node.targets[0].id: node.value.value for node in kit.body
                if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant)
                and isinstance(node.targets[0], ast.Name)}
    assert assigned["FMI_VERSION_FILE"] == build_fmus.FMI_VERSION_FILE


#: Run in a fresh interpreter (-I): each FMU's FMI 2.0 and FMI 3.0 build with fmpy.simulate_fmu, in one process.
BOTH_BUILDS = textwrap.dedent("""
    import json, sys
    from fmpy import simulate_fmu
    runs = json.loads(sys.argv[1])
    report = []
    for name, start, fmi2, fmi3 in runs:
        results = []
        for path in (fmi2, fmi3):
            result = simulate_fmu(path, start_time=start, stop_time=start + 0.5, step_size=0.005,
                                  output_interval=0.005)
            results.append({column: [float(value).hex() for value in result[column]] for column in result.dtype.names})
        report.append([name, start, *results])
    print(json.dumps(report), flush=True)
    import os
    os._exit(0)  # docs/INTEROP.md section 0: pythonfmu 0.7 FMUs unloaded by fmpy can abort finalisation
""")


def test_simulate_fmu_gives_the_fmi2_builds_results_bit_for_bit(fmu_dir, fmu3_dir, tmp_path):
    runs = [[name, 0.0, str(fmu_dir / f"{name}.fmu"), str(fmu3_dir / f"{name}.fmu")] for name in FMU_NAMES]
    runs.append(["Environment", 2.0, str(fmu_dir / "Environment.fmu"), str(fmu3_dir / "Environment.fmu")])
    done = subprocess.run([sys.executable, "-I", "-c", BOTH_BUILDS, json.dumps(runs)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert [entry[:2] for entry in report] == [run[:2] for run in runs]
    for name, start, results2, results3 in report:
        assert len(results2["time"]) == 101, name
        assert float.fromhex(results3["time"][0]) == start
        assert results3 == results2, (name, start, [c for c in results2 if results3.get(c) != results2[c]])
    # The Environment counts time from the start, and its speed ramp changes in these 0.5 s: an FMI 3.0 slave that
    # missed the start time would give other speeds from t = 2 s.
    environment = {start: [float.fromhex(u) for u in results3["U"]] for name, start, _, results3 in report
                   if name == "Environment"}
    assert len(set(environment[0.0])) == 101 and environment[0.0][-1] - environment[0.0][0] > 0.1  # m/s
    assert max(abs(a - b) for a, b in zip(environment[2.0], environment[0.0])) < 1e-12  # (2 + t) - 2 is not t


def test_an_artefact_is_made_once_per_state_of_its_sources(tmp_path):
    """The gain tables are designed once and reused by later builds (both FMI versions ship the same)."""
    log = tmp_path / "made.txt"  # what the closures capture must have a stable repr, as gain_table's name has
    log.write_text("")

    def table(name):
        def write(workdir):
            log.write_text(log.read_text() + name + "\n")
            path = Path(workdir) / name
            path.write_text(f"{name} {log.read_text().count(chr(10))}")
            return path

        return write

    cache, first, second = tmp_path / "cache", tmp_path / "first", tmp_path / "second"
    first.mkdir()
    second.mkdir()
    a, b = table("a.json"), table("b.json")
    assert build_fmus.built_artefact(a, first, cache) == first / "a.json"
    assert build_fmus.built_artefact(b, first, cache) == first / "b.json"  # the same function, another table
    assert build_fmus.built_artefact(table("a.json"), second, cache) == second / "a.json"
    assert build_fmus.built_artefact(b, second, cache) == second / "b.json"
    assert log.read_text() == "a.json\nb.json\n"  # each made once
    assert (second / "a.json").read_text() == "a.json 1" and (second / "b.json").read_text() == "b.json 2"
    assert len(list(cache.iterdir())) == 2
