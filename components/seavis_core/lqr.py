"""Cascaded gain-scheduled LQR (paper §IV): inner LQR, outer altitude loop, anti-windup; run-time core.

Plain Python, no numpy: :meth:`LQRController.update` is called 50 times per
simulated second in large campaigns, so it does scalar arithmetic on
preallocated lists only. Everything it uses comes from a table written at
build time by :func:`seavis_design.lqr_design.write_gain_table` (python-control,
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
this step under the project's Jacobi exchange (orchestrator/algorithm.py).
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

import json
import math
import os
from bisect import bisect_right
from dataclasses import dataclass, fields
from typing import Any, Mapping, Optional, Sequence, Union

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .flap_angles import FlapAngleModel, check_flap_angle_source, control_step, flap_angle_model
from .parameters import param
from .units import DEG

#: Identifier of the gain-table format written by :mod:`seavis_design.lqr_design`.
TABLE_FORMAT = "seavis-lqr-gains/2"
#: File name of the gain table inside an FMU's resources.
TABLE_FILE = "lqr_gains.json"
#: The same design at the control weight r·R matched to the PID's settling time (:mod:`seavis_design.lqr_matching`).
MATCHED_TABLE_FILE = "lqr_gains_matched.json"

#: A path accepted by the table readers.
TablePath = Union[str, "os.PathLike[str]"]


@dataclass
class ControllerParameters:
    """Run-time parameters shared by the scheduled LQR and PID (SI units)."""

    start_time: float = param(1.0, "s", "controller switched on at this time (after the speed ramp); outputs 0 before")
    enable_speed: float = param(0.5, "m/s", "below this flow speed the outputs are 0 and the integrators frozen; "
                                            "> 0 and covered by the gain table where gains are interpolated in U; "
                                            "0 (act at any U) allowed with the reference's per-bin gains")
    max_speed: float = param(5.0, "m/s", "highest flow speed of the operating range; the gain table must cover it")
    flap_limit: float = param(20.0 * DEG, "rad", "saturation of every commanded flap deflection (symmetric)")
    flap_angle_source: str = param("model", None, "flap angles fed back: 'model' (the controller's own copy of "
                                                  "the servo model; ICD connectors only) or 'sensors' (the "
                                                  "inputs delta_*_meas)")

    def validate(self) -> "ControllerParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            if f.type in (bool, "bool"):
                if not isinstance(getattr(self, f.name), bool):
                    raise ParameterError(f.name, f"must be a Boolean, got {getattr(self, f.name)!r}")
            elif f.type is not str and f.type != "str":
                require_finite(f.name, getattr(self, f.name))
        require_non_negative("start_time", self.start_time)
        require_non_negative("enable_speed", self.enable_speed)  # > 0 where interpolated: check_speed_range
        require_positive("flap_limit", self.flap_limit)
        check_flap_angle_source(self.flap_angle_source)
        if self.max_speed < self.enable_speed:
            raise ParameterError("max_speed", f"must be >= enable_speed ({self.enable_speed!r} m/s), "
                                              f"got {self.max_speed!r}")
        return self


#: Values of the LQR's ``design`` parameter: the project's cascaded servo-aware LQR, or the paper's as written.
LQR_DESIGNS = ("cascaded", "paper")
#: Values of ``design_model``: whose A(U), B(U) the paper design's K(U) was computed on.
DESIGN_MODELS = ("physical", "reference")
#: Values of ``paper_gains``: the paper's text, or the per-bin tables of one of the reference's scripts.
PAPER_GAINS = ("text", "final_script", "gain_scheduling_script")
#: Values of ``control_weight``: the cascaded design's table at the paper's R, or at r·R matched to the PID.
CONTROL_WEIGHTS = ("paper", "matched_to_pid")


@dataclass
class LQRParameters(ControllerParameters):
    """Run-time parameters of the scheduled LQR (SI units); see :class:`ControllerParameters`.

    ``seabed_feedforward`` and ``flap_angle_feedback`` switch parts of the cascaded design off, for
    ablation studies (docs/CONTROLLERS.md); the paper design has neither and ignores them.
    """

    design: str = param("cascaded", None, "'cascaded' (the project's servo-aware cascaded LQR, for the physical "
                                          "plant) or 'paper' (the paper's LQR as written, seavis_core.paper_lqr)")
    design_model: str = param("physical", None, "design 'paper' only: whose A(U), B(U) K(U) was computed on, "
                                                "'physical' (our linearisation) or 'reference' (the reference's "
                                                "hand-written model)")
    paper_gains: str = param("text", None, "design 'paper' only: 'text' (the paper's printed Q and R at every "
                                           "speed, K(U) on each A(U), B(U), interpolated), 'final_script' or "
                                           "'gain_scheduling_script' (the reference's per-bin Q and R, every K "
                                           "on the rows as written at 5 or 2 m/s, piecewise constant over its "
                                           "speed bins; design_model 'reference')")
    control_weight: str = param("paper", None, "design 'cascaded' only: 'paper' (the paper's R, lqr_gains.json) or "
                                               "'matched_to_pid' (R scaled by one factor until the flat-terrain "
                                               "settling time matches the physical PID's; this project's "
                                               "addition, lqr_gains_matched.json)")
    seabed_feedforward: bool = param(True, None, "cascaded design: the outer loop adds the estimated seabed "
                                                 "rate to the depth-rate command (false: that term is 0)")
    flap_angle_feedback: bool = param(True, None, "cascaded design: the inner LQR feeds back the flap angles "
                                                  "(false: the commanded angles, the servos taken as ideal)")

    def validate(self) -> "LQRParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        super().validate()
        if self.design not in LQR_DESIGNS:
            raise ParameterError("design", f"must be one of {', '.join(map(repr, LQR_DESIGNS))}, "
                                           f"got {self.design!r}")
        if self.design_model not in DESIGN_MODELS:
            raise ParameterError("design_model", f"must be one of {', '.join(map(repr, DESIGN_MODELS))}, "
                                                 f"got {self.design_model!r}")
        if self.paper_gains not in PAPER_GAINS:
            raise ParameterError("paper_gains", f"must be one of {', '.join(map(repr, PAPER_GAINS))}, "
                                                f"got {self.paper_gains!r}")
        if self.paper_gains != "text" and (self.design != "paper" or self.design_model != "reference"):
            raise ParameterError("paper_gains", f"{self.paper_gains!r} needs design = 'paper' and design_model = "
                                                f"'reference': the reference's scripts designed on its own rows")
        if self.control_weight not in CONTROL_WEIGHTS:
            raise ParameterError("control_weight", f"must be one of {', '.join(map(repr, CONTROL_WEIGHTS))}, "
                                                   f"got {self.control_weight!r}")
        if self.control_weight != "paper" and self.design != "cascaded":
            raise ParameterError("control_weight", f"{self.control_weight!r} needs design = 'cascaded': the paper "
                                                   f"design keeps the paper's R")
        if self.design == "cascaded" and self.design_model != "physical":
            raise ParameterError("design_model", f"{self.design_model!r} needs design = 'paper': the cascaded "
                                                 f"design is computed on the physical model only")
        return self


#: Values of the PID's ``plant`` parameter: whose gain table runs (the keys of ``seavis_core.pid.TABLE_FILES``).
PID_PLANTS = ("physical", "reference")
#: Values of the PID's ``gains`` parameter: this project's tuned table, or the reference's own controller.
PID_GAINS = ("tuned", "reference_script")


@dataclass
class PIDParameters(ControllerParameters):
    """Run-time parameters of the scheduled PID (:mod:`seavis_core.pid`; SI units); see :class:`ControllerParameters`.

    ``demand_limit`` and ``altitude_scale`` change the tuned design, for ablation studies
    (docs/CONTROLLERS.md); their defaults run the table as tuned.

    Defined here, next to its base class, and imported by :mod:`seavis_core.pid`: each core
    module is compiled with mypyc as its own group, and a compiled class cannot subclass a
    class of another group.
    """

    plant: str = param("physical", None, "whose gain table runs: 'physical' (tuned on the nonlinear model, "
                                         "pid_gains.json) or 'reference' (tuned on the reference's linear "
                                         "model, the reference's structure, pid_gains_reference.json)")
    gains: str = param("tuned", None, "'tuned' (the table of plant, designed and tuned by this project) or "
                                      "'reference_script' (the reference's own per-bin gains, allocation, "
                                      "integral and derivative as its scripts ran them; plant 'reference' only; "
                                      "seavis_core.reference_pid)")
    demand_limit: bool = param(True, None, "limit the altitude channel's demand to the table's +-v_max(U) "
                                           "(false: no limit)")
    altitude_scale: float = param(0.0, "1", "> 0: this altitude scale factor replaces the tuned one (the "
                                            "altitude channel's P, I, D scale with it); <= 0: the table's")

    def validate(self) -> "PIDParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        super().validate()
        if self.plant not in PID_PLANTS:
            raise ParameterError("plant", f"must be one of {', '.join(map(repr, PID_PLANTS))}, got {self.plant!r}")
        if self.gains not in PID_GAINS:
            raise ParameterError("gains", f"must be one of {', '.join(map(repr, PID_GAINS))}, got {self.gains!r}")
        if self.gains == "reference_script" and self.plant != "reference":
            raise ParameterError("gains", "'reference_script' needs plant = 'reference': the reference's gains "
                                          "were tuned in its simulator, on the reference plant")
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

    def __init__(self, speeds: Sequence[float], gains: Sequence[Sequence[Sequence[float]]]) -> None:
        self.speeds: list[float] = [float(s) for s in speeds]
        self.gains: list[list[list[float]]] = [[[float(v) for v in row] for row in matrix] for matrix in gains]
        if len(self.speeds) < 1 or len(self.speeds) != len(self.gains):
            raise ValueError("gain table: need one gain matrix per speed and at least one speed")
        if any(b <= a for a, b in zip(self.speeds, self.speeds[1:])):
            raise ValueError("gain table: speeds must be strictly increasing")
        shape = (len(self.gains[0]), len(self.gains[0][0]))
        for matrix in self.gains:
            if len(matrix) != shape[0] or any(len(row) != shape[1] for row in matrix):
                raise ValueError("gain table: all gain matrices must have the same shape")
        self.rows, self.columns = shape
        self.current: list[list[float]] = [list(row) for row in self.gains[0]]

    @property
    def lowest(self) -> float:
        """Lowest grid speed [m/s]."""
        return self.speeds[0]

    @property
    def highest(self) -> float:
        """Highest grid speed [m/s]."""
        return self.speeds[-1]

    def interpolate(self, U: float) -> list[list[float]]:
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

    def _copy(self, matrix: list[list[float]]) -> None:
        for r in range(self.rows):
            self.current[r][:] = matrix[r]


def load_gain_table(path: TablePath) -> dict[str, Any]:
    """Read a gain table written by :func:`seavis_design.lqr_design.write_gain_table`.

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


def read_table(path: TablePath, table_format: str) -> dict[str, Any]:
    """A build-time table shipped in an FMU's resources (JSON dict), checked to be of ``table_format``."""
    with open(path, encoding="utf-8") as handle:
        table = json.load(handle)
    if table.get("format") != table_format:
        raise ValueError(f"{path}: not a {table_format} table")
    return table


def check_speed_range(params: ControllerParameters, schedule: GainSchedule) -> None:
    """Raise :class:`ParameterError` if the grid does not cover ``enable_speed``..``max_speed``.

    Only for gains interpolated in U: the reference's per-bin gains cover every U >= 0, so their
    cores do not call it and may run with ``enable_speed`` = 0 (acting at U = 0, as its scripts did).
    """
    require_positive("enable_speed", params.enable_speed)
    if params.enable_speed < schedule.lowest:
        raise ParameterError("enable_speed", f"{params.enable_speed!r} m/s is below the gain table's "
                                             f"lowest speed {schedule.lowest!r} m/s")
    if params.max_speed > schedule.highest:
        raise ParameterError("max_speed", f"{params.max_speed!r} m/s is above the gain table's highest speed "
                                          f"{schedule.highest!r} m/s (grid {schedule.lowest!r}.."
                                          f"{schedule.highest!r} m/s)")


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
    ("delta_port_meas", "rad", "measured port flap deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
    ("delta_stbd_meas", "rad", "measured starboard flap deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
    ("delta_tail_meas", "rad", "measured tail elevator deflection (Hall sensor), trailing edge up positive; "
                         "used only with flap_angle_source = 'sensors' (not an ICD connector)"),
)
CONTROLLER_OUTPUTS = (
    ("u_port", "rad", "commanded port flap deflection, trailing edge up positive, saturated"),
    ("u_stbd", "rad", "commanded starboard flap deflection, trailing edge up positive, saturated"),
    ("u_tail", "rad", "commanded tail elevator deflection, trailing edge up positive, saturated"),
)
