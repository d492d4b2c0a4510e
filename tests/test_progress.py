"""Progress on stderr (orchestrator/observer/progress.py): the plain lines exactly (a fake clock), their rate, the choice of
reporter, --progress/--no-progress on `run` (a real run with stderr a pipe) and on `sweep` (the Dask dashboard)."""

import argparse
import io
import json
import re
import subprocess
import sys

import pytest

from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.main import main
from orchestrator.observer.progress import (BarProgress, CaseMeter, LineProgress, NoProgress, SimulationMeter, duration_text,
                                   progress_wanted, reporter)


class FakeClock:
    """Wall time that moves only when told to [s]."""

    def __init__(self, now=100.0):
        self.now = now

    def __call__(self):
        return self.now


def lines_of(stream):
    return stream.getvalue().splitlines()


def test_run_lines_say_simulated_time_speed_and_eta_then_a_final_line():
    clock, out = FakeClock(), io.StringIO()
    progress = LineProgress(SimulationMeter("ledges", 0.0, 25.0), out, clock, interval=0.25)
    clock.now += 12.5 / 45  # 45x real time
    progress.update(12.5)
    clock.now += 0.1
    progress.update(15.0)  # within 0.25 s of the last line: no line
    clock.now = 100.5
    progress.close(25.0)
    assert lines_of(out) == ["ledges: t = 12.5/25 s (50 %), 45x real time, ETA 0.3 s",
                             "ledges: t = 25/25 s (100 %), 50x real time, done in 0.5 s"]


def test_a_run_that_stops_early_says_where_and_a_run_from_a_later_start_counts_from_there():
    clock, out = FakeClock(), io.StringIO()
    progress = LineProgress(SimulationMeter("chain", 10.0, 20.0), out, clock, interval=5.0)
    clock.now += 8.0
    progress.update(12.0)  # 2 s simulated in 8 s: 0.25x, 8 s simulated to go
    clock.now += 1.0
    progress.close(12.5)
    assert lines_of(out) == ["chain: t = 12/20 s (20 %), 0.2x real time, ETA 32 s",
                             "chain: t = 12.5/20 s (25 %), 0.3x real time, stopped after 9.0 s"]


def test_lines_come_at_most_once_per_interval_of_wall_time():
    clock, out = FakeClock(), io.StringIO()
    progress = LineProgress(SimulationMeter("long", 0.0, 3600.0), out, clock)  # every 5 s by default
    for second in range(1, 23):  # one update per wall second, 10 s simulated each
        clock.now = 100.0 + second
        progress.update(10.0 * second)
    progress.close(220.0)
    assert [line.split(",")[0] for line in lines_of(out)] == [
        "long: t = 50/3600 s (1 %)", "long: t = 100/3600 s (2 %)", "long: t = 150/3600 s (4 %)",
        "long: t = 200/3600 s (5 %)", "long: t = 220/3600 s (6 %)"]
    assert lines_of(out)[0] == "long: t = 50/3600 s (1 %), 10x real time, ETA 5 min 55 s"
    assert lines_of(out)[-1].endswith("stopped after 22 s")


def test_work_that_did_not_end_normally_gets_no_final_line():
    clock, out = FakeClock(), io.StringIO()
    progress = LineProgress(SimulationMeter("x", 0.0, 100.0), out, clock)
    clock.now += 6.0
    progress.update(30.0)
    progress.close()  # the run failed: the command's one line says where and why
    assert lines_of(out) == ["x: t = 30/100 s (30 %), 5.0x real time, ETA 14 s"]


def test_campaign_lines_count_cases_this_start_ran_and_failures():
    clock, out = FakeClock(), io.StringIO()
    meter = CaseMeter("campaign", 32, initial=8)  # 8 done before a --resume
    progress = LineProgress(meter, out, clock)
    for done in range(9, 21):
        clock.now += 0.5
        meter.failed += done == 15
        progress.update(done)
    clock.now += 58.0
    progress.close(32)
    assert lines_of(out) == ["campaign: 18/32 cases (56 %, 1 failed), 120 cases/min, ETA 7.0 s",
                             "campaign: 32/32 cases (100 %, 1 failed), 22 cases/min, done in 1 min 04 s"]


@pytest.mark.parametrize("seconds, text", [(0.04, "0.0 s"), (9.96, "10.0 s"), (42.4, "42 s"), (185, "3 min 05 s"),
                                           (7620, "2 h 07 min")])
def test_durations_read_like_a_person_writes_them(seconds, text):
    assert duration_text(seconds) == text


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_reporter_is_a_bar_on_a_terminal_lines_elsewhere_and_nothing_when_off():
    meter = SimulationMeter("ledges", 0.0, 25.0)
    assert isinstance(reporter(meter, False, io.StringIO()), NoProgress)
    assert isinstance(reporter(meter, None, io.StringIO()), LineProgress)
    assert isinstance(reporter(meter, True, io.StringIO()), LineProgress)
    terminal = Terminal()
    bar = reporter(meter, None, terminal)
    assert isinstance(bar, BarProgress)
    bar.update(12.5)
    bar.close(25.0)
    assert "ledges:" in terminal.getvalue() and "of 25.0 s simulated" in terminal.getvalue()


@pytest.mark.parametrize("quiet, flag, wanted", [(False, None, True), (True, None, False), (True, True, True),
                                                 (False, False, False)])
def test_progress_flag_wins_over_quiet(quiet, flag, wanted):
    assert progress_wanted(argparse.Namespace(quiet=quiet, progress=flag)) is wanted


def run_command(*arguments):
    return subprocess.run([sys.executable, "-m", "orchestrator", *map(str, arguments)], capture_output=True,
                          text=True, timeout=300, stdin=subprocess.DEVNULL)


def test_a_real_run_without_a_terminal_prints_its_final_line_and_no_progress_prints_nothing(ssp_dir, tmp_path):
    common = ["run", ssp_dir / "ledges.ssp", "--stop-time", "1.5", "--no-report", "--overwrite"]
    shown = run_command(*common, "--out", tmp_path / "shown", "--progress", "--quiet")
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout == ""  # --quiet: no summary
    assert re.fullmatch(r"ledges: t = 1\.5/1\.5 s \(100 %\), [0-9.]+x real time, done in [0-9.]+ s\n", shown.stderr)
    silent = run_command(*common, "--out", tmp_path / "silent", "--no-progress")
    assert silent.returncode == 0 and silent.stderr == ""
    assert silent.stdout.startswith("ledges: 300 steps to t = 1.5 s")


@pytest.fixture
def lags_archive(test_fmus, tmp_path):
    from orchestrator.cli.export import export_system

    system = (SystemBuilder("lags", stop_time=1.0, base_step=0.01)
              .add("first", test_fmus["Lag"], parameters={"tau": 0.1})
              .add("second", test_fmus["Lag"], step_size=0.02, parameters={"tau": 0.2})
              .connect("first.y", "second.u")
              .build())
    return export_system(system, tmp_path / "lags.ssp")


def test_sweep_shows_the_dask_dashboard_and_its_cases_and_no_progress_is_silent(lags_archive, tmp_path, capsys):
    sweep = ["sweep", str(lags_archive), "--grid", "second.tau=0.1,0.3", "--workers", "1", "--quiet"]
    assert main(sweep + ["--out", str(tmp_path / "shown"), "--progress"]) == 0
    err = capsys.readouterr().err.splitlines()
    link = json.loads((tmp_path / "shown" / "campaign.json").read_text())["cluster"]["dashboard"]
    assert link.startswith("http://")
    assert err[0] == "starting 1 local Dask worker process…"
    assert err[1].startswith(f"Dask dashboard: {link}")
    assert err[2].startswith("Dask: worker 1 of 1 up (")
    assert err[3].startswith("sending 1 system(s) and 1 FMU(s) (")
    assert re.fullmatch(r"campaign: 2/2 cases \(100 %\), [0-9.]+ cases/min, done in [0-9.]+ s", err[-1])
    assert main(sweep + ["--out", str(tmp_path / "silent"), "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
