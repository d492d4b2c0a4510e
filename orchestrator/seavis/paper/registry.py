"""Every claim of the report, in its order, and evaluating them.

A new section's claims are one more module with a ``CLAIMS`` list and one more entry here.
"""

from .claims_disturbed import CLAIMS as DISTURBED
from .claims_gain_schedule import CLAIMS as GAIN_SCHEDULE
from .claims_nominal import CLAIMS as NOMINAL
from .qualitative import CLAIMS as QUALITATIVE_RESULTS

#: The quantitative claims of Sec. V: nominal (B-), disturbed (C-), gain scheduling (D-).
CLAIMS = NOMINAL + DISTURBED + GAIN_SCHEDULE
#: The qualitative results (Q-).
QUALITATIVE = list(QUALITATIVE_RESULTS)


def evaluate(runs, registry=None, tuning=None, require_match=True):
    """Evaluate ``registry`` (default :data:`CLAIMS`) on one study's ``runs`` (``{role: Run}``).

    Parameters
    ----------
    runs : dict
        ``{role: Run}``.
    registry : list of Claim, optional
    tuning : Tuning, optional
        The study's PID tuning record; without one, a claim that needs the match is "not comparable".
    require_match : bool
        See :meth:`~.claims.Claim.evaluate`.

    Returns
    -------
    list of ClaimResult
        One per claim, in ``registry`` order.
    """
    return [c.evaluate(runs, tuning, require_match) for c in (CLAIMS if registry is None else registry)]
