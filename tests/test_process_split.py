"""Stepping one system in several processes gives the bytes of one process (orchestrator/algorithm/process_split.py).

The instances are split among processes forked after the first block; every
process steps its share with the C loop and they exchange outputs after every
base tick. These tests compare results byte for byte with one process, for the
split the master chooses and for forced ones, and check that a failure, a
signal or a process that dies ends the run as in one process, with every
completed row kept.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.algorithm import native_loop
from orchestrator.algorithm import process_split
from orchestrator.run.execution import Execution
from orchestrator.observer.observers import CsvObserver
from orchestrator.run.runner import SteppingOptions, run_system
from orchestrator.ssp import read_system
from orchestrator.model.system import Component, Connection, System

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not native_loop.available(), reason="the C tick loop is not built (make setup)")


def forked_children(pid=None):
    """Ids of the running children of process ``pid`` (default: this one) that are forks of it.

    A fork runs the same command line; children started otherwise (the master's FMU probes, an
    earlier test's servers) and zombies are not counted.
    """
    pid = os.getpid() if pid is None else pid
    command = Path(f"/proc/{pid}/cmdline").read_bytes()
    found = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found |= {int(p) for p in (task / "children").read_text().split()}
    running = set()
    for child in found:
        try:
            if (Path(f"/proc/{child}/cmdline").read_bytes() == command
                    and Path(f"/proc/{child}/stat").read_text().split(") ")[-1][:1] != "Z"):
                running.add(child)
        except OSError:  # it ended meanwhile
            pass
    return running


# -- the split -------------------------------------------------------------------------------
def test_balance_puts_the_costliest_first_on_the_least_loaded_process():
    assert process_split.balance([3.0, 1.0, 2.0, 2.0], 2) == [0, 0, 1, 1]
    assert process_split.balance([1.0, 1.0, 1.0], 3) == [0, 1, 2]
    assert process_split.balance([5.0, 0.0], 4) == [0, 1]
    assert process_split.balance([], 2) == []


def run_csv(system, tmp_path, name, processes, owners=None, monkeypatch=None, stop_time=None):
    """results.csv bytes, outcome and the instances per process of one run of ``system``."""
    if owners is not None:
        monkeypatch.setattr(process_split, "balance", lambda costs, n: list(owners))
    execution = Execution(system, processes=processes)
    path = tmp_path / f"{name}.csv"
    execution.add_observer(CsvObserver(path))
    outcome = execution.run(stop_time)
    split = execution.algorithm.instances_by_process()
    if len(split) > 1:  # the master's copies of the others' instances are stale: no more single steps
        with pytest.raises(RuntimeError, match="advance"):
            execution.algorithm.step()
    return path.read_bytes(), outcome, split


def split_of(system, owners):
    names = [c.name for c in system.components]
    return [[n for n, o in zip(names, owners) if o == p] for p in range(max(owners) + 1)]


def test_the_process_limit_is_the_c_loops():
    from orchestrator.algorithm import tickloop

    assert process_split.MAX_PROCESSES == tickloop.MAX_PROCESSES


@pytest.fixture(scope="module")
def ledges_pid(tmp_path_factory):
    """ssp/ledges_disturbed_pid.ssp (PID, disturbances, sensor noise), 6 s."""
    system = read_system(ROOT / "ssp" / "ledges_disturbed_pid.ssp", work_dir=tmp_path_factory.mktemp("ssp"))
    system.stop_time = 6.0
    return system


@pytest.mark.parametrize("owners", [[0, 1, 0, 1, 0], [1, 1, 1, 1, 0], [1, 1, 1, 1, 1], [0, 1, 2, 3, 4], [2, 0, 1, 2, 0]])
def test_every_split_gives_the_bytes_of_one_process(ledges_pid, tmp_path, monkeypatch, owners):
    one, outcome, _ = run_csv(ledges_pid, tmp_path, "one", 1)
    assert outcome.ok and len(one.splitlines()) == 1202
    split, outcome, instances = run_csv(ledges_pid, tmp_path, "split", max(owners) + 1, owners, monkeypatch)
    assert outcome.ok, outcome.error
    assert instances == split_of(ledges_pid, owners)
    assert split == one
    assert forked_children() == set()  # every other process has ended


@pytest.mark.parametrize("processes", [2, 3])
def test_run_with_processes_writes_the_results_of_one_process(tmp_path, processes):
    def run(out, *options):
        done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ROOT / "ssp" / "ledges.ssp"),
                               "--stop-time", "5", "--out", str(out), "--no-report", "--quiet", *options],
                              cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return (out / "results.csv").read_bytes(), json.loads((out / "run.json").read_text())

    one, info_one = run(tmp_path / "one")
    split, info = run(tmp_path / "split", "--processes", str(processes))
    assert split == one
    assert info_one["master"]["processes"] == 1
    assert info["master"]["processes"] == processes
    stepped = [name for names in info["master"]["instances_by_process"] for name in names]
    assert sorted(stepped) == sorted(c["name"] if isinstance(c, dict) else c for c in info_one["fmus"])


# -- failures ---------------------------------------------------------------------------------
def faulty_system(test_fmus, mode, fail_at=1.5, model="Faulty"):
    components = [Component("source", test_fmus["Lag"], parameters={"tau": 0.05, "u": 1.0}),
                  Component("faulty", test_fmus[model], parameters={"fail_at": fail_at} if model != "Faulty"
                            else {"mode": mode, "fail_at": fail_at})]
    return System("faulty", components, [Connection("source", "y", "faulty", "u")], stop_time=3.0)


@pytest.mark.parametrize("owners", [[0, 1], [1, 0]], ids=["in another process", "in the master's process"])
@pytest.mark.parametrize("mode", [2, 3, 4])
def test_a_failure_in_any_process_ends_the_run_as_in_one(test_fmus, tmp_path, monkeypatch, owners, mode):
    system = faulty_system(test_fmus, mode)
    one, expected, _ = run_csv(system, tmp_path, "one", 1)
    split, outcome, instances = run_csv(system, tmp_path, "split", 2, owners, monkeypatch)
    assert instances == split_of(system, owners)
    assert expected.status == outcome.status == "failed"
    assert (outcome.error, outcome.instance, outcome.variable, outcome.steps) == \
        (expected.error, expected.instance, expected.variable, expected.steps)
    assert outcome.steps == 300  # t = 1.5 s, after the first block of 200 steps that ran in one process
    assert split == one
    assert forked_children() == set()


@pytest.mark.parametrize("mode", [2, 3])
def test_a_failure_in_the_timed_first_block_ends_the_run_before_any_split(test_fmus, tmp_path, monkeypatch, mode):
    system = faulty_system(test_fmus, mode, fail_at=0.6)  # the first block (1 s) is stepped here, in slices
    one, expected, _ = run_csv(system, tmp_path, "one", 1)
    split, outcome, instances = run_csv(system, tmp_path, "split", 2, [0, 1], monkeypatch)
    assert instances == [["source", "faulty"]] and forked_children() == set()
    assert (outcome.status, outcome.error, outcome.steps) == (expected.status, expected.error, expected.steps)
    assert outcome.steps == 120 and split == one


def test_the_split_uses_each_instances_least_cost_a_tick_over_the_slices(test_fmus, tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(process_split, "balance", lambda costs, n: seen.append(list(costs)) or [0, 1])
    system = faulty_system(test_fmus, 0, fail_at=99.0)
    outcome = Execution(system, processes=2).run()
    assert outcome.ok and len(seen) == 1
    costs = seen[0]
    assert len(costs) == 2 and all(0 < c < 1e-4 for c in costs)  # seconds a tick (about 7 us), not a slice's


def test_a_python_failure_inside_another_process_keeps_the_models_message(test_fmus, tmp_path, monkeypatch):
    system = faulty_system(test_fmus, None, fail_at=1.25, model="KitFault")
    _, expected, _ = run_csv(system, tmp_path, "one", 1)
    _, outcome, instances = run_csv(system, tmp_path, "split", 2, [0, 1], monkeypatch)
    assert instances == [["source"], ["faulty"]]
    assert "ZeroDivisionError: deliberate failure inside the model" in outcome.error
    assert (outcome.error, outcome.instance, outcome.steps) == (expected.error, expected.instance, expected.steps)
    assert outcome.instance == "faulty" and outcome.steps == 250


HANG_SCRIPT = """
import sys
sys.path[:0] = {paths!r}
from orchestrator.algorithm import process_split
from orchestrator.model.system import System, Component, Connection
from orchestrator.run.runner import SteppingOptions, run_system
process_split.balance = lambda costs, n: [0, 1]
components = [Component("source", {lag!r}, parameters={{"tau": 0.05, "u": 1.0}}),
              Component("faulty", {faulty!r}, parameters={{"mode": 5, "fail_at": 1.5, "hang_seconds": 60}})]
system = System("hang", components, [Connection("source", "y", "faulty", "u")], stop_time=3.0)
outcome, out = run_system(system, {out!r}, report=False, stepping=SteppingOptions(processes=2))
print(outcome.status, outcome.steps, outcome.error, flush=True)
"""


def start_hanging_run(test_fmus, out):
    """A master stepping 'faulty' in a second process, which hangs in its fmi2DoStep at t = 1.5 s for 60 s."""
    script = HANG_SCRIPT.format(paths=[str(ROOT)], lag=str(test_fmus["Lag"]), faulty=str(test_fmus["Faulty"]),
                                out=str(out))
    master = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    # A process the master forks to start another program (git, an FMU probe) has the master's command
    # line only until it execs: the stepping process is the fork still there a second later.
    deadline = time.monotonic() + 60
    children = set()
    while time.monotonic() < deadline:
        time.sleep(0.2)
        children = forked_children(master.pid)
        if len(children) == 1:
            time.sleep(1.0)  # the stepping process is now hanging at t = 1.5 s
            if forked_children(master.pid) == children:
                break
    assert len(children) == 1, "the run never split"
    return master, children.pop()


def test_a_process_that_dies_fails_the_run_and_keeps_the_rows(test_fmus, tmp_path):
    master, child = start_hanging_run(test_fmus, tmp_path / "out")
    try:
        os.kill(child, signal.SIGKILL)
        out, err = master.communicate(timeout=60)
    finally:
        master.kill()
    status, steps, error = out.split(" ", 2)
    assert (status, steps) == ("failed", "300"), err
    assert "stepping processes was killed by signal 9" in error
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 301 and rows[-1].startswith("1.5,")


def test_a_second_ctrl_c_ends_a_wait_for_a_stuck_process(test_fmus, tmp_path):
    master, child = start_hanging_run(test_fmus, tmp_path / "out")
    try:
        master.send_signal(signal.SIGINT)  # asks for a stop after the step in progress, which cannot end
        time.sleep(1.0)
        began = time.monotonic()
        master.send_signal(signal.SIGINT)
        out, err = master.communicate(timeout=30)
        waited = time.monotonic() - began
    finally:
        master.kill()
    status, steps, _ = out.split(" ", 2)
    assert (status, steps) == ("interrupted", "300"), err
    assert waited < 20  # not the 60 s the other process hangs
    assert not Path(f"/proc/{child}").exists()  # killed with its stuck instance, and reaped
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 301 and rows[-1].startswith("1.5,")


def test_ctrl_c_stops_every_process_after_the_same_step(tmp_path):
    command = [sys.executable, "-m", "orchestrator", "run", str(ROOT / "ssp" / "ledges.ssp"), "--stop-time", "5000",
               "--no-report", "--quiet"]
    # Its own process group, signalled as a terminal does: every process gets SIGINT, only the master acts.
    master = subprocess.Popen([*command, "--out", str(tmp_path / "split"), "--processes", "2"], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    results = tmp_path / "split" / "results.csv"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (forked_children(master.pid) and results.exists()
                                                   and results.stat().st_size > 2_000_000):
            time.sleep(0.2)
        os.killpg(master.pid, signal.SIGINT)
        master.communicate(timeout=60)
    finally:
        master.kill()
    info = json.loads((tmp_path / "split" / "run.json").read_text())
    assert info["status"] == "interrupted" and info["master"]["processes"] == 2
    end = info["end_time"]
    assert 1.0 < end < 5000
    done = subprocess.run([*command, "--out", str(tmp_path / "one"), "--stop-time", repr(end)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert results.read_bytes() == (tmp_path / "one" / "results.csv").read_bytes()


# -- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("value, words", [("0", "--processes: 0: must be 1 to 16"),
                                          ("17", "--processes: 17: must be 1 to 16"),
                                          ("two", "--processes: 'two': is not")])
def test_a_bad_processes_option_is_one_line_and_exit_2(tmp_path, value, words):
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(ROOT / "ssp" / "ledges.ssp"),
                           "--out", str(tmp_path / "out"), "--processes", value], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2
    assert words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not (tmp_path / "out").exists()


def test_processes_without_the_c_loop_is_bad_input(test_fmus, tmp_path, monkeypatch):
    from orchestrator.errors import InputError

    monkeypatch.setenv(native_loop.LOOP_VARIABLE, native_loop.PYTHON)
    with pytest.raises(InputError, match="needs the C tick loop"):
        run_system(faulty_system(test_fmus, 2), tmp_path / "out", report=False,
                   stepping=SteppingOptions(processes=2))
