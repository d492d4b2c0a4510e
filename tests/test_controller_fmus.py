"""The LQR and PID FMUs: same connectors (incl. the measured flap angles), valid, described, reproducing their
shipped tables, named parameter errors.

Each FMU is built in its own process: in one process, a slave imported at build time
replaces ``seavis_core`` in ``sys.modules`` with its temporary copy, so a second
build's artefact hook cannot import the design modules.
"""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

# At module level, before any FMU runs in this process (a later import could find an FMU's partial seavis_core).
from seavis_core.controller_parameters import LQRParameters, PIDParameters
from seavis_core.lqr import LQRController
from seavis_core.paper_lqr import PaperLQRController
from seavis_core.pid import PIDController
from seavis_design import pid_reference_design as prd
from seavis_design.pid_tuning import REFERENCE

ROOT = Path(__file__).resolve().parents[1]
INPUTS = {"altitude_meas", "z_dot_meas", "phi_meas", "theta_meas", "p_meas", "q_meas", "U", "altitude_ref",
          "delta_port_meas", "delta_stbd_meas", "delta_tail_meas"}
OUTPUTS = {"u_port", "u_stbd", "u_tail"}
ANGLES = {"phi_meas", "theta_meas", "u_port", "u_stbd", "u_tail", "flap_limit",
          "delta_port_meas", "delta_stbd_meas", "delta_tail_meas"}
CONSTANT = {"altitude_meas": 0.9, "z_dot_meas": 0.02, "phi_meas": 0.01, "theta_meas": -0.01,
            "p_meas": 0.002, "q_meas": -0.003, "U": 4.2, "altitude_ref": 1.0,
            "delta_port_meas": 0.004, "delta_stbd_meas": -0.002, "delta_tail_meas": 0.003}
ORDER = ("altitude_meas", "z_dot_meas", "phi_meas", "theta_meas", "p_meas", "q_meas", "U", "altitude_ref",
         "delta_port_meas", "delta_stbd_meas", "delta_tail_meas")


#: String parameters and their defaults, Boolean parameters (default true), of the two FMUs.
STRING_PARAMETERS = {"flap_angle_source": "model", "design": "cascaded", "design_model": "physical",
                     "plant": "physical", "paper_gains": "text", "gains": "tuned", "control_weight": "paper"}
BOOLEAN_PARAMETERS = {"seabed_feedforward", "flap_angle_feedback", "demand_limit"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("controller_fmus")
    for name in ("LQR", "PID"):
        subprocess.run([sys.executable, str(ROOT / "components" / "build_fmus.py"), "--dest", str(dest), name],
                       check=True, cwd=ROOT, capture_output=True)
    return {name: str(dest / f"{name}.fmu") for name in ("LQR", "PID")}


_RUNNER = r"""
import json, sys
import fmpy
path, stop_time, start_values = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
messages = []
def logger(component, instance, status, category, message):
    messages.append(message.decode() if isinstance(message, bytes) else str(message))
try:
    result = fmpy.simulate_fmu(path, stop_time=stop_time, step_size=0.02, output_interval=0.02,
                               start_values=start_values, debug_logging=True, logger=logger)
    out = {name: result[name].tolist() for name in result.dtype.names}
    failed = False
except Exception:
    out, failed = None, True
print(json.dumps({"result": out, "messages": messages, "failed": failed}))
# The results are out: skip interpreter finalisation, where pythonfmu 0.7 binaries that fmpy has
# unloaded sometimes make glibc abort the process (docs/INTEROP.md, section 0).
import os; sys.stdout.flush(); os._exit(0)
"""


def _simulate(path, stop_time, start_values):
    """Run the FMU in a fresh interpreter (pythonfmu runs the first-loaded slave code of a script name)."""
    done = subprocess.run([sys.executable, "-c", _RUNNER, path, repr(stop_time), json.dumps(start_values)],
                          capture_output=True, text=True, cwd=ROOT)
    # pythonfmu FMUs may abort the interpreter at exit, after the report is written (docs/INTEROP.md).
    if done.returncode != 0 and not (done.returncode == -6 and done.stdout.strip()):
        raise AssertionError(f"runner failed ({done.returncode}): {done.stderr[-2000:]}")
    report = json.loads(done.stdout.strip().splitlines()[-1])
    if report["result"] is not None:
        report["result"] = {k: np.array(v) for k, v in report["result"].items()}
    return report


def _table(path, member):
    with zipfile.ZipFile(path) as z:
        return json.loads(z.read(f"resources/{member}"))


@pytest.mark.parametrize("name", ["LQR", "PID"])
def test_validates_and_declares_units(fmus, name):
    assert validate_fmu(fmus[name]) == []
    with zipfile.ZipFile(fmus[name]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    assert INPUTS | OUTPUTS <= set(variables)
    for vname, v in variables.items():
        assert v.get("description"), vname
        if vname in STRING_PARAMETERS:  # String parameters: no unit
            assert v.find("String").get("start") == STRING_PARAMETERS[vname] and v.get("causality") == "parameter"
            continue
        if vname in BOOLEAN_PARAMETERS:
            assert v.find("Boolean").get("start") == "true" and v.get("causality") == "parameter"
            continue
        real = v.find("Real")
        assert real is not None and real.get("unit"), vname
        if vname in ANGLES:
            assert real.get("unit") == "rad" and real.get("displayUnit") == "deg"


@pytest.mark.parametrize("name, member, core", [("LQR", "lqr_gains.json", LQRController),
                                                ("PID", "pid_gains.json", PIDController)])
def test_outputs_follow_the_shipped_table(fmus, name, member, core):
    table = _table(fmus[name], member)
    result = _simulate(fmus[name], 2.0, CONSTANT)["result"]
    t = result["time"]
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])
    assert np.all(u[t < 1.0 + 1e-9] == 0.0)  # off until start_time (the row at 1.00 is the step 0.98)
    c = core(table)
    expected = [list(c.update(round(tk - 0.02, 9), 0.02, *(CONSTANT[k] for k in ORDER))) for tk in t[1:]]
    assert u[1:] == pytest.approx(np.array(expected), abs=1e-12)


def test_lqr_on_its_reference_is_state_and_measured_flap_feedback(fmus):
    """Altitude on the reference, first active step: u = −K(U) x − K_servo(U) δ_meas, interpolated at 4.2 m/s."""
    table = _table(fmus["LQR"], "lqr_gains.json")
    values = dict(CONSTANT, altitude_meas=1.0, flap_angle_source="sensors")
    result = _simulate(fmus["LQR"], 1.04, values)["result"]
    t = result["time"]
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])[np.argmin(np.abs(t - 1.02))]
    speeds = table["speeds"]
    i = speeds.index(4.0)
    w = (4.2 - 4.0) / (speeds[i + 1] - speeds[i])
    K = (1 - w) * np.array(table["K"][i]) + w * np.array(table["K"][i + 1])
    Ks = (1 - w) * np.array(table["K_servo"][i]) + w * np.array(table["K_servo"][i + 1])
    x = [0.0, 0.02, 0.01, 0.002, -0.01, -0.003]
    delta = [values["delta_port_meas"], values["delta_stbd_meas"], values["delta_tail_meas"]]
    assert u == pytest.approx(-K @ x - Ks @ delta, abs=1e-12)


@pytest.mark.parametrize("name", ["LQR", "PID"])
def test_grid_not_covering_max_speed_fails_initialisation_naming_it(fmus, name):
    report = _simulate(fmus[name], 0.1, {"max_speed": 6.0})
    assert report["failed"]
    assert any("max_speed" in m for m in report["messages"]), report["messages"]


@pytest.mark.parametrize("name", ["LQR", "PID"])
def test_by_default_the_flap_angle_inputs_are_not_used(fmus, name):
    """flap_angle_source 'model' (default): ICD connectors only, the optional delta_*_meas inputs are ignored."""
    moved = _simulate(fmus[name], 1.5, CONSTANT)["result"]
    at_rest = _simulate(fmus[name], 1.5, dict(CONSTANT, delta_port_meas=0.0, delta_stbd_meas=0.0,
                                               delta_tail_meas=0.0))["result"]
    sensed = _simulate(fmus[name], 1.5, dict(CONSTANT, flap_angle_source="sensors"))["result"]
    for o in ("u_port", "u_stbd", "u_tail"):
        assert np.array_equal(moved[o], at_rest[o])
    assert any(not np.array_equal(moved[o], sensed[o]) for o in ("u_port", "u_stbd", "u_tail"))


@pytest.mark.parametrize("model", ["reference", "physical"])
def test_lqr_paper_design_follows_its_shipped_table(fmus, model):
    table = _table(fmus["LQR"], "paper_lqr_gains.json")
    result = _simulate(fmus["LQR"], 2.0, dict(CONSTANT, design="paper", design_model=model))["result"]
    t = result["time"]
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])
    c = PaperLQRController(table, LQRParameters(design="paper", design_model=model))
    expected = [list(c.update(round(tk - 0.02, 9), 0.02, *(CONSTANT[k] for k in ORDER))) for tk in t[1:]]
    assert u[1:] == pytest.approx(np.array(expected), abs=1e-12)
    assert np.any(u != 0.0)


def test_lqr_cascaded_design_on_the_reference_model_fails_initialisation_naming_it(fmus):
    report = _simulate(fmus["LQR"], 0.1, {"design_model": "reference"})
    assert report["failed"]
    assert any("design_model" in m for m in report["messages"]), report["messages"]


# -- the tuning records (what was matched), as shipped ----------------------------------------
RECORD_KEYS = {"matched", "pid_settling_time_s", "lqr_settling_time_s", "step_m", "band_m", "speed_m_s",
               "tolerance", "max_abs_pitch_rad", "pitch_within_objective", "structure_limited", "reason"}


@pytest.mark.parametrize("member", ["pid_gains.json", "pid_gains_reference.json"])
def test_each_tuning_record_shows_what_was_matched(fmus, member):
    record = _table(fmus["PID"], member)["tuning"]
    assert RECORD_KEYS <= set(record)
    assert record["tolerance"] == 0.10 and record["speed_m_s"] == 5.0 and record["step_m"] == 0.5
    pid, lqr = record["pid_settling_time_s"], record["lqr_settling_time_s"]
    assert record["matched"] == (pid is not None and abs(pid - lqr) <= record["tolerance"] * lqr)
    assert record["structure_limited"] == (not record["matched"])
    assert bool(record["reason"]) == (not record["matched"] or not record["pitch_within_objective"])
    assert record["pitch_within_objective"] == (record["max_abs_pitch_rad"] <= 5.0 * np.pi / 180.0)
    if member == "pid_gains.json":
        assert record["band_m"] == 0.05 and set(record["uncapped"]) >= {"scale", "pid_settling_time_s", "matched",
                                                                        "max_abs_pitch_rad"}
    else:
        assert record["band_m"] == 0.10 and record["lqr_limit_cycle_m"] > 0.05  # why not the 5 cm band
        assert record["reference_gains"]["holds_the_vehicle"] is False


def test_the_reference_record_is_reproduced_by_its_own_table(fmus):
    """The shipped reference table, run again in the tuning experiment, settles as its record says."""
    table = _table(fmus["PID"], "pid_gains_reference.json")
    settling, pitch, _ = REFERENCE.measure(PIDController(table))
    assert settling == pytest.approx(table["tuning"]["pid_settling_time_s"])
    assert pitch == pytest.approx(table["tuning"]["max_abs_pitch_rad"])
    lqr_settling, _, _ = REFERENCE.measure(prd.paper_lqr())
    assert lqr_settling == pytest.approx(table["tuning"]["lqr_settling_time_s"])


def test_pid_plant_reference_runs_the_reference_table(fmus):
    table = _table(fmus["PID"], "pid_gains_reference.json")
    result = _simulate(fmus["PID"], 2.0, dict(CONSTANT, plant="reference"))["result"]
    t = result["time"]
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])
    c = PIDController(table, PIDParameters(plant="reference"))
    expected = [list(c.update(round(tk - 0.02, 9), 0.02, *(CONSTANT[k] for k in ORDER))) for tk in t[1:]]
    assert u[1:] == pytest.approx(np.array(expected), abs=1e-12)
    assert np.any(u != 0.0)
    bad = _simulate(fmus["PID"], 0.1, {"plant": "nonlinear"})
    assert bad["failed"] and any("plant" in m for m in bad["messages"])
