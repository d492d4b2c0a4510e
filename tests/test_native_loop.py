"""The C tick loop (orchestrator.algorithm.native_loop) against the plain reference loop (algorithm/reference.py).

The C loop must make the same FMI calls with the same arguments, so every
result is bit for bit the same: on every rate pattern, a block of base steps
per call or one at a time (a manipulator acting between them), on the
project's systems (CSV bytes), and when a run fails part-way (the same outcome
and the same rows kept). The reference loop runs on its own and as
``FixedStepAlgorithm``'s ``python`` step loop (the C loop switched off or not
built). The C loop's one deliberate difference, leaving out an ``fmi2SetReal``
whose values were all given before, is counted by a test FMU. (The C text of
results.csv is tests/test_float_text.py's.)
"""

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pythonfmu.builder import FmuBuilder

from orchestrator.algorithm import native_loop
from orchestrator.run.execution import Execution
from orchestrator.manipulator.manipulators import OutputOverride
from orchestrator.observer.observers import CsvObserver, MemoryObserver
from orchestrator.algorithm.reference import ReferenceAlgorithm
from orchestrator.ssp import read_system
from orchestrator.model.system import Component, Connection, System
from test_reference_algorithm import stamp_ring

TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"
LOOPS = (native_loop.NATIVE, native_loop.PYTHON)


def test_the_c_loop_is_built():
    assert native_loop.available(), "orchestrator/algorithm/tickloop.c is not compiled: run `make setup` (pip install -e .)"


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("native_fmus")
    return {name: Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / script, dest=dest / f"{name}.fmu"))
            for name, script in (("Stamp", "seavis_test_stamp.py"), ("Faulty", "seavis_test_faulty.py"),
                                 ("SetCount", "seavis_test_setcount.py"))}


def recorded(system, **options):
    """``(outcome, {column: values})`` of one run."""
    execution = Execution(system, **options)
    memory = MemoryObserver()
    execution.add_observer(memory)
    return execution.run(), memory.series()


def assert_same_columns(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].tobytes() == b[name].tobytes(), name


@pytest.mark.parametrize("decimations", [[1, 1, 1], [1, 4, 1], [1, 2, 3], [1, 2, 3, 5], [7, 3]])
@pytest.mark.parametrize("times", [(0.005, 0.0), (1 / 300, 0.1)], ids=["decimal ticks", "rounded ticks"])
def test_the_c_loop_gives_the_reference_loops_results_bit_for_bit(fmus, decimations, times):
    base_step, start = times
    system = stamp_ring(fmus["Stamp"], decimations, base_step=base_step, start_time=start,
                        stop_time=start + 180 * base_step)
    outcome, native = recorded(system, step_loop=native_loop.NATIVE)
    assert outcome.ok and outcome.steps == 180
    _, python = recorded(system, step_loop=native_loop.PYTHON)
    _, reference = recorded(system, algorithm=ReferenceAlgorithm)
    assert_same_columns(native, python)
    assert_same_columns(native, reference)
    # The stamps show the arguments of every doStep: from t_k over t_{k+n} - t_k.
    assert np.any(native["s0.dt"] > 0)


def overridden(system, **options):
    """A run with an output forced from 0.2 s to 0.5 s, stepped one base step at a time: the loop, the columns."""
    execution = Execution(system, **options)
    execution.add_manipulator(OutputOverride("s1", "y", 7.25, start_time=0.2, stop_time=0.5))
    memory = MemoryObserver()
    execution.add_observer(memory)
    assert not execution._blockwise()  # a manipulator acts between any two base steps
    assert execution.run().ok
    return execution.algorithm.step_loop, memory.series()


@pytest.mark.parametrize("decimations", [[1, 1, 1], [1, 2, 3]])
def test_one_base_step_at_a_time_the_c_loop_gives_the_reference_loops_results(fmus, decimations):
    system = stamp_ring(fmus["Stamp"], decimations, stop_time=0.9)
    loop, native = overridden(system, step_loop=native_loop.NATIVE)
    assert loop == native_loop.NATIVE
    _, python = overridden(system, step_loop=native_loop.PYTHON)
    _, reference = overridden(system, algorithm=ReferenceAlgorithm)
    assert_same_columns(native, python)
    assert_same_columns(native, reference)
    forced = (native["time"] >= 0.2) & (native["time"] < 0.5)
    assert forced.sum() == 60 and np.all(native["s1.y"][forced] == 7.25)
    # s2 steps on the forced value: the input it saw is what s1's output was forced to.
    assert np.any(native["s2.u_seen"] == 7.25) and not np.any(native["s2.u_seen"][native["time"] < 0.2] == 7.25)


def csv_digest(system, loop, tmp_path):
    execution = Execution(system, step_loop=loop)
    path = tmp_path / f"{loop}.csv"
    execution.add_observer(CsvObserver(path))
    assert execution.run().ok
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", ["ledges", "ledges_pid", "ledges_disturbed"])
def test_project_systems_write_the_same_csv_bytes_with_either_loop(ssp_dir, tmp_path, name):
    system = read_system(ssp_dir / f"{name}.ssp", work_dir=tmp_path)
    system.stop_time = 3.0
    assert csv_digest(system, native_loop.NATIVE, tmp_path) == csv_digest(system, native_loop.PYTHON, tmp_path)


def faulty_chain(fmus, mode, fail_at=0.3):
    components = [Component("source", fmus["Stamp"]),
                  Component("faulty", fmus["Faulty"], parameters={"mode": float(mode), "fail_at": fail_at}),
                  Component("after", fmus["Stamp"], step_size=0.01)]
    connections = [Connection("source", "y", "faulty", "u"), Connection("faulty", "y", "after", "u")]
    return System("faulty_chain", components, connections, base_step=0.005, start_time=0.0, stop_time=1.0)


@pytest.mark.parametrize("mode", [1, 2, 3, 4], ids=["raises", "returns False", "NaN", "inf"])
def test_a_failure_ends_both_loops_alike_with_every_completed_row_kept(fmus, mode):
    system = faulty_chain(fmus, mode)
    native_outcome, native = recorded(system, step_loop=native_loop.NATIVE)
    python_outcome, python = recorded(system, step_loop=native_loop.PYTHON)
    assert native_outcome.status == "failed"
    for field in ("status", "end_time", "steps", "error", "instance", "variable"):
        assert getattr(native_outcome, field) == getattr(python_outcome, field), field
    assert native_outcome.instance == "faulty"
    assert native_outcome.steps == 60  # the step from 0.3 s fails: 60 base steps completed
    assert_same_columns(native, python)
    assert len(native["time"]) == 61 and native["time"][-1] == 0.3


def test_the_c_loop_sets_inputs_only_when_they_changed(fmus):
    # A source stepping every 4th base tick feeds a counter at every tick: its input changes every 4th.
    components = [Component("source", fmus["Stamp"], step_size=0.02), Component("counter", fmus["SetCount"])]
    system = System("skip", components, [Connection("source", "y", "counter", "u")],
                    base_step=0.005, start_time=0.0, stop_time=1.0)
    native_outcome, native = recorded(system, step_loop=native_loop.NATIVE)
    _, python = recorded(system, step_loop=native_loop.PYTHON)
    assert native_outcome.steps == 200
    # One set before initialisation, then: the Python loop at each of the 200 ticks; the C loop at the
    # first tick and at the tick after each of the source's 50 steps (each changes its output).
    assert python["counter.sets"][-1] == 1 + 200
    assert native["counter.sets"][-1] == 1 + 1 + 50
    assert native["counter.y"].tobytes() == python["counter.y"].tobytes()


class Watching:
    """A manipulator that changes nothing: the run goes one base step at a time, as with any manipulator."""

    def start(self, execution):
        pass

    def apply(self, time):
        pass


def test_one_base_step_at_a_time_goes_through_the_c_loop(fmus):
    # The count of sets tells the loops apart: the C loop leaves out the sets that change nothing.
    components = [Component("source", fmus["Stamp"], step_size=0.02), Component("counter", fmus["SetCount"])]
    system = System("skip", components, [Connection("source", "y", "counter", "u")],
                    base_step=0.005, start_time=0.0, stop_time=1.0)
    counts = {}
    for loop in (native_loop.NATIVE, native_loop.PYTHON):
        execution = Execution(system, step_loop=loop)
        execution.add_manipulator(Watching())
        memory = MemoryObserver()
        execution.add_observer(memory)
        assert execution.run().steps == 200
        counts[loop] = memory.series()["counter.sets"][-1]
    assert counts == {native_loop.NATIVE: 1 + 1 + 50, native_loop.PYTHON: 1 + 200}

