"""The ROTV FMU (components/slaves/seavis_rotv_fmu.py), ICD instance ``vehicle``.

The FMU is built once for this module. It must be a valid, self-describing
FMI 2.0 co-simulation FMU, reproduce the core (VehicleModel) bit for bit,
report bad parameters by name, and carry its model code in its resources.
"""

import json
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import build_fmus
from seavis_core.parameters import parameter_specs
from seavis_core.vehicle import VehicleModel, VehicleParameters

DT = 0.005
ICD_INPUTS = {"delta_port", "delta_stbd", "delta_tail", "U", "F_heave", "M_roll", "M_pitch",
              "a_heave", "alpha_roll", "alpha_pitch"}
ICD_OUTPUTS = {"x", "z", "z_dot", "w", "phi", "theta", "p", "q", "a_z"}
ANGLES = {"delta_port", "delta_stbd", "delta_tail", "phi", "theta"}
RATES = {"p", "q"}
#: Dimensionless Reals: declared with the unit "1" (a Unit whose BaseUnit has all exponents 0).
DIMENSIONLESS = {"rk4_substeps"}


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return str(build_fmus.build("ROTV", tmp_path_factory.mktemp("rotv_fmu")))


@pytest.fixture(scope="module")
def variables(fmu):
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    return root, {v.get("name"): v for v in root.find("ModelVariables")}


# -- model description ------------------------------------------------------

def test_fmu_validates(fmu):
    assert validate_fmu(fmu) == []


def test_icd_connectors(variables):
    _, by_name = variables
    assert {n for n, v in by_name.items() if v.get("causality") == "input"} == ICD_INPUTS
    assert {n for n, v in by_name.items() if v.get("causality") == "output"} == ICD_OUTPUTS
    parameters = {n for n, v in by_name.items() if v.get("causality") == "parameter"}
    assert parameters == {name for name, *_ in parameter_specs(VehicleParameters)} | {"rk4_substeps", "x0", "z0"}


def test_every_variable_has_a_description(variables):
    _, by_name = variables
    for name, variable in by_name.items():
        assert (variable.get("description") or "").strip(), name


def test_every_real_has_a_declared_unit(variables):
    root, by_name = variables
    declared = {u.get("name"): u for u in root.find("UnitDefinitions")}
    for name, variable in by_name.items():
        real = variable.find("Real")
        assert real is not None, name  # every variable of this FMU is a Real
        unit = real.get("unit")
        if name in DIMENSIONLESS:
            assert unit == "1" and dict(declared["1"].find("BaseUnit").attrib) == {}
            continue
        assert unit in declared, (name, unit)


def test_angles_display_in_degrees(variables):
    root, by_name = variables
    for name in ANGLES:
        real = by_name[name].find("Real")
        assert (real.get("unit"), real.get("displayUnit")) == ("rad", "deg"), name
    for name in RATES:
        real = by_name[name].find("Real")
        assert (real.get("unit"), real.get("displayUnit")) == ("rad/s", "deg/s"), name
    rad = next(u for u in root.find("UnitDefinitions") if u.get("name") == "rad")
    deg = rad.find("DisplayUnit")
    assert deg.get("name") == "deg" and float(deg.get("factor")) == pytest.approx(180.0 / np.pi, rel=1e-15)


def test_si_units_of_the_icd_connectors(variables):
    _, by_name = variables
    expected = {"U": "m/s", "F_heave": "N", "M_roll": "N.m", "M_pitch": "N.m", "x": "m", "z": "m",
                "z_dot": "m/s", "w": "m/s", "a_z": "m/s2"}
    for name, unit in expected.items():
        assert by_name[name].find("Real").get("unit") == unit, name


def test_parameter_defaults_are_the_core_defaults(variables):
    _, by_name = variables
    for name, default, unit, _ in parameter_specs(VehicleParameters):
        real = by_name[name].find("Real")
        assert float(real.get("start")) == pytest.approx(default, rel=1e-12), name
        assert real.get("unit") == unit, name


# -- the FMU is the core ------------------------------------------------------

def _input_signal(stop_time):
    """Piecewise-constant inputs, changing only at communication points."""
    names = ["U", "delta_port", "delta_stbd", "delta_tail", "F_heave", "M_roll", "M_pitch"]
    levels = [
        (0.0, [2.0, 0.02, -0.01, 0.03, 0.0, 0.0, 0.0]),
        (0.25, [5.0, -0.05, 0.04, 0.01, 2.0, -1.0, 0.5]),
        (0.6, [4.0, 0.0, 0.0, -0.02, 0.0, 1.5, 0.0]),
    ]
    rows = []
    for i, (t, values) in enumerate(levels):
        if i:
            rows.append((t, *levels[i - 1][1]))
        rows.append((t, *values))
    rows.append((stop_time, *levels[-1][1]))
    signal = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    return signal, levels


def _direct(levels, stop_time, substeps=1, x0=5.0, z0=28.84):
    model = VehicleModel(VehicleParameters(), substeps=substeps, x0=x0, depth0=z0)
    n = round(stop_time / DT)
    rows = []

    def record(t):
        z_dot, a_z = model.outputs()
        x, z, w, phi, p, theta, q = model.state
        rows.append((t, x, z, z_dot, w, phi, theta, p, q, a_z))

    model.inputs = list(levels[0][1])
    record(0.0)
    for k in range(n):
        t = k * DT
        model.inputs = list(next(v for start, v in reversed(levels) if t >= start - 1e-12))
        model.step(DT)
        record((k + 1) * DT)
    return np.array(rows)


@pytest.mark.parametrize("substeps", [1, 3])
def test_fmu_matches_the_core_simulation(fmu, substeps):
    stop_time = 1.0
    signal, levels = _input_signal(stop_time)
    result = fmpy.simulate_fmu(
        fmu, stop_time=stop_time, step_size=DT, output_interval=DT, input=signal,
        start_values={"rk4_substeps": substeps},
        output=["x", "z", "z_dot", "w", "phi", "theta", "p", "q", "a_z"],
    )
    direct = _direct(levels, stop_time, substeps=substeps)
    assert len(result) == len(direct)
    got = np.column_stack([result[n] for n in result.dtype.names])
    np.testing.assert_allclose(got[:, 0], direct[:, 0], atol=1e-12)
    np.testing.assert_allclose(got[:, 1:], direct[:, 1:], rtol=0, atol=1e-12)
    # non-trivial trajectory: the vehicle really moved
    assert np.max(np.abs(direct[:, 5])) > 1e-2 and np.max(np.abs(direct[:, 6])) > 1e-3


def test_disturbance_accelerations_are_added_to_the_accelerations(fmu):
    """a_heave, alpha_roll, alpha_pitch raise ẇ, ṗ, q̇ by exactly those values (the acceleration reading)."""
    names = ["U", "a_heave", "alpha_roll", "alpha_pitch"]
    signal = np.array([(0.0, 0.0, 0.3, -0.2, 0.1), (0.1, 0.0, 0.3, -0.2, 0.1)],
                      dtype=[("time", float)] + [(n, float) for n in names])
    result = fmpy.simulate_fmu(fmu, stop_time=0.1, step_size=DT, output_interval=DT, input=signal,
                               output=["z", "w", "p", "q", "a_z"])
    t = result["time"]
    # At U = 0 and rest the vehicle only feels the disturbance at first: w ≈ a t, p ≈ α_roll t, q ≈ α_pitch t.
    assert result["w"][1] == pytest.approx(0.3 * t[1], rel=1e-3)
    assert result["p"][1] == pytest.approx(-0.2 * t[1], rel=1e-3)
    assert result["q"][1] == pytest.approx(0.1 * t[1], rel=1e-3)
    assert result["a_z"][0] == pytest.approx(0.3, rel=1e-12)


def test_fmu_initial_conditions_are_parameters(fmu):
    result = fmpy.simulate_fmu(fmu, stop_time=0.1, step_size=DT, start_values={"x0": 12.0, "z0": 3.5, "U": 2.0})
    assert result["x"][0] == 12.0 and result["z"][0] == 3.5
    assert result["x"][-1] == pytest.approx(12.0 + 0.2, rel=1e-12)
    assert np.all(result["z"] == 3.5)  # zero flaps: trim


# -- bad parameters -------------------------------------------------------------

@pytest.mark.parametrize("name, value", [("mass", -1.0), ("rk4_substeps", 0.0), ("rk4_substeps", 2.5),
                                         ("water_density", float("nan")), ("damping_roll", -3.0)])
def test_bad_parameter_fails_initialisation_with_its_name(fmu, name, value):
    messages = []

    def logger(component_environment, instance_name, status, category, message):
        messages.append((status, message.decode() if isinstance(message, bytes) else str(message)))

    with pytest.raises(Exception):
        fmpy.simulate_fmu(fmu, stop_time=0.1, step_size=DT, start_values={name: value},
                          logger=logger, debug_logging=True)
    errors = [text for status, text in messages if status >= 3]  # fmi2Error, fmi2Fatal
    assert any(f"parameter '{name}'" in text for text in errors), messages


# -- self-contained -----------------------------------------------------------------

def test_fmu_carries_the_model_code_in_its_resources(fmu):
    with zipfile.ZipFile(fmu) as archive:
        names = set(archive.namelist())
    for path in ("resources/seavis_rotv_fmu.py", "resources/seavis_slavekit.py",
                 "resources/seavis_core/vehicle.py", "resources/seavis_core/units.py",
                 "resources/seavis_core/errors.py", "resources/seavis_core/parameters.py"):
        assert path in names


def test_fmu_runs_in_a_fresh_process_without_the_source_tree(fmu, tmp_path):
    script = textwrap.dedent(f"""
        import importlib.util, json, sys
        assert importlib.util.find_spec("seavis_core") is None, "seavis_core importable from outside the FMU"
        assert not any("components" in p for p in sys.path), sys.path
        import fmpy
        r = fmpy.simulate_fmu({fmu!r}, stop_time=0.5, step_size={DT}, output_interval={DT},
                              start_values={{"U": 5.0, "delta_tail": 0.05}})
        mod = sys.modules.get("seavis_core.vehicle")
        print(json.dumps({{"theta": float(r["theta"][-1]), "z": float(r["z"][-1]),
                          "core": getattr(mod, "__file__", None)}}))
        # The results are out: skip interpreter finalisation, where pythonfmu 0.7 binaries that fmpy has
        # unloaded sometimes make glibc abort the process (docs/INTEROP.md, section 0).
        import os; sys.stdout.flush(); os._exit(0)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    # the core was loaded from the FMU's extracted resources
    assert out["core"] is not None and "resources" in out["core"]
    assert "components" not in out["core"]

    model = VehicleModel(x0=5.0, depth0=28.84)
    model.inputs = [5.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0]
    for _ in range(100):
        model.step(DT)
    assert out["theta"] == pytest.approx(model.state[5], abs=1e-12)
    assert out["z"] == pytest.approx(model.state[1], abs=1e-12)
