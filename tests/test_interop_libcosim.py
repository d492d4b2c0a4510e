"""Our SSPs run unchanged in libcosim (libcosimpy) at the ICD rates and match our master.

Findings these tests pin down (docs/INTEROP.md, tests/interop.py):

* ``ssp/ledges.ssp`` and ``ssp/ledges_pid.ssp`` load in libcosim as archives,
  as extracted folders and as the extracted ``SystemStructure.ssd``; libcosim
  takes the 5 ms base step from ``osp:FixedStepAlgorithm`` and steps the
  controller every 4th base step from its ``osp:StepSizeHint``.
* The ``.ssv`` parameter bindings reach the FMUs: the shipped values show in
  libcosim's first row (``vehicle.x0 = 5``, ``vehicle.z0 = 28.84``; they equal
  the FMU defaults), and so do values that differ from every default (Real and
  String bindings, seeds).
* Exchange order: libcosim hands a slow component's outputs to the consumers
  at the *end* of its macro step (``t_k + n·h``), ours right after the step
  (``t_k + h``). Our servos sample their command at 50 Hz instants aligned with
  the controller's, so every plant variable agrees to round-off from the first
  step on, and the recorded ``controller.u_*`` columns are ours delayed by
  exactly 3 base steps.
* Step sizes: both masters pass ``communicationStepSize = t_{k+n} - t_k`` (the
  difference of the two correctly rounded time points, so that ``t + dt`` is
  exactly the next point), so with the same exchanged values the results are
  bit-identical: every plant variable from the first step on, the controller
  commands after the 3-step shift. (Before our master adopted that convention
  it passed ``n·h``, and the trajectories differed by round-off, which the
  closed loop amplified to millimetres over the course.)
* At ``t0`` outputs that an FMU computes from its inputs when it leaves
  initialisation mode differ (``sensors.*`` always; ``vehicle.a_z`` if a
  disturbance acts at ``t0``): libcosim leaves initialisation mode with every
  input set from the producers' *start* values (pythonfmu slaves compute their
  outputs only when leaving initialisation mode), ours initialises in SSD
  order. A consumer stepping from ``t0`` with such a value differs in row 1
  too; states do not (they integrate the post-initialisation outputs in both).

Every libcosim run is made in its own process (:func:`run_libcosim_isolated`):
libcosim deletes its extracted FMUs when an execution ends, and pythonfmu
would reuse that deleted copy's slave module for any later instance of the
same FMU in this process (docs/INTEROP.md, "One process, one copy").
"""

import zipfile

import numpy as np
import pytest
from conftest import TEST_FMU_SOURCES
from fmpy import read_model_description
# Imported at collection, before any FMU runs in this process: a pythonfmu FMU puts its own copy of the
# pythonfmu package (without the binaries the builder needs) first on sys.path.
from pythonfmu.builder import FmuBuilder

from orchestrator.ssp.builder import SystemBuilder
from orchestrator.cli.export import export_system
from interop import compare_series, libcosim_version, run_libcosim_isolated
from orchestrator.results.read import load_series
from orchestrator.run.runner import RunTimes, run_system
from orchestrator.seavis.icd import TRAJECTORY_COLUMNS as TRAJECTORY_VARIABLES
from orchestrator.seavis.scenarios import Scenario, icd_system
from orchestrator.ssp import read_system

pytest.importorskip("libcosimpy")

STOP = 10.0            #: s simulated per comparison run
H = 0.005              #: base step (ICD)
N = int(round(STOP / H))
#: Relative tolerance where values may differ in the last digits: the first row (initialisation differs,
#: test_initial_rows_...), and printed numbers.
TOLERANCE = 1e-6
#: Absolute, SI units (m, rad): for the documented snippet's printed values.
PHYSICAL_TOLERANCE = {"vehicle.x": 1e-3, "vehicle.z": 1e-3, "vehicle.theta": 1e-3, "vehicle.phi": 1e-3,
                      "servos.delta_port": 1e-3, "servos.delta_stbd": 1e-3, "servos.delta_tail": 1e-3,
                      "controller.u_port": 1e-3, "controller.u_stbd": 1e-3, "controller.u_tail": 1e-3}
CONTROLLER = ("controller.u_port", "controller.u_stbd", "controller.u_tail")
SYSTEMS = ("ledges", "ledges_pid")


@pytest.fixture(scope="module")
def ours(ssp_dir, tmp_path_factory):
    """System name -> our master's results (results.csv as series) for STOP seconds."""
    out = {}
    for name in SYSTEMS:
        folder = tmp_path_factory.mktemp(f"ours_{name}")
        outcome, folder = run_system(read_system(ssp_dir / f"{name}.ssp"), folder,
                                     times=RunTimes(stop_time=STOP), progress=False, report=False)
        assert outcome.status == "completed", outcome.error
        out[name] = load_series(folder / "results.csv")
    return out


@pytest.fixture(scope="module")
def theirs(ssp_dir, tmp_path_factory):
    """System name -> libcosim's run of the unchanged archive."""
    return {name: run_libcosim_isolated(ssp_dir / f"{name}.ssp", tmp_path_factory.mktemp(f"libcosim_{name}"),
                                        stop_time=STOP)
            for name in SYSTEMS}


def test_libcosim_version():
    assert libcosim_version() == "0.11.2"  # the libcosim inside libcosimpy 0.0.6; update the docs if it changes


@pytest.mark.parametrize("name", SYSTEMS)
def test_archive_runs_unchanged_at_the_icd_rates(theirs, ours, name):
    run = theirs[name]
    assert run.base_step == H
    assert run.step_sizes == {"environment": H, "vehicle": H, "sensors": H, "servos": H, "controller": 0.02}
    assert list(run.series) == list(ours[name])  # the same columns, in the same order, as our results.csv
    assert len(run.series["time"]) == N + 1 and run.series["time"][-1] == STOP
    assert all(np.isfinite(values).all() for values in run.series.values())


@pytest.mark.parametrize("name", SYSTEMS)
def test_controller_steps_at_50_hz_in_libcosim(theirs, name):
    run = theirs[name]
    for variable in CONTROLLER:
        # the time-series observer samples a component when it completes a step
        assert run.sample_steps[variable].tolist() == list(range(0, N + 1, 4))
        changes = np.flatnonzero(np.diff(run.series[variable])) + 1
        assert len(changes) > 100  # the controller is on from t = 1 s
        assert set(changes % 4) == {0}  # its outputs change only every 4th base step
    assert run.sample_steps["servos.delta_port"].tolist() == list(range(N + 1))


@pytest.mark.parametrize("name", SYSTEMS)
def test_our_controller_also_changes_every_4th_step(ours, name):
    for variable in CONTROLLER:
        changes = np.flatnonzero(np.diff(ours[name][variable])) + 1
        assert len(changes) > 100 and set(changes % 4) == {1}  # recorded right after its step at t_4m


def _failures(differences, tolerances):
    """The differences above their tolerance: ``tolerances`` is a relative tolerance or {variable: absolute}."""
    if isinstance(tolerances, dict):
        return [str(d) for d in differences.values() if d.max_abs > tolerances[d.variable]]
    return [str(d) for d in differences.values() if not d.within(tolerances)]


@pytest.mark.parametrize("name", SYSTEMS)
def test_plant_trajectories_match_ours(theirs, ours, name):
    """Same step sizes, same exchanged values: every plant variable is bit-identical from the first step on."""
    plant = [v for v in ours[name] if v != "time" and v not in CONTROLLER]
    exact = compare_series(ours[name], theirs[name].series, plant, first_row=1)
    assert _failures(exact, {v: 0.0 for v in plant}) == []


@pytest.mark.parametrize("name", SYSTEMS)
def test_controller_commands_are_ours_delayed_by_three_base_steps(theirs, ours, name):
    shifted = compare_series(ours[name], theirs[name].series, CONTROLLER, shift=3)
    assert _failures(shifted, {v: 0.0 for v in CONTROLLER}) == []
    unshifted = compare_series(ours[name], theirs[name].series, CONTROLLER)
    assert max(d.max_abs for d in unshifted.values()) > 1e-3  # the shift is real, not a no-op
    for variable in CONTROLLER:  # before libcosim's first transfer the command is the initial one
        assert theirs[name].series[variable][:4].tolist() == [ours[name][variable][0]] * 4


@pytest.mark.parametrize("name", SYSTEMS)
def test_initial_rows_differ_only_in_the_sensor_outputs(theirs, ours, name):
    first = {v: (ours[name][v][0], theirs[name].series[v][0]) for v in ours[name] if v != "time"}
    differing = {v for v, (a, b) in first.items() if abs(a - b) > TOLERANCE * max(1.0, abs(a))}
    assert differing and all(v.startswith("sensors.") for v in differing), differing
    # libcosim's sensors left initialisation with the environment's start value seabed_depth = 0
    assert theirs[name].series["sensors.altitude_meas"][0] == pytest.approx(0.0 - 28.84, abs=0.05)


@pytest.mark.parametrize("name", SYSTEMS)
def test_shipped_bindings_in_libcosims_first_row(theirs, name):
    series = theirs[name].series
    assert series["vehicle.x"][0] == 5.0 and series["vehicle.z"][0] == 28.84  # resources/vehicle.ssv
    assert series["environment.seabed_depth"][0] == 29.84  # the 'ledges' profile under x0 = 5 m


@pytest.fixture(scope="module")
def rebound(fmu_dir, tmp_path_factory):
    """A ledges variant whose .ssv values all differ from the FMU defaults: (ours, libcosim, defaults)."""
    folder = tmp_path_factory.mktemp("rebound")
    scenario = Scenario("rebound", "bindings that differ from every FMU default", stop_time=1.0,
                        parameters={"vehicle": {"x0": 12.0},
                                    "environment": {"profile": "flat", "flat_depth": 31.0, "altitude_ref_start": 2.0,
                                                    "disturbance_sigma": 0.3, "seed": 3.0,
                                                    "disturbance_x_start": 0.0, "disturbance_hold": 0.2},
                                    "sensors": {"seed": 7.0}})
    system = icd_system(scenario, fmu_dir)
    archive = export_system(system, folder / "rebound.ssp")
    outcome, results = run_system(read_system(archive), folder / "ours", progress=False, report=False)
    assert outcome.status == "completed"
    defaults = {(c.name, v.name): v.start for c in system.components
                for v in read_model_description(str(c.fmu)).modelVariables}
    return load_series(results / "results.csv"), run_libcosim_isolated(archive, folder / "libcosim").series, defaults


def test_non_default_bindings_reach_libcosim(rebound):
    ours, theirs, defaults = rebound
    assert float(defaults[("vehicle", "x0")]) != 12.0 and defaults[("environment", "profile")] != "flat"
    assert theirs["vehicle.x"][0] == 12.0                  # ssv:Real
    assert theirs["vehicle.z"][0] == 29.0                  # z0 = flat_depth - altitude_ref_start
    assert theirs["environment.seabed_depth"][0] == 31.0   # ssv:String profile="flat" and flat_depth
    assert theirs["environment.altitude_ref"][0] == 2.0
    plant = [v for v in ours if v != "time" and v not in CONTROLLER]
    # The disturbance acts from t0 here, so vehicle.a_z at t0 depends on an input (libcosim: the start value
    # a_heave = 0, see test_initial_rows_...); the sensors step from t0 with it, so they differ in row 1 too.
    states = [v for v in plant if not v.startswith("sensors.") and v != "vehicle.a_z"]
    assert [str(d) for d in compare_series(ours, theirs, states, first_row=1).values() if d.max_abs != 0.0] == []
    # the seeds too: same disturbances, same noise
    assert [str(d) for d in compare_series(ours, theirs, plant, first_row=2).values() if d.max_abs != 0.0] == []
    assert np.ptp(theirs["environment.a_heave"]) > 0       # the disturbances are on (read as accelerations)


def test_extracted_folder_and_ssd_run_like_the_archive(ssp_dir, tmp_path):
    folder = tmp_path / "ledges"
    with zipfile.ZipFile(ssp_dir / "ledges.ssp") as archive:
        archive.extractall(folder)
    variables = list(TRAJECTORY_VARIABLES)
    reference = run_libcosim_isolated(ssp_dir / "ledges.ssp", tmp_path / "archive", 1.5, variables).series
    for source in (folder, folder / "SystemStructure.ssd"):
        run = run_libcosim_isolated(source, tmp_path / source.name, 1.5, variables).series
        for variable in variables:
            assert np.array_equal(run[variable], reference[variable]), (source, variable)


def test_sources_folder_without_fmus_is_refused(ssp_dir, tmp_path):
    """ssp/<name>/ holds the SSD and .ssv sources only (the FMUs are in the archive)."""
    with pytest.raises(RuntimeError, match="libcosim"):
        run_libcosim_isolated(ssp_dir / "ledges", tmp_path / "out", 0.1)


# -- the exchange order, exactly ---------------------------------------------------

@pytest.fixture(scope="module")
def stamps(tmp_path_factory):
    """a (200 Hz) -> b (50 Hz) -> c (200 Hz), three Stamp FMUs: y = end time of the last step."""
    folder = tmp_path_factory.mktemp("stamps")
    fmu = FmuBuilder.build_FMU(TEST_FMU_SOURCES / "seavis_test_stamp.py", dest=folder / "Stamp.fmu")
    system = (SystemBuilder("stamps", stop_time=0.2).add("a", fmu).add("b", fmu, step_size=0.02).add("c", fmu)
              .connect("a.y", "b.u").connect("b.y", "c.u").build())
    archive = export_system(system, folder / "stamps.ssp")
    outcome, results = run_system(read_system(archive), folder / "ours", progress=False, report=False)
    assert outcome.status == "completed"
    return load_series(results / "results.csv"), run_libcosim_isolated(archive, folder / "libcosim").series


def test_communication_points_and_step_sizes(stamps):
    """Both masters pass currentCommunicationPoint t_k = k*h correctly rounded and communicationStepSize
    t_{k+n} - t_k (so that t + dt is the next point exactly)."""
    ours, theirs = stamps
    n = len(ours["time"]) - 1
    points = [k * 5 / 1000 for k in range(n + 5)]  # correctly rounded k * 0.005
    steps = [points[k + 1] - points[k] for k in range(n)]
    assert ours["a.t"][1:].tolist() == theirs["a.t"][1:].tolist() == points[:n]
    assert ours["a.dt"][1:].tolist() == theirs["a.dt"][1:].tolist() == steps
    assert len(set(steps)) > 1  # 0.005 is not exact in binary: the differences vary by an ulp
    slow = [points[k + 4] - points[k] for k in range(0, n, 4)]
    assert theirs["b.dt"][4::4].tolist() == slow and ours["b.dt"][1::4].tolist() == slow[:len(ours["b.dt"][1::4])]


def _ticks(seconds):
    return np.rint(np.asarray(seconds) / H).astype(int)


def test_exchange_order_slow_to_fast(stamps):
    """The value b computes in its step from t_4m reaches c at tick 4m+1 (ours) or 4m+4 (libcosim)."""
    ours, theirs = stamps
    n = len(ours["time"]) - 1
    # c.u_seen in row k+1 is what c stepped with at tick k; b.y is the end time of b's step (in ticks)
    ours_seen = _ticks(ours["c.u_seen"][1:])
    theirs_seen = _ticks(theirs["c.u_seen"][1:])
    k = np.arange(n)
    assert ours_seen.tolist() == np.where(k == 0, 0, 4 * ((k - 1) // 4) + 4).tolist()
    assert theirs_seen.tolist() == (4 * (k // 4)).tolist()
    # ours gives c the value stamped t_4m+4 from tick 4m+1 on, i.e. 3 base steps before libcosim does
    assert ours_seen[1:n - 3].tolist() == theirs_seen[4:n].tolist()


def test_exchange_order_fast_to_slow_is_the_same(stamps):
    """b (50 Hz) steps at t_4m with a's output of t_4m in both masters."""
    ours, theirs = stamps
    n = len(ours["time"]) - 1
    # ours records b right after its step at tick 4m (row 4m+1), libcosim when it ends (row 4m+4)
    ours_input = _ticks(ours["b.u_seen"][1::4])
    theirs_input = _ticks(theirs["b.u_seen"][4::4])
    assert ours_input.tolist() == list(range(0, n, 4))
    assert theirs_input.tolist() == list(range(0, n, 4))
    assert _ticks(ours["a.y"]).tolist() == _ticks(theirs["a.y"]).tolist() == list(range(n + 1))


def test_documented_libcosim_snippet_runs(ssp_dir, ours):
    """docs/INTEROP.md section 2.1, as written: prints our master's x and z at 10 s."""
    import re
    import subprocess
    import sys

    from test_interop_fmpy import documented_snippet

    code = documented_snippet("libcosim", [('"ssp/ledges.ssp"', repr(str(ssp_dir / "ledges.ssp")))])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    match = re.fullmatch(r"t = 10 s: vehicle.x = (\S+) m, vehicle.z = (\S+) m\n", done.stdout)
    assert match, done.stdout
    for value, variable in ((match.group(1), "vehicle.x"), (match.group(2), "vehicle.z")):
        assert float(value) == pytest.approx(ours["ledges"][variable][-1], abs=PHYSICAL_TOLERANCE[variable])
