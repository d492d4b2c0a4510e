"""Building blocks of self-contained HTML reports: page, sections, figures, tables, numbers, abbreviations.

Every report of the project (a run, a comparison, a campaign, the paper) is
one HTML file that opens offline: figures are inline SVG, nothing is loaded
from elsewhere. Pages carry a viewport meta tag and are laid out for any width
from a phone's (390 px) up: tables and figures too wide for the screen scroll
sideways in their own box instead of widening the page or being cut off (a
shadow at a table's edge shows that there is more to scroll to).

This module imports no plotting library: :mod:`orchestrator.report.svgplot` draws the
run and compare reports' figures; :mod:`orchestrator.report.mplsvg` renders matplotlib
figures for the reports that draw with matplotlib (the paper, campaigns).
"""

import html

STYLE = """
*,*::before,*::after{box-sizing:border-box}
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0 auto;padding:.8em 1em 3em;
max-width:1150px;color:#222;line-height:1.45;overflow-wrap:break-word}
h1{font-size:1.6em;line-height:1.25;margin:.4em 0 .6em}
h2{font-size:1.2em;line-height:1.3;margin-top:1.6em;border-bottom:1px solid #ccc}h3{font-size:1.05em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0;display:block;max-width:100%;overflow-x:auto;
background:linear-gradient(to right,#fff 30%,#fff0) left/2em 100% no-repeat local,
linear-gradient(to left,#fff 30%,#fff0) right/2em 100% no-repeat local,
radial-gradient(farthest-side at 0 50%,#0003,#0000) left/.7em 100% no-repeat scroll,
radial-gradient(farthest-side at 100% 50%,#0003,#0000) right/.7em 100% no-repeat scroll}
td,th{border:1px solid #ccc;padding:.2em .45em;text-align:right;vertical-align:top}th{background:#f4f4f4}
td:first-child,th:first-child,td.text,th.text{text-align:left}td.text{min-width:7em}td.num{white-space:nowrap}
.ok{color:#0a0}.bad{color:#c00}.na{color:#777}
.fig{overflow-x:auto;margin:.3em 0 1em}.fig svg{display:block;width:100%;min-width:40rem;max-width:56rem;height:auto}
.fig svg.mpl{width:auto;min-width:0;max-width:none}
details{margin:.4em 0}summary{cursor:pointer}pre{font-size:.8em;background:#f8f8f8;padding:.5em;overflow:auto}
code{overflow-wrap:anywhere}abbr[title]{text-decoration:underline dotted;cursor:help}
dl.glossary{display:grid;grid-template-columns:max-content minmax(0,1fr);gap:.15em .9em;font-size:.9em;
margin:.5em 0 1em}
dl.glossary dt{font-weight:600}dl.glossary dd{margin:0}
table.headline td{font-size:1.05em}table.headline td.value{font-weight:600}table.headline th{white-space:nowrap}
ul.files{list-style:none;padding:0;margin:.4em 0;display:flex;flex-wrap:wrap;gap:.3em 1.2em}
ul.files li{min-width:0;overflow-wrap:anywhere}
p.note{font-size:.9em;color:#555}
@media (max-width:42rem){.fig::before{content:"wider than the screen: scroll sideways →";display:block;
position:sticky;left:0;font-size:.8em;color:#777}
dl.glossary{grid-template-columns:minmax(0,1fr)}dl.glossary dd{margin:0 0 .35em}}
"""


def figure_section(title, svg, note=""):
    """A titled section holding one figure, and an optional note under it (HTML)."""
    return (f"<h2>{html.escape(title)}</h2><div class=\"fig\">{svg}</div>"
            + (f"<p class=\"note\">{note}</p>" if note else ""))


def format_number(value):
    """A number for a table cell: 3 significant digits, an en dash for a missing value."""
    if value is None or value != value:
        return "–"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def format_difference(value):
    """A difference for a table cell: as :func:`format_number`, with its sign (``+``, ``−``) always shown."""
    if value is None or value != value:
        return "–"
    if value == 0:
        return "0"
    return ("+" if value > 0 else "\u2212") + format_number(abs(value))


def abbr(text, meaning):
    """``text`` (an abbreviation) with ``meaning`` as its title: shown on hover, spelt out in the page's glossary."""
    return f"<abbr title=\"{html.escape(meaning, quote=True)}\">{html.escape(text)}</abbr>"


#: The id of a page's glossary (links point to ``#glossary``).
GLOSSARY_ID = "glossary"


def glossary(entries, heading="Abbreviations and symbols"):
    """A visible list of ``(term, meaning)`` pairs (HTML meanings allowed) under ``heading``, id :data:`GLOSSARY_ID`."""
    items = "".join(f"<dt>{html.escape(term)}</dt><dd>{meaning}</dd>" for term, meaning in entries)
    return f"<h2 id=\"{GLOSSARY_ID}\">{html.escape(heading)}</h2><dl class=\"glossary\">{items}</dl>"


def page(title, body_parts, style=""):
    """A complete HTML document with ``title`` as its heading."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}{style}</style></head><body>"
            f"<h1>{html.escape(title)}</h1>{''.join(body_parts)}</body></html>\n")
