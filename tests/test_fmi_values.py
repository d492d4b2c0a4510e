"""One set of FMI value rules: the same value gets the same answer wherever it is given.

``orchestrator/fmi/values.py`` says what a value means for a variable of each
FMI type. Property-based tests (hypothesis) give the same values to every
place that reads one: ``run --param`` (an :class:`Execution`'s overrides,
checked and then set on the real FMU by :class:`FmuSlave`), a campaign's grid
check, and the SSV check of ``ssp/validate.py``; all of them accept exactly
the values the rules accept, and the FMU holds the value the rules say.
"""

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pythonfmu.builder import FmuBuilder

from orchestrator.fmi import values as fmi_values
from orchestrator.campaign.definition import value_problem as campaign_value_problem
from orchestrator.errors import InputError
from orchestrator.run.execution import Execution
from orchestrator.run.overrides import parse_value
from orchestrator.ssp.validate import validate_system
from orchestrator.model.system import Component, Connection, System

TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"

#: Values as a user, a script or an SSV may give them, including the edges of every rule.
VALUES = st.one_of(
    st.booleans(),
    st.integers(min_value=-2 ** 33, max_value=2 ** 33),
    st.sampled_from([0, 1, 2, -1, 2 ** 31 - 1, 2 ** 31, -2 ** 31, -2 ** 31 - 1, 10 ** 400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, -0.0, 0.5, 2.0, 2147483647.0, 2147483648.0, 1e308]),
    st.sampled_from(["1", "0", "1.0", "0.0", "true", "FALSE", " True ", "yes", "2", "-3", "1e3", "abc", "nan",
                     "inf", "3.5", "2147483648", "", " "]),
    st.text(max_size=4),
)
#: (instance, parameter, FMI type) of the test FMUs below.
PARAMETERS = [("counter", "increment", "Integer"), ("gate", "invert", "Boolean"), ("lag", "tau", "Real")]
PYTHON_TYPE = {"Integer": int, "Boolean": bool, "Real": float}


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    folder = tmp_path_factory.mktemp("values")
    fmus = {name: FmuBuilder.build_FMU(TEST_FMU_SOURCES / script, dest=folder / f"{name}.fmu")
            for name, script in (("Counter", "seavis_test_counter.py"), ("Gate", "seavis_test_gate.py"),
                                 ("Lag", "seavis_test_lag.py"))}
    components = [Component("counter", Path(fmus["Counter"])), Component("gate", Path(fmus["Gate"])),
                  Component("lag", Path(fmus["Lag"]))]
    return System("values", components, [Connection("counter", "count", "gate", "count_in")], stop_time=0.01)


def read_back(slave, name, fmi_type):
    """The value the FMU holds for parameter ``name``."""
    reference = [slave.variables[name].valueReference]
    return {"Integer": slave.fmu.getInteger, "Boolean": slave.fmu.getBoolean, "Real": slave.fmu.getReal}[
        fmi_type](reference)[0]


def same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=VALUES, target=st.sampled_from(PARAMETERS))
def test_run_param_and_the_fmu_follow_the_rules(system, value, target):
    instance, name, fmi_type = target
    problem = fmi_values.value_problem(fmi_type, value)
    try:
        execution = Execution(system, overrides={(instance, name): value})
    except InputError as error:
        assert problem, f"{value!r} refused for a {fmi_type}: {error}"
        assert [p.message for p in error.problems] == [f"{value!r} {problem}"]
        return
    try:
        assert not problem, f"{value!r} accepted for a {fmi_type}, which the rules refuse: {problem}"
        slave = next(s for s in execution.slaves if s.name == instance)
        assert same(read_back(slave, name, fmi_type), fmi_values.coerce(fmi_type, value))
    finally:
        execution.close()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=VALUES, target=st.sampled_from(PARAMETERS))
def test_a_campaign_and_an_ssv_follow_the_rules(system, value, target):
    instance, name, fmi_type = target
    problem = fmi_values.value_problem(fmi_type, value)
    component = system.component(instance)
    variable = next(v for v in _descriptions(system)[instance].modelVariables if v.name == name)
    assert (campaign_value_problem(variable, value) is None) == (not problem)
    # An SSV's value has the Python type of its element (ssv:Integer -> int, ssv:Boolean -> bool, ssv:Real ->
    # float); of that type, validate.py refuses exactly what the rules refuse.
    if type(value) is PYTHON_TYPE[fmi_type]:
        bound = System(system.name, [Component(c.name, c.fmu, parameters={name: value} if c is component else {})
                                     for c in system.components], system.connections, stop_time=0.01)
        found = [p for p in validate_system(bound, descriptions=dict(_descriptions(system)))
                 if f"{instance}" in p.element and name in p.element]
        assert bool(found) == bool(problem), (value, found)


_KNOWN = {}


def _descriptions(system):
    if not _KNOWN:
        from fmpy import read_model_description

        _KNOWN.update({c.name: read_model_description(str(c.fmu)) for c in system.components})
    return _KNOWN


@given(text=st.one_of(st.text(max_size=8), st.sampled_from(["1", "1.0", " 2 ", "1e3", "nan", "-inf", "1_0", "true"])),
       fmi_type=st.sampled_from(["Real", "Integer", "Enumeration", "Boolean"]))
def test_a_text_means_what_the_command_line_reads_in_it(text, fmi_type):
    assert same(fmi_values.read_text(text), parse_value(text))
    assert fmi_values.value_problem(fmi_type, text) == fmi_values.value_problem(fmi_type, parse_value(text))


@pytest.mark.parametrize("fmi_type, value, expected", [
    ("Boolean", "1.0", True), ("Boolean", 1.0, True), ("Boolean", "TRUE", True), ("Boolean", 0, False),
    ("Integer", "3", 3), ("Integer", 3.0, 3), ("Integer", 2 ** 31 - 1, 2 ** 31 - 1), ("Real", "1e-3", 0.001),
    ("Real", 2, 2.0), ("String", "abc", "abc"), ("String", 0.5, "0.5"),
])
def test_values_that_fit(fmi_type, value, expected):
    coerced = fmi_values.coerce(fmi_type, value)
    assert coerced == expected and type(coerced) is type(expected)


@pytest.mark.parametrize("fmi_type, value, reason", [
    ("Boolean", 2, "is not true or false"), ("Boolean", "yes", "is not true or false"),
    ("Boolean", 0.5, "is not true or false"), ("Integer", 1.5, "is not a whole number"),
    ("Integer", 2 ** 31, "is outside the range of an fmi2Integer (-2147483648 to 2147483647)"),
    ("Integer", True, "is not an Integer value"), ("Integer", math.inf, "is not a finite number"),
    ("Real", math.nan, "is not a finite number"), ("Real", 10 ** 400, "is not a finite number"),
    ("Real", "abc", "is not a Real value"), ("Real", False, "is not a Real value"), ("String", True, "is not a text"),
])
def test_values_that_do_not_fit_say_why(fmi_type, value, reason):
    assert fmi_values.value_problem(fmi_type, value) == reason
    with pytest.raises(ValueError, match=f"^{reason.replace('(', '.').replace(')', '.')}$"):
        fmi_values.coerce(fmi_type, value)
