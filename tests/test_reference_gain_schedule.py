"""The published study's gain-scheduling test as the reference ran it (issue 21; shared/reference/README.md,
"Gain-scheduling test").

The pieces on their own (the Environment's speed profile with its exact values and every refusal, the reference
plant held at one x, the binned controllers acting at U = 0 while the interpolated ones keep their checks), the
set-up of ``paper_gain_schedule`` and ``paper_gain_schedule_pid`` as data, and both systems run through our master
for the whole 51 s.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results.read import load_series
from orchestrator.seavis.paper.measures import step_responses
from orchestrator.seavis.paper.studies import PHYSICAL, PUBLISHED
from orchestrator.seavis.scenarios import SCENARIOS, seabed_depth_at
from seavis_core.controller_parameters import LQRParameters, PIDParameters
from seavis_core.environment import EnvironmentModel, EnvironmentParameters, parse_speed_profile
from seavis_core.errors import ParameterError
from seavis_core.gain_schedule import GainSchedule, check_speed_range
from seavis_core.paper_lqr import PaperLQRController
from seavis_core.reference_pid import ReferencePIDController
from seavis_core.reference_plant import ReferencePlant
from seavis_core.units import DEG
from seavis_design.paper_lqr_design import paper_gain_table
from seavis_design.reference_script import reference_pid_table

#: The reference's U(t): 0 for 1 s, then five 7 s ramps of 1/7 m/s^2 each followed by a 3 s hold.
REFERENCE_PROFILE = ("0.0:0.0;1.0:0.0;8.0:1.0;11.0:1.0;18.0:2.0;21.0:2.0;28.0:3.0;31.0:3.0;38.0:4.0;41.0:4.0;"
                     "48.0:5.0;51.0:5.0")
T_C = 0.02


def environment(**overrides):
    return EnvironmentModel(EnvironmentParameters(**overrides))


def refusal(**overrides):
    with pytest.raises(ParameterError) as info:
        environment(**overrides)
    return info.value


# -- the Environment's speed profile ------------------------------------------------------------------------------
def test_the_profile_is_exact_at_its_breakpoints_linear_between_and_held_outside():
    env = environment(speed_mode="profile", speed_profile="2:1; 4:3 ;10:3;12:0;")
    assert [env.speed(t) for t in (-1.0, 0.0, 2.0, 3.0, 3.5, 4.0, 7.0, 10.0, 11.0, 12.0, 100.0)] == [
        1.0, 1.0, 1.0, 2.0, 2.5, 3.0, 3.0, 3.0, 1.5, 0.0, 0.0]
    assert env.outputs(3.0, 0.0)[0] == 2.0


def test_the_references_profile_gives_its_ramps_and_holds():
    env = environment(speed_mode="profile", speed_profile=REFERENCE_PROFILE)
    assert [env.speed(t) for t in (0.0, 0.5, 1.0, 4.5, 8.0, 9.5, 11.0, 14.5, 18.0, 41.0, 44.5, 48.0, 51.0, 60.0)] == [
        0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.5, 2.0, 4.0, 4.5, 5.0, 5.0, 5.0]
    assert env.speed(1.005) == (1.005 - 1.0) / 7.0  # the ramp of 1/7 m/s^2 from t = 1 s
    assert env.speed(38.0 - 0.7) == pytest.approx(4.0 - 0.1, rel=1e-14)
    assert parse_speed_profile("0:0; 1:0;") == ([0.0, 1.0], [0.0, 0.0])


@pytest.mark.parametrize("text, reason", [
    ("", "is empty: speed_mode 'profile' needs breakpoints 't0:U0;t1:U1;...' (s, m/s)"),
    (" ; ", "is empty: speed_mode 'profile' needs breakpoints 't0:U0;t1:U1;...' (s, m/s)"),
    ("0:0;1", "entry '1' is not 'time:speed' (format 't0:U0;t1:U1;...', s and m/s)"),
    ("0:0;1:2:3", "entry '1:2:3' is not 'time:speed' (format 't0:U0;t1:U1;...', s and m/s)"),
    ("0:fast", "entry '0:fast' is not 'time:speed' (format 't0:U0;t1:U1;...', s and m/s)"),
    ("0-1", "entry '0-1' is not 'time:speed' (format 't0:U0;t1:U1;...', s and m/s)"),
    ("0:nan", "entry '0:nan': time and speed must be finite"),
    ("0:0;inf:1", "entry 'inf:1': time and speed must be finite"),
    ("-1:0", "entry '-1:0': times must be >= 0 s (time since the start of the run)"),
    ("0:0;1:-0.5", "entry '1:-0.5': the speed must be >= 0 m/s"),
    ("0:0;1:1;1:2", "entry '1:2': times must be strictly increasing"),
    ("2:0;1:1", "entry '1:1': times must be strictly increasing"),
])
def test_a_bad_profile_is_one_line_naming_the_parameter(text, reason):
    error = refusal(speed_mode="profile", speed_profile=text)
    assert error.name == "speed_profile"
    assert str(error) == f"parameter 'speed_profile': {reason}"


def test_a_profile_in_another_mode_is_refused_not_ignored():
    for mode in ("ramp", "accelerate"):
        error = refusal(speed_mode=mode, speed_profile="0:1")
        assert str(error) == (f"parameter 'speed_profile': is set but speed_mode is '{mode}': set speed_mode to "
                              f"'profile' or leave speed_profile empty")
    error = refusal(speed_mode="profiles")
    assert str(error) == ("parameter 'speed_mode': must be one of 'ramp', 'accelerate', 'profile', got 'profiles'")


def test_the_other_modes_ignore_nothing_new():
    assert EnvironmentParameters().speed_profile == ""
    ramp, accelerate = environment(), environment(speed_mode="accelerate", acceleration=0.1)
    assert [ramp.speed(t) for t in (0.0, 0.5, 1.0, 2.0)] == [0.0, 2.5, 5.0, 5.0]
    assert [accelerate.speed(t) for t in (0.0, 10.0, 25.0, 80.0)] == [0.0, 0.1 * 10.0, 0.1 * 25.0, 5.0]


# -- the reference plant held at one x ----------------------------------------------------------------------------
def test_a_stationary_plant_keeps_its_x_and_integrates_the_rest_as_the_moving_one():
    moving = ReferencePlant(57.0, 24.357, angular_rows="as simulated")
    held = ReferencePlant(57.0, 24.357, angular_rows="as simulated", stationary=True)
    for plant in (moving, held):
        plant.set_inputs(3.0, 1.0 * DEG, 1.0 * DEG, -2.0 * DEG)
        for _ in range(200):
            plant.step(0.005)
    assert held.state[0] == 57.0 and held.outputs()["x"] == 57.0
    assert moving.state[0] == pytest.approx(57.0 + 3.0, rel=1e-12)
    assert held.state[1:] == moving.state[1:] and held.state[1] != -24.357
    assert ReferencePlant().stationary is False


def test_stationary_must_be_a_boolean():
    with pytest.raises(ParameterError) as info:
        ReferencePlant(stationary=1)
    assert str(info.value) == "parameter 'stationary': must be a Boolean, got 1"


# -- the controllers from t = 1 s at any U ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lqr_table():
    return paper_gain_table()


def test_the_binned_lqr_acts_at_u_0_with_enable_speed_0(lqr_table):
    params = LQRParameters(design="paper", design_model="reference", paper_gains="gain_scheduling_script",
                           enable_speed=0.0).validate()
    core = PaperLQRController(lqr_table, params)
    assert list(core.update(0.98, T_C, 3.996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.5)) == [0.0, 0.0, 0.0]
    command = list(core.update(1.0, T_C, 3.996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.5))
    K = lqr_table["script_designs"]["tables"]["gain_scheduling_script"]["K"][0]  # the 0.5 m/s bin, U in [0, 0.75)
    assert core.active and command == pytest.approx([-K[j][0] * 0.496 * DEG for j in range(3)], rel=1e-12)
    assert max(abs(c) for c in command) > 0.0
    default = PaperLQRController(lqr_table, LQRParameters(design="paper", design_model="reference",
                                                          paper_gains="gain_scheduling_script"))
    assert list(default.update(1.0, T_C, 3.996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.5)) == [0.0, 0.0, 0.0]


def test_the_reference_pid_acts_at_u_0_with_enable_speed_0():
    params = PIDParameters(plant="reference", gains="reference_script", enable_speed=0.0).validate()
    core = ReferencePIDController(reference_pid_table(), params)
    command = list(core.update(1.0, T_C, 3.996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.5))
    table = reference_pid_table()
    P, I = table["P"][0][0], table["I"][0][0]  # the 0.5 m/s bin
    f_h = P * -0.496 + I * -0.496 * T_C
    assert core.active and command == pytest.approx([table["T"][j][0] * f_h * DEG for j in range(3)], rel=1e-12)


def test_the_interpolated_gains_keep_refusing_enable_speed_0(lqr_table):
    text = LQRParameters(design="paper", design_model="reference", paper_gains="text", enable_speed=0.0).validate()
    with pytest.raises(ParameterError) as info:
        PaperLQRController(lqr_table, text)
    assert str(info.value) == "parameter 'enable_speed': must be a finite number > 0, got 0.0"
    schedule = GainSchedule([0.5, 5.0], [[[1.0]], [[2.0]]])
    for params in (LQRParameters(enable_speed=0.0), PIDParameters(enable_speed=0.0)):  # cascaded LQR, tuned PID
        with pytest.raises(ParameterError) as info:
            check_speed_range(params.validate(), schedule)
        assert str(info.value) == "parameter 'enable_speed': must be a finite number > 0, got 0.0"
    with pytest.raises(ParameterError) as info:
        check_speed_range(LQRParameters(enable_speed=0.4).validate(), schedule)
    assert str(info.value) == "parameter 'enable_speed': 0.4 m/s is below the gain table's lowest speed 0.5 m/s"


@pytest.mark.parametrize("params", [LQRParameters, PIDParameters])
def test_a_negative_enable_speed_is_refused_by_every_design(params):
    with pytest.raises(ParameterError) as info:
        params(enable_speed=-1e-9).validate()
    assert str(info.value) == "parameter 'enable_speed': must be a finite number >= 0, got -1e-09"


# -- the systems ----------------------------------------------------------------------------------------------------
def test_the_reference_systems_bind_the_references_set_up_and_the_physical_ones_keep_theirs():
    seabed = seabed_depth_at(57.0)
    assert {seabed_depth_at(x) for x in np.arange(44.0, 69.0, 0.1)} == {seabed} and seabed == 28.353
    for name, controller in (("paper_gain_schedule", {"design": "paper", "design_model": "reference",
                                                      "paper_gains": "gain_scheduling_script", "enable_speed": 0.0}),
                             ("paper_gain_schedule_pid", {"plant": "reference", "gains": "reference_script",
                                                          "enable_speed": 0.0})):
        scenario = SCENARIOS[name]
        values = scenario.parameter_values()
        assert scenario.stop_time == 51.0 and scenario.step_order[-1] == "vehicle"
        assert values["vehicle"] == {"x0": 57.0, "z0": 24.357, "angular_rows": "as simulated", "stationary": True}
        env = values["environment"]
        assert (env["profile"], env["speed_mode"], env["speed_profile"]) == ("ledges", "profile", REFERENCE_PROFILE)
        assert (env["altitude_ref_start"], env["altitude_steps"]) == (3.996, "1.0:3.5;11.0:3.0;21.0:2.5;31.0:2.0;"
                                                                              "41.0:1.5")
        assert values["controller"] == controller
        assert values["sensors"]["adc_bits"] == 0.0
    physical = SCENARIOS["gain_schedule"].parameter_values()
    assert SCENARIOS["gain_schedule"].stop_time == 190.0 and physical["vehicle"] == {"x0": 5.0, "z0": 28.34}
    assert physical["environment"]["speed_mode"] == "accelerate" and "speed_profile" not in physical["environment"]
    stops = {study.name: {e.role_name: e.stop_time for e in study.experiments} for study in (PUBLISHED, PHYSICAL)}
    assert stops["published"]["gain_schedule"] == stops["published"]["gain_schedule_pid"] == 51.0
    assert stops["physical"]["gain_schedule"] == stops["physical"]["gain_schedule_pid"] == 190.0
    assert stops["published"]["ledges"] == stops["physical"]["ledges"] == 21.0


@pytest.fixture(scope="module")
def reference_runs(ssp_dir, tmp_path_factory):
    """``{name: series}`` of paper_gain_schedule and paper_gain_schedule_pid run for their 51 s through our master.

    Each in its own process, as the paper command runs them (an FMU's seavis_core loaded into this process would
    be what a later test's ``import seavis_core...`` finds).
    """
    tmp_path = tmp_path_factory.mktemp("reference_gain_schedule")
    runs = {}
    for name in ("paper_gain_schedule", "paper_gain_schedule_pid"):
        done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(Path(ssp_dir) / f"{name}.ssp"),
                               "--out", str(tmp_path / name), "--no-report", "--quiet"], capture_output=True,
                              text=True)
        assert done.returncode == 0, done.stderr
        runs[name] = load_series(tmp_path / name / "results.csv")
    return runs


@pytest.mark.parametrize("name", ["paper_gain_schedule", "paper_gain_schedule_pid"])
def test_the_run_holds_the_vehicle_and_steps_as_the_reference(reference_runs, name):
    s = reference_runs[name]
    t = s["time"]
    assert t[-1] == pytest.approx(51.0, abs=1e-9)
    # Row 0 is the environment's output before it has read the vehicle's x (its input's start value, x = 0).
    assert np.all(s["vehicle.x"] == 57.0) and np.all(s["environment.seabed_depth"][1:] == 28.353)
    at = {float(v): i for i, v in enumerate(np.round(t, 9))}
    assert [s["environment.U"][at[v]] for v in (1.0, 4.5, 8.0, 11.0, 21.0, 31.0, 41.0, 48.0, 51.0)] == pytest.approx(
        [0.0, 0.5, 1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 5.0], abs=1e-12)
    assert s["environment.altitude_ref"][at[0.995]] == 3.996 and s["environment.altitude_ref"][at[1.0]] == 3.5
    tail = s["controller.u_tail"]
    assert np.all(tail[t < 1.0 - 1e-9] == 0.0)
    assert tail[at[1.005]] != 0.0  # acting from its first step at t = 1 s
    steps = step_responses(s)
    assert [round(step["t"], 9) for step in steps] == [1.0, 11.0, 21.0, 31.0, 41.0]
    assert [step["U"] for step in steps] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0], abs=1e-12)
    assert [step["size"] for step in steps] == pytest.approx([-0.496, -0.5, -0.5, -0.5, -0.5], abs=1e-12)
    assert all(step["depth_settling"] is not None and step["depth_settling"] < 10.0 for step in steps[1:])
    assert all(math.isfinite(step["peak_pitch"]) and math.isfinite(step["deflection"]) for step in steps)


@pytest.mark.parametrize("system, binding, line", [
    ("paper_gain_schedule", "environment.speed_profile=0:-1",
     "(resources/Environment.fmu): environment: fmi2ExitInitializationMode failed: Environment 'environment': "
     "parameter 'speed_profile': entry '0:-1': the speed must be >= 0 m/s; check its parameter values"),
    ("ledges", "controller.enable_speed=0",
     "(resources/LQR.fmu): controller: fmi2ExitInitializationMode failed: LQR 'controller': parameter "
     "'enable_speed': must be a finite number > 0, got 0.0; check its parameter values"),
    ("ledges_pid", "controller.enable_speed=0",
     "(resources/PID.fmu): controller: fmi2ExitInitializationMode failed: PID 'controller': parameter "
     "'enable_speed': must be a finite number > 0, got 0.0; check its parameter values"),
])
def test_a_refused_binding_is_one_line_and_exit_status_2(ssp_dir, tmp_path, system, binding, line):
    path = Path(ssp_dir) / f"{system}.ssp"
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(path), "--out", str(tmp_path / "out"),
                           "--stop-time", "0.1", "--param", binding, "--quiet"], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip() == f"{path} {line}"
