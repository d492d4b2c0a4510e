"""The master's algorithm on small real FMUs: rates, exchange order, exact values, failures."""

import json
import math
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orchestrator.algorithm.fixed_step import decimation_factor
from orchestrator.errors import InputError
from orchestrator.run.execution import Execution
from orchestrator.observer.observers import BLOCK_ROWS, CsvObserver, MemoryObserver
from orchestrator.results.read import load_series
from orchestrator.run.runner import run_system
from orchestrator.model.system import Component, Connection, System

ROOT = Path(__file__).resolve().parents[1]


def lag_chain(test_fmus, hint=None, stop=1.0, tau=0.05):
    """source (a Lag driven by a constant input 1) -> lag2 (optionally slower)."""
    components = [
        Component("source", test_fmus["Lag"], parameters={"tau": tau, "u": 1.0}),
        Component("lag2", test_fmus["Lag"], step_size=hint, parameters={"tau": tau}),
    ]
    connections = [Connection("source", "y", "lag2", "u")]
    return System("chain", components, connections, base_step=0.005, stop_time=stop)


def run_in_memory(system, **kwargs):
    execution = Execution(system, **kwargs)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run()
    return outcome, memory.series()


def test_chain_matches_exact_jacobi_recurrence(test_fmus):
    h, tau = 0.005, 0.05
    outcome, s = run_in_memory(lag_chain(test_fmus, tau=tau))
    assert outcome.ok and outcome.steps == 200
    y1 = y2 = 0.0
    expected1, expected2 = [0.0], [0.0]
    for k in range(200):
        # Each step over t_{k+1} - t_k (libcosim's convention: t + dt is exactly the next point).
        a = math.exp(-(round((k + 1) * h, 12) - round(k * h, 12)) / tau)
        # Jacobi: lag2 sees source's output from the previous exchange.
        y1, y2 = 1.0 + (y1 - 1.0) * a, y1 + (y2 - y1) * a
        expected1.append(y1)
        expected2.append(y2)
    assert np.array_equal(s["source.y"], expected1)
    assert np.array_equal(s["lag2.y"], expected2)
    assert np.allclose(s["time"], np.arange(201) * h, atol=1e-12, rtol=0)


def test_slow_component_steps_at_its_hint_and_holds(test_fmus):
    outcome, s = run_in_memory(lag_chain(test_fmus, hint=0.02))
    assert outcome.ok
    y = s["lag2.y"]
    changes = np.flatnonzero(np.diff(y) != 0.0) + 1
    # It steps at ticks 0, 4, 8, ...: its output can change only at rows 1, 5, 9, ... and holds in
    # between. At tick 0 its input is source.y(0) = 0, so the first change is at row 5.
    assert changes[0] == 5
    assert set(np.diff(changes)) == {4}
    # One slow step over 0.02 s equals the exact lag with the held input of that step.
    a = math.exp(-0.02 / 0.05)
    assert y[5] == pytest.approx(s["source.y"][4] + (y[4] - s["source.y"][4]) * a, rel=1e-15)


def test_hint_not_a_multiple_of_base_step_is_an_input_error(test_fmus):
    with pytest.raises(InputError, match="not a whole multiple"):
        Execution(lag_chain(test_fmus, hint=0.0125))
    assert decimation_factor(0.02, 0.005) == 4
    assert decimation_factor(None, 0.005) == 1


def test_unknown_override_instance_is_named(test_fmus):
    with pytest.raises(InputError, match="no instance 'nope'"):
        Execution(lag_chain(test_fmus), overrides={("nope", "tau"): 1.0})


def test_unknown_parameter_is_named(test_fmus):
    with pytest.raises(InputError, match="lag2.tua"):
        Execution(lag_chain(test_fmus), overrides={("lag2", "tua"): 1.0})


def test_seeded_runs_write_byte_identical_csv(test_fmus, tmp_path):
    system = lag_chain(test_fmus, hint=0.02)
    run_system(system, tmp_path / "a", report=False)
    run_system(system, tmp_path / "b", report=False)
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()


def faulty_system(test_fmus, mode, fail_at=0.5):
    components = [
        Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
        Component("faulty", test_fmus["Faulty"], parameters={"mode": mode, "fail_at": fail_at}),
    ]
    return System("faulty", components, [Connection("source", "y", "faulty", "u")], stop_time=2.0)


@pytest.mark.parametrize("mode, words", [(1, "fmi2DoStep"), (2, "fmi2DoStep"), (3, "faulty.y became nan"),
                                         (4, "faulty.y became inf")])
def test_failing_fmu_stops_run_keeps_results_and_says_where(test_fmus, tmp_path, mode, words):
    outcome, out = run_system(faulty_system(test_fmus, mode), tmp_path, report=False)
    assert outcome.status == "failed"
    assert words in outcome.error
    assert outcome.instance == "faulty"
    # Steps before t = 0.5 s completed: rows t = 0 ... 0.5 are in the CSV, complete.
    s = load_series(out / "results.csv")
    assert s["time"][-1] == pytest.approx(0.5)
    assert len(s["time"]) == 101
    assert np.all(np.isfinite(s["faulty.y"]))
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["end_time"] == pytest.approx(0.5)
    assert info["failed_instance"] == "faulty"


def test_raise_in_a_foreign_do_step_is_fatal_and_named(test_fmus, tmp_path):
    outcome, _ = run_system(faulty_system(test_fmus, 1), tmp_path, report=False)
    assert "faulty: fmi2DoStep returned fatal at t = 0.5 s" in outcome.error


def test_raise_in_our_slave_reports_the_models_own_message(test_fmus, tmp_path):
    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
                  Component("model", test_fmus["KitFault"], parameters={"fail_at": 0.25})]
    system = System("kitfault", components, [Connection("source", "y", "model", "u")], stop_time=1.0)
    outcome, out = run_system(system, tmp_path, report=False)
    assert outcome.status == "failed" and outcome.instance == "model"
    assert "fmi2DoStep returned discard at t = 0.25 s" in outcome.error
    assert "ZeroDivisionError: deliberate failure inside the model" in outcome.error
    assert load_series(out / "results.csv")["time"][-1] == pytest.approx(0.25)


def test_csv_observer_holds_one_block_however_long_the_run(test_fmus, tmp_path):
    system = lag_chain(test_fmus, stop=100.0)  # 20 000 rows, 20 blocks
    execution = Execution(system)
    observer = CsvObserver(tmp_path / "results.csv")
    execution.add_observer(observer)
    tracemalloc.start()
    outcome = execution.run()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert outcome.ok
    assert observer.rows_written == 20001
    assert observer._block.shape == (BLOCK_ROWS, 3)
    # 20 000 rows x 3 columns of floats would be 480 kB as an array and several MB as Python floats.
    assert peak < 400_000
    assert sum(1 for _ in open(tmp_path / "results.csv")) == 20002


SIGNAL_SCRIPT = """
import sys
sys.path[:0] = {paths!r}
from orchestrator.model.system import System, Component, Connection
from orchestrator.run.runner import run_system
from orchestrator.cli.main import EXIT_INTERRUPTED
components = [Component("source", {lag!r}, parameters={{"tau": 0.05, "u": 1.0}}),
              Component("faulty", {faulty!r}, parameters={{"mode": 5, "fail_at": 0.5, "hang_seconds": 3}})]
system = System("hang", components, [Connection("source", "y", "faulty", "u")], stop_time=2.0)
outcome, out = run_system(system, {out!r}, report=False)
print(outcome.status, outcome.error, flush=True)
sys.exit(143 if outcome.status == "interrupted" else 0)
"""


@pytest.mark.parametrize("signum, why", [(signal.SIGTERM, "SIGTERM"), (signal.SIGINT, "Ctrl-C")])
def test_signal_stops_run_keeps_csv_and_records_why(test_fmus, tmp_path, signum, why):
    script = SIGNAL_SCRIPT.format(paths=[str(ROOT)], lag=str(test_fmus["Lag"]), faulty=str(test_fmus["Faulty"]),
                                  out=str(tmp_path))
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    # The FMU sleeps 3 s in its step at t = 0.5 s: signal while it sleeps. The master finishes that
    # step and stops before the next one.
    deadline = time.time() + 30
    while time.time() < deadline and not (tmp_path / "results.csv").exists():
        time.sleep(0.05)
    time.sleep(1.0)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert stdout.startswith("interrupted") and why in stdout
    s = load_series(tmp_path / "results.csv")
    assert s["time"][-1] == pytest.approx(0.505) and len(s["time"]) == 102
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "interrupted" and why in info["error"]
    assert info["end_time"] == pytest.approx(0.505)
