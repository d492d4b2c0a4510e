"""The LQR and PID FMUs: valid, described, reproducing their shipped tables, named parameter errors.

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

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from seavis_core.lqr import LQRController
from seavis_core.pid import PIDController

ROOT = Path(__file__).resolve().parents[1]
INPUTS = {"altitude_meas", "z_dot_meas", "phi_meas", "theta_meas", "p_meas", "q_meas", "U", "altitude_ref"}
OUTPUTS = {"u_port", "u_stbd", "u_tail"}
ANGLES = {"phi_meas", "theta_meas", "u_port", "u_stbd", "u_tail", "flap_limit"}
CONSTANT = {"altitude_meas": 0.9, "z_dot_meas": 0.02, "phi_meas": 0.01, "theta_meas": -0.01,
            "p_meas": 0.002, "q_meas": -0.003, "U": 4.2, "altitude_ref": 1.0}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("controller_fmus")
    for name in ("LQR", "PID"):
        subprocess.run([sys.executable, str(ROOT / "components" / "build_fmus.py"), "--dest", str(dest), name],
                       check=True, cwd=ROOT, capture_output=True)
    return {name: str(dest / f"{name}.fmu") for name in ("LQR", "PID")}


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
        real = v.find("Real")
        assert real is not None and real.get("unit"), vname
        if vname in ANGLES:
            assert real.get("unit") == "rad" and real.get("displayUnit") == "deg"


@pytest.mark.parametrize("name, member, core", [("LQR", "lqr_gains.json", LQRController),
                                                ("PID", "pid_gains.json", PIDController)])
def test_outputs_follow_the_shipped_table(fmus, name, member, core):
    table = _table(fmus[name], member)
    result = fmpy.simulate_fmu(fmus[name], stop_time=2.0, step_size=0.02, output_interval=0.02,
                               start_values=CONSTANT)
    t = result["time"]
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])
    assert np.all(u[t < 1.0 + 1e-9] == 0.0)  # off until start_time (the row at 1.00 is the step 0.98)
    c = core(table)
    a = CONSTANT
    expected = [list(c.update(round(tk - 0.02, 9), 0.02, a["altitude_meas"], a["z_dot_meas"], a["phi_meas"],
                              a["theta_meas"], a["p_meas"], a["q_meas"], a["U"], a["altitude_ref"]))
                for tk in t[1:]]
    assert u[1:] == pytest.approx(np.array(expected), abs=1e-12)
    if name == "LQR":  # first active output: -K(U) x by hand, K interpolated at 4.2 m/s
        speeds = table["speeds"]
        i = speeds.index(4.0)
        w = (4.2 - 4.0) / (speeds[i + 1] - speeds[i])
        K = (1 - w) * np.array(table["K"][i]) + w * np.array(table["K"][i + 1])
        x = [0.1, 0.02, 0.01, 0.002, -0.01, -0.003]
        assert u[np.argmin(np.abs(t - 1.02))] == pytest.approx(-K @ x, abs=1e-12)


@pytest.mark.parametrize("name", ["LQR", "PID"])
def test_grid_not_covering_max_speed_fails_initialisation_naming_it(fmus, name):
    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    with pytest.raises(Exception):
        fmpy.simulate_fmu(fmus[name], stop_time=0.1, step_size=0.02, start_values={"max_speed": 6.0},
                          debug_logging=True, logger=logger)
    assert any("max_speed" in m for m in messages), messages
