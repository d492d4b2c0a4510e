"""A generic co-simulation master: SSP systems of FMI 2.0 co-simulation FMUs, run with fmpy.

Modules, after libcosim's concepts:

* :mod:`~orchestrator.system` — the in-memory system (components, connections, rates);
* :mod:`~orchestrator.ssp` — reading, validating and writing SSP files;
* :mod:`~orchestrator.slave` — one FMU instance driven through fmpy;
* :mod:`~orchestrator.algorithm` — the fixed-step multi-rate algorithm;
* :mod:`~orchestrator.execution` — slaves + algorithm + observers + manipulators;
* :mod:`~orchestrator.observers` — CSV and in-memory recording;
* :mod:`~orchestrator.manipulators` — scenario changes during a run;
* :mod:`~orchestrator.runner`, :mod:`~orchestrator.metrics`, :mod:`~orchestrator.report` — results folders;
* :mod:`~orchestrator.cli` — ``python -m orchestrator``.
"""

__version__ = "0.1.0"
