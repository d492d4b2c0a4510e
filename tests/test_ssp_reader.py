"""Reading SSPs: archives, folders and bare SSDs; parameter sets; annotations; work folders."""

import zipfile
from pathlib import Path

import pytest

from orchestrator.errors import InputError
from orchestrator.ssp import read_system, source_info, write_ssp

from test_ssp_validation import edit, fake_fmu, one, plant_and_controller, problems_of, unit_definitions, write_folder


def _ssp(tmp_path):
    system = plant_and_controller(tmp_path / "src")
    return write_ssp(system, tmp_path / "pc.ssp", units=unit_definitions()), system


def test_archive_folder_and_ssd_give_the_same_system(tmp_path):
    ssp, written = _ssp(tmp_path)
    folder = tmp_path / "folder"
    write_folder(folder)
    from_archive = read_system(ssp, work_dir=tmp_path / "work")
    from_folder = read_system(folder)
    from_ssd = read_system(folder / "SystemStructure.ssd")
    for system in (from_archive, from_folder, from_ssd):
        assert [c.name for c in system.components] == ["plant", "ctrl"]
        assert [(c.parameters, c.step_size, c.connectors, c.source) for c in system.components] == [
            (c.parameters, c.step_size, c.connectors, c.source) for c in written.components]
        assert system.connections == written.connections
        assert (system.base_step, system.start_time, system.stop_time, system.name, system.description) == (
            0.005, 0.0, 1.0, "pc", "plant and controller")
    assert from_archive.origin == ssp and from_ssd.origin == folder / "SystemStructure.ssd"
    assert from_folder.component("plant").fmu == folder / "resources" / "Plant.fmu"


def test_an_archive_is_extracted_below_the_work_folder_and_named_in_problems(tmp_path):
    ssp, _ = _ssp(tmp_path)
    work = tmp_path / "work"
    system = read_system(ssp, work_dir=work)
    info = source_info(system)
    assert info.folder.parent == work and system.component("ctrl").fmu == info.folder / "resources" / "Ctrl.fmu"
    assert info.ssd == f"{ssp} (SystemStructure.ssd)"
    assert info.fmu_display["ctrl"] == f"{ssp} (resources/Ctrl.fmu)"
    # a second read gets its own folder
    read_system(ssp, work_dir=work)
    assert len(list(work.iterdir())) == 2


def test_a_failed_read_removes_its_extraction_folder(tmp_path):
    ssp, _ = _ssp(tmp_path)
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(broken, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "SystemStructure.ssd":
                data = data.replace(b'endElement="plant"', b'endElement="plnat"')
            target.writestr(info, data)
    work = tmp_path / "work"
    problem = one(problems_of(broken, work_dir=work), "plnat")
    assert problem.file == f"{broken} (SystemStructure.ssd)"
    assert list(work.iterdir()) == []


def test_a_default_temporary_folder_is_used_without_work_dir(tmp_path):
    ssp, _ = _ssp(tmp_path)
    system = read_system(ssp)
    folder = source_info(system).folder
    try:
        assert folder.is_dir() and tmp_path not in folder.parents
    finally:
        import shutil
        shutil.rmtree(folder)


def test_inline_parameter_values_and_all_value_types(tmp_path):
    ssd = write_folder(tmp_path)
    fake_fmu(tmp_path / "resources" / "Plant.fmu", "Plant", inputs=[("u", "rad")], outputs=[("y", "m"), ("yd", "m/s")],
             parameters=[("k", "m"), ("n", None), ("flag", None), ("label", None)],
             types={"n": "Integer", "flag": "Boolean", "label": "String"})
    edit(ssd, '<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/plant.ssv"/>',
         '<ssd:ParameterBinding source="resources/plant.ssv"/>'
         '<ssd:ParameterBinding><ssd:ParameterValues>'
         '<ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>'
         '<ssv:Parameter name="n"><ssv:Integer value=" -7 "/></ssv:Parameter>'
         '<ssv:Parameter name="flag"><ssv:Boolean value="1"/></ssv:Parameter>'
         '<ssv:Parameter name="label"><ssv:String value="a b"/></ssv:Parameter>'
         '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>')
    assert read_system(tmp_path).component("plant").parameters == {"k": 2.5, "n": -7, "flag": True, "label": "a b"}


def test_bad_parameter_values(tmp_path):
    write_folder(tmp_path)
    ssv = tmp_path / "resources" / "plant.ssv"
    edit(ssv, 'value="2.5"', 'value="INF"')
    problem = one(problems_of(tmp_path), "not a finite number")
    assert problem.file == str(ssv) and problem.element.startswith("ssv:Parameter 'plant.k' (line ")
    edit(ssv, 'value="INF"', 'value="two"')
    problem = one(problems_of(tmp_path), "schema violation")
    assert problem.file == str(ssv)


def test_a_parameter_bound_twice(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, '<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/plant.ssv"/>',
         '<ssd:ParameterBinding source="resources/plant.ssv"/><ssd:ParameterBinding source="resources/plant.ssv"/>')
    assert "bound more than once" in one(problems_of(tmp_path), "plant.k").message


@pytest.mark.parametrize("old, new, words", [
    ('source="resources/plant.ssv"', 'source="resources/nothing.ssv"', "is missing"),
    ('source="resources/plant.ssv"/>', 'source="resources/plant.ssv"><ssd:ParameterValues/></ssd:ParameterBinding>',
     "both a source and inline"),
    (' type="application/x-ssp-parameter-set" source="resources/plant.ssv"', "", "neither a source"),
    ('type="application/x-ssp-parameter-set"', 'type="text/csv"', "only SSP parameter sets"),
])
def test_binding_problems(tmp_path, old, new, words):
    ssd = write_folder(tmp_path)
    edit(ssd, old, new)
    problem = one(problems_of(tmp_path), words)
    assert problem.file == str(ssd) and problem.element.startswith("ssd:ParameterBinding of 'plant' (line ")


def test_the_parameter_file_must_be_a_parameter_set(tmp_path):
    write_folder(tmp_path)
    (tmp_path / "resources" / "plant.ssv").write_text("<notaparameterset/>")
    problem = problems_of(tmp_path)[0]
    assert problem.file == str(tmp_path / "resources" / "plant.ssv")


@pytest.mark.parametrize("old, new, words", [
    ('baseStepSize="0.005"', 'baseStepSize="fast"', "is not a number"),
    ('baseStepSize="0.005"', "", "has no baseStepSize"),
    ('<osp:FixedStepAlgorithm baseStepSize="0.005"/>',
     '<osp:FixedStepAlgorithm baseStepSize="0.005"/><osp:FixedStepAlgorithm baseStepSize="0.01"/>',
     "more than once"),
    ('<osp:FixedStepAlgorithm baseStepSize="0.005"/>', '<osp:EccoAlgorithm/>', "only osp:FixedStepAlgorithm"),
    ('<osp:FixedStepAlgorithm baseStepSize="0.005"/>', "", "names no algorithm"),
    ('baseStepSize="0.005"', 'baseStepSize="-0.005"', "not a positive finite number"),
    ('stopTime="1.0"', 'stopTime="0.0"', "is not after startTime"),
])
def test_experiment_problems(tmp_path, old, new, words):
    ssd = write_folder(tmp_path)
    edit(ssd, old, new)
    problem = one(problems_of(tmp_path), words)
    assert problem.file == str(ssd) and "(line " in problem.element


def test_defaults_and_optional_parts(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'startTime="0.0" ', "")
    edit(ssd, ' description="plant and controller"', "")
    system = read_system(tmp_path)
    assert system.start_time == 0.0 and system.description == ""
    assert system.component("plant").step_size is None


def test_validate_false_reads_without_opening_fmus(tmp_path):
    write_folder(tmp_path)
    (tmp_path / "resources" / "Plant.fmu").write_bytes(b"not a zip")
    problems = problems_of(tmp_path)
    assert any("not a zip archive" in p.message for p in problems)
    system = read_system(tmp_path, validate=False)
    assert system.component("plant").parameters == {"k": 2.5}


def test_not_an_ssp(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    assert "not a zip archive" in problems_of(text)[0].message
    folder = tmp_path / "empty"
    folder.mkdir()
    problem = problems_of(folder)[0]
    assert problem.file == str(folder / "SystemStructure.ssd") and "does not exist" in problem.message


def test_problems_render_as_one_line_each(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'endElement="plant"', 'endElement="plnat"')
    edit(ssd, 'endConnector="y"', 'endConnector="why"')
    with pytest.raises(InputError) as caught:
        read_system(tmp_path)
    lines = str(caught.value).splitlines()
    assert len(lines) == len(caught.value.problems) == 2
    assert all(line.startswith(f"{ssd}: ssd:Connection ") for line in lines)
    assert all("; " in line for line in lines)
    assert Path(ssd).read_text().count("plnat") == 1  # reading never writes
