"""The SeaVis test environment: seabed profile, tow speed, altitude reference, disturbances (paper §V).

Everything is a function of the simulation time ``t`` (seconds since the start
of the run) and the vehicle's along-track position ``x`` only; nothing here
integrates, so the outputs do not depend on the step size except through when
they are sampled. All values are SI (m, m/s, N, N·m).

Seabed (``profile``)
    ``"ledges"``: the test course shipped in ``seavis_core/data/seabed_ledges.csv``
    (0.1 m spacing over 0–200 m: flat at 29.84 m, a 3.55° slope rising 1.07 m
    that tapers over another 0.41 m, a plateau, a 1.02 m downward ledge, a flat,
    a 1.02 m upward ledge, a final flat). ``"flat"``: the constant
    ``flat_depth``. Anything else is the path of a user CSV file with a header
    row and two columns ``x_m, seabed_depth_m``, x strictly increasing (a
    relative path is resolved against the process's working directory, so an
    absolute path is safer). Depth is interpolated linearly in x and held
    constant beyond the ends. Lookup is O(1): index arithmetic on a uniform grid
    (as the shipped file is), bisection otherwise.
Tow speed (``speed_mode``)
    ``"ramp"``: ``U = survey_speed·t/ramp_time`` until ``ramp_time``, then
    ``survey_speed`` (the reference's 200-tick, 1 s ramp). ``"accelerate"``:
    ``U = min(survey_speed, acceleration·t)`` (the gain-scheduling test).
    ``"profile"``: piecewise linear through the breakpoints of
    ``speed_profile``, a string ``"t0:U0;t1:U1;..."`` (times in s, >= 0 and
    strictly increasing; speeds in m/s, >= 0), held at U0 before t0 and at
    the last speed after the last time (the reference's gain-scheduling
    script's ramps and holds). ``speed_profile`` must be empty in the other
    modes.
Altitude reference (``altitude_ref_start``, ``altitude_steps``)
    ``altitude_ref_start`` (1 m; not called ``altitude_ref``, which is the
    output's name) until the first step of ``altitude_steps``, a string
    ``"t1:value1;t2:value2;..."`` (times in s, strictly increasing; values are
    the absolute altitude reference in m from that time on, > 0). Empty: constant.
Disturbances (``disturbance_*``, ``seed``)
    Paper §V-C: ``[F_heave, M_roll, M_pitch] = [gain_heave, gain_roll,
    gain_pitch]·σ·ξ_k`` with ξ_k three independent standard normals, held over
    the k-th hold interval of the time axis, and zero while ``x`` is outside
    ``[disturbance_x_start, disturbance_x_end]``. Interval *k* uses the *k*-th
    draw of ``numpy.random.Generator(PCG64(seed))``, so the disturbance is a
    function of (seed, t, x) only. Hold lengths are ``disturbance_hold`` ±
    ``disturbance_hold_jitter`` (uniform; the reference held each draw 1–3 s,
    i.e. hold 2 s, jitter 1 s); with zero jitter interval *k* is exactly
    ``[k·hold, (k+1)·hold)``. The default σ = 0 switches the disturbances off,
    so nominal scenarios are disturbance-free; the disturbed scenario sets 0.4.
Disturbance reading (``disturbance_reading``)
    What the scaled draws are. ``"acceleration"`` (the default, as the paper's
    reference implementation applied them: added to the accelerations of its
    model): ``[a_heave, α_roll, α_pitch] = [accel_gain_heave, accel_gain_roll,
    accel_gain_pitch]·σ·ξ_k`` in m/s², rad/s², rad/s² (defaults 2 m/s², 15 and
    5 deg/s²: the paper's n = [2N, 15N, 5N] in the reference's units), and the
    force outputs are 0. ``"force"`` (the paper's wording, n a generalised
    force): the forces above, and the acceleration outputs are 0. Both
    readings use the same draws ξ_k for the same seed. The σ of the heave
    acceleration disturbance is ``accel_gain_heave·σ`` (0.8 m/s² at σ = 0.4) in
    the acceleration reading and ``gain_heave·σ/(m + Z_ẇ)`` (0.0069 m/s² on the
    116.3 kg heave inertia) in the force reading. ``"final_script"``: the
    acceleration outputs with the gains of the reference's final simulation
    script, 0.5 m/s², 10·π/180 and 5·π/180 rad/s² per unit draw (its text
    writes π as 3.14, 0.05 % less; shared/reference/README.md, "Disturbance
    test"); the ``disturbance_accel_gain_*`` are then not used. The hold
    and the start of the draws are the usual parameters: the systems that
    bind this reading take them from the reference's logs (3 s from t = 3 s).
"""

import bisect
import csv
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Final, Optional, Union

import numpy as np

from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .parameters import param
from .sensors import validate_seed
from .units import DEG

#: The seabed course shipped with the package (inside every Environment FMU).
LEDGES_CSV = Path(__file__).resolve().parent / "data" / "seabed_ledges.csv"

#: Named profiles accepted by the ``profile`` parameter (anything else is a CSV path).
PROFILE_NAMES = ("ledges", "flat")
#: Values of the ``speed_mode`` parameter.
SPEED_MODES = ("ramp", "accelerate", "profile")
#: Accepted values of ``disturbance_reading`` (module docstring).
DISTURBANCE_READINGS = ("acceleration", "final_script", "force")
#: The reference's final script's accelerations per unit draw: heave [m/s²], roll and pitch [rad/s²].
FINAL_SCRIPT_ACCEL_GAINS: Final = (0.5, 10.0 * DEG, 5.0 * DEG)

#: Times within this many seconds of a hold boundary or a reference step count as past it
#: (absorbs the rounding of accumulated master times such as 400 × 0.005 s).
TIME_TOLERANCE: Final = 1e-9

#: Disturbance intervals drawn per block.
DRAW_BLOCK: Final = 64

#: A file path as the functions below accept it.
StrPath = Union[str, os.PathLike[str]]
#: A (heave, roll, pitch) triple [N, N*m, N*m or m/s^2, rad/s^2, rad/s^2].
Triple = tuple[float, float, float]
#: :meth:`EnvironmentModel.outputs`.
Outputs = tuple[float, float, float, float, float, float, float, float, float]


# -- seabed ---------------------------------------------------------------------
class FlatSeabed:
    """A seabed at constant ``depth`` [m]."""

    def __init__(self, depth: float, source: str = "flat") -> None:
        self.constant = float(depth)
        self.source = source

    def depth(self, x: float) -> float:
        """Seabed depth [m] at along-track position ``x`` [m]."""
        return self.constant


class SeabedProfile:
    """A tabulated seabed, linearly interpolated, held constant beyond the ends.

    Parameters
    ----------
    xs, depths : sequence of float
        Along-track positions [m] (strictly increasing, at least 2) and seabed
        depths [m, positive down].
    source : str
        Where the table came from (for messages).
    """

    #: Relative deviation from a uniform grid (fraction of a cell) still treated as uniform.
    UNIFORM_TOLERANCE: Final = 1e-6

    def __init__(self, xs: Iterable[float], depths: Iterable[float], source: str = "table") -> None:
        self.xs = [float(v) for v in xs]
        self.depths = [float(v) for v in depths]
        self.source = source
        n = len(self.xs)
        if n < 2 or n != len(self.depths):
            raise ParameterError("profile", f"{source}: needs at least two (x, depth) rows of equal length")
        for i in range(n - 1):
            if not self.xs[i + 1] > self.xs[i]:
                raise ParameterError("profile", f"{source}: x must be strictly increasing, but x = "
                                                f"{self.xs[i + 1]!r} follows x = {self.xs[i]!r}")
        self._slopes = [(self.depths[i + 1] - self.depths[i]) / (self.xs[i + 1] - self.xs[i])
                        for i in range(n - 1)]
        self._x0, self._x1 = self.xs[0], self.xs[-1]
        self._d0, self._d1 = self.depths[0], self.depths[-1]
        self._last_cell = n - 2
        cell = (self._x1 - self._x0) / (n - 1)
        self.uniform = all(abs(self.xs[i] - (self._x0 + i * cell)) <= self.UNIFORM_TOLERANCE * cell
                           for i in range(n))
        self._inv_cell = 1.0 / cell

    def depth(self, x: float) -> float:
        """Seabed depth [m] at along-track position ``x`` [m]."""
        if x <= self._x0:
            return self._d0
        if x >= self._x1:
            return self._d1
        xs = self.xs
        if self.uniform:
            i = int((x - self._x0) * self._inv_cell)
            if i > self._last_cell:
                i = self._last_cell
            # One-cell fix-up for the rounding of the index arithmetic.
            if x < xs[i]:
                i -= 1
            elif i < self._last_cell and x >= xs[i + 1]:
                i += 1
        else:
            i = bisect.bisect_right(xs, x) - 1
        return self.depths[i] + (x - xs[i]) * self._slopes[i]


#: Either seabed (:func:`make_seabed`); both have ``depth(x)``.
Seabed = Union[FlatSeabed, SeabedProfile]


def read_profile_csv(path: StrPath) -> SeabedProfile:
    """Read a seabed CSV file (header row, then ``x_m, seabed_depth_m`` rows).

    Returns
    -------
    SeabedProfile

    Raises
    ------
    ParameterError
        Naming ``profile`` and the file, if it cannot be read or is malformed.
    """
    path = Path(path)
    xs: list[float] = []
    depths: list[float] = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:
            rows = list(csv.reader(stream))
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterError("profile", f"cannot read seabed file '{path}': {error}") from None
    first = True
    for line, row in enumerate(rows, start=1):
        cells = [cell.strip() for cell in row]
        if not any(cells):
            continue
        if len(cells) != 2:
            raise ParameterError("profile", f"'{path}' line {line}: expected 2 columns (x_m, seabed_depth_m), "
                                            f"got {len(cells)}")
        try:
            x, depth = float(cells[0]), float(cells[1])
        except ValueError:
            if first:  # the header row
                first = False
                continue
            raise ParameterError("profile", f"'{path}' line {line}: not two numbers: {row!r}") from None
        first = False
        if not (abs(x) < math.inf and abs(depth) < math.inf):
            raise ParameterError("profile", f"'{path}' line {line}: values must be finite, got {row!r}")
        xs.append(x)
        depths.append(depth)
    if len(xs) < 2:
        raise ParameterError("profile", f"'{path}': needs at least two data rows, found {len(xs)}")
    return SeabedProfile(xs, depths, source=f"'{path}'")


def make_seabed(profile: str, flat_depth: float, ledges_csv: StrPath = LEDGES_CSV) -> Seabed:
    """The seabed for the ``profile`` parameter (see module docstring).

    ``ledges_csv`` locates the shipped course; an FMU passes the copy in its own
    resources folder.
    """
    name = profile.strip()
    if name == "ledges":
        return read_profile_csv(ledges_csv)
    if name == "flat":
        return FlatSeabed(flat_depth)
    if not name:
        raise ParameterError("profile", "is empty: use 'ledges', 'flat' or the path of a CSV file")
    path = Path(name).expanduser()
    if not path.is_file():
        raise ParameterError("profile", f"'{name}' is not 'ledges', 'flat' or an existing CSV file "
                                        f"(x_m, seabed_depth_m); no file '{path}'")
    return read_profile_csv(path)


# -- timed values: altitude reference steps, tow speed profile ----------------------
def parse_timed_values(text: str, name: str, quantity: str, form: str) -> list[tuple[str, float, float]]:
    """``"t1:v1;t2:v2;..."`` as ``(entry, time [s], value)`` triples, times finite and strictly increasing.

    Whitespace and empty entries (a trailing ``;``) are ignored. ``quantity`` and ``form`` name the
    value and the format in the messages ("altitude", "'t1:value1;t2:value2', s and m"); the caller
    checks the values' own range.
    """
    entries: list[tuple[str, float, float]] = []
    for entry in text.split(";"):
        entry = entry.strip()
        if not entry:
            continue
        parts = entry.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            t, value = float(parts[0]), float(parts[1])
        except ValueError:
            raise ParameterError(name, f"entry {entry!r} is not 'time:{quantity}' (format {form})") from None
        if not (abs(t) < math.inf and abs(value) < math.inf):
            raise ParameterError(name, f"entry {entry!r}: time and {quantity} must be finite")
        if entries and not t > entries[-1][1]:
            raise ParameterError(name, f"entry {entry!r}: times must be strictly increasing")
        entries.append((entry, t, value))
    return entries


def parse_altitude_steps(text: str, name: str = "altitude_steps") -> tuple[list[float], list[float]]:
    """Parse ``"t1:value1;t2:value2"`` into two lists (times [s], altitudes [m]).

    Whitespace is ignored, as are empty entries (a trailing ``;``); times must
    be finite and strictly increasing, altitudes finite and > 0.
    """
    entries = parse_timed_values(text, name, "altitude", "'t1:value1;t2:value2', s and m")
    for entry, _, value in entries:
        if not value > 0.0:
            raise ParameterError(name, f"entry {entry!r}: the altitude reference must be > 0 m")
    return [t for _, t, _ in entries], [v for _, _, v in entries]


def parse_speed_profile(text: str, name: str = "speed_profile") -> tuple[list[float], list[float]]:
    """Parse ``"t0:U0;t1:U1;..."`` into two lists (times [s], speeds [m/s]); at least one breakpoint.

    Whitespace and empty entries (a trailing ``;``) are ignored; times must be finite, >= 0 and
    strictly increasing, speeds finite and >= 0.
    """
    entries = parse_timed_values(text, name, "speed", "'t0:U0;t1:U1;...', s and m/s")
    for entry, t, speed in entries:
        if not t >= 0.0:
            raise ParameterError(name, f"entry {entry!r}: times must be >= 0 s (time since the start of the run)")
        if not speed >= 0.0:
            raise ParameterError(name, f"entry {entry!r}: the speed must be >= 0 m/s")
    if not entries:
        raise ParameterError(name, "is empty: speed_mode 'profile' needs breakpoints 't0:U0;t1:U1;...' "
                                   "(s, m/s)")
    return [t for _, t, _ in entries], [v for _, _, v in entries]


def profile_speed(times: list[float], speeds: list[float], t: float) -> float:
    """U [m/s] at ``t`` [s]: linear between the breakpoints, held before the first and after the last."""
    if t <= times[0]:
        return speeds[0]
    if t >= times[-1]:
        return speeds[-1]
    i = bisect.bisect_right(times, t)
    t0, t1, u0, u1 = times[i - 1], times[i], speeds[i - 1], speeds[i]
    return u0 + (u1 - u0) * (t - t0) / (t1 - t0)


# -- parameters -----------------------------------------------------------------


@dataclass
class EnvironmentParameters:
    """Parameters of the environment (units SI; string parameters have unit ``None``)."""

    profile: str = param("ledges", None, "seabed: 'ledges' (shipped test course), 'flat' (flat_depth) or the "
                                            "path of a CSV file with header and columns x_m, seabed_depth_m")
    flat_depth: float = param(29.84, "m", "seabed depth of the 'flat' profile (first depth of 'ledges')")
    speed_mode: str = param("ramp", None, "tow speed: 'ramp' (0 to survey_speed over ramp_time), "
                                             "'accelerate' (min(survey_speed, acceleration*t)) or 'profile' "
                                             "(piecewise linear through speed_profile)")
    speed_profile: str = param("", None, "tow speed breakpoints 't0:U0;t1:U1;...' (s, m/s; linear between, held "
                                            "after the last) of speed_mode 'profile'; empty in the other modes")
    survey_speed: float = param(5.0, "m/s", "tow speed after the ramp / final speed when accelerating")
    ramp_time: float = param(1.0, "s", "duration of the linear speed ramp in 'ramp' mode")
    acceleration: float = param(0.1, "m/s2", "constant acceleration in 'accelerate' mode")
    altitude_ref_start: float = param(1.0, "m", "altitude reference above the seabed from the start until "
                                                "the first altitude step (constant without steps)")
    altitude_steps: str = param("", None, "altitude reference steps 't1:value1;t2:value2' (s: absolute "
                                             "altitude in m from that time on); empty = constant altitude_ref_start")
    disturbance_sigma: float = param(0.0, "1", "standard deviation of the normalised disturbance draws "
                                               "(0 = off; the paper's disturbed test uses 0.4)")
    disturbance_gain_heave: float = param(2.0, "N", "heave disturbance force per unit draw")
    disturbance_gain_roll: float = param(15.0, "N.m", "roll disturbance moment per unit draw")
    disturbance_gain_pitch: float = param(5.0, "N.m", "pitch disturbance moment per unit draw")
    disturbance_reading: str = param("acceleration", None, "what the disturbance draws are: 'acceleration' "
                                                              "(the paper's n added to the accelerations: outputs "
                                                              "a_heave, alpha_roll, alpha_pitch with the "
                                                              "disturbance_accel_gain_*; forces 0), "
                                                              "'final_script' (the same outputs with the "
                                                              "reference's final script's gains 0.5 m/s2, "
                                                              "10 and 5 deg/s2 per unit draw) or 'force' "
                                                              "(outputs F_heave, M_roll, M_pitch; accelerations 0)")
    disturbance_accel_gain_heave: float = param(2.0, "m/s2", "heave disturbance acceleration per unit draw "
                                                             "(acceleration reading)")
    disturbance_accel_gain_roll: float = param(15.0 * DEG, "rad/s2", "roll disturbance angular acceleration "
                                                                    "per unit draw (acceleration reading; "
                                                                    "15 deg/s2)")
    disturbance_accel_gain_pitch: float = param(5.0 * DEG, "rad/s2", "pitch disturbance angular acceleration "
                                                                    "per unit draw (acceleration reading; "
                                                                    "5 deg/s2)")
    disturbance_hold: float = param(2.0, "s", "mean time each disturbance draw is held")
    disturbance_hold_jitter: float = param(0.0, "s", "hold times are uniform in disturbance_hold +/- this "
                                                     "(0 = fixed; the reference held 1-3 s: 1)")
    disturbance_x_start: float = param(52.0, "m", "disturbances act while disturbance_x_start <= x")
    disturbance_x_end: float = param(148.0, "m", "... and x <= disturbance_x_end")
    seed: float = param(0.0, "1", "seed of the disturbance generator (whole number >= 0)")

    def validate(self) -> "EnvironmentParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(f.default, str):
                if not isinstance(value, str):
                    raise ParameterError(f.name, f"must be a string, got {value!r}")
            else:
                require_finite(f.name, value)
        if self.speed_mode.strip() not in SPEED_MODES:
            raise ParameterError("speed_mode", f"must be one of {', '.join(map(repr, SPEED_MODES))}, "
                                               f"got {self.speed_mode!r}")
        if self.speed_mode.strip() == "profile":
            parse_speed_profile(self.speed_profile)
        elif self.speed_profile.strip():
            raise ParameterError("speed_profile", f"is set but speed_mode is {self.speed_mode!r}: set speed_mode "
                                                  f"to 'profile' or leave speed_profile empty")
        require_non_negative("survey_speed", self.survey_speed)
        require_non_negative("ramp_time", self.ramp_time)
        require_positive("acceleration", self.acceleration)
        require_positive("altitude_ref_start", self.altitude_ref_start)
        if self.disturbance_reading.strip() not in DISTURBANCE_READINGS:
            raise ParameterError("disturbance_reading", f"must be one of "
                                                        f"{', '.join(map(repr, DISTURBANCE_READINGS))}, got "
                                                        f"{self.disturbance_reading!r}")
        require_non_negative("disturbance_sigma", self.disturbance_sigma)
        require_positive("disturbance_hold", self.disturbance_hold)
        require_non_negative("disturbance_hold_jitter", self.disturbance_hold_jitter)
        if self.disturbance_hold_jitter >= self.disturbance_hold:
            raise ParameterError("disturbance_hold_jitter", f"must be < disturbance_hold "
                                                            f"({self.disturbance_hold!r} s), got "
                                                            f"{self.disturbance_hold_jitter!r}")
        if self.disturbance_x_end < self.disturbance_x_start:
            raise ParameterError("disturbance_x_end", f"must be >= disturbance_x_start "
                                                      f"({self.disturbance_x_start!r} m), got "
                                                      f"{self.disturbance_x_end!r}")
        validate_seed("seed", self.seed)
        return self


# -- disturbances -------------------------------------------------------------------
class DisturbanceSequence:
    """Piecewise-constant Gaussian draws on the time axis (see module docstring).

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.Generator(PCG64(seed))``.
    hold, jitter : float
        Mean hold time and its uniform half-spread [s], ``0 <= jitter < hold``.
    """

    def __init__(self, seed: float, hold: float, jitter: float = 0.0) -> None:
        self._rng = np.random.Generator(np.random.PCG64(int(seed)))
        self.hold = float(hold)
        self.jitter = float(jitter)
        self._draws: list[tuple[float, ...]] = []  # ξ_k, one (heave, roll, pitch) triple per interval
        self._bounds: list[float] = [0.0]  # start of interval k; the last entry ends the last drawn interval
        self._cursor = 0

    def _extend(self) -> None:
        normals: list[list[float]] = self._rng.standard_normal((DRAW_BLOCK, 3)).tolist()
        uniforms: list[float] = self._rng.random(DRAW_BLOCK).tolist()
        for triple, u in zip(normals, uniforms):
            k = len(self._draws)
            self._draws.append(tuple(triple))
            if self.jitter:
                self._bounds.append(self._bounds[k] + self.hold + self.jitter * (2.0 * u - 1.0))
            else:
                self._bounds.append((k + 1) * self.hold)

    def draw(self, k: int) -> tuple[float, ...]:
        """The k-th standard-normal triple ξ_k (heave, roll, pitch)."""
        while k >= len(self._draws):
            self._extend()
        return self._draws[k]

    def interval(self, t: float) -> int:
        """Index of the hold interval containing time ``t`` [s] (0 for t < 0)."""
        t = t + TIME_TOLERANCE
        bounds = self._bounds
        k = self._cursor
        if k + 1 < len(bounds) and bounds[k] <= t < bounds[k + 1]:
            return k
        while bounds[-1] <= t:
            self._extend()
        k = max(0, bisect.bisect_right(bounds, t) - 1)
        self._cursor = k
        return k

    def bounds(self, k: int) -> tuple[float, float]:
        """Start and end time [s] of the k-th hold interval."""
        self.draw(k)
        return self._bounds[k], self._bounds[k + 1]

    def at(self, t: float) -> tuple[float, ...]:
        """ξ at time ``t`` [s]."""
        return self.draw(self.interval(t))


# -- the environment ----------------------------------------------------------------
class EnvironmentModel:
    """Seabed, tow speed, altitude reference and disturbances as functions of (t, x).

    Parameters
    ----------
    params : EnvironmentParameters, optional
        Validated on construction; a bad profile raises
        :class:`~seavis_core.errors.ParameterError` naming ``profile``.
    ledges_csv : path, optional
        Where the shipped ``ledges`` course is (default: next to this module).
    """

    def __init__(self, params: Optional[EnvironmentParameters] = None, ledges_csv: StrPath = LEDGES_CSV) -> None:
        self.params = (params or EnvironmentParameters()).validate()
        P = self.params
        self.seabed = make_seabed(P.profile, P.flat_depth, ledges_csv)
        self._accelerate = P.speed_mode.strip() == "accelerate"
        #: ``(times, speeds)`` of speed_mode 'profile', else None.
        self._speed_profile = parse_speed_profile(P.speed_profile) if P.speed_mode.strip() == "profile" else None
        self._speed = P.survey_speed
        self._ramp_time = P.ramp_time
        self._acceleration = P.acceleration
        self._ref0 = P.altitude_ref_start
        self._step_times, self._step_values = parse_altitude_steps(P.altitude_steps)
        self._sigma = P.disturbance_sigma
        #: ``"acceleration"`` or ``"force"``: what :meth:`disturbance` returns (module docstring).
        self.reading = P.disturbance_reading.strip()
        if self.reading == "force":
            gains = (P.disturbance_gain_heave, P.disturbance_gain_roll, P.disturbance_gain_pitch)
        elif self.reading == "final_script":
            gains = FINAL_SCRIPT_ACCEL_GAINS
        else:
            gains = (P.disturbance_accel_gain_heave, P.disturbance_accel_gain_roll, P.disturbance_accel_gain_pitch)
        self._gains: tuple[float, ...] = tuple(gain * P.disturbance_sigma for gain in gains)
        self._x_start, self._x_end = P.disturbance_x_start, P.disturbance_x_end
        self.disturbances = DisturbanceSequence(validate_seed("seed", P.seed), P.disturbance_hold,
                                                P.disturbance_hold_jitter)

    def speed(self, t: float) -> float:
        """Tow speed U [m/s] at time ``t`` [s]."""
        if self._speed_profile is not None:
            return profile_speed(*self._speed_profile, t)
        if t <= 0.0:
            return 0.0
        if self._accelerate:
            u = self._acceleration * t
            return u if u < self._speed else self._speed
        if t >= self._ramp_time:
            return self._speed
        return self._speed * t / self._ramp_time

    def altitude_reference(self, t: float) -> float:
        """Altitude reference [m] at time ``t`` [s]."""
        times = self._step_times
        if not times:
            return self._ref0
        i = bisect.bisect_right(times, t + TIME_TOLERANCE)
        return self._step_values[i - 1] if i else self._ref0

    def disturbance(self, t: float, x: float) -> Triple:
        """The disturbance at time ``t`` and position ``x``, in the units of :attr:`reading`.

        Returns
        -------
        tuple of float
            ``(F_heave [N], M_roll [N·m], M_pitch [N·m])`` in the force reading,
            ``(a_heave [m/s²], α_roll [rad/s²], α_pitch [rad/s²])`` in the acceleration reading
            (heave positive down, roll starboard down, pitch nose up).
        """
        if self._sigma == 0.0 or not (self._x_start <= x <= self._x_end):
            return 0.0, 0.0, 0.0
        heave, roll, pitch = self.disturbances.at(t)
        g = self._gains
        return g[0] * heave, g[1] * roll, g[2] * pitch

    def outputs(self, t: float, x: float) -> Outputs:
        """All outputs at time ``t`` [s] and position ``x`` [m].

        Returns
        -------
        tuple of float
            ``(U, seabed_depth, altitude_ref, F_heave, M_roll, M_pitch, a_heave, alpha_roll, alpha_pitch)``
            in m/s, m, m, N, N·m, N·m, m/s², rad/s², rad/s² (the three of the other reading 0).
        """
        n_heave, n_roll, n_pitch = self.disturbance(t, x)
        if self.reading == "force":
            return (self.speed(t), self.seabed.depth(x), self.altitude_reference(t),
                    n_heave, n_roll, n_pitch, 0.0, 0.0, 0.0)
        return (self.speed(t), self.seabed.depth(x), self.altitude_reference(t),
                0.0, 0.0, 0.0, n_heave, n_roll, n_pitch)
