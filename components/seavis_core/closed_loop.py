"""Plain-Python closed loop for tests and controller tuning (no FMI).

Vehicle (:class:`~seavis_core.vehicle.VehicleModel`, RK4 at the physics rate),
three flap servos, exact sensors, a simple seabed and any controller with the
ICD controller's connectors, stepped as the co-simulation steps them:

* physics and servos every ``physics_dt`` (0.005 s, 200 Hz); the vehicle sees
  the servo angles held from the start of each physics step, like a connected
  FMU output;
* the controller every ``control_dt`` (0.02 s, 50 Hz), computing from the
  measurements at the start of its step and holding its outputs (zero-order hold);
* exchanges are Jacobi, as in the project's master (orchestrator/algorithm.py):
  a controller output computed at ``t_k`` reaches the servos one physics tick
  later, so the servos' 50 Hz duty update at ``t_k`` still sees the command of
  ``t_k − control_dt`` (one controller period of transport delay).

A controller is any object with
``update(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref) -> [u_port, u_stbd, u_tail]``
(:class:`seavis_core.lqr.LQRController`, :class:`seavis_core.pid.PIDController`).

The flaps are the project's servo model, :class:`seavis_core.servo.ServoBank`
(inner PWM loop at 50 Hz, dead zone, rate law), unless another object with its
interface (``commands`` list, ``angles`` list, ``step(dt, time)``) is given.
"""

import math
from dataclasses import dataclass

import numpy as np

from .servo import ServoBank
from .vehicle import VehicleModel, VehicleParameters


class IdealServos:
    """Flaps that follow the command at once (for comparisons); :class:`~seavis_core.servo.ServoBank` interface."""

    def __init__(self):
        self.commands = [0.0, 0.0, 0.0]
        self.angles = [0.0, 0.0, 0.0]

    def step(self, dt, time=None):
        """Set the angles to the held commands [rad]."""
        self.angles[:] = self.commands
        return self.angles


def flat_seabed(depth):
    """Seabed at constant ``depth`` [m]."""
    return lambda x: depth


def step_seabed(depth, x_step, height):
    """Seabed at ``depth`` [m] that deepens by ``height`` [m] at ``x_step`` [m] (negative: rises)."""
    return lambda x: depth + (height if x >= x_step else 0.0)


def ramp_speed(speed, ramp_time=1.0):
    """Tow speed ramped linearly from 0 to ``speed`` [m/s] over ``ramp_time`` [s]."""
    if ramp_time <= 0.0:
        return lambda t: speed
    return lambda t: speed * min(t / ramp_time, 1.0)


def step_reference(value, step_time=None, step=0.0):
    """Altitude reference ``value`` [m], plus ``step`` [m] from ``step_time`` [s] on."""
    if step_time is None:
        return lambda t: value
    return lambda t: value + (step if t >= step_time - 1e-9 else 0.0)


@dataclass
class ClosedLoopResult:
    """Time histories at the physics rate (SI units)."""

    time: np.ndarray
    x: np.ndarray
    z: np.ndarray
    altitude: np.ndarray
    altitude_ref: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    command: np.ndarray   # (n, 3) commanded deflections [rad]
    delta: np.ndarray     # (n, 3) actual deflections [rad]
    speed: np.ndarray

    @property
    def altitude_error(self):
        """altitude_ref − altitude [m] (the ICD's headline error)."""
        return self.altitude_ref - self.altitude


def simulate(controller, duration, speed=ramp_speed(5.0), seabed=flat_seabed(29.84),
             altitude_ref=step_reference(1.0), altitude0=1.0, x0=5.0, servos=None,
             physics_dt=0.005, control_dt=0.02, params=None, disturbance=None):
    """Run the closed loop for ``duration`` seconds.

    Parameters
    ----------
    controller : object
        See the module docstring.
    duration : float
        Simulated time [s].
    speed, seabed, altitude_ref : callable
        U(t) [m/s], seabed depth(x) [m], altitude reference(t) [m].
    altitude0, x0 : float
        Initial height above the seabed and along-track position [m].
    servos : object, optional
        Flap actuators with the :class:`~seavis_core.servo.ServoBank` interface;
        default a new ``ServoBank()`` (reference servo data).
    physics_dt, control_dt : float
        Physics and controller periods [s]; ``control_dt`` a multiple of ``physics_dt``.
    params : VehicleParameters, optional
        Vehicle parameters.
    disturbance : callable, optional
        ``(t) -> (F_heave, M_roll, M_pitch)`` [N, N·m, N·m].

    Returns
    -------
    ClosedLoopResult
    """
    ratio = round(control_dt / physics_dt)
    if ratio < 1 or abs(ratio * physics_dt - control_dt) > 1e-12:
        raise ValueError("control_dt must be a whole multiple of physics_dt")
    servos = servos or ServoBank()
    vehicle = VehicleModel(params or VehicleParameters(), x0=x0, depth0=seabed(x0) - altitude0)
    n = int(round(duration / physics_dt)) + 1
    rec = np.zeros((n, 14))
    command = [0.0, 0.0, 0.0]
    z_dot = 0.0
    for k in range(n):
        t = k * physics_dt
        x, z, w, phi, p, theta, q = vehicle.state
        U = speed(t)
        ref = altitude_ref(t)
        altitude = seabed(x) - z
        delta = list(servos.angles)
        forces = disturbance(t) if disturbance else (0.0, 0.0, 0.0)
        vehicle.inputs = [U, delta[0], delta[1], delta[2], *forces]
        z_dot = vehicle.derivatives(vehicle.state, vehicle.inputs)[1]
        servos.commands[:] = command  # the controller output of the previous exchange (Jacobi)
        if k % ratio == 0:
            command = list(controller.update(t, control_dt, altitude, z_dot, phi, theta, p, q, U, ref))
        rec[k] = (t, x, z, altitude, ref, phi, theta, *command, *delta, U)
        if k == n - 1:
            break
        servos.step(physics_dt, t)
        vehicle.step(physics_dt)
    return ClosedLoopResult(time=rec[:, 0], x=rec[:, 1], z=rec[:, 2], altitude=rec[:, 3],
                            altitude_ref=rec[:, 4], phi=rec[:, 5], theta=rec[:, 6],
                            command=rec[:, 7:10], delta=rec[:, 10:13], speed=rec[:, 13])


def settling_time(time, signal, final, band, start):
    """Time after ``start`` [s] from which ``|signal − final| <= band`` until the end.

    Returns ``inf`` if the signal is outside the band at the last sample.
    """
    time = np.asarray(time)
    outside = np.nonzero((np.abs(np.asarray(signal) - final) > band) & (time >= start))[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(time) - 1:
        return math.inf
    return float(time[outside[-1] + 1] - start)
