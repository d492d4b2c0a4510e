"""Semantic checks of SSP systems (orchestrator.ssp.validate), on crafted SSDs and FMU descriptions.

The helpers at the top (fake FMUs holding only a modelDescription.xml, a small
two-component system written as an SSP folder) are also used by the other
``test_ssp_*`` files.
"""

import zipfile
from pathlib import Path

import pytest

from orchestrator.errors import InputError
from orchestrator.ssp import UnitDefinition, algebraic_loops, check_system, read_system, validate_system, write_sources
from orchestrator.fmi.model_description import load_model_description
from orchestrator.model.system import Component, Connection, Connector, System

UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "s": {"s": 1}}


def unit_definitions(names=UNITS):
    """``UnitDefinition``s for the writer, from ``{name: {base: exponent}}``."""
    order = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
    return {name: UnitDefinition(name, tuple(exps.get(b, 0) for b in order)) for name, exps in names.items()}


def fake_model_description(name, inputs=(), outputs=(), parameters=(), dependencies=None, units=None,
                           types=None, doctype=""):
    """A minimal valid FMI 2.0 co-simulation modelDescription.xml.

    ``inputs``/``outputs``/``parameters`` are ``(name, unit)`` pairs (unit may be
    None); ``dependencies`` maps an output to the inputs listed in its
    ``dependencies`` attribute (absent outputs get no attribute); ``types``
    maps a variable to a type other than Real.
    """
    units = UNITS if units is None else units
    types = types or {}
    variables, index = [], {}
    for causality, entries in (("parameter", parameters), ("input", inputs), ("output", outputs)):
        for variable, unit in entries:
            index[variable] = len(variables) + 1
            extra = {"parameter": ' variability="fixed" initial="exact"',
                     "output": ' initial="exact"'}.get(causality, "")
            kind = types.get(variable, "Real")
            if kind == "Real":
                body = f'<Real start="0"{f" unit={chr(34)}{unit}{chr(34)}" if unit else ""}/>'
            elif kind == "String":
                body = '<String start=""/>'
            else:
                body = f'<{kind} start="{"false" if kind == "Boolean" else 0}"/>'
            variables.append(f'<ScalarVariable name="{variable}" valueReference="{len(variables)}" '
                             f'causality="{causality}"{extra}>{body}</ScalarVariable>')
    used = sorted({u for _, u in (*inputs, *outputs, *parameters) if u})
    unit_xml = "".join('<Unit name="%s"><BaseUnit %s/></Unit>'
                       % (u, " ".join(f'{k}="{v}"' for k, v in units[u].items())) for u in used)
    unknowns = []
    for variable, _ in outputs:
        listed = (dependencies or {}).get(variable)
        attribute = "" if listed is None else f' dependencies="{" ".join(str(index[d]) for d in listed)}"'
        unknowns.append(f'<Unknown index="{index[variable]}"{attribute}/>')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n{doctype}'
            f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{0-0-0-0-{len(name)}}}">\n'
            f'<CoSimulation modelIdentifier="{name}"/>\n'
            + (f"<UnitDefinitions>{unit_xml}</UnitDefinitions>\n" if unit_xml else "")
            + f"<ModelVariables>\n{chr(10).join(variables)}\n</ModelVariables>\n"
            + f"<ModelStructure>{'<Outputs>' + ''.join(unknowns) + '</Outputs>' if unknowns else ''}</ModelStructure>\n"
            + "</fmiModelDescription>\n")


def fake_fmu(path, name, **description):
    """A zip named ``path`` holding only a fake modelDescription.xml (enough for reading and validating)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", fake_model_description(name, **description))
    return path


def plant_and_controller(folder, plant_dependencies=None, ctrl_dependencies=None):
    """Two fake FMUs in ``folder/resources`` and a valid system using them.

    plant (Plant.fmu): input u [rad], outputs y [m], yd [m/s], parameter k [m]
    ctrl (Ctrl.fmu, 50 Hz): input y [m], output u [rad]; ctrl.u -> plant.u, plant.y -> ctrl.y
    """
    folder = Path(folder)
    plant = fake_fmu(folder / "resources" / "Plant.fmu", "Plant", inputs=[("u", "rad")],
                     outputs=[("y", "m"), ("yd", "m/s")], parameters=[("k", "m"), ("n", None)],
                     dependencies=plant_dependencies)
    ctrl = fake_fmu(folder / "resources" / "Ctrl.fmu", "Ctrl", inputs=[("y", "m")], outputs=[("u", "rad")],
                    dependencies=ctrl_dependencies)
    system = System(
        name="pc",
        components=[
            Component("plant", plant, "resources/Plant.fmu", None, {"k": 2.5},
                      [Connector("u", "input", "Real", "rad"), Connector("y", "output", "Real", "m"),
                       Connector("yd", "output", "Real", "m/s"), Connector("k", "parameter", "Real", "m")]),
            Component("ctrl", ctrl, "resources/Ctrl.fmu", 0.02, {},
                      [Connector("y", "input", "Real", "m"), Connector("u", "output", "Real", "rad")]),
        ],
        connections=[Connection("ctrl", "u", "plant", "u"), Connection("plant", "y", "ctrl", "y")],
        base_step=0.005, start_time=0.0, stop_time=1.0, description="plant and controller")
    return system


def write_folder(folder, system=None, **kwargs):
    """Write ``system`` (default: :func:`plant_and_controller`) as SSP sources into ``folder``; the SSD path."""
    system = system or plant_and_controller(folder, **kwargs)
    write_sources(system, folder, unit_definitions())
    return Path(folder) / "SystemStructure.ssd"


def edit(path, old, new, count=1):
    """Replace ``old`` by ``new`` in the text file ``path`` (``old`` must occur)."""
    text = Path(path).read_text()
    assert old in text, f"{old!r} not in {path}"
    Path(path).write_text(text.replace(old, new, count))


def problems_of(path, **kwargs):
    """The problems read_system reports for ``path`` (it must raise InputError)."""
    with pytest.raises(InputError) as caught:
        read_system(path, **kwargs)
    for problem in caught.value.problems:
        assert "\n" not in str(problem)
    return caught.value.problems


def one(problems, *words):
    """The one problem whose text contains all ``words``."""
    found = [p for p in problems if all(w in str(p) for w in words)]
    assert len(found) == 1, f"{words} in {[str(p) for p in problems]}"
    return found[0]


# -- the base case -----------------------------------------------------------------

def test_the_crafted_system_is_valid(tmp_path):
    ssd = write_folder(tmp_path)
    system = read_system(tmp_path)
    assert system.component("plant").parameters == {"k": 2.5}
    assert system.component("ctrl").step_size == 0.02
    assert validate_system(system) == []
    assert read_system(ssd).components == system.components


# -- schema ----------------------------------------------------------------------

def test_schema_violations_are_reported_with_file_and_line(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'kind="output"', 'kind="sideways"')
    problem = one(problems_of(tmp_path), "sideways")
    assert problem.file == str(ssd)
    assert "(line " in problem.element and "ssd:Connector" in problem.element
    assert "schema" in problem.message


def test_a_document_of_another_kind_is_refused(tmp_path):
    (tmp_path / "SystemStructure.ssd").write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'version="1.0" name="x"><ssv:Parameters/></ssv:ParameterSet>')
    problems = problems_of(tmp_path)
    assert problems and all(p.file == str(tmp_path / "SystemStructure.ssd") for p in problems)


# -- connections -----------------------------------------------------------------

def test_connection_to_an_unknown_instance(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'endElement="plant"', 'endElement="plnat"')
    problem = one(problems_of(tmp_path), "plnat")
    assert problem.file == str(ssd)
    assert problem.element.startswith("ssd:Connection ctrl.u -> plnat.u (line ")
    assert "does not exist" in problem.message and "plant" in problem.hint


def test_connection_to_an_unknown_connector(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'endConnector="y"', 'endConnector="why"')
    problem = one(problems_of(tmp_path), "why")
    assert "ssd:Connection plant.y -> ctrl.why" in problem.element
    assert "'ctrl' has no connector 'why'" in problem.message


def test_an_input_fed_twice(tmp_path):
    system = plant_and_controller(tmp_path)
    system.connections.append(Connection("plant", "yd", "ctrl", "y"))
    problems = validate_system(system)
    problem = one(problems, "fed 2 times")
    assert "ctrl.y" in problem.message and "plant.y" in problem.message and "plant.yd" in problem.message
    # the unit mismatch of the extra connection is found in the same pass
    one(problems, "unit 'm/s' to unit 'm'")


@pytest.mark.parametrize("connection, words", [
    (Connection("plant", "y", "ctrl", "u"), "an output to an output"),
    (Connection("ctrl", "y", "plant", "u"), "an input to an input"),
    (Connection("plant", "u", "ctrl", "u"), "from an input to an output"),
    (Connection("plant", "y", "plant", "k"), "a output to a parameter"),
])
def test_connection_directions(tmp_path, connection, words):
    system = plant_and_controller(tmp_path)
    system.connections.append(connection)
    problem = one(validate_system(system), words)
    assert problem.file == "system 'pc'"
    assert problem.element == f"ssd:Connection {connection.source} -> {connection.target}"


def test_type_and_unit_mismatches(tmp_path):
    system = plant_and_controller(tmp_path)
    system.components[1].connectors[0] = Connector("y", "input", "Integer", None)
    assert "connects a Real to a Integer" in str(one(validate_system(system), "Integer", "ssd:Connection"))
    system = plant_and_controller(tmp_path)
    system.components[1].connectors[0] = Connector("y", "input", "Real", "m/s")
    problems = validate_system(system)
    one(problems, "connects unit 'm' to unit 'm/s'")
    # ... and the SSD now disagrees with the FMU as well
    one(problems, "ssd:Connector 'ctrl.y'", "has unit 'm/s' but the FMU")


# -- FMUs ------------------------------------------------------------------------

def test_a_missing_fmu_resource(tmp_path):
    write_folder(tmp_path)
    (tmp_path / "resources" / "Ctrl.fmu").unlink()
    problem = one(problems_of(tmp_path), "missing")
    assert problem.element.startswith("ssd:Component 'ctrl' (line ")
    assert "resources/Ctrl.fmu" in problem.message
    # the same folder with an FMU folder to fall back on is fine
    fake_fmu(tmp_path / "fmus" / "Ctrl.fmu", "Ctrl", inputs=[("y", "m")], outputs=[("u", "rad")])
    assert read_system(tmp_path, fmu_dir=tmp_path / "fmus").component("ctrl").fmu == tmp_path / "fmus" / "Ctrl.fmu"


def test_an_fmu_without_the_connector_or_with_another_kind(tmp_path):
    system = plant_and_controller(tmp_path)
    fake_fmu(system.components[1].fmu, "Ctrl", inputs=[("y", "m")], outputs=[("v", "rad")])
    problem = one(validate_system(system), "has no variable 'u'")
    assert problem.element == "ssd:Connector 'ctrl.u'"
    system = plant_and_controller(tmp_path)
    fake_fmu(system.components[1].fmu, "Ctrl", inputs=[("y", "m"), ("u", "rad")])
    problem = one(validate_system(system), "is declared output but is a input")
    assert 'kind="input"' in problem.hint


def test_an_fmu_that_is_not_an_fmu(tmp_path):
    system = plant_and_controller(tmp_path)
    with zipfile.ZipFile(system.components[1].fmu, "w") as archive:
        archive.writestr("readme.txt", "no model description")
    one(validate_system(system), "modelDescription.xml", "missing")
    with zipfile.ZipFile(system.components[1].fmu, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription fmiVersion='2.0'/>")
    one(validate_system(system), "not a valid FMI model description")


def test_the_ssd_unit_definition_must_match_the_fmu(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, '<ssc:BaseUnit m="1" s="-1"/>', '<ssc:BaseUnit m="1" s="-2"/>')
    problem = one(problems_of(tmp_path), "ssc:Unit 'm/s'")
    assert "m=1 s=-2" in problem.message and "m=1 s=-1" in problem.message


def test_a_connector_unit_must_be_defined_in_the_ssd(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, '<ssc:Real unit="m/s"/>', '<ssc:Real unit="furlong/fortnight"/>')
    problems = problems_of(tmp_path)
    one(problems, "ssd:Connector 'plant.yd'", "ssd:Units does not define")
    one(problems, "ssd:Connector 'plant.yd'", "but the FMU")


# -- step sizes ------------------------------------------------------------------

@pytest.mark.parametrize("hint, ok", [(0.005, True), (0.02, True), (0.015000000000000001, True), (1.0, True),
                                      (0.013, False), (0.0025, False), (0.0, False), (-0.02, False),
                                      (float("nan"), False), (0.02 * (1 + 1e-6), False)])
def test_step_size_hint_must_be_a_whole_multiple_of_the_base_step(tmp_path, hint, ok):
    system = plant_and_controller(tmp_path)
    system.components[1].step_size = hint
    problems = [p for p in validate_system(system) if "StepSizeHint" in p.element]
    assert (problems == []) == ok, problems
    if not ok:
        assert problems[0].element == "osp:StepSizeHint of 'ctrl'"


def test_step_size_problem_names_the_line(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'osp:StepSizeHint value="0.02"', 'osp:StepSizeHint value="0.013"')
    problem = one(problems_of(tmp_path), "osp:StepSizeHint")
    assert "(line " in problem.element and "0.013" in problem.message and "0.015" in problem.hint


def test_a_missing_base_step_is_a_problem_with_a_hint(tmp_path):
    ssd = write_folder(tmp_path)
    text = ssd.read_text()
    start, end = text.index("    <ssd:Annotations>\n      <ssc:Annotation type=\"com.opensimulationplatform\">\n"
                            "        <osp:Algorithm>"), text.index("</ssd:DefaultExperiment>")
    ssd.write_text(text[:start] + text[end:])
    problems = problems_of(tmp_path)
    problem = one(problems, "base step")
    assert problem.element.startswith("ssd:DefaultExperiment (line ")
    assert 'baseStepSize="0.005"' in problem.hint and "osp:Algorithm" in problem.hint
    assert len(problems) == 1


def test_a_bare_fixed_step_algorithm_needs_the_osp_algorithm_wrapper(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, "<osp:Algorithm>", "")
    edit(ssd, "</osp:Algorithm>", "")
    problem = one(problems_of(tmp_path), "osp:Algorithm")
    assert "libcosim" in problem.message


def test_a_missing_stop_time(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, ' stopTime="1.0"', "")
    assert "stopTime" in str(one(problems_of(tmp_path), "stopTime"))


# -- parameters ------------------------------------------------------------------

def test_parameters_the_fmu_does_not_have(tmp_path):
    system = plant_and_controller(tmp_path)
    system.components[0].parameters.update({"kk": 1.0, "y": 1.0, "n": 3})
    problems = validate_system(system)
    problem = one(problems, "'plant.kk'")
    assert problem.element == "ssv:Parameter 'plant.kk'" and "has no variable 'kk'" in problem.message
    one(problems, "'plant.y'", "is a output")
    one(problems, "'plant.n'", "int value 3 but is a Real", "ssv:Real")


def test_parameter_problems_name_the_ssv_file(tmp_path):
    write_folder(tmp_path)
    ssv = tmp_path / "resources" / "plant.ssv"
    edit(ssv, 'name="k"', 'name="kay"')
    edit(ssv, 'unit="m"', 'unit="s"')
    problems = problems_of(tmp_path)
    problem = one(problems, "has no variable 'kay'")
    assert problem.file == str(ssv) and problem.element == "ssv:Parameter 'plant.kay' (line 4)"
    problem = one(problems, "kay", "uses unit 's'")
    assert problem.file == str(ssv) and problem.element == "ssv:Parameter 'plant.kay' (line 4)"


def test_a_parameter_in_another_unit(tmp_path):
    write_folder(tmp_path)
    edit(tmp_path / "resources" / "plant.ssv", 'unit="m"', 'unit="s"')
    edit(tmp_path / "resources" / "plant.ssv", "</ssv:Units>",
         '<ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit></ssv:Units>')
    problem = one(problems_of(tmp_path), "plant.k")
    assert "given in 's'" in problem.message and "'m'" in problem.message


# -- algebraic loops -------------------------------------------------------------

def test_explicit_feedthrough_on_every_component_of_a_cycle_is_an_algebraic_loop(tmp_path):
    ssd = write_folder(tmp_path, plant_dependencies={"y": ["u"]}, ctrl_dependencies={"u": ["y"]})
    problem = one(problems_of(tmp_path), "algebraic loop")
    assert problem.file == str(ssd)
    assert "ctrl.u -> plant.u -> plant.y -> ctrl.y -> ctrl.u" in problem.message


@pytest.mark.parametrize("plant, ctrl", [
    (None, None),                      # pythonfmu style: no dependencies attribute -> no declared feedthrough
    ({"y": ["u"]}, None),              # only one component passes through
    ({"y": ["u"]}, {"u": []}),         # dependencies="" declares none
    ({"yd": ["u"]}, {"u": ["y"]}),     # feedthrough to an output that is not on the cycle
])
def test_no_algebraic_loop_without_feedthrough_all_around(tmp_path, plant, ctrl):
    write_folder(tmp_path, plant_dependencies=plant, ctrl_dependencies=ctrl)
    system = read_system(tmp_path)
    assert validate_system(system) == []


def test_algebraic_loops_function_on_three_components(tmp_path):
    a = load_model_description(fake_fmu(tmp_path / "A.fmu", "A", inputs=[("i", None)], outputs=[("o", None)],
                                        dependencies={"o": ["i"]}))
    system = System("abc", [Component(n, Path(f"{n}.fmu")) for n in "abc"],
                    [Connection("a", "o", "b", "i"), Connection("b", "o", "c", "i"), Connection("c", "o", "a", "i")])
    assert algebraic_loops(system, {"a": a, "b": a, "c": a}) == [
        ["a.i", "a.o", "b.i", "b.o", "c.i", "c.o", "a.i"]]
    assert algebraic_loops(system, {"a": a, "b": a}) == []


# -- unsupported SSP features ----------------------------------------------------

@pytest.mark.parametrize("old, new, words", [
    ('<ssd:Connection startElement="ctrl" startConnector="u" endElement="plant" endConnector="u"/>',
     '<ssd:Connection startElement="ctrl" startConnector="u" endElement="plant" endConnector="u">'
     '<ssc:LinearTransformation factor="2"/></ssd:Connection>', "ssc:LinearTransformation"),
    ('<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/plant.ssv"/>',
     '<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="resources/plant.ssv">'
     '<ssd:ParameterMapping source="resources/map.ssm"/></ssd:ParameterBinding>', "ssd:ParameterMapping"),
    ('source="resources/plant.ssv"', 'source="resources/plant.ssv" prefix="plant."', "prefix"),
    ('source="resources/plant.ssv"', 'source="plant.ssv" sourceBase="component"', "sourceBase"),
    ("</ssd:Elements>", '<ssd:System name="inner"/></ssd:Elements>', "nested systems"),
    ("</ssd:Elements>", '<ssd:SignalDictionaryReference name="bus" dictionary="d"/></ssd:Elements>',
     "ssd:SignalDictionaryReference"),
    ("  </ssd:System>", '<ssd:SignalDictionaries><ssd:SignalDictionary name="d"/></ssd:SignalDictionaries>'
     "</ssd:System>", "signal dictionaries"),
    ('<ssd:Elements>', '<ssd:Connectors><ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>'
     '</ssd:Connectors><ssd:Elements>', "connectors of the system itself"),
    ('startElement="ctrl" ', "", "no startElement/endElement"),
    ('<ssc:Real unit="m/s"/>', '<ssc:Enumeration name="e"/>', "ssc:Enumeration"),
    ('<ssc:Real unit="m/s"/>', '', "has no type"),
    ('name="yd" kind="output"', 'name="yd" kind="calculatedParameter"', "calculatedParameter"),
    ('type="application/x-fmu-sharedlibrary" source="resources/Ctrl.fmu"',
     'type="application/x-ssp-package" source="resources/Ctrl.ssp"', "only FMUs"),
    ('<osp:StepSizeHint value="0.02"/>', '<osp:Hint value="0.02"/>', "osp:Hint"),
])
def test_unsupported_features_are_problems_never_ignored(tmp_path, old, new, words):
    ssd = write_folder(tmp_path)
    edit(ssd, old, new)
    problem = one(problems_of(tmp_path), words)
    assert problem.file == str(ssd) and "(line " in problem.element


def test_foreign_annotations_and_geometry_are_ignored(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, "</ssd:Connectors>", '</ssd:Connectors><ssd:ElementGeometry x1="0" y1="0" x2="1" y2="1"/>')
    # the first OSP annotation in the file is the controller's step-size hint
    edit(ssd, '<ssc:Annotation type="com.opensimulationplatform">',
         '<ssc:Annotation type="org.example.tool"><x xmlns="urn:x"/></ssc:Annotation>'
         '<ssc:Annotation type="com.opensimulationplatform">')
    system = read_system(tmp_path)
    assert system.component("ctrl").step_size == 0.02


# -- all problems in one pass ----------------------------------------------------

def test_every_problem_is_reported_in_one_pass(tmp_path):
    ssd = write_folder(tmp_path)
    edit(ssd, 'endElement="plant"', 'endElement="plnat"')
    edit(ssd, 'osp:StepSizeHint value="0.02"', 'osp:StepSizeHint value="0.013"')
    edit(ssd, '<ssc:Real unit="m/s"/>', '<ssc:Real unit="m/s"/></ssd:Connector>'
              '<ssd:Connector name="w" kind="output"><ssc:Real unit="m"/>')
    edit(tmp_path / "resources" / "plant.ssv", 'name="k"', 'name="kay"')
    problems = problems_of(tmp_path)
    for words in ("plnat", "StepSizeHint", "has no variable 'w'", "kay"):
        one(problems, words)


def test_check_system_raises_and_passes(tmp_path):
    system = plant_and_controller(tmp_path)
    assert check_system(system) is system
    system.stop_time = -1.0
    with pytest.raises(InputError, match="stopTime -1.0 is not after startTime 0.0"):
        check_system(system)
