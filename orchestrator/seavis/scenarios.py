"""The project's systems, described in Python and written as SSPs.

Every system has the five ICD instances (``/work/shared/ICD.md``), in the order
the master initialises them::

    environment (Environment.fmu) -> vehicle (ROTV.fmu or ROTVReference.fmu) -> sensors (Sensors.fmu)
        -> controller (LQR.fmu or PID.fmu, osp:StepSizeHint 0.02 s) -> servos (Servos.fmu)

Every controller says which design runs: the LQR binds ``design`` and
``design_model`` ("cascaded" on "physical": the servo-aware design for the
nonlinear ROTV; "paper" on "reference": the paper's LQR, on the reference's
linear model, with ``paper_gains``), the PID binds ``plant`` (whose tuning it
carries) and ``gains``, so each run's ``run.json`` records it. The
``paper_*`` systems are the paper's study as the reference simulated it: the
reference's linear model (``ROTVReference.fmu``) with its roll and pitch rows
read as its simulator read them, exact sensors, the reference's own LQR and
PID as its scripts ran them, the final script's disturbances, and the
script's sequential loop as the exchange order (:data:`REFERENCE_SETUP`,
:data:`REFERENCE_STEP_ORDER`).

joined by all the ICD connections (:data:`ICD_CONNECTIONS`). Each component's
connectors are read from its FMU's ``modelDescription.xml`` (all inputs and
outputs with their units, plus the parameters the scenario binds), so the SSD
always matches the FMUs.

A scenario is data (:class:`Scenario`): a name, the controller FMU, the stop
time and parameter values per instance on top of :func:`nominal_parameters`.
To add one, append to :data:`SCENARIOS`, e.g.::

    add_scenario(Scenario("ledges_disturbed", "LQR, ledges course, disturbances from x = 52 m to 148 m",
                          parameters={"environment": {"disturbance_sigma": 0.4, "disturbance_hold_jitter": 1.0}}))

The vehicle's initial depth ``z0`` follows from the environment's seabed
profile at ``x0`` minus the initial altitude reference, unless a scenario sets
it.

Stop time of the ledges course
------------------------------
The environment ramps the tow speed linearly from 0 to 5 m/s over the first
second (the paper's 200 ticks), so the vehicle starting at x0 = 5 m is at
``x(t) = 7.5 + 5 (t - 1)`` m for t >= 1 s. The shipped profile
(``components/seavis_core/data/seabed_ledges.csv``) has its features at
11.7-43.1 m (the slope and its taper), 69.4-74.3 m (the downward ledge) and
110.1-115.0 m (the upward ledge). The paper's 100 m course (1 s ramp + 20 s at
5 m/s = 21 s, the "21 s simulated" of the performance notes) ends at
x = 107.5 m, just *before* the upward ledge. We use **25 s** (x = 127.5 m), so
the run covers every feature of the profile plus 2.5 s (12.5 m) of flat after
the upward ledge for the controllers to settle. ``--stop-time 21`` reproduces
the paper's shorter run.

``build_all()`` (what ``python -m orchestrator build-ssp`` calls) writes the
human-readable sources ``ssp/<name>/SystemStructure.ssd`` and
``ssp/<name>/resources/<instance>.ssv``, and packs ``ssp/<name>.ssp`` with the
FMUs.
"""

import bisect
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

from ..errors import InputError, Problem
from ..ssp.writer import write_sources, write_ssp, unit_definitions_from_fmus
from ..ssp.builder import SystemBuilder
from ..model.system import System

ROOT = Path(__file__).resolve().parents[2]
#: The shipped seabed profile of the ledges course (x [m], seabed depth [m]).
LEDGES_PROFILE = ROOT / "components" / "seavis_core" / "data" / "seabed_ledges.csv"

BASE_STEP = 0.005          #: 200 Hz (ICD)
CONTROLLER_STEP = 0.02     #: 50 Hz (ICD)
COURSE_STOP_TIME = 25.0    #: see the module docstring
#: Prefix of the systems of the paper's study as published (reference plant, the paper's controllers).
PAPER_PREFIX = "paper_"
#: The vehicle FMUs: the nonlinear ROTV, and the reference implementation's linear model.
PHYSICAL_VEHICLE, REFERENCE_VEHICLE = "ROTV", "ROTVReference"
START_X = 5.0              #: the reference vehicle started at x = 5 m ...
START_ALTITUDE = 1.0       #: ... 1 m above the seabed
SURVEY_SPEED = 5.0         #: m/s
RAMP_TIME = 1.0            #: s

#: How the reference's final script ran every step of its loop (shared/reference/README.md, "How the reference
#: simulated it"): its simulator read the roll and pitch rows as rad/s^2, and its controllers were fed the
#: simulator's exact states (no noise, no ADC). Bound in every system on the reference plant.
REFERENCE_SETUP = {
    "vehicle": {"angular_rows": "as simulated"},
    "sensors": {"sonar_sigma": 0.0, "depth_sigma": 0.0, "z_dot_sigma": 0.0, "imu_angle_sigma": 0.0,
                "imu_rate_sigma": 0.0, "imu_accel_sigma": 0.0, "flap_sigma": 0.0, "adc_bits": 0.0},
}
#: The reference's loop within one 200 Hz tick: read the state, control, advance the servos, then integrate the
#: plant with the servos' new angles. The systems on the reference plant declare it as their (sequential)
#: exchange order; a master that ignores the declaration runs them Jacobi (docs/PAPER.md).
REFERENCE_STEP_ORDER = ("environment", "sensors", "controller", "servos", "vehicle")

#: ``source -> targets`` for every connection of the ICD.
ICD_CONNECTIONS = (
    ("environment.U", ("vehicle.U", "controller.U")),
    ("environment.seabed_depth", ("sensors.seabed_depth",)),
    ("environment.altitude_ref", ("controller.altitude_ref",)),
    ("environment.F_heave", ("vehicle.F_heave",)),
    ("environment.M_roll", ("vehicle.M_roll",)),
    ("environment.M_pitch", ("vehicle.M_pitch",)),
    ("environment.a_heave", ("vehicle.a_heave",)),
    ("environment.alpha_roll", ("vehicle.alpha_roll",)),
    ("environment.alpha_pitch", ("vehicle.alpha_pitch",)),
    ("vehicle.x", ("environment.x",)),
    *((f"vehicle.{name}", (f"sensors.{name}",)) for name in ("z", "z_dot", "phi", "theta", "p", "q", "a_z")),
    *((f"sensors.{name}_meas", (f"controller.{name}_meas",))
      for name in ("altitude", "z_dot", "phi", "theta", "p", "q")),
    *((f"controller.u_{flap}", (f"servos.u_{flap}",)) for flap in ("port", "stbd", "tail")),
    *((f"servos.delta_{flap}", (f"vehicle.delta_{flap}", f"sensors.delta_{flap}"))
      for flap in ("port", "stbd", "tail")),
)


# -- the seabed -----------------------------------------------------------------

def _read_profile(path):
    xs, depths = [], []
    with open(path, newline="") as handle:
        rows = csv.reader(handle)
        next(rows)
        for row in rows:
            if row:
                xs.append(float(row[0]))
                depths.append(float(row[1]))
    return xs, depths


def seabed_depth_at(x, profile="ledges", flat_depth=29.84):
    """Seabed depth [m] under ``x`` for an environment ``profile`` ('ledges', 'flat' or a CSV path)."""
    if profile == "flat":
        return float(flat_depth)
    xs, depths = _read_profile(LEDGES_PROFILE if profile == "ledges" else Path(profile))
    if x <= xs[0]:
        return depths[0]
    if x >= xs[-1]:
        return depths[-1]
    i = bisect.bisect_right(xs, x)
    x0, x1, d0, d1 = xs[i - 1], xs[i], depths[i - 1], depths[i]
    return d0 + (d1 - d0) * (x - x0) / (x1 - x0)


# -- the scenarios --------------------------------------------------------------

def nominal_parameters(x0=START_X, altitude=START_ALTITUDE, speed=SURVEY_SPEED, profile="ledges"):
    """Parameter values per instance of the nominal ledges run (no disturbances)."""
    return {
        "environment": {
            "profile": profile,
            "speed_mode": "ramp",
            "survey_speed": speed,
            "ramp_time": RAMP_TIME,
            "altitude_ref_start": altitude,
            "disturbance_sigma": 0.0,
            "seed": 0.0,
        },
        "vehicle": {"x0": x0},  # z0 follows from the profile, see Scenario.parameter_values
        "sensors": {"seed": 0.0},
        "controller": {},
        "servos": {},
    }


@dataclass(frozen=True)
class Scenario:
    """A system of the project as data.

    Attributes
    ----------
    name : str
        System name, also the file names ``ssp/<name>.ssp`` and ``ssp/<name>/``.
    description : str
        One line for reports.
    controller : str
        The controller FMU's name: ``"LQR"`` or ``"PID"``.
    vehicle : str
        The vehicle FMU's name: ``"ROTV"`` (nonlinear) or ``"ROTVReference"`` (the reference's linear
        model); it also chooses the controller's design (:func:`controller_parameters`).
    stop_time : float
        ``DefaultExperiment`` stop time [s].
    parameters : mapping
        ``{instance: {parameter: value}}`` on top of :func:`nominal_parameters`.
    base : mapping
        Keyword arguments of :func:`nominal_parameters` (``x0``, ``altitude``,
        ``speed``, ``profile``).
    step_order : sequence of str
        Empty: the master's Jacobi exchange. Else the instances in the order a sequential
        exchange steps them each base tick (:data:`REFERENCE_STEP_ORDER`).
    """

    name: str
    description: str
    controller: str = "LQR"
    vehicle: str = PHYSICAL_VEHICLE
    stop_time: float = COURSE_STOP_TIME
    parameters: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    base: Mapping[str, object] = field(default_factory=dict)
    step_order: Sequence[str] = ()

    def parameter_values(self):
        """``{instance: {parameter: value}}``: nominal values, the controller's design, this scenario's, ``z0``."""
        values = nominal_parameters(**self.base)
        values["controller"].update(controller_parameters(self.controller, self.vehicle))
        if self.vehicle == REFERENCE_VEHICLE:
            for instance, settings in REFERENCE_SETUP.items():
                values[instance].update(settings)
        for instance, overrides in self.parameters.items():
            values.setdefault(instance, {}).update(overrides)
        environment, vehicle = values["environment"], values["vehicle"]
        if "z0" not in vehicle:
            seabed = seabed_depth_at(vehicle.get("x0", START_X), environment.get("profile", "ledges"),
                                     environment.get("flat_depth", 29.84))
            vehicle["z0"] = round(seabed - environment.get("altitude_ref_start", START_ALTITUDE), 12)
        return values


def icd_system(scenario: Scenario, fmu_dir="fmus") -> System:
    """The five-instance ICD system of ``scenario`` with its FMUs from ``fmu_dir``."""
    fmu_dir = Path(fmu_dir)
    values = scenario.parameter_values()
    builder = SystemBuilder(scenario.name, description=scenario.description, stop_time=scenario.stop_time,
                            base_step=BASE_STEP, step_order=tuple(scenario.step_order))
    builder.add("environment", fmu_dir / "Environment.fmu", parameters=values["environment"])
    builder.add("vehicle", fmu_dir / f"{scenario.vehicle}.fmu", parameters=values["vehicle"])
    builder.add("sensors", fmu_dir / "Sensors.fmu", parameters=values["sensors"])
    builder.add("controller", fmu_dir / f"{scenario.controller}.fmu", step_size=CONTROLLER_STEP,
                parameters=values["controller"])
    builder.add("servos", fmu_dir / "Servos.fmu", parameters=values["servos"])
    unknown = set(values) - {"environment", "vehicle", "sensors", "controller", "servos"}
    if unknown:
        raise InputError([Problem(f"scenario '{scenario.name}'", instance, "is not an ICD instance",
                                  "use environment, vehicle, sensors, controller or servos")
                          for instance in sorted(unknown)])
    for source, targets in ICD_CONNECTIONS:
        builder.connect(source, *targets)
    return builder.build()


def controller_parameters(controller, vehicle, lqr_gains="final_script"):
    """The design parameters ``controller`` (``"LQR"``, ``"PID"``) binds on ``vehicle``'s plant.

    On the nonlinear ROTV the LQR is the servo-aware cascaded design and the PID carries the gains
    tuned on that plant. On the reference's linear model both are the reference's own, as its
    scripts ran them: the paper's LQR with the script's per-bin K (``paper_gains``:
    ``lqr_gains``), and the reference's PID with its per-bin gains (``gains = "reference_script"``)
    (docs/CONTROLLERS.md).
    """
    reference = vehicle == REFERENCE_VEHICLE
    if controller == "LQR":
        if reference:
            return {"design": "paper", "design_model": "reference", "paper_gains": lqr_gains}
        return {"design": "cascaded", "design_model": "physical"}
    if controller == "PID":
        return {"plant": "reference", "gains": "reference_script"} if reference else {"plant": "physical"}
    return {}


#: name -> Scenario; ``build_all`` writes every one.
SCENARIOS: Dict[str, Scenario] = {}


def add_scenario(scenario: Scenario) -> Scenario:
    """Register ``scenario`` in :data:`SCENARIOS` (a name can be registered once)."""
    if scenario.name in SCENARIOS:
        raise ValueError(f"scenario {scenario.name!r} is already defined")
    SCENARIOS[scenario.name] = scenario
    return scenario


add_scenario(Scenario("ledges", "Gain-scheduled LQR on the ledges course at 5 m/s, nominal (no disturbances)"))
add_scenario(Scenario("ledges_pid", "PID baseline on the ledges course at 5 m/s, nominal (no disturbances)",
                      controller="PID"))


# -- the paper's Sec. V experiments (run together by `python -m orchestrator paper`, see docs/PAPER.md) --------

#: Paper Sec. V-A: the 100 m course from x = 5 m, 1 s ramp + 20 s at 5 m/s; ends at x = 107.5 m, before the
#: upward ledge. The ``ledges`` systems keep their 25 s default; the paper runs pass this as the stop time.
PAPER_COURSE_STOP_TIME = 21.0

#: Paper Sec. V-C: n = [0, 0, 2N, 15N, 5N, 0] with N ~ N(0, 0.4), from x = 52 m to 148 m; each draw held
#: 2 s +/- 1 s (the reference held 1-3 s); one seed for both controllers, so both meet the same draws.
#: Read as the reference applied them: added to the accelerations (``disturbance_reading``
#: "acceleration"), 2N m/s^2 in heave and 15N, 5N deg/s^2 in roll and pitch (shared/reference/README.md,
#: "Disturbance test"); the force gains are the older reading's (N, N.m), inactive in this one.
DISTURBANCE_PARAMETERS = {
    "disturbance_sigma": 0.4,
    "disturbance_reading": "acceleration",
    "disturbance_accel_gain_heave": 2.0,
    "disturbance_accel_gain_roll": math.radians(15.0),
    "disturbance_accel_gain_pitch": math.radians(5.0),
    "disturbance_gain_heave": 2.0,
    "disturbance_gain_roll": 15.0,
    "disturbance_gain_pitch": 5.0,
    "disturbance_hold": 2.0,
    "disturbance_hold_jitter": 1.0,
    "disturbance_x_start": 52.0,
    "disturbance_x_end": 148.0,
    "seed": 1.0,
}
#: The disturbances as the reference's final script applied them (``disturbance_reading`` "final_script":
#: 0.5 N m/s^2 in heave, 10 N and 5 N deg/s^2 in roll and pitch, N ~ N(0, 0.4)), timed as its logged disturbed
#: runs show: their heave acceleration jumps every 600 ticks (3 s) from tick 600 (t = 3.0 s, x = 17.5 m) on and
#: is zero before, i.e. the script drew at ticks that are multiples of 600 (a noise frequency of 1/3 Hz, the value
#: its gain-scheduling script has) starting from zero draws, not once a second as its committed text says. The
#: hold and the start are read off shared/reference/logs (docs/PAPER.md), not tuned.
SCRIPT_DISTURBANCE_PARAMETERS = {
    "disturbance_sigma": 0.4,
    "disturbance_reading": "final_script",
    "disturbance_hold": 3.0,
    "disturbance_hold_jitter": 0.0,
    "disturbance_x_start": 17.5,
    "disturbance_x_end": 148.0,
    "seed": 1.0,
}
#: x = 7.5 + 5 (30 - 1) = 152.5 m: the whole disturbed stretch (to 148 m, reached at t = 29.1 s) is covered.
DISTURBED_STOP_TIME = 30.0

#: Paper Sec. V-D on the physical plant (gain_schedule, gain_schedule_pid): flat seabed, 0 -> 5 m/s, five "depth reference changes of -0.5 m". Depth is positive down,
#: so -0.5 m of depth is 0.5 m shallower: the *altitude* reference rises by 0.5 m at each step. The steps come
#: when U = 1, 2, 3, 4, 5 m/s (every 32 s at 5/160 m/s^2, 5 m/s reached with the last step), each followed by
#: 32 s (30 s after the last) to settle; from 1.5 m to 4.0 m altitude the vehicle stays between 25.8 m and
#: 28.3 m depth over the 29.84 m seabed.
GAIN_SCHEDULE_ACCELERATION = 5.0 / 160.0
GAIN_SCHEDULE_STEP_TIMES = (32.0, 64.0, 96.0, 128.0, 160.0)
GAIN_SCHEDULE_ALTITUDE_START = 1.5
GAIN_SCHEDULE_ALTITUDE_STEP = 0.5
GAIN_SCHEDULE_STOP_TIME = 190.0


def gain_schedule_steps(times=GAIN_SCHEDULE_STEP_TIMES, start=GAIN_SCHEDULE_ALTITUDE_START,
                        step=GAIN_SCHEDULE_ALTITUDE_STEP):
    """The environment's ``altitude_steps`` string: altitude ``start + k*step`` from ``times[k-1]`` on."""
    return ";".join(f"{t!r}:{start + (k + 1) * step!r}" for k, t in enumerate(times))


#: Paper Sec. V-D as the reference ran it (its Gain_Scheduling.py; shared/reference/README.md, "Gain-scheduling
#: test"), the set-up of the reference plant's gain-schedule systems: the vehicle held at x = 57 m over the ledges
#: profile's plateau (flat at 28.353 m from x = 44 m to 69 m), 3.996 m above it; U 0 for 1 s, then five 7 s ramps
#: of 1/7 m/s^2 each followed by a 3 s hold (5 m/s from 48 s); the altitude reference 3.5, 3.0, 2.5, 2.0, 1.5 m
#: from t = 1, 11, 21, 31, 41 s (steps of -0.5 m at U = 0, 1, 2, 3, 4 m/s); the run ends at 51 s. The controllers
#: act from t = 1 s at any U (enable_speed 0: the reference's bins start at U = 0).
REFERENCE_GAIN_SCHEDULE_X0 = 57.0
REFERENCE_GAIN_SCHEDULE_ALTITUDE_START = 3.996
REFERENCE_GAIN_SCHEDULE_SPEED_BREAKPOINTS = ((0.0, 0.0), (1.0, 0.0), *(
    (t, float(k + 1)) for k, start in enumerate((1.0, 11.0, 21.0, 31.0, 41.0)) for t in (start + 7.0, start + 10.0)))
REFERENCE_GAIN_SCHEDULE_STEP_TIMES = (1.0, 11.0, 21.0, 31.0, 41.0)
REFERENCE_GAIN_SCHEDULE_STOP_TIME = 51.0


def speed_profile_text(breakpoints):
    """The environment's ``speed_profile`` string ``"t0:U0;t1:U1;..."`` of ``(time, speed)`` pairs."""
    return ";".join(f"{t!r}:{u!r}" for t, u in breakpoints)


def reference_gain_schedule_parameters(controller):
    """``{instance: {parameter: value}}`` of the reference plant's gain-schedule run with ``controller``."""
    return {"environment": {"speed_mode": "profile",
                            "speed_profile": speed_profile_text(REFERENCE_GAIN_SCHEDULE_SPEED_BREAKPOINTS),
                            "altitude_steps": gain_schedule_steps(REFERENCE_GAIN_SCHEDULE_STEP_TIMES, 4.0, -0.5)},
            "vehicle": {"stationary": True},
            "controller": {"enable_speed": 0.0,
                           **({"paper_gains": "gain_scheduling_script"} if controller == "LQR" else {})}}


#: The tuning experiment on flat terrain (the paper matched the PID to the LQR's depth settling time there):
#: 5 m/s, altitude reference 1 m, +0.5 m at t = 5 s, 30 s (seavis_design.pid_design's experiment).
FLAT_STEP_TIME, FLAT_STEP_SIZE, FLAT_STEP_STOP_TIME = 5.0, 0.5, 30.0


def controller_label(controller, vehicle):
    """How a description names the controller on ``vehicle``'s plant."""
    if vehicle == REFERENCE_VEHICLE:
        return "The reference's LQR (paper's weights)" if controller == "LQR" else "The reference's own PID"
    return "Gain-scheduled LQR" if controller == "LQR" else "PID baseline"


def add_paper_scenarios(vehicle, prefix):
    """The paper's Sec. V experiments on ``vehicle`` (systems ``prefix + name``), LQR and PID each.

    On the reference plant every system also takes :data:`REFERENCE_SETUP`, the reference's sequential
    exchange (:data:`REFERENCE_STEP_ORDER`) and the final script's disturbances; on the physical plant
    the paper's reading of the disturbances (:data:`DISTURBANCE_PARAMETERS`).
    """
    reference = vehicle == REFERENCE_VEHICLE
    plant = (", the reference's linear plant as its script simulated it (exact sensors, sequential loop)"
             if reference else "")
    order = REFERENCE_STEP_ORDER if reference else ()
    if reference:
        disturbance, disturbed = (SCRIPT_DISTURBANCE_PARAMETERS, "as the reference's final script applied them "
                                  "(0.5N m/s2, 10N, 5N deg/s2, each draw held 3 s as in its logs) from x = 17.5 m")
    else:
        disturbance, disturbed = (DISTURBANCE_PARAMETERS, "added to the accelerations from x = 52 m to 148 m "
                                  "(sigma 0.4, held 2 s +/- 1 s, seed 1)")
    controllers = (("LQR", ""), ("PID", "_pid"))
    if prefix:
        for controller, suffix in controllers:
            add_scenario(Scenario(
                f"{prefix}ledges{suffix}", f"{controller_label(controller, vehicle)} on the ledges course at 5 m/s, "
                f"nominal (no disturbances){plant}", controller=controller, vehicle=vehicle, step_order=order))
    for controller, suffix in controllers:
        add_scenario(Scenario(
            f"{prefix}ledges_disturbed{suffix}",
            f"{controller_label(controller, vehicle)} on the ledges course at 5 m/s, paper Sec. V-C disturbances "
            f"{disturbed}{plant}", controller=controller, vehicle=vehicle, stop_time=DISTURBED_STOP_TIME,
            parameters={"environment": dict(disturbance)}, step_order=order))
    for controller, suffix in controllers:
        name, label = f"{prefix}gain_schedule{suffix}", controller_label(controller, vehicle)
        if reference:  # as the reference's script ran it (REFERENCE_GAIN_SCHEDULE_*)
            add_scenario(Scenario(
                name, f"{label}, paper Sec. V-D as the reference ran it: held at x = 57 m over the plateau, U 0 -> "
                f"5 m/s in 1 m/s ramps and holds, five -0.5 m altitude-reference steps at 0, 1, 2, 3, 4 m/s{plant}",
                controller=controller, vehicle=vehicle, stop_time=REFERENCE_GAIN_SCHEDULE_STOP_TIME,
                base={"x0": REFERENCE_GAIN_SCHEDULE_X0, "altitude": REFERENCE_GAIN_SCHEDULE_ALTITUDE_START},
                parameters=reference_gain_schedule_parameters(controller), step_order=order))
        else:
            add_scenario(Scenario(
                name, f"{label}, paper Sec. V-D: flat seabed, accelerating 0 -> 5 m/s, five +0.5 m "
                f"altitude-reference steps (depth -0.5 m) at 1, 2, 3, 4, 5 m/s",
                controller=controller, vehicle=vehicle, stop_time=GAIN_SCHEDULE_STOP_TIME,
                base={"profile": "flat", "altitude": GAIN_SCHEDULE_ALTITUDE_START},
                parameters={"environment": {"speed_mode": "accelerate", "acceleration": GAIN_SCHEDULE_ACCELERATION,
                                            "altitude_steps": gain_schedule_steps()}}))
    for controller, suffix in controllers:
        add_scenario(Scenario(
            f"{prefix}flat_step{suffix}",
            f"{controller_label(controller, vehicle)}, the tuning experiment: flat seabed, 5 m/s, a "
            f"{FLAT_STEP_SIZE} m altitude-reference step at t = {FLAT_STEP_TIME} s{plant}",
            controller=controller, vehicle=vehicle, stop_time=FLAT_STEP_STOP_TIME,
            base={"profile": "flat"},
            parameters={"environment": {"altitude_steps": f"{FLAT_STEP_TIME!r}:{START_ALTITUDE + FLAT_STEP_SIZE!r}"}},
            step_order=order))


add_paper_scenarios(PHYSICAL_VEHICLE, "")
add_paper_scenarios(REFERENCE_VEHICLE, PAPER_PREFIX)


def build_system(name, fmu_dir="fmus") -> System:
    """The system of the registered scenario ``name``."""
    if name not in SCENARIOS:
        raise InputError.single("scenarios", name, "is not a known scenario",
                                f"use one of: {', '.join(sorted(SCENARIOS))}")
    return icd_system(SCENARIOS[name], fmu_dir)


def build_all(fmu_dir="fmus", ssp_dir="ssp", names: Optional[Sequence[str]] = None) -> List[Path]:
    """Write ``ssp/<name>/`` sources and pack ``ssp/<name>.ssp`` for every scenario (or ``names``).

    Returns the archive paths written. Every scenario that can be built is
    written; the problems of the others are raised together afterwards as one
    :class:`InputError`. Unchanged inputs leave the files byte-identical (and
    untouched).
    """
    ssp_dir = Path(ssp_dir)
    written, problems = [], []
    for name in (names if names is not None else list(SCENARIOS)):
        try:
            system = build_system(name, fmu_dir)
            units = unit_definitions_from_fmus(system)
            write_sources(system, ssp_dir / name, units)
            written.append(write_ssp(system, ssp_dir / f"{name}.ssp", units=units))
        except InputError as error:
            problems.extend(error.problems)
    if problems:
        raise InputError(problems)
    return written
