"""The Servos, Sensors and Environment FMUs: model descriptions, standalone runs, parameter errors.

The FMUs are built once per module into a temporary folder and extracted once;
fmpy runs the extracted folders (running a zip would unpack and delete a fresh
copy per run, and a ``seavis_core`` package imported from a deleted copy breaks
the next FMU's imports in the same process).
"""

import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import build_fmus
from orchestrator.fmi.slave import balance_pythonfmu_globals
from seavis_core.environment import LEDGES_CSV
from seavis_core.units import DEG

NAMES = ("Servos", "Sensors", "Environment")
DT = 0.005

#: ICD connectors (inputs, outputs) of each FMU; extra outputs are allowed.
ICD = {
    "Servos": (("u_port", "u_stbd", "u_tail"),
               ("delta_port", "delta_stbd", "delta_tail", "pwm_port", "pwm_stbd", "pwm_tail")),
    "Sensors": (("z", "z_dot", "phi", "theta", "p", "q", "a_z", "seabed_depth", "delta_port", "delta_stbd",
                 "delta_tail"),
                ("altitude_meas", "depth_meas", "z_dot_meas", "phi_meas", "theta_meas", "p_meas", "q_meas",
                 "delta_port_meas", "delta_stbd_meas", "delta_tail_meas", "a_z_meas")),
    "Environment": (("x",), ("U", "seabed_depth", "altitude_ref", "F_heave", "M_roll", "M_pitch")),
}
#: Dimensionless Reals, declared with the unit "1" (a BaseUnit with all exponents 0).
DIMENSIONLESS = {"Servos": set(), "Sensors": {"seed", "adc_bits"}, "Environment": {"seed", "disturbance_sigma"}}
ICD_UNITS = {"u_port": "rad", "delta_port": "rad", "pwm_port": "%", "z": "m", "z_dot": "m/s", "p": "rad/s",
             "a_z": "m/s2", "altitude_meas": "m", "q_meas": "rad/s", "U": "m/s", "F_heave": "N", "M_roll": "N.m",
             "x": "m", "seabed_depth": "m"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """name -> (FMU file, extracted folder), built once for the module."""
    dest = tmp_path_factory.mktemp("fmus")
    built = {}
    for name in NAMES:
        path = build_fmus.build(name, dest)
        built[name] = (str(path), str(extract(str(path), unzipdir=str(dest / f"{name}_unzipped"))))
    return built


def simulate(folder, stop_time, **kwargs):
    """fmpy's own run of an extracted FMU, in this process.

    pythonfmu 0.7 releases, on each instantiation, a reference to its slave module's globals that it does not
    own; given back here as the master gives it back (``balance_pythonfmu_globals``), so that finalising this
    interpreter never frees them while they are referenced (one reference too many, when the run failed before
    instantiating, only keeps them alive).
    """
    try:
        return simulate_fmu(folder, stop_time=stop_time, step_size=DT, output_interval=DT, **kwargs)
    finally:
        balance_pythonfmu_globals(read_model_description(folder), folder)


def failing_init_message(folder, start_values):
    """Run with bad ``start_values``; return all logged messages (the run must fail)."""
    messages = []

    def logger(component_environment, instance_name, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    with pytest.raises(Exception):
        simulate(folder, 0.1, start_values=start_values, logger=logger, debug_logging=True)
    return "\n".join(messages)


# -- model descriptions ------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates(fmus, name):
    assert validate_fmu(str(fmus[name][0])) == []


@pytest.mark.parametrize("name", NAMES)
def test_variables_have_descriptions_units_and_degree_display(fmus, name):
    md = read_model_description(str(fmus[name][0]))
    units = {unit.name: unit for unit in md.unitDefinitions}
    unitless = set()
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type != "Real":
            continue
        assert v.unit in units, v.name
        if v.unit == "1":
            unitless.add(v.name)
        if v.unit in ("rad", "rad/s"):
            display = "deg" if v.unit == "rad" else "deg/s"
            assert v.displayUnit == display, v.name
            assert display in [d.name for d in units[v.unit].displayUnits]
    assert unitless == DIMENSIONLESS[name]
    by_name = {v.name: v for v in md.modelVariables}
    inputs, outputs = ICD[name]
    for connector in inputs:
        assert by_name[connector].causality == "input", connector
    for connector in outputs:
        assert by_name[connector].causality == "output", connector
    for connector, unit in ICD_UNITS.items():
        if connector in by_name:
            assert by_name[connector].unit == unit, connector


def test_servo_parameters_in_si(fmus):
    md = read_model_description(str(fmus["Servos"][0]))
    start = {v.name: (float(v.start), v.unit) for v in md.modelVariables if v.causality == "parameter"}
    assert start["duty_gain"][1] == "%/rad" and start["duty_gain"][0] * DEG == pytest.approx(20.0)
    assert start["rate_per_duty"][1] == "rad/(s.%)" and start["rate_per_duty"][0] / DEG == pytest.approx(0.135)
    assert start["duty_update_period"] == (0.02, "s")
    assert start["command_limit"][1] == "rad" and start["command_limit"][0] / DEG == pytest.approx(20.0)


def test_fmus_are_self_contained(fmus, tmp_path):
    """In a fresh interpreter without components/ on the path, every FMU runs from its own resources."""
    folders = {name: fmus[name][1] for name in NAMES}
    script = textwrap.dedent(f"""
        import json, sys
        from fmpy import simulate_fmu
        folders = {folders!r}
        out = {{}}
        for name, folder in folders.items():
            result = simulate_fmu(folder, stop_time=0.05, step_size=0.005, output_interval=0.005)
            out[name] = [len(result), result.dtype.names[1]]
        core = sys.modules["seavis_core"].__file__
        out["core"] = core
        print(json.dumps(out))
        # The results are out: skip interpreter finalisation, where pythonfmu 0.7 binaries that fmpy has
        # unloaded sometimes make glibc abort the process (docs/INTEROP.md, section 0).
        import os; sys.stdout.flush(); os._exit(0)
    """)
    run = subprocess.run([sys.executable, "-I", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert all(out[name][0] == 11 for name in NAMES)
    assert any(out["core"].startswith(str(folder)) for folder in folders.values()), out["core"]


# -- standalone runs ---------------------------------------------------------------------
def test_servos_follow_a_constant_command(fmus):
    result = simulate(fmus["Servos"][1], 3.0,
                      start_values={"u_port": 10.0 * DEG, "u_stbd": -0.15 * DEG, "u_tail": 30.0 * DEG})
    t = result["time"]
    port, stbd, tail = result["delta_port"], result["delta_stbd"], result["delta_tail"]
    full_rate = (0.135 * 100.0 - 1.5147) * DEG  # rad/s at 100 % duty
    k = int(round(0.2 / DT))
    assert t[k] == pytest.approx(0.2)
    assert port[k] == pytest.approx(full_rate * 0.2, rel=1e-9)   # full duty while the error is > 5 deg
    assert np.all(result["pwm_port"][1:k + 1] == 100.0)
    assert np.all(stbd == 0.0) and np.all(result["pwm_stbd"] == 0.0)   # error under the 0.2 deg dead band
    assert np.all(np.diff(port) >= 0.0)
    assert abs(port[-1] - 10.0 * DEG) < 0.2 * DEG
    assert abs(tail[-1] - 20.0 * DEG) < 0.2 * DEG                       # command saturated at 20 deg
    assert np.max(tail) <= 20.0 * DEG
    # The duty is updated at 50 Hz: it can change only in the step starting at a multiple of 0.02 s.
    pwm = result["pwm_port"]
    changes = np.nonzero(np.diff(pwm))[0]  # pwm[i+1] != pwm[i]: the step from t[i] changed it
    assert len(changes) > 5
    assert np.all(changes % 4 == 0)
    # The applied (remapped) duty is reported: never between 0 and 17 %.
    assert np.all((pwm == 0.0) | (np.abs(pwm) >= 17.0 - 1e-9))


def test_environment_ramp_and_ledges(fmus):
    result = simulate(fmus["Environment"][1], 2.0, start_values={"x": 5.0})
    U = dict(zip(np.round(result["time"], 6), result["U"]))
    assert [U[0.0], U[0.5], U[1.0], U[2.0]] == pytest.approx([0.0, 2.5, 5.0, 5.0])
    assert np.all(result["seabed_depth"] == 29.84)
    assert np.all(result["altitude_ref"] == 1.0)
    assert np.all(result["F_heave"] == 0.0) and np.all(result["M_roll"] == 0.0) and np.all(result["M_pitch"] == 0.0)


def test_environment_seabed_follows_x(fmus):
    table = np.loadtxt(LEDGES_CSV, delimiter=",", skiprows=1)
    signal = np.array([(0.0, 0.0), (20.0, 200.0)], dtype=[("time", float), ("x", float)])
    result = simulate(fmus["Environment"][1], 20.0, input=signal, output=["seabed_depth"])
    x_seen = np.maximum(0.0, (result["time"] - DT) * 10.0)   # the output at t used the input x at t - DT
    x_seen[0] = 0.0
    expected = np.interp(x_seen, table[:, 0], table[:, 1])
    assert np.max(np.abs(result["seabed_depth"] - expected)) < 1e-6


def test_environment_modes_and_disturbances(fmus):
    signal = np.array([(0.0, 0.0), (40.0, 200.0)], dtype=[("time", float), ("x", float)])
    result = simulate(fmus["Environment"][1], 40.0, input=signal, start_values={
        "speed_mode": "accelerate", "acceleration": 0.25, "profile": "flat", "flat_depth": 12.0,
        "altitude_steps": "10:1.5;20:2.0", "disturbance_sigma": 0.4, "seed": 4, "disturbance_reading": "force"})
    t = result["time"]
    assert result["U"][np.searchsorted(t, 10.0)] == pytest.approx(2.5)
    assert np.all(result["U"][t >= 20.0 + 1e-9] == 5.0)
    assert np.all(result["seabed_depth"] == 12.0)
    ref = result["altitude_ref"]
    assert np.all(ref[t < 10.0 - 1e-9] == 1.0) and np.all(ref[(t > 10.0 + 1e-9) & (t < 20.0 - 1e-9)] == 1.5)
    assert np.all(ref[t > 20.0 + 1e-9] == 2.0)
    x_seen = (t - DT) * 5.0
    F = result["F_heave"]
    outside = (x_seen < 52.0 - 1e-6) | (x_seen > 148.0 + 1e-6)
    inside = (x_seen > 52.0 + 1e-6) & (x_seen < 148.0 - 1e-6)
    assert np.all(F[outside] == 0.0) and np.all(result["M_roll"][outside] == 0.0)
    assert np.all(F[inside] != 0.0) and np.all(result["M_pitch"][inside] != 0.0)
    # Held over 2 s intervals: within the window F changes only at multiples of 2 s.
    changes = np.nonzero(np.diff(F[inside]))[0]
    change_times = t[inside][changes + 1]
    assert len(change_times) >= 8
    assert np.allclose(change_times / 2.0, np.round(change_times / 2.0), atol=1e-6)
    assert np.all(result["a_heave"] == 0.0) and np.all(result["alpha_pitch"] == 0.0)  # the force reading


def test_environment_acceleration_reading_uses_the_same_draws(fmus):
    signal = np.array([(0.0, 0.0), (40.0, 200.0)], dtype=[("time", float), ("x", float)])
    common = {"profile": "flat", "disturbance_sigma": 0.4, "seed": 4}
    force = simulate(fmus["Environment"][1], 40.0, input=signal, start_values={**common,
                                                                               "disturbance_reading": "force"})
    accel = simulate(fmus["Environment"][1], 40.0, input=signal, start_values=common)  # the default reading
    assert np.all(accel["F_heave"] == 0.0) and np.all(accel["M_roll"] == 0.0) and np.all(accel["M_pitch"] == 0.0)
    assert np.any(accel["a_heave"] != 0.0)
    np.testing.assert_allclose(accel["a_heave"], force["F_heave"], rtol=1e-12)      # both 2·σ·ξ
    np.testing.assert_allclose(accel["alpha_roll"], force["M_roll"] * DEG, rtol=1e-12)  # 15 deg/s² vs 15 N·m
    np.testing.assert_allclose(accel["alpha_pitch"], force["M_pitch"] * DEG, rtol=1e-12)


def test_sensors_with_zero_noise_echo_their_inputs(fmus):
    truth = {"z": 28.84, "z_dot": 0.1, "phi": 0.01, "theta": -0.02, "p": 0.003, "q": -0.004, "a_z": 0.2,
             "seabed_depth": 29.84, "delta_port": 0.05, "delta_stbd": -0.06, "delta_tail": 0.07}
    quiet = {name: 0.0 for name in ("sonar_sigma", "depth_sigma", "z_dot_sigma", "imu_angle_sigma",
                                    "imu_rate_sigma", "imu_accel_sigma", "flap_sigma", "adc_bits")}
    result = simulate(fmus["Sensors"][1], 0.1, start_values={**truth, **quiet})
    assert np.all(result["altitude_meas"] == truth["seabed_depth"] - truth["z"])
    assert np.all(result["depth_meas"] == truth["z"])
    for name in ("z_dot", "phi", "theta", "p", "q", "a_z", "delta_port", "delta_stbd", "delta_tail"):
        assert np.all(result[f"{name}_meas"] == truth[name]), name


def test_sensors_default_noise_and_adc(fmus):
    truth = {"z": 28.84, "seabed_depth": 29.84, "delta_port": 0.05}
    a = simulate(fmus["Sensors"][1], 5.0, start_values={**truth, "seed": 1})
    b = simulate(fmus["Sensors"][1], 5.0, start_values={**truth, "seed": 1})
    c = simulate(fmus["Sensors"][1], 5.0, start_values={**truth, "seed": 2})
    assert np.array_equal(a["altitude_meas"], b["altitude_meas"])
    assert not np.array_equal(a["altitude_meas"], c["altitude_meas"])
    assert np.std(a["altitude_meas"]) == pytest.approx(0.01, rel=0.15)
    assert np.mean(a["altitude_meas"]) == pytest.approx(1.0, abs=0.002)
    lsb = 60.0 * DEG / 1024
    codes = a["delta_port_meas"] / lsb
    assert np.allclose(codes, np.round(codes), atol=1e-9)
    assert abs(np.mean(a["delta_port_meas"]) - 0.05) < lsb


# -- bad parameters -------------------------------------------------------------------------
@pytest.mark.parametrize("name, start_values, named, extra", [
    ("Servos", {"duty_limit": 150.0}, "duty_limit", None),
    ("Servos", {"duty_update_period": -0.02}, "duty_update_period", None),
    ("Sensors", {"adc_bits": 2.5}, "adc_bits", None),
    ("Sensors", {"seed": -1.0}, "seed", None),
    ("Environment", {"profile": "no_such_course.csv"}, "profile", "no_such_course.csv"),
    ("Environment", {"speed_mode": "fast"}, "speed_mode", None),
    ("Environment", {"altitude_steps": "10=1.5"}, "altitude_steps", None),
])
def test_bad_parameters_fail_initialisation_by_name(fmus, name, start_values, named, extra):
    log = failing_init_message(fmus[name][1], start_values)
    assert f"parameter '{named}'" in log
    if extra:
        assert extra in log


def test_malformed_user_csv_fails_by_name(fmus, tmp_path):
    path = tmp_path / "bumpy.csv"
    path.write_text("x_m,seabed_depth_m\n0,20\n5,21\n5,22\n")
    log = failing_init_message(fmus["Environment"][1], {"profile": str(path)})
    assert "parameter 'profile'" in log and str(path) in log and "strictly increasing" in log


def test_user_csv_profile_in_the_fmu(fmus, tmp_path):
    path = tmp_path / "ramp.csv"
    path.write_text("x_m,seabed_depth_m\n0,20\n100,30\n")
    result = simulate(fmus["Environment"][1], 0.02, start_values={"profile": str(path), "x": 25.0})
    assert result["seabed_depth"][-1] == pytest.approx(22.5)
    assert math.isclose(result["seabed_depth"][0], 22.5)
