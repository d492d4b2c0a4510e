"""The paper's question answered, pair by pair: for the same depth settling time, who moves the flaps less?

The paper's central result (abstract, Sec. V): with the PID tuned to the LQR's depth settling
time on flat terrain, the LQR needs markedly less flap actuation (Q-1), its flap activity is
slower (Q-2) and it is more robust (Q-3); B-P1, B-P7 and C-P3 compare the two on the course.
A pair of controllers answers it only if their settling times match. The page leads with each
pair's settling times and these verdicts (:func:`answer_section`), and lists every comparison
claim per pair (:func:`comparison_table`).
"""

from .claims import FAILS, HOLDS
from .matched import MATCHED_TITLE
from .registry import CLAIMS, QUALITATIVE
from .studies import PHYSICAL, PUBLISHED
from .tables import esc, verdict_span

#: The claim that states the paper's question.
HEADLINE = "Q-1"


def _by_id(result):
    return {r.id: r for r in result.claims + result.qualitative}


def pairs(studies, matched=None):
    """``[(title, tuning, {claim id: ClaimResult}, note)]``: every pair the page compares, in order.

    Parameters
    ----------
    studies : dict
        ``{study name: StudyResult}`` (:func:`~.page.evaluate_studies`).
    matched : tuple, optional
        ``(claims, qualitative, tuning)`` of the matched pair (:func:`~.matched.evaluate_matched`).
    """
    rows = [("As published: the reference's own LQR and PID", studies[PUBLISHED.name].tuning,
             _by_id(studies[PUBLISHED.name]), "as the reference's script ran them; compared as they are"),
            ("Physical: the LQR and the PID tuned by the paper's rule", studies[PHYSICAL.name].tuning,
             _by_id(studies[PHYSICAL.name]), "the PID tuned to the LQR's settling time (paper's rule)")]
    if matched is not None:
        claims, qualitative, tuning = matched
        rows.append((f"{MATCHED_TITLE} (this project's addition)", tuning, {r.id: r for r in claims + qualitative},
                     "the LQR's control weight R scaled by the one factor that comes closest to the PID's "
                     "settling time; the record says whether it meets it"))
    return rows


def settling_text(tuning):
    """"LQR 2.61 s, PID 1.54 s: not matched (rule: within 10 %)" from a tuning record."""
    if tuning is None or tuning.error:
        return f"no settling times ({tuning.error if tuning is not None else 'no record'})"
    lqr, pid = tuning.lqr_settling_time, tuning.pid_settling_time
    show = lambda v: "does not settle" if v is None else f"{v:.2f} s"  # noqa: E731
    tolerance = tuning.value("tolerance")
    rule = f" (rule: within {tolerance:.0%})" if tolerance is not None else ""
    return f"LQR {show(lqr)}, PID {show(pid)}: {'matched' if tuning.matched else 'not matched'}{rule}"


def answer_line(title, tuning, results, note):
    """One pair's answer as an HTML list item: its settling times, then what Q-1 says on it."""
    headline = results.get(HEADLINE)
    matched = tuning is not None and tuning.matched
    judged = headline is not None and headline.verdict in (HOLDS, FAILS)
    moves = ("the LQR moves its flaps less" if headline is not None and headline.verdict == HOLDS
             else "the LQR does not move its flaps less")
    if matched and judged:
        answer = f"At the same settling time, <b>{esc(moves)}</b> (Q-1 {esc(headline.verdict)}: {esc(headline.measured)})."
    elif judged:
        answer = (f"At these different settling times {esc(moves)} (Q-1 {esc(headline.verdict)}: "
                  f"{esc(headline.measured)}); at the same settling time the question stays open on this pair.")
    else:
        why = headline.reason if headline is not None else "Q-1 was not evaluated"
        answer = f"No answer from this pair.<details><summary>why</summary>{esc(why)}</details>"
    return (f"<li><b>{esc(title)}</b> ({esc(note)}). Depth settling on flat terrain: {esc(settling_text(tuning))}. "
            f"{answer}</li>")


def answer_section(studies, matched=None):
    """The page's lead: the question, and a few lines per pair."""
    items = "".join(answer_line(*pair) for pair in pairs(studies, matched))
    return ("<h2>The paper's question: for the same depth settling time, does the LQR need markedly less flap "
            "actuation than the PID?</h2>"
            "<p>Settling time: a 0.5 m altitude-reference step on flat terrain at 5 m/s, 5 cm band (the runs "
            "<code>flat_step</code>, <code>flat_step_pid</code> of each study). Flap actuation: Q-1, the total "
            "variation and RMS of the three actual flap deflections on the nominal and the disturbed course.</p>"
            f"<ul class=\"summary\">{items}</ul>")


def comparison_table(studies, matched=None):
    """Every PID-against-LQR claim, one column per pair, with the pair's settling times in its header."""
    rows = pairs(studies, matched)
    ids = [cid for cid, result in rows[0][2].items() if _needs_match(cid)]
    head = "".join(f"<th class=\"text\">{esc(title)}<br><span class=\"def\">{esc(settling_text(tuning))}</span></th>"
                   for title, tuning, _, _ in rows)
    body = []
    for cid in ids:
        first = rows[0][2][cid]
        cells = []
        for _, _, results, _ in rows:
            result = results.get(cid)
            if result is None:
                cells.append("<td class=\"na\">–</td>")
                continue
            cells.append(f"<td class=\"text\">{esc(result.measured)}<br>{verdict_span(result)}"
                         + (f"<details><summary>why</summary>{esc(result.reason)}</details>" if result.reason else "")
                         + "</td>")
        body.append(f"<tr><th>{esc(cid)}</th><td class=\"text\">{esc(first.statement)} <i>({esc(first.paper)})</i>"
                    f"</td>{''.join(cells)}</tr>")
    return (f"<table><tr><th>id</th><th class=\"text\">paper says</th>{head}</tr>{''.join(body)}</table>")


def _needs_match(cid):
    return any(c.id == cid and c.needs_match for c in CLAIMS + QUALITATIVE)
