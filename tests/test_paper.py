"""The paper reproduction (orchestrator/seavis/paper/): qualitative results on short real runs, the claim
measurements and the page on canned results, the linearisation check in its child process, and the
`paper` command end to end (shortened)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.seavis import paper
from orchestrator.seavis.paper import (EXPERIMENTS, FAILS, HOLDS, MEASUREMENT_ERROR, NOT_COMPARABLE, Run, evaluate,
                                       step_responses)
from orchestrator.seavis.paper.experiments import GROUPS, members
from orchestrator.seavis.paper.linearisation import LINEARISATION_FILE, load_linearisation, run_linearisation
from orchestrator.seavis.paper.page import differences_html, write_index
from orchestrator.results import load_series
from orchestrator.runner import run_system
from orchestrator.seavis.scenarios import LEDGES_PROFILE, build_all
from orchestrator.ssp import read_system

DEG = math.pi / 180
NAMES = [e.name for e in EXPERIMENTS]


@pytest.fixture(scope="module")
def paper_ssp_dir(ssp_dir, fmu_dir, tmp_path_factory):
    """A folder with all six paper systems (the session's ssp_dir, or a fresh build if some are missing)."""
    if all((Path(ssp_dir) / f"{name}.ssp").is_file() for name in NAMES):
        return Path(ssp_dir)
    dest = tmp_path_factory.mktemp("paper_ssp")
    build_all(fmu_dir=fmu_dir, ssp_dir=dest, names=NAMES)
    return dest


def _run(ssp_dir, name, tmp_path, overrides, stop_time):
    out = tmp_path / f"{name}_{len(list(tmp_path.iterdir()))}"
    system = read_system(Path(ssp_dir) / f"{name}.ssp", work_dir=tmp_path / "work")
    outcome, _ = run_system(system, out, overrides, stop_time=stop_time, progress=False, report=False)
    assert outcome.ok, outcome.error
    return load_series(out / "results.csv")


# -- qualitative results on short runs through our master with the real FMUs ------------------------------------------

@pytest.mark.xfail(strict=True, reason="refuted by our reproduction (reports/paper, docs/PAPER.md): the PID tuned "
                   "to the LQR's settling time is the gentler controller; strict, so a change that makes the claim "
                   "hold fails here and the report's account must be updated")
def test_lqr_moves_its_flaps_less_than_the_pid_under_disturbances(paper_ssp_dir, tmp_path):
    """Sec. V-C / abstract: under the same disturbance draws the LQR's flap activity is lower than the PID's."""
    overrides = {("environment", "disturbance_x_start"): 0.0}  # disturbed from the start: a 12 s run suffices
    tv = {}
    for name in ("ledges_disturbed", "ledges_disturbed_pid"):
        s = _run(paper_ssp_dir, name, tmp_path, overrides, 12.0)
        assert np.any(s["environment.M_roll"] != 0.0)  # the disturbances really act
        keep = s["time"] >= paper.CONTROL_START
        tv[name] = sum(paper.total_variation(v, keep) for v in paper.flap_signals(s).values())
    assert tv["ledges_disturbed"] < tv["ledges_disturbed_pid"], tv


@pytest.fixture(scope="module")
def step_at_two_speeds(paper_ssp_dir, tmp_path_factory):
    """The scheduled LQR's response to a +0.5 m altitude-reference step at 2 and at 5 m/s."""
    tmp_path = tmp_path_factory.mktemp("gain_schedule")
    results = {}
    for speed in (2.0, 5.0):
        overrides = {("environment", "speed_mode"): "ramp", ("environment", "survey_speed"): speed,
                     ("environment", "altitude_steps"): "3:2.0"}
        s = _run(paper_ssp_dir, "gain_schedule", tmp_path, overrides, 30.0)
        (step,) = step_responses(s)
        assert step["size"] == pytest.approx(0.5) and step["U"] == pytest.approx(speed)
        results[speed] = step
    return results


def test_settling_after_a_reference_step_is_shorter_at_high_speed(step_at_two_speeds):
    """Sec. V-D: the scheduled LQR settles faster at 5 m/s than at 2 m/s."""
    fast, slow = step_at_two_speeds[5.0], step_at_two_speeds[2.0]
    assert fast["depth_settling"] is not None
    assert slow["depth_settling"] is None or fast["depth_settling"] < slow["depth_settling"], step_at_two_speeds


@pytest.mark.xfail(strict=True, reason="refuted by our reproduction (reports/paper, docs/PAPER.md): the depth-rate "
                   "limit grows with U, so the faster manoeuvre at 5 m/s needs about the same peak deflection")
def test_deflections_after_a_reference_step_are_smaller_at_high_speed(step_at_two_speeds):
    """Sec. V-D: ... with smaller deflections at 5 m/s than at 2 m/s."""
    fast, slow = step_at_two_speeds[5.0], step_at_two_speeds[2.0]
    assert fast["deflection"] < slow["deflection"], step_at_two_speeds


# -- the measurements on canned results ---------------------------------------------------------------------------------

def _profile_depth(x):
    data = np.loadtxt(LEDGES_PROFILE, delimiter=",", skiprows=1)
    return np.interp(x, data[:, 0], data[:, 1])


def _course_series(stop, error, theta, flap_scale, disturbed=False):
    """A ledges-course result: x from 5 m, 1 s ramp to 5 m/s, the vehicle at 1 m altitude + ``error(t)``."""
    t = np.arange(0.0, stop + 1e-9, 0.005)
    x = np.where(t < 1.0, 5.0 + 2.5 * t ** 2, 7.5 + 5.0 * (t - 1.0))
    seabed = _profile_depth(x)
    e = error(t, x)
    s = {"time": t, "vehicle.x": x, "environment.seabed_depth": seabed, "environment.altitude_ref": np.ones_like(t),
         "vehicle.z": seabed - 1.0 + e, "vehicle.phi": 0.01 * DEG * np.sin(2 * np.pi * 0.3 * t),
         "vehicle.theta": theta(t, x), "environment.U": np.minimum(5.0 * t, 5.0)}
    for i, flap in enumerate(paper.FLAPS):
        u = flap_scale * DEG * np.sin(2 * np.pi * (0.2 + 0.1 * i) * t) * (t >= 1.0)
        s[f"servos.delta_{flap}"] = u
        s[f"controller.u_{flap}"] = u
    zero = np.zeros_like(t)
    s["environment.F_heave"] = s["environment.M_roll"] = s["environment.M_pitch"] = zero
    return s


def _course_run(name, series, disturbed=False):
    experiment = next(e for e in EXPERIMENTS if e.name == name)
    env = {"profile": "ledges"}
    if disturbed:
        env.update(disturbance_sigma=0.4, disturbance_x_start=52.0, disturbance_x_end=148.0)
    info = {"status": "completed", "end_time": float(series["time"][-1]), "parameters": {"environment": env},
            "base_step": 0.005, "step_sizes": {"controller": 0.02}}
    return Run(experiment, series, info)


def _gain_series(tau_at_1, flap_at_1):
    """Flat seabed, 0 -> 5 m/s, +0.5 m altitude steps at U = 1..5 m/s; the error decays with tau/U, flaps ~ 1/U^2."""
    t = np.arange(0.0, 190.0 + 1e-9, 0.005)
    U = np.minimum(t / 32.0, 5.0)
    times = np.array([32.0, 64.0, 96.0, 128.0, 160.0])
    ref = 1.5 + 0.5 * np.searchsorted(times, t + 1e-9, side="right")
    e = np.zeros_like(t)
    theta = np.zeros_like(t)
    flaps = np.zeros_like(t)
    for k, t0 in enumerate(times):
        after = t >= t0
        speed = k + 1.0
        decay = np.exp(-(t - t0) / (tau_at_1 / speed)) * after
        e += 0.5 * decay * (t < t0 + 32.0)
        theta += 1.0 * DEG * decay * (t - t0) / (tau_at_1 / speed) * (t < t0 + 32.0)
        flaps += flap_at_1 * DEG / speed ** 2 * decay * (t < t0 + 32.0)
    s = {"time": t, "environment.U": U, "environment.altitude_ref": ref, "environment.seabed_depth": 29.84 + 0 * t,
         "vehicle.z": 29.84 - ref + e, "vehicle.phi": 0 * t, "vehicle.theta": theta, "vehicle.x": 5.0 + np.cumsum(U) * 0.005}
    for flap in paper.FLAPS:
        s[f"servos.delta_{flap}"] = flaps
        s[f"controller.u_{flap}"] = flaps
    return s


@pytest.fixture(scope="module")
def canned_runs():
    perfect = lambda t, x: 0.0 * t  # noqa: E731
    level = lambda t, x: 0.0 * t  # noqa: E731

    def pid_error(t, x):  # 5 cm on the slope's constant part, then a 9 cm overshoot and 3 cm at the ledge
        e = np.where((x > 11.7) & (x < 29.3), 0.05, 0.0)
        e = e - 0.09 * np.exp(-((x - 35.0) / 3.0) ** 2)
        return e - 0.6 * np.exp(-((x - 73.0) / 1.0) ** 2) + 0.03 * np.exp(-((x - 80.0) / 2.0) ** 2)

    def lqr_error(t, x):  # 10 cm on the slope, gone by the end of the plateau
        return np.where((x > 11.7) & (x < 29.3), 0.10, 0.0) * (t > 0)

    ledge_pitch = lambda t, x: 0.5 * DEG * np.exp(-((x - 72.0) / 2.0) ** 2)  # noqa: E731
    runs = {
        "ledges": _course_run("ledges", _course_series(21.0, lqr_error, ledge_pitch, 1.0)),
        "ledges_pid": _course_run("ledges_pid", _course_series(21.0, pid_error, level, 2.0)),
        "ledges_disturbed": _course_run("ledges_disturbed", _course_series(30.0, perfect, level, 1.0), True),
        "ledges_disturbed_pid": _course_run("ledges_disturbed_pid", _course_series(30.0, perfect, level, 2.0), True),
    }
    for name, tau in (("gain_schedule", 8.0), ("gain_schedule_pid", 8.0)):
        experiment = next(e for e in EXPERIMENTS if e.name == name)
        runs[name] = Run(experiment, _gain_series(tau, 3.0), {"status": "completed", "end_time": 190.0,
                                                              "parameters": {"environment": {"profile": "flat"}}})
    return runs


def test_every_claim_computes_on_canned_results(canned_runs):
    results = {r.id: r for r in evaluate(canned_runs) + evaluate(canned_runs, paper.QUALITATIVE)}
    assert len(results) == len(paper.CLAIMS) + len(paper.QUALITATIVE)
    assert not [r for r in results.values() if r.reason.startswith(MEASUREMENT_ERROR)]
    verdicts = {k: r.verdict for k, r in results.items()}
    # LQR nominal: on the reference everywhere except the slope (10 cm), 0.5 deg pitch at the ledge.
    assert verdicts["B-L1"] == HOLDS and verdicts["B-L3"] == HOLDS and verdicts["B-L4"] == HOLDS
    assert verdicts["B-L2"] == HOLDS and "slope 10.0 cm" in results["B-L2"].measured
    assert verdicts["B-L5"] == HOLDS                           # 0.50 deg against the paper's 0.51
    assert verdicts["B-L6"] == FAILS                           # 1 deg flaps against 3 deg
    # PID nominal: 5 cm on the slope (< LQR), the 9 cm overshoot, 3 cm after the ledge, flaps 2x the LQR's.
    assert verdicts["B-P1"] == HOLDS
    assert verdicts["B-P2"] == HOLDS and results["B-P2"].measured == "9.0 cm"
    assert verdicts["B-P3"] == HOLDS and results["B-P3"].measured.startswith("3.0 cm")
    assert verdicts["B-P7"] == HOLDS and results["B-P7"].measured.startswith("2.00×")
    assert verdicts["C-L1"] == HOLDS and verdicts["C-L2"] == FAILS   # no error at all: not the paper's 0.77 m
    assert verdicts["Q-1"] == HOLDS                            # the LQR's flaps move half as much
    assert verdicts["Q-2"] == FAILS                            # same frequencies for both
    # Gain scheduling: settling ~ 1/U, deflection ~ 1/U^2; roll is never excited.
    assert verdicts["D-1"] == HOLDS and verdicts["D-3"] == HOLDS and verdicts["D-4"] == HOLDS
    assert verdicts["D-2"] == NOT_COMPARABLE and "hardly excites roll" in results["D-2"].reason
    assert verdicts["Q-6"] == HOLDS


def test_claims_without_runs_are_not_comparable():
    runs = {e.name: Run(e, None, {}) for e in EXPERIMENTS}
    results = evaluate(runs) + evaluate(runs, paper.QUALITATIVE)
    assert {r.verdict for r in results} == {NOT_COMPARABLE}
    assert not [r for r in results if r.reason.startswith(MEASUREMENT_ERROR)]


def test_a_failed_or_short_run_is_not_comparable(canned_runs):
    runs = dict(canned_runs)
    failed = _course_run("ledges", canned_runs["ledges"].series)
    failed.info = dict(failed.info, status="failed", end_time=12.3)
    runs["ledges"] = failed
    result = {r.id: r for r in evaluate(runs)}["B-L1"]
    assert result.verdict == NOT_COMPARABLE and "failed at t = 12.30 s" in result.reason
    short = {name: canned_runs[name] for name in canned_runs}
    s = {k: v[:600] for k, v in canned_runs["ledges"].series.items()}  # 3 s: before the slope's end
    short["ledges"] = _course_run("ledges", s)
    result = {r.id: r for r in evaluate(short)}["B-L3"]
    assert result.verdict == NOT_COMPARABLE and "ends at x" in result.reason


def test_measurement_helpers():
    e = np.array([0.0, -0.4, -1.0, -0.5, 0.05, 0.02, 0.0])
    assert paper.overshoot(e, np.ones(7, bool)) == (pytest.approx(0.05), -1.0)
    assert paper.overshoot(-np.abs(e), np.ones(7, bool))[0] == 0.0
    t = np.arange(7.0)
    assert paper.settling_time(t, e, np.arange(7), 0.1) == 4.0
    assert paper.settling_time(t, e, np.arange(4), 0.1) is None
    assert paper.is_decreasing([5.0, 4.0, 4.1, 2.0], tolerance=0.25)
    assert not paper.is_decreasing([5.0, None, 2.0])
    assert not paper.is_decreasing([5.0])
    dt = 0.005
    tt = np.arange(0, 20, dt)
    slow = {"time": tt, **{f"servos.delta_{f}": 0.01 * np.sin(2 * np.pi * 0.2 * tt) for f in paper.FLAPS}}
    fast = {"time": tt, **{f"servos.delta_{f}": 0.01 * np.sin(2 * np.pi * 3.0 * tt) for f in paper.FLAPS}}
    keep = np.ones(len(tt), bool)
    a, b = paper.spectral_measures(slow, keep), paper.spectral_measures(fast, keep)
    assert a["centroid"] == pytest.approx(0.2, abs=0.05) and b["centroid"] == pytest.approx(3.0, abs=0.1)
    assert a["high_fraction"] < 0.01 and b["high_fraction"] > 0.99
    assert b["rms_rate"] == pytest.approx(0.01 * 2 * np.pi * 3.0 / np.sqrt(2), rel=0.01)


def test_every_experiment_is_drawn_in_one_known_group():
    assert sorted(e.name for g in GROUPS for e in members(g)) == sorted(NAMES)
    assert {g.kind for g in GROUPS} <= {"course", "gain_schedule"}
    assert all(len(members(g)) >= 1 for g in GROUPS)


# -- the linearisation check (a child process) and the page ------------------------------------------------------------

def test_linearisation_check_agrees_for_small_steps(tmp_path):
    """The check runs in its own process (components/ on its path only) and its JSON reads back as arrays."""
    result = run_linearisation(tmp_path, quiet=True)
    assert result.returncode == 0, result.stderr
    responses, _ = load_linearisation(tmp_path / LINEARISATION_FILE)
    assert [r["U"] for r in responses] == [1.0, 3.0, 5.0]
    for r in responses:
        assert r["z_error"] < 0.01 and r["theta_error"] < 0.01
        assert np.max(np.abs(r["theta"])) > 0.1 * DEG   # a visible response, not a trivial one
        assert r["eigenvalues"].dtype.kind == "c" and len(r["eigenvalues"]) == 6
        assert np.all(r["eigenvalues"].real < 1e-9)    # no unstable mode (docs/MODEL.md D1; zeros: depth, roll)


def _canned_linearisation(path, sensitivity=True):
    t = [0.0, 0.005, 0.01]
    entry = {"U": 1.0, "delta": 0.1 * DEG, "t": t, "z": [0.0, 1e-4, 3e-4], "theta": [0.0, 1e-3, 2e-3],
             "z_lin": [0.0, 1e-4, 3e-4], "theta_lin": [0.0, 1e-3, 2e-3], "z_error": 0.001, "theta_error": 0.002,
             "eigenvalues": [[-1.5, 2.0], [-1.5, -2.0], [-0.25, 0.0]]}
    data = {"responses": [entry]}
    if sensitivity:
        data["pitch_sensitivity"] = {"U": 5.0, "pitch_deg": 1.0, "printed_force": 663.3, "printed_accel": 5.70,
                                     "ours_force": 0.0, "climb": 0.0873}
    path.write_text(json.dumps(data), encoding="utf-8")


def test_linearisation_json_reads_back(tmp_path):
    _canned_linearisation(tmp_path / "lin.json")
    (r,), sensitivity = load_linearisation(tmp_path / "lin.json")
    assert isinstance(r["t"], np.ndarray) and r["t"][-1] == 0.01 and r["U"] == 1.0
    assert list(r["eigenvalues"]) == [complex(-1.5, 2.0), complex(-1.5, -2.0), -0.25]
    assert sensitivity["printed_force"] == 663.3
    _canned_linearisation(tmp_path / "lin.json", sensitivity=False)
    assert load_linearisation(tmp_path / "lin.json")[1] is None


def test_differences_template_is_filled(tmp_path):
    text = differences_html(tmp_path, {"printed_force": 663.3, "printed_accel": 5.70, "climb": 0.0873})
    assert "gives 663 N of heave force" in text and "5.7 m/s²" in text and "climb of 0.087 m/s" in text
    assert "{" not in text and "No tuning was done to hit the paper" in text
    assert "MODEL.md" in text and "CONTROLLERS.md" in text
    assert "gives – N" in differences_html(tmp_path)  # without the check's numbers, a dash, not a made-up value


def test_page_from_canned_results(canned_runs, tmp_path):
    """The page with every section; the linearisation section says why when the check left no results."""
    _canned_linearisation(tmp_path / LINEARISATION_FILE)
    report = write_index(tmp_path, canned_runs)
    text = report.path.read_text(encoding="utf-8")
    assert report.count(HOLDS) + report.count(FAILS) + report.count(NOT_COMPARABLE) == len(paper.CLAIMS)
    assert "-1.5+2j" in text and "0.10%" in text and "gives 663 N" in text
    assert text.count("<svg") == 5
    (tmp_path / LINEARISATION_FILE).unlink()
    text = write_index(tmp_path, canned_runs, linear_failure="exit 1: ModuleNotFoundError").path.read_text("utf-8")
    assert "The linearisation check gave no results: exit 1: ModuleNotFoundError" in text
    assert "<h2>Differences from the paper" in text and text.count("<svg") == 4


# -- the command ---------------------------------------------------------------------------------------------------------

def test_paper_command_writes_every_section(paper_ssp_dir, tmp_path):
    out = tmp_path / "paper"
    status = main(["paper", "--out", str(out), "--ssp-dir", str(paper_ssp_dir), "--stop-time-scale", "0.1",
                   "--quiet"])
    assert status == 0
    for name in NAMES:
        for file in ("results.csv", "run.json", "metrics.json", "report.html"):
            assert (out / name / file).is_file(), (name, file)
        assert json.loads((out / name / "run.json").read_text())["status"] == "completed"
    text = (out / "index.html").read_text(encoding="utf-8")
    for heading in ("Runs", "Claims of Sec. V", "Qualitative results", "Nominal comparison", "Robustness to disturbances",
                    "Gain scheduling (Sec. V-D)", "Settling time and flap deflection", "Reference steps",
                    "Linearisation", "Differences from the paper"):
        assert f"<h2>{heading}" in text, heading
    assert "No tuning was done to hit the paper" in text and "D1" in text
    assert text.count("<svg") >= 5
    assert "<script" not in text and "src=\"http" not in text and "<link" not in text  # self-contained
    claims = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert [c["id"] for c in claims["claims"]] == [c.id for c in paper.CLAIMS]
    assert not [c for c in claims["claims"] + claims["qualitative"] if c["reason"].startswith(MEASUREMENT_ERROR)]
    # Short runs reach neither the ledge nor a reference step: those claims say why they cannot be compared.
    by_id = {c["id"]: c for c in claims["claims"]}
    assert by_id["B-L3"]["verdict"] == NOT_COMPARABLE and by_id["D-1"]["verdict"] == NOT_COMPARABLE
    # --no-run rebuilds the page from the results folders.
    (out / "index.html").unlink()
    assert main(["paper", "--out", str(out), "--no-run", "--quiet"]) == 0
    assert (out / "index.html").is_file()


def test_paper_command_reports_missing_systems(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path / "out"), "--ssp-dir", str(tmp_path), "--quiet"]) == 2
    assert "ledges.ssp" in capsys.readouterr().err
