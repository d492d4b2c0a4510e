"""One FMU instance, FMI 2.0 or FMI 3.0 co-simulation, driven through fmpy: read → instantiate → set up → step.

:class:`FmuSlave` follows FMPy's pipeline (read the model description, extract,
instantiate, set start values, initialise) and then exposes the three calls the
master makes every step — set inputs, ``doStep``, get outputs — as raw ctypes
calls on preallocated arrays, so that the per-step loop allocates nothing and
skips fmpy's Python wrappers.

The exchanged values of every FMI type (Real, Integer, Boolean) live in one
buffer of doubles per direction, Real first, then Integer, then Boolean
(:data:`~orchestrator.fmi.values.EXCHANGED_KINDS`); an fmi2Integer and an
fmi2Boolean are exactly doubles (a Boolean 0.0 or 1.0). :attr:`FmuSlave.calls`
(:class:`FmiCalls`) is the public surface the step loops call through: the
instance, its ``fmi2DoStep`` and one :class:`ValueGroup` per type present,
with the ``fmi2Set*``/``fmi2Get*`` function, the value references and where
the group lies in the buffer.

An FMI 3.0 FMU is a :class:`~orchestrator.fmi.fmi3_slave.Fmu3Slave`, the same surface with FMI 3.0's
calls (:func:`~orchestrator.fmi.fmi3_slave.open_slave` chooses by the FMU's version).
"""

import ctypes
import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Optional, Tuple

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

from ..errors import InputError, Problem, RunError
from .model_description import as_exchanged_types
from .values import EXCHANGED_KINDS, coerce, exchange_kind

_FMI2_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

#: The FMI function of each kind and direction, and the C type of its values.
_SETTERS = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}
_GETTERS = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
_C_TYPES = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}


@dataclass(frozen=True)
class ValueGroup:
    """The values of one FMI type in a slave's input (or output) buffer: one ``fmi2Set*`` (``fmi2Get*``) call.

    Attributes
    ----------
    kind : str
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    function : ctypes function
        The FMU's ``fmi2SetReal``/``fmi2SetInteger``/``fmi2SetBoolean`` (inputs) or the getter (outputs).
    name : str
        That function's FMI name (``"fmi2SetInteger"``), for messages.
    refs : ctypes array of fmi2ValueReference
    start, count : int
        Where the group's values lie in the buffer of doubles.
    scratch : ctypes array of fmi2Integer/fmi2Boolean, or None
        The values in the FMU's own C type (None for Real: the doubles are passed as they are).
    """

    kind: str
    function: object
    name: str
    refs: object
    start: int
    count: int
    scratch: Optional[object]


@dataclass(frozen=True)
class FmiCalls:
    """What a step loop calls on one instance (:attr:`FmuSlave.calls`).

    Attributes
    ----------
    component : int
        The ``fmi2Component`` (``fmi3Instance``; an address).
    do_step : ctypes function or function
        The FMU's ``fmi2DoStep``; for FMI 3.0 a function with its arguments and result that calls
        ``fmi3DoStep`` (:func:`_fmi3_do_step`).
    inputs, outputs : tuple of ValueGroup
        One group per FMI type present, in buffer order (Real first).
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.
    do_step_name : str
        The FMI function that ``do_step`` calls, for messages.
    """

    component: int
    do_step: object
    inputs: Tuple[ValueGroup, ...]
    outputs: Tuple[ValueGroup, ...]
    fmi_version: str = "2.0"
    do_step_name: str = "fmi2DoStep"


def value_groups(dll, names, variables, functions, c_types=_C_TYPES):
    """One :class:`ValueGroup` per FMI type among ``names``, in buffer order, with ``dll``'s ``functions``."""
    groups, start = [], 0
    for kind in EXCHANGED_KINDS:
        refs = [variables[n].valueReference for n in names if exchange_kind(variables[n].type) == kind]
        if refs:
            groups.append(ValueGroup(kind, getattr(dll, functions[kind]), functions[kind], _refs(refs), start,
                                     len(refs), None if kind == "Real" else (c_types[kind] * len(refs))()))
            start += len(refs)
    return tuple(groups)


def _in_buffer_order(names, variables):
    """``names`` grouped as the buffers hold them (Real, Integer, Boolean), each group in the order given."""
    return [n for kind in EXCHANGED_KINDS for n in names if exchange_kind(variables[n].type) == kind]


class FmuSlave:
    """An instantiated FMI 2.0 co-simulation FMU (:class:`~orchestrator.fmi.fmi3_slave.Fmu3Slave`: FMI 3.0).

    Parameters
    ----------
    name : str
        Instance name.
    fmu_path : str or Path
        The ``.fmu`` file.
    inputs, outputs : sequence of str
        Variable names the master sets before and reads after each step.
    display : str, optional
        How problems name the FMU (default: its path).
    model_description : fmpy.model_description.ModelDescription, optional
        The FMU's, when already read (default: read here).

    Attributes
    ----------
    model_description : fmpy.model_description.ModelDescription
    input_names, output_names : list of str
        The exchanged variables in buffer order: Real, then Integer (and Enumeration), then Boolean.
    input_values, output_values : ctypes arrays of double
        The buffers exchanged every step (an Integer as its value, a Boolean as 0.0 or 1.0).
    n_inputs, n_outputs : int
    calls : FmiCalls
        What a step loop calls: the instance, ``fmi2DoStep`` and one :class:`ValueGroup` per FMI type.
    messages : list of str
        Everything the FMU logged (its status messages explain failures).
    """

    def __init__(self, name, fmu_path, inputs, outputs, display=None, model_description=None):
        self.name = name
        self.fmu_path = str(fmu_path)
        self.display = str(display) if display is not None else self.fmu_path
        self.model_description = as_exchanged_types(model_description or read_model_description(self.fmu_path))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.messages = []
        self._check_names(inputs, outputs)
        unzipdir = _extract_once(self.fmu_path)
        self._callbacks = self._logger()
        self.alive = False
        try:
            self.fmu = self._instantiate(unzipdir)
        except Exception as error:  # fmpy raises bare Exception (no library, NULL instance); OSError from dlopen
            raise InputError([Problem(self.display, name, f"cannot be instantiated: {' '.join(str(error).split())}"
                                      f"{self._last_messages()}", "fix or rebuild the FMU")]) from None
        #: The exchanged variables, as the buffers hold them: Real first, then Integer, then Boolean.
        self.input_names = _in_buffer_order(inputs, self.variables)
        self.output_names = _in_buffer_order(outputs, self.variables)
        self.input_values = (fmi2Real * len(inputs))()
        self.output_values = (fmi2Real * len(outputs))()
        self.n_inputs = len(inputs)
        self.n_outputs = len(outputs)
        self.calls = self._fmi_calls(self.fmu.dll)
        self.alive = True
        self.worst_status = 0
        #: Set when another process steps this instance (:mod:`orchestrator.algorithm.process_split`): this copy is stale.
        self.stepped_elsewhere = False

    #: The prefix of this FMI version's function names, for messages.
    FMI_PREFIX = "fmi2"

    def _logger(self):
        """The FMI callbacks (FMI 3.0: the log function) that append every FMU message to :attr:`messages`."""
        return fmi_callbacks(self.messages)

    def _instantiate(self, unzipdir):
        """The fmpy FMU of the extracted folder ``unzipdir``, instantiated."""
        fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=unzipdir,
                        modelIdentifier=self.model_description.coSimulation.modelIdentifier, instanceName=self.name)
        # Logging on: pythonfmu passes an exception's text to the logger only then.
        fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        balance_pythonfmu_globals(self.model_description, unzipdir)
        return fmu

    def _fmi_calls(self, dll):
        """The :class:`FmiCalls` of the instantiated FMU whose library is ``dll``."""
        return FmiCalls(self.fmu.component, dll.fmi2DoStep,
                        value_groups(dll, self.input_names, self.variables, _SETTERS),
                        value_groups(dll, self.output_names, self.variables, _GETTERS))

    def _check_names(self, inputs, outputs):
        problems = []
        for name, kind in [(n, "input") for n in inputs] + [(n, "output") for n in outputs]:
            variable = self.variables.get(name)
            if variable is None:
                problems.append(Problem(self.display, f"{self.name}.{name}",
                                        f"the FMU has no variable '{name}'; check the SSD connectors against the FMU"))
            elif variable.causality != kind:
                problems.append(Problem(self.display, f"{self.name}.{name}",
                                        f"is a {variable.causality} in the FMU, not an {kind}"))
            elif exchange_kind(variable.type) is None:
                problems.append(Problem(self.display, f"{self.name}.{name}",
                                        f"is a {variable.type} {kind}, which the master does not exchange",
                                        "connect only Real, Integer and Boolean variables"))
        if problems:
            raise InputError(problems)

    # -- set-up --------------------------------------------------------------
    def set_parameters(self, parameters):
        """Set start values (parameters) by name, converting to each variable's type."""
        problems = []
        for name, value in parameters.items():
            variable = self.variables.get(name)
            if variable is None:
                problems.append(Problem(self.display, f"{self.name}.{name}",
                                        f"the FMU has no parameter '{name}'"))
                continue
            try:
                self._set_value(variable, value)
            except (TypeError, ValueError) as error:
                problems.append(Problem(self.display, f"{self.name}.{name}",
                                        f"cannot set {variable.type} to {value!r}: it {error}"))
        if problems:
            raise InputError(problems)

    def initialize(self, start_time, stop_time):
        """Set up the experiment and run the FMU's initialisation."""
        self._call("setupExperiment", lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))
        self._call("enterInitializationMode", self.fmu.enterInitializationMode)
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)

    def _call(self, what, function):
        try:
            function()
        except Exception as error:  # fmpy raises FMICallException; keep the FMU's own words
            self.worst_status = max(self.worst_status, getattr(error, "status", 3))
            raise RunError(f"{self.name}: {self.FMI_PREFIX}{what[0].upper()}{what[1:]} failed"
                           f"{self._last_messages()}", instance=self.name) from error

    def _last_messages(self):
        useful = [m for m in self.messages if "PyObject_CallMethod" not in m]
        return (": " + " | ".join(useful[-3:])) if useful else ""

    # -- per step (hot path) -----------------------------------------------
    def set_inputs(self):
        """Pass :attr:`input_values` to the FMU (one ``fmi2Set*`` call, ``fmi3Set*`` for FMI 3.0, per FMI type)."""
        calls = self.calls
        values = self.input_values
        for group in calls.inputs:
            if group.scratch is None:  # Real: the doubles themselves (the group starts the buffer)
                status = group.function(calls.component, group.refs, group.count, values)
            else:
                scratch, start = group.scratch, group.start
                for j in range(group.count):
                    scratch[j] = int(values[start + j]) if group.kind == "Integer" else values[start + j] != 0.0
                status = group.function(calls.component, group.refs, group.count, scratch)
            if status > 1:
                self.fail(group.name, status, None)

    def do_step(self, time, step_size):
        """``fmi2DoStep`` (``fmi3DoStep``) from ``time`` over ``step_size`` seconds."""
        status = self.calls.do_step(self.calls.component, time, step_size, 1)
        if status > 1:
            self.fail(self.calls.do_step_name, status, time)

    def get_outputs(self):
        """Read the outputs into :attr:`output_values` (one ``fmi2Get*``, ``fmi3Get*`` for FMI 3.0, per FMI type).

        Raise on NaN or infinity."""
        calls = self.calls
        values = self.output_values
        for group in calls.outputs:
            if group.scratch is None:
                status = group.function(calls.component, group.refs, group.count, values)
            else:
                status = group.function(calls.component, group.refs, group.count, group.scratch)
                if status <= 1:
                    scratch, start = group.scratch, group.start
                    for j in range(group.count):
                        values[start + j] = scratch[j] if group.kind == "Integer" else float(scratch[j] != 0)
            if status > 1:
                self.fail(group.name, status, None)
        if self.n_outputs:
            total = sum(values)
            if total - total != 0.0:  # NaN or ±inf somewhere: find which
                self.raise_non_finite()

    def raise_non_finite(self):
        """Raise :class:`RunError` naming the first output that is NaN or infinite (if any)."""
        for name, value in zip(self.output_names, self.output_values):
            if not math.isfinite(value):
                raise RunError(f"{self.name}.{name} became {value}", instance=self.name, variable=name)

    def fail(self, call, status, time):
        """Raise the :class:`RunError` of FMI function ``call`` (``"fmi2DoStep"``) returning ``status``.

        ``time`` (the step's start [s], or None) is named in the message; the FMU's last
        messages are appended, and ``status`` is remembered for :meth:`close`.
        """
        self.worst_status = max(self.worst_status, status)
        at = f" at t = {time:.6g} s" if time is not None else ""
        raise RunError(f"{self.name}: {call} returned {_FMI2_STATUS.get(status, status)}{at}{self._last_messages()}",
                       instance=self.name)

    # -- tear-down ----------------------------------------------------------
    def close(self):
        """Terminate and free the instance (safe to call twice or after a failure).

        FMI 2.0 rules after a failure: after fmi2Error only fmi2FreeInstance may be
        called; after fmi2Fatal nothing may be called (the instance is leaked on
        purpose: pythonfmu's fatal-exception path leaves state that freeing corrupts).
        """
        if not self.alive:
            return
        self.alive = False
        if self.worst_status >= 4:
            return
        # A copy another process stepped (and terminates there) is only freed: terminating it here would
        # let an FMU act on a state that is not the run's.
        if self.worst_status < 3 and not self.stepped_elsewhere:
            try:
                self.fmu.terminate()
            except Exception:  # a failed FMU may refuse to terminate; it must still be freed
                pass
        try:
            # fmi2FreeInstance only: fmpy's freeInstance() also unloads the shared library, and
            # unloading pythonfmu's library while the interpreter still holds objects it created
            # crashes the garbage collector. The library stays loaded (once per extracted FMU,
            # see _extract_once) and is reused by the next instance.
            self._free_instance()
        except Exception:
            pass

    def _free_instance(self):
        """``fmi2FreeInstance``, leaving the library loaded."""
        self.fmu.fmi2FreeInstance(self.fmu.component)

    def _set_value(self, variable, value):
        """Give ``value`` to ``variable`` (:func:`_set_value`)."""
        _set_value(self.fmu, variable, value)

    def reset(self):
        """``fmi2Reset``: this instance as it was right after instantiation, ready for another run.

        The exchange buffers are zeroed (as a new instance's are) and the
        FMU's messages and worst status forgotten, so a run after ``reset``
        starts as a run of a new instance does. For pythonfmu 0.7 FMUs
        ``fmi2Reset`` replaces the slave's Python object by a new one of its
        class (``PySlaveInstance::Reset`` → ``initialize``); unlike a new
        ``fmi2Instantiate`` it does not run the slave script again.

        Raises
        ------
        RunError
            The instance was closed, ended in ``fmi2Error``/``fmi2Fatal``
            (after which FMI 2.0 allows only freeing it), or refused the reset.
        """
        if not self.alive or self.worst_status >= 3:
            raise RunError(f"{self.name}: cannot be reset after "
                           f"{'being closed' if not self.alive else _FMI2_STATUS[self.worst_status]}",
                           instance=self.name)
        self._call("reset", self.fmu.reset)
        del self.messages[:]  # in place: the FMU's logger callback appends to this list
        self.worst_status = 0
        for buffer in (self.input_values, self.output_values):
            ctypes.memset(buffer, 0, ctypes.sizeof(buffer))


#: pythonfmu versions whose ``findClass`` releases a reference it does not own (see :func:`balance_pythonfmu_globals`).
PYTHONFMU_FINDCLASS_BUG_BEFORE = (0, 8)


def balance_pythonfmu_globals(model_description, unzipdir):
    """Give back the reference to its slave module's globals that a pythonfmu FMU takes when instantiated.

    pythonfmu (0.6.5 to 0.7.0; ``PySlaveInstance.cpp``, ``findClass``) gets the
    slave module's ``__dict__`` with ``PyModule_GetDict``, which returns a
    *borrowed* reference, and then calls ``Py_DECREF`` on it: every
    ``fmi2Instantiate`` leaves that dictionary with one reference fewer than
    it has holders. During the run nothing shows; when the interpreter is
    finalised, the dictionary is freed while holders remain, and their later
    releases write into freed memory: glibc aborts with "corrupted
    double-linked list" (exit 134) now and then, depending on whether the
    freed block was reused meanwhile. Adding the reference back after each
    instantiation balances the count; ``tests/test_hardening_exit.py`` counts
    it. FMUs of other tools, and later pythonfmu versions, are left alone.
    """
    match = re.match(r"PythonFMU (\d+)\.(\d+)", model_description.generationTool or "")
    if not match or (int(match[1]), int(match[2])) >= PYTHONFMU_FINDCLASS_BUG_BEFORE:
        return
    try:
        with open(os.path.join(unzipdir, "resources", "slavemodule.txt"), encoding="utf-8") as handle:
            name = handle.readline().strip()
    except OSError:
        return
    module = sys.modules.get(name)
    if module is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))


_EXTRACTED = {}
#: Folder the FMUs are extracted into (None: the platform's temporary directory); see :func:`set_extract_root`.
_EXTRACT_ROOT = None


def set_extract_root(folder):
    """Extract FMUs below ``folder`` from now on (e.g. a Dask worker's local directory, which Dask removes
    even when it kills the worker process and no ``atexit`` handler runs)."""
    global _EXTRACT_ROOT
    _EXTRACT_ROOT = None if folder is None else str(folder)
    if _EXTRACT_ROOT is not None:
        os.makedirs(_EXTRACT_ROOT, exist_ok=True)


def _extract_once(fmu_path):
    """Extract an FMU once per process (keyed by path, size and mtime) and reuse the folder.

    Re-extracting for every run would load one more copy of the FMU's shared
    library each time (they cannot be unloaded safely, see :meth:`FmuSlave.close`).
    """
    import atexit
    import shutil
    import tempfile

    stat = os.stat(fmu_path)
    key = (os.path.realpath(fmu_path), stat.st_size, stat.st_mtime_ns)
    folder = _EXTRACTED.get(key)
    if folder is None or not os.path.isdir(folder):
        folder = tempfile.mkdtemp(prefix="orchestrator_fmu_", dir=_EXTRACT_ROOT)
        atexit.register(shutil.rmtree, folder, True)
        extract(fmu_path, unzipdir=folder, include=_runs_here)
        _EXTRACTED[key] = folder
    return folder


def _runs_here(member):
    """Whether an FMU's zip member is extracted: everything but the binaries of other platforms.

    This platform's folder is FMI 2.0's (``binaries/linux64/``) or FMI 3.0's (``binaries/x86_64-linux/``).
    """
    from fmpy import platform, platform_tuple

    return not member.startswith("binaries/") or member.startswith((f"binaries/{platform}/",
                                                                    f"binaries/{platform_tuple}/"))


def _refs(values):
    return (fmi2ValueReference * len(values))(*values)


def _set_value(fmu, variable, value):
    """Give ``value``, coerced by :func:`orchestrator.fmi.values.coerce`, to ``variable`` (ValueError: it does not fit)."""
    vr = [variable.valueReference]
    value = coerce(variable.type, value)
    if variable.type == "Real":
        fmu.setReal(vr, [value])
    elif variable.type in ("Integer", "Enumeration"):
        fmu.setInteger(vr, [value])
    elif variable.type == "Boolean":
        fmu.setBoolean(vr, [value])
    else:
        fmu.setString(vr, [value])


def fmi_callbacks(messages):
    """FMI callbacks whose logger appends every FMU message to ``messages``."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    def log(component_environment, instance_name, status, category, message):
        messages.append(message.decode("utf-8", "replace") if message else "")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def describe_fmu(path):
    """Human-readable list of an FMU's variables (name, causality, type, unit, start).

    The FMU is read with the hardened readers (:func:`~orchestrator.fmi.model_description.load_model_description`):
    a hostile archive or model description is an :class:`InputError`.
    """
    from .model_description import load_model_description

    from .model_description import fmu_type_name

    description = load_model_description(path)
    lines = [f"{description.modelName} ({path}): {description.description or ''}".rstrip()]
    for variable in description.modelVariables:
        unit = variable.unit or (variable.declaredType.unit if variable.declaredType else "") or ""
        start = "" if variable.start is None else f" = {variable.start}"
        lines.append(f"  {variable.causality:10s} {fmu_type_name(description, variable):7s} {variable.name}{start} "
                     f"[{unit}]  {variable.description or ''}")
    return "\n".join(lines)
