"""PID FMU: gain-scheduled PID baseline (paper Sec. V), ICD instance ``controller``."""

from seavis_resources import use_own_copy

use_own_copy(__file__)  # this FMU's seavis_core and kit, not another FMU's (seavis_resources.py)

from seavis_slavekit import ControllerSlave

from seavis_core.controller_connectors import INPUTS, OUTPUTS
from seavis_core.controller_parameters import PIDParameters
from seavis_core.pid import pid_controller


class PID(ControllerSlave):
    """Scheduled PID baseline; gains and allocation from the build-time tables ``resources/pid_gains.json``
    (plant 'physical') and ``resources/pid_gains_reference.json`` (plant 'reference')."""

    description = ("SeaVis gain-scheduled PID baseline (paper Sec. V): altitude, roll and pitch PID with "
                   "integrator reset on error sign change, flap allocation from the model's control "
                   "effectiveness, flap-angle loop (flap angles from its own servo model or the Hall sensors, "
                   "flap_angle_source), gains interpolated in U; 50 Hz. plant = 'reference': the reference's "
                   "structure and allocation, gains designed and tuned on the reference's linear model "
                   "(pid_gains_reference.json); demand_limit, altitude_scale: ablations")
    parameters_class = PIDParameters
    make_controller = staticmethod(pid_controller)
    inputs, outputs = INPUTS, OUTPUTS
    icd_period = 0.02  # s: the ICD's 50 Hz, the default of sample_period (the controller keeps its own rate)

    # Defined in this script, not only in the base: pythonfmu 0.7 releases one reference to this script's
    # globals at every instantiation that it never took (docs/INTEROP.md, section 0); the functions a script
    # defines hold them, and a script without any loses its globals at the second instance in a process.
    def do_step(self, current_time, step_size):
        return super().do_step(current_time, step_size)
