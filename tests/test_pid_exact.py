"""The scheduled PID core computed by hand (issue 25, its mutation run's survivors).

Hand-made tables whose numbers are exact in binary (gains 1, 2, 4, errors and steps of 0.5 and 0.25), so every
demand, allocation and command is compared with ``==``: which table a folder of resources gives for each
``plant`` and ``gains``, the altitude scale's ratio on the altitude row only, a table without a demand limit,
the shape check's text, the state before the first step, the PID law with all three terms, a full allocation
matrix, and the flap-angle loop fed the measured or the modelled angles.
"""

import json
import zipfile
from pathlib import Path

import pytest

from seavis_core.pid import TABLE_FORMAT, PIDController, PIDParameters, load_pid_table, pid_controller
from seavis_core.reference_pid import ReferencePIDController

ROOT = Path(__file__).resolve().parents[1]
U = 5.0
T_FULL = [[1.0, 2.0, 4.0], [0.5, 1.0, 2.0], [0.25, 0.5, 1.0]]
IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def table(P=(1.0, 1.0, 1.0), I=(0.0, 0.0, 0.0), D=(0.0, 0.0, 0.0), T=IDENTITY, flap_loop_gain=0.0,
          altitude_scale=1.0, **extra):
    values = {"speeds": [0.5, 5.0], "T": [T, T], "P": [list(P)] * 2, "I": [list(I)] * 2, "D": [list(D)] * 2,
              "demand_limit": [1e9, 1e9], "altitude_scale": altitude_scale, "flap_loop_gain": flap_loop_gain}
    values.update(extra)
    return values


def sensors(**params):
    return PIDParameters(flap_angle_source="sensors", **params)


def write(folder, name, values):
    (folder / name).write_text(json.dumps({"format": TABLE_FORMAT, **values}))


# -- which table a folder of resources gives -------------------------------------------------------------------
def test_each_plant_runs_its_own_table_with_the_parameters_given(tmp_path):
    write(tmp_path, "pid_gains.json", table(P=(1.0, 1.0, 1.0)))
    write(tmp_path, "pid_gains_reference.json", table(P=(2.0, 2.0, 2.0)))
    physical = pid_controller(tmp_path, sensors(start_time=3.0))
    reference = pid_controller(tmp_path, sensors(plant="reference"))
    assert type(physical) is PIDController and type(reference) is PIDController
    assert physical.schedule.interpolate(U)[0][3] == 1.0 and reference.schedule.interpolate(U)[0][3] == 2.0
    assert physical.params.start_time == 3.0 and physical.flap_model is None
    assert load_pid_table(tmp_path / "pid_gains.json")["P"] == [[1.0, 1.0, 1.0]] * 2


def test_without_parameters_a_folder_gives_the_physical_table_with_the_defaults(tmp_path):
    write(tmp_path, "pid_gains.json", table(P=(1.0, 1.0, 1.0)))
    core = pid_controller(tmp_path)
    assert core.params == PIDParameters() and core.schedule.interpolate(U)[0][3] == 1.0


def test_a_table_of_another_format_is_refused(tmp_path):
    (tmp_path / "other.json").write_text(json.dumps({"format": "seavis-lqr-gains/9"}))
    with pytest.raises(ValueError, match=f"not a {TABLE_FORMAT} table"):
        load_pid_table(tmp_path / "other.json")


def test_the_reference_script_gains_run_the_references_own_pid(tmp_path):
    with zipfile.ZipFile(ROOT / "fmus" / "PID.fmu") as fmu:
        (tmp_path / "pid_gains_reference_script.json").write_bytes(
            fmu.read("resources/pid_gains_reference_script.json"))
    params = PIDParameters(plant="reference", gains="reference_script", start_time=2.0)
    core = pid_controller(tmp_path, params)
    assert type(core) is ReferencePIDController and core.params is params


# -- the table as the core reads it ------------------------------------------------------------------------
@pytest.mark.parametrize("scale", [0.5, 1.0])
def test_an_altitude_scale_scales_the_altitude_row_by_its_ratio_to_the_tables(scale):
    core = PIDController(table(P=(2.0, 2.0, 2.0), I=(4.0, 4.0, 4.0), D=(8.0, 8.0, 8.0), altitude_scale=2.0),
                         sensors(altitude_scale=scale))
    gains = core.schedule.interpolate(U)
    ratio = scale / 2.0
    assert gains[0][3:] == [ratio * 2.0, ratio * 4.0, ratio * 8.0]
    assert gains[1][3:] == gains[2][3:] == [2.0, 4.0, 8.0]


def test_an_altitude_scale_of_0_keeps_the_tabled_gains():
    core = PIDController(table(P=(1.0, 1.0, 1.0), altitude_scale=2.0), sensors())
    assert core.schedule.interpolate(U)[0][3] == 1.0


def test_a_table_without_a_demand_limit_does_not_limit():
    values = table()
    del values["demand_limit"]
    core = PIDController(values, sensors())
    core.update(2.0, 0.02, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0, U, 0.0)
    assert core.demand[0] == 100.0


def test_a_table_whose_allocation_is_not_3_by_3_is_refused_with_its_text():
    with pytest.raises(ValueError) as caught:
        PIDController(table(T=[[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), sensors())
    assert str(caught.value) == "pid table: T must be 3x3 and P, I, D 3 long"


def test_a_core_that_has_not_stepped_is_inactive_with_every_state_zero():
    core = PIDController(table(), sensors())
    assert core.active is False
    for state in (core.integrals, core.demand, core.allocated, core.command, core.unsaturated):
        assert state == [0.0, 0.0, 0.0]


def test_a_core_below_its_enable_speed_is_inactive_with_zero_outputs():
    core = PIDController(table(), sensors())
    core.update(2.0, 0.02, 0.5, 0.0, 0.25, 0.25, 0.0, 0.0, U, 0.0)
    core.update(2.02, 0.02, 0.5, 0.0, 0.25, 0.25, 0.0, 0.0, 0.25, 0.0)
    assert core.active is False and core.command == core.demand == core.allocated == [0.0, 0.0, 0.0]


# -- the control law -----------------------------------------------------------------------------------------
def test_the_demand_is_the_sum_of_the_three_terms_with_the_integral_before_this_step():
    core = PIDController(table(P=(1.0, 1.0, 1.0), I=(2.0, 2.0, 2.0), D=(4.0, 4.0, 4.0)), sensors())
    # e = (ref - altitude, phi, theta) = (0.5, 0.5, 0.25), rates (z_dot, p, q) = (0.25, 0.5, 0.125), dt 0.25
    core.update(2.0, 0.25, 0.5, 0.25, 0.5, 0.25, 0.5, 0.125, U, 1.0)
    assert core.demand == [-(0.5 + 4.0 * 0.25), -(0.5 + 4.0 * 0.5), -(0.25 + 4.0 * 0.125)]
    assert core.integrals == [0.125, 0.125, 0.0625]
    core.update(2.25, 0.25, 0.5, 0.25, 0.5, 0.25, 0.5, 0.125, U, 1.0)
    assert core.demand == [-(0.5 + 2.0 * 0.125 + 1.0), -(0.5 + 2.0 * 0.125 + 2.0), -(0.25 + 2.0 * 0.0625 + 0.5)]


def test_the_allocation_uses_every_column_of_t():
    core = PIDController(table(T=T_FULL), sensors())
    core.update(2.0, 0.02, 1.0, 0.0, -0.0625, -0.03125, 0.0, 0.0, U, 1.0)  # demand (0, 0.0625, 0.03125)
    v = [0.0, 0.0625, 0.03125]
    expected = [row[0] * v[0] + row[1] * v[1] + row[2] * v[2] for row in T_FULL]
    assert core.demand == v and core.allocated == expected and core.command == expected


def test_the_flap_angle_loop_subtracts_the_measured_angles():
    core = PIDController(table(flap_loop_gain=0.5), sensors())
    core.update(2.0, 0.02, 1.0, 0.0, -0.0625, -0.125, 0.0, 0.0, U, 1.0, 0.25, 0.03125, 0.0625)
    assert core.allocated == [0.0, 0.0625, 0.125]
    assert core.unsaturated == [1.5 * 0.0 - 0.5 * 0.25, 1.5 * 0.0625 - 0.5 * 0.03125, 1.5 * 0.125 - 0.5 * 0.0625]


def test_without_angle_inputs_the_measured_angles_are_zero():
    core = PIDController(table(flap_loop_gain=0.5), sensors())
    core.update(2.0, 0.02, 1.0, 0.0, -0.0625, -0.125, 0.0, 0.0, U, 1.0)
    assert core.unsaturated == [0.0, 1.5 * 0.0625, 1.5 * 0.125]


def test_with_the_model_source_the_loop_ignores_the_angle_inputs():
    core = PIDController(table(flap_loop_gain=0.5), PIDParameters(flap_angle_source="model"))
    assert core.flap_model is not None
    core.update(2.0, 0.02, 1.0, 0.0, -0.0625, -0.125, 0.0, 0.0, U, 1.0, 0.25, 0.25, 0.25)
    # the model's flaps start at 0: the first step's loop sees 0, not the inputs' 0.25
    assert core.unsaturated == [0.0, 1.5 * 0.0625, 1.5 * 0.125]
