"""The LQR matched to the PID's settling time (issue 21.7, this project's addition): the record
``lqr_gains_matched.json`` of the LQR FMU is reproducible and says what it matched, its table is
lqr_design.gain_table at r·R, and the FMU runs it with ``control_weight = "matched_to_pid"``.
"""

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

# At module level, before any FMU runs in this process (a later import could find an FMU's partial seavis_core).
from seavis_core.controller_parameters import LQRParameters
from seavis_core.lqr import LQRController
from seavis_design import lqr_design, lqr_matching, pid_tuning
from seavis_design.gain_tables import write_design

ROOT = Path(__file__).resolve().parents[1]
MATCHED = "resources/lqr_gains_matched.json"


def _member(fmu, member):
    with zipfile.ZipFile(fmu) as archive:
        return archive.read(member)


@pytest.fixture(scope="module")
def shipped(fmu_dir):
    """The bytes of lqr_gains_matched.json as the LQR FMU ships it (the build's run of the matching)."""
    return _member(fmu_dir / "LQR.fmu", MATCHED)


@pytest.fixture(scope="module")
def record(shipped):
    return json.loads(shipped)["tuning"]


@pytest.fixture(scope="module")
def pid_record(fmu_dir):
    return json.loads(_member(fmu_dir / "PID.fmu", "resources/pid_gains.json"))["tuning"]


def test_the_record_is_reproducible_byte_for_byte(shipped, tmp_path):
    """Built a second time, here, the file is the same bytes as the FMU's."""
    again = write_design("lqr_gains_matched.json", tmp_path)
    assert again.read_bytes() == shipped


def test_the_record_is_labelled_as_this_projects_rule_and_matches_against_the_pid_as_shipped(record, pid_record):
    assert record["addition"] == "this project's, not the paper's"
    assert record["rule"].startswith("the cascaded LQR's control weight R scaled by one factor r")
    assert record["experiment"] == pid_record["experiment"]
    assert record["tolerance"] == pid_tuning.TOLERANCE == 0.1
    assert record["bracket"] == [1.0, 100.0] and record["scan_points"] == 17
    # The target is the PID FMU's own tuning record; r = 1 is the paper-weight LQR of that record.
    assert record["pid_settling_time_s"] == pid_record["pid_settling_time_s"]
    assert record["pid_altitude_scale"] == pid_record["altitude_scale"]
    assert record["paper_weight_lqr_settling_time_s"] == pid_record["lqr_settling_time_s"]
    assert record["scan"][0] == [1.0, round(pid_record["lqr_settling_time_s"], 6),
                                 round(pid_record["lqr_max_abs_pitch_rad"], 6)]
    assert [e[0] for e in record["scan"]] == [round(100.0 ** (k / 16), 6) for k in range(17)]
    assert record["R_deg"] == [record["r_scale"] * v for v in lqr_design.PAPER_R_DEG]


def test_matched_means_within_ten_percent_of_the_pid_and_unmatched_says_why(record):
    lqr, pid = record["lqr_settling_time_s"], record["pid_settling_time_s"]
    assert record["relative_difference"] == (lqr - pid) / pid
    assert record["matched"] == (abs(lqr - pid) <= 0.1 * pid)
    # The kept r is the closest of every r tried, and its full-grid run agrees with the search's.
    tried = record["scan"] + record["bisection"]
    closest = min(tried, key=lambda e: (abs(e[1] - pid) if e[1] is not None else np.inf, e[0]))
    assert round(record["r_scale"], 6) == closest[0]
    assert record["search_agrees_with_full_table"] is True
    assert round(lqr, 6) == closest[1] == round(record["search_settling_time_s"], 6)
    if record["matched"]:
        assert record["reason"] == ""
    else:
        assert all(e[1] is None or abs(e[1] - pid) > 0.1 * pid for e in tried)
        assert record["reason"].startswith(f"no control-weight scale r in 1..100 matches: the closest, "
                                           f"r = {record['r_scale']:.4g}, settles in {lqr:.3f} s against the "
                                           f"PID's {pid:.3f} s")


def test_the_table_is_the_cascaded_design_at_r_times_the_papers_R(shipped, fmu_dir):
    """K, the reference map and the outer loop are lqr_design.gain_table's for R_deg·r, and differ from R_deg's."""
    table = json.loads(shipped)
    r = table.pop("tuning")["r_scale"]
    expected = json.loads(json.dumps(lqr_design.gain_table(R_deg=lqr_matching.scaled_weight(r))))
    assert table == expected
    paper = json.loads(_member(fmu_dir / "LQR.fmu", "resources/lqr_gains.json"))
    assert paper == json.loads(json.dumps(lqr_design.gain_table()))
    assert table["R_deg"] == [r * v for v in paper["R_deg"]] and table["Q_deg"] == paper["Q_deg"]
    assert np.max(np.abs(np.array(table["K"]) - np.array(paper["K"]))) > 1e-3  # a different design


_RUNNER = r"""
import json, os, sys
import fmpy
path, start_values = sys.argv[1], json.loads(sys.argv[2])
result = fmpy.simulate_fmu(path, stop_time=2.0, step_size=0.02, output_interval=0.02, start_values=start_values)
print(json.dumps({name: result[name].tolist() for name in result.dtype.names}))
sys.stdout.flush(); os._exit(0)  # skip finalisation (pythonfmu 0.7, docs/INTEROP.md, section 0)
"""
CONSTANT = {"altitude_meas": 0.9, "z_dot_meas": 0.02, "phi_meas": 0.01, "theta_meas": -0.01,
            "p_meas": 0.002, "q_meas": -0.003, "U": 4.2, "altitude_ref": 1.0,
            "delta_port_meas": 0.004, "delta_stbd_meas": -0.002, "delta_tail_meas": 0.003}


def test_the_fmu_runs_the_matched_table_with_control_weight_matched_to_pid(shipped, fmu_dir):
    values = dict(CONSTANT, control_weight="matched_to_pid")
    done = subprocess.run([sys.executable, "-c", _RUNNER, str(fmu_dir / "LQR.fmu"), json.dumps(values)],
                          capture_output=True, text=True, cwd=ROOT, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    u = np.column_stack([result[o] for o in ("u_port", "u_stbd", "u_tail")])
    core = LQRController(json.loads(shipped), LQRParameters(control_weight="matched_to_pid"))
    inputs = [CONSTANT[k] for k in ("altitude_meas", "z_dot_meas", "phi_meas", "theta_meas", "p_meas", "q_meas",
                                    "U", "altitude_ref", "delta_port_meas", "delta_stbd_meas", "delta_tail_meas")]
    expected = [list(core.update(round(t - 0.02, 9), 0.02, *inputs)) for t in result["time"][1:]]
    assert np.any(u[1:] != 0.0)
    assert u[1:] == pytest.approx(np.array(expected), abs=1e-12)


def _run(ssp_dir, tmp_path, name, *params):
    out = tmp_path / name
    command = [sys.executable, "-m", "orchestrator", "run", str(ssp_dir / "ledges.ssp"), "--stop-time", "5",
               "--out", str(out), "--quiet", "--no-report", *[a for p in params for a in ("--param", p)]]
    return subprocess.run(command, capture_output=True, text=True, cwd=ROOT), out


def _results(folder):
    """results.csv as ``{column: array}``."""
    path = folder / "results.csv"
    header = path.read_text().splitlines()[0].split(",")
    return dict(zip(header, np.loadtxt(path, delimiter=",", skiprows=1).T))


def test_our_master_runs_the_ledges_system_with_the_matched_lqr(ssp_dir, tmp_path):
    matched, out = _run(ssp_dir, tmp_path, "matched", "controller.control_weight=matched_to_pid")
    assert matched.returncode == 0, matched.stderr
    assert json.loads((out / "run.json").read_text())["parameters"]["controller"]["control_weight"] == \
        "matched_to_pid"
    paper, paper_out = _run(ssp_dir, tmp_path, "paper")
    assert paper.returncode == 0, paper.stderr
    a, b = _results(out), _results(paper_out)
    assert len(a["time"]) == len(b["time"]) == 1001
    off = a["time"] < 1.0 + 1e-9  # both controllers off until start_time: the same run
    for column in ("controller.u_tail", "vehicle.z"):
        assert np.array_equal(a[column][off], b[column][off])
        assert np.any(a[column][~off] != b[column][~off])


def test_matched_to_pid_with_the_paper_design_is_refused_in_one_line(ssp_dir, tmp_path):
    done, _ = _run(ssp_dir, tmp_path, "refused", "controller.control_weight=matched_to_pid",
                   "controller.design=paper")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].endswith("controller: fmi2ExitInitializationMode failed: LQR 'controller': parameter "
                             "'control_weight': 'matched_to_pid' needs design = 'cascaded': the paper design "
                             "keeps the paper's R; check its parameter values")
