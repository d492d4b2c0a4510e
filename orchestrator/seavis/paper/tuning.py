"""The PID's tuning record: read from the PID FMU that ran, or measured on the study's flat-step runs.

The paper tuned its PID "to match the LQR's depth settling time on flat terrain"; that match is
its precondition for comparing the two controllers' actuation and robustness. The PID FMU
carries the record of its own tuning (``resources/pid_gains.json`` for the physical plant,
``resources/pid_gains_reference.json`` for the reference's linear plant, key ``"tuning"``,
written at build time by ``seavis_design.pid_design``). We read it from the FMU packed in the
study's PID system (``<ssp_dir>/<system>.ssp``, member ``resources/PID.fmu``), i.e. from exactly
what ran, and a claim that needs the match is "not comparable: PID not matched" unless the
record says ``"matched": true``.

The study as published runs the reference's own PID, which was never tuned by that rule here.
Its record is *measured* (:func:`measured_tuning`): the same experiment as the physical
tuning (a 0.5 m altitude-reference step at t = 5 s, 5 m/s, flat seabed, 5 cm band), run by
the study's own systems ``flat_step`` and ``flat_step_pid`` through our master, and
"matched" says whether the two settling times agree within 10 %.
"""

import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..icd import ALTITUDE_REF, TIME
from ..metrics import altitude_error
from .measures import deg, reference_steps, settling_time

#: The PID FMU inside a packed system.
PID_MEMBER = "resources/PID.fmu"
#: The tuning record inside the PID FMU, per value of its ``plant`` parameter.
RECORD_FILES = {"physical": "resources/pid_gains.json", "reference": "resources/pid_gains_reference.json"}
#: The paper's pitch objective [rad]: |theta| within 5 degrees.
PITCH_OBJECTIVE = math.radians(5.0)
#: The verdict's reason prefix of a claim that needs the match when the record does not show it.
NOT_MATCHED = "PID not matched"


@dataclass(frozen=True)
class Tuning:
    """One tuning record (or why there is none).

    Attributes
    ----------
    plant : str
        The PID's ``plant`` ("physical", "reference").
    source : str
        Where the record was read ("ssp/ledges_pid.ssp → resources/PID.fmu → resources/pid_gains.json").
    record : dict
        The record's ``"tuning"`` object ({} if it could not be read); times in s, lengths in m.
    error : str
        Why the record could not be read ("" if it was).
    """

    plant: str
    source: str
    record: dict = field(default_factory=dict)
    error: str = ""

    @property
    def matched(self):
        """True only if the record says ``"matched": true``."""
        return self.record.get("matched") is True

    def value(self, *keys):
        """The first of ``keys`` the record has (older records lack the ``_s`` suffix), else None."""
        return next((self.record[k] for k in keys if k in self.record), None)

    @property
    def pid_settling_time(self):
        """The PID's depth settling time in the tuning experiment [s], or None."""
        return self.value("pid_settling_time_s", "pid_settling_time")

    @property
    def lqr_settling_time(self):
        """The LQR's depth settling time in the tuning experiment [s], or None."""
        return self.value("lqr_settling_time_s", "lqr_settling_time")

    def evidence(self):
        """What the record shows, without the verdict: both times, the rule's tolerance, step, band, source."""
        if self.error:
            return f"no tuning record ({self.error})"
        pid, lqr, tol = self.pid_settling_time, self.lqr_settling_time, self.value("tolerance")
        if pid is not None and lqr is not None:
            text = f"PID settles in {pid:.2f} s, LQR in {lqr:.2f} s"
        elif self.record.get("measured"):  # a controller that never settled is a result
            text = ", ".join(f"{who} settles in {value:.2f} s" if value is not None else
                             f"{who} does not settle within the run" for who, value in (("PID", pid), ("LQR", lqr)))
        else:
            text = "settling times not recorded"
        if tol is not None:
            text += f" (rule: within {tol:.0%})"
        step, band = self.value("step_m"), self.value("band_m")
        if step is not None and band is not None:
            text += f", {step:g} m step, {band * 100:g} cm band"
        elif "experiment" in self.record:
            text += f", {self.record['experiment']}"
        pitch = self.value("max_abs_pitch_rad")
        if pitch is not None:
            text += f"; pitch up to {deg(pitch):.2f}° in the tuning run (objective ±{deg(PITCH_OBJECTIVE):g}°)"
        if self.record.get("structure_limited"):
            text += "; the structure cannot meet the rule within the pitch objective"
        reason = self.record.get("reason")
        if reason and not self.matched:
            text += f"; {reason}"
        uncapped = self.record.get("uncapped")
        if isinstance(uncapped, dict) and uncapped.get("pid_settling_time_s") is not None:
            verdict = "matched" if uncapped.get("matched") else "not matched"
            text += (f"; with the altitude scale uncapped ({uncapped.get('scale', float('nan')):.3g}) the PID "
                     f"settles in {uncapped['pid_settling_time_s']:.2f} s, {verdict}")
        return f"{text} [{self.source}]"

    def describe(self):
        """One sentence: "matched: …" or "not matched: …" with :meth:`evidence`."""
        if self.error:
            return self.evidence()
        return f"{'matched' if self.matched else 'not matched'}: {self.evidence()}"

    def as_dict(self):
        """The record for ``claims.json``."""
        return {"plant": self.plant, "source": self.source, "matched": self.matched, "error": self.error,
                "tuning": self.record}


def read_tuning(ssp_path, plant):
    """The tuning record of the PID FMU packed in ``ssp_path`` for ``plant``.

    Parameters
    ----------
    ssp_path : path-like
        A packed system with the PID controller.
    plant : str
        The PID's ``plant`` parameter in that system ("physical", "reference").

    Returns
    -------
    Tuning
        With ``error`` set (and ``matched`` false) if the system, the FMU or the record is missing.
    """
    ssp_path = Path(ssp_path)
    member = RECORD_FILES.get(plant)
    source = f"{ssp_path} → {PID_MEMBER} → {member}"
    if member is None:
        return Tuning(plant, source, error=f"unknown plant {plant!r}")
    try:
        with zipfile.ZipFile(ssp_path) as ssp:
            fmu_bytes = ssp.read(PID_MEMBER)
        with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as fmu:
            data = json.loads(fmu.read(member).decode("utf-8"))
        record = data["tuning"]
        if not isinstance(record, dict):
            raise ValueError("'tuning' is not an object")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as error:
        return Tuning(plant, source, error=f"{type(error).__name__}: {error}")
    return Tuning(plant, source, record)


#: The tuning experiment the measured record uses (the physical tuning's: seavis_design.pid_design).
MEASURED_BAND = 0.05
MEASURED_TOLERANCE = 0.10
#: The roles of a study's tuning experiment.
STEP_ROLES = {"LQR": "flat_step", "PID": "flat_step_pid"}


def step_settling(run):
    """``(step time [s], step [m], settling time [s] or None)`` of the one altitude-reference step of ``run``.

    Raises
    ------
    ValueError
        The run has no results, did not complete, or its reference does not change exactly once.
    """
    if run is None or run.series is None:
        raise ValueError("not run")
    if run.status != "completed":
        raise ValueError(f"the run {run.status}")
    s = run.series
    changes = reference_steps(s)
    if len(changes) != 1:
        raise ValueError(f"{len(changes)} altitude-reference steps, 1 expected")
    row = changes[0]
    rows = np.arange(row, len(s[TIME]))
    step = float(s[ALTITUDE_REF][row] - s[ALTITUDE_REF][row - 1])
    return float(s[TIME][row]), step, settling_time(s[TIME], altitude_error(s), rows, MEASURED_BAND)


def measured_tuning(runs, study_title, systems, note=""):
    """The :class:`Tuning` of a study whose PID was not tuned here, measured on its flat-step runs.

    Parameters
    ----------
    runs : dict
        ``{role: Run}`` of the study (roles :data:`STEP_ROLES`).
    study_title : str
        For the record's source.
    systems : dict
        ``{role: system name}`` of the two runs, for the source.
    note : str
        Why the pair is what it is (said with a mismatch).

    Returns
    -------
    Tuning
        ``plant`` "measured"; ``error`` set when either run cannot be measured.
    """
    source = (f"measured on {systems['flat_step']} and {systems['flat_step_pid']} ({study_title}, this command's "
              f"runs)")
    try:
        times = {}
        for controller, role in STEP_ROLES.items():
            _, step, times[controller] = step_settling(runs.get(role))
    except ValueError as error:
        return Tuning("measured", source, error=f"{role}: {error}")
    lqr, pid = times["LQR"], times["PID"]
    matched = lqr is not None and pid is not None and abs(pid - lqr) <= MEASURED_TOLERANCE * lqr
    record = {"rule": "PID settling time within tolerance (relative) of the LQR's, same plant, same experiment",
              "measured": True, "lqr_settling_time_s": lqr, "pid_settling_time_s": pid, "matched": matched,
              "tolerance": MEASURED_TOLERANCE, "step_m": step, "band_m": MEASURED_BAND,
              "reason": "" if matched else note}
    return Tuning("measured", source, record)
