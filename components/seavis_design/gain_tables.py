"""The controllers' build-time gain tables: which design makes each file the FMUs ship, and the one writer.

Each design module returns its table as a JSON-ready dict (:data:`DESIGNS`); :func:`write_table`
writes any of them in the one form the run-time readers expect (:mod:`seavis_core.gain_tables`), and
:func:`write_design` designs a table and writes it under its file name. ``components/build_fmus.py``
calls it for the tables of the LQR and PID FMUs' resources.
"""

import json
from pathlib import Path

from seavis_core import lqr, paper_lqr, pid, reference_pid

from . import lqr_design, lqr_matching, paper_lqr_design, pid_design, pid_reference_design, reference_script

#: The function designing each table, by the table's file name in an FMU's resources (the names the
#: run-time cores read).
DESIGNS = {
    lqr.TABLE_FILE: lqr_design.gain_table,
    lqr.MATCHED_TABLE_FILE: lqr_matching.matched_table,
    paper_lqr.TABLE_FILE: paper_lqr_design.paper_gain_table,
    pid.TABLE_FILES["physical"]: pid_design.tune,
    pid.TABLE_FILES["reference"]: pid_reference_design.tune,
    reference_pid.TABLE_FILE: reference_script.reference_pid_table,
}


def write_table(path, table):
    """Write ``table`` (a JSON-ready dict) to ``path`` as JSON, indented by one space, UTF-8; return the path."""
    path = Path(path)
    path.write_text(json.dumps(table, indent=1), encoding="utf-8")
    return path


def write_design(name, folder, **kwargs):
    """Design the table ``name`` (a key of :data:`DESIGNS`, ``kwargs`` passed on) and write it to ``folder/name``.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    KeyError
        If ``name`` is not a table of :data:`DESIGNS` (the message lists them).
    """
    if name not in DESIGNS:
        raise KeyError(f"no gain table {name!r}; the tables are {', '.join(sorted(DESIGNS))}")
    return write_table(Path(folder) / name, DESIGNS[name](**kwargs))
