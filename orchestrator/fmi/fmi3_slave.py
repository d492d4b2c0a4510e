"""An FMI 3.0 co-simulation FMU instance, with the surface of an FMI 2.0 one; :func:`open_slave` chooses.

:class:`Fmu3Slave` is a :class:`~orchestrator.fmi.slave.FmuSlave` that makes FMI 3.0's calls through
fmpy's ``FMU3Slave``: the same buffers of doubles, ``fmi3SetFloat64``/``fmi3SetInt32``/``fmi3SetBoolean``
and their getters with ``nValues``, ``fmi3DoStep`` behind ``fmi2DoStep``'s arguments
(:func:`fmi3_step_function`). Its ``Float64`` variables are exchanged as FMI 2.0's ``Real``, its ``Int32``
as ``Integer`` (:func:`~orchestrator.fmi.model_description.as_exchanged_types`). The C tick loop calls
``fmi2`` functions only: a system with an FMI 3.0 instance is stepped by the reference loop
(:func:`orchestrator.algorithm.fixed_step.c_loop_can_step`), which makes the same calls in the same order.
"""

import ctypes
from dataclasses import replace

from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3Int32

from .model_description import as_exchanged_types
from .slave import FmiCalls, FmuSlave, value_groups
from .values import coerce

#: The FMI 3.0 function of each kind and direction, and the C type of its values (each call also takes
#: the number of values, ``nValues``).
_SETTERS3 = {"Real": "fmi3SetFloat64", "Integer": "fmi3SetInt32", "Boolean": "fmi3SetBoolean"}
_GETTERS3 = {"Real": "fmi3GetFloat64", "Integer": "fmi3GetInt32", "Boolean": "fmi3GetBoolean"}
_C_TYPES3 = {"Real": fmi3Float64, "Integer": fmi3Int32, "Boolean": fmi3Boolean}


def open_slave(name, fmu_path, inputs, outputs, display=None, model_description=None):
    """A :class:`Fmu3Slave` for an FMI 3.0 FMU, else a :class:`FmuSlave` (same parameters as they take)."""
    description = as_exchanged_types(model_description or read_model_description(str(fmu_path)))
    slave_class = Fmu3Slave if description.fmiVersion.startswith("3.") else FmuSlave
    return slave_class(name, fmu_path, inputs, outputs, display=display, model_description=description)


class Fmu3Slave(FmuSlave):
    """An instantiated FMI 3.0 co-simulation FMU, with the surface of :class:`FmuSlave`.

    The same buffers of doubles and the same calls per step, FMI 3.0's: ``fmi3SetFloat64``,
    ``fmi3SetInt32`` and ``fmi3SetBoolean`` (each with ``nValues``, one value per scalar variable),
    ``fmi3DoStep`` and the getters. Initialisation is ``fmi3EnterInitializationMode`` with the start
    and stop time (FMI 3.0 has no ``setupExperiment``), then ``fmi3ExitInitializationMode``. No event
    mode, no early return. A step that asks the master to terminate, or returns early, is a failure
    of that step. Stepped by the Python loop, never the C loop (``calls.fmi_version``).
    """

    FMI_PREFIX = "fmi3"

    def _logger(self):
        messages = self.messages

        def log_message(instance_environment, status, category, message):
            messages.append(message.decode("utf-8", "replace") if message else "")

        return log_message

    def _instantiate(self, unzipdir):
        fmu = FMU3Slave(guid=self.model_description.guid, unzipDirectory=unzipdir,
                        modelIdentifier=self.model_description.coSimulation.modelIdentifier, instanceName=self.name)
        fmu.instantiate(loggingOn=True, logMessage=self._callbacks)  # fmpy keeps the callback's C wrapper
        return fmu

    def _fmi_calls(self, dll):
        inputs = value_groups(dll, self.input_names, self.variables, _SETTERS3, _C_TYPES3)
        outputs = value_groups(dll, self.output_names, self.variables, _GETTERS3, _C_TYPES3)
        return FmiCalls(self.fmu.component, fmi3_step_function(dll.fmi3DoStep, self.messages),
                        tuple(map(with_value_count, inputs)), tuple(map(with_value_count, outputs)),
                        fmi_version="3.0", do_step_name="fmi3DoStep")

    def initialize(self, start_time, stop_time):
        """``fmi3EnterInitializationMode`` with the experiment's times, then ``fmi3ExitInitializationMode``."""
        self._call("enterInitializationMode",
                   lambda: self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time))
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)

    def _free_instance(self):
        self.fmu.fmi3FreeInstance(self.fmu.component)

    def _set_value(self, variable, value):
        vr = [variable.valueReference]
        value = coerce(variable.type, value)
        if variable.type == "Real":
            self.fmu.setFloat64(vr, [value])
        elif variable.type == "Integer":
            self.fmu.setInt32(vr, [value])
        elif variable.type == "Boolean":
            self.fmu.setBoolean(vr, [value])
        else:
            self.fmu.setString(vr, [value])


def with_value_count(group):
    """``group`` with its ``fmi3Set*``/``fmi3Get*`` called as FMI 2.0's are, ``(instance, refs, count, values)``:
    ``nValues`` is the count of variables (one value per scalar variable). :class:`FmuSlave`'s
    ``set_inputs`` and ``get_outputs`` then serve both versions."""
    function = group.function

    def call(instance, refs, count, values):
        return function(instance, refs, count, values, count)

    return replace(group, function=call)


def fmi3_step_function(do_step, messages):
    """``fmi3DoStep`` behind ``fmi2DoStep``'s arguments and result: ``step(instance, t, h, no_prior_state) -> status``.

    The out-arguments are variables made once. A step that asks to terminate the simulation or returns
    early (neither of which a master without event mode can follow) returns ``fmi3Error`` (3), saying so
    in ``messages``.
    """
    event, terminate, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
    out = (ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last))

    def step(instance, time, step_size, no_prior_state):
        status = do_step(instance, time, step_size, no_prior_state, *out)
        if status <= 1 and (terminate.value or early.value):
            messages.append(f"fmi3DoStep at t = {time:.6g} s: " + (
                "the FMU asks to terminate the simulation" if terminate.value else
                f"the FMU returned early, at t = {last.value:.6g} s"))
            return 3
        return status

    return step
