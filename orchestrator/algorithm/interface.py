"""What an execution may ask of an algorithm beyond one base step, as a structural type.

Every algorithm steps one base step at a time (:meth:`~.reference.ReferenceAlgorithm.step`). One that also
satisfies :class:`BlockStepping` can be run a block of base steps per call and stopped from a signal handler;
:class:`~orchestrator.run.execution.Execution` asks with ``isinstance``, not by looking for attribute names.
"""

from typing import Protocol, runtime_checkable


@runtime_checkable
class BlockStepping(Protocol):
    """An algorithm that advances a block of base steps per call."""

    def advance(self, ticks, rows=None):
        """Advance up to ``ticks`` base steps; return ``(steps done, exception or None)``, filling ``rows``."""

    def request_stop(self) -> None:
        """End the block in progress after its current base step (safe in a signal handler)."""
