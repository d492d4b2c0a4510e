"""The paper reproduction (orchestrator/seavis/paper/): qualitative results on short real runs, the claim
measurements, the tuning-record precondition, the ablations and the page on canned results, the
linearisation check in its child process, and the `paper` command end to end (shortened)."""

import io
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli.main import main
from orchestrator.seavis import paper
from orchestrator.seavis.metrics import actuation
from orchestrator.seavis.paper import (ABLATIONS, EXPERIMENTS, FAILS, HOLDS, MEASUREMENT_ERROR, NOT_COMPARABLE, NOT_MATCHED,
                                       PHYSICAL, PUBLISHED, STUDIES, Run, Tuning, evaluate, read_tuning, step_responses)
from orchestrator.seavis.paper.ablations import ablation_experiments, flips
from orchestrator.seavis.paper.disturbance import heave_sigma
from orchestrator.seavis.paper.experiments import GROUPS
from orchestrator.seavis.paper.linearisation import LINEARISATION_FILE, load_linearisation, run_linearisation
from orchestrator.seavis.paper.page import differences_html, write_index
from orchestrator.seavis.paper.tables import runs_table
from orchestrator.seavis.paper.studies import members
from orchestrator.results.read import load_series
from orchestrator.run.runner import RunTimes, run_system
from orchestrator.seavis.scenarios import LEDGES_PROFILE, build_all
from orchestrator.ssp import read_system

DEG = math.pi / 180
NAMES = [e.name for e in EXPERIMENTS]
#: Matched and not-matched tuning records, as the PID FMU carries them.
MATCHED = Tuning("physical", "canned", {"matched": True, "pid_settling_time_s": 1.2, "lqr_settling_time_s": 1.1,
                                        "tolerance": 0.10, "step_m": 0.5, "band_m": 0.05})
NOT_MATCHED_RECORD = Tuning("physical", "canned", {"matched": False, "pid_settling_time_s": 1.84,
                                                   "lqr_settling_time_s": 1.11, "tolerance": 0.10,
                                                   "reason": "structure-limited"})


@pytest.fixture(scope="module")
def paper_ssp_dir(ssp_dir, fmu_dir, tmp_path_factory):
    """A folder with every system of both studies (the session's ssp_dir, or a fresh build if some are missing)."""
    return _systems(ssp_dir, fmu_dir, tmp_path_factory, NAMES)


@pytest.fixture(scope="module")
def physical_ssp_dir(ssp_dir, fmu_dir, tmp_path_factory):
    """A folder with the physical study's systems."""
    return _systems(ssp_dir, fmu_dir, tmp_path_factory, [e.name for e in PHYSICAL.experiments])


def _systems(ssp_dir, fmu_dir, tmp_path_factory, names):
    if all((Path(ssp_dir) / f"{name}.ssp").is_file() for name in names):
        return Path(ssp_dir)
    dest = tmp_path_factory.mktemp("paper_ssp")
    build_all(fmu_dir=fmu_dir, ssp_dir=dest, names=names)
    return dest


def _run(ssp_dir, name, tmp_path, overrides, stop_time):
    out = tmp_path / f"{name}_{len(list(tmp_path.iterdir()))}"
    system = read_system(Path(ssp_dir) / f"{name}.ssp", work_dir=tmp_path / "work")
    outcome, _ = run_system(system, out, overrides, times=RunTimes(stop_time=stop_time), progress=False, report=False)
    assert outcome.ok, outcome.error
    return load_series(out / "results.csv")


# -- qualitative results on short runs through our master with the real FMUs ------------------------------------------

@pytest.fixture(scope="module")
def disturbed_flap_travel(physical_ssp_dir, tmp_path_factory):
    """Total flap travel [rad] of the physical LQR and PID under the same draws (disturbed from the start, 12 s).

    The disturbances must really act (as accelerations, the reference's reading): checked here, outside the
    expected failure below, so that a run without them is an error and not an expected failure.
    """
    tmp_path = tmp_path_factory.mktemp("disturbed")
    overrides = {("environment", "disturbance_x_start"): 0.0}
    tv = {}
    for name in ("ledges_disturbed", "ledges_disturbed_pid"):
        s = _run(physical_ssp_dir, name, tmp_path, overrides, 12.0)
        if not np.any(s["environment.alpha_roll"] != 0.0):
            raise RuntimeError(f"{name}: no roll disturbance acted")
        keep = s["time"] >= paper.CONTROL_START
        tv[name] = sum(paper.total_variation(v, keep) for v in paper.flap_signals(s).values())
    return tv


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="not the paper's order on the physical plant (reports/paper, docs/PAPER.md): "
                   "there the PID is the gentler controller; its tuning record says it did not match the LQR's "
                   "settling time (matched: false), so the report calls the claim 'not comparable: PID not matched'. "
                   "Strict, so a change that makes the order hold fails here and the account must be updated")
def test_lqr_moves_its_flaps_less_than_the_pid_under_disturbances(disturbed_flap_travel):
    """Sec. V-C / abstract: under the same disturbance draws the LQR's flap activity is lower than the PID's."""
    tv = disturbed_flap_travel
    assert tv["ledges_disturbed"] < tv["ledges_disturbed_pid"], tv


@pytest.fixture(scope="module")
def step_at_two_speeds(physical_ssp_dir, tmp_path_factory):
    """The scheduled LQR's response to a +0.5 m altitude-reference step at 2 and at 5 m/s."""
    tmp_path = tmp_path_factory.mktemp("gain_schedule")
    results = {}
    for speed in (2.0, 5.0):
        overrides = {("environment", "speed_mode"): "ramp", ("environment", "survey_speed"): speed,
                     ("environment", "altitude_steps"): "3:2.0"}
        s = _run(physical_ssp_dir, "gain_schedule", tmp_path, overrides, 30.0)
        (step,) = step_responses(s)
        assert step["size"] == pytest.approx(0.5) and step["U"] == pytest.approx(speed)
        results[speed] = step
    return results


def test_settling_after_a_reference_step_is_shorter_at_high_speed(step_at_two_speeds):
    """Sec. V-D: the scheduled LQR settles faster at 5 m/s than at 2 m/s."""
    fast, slow = step_at_two_speeds[5.0], step_at_two_speeds[2.0]
    assert fast["depth_settling"] is not None
    assert slow["depth_settling"] is None or fast["depth_settling"] < slow["depth_settling"], step_at_two_speeds


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="does not hold on the physical plant (reports/paper, docs/PAPER.md): the "
                   "depth-rate limit grows with U, so the faster manoeuvre at 5 m/s needs about the same peak "
                   "deflection")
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
    for name, tau in (("flat_step", FLAT_STEP_TAU["LQR"]), ("flat_step_pid", FLAT_STEP_TAU["PID"])):
        experiment = next(e for e in EXPERIMENTS if e.name == name)
        runs[name] = Run(experiment, _step_series(tau), {"status": "completed", "end_time": 30.0,
                                                         "parameters": {"environment": {"profile": "flat"}}})
    return runs


#: Time constants [s] of the canned flat-step runs: the 0.5 m error decays into the 5 cm band after tau·ln(10).
FLAT_STEP_TAU = {"LQR": 1.0, "PID": 0.6}


def _step_series(tau):
    """Flat seabed, 5 m/s, altitude reference 1 m, +0.5 m at t = 5 s, the error decaying as exp(-(t - 5)/tau)."""
    t = np.arange(0.0, 30.0 + 1e-9, 0.005)
    ref = np.where(t >= 5.0, 1.5, 1.0)
    e = np.where(t >= 5.0, 0.5 * np.exp(-(t - 5.0) / tau), 0.0)
    s = {"time": t, "environment.U": np.minimum(5.0 * t, 5.0), "environment.altitude_ref": ref,
         "environment.seabed_depth": 29.84 + 0 * t, "vehicle.z": 29.84 - ref + e, "vehicle.phi": 0 * t,
         "vehicle.theta": 0 * t, "vehicle.x": 5.0 + 5.0 * t}
    for flap in paper.FLAPS:
        s[f"servos.delta_{flap}"] = s[f"controller.u_{flap}"] = 0.01 * e
    return s


def test_every_claim_computes_on_canned_results(canned_runs):
    results = {r.id: r for r in evaluate(canned_runs, tuning=MATCHED) + evaluate(canned_runs, paper.QUALITATIVE,
                                                                                  MATCHED)}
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
    assert verdicts["Q-6"] == HOLDS and "matched: PID settles in 1.20 s, LQR in 1.10 s" in results["Q-6"].measured


#: The claims that compare PID and LQR, and so need the PID tuned to the LQR's settling time.
NEEDS_MATCH = {"B-P1", "B-P7", "C-P3", "Q-1", "Q-2", "Q-3"}


def test_comparisons_need_the_pid_match_and_are_never_refuted_without_it(canned_runs):
    """Item 3: without a record showing the match, a PID-against-LQR claim is "not comparable: PID not matched"
    (its measurement still shown); the claims on one controller keep their verdicts; Q-6 reads the record."""
    registry = paper.CLAIMS + paper.QUALITATIVE
    assert {c.id for c in registry if c.needs_match} == NEEDS_MATCH
    matched = {r.id: r for r in evaluate(canned_runs, registry, MATCHED)}
    for tuning in (NOT_MATCHED_RECORD, None):
        results = {r.id: r for r in evaluate(canned_runs, registry, tuning)}
        for cid in NEEDS_MATCH:
            assert results[cid].verdict == NOT_COMPARABLE and results[cid].reason.startswith(NOT_MATCHED), cid
            assert results[cid].measured == matched[cid].measured and matched[cid].verdict in results[cid].reason
        assert {cid: r.verdict for cid, r in results.items() if cid not in NEEDS_MATCH | {"Q-6"}} == \
            {cid: r.verdict for cid, r in matched.items() if cid not in NEEDS_MATCH | {"Q-6"}}
    q6 = {r.id: r for r in evaluate(canned_runs, registry, NOT_MATCHED_RECORD)}["Q-6"]
    assert q6.verdict == FAILS and "not matched: PID settles in 1.84 s, LQR in 1.11 s" in q6.measured
    assert "structure-limited" in q6.measured


def _pid_fmu_ssp(path, files):
    """A packed system holding resources/PID.fmu with the given ``{member: text}`` files."""
    fmu = io.BytesIO()
    with zipfile.ZipFile(fmu, "w") as archive:
        for name, text in files.items():
            archive.writestr(name, text)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", "<ssd/>")
        archive.writestr("resources/PID.fmu", fmu.getvalue())
    return path


def test_tuning_record_is_read_from_the_pid_fmu_in_the_system(tmp_path):
    record = {"matched": False, "pid_settling_time_s": 1.84, "lqr_settling_time_s": 1.11, "tolerance": 0.1,
              "step_m": 0.5, "band_m": 0.05, "max_abs_pitch_rad": 0.08, "structure_limited": True,
              "reason": "the demand limit", "uncapped": {"scale": 0.9, "pid_settling_time_s": 1.2, "matched": True}}
    ssp = _pid_fmu_ssp(tmp_path / "ledges_pid.ssp", {
        "resources/pid_gains.json": json.dumps({"P": [1], "tuning": record}),
        "resources/pid_gains_reference.json": json.dumps({"tuning": dict(record, matched=True,
                                                                         pid_settling_time_s=1.05)})})
    physical, reference = read_tuning(ssp, "physical"), read_tuning(ssp, "reference")
    assert not physical.matched and physical.pid_settling_time == 1.84 and physical.lqr_settling_time == 1.11
    assert physical.describe().startswith(
        "not matched: PID settles in 1.84 s, LQR in 1.11 s (rule: within 10%), 0.5 m step, 5 cm band; pitch up to "
        "4.58° in the tuning run (objective ±5°); the structure cannot meet the rule within the pitch objective; the "
        "demand limit; with the altitude scale uncapped (0.9) the PID settles in 1.20 s, matched")
    assert reference.matched and reference.pid_settling_time == 1.05
    missing = read_tuning(tmp_path / "absent.ssp", "physical")
    assert not missing.matched and missing.error and missing.describe().startswith("no tuning record")
    no_record = read_tuning(_pid_fmu_ssp(tmp_path / "old.ssp", {"resources/pid_gains.json": "{}"}), "reference")
    assert not no_record.matched and "KeyError" in no_record.error


def test_ablations_say_which_verdict_they_flip(canned_runs):
    """An ablated run replaces its role in the physical study; the flips are the verdicts that change."""
    tuning = Tuning("physical", "canned", dict(MATCHED.record, uncapped={"scale": 0.8, "matched": True,
                                                                         "pid_settling_time_s": 1.15}))
    experiments, skipped = ablation_experiments(tuning)
    assert [e.name for e in experiments] == [a.folder for a in ABLATIONS] and not skipped
    a4 = next(e for e in experiments if e.name.endswith("uncapped"))
    assert a4.system == "ledges_pid" and a4.overrides == (("controller", "altitude_scale", 0.8),) and not a4.report
    assert "A4" in ablation_experiments(MATCHED)[1]  # no uncapped tuning in the record: not run, and why
    runs = dict(canned_runs)
    tilted = {k: v.copy() for k, v in canned_runs["ledges"].series.items()}
    tilted["servos.delta_tail"] = tilted["servos.delta_tail"] * 3.0   # 3 deg peak tail deflection: B-L6 holds
    for e in experiments:
        runs[e.name] = Run(e, tilted if e.role_name == "ledges" else canned_runs[e.role_name].series,
                           canned_runs[e.role_name].info)
    baseline = evaluate(canned_runs, paper.CLAIMS + paper.QUALITATIVE, tuning)
    results = {r.ablation.name: r for r in flips(runs, baseline, tuning)}
    assert ("B-L6", FAILS, HOLDS) in results["A1"].flipped and results["A1"].status == "completed"
    assert results["A3"].flipped == []   # the same PID run: nothing changes


def test_actuation_of_deflections_and_commands():
    t = np.linspace(0.0, 2.0, 401)
    s = {"time": t}
    for i, flap in enumerate(paper.FLAPS):
        s[f"servos.delta_{flap}"] = (i + 1) * 0.01 * np.sin(2 * np.pi * t)
        s[f"controller.u_{flap}"] = np.where(t >= 1.0, (i + 1) * 0.02, 0.0)
    a = actuation(s, t >= 0.0)
    assert a["max_abs_delta_stbd_rad"] == pytest.approx(0.02, rel=1e-3)
    assert a["total_variation_delta_port_rad"] == pytest.approx(4 * 0.01 * 2, rel=1e-3)  # two periods, 4 amplitudes
    assert a["max_abs_u_tail_rad"] == pytest.approx(0.06) and a["total_variation_u_tail_rad"] == pytest.approx(0.06)
    assert a["rms_delta_tail_rad"] == pytest.approx(0.03 / np.sqrt(2), rel=5e-3)
    assert "max_abs_u_port_rad" not in actuation({"time": t, "servos.delta_port": t}, t >= 0)


def test_heave_disturbance_sigma_is_stated_for_both_readings():
    x = np.linspace(40.0, 160.0, 2401)
    rng = np.random.default_rng(3)
    draws = np.repeat(rng.normal(0.0, 0.4, 2401 // 100 + 1), 100)[:2401] * ((x >= 52) & (x <= 148))
    experiment = next(e for e in EXPERIMENTS if e.name == "ledges_disturbed")
    env = {"disturbance_sigma": 0.4, "disturbance_x_start": 52.0, "disturbance_x_end": 148.0}
    accel = Run(experiment, {"vehicle.x": x, "environment.a_heave": 2.0 * draws},
                {"parameters": {"environment": dict(env, disturbance_reading="acceleration")}})
    force = Run(experiment, {"vehicle.x": x, "environment.F_heave": 2.0 * draws},
                {"parameters": {"environment": dict(env, disturbance_reading="force"),
                                "vehicle": {"mass": 30.0, "added_mass_heave": 70.0}}})
    a, f = heave_sigma(accel), heave_sigma(force)
    assert a["reading"] == "acceleration" and a["stated"] == pytest.approx(0.8)
    assert f["reading"] == "force" and f["stated"] == pytest.approx(0.008)
    assert a["measured"] == pytest.approx(100.0 * f["measured"]) and 0.3 < a["measured"] < 1.5
    assert heave_sigma(Run(experiment, None, {"parameters": {"environment": {"disturbance_sigma": 0.0}}})) is None


def test_claims_without_runs_are_not_comparable():
    runs = {e.role_name: Run(e, None, {}) for e in PHYSICAL.experiments}
    results = evaluate(runs, tuning=MATCHED) + evaluate(runs, paper.QUALITATIVE, MATCHED)
    # Q-6 is the tuning record's own claim: it needs no run.
    assert {r.verdict for r in results if r.id != "Q-6"} == {NOT_COMPARABLE}
    q6 = next(r for r in results if r.id == "Q-6")
    assert q6.verdict == HOLDS and "gain-schedule step: gain_schedule: no results" in q6.measured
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


def test_a_diverged_run_does_not_hold(canned_runs):
    """A controller whose run diverges fails every claim on it (not "holds" by an accident of the measure)."""
    runs = dict(canned_runs)
    s = dict(canned_runs["ledges_pid"].series)
    s["vehicle.z"] = s["vehicle.z"] + np.where(s["time"] > 10.0, 1e6 * (s["time"] - 10.0), 0.0)
    runs["ledges_pid"] = _course_run("ledges_pid", s)
    results = {r.id: r for r in evaluate(runs, tuning=MATCHED)}
    assert results["B-P3"].verdict == FAILS and results["B-P3"].measured == "diverged"
    assert "ledges_pid diverged: |e| > 10 m from t = 10.0 s" in results["B-P3"].reason
    assert results["B-L1"].verdict == HOLDS   # the LQR's run is untouched
    assert results["B-P1"].verdict == FAILS   # a comparison with a diverged controller does not hold either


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


def test_every_experiment_is_drawn_in_one_known_group_of_its_study():
    assert sorted(e.name for st in STUDIES for g in GROUPS for e in members(g, st)) == sorted(NAMES)
    assert {g.kind for g in GROUPS} <= {"course", "gain_schedule", "step"}
    assert all(len(members(g, st)) == 2 for g in GROUPS for st in STUDIES)
    # Both studies run the same roles; the published one on the paper_* systems.
    assert [e.role_name for e in PUBLISHED.experiments] == [e.role_name for e in PHYSICAL.experiments]
    assert all(e.name == "paper_" + e.role_name for e in PUBLISHED.experiments)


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


def _both_studies(canned_runs):
    """``{name: Run}`` of both studies from the canned physical runs (the published study gets the same results)."""
    runs = {e.name: canned_runs[e.role_name] for e in PHYSICAL.experiments}
    runs.update({e.name: Run(e, canned_runs[e.role_name].series, canned_runs[e.role_name].info)
                 for e in PUBLISHED.experiments})
    return runs


def test_page_from_canned_results(canned_runs, tmp_path):
    """The page with every section, per plant; the linearisation section says why when the check left no results."""
    _canned_linearisation(tmp_path / LINEARISATION_FILE)
    runs = _both_studies(canned_runs)
    report = write_index(tmp_path, runs, {"published": MATCHED, "physical": NOT_MATCHED_RECORD}, ablations=ABLATIONS,
                         skipped={"A4": "no uncapped tuning"})
    text = report.path.read_text(encoding="utf-8")
    assert report.count(HOLDS) + report.count(FAILS) + report.count(NOT_COMPARABLE) == 2 * len(paper.CLAIMS)
    assert "-1.5+2j" in text and "0.10%" in text and "gives 663 N" in text
    # per study: nominal, disturbed, gain schedule, settling, the tuning step; the linearisation
    assert text.count("<svg") == 11
    for heading in ("The paper's question", "The reference's logged runs against ours", "Every comparison of PID and LQR",
                    "Tuning records", "Claims of Sec. V, measured on both plants", "Ablations", "Actuation",
                    "Disturbances met"):
        assert f"<h2>{heading}" in text, heading
    assert text.index("<h2>The paper's question") < text.index("<h2>The reference's logged runs") < text.index(
        "<h2>Claims of Sec. V")
    assert "No reference logs were read" in text
    # The published pair is judged as it ran, its measured settling times beside each comparison (the canned flat
    # steps decay with 1.0 s and 0.6 s: 2.30 s and 1.38 s into the 5 cm band); the physical pair is not matched.
    published, physical = ({r.id: r for r in report.studies[n].claims + report.studies[n].qualitative}
                           for n in ("published", "physical"))
    assert published["B-P1"].verdict == HOLDS and physical["B-P1"].verdict == NOT_COMPARABLE
    assert "the pair as it ran, not matched: PID settles in 1.38 s, LQR in 2.30 s" in published["B-P1"].reason
    assert physical["B-P1"].reason.startswith(NOT_MATCHED)
    assert "LQR 2.30 s, PID 1.38 s: not matched (rule: within 10%)" in text
    # The ablations not run are listed with why; the tuning table shows each record as it is.
    assert "not run: no uncapped tuning" in text
    assert "not matched: PID settles in 1.84 s, LQR in 1.11 s" in text
    # The runs table reads as text: the canned runs' environment, no JSON braces or quotes.
    assert '<td class="def">profile: ledges</td>' in text and "{&quot;" not in text
    data = json.loads((tmp_path / "claims.json").read_text(encoding="utf-8"))
    assert set(data["studies"]) == {"published", "physical"}
    assert data["studies"]["physical"]["tuning"]["matched"] is False
    assert [a["id"] for a in data["ablations"]] == [a.name for a in ABLATIONS]
    (tmp_path / LINEARISATION_FILE).unlink()
    text = write_index(tmp_path, runs, linear_failure="exit 1: ModuleNotFoundError").path.read_text("utf-8")
    assert "The linearisation check gave no results: exit 1: ModuleNotFoundError" in text
    assert "<h2>Differences from the paper" in text and text.count("<svg") == 10


def test_the_runs_table_shows_design_and_environment_as_text():
    """Each run's design and environment parameters as ``name: value`` pairs, as every report shows run.json."""
    experiment = next(e for e in EXPERIMENTS if e.name == "paper_ledges_disturbed")
    info = {"status": "completed", "end_time": 25.0, "wall_time_s": 1.25,
            "parameters": {"controller": {"design": "paper", "design_model": "reference", "gain": 3.0},
                           "environment": {"profile": "ledges", "ramp_time": 1.0, "survey_speed": 5.0,
                                           "disturbance_sigma": 0.4, "disturbance_reading": "acceleration",
                                           "seed": 1.0}}}
    bare = {"status": "completed", "end_time": 25.0, "parameters": {}}
    text = runs_table([("As published", Run(experiment, None, info)), ("As published", Run(experiment, None, bare))])
    assert '<td class="def">design: paper; design_model: reference</td>' in text  # the design keys only
    assert ('<td class="def">profile: ledges; survey_speed: 5; disturbance_sigma: 0.4; '
            'disturbance_reading: acceleration; seed: 1</td>') in text  # the shown keys, in their order
    assert text.count('<td class="def">–</td>') == 2  # a run.json without them: a dash, not {}
    assert "{" not in text and "&quot;" not in text


def test_page_explains_its_abbreviations_and_reads_on_a_desktop_and_a_phone(canned_runs, tmp_path):
    """Viewport tag, glossary, no raw null, working links; in Chromium at 1400 px and 390 px (tests/page_check.py)."""
    from page_check import check_pages, chromium_binary, static_problems

    _canned_linearisation(tmp_path / LINEARISATION_FILE)
    report = write_index(tmp_path, _both_studies(canned_runs), {"published": MATCHED, "physical": NOT_MATCHED_RECORD},
                         ablations=ABLATIONS, skipped={"A4": "no uncapped tuning"})
    text = report.path.read_text(encoding="utf-8")
    for term in ("LQR", "PID", "TV", "RMS", "e", "U", "σ"):
        assert f"<dt>{term}</dt>" in text, term
    # The page leads with the answer and links its glossary from the first paragraph; the glossary closes it.
    assert text.index('href="#glossary"') < text.index("<h2>The paper's question") < text.index("<h2>Claims of Sec. V")
    assert text.index("<h2>Claims of Sec. V") < text.index("Abbreviations and symbols")
    assert static_problems(report.path) == []
    chromium = chromium_binary()
    if chromium is None:
        pytest.skip("chromium is not on PATH (Debian: apt-get install chromium; make check-pages installs it)")
    assert check_pages([report.path], chromium) == {str(report.path): []}


# -- the command ---------------------------------------------------------------------------------------------------------

def test_paper_command_runs_both_studies_end_to_end(paper_ssp_dir, tmp_path):
    """Item 7: `paper` at a tenth of the stop times runs both studies and the ablations and writes every section."""
    out = tmp_path / "paper"
    status = main(["paper", "--out", str(out), "--ssp-dir", str(paper_ssp_dir), "--stop-time-scale", "0.1",
                   "--quiet"])
    assert status == 0
    for name in NAMES + [a.folder for a in ABLATIONS]:
        for file in ("results.csv", "run.json"):
            assert (out / name / file).is_file(), (name, file)
        assert json.loads((out / name / "run.json").read_text())["status"] == "completed", name
    # Each run says which design ran: the paper's LQR on the reference plant, the cascaded one on the nonlinear.
    parameters = {name: json.loads((out / name / "run.json").read_text())["parameters"]["controller"]
                  for name in ("paper_ledges", "ledges", "paper_ledges_pid", "ledges_pid")}
    assert parameters["paper_ledges"]["design"] == "paper" and parameters["ledges"]["design"] == "cascaded"
    assert parameters["paper_ledges_pid"]["plant"] == "reference" and parameters["ledges_pid"]["plant"] == "physical"
    text = (out / "index.html").read_text(encoding="utf-8")
    for heading in ("Tuning records", "Runs", "Claims of Sec. V", "Qualitative results", "Ablations", "Actuation",
                    "Disturbances met", "As published: Nominal comparison", "Physical: Robustness to disturbances",
                    "Physical: Gain scheduling (Sec. V-D)", "As published: settling time and flap deflection",
                    "Physical: reference steps", "Linearisation", "Differences from the paper"):
        assert f"<h2>{heading}" in text, heading
    assert "No tuning was done to hit the paper" in text and "D1" in text
    assert text.count("<svg") >= 9
    assert "<script" not in text and "src=\"http" not in text and "<link" not in text  # self-contained
    claims = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    for study in ("published", "physical"):
        results = claims["studies"][study]["claims"] + claims["studies"][study]["qualitative"]
        assert [c["id"] for c in claims["studies"][study]["claims"]] == [c.id for c in paper.CLAIMS]
        assert not [c for c in results if c["reason"].startswith(MEASUREMENT_ERROR)]
        # Short runs reach neither the ledge nor a reference step: those claims say why they cannot be compared.
        by_id = {c["id"]: c for c in results}
        assert by_id["B-L3"]["verdict"] == NOT_COMPARABLE and by_id["D-1"]["verdict"] == NOT_COMPARABLE
        tuning = claims["studies"][study]["tuning"]
        if study == "physical":  # read from the PID FMU; never "refuted" without the match
            assert tuning["error"] == "" and isinstance(tuning["matched"], bool)
            if not tuning["matched"]:
                assert all(by_id[cid]["verdict"] == NOT_COMPARABLE for cid in NEEDS_MATCH)
        else:  # measured on its flat-step runs, which a tenth of 30 s ends before the step at 5 s
            assert "0 altitude-reference steps" in tuning["error"]
    assert {a["status"] for a in claims["ablations"]} == {"completed"}
    # The disturbed runs read n as accelerations: sigma of the heave acceleration 2 * 0.4 m/s^2.
    assert "acceleration</td><td>0.8</td>" in text
    # --no-run rebuilds the page from the results folders.
    (out / "index.html").unlink()
    assert main(["paper", "--out", str(out), "--ssp-dir", str(paper_ssp_dir), "--no-run", "--quiet"]) == 0
    assert (out / "index.html").is_file()


def test_paper_command_reports_missing_systems(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path / "out"), "--ssp-dir", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "ledges.ssp" in err and "paper_ledges.ssp" in err
