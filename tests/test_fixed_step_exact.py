"""FixedStepAlgorithm (orchestrator.algorithm.fixed_step) in the test process: exact values, refusals, boundaries.

Written for the survivors and the mutants without tests of its mutation run (docs/TESTING.md): the
plain Python loop's block stepping (rows, stop, tick), one step at a time on either loop, the choice
of loop, the refusal of several processes without the C loop, the packing of the buffers and the
defaults of ``decimation_factor``. Everything runs here (no child ``python -m orchestrator``), on the
Stamp test FMU, whose outputs say when and with what each instance stepped.
"""

import ctypes
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from pythonfmu.builder import FmuBuilder

from orchestrator.algorithm import native_loop
from orchestrator.algorithm.fixed_step import _pack_buffers, decimation_factor
from orchestrator.model.experiment import WHOLE_STEPS_TOLERANCE
from orchestrator.errors import InputError
from orchestrator.model.system import Component, Connection, System
from orchestrator.run.execution import Execution

TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"
BASE_STEP = 0.005
#: The Stamp FMU's outputs, in its order: end of its last step, the input it saw, its start, its length.
STAMP_OUTPUTS = 4

needs_c_loop = pytest.mark.skipif(not native_loop.available(), reason="the C tick loop is not built")


@pytest.fixture(scope="module")
def stamp_fmu(tmp_path_factory):
    return Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_stamp.py",
                                     dest=tmp_path_factory.mktemp("stamp") / "Stamp.fmu"))


def ring(stamp_fmu, decimations=(1, 4, 1)):
    names = [f"s{i}" for i in range(len(decimations))]
    components = [Component(name, stamp_fmu, step_size=None if n == 1 else n * BASE_STEP)
                  for name, n in zip(names, decimations)]
    connections = [Connection(a, "y", b, "u") for a, b in zip(names, names[1:] + names[:1])]
    return System("ring", components, connections, base_step=BASE_STEP, start_time=0.0, stop_time=1.0)


@pytest.fixture
def prepared(stamp_fmu):
    """``prepared(step_loop, processes=1)``: an initialised Execution on the ring; closed after the test."""
    executions = []

    def make(step_loop, processes=1, decimations=(1, 4, 1)):
        execution = Execution(ring(stamp_fmu, decimations), step_loop=step_loop, processes=processes)
        executions.append(execution)
        execution.prepare()
        return execution

    yield make
    for execution in executions:
        execution.close()


def advance_rows(execution, ticks):
    algorithm = execution.algorithm
    rows = np.full((ticks, 1 + len(algorithm.outputs)), -1.0)
    done, failure = algorithm.advance(ticks, rows)
    return done, failure, rows


def test_the_python_loop_advances_a_block_row_by_row_exactly(prepared):
    """5 base steps: every row is its end time and then every output; s1 steps every 4th tick (0 and 4)."""
    algorithm = prepared("python").algorithm
    assert algorithm.step_loop == "python"
    assert len(algorithm.outputs) == 3 * STAMP_OUTPUTS and len(algorithm.inputs) == 3
    done, failure, rows = advance_rows(prepared("python"), 5)
    assert (done, failure) == (5, None)
    times = [0.005, 0.01, 0.015, 0.02, 0.025]
    assert rows[:, 0].tolist() == times
    s0_end, s1_end, s1_start, s1_dt = rows[:, 1], rows[:, 1 + STAMP_OUTPUTS], rows[:, 3 + STAMP_OUTPUTS], \
        rows[:, 4 + STAMP_OUTPUTS]
    assert s0_end.tolist() == times
    assert s1_end.tolist() == [0.02, 0.02, 0.02, 0.02, 0.04]
    assert s1_start.tolist() == [0.0, 0.0, 0.0, 0.0, 0.02]
    assert s1_dt.tolist() == [0.02] * 5


@needs_c_loop
def test_the_python_and_c_loops_give_the_same_rows_tick_and_outputs(prepared):
    python, native = prepared("python"), prepared("native")
    assert native.algorithm.step_loop == "native"
    for execution in (python, native):
        done, failure, rows = advance_rows(execution, 7)
        assert (done, failure, execution.algorithm.tick) == (7, None, 7)
        assert rows[-1, 1:].tolist() == list(execution.algorithm.outputs)
        execution.rows = rows
    assert np.array_equal(python.rows, native.rows)
    # a second block goes on from the tick the first ended at
    for execution in (python, native):
        assert advance_rows(execution, 3)[:2] == (3, None) and execution.algorithm.tick == 10
        assert execution.algorithm.time_at(execution.algorithm.tick) == 0.05


def test_the_python_loop_advances_without_rows(prepared):
    algorithm = prepared("python").algorithm
    assert algorithm.advance(4) == (4, None)
    assert algorithm.tick == 4 and algorithm.outputs[0] == 0.02


@pytest.mark.parametrize("step_loop", [pytest.param("native", marks=needs_c_loop), "python"])
def test_step_returns_the_new_time_one_base_step_at_a_time(prepared, step_loop):
    algorithm = prepared(step_loop).algorithm
    assert [algorithm.step() for _ in range(3)] == [0.005, 0.01, 0.015]
    assert algorithm.tick == 3 and algorithm.outputs[0] == 0.015


@pytest.mark.parametrize("step_loop", [pytest.param("native", marks=needs_c_loop), "python"])
def test_a_requested_stop_ends_the_block_after_the_step_in_progress(prepared, step_loop):
    algorithm = prepared(step_loop).algorithm
    assert algorithm.advance(2) == (2, None)  # no stop asked for: the whole block
    algorithm.request_stop()
    assert algorithm._stop.value == b"\x01"
    done, failure, rows = advance_rows(prepared(step_loop), 1)
    assert (done, failure) == (1, None)
    assert algorithm.advance(5) == (1, None) and algorithm.tick == 3


def test_by_default_the_c_loop_steps_where_it_is_built_and_the_variable_switches_it_off(prepared, monkeypatch):
    assert prepared(None).algorithm.step_loop == ("native" if native_loop.available() else "python")
    monkeypatch.setenv(native_loop.LOOP_VARIABLE, native_loop.PYTHON)
    algorithm = prepared(None).algorithm
    assert algorithm.step_loop == "python"
    assert algorithm.instances_by_process() == [["s0", "s1", "s2"]]
    algorithm.close()  # nothing to end: no other process
    assert algorithm.advance(1) == (1, None)


def test_several_processes_without_the_c_loop_are_refused_in_one_line(stamp_fmu):
    with pytest.raises(InputError) as caught:
        Execution(ring(stamp_fmu), step_loop="python", processes=2)
    assert caught.value.lines() == ["system 'ring': processes = 2: stepping in 2 processes needs the C tick loop "
                                    "(orchestrator.algorithm.tickloop), not the python loop; run it in one process"]


@needs_c_loop
def test_two_processes_split_the_instances_and_refuse_a_single_step(prepared):
    """The first block runs here alone, timed; the split into two processes follows it."""
    algorithm = prepared("native", processes=2).algorithm
    assert algorithm.instances_by_process() == [["s0", "s1", "s2"]]
    assert algorithm.advance(4) == (4, None) and algorithm.tick == 4
    groups = algorithm.instances_by_process()
    assert len(groups) == 2 and sorted(sum(groups, [])) == ["s0", "s1", "s2"]
    assert algorithm.advance(3) == (3, None) and algorithm.tick == 7 and algorithm.outputs[0] == 0.035
    with pytest.raises(RuntimeError) as caught:
        algorithm.step()
    assert str(caught.value) == "the slaves are stepped by several processes now: advance() only, not step()"


def holder(outputs, inputs):
    """A slave's two buffers as the master keeps them (ctypes arrays of double), and nothing else."""
    return SimpleNamespace(output_values=(ctypes.c_double * len(outputs))(*outputs),
                           input_values=(ctypes.c_double * len(inputs))(*inputs))


def test_packing_one_slave_with_one_output_and_no_input():
    slave = holder([2.5], [])
    outputs, inputs = _pack_buffers([slave])
    assert list(outputs) == [2.5] and inputs is None
    slave.output_values[0] = 7.0  # the slave's buffer is a view of the packed array
    assert outputs[0] == 7.0


def test_packing_skips_an_empty_kind_and_still_packs_the_other():
    first, second = holder([], [1.0, 2.0]), holder([], [3.0])
    outputs, inputs = _pack_buffers([first, second])
    assert outputs is None and list(inputs) == [1.0, 2.0, 3.0]
    second.input_values[0] = -1.0
    assert list(inputs) == [1.0, 2.0, -1.0] and len(first.input_values) == 2


def test_packing_no_slave_gives_nothing():
    assert _pack_buffers([]) == [None, None]


def test_the_refusal_without_a_file_or_an_element_names_neither():
    with pytest.raises(InputError) as caught:
        decimation_factor(0.0074, BASE_STEP)
    assert caught.value.lines() == [": : step size 0.0074 s is not a whole multiple of the base step 0.005 s; "
                                    "use a multiple such as 0.005"]


def test_between_one_and_two_base_steps_the_tolerance_is_relative_to_the_ratio():
    """1.5 tolerances over one base step is refused (the bound is the tolerance times max(1, ratio))."""
    with pytest.raises(InputError):
        decimation_factor(BASE_STEP * (1 + 1.5 * WHOLE_STEPS_TOLERANCE), BASE_STEP)
    assert decimation_factor(BASE_STEP * (1 + 0.5 * WHOLE_STEPS_TOLERANCE), BASE_STEP) == 1


def test_a_system_without_outputs_advances_rows_of_times_only():
    """No instance, no buffers: the python loop's rows hold the end times and nothing else."""
    from orchestrator.algorithm.fixed_step import FixedStepAlgorithm

    algorithm = FixedStepAlgorithm([], [], [], BASE_STEP, 1.5, step_loop="python")
    assert algorithm.outputs is None and algorithm.inputs is None
    rows = np.full((3, 1), -1.0)
    assert algorithm.advance(3, rows) == (3, None) and algorithm.tick == 3
    assert rows[:, 0].tolist() == [1.505, 1.51, 1.515]


@needs_c_loop
def test_a_block_the_c_loop_refuses_is_returned_with_no_tick_done_and_the_tick_kept(prepared):
    """An exception of the C loop's call itself (here: rows too short for the block) is returned, not raised,
    and counts no tick, also after a block that did some."""
    algorithm = prepared("native").algorithm
    rows = np.zeros((3, 1 + len(algorithm.outputs)))
    assert algorithm.advance(3, rows) == (3, None) and algorithm.tick == 3
    done, failure = algorithm.advance(4, np.zeros((3, 1 + len(algorithm.outputs))))
    assert (done, type(failure), str(failure)) == (0, ValueError, "rows must hold ticks rows of 1 + outputs values")
    assert algorithm.tick == 3
    assert algorithm.advance(1, rows) == (1, None) and algorithm.tick == 4 and rows[0, 0] == 0.02


def test_a_step_loop_of_another_name_is_refused_not_taken_as_the_python_loop(stamp_fmu):
    with pytest.raises(ValueError) as caught:
        Execution(ring(stamp_fmu), step_loop="c")
    assert str(caught.value) == "step_loop 'c' is neither 'native' nor 'python'"


@pytest.mark.parametrize("value", ["pyhton", "Python", " python", "0"])
def test_a_loop_variable_of_another_value_is_one_line_naming_it(monkeypatch, value):
    monkeypatch.setenv(native_loop.LOOP_VARIABLE, value)
    with pytest.raises(InputError) as caught:
        native_loop.available()
    assert caught.value.lines() == [f"os.environ: ORCHESTRATOR_STEP_LOOP: {value!r} is neither 'native' nor "
                                    f"'python'; unset it, or set it to 'python' for the Python loop"]


@pytest.mark.parametrize("value, on", [("", True), ("native", True), ("python", False)])
def test_the_loop_variable_unset_empty_native_or_python(monkeypatch, value, on):
    monkeypatch.setenv(native_loop.LOOP_VARIABLE, value)
    assert native_loop.available() is (on and native_loop.built())


def test_the_c_loop_asked_for_where_it_is_not_built_is_refused(stamp_fmu, monkeypatch):
    monkeypatch.setattr(native_loop, "tickloop", None)  # as in a source tree without `pip install -e .`
    assert not native_loop.available()
    with pytest.raises(ValueError) as caught:
        Execution(ring(stamp_fmu), step_loop="native")
    assert str(caught.value) == "the C tick loop (orchestrator.algorithm.tickloop) is not built: pip install -e ."
    execution = Execution(ring(stamp_fmu))
    try:
        execution.prepare()
        assert execution.algorithm.step_loop == "python" and execution.algorithm.advance(2) == (2, None)
    finally:
        execution.close()


def mixed(stamp_fmu, fmu3_dir):
    """A Stamp FMU (FMI 2.0) beside two instances of the Environment's FMI 3.0 build, unconnected."""
    components = [Component("s0", stamp_fmu), Component("sea", fmu3_dir / "Environment.fmu"),
                  Component("tide", fmu3_dir / "Environment.fmu")]
    return System("mixed", components, [], base_step=BASE_STEP, start_time=0.0, stop_time=1.0)


def test_the_c_loop_asked_for_an_fmi3_instance_is_refused_naming_it(stamp_fmu, fmu3_dir):
    with pytest.raises(ValueError) as caught:
        Execution(mixed(stamp_fmu, fmu3_dir), step_loop="native")
    assert str(caught.value) == ("the C tick loop steps FMI 2.0 instances only, and sea, tide are FMI 3.0: run it "
                                 "with the python loop")


@pytest.mark.parametrize("step_loop", [None, "python"])
def test_a_system_with_an_fmi3_instance_steps_in_the_python_loop(stamp_fmu, fmu3_dir, step_loop):
    execution = Execution(mixed(stamp_fmu, fmu3_dir), step_loop=step_loop)
    try:
        execution.prepare()
        assert execution.algorithm.step_loop == "python"
        assert execution.algorithm.advance(2) == (2, None) and execution.algorithm.tick == 2
    finally:
        execution.close()


def test_several_processes_for_an_fmi3_instance_are_refused_naming_it(stamp_fmu, fmu3_dir):
    with pytest.raises(InputError) as caught:
        Execution(mixed(stamp_fmu, fmu3_dir), processes=2)
    assert caught.value.lines() == ["system 'mixed': processes = 2: stepping in 2 processes needs the C tick loop "
                                    "(orchestrator.algorithm.tickloop), not the python loop; the C loop steps FMI "
                                    "2.0 instances only, and sea, tide are FMI 3.0; run it in one process"]
