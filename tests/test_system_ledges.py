"""The headline scenario end to end: real FMUs, real SSP, our master, physical outcomes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.seavis.metrics import altitude_error
from orchestrator.results.read import load_series
from orchestrator.run.runner import run_system
from orchestrator.ssp import read_system

ROOT = Path(__file__).resolve().parents[1]
DEG = np.pi / 180


@pytest.fixture(scope="module")
def ledges_run(ssp_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("ledges")
    outcome, _ = run_system(read_system(ssp_dir / "ledges.ssp"), out)
    assert outcome.ok, outcome.error
    return out, load_series(out / "results.csv")


@pytest.fixture(scope="module")
def pid_run(ssp_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("ledges_pid")
    outcome, _ = run_system(read_system(ssp_dir / "ledges_pid.ssp"), out)
    assert outcome.ok, outcome.error
    return out, load_series(out / "results.csv")


def _after_start(series, t0=3.0):
    return series["time"] >= t0


#: Largest |altitude error| on the slope (x 17.5-43 m, after 3 s) [m]. The PID's single integrator, tuned
#: for the LQR's settling time on flat terrain (docs/CONTROLLERS.md), lags a 3.5 degree climb far more.
SLOPE_ERROR = {"ledges_run": 0.10, "pid_run": 0.50}
#: The ledges drop and rise 1.02 m over 4.9 m (17.8 degrees, ~1 s at 5 m/s). Pitch within +/-5 degrees (the
#: paper's objective) allows only ~0.4 m/s of depth rate, so a transient error of 0.6-0.9 m is unavoidable.
LEDGE_HEIGHT = 1.02


@pytest.mark.parametrize("run", ["ledges_run", "pid_run"])
def test_vehicle_follows_the_seabed_at_the_reference_altitude(run, request):
    _, s = request.getfixturevalue(run)
    e = altitude_error(s)
    x, t = s["vehicle.x"], s["time"]

    def worst(x_low, x_high, t_low=3.0):
        window = (x > x_low) & (x < x_high) & (t >= t_low)
        assert window.any(), (x_low, x_high)
        return np.max(np.abs(e[window]))

    # Flat seabed, controller settled: within 5 cm, before the slope, after it, and before the upward ledge.
    assert worst(8.0, 11.5, t_low=1.5) < 0.05
    assert worst(45.0, 69.0) < 0.05
    assert worst(95.0, 110.0) < 0.05
    # On the slope it follows with a bounded lag.
    assert worst(17.5, 43.0) < SLOPE_ERROR[run]
    # At the ledges the error peaks below the ledge height, and the vehicle never touches the seabed.
    assert worst(69.0, 80.0) < LEDGE_HEIGHT and worst(110.0, 118.0) < LEDGE_HEIGHT
    assert np.min(s["sensors.altitude_meas"][t >= 1.0]) > 0.05
    # It really travels the course.
    assert x[-1] > 120.0


@pytest.mark.parametrize("run", ["ledges_run", "pid_run"])
def test_attitude_stays_within_5_degrees_of_level(run, request):
    _, s = request.getfixturevalue(run)
    assert np.max(np.abs(s["vehicle.phi"])) < 5 * DEG
    assert np.max(np.abs(s["vehicle.theta"])) < 5 * DEG


def test_controller_really_steps_at_50_hz(ledges_run):
    _, s = ledges_run
    u = s["controller.u_tail"]
    rows = np.flatnonzero(np.diff(u) != 0.0) + 1
    assert len(rows) > 100
    # The controller (hint 0.02 s = 4 base steps) can only change its output on rows 1, 5, 9, ...
    assert np.all((rows - 1) % 4 == 0)
    # while the servos, at the base rate, change in between.
    d = s["servos.delta_tail"]
    servo_rows = np.flatnonzero(np.diff(d) != 0.0) + 1
    assert np.any((servo_rows - 1) % 4 != 0)


def test_seeded_runs_are_byte_identical(ssp_dir, ledges_run, tmp_path):
    out, _ = ledges_run
    outcome, _ = run_system(read_system(ssp_dir / "ledges.ssp"), tmp_path, report=False)
    assert outcome.ok
    assert (tmp_path / "results.csv").read_bytes() == (out / "results.csv").read_bytes()


def test_results_folder_has_run_info_metrics_and_report(ledges_run):
    out, s = ledges_run
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed"
    assert info["base_step"] == 0.005 and info["step_sizes"]["controller"] == pytest.approx(0.02)
    assert set(info["fmus"]) == {"environment", "vehicle", "sensors", "controller", "servos"}
    assert all(fmu["guid"] for fmu in info["fmus"].values())
    assert info["real_time_factor"] > 1
    metrics = json.loads((out / "metrics.json").read_text())
    kinds = [segment["kind"] for segment in metrics["segments"]]
    assert "slope up" in kinds and "ledge down" in kinds
    for segment in metrics["segments"]:
        assert segment["max_abs_altitude_error_m"] >= segment["rms_altitude_error_m"] > 0
    by_name = {segment["name"]: segment for segment in metrics["segments"]}
    # the ledge makes the error and the flaps peak, far above the settled flat before it
    ledge, flat = by_name["ledge down"], by_name["flat 2"]
    assert ledge["max_abs_altitude_error_m"] > 10 * flat["max_abs_altitude_error_m"]
    assert ledge["max_abs_delta_tail_rad"] > 3 * flat["max_abs_delta_tail_rad"]
    assert ledge["total_variation_delta_tail_rad"] > 0
    html = (out / "report.html").read_text()
    assert html.count("<svg") >= 4 and "Metrics per terrain segment" in html
    assert "http://" not in html.replace("http://www.w3.org", "")  # self-contained: no external loads
    columns = list(s)
    assert columns[0] == "time" and "environment.seabed_depth" in columns and "servos.pwm_tail" in columns


def test_cli_run_writes_the_report_and_bad_input_exits_2(ssp_dir, tmp_path):
    command = [sys.executable, "-m", "orchestrator", "run", str(ssp_dir / "ledges.ssp"), "--stop-time", "3",
               "--out", str(tmp_path / "cli"), "--quiet"]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "cli" / "report.html").exists()
    # a rerun into the used folder needs --overwrite; bad input then leaves the earlier results as they were
    bad = subprocess.run(command + ["--overwrite", "--param", "vehicle.mass=-1"], cwd=ROOT, capture_output=True,
                         text=True)
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "parameter 'mass'" in bad.stderr
    # named by the archive the user gave and the FMU inside it, not the temporary folder it was unpacked into
    assert bad.stderr.startswith(f"{ssp_dir / 'ledges.ssp'} (resources/ROTV.fmu): vehicle: "), bad.stderr
    assert (tmp_path / "cli" / "report.html").exists()
    unknown = subprocess.run(command + ["--overwrite", "--param", "vehicle.nonsense=1", "--param", "nobody.x=2"], cwd=ROOT,
                             capture_output=True, text=True)
    assert unknown.returncode == 2
    lines = unknown.stderr.strip().splitlines()
    assert len(lines) == 2 and "vehicle.nonsense" in lines[0] and "nobody" in lines[1]
