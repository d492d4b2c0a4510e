"""The SSP writer and the project's scenarios, on the real FMUs.

``fmu_dir`` (tests/conftest.py) is ``fmus/`` if it is built, else a fresh build.
"""

import csv
import dataclasses
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from orchestrator.errors import InputError
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.seavis.scenarios import (COURSE_STOP_TIME, ICD_CONNECTIONS, LEDGES_PROFILE, SCENARIOS, Scenario,
                                           build_all, icd_system, seabed_depth_at)
from orchestrator.ssp import read_system, ssd_bytes, ssp_bytes, ssv_bytes, write_sources, write_ssd, write_ssp
from orchestrator.ssp.validate import NS, schema

from test_ssp_validation import fake_fmu, plant_and_controller, unit_definitions

ICD_INSTANCES = ["environment", "vehicle", "sensors", "controller", "servos"]


@pytest.fixture(scope="module")
def built(fmu_dir, tmp_path_factory):
    """``build_all`` into a fresh folder: (ssp folder, [archive paths])."""
    folder = tmp_path_factory.mktemp("ssp")
    return folder, build_all(fmu_dir=fmu_dir, ssp_dir=folder)


def _normalised(system):
    """``system`` without what depends on where it was read from (FMU paths, origin)."""
    return dataclasses.replace(system, origin=None, components=[
        dataclasses.replace(c, fmu=Path(c.fmu).name) for c in system.components])


# -- layout and determinism --------------------------------------------------------

def test_build_all_writes_sources_and_archives(built):
    folder, archives = built
    assert sorted(p.name for p in archives) == sorted(f"{name}.ssp" for name in SCENARIOS)
    for name in ("ledges", "ledges_pid"):
        controller = "LQR" if name == "ledges" else "PID"
        # the controller's design parameters (design, design_model; plant) are bound, so it has a .ssv too
        bound = ["resources/controller.ssv"] if SCENARIOS[name].parameter_values()["controller"] else []
        assert sorted(str(p.relative_to(folder / name)) for p in (folder / name).rglob("*") if p.is_file()) == [
            "SystemStructure.ssd", *bound, "resources/environment.ssv", "resources/sensors.ssv",
            "resources/vehicle.ssv"]
        with zipfile.ZipFile(folder / f"{name}.ssp") as archive:
            names = archive.namelist()
            assert names == sorted(names) == [
                "SystemStructure.ssd", "resources/Environment.fmu", f"resources/{controller}.fmu",
                "resources/ROTV.fmu", "resources/Sensors.fmu", "resources/Servos.fmu", *bound,
                "resources/environment.ssv", "resources/sensors.ssv", "resources/vehicle.ssv"]
            assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}
            # the archive holds exactly the human-readable sources
            for member in ("SystemStructure.ssd", "resources/vehicle.ssv", "resources/environment.ssv"):
                assert archive.read(member) == (folder / name / member).read_bytes()


def test_a_rebuild_gives_identical_bytes_and_leaves_the_files_alone(built, fmu_dir):
    folder, archives = built
    files = [p for p in folder.rglob("*") if p.is_file()]
    before = {p: p.read_bytes() for p in files}
    for p in files:
        os.utime(p, (1_000_000_000, 1_000_000_000))
    build_all(fmu_dir=fmu_dir, ssp_dir=folder)
    assert {p: p.read_bytes() for p in files} == before
    assert {p.stat().st_mtime for p in files} == {1_000_000_000}


# -- SSP 1.0 validity and third-party readers ------------------------------------------

def test_the_ssd_and_ssv_files_are_valid_ssp_1_0(built):
    folder, _ = built
    for ssd in folder.glob("*/SystemStructure.ssd"):
        assert schema("SystemStructureDescription.xsd").validate(etree.parse(str(ssd))), ssd
    for ssv in folder.glob("*/resources/*.ssv"):
        assert schema("SystemStructureParameterValues.xsd").validate(etree.parse(str(ssv))), ssv


def test_fmpy_reads_the_archive(built):
    folder, _ = built
    ssd = read_ssd(str(folder / "ledges.ssp"))  # validates the SSD and every .ssv against the schemas
    assert ssd.name == "ledges"
    assert [c.name for c in ssd.system.elements] == ICD_INSTANCES
    assert len(ssd.system.connections) == sum(len(targets) for _, targets in ICD_CONNECTIONS)
    vehicle = ssd.system.elements[1]
    (binding,) = vehicle.parameterBindings
    assert binding.source == "resources/vehicle.ssv"
    values = {p.name: (p.type, p.value) for p in binding.parameterValues[0].parameters}
    assert values["x0"] == ("Real", "5.0") and values["z0"] == ("Real", "28.84")
    units = {u.name: u for u in ssd.units}
    assert (units["N"].kg, units["N"].m, units["N"].s) == (1, 1, -2)


LIBCOSIM_PROBE = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_ssp_file(sys.argv[1])
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
execution.step(1)
first = execution.status().current_time
execution.simulate_until(int(2e9))
out = {"names": sorted(s.name.decode() for s in execution.slave_infos()), "first_step_ns": first}
for instance, names in (("vehicle", ["x", "x0", "z0"]), ("environment", ["U", "survey_speed"])):
    index = execution.slave_index_from_instance_name(instance)
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    out[instance] = dict(zip(names, observer.last_real_values(index, [refs[n] for n in names])))
print(json.dumps(out))
"""


@pytest.mark.slow
def test_libcosim_loads_and_runs_the_archive(built, tmp_path):
    """libcosim's own SSP parser reads our base step, bindings and connections (in a separate process)."""
    folder, _ = built
    done = subprocess.run([sys.executable, "-c", LIBCOSIM_PROBE, str(folder / "ledges.ssp")], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["names"] == sorted(ICD_INSTANCES)
    assert result["first_step_ns"] == 5_000_000  # osp:FixedStepAlgorithm baseStepSize="0.005"
    assert result["vehicle"]["x0"] == 5.0 and result["vehicle"]["z0"] == 28.84  # the .ssv bindings
    assert result["environment"]["U"] == 5.0
    # 1 s ramp (2.5 m) + 1 s at 5 m/s: the connections environment.U -> vehicle.U work
    assert result["vehicle"]["x"] == pytest.approx(12.5, abs=0.05)


# -- round trip ----------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_write_then_read_gives_the_same_system(name, fmu_dir, tmp_path):
    system = icd_system(SCENARIOS[name], fmu_dir)
    write_ssp(system, tmp_path / f"{name}.ssp")
    back = read_system(tmp_path / f"{name}.ssp", work_dir=tmp_path / "work")
    assert _normalised(back) == _normalised(system)
    write_sources(system, tmp_path / name)
    from_sources = read_system(tmp_path / name, fmu_dir=fmu_dir)
    assert from_sources.components == system.components  # FMUs found in fmu_dir by file name
    assert _normalised(from_sources) == _normalised(system)


def test_round_trip_of_every_parameter_type(tmp_path):
    system = plant_and_controller(tmp_path)
    fake_fmu(system.components[0].fmu, "Plant", inputs=[("u", "rad")], outputs=[("y", "m"), ("yd", "m/s")],
             parameters=[("k", "m"), ("n", None), ("flag", None), ("label", None)],
             types={"n": "Integer", "flag": "Boolean", "label": "String"})
    system.components[0].parameters = {"k": -1.25e-7, "n": -3, "flag": True, "label": "a <b> & \"c\" é"}
    write_ssp(system, tmp_path / "pc.ssp", units=unit_definitions())
    back = read_system(tmp_path / "pc.ssp")
    assert back.component("plant").parameters == system.components[0].parameters
    assert type(back.component("plant").parameters["n"]) is int


# -- the contents --------------------------------------------------------------------

def test_all_icd_connections_are_present(fmu_dir):
    for name in SCENARIOS:
        system = icd_system(SCENARIOS[name], fmu_dir)
        assert [c.name for c in system.components] == ICD_INSTANCES
        pairs = {(c.source, c.target) for c in system.connections}
        expected = {(source, target) for source, targets in ICD_CONNECTIONS for target in targets}
        assert pairs == expected and len(system.connections) == len(expected) == 33
        assert ("vehicle.x", "environment.x") in pairs and ("servos.delta_tail", "sensors.delta_tail") in pairs
        # Exactly the ICD: the controller predicts the flap angles itself (flap_angle_source = 'model').
        assert not any(target.startswith("controller.delta") for _, target in pairs)


def test_connectors_and_units_come_from_the_fmus(fmu_dir, built):
    folder, _ = built
    system = read_system(folder / "ledges.ssp")
    root = etree.fromstring(zipfile.ZipFile(folder / "ledges.ssp").read("SystemStructure.ssd"))
    ssd_units = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib) for u in root.findall("ssd:Units/ssc:Unit", NS)}
    for component in system.components:
        description = read_model_description(str(component.fmu))
        variables = {v.name: v for v in description.modelVariables}
        fmu_ports = {v.name for v in description.modelVariables if v.causality in ("input", "output")}
        assert {c.name for c in component.connectors if c.kind != "parameter"} == fmu_ports
        for connector in component.connectors:
            variable = variables[connector.name]
            assert (connector.kind, connector.type, connector.unit) == (variable.causality, variable.type,
                                                                        variable.unit)
        for unit in description.unitDefinitions:
            if unit.name in ssd_units:
                base = unit.baseUnit
                expected = {k: str(getattr(base, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                            if getattr(base, k)}
                if base.factor != 1.0:
                    expected["factor"] = repr(base.factor)
                assert ssd_units[unit.name] == expected, unit.name
    assert ssd_units["N.m"] == {"kg": "1", "m": "2", "s": "-2"} and ssd_units["rad"] == {"rad": "1"}


def test_step_size_annotations_follow_the_icd(built):
    folder, _ = built
    root = etree.fromstring((folder / "ledges" / "SystemStructure.ssd").read_bytes())
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", repr(COURSE_STOP_TIME))
    (annotation,) = experiment.findall("ssd:Annotations/ssc:Annotation", NS)
    assert annotation.get("type") == "com.opensimulationplatform"
    (step,) = annotation.findall("osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert step.get("baseStepSize") == "0.005"
    hints = {c.get("name"): [h.get("value") for h in c.findall(
        "ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:StepSizeHint", NS)]
        for c in root.findall("ssd:System/ssd:Elements/ssd:Component", NS)}
    assert hints == {"environment": [], "vehicle": [], "sensors": [], "controller": ["0.02"], "servos": []}
    # libcosim matches prefixed names literally and takes any attribute of osp:Algorithm for an algorithm:
    # the usual prefixes, all declared once on the root element
    text = (folder / "ledges" / "SystemStructure.ssd").read_text()
    assert "xmlns" not in text[text.index(">", text.index("<ssd:SystemStructureDescription")):]
    assert root.nsmap == {"ssc": NS["ssc"], "ssd": NS["ssd"], "ssv": NS["ssv"], "osp": NS["osp"]}


def test_scenario_parameter_values(fmu_dir):
    ledges = icd_system(SCENARIOS["ledges"], fmu_dir)
    assert ledges.component("vehicle").parameters == {"x0": 5.0, "z0": 28.84}
    assert seabed_depth_at(5.0) - 1.0 == pytest.approx(28.84)
    environment = ledges.component("environment").parameters
    assert environment["profile"] == "ledges" and environment["survey_speed"] == 5.0
    assert environment["disturbance_sigma"] == 0.0 and environment["ramp_time"] == 1.0
    assert ledges.component("controller").fmu.name == "LQR.fmu"
    assert ledges.component("controller").step_size == 0.02
    assert icd_system(SCENARIOS["ledges_pid"], fmu_dir).component("controller").fmu.name == "PID.fmu"
    assert all(type(v) is float for v in ledges.component("vehicle").parameters.values())


def test_the_stop_time_covers_every_feature_of_the_course():
    with open(LEDGES_PROFILE, newline="") as handle:
        rows = [(float(x), float(d)) for x, d in list(csv.reader(handle))[1:]]
    changing = [x1 for (x0, d0), (x1, d1) in zip(rows, rows[1:]) if abs(d1 - d0) > 1e-9]
    first, last = changing[0], changing[-1]
    assert 11 < first < 12 and 114 < last < 116

    def x_at(t, x0=5.0, speed=5.0, ramp=1.0):
        return x0 + speed * t * t / (2 * ramp) if t < ramp else x0 + speed * ramp / 2 + speed * (t - ramp)

    assert x_at(21.0) == pytest.approx(107.5) and x_at(21.0) < last  # the paper's 21 s stops before the up-ledge
    assert x_at(COURSE_STOP_TIME) >= last + 2.0 * 5.0  # ours passes it and leaves >= 2 s of flat to settle
    assert SCENARIOS["ledges"].stop_time == SCENARIOS["ledges_pid"].stop_time == COURSE_STOP_TIME


# -- data-driven scenarios -------------------------------------------------------------

def test_a_new_scenario_is_a_few_lines_of_data(fmu_dir):
    disturbed = Scenario("ledges_disturbed", "LQR with disturbances",
                         parameters={"environment": {"disturbance_sigma": 0.4, "seed": 3}})
    system = icd_system(disturbed, fmu_dir)
    assert system.component("environment").parameters["disturbance_sigma"] == 0.4
    assert system.component("environment").parameters["seed"] == 3.0  # coerced to the FMU's Real
    flat = Scenario("flat", "flat seabed", base={"profile": "flat", "altitude": 1.5})
    assert icd_system(flat, fmu_dir).component("vehicle").parameters["z0"] == pytest.approx(29.84 - 1.5)


def test_scenario_mistakes_are_reported_together(fmu_dir):
    wrong = Scenario("wrong", "typos", controller="LQR",
                     parameters={"environment": {"disturbance_sgima": 0.4}, "vehicle": {"x00": 1.0}})
    with pytest.raises(InputError) as caught:
        icd_system(wrong, fmu_dir)
    text = str(caught.value)
    assert "environment.disturbance_sgima" in text and "vehicle.x00" in text
    with pytest.raises(InputError, match="not an ICD instance"):
        icd_system(Scenario("x", "x", parameters={"vehicel": {}}), fmu_dir)


def test_missing_fmus_are_reported_once_each(tmp_path):
    with pytest.raises(InputError) as caught:
        icd_system(SCENARIOS["ledges"], tmp_path)
    assert len(caught.value.problems) == 5
    assert all("does not exist" in p.message and "make fmus" in p.hint for p in caught.value.problems)


def test_the_builder(tmp_path):
    plant = fake_fmu(tmp_path / "Plant.fmu", "Plant", inputs=[("u", "rad")], outputs=[("y", "m")],
                     parameters=[("k", "m")])
    system = (SystemBuilder("tiny", stop_time=2.0)
              .add("a", plant, parameters={"k": 1})
              .add("b", plant, step_size=0.01)
              .connect("a.y", "b.u").build(check=False))
    assert system.component("a").parameters == {"k": 1.0}
    assert [c.name for c in system.component("a").connectors] == ["u", "y", "k"]
    # one FMU used by two instances is packed once
    with zipfile.ZipFile(__import__("io").BytesIO(ssp_bytes(system, units=unit_definitions()))) as archive:
        assert archive.namelist() == ["SystemStructure.ssd", "resources/Plant.fmu", "resources/a.ssv"]
    with pytest.raises(InputError, match="output to an output"):
        SystemBuilder("bad").add("a", plant).add("b", plant).connect("a.y", "b.y").build()


# -- writer input checks ---------------------------------------------------------------

def test_write_sources_removes_stale_parameter_files(tmp_path):
    system = plant_and_controller(tmp_path)
    write_sources(system, tmp_path / "src", unit_definitions())
    (tmp_path / "src" / "resources" / "old.ssv").write_text("stale")
    system.components[0].parameters = {}
    write_sources(system, tmp_path / "src", unit_definitions())
    assert list((tmp_path / "src" / "resources").glob("*")) == []


def test_the_writer_refuses_what_it_cannot_write(tmp_path):
    system = plant_and_controller(tmp_path)
    system.components[0].parameters["k"] = float("inf")
    with pytest.raises(InputError, match="not finite"):
        write_sources(system, tmp_path / "x", unit_definitions())
    system = plant_and_controller(tmp_path)
    with pytest.raises(InputError, match="unit 'rad'"):
        ssd_bytes(system, {k: v for k, v in unit_definitions().items() if k != "rad"})
    system.components[0].source = "../Plant.fmu"
    with pytest.raises(InputError, match="'..'"):
        ssd_bytes(system, unit_definitions())
    with pytest.raises(InputError, match="list"):
        ssv_bytes({"k": [1.0]})
    system = plant_and_controller(tmp_path)
    system.components[1].fmu = tmp_path / "missing.fmu"
    with pytest.raises(InputError, match="does not exist"):
        write_ssp(system, tmp_path / "pc.ssp", units=unit_definitions())
    assert not (tmp_path / "pc.ssp").exists()


def test_write_ssd_reads_units_from_the_fmus(tmp_path):
    system = plant_and_controller(tmp_path)
    path = write_ssd(system, tmp_path / "only.ssd")  # units from the fake FMUs' UnitDefinitions
    units = {u.get("name") for u in etree.parse(str(path)).getroot().findall("ssd:Units/ssc:Unit", NS)}
    assert units == {"m", "m/s", "rad"}
