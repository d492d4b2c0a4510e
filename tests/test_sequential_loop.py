"""The sequential exchange's loop (orchestrator.algorithm.sequential) in this process, value by value (issue 25).

tests/test_sequential_exchange.py runs the same chains of ``Stamp`` FMUs through the command line, as a user
would; a mutation of the loop is only seen by a test that runs it in the test's own process, as these do. Every
value that crosses a connection is a time point, so the tick it arrives at says which slave stepped first.
"""

import numpy as np
import pytest
from test_sequential_exchange import ORDER, ROWS, SLOW, chain, stamp, t  # noqa: F401 (stamp: the fixture)

from orchestrator.algorithm.sequential import SequentialAlgorithm
from orchestrator.observer.observers import MemoryObserver
from orchestrator.run.execution import Execution


def run(system):
    execution = Execution(system)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run()
    assert outcome.ok, outcome.error
    return {name: np.asarray(values).tolist() for name, values in memory.series().items()}


def test_the_declared_order_hands_each_output_on_within_the_tick(stamp):
    ours = run(chain(stamp, ORDER).build())
    rows = range(1, ROWS)
    assert ours["time"] == [t(j) for j in range(ROWS)]
    assert ours["b.u_seen"] == [0.0] + [t(j) for j in rows]
    assert ours["c.u_seen"] == [0.0] + [t(j) for j in rows]
    assert ours["a.u_seen"] == [0.0] + [t(j - 1) for j in rows]
    assert ours["a.t"] == [0.0] + [t(j - 1) for j in rows]
    assert ours["a.dt"] == [0.0] + [t(j) - t(j - 1) for j in rows]


def test_the_reversed_order_delays_the_forward_links(stamp):
    ours = run(chain(stamp, ORDER[::-1]).build())
    rows = range(1, ROWS)
    assert ours["b.u_seen"] == [0.0] + [t(j - 1) for j in rows]
    assert ours["c.u_seen"] == [0.0] + [t(max(j - 2, 0)) for j in rows]
    assert ours["a.u_seen"] == [0.0] + [t(max(j - 2, 0)) for j in rows]


def test_a_slow_slave_steps_at_its_own_rate_and_its_outputs_hold(stamp):
    ours = run(chain(stamp, ORDER, SLOW).build())
    start = [4 * ((j - 1) // 4) for j in range(1, ROWS)]
    assert ours["b.t"] == [0.0] + [t(k) for k in start]
    assert ours["b.dt"] == [0.0] + [t(k + 4) - t(k) for k in start]
    assert ours["b.u_seen"] == [0.0] + [t(k + 1) for k in start]
    assert ours["c.u_seen"] == [0.0] + [t(k + 1) for k in start]
    assert ours["c.t"] == [0.0] + [t(j - 1) for j in range(1, ROWS)]  # c, after the idle b, steps every tick


@pytest.mark.parametrize("order, message", [
    ([0, 1], "the step order [0, 1] does not name each of the 3 slaves once"),
    ([0, 1, 1], "the step order [0, 1, 1] does not name each of the 3 slaves once"),
    ([0, 1, 3], "the step order [0, 1, 3] does not name each of the 3 slaves once"),
])
def test_an_order_that_does_not_name_each_slave_once_is_refused(order, message):
    with pytest.raises(ValueError) as caught:
        SequentialAlgorithm([object()] * 3, [1, 1, 1], [[], [], []], 0.005, 0.0, order)
    assert str(caught.value) == message


def test_the_sequential_loop_runs_in_python_only():
    assert SequentialAlgorithm.step_loop == "python"
    with pytest.raises(ValueError) as caught:
        SequentialAlgorithm([], [], [], 0.005, 0.0, [], step_loop="compiled")
    assert str(caught.value) == "the sequential exchange runs in the Python loop only, not the compiled loop"
    assert SequentialAlgorithm([], [], [], 0.005, 0.0, [], step_loop="python").order == ()
