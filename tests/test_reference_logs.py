"""The reference's logged runs beside ours (orchestrator/seavis/paper/reference_logs.py, issue 21 items 5 and 8).

The measurement on hand-made arrays (exact values, window boundaries), the heave row and the log's disturbance
estimate, the loader on bad files (the exact one-line reason of each), the page's "no logs" paragraphs, and the
published study's "as simulated" plant with the reference's LQR and PID through our master against the logged
runs in ../shared/reference/logs (skipped where that folder is not beside the checkout).
"""

import html
import json
import math
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results.read import load_series
from orchestrator.run.runner import RunTimes, run_system
from orchestrator.seavis.paper import reference_logs as logs_module
from orchestrator.seavis.paper.reference_logs import (
    DEFAULT_LOG_FOLDER, LOG_COLUMNS, OVERLAYS_TITLE, REFERENCE_LOG_FILES, ReferenceLogs, Trace, compare,
    disturbed_table, figure_overlays, load_reference_logs, log_heave_disturbance, logs_data, logs_table,
    measure_disturbed, measure_nominal, nominal_windows, read_log, reference_heave_row, relative_difference, run_trace)
from orchestrator.seavis.paper.runs import Run, load_run
from orchestrator.seavis.paper.studies import PUBLISHED
from orchestrator.ssp import read_system

DEG = math.pi / 180
EXPERIMENT = {e.role_name: e for e in PUBLISHED.experiments}


def hand_made(x, t=None, error=None, pitch=None, roll=None, flaps=None, disturbance=None):
    """A :class:`Trace` on the positions ``x``: t = x / 5 unless given, everything else 0 unless given."""
    x = np.asarray(x, dtype=float)
    zeros = np.zeros_like(x)
    return Trace(x / 5.0 if t is None else np.asarray(t, dtype=float), x,
                 zeros.copy() if error is None else np.asarray(error, dtype=float),
                 zeros.copy() if pitch is None else np.asarray(pitch, dtype=float),
                 zeros.copy() if roll is None else np.asarray(roll, dtype=float),
                 flaps or {flap: zeros.copy() for flap in ("port", "stbd", "tail")},
                 None if disturbance is None else np.asarray(disturbance, dtype=float))


# -- the windows and the measurement ---------------------------------------------------------------------------------

def test_the_windows_are_the_shipped_profiles_segments():
    # course_segments(): slope up 11.7-43.0, flat 2 from 43.1, ledge down 69.3-74.3, flat 3, ledge up from 110.0.
    w = nominal_windows()
    assert w["slope"] == pytest.approx((11.7, 43.1))
    assert w["plateau"] == pytest.approx((43.1, 69.3))
    assert w["ledge"] == pytest.approx((69.3, 110.0))
    assert w["course"] == (-math.inf, math.inf)


def test_measure_nominal_takes_each_peak_in_its_own_window_only():
    x = np.array([5.0, 10.0, 11.7, 30.0, 43.0, 43.1, 60.0, 69.2, 69.3, 72.0, 100.0, 102.0, 103.0])
    t = np.array([0.5, 1.0, 1.3, 5.0, 7.6, 7.62, 11.0, 12.8, 12.82, 13.4, 19.0, 19.4, 19.6])
    # |e| 9 before the controller start (t < 1 s) and 8 beyond x_end = 102: neither counts anywhere.
    error = np.array([9.0, 0.1, 0.2, -0.38, 0.3, -0.5, 0.1, 0.15, 0.9, -0.83, 0.01, 0.02, 8.0])
    pitch = np.array([1.0, 0.0, 0.0, 0.002, 0.0, 0.0, 0.0, 0.0, 0.0, -0.009, 0.0, 0.0, 1.0])
    roll = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0007, 0.0, 0.0, 0.0, 0.0, -0.0008, 1.0])
    tail = np.array([5.0, 0.0, 0.01, 0.03, 0.02, 0.0, 0.0, 0.0, 0.0, -0.05, 0.0, 0.0, 5.0])
    port = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 5.0])
    m = measure_nominal(hand_made(x, t, error, pitch, roll, {"port": port, "stbd": -port, "tail": tail}), 102.0)
    assert m["slope_peak_error_m"] == 0.38       # x = 11.7 ... 43.0; x = 43.1 (|e| 0.5) is the plateau's
    assert m["plateau_max_error_m"] == 0.5       # x = 43.1 ... 69.2; x = 69.3 (|e| 0.9) is the ledge's
    assert m["ledge_peak_error_m"] == 0.9        # x = 69.3 ... 102 (included)
    assert m["peak_pitch_rad"] == 0.009
    assert m["peak_roll_rad"] == 0.0008          # at x = x_end itself
    assert m["max_abs_delta_tail_rad"] == 0.05
    assert m["max_abs_delta_port_rad"] == m["max_abs_delta_stbd_rad"] == 0.04
    # Rows from t = 1 s (x = 10) to x = 102: tail 0, .01, .03, .02, 0, 0, 0, 0, -.05, 0, 0.
    assert m["total_variation_delta_tail_rad"] == pytest.approx(0.01 + 0.02 + 0.01 + 0.02 + 0.05 + 0.05, abs=1e-15)
    assert m["total_variation_delta_port_rad"] == pytest.approx(0.08, abs=1e-15)
    assert m["rms_delta_tail_rad"] == pytest.approx(math.sqrt((0.01 ** 2 + 0.03 ** 2 + 0.02 ** 2 + 0.05 ** 2) / 11),
                                                    abs=1e-15)


def test_a_window_without_rows_measures_nan():
    m = measure_nominal(hand_made(np.linspace(5.0, 40.0, 50)), 40.0)
    assert math.isnan(m["plateau_max_error_m"]) and math.isnan(m["ledge_peak_error_m"])
    assert m["slope_peak_error_m"] == 0.0


def test_measure_disturbed_sigma_over_the_rows_where_it_acts_and_the_hold():
    x = np.arange(0.0, 100.0, 1.0)        # t = x / 5: 0.2 s a row
    draws = np.zeros_like(x)
    draws[(x >= 20) & (x < 35)] = 0.4     # three draws held 3 s (15 rows) each from x = 20
    draws[(x >= 35) & (x < 50)] = -0.2
    draws[(x >= 50) & (x < 65)] = 0.1
    error = np.where(x >= 20, 0.3, 5.0)
    tail = np.where(x >= 20, -0.02, 1.0)
    m = measure_disturbed(hand_made(x, error=error, flaps={"port": tail, "stbd": tail, "tail": tail},
                                    disturbance=draws), (20.0, 148.0), 80.0)
    assert m["rms_error_m"] == pytest.approx(0.3, abs=1e-15)
    assert m["rms_delta_tail_rad"] == pytest.approx(0.02, abs=1e-15)
    assert m["sigma_heave_disturbance"] == pytest.approx(float(np.std([0.4, -0.2, 0.1])), abs=1e-15)
    assert m["draw_hold_s"] == pytest.approx(3.0)   # changes at x = 35, 50 (and 65, back to 0): 3 s apart
    quiet = measure_disturbed(hand_made(x), (20.0, 148.0), 80.0)
    assert math.isnan(quiet["sigma_heave_disturbance"]) and math.isnan(quiet["draw_hold_s"])


def test_relative_difference():
    assert relative_difference(1.1, 1.0) == pytest.approx(0.1)
    assert relative_difference(-0.9, -1.0) == pytest.approx(0.1)
    assert math.isnan(relative_difference(1.0, 0.0)) and math.isnan(relative_difference(math.nan, 1.0))


def test_the_heave_row_is_the_references_at_5_m_s():
    # shared/reference/README.md, row 2 of A(U), B(U): -0.0344 z', 0.228 U^2 (-theta), -0.252 U (-theta'),
    # -0.0506 U^2 (port, stbd), -0.0471 U^2 tail.
    unit = np.eye(6)
    assert list(reference_heave_row(unit, np.zeros((6, 3)))) == pytest.approx([0, -0.0344, 0, 0, 5.7, -1.26])
    assert list(reference_heave_row(np.zeros((3, 6)), np.eye(3))) == pytest.approx([-1.265, -1.265, -1.1775])
    assert reference_heave_row(unit[4], np.zeros(3), speed=2.0) == pytest.approx(0.912)


def test_the_logs_disturbance_estimate_is_the_draw_per_second():
    rows = 800
    rng = np.random.default_rng(1)
    columns = {c: rng.normal(size=rows) for c in LOG_COLUMNS}
    states = np.stack([columns[f"x{i}"] for i in range(1, 7)], axis=1)
    flaps = np.stack([columns[f"u{i}"] for i in range(1, 4)], axis=1)
    draw = np.repeat([0.0, 0.3, 0.3, -0.5], 200)
    columns["acc_z"][1:] = reference_heave_row(states[:-1], flaps[:-1]) + draw[1:]  # reported one tick later
    estimate = log_heave_disturbance(columns)
    assert estimate[200:] == pytest.approx(draw[200:], abs=1e-12)
    assert estimate[:200] == pytest.approx(0.0, abs=1e-12)   # row 0 has no tick before it: taken as 0


# -- the loader on untrusted files -----------------------------------------------------------------------------------

def write_log(path, rows=3, header=LOG_COLUMNS, cell="0.5"):
    """A log with every value ``cell`` but x, which runs from 5 m at 5 m/s (0.025 m a row)."""
    lines = [",".join(header)] + [",".join(f"{5 + 0.025 * k:g}" if name == "x" else cell for name in header)
                                  for k in range(rows)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_missing_folder_is_one_reason_per_file(tmp_path):
    folder = tmp_path / "nowhere"
    logs = load_reference_logs(folder)
    assert logs.traces == {} and logs.absent == set(REFERENCE_LOG_FILES)
    assert logs.problems == {role: f"{folder / name}: not found (no folder {folder})"
                             for role, name in REFERENCE_LOG_FILES.items()}


@pytest.mark.parametrize("content, reason", [
    ("", "empty (expected a header row naming the columns, then one row per 200 Hz tick)"),
    ("x,error_h\n1,2\n", "no column 'roll', 'pitch', 'u1', 'u2', 'u3', 'x1', 'x2', 'x3', 'x4', 'x5', 'x6', 'acc_z' "
                         "(a log of the reference's final script has them; see shared/reference/logs/README.md)"),
    (",".join(LOG_COLUMNS) + "\n" + ",".join(["1"] * len(LOG_COLUMNS)) + "\n" + ",".join(["1"] * 5) + "\n",
     f"line 3 has 5 cells, the header {len(LOG_COLUMNS)}"),
    (",".join(LOG_COLUMNS) + "\n" + ",".join(["1"] * len(LOG_COLUMNS)) + "\n"
     + ",".join(["1"] * 4 + ["fast"] + ["1"] * (len(LOG_COLUMNS) - 5)) + "\n",
     "line 3, column 'u1': 'fast' is not a finite number"),
    (",".join(LOG_COLUMNS) + "\n" + ",".join(["nan"] + ["1"] * (len(LOG_COLUMNS) - 1)) + "\n",
     "line 2, column 'x': 'nan' is not a finite number"),
    (",".join(LOG_COLUMNS) + "\n" + ",".join(["1"] * len(LOG_COLUMNS)) + "\n", "1 data rows, at least 2 needed"),
])
def test_a_bad_file_is_one_exact_line(tmp_path, content, reason):
    path = tmp_path / REFERENCE_LOG_FILES["ledges"]
    path.write_text(content, encoding="utf-8")
    write_log(tmp_path / REFERENCE_LOG_FILES["ledges_pid"])
    logs = load_reference_logs(tmp_path)
    assert logs.problems["ledges"] == f"{path}: {reason}"
    assert "ledges" not in logs.traces and "ledges" not in logs.absent
    assert "ledges_pid" in logs.traces and "ledges_pid" not in logs.problems   # one bad file spoils only itself
    assert logs.problems["ledges_disturbed"] == f"{tmp_path / REFERENCE_LOG_FILES['ledges_disturbed']}: not found"


def test_a_file_that_is_not_text_or_not_a_file(tmp_path):
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00x,y\n")
    assert read_log(binary) == f"{binary}: not UTF-8 text (expected the reference's CSV log)"
    (tmp_path / REFERENCE_LOG_FILES["ledges"]).mkdir()
    assert load_reference_logs(tmp_path).problems["ledges"] == f"{tmp_path / REFERENCE_LOG_FILES['ledges']}: not found"


def test_a_good_file_becomes_a_trace_in_si(tmp_path):
    header = ("t_unused",) + LOG_COLUMNS   # extra columns are ignored, order does not matter
    path = write_log(tmp_path / "log.csv", rows=4, header=header, cell="2.0")
    logs = load_reference_logs(tmp_path)
    assert isinstance(logs, ReferenceLogs) and logs.traces == {}
    trace = logs_module.log_trace(read_log(path))
    assert list(trace.t) == [0.0, 0.005, 0.01, 0.015]
    assert trace.pitch[0] == 2.0 * DEG and trace.roll[0] == 2.0 * DEG and trace.flaps["tail"][0] == 2.0 * DEG
    assert trace.error[0] == 2.0 and list(trace.x) == [5.0, 5.025, 5.05, 5.075]


# -- the page's parts without logs, and with some of them --------------------------------------------------------------

def canned_run(role, x_end=102.5):
    """Our run of ``role`` as results columns: along x at 5 m/s, every state 0 (a hand-made Run, no FMU)."""
    t = np.arange(0.0, (x_end - 5.0) / 5.0 + 1e-9, 0.005)
    x = 5.0 + 5.0 * t
    zeros = np.zeros_like(t)
    series = {"time": t, "vehicle.x": x, "vehicle.z": zeros + 28.84, "environment.seabed_depth": zeros + 29.84,
              "environment.altitude_ref": zeros + 1.0, "vehicle.phi": zeros, "vehicle.theta": zeros,
              "servos.delta_port": zeros, "servos.delta_stbd": zeros, "servos.delta_tail": zeros,
              "environment.a_heave": zeros}
    return Run(EXPERIMENT[role], series, {"status": "completed"})


def test_without_logs_the_page_says_so_with_the_folder(tmp_path):
    folder = tmp_path / "nowhere"
    logs = load_reference_logs(folder)
    runs = {role: canned_run(role) for role in ("ledges", "ledges_pid")}
    assert logs_table(runs, logs) == (
        f"<p class=\"note\">No reference logs found in {folder} (expected lqr_ledges_5ms.csv, pid_ledges_5ms.csv; "
        "<code>paper --reference-logs DIR</code> names another folder).</p>")
    assert disturbed_table(runs, logs) == (
        f"<p class=\"note\">No reference logs found in {folder} (expected lqr_ledges_disturbed_5ms.csv, "
        "pid_ledges_disturbed_5ms.csv; <code>paper --reference-logs DIR</code> names another folder).</p>")
    assert figure_overlays(runs, logs) == [(OVERLAYS_TITLE, logs_table(runs, logs))]
    data = logs_data(runs, logs)
    assert data["nominal"] == {} and data["disturbed"] == {} and data["folder"] == str(folder)
    assert data["problems"]["ledges"] == f"{folder / 'lqr_ledges_5ms.csv'}: not found (no folder {folder})"


def test_an_unusable_log_is_named_and_the_other_compared(tmp_path):
    (tmp_path / REFERENCE_LOG_FILES["ledges_pid"]).write_text("x,error_h\n1,2\n", encoding="utf-8")
    write_log(tmp_path / REFERENCE_LOG_FILES["ledges"], rows=400)   # 2 s, to x = 14.975 m
    logs = load_reference_logs(tmp_path)
    runs = {role: canned_run(role) for role in ("ledges", "ledges_pid")}
    table = html.unescape(logs_table(runs, logs))
    assert table.startswith("<table>") and "<th colspan=\"3\">LQR</th><th colspan=\"3\">PID</th>" in table
    reason = logs.problems["ledges_pid"]
    assert reason.startswith(f"{tmp_path / 'pid_ledges_5ms.csv'}: no column 'roll', ")
    assert table.endswith(f"<p class=\"note\">Not measured: {reason}.</p>")
    overlays = figure_overlays(runs, logs)
    assert [title for title, _ in overlays] == [
        "LQR: the reference's logged run against ours along x (nominal, 5 m/s)",
        "PID: the reference's logged run against ours along x (nominal, 5 m/s)"]
    assert overlays[0][1].startswith("<svg class=\"mpl\"")
    assert html.unescape(overlays[1][1]) == f"<p class=\"note\">Not measured: {reason}.</p>"
    # Neither nominal log usable: the paragraph names each reason.
    (tmp_path / REFERENCE_LOG_FILES["ledges"]).write_text("", encoding="utf-8")
    unusable = load_reference_logs(tmp_path)
    assert html.unescape(logs_table(runs, unusable)) == (
        f"<p class=\"note\">Reference logs not used: {unusable.problems['ledges']}; {reason}.</p>")
    # The canned log (e = 0.5 m, 0.5° everywhere) ends at x = 14.975 m, before our run (all 0): both measured to
    # there, on the slope's first 3.3 m; the plateau and the ledge have no rows.
    comparison = compare("ledges", runs, logs)
    assert comparison.x_end == 14.975 and comparison.problems == []
    assert comparison.reference["slope_peak_error_m"] == 0.5 and comparison.ours["slope_peak_error_m"] == 0.0
    assert comparison.reference["max_abs_delta_tail_rad"] == 0.5 * DEG
    assert math.isnan(comparison.reference["plateau_max_error_m"]) and math.isnan(comparison.ours["ledge_peak_error_m"])
    assert ">50</td><td>0</td><td class=\"bad\">−100.0 %</td>" in table   # the slope's row, in cm
    json.dumps(logs_data(runs, logs))   # JSON-ready: nan as None


def test_our_run_missing_or_failed_is_named(tmp_path):
    write_log(tmp_path / REFERENCE_LOG_FILES["ledges"], rows=5)
    logs = load_reference_logs(tmp_path)
    failed = Run(EXPERIMENT["ledges_pid"], canned_run("ledges_pid").series, {"status": "failed"})
    assert run_trace(failed) == "paper_ledges_pid: the run failed"
    assert run_trace(Run(EXPERIMENT["ledges"], None, {})) == "paper_ledges: no results"
    series = dict(canned_run("ledges").series)
    del series["servos.delta_tail"], series["vehicle.theta"], series["environment.seabed_depth"]
    assert run_trace(Run(EXPERIMENT["ledges"], series, {"status": "completed"})) == (
        "paper_ledges: results.csv has no column environment.seabed_depth, vehicle.theta, servos.delta_tail")
    comparison = compare("ledges", {}, logs)
    assert comparison.problems == ["ledges: no run of ours"] and comparison.ours is None
    assert comparison.reference is not None


# -- item 8: the "as simulated" plant with the reference's controllers against its logs --------------------------------

#: The four metrics of issue 21 item 8, each within 10 % of the logged run.
ITEM_8_METRICS = ("ledge_peak_error_m", "plateau_max_error_m", "peak_pitch_rad", "max_abs_delta_tail_rad")
TOLERANCE = 0.10
#: Differences measured beyond the band and listed as open on the page (strict: a fix turns the case red).
OPEN = {("ledges_pid", "plateau_max_error_m"):
        "open (issue 21): our PID's overshoot after the slope, the plateau's max |e|, is 2.9 cm against the log's "
        "4.1 cm (-30 %); its ledge peak, peak pitch and peak tail are within 8 %"}


def logs_here():
    logs = load_reference_logs(DEFAULT_LOG_FOLDER)
    if any(role in logs.problems for role in ("ledges", "ledges_pid")):
        pytest.skip(f"the reference's logs are not beside the checkout: {'; '.join(logs.problems.values())}")
    return logs


@pytest.fixture(scope="module")
def as_simulated(ssp_dir, tmp_path_factory):
    """The measured metrics ``{role: Comparison}`` of paper_ledges and paper_ledges_pid run 20 s through our
    master, against the logs."""
    logs = logs_here()
    tmp_path = tmp_path_factory.mktemp("as_simulated")
    runs = {}
    for role in ("ledges", "ledges_pid"):
        experiment = EXPERIMENT[role]
        out = tmp_path / experiment.name
        system = read_system(Path(ssp_dir) / f"{experiment.system_name}.ssp", work_dir=tmp_path / "work")
        outcome, _ = run_system(system, out, {}, times=RunTimes(stop_time=20.0), progress=False, report=False)
        assert outcome.ok, outcome.error
        runs[role] = load_run(out, experiment)
        assert runs[role].status == "completed"
        assert load_series(out / "results.csv")["vehicle.x"][-1] > logs.traces[role].x[-1]  # ours covers the log
    return {role: compare(role, runs, logs) for role in runs}


@pytest.mark.parametrize("role, metric", [
    pytest.param(role, metric, marks=[pytest.mark.xfail(strict=True, raises=AssertionError,
                                                        reason=OPEN[(role, metric)])] if (role, metric) in OPEN
                 else [])
    for role in ("ledges", "ledges_pid") for metric in ITEM_8_METRICS])
def test_the_as_simulated_plant_reproduces_the_logged_run(as_simulated, role, metric):
    comparison = as_simulated[role]
    assert comparison.problems == []
    ours, reference = comparison.ours[metric], comparison.reference[metric]
    assert reference > 0
    assert abs(ours - reference) <= TOLERANCE * reference, (
        f"{role} {metric}: ours {ours:.4g}, the log's {reference:.4g} ({(ours - reference) / reference:+.1%})")


def test_the_logs_as_read():
    logs = load_reference_logs(DEFAULT_LOG_FOLDER)
    if logs.problems:
        pytest.skip(f"the reference's logs are not beside the checkout: {'; '.join(logs.problems.values())}")
    for role, trace in logs.traces.items():
        assert len(trace.t) == 4000 and trace.t[-1] == 3999 / 200
        assert trace.x[0] == 5.0 and 101.9 < trace.x[-1] < 102.1
    # The nominal logs carry no disturbance: the estimate's 1 s means stay under DRAW_CHANGE (below 0.025 m/s²).
    for role in ("ledges", "ledges_pid"):
        assert np.max(np.abs(logs.traces[role].heave_disturbance)) < 0.025
    # The disturbed ones: draws held 3 s from t = 3 s (as logged; our systems redraw every second).
    for role in ("ledges_disturbed", "ledges_disturbed_pid"):
        m = measure_disturbed(logs.traces[role], (17.5, 148.0), 102.0)
        assert m["draw_hold_s"] == 3.0
        assert 0.2 < m["sigma_heave_disturbance"] < 0.4
