"""Gain-scheduled PID baseline on altitude, roll and pitch (paper §V), run-time core.

Plain Python, no numpy, for the 50 Hz ``do_step``. Three decoupled PID
channels produce *acceleration demands* v = [z̈, φ̈, θ̈] (SI: m/s², rad/s²,
rad/s²); an allocation matrix T(U), derived from our model's control
effectiveness at build time (:mod:`seavis_design.pid_design`), maps them to
flap demands, and a proportional flap-angle loop on the flap angles drives
the servos. Per step of length ``dt``:

    e   = [e_z, φ, θ]          e_z = altitude_ref − altitude (= z − z_target; φ, θ references 0)
    ė   = [ż, p, q]            derivative on the measurement (p, q stand for φ̇, θ̇ at level flight)
    I_i ← 0                    when e_i changes sign (the paper's baseline: no other anti-windup)
    v_i = −(K_P,i e_i + K_I,i I_i + K_D,i ė_i),   then   I_i ← I_i + e_i dt
    v_z ← sat(v_z, ±v_max(U))  (the altitude channel alone moves no flap more than the table's share
                               and induces no steady pitch above the LQR's pitch-reference limit, 4.4°;
                               the latter binds from 2 m/s)
    u   = sat((1 + k_f)·T(U) v − k_f·δ_meas, ±flap_limit)

The flap-angle loop (gain k_f, ``flap_loop_gain``) is what lets a PID hold the
pitch at all on this servo: the servos ignore angle errors under 0.2°, which
at 5 m/s is ±0.45 rad/s² of pitch acceleration, more than any PD within the
servos' 2.3 rad/s bandwidth can hold; the loop divides the dead band and the
lag by 1 + k_f (docs/CONTROLLERS.md). δ_meas are the flap angles: by
default predicted by the controller's own copy of the servo model, or the
Hall-sensor inputs ``delta_*_meas`` (``flap_angle_source``,
:mod:`seavis_core.flap_angles`).

Gains, T and v_max are tabulated on a speed grid and interpolated linearly in
U, exactly like the LQR (:class:`seavis_core.gain_schedule.GainSchedule`).

Two tables, chosen by ``plant``: ``"physical"`` (the above, designed and tuned on the
nonlinear model) and ``"reference"`` (the reference's own structure on its linear model:
allocation T of the reference, errors in m and degrees folded into the gains, no
flap-angle loop, k_f = 0, and no demand limit; :mod:`seavis_design.pid_reference_design`).
Ablations: ``demand_limit = false`` drops the ±v_max limit; ``altitude_scale > 0``
replaces the tuned altitude scale (the altitude row's P, I, D scale by its ratio to the
table's ``altitude_scale``).
"""

import os
from typing import Any, Mapping, Optional

from .controller_parameters import PIDParameters
from .flap_angles import FlapAngleModel, control_step, flap_angle_model
from .gain_schedule import GainSchedule, check_speed_range
from .gain_tables import TablePath, read_table
from .reference_pid import TABLE_FILE as REFERENCE_TABLE_FILE
from .reference_pid import ReferencePIDController, load_reference_pid_table

#: Identifier of the table format written by :mod:`seavis_design.pid_design`.
TABLE_FORMAT = "seavis-pid-gains/2"
#: File name of the table inside an FMU's resources.
TABLE_FILE = "pid_gains.json"


#: The table for each value of the ``plant`` parameter (``controller_parameters.PID_PLANTS``), both in the PID
#: FMU's resources.
TABLE_FILES = {"physical": TABLE_FILE, "reference": "pid_gains_reference.json"}


def pid_controller(resources: TablePath, params: Optional[PIDParameters] = None) -> Any:
    """The PID core for ``params.plant`` and ``params.gains``, its table read from the folder ``resources``.

    ``gains = "tuned"``: :class:`PIDController` on the table of ``plant``; ``"reference_script"``:
    :class:`seavis_core.reference_pid.ReferencePIDController`, the reference's own PID.
    """
    params = (params or PIDParameters()).validate()
    if params.gains == "reference_script":
        return ReferencePIDController(load_reference_pid_table(os.path.join(resources, REFERENCE_TABLE_FILE)),
                                      params)
    return PIDController(load_pid_table(os.path.join(resources, TABLE_FILES[params.plant])), params)


def load_pid_table(path: TablePath) -> dict[str, Any]:
    """Read a table of :func:`seavis_design.pid_design.tune` or :func:`seavis_design.pid_reference_design.tune`."""
    return read_table(path, TABLE_FORMAT)


class PIDController:
    """Three PID channels, integrator reset on error sign change, allocation T(U), flap-angle loop, saturation.

    Parameters
    ----------
    table : dict
        Gain table (see :func:`load_pid_table`): per speed the allocation
        ``T`` (3×3, rad per m/s² or rad/s²), the gains ``P`` [1/s²], ``I``
        [1/s³], ``D`` [1/s] of the channels [altitude, roll, pitch] and the
        altitude demand limit ``demand_limit`` [m/s²]; the flap-angle loop gain
        ``flap_loop_gain`` [1].
    params : PIDParameters
        Run-time parameters, validated against the table's speed range.

    Attributes
    ----------
    integrals : list of float
        Error integrals [m·s, rad·s, rad·s].
    demand : list of float
        Last acceleration demands v [m/s², rad/s², rad/s²] (altitude after its limit).
    allocated : list of float
        Last flap demands T v [rad].
    command, unsaturated : list of float
        Last flap commands after and before saturation [rad].
    """

    def __init__(self, table: Mapping[str, Any], params: Optional[PIDParameters] = None) -> None:
        self.params = (params or PIDParameters()).validate()
        #: The controller's servo model (flap_angle_source 'model'), or None (the inputs delta_*_meas).
        self.flap_model: Optional[FlapAngleModel] = flap_angle_model(self.params.flap_angle_source)
        # One 3×6 matrix per speed: [T | (P, I, D) of the channel in that row], one interpolation;
        # the altitude demand limit rides in a 1×1 schedule.
        # altitude_scale > 0 replaces the tuned scale: the altitude row's P, I, D by the ratio (else as tabled).
        ratio = (self.params.altitude_scale / float(table["altitude_scale"]) if self.params.altitude_scale > 0.0
                 else None)
        matrices = [[list(T[i]) + ([P[i], I[i], D[i]] if ratio is None or i else
                                   [ratio * P[i], ratio * I[i], ratio * D[i]]) for i in range(3)]
                    for T, P, I, D in zip(table["T"], table["P"], table["I"], table["D"])]
        self.schedule = GainSchedule(table["speeds"], matrices)
        # A table without "demand_limit" (the reference's structure) has no limit; demand_limit = false drops it.
        limits = table.get("demand_limit") or [0.0] * len(table["speeds"])
        self.limit_schedule = GainSchedule(table["speeds"], [[[v]] for v in limits])
        self._limited = self.params.demand_limit and "demand_limit" in table
        if self.schedule.rows != 3 or self.schedule.columns != 6:
            raise ValueError("pid table: T must be 3x3 and P, I, D 3 long")
        check_speed_range(self.params, self.schedule)
        self.flap_loop_gain = float(table["flap_loop_gain"])
        self.integrals: list[float] = [0.0, 0.0, 0.0]
        self.demand: list[float] = [0.0, 0.0, 0.0]
        self.allocated: list[float] = [0.0, 0.0, 0.0]
        self.command: list[float] = [0.0, 0.0, 0.0]
        self.unsaturated: list[float] = [0.0, 0.0, 0.0]
        self._last_error: list[float] = [0.0, 0.0, 0.0]
        self.active = False

    def update(self, time: float, dt: float, altitude: float, z_dot: float, phi: float, theta: float, p: float,
               q: float, U: float, altitude_ref: float,
               delta_port: float = 0.0, delta_stbd: float = 0.0, delta_tail: float = 0.0) -> list[float]:
        """Commanded deflections ``[u_port, u_stbd, u_tail]`` [rad] for the step ``[time, time + dt)``.

        The arguments and the result as in :meth:`seavis_core.lqr.LQRController.update` (one signature
        for both cores, so that one FMU replaces the other).
        """
        return control_step(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
                            delta_port, delta_stbd, delta_tail)

    def _control(self, time: float, dt: float, altitude: float, z_dot: float, phi: float, theta: float,
                 p: float, q: float, U: float, altitude_ref: float,
                 delta_port: float, delta_stbd: float, delta_tail: float) -> list[float]:
        # The control law (update supplies the flap angles).
        P = self.params
        command = self.command
        if time < P.start_time - 1e-9 or U < P.enable_speed:
            self.active = False
            for i in range(3):
                command[i] = self.unsaturated[i] = self.demand[i] = self.allocated[i] = 0.0
            return command
        self.active = True
        gains = self.schedule.interpolate(U)
        v_max = self.limit_schedule.interpolate(U)[0][0]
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
        if self._limited:
            if demand[0] > v_max:
                demand[0] = v_max
            elif demand[0] < -v_max:
                demand[0] = -v_max
        limit = P.flap_limit
        k_f = self.flap_loop_gain
        v0, v1, v2 = demand
        measured = (delta_port, delta_stbd, delta_tail)
        for j in range(3):
            row = gains[j]
            a = row[0] * v0 + row[1] * v1 + row[2] * v2
            self.allocated[j] = a
            u = (1.0 + k_f) * a - k_f * measured[j]
            self.unsaturated[j] = u
            command[j] = limit if u > limit else (-limit if u < -limit else u)
        return command
