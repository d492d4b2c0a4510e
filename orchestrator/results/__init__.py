"""Results: a results folder, what a run was made with, and a results folder read back.

* :mod:`.folder` -- where a command writes its files, and what it guarantees about them;
* :mod:`.provenance` -- the master's version and source commit, when a run started;
* :mod:`.read` -- a results folder's results file, ``run.json`` and ``metrics.json`` read back.
"""
