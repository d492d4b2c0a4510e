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

The FMUs run some cores compiled (by mypyc or Cython, ``build_fmus.COMPILED_CORES``),
which only import under their real package name ``seavis_core``. The same loop
with those compiled cores runs in a process of its own (the caller's may hold
the FMUs' copies of ``seavis_core``)::

    python benchmarks/direct_loop.py --compiled-cores --stop-time 21 --repeat 5 --json [--check]

assembles in a temporary folder a ``seavis_core`` package from the sources of
``components/seavis_core`` plus the extensions of :func:`build_fmus.compiled_core`,
imports it as ``seavis_core`` (:func:`compiled_core_package`, which fails unless
every compiled module really is the extension), times ``--repeat`` runs after a
warm-up and, with ``--check``, compares its recorded rows with those of the
pure-source loop (``bench_seavis_core``) in the same process, bit for bit.
"""

import argparse
import importlib
import importlib.util
import json
import shutil
import sys
import sysconfig
import tempfile
import time
import zipfile
from dataclasses import fields
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_DIR = ROOT / "components" / "seavis_core"
CORE_NAME = "bench_seavis_core"
#: The package name the mypyc-compiled cores import under (and the FMUs use).
COMPILED_NAME = "seavis_core"
#: The core modules the loop steps.
LOOP_MODULES = ("environment", "vehicle", "sensors", "servo", "lqr", "pid")


def core():
    """The ``seavis_core`` package from components/, imported as :data:`CORE_NAME`."""
    if CORE_NAME in sys.modules:
        return sys.modules[CORE_NAME]
    spec = importlib.util.spec_from_file_location(CORE_NAME, CORE_DIR / "__init__.py",
                                                  submodule_search_locations=[str(CORE_DIR)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[CORE_NAME] = module
    spec.loader.exec_module(module)
    for name in LOOP_MODULES:
        importlib.import_module(f"{CORE_NAME}.{name}")
    return module


def _build_fmus():
    """``components/build_fmus.py``, imported by path (it puts components/ on ``sys.path``; that is undone)."""
    if "build_fmus" in sys.modules:
        return sys.modules["build_fmus"]
    saved = list(sys.path)
    sys.path.insert(0, str(ROOT / "components"))
    try:
        import build_fmus
    finally:
        sys.path[:] = saved
    return build_fmus


def compiled_core_package(folder):
    """Assemble ``seavis_core`` with its compiled cores in ``folder`` and import it as :data:`COMPILED_NAME`.

    The package is the sources of ``components/seavis_core`` plus, for every module of
    ``build_fmus.COMPILED_CORES``, the extension files of ``build_fmus.compiled_core``
    (compiled once into ``build/compiled/``). Only for a process of its own: it refuses to run
    where a ``seavis_core`` is imported already (an FMU's copy, say).

    Returns
    -------
    (module, dict)
        The package, and ``{module: file}`` of its compiled modules as imported.

    Raises
    ------
    RuntimeError
        If ``seavis_core`` is imported already, or a compiled module was imported from anything
        but its extension (``__file__`` not ending with the interpreter's ``EXT_SUFFIX``).
    build_fmus.CompileError
        If a compiler is missing or cannot compile a module.
    """
    loaded = sorted(m for m in sys.modules if m == COMPILED_NAME or m.startswith(COMPILED_NAME + "."))
    if loaded:
        raise RuntimeError(f"{COMPILED_NAME} is imported in this process already ({', '.join(loaded)}): "
                           f"run the compiled cores in a process of their own")
    build_fmus = _build_fmus()
    package = Path(folder) / COMPILED_NAME
    shutil.copytree(CORE_DIR, package, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.pyd"))
    compiled = tuple(build_fmus.COMPILED_CORES)
    for module in compiled:
        for extension in build_fmus.compiled_core(module):
            shutil.copy2(extension, package / extension.name)
    # Imported from the folder by location, so that no seavis_core on sys.path (components/) can win.
    spec = importlib.util.spec_from_file_location(COMPILED_NAME, package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[COMPILED_NAME] = module
    spec.loader.exec_module(module)
    for name in sorted(set(LOOP_MODULES) | set(compiled)):
        importlib.import_module(f"{COMPILED_NAME}.{name}")
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    files = {name: getattr(sys.modules[f"{COMPILED_NAME}.{name}"], "__file__", None) or "" for name in compiled}
    wrong = {name: f for name, f in files.items()
             if not f.endswith(suffix) or Path(f).resolve().parent != package.resolve()}
    if wrong:
        raise RuntimeError("these seavis_core modules should be the compiled extensions (*" + suffix + ") in "
                           + str(package) + " but were imported from: "
                           + ", ".join(f"{name}: {f or '(no __file__)'}" for name, f in wrong.items()))
    return module, files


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

    def __init__(self, system, cores=None):
        """``cores``: the ``seavis_core`` package to step (default :func:`core`, the pure sources)."""
        c = self.cores = core() if cores is None else cores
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
        # The pure sources' signature, which the compiled cores share (a compiled method may have none).
        sources = core()
        update = (sources.lqr.LQRController if Path(ctl.source or str(ctl.fmu)).stem == "LQR"
                  else sources.pid.PIDController).update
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
            from orchestrator.algorithm.reference import decimal_ticks  # the master's exact tick times
        except ImportError:  # an older master: round(t0 + k*h, 12)
            def decimal_ticks(t0, h):
                return None

        c = self.cores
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

    from orchestrator.run.execution import Execution
    from orchestrator.observer.observers import MemoryObserver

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


def mismatching_columns(rows, reference):
    """The :data:`COLUMNS` in which two recorded runs differ in any bit (all of them if their lengths differ)."""
    import numpy as np

    a, b = np.array(rows, dtype=np.float64), np.array(reference, dtype=np.float64)
    if a.shape != b.shape:
        return [f"(rows: {a.shape} against {b.shape})"]
    return [name for i, name in enumerate(COLUMNS)
            if not np.array_equal(a[:, i].copy().view(np.int64), b[:, i].copy().view(np.int64))]


def main(argv=None):
    """Time the direct loop of an SSP's system (pure sources, or ``--compiled-cores``); print the times."""
    parser = argparse.ArgumentParser(description="The ledges scenario's model cores stepped directly, without FMI.")
    parser.add_argument("--ssp", default=str(ROOT / "ssp" / "ledges.ssp"))
    parser.add_argument("--stop-time", type=float, default=None, help="default: the system's stop time")
    parser.add_argument("--repeat", type=int, default=5, help="measured runs, after one warm-up")
    parser.add_argument("--compiled-cores", action="store_true",
                        help="step seavis_core with the modules of build_fmus.COMPILED_CORES compiled as in the FMUs")
    parser.add_argument("--check", action="store_true",
                        help="compare the recorded rows bit for bit: the compiled cores' against the pure "
                             "sources' (in this process); the pure sources' against the master")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))  # the orchestrator
    from orchestrator.ssp import read_system

    with tempfile.TemporaryDirectory(prefix="seavis_direct_") as tmp:
        system = read_system(Path(args.ssp), work_dir=Path(tmp) / "system")
        stop = system.stop_time if args.stop_time is None else args.stop_time
        out = {"variant": "compiled_cores" if args.compiled_cores else "pure_sources", "ssp": str(args.ssp),
               "stop_time": stop, "repeat": args.repeat, "python": sys.version.split()[0]}
        if args.compiled_cores:
            cores, out["compiled_modules"] = compiled_core_package(Path(tmp) / "cores")
        else:
            cores = core()
        direct = DirectLedges(system, cores)
        out["warm_up_s"] = direct.run(stop)[1]
        times = []
        for _ in range(args.repeat):
            steps, seconds, _ = direct.run(stop)
            times.append(seconds)
        out.update(steps=steps if times else int(round((stop - system.start_time) / system.base_step)), times=times)
        if times:
            out["best"] = min(times)
        if args.check:
            if args.compiled_cores:
                out["checked_against"] = "pure-source direct loop (bench_seavis_core), same process"
                rows = direct.run(stop, record=True)[2]
                out["mismatching_columns"] = mismatching_columns(rows, DirectLedges(system).run(stop, record=True)[2])
            else:
                out["checked_against"] = "our master (in memory)"
                out["mismatching_columns"] = check_against_master(system, stop)
            out["bit_identical"] = not out["mismatching_columns"]
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key}: {value}")
    return 0 if out.get("bit_identical", True) else 1


if __name__ == "__main__":
    sys.exit(main())
