"""The reference's own PID as its simulation scripts ran it, run-time core (the PID FMU's ``gains = "reference_script"``).

Not our PID design: the controller behind the paper's PID figures, with its
own per-speed-bin gains and allocation (:mod:`seavis_design.reference_script`
writes the table). Once per control period, in the reference's units
(errors in m and degrees, flaps in degrees)::

    e     = [altitude_ref − altitude, −φ, −θ]                       (m, deg, deg)
    S_i  ← S_i + e_i;   S_i ← 0 when e_i and the previous e_i have opposite signs
    Δe    = e − e_previous   (0 at the first active step)
    f_i   = P_i e_i + I_i S_i T_c + D_i Δe_i / T_c                  T_c = 0.02 s, the scripts' control period
    u     = sat(T f, ±flap_limit)                                   (deg → rad at the output)

with P, I, D and the allocation T of the speed bin that holds U (piecewise
constant: U in [0, 0.75) is the 0.5 m/s bin, …, [4.75, ∞) the 5 m/s bin).
The integral is reset *after* the current error is added, as the script
does, so the step of a sign change starts from zero. The derivative is the
change of the error between control steps divided by the fixed T_c, not by
the step the master gives (the component keeps its own rate).

Degrees appear here because the gains are the reference's, in its units;
they are converted with :mod:`seavis_core.units` at the input and the
output, nowhere else. No flap angle is fed back (the Hall-sensor inputs are
unused), and there is no other anti-windup.
"""

from .controller_steps import saturate_into, speed_bin, switched_on
from .gain_tables import read_table
from .units import DEG, RAD_TO_DEG

#: Identifier of the table format written by :mod:`seavis_design.reference_script`.
TABLE_FORMAT = "seavis-reference-pid/1"
#: File name of the table inside the PID FMU's resources.
TABLE_FILE = "pid_gains_reference_script.json"


def load_reference_pid_table(path):
    """Read a table of :func:`seavis_design.reference_script.reference_pid_table` (JSON dict)."""
    return read_table(path, TABLE_FORMAT)


class ReferencePIDController:
    """The reference's PID (module docstring), with the run-time interface of the other controller cores.

    Parameters
    ----------
    table : dict
        See :func:`load_reference_pid_table`: ``bin_edges``, per bin ``P``, ``I``, ``D`` (3 each), the
        allocation ``T`` (3×3), ``control_period`` [s].
    params : PIDParameters
        Run-time parameters (``start_time``, ``enable_speed``, ``flap_limit``).

    Attributes
    ----------
    sums : list of float
        The error sums S [m, deg, deg] (one error added per control step).
    command, unsaturated : list of float
        Last commanded deflections after and before saturation [rad].
    active : bool
        Whether the last step controlled.
    """

    def __init__(self, table, params):
        self.params = params
        self.edges = [float(v) for v in table["bin_edges"]]
        self.gains = [tuple(zip(P, I, D)) for P, I, D in zip(table["P"], table["I"], table["D"])]
        if len(self.gains) != len(self.edges) + 1:
            raise ValueError("reference PID table: need one gain set per bin (len(bin_edges) + 1)")
        self.allocation = [list(map(float, row)) for row in table["T"]]
        self.period = float(table["control_period"])
        self.flap_model = None  # no flap angle is fed back
        self.sums = [0.0, 0.0, 0.0]
        self.previous = None
        self.command = [0.0, 0.0, 0.0]
        self.unsaturated = [0.0, 0.0, 0.0]
        self.active = False

    def update(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
               delta_port=0.0, delta_stbd=0.0, delta_tail=0.0):
        """Commanded deflections [rad] for the step ``[time, time + dt)`` (arguments as the other cores')."""
        if not switched_on(self, time, U):
            return self.command
        gains = self.gains[speed_bin(self.edges, U)]
        errors = (altitude_ref - altitude, -phi * RAD_TO_DEG, -theta * RAD_TO_DEG)
        previous = self.previous if self.previous is not None else (0.0, 0.0, 0.0)
        first = self.previous is None
        T_c, sums = self.period, self.sums
        forces = [0.0, 0.0, 0.0]
        for i in range(3):
            e = errors[i]
            sums[i] += e
            if e * previous[i] < 0.0:
                sums[i] = 0.0
            k_p, k_i, k_d = gains[i]
            derivative = 0.0 if first else (e - previous[i]) / T_c
            forces[i] = k_p * e + k_i * sums[i] * T_c + k_d * derivative
        self.previous = errors
        for j in range(3):
            row = self.allocation[j]
            saturate_into(self, j, (row[0] * forces[0] + row[1] * forces[1] + row[2] * forces[2]) * DEG)
        return self.command
