"""Run: a system's slaves, the algorithm, observers and manipulators run together, and one complete run.

* :mod:`.execution` -- :class:`~.execution.Execution` (libcosim's ``cosim/execution``);
* :mod:`.runner` -- :func:`~.runner.run_system`: system in, results folder out;
* :mod:`.application` -- what an application adds to a results folder (found by entry point);
* :mod:`.overrides` -- parameter overrides ``INSTANCE.NAME=VALUE``.
"""
