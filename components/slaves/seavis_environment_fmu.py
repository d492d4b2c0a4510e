"""Environment FMU: seabed profile, tow speed, altitude reference, disturbances, ICD instance ``environment``."""

import os

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import SeaVisSlave

from seavis_core.environment import EnvironmentModel, EnvironmentParameters

OUTPUTS = (
    ("U", "m/s", "flow speed along the body x axis (tow speed)"),
    ("seabed_depth", "m", "seabed depth under the vehicle's x, positive down"),
    ("altitude_ref", "m", "wanted height above the seabed"),
    ("F_heave", "N", "disturbance heave force, positive down"),
    ("M_roll", "N.m", "disturbance roll moment, positive starboard down"),
    ("M_pitch", "N.m", "disturbance pitch moment, positive nose up"),
    ("a_heave", "m/s2", "disturbance heave acceleration, positive down (disturbance_reading = 'acceleration')"),
    ("alpha_roll", "rad/s2", "disturbance roll angular acceleration, positive starboard down"),
    ("alpha_pitch", "rad/s2", "disturbance pitch angular acceleration, positive nose up"),
)


class Environment(SeaVisSlave):
    """The SeaVis test environment as functions of time and x, see :mod:`seavis_core.environment`."""

    description = ("SeaVis environment: seabed profile (ledges course, flat or CSV), tow speed ramp or "
                   "acceleration, altitude reference steps, held Gaussian disturbances (paper Sec. V), read as accelerations (the reference's) or forces")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(EnvironmentParameters)
        self.add_input("x", "m", "along-track position of the vehicle")
        for name, unit, description in OUTPUTS:
            self.add_output(name, unit, description)
        self.start_time = 0.0
        self.model = None

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # Time in the model is counted from the start of the run.
        self.start_time = float(start_time or 0.0)

    def build_core(self):
        params = self.parameter_values(EnvironmentParameters)
        # The course from this instance's own resources: the imported seavis_core may be
        # another (since deleted) copy of the same FMU, pythonfmu caching the slave module.
        ledges_csv = os.path.join(self.resources, "seavis_core", "data", "seabed_ledges.csv")
        self.model = EnvironmentModel(params, ledges_csv)
        self._publish(0.0)

    def _publish(self, t):
        (self.U, self.seabed_depth, self.altitude_ref, self.F_heave, self.M_roll, self.M_pitch,
         self.a_heave, self.alpha_roll, self.alpha_pitch) = self.model.outputs(t, self.x)

    def do_step(self, current_time, step_size):
        self._publish(current_time + step_size - self.start_time)
        return True
