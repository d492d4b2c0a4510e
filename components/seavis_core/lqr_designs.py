"""The LQR FMU's two designs: which core runs, on which build-time table (the ``design`` parameter).

``design = "cascaded"`` (default): :class:`seavis_core.lqr.LQRController`, the
project's servo-aware cascaded LQR, table ``lqr_gains.json``; for the physical
plant. ``design = "paper"``: :class:`seavis_core.paper_lqr.PaperLQRController`,
the paper's LQR as written, table ``paper_lqr_gains.json``, schedule of
``design_model``. The cascaded design's ``control_weight = "matched_to_pid"`` runs the table
``lqr_gains_matched.json`` (its R scaled to the PID's settling time, :mod:`seavis_design.lqr_matching`).
docs/CONTROLLERS.md describes them.
"""

import os

from .controller_parameters import LQRParameters
from .lqr import MATCHED_TABLE_FILE, TABLE_FILE, LQRController, load_gain_table
from .paper_lqr import TABLE_FILE as PAPER_TABLE_FILE
from .paper_lqr import PaperLQRController, load_paper_table


def lqr_controller(resources, params=None):
    """The core for ``params.design``, its table read from the folder ``resources``.

    Parameters
    ----------
    resources : str or path
        Folder holding ``lqr_gains.json``, ``lqr_gains_matched.json`` and ``paper_lqr_gains.json`` (an LQR
        FMU's resources).
    params : LQRParameters, optional
        Validated here (a bad ``design``, ``design_model`` or ``control_weight`` raises
        :class:`~seavis_core.errors.ParameterError`).

    Returns
    -------
    LQRController or PaperLQRController
    """
    params = (params or LQRParameters()).validate()
    if params.design == "paper":
        return PaperLQRController(load_paper_table(os.path.join(resources, PAPER_TABLE_FILE)), params)
    table_file = MATCHED_TABLE_FILE if params.control_weight == "matched_to_pid" else TABLE_FILE
    return LQRController(load_gain_table(os.path.join(resources, table_file)), params)
