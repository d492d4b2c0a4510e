"""Steps the reference's two controller cores share: its speed bins, the switch-on test and the saturation.

:class:`~seavis_core.reference_pid.ReferencePIDController` and
:class:`~seavis_core.paper_lqr.PaperLQRController` take them from here, so that the LQR FMU, which runs the
paper's LQR, does not ship the reference's PID.
"""

from bisect import bisect_right


def speed_bin(edges, U):
    """Index of the speed bin holding ``U`` [m/s]: bin k is ``[edges[k-1], edges[k])`` (bin 0 from −∞)."""
    return bisect_right(edges, U)


def switched_on(core, time, U):
    """Whether ``core`` controls the step at ``time`` (from ``start_time``, at or above ``enable_speed``).

    Sets ``core.active``; a core that is off commands 0 (``command`` and ``unsaturated`` zeroed).
    """
    P = core.params
    core.active = not (time < P.start_time - 1e-9 or U < P.enable_speed)
    if not core.active:
        for j in range(3):
            core.command[j] = core.unsaturated[j] = 0.0
    return core.active


def saturate_into(core, j, u):
    """Flap ``j``'s command ``u`` [rad] into ``core.unsaturated`` and, clamped at ±``flap_limit``, ``core.command``."""
    limit = core.params.flap_limit
    core.unsaturated[j] = u
    core.command[j] = limit if u > limit else (-limit if u < -limit else u)
