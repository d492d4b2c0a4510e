"""The linearisation check: ``seavis_design.linearisation_check`` run in a child process, and its answer read back.

The check needs the model cores of ``components/`` (``seavis_core``, ``seavis_design``), which
are not installed with the orchestrator; a child process with ``components/`` on its
``PYTHONPATH`` imports them without touching this interpreter. It writes
``<out>/linearisation.json``::

    {"responses": [{"U", "delta", "t", "z", "theta", "z_lin", "theta_lin", "z_error", "theta_error",
                    "eigenvalues": [[re, im], ...]}, ...],
     "pitch_sensitivity": {"U", "pitch_deg", "printed_force", "printed_accel", "ours_force", "climb"}}

(``pitch_sensitivity`` optional), SI units: U [m/s], delta and theta [rad], t [s], z [m],
errors dimensionless, eigenvalues [1/s], forces [N], acceleration [m/s^2], climb [m/s].
"""

import json
from pathlib import Path

import numpy as np

from .processes import COMPONENTS, report_child, run_python

#: File of the check's answer in the paper's output folder.
LINEARISATION_FILE = "linearisation.json"
#: The module run as ``python -m``.
CHECK_MODULE = "seavis_design.linearisation_check"
#: Keys of a response holding time series (read back as arrays).
ARRAY_KEYS = ("t", "z", "theta", "z_lin", "theta_lin")


def run_linearisation(out, components=COMPONENTS, quiet=False):
    """Run the check into ``out/linearisation.json`` (an older file is removed first).

    Parameters
    ----------
    out : path-like
        The paper's output folder (created if missing).
    components : path-like
        Folder holding ``seavis_design`` and ``seavis_core``, put first on the child's ``PYTHONPATH``.
    quiet : bool
        No progress line.

    Returns
    -------
    ChildResult
    """
    path = Path(out) / LINEARISATION_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    result = run_python(["-m", CHECK_MODULE, "--out", str(path)], [components])
    report_child("linearisation", result, quiet)
    return result


def load_linearisation(path):
    """Read a ``linearisation.json``.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    responses : list of dict
        The check's responses; time series as float arrays, ``eigenvalues`` as a complex array,
        the other values as floats.
    pitch_sensitivity : dict or None
        The printed form's heave force from pitch against ours, if the check gives it.

    Raises
    ------
    OSError, ValueError, KeyError
        The file is missing, not JSON, or lacks a key of a response.
    """
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    responses = []
    for entry in data["responses"]:
        response = {key: float(entry[key]) for key in ("U", "delta", "z_error", "theta_error")}
        response.update({key: np.asarray(entry[key], dtype=float) for key in ARRAY_KEYS})
        response["eigenvalues"] = np.array([complex(re, im) for re, im in entry["eigenvalues"]])
        responses.append(response)
    sensitivity = data.get("pitch_sensitivity")
    return responses, ({key: float(value) for key, value in sensitivity.items()} if sensitivity else None)
