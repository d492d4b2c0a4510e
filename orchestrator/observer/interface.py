"""What an execution asks of an observer (libcosim's ``cosim::observer``), as structural types.

An observer is anything with these methods; it need not inherit from a class of the master.
:class:`~orchestrator.run.execution.Execution` calls them in this order: :meth:`Observer.start` once,
then :meth:`Observer.observe` for the initial row, then per base step either :meth:`Observer.observe`
(one step at a time, when manipulators act between steps) or :meth:`Observer.observe_rows` (a block of
steps at a time), and :meth:`Observer.finish` once, however the run ended.
"""

from typing import Optional, Protocol, Sequence


class Observer(Protocol):
    """Receives the values recorded at every base step."""

    def start(self, columns: Sequence[str], buffers: Sequence, kinds: Optional[Sequence[str]] = None) -> None:
        """The column names (``time`` first), the slaves' output buffers (ctypes double arrays, in column order
        after ``time``) and each column's FMI type (``"Real"``, ``"Integer"`` or ``"Boolean"``; None: all Real)."""

    def observe(self, time: float) -> None:
        """One row: ``time`` [s] and the values now in the buffers given to :meth:`start`."""

    def observe_rows(self, rows) -> None:
        """Several rows at once: a 2-D float array, one row per base step, the columns as given to :meth:`start`."""

    def finish(self) -> None:
        """End of the run, however it ended: write what is left."""


class ResultsObserver(Observer, Protocol):
    """The observer that writes a run's results file (:mod:`orchestrator.observer.result_formats`)."""

    #: Whether writing the file failed (it is then cut back to its last complete block).
    failed: bool
    #: Rows the file holds.
    rows_written: int
