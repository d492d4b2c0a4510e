"""seavis_core.controller_parameters: every refusal of the controllers' run-time parameters with its exact text,
and the combinations on the edge of each rule that are accepted (issue 25)."""

import math

import pytest

from seavis_core.controller_parameters import ControllerParameters, LQRParameters, PIDParameters
from seavis_core.errors import ParameterError

REFERENCE_SCRIPTS = ("needs design = 'paper' and design_model = 'reference': the reference's scripts designed on "
                     "its own rows")


@pytest.mark.parametrize("kind, values, name, reason", [
    (ControllerParameters, dict(start_time=math.nan), "start_time", "must be a finite number, got nan"),
    (ControllerParameters, dict(start_time=-1.0), "start_time", "must be a finite number >= 0, got -1.0"),
    (ControllerParameters, dict(enable_speed=-0.5), "enable_speed", "must be a finite number >= 0, got -0.5"),
    (ControllerParameters, dict(flap_limit=0.0), "flap_limit", "must be a finite number > 0, got 0.0"),
    (ControllerParameters, dict(flap_angle_source="x"), "flap_angle_source",
     "must be one of 'model', 'sensors', got 'x'"),
    (ControllerParameters, dict(max_speed=0.25), "max_speed", "must be >= enable_speed (0.5 m/s), got 0.25"),
    (LQRParameters, dict(seabed_feedforward=1), "seabed_feedforward", "must be a Boolean, got 1"),
    (LQRParameters, dict(design="x"), "design", "must be one of 'cascaded', 'paper', got 'x'"),
    (LQRParameters, dict(design="paper", design_model="x"), "design_model",
     "must be one of 'physical', 'reference', got 'x'"),
    (LQRParameters, dict(paper_gains="x"), "paper_gains",
     "must be one of 'text', 'final_script', 'gain_scheduling_script', got 'x'"),
    (LQRParameters, dict(paper_gains="final_script"), "paper_gains", f"'final_script' {REFERENCE_SCRIPTS}"),
    (LQRParameters, dict(paper_gains="final_script", design="paper"), "paper_gains",
     f"'final_script' {REFERENCE_SCRIPTS}"),
    (LQRParameters, dict(paper_gains="gain_scheduling_script", design_model="reference"), "paper_gains",
     f"'gain_scheduling_script' {REFERENCE_SCRIPTS}"),
    (LQRParameters, dict(control_weight="x"), "control_weight", "must be one of 'paper', 'matched_to_pid', got 'x'"),
    (LQRParameters, dict(control_weight="matched_to_pid", design="paper"), "control_weight",
     "'matched_to_pid' needs design = 'cascaded': the paper design keeps the paper's R"),
    (LQRParameters, dict(design_model="reference"), "design_model",
     "'reference' needs design = 'paper': the cascaded design is computed on the physical model only"),
    (PIDParameters, dict(plant="x"), "plant", "must be one of 'physical', 'reference', got 'x'"),
    (PIDParameters, dict(gains="x"), "gains", "must be one of 'tuned', 'reference_script', got 'x'"),
    (PIDParameters, dict(gains="reference_script"), "gains",
     "'reference_script' needs plant = 'reference': the reference's gains were tuned in its simulator, on the "
     "reference plant"),
    (PIDParameters, dict(demand_limit=0), "demand_limit", "must be a Boolean, got 0"),
    (PIDParameters, dict(altitude_scale=math.inf), "altitude_scale", "must be a finite number, got inf"),
])
def test_a_bad_value_is_refused_naming_the_parameter(kind, values, name, reason):
    with pytest.raises(ParameterError) as caught:
        kind(**values).validate()
    assert caught.value.name == name and str(caught.value) == f"parameter '{name}': {reason}"


def test_an_operating_range_of_one_speed_is_accepted():
    params = ControllerParameters(enable_speed=2.0, max_speed=2.0)
    assert params.validate() is params


def test_zero_start_time_and_speeds_are_accepted():
    assert ControllerParameters(start_time=0.0, enable_speed=0.0, max_speed=0.0).validate()


@pytest.mark.parametrize("values", [
    dict(), dict(design="paper"), dict(design="paper", design_model="reference"),
    dict(design="paper", design_model="reference", paper_gains="final_script"),
    dict(design="paper", design_model="reference", paper_gains="gain_scheduling_script"),
    dict(control_weight="matched_to_pid"), dict(seabed_feedforward=False, flap_angle_feedback=False),
])
def test_the_lqr_combinations_each_rule_allows(values):
    params = LQRParameters(**values)
    assert params.validate() is params


@pytest.mark.parametrize("values", [dict(), dict(plant="reference"), dict(plant="reference", gains="reference_script"),
                                    dict(demand_limit=False, altitude_scale=-1.0)])
def test_the_pid_combinations_each_rule_allows(values):
    params = PIDParameters(**values)
    assert params.validate() is params
