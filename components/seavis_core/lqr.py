"""Gain-scheduled LQR with actuator model, depth integral and anti-windup (paper §IV), run-time core.

Plain Python, no numpy: :meth:`LQRController.update` is called 50 times per
simulated second in large campaigns, so it does scalar arithmetic on
preallocated lists only. The gains come from a table written at build time by
:func:`seavis_core.lqr_design.write_gain_table` (python-control, discrete LQR
with the paper's Q and R); nothing here solves a Riccati equation.

Control law, per step of length ``dt`` (zero-order hold, outputs held):

    x̂ = [e_z, ż, φ, p, θ, q],     e_z = altitude_ref − altitude   (= z − z_target)
    v = −K(U) x̂ − K_δ(U) δ̂ − K_i(U) ξ,       u = sat(v, ±flap_limit)
    ξ ← ξ + e_z·dt                unless the anti-windup condition holds

``altitude = seabed_depth − z``, so the depth error z − z_target equals
``altitude_ref − altitude``: positive when the vehicle is deeper (closer to the
seabed) than wanted. The controller has no absolute depth; it regulates
altitude. The body rates p, q stand for φ̇, θ̇ (exact at level flight, where the
linearisation is taken).

δ̂ are the flap angles predicted by a copy of the project's servo model
(:class:`seavis_core.servo.ServoBank`, default data) driven by the
controller's own commands. The design includes the servos, whose ~0.43 s lag
a design on the vehicle alone ignores (docs/CONTROLLERS.md). The copy receives
each command one controller step after it is computed, as the servos do under
the project's Jacobi master (orchestrator/algorithm.py): their 50 Hz duty update
at t_k sees the command of t_k − dt.

Anti-windup (paper §IV-C): integration halts while an actuator saturates and
the error drives that actuator's integral action further into the limit
(``sign(−K_i[j]·e_z) == sign(v_j)`` with ``|v_j| > flap_limit``); it resumes as
soon as the error changes sign or every command is back inside the limits.
"""

import json
from bisect import bisect_right
from dataclasses import dataclass, fields

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .parameters import param
from .servo import ServoBank
from .units import DEG

#: Identifier of the gain-table format written by :mod:`seavis_core.lqr_design`.
TABLE_FORMAT = "seavis-lqr-gains/1"
#: File name of the gain table inside an FMU's resources.
TABLE_FILE = "lqr_gains.json"


@dataclass
class LQRParameters:
    """Run-time parameters of the scheduled LQR (SI units)."""

    start_time: float = param(1.0, "s", "controller switched on at this time (after the speed ramp); outputs 0 before")
    enable_speed: float = param(0.5, "m/s", "below this flow speed the outputs are 0 and the integrator frozen; "
                                            "must be covered by the gain table")
    max_speed: float = param(5.0, "m/s", "highest flow speed of the operating range; the gain table must cover it")
    flap_limit: float = param(20.0 * DEG, "rad", "saturation of every commanded flap deflection (symmetric)")

    def validate(self):
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            require_finite(f.name, getattr(self, f.name))
        require_non_negative("start_time", self.start_time)
        require_positive("enable_speed", self.enable_speed)
        require_positive("flap_limit", self.flap_limit)
        if self.max_speed < self.enable_speed:
            raise ParameterError("max_speed", f"must be >= enable_speed ({self.enable_speed!r} m/s), "
                                              f"got {self.max_speed!r}")
        return self


class GainSchedule:
    """Gain matrices on a speed grid, linearly interpolated in U (pure Python).

    Parameters
    ----------
    speeds : sequence of float
        Strictly increasing grid speeds [m/s].
    gains : sequence of sequence of sequence of float
        One ``rows × columns`` matrix per speed (SI units of the table).

    Notes
    -----
    :meth:`interpolate` writes into :attr:`current` (preallocated), clamping U
    to the grid; it allocates nothing.
    """

    def __init__(self, speeds, gains):
        self.speeds = [float(s) for s in speeds]
        self.gains = [[[float(v) for v in row] for row in matrix] for matrix in gains]
        if len(self.speeds) < 1 or len(self.speeds) != len(self.gains):
            raise ValueError("gain table: need one gain matrix per speed and at least one speed")
        if any(b <= a for a, b in zip(self.speeds, self.speeds[1:])):
            raise ValueError("gain table: speeds must be strictly increasing")
        shape = (len(self.gains[0]), len(self.gains[0][0]))
        for matrix in self.gains:
            if len(matrix) != shape[0] or any(len(row) != shape[1] for row in matrix):
                raise ValueError("gain table: all gain matrices must have the same shape")
        self.rows, self.columns = shape
        self.current = [list(row) for row in self.gains[0]]

    @property
    def lowest(self):
        """Lowest grid speed [m/s]."""
        return self.speeds[0]

    @property
    def highest(self):
        """Highest grid speed [m/s]."""
        return self.speeds[-1]

    def interpolate(self, U):
        """Gains at flow speed ``U`` [m/s] (clamped to the grid), into :attr:`current`."""
        speeds = self.speeds
        if U <= speeds[0] or len(speeds) == 1:
            self._copy(self.gains[0])
            return self.current
        if U >= speeds[-1]:
            self._copy(self.gains[-1])
            return self.current
        i = bisect_right(speeds, U) - 1
        w = (U - speeds[i]) / (speeds[i + 1] - speeds[i])
        lo, hi, out = self.gains[i], self.gains[i + 1], self.current
        for r in range(self.rows):
            lo_r, hi_r, out_r = lo[r], hi[r], out[r]
            for c in range(self.columns):
                out_r[c] = lo_r[c] + w * (hi_r[c] - lo_r[c])
        return out

    def _copy(self, matrix):
        for r in range(self.rows):
            self.current[r][:] = matrix[r]


def load_gain_table(path):
    """Read a gain table written by :func:`seavis_core.lqr_design.write_gain_table`.

    Returns
    -------
    dict
        The JSON content; ``"K"`` is a list of 3×6 matrices, ``"K_integral"`` a
        list of 3-vectors, one per entry of ``"speeds"``.
    """
    with open(path, encoding="utf-8") as handle:
        table = json.load(handle)
    if table.get("format") != TABLE_FORMAT:
        raise ValueError(f"{path}: not a {TABLE_FORMAT} gain table")
    return table


def check_speed_range(params, schedule):
    """Raise :class:`ParameterError` if the grid does not cover ``enable_speed``..``max_speed``."""
    if params.enable_speed < schedule.lowest:
        raise ParameterError("enable_speed", f"{params.enable_speed!r} m/s is below the gain table's "
                                             f"lowest speed {schedule.lowest!r} m/s")
    if params.max_speed > schedule.highest:
        raise ParameterError("max_speed", f"{params.max_speed!r} m/s is above the gain table's highest speed "
                                          f"{schedule.highest!r} m/s (grid {schedule.lowest!r}.."
                                          f"{schedule.highest!r} m/s)")


class LQRController:
    """Scheduled LQR with servo-model feedback, depth integral, saturation and conditional integration.

    Parameters
    ----------
    table : dict
        Gain table (see :func:`load_gain_table`).
    params : LQRParameters
        Run-time parameters, validated against the table's speed range.

    Attributes
    ----------
    integral : float
        ξ, the integral of the depth error [m·s].
    integrating : bool
        False while the anti-windup condition halts integration.
    command : list of float
        Last commanded deflections ``[port, stbd, tail]`` after saturation [rad].
    unsaturated : list of float
        The same before saturation [rad].
    servo_model : ServoBank
        The controller's copy of the servos; ``servo_model.angles`` is δ̂ [rad].
    """

    def __init__(self, table, params=None):
        self.params = (params or LQRParameters()).validate()
        # State, servo and integral gains side by side: one 3×10 schedule, one interpolation.
        matrices = [[list(k) + list(ks) + [ki] for k, ks, ki in zip(K, K_servo, K_i)]
                    for K, K_servo, K_i in zip(table["K"], table["K_servo"], table["K_integral"])]
        self.schedule = GainSchedule(table["speeds"], matrices)
        if self.schedule.rows != 3 or self.schedule.columns != 10:
            raise ValueError("gain table: K must be 3x6, K_servo 3x3 and K_integral 3 long")
        check_speed_range(self.params, self.schedule)
        self.servo_model = ServoBank()
        self.integral = 0.0
        self.integrating = True
        self.active = False
        self.command = [0.0, 0.0, 0.0]
        self.unsaturated = [0.0, 0.0, 0.0]
        self._x = [0.0] * 10

    def update(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref):
        """Commanded deflections for the step ``[time, time + dt)``.

        Parameters
        ----------
        time, dt : float
            Start of the step and its length [s].
        altitude, z_dot : float
            Measured height above the seabed [m] and depth rate [m/s].
        phi, theta, p, q : float
            Measured roll and pitch [rad] and body rates [rad/s].
        U : float
            Flow speed [m/s].
        altitude_ref : float
            Wanted height above the seabed [m].

        Returns
        -------
        list of float
            ``[u_port, u_stbd, u_tail]`` [rad], saturated (the :attr:`command` list).
        """
        P = self.params
        command = self.command
        servo = self.servo_model
        # The servos act on the previous command during this step (Jacobi exchange).
        servo.commands[:] = command
        delta = servo.angles
        if time < P.start_time - 1e-9 or U < P.enable_speed:
            self.active = False
            for i in range(3):
                command[i] = self.unsaturated[i] = 0.0
            servo.step(dt, time)
            return command
        self.active = True
        error = altitude_ref - altitude
        x = self._x
        x[0], x[1], x[2], x[3], x[4], x[5] = error, z_dot, phi, p, theta, q
        x[6], x[7], x[8], x[9] = delta[0], delta[1], delta[2], self.integral
        gains = self.schedule.interpolate(U)
        limit = P.flap_limit
        halt = False
        for j in range(3):
            row = gains[j]
            v = 0.0
            for c in range(10):
                v -= row[c] * x[c]
            self.unsaturated[j] = v
            if v > limit:
                command[j] = limit
                halt = halt or -row[9] * error > 0.0
            elif v < -limit:
                command[j] = -limit
                halt = halt or -row[9] * error < 0.0
            else:
                command[j] = v
        self.integrating = not halt
        if not halt:
            self.integral += error * dt
        servo.step(dt, time)
        return command


#: ICD controller connectors, shared by the LQR and PID FMUs (one replaces the other in an SSP).
CONTROLLER_INPUTS = (
    ("altitude_meas", "m", "measured height above the seabed (sonar)"),
    ("z_dot_meas", "m/s", "measured depth rate, positive down"),
    ("phi_meas", "rad", "measured roll angle, positive starboard down"),
    ("theta_meas", "rad", "measured pitch angle, positive nose up"),
    ("p_meas", "rad/s", "measured roll rate (used as phi_dot)"),
    ("q_meas", "rad/s", "measured pitch rate (used as theta_dot)"),
    ("U", "m/s", "flow speed along the body x axis (scheduling variable)"),
    ("altitude_ref", "m", "wanted height above the seabed"),
)
CONTROLLER_OUTPUTS = (
    ("u_port", "rad", "commanded port flap deflection, trailing edge up positive, saturated"),
    ("u_stbd", "rad", "commanded starboard flap deflection, trailing edge up positive, saturated"),
    ("u_tail", "rad", "commanded tail elevator deflection, trailing edge up positive, saturated"),
)
