"""The C step loop (orchestrator.algorithm.fixed_step, native_loop) against the plain reference loop
(orchestrator.algorithm.reference).

Both must give bit-identical results on every kind of rate pattern: one rate,
two, several whose pattern repeats after 6 and 30 base ticks, thirteen
connections at two rates, and exact decimal or rounded tick times.
"""

from pathlib import Path

import numpy as np
import pytest
from pythonfmu.builder import FmuBuilder

from orchestrator.run.execution import Execution
from orchestrator.observer.observers import MemoryObserver
from orchestrator.algorithm.reference import ReferenceAlgorithm
from orchestrator.model.system import Component, Connection, System


TEST_FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"


@pytest.fixture(scope="module")
def stamp_fmu(tmp_path_factory):
    """The Stamp test FMU: outputs the time its last step ended and the input and step it saw."""
    return Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_stamp.py",
                                     dest=tmp_path_factory.mktemp("stamp") / "Stamp.fmu"))


def run(system, **kwargs):
    execution = Execution(system, **kwargs)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run()
    assert outcome.ok, outcome.error
    return memory.series()


def stamp_ring(stamp_fmu, decimations, base_step=0.005, start_time=0.0, stop_time=0.6):
    """Stamps in a ring (each feeds the next): every output shows when and with what each one stepped."""
    names = [f"s{i}" for i in range(len(decimations))]
    components = [Component(name, stamp_fmu, step_size=None if n == 1 else n * base_step)
                  for name, n in zip(names, decimations)]
    connections = [Connection(a, "y", b, "u") for a, b in zip(names, names[1:] + names[:1])]
    return System("ring", components, connections, base_step=base_step, start_time=start_time, stop_time=stop_time)


PATTERNS = {
    "all at the base step": [1, 1, 1],
    "1 and 4": [1, 4, 1],
    "1, 2, 3 (period 6)": [1, 2, 3],
    "1, 2, 3, 5 (period 30)": [1, 2, 3, 5],
}


@pytest.mark.parametrize("decimations", PATTERNS.values(), ids=PATTERNS.keys())
def test_compiled_and_reference_loops_agree_bit_for_bit(stamp_fmu, decimations):
    system = stamp_ring(stamp_fmu, decimations)
    c_loop, reference = run(system, step_loop="native"), run(system, algorithm=ReferenceAlgorithm)
    assert c_loop.keys() == reference.keys()
    for name in c_loop:
        assert np.array_equal(c_loop[name], reference[name]), name
    slow = max(range(len(decimations)), key=lambda i: decimations[i])
    steps = reference[f"s{slow}.dt"][1:]
    assert np.allclose(steps, decimations[slow] * 0.005, rtol=0, atol=1e-15)  # each slave over its own step


def test_rounded_tick_times_agree(stamp_fmu):
    """A base step with more than 12 decimals: both loops fall back to round(t0 + k h, 12)."""
    system = stamp_ring(stamp_fmu, [1, 3], base_step=1 / 300, start_time=0.1, stop_time=0.6)
    c_loop, reference = run(system, step_loop="native"), run(system, algorithm=ReferenceAlgorithm)
    for name in c_loop:
        assert np.array_equal(c_loop[name], reference[name]), name
    assert reference["time"][1] == round(0.1 + 1 / 300, 12)


def test_thirteen_connections_at_two_rates_agree(stamp_fmu):
    names = [f"s{i}" for i in range(13)]
    components = [Component(name, stamp_fmu, step_size=0.01 if i % 2 else None)
                  for i, name in enumerate(names)]
    connections = [Connection(a, "y", b, "u") for a, b in zip(names, names[1:] + names[:1])]
    system = System("ring13", components, connections, base_step=0.005, stop_time=0.3)
    c_loop, reference = run(system, step_loop="native"), run(system, algorithm=ReferenceAlgorithm)
    for name in c_loop:
        assert np.array_equal(c_loop[name], reference[name]), name


def test_only_the_c_loop_algorithm_steps_blocks():
    """The execution runs blocks of base steps only through an algorithm that is a BlockStepping; the reference
    and the sequential loop are stepped one base step at a time."""
    from orchestrator.algorithm.fixed_step import FixedStepAlgorithm
    from orchestrator.algorithm.interface import BlockStepping
    from orchestrator.algorithm.sequential import SequentialAlgorithm

    assert issubclass(FixedStepAlgorithm, BlockStepping)
    assert not issubclass(ReferenceAlgorithm, BlockStepping)
    assert not issubclass(SequentialAlgorithm, BlockStepping)
