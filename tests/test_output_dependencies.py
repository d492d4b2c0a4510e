"""Every output of every FMU declares its direct input dependencies, and the declaration is true.

The probe: after a step, set each input to another value without stepping and
read every output. An output that changes depends directly on that input; the
model description must list exactly those inputs (``dependencies``, FMI 2.0
ModelStructure), and an output with no such input must say so with
``dependencies=""``.
"""

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import FMU_NAMES


def declared_dependencies(description):
    """``{output: {input names}}`` as the model description declares them (None: not declared)."""
    return {unknown.variable.name: None if unknown.dependencies is None else
            {v.name for v in unknown.dependencies if v.causality == "input"} for unknown in description.outputs}


def probed_dependencies(path, description, delta=0.37):
    """``{output: {inputs whose change, without a step, changes it}}``, measured on the FMU."""
    unzipped = extract(str(path))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, instanceName="probe",
                    modelIdentifier=description.coSimulation.modelIdentifier)
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.005)
        outputs = [v for v in description.modelVariables if v.causality == "output" and v.type == "Real"]
        inputs = [v for v in description.modelVariables if v.causality == "input" and v.type == "Real"]
        refs = [v.valueReference for v in outputs]
        before = fmu.getReal(refs)
        found = {v.name: set() for v in outputs}
        for variable in inputs:
            (old,) = fmu.getReal([variable.valueReference])
            fmu.setReal([variable.valueReference], [old + delta])
            for output, a, b in zip(outputs, before, fmu.getReal(refs)):
                if a != b:
                    found[output.name].add(variable.name)
            fmu.setReal([variable.valueReference], [old])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return found


@pytest.mark.parametrize("name", FMU_NAMES)
def test_declared_output_dependencies_are_true(name, fmu_dir):
    path = fmu_dir / f"{name}.fmu"
    description = read_model_description(str(path))
    declared = declared_dependencies(description)
    assert all(inputs is not None for inputs in declared.values()), \
        f"{path.name}: outputs without a dependencies attribute: {[o for o, i in declared.items() if i is None]}"
    probed = probed_dependencies(path, description)
    assert {name: declared[name] for name in probed} == probed


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmus_still_validate_clean(name, fmu_dir):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


def test_the_probe_finds_a_direct_feedthrough(tmp_path):
    """On an FMU whose output y reads its input u at once, the probe sees y depend on u, and z on nothing."""
    from pythonfmu.builder import FmuBuilder

    from conftest import TEST_FMU_SOURCES

    path = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_feedthrough.py", dest=tmp_path / "Feedthrough.fmu")
    assert probed_dependencies(path, read_model_description(str(path))) == {"y": {"u"}, "z": set()}
