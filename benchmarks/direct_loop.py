"""The ledges scenario without FMI: the model cores stepped directly in one Python loop.

This is the floor for our components: the same ``seavis_core`` objects the
FMUs wrap (environment → vehicle → sensors → controller at 50 Hz → servos),
built from the same parameters (the SSP's bindings), initialised in the same
order and exchanging values exactly as the master does (Jacobi, see
docs/MASTER.md): at every base tick every due component reads the values of
``t_k``, then all of them step, and the new values are seen at ``t_k+1``.
It reproduces the master's results bit for bit (:func:`check_against_master`).

``seavis_core`` is imported from ``components/`` under a private package name
(``bench_seavis_core``), so it never mixes with the copies the FMUs import
into the same interpreter.
"""

import importlib.util
import sys
import tempfile
import time
import zipfile
from dataclasses import fields
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_DIR = ROOT / "components" / "seavis_core"
CORE_NAME = "bench_seavis_core"


def core():
    """The ``seavis_core`` package from components/, imported as :data:`CORE_NAME`."""
    if CORE_NAME in sys.modules:
        return sys.modules[CORE_NAME]
    spec = importlib.util.spec_from_file_location(CORE_NAME, CORE_DIR / "__init__.py",
                                                  submodule_search_locations=[str(CORE_DIR)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[CORE_NAME] = module
    spec.loader.exec_module(module)
    for name in ("environment", "vehicle", "sensors", "servo", "lqr", "pid"):
        importlib.import_module(f"{CORE_NAME}.{name}")
    return module


def _parameters(cls, values):
    """A core parameter dataclass from FMU parameter values (Reals as float, Strings as str)."""
    kwargs = {}
    for f in fields(cls):
        if f.name in values:
            kwargs[f.name] = values[f.name] if isinstance(f.default, str) else float(values[f.name])
    return cls(**kwargs)


def _gain_table(fmu_path, member, loader):
    with zipfile.ZipFile(fmu_path) as archive, tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / Path(member).name
        target.write_bytes(archive.read(member))
        return loader(str(target))


class DirectLedges:
    """The five cores of a SeaVis system (read with :func:`orchestrator.ssp.read_system`), ready to run."""

    def __init__(self, system):
        c = core()
        self.system = system
        by_name = {component.name: component for component in system.components}
        self.h = system.base_step
        self.t0 = system.start_time
        env_p = dict(by_name["environment"].parameters)
        veh_p = dict(by_name["vehicle"].parameters)
        sen_p = dict(by_name["sensors"].parameters)
        ctl = by_name["controller"]
        srv_p = dict(by_name["servos"].parameters)
        self.controller_steps = round((ctl.step_size or self.h) / self.h)
        kind = Path(ctl.source or str(ctl.fmu)).stem
        self.kind = kind
        if kind == "LQR":
            self._table = _gain_table(ctl.fmu, "resources/" + c.lqr.TABLE_FILE, c.lqr.load_gain_table)
            self._make_controller = lambda: c.lqr.LQRController(
                self._table, _parameters(c.lqr.LQRParameters, ctl.parameters))
        else:
            self._table = _gain_table(ctl.fmu, "resources/pid_gains.json", c.pid.load_pid_table)
            self._make_controller = lambda: c.pid.PIDController(
                self._table, _parameters(c.pid.PIDParameters, ctl.parameters))
        self._env_params = _parameters(c.environment.EnvironmentParameters, env_p)
        self._veh_params = _parameters(c.vehicle.VehicleParameters, veh_p)
        self._veh_init = (int(float(veh_p.get("rk4_substeps", 1.0))), float(veh_p.get("x0", 5.0)),
                          float(veh_p.get("z0", 28.84)))
        self._sen_params = _parameters(c.sensors.SensorParameters, sen_p)
        self._srv_params = _parameters(c.servo.ServoParameters, srv_p)
        self._controller_arguments = self._plan_controller_arguments(system, ctl)

    @staticmethod
    def _plan_controller_arguments(system, ctl):
        """``f(env, sensors, vehicle, servos) -> arguments`` of the controller core's ``update`` after (time, dt).

        The controller's slave passes ``update`` its inputs named like the
        parameters (``altitude`` from ``altitude_meas``, ``U`` from ``U`` ...);
        each input gets what its connection brings, or its start value.
        """
        import inspect

        from fmpy import read_model_description

        inputs = {v.name: v for v in read_model_description(str(ctl.fmu)).modelVariables if v.causality == "input"}
        feeding = {c.end_connector: (c.start_element, c.start_connector) for c in system.connections
                   if c.end_element == ctl.name}
        groups = {"environment": "e", "sensors": "s", "vehicle": "v", "servos": "sv"}
        columns = {}
        for column in COLUMNS[1:]:
            instance, name = column.split(".", 1)
            columns.setdefault(instance, []).append(name)
        update = (core().lqr.LQRController if Path(ctl.source or str(ctl.fmu)).stem == "LQR"
                  else core().pid.PIDController).update
        expressions = []
        for parameter in list(inspect.signature(update).parameters)[3:]:  # self, time, dt
            name = next((n for n in (f"{parameter}_meas", parameter) if n in inputs), None)
            if name is None:
                raise ValueError(f"the controller has no input for update({parameter}=...)")
            if name in feeding:
                instance, output = feeding[name]
                expressions.append(f"{groups[instance]}[{columns[instance].index(output)}]")
            else:
                expressions.append(repr(float(inputs[name].start or 0.0)))
        return eval(f"lambda e, s, v, sv: ({', '.join(expressions)},)")  # noqa: S307 - our own text

    def run(self, stop_time=None, record=False):
        """Initialise and step to ``stop_time``; return ``(steps, seconds stepping, rows or None)``.

        With ``record``, the outputs at ``t0`` and after every tick are kept as
        rows of :data:`COLUMNS` (the master's column order).
        """
        try:
            from orchestrator.algorithm import decimal_ticks  # the master's exact tick times
        except ImportError:  # an older master: round(t0 + k*h, 12)
            def decimal_ticks(t0, h):
                return None

        c = core()
        stop_time = self.system.stop_time if stop_time is None else stop_time
        h, t0 = self.h, self.t0
        n_steps = int(round((stop_time - t0) / h))
        n_ctl = self.controller_steps
        # Initialisation in SSD order, each seeing the outputs of those before it (docs/MASTER.md).
        env = c.environment.EnvironmentModel(self._env_params)
        U, seabed, aref, Fh, Mr, Mp, ah, ar, ap = env.outputs(0.0, 0.0)  # vehicle.x is still its buffer's 0.0
        substeps, x0, z0 = self._veh_init
        vehicle = c.vehicle.VehicleModel(self._veh_params, substeps=substeps, x0=x0, depth0=z0)
        dport = dstbd = dtail = 0.0  # the servos are not initialised yet
        vehicle.inputs = [U, dport, dstbd, dtail, Fh, Mr, Mp]
        x, z, w, phi, p, theta, q = vehicle.state
        z_dot, a_z = vehicle.outputs()
        sensors = c.sensors.SensorSuite(self._sen_params)
        (m_alt, m_depth, m_zdot, m_phi, m_theta, m_p, m_q, m_az, m_dport, m_dstbd, m_dtail) = sensors.measure(
            z, z_dot, phi, theta, p, q, a_z, seabed, dport, dstbd, dtail)
        controller = self._make_controller()
        u_port = u_stbd = u_tail = 0.0
        bank = c.servo.ServoBank(self._srv_params)
        commands, angles, duties = bank.commands, bank.angles, bank.duties
        dport, dstbd, dtail = angles
        pwm_port, pwm_stbd, pwm_tail = duties
        ticks = decimal_ticks(t0, h)
        n0, dd, pp = ticks if ticks else (0, 0, 1)
        env_outputs, vehicle_step, vehicle_outputs = env.outputs, vehicle.step, vehicle.outputs
        measure, update, bank_step = sensors.measure, controller.update, bank.step
        arguments = self._controller_arguments
        rows = [] if record else None

        def row(time):
            return (time, U, seabed, aref, Fh, Mr, Mp, ah, ar, ap, x, z, z_dot, w, phi, theta, p, q, a_z,
                    m_alt, m_depth, m_zdot, m_phi, m_theta, m_p, m_q, m_az, m_dport, m_dstbd, m_dtail,
                    u_port, u_stbd, u_tail, dport, dstbd, dtail, pwm_port, pwm_stbd, pwm_tail)

        if record:
            rows.append(row(t0))
        began = time.perf_counter()
        def time_at(k):
            return (n0 + k * dd) / pp if ticks else round(t0 + k * h, 12)

        for k in range(n_steps):
            t = time_at(k)
            dt = time_at(k + 1) - t  # step sizes t_{k+n} - t_k, as the master passes them
            # Every due component reads the values of t_k (Jacobi) and steps ...
            e_new = env_outputs(t + dt - t0, x)
            vehicle.inputs = [U, dport, dstbd, dtail, Fh, Mr, Mp]
            v_state = vehicle_step(dt)
            v_out = vehicle_outputs()
            s_new = measure(z, z_dot, phi, theta, p, q, a_z, seabed, dport, dstbd, dtail)
            c_due = k % n_ctl == 0
            if c_due:
                c_new = update(t, time_at(k + n_ctl) - t, *arguments(
                    (U, seabed, aref, Fh, Mr, Mp),
                    (m_alt, m_depth, m_zdot, m_phi, m_theta, m_p, m_q, m_az, m_dport, m_dstbd, m_dtail),
                    (x, z, z_dot, w, phi, theta, p, q, a_z),
                    (dport, dstbd, dtail, pwm_port, pwm_stbd, pwm_tail)))
            commands[0] = u_port
            commands[1] = u_stbd
            commands[2] = u_tail
            bank_step(dt, t)
            # ... then the new values are what tick k + 1 sees.
            U, seabed, aref, Fh, Mr, Mp, ah, ar, ap = e_new
            x, z, w, phi, p, theta, q = v_state
            z_dot, a_z = v_out
            (m_alt, m_depth, m_zdot, m_phi, m_theta, m_p, m_q, m_az, m_dport, m_dstbd, m_dtail) = s_new
            if c_due:
                u_port, u_stbd, u_tail = c_new
            dport, dstbd, dtail = angles
            pwm_port, pwm_stbd, pwm_tail = duties
            if record:
                rows.append(row(time_at(k + 1)))
        return n_steps, time.perf_counter() - began, rows


#: Column order of :meth:`DirectLedges.run` rows (the master's: every Real output, in SSD and FMU order).
COLUMNS = ("time", "environment.U", "environment.seabed_depth", "environment.altitude_ref", "environment.F_heave",
           "environment.M_roll", "environment.M_pitch", "environment.a_heave", "environment.alpha_roll",
           "environment.alpha_pitch", "vehicle.x", "vehicle.z", "vehicle.z_dot", "vehicle.w",
           "vehicle.phi", "vehicle.theta", "vehicle.p", "vehicle.q", "vehicle.a_z", "sensors.altitude_meas",
           "sensors.depth_meas", "sensors.z_dot_meas", "sensors.phi_meas", "sensors.theta_meas", "sensors.p_meas",
           "sensors.q_meas", "sensors.a_z_meas", "sensors.delta_port_meas", "sensors.delta_stbd_meas",
           "sensors.delta_tail_meas", "controller.u_port", "controller.u_stbd", "controller.u_tail",
           "servos.delta_port", "servos.delta_stbd", "servos.delta_tail", "servos.pwm_port", "servos.pwm_stbd",
           "servos.pwm_tail")


def check_against_master(system, stop_time=2.0):
    """Run the master (in memory) and the direct loop for ``stop_time``; return the mismatching columns.

    An empty list means every recorded value is bit-identical.
    """
    import numpy as np

    from orchestrator.execution import Execution
    from orchestrator.observers import MemoryObserver

    execution = Execution(system)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run(stop_time)
    if not outcome.ok:
        return [f"master run {outcome.status}: {outcome.error}"]
    master = memory.series()
    _, _, rows = DirectLedges(system).run(stop_time, record=True)
    direct = np.array(rows)
    bad = []
    for i, name in enumerate(COLUMNS):
        if name not in master or master[name].shape != direct[:, i].shape or \
                not np.array_equal(master[name].view(np.int64), direct[:, i].copy().view(np.int64)):
            bad.append(name)
    bad += [name for name in master if name not in COLUMNS]
    return bad
