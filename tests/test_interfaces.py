"""The observers and manipulators the master ships have every method of their interface
(orchestrator.observer.interface, orchestrator.manipulator.manipulators): the execution calls them without
asking whether they exist."""

import inspect

import pytest

from orchestrator.manipulator.manipulators import Manipulator, OutputOverride
from orchestrator.observer.interface import Observer, ResultsObserver
from orchestrator.observer.observers import CsvObserver, MemoryObserver
from orchestrator.observer.recording import SelectedRows
from orchestrator.observer.result_formats import MatObserver, ParquetObserver


def protocol_methods(protocol):
    return {name for name, member in vars(protocol).items() if inspect.isfunction(member) and not name.startswith("_")}


def test_the_interfaces_are_what_the_execution_calls():
    assert protocol_methods(Observer) == {"start", "observe", "observe_rows", "finish"}
    assert protocol_methods(Manipulator) == {"start", "apply"}
    assert set(ResultsObserver.__annotations__) == {"failed", "rows_written"}


@pytest.mark.parametrize("observer", [CsvObserver, MemoryObserver, ParquetObserver, MatObserver, SelectedRows])
def test_every_observer_has_every_method_of_the_interface(observer):
    assert all(callable(getattr(observer, name, None)) for name in protocol_methods(Observer))


def test_every_manipulator_has_every_method_of_the_interface():
    assert all(callable(getattr(OutputOverride, name, None)) for name in protocol_methods(Manipulator))


def test_a_results_observer_says_whether_it_failed_and_what_it_holds(tmp_path):
    results = CsvObserver(tmp_path / "results.csv")
    selected = SelectedRows(results, every=2)
    assert (results.failed, results.rows_written) == (False, 0)
    assert (selected.failed, selected.rows_written) == (False, 0)
    results.failed, results.rows_written = True, 7
    assert (selected.failed, selected.rows_written) == (True, 7)
