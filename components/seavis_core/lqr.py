"""Cascaded gain-scheduled LQR (paper §IV): inner LQR, outer altitude loop, anti-windup; run-time core.

Plain Python, no numpy: :meth:`LQRController.update` is called 50 times per
simulated second in large campaigns, so it does scalar arithmetic on
preallocated lists only. Everything it uses comes from a table written at
build time by :func:`seavis_design.lqr_design.gain_table` (python-control,
discrete LQR with the paper's Q and R, loop-shaped outer PI); nothing here
solves a Riccati equation. The design and its evidence: docs/CONTROLLERS.md.

Per step of length ``dt`` (zero-order hold, outputs held), with all gains
interpolated linearly in U and clamped to the grid:

**Outer loop** (altitude, "depth reference tracking")::

    e    = altitude_ref − altitude                  (= z − z_target: positive when too deep)
    ṡ̂    = seabed-rate estimate: d/dt of (altitude + ∫ż dt), two first-order stages (seabed_filter_time)
    ż_c  = sat(ṡ̂ − k_p e − k_i ξ, ±ż_max)           ξ = ∫e dt (anti-windup below)
    ż_r  = prefilter(ż_c): critically damped second order (prefilter_bandwidth ω_r; semi-implicit Euler),
           its rate ρ limited to ±ż̈_max:  ρ ← ρ + dt (ω_r² (ż_c − ż_r) − 2 ω_r ρ),  ż_r ← ż_r + dt ρ

ż_max = θ_max U/|n_θ| is the depth rate flown at the pitch-reference limit
θ_max; ż̈_max keeps the pitch and flap references within their rate limits.

**Reference** (the cheapest steady flight at depth rate ż_r, i.e. flight-path angle ż_r/U)::

    θ_r = n_θ ż_r/U,   θ̇_r = n_θ ρ/U,   u_r = n_u ż_r/U,   u_ff = n_u (ż_r + (τ_s + dt) ρ)/U   (servo lead)

**Inner loop** (the LQR on the deviation from the reference)::

    x̃ = [ζ, ż − ż_r, φ, p, θ − θ_r, q − θ̇_r]        ζ = ∫(ż − ż_r) dt = z − z_r
    v = u_ff − K(U) x̃ − K_δ(U) (δ_meas − u_r) − K_d(U) (u_prev − u_ff,prev),   u = sat(v, ±flap_limit)

δ_meas are the flap angles: by default predicted by the controller's own copy
of the servo model, or the Hall-sensor readings ``delta_*_meas``
(``flap_angle_source``, :mod:`seavis_core.flap_angles`); u_prev
the controller's previous (saturated) command, which the servos act on during
this step under the project's Jacobi exchange (orchestrator/algorithm/reference.py).
The body rates p, q stand for φ̇, θ̇ (exact at level flight, where the model
is linearised). The controller has no absolute depth: it regulates altitude,
and z − z_r is integrated from the measured depth rate.

Anti-windup (paper §IV-C), for each integrator: integration halts while an
actuator saturates and the error drives that actuator's integral action
further into the limit; it resumes as soon as the error changes sign or the
actuator is back inside its limits. For ξ the actuators are the depth-rate
reference (its limit ±ż_max and its rate limit; action −k_i e) and the flaps
(action n_u[j]·(−k_i e));
for ζ the flaps (action −K[j, z]·(ż − ż_r)).

Ablations (parameters, default true = the design above): ``seabed_feedforward = false``
sets ṡ̂ to 0 in ż_c (the estimate is still computed); ``flap_angle_feedback = false``
replaces δ_meas by u_prev, the commands the servos act on (the servos taken as ideal), so no
flap angle is read. This module is the ``design = "cascaded"`` of the LQR FMU; the paper's
LQR as written is :mod:`seavis_core.paper_lqr` (:mod:`seavis_core.lqr_designs` chooses).
"""

import math
from typing import Any, Mapping, Optional

from .controller_parameters import LQRParameters
from .errors import ParameterError
from .flap_angles import FlapAngleModel, control_step, flap_angle_model
from .gain_schedule import GainSchedule, check_speed_range
from .gain_tables import TablePath, read_table

#: Identifier of the gain-table format written by :mod:`seavis_design.lqr_design`.
TABLE_FORMAT = "seavis-lqr-gains/2"
#: File name of the gain table inside an FMU's resources.
TABLE_FILE = "lqr_gains.json"
#: The same design at the control weight r·R matched to the PID's settling time (:mod:`seavis_design.lqr_matching`).
MATCHED_TABLE_FILE = "lqr_gains_matched.json"


def load_gain_table(path: TablePath) -> dict[str, Any]:
    """Read a gain table of :func:`seavis_design.lqr_design.gain_table` (:mod:`seavis_design.gain_tables` writes it).

    Returns
    -------
    dict
        The JSON content: per entry of ``"speeds"`` the inner gains ``"K"`` (3×6),
        ``"K_servo"``, ``"K_delay"`` (3×3), the reference map ``"n_theta"``,
        ``"n_u"`` (3; per flight-path angle ż/U), the outer gains ``"k_p"``,
        ``"k_i"`` and ``"pitch_rate_limit"``; the constants ``"pitch_reference_limit"``,
        ``"flap_reference_rate"``, ``"servo_time_constant"``, ``"prefilter_bandwidth"``,
        ``"seabed_filter_time"``.
    """
    return read_table(path, TABLE_FORMAT)



class LQRController:
    """Cascaded LQR: outer altitude PI with terrain feedforward, reference shaping, inner LQR, anti-windup.

    Parameters
    ----------
    table : dict
        Gain table (see :func:`load_gain_table`).
    params : LQRParameters
        Run-time parameters, validated against the table's speed range.

    Attributes
    ----------
    integral : float
        ξ, the integral of the altitude error e [m·s] (outer loop).
    tracking_integral : float
        ζ = ∫(ż − ż_r) dt = z − z_r [m], the LQR's depth-error state.
    integrating, tracking_integrating : bool
        False while the anti-windup condition halts ξ, ζ.
    seabed_rate : float
        ṡ̂, the estimated rate of the seabed depth under the vehicle [m/s].
    z_dot_command, z_dot_reference, pitch_reference : float
        ż_c (limited) and ż_r [m/s], θ_r [rad] of the last step.
    command : list of float
        Last commanded deflections ``[port, stbd, tail]`` after saturation [rad].
    unsaturated : list of float
        The same before saturation [rad].
    """

    def __init__(self, table: Mapping[str, Any], params: Optional[LQRParameters] = None) -> None:
        self.params = (params or LQRParameters()).validate()
        if self.params.design != "cascaded":
            raise ParameterError("design", f"LQRController is the cascaded design, got {self.params.design!r}")
        #: The controller's servo model (flap_angle_source 'model'), or None (the inputs delta_*_meas).
        self.flap_model: Optional[FlapAngleModel] = flap_angle_model(self.params.flap_angle_source)
        # Inner gains per flap: K (6) | K_servo (3) | K_delay (3) | n_u (1): one 3×13 schedule.
        inner = [[list(k) + list(ks) + list(kd) + [nu] for k, ks, kd, nu in zip(K, K_s, K_d, n_u)]
                 for K, K_s, K_d, n_u in zip(table["K"], table["K_servo"], table["K_delay"], table["n_u"])]
        outer = [[[n, kp, ki, qmax, max(abs(v) for v in n_u)]] for n, kp, ki, qmax, n_u in
                 zip(table["n_theta"], table["k_p"], table["k_i"], table["pitch_rate_limit"], table["n_u"])]
        self.schedule = GainSchedule(table["speeds"], inner)
        self.outer_schedule = GainSchedule(table["speeds"], outer)
        if self.schedule.rows != 3 or self.schedule.columns != 13 or self.outer_schedule.columns != 5:
            raise ValueError("gain table: K must be 3x6, K_servo and K_delay 3x3, n_u 3 long, and n_theta, "
                             "k_p, k_i, pitch_rate_limit one number per speed")
        check_speed_range(self.params, self.schedule)
        self.servo_time_constant = float(table["servo_time_constant"])
        self.pitch_reference_limit = float(table["pitch_reference_limit"])
        self.flap_reference_rate = float(table["flap_reference_rate"])
        self.prefilter_bandwidth = float(table["prefilter_bandwidth"])
        self.seabed_filter_time = float(table["seabed_filter_time"])
        self._coefficients_dt: Optional[float] = None  # the dt of _seabed_a, _seabed_lag, _lead (none yet)
        self._seabed_a = self._seabed_lag = self._lead = 0.0
        self.integral = 0.0
        self.tracking_integral = 0.0
        self.integrating = True
        self.tracking_integrating = True
        self.active = False
        self.seabed_rate = 0.0
        self.z_dot_command = 0.0
        self.z_dot_reference = 0.0
        self.z_dot_reference_rate = 0.0
        self.pitch_reference = 0.0
        self.command: list[float] = [0.0, 0.0, 0.0]
        self.unsaturated: list[float] = [0.0, 0.0, 0.0]
        self._feedforward = [0.0, 0.0, 0.0]
        self._previous_feedforward = [0.0, 0.0, 0.0]
        self._reference = [0.0, 0.0, 0.0]
        self._x = [0.0] * 6
        self._depth = 0.0     # ∫ż dt since the start [m] (relative depth for the seabed estimate)
        self._stage1 = self._stage2 = 0.0
        self._restart = True  # (re)initialise the filters on the next active step

    def _coefficients(self, dt: float) -> tuple[float, float, float]:
        if dt != self._coefficients_dt:
            a = math.exp(-dt / self.seabed_filter_time)
            self._seabed_a = a
            self._seabed_lag = dt * a / (1.0 - a)   # lag of one discrete stage for a ramp
            self._lead = self.servo_time_constant + dt
            self._coefficients_dt = dt
        return self._seabed_a, self._seabed_lag, self._lead

    def update(self, time: float, dt: float, altitude: float, z_dot: float, phi: float, theta: float, p: float,
               q: float, U: float, altitude_ref: float,
               delta_port: float = 0.0, delta_stbd: float = 0.0, delta_tail: float = 0.0) -> list[float]:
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
        delta_port, delta_stbd, delta_tail : float, optional
            Measured flap angles [rad] (Hall sensors); used only with
            ``flap_angle_source = "sensors"``.

        Returns
        -------
        list of float
            ``[u_port, u_stbd, u_tail]`` [rad], saturated (the :attr:`command` list).
        """
        return control_step(self, time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref,
                            delta_port, delta_stbd, delta_tail)

    def _control(self, time: float, dt: float, altitude: float, z_dot: float, phi: float, theta: float,
                 p: float, q: float, U: float, altitude_ref: float,
                 delta_port: float, delta_stbd: float, delta_tail: float) -> list[float]:
        # The control law (update supplies the flap angles).
        P = self.params
        command = self.command
        depth = self._depth
        self._depth = depth + z_dot * dt
        if time < P.start_time - 1e-9 or U < P.enable_speed:
            self.active = False
            self._restart = True
            for i in range(3):
                command[i] = self.unsaturated[i] = 0.0
            return command
        self.active = True
        a_s, lag, lead = self._coefficients(dt)
        seabed = altitude + depth
        if self._restart:
            self._restart = False
            self._stage1 = self._stage2 = seabed
            self.z_dot_reference = self.z_dot_reference_rate = 0.0
            for i in range(3):
                self._previous_feedforward[i] = 0.0
        # Seabed-rate estimate (terrain feedforward).
        self._stage1 = a_s * self._stage1 + (1.0 - a_s) * seabed
        self._stage2 = a_s * self._stage2 + (1.0 - a_s) * self._stage1
        seabed_rate = (self._stage1 - self._stage2) / lag
        self.seabed_rate = seabed_rate
        if not P.seabed_feedforward:  # ablation: the estimate is kept for inspection, not used
            seabed_rate = 0.0
        # Outer loop: depth-rate command, limited.
        n_theta, k_p, k_i, pitch_rate_max, n_u_max = self.outer_schedule.interpolate(U)[0]
        inv_U = 1.0 / U
        N_theta = n_theta * inv_U  # pitch per depth rate [rad/(m/s)]
        z_dot_max = self.pitch_reference_limit / abs(N_theta)
        z_ddot_max = pitch_rate_max / abs(N_theta)
        if n_u_max > 0.0 and self.flap_reference_rate * U < z_ddot_max * n_u_max:
            z_ddot_max = self.flap_reference_rate * U / n_u_max
        error = altitude_ref - altitude
        raw = seabed_rate - k_p * error - k_i * self.integral
        z_dot_c = z_dot_max if raw > z_dot_max else (-z_dot_max if raw < -z_dot_max else raw)
        self.z_dot_command = z_dot_c
        # Reference prefilter: critically damped second order, its rate limited to ±ż̈_max.
        s_old, rate = self.z_dot_reference, self.z_dot_reference_rate
        w = self.prefilter_bandwidth
        rate = rate + dt * (w * w * (z_dot_c - s_old) - 2.0 * w * rate)
        slewing = 0  # +1 / −1 while the reference is rate limited upwards / downwards
        if rate > z_ddot_max:
            rate, slewing = z_ddot_max, 1
        elif rate < -z_ddot_max:
            rate, slewing = -z_ddot_max, -1
        s = s_old + dt * rate
        self.z_dot_reference = s
        self.z_dot_reference_rate = rate
        theta_r = N_theta * s
        self.pitch_reference = theta_r
        # Inner loop: the LQR on the deviation from the reference.
        gains = self.schedule.interpolate(U)
        u_r, u_ff, u_ff_old = self._reference, self._feedforward, self._previous_feedforward
        for j in range(3):
            n_u = gains[j][12] * inv_U
            u_r[j] = n_u * s
            u_ff[j] = n_u * (s + lead * rate)
        x = self._x
        x[0], x[1], x[2], x[3], x[4], x[5] = (self.tracking_integral, z_dot - s, phi, p, theta - theta_r,
                                              q - N_theta * rate)
        if not P.flap_angle_feedback:  # ablation: the previous commands stand for the flap angles
            delta_port, delta_stbd, delta_tail = command
        d0, d1, d2 = delta_port - u_r[0], delta_stbd - u_r[1], delta_tail - u_r[2]
        c0, c1, c2 = command[0] - u_ff_old[0], command[1] - u_ff_old[1], command[2] - u_ff_old[2]
        limit = P.flap_limit
        action = -k_i * error  # direction in which ξ drives ż_c
        halt_outer = ((raw > z_dot_max or slewing > 0) and action > 0.0) or \
                     ((raw < -z_dot_max or slewing < 0) and action < 0.0)
        tracking_error = z_dot - s
        halt_inner = False
        for j in range(3):
            row = gains[j]
            v = (u_ff[j] - row[0] * x[0] - row[1] * x[1] - row[2] * x[2] - row[3] * x[3] - row[4] * x[4]
                 - row[5] * x[5] - row[6] * d0 - row[7] * d1 - row[8] * d2 - row[9] * c0 - row[10] * c1
                 - row[11] * c2)
            self.unsaturated[j] = v
            if v > limit or v < -limit:
                high = v > limit
                command[j] = limit if high else -limit
                outer_push = row[12] * action
                inner_push = -row[0] * tracking_error
                if (outer_push > 0.0) if high else (outer_push < 0.0):
                    halt_outer = True
                if (inner_push > 0.0) if high else (inner_push < 0.0):
                    halt_inner = True
            else:
                command[j] = v
        self.integrating = not halt_outer
        self.tracking_integrating = not halt_inner
        if not halt_outer:
            self.integral += error * dt
        if not halt_inner:
            self.tracking_integral += tracking_error * dt
        u_ff_old[:] = u_ff
        return command
