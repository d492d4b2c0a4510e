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


# -- orchestrator.model.experiment: the run's grid, also for a System built in code (not read, so not validated) ---------

EXTREMES = [0.0, 1.0, -1.0, 0.005, 1e-10, 5e-324, 1e308, -1e308, 1.7976931348623157e308, float("inf"),
            float("-inf"), float("nan"), 10 ** 400, -10 ** 400, 2 ** 70]


@pytest.mark.parametrize("start", EXTREMES)
def test_base_steps_is_a_whole_number_of_steps_or_an_input_error(start):
    from orchestrator.model.experiment import MAX_BASE_STEPS, base_steps

    for stop in EXTREMES:
        for base_step in EXTREMES:
            try:
                steps = base_steps(start, stop, base_step)
            except InputError as error:
                assert error.problems and all("\n" not in str(p) for p in error.problems)
            else:
                assert isinstance(steps, int) and 1 <= steps <= MAX_BASE_STEPS, (start, stop, base_step, steps)


def test_a_base_step_longer_than_the_run_is_refused():
    from orchestrator.model.experiment import base_steps

    with pytest.raises(InputError) as caught:
        base_steps(0.0, 1.0, 1e308, "--stop-time", "1.0", "baseStepSize")
    (problem,) = caught.value.problems
    assert str(problem) == ("--stop-time: baseStepSize: base step 1e+308 s is longer than the run from 0.0 s to "
                            "1.0 s (1e-308 base steps); give a base step no longer than the run")


@pytest.mark.parametrize("start, base_step, words", [
    (float("nan"), 0.005, "start time nan is not a finite number"),
    (10 ** 400, 0.005, "is not a finite number"),
    (0.0, float("nan"), "base step nan is not a positive finite number"),
    (0.0, -0.005, "base step -0.005 is not a positive finite number"),
    (0.0, 0.0, "base step 0.0 is not a positive finite number")])
def test_base_steps_refuses_a_start_time_or_base_step_that_makes_no_grid(start, base_step, words):
    from orchestrator.model.experiment import base_steps

    with pytest.raises(InputError) as caught:
        base_steps(start, 1.0, base_step)
    assert any(words in p.message for p in caught.value.problems)


def test_one_base_step_is_the_shortest_run():
    from orchestrator.model.experiment import base_steps

    assert base_steps(0.0, 0.005, 0.005) == 1
    assert base_steps(0.0, 1.0, 0.005) == 200
