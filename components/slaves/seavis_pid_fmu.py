"""PID FMU: gain-scheduled PID baseline (paper Sec. V), ICD instance ``controller``."""

import os
import sys

# pythonfmu runs every FMU in one interpreter: import this FMU's own copy of the
# shared modules, never one left by another FMU (possibly deleted or another version).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
for _module in [m for m in sys.modules if m.split(".")[0] in ("seavis_core", "seavis_slavekit")]:
    del sys.modules[_module]
# pythonfmu 0.7 drops one reference to these globals per instantiation: this one covers the first,
# SeaVisSlave takes one per instance for the next (seavis_slavekit._hold_slave_module_globals).
_GLOBALS_HELD = [globals()]

from seavis_slavekit import ControllerSlave

from seavis_core.lqr import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS
from seavis_core.pid import TABLE_FILE, PIDController, PIDParameters, load_pid_table


class PID(ControllerSlave):
    """Scheduled PID baseline; gains and allocation from the build-time table ``resources/pid_gains.json``."""

    description = ("SeaVis gain-scheduled PID baseline (paper Sec. V): altitude, roll and pitch PID with "
                   "integrator reset on error sign change, flap allocation from the model's control "
                   "effectiveness, flap-angle loop (flap angles from its own servo model or the Hall sensors, "
                   "flap_angle_source), gains interpolated in U; 50 Hz")
    parameters_class = PIDParameters
    core_class = PIDController
    table_file = TABLE_FILE
    load_table = staticmethod(load_pid_table)
    inputs, outputs = CONTROLLER_INPUTS, CONTROLLER_OUTPUTS
