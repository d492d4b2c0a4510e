"""Campaigns on Dask: distributed equals serial, failures recorded, resume, determinism, seeds, metrics from the
application (SeaVis columns for SeaVis systems, the generic columns only for others), CLI."""

import json
import logging
import shlex
import socket

import numpy as np
import pandas as pd
import pytest

from orchestrator.run.application import GenericApplication
from orchestrator.ssp.builder import SystemBuilder
from orchestrator.campaign import (CASES_FILE, NON_METRIC_COLUMNS, Campaign, GridAxis, derive_seed, label_systems,
                                   parse_grid, parse_options, rerun_command, run_campaign)
from orchestrator.campaign import engine, worker
from orchestrator.cli.main import main
from orchestrator.errors import InputError
from orchestrator.report.html import format_number
from orchestrator.seavis.campaign import SEED_NAMESPACE
from orchestrator.model.system import Component, Connection, System

#: The columns a campaign of a system no application knows has, grid columns aside (no seeds).
GENERIC_COLUMNS = ["case_id", "case_index", "system", "status", "error", "end_time_s", "wall_time_s"]


def seavis_seed(k, target):
    return derive_seed(SEED_NAMESPACE, 0, k, target)


@pytest.fixture(scope="module")
def clients():
    """One 1-worker and one 2-worker LocalCluster (process workers, one thread each), started once."""
    from distributed import Client, LocalCluster

    made = {}
    for n in (1, 2):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        made[n] = (cluster, Client(cluster))
    yield {n: client for n, (_, client) in made.items()}
    for cluster, client in made.values():
        client.close()
        cluster.close()


def lag_chain(test_fmus, stop=2.0):
    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
                  Component("lag2", test_fmus["Lag"], step_size=0.02, parameters={"tau": 0.05})]
    return System("chain", components, [Connection("source", "y", "lag2", "u")], stop_time=stop)


def lag_campaign(test_fmus):
    grid = parse_grid(["source.tau=0.05,0.1,0.2", "lag2.tau=0.05,0.1"])
    return Campaign(label_systems([lag_chain(test_fmus)]), grid=grid)


def faulty_campaign(test_fmus):
    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
                  Component("faulty", test_fmus["Faulty"], parameters={"mode": 0, "fail_at": 0.5})]
    system = System("faulty", components, [Connection("source", "y", "faulty", "u")], stop_time=1.0)
    # mode 0: passes through; 2: do_step returns False (error status); 3: the output becomes NaN.
    return Campaign(label_systems([system]), grid=parse_grid(["faulty.mode=0,2,3", "source.tau=0.05,0.1"]))


def table(out, drop=("wall_time_s",)):
    return pd.read_parquet(out / "metrics.parquet").drop(columns=list(drop))


def test_distributed_campaign_equals_serial_in_process(test_fmus, clients, tmp_path):
    serial = run_campaign(lag_campaign(test_fmus), tmp_path / "serial", workers=0, keep_results=True,
                          progress=False)
    spread = run_campaign(lag_campaign(test_fmus), tmp_path / "dask", client=clients[2], keep_results=True,
                          progress=False)
    assert serial.ran == spread.ran == 6 and not serial.failed and not spread.failed
    a, b = table(tmp_path / "serial"), table(tmp_path / "dask")
    pd.testing.assert_frame_equal(a, b)
    assert list(a["case_id"]) == ["0000", "0001", "0002", "0003", "0004", "0005"]
    assert list(a["source.tau"]) == [0.05, 0.05, 0.1, 0.1, 0.2, 0.2]
    assert list(a["lag2.tau"]) == [0.05, 0.1] * 3
    # No application knows the lag chain: the generic columns and the grid, no metrics.
    assert list(a.columns) == GENERIC_COLUMNS[:3] + ["source.tau", "lag2.tau"] + GENERIC_COLUMNS[3:6]
    assert list(a["end_time_s"]) == [2.0] * 6
    # CSV table too (wall time aside), and each kept results.csv byte for byte.
    csv_a = pd.read_csv(tmp_path / "serial" / "metrics.csv").drop(columns="wall_time_s")
    csv_b = pd.read_csv(tmp_path / "dask" / "metrics.csv").drop(columns="wall_time_s")
    pd.testing.assert_frame_equal(csv_a, csv_b)
    for case_id in a["case_id"]:
        kept = tmp_path / "dask" / "runs" / case_id
        serial_csv = tmp_path / "serial" / "runs" / case_id / "results.csv"
        assert (kept / "results.csv").read_bytes() == serial_csv.read_bytes()
        assert json.loads((kept / "run.json").read_text())["status"] == "completed"
    # The overrides reached the runs: a slower source lag ends lower.
    finals = [pd.read_csv(tmp_path / "dask" / "runs" / c / "results.csv")["source.y"].iloc[-1] for c in a["case_id"]]
    assert finals[0] == finals[1] > finals[2] == finals[3] > finals[4] == finals[5]
    info = json.loads((tmp_path / "dask" / "campaign.json").read_text())
    assert info["status"] == "done" and info["cases_completed"] == 6 and info["cluster"]["workers"] == 2
    assert info["timing"]["runs_per_minute"] > 0
    assert all(s["application"] == "generic" for s in info["systems"])
    report = (tmp_path / "dask" / "report.html").read_text()
    assert "Every case completed." in report and "<svg" not in report  # no metrics, no distributions


def test_failed_cases_are_recorded_and_the_rest_complete(test_fmus, clients, tmp_path):
    result = run_campaign(faulty_campaign(test_fmus), tmp_path, client=clients[2], progress=False)
    frame = table(tmp_path)
    assert result.ran == 6
    statuses = dict(zip(frame["faulty.mode"], frame["status"]))
    assert statuses == {0.0: "completed", 2.0: "failed", 3.0: "failed"}
    failed = frame[frame["status"] == "failed"]
    assert len(failed) == 4
    assert all(failed[failed["faulty.mode"] == 3.0]["error"] == "faulty.y became nan")
    assert all("fmi2DoStep returned" in e for e in failed[failed["faulty.mode"] == 2.0]["error"])
    assert np.allclose(failed["end_time_s"], 0.5)
    completed = frame[frame["status"] == "completed"]
    assert len(completed) == 2 and completed["error"].isna().all() and np.allclose(completed["end_time_s"], 1.0)
    report = (tmp_path / "report.html").read_text()
    assert "faulty.y became nan" in report and "Failed cases" in report


def test_resume_skips_done_cases_and_retries_lost_ones(test_fmus, clients, tmp_path):
    full = run_campaign(lag_campaign(test_fmus), tmp_path / "full", workers=0, progress=False)
    assert full.ran == 6
    # An interrupted campaign: three cases done, one lost with its worker, a line cut short.
    lines = (tmp_path / "full" / CASES_FILE).read_text().splitlines()
    rows = {json.loads(line)["case_id"]: line for line in lines}
    lost = json.loads(rows["0004"])
    lost.update(status="lost", error="KilledWorker: ...")
    partial = tmp_path / "partial"
    run_campaign(lag_campaign(test_fmus), partial, workers=0, progress=False)  # writes campaign.json
    (partial / CASES_FILE).write_text("\n".join([rows["0000"], rows["0002"], rows["0005"], json.dumps(lost),
                                                 rows["0001"][:25]]) + "\n")
    resumed = run_campaign(lag_campaign(test_fmus), partial, client=clients[2], resume=True, progress=False)
    assert resumed.ran == 3 and resumed.skipped == 3  # 0001, 0003 and the lost 0004
    pd.testing.assert_frame_equal(table(tmp_path / "full"), table(partial))
    again = run_campaign(lag_campaign(test_fmus), partial, workers=0, resume=True, progress=False)
    assert again.ran == 0 and again.skipped == 6
    info = json.loads((partial / "campaign.json").read_text())
    assert [i["cases_run"] for i in info["invocations"]] == [6, 3, 0]
    # Resuming a different campaign into the same folder is refused, naming what changed.
    other = lag_campaign(test_fmus)
    other.grid[0] = GridAxis("source", "tau", [0.05, 0.3])
    with pytest.raises(InputError, match="--resume: .*different campaign \\(changed: grid\\)"):
        run_campaign(other, partial, workers=0, resume=True, progress=False)


def test_seeds_derive_from_base_replicate_and_parameter_only():
    assert seavis_seed(0, "environment.seed") == 3850410165  # pinned: changing the rule changes campaigns
    seeds = [seavis_seed(k, "environment.seed") for k in range(50)]
    assert len(set(seeds)) == 50 and all(0 <= s < 2 ** 32 for s in seeds)
    assert seavis_seed(3, "environment.seed") != seavis_seed(3, "sensors.seed")
    assert derive_seed(SEED_NAMESPACE, 1, 3, "environment.seed") != seavis_seed(3, "environment.seed")
    assert derive_seed("other", 0, 3, "environment.seed") != seavis_seed(3, "environment.seed")


@pytest.fixture(scope="module")
def ledges_systems(ssp_dir):
    from orchestrator.ssp import read_system

    paths = [ssp_dir / "ledges.ssp", ssp_dir / "ledges_pid.ssp"]
    return label_systems([read_system(p) for p in paths], [str(p) for p in paths])


def ledges_campaign(systems):
    # 3 s: before the disturbance zone, so the spread comes from the seeded sensor noise.
    return Campaign(systems, seeds=3, fixed={("environment", "disturbance_sigma"): 0.4}, stop_time=3.0)


def test_ledges_campaign_is_the_same_on_one_or_two_workers(ledges_systems, clients, tmp_path):
    one = run_campaign(ledges_campaign(ledges_systems), tmp_path / "one", client=clients[1], progress=False)
    two = run_campaign(ledges_campaign(ledges_systems), tmp_path / "two", client=clients[2], progress=False)
    assert not one.failed and not two.failed
    a, b = table(tmp_path / "one"), table(tmp_path / "two")
    pd.testing.assert_frame_equal(a, b)
    assert list(a["system"]) == ["ledges"] * 3 + ["ledges_pid"] * 3
    # Default seed parameters: both seeds, per replicate, the same for LQR and PID (common random numbers).
    assert list(a["seed_index"]) == [0, 1, 2, 0, 1, 2]
    assert list(a["environment.seed"]) == [seavis_seed(k, "environment.seed") for k in (0, 1, 2)] * 2
    assert list(a["sensors.seed"]) == [seavis_seed(k, "sensors.seed") for k in (0, 1, 2)] * 2
    # The seeds matter (sensor noise), and the table carries the SeaVis metrics and segment columns.
    assert a["total_variation_delta_tail_rad"][:3].nunique() == 3
    for column in ("max_abs_altitude_error_m", "rms_altitude_error_m", "max_abs_roll_rad", "max_abs_pitch_rad",
                   "max_abs_delta_port_rad", "total_variation_delta_stbd_rad"):
        assert a[column].notna().all()
    assert any(c.startswith("segment.") for c in a.columns)
    metrics = [c for c in a.columns if c not in NON_METRIC_COLUMNS and c not in ("environment.seed", "sensors.seed")]
    assert metrics[:4] == ["max_abs_altitude_error_m", "rms_altitude_error_m", "max_abs_roll_rad",
                           "max_abs_pitch_rad"]
    assert all(c.startswith("segment.") for c in metrics[13:]) and len(metrics) > 13
    report = (tmp_path / "two" / "report.html").read_text()
    assert "ledges_pid" in report and "p95" in report and "python -m orchestrator run" in report
    # The SeaVis presentation: altitude errors in cm, segments in their own section.
    assert "Worst cases: peak |altitude error| [cm]" in report
    assert "Peak altitude error per terrain segment (completed cases)" in report


def test_rerun_command_repeats_a_case_exactly(ledges_systems, tmp_path):
    out = tmp_path / "campaign"
    run_campaign(Campaign(ledges_systems[:1], seeds=2, stop_time=2.0), out, workers=0, progress=False)
    info = json.loads((out / "campaign.json").read_text())
    row = table(out, drop=()).iloc[1]
    command = rerun_command(info, row, out=str(tmp_path / "alone"))
    argv = shlex.split(command)
    assert argv[:4] == ["python", "-m", "orchestrator", "run"]
    assert f"environment.seed={row['environment.seed']}" in argv and "--stop-time" in argv
    assert main(argv[3:] + ["--quiet"]) == 0
    alone = json.loads((tmp_path / "alone" / "metrics.json").read_text())["overall"]
    for key, value in alone.items():
        if key in row:
            assert row[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_sweep_command_line(ssp_dir, tmp_path, capsys):
    ledges, pid = str(ssp_dir / "ledges.ssp"), str(ssp_dir / "ledges_pid.ssp")
    code = main(["sweep", ledges, pid, "--seeds", "2", "--param", "environment.disturbance_sigma=0.4",
                 "--grid", "controller.start_time=1,1.5", "--stop-time", "1.5", "--workers", "0",
                 "--out", str(tmp_path), "--quiet"])
    assert code == 0
    frame = table(tmp_path)
    assert len(frame) == 8 and set(frame["status"]) == {"completed"}
    assert list(frame.columns[:6]) == ["case_id", "case_index", "system", "controller.start_time", "seed_index",
                                       "environment.seed"]
    for name in ("metrics.csv", "campaign.json", "report.html", CASES_FILE):
        assert (tmp_path / name).is_file()


def test_options_parse_into_axes_overrides_and_seed_targets_with_every_problem_at_once():
    axes, fixed, seeds = parse_options(["lag.tau=0.1,0.2", "lag.mode=fast,slow"], ["lag.u=2", "lag.name=a b"],
                                       ["lag.seed", "other.seed", "lag.seed"])
    assert [(a.label, a.values) for a in axes] == [("lag.tau", [0.1, 0.2]), ("lag.mode", ["fast", "slow"])]
    assert fixed == {("lag", "u"): 2.0, ("lag", "name"): "a b"}
    assert seeds == [("lag", "seed"), ("other", "seed")]  # repeats dropped, order kept
    assert parse_options() == ([], {}, None)
    with pytest.raises(InputError) as caught:
        parse_options(["lag.tau=1,1"], ["lag.tau"], ["seed=3"])
    assert [p.file for p in caught.value.problems] == ["--grid", "--param", "--seed-param"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("argv, words", [
    (["--grid", "envronment.seed=1,2"], ["--grid: envronment.seed: system 'ledges' has no instance 'envronment' "
                                         "(did you mean 'environment'?); instances: "]),
    (["--grid", "environment.sigma=0.1"], ["--grid: environment.sigma:", "no parameter 'sigma'",
                                            "(did you mean 'disturbance_sigma'?); `python -m orchestrator describe` "
                                            "on resources/Environment.fmu lists its"]),
    (["--grid", "vehicle.z=0,1"], ["--grid: vehicle.z: system 'ledges': 'z' is an output of 'vehicle', not a "
                                   "parameter (did you mean 'z0'?); `python -m orchestrator describe` on resources/ROTV.fmu "
                                   "lists its 30 parameters"]),
    (["--stop-time", "1s"], ["--stop-time: '1s': is not a number of seconds"]),
    (["--grid", "environment.disturbance_sigma=0.1,,0.4"], ["--grid:", "malformed value list"]),
    (["--grid", "environment.disturbance_sigma=0.1,abc"], ["--grid:", "value 'abc': expected a number"]),
    (["--grid", "environment.disturbance_sigma"], ["--grid:", "expected INSTANCE.PARAM=V1,V2"]),
    (["--seeds", "2", "--grid", "environment.seed=1,2"], ["environment.seed: is a seed parameter"]),
    (["--seed-param", "environment.seed"], ["--seed-param:", "only used with --seeds"]),
])
def test_bad_sweep_input_is_one_line_naming_the_option(ssp_dir, tmp_path, capsys, argv, words):
    code = main(["sweep", str(ssp_dir / "ledges.ssp"), "--out", str(tmp_path), "--workers", "0"] + argv)
    err = capsys.readouterr().err
    assert code == 2
    for w in words:
        assert w in err
    assert not (tmp_path / CASES_FILE).exists()


def test_unreachable_scheduler_is_bad_input(ssp_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 1.0)
    address = f"tcp://127.0.0.1:{_free_port()}"
    code = main(["sweep", str(ssp_dir / "ledges.ssp"), "--scheduler", address, "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"--scheduler: {address}: cannot connect") and "dask scheduler" in err[0]


def lag_pair(test_fmus, name="lags"):
    """A system no installed application knows, built in Python: two lags in a row."""
    return (SystemBuilder(name, stop_time=1.0, base_step=0.01)
            .add("first", test_fmus["Lag"], parameters={"tau": 0.1})
            .add("second", test_fmus["Lag"], step_size=0.02, parameters={"tau": 0.2})
            .connect("first.y", "second.u")
            .build())


def test_a_system_no_application_knows_gets_the_generic_columns_only(test_fmus, clients, tmp_path):
    from orchestrator.cli.export import export_system

    archive = export_system(lag_pair(test_fmus), tmp_path / "lags.ssp")
    code = main(["sweep", str(archive), "--grid", "second.tau=0.1,0.3", "--workers", "0", "--out",
                 str(tmp_path / "cli"), "--quiet"])
    assert code == 0
    frame = table(tmp_path / "cli", drop=())
    assert list(frame.columns) == GENERIC_COLUMNS[:3] + ["second.tau"] + GENERIC_COLUMNS[3:]
    assert list(frame["status"]) == ["completed"] * 2 and list(frame["second.tau"]) == [0.1, 0.3]
    info = json.loads((tmp_path / "cli" / "campaign.json").read_text())
    assert info["systems"][0]["application"] == "generic"
    assert "Every case completed." in (tmp_path / "cli" / "report.html").read_text()
    # The same on Dask workers, which look the application up themselves.
    campaign = Campaign(label_systems([lag_pair(test_fmus)]), grid=parse_grid(["second.tau=0.1,0.3"]))
    run_campaign(campaign, tmp_path / "dask", client=clients[2], progress=False)
    pd.testing.assert_frame_equal(table(tmp_path / "cli"), table(tmp_path / "dask"))


class FinalValues(GenericApplication):
    """A metrics provider of the tests: the final value of every output."""

    name = "final-values"

    def campaign_metrics(self, series):
        return {f"final.{k}": float(v[-1]) for k, v in series.items() if k != "time"}

    def campaign_column_title(self, column):
        return f"{column} ×1000", lambda value: value * 1000.0


def test_metrics_come_from_the_case_application_and_failed_cases_have_none(test_fmus, tmp_path, monkeypatch):
    from orchestrator.run.application import GENERIC
    from orchestrator.campaign import definition, report

    monkeypatch.setattr(worker, "PROCESS", worker.WorkerProcess())  # no application cached from other tests
    monkeypatch.setattr(worker, "application_for", lambda system: FinalValues())
    monkeypatch.setattr(definition, "application_for", lambda system: FinalValues())
    monkeypatch.setattr(report, "application_named", lambda name: FinalValues() if name == "final-values" else GENERIC)
    run_campaign(faulty_campaign(test_fmus), tmp_path, workers=0, progress=False)
    frame = table(tmp_path)
    assert list(frame.columns[-2:]) == ["final.source.y", "final.faulty.y"]
    completed = frame[frame["status"] == "completed"]
    failed = frame[frame["status"] == "failed"]
    assert len(completed) == 2 and completed["final.faulty.y"].notna().all()
    assert len(failed) == 4 and failed[["final.source.y", "final.faulty.y"]].isna().all().all()  # partial runs
    # The report leads with the application's headline columns, titled and converted by it.
    info = json.loads((tmp_path / "campaign.json").read_text())
    assert info["systems"][0]["application"] == "final-values"
    html = (tmp_path / "report.html").read_text()
    assert "<svg" in html and "Worst cases: final.source.y ×1000" in html
    worst = completed["final.source.y"].max()
    assert f"<td>{format_number(worst * 1000.0)}</td><td>(system built in Python)</td>" in html  # worst case
