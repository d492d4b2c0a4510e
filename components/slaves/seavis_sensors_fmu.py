"""Sensors FMU: IMU, sonar altimeter, pressure depth and Hall flap sensors, ICD instance ``sensors``."""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import SeaVisSlave

from seavis_core.sensors import SensorParameters, SensorSuite

INPUTS = (
    ("z", "m", "true depth of the centre of mass, positive down"),
    ("z_dot", "m/s", "true depth rate"),
    ("phi", "rad", "true roll angle, positive starboard down"),
    ("theta", "rad", "true pitch angle, positive nose up"),
    ("p", "rad/s", "true roll rate"),
    ("q", "rad/s", "true pitch rate"),
    ("a_z", "m/s2", "true body-frame heave acceleration (gravity excluded)"),
    ("seabed_depth", "m", "true seabed depth under the vehicle"),
    ("delta_port", "rad", "true port flap deflection"),
    ("delta_stbd", "rad", "true starboard flap deflection"),
    ("delta_tail", "rad", "true tail elevator deflection"),
)
#: Outputs in :data:`seavis_core.sensors.CHANNELS` order.
OUTPUTS = (
    ("altitude_meas", "m", "sonar altimeter range to the seabed (last valid range held on a lost ping)"),
    ("depth_meas", "m", "pressure depth"),
    ("z_dot_meas", "m/s", "depth-rate estimate (true rate plus estimator noise)"),
    ("phi_meas", "rad", "IMU roll angle"),
    ("theta_meas", "rad", "IMU pitch angle"),
    ("p_meas", "rad/s", "IMU roll rate"),
    ("q_meas", "rad/s", "IMU pitch rate"),
    ("a_z_meas", "m/s2", "IMU body-frame heave acceleration"),
    ("delta_port_meas", "rad", "Hall sensor port flap angle (ADC quantised)"),
    ("delta_stbd_meas", "rad", "Hall sensor starboard flap angle (ADC quantised)"),
    ("delta_tail_meas", "rad", "Hall sensor tail elevator angle (ADC quantised)"),
)


class Sensors(SeaVisSlave):
    """The SeaVis sensor suite with seeded Gaussian noise, see :mod:`seavis_core.sensors`."""

    description = ("SeaVis sensors: IMU, sonar altimeter (80 m, hold on lost ping), pressure depth, "
                   "depth-rate estimate, Hall flap sensors on a 10-bit ADC; seeded Gaussian noise")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(SensorParameters)
        for name, unit, description in INPUTS:
            self.add_input(name, unit, description)
        for name, unit, description in OUTPUTS:
            self.add_output(name, unit, description)
        self.suite = None

    def build_core(self):
        params = self.parameter_values(SensorParameters)
        self.suite = SensorSuite(params)
        self._measure()

    def _measure(self):
        (self.altitude_meas, self.depth_meas, self.z_dot_meas, self.phi_meas, self.theta_meas,
         self.p_meas, self.q_meas, self.a_z_meas, self.delta_port_meas, self.delta_stbd_meas,
         self.delta_tail_meas) = self.suite.measure(
            self.z, self.z_dot, self.phi, self.theta, self.p, self.q, self.a_z, self.seabed_depth,
            self.delta_port, self.delta_stbd, self.delta_tail)

    def do_step(self, current_time, step_size):
        self._measure()
        return True
