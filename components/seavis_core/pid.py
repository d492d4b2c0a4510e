"""Gain-scheduled PID baseline on altitude, roll and pitch (paper §V), run-time core.

Plain Python, no numpy, for the 50 Hz ``do_step``. Three decoupled PID
channels produce *acceleration demands* v = [z̈, φ̈, θ̈] (SI: m/s², rad/s²,
rad/s²); an allocation matrix T(U), derived from our model's control
effectiveness at build time (:mod:`seavis_core.pid_design`), maps them to the
three flaps, u = sat(T(U) v, ±flap_limit). Per step of length ``dt``:

    e   = [e_z, φ, θ]          e_z = altitude_ref − altitude (= z − z_target; φ, θ references 0)
    ė   = [ż, p, q]            derivative on the measurement (p, q stand for φ̇, θ̇ at level flight)
    I_i ← 0                    when e_i changes sign (the paper's baseline: no other anti-windup)
    v_i = −(K_P,i e_i + K_I,i I_i + K_D,i ė_i),   then   I_i ← I_i + e_i dt

Gains and T are tabulated on a speed grid and interpolated linearly in U,
exactly like the LQR (:class:`seavis_core.lqr.GainSchedule`).
"""

import json
from dataclasses import dataclass, fields

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .lqr import GainSchedule, check_speed_range
from .parameters import param
from .units import DEG

#: Identifier of the table format written by :mod:`seavis_core.pid_design`.
TABLE_FORMAT = "seavis-pid-gains/1"
#: File name of the table inside an FMU's resources.
TABLE_FILE = "pid_gains.json"


@dataclass
class PIDParameters:
    """Run-time parameters of the scheduled PID (SI units); same meaning as the LQR's."""

    start_time: float = param(1.0, "s", "controller switched on at this time (after the speed ramp); outputs 0 before")
    enable_speed: float = param(0.5, "m/s", "below this flow speed the outputs are 0 and the integrators frozen; "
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


def load_pid_table(path):
    """Read a table written by :func:`seavis_core.pid_design.write_pid_table` (JSON dict)."""
    with open(path, encoding="utf-8") as handle:
        table = json.load(handle)
    if table.get("format") != TABLE_FORMAT:
        raise ValueError(f"{path}: not a {TABLE_FORMAT} table")
    return table


class PIDController:
    """Three PID channels, integrator reset on error sign change, allocation T(U), saturation.

    Parameters
    ----------
    table : dict
        Gain table (see :func:`load_pid_table`): per speed the allocation
        ``T`` (3×3, rad per m/s² or rad/s²) and the gains ``P`` [1/s²],
        ``I`` [1/s³], ``D`` [1/s] of the channels [altitude, roll, pitch].
    params : PIDParameters
        Run-time parameters, validated against the table's speed range.

    Attributes
    ----------
    integrals : list of float
        Error integrals [m·s, rad·s, rad·s].
    demand : list of float
        Last acceleration demands v [m/s², rad/s², rad/s²].
    command, unsaturated : list of float
        Last flap commands after and before saturation [rad].
    """

    def __init__(self, table, params=None):
        self.params = (params or PIDParameters()).validate()
        # One 3×6 matrix per speed: [T | (P, I, D) of the channel in that row], one interpolation.
        matrices = [[list(T[i]) + [P[i], I[i], D[i]] for i in range(3)]
                    for T, P, I, D in zip(table["T"], table["P"], table["I"], table["D"])]
        self.schedule = GainSchedule(table["speeds"], matrices)
        if self.schedule.rows != 3 or self.schedule.columns != 6:
            raise ValueError("pid table: T must be 3x3 and P, I, D 3 long")
        check_speed_range(self.params, self.schedule)
        self.integrals = [0.0, 0.0, 0.0]
        self.demand = [0.0, 0.0, 0.0]
        self.command = [0.0, 0.0, 0.0]
        self.unsaturated = [0.0, 0.0, 0.0]
        self._last_error = [0.0, 0.0, 0.0]
        self.active = False

    def update(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref):
        """Commanded deflections for the step ``[time, time + dt)``.

        Same arguments and return value as :meth:`seavis_core.lqr.LQRController.update`.
        """
        P = self.params
        command = self.command
        if time < P.start_time - 1e-9 or U < P.enable_speed:
            self.active = False
            for i in range(3):
                command[i] = self.unsaturated[i] = self.demand[i] = 0.0
            return command
        self.active = True
        gains = self.schedule.interpolate(U)
        errors = (altitude_ref - altitude, phi, theta)
        rates = (z_dot, p, q)
        integrals, last, demand = self.integrals, self._last_error, self.demand
        for i in range(3):
            e = errors[i]
            if e * last[i] < 0.0:  # sign change: reset (the paper's baseline)
                integrals[i] = 0.0
            row = gains[i]
            demand[i] = -(row[3] * e + row[4] * integrals[i] + row[5] * rates[i])
            integrals[i] += e * dt
            last[i] = e
        limit = P.flap_limit
        v0, v1, v2 = demand
        for j in range(3):
            row = gains[j]
            u = row[0] * v0 + row[1] * v1 + row[2] * v2
            self.unsaturated[j] = u
            command[j] = limit if u > limit else (-limit if u < -limit else u)
        return command
