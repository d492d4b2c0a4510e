"""The paper's LQR as written (paper §IV), run-time core: u = −K(U)(x − x_ref) in degree units, clamped.

The LQR FMU's ``design = "paper"``. State, reference and gains are the paper's
(docs/CONTROLLERS.md, "The paper's LQR"), computed at build time by
:mod:`seavis_design.paper_lqr_design` on the design model ``design_model``
(``"physical"``: our linearisation; ``"reference"``: the reference's hand-written
A(U), B(U)). Per step, from the ICD controller inputs (SI)::

    x     = [altitude, −ż, φ, p, θ, q]  in m, m/s, deg, deg/s, deg, deg/s  (p, q stand for φ̇, θ̇)
    x_ref = [altitude_ref, 0, 0, 0, 0, 0]
    u     = sat(−K(U)(x − x_ref) · π/180, ±flap_limit)   [rad]

With ``paper_gains = "text"`` (the paper's text: its printed Q and R at
every speed) K(U) is interpolated linearly in U and clamped to the grid
(:class:`seavis_core.gain_schedule.GainSchedule`). With ``"final_script"`` or
``"gain_scheduling_script"`` it is the reference's own: the K of the speed
bin holding U, piecewise constant (:mod:`seavis_design.reference_script`). The design has no integrator, hence
no anti-windup; it feeds back no flap angle (the Hall-sensor inputs are unused).
Degrees appear here because the gains are the paper's, in its units; they are
converted with :mod:`seavis_core.units` at the input and the output, nowhere else.
"""


from .controller_parameters import LQRParameters
from .controller_steps import saturate_into, speed_bin, switched_on
from .gain_schedule import GainSchedule, check_speed_range
from .gain_tables import read_table
from .units import DEG, RAD_TO_DEG

#: Identifier of the table format written by :mod:`seavis_design.paper_lqr_design`.
TABLE_FORMAT = "seavis-paper-lqr-gains/2"
#: File name of the table inside the LQR FMU's resources.
TABLE_FILE = "paper_lqr_gains.json"


def load_paper_table(path):
    """Read a table of :func:`seavis_design.paper_lqr_design.paper_gain_table` (JSON dict)."""
    return read_table(path, TABLE_FORMAT)


class PaperLQRController:
    """u = −K(U)(x − x_ref), the paper's LQR on its degree-unit state, saturated at ±flap_limit.

    Parameters
    ----------
    table : dict
        See :func:`load_paper_table`; ``table["designs"][design_model]["K"]`` is one 3×6 gain per speed.
    params : LQRParameters
        Run-time parameters; ``design_model`` chooses the schedule, the speed range must be covered.

    Attributes
    ----------
    command, unsaturated : list of float
        Last commanded deflections after and before saturation [rad].
    active : bool
        Whether the last step controlled (after ``start_time``, at or above ``enable_speed``).
    """

    def __init__(self, table, params=None):
        self.params = (params or LQRParameters(design="paper")).validate()
        self.schedule = GainSchedule(table["speeds"], table["designs"][self.params.design_model]["K"])
        if self.schedule.rows != 3 or self.schedule.columns != 6:
            raise ValueError("paper LQR table: K must be 3x6")
        #: The reference script's K per speed bin and the bins' edges, or None (the paper's text, interpolated).
        self.binned = None
        if self.params.paper_gains == "text":
            check_speed_range(self.params, self.schedule)
        else:  # the bins cover every U >= 0: no grid to check against (check_speed_range)
            scripts = table["script_designs"]
            self.binned = ([float(v) for v in scripts["bin_edges"]],
                           [[list(map(float, row)) for row in K] for K in
                            scripts["tables"][self.params.paper_gains]["K"]])
        self.command = [0.0, 0.0, 0.0]
        self.unsaturated = [0.0, 0.0, 0.0]
        self._x = [0.0] * 6
        self.active = False

    def update(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
               delta_port=0.0, delta_stbd=0.0, delta_tail=0.0):
        """Commanded deflections [rad] for the step ``[time, time + dt)`` (arguments as the cascaded LQR's)."""
        if not switched_on(self, time, U):
            return self.command
        if self.binned is None:
            K = self.schedule.interpolate(U)
        else:
            edges, gains = self.binned
            K = gains[speed_bin(edges, U)]
        x = self._x
        x[0], x[1], x[2], x[3], x[4], x[5] = (altitude - altitude_ref, -z_dot, phi * RAD_TO_DEG,
                                              p * RAD_TO_DEG, theta * RAD_TO_DEG, q * RAD_TO_DEG)
        for j in range(3):
            row = K[j]
            saturate_into(self, j, -(row[0] * x[0] + row[1] * x[1] + row[2] * x[2] + row[3] * x[3] + row[4] * x[4]
                                     + row[5] * x[5]) * DEG)
        return self.command
