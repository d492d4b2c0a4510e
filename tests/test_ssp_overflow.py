"""Numbers too large for arithmetic in SSD and SSV files end in an InputError, never an OverflowError (issue 25).

``round(1e308 / 0.005)`` is ``round(inf)``, which raises ``OverflowError``; a
Python ``int`` above 2**31 is cut to its low 32 bits by ctypes when set as an
``fmi2Integer``. Every such value must come back as one-line problems, or be
read as a system the master can run.
"""

import pytest
from lxml import etree

from orchestrator.errors import InputError
from orchestrator.ssp import read_system, validate_system
from orchestrator.ssp.validate import is_whole_multiple, nearest_multiple

from test_ssp_validation import fake_fmu, one, plant_and_controller, write_folder

HUGE = ["1e308", "1.7976931348623157e308", "-1e308", "1e400", "INF", "-INF", "NaN", "1e17", "5e-324", "1e-300",
        "9" * 400, "-" + "9" * 400]
BASE_STEPS = ["0.005", "1e-300", "5e-324", "1e308"]


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    folder = tmp_path_factory.mktemp("overflow")
    ssd = write_folder(folder)
    ssv = folder / "resources" / "plant.ssv"
    return folder, ssd.read_bytes(), ssv.read_bytes()


def _read(folder, ssd, ssv):
    """read_system on the edited trees: the system, or the problems of its InputError (all one line)."""
    (folder / "SystemStructure.ssd").write_bytes(etree.tostring(ssd))
    (folder / "resources" / "plant.ssv").write_bytes(etree.tostring(ssv))
    try:
        return read_system(folder)
    except InputError as error:
        assert error.problems and all("\n" not in str(p) for p in error.problems)
        return error.problems


@pytest.mark.parametrize("base", BASE_STEPS)
@pytest.mark.parametrize("where", ["startTime", "stopTime", "baseStepSize", "StepSizeHint", "ssv:Real"])
def test_huge_tiny_and_non_finite_numbers_give_input_errors(sources, where, base):
    folder, valid_ssd, valid_ssv = sources
    for number in HUGE:
        ssd, ssv = etree.fromstring(valid_ssd), etree.fromstring(valid_ssv)
        ssd.find(".//{*}FixedStepAlgorithm").set("baseStepSize", base)
        if where in ("startTime", "stopTime"):
            ssd.find(".//{*}DefaultExperiment").set(where, number)
        elif where == "baseStepSize":
            ssd.find(".//{*}FixedStepAlgorithm").set("baseStepSize", number)
        elif where == "StepSizeHint":
            for hint in ssd.iter("{*}StepSizeHint"):
                hint.set("value", number)
        else:
            for value in ssv.iter("{*}Real"):
                value.set("value", number)
        _read(folder, ssd, ssv)  # raises OverflowError (test error) if any arithmetic overflows


def test_a_step_size_hint_of_1e308_is_refused_with_its_reason(sources):
    folder, valid_ssd, valid_ssv = sources
    ssd = etree.fromstring(valid_ssd)
    for hint in ssd.iter("{*}StepSizeHint"):
        hint.set("value", "1e308")
    problems = _read(folder, ssd, etree.fromstring(valid_ssv))
    problem = one(problems, "StepSizeHint")
    assert problem.message == "step size 1e+308 s is not a positive whole multiple of the base step 0.005 s"
    assert problem.hint == "use a positive multiple of the base step"


def test_a_hint_near_a_multiple_names_the_nearest_multiple(sources):
    folder, valid_ssd, valid_ssv = sources
    ssd = etree.fromstring(valid_ssd)
    for hint in ssd.iter("{*}StepSizeHint"):
        hint.set("value", "0.013")
    problem = one(_read(folder, ssd, etree.fromstring(valid_ssv)), "StepSizeHint")
    assert problem.hint == "use a multiple such as 0.015"


@pytest.mark.parametrize("step, base, expected", [
    (0.02, 0.005, True), (0.005, 0.005, True), (0.0025, 0.005, False), (0.013, 0.005, False),
    (1e308, 0.005, False), (0.02, 5e-324, False), (float("inf"), 0.005, False), (float("nan"), 0.005, False),
    (0.02, 0.0, False), (-0.02, 0.005, False)])
def test_is_whole_multiple(step, base, expected):
    assert is_whole_multiple(step, base) is expected


@pytest.mark.parametrize("step, base, expected", [
    (0.013, 0.005, 0.015), (0.001, 0.005, 0.005), (0.02, 0.005, 0.02), (1e308, 0.005, None), (0.02, 5e-324, None),
    (1e308, 1e307, 1e308), (float("inf"), 0.005, None), (-1.0, 0.005, None), (1.0, 0.0, None)])
def test_nearest_multiple(step, base, expected):
    found = nearest_multiple(step, base)
    assert found == pytest.approx(expected) if expected is not None else found is None


def _integer_system(tmp_path, value):
    system = plant_and_controller(tmp_path)
    plant = system.component("plant")
    fake_fmu(plant.fmu, "Plant", inputs=[("u", "rad")], outputs=[("y", "m"), ("yd", "m/s")],
             parameters=[("k", "m"), ("n", None)], types={"n": "Integer"})
    plant.parameters["n"] = value
    return system


@pytest.mark.parametrize("value", [2 ** 31 - 1, -2 ** 31, 0])
def test_an_integer_parameter_inside_the_fmi2integer_range_is_accepted(tmp_path, value):
    assert validate_system(_integer_system(tmp_path, value)) == []


@pytest.mark.parametrize("value", [2 ** 31, -2 ** 31 - 1, 10 ** 400, -10 ** 400])
def test_an_integer_parameter_outside_the_fmi2integer_range_is_refused(tmp_path, value):
    problem = one(validate_system(_integer_system(tmp_path, value)), "fmi2Integer")
    assert problem.element == "ssv:Parameter 'plant.n'"
    assert problem.message == f"value {value} is outside the range of an fmi2Integer (-2147483648 to 2147483647)"
    assert problem.hint == "give a whole number in that range"
