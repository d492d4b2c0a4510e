"""Flap servo actuators with an inner PWM loop and a static-friction dead zone (paper §III-B).

Each of the three flaps (port, starboard, tail) is driven by a DC servo whose
firmware closes an inner proportional loop on the Hall-sensor angle. The
numbers were measured on the hardware (shared/reference/README.md, "Servo
actuators"); the reference states them in degrees, so they are converted once
here with :data:`~seavis_core.units.DEG` and everything below is SI (rad, rad/s,
s) with duty cycles in percent.

One flap, in the order the model applies it:

1. **Command saturation.** The commanded deflection is clipped to
   ±``command_limit`` (README: "flap limit ±20 deg, commanded deflection
   saturation").
2. **Inner loop, sampled at 1/``duty_update_period`` (50 Hz).** At each update
   instant the raw duty is ``duty_gain × (command − angle)`` (20 %/deg), zero
   when ``|command − angle| < error_deadband`` (0.2°), clipped to
   ±``duty_limit`` (100 %). The duty is then held until the next update
   instant (zero-order hold), however many integration steps fall in between.
3. **Dead-zone compensation (remap).** A non-zero raw duty ``d`` is remapped
   from ``[remap_duty_min, duty_limit]`` = [4, 100] % linearly onto
   ``[dead_zone_duty, duty_limit]`` = [17, 100] %, sign preserved::

       |d'| = dead_zone_duty + (|d| − remap_duty_min)
              · (duty_limit − dead_zone_duty) / (duty_limit − remap_duty_min)

   A non-zero raw duty with ``|d| < remap_duty_min`` is raised to
   ``remap_duty_min`` first, i.e. it becomes ±``dead_zone_duty`` (the remapped
   duty is therefore always ≥ 17 % in magnitude when it is non-zero). With
   the default gain and error dead band that case cannot occur: the smallest
   non-zero raw duty is 20 %/deg × 0.2° = 4 %, exactly ``remap_duty_min``.
   A zero raw duty stays zero.
4. **Motor.** The flap rate is ``sign(d') · (rate_per_duty·|d'| − rate_offset)``
   (0.135 deg/s per % − 1.5147 deg/s: 0.78 deg/s at 17 %, 11.985 ≈ 12 deg/s at
   100 %). Below ``dead_zone_duty`` the static friction is not overcome and
   the rate is zero (the remap above guarantees this only happens for zero
   duty); the rate is never of the opposite sign to the duty.
5. **Angle.** The angle integrates the rate and is clamped to
   ±``travel_limit`` (mechanical end stops). The README gives only the ±20°
   command saturation; the mechanical travel is not stated, so it defaults to
   the same ±20° and only binds if the flap overshoots a saturated command.

The rate is constant between duty updates, so the integration is exact for any
integration step: :meth:`ServoBank.step` splits a communication step at the
duty-update instants that fall inside it. The *k*-th update instant is
``t_first + k·duty_update_period`` (an integer counter times the period, never
an accumulated sum), where ``t_first`` is the start time of the first step, and
an instant within :data:`TIME_TOLERANCE` × period of a step's end belongs to
the next step. With the 200 Hz base step (0.005 s) the duty therefore changes
exactly every 4th step; a step that is a multiple of the period (e.g. 0.04 s)
performs all of its updates inside the step; any other step size also works
(updates happen at the right instants, inside steps).

The ``pwm_*`` output of the FMU is the *applied* duty d' (after the remap), the
signal the motor actually receives; it is 0 when the flap is holding.
"""

from dataclasses import dataclass, fields

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .parameters import param
from .units import DEG

#: Fraction of ``duty_update_period`` under which an update instant counts as
#: coinciding with a step boundary (absorbs float rounding of master times).
TIME_TOLERANCE = 1e-6

#: Flap names, in the order of the :class:`ServoBank` channels.
FLAP_NAMES = ("port", "stbd", "tail")


@dataclass
class ServoParameters:
    """Servo data of one flap (defaults: shared/reference/README.md, "Servo actuators").

    The reference's numbers in degrees are stored here converted to SI
    (rad, rad/s); duty cycles are in percent.
    """

    duty_gain: float = param(20.0 / DEG, "%/rad",
                             "inner-loop gain: PWM duty per angle error (20 %/deg)")
    error_deadband: float = param(0.2 * DEG, "rad",
                                  "angle errors smaller than this give zero duty (0.2 deg)")
    duty_limit: float = param(100.0, "%", "duty saturation, |duty| <= duty_limit (<= 100 %)")
    duty_update_period: float = param(0.02, "s", "inner-loop sample period; the duty is held in between (50 Hz)")
    remap_duty_min: float = param(4.0, "%",
                                  "lower end of the raw duty range [remap_duty_min, duty_limit] that is "
                                  "remapped onto [dead_zone_duty, duty_limit]")
    dead_zone_duty: float = param(17.0, "%",
                                  "static-friction breakaway duty: below it the flap does not move; "
                                  "non-zero duty is remapped to at least this")
    rate_per_duty: float = param(0.135 * DEG, "rad/(s.%)", "flap rate slope per % duty (0.135 deg/s per %)")
    rate_offset: float = param(1.5147 * DEG, "rad/s",
                               "offset of the rate law: rate = rate_per_duty*|duty| - rate_offset (1.5147 deg/s)")
    command_limit: float = param(20.0 * DEG, "rad", "commanded deflection saturation, +/- (20 deg)")
    travel_limit: float = param(20.0 * DEG, "rad", "mechanical travel limit of the flap angle, +/- (20 deg)")

    def validate(self):
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            require_finite(f.name, getattr(self, f.name))
        for name in ("duty_gain", "duty_limit", "duty_update_period", "command_limit", "travel_limit"):
            require_positive(name, getattr(self, name))
        for name in ("error_deadband", "remap_duty_min", "dead_zone_duty", "rate_per_duty", "rate_offset"):
            require_non_negative(name, getattr(self, name))
        if self.duty_limit > 100.0:
            raise ParameterError("duty_limit", f"a duty cycle cannot exceed 100 %, got {self.duty_limit!r}")
        if self.remap_duty_min >= self.duty_limit:
            raise ParameterError("remap_duty_min",
                                 f"must be < duty_limit ({self.duty_limit!r} %), got {self.remap_duty_min!r}")
        if self.dead_zone_duty >= self.duty_limit:
            raise ParameterError("dead_zone_duty",
                                 f"must be < duty_limit ({self.duty_limit!r} %), got {self.dead_zone_duty!r}")
        if self.rate_per_duty * self.duty_limit <= self.rate_offset:
            raise ParameterError("rate_per_duty", "rate_per_duty*duty_limit - rate_offset must be > 0, "
                                                  "otherwise the flap can never move")
        return self


class ServoBank:
    """A set of identical flap servos sharing one inner-loop clock.

    Parameters
    ----------
    params : ServoParameters, optional
        Servo data (validated on construction); defaults from the reference.
    channels : int
        Number of flaps (3: port, starboard, tail).
    angle0 : float
        Initial deflection of every flap [rad] (clamped to the travel limit).

    Attributes
    ----------
    commands : list of float
        Commanded deflection per flap [rad], held during a step (set by the caller).
    angles : list of float
        Actual deflection per flap [rad].
    duties : list of float
        Applied (remapped) signed duty per flap [%], held between updates.
    time : float or None
        End time of the last step [s] (``None`` before the first step).
    updates : int
        Number of duty updates performed so far.
    """

    def __init__(self, params=None, channels=3, angle0=0.0):
        self.params = (params or ServoParameters()).validate()
        P = self.params
        # Precomputed constants, so that the per-step code is scalar arithmetic only.
        self._gain = P.duty_gain
        self._deadband = P.error_deadband
        self._duty_limit = P.duty_limit
        self._period = P.duty_update_period
        self._tolerance = TIME_TOLERANCE * P.duty_update_period
        self._remap_in = P.remap_duty_min
        self._remap_out = P.dead_zone_duty
        self._remap_slope = (P.duty_limit - P.dead_zone_duty) / (P.duty_limit - P.remap_duty_min)
        self._rate_slope = P.rate_per_duty
        self._rate_offset = P.rate_offset
        self._command_limit = P.command_limit
        self._travel = P.travel_limit
        angle0 = min(self._travel, max(-self._travel, float(angle0)))
        self.channels = int(channels)
        self.commands = [0.0] * self.channels
        self.angles = [angle0] * self.channels
        self.duties = [0.0] * self.channels
        self._rates = [0.0] * self.channels
        self.time = None
        self.updates = 0
        self._t_first = 0.0

    # -- the static maps (also used by the tests) ----------------------------
    def raw_duty(self, error):
        """Inner-loop duty [%] for an angle ``error`` = command − angle [rad], before the remap."""
        if -self._deadband < error < self._deadband:
            return 0.0
        duty = self._gain * error
        if duty > self._duty_limit:
            return self._duty_limit
        if duty < -self._duty_limit:
            return -self._duty_limit
        return duty

    def remap(self, duty):
        """Dead-zone compensation: non-zero ``duty`` [%] → applied duty with |d'| ≥ ``dead_zone_duty``."""
        if duty == 0.0:
            return 0.0
        magnitude = duty if duty > 0.0 else -duty
        if magnitude < self._remap_in:
            magnitude = self._remap_in
        mapped = self._remap_out + (magnitude - self._remap_in) * self._remap_slope
        if mapped > self._duty_limit:
            mapped = self._duty_limit
        return mapped if duty > 0.0 else -mapped

    def rate(self, duty):
        """Flap rate [rad/s] produced by an applied ``duty`` [%] (zero below the dead zone)."""
        magnitude = duty if duty > 0.0 else -duty
        if magnitude < self._remap_out:
            return 0.0
        speed = self._rate_slope * magnitude - self._rate_offset
        if speed <= 0.0:
            return 0.0
        return speed if duty > 0.0 else -speed

    def saturate_command(self, command):
        """Commanded deflection clipped to ±``command_limit`` [rad]."""
        limit = self._command_limit
        return limit if command > limit else (-limit if command < -limit else command)

    # -- time stepping -------------------------------------------------------
    def _update_duties(self):
        for i in range(self.channels):
            command = self.saturate_command(self.commands[i])
            duty = self.remap(self.raw_duty(command - self.angles[i]))
            self.duties[i] = duty
            self._rates[i] = self.rate(duty)
        self.updates += 1

    def _advance(self, dt):
        if dt <= 0.0:
            return
        travel = self._travel
        angles, rates = self.angles, self._rates
        for i in range(self.channels):
            rate = rates[i]
            if rate != 0.0:
                angle = angles[i] + rate * dt
                angles[i] = travel if angle > travel else (-travel if angle < -travel else angle)

    def step(self, dt, time=None):
        """Advance all flaps over one communication step, commands held.

        Parameters
        ----------
        dt : float
            Step size [s] (> 0).
        time : float, optional
            Start time of the step [s], as given by the master. Defaults to
            the end of the previous step (0 for the first step).

        Returns
        -------
        list of float
            The actual deflections [rad] at the end of the step.
        """
        if time is None:
            time = 0.0 if self.time is None else self.time
        if self.time is None:
            self._t_first = time
        end = time + dt
        cursor = time
        period, t_first = self._period, self._t_first
        # Update instant k = t_first + k*period lies in this step if it is before the step's end.
        instant = t_first + self.updates * period
        while instant < end - self._tolerance:
            self._advance(instant - cursor)
            if instant > cursor:
                cursor = instant
            self._update_duties()
            instant = t_first + self.updates * period
        self._advance(end - cursor)
        self.time = end
        return self.angles
