"""A generic co-simulation master: SSP systems of FMI 2.0 co-simulation FMUs, run with fmpy.

Modules, after libcosim's concepts:

* :mod:`~orchestrator.model.system` — the in-memory system (components, connections, rates);
* :mod:`~orchestrator.ssp` — reading, validating and writing SSP files;
* :mod:`~orchestrator.fmi.slave` — one FMU instance driven through fmpy;
* :mod:`~orchestrator.algorithm.fixed_step` — the fixed-step multi-rate algorithm;
* :mod:`~orchestrator.run.execution` — slaves + algorithm + observers + manipulators;
* :mod:`~orchestrator.observer.observers` — CSV and in-memory recording;
* :mod:`~orchestrator.manipulator.manipulators` — scenario changes during a run;
* :mod:`~orchestrator.run.runner`, :mod:`~orchestrator.metrics`, :mod:`~orchestrator.report.generic` — results folders;
* :mod:`~orchestrator.cli.main` — ``python -m orchestrator``.
"""

__version__ = "0.1.0"
