"""Shared base class for the SeaVis FMU slaves (pythonfmu 0.7).

pythonfmu 0.7 cannot declare units, so :class:`SeaVisSlave` adds them: every
``Real`` is registered with an SI unit, and :meth:`SeaVisSlave.to_xml` writes the
FMI 2.0 ``UnitDefinitions`` plus ``unit``/``displayUnit`` attributes into the
model description at build time. Outputs and parameters are declared
``initial="exact"`` so that ``fmpy validate`` passes.

The slave classes stay thin: they declare variables, build an FMI-agnostic core
from ``seavis_core`` when initialisation ends (where bad parameters are
reported by name), and forward ``do_step`` to the core.

pythonfmu's own ``get_real``/``set_real`` look every value reference up, test
its type and call a getter/setter closure per value (~0.4 µs each, called by
the master for every input and output at every step). :class:`SeaVisSlave`
replaces them by a plan made once per list of value references: an
``operator.attrgetter`` of all the attribute names (one C call), and a
``__dict__`` update for setting. The master passes every instance the same
list of inputs and of outputs at every step, so the last list and its plan
are also kept and compared first (one list comparison instead of a tuple, its
hash and a lookup). Only variables with pythonfmu's default
accessors on plain attributes take the fast path; any other list goes through
pythonfmu's methods, so values, types and errors are the same.

A component slower than the base step keeps its own rate with
:meth:`SeaVisSlave.add_sample_period` and :meth:`SeaVisSlave.sampled_step`: it
samples its inputs and changes its outputs only at its own instants
``t0 + k·T`` (``T`` the parameter ``sample_period``, ``t0`` the start of the
first step) and holds them in between, however small the communication step a
master gives it (:class:`SampleClock`).

One kit, two FMI versions. The kit builds FMI 2.0 slaves on pythonfmu's ``Fmi2Slave``, or FMI 3.0
slaves on pythonfmu3's ``Fmi3Slave`` where the FMU's build wrote :data:`FMI_VERSION_FILE` (``3.0``)
beside this file (``components/build_fmus.py --fmi 3``). The slave scripts and the cores are the
same for both; :data:`FMI_VERSION` says which one this copy of the kit serves. An FMI 3.0 slave
declares ``Float64`` variables with the same units, causality, variability and initial as the
FMI 2.0 ``Real`` ones, ``Boolean`` and ``String`` as they are, and the independent variable
``time`` [s] that FMI 3.0 requires (value reference 0, so the others are one higher than in the
FMI 2.0 build). pythonfmu3 passes no start time to the slave (its ``fmi3EnterInitializationMode``
drops it), so an FMI 3.0 slave's ``setup_experiment`` is called at its first step, with that step's
start: the start time, since FMI 3.0 starts the first step there.
"""

import importlib
import os
from decimal import Decimal

from operator import attrgetter
from xml.etree.ElementTree import Element, SubElement

#: The file, beside this module in an FMU's resources, that names the FMI version of the FMU's build.
FMI_VERSION_FILE = "seavis_fmi_version.txt"


def _fmi_version():
    """``"3.0"`` or ``"2.0"``: the content of :data:`FMI_VERSION_FILE` beside this module, ``"2.0"`` without it."""
    marker = os.path.join(os.path.dirname(os.path.abspath(__file__)), FMI_VERSION_FILE)
    try:
        with open(marker, encoding="utf-8") as file:
            version = file.read().strip()
    except FileNotFoundError:
        return "2.0"
    if version not in ("2.0", "3.0"):
        raise ImportError(f"{marker}: FMI version {version!r}; write 2.0 or 3.0 (components/build_fmus.py --fmi)")
    return version


#: The FMI version of the slaves this copy of the kit builds.
FMI_VERSION = _fmi_version()

#: pythonfmu3 (FMI 3.0) or pythonfmu (FMI 2.0): each FMU carries only its own, imported here, at module level.
_pythonfmu = importlib.import_module("pythonfmu3" if FMI_VERSION == "3.0" else "pythonfmu")
Boolean, String = _pythonfmu.Boolean, _pythonfmu.String
if FMI_VERSION == "3.0":
    FmiSlave, Real = _pythonfmu.Fmi3Slave, _pythonfmu.Float64
    Causality, Initial, Variability = _pythonfmu.Fmi3Causality, _pythonfmu.Fmi3Initial, _pythonfmu.Fmi3Variability
    #: What a failed ``do_step`` returns: pythonfmu3 reports False as fmi3Discard, a result's status as it is.
    STEP_FAILED = _pythonfmu.Fmi3StepResult(status=_pythonfmu.Fmi3Status.error)
    #: The outputs' elements in the model description, relative to its root.
    _OUTPUTS_PATH = "ModelStructure/Output"
else:
    FmiSlave, Real = _pythonfmu.Fmi2Slave, _pythonfmu.Real
    Causality, Initial, Variability = _pythonfmu.Fmi2Causality, _pythonfmu.Fmi2Initial, _pythonfmu.Fmi2Variability
    STEP_FAILED = False  # pythonfmu 0.7: fmi2Error
    _OUTPUTS_PATH = "ModelStructure/Outputs/Unknown"

#: The model's attributes in the model description, from the slave's class (as pythonfmu writes them).
_MODEL_ATTRIBUTES = ("description", "author", "license", "version", "copyright")
#: The names under which the pythonfmu flavour calls the kit's fast Real access.
_GET_REAL, _SET_REAL = ("get_float64", "set_float64") if FMI_VERSION == "3.0" else ("get_real", "set_real")

from seavis_core.errors import ParameterError
from seavis_core.parameters import parameter_specs
from seavis_core.units import DEFAULT_DISPLAY_UNIT, UNIT_DEFINITIONS


#: Distinct value-reference lists remembered per instance (the master uses two or three).
_PLAN_CACHE_SIZE = 64

#: Fraction of the sample period under which an own instant counts as a step's boundary (absorbs the rounding
#: of a master's time points, or their drift when a master accumulates them); ``seavis_core.servo`` uses the same.
SAMPLE_TOLERANCE = 1e-6

#: Times with at most this many decimals are counted in exact decimals (as the master's time points are).
_SAMPLE_DECIMALS = 12


class SampleClock:
    """The own instants ``t0 + k·T`` of a component that keeps its own rate (``T`` = ``period``).

    ``t0`` is the start of the first step. Instants are counted, never accumulated: when ``t0`` and ``T``
    have at most 12 decimals, instant ``k`` is the exact decimal ``t0 + k·T`` correctly rounded, which is
    the time point our master computes for the same instant (``orchestrator.algorithm.tick_time``; the
    master's code is not in the FMU), so stepping such a component at ``T`` passes it the master's own
    times and step sizes; otherwise ``t0 + k·T`` in floating point. An instant within
    :data:`SAMPLE_TOLERANCE` · ``T`` of a step's end belongs to the next step.
    """

    def __init__(self, period):
        self.period = period
        self.tolerance = SAMPLE_TOLERANCE * period
        self.count = 0          # own instants done
        self.start = None       # t0, set by the first step
        self._decimal = None    # (N0, D, 10**p): t0 = N0/10**p, T = D/10**p

    def instant(self, k):
        """Instant ``k`` [s] (after the first step has set ``t0``)."""
        if self._decimal is not None:
            n0, d, scale = self._decimal
            return (n0 + k * d) / scale
        return self.start + k * self.period

    def due(self, current_time, step_size):
        """``(time, dt)`` of every own instant in the step ``[current_time, current_time + step_size)``, in order.

        ``dt`` is the interval to the next instant. A step shorter than ``T`` holds none or one, a longer
        one can hold several.
        """
        if self.start is None:
            self.start = current_time
            self._decimal = _exact_decimals(current_time, self.period)
        end = current_time + step_size - self.tolerance
        instants = []
        time = self.instant(self.count)
        while time < end:
            self.count += 1
            following = self.instant(self.count)
            instants.append((time, following - time))
            time = following
        return instants


def _exact_decimals(start, period):
    """``(N0, D, 10**p)`` for ``start`` and ``period`` as written (``repr``), or None beyond 12 decimals."""
    values = [Decimal(repr(float(start))), Decimal(repr(float(period)))]
    if not all(value.is_finite() for value in values):
        return None
    places = max(0, *(-value.as_tuple().exponent for value in values))
    if places > _SAMPLE_DECIMALS:
        return None
    return int(values[0].scaleb(places)), int(values[1].scaleb(places)), 10 ** places


#: The qualified name of the getter/setter closures pythonfmu's (or pythonfmu3's) ``register_variable`` makes.
_DEFAULT_ACCESSOR = f"{FmiSlave.register_variable.__qualname__}.<locals>.<lambda>"


def _is_default_accessor(function):
    """Whether ``function`` is the getter/setter closure pythonfmu's ``register_variable`` makes."""
    return getattr(function, "__qualname__", "") == _DEFAULT_ACCESSOR


class SeaVisSlave(FmiSlave):
    """pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) slave with unit declarations and named parameter errors."""

    author = "SeaVis co-simulation team"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._unit_of = {}
        self._real_getters = {}  # tuple of value references -> (attrgetter or None, single value?)
        self._real_setters = {}  # tuple of value references -> attribute name(s), or None (pythonfmu's path)
        self._get_key = self._get_plan = self._set_key = self._set_names = None  # the last list and its plan
        if FMI_VERSION == "3.0":
            self.time = 0.0
            self.register_variable(Real("time", causality=Causality.independent, variability=Variability.continuous,
                                        description="simulation time"))
            self._unit_of["time"] = "s"
        # pythonfmu turns an exception escaping do_step into fmi2Fatal without its message;
        # report it through the FMU logger and return an error instead (shadowing the method).
        step = self.do_step

        def guarded_do_step(current_time, step_size):
            try:
                return step(current_time, step_size)
            except Exception as error:  # noqa: BLE001 - every failure must reach the master's log
                self.log(f"{self.__class__.__name__} '{self.instance_name}': do_step at t={current_time:g} s "
                         f"failed: {type(error).__name__}: {error}", status=3, category="logStatusError")
                return STEP_FAILED

        if FMI_VERSION == "3.0":
            def timed_do_step(current_time, step_size):
                done = guarded_do_step(current_time, step_size)
                if done is not STEP_FAILED:
                    self.time = current_time + step_size  # FMI 3.0: the independent variable at the step's end
                return done

            def first_do_step(current_time, step_size):
                self.setup_experiment(current_time)  # the start time (see the module docstring)
                self.do_step = timed_do_step
                return timed_do_step(current_time, step_size)

            self.do_step = first_do_step
        else:
            self.do_step = guarded_do_step

    # -- fast value access (see the module docstring) ------------------------
    def get_real(self, vrs):
        if vrs.__class__ is list and vrs == self._get_key:
            read, single = self._get_plan
        else:
            try:
                read, single = self._real_getters[tuple(vrs)]
            except KeyError:
                read, single = self._plan_real_getter(tuple(vrs))
            if vrs.__class__ is list:
                self._get_key, self._get_plan = vrs[:], (read, single)
        if single:
            return [float(read(self))]
        if read is None:
            return getattr(FmiSlave, _GET_REAL)(self, vrs)
        return list(map(float, read(self)))

    def set_real(self, vrs, values):
        if vrs.__class__ is list and vrs == self._set_key:
            names = self._set_names
        else:
            try:
                names = self._real_setters[tuple(vrs)]
            except KeyError:
                names = self._plan_real_setter(tuple(vrs))
            if vrs.__class__ is list:
                self._set_key, self._set_names = vrs[:], names
        if names is None:
            return getattr(FmiSlave, _SET_REAL)(self, vrs, values)
        if names.__class__ is str:
            if values:
                self.__dict__[names] = values[0]
        else:
            self.__dict__.update(zip(names, values))

    if FMI_VERSION == "3.0":  # pythonfmu3 calls them by these names
        get_float64, set_float64 = get_real, set_real

    def _plain_real_names(self, vrs):
        """Attribute names of ``vrs`` if each is a Real on a plain attribute with default accessors, else None."""
        cls = type(self)
        if cls.__setattr__ is not object.__setattr__:
            return None
        names = []
        for vr in vrs:
            var = self.vars.get(vr)
            if (not isinstance(var, Real) or "." in var.name or not _is_default_accessor(var.getter)
                    or not _is_default_accessor(var.setter) or var.local_name not in self.__dict__
                    or hasattr(getattr(cls, var.local_name, None), "__set__")):
                return None
            names.append(var.local_name)
        return tuple(names) if names else None

    def _plan_real_getter(self, key):
        """``(read, single)`` for ``key``: ``read(slave)`` gives the value (single) or a tuple; None: pythonfmu's path."""
        names = self._plain_real_names(key)
        if names is None:
            plan = (None, False)
        elif len(names) == 1:
            plan = (attrgetter(names[0]), True)
        else:
            plan = (attrgetter(*names), False)
        if len(self._real_getters) >= _PLAN_CACHE_SIZE:
            self._real_getters.clear()
        self._real_getters[key] = plan
        return plan

    def _plan_real_setter(self, key):
        """The attribute name (one reference) or names for ``key``; None: pythonfmu's path."""
        names = self._plain_real_names(key)
        if names is not None and len(names) == 1:
            names = names[0]
        if len(self._real_setters) >= _PLAN_CACHE_SIZE:
            self._real_setters.clear()
        self._real_setters[key] = names
        return names

    # -- declaration helpers -------------------------------------------------
    def _real(self, name, unit, description, start, causality, variability, initial):
        if unit not in UNIT_DEFINITIONS:
            raise ValueError(f"variable {name!r}: unit {unit!r} is not in seavis_core.units")
        setattr(self, name, float(start))
        self._unit_of[name] = unit
        self.register_variable(
            Real(name, causality=causality, variability=variability, initial=initial, description=description)
        )

    def add_input(self, name, unit, description, start=0.0):
        """Declare a continuous ``Real`` input (SI ``unit``)."""
        self._real(name, unit, description, start, Causality.input, Variability.continuous, None)

    def add_output(self, name, unit, description, start=0.0, discrete=False):
        """Declare a ``Real`` output with ``initial="exact"``."""
        variability = Variability.discrete if discrete else Variability.continuous
        self._real(name, unit, description, start, Causality.output, variability, Initial.exact)

    def add_parameter(self, name, unit, description, start):
        """Declare a fixed ``Real`` parameter (set before initialisation)."""
        self._real(name, unit, description, start, Causality.parameter, Variability.fixed, Initial.exact)

    def add_boolean_parameter(self, name, description, start):
        """Declare a fixed ``Boolean`` parameter."""
        setattr(self, name, bool(start))
        self.register_variable(
            Boolean(name, causality=Causality.parameter, variability=Variability.fixed,
                    initial=Initial.exact, description=description)
        )

    def add_string_parameter(self, name, description, start):
        """Declare a fixed ``String`` parameter."""
        setattr(self, name, str(start))
        self.register_variable(
            String(name, causality=Causality.parameter, variability=Variability.fixed,
                   initial=Initial.exact, description=description)
        )

    def add_parameters(self, parameters_class):
        """Declare every field of a core's parameter dataclass (unit ``None``: a Boolean or String parameter)."""
        for name, default, unit, description in parameter_specs(parameters_class):
            if isinstance(default, bool):
                self.add_boolean_parameter(name, description, default)
            elif unit is None:
                self.add_string_parameter(name, description, default)
            else:
                self.add_parameter(name, unit, description, default)

    def add_sample_period(self, default):
        """Keep this component's own rate: declare the parameter ``sample_period`` [s] (``default``: its ICD rate).

        Its ``do_step`` then calls :meth:`sampled_step`, which runs the component's update only at its own
        instants; the clock starts when initialisation ends, with the period set by then.
        """
        self.add_parameter("sample_period", "s",
                           "own sample period: inputs are sampled and outputs change only at t0 + k*sample_period "
                           "(t0: the first step's start), held in between, whatever communication step the master "
                           "uses (default: the ICD rate)", default)
        self.sample_clock = None

    def start_sample_clock(self):
        """A new :class:`SampleClock` for the parameter ``sample_period`` (at the end of initialisation)."""
        period = self.sample_period
        if not (0.0 < period < float("inf")):
            raise ParameterError("sample_period", f"must be a finite number > 0 [s], got {period!r}")
        self.sample_clock = SampleClock(period)

    def sampled_step(self, current_time, step_size, update):
        """Call ``update(time, dt)`` at every own instant in this step (:meth:`SampleClock.due`); True."""
        for time, dt in self.sample_clock.due(current_time, step_size):
            update(time, dt)
        return True

    def parameter_values(self, parameters_class):
        """The core's parameter dataclass filled with this instance's current parameter values."""
        return parameters_class(**{name: getattr(self, name) for name, *_ in parameter_specs(parameters_class)})

    # -- lifecycle -----------------------------------------------------------
    def build_core(self):
        """Create the FMI-agnostic core from the parameter values (subclass)."""
        raise NotImplementedError

    def exit_initialization_mode(self):
        # Build here, not in __init__, so that parameters set by the master are used;
        # a bad value fails initialisation with a message that names the parameter.
        try:
            if hasattr(self, "sample_clock"):  # a component that keeps its own rate (add_sample_period)
                self.start_sample_clock()
            self.build_core()
        except ParameterError as error:
            self.log(f"{self.__class__.__name__} '{self.instance_name}': {error}", status=3, category="logStatusError")
            raise

    # -- model description ---------------------------------------------------
    def to_xml(self, model_options=dict()):
        """pythonfmu's model description, plus units and the outputs' (empty) input dependencies.

        Every output of these slaves is computed in ``do_step`` and only read by
        ``fmi2GetReal``: setting an input changes no output before the next step, so
        each output declares ``dependencies=""`` (no direct feedthrough). Without the
        attribute FMI means "depends on every input", and hosts that honour it
        (OMSimulator) see one algebraic loop through the whole system.
        ``tests/test_output_dependencies.py`` checks this against a numerical probe.
        """
        root = super().to_xml(model_options)
        for attribute in _MODEL_ATTRIBUTES:  # pythonfmu3 writes only its instance's, which its __init__ sets to None
            value = getattr(self.__class__, attribute, getattr(self, attribute, None))
            if value is not None:
                root.set(attribute, value)
        for unknown in root.findall(_OUTPUTS_PATH):
            unknown.set("dependencies", "")
        used_units = sorted(set(self._unit_of.values()))
        if used_units:
            definitions = Element("UnitDefinitions")
            for unit in used_units:
                exponents, display_units = UNIT_DEFINITIONS[unit]
                unit_node = SubElement(definitions, "Unit", name=unit)
                SubElement(unit_node, "BaseUnit", {k: repr(v) if isinstance(v, float) else str(v)
                                                   for k, v in exponents.items()})
                for display_name, factor, offset in display_units:
                    attributes = {"name": display_name, "factor": repr(factor)}
                    if offset:
                        attributes["offset"] = repr(offset)
                    SubElement(unit_node, "DisplayUnit", attributes)
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, definitions)
        for variable in root.find("ModelVariables"):
            unit = self._unit_of.get(variable.get("name"))
            real = variable if variable.tag == "Float64" else variable.find("Real")  # FMI 3.0, FMI 2.0
            if unit is None or real is None:
                continue
            real.set("unit", unit)
            if unit in DEFAULT_DISPLAY_UNIT:
                real.set("displayUnit", DEFAULT_DISPLAY_UNIT[unit])
        return root


class ControllerSlave(SeaVisSlave):
    """Base of the LQR and PID slaves: the ICD controller connectors, build-time gain tables, a 50 Hz core.

    Subclasses set ``parameters_class``, ``make_controller`` (a staticmethod
    ``f(resources_folder, params) -> core`` that chooses the core and reads its table from the FMU's
    resources), ``inputs`` and ``outputs``; the cores share one ``update`` signature, so one FMU
    replaces the other in an SSP.
    """

    parameters_class = make_controller = None
    #: ``seavis_core.controller_connectors.INPUTS`` / ``OUTPUTS``, set by the subclass's script. Not imported
    #: here: an import at instantiation could resolve ``seavis_core`` to another FMU's (deleted) copy.
    inputs = outputs = ()
    #: The ICD rate's period [s], the default of the parameter ``sample_period`` (set by the subclass's script).
    icd_period = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(self.parameters_class)
        for name, unit, description in self.inputs:
            self.add_input(name, unit, description)
        for name, unit, description in self.outputs:
            self.add_output(name, unit, description, discrete=True)
        self.add_sample_period(self.icd_period)
        self.controller = None

    def build_core(self):
        self.controller = self.make_controller(self.resources, self.parameter_values(self.parameters_class))

    def do_step(self, current_time, step_size):
        return self.sampled_step(current_time, step_size, self._update_commands)

    def _update_commands(self, time, dt):
        """One control step at the own instant ``time``, over ``dt`` to the next, on the inputs as set."""
        self.u_port, self.u_stbd, self.u_tail = self.controller.update(
            time, dt, self.altitude_meas, self.z_dot_meas, self.phi_meas, self.theta_meas,
            self.p_meas, self.q_meas, self.U, self.altitude_ref,
            self.delta_port_meas, self.delta_stbd_meas, self.delta_tail_meas)
