"""Building blocks of self-contained HTML reports: page, sections, inline SVG figures, numbers.

Every report of the project (a run, a comparison, a campaign, the paper) is
one HTML file that opens offline: figures are inlined as SVG, with no date
and no RDF block (byte-identical reports; no namespace URIs that would look
like external links).
"""

import html
import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

matplotlib.rcParams["svg.hashsalt"] = "orchestrator"  # deterministic SVG ids
matplotlib.rcParams["svg.fonttype"] = "none"

#: No date (byte-identical reports) and no RDF block: its namespace URIs would look like external links.
SVG_METADATA = {"Date": None, "Creator": None, "Format": None, "Type": None}

STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1150px;color:#222}
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}
td,th{border:1px solid #ccc;padding:.2em .45em;text-align:right}th{background:#f4f4f4}
td:first-child,th:first-child{text-align:left}
.ok{color:#0a0}.bad{color:#c00}.fig svg{max-width:100%;height:auto}
details{margin:.4em 0}pre{font-size:.8em;background:#f8f8f8;padding:.5em;overflow:auto}
"""


def svg_of(fig):
    """Render a matplotlib figure as an inline ``<svg>`` element and close it."""
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", bbox_inches="tight", metadata=SVG_METADATA)
    plt.close(fig)
    text = buffer.getvalue()
    return text[text.index("<svg"):]


def figure_text(text):
    """``text`` as matplotlib shows it literally: no ``$…$`` mathematics, and not hidden from a legend.

    Names from files are untrusted: a ``$`` would start mathtext (a name such
    as ``a$b`` makes rendering fail), and a label starting with ``_`` is left
    out of legends.
    """
    text = str(text).replace("$", r"\$")
    return "\u200b" + text if text.startswith("_") else text


def figure_section(title, svg):
    """A titled section holding one figure."""
    return f"<h2>{html.escape(title)}</h2><div class=\"fig\">{svg}</div>"


def format_number(value):
    """A number for a table cell: 3 significant digits, an en dash for a missing value."""
    if value is None or value != value:
        return "–"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def page(title, body_parts, style=""):
    """A complete HTML document with ``title`` as its heading."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}{style}</style></head><body>"
            f"<h1>{html.escape(title)}</h1>{''.join(body_parts)}</body></html>\n")
