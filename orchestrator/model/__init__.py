"""Model: what is simulated, independent of any file format or stepping engine.

* :mod:`.system` -- the in-memory system (components, connectors, connections, rates);
* :mod:`.experiment` -- the run's time axis (start, stop, base step, number of steps).
"""
