"""The SeaVis sensor suite: IMU, sonar altimeter, pressure depth, Hall flap sensors (paper §II-B, §II-C).

Every reading is ``true value + bias + σ·n`` with ``n`` a standard normal
draw, sampled once per :meth:`SensorSuite.measure` call (i.e. white noise at
the FMU's step rate, 200 Hz), with the sensor-specific effects below. The
reference gives no noise levels, so the defaults are our choice, each one
justified in :class:`SensorParameters`. All values are SI (m, m/s, m/s², rad,
rad/s).

Channels
--------
* **IMU** (Navigator board): ``phi``, ``theta`` (attitude from the board's
  attitude filter), ``p``, ``q`` (gyros) and ``a_z`` (body heave
  acceleration), each with its own bias and Gaussian noise.
* **Sonar altimeter**: range = ``seabed_depth − z`` + bias + noise. A ping
  whose range is ≥ ``sonar_max_range`` (80 m) is lost and the last valid range
  is held (what the reference did when the sonar returned max range). Until the
  first valid ping the held value is ``sonar_max_range``. No lower clipping: a
  negative range (vehicle below the modelled seabed) is reported as is.
* **Pressure depth**: ``z`` + bias + noise.
* **Depth rate** ``z_dot_meas``: the true ``z_dot`` plus Gaussian noise
  (σ ``z_dot_sigma``). This models the output of the onboard depth-rate
  estimator (pressure depth fused with the IMU heave acceleration, as a
  complementary or Kalman filter does), not a raw sensor. A finite difference
  of the noisy pressure depth would be unusable at 200 Hz (σ ≈ √2·5 mm·200 Hz
  ≈ 1.4 m/s) and any filter added to it would bring a lag that is a property
  of the estimator design, not of the sensor; the white-noise model keeps the
  reading unbiased, lag-free and exact for σ = 0.
* **Hall flap sensors** (``delta_*``): angle + Gaussian noise (analog noise,
  before the ADC), then quantised by an ``adc_bits``-bit ADC (Arduino Nano:
  10 bits) whose full scale ±``flap_range`` (±30°) maps onto codes
  0 … 2^bits − 1 *mid-tread*: code = round(angle/LSB) + 2^(bits−1), clipped to
  the code range, reading = (code − 2^(bits−1))·LSB with
  LSB = 2·flap_range/2^bits (60°/1024 ≈ 0.0586° for 10 bits). 0° reads exactly
  0°, the readable range is [−flap_range, flap_range − LSB], angles outside it
  read as the nearest end code. ``adc_bits = 0`` switches quantisation off.

Exactness and reproducibility
-----------------------------
A channel whose σ and bias are both zero returns its input unchanged
(bit-identical, including −0.0); the flap channels additionally need
``adc_bits = 0``. The noise comes from ``numpy.random.Generator(PCG64(seed))``,
drawn in blocks of :data:`NOISE_BLOCK` steps × :data:`CHANNELS` channels; the
draw for channel *i* at sample *k* is element ``[k, i]`` of that stream
whatever the other channels' σ, so changing one σ does not change another
channel's noise sequence.
"""

import math
from dataclasses import dataclass, fields
from typing import Final, Optional

import numpy as np

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .parameters import param
from .units import DEG

#: Samples drawn per noise block (one row per measurement).
NOISE_BLOCK: Final = 1024

#: Measured channels in noise-column and reading order.
CHANNELS: Final = ("altitude", "depth", "z_dot", "phi", "theta", "p", "q", "a_z",
                   "delta_port", "delta_stbd", "delta_tail")

#: Largest seed accepted (seeds travel as FMI Reals, exact up to 2**53).
MAX_SEED: Final = 2 ** 53


def validate_seed(name: str, value: float) -> int:
    """Return ``value`` as an int, or raise :class:`ParameterError` unless it is a whole number in [0, 2**53]."""
    if not (abs(value) < float("inf")) or value != int(value) or not 0 <= value <= MAX_SEED:
        raise ParameterError(name, f"must be a whole number in [0, 2**53], got {value!r}")
    return int(value)


@dataclass
class SensorParameters:
    """Noise, bias and hardware data of the sensor suite (defaults: our choice, justified per field)."""

    seed: float = param(0.0, "1", "seed of the noise generator (whole number >= 0); same seed, same noise")
    # Sonar altimeter (Blue Robotics Ping-class single-beam echosounder): ~0.5 % of range
    # resolution, i.e. about 5 mm at the 1 m survey altitude; 1 cm includes the seabed texture.
    sonar_sigma: float = param(0.01, "m", "sonar altimeter range noise standard deviation")
    sonar_bias: float = param(0.0, "m", "sonar altimeter range bias")
    sonar_max_range: float = param(80.0, "m", "sonar maximum range: a ping at or beyond it is lost, "
                                              "the last valid range is held")
    # Pressure depth (Bar30-class, 0.2 mbar = 2 mm resolution); 5 mm covers wave/flow pressure noise.
    depth_sigma: float = param(0.005, "m", "pressure depth noise standard deviation")
    depth_bias: float = param(0.0, "m", "pressure depth bias")
    # Depth-rate estimator output (pressure fused with the IMU); ~1 cm/s is typical of such filters.
    z_dot_sigma: float = param(0.01, "m/s", "depth-rate estimate noise standard deviation "
                                            "(z_dot_meas = z_dot + bias-free noise)")
    # Navigator IMU (ICM-20602-class MEMS gyro/accelerometer with an attitude filter): gyro noise
    # density ~0.004 deg/s/sqrt(Hz) -> ~0.04 deg/s in 100 Hz; 0.1 deg/s allows for vibration.
    # Filtered attitude ~0.05 deg short-term; accelerometer ~100 ug/sqrt(Hz) -> ~0.01-0.02 m/s^2.
    imu_angle_sigma: float = param(0.05 * DEG, "rad", "IMU roll and pitch noise standard deviation (0.05 deg)")
    imu_rate_sigma: float = param(0.1 * DEG, "rad/s", "IMU roll and pitch rate noise standard deviation "
                                                      "(0.1 deg/s)")
    imu_accel_sigma: float = param(0.02, "m/s2", "IMU heave acceleration noise standard deviation")
    phi_bias: float = param(0.0, "rad", "IMU roll bias")
    theta_bias: float = param(0.0, "rad", "IMU pitch bias")
    p_bias: float = param(0.0, "rad/s", "IMU roll rate bias")
    q_bias: float = param(0.0, "rad/s", "IMU pitch rate bias")
    a_z_bias: float = param(0.0, "m/s2", "IMU heave acceleration bias")
    # Hall flap sensors: analog noise of about one 10-bit LSB (0.059 deg) before the ADC.
    flap_sigma: float = param(0.05 * DEG, "rad", "Hall flap sensor analog noise standard deviation "
                                                 "(before the ADC, 0.05 deg)")
    flap_range: float = param(30.0 * DEG, "rad", "Hall sensor ADC full scale: +/- flap_range maps onto the "
                                                 "ADC codes (30 deg)")
    adc_bits: float = param(10.0, "1", "Hall sensor ADC resolution in bits (whole number 0..24; "
                                       "0 = no quantisation)")

    def validate(self) -> "SensorParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            require_finite(f.name, getattr(self, f.name))
        validate_seed("seed", self.seed)
        for name in ("sonar_sigma", "depth_sigma", "z_dot_sigma", "imu_angle_sigma", "imu_rate_sigma",
                     "imu_accel_sigma", "flap_sigma"):
            require_non_negative(name, getattr(self, name))
        require_positive("sonar_max_range", self.sonar_max_range)
        require_positive("flap_range", self.flap_range)
        bits = self.adc_bits
        if bits != int(bits) or not 0 <= bits <= 24:
            raise ParameterError("adc_bits", f"must be a whole number in 0..24, got {bits!r}")
        return self


class SensorSuite:
    """Noisy, biased, quantised measurements of the vehicle state (see module docstring).

    Parameters
    ----------
    params : SensorParameters, optional
        Sensor data (validated on construction).

    Attributes
    ----------
    readings : list of float
        The last readings, in :data:`CHANNELS` order: altitude [m], depth [m],
        z_dot [m/s], phi [rad], theta [rad], p [rad/s], q [rad/s],
        a_z [m/s^2], delta_port, delta_stbd, delta_tail [rad].
    samples : int
        Number of :meth:`measure` calls so far.
    """

    def __init__(self, params: Optional[SensorParameters] = None) -> None:
        self.params = (params or SensorParameters()).validate()
        P = self.params
        sigmas = (P.sonar_sigma, P.depth_sigma, P.z_dot_sigma, P.imu_angle_sigma, P.imu_angle_sigma,
                  P.imu_rate_sigma, P.imu_rate_sigma, P.imu_accel_sigma, P.flap_sigma, P.flap_sigma, P.flap_sigma)
        biases = (P.sonar_bias, P.depth_bias, 0.0, P.phi_bias, P.theta_bias, P.p_bias, P.q_bias, P.a_z_bias,
                  0.0, 0.0, 0.0)
        #: (column, bias, sigma) of every channel that is not exact.
        self._noisy: tuple[tuple[int, float, float], ...] = tuple(
            (i, biases[i], sigmas[i]) for i in range(len(CHANNELS)) if sigmas[i] != 0.0 or biases[i] != 0.0)
        self._rng = np.random.Generator(np.random.PCG64(validate_seed("seed", P.seed)))
        self._block: list[list[float]] = []
        self._row = NOISE_BLOCK  # forces a draw on first use
        self._max_range = P.sonar_max_range
        self._held_range = P.sonar_max_range
        bits = int(P.adc_bits)
        if bits:
            self._codes = 1 << bits
            self._mid = self._codes >> 1
            self._lsb = 2.0 * P.flap_range / self._codes
            self._inv_lsb = 1.0 / self._lsb
        else:
            self._codes = 0
            self._mid = 0
            self._lsb = 0.0  # unused (no quantisation); set so that every attribute exists
            self._inv_lsb = 0.0
        self.readings: list[float] = [0.0] * len(CHANNELS)
        self.samples = 0

    @property
    def lsb(self) -> Optional[float]:
        """Angle of one ADC code [rad] (``None`` without quantisation)."""
        return self._lsb if self._codes else None

    def quantise(self, angle: float) -> float:
        """Hall-sensor ADC reading of ``angle`` [rad] (identity when ``adc_bits`` is 0)."""
        if not self._codes:
            return angle
        code = math.floor(angle * self._inv_lsb + 0.5) + self._mid
        if code < 0:
            code = 0
        elif code >= self._codes:
            code = self._codes - 1
        return (code - self._mid) * self._lsb

    def _noise_row(self) -> list[float]:
        if self._row >= NOISE_BLOCK:
            self._block = self._rng.standard_normal((NOISE_BLOCK, len(CHANNELS))).tolist()
            self._row = 0
        row = self._block[self._row]
        self._row += 1
        return row

    def measure(self, z: float, z_dot: float, phi: float, theta: float, p: float, q: float, a_z: float,
                seabed_depth: float, delta_port: float, delta_stbd: float, delta_tail: float) -> list[float]:
        """Take one sample of every sensor from the true values (SI) and return :attr:`readings`."""
        values = self.readings
        values[0] = seabed_depth - z
        values[1] = z
        values[2] = z_dot
        values[3] = phi
        values[4] = theta
        values[5] = p
        values[6] = q
        values[7] = a_z
        values[8] = delta_port
        values[9] = delta_stbd
        values[10] = delta_tail
        if self._noisy:
            row = self._noise_row()
            for i, bias, sigma in self._noisy:
                values[i] += bias + sigma * row[i]
        # Sonar: a ping at or beyond the maximum range is lost; hold the last valid range.
        if values[0] >= self._max_range:
            values[0] = self._held_range
        else:
            self._held_range = values[0]
        if self._codes:
            values[8] = self.quantise(values[8])
            values[9] = self.quantise(values[9])
            values[10] = self.quantise(values[10])
        self.samples += 1
        return values
