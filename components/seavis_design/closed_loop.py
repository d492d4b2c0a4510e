"""Plain-Python closed loop for tests and controller tuning (no FMI).

Vehicle (:class:`~seavis_core.vehicle.VehicleModel`, RK4 at the physics rate),
three flap servos, sensors, seabed/speed/reference and any controller with the
ICD controller's connectors, stepped as the project's co-simulation master
steps them (docs/MASTER.md, Jacobi exchange at every 200 Hz base tick):

* physics, servos and sensors every ``physics_dt`` (0.005 s); the vehicle sees
  the servo angles of the start of each physics step (a connected output);
* the controller every ``control_dt`` (0.02 s), computing from the inputs at
  the start of its step and holding its outputs (zero-order hold);
* a value produced in a tick reaches its consumers at the next tick. So the
  controller at ``t_k`` reads the sensor readings taken at ``t_k − physics_dt``
  (the vehicle state and flap angles of that tick), and the servos' 50 Hz duty
  update at ``t_k`` still sees the command of ``t_k − control_dt``.

Inputs come either from simple callables (``speed(t)``, ``seabed(x)``,
``altitude_ref(t)``, ``disturbance(t)``) or from an
:class:`~seavis_core.environment.EnvironmentModel` (``environment=``, which
then supplies all four, e.g. the shipped ledges course, see
:func:`ledges_environment`). Measurements are exact unless a
:class:`~seavis_core.sensors.SensorSuite` is given (``sensors=``; see
:func:`exact_sensors` for the suite at σ = 0, which still quantises the Hall
flap sensors with the 10-bit ADC). Without a sensor suite the readings are the
true values, delivered with the same one-tick delay.

A controller is any object with
``update(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, delta_port, delta_stbd, delta_tail)
-> [u_port, u_stbd, u_tail]`` (:class:`seavis_core.lqr.LQRController`,
:class:`seavis_core.pid.PIDController`): the ICD controller inputs in ICD
order followed by the measured flap angles.

The flaps are the project's servo model, :class:`seavis_core.servo.ServoBank`
(inner PWM loop at 50 Hz, dead zone, rate law), unless another object with its
interface (``commands`` list, ``angles`` list, ``step(dt, time)``) is given.
"""

import math
from dataclasses import dataclass

import numpy as np

from seavis_core.environment import EnvironmentModel, EnvironmentParameters
from seavis_core.reference_plant import ReferencePlant
from seavis_core.sensors import SensorParameters, SensorSuite
from seavis_core.servo import ServoBank
from seavis_core.vehicle import VehicleModel, VehicleParameters

#: The ledges course as the paper runs it (x0 = 5 m, 1 m altitude, 1 s ramp to 5 m/s; 21 s = the 100 m course).
LEDGES_X0 = 5.0
LEDGES_DURATION = 21.0


class IdealServos:
    """Flaps that follow the command at once (for comparisons); :class:`~seavis_core.servo.ServoBank` interface."""

    def __init__(self):
        self.commands = [0.0, 0.0, 0.0]
        self.angles = [0.0, 0.0, 0.0]

    def step(self, dt, time=None):
        """Set the angles to the held commands [rad]."""
        self.angles[:] = self.commands
        return self.angles


class ReferenceVehicle:
    """The reference's linear plant with :class:`~seavis_core.vehicle.VehicleModel`'s interface (``plant="reference"``).

    :attr:`state` is ``[x, z, w, phi, p, theta, q]`` (SI, read after each step), :attr:`inputs`
    ``[U, δ_port, δ_stbd, δ_tail, F_heave, M_roll, M_pitch]``; :meth:`disturbance_forces` turns
    accelerations into the forces the plant divides by its inertias again.
    """

    def __init__(self, x0=0.0, depth0=0.0, angular_rows="as written"):
        self.plant = ReferencePlant(x0, depth0, angular_rows=angular_rows)
        self.inputs = [0.0] * 7
        self._read()

    def _read(self):
        out = self.plant.outputs()
        self.state = [out["x"], out["z"], out["w"], out["phi"], out["p"], out["theta"], out["q"]]
        self._z_dot, self._a_z = out["z_dot"], out["a_z"]

    def _take_inputs(self):
        U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch = self.inputs
        self.plant.set_inputs(U, d_port, d_stbd, d_tail, (F_heave, M_roll, M_pitch))

    def disturbance_forces(self, F_heave, M_roll, M_pitch, a_heave, alpha_roll, alpha_pitch):
        """``(F_heave, M_roll, M_pitch)`` [N, N·m] equivalent to forces plus accelerations on this plant."""
        heave, roll, pitch = self.plant.inertia
        return F_heave + heave * a_heave, M_roll + roll * alpha_roll, M_pitch + pitch * alpha_pitch

    def step(self, dt):
        """Advance by ``dt`` [s] with the held :attr:`inputs`."""
        self._take_inputs()
        self.plant.step(dt)
        self._read()
        return self.state

    def outputs(self):
        """``(z_dot, a_z)`` [m/s, m/s²] at the current state and inputs."""
        self._take_inputs()
        self._read()
        return self._z_dot, self._a_z


#: Plants :func:`simulate` can run: the nonlinear vehicle, or the reference's linear model with its angular
#: rows as written or as the reference simulated them (seavis_core.reference_plant, ``angular_rows``).
PLANTS = ("physical", "reference", "reference_as_simulated")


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


def ledges_environment(**overrides):
    """The environment core on the shipped ledges course (1 s ramp to 5 m/s, 1 m reference), ``overrides`` applied."""
    return EnvironmentModel(EnvironmentParameters(**{"profile": "ledges", **overrides}))


def exact_sensors(**overrides):
    """The sensor suite with every σ and bias 0 (exact readings; flap angles still 10-bit quantised)."""
    zero = {name: 0.0 for name in ("sonar_sigma", "depth_sigma", "z_dot_sigma", "imu_angle_sigma",
                                   "imu_rate_sigma", "imu_accel_sigma", "flap_sigma")}
    return SensorSuite(SensorParameters(**{**zero, **overrides}))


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
    seabed: np.ndarray

    @property
    def altitude_error(self):
        """altitude_ref − altitude [m] (the ICD's headline error)."""
        return self.altitude_ref - self.altitude

    def window(self, x_start=-math.inf, x_end=math.inf, t_start=0.0):
        """Boolean mask of the samples with ``x_start <= x < x_end`` and ``time >= t_start``."""
        return (self.x >= x_start) & (self.x < x_end) & (self.time >= t_start)


def simulate(controller, duration, speed=ramp_speed(5.0), seabed=flat_seabed(29.84),
             altitude_ref=step_reference(1.0), altitude0=1.0, x0=5.0, servos=None,
             physics_dt=0.005, control_dt=0.02, params=None, disturbance=None,
             environment=None, sensors=None, plant="physical"):
    """Run the closed loop for ``duration`` seconds.

    Parameters
    ----------
    controller : object
        See the module docstring.
    duration : float
        Simulated time [s].
    speed, seabed, altitude_ref : callable
        U(t) [m/s], seabed depth(x) [m], altitude reference(t) [m]; ignored when
        ``environment`` is given.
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
        ``(t) -> (F_heave, M_roll, M_pitch)`` [N, N·m, N·m]; ignored when
        ``environment`` is given.
    environment : EnvironmentModel, optional
        Supplies speed, seabed, altitude reference and disturbances (``disturbance(t, x)``).
    sensors : SensorSuite, optional
        Measures the vehicle and flaps every physics tick; default exact readings.
    plant : str
        ``"physical"`` (:class:`~seavis_core.vehicle.VehicleModel` with ``params``), ``"reference"``
        (the reference's linear model, :class:`ReferenceVehicle`; ``params`` ignored) or
        ``"reference_as_simulated"`` (the same, its angular rows read as the reference simulated them).

    Returns
    -------
    ClosedLoopResult
    """
    ratio = round(control_dt / physics_dt)
    if ratio < 1 or abs(ratio * physics_dt - control_dt) > 1e-12:
        raise ValueError("control_dt must be a whole multiple of physics_dt")
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    depth0 = (seabed if environment is None else environment.seabed.depth)(x0) - altitude0
    if plant == "reference":
        vehicle = ReferenceVehicle(x0=x0, depth0=depth0)
    elif plant == "reference_as_simulated":
        vehicle = ReferenceVehicle(x0=x0, depth0=depth0, angular_rows="as simulated")
    else:
        vehicle = VehicleModel(params or VehicleParameters(), x0=x0, depth0=depth0)
    if environment is not None:
        speed = environment.speed
        seabed = environment.seabed.depth
        altitude_ref = environment.altitude_reference
        if environment.reading == "force":
            forces_at = environment.disturbance
        else:  # the environment's draws are accelerations (seavis_core.environment)
            def forces_at(t, x):
                return vehicle.disturbance_forces(0.0, 0.0, 0.0, *environment.disturbance(t, x))
    else:
        forces_at = (lambda t, x: disturbance(t)) if disturbance else (lambda t, x: (0.0, 0.0, 0.0))
    servos = servos or ServoBank()
    vehicle.inputs = [speed(0.0), *servos.angles, *forces_at(0.0, x0)]
    z_dot = vehicle.outputs()[0]
    n = int(round(duration / physics_dt)) + 1
    rec = np.zeros((n, 15))
    command = [0.0, 0.0, 0.0]
    readings = None  # the sensor buffer: readings of the previous tick
    for k in range(n):
        t = k * physics_dt
        x, z, w, phi, p, theta, q = vehicle.state
        U = speed(t)
        ref = altitude_ref(t)
        depth = seabed(x)
        delta = list(servos.angles)
        if readings is None:  # initialisation: the chain starts consistent
            readings = _measure(sensors, z, z_dot, phi, theta, p, q, depth, delta)
        servos.commands[:] = command  # the controller output of the previous exchange (Jacobi)
        if k % ratio == 0:
            h, zd, ph, th, pm, qm, dp, ds, dt_ = readings
            command = list(controller.update(t, control_dt, h, zd, ph, th, pm, qm, U, ref, dp, ds, dt_))
        rec[k] = (t, x, z, depth - z, ref, phi, theta, *command, *delta, U, depth)
        if k == n - 1:
            break
        readings = _measure(sensors, z, z_dot, phi, theta, p, q, depth, delta)
        vehicle.inputs = [U, delta[0], delta[1], delta[2], *forces_at(t, x)]
        servos.step(physics_dt, t)
        vehicle.step(physics_dt)
        z_dot = vehicle.outputs()[0]
    return ClosedLoopResult(time=rec[:, 0], x=rec[:, 1], z=rec[:, 2], altitude=rec[:, 3],
                            altitude_ref=rec[:, 4], phi=rec[:, 5], theta=rec[:, 6],
                            command=rec[:, 7:10], delta=rec[:, 10:13], speed=rec[:, 13], seabed=rec[:, 14])


def _measure(sensors, z, z_dot, phi, theta, p, q, depth, delta):
    """Controller inputs ``(altitude, z_dot, phi, theta, p, q, delta_port, delta_stbd, delta_tail)``."""
    if sensors is None:
        return (depth - z, z_dot, phi, theta, p, q, delta[0], delta[1], delta[2])
    r = sensors.measure(z, z_dot, phi, theta, p, q, 0.0, depth, delta[0], delta[1], delta[2])
    return (r[0], r[2], r[3], r[4], r[5], r[6], r[8], r[9], r[10])


def simulate_ledges(controller, duration=LEDGES_DURATION, sensors=None, **kwargs):
    """The ledges course as in the co-simulation: environment core, σ = 0 sensors, x0 = 5 m, 1 m altitude."""
    environment = kwargs.pop("environment", None) or ledges_environment()
    return simulate(controller, duration, environment=environment,
                    sensors=sensors if sensors is not None else exact_sensors(),
                    x0=LEDGES_X0, altitude0=environment.altitude_reference(0.0), **kwargs)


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


#: Terrain windows of the ledges course [m] (features of data/seabed_ledges.csv, see orchestrator.scenarios).
LEDGES_SEGMENTS = (
    ("flat", 5.0, 11.7),
    ("slope", 11.7, 43.1),
    ("plateau", 43.1, 69.4),
    ("ledge down", 69.4, 74.3),
    ("flat after ledge", 74.3, 110.1),
    ("ledge up", 110.1, 115.0),
    ("final flat", 115.0, math.inf),
)


def segment_metrics(result, t_start=1.0):
    """Per terrain window of :data:`LEDGES_SEGMENTS`: max |altitude error| [m], RMS [m], max |φ|, |θ| [rad]."""
    out = {}
    e = result.altitude_error
    for name, a, b in LEDGES_SEGMENTS:
        m = result.window(a, b, t_start)
        if not m.any():
            continue
        out[name] = {"max_abs_error": float(np.max(np.abs(e[m]))), "rms_error": float(np.sqrt(np.mean(e[m] ** 2))),
                     "max_abs_roll": float(np.max(np.abs(result.phi[m]))),
                     "max_abs_pitch": float(np.max(np.abs(result.theta[m]))),
                     "final_abs_error": float(abs(e[m][-1]))}
    return out
