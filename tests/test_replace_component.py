"""Replace a part: an independent servo FMU with the ICD connectors drops into the system.

``tests/fmu_sources/seavis_test_ideal_servo.py`` is an ideal rate-limited
servo written directly against pythonfmu (no SeaVis code). It replaces
``Servos.fmu`` as instance ``servos`` in the LQR ledges system, both ways
docs/INTEROP.md describes: editing the system in Python and writing an SSP, and
editing a copy of the SSD sources by hand. Our master runs it over the whole
course and the vehicle still follows the seabed.
"""

import shutil

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
# At collection, before any FMU runs here (an FMU's own pythonfmu copy would shadow the builder's binaries).
from pythonfmu.builder import FmuBuilder

from conftest import TEST_FMU_SOURCES
from orchestrator.errors import InputError
from orchestrator.cli.export import export_system
from orchestrator.results.read import load_series
from orchestrator.run.runner import RunTimes, run_system
from orchestrator.seavis.scenarios import build_system
from orchestrator.model.system import Connection
from orchestrator.ssp import read_system, validate_system

DEG = np.pi / 180
SERVO_INPUTS = ("u_port", "u_stbd", "u_tail")
SERVO_OUTPUTS = ("delta_port", "delta_stbd", "delta_tail", "pwm_port", "pwm_stbd", "pwm_tail")


@pytest.fixture(scope="module")
def ideal_servo(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ideal_servo")
    return FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_ideal_servo.py", dest=folder / "IdealServo.fmu")


def with_servos(fmu_dir, servo_fmu, name="ledges_ideal_servo"):
    """The LQR ledges system with ``servo_fmu`` as instance ``servos`` (edited in Python)."""
    system = build_system("ledges", fmu_dir)
    servos = system.component("servos")
    servos.fmu = servo_fmu
    servos.source = f"resources/{servo_fmu.name}"
    servos.parameters = {}
    # Not our servo: the controller feeds back the measured flap angles, not its model of our servos
    # (docs/INTEROP.md, "Other servos").
    system.component("controller").parameters["flap_angle_source"] = "sensors"
    for flap in ("port", "stbd", "tail"):
        system.connections.append(Connection("sensors", f"delta_{flap}_meas", "controller", f"delta_{flap}_meas"))
    system.name = name
    return system


@pytest.fixture(scope="module")
def run(ideal_servo, fmu_dir, tmp_path_factory):
    """The whole course (25 s) with the ideal servo, through an SSP written by our writer."""
    folder = tmp_path_factory.mktemp("replaced")
    archive = export_system(with_servos(fmu_dir, ideal_servo), folder / "ledges_ideal_servo.ssp")
    outcome, results = run_system(read_system(archive), folder / "results", progress=False, report=False)
    return outcome, load_series(results / "results.csv"), (results / "run.json").read_text()


def test_the_replacement_is_a_valid_fmu_with_the_icd_connectors(ideal_servo, fmu_dir):
    assert validate_fmu(str(ideal_servo)) == []
    ours = {v.name: v for v in read_model_description(str(fmu_dir / "Servos.fmu")).modelVariables}
    theirs = {v.name: v for v in read_model_description(str(ideal_servo)).modelVariables}
    for name in SERVO_INPUTS + SERVO_OUTPUTS:
        assert (theirs[name].causality, theirs[name].type, theirs[name].unit) == \
               (ours[name].causality, ours[name].type, ours[name].unit), name


def test_the_edited_system_is_valid(ideal_servo, fmu_dir):
    assert validate_system(with_servos(fmu_dir, ideal_servo)) == []


def test_an_fmu_without_the_icd_connectors_is_refused(test_fmus, fmu_dir):
    problems = validate_system(with_servos(fmu_dir, test_fmus["Lag"]))
    named = {p.element for p in problems}
    assert {f"ssd:Connector 'servos.{c}'" for c in SERVO_INPUTS + SERVO_OUTPUTS} <= named, problems
    with pytest.raises(InputError, match="has no variable 'u_port'"):
        export_system(with_servos(fmu_dir, test_fmus["Lag"]), fmu_dir.parent / "never_written.ssp")


def test_the_system_runs_the_replacement(run):
    outcome, series, info = run
    assert outcome.status == "completed" and outcome.end_time == 25.0
    assert '"model_name": "IdealServo"' in info
    # the ideal servo moves at its rate limit (12 deg/s) and never stops in a dead zone
    rate = np.abs(np.diff(series["servos.delta_port"])) / 0.005
    assert rate.max() == pytest.approx(np.deg2rad(12.0), rel=1e-9)
    assert np.all(np.isfinite(np.column_stack([series[c] for c in series])))


def _altitude_error(series):
    return series["environment.altitude_ref"] - (series["environment.seabed_depth"] - series["vehicle.z"])


def test_the_vehicle_still_follows_the_seabed(run):
    _, series, _ = run
    t, error = series["time"], _altitude_error(series)
    # a vehicle holding its start depth (28.84 m) would see the whole seabed relief as error
    holding = series["environment.altitude_ref"] - (series["environment.seabed_depth"] - 28.84)
    settled = t >= 3.0
    rms, rms_holding = np.sqrt(np.mean(error[settled] ** 2)), np.sqrt(np.mean(holding[settled] ** 2))
    assert rms < 0.7 * rms_holding, (rms, rms_holding)
    assert np.abs(error).max() < 1.02  # below the ledge height, as with our servos
    assert np.max(np.abs(series["vehicle.phi"])) < 5 * DEG and np.max(np.abs(series["vehicle.theta"])) < 5 * DEG
    # by the end of each flat it has taken up more than half of the seabed change before it
    seabed = series["environment.seabed_depth"]
    for end, previous in ((13.0, 1.0), (21.0, 13.0), (25.0, 21.0)):
        i, j = int(round(end / 0.005)), int(round(previous / 0.005))
        change = abs(seabed[i] - seabed[j])
        assert change > 0.5 and abs(error[i]) < 0.5 * change, (end, error[i], change)


def test_editing_the_ssd_sources_by_hand(ideal_servo, fmu_dir, ssp_dir, tmp_path):
    """docs/INTEROP.md, "Plug in your own FMU", by hand: copy the sources, put the FMUs in, change one source."""
    folder = tmp_path / "my_system"
    shutil.copytree(ssp_dir / "ledges", folder)
    for name in ("Environment", "ROTV", "Sensors", "LQR"):
        shutil.copy(fmu_dir / f"{name}.fmu", folder / "resources")
    shutil.copy(ideal_servo, folder / "resources")
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert text.count('source="resources/Servos.fmu"') == 1
    ssd.write_text(text.replace('source="resources/Servos.fmu"', 'source="resources/IdealServo.fmu"'))
    system = read_system(folder)  # validates against the FMUs
    assert system.component("servos").fmu == folder / "resources" / "IdealServo.fmu"
    outcome, results = run_system(system, tmp_path / "results", times=RunTimes(stop_time=2.0), progress=False,
                                  report=False)
    assert outcome.status == "completed"
    assert np.ptp(load_series(results / "results.csv")["servos.delta_port"]) > 0
