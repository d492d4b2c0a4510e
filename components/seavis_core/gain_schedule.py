"""Gains tabulated on a speed grid and interpolated in the flow speed U at run time (pure Python).

The controller cores (:mod:`seavis_core.lqr`, :mod:`seavis_core.paper_lqr`, :mod:`seavis_core.pid`)
read their gains through :class:`GainSchedule` at every control step, so it allocates nothing there;
:func:`check_speed_range` holds a controller's operating range to the grid.
"""

from bisect import bisect_right
from typing import Sequence

from .controller_parameters import ControllerParameters
from .errors import ParameterError, require_positive


class GainSchedule:
    """Gain matrices on a speed grid, linearly interpolated in U (pure Python).

    Parameters
    ----------
    speeds : sequence of float
        Strictly increasing grid speeds [m/s].
    gains : sequence of sequence of sequence of float
        One ``rows × columns`` matrix per speed (SI units of the table).

    Notes
    -----
    :meth:`interpolate` writes into :attr:`current` (preallocated), clamping U
    to the grid; it allocates nothing.
    """

    def __init__(self, speeds: Sequence[float], gains: Sequence[Sequence[Sequence[float]]]) -> None:
        self.speeds: list[float] = [float(s) for s in speeds]
        self.gains: list[list[list[float]]] = [[[float(v) for v in row] for row in matrix] for matrix in gains]
        if len(self.speeds) < 1 or len(self.speeds) != len(self.gains):
            raise ValueError("gain table: need one gain matrix per speed and at least one speed")
        if any(b <= a for a, b in zip(self.speeds, self.speeds[1:])):
            raise ValueError("gain table: speeds must be strictly increasing")
        shape = (len(self.gains[0]), len(self.gains[0][0]))
        for matrix in self.gains:
            if len(matrix) != shape[0] or any(len(row) != shape[1] for row in matrix):
                raise ValueError("gain table: all gain matrices must have the same shape")
        self.rows, self.columns = shape
        self.current: list[list[float]] = [list(row) for row in self.gains[0]]

    @property
    def lowest(self) -> float:
        """Lowest grid speed [m/s]."""
        return self.speeds[0]

    @property
    def highest(self) -> float:
        """Highest grid speed [m/s]."""
        return self.speeds[-1]

    def interpolate(self, U: float) -> list[list[float]]:
        """Gains at flow speed ``U`` [m/s] (clamped to the grid), into :attr:`current`."""
        speeds = self.speeds
        if U <= speeds[0] or len(speeds) == 1:
            self._copy(self.gains[0])
            return self.current
        if U >= speeds[-1]:
            self._copy(self.gains[-1])
            return self.current
        i = bisect_right(speeds, U) - 1
        w = (U - speeds[i]) / (speeds[i + 1] - speeds[i])
        lo, hi, out = self.gains[i], self.gains[i + 1], self.current
        for r in range(self.rows):
            lo_r, hi_r, out_r = lo[r], hi[r], out[r]
            for c in range(self.columns):
                out_r[c] = lo_r[c] + w * (hi_r[c] - lo_r[c])
        return out

    def _copy(self, matrix: list[list[float]]) -> None:
        for r in range(self.rows):
            self.current[r][:] = matrix[r]



def check_speed_range(params: ControllerParameters, schedule: GainSchedule) -> None:
    """Raise :class:`ParameterError` if the grid does not cover ``enable_speed``..``max_speed``.

    Only for gains interpolated in U: the reference's per-bin gains cover every U >= 0, so their
    cores do not call it and may run with ``enable_speed`` = 0 (acting at U = 0, as its scripts did).
    """
    require_positive("enable_speed", params.enable_speed)
    if params.enable_speed < schedule.lowest:
        raise ParameterError("enable_speed", f"{params.enable_speed!r} m/s is below the gain table's "
                                             f"lowest speed {schedule.lowest!r} m/s")
    if params.max_speed > schedule.highest:
        raise ParameterError("max_speed", f"{params.max_speed!r} m/s is above the gain table's highest speed "
                                          f"{schedule.highest!r} m/s (grid {schedule.lowest!r}.."
                                          f"{schedule.highest!r} m/s)")

