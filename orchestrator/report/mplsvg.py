"""Matplotlib figures as inline SVG, for the reports that still draw with matplotlib (the paper, campaigns).

Importing this module imports ``matplotlib.pyplot`` (about a second), so the
run and compare reports do not: they draw with :mod:`orchestrator.report.svgplot`.
Figures are written with no date and no RDF block (byte-identical reports; no
namespace URIs that would look like external links).
"""

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

matplotlib.rcParams["svg.hashsalt"] = "orchestrator"  # deterministic SVG ids
matplotlib.rcParams["svg.fonttype"] = "none"

#: No date (byte-identical reports) and no RDF block: its namespace URIs would look like external links.
SVG_METADATA = {"Date": None, "Creator": None, "Format": None, "Type": None}

__all__ = ["SVG_METADATA", "plt", "svg_of"]


def svg_of(fig):
    """Render a matplotlib figure as an inline ``<svg class="mpl">`` element and close it.

    The class lets pages show it at its natural size (:mod:`orchestrator.report.html`): its text is sized for that,
    so a narrow screen scrolls the figure rather than shrinking its text.
    """
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", bbox_inches="tight", metadata=SVG_METADATA)
    plt.close(fig)
    text = buffer.getvalue()
    return '<svg class="mpl"' + text[text.index("<svg") + len("<svg"):]
