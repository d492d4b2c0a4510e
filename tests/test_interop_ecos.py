"""Ecos (NTNU's C++ co-simulation engine, ``ecospy``): every SSP in ``ssp/`` run unchanged, compared with our master.

Ecos reads the SSD's base step and each component's ``osp:StepSizeHint`` (the controller steps every 4th
base step), hands a slow component's outputs over as our master does (right after its step), and is driven
here as a user would: ``EcosSimulation(ssp_path=..., step_size=0.005)``, ``init()``, ``step(n)`` (a count of
steps: ``step_until`` can stop one step early or late), values read with ``get_real("instance::variable")``
after every step from a listener. Two things differ from our master, and the tests pin both:

* **Parameter bindings.** Ecos applies one *named* parameter set, the one given to ``init(parameter_set=...)``,
  and none by default; our SSPs bind one ``.ssv`` per component (sets named after the components). So the
  runs here set every binding of the SSD (read by our reader) through Ecos's API before ``init()``
  (``set_real``/``set_string``/...), the archive itself unchanged. ``test_ecos_applies_one_named_set_at_init``
  shows what happens otherwise.
* **Time.** Ecos accumulates its time (``t += 0.005``: its clock reads 10.000000000000163 after 2000 steps)
  and passes a constant step size, where our master passes ``t_k = t0 + k·h`` in exact decimals and
  ``t_{k+1} − t_k``. Our FMUs integrate over the step they are given, so the trajectories differ by round-off:
  measured over 10 s of every SSP with our vehicle at most 3.3e-12 relative (``servos.pwm_*``, in %).
  :data:`TOLERANCE` is 1e-10 relative to max(1, |value|). The first value to differ is always
  ``environment.U`` at row 6 (2.8e-17: the speed ramp is a function of time). The systems on the reference's
  linear plant (``ROTVReference.fmu``, the ``paper_*`` SSPs) amplify that round-off steadily (``paper_ledges_pid``:
  5e-14 at 2 s, 1.7e-12 at 4 s, 9e-10 at 8 s, 1.0e-8 at 10 s), so they are held to
  :data:`REFERENCE_PLANT_TOLERANCE`.
* **Exchange order.** Ecos has one, Jacobi's, as our master's default. The ``paper_*`` SSPs declare a
  sequential order in our own SSD annotation (``System.step_order``, docs/MASTER.md), which Ecos ignores:
  those are compared with our master run with Jacobi's exchange, and shown to differ from the sequential run.

And like libcosim and OMSimulator, Ecos initialises all instances together: the sensors' first row
(``altitude_meas``, and ``depth_meas`` where ``z0`` is bound) is computed from the producers' start values and
is not compared (docs/INTEROP.md, section 2.3). Ecos runs in a child process per system (pythonfmu runs one
copy of each slave script per process, and may abort a process at exit; docs/INTEROP.md, section 0).
"""

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
# At collection, before any FMU runs here (an FMU's own pythonfmu copy would shadow the builder's binaries).
from pythonfmu.builder import FmuBuilder

from conftest import ROOT, TEST_FMU_SOURCES
from orchestrator.run.execution import Execution
from orchestrator.cli.export import export_system
from orchestrator.observer.observers import MemoryObserver
from orchestrator.ssp import read_system

try:
    import ecospy  # noqa: F401 - loads libecosc.so, which needs Debian's libtbb12
except (ImportError, OSError) as error:
    pytest.skip(f"Ecos not available ({type(error).__name__}: {error}); `make setup` installs ecospy and libtbb12",
                allow_module_level=True)

H = 0.005          #: s, the base step
STOP = 10.0        #: s simulated per system (the controllers act from 1 s; the first ledges at about 5 s)
STEPS = round(STOP / H)
TOLERANCE = 1e-10  #: relative to max(1, |value|); see the module docstring (measured <= 3.3e-12)
#: The same for systems on the reference's linear plant, whose loop amplifies Ecos's time round-off
#: (measured <= 1.2e-8 at 10 s); an exchange shifted by one step would differ by 1e-3 and more.
REFERENCE_PLANT_TOLERANCE = 1e-6
SYSTEMS = sorted(path.stem for path in (ROOT / "ssp").glob("*.ssp"))

#: Ecos in a child process: ``path steps out identifiers parameters`` -> ``out.npz`` with ``time`` and ``values``
#: (row 0 after ``init()``, then one row per step).
RUNNER = r"""
import json, os, sys
import numpy as np
from ecospy import EcosLib, EcosSimulation, SimulationListener
path, steps, out, identifiers, parameters = sys.argv[1], int(sys.argv[2]), sys.argv[3], *map(json.loads, sys.argv[4:6])
EcosLib.set_log_level("warn")
simulation = EcosSimulation(ssp_path=path, step_size=0.005)
times, rows = [], []
def sample():
    times.append(simulation.get_time())
    rows.append([simulation.get_real(identifier) for identifier in identifiers])
class Recorder(SimulationListener):
    def post(self, info):
        sample()
simulation.add_listener("recorder", Recorder())
setters = {bool: simulation.set_bool, str: simulation.set_string, int: simulation.set_integer,
           float: simulation.set_real}
for identifier, value in parameters.items():
    setters[type(value)](identifier, value)
simulation.init()
sample()
simulation.step(steps)
simulation.terminate()
np.savez(out, time=np.array(times), values=np.array(rows))
sys.stdout.flush(); os._exit(0)   # skip finalisation (pythonfmu 0.7's abort at exit, docs/INTEROP.md section 0)
"""


def run_ecos(archive, columns, parameters, out, steps=STEPS):
    """Ecos's values of ``columns`` (``instance.variable``) with ``parameters`` set before init: ``{column: array}``."""
    identifiers = [column.replace(".", "::", 1) for column in columns]
    done = subprocess.run([sys.executable, "-c", RUNNER, str(Path(archive).resolve()), str(steps), str(out),
                           json.dumps(identifiers), json.dumps(parameters)],
                          capture_output=True, text=True, timeout=300, cwd=out.parent)
    assert done.returncode == 0, done.stderr[-2000:]
    result = np.load(out)
    return {"time": result["time"], **{column: result["values"][:, i] for i, column in enumerate(columns)}}


def bindings(system):
    """Every parameter the SSD binds, as Ecos names it: ``{"instance::name": value}``."""
    return {f"{component.name}::{name}": value for component in system.components
            for name, value in component.parameters.items()}


def run_ours(system, stop=STOP):
    execution = Execution(system)
    memory = MemoryObserver()
    execution.add_observer(memory)
    outcome = execution.run(stop)
    assert outcome.ok, outcome.error
    return memory.series()


def assert_like_ours(ours, theirs, steps=STEPS, tolerance=TOLERANCE):
    """Same rows and times (to Ecos's accumulated time); every output within ``tolerance`` but the sensors' first
    row; returns the largest difference."""
    assert len(theirs["time"]) == len(ours["time"]) == steps + 1
    assert np.abs(theirs["time"] - ours["time"]).max() < 1e-12
    worst = 0.0
    for column in (column for column in ours if column != "time"):
        first = 1 if column.startswith("sensors.") else 0
        difference = np.abs(ours[column] - theirs[column])[first:] / np.maximum(1.0, np.abs(ours[column][first:]))
        assert difference.max() <= tolerance, (column, int(difference.argmax()) + first)
        worst = max(worst, float(difference.max()))
    return worst


@pytest.mark.parametrize("name", SYSTEMS)
def test_every_ssp_runs_unchanged_in_ecos_like_our_master(name, tmp_path):
    archive = ROOT / "ssp" / f"{name}.ssp"
    system = read_system(archive)
    ours = run_ours(replace(system, step_order=()))  # Ecos's exchange: Jacobi's (see the module docstring)
    columns = [column for column in ours if column != "time"]
    assert {"controller.u_port", "servos.delta_port", "vehicle.z"} <= set(columns)
    theirs = run_ecos(archive, columns, bindings(system), tmp_path / "ecos.npz")
    reference_plant = system.component("vehicle").fmu.name == "ROTVReference.fmu"
    assert_like_ours(ours, theirs, tolerance=REFERENCE_PLANT_TOLERANCE if reference_plant else TOLERANCE)
    if system.step_order:  # our sequential exchange is another system, which Ecos does not run
        sequential = run_ours(system)
        assert max(float(np.abs(sequential[column] - theirs[column])[1:].max()) for column in columns) > 1e-6
    # The controller at 50 Hz in Ecos too: its command changes at the rows ours does, only every 4th base step
    # (in gain_schedule the vehicle is too slow for the controller to act in the first 10 s).
    for column in ("controller.u_port", "controller.u_tail"):
        changes = {run: (np.nonzero(u[1:] != u[:-1])[0] + 1).tolist() for run, u in (("ours", ours[column]),
                                                                                   ("ecos", theirs[column]))}
        assert changes["ecos"] == changes["ours"] and all(row % 4 == 1 for row in changes["ecos"]), column


def test_ecos_applies_one_named_set_at_init(tmp_path):
    """Without the bindings set through its API, Ecos runs the FMUs' defaults; ``init(parameter_set=)`` applies
    the one set of that name. gain_schedule binds ``vehicle.z0 = 28.34`` (default 28.84) and
    ``environment.altitude_ref_start = 1.5`` (default 1)."""
    script = r"""
import json, os, sys
from ecospy import EcosLib, EcosSimulation
EcosLib.set_log_level("warn")
found = {}
for chosen in (None, "vehicle", "environment"):
    simulation = EcosSimulation(ssp_path=sys.argv[1], step_size=0.005)
    simulation.init(parameter_set=chosen)
    found[str(chosen)] = [simulation.get_real("vehicle::z0"), simulation.get_real("environment::altitude_ref_start")]
print(json.dumps(found)); sys.stdout.flush(); os._exit(0)
"""
    done = subprocess.run([sys.executable, "-c", script, str(ROOT / "ssp" / "gain_schedule.ssp")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert found == {"None": [28.84, 1.0], "vehicle": [28.34, 1.0], "environment": [28.84, 1.5]}


def test_a_component_replaced_by_a_users_fmu_runs_in_ecos_like_our_master(fmu_dir, tmp_path):
    """The ideal servo of tests/test_replace_component.py (written against pythonfmu alone) in place of ours.

    It uses the controller's command at every base step (no sampling), so the exchange order of a slow
    component's outputs shows: libcosim hands them over 3 base steps later (docs/INTEROP.md section 2.3),
    which would differ by the size of a command (1e-3 rad) from the controller's first action at 1 s. Ecos
    hands them over as our master does: over the first 1.5 s every output agrees within 1e-9 (measured
    1.1e-10). The loop closed through the ideal servo then amplifies Ecos's time round-off (measured: 2.3e-9
    at 2 s, 5.7e-3 at 3 s, 15 mm in vehicle.z by 10 s; the ideal servo makes roll wander, docs/INTEROP.md
    section 2.3), so the comparison stops at 1.5 s.
    """
    from test_replace_component import with_servos

    servo = Path(FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_ideal_servo.py",
                                      dest=tmp_path / "IdealServo.fmu"))
    archive = export_system(with_servos(fmu_dir, servo), tmp_path / "ledges_ideal_servo.ssp")
    system = read_system(archive)
    assert system.component("servos").fmu.name == "IdealServo.fmu"
    ours = run_ours(system, 1.5)
    columns = [column for column in ours if column != "time"]
    theirs = run_ecos(archive, columns, bindings(system), tmp_path / "ecos.npz", steps=300)
    assert ours["controller.u_port"][-1] != 0.0  # the controller acts from 1 s
    assert_like_ours(ours, theirs, steps=300, tolerance=1e-9)


def test_the_documented_ecos_snippet_runs(tmp_path):
    """docs/INTEROP.md's Ecos snippet, run as written (from the project folder) in a child process."""
    from test_interop_fmpy import documented_snippet

    code = documented_snippet("ecos")
    done = subprocess.run([sys.executable, "-c", code + "\nimport os, sys; sys.stdout.flush(); os._exit(0)\n"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120, env={**os.environ})
    assert done.returncode == 0, done.stderr[-2000:]
    words = done.stdout.split()
    assert words[:3] == ["t", "=", "10"] and abs(float(words[-2]) - run_ours(read_system(ROOT / "ssp" /
                                                                                         "ledges.ssp"))["vehicle.z"][-1]) < 1e-9
