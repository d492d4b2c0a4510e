"""A generic co-simulation master: SSP systems of FMI 2.0 and 3.0 co-simulation FMUs, run with fmpy.

Packages, after libcosim's concepts, from the bottom layer up (docs/ARCHITECTURE.md; each imports only
those below it, which ``tests/test_architecture.py`` enforces):

* :mod:`~orchestrator.errors`, :mod:`~orchestrator.archive`, :mod:`~orchestrator.termination` — the
  errors every layer reports, hardened zip and XML reading, Ctrl-C and SIGTERM;
* :mod:`orchestrator.model` — the in-memory system and its time axis;
* :mod:`orchestrator.fmi` — one FMU instance driven through fmpy; the FMI value rules;
* :mod:`orchestrator.ssp` — reading, validating, building and writing SSP systems;
* :mod:`orchestrator.algorithm` — the fixed-step multi-rate algorithm (plain, compiled, in C, split among
  processes);
* :mod:`orchestrator.observer`, :mod:`orchestrator.manipulator` — recording; changes during a run;
* :mod:`orchestrator.results` — results folders, provenance, results read back;
* :mod:`orchestrator.report` — HTML reports;
* :mod:`orchestrator.run` — slaves + algorithm + observers + manipulators, and one run to a results folder;
* :mod:`orchestrator.campaign` — parameter sweeps on Dask;
* :mod:`orchestrator.cli` — ``python -m orchestrator``.

Applications sit on top, found by entry point (:mod:`orchestrator.run.application`); no generic module
imports one.
"""

__version__ = "0.1.0"
