"""Line figures as inline SVG, drawn directly: panels of lines over a shared abscissa, with ticks, labels, legends.

Why not matplotlib: a run's report must be written within a fraction of a
second, and importing ``matplotlib.pyplot`` alone takes over a second (the
four figures of a run report took another 2.9 s). This module needs numpy only.

A figure (:func:`figure_svg`) is a column of :class:`Panel`\\ s, each drawn as:
its y label (with unit) and the legend on one line above the plot area, the
plot area with a grid at "nice" tick values (1, 2 or 5 × 10^k) and the tick
labels, and under the last panel the x label. Every panel's y range covers
all finite values of its lines (nothing is clipped); panels share the x range
of all their lines unless ``share_x=False``.

What is drawn of a line (:func:`decimate`): the plot area is :data:`PLOT_WIDTH`
user units wide, one unit one CSS pixel at the figure's natural size. The
points of a line are cut into runs of consecutive points falling into the same
one-unit column, and of each run the first, the lowest, the highest and the
last point are kept, in their order. So a line keeps at most four points per
column, every extreme of the data is drawn exactly (peaks are never lost, as
they are when keeping every k-th point), and what a column shows, the span
from its lowest to its highest value, is that of the data. Non-finite values
(NaN, ±inf) leave a gap in the line.
"""

import html
import math
import numpy as np

#: Width of a figure [user units ≈ CSS px at natural size].
WIDTH = 760
#: Height of a panel's plot area [user units].
PLOT_HEIGHT = 150
FONT_SIZE = 13
TICK_FONT_SIZE = 12
#: Width of a character relative to the font size, for laying out text (a generous estimate for sans-serif).
CHAR_WIDTH = 0.6
RIGHT_MARGIN = 12
LEGEND_ROW = 17
TICK_LABEL_ROW = 16
PANEL_GAP = 12
#: Line colours in order of use (matplotlib's "tab10": distinguishable, also in grey print).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
#: SVG dash patterns by name.
DASHES = {"solid": "", "dashed": "5 3", "dotted": "1.5 2.5", "dashdot": "6 2.5 1.5 2.5"}
MINUS = "\u2212"


# Plain classes, not dataclasses: a dataclass is compiled when its module is imported, and this module is
# imported by every run's report.
class Line:
    """One line of a panel: ``y`` over ``x`` (same length), as the legend names it.

    Parameters
    ----------
    x, y : array_like
    label : str
        Its legend entry ("" for none).
    color : str, optional
        An SVG colour (default: the panel's next of :data:`PALETTE`).
    dash : str
        A name of :data:`DASHES`.
    width : float
        Stroke width [user units].
    """

    __slots__ = ("x", "y", "label", "color", "dash", "width")

    def __init__(self, x, y, label="", color=None, dash="solid", width=1.2):
        self.x, self.y, self.label, self.color, self.dash, self.width = x, y, label, color, dash, width


class Panel:
    """One plot area: its lines, the y label (with unit), and optional shaded x spans ``(x0, x1)`` behind them.

    Parameters
    ----------
    lines : list of Line
    ylabel : str
        Shown above the plot area, left of the legend; names the quantity and its unit.
    xlabel : str
        Shown under this panel (else the figure's ``xlabel`` under the last one).
    invert_y : bool
        Larger values lower down (depth).
    spans : sequence of (float, float)
        x ranges shaded grey behind the lines.
    """

    __slots__ = ("lines", "ylabel", "xlabel", "invert_y", "spans")

    def __init__(self, lines, ylabel, xlabel="", invert_y=False, spans=()):
        self.lines, self.ylabel, self.xlabel, self.invert_y, self.spans = list(lines), ylabel, xlabel, invert_y, spans


def colour(index):
    """The :data:`PALETTE` colour number ``index`` (cycling)."""
    return PALETTE[index % len(PALETTE)]


# -- decimation --------------------------------------------------------------------------------------------------
def decimate(x, y, x_lo, x_hi, columns):
    """The points of a line worth drawing in ``columns`` columns spanning ``x_lo`` … ``x_hi``.

    Parameters
    ----------
    x, y : array_like
        The line (same length; the shorter length is used if not).
    x_lo, x_hi : float
        The x range the columns divide; points outside fall into the first or last column.
    columns : int
        Number of columns (the plot area's width in user units).

    Returns
    -------
    list of (ndarray, ndarray)
        ``(x, y)`` of each stretch of finite points, reduced as the module says: of every run of
        consecutive points in one column, the first, lowest, highest and last point, in their order.
    """
    n = min(len(x), len(y))
    x = np.asarray(x, dtype=float)[:n]
    y = np.asarray(y, dtype=float)[:n]
    finite = np.isfinite(x) & np.isfinite(y)
    if not finite.any():
        return []
    starts = finite.copy()
    starts[1:] &= ~finite[:-1]
    stretch = np.cumsum(starts)[finite]  # which stretch of finite points each finite point belongs to
    xs, ys = x[finite], y[finite]
    span = x_hi - x_lo
    column = np.zeros(len(xs)) if not span > 0 else np.clip(np.floor((xs - x_lo) / span * columns), 0, columns - 1)
    first = np.ones(len(xs), dtype=bool)
    first[1:] = (column[1:] != column[:-1]) | (stretch[1:] != stretch[:-1])
    group_start = np.flatnonzero(first)
    group_end = np.append(group_start[1:], len(xs)) - 1
    group = np.cumsum(first) - 1
    keep = np.zeros(len(xs), dtype=bool)
    keep[group_start] = keep[group_end] = True
    for reduce in (np.minimum, np.maximum):
        extreme = reduce.reduceat(ys, group_start)
        hits = np.flatnonzero(ys == extreme[group])
        hit_group = group[hits]
        keep[hits[np.r_[True, hit_group[1:] != hit_group[:-1]]]] = True  # the first hit in each group
    kept = np.flatnonzero(keep)
    pieces = np.split(kept, np.flatnonzero(np.diff(stretch[kept])) + 1)
    return [(xs[p], ys[p]) for p in pieces]


# -- axes ----------------------------------------------------------------------------------------------------------
def nice_step(span, target):
    """A tick step of 1, 2 or 5 × 10^k giving about ``target`` steps over ``span`` (> 0)."""
    power = 10.0 ** math.floor(math.log10(span / max(target, 1)))
    return min((factor * power for factor in (1.0, 2.0, 5.0, 10.0)), key=lambda step: abs(span / step - target))


def ticks(lo, hi, target=5):
    """Tick values at multiples of :func:`nice_step` within ``lo`` … ``hi`` (``lo < hi``)."""
    step = nice_step(hi - lo, target)
    first = math.ceil(lo / step - 1e-9)
    last = math.floor(hi / step + 1e-9)
    return [k * step for k in range(first, last + 1)], step


def data_range(values, pad):
    """``(lo, hi)`` of the finite ``values`` widened by ``pad`` of their span; a constant gets a range around it."""
    lo, hi = min(values), max(values)
    if hi <= lo:
        half = abs(lo) * 0.1 or 1.0
        return lo - half, hi + half
    margin = (hi - lo) * pad
    return lo - margin, hi + margin


def tick_labels(values, step):
    """Tick labels: enough decimals for ``step``; very large or small values as mantissas with a ``×10^k`` note.

    Returns
    -------
    (list of str, str)
        The labels and the note to show by the axis (``""`` when there is none).
    """
    if not values:
        return [], ""
    largest = max(abs(v) for v in values) or step
    exponent = math.floor(math.log10(largest))
    note = ""
    if exponent >= 5 or exponent <= -4:
        scale = 10.0 ** exponent
        values, step = [v / scale for v in values], step / scale
        note = f"×10^{exponent}".replace("-", MINUS)
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    labels = []
    for v in values:
        text = f"{v:.{decimals}f}"
        if float(text) == 0.0:
            text = f"{0:.{decimals}f}"  # no "-0"
        labels.append(text.replace("-", MINUS))
    return labels, note


def text_width(text, size=FONT_SIZE):
    """Estimated width of ``text`` [user units]."""
    return len(text) * size * CHAR_WIDTH


# -- drawing -------------------------------------------------------------------------------------------------------
def _attr(value):
    return html.escape(str(value), quote=True)


#: Lines are drawn in a group scaled by 1 / LINE_SCALE, so that their points are integers (tenths of a user unit):
#: quicker to write and shorter than decimals.
LINE_SCALE = 10


def _points(px, py):
    """``"x y x y …"`` in tenths of a user unit."""
    scaled = np.rint(np.column_stack((px, py)) * LINE_SCALE).astype(np.int64)
    return " ".join(map(str, scaled.ravel().tolist()))


class _Frame:
    """A panel's plot area in user units (``left``, ``top``, ``width``, ``height``) and the data ranges it maps."""

    __slots__ = ("left", "top", "width", "height", "x_range", "y_range", "invert")

    def __init__(self, left, top, width, height, x_range, y_range, invert):
        self.left, self.top, self.width, self.height = left, top, width, height
        self.x_range, self.y_range, self.invert = x_range, y_range, invert

    def px(self, x):
        lo, hi = self.x_range
        return self.left + (np.asarray(x, dtype=float) - lo) / (hi - lo) * self.width

    def py(self, y):
        lo, hi = self.y_range
        fraction = (np.asarray(y, dtype=float) - lo) / (hi - lo)
        return self.top + (fraction if self.invert else 1.0 - fraction) * self.height


def _legend_rows(panel, width):
    """The panel's y label and legend entries laid out in rows: ``[[(x, kind, text, line), ...], ...]``."""
    rows, row, x = [], [("label", panel.ylabel, None, 0.0)], text_width(panel.ylabel) + 16
    for line in panel.lines:
        if not line.label:
            continue
        entry = 22 + text_width(line.label, TICK_FONT_SIZE) + 14
        if x + entry > width and len(row) > 0:
            rows.append(row)
            row, x = [], 0.0
        row.append(("entry", line.label, line, x))
        x += entry
    rows.append(row)
    return rows


def _draw_legend(parts, rows, left, top):
    for r, row in enumerate(rows):
        y = top + r * LEGEND_ROW + 12
        for kind, text, line, x in row:
            if kind == "label":
                parts.append(f'<text x="{left:.1f}" y="{y:.1f}" font-weight="600">{_attr(text)}</text>')
                continue
            dash = DASHES.get(line.dash, "")
            parts.append(f'<line x1="{left + x:.1f}" y1="{y - 4:.1f}" x2="{left + x + 18:.1f}" y2="{y - 4:.1f}" '
                         f'stroke="{line.color}" stroke-width="{max(line.width, 1.5):g}"'
                         + (f' stroke-dasharray="{dash}"' if dash else "") + "/>")
            parts.append(f'<text x="{left + x + 22:.1f}" y="{y:.1f}" font-size="{TICK_FONT_SIZE}">'
                         f'{_attr(text)}</text>')


def _draw_axes(parts, frame, x_ticks, y_ticks):
    """Grid, frame and tick labels of one panel."""
    (xs, x_step), (ys, y_step) = x_ticks, y_ticks
    bottom = frame.top + frame.height
    grid = [f"M{p:.1f} {frame.top:.1f}V{bottom:.1f}" for p in frame.px(xs).tolist()]
    grid += [f"M{frame.left:.1f} {p:.1f}H{frame.left + frame.width:.1f}" for p in frame.py(ys).tolist()]
    parts.append(f'<path d="{"".join(grid)}" fill="none" stroke="#e3e3e3" stroke-width="1"/>')
    parts.append(f'<rect x="{frame.left:.1f}" y="{frame.top:.1f}" width="{frame.width:.1f}" '
                 f'height="{frame.height:.1f}" fill="none" stroke="#888" stroke-width="1"/>')
    labels, note = tick_labels(xs, x_step)
    parts += [_tick_text(p, bottom + 13, text, "middle") for p, text in zip(frame.px(xs).tolist(), labels)]
    if note:
        parts.append(_tick_text(frame.left + frame.width, bottom + 26, note, "end"))
    labels, note = tick_labels(ys, y_step)
    parts += [_tick_text(frame.left - 5, p + 4, text, "end") for p, text in zip(frame.py(ys).tolist(), labels)]
    if note:
        parts.append(_tick_text(frame.left + 4, frame.top + 12, note))


def _tick_text(x, y, text, anchor=None):
    """An SVG ``<text>`` of a tick label or an axis note at (x, y) [px]."""
    anchor = f' text-anchor="{anchor}"' if anchor else ""
    return f'<text x="{x:.1f}" y="{y:.1f}"{anchor} font-size="{TICK_FONT_SIZE}">{text}</text>'


def _draw_lines(parts, frame, panel, columns):
    parts.append(f'<g transform="scale({1 / LINE_SCALE:g})" fill="none" stroke-linejoin="round">')
    for line in panel.lines:
        dash = " ".join(f"{float(d) * LINE_SCALE:g}" for d in DASHES.get(line.dash, "").split())
        style = (f'stroke="{line.color}" stroke-width="{line.width * LINE_SCALE:g}"'
                 + (f' stroke-dasharray="{dash}"' if dash else ""))
        for x, y in decimate(line.x, line.y, frame.x_range[0], frame.x_range[1], columns):
            cap = ""
            if len(x) == 1:  # a single point: a zero-length line with round caps, so that it still shows
                x, y, cap = np.repeat(x, 2), np.repeat(y, 2), ' stroke-linecap="round"'
            parts.append(f'<polyline points="{_points(frame.px(x), frame.py(y))}" {style}{cap}/>')
    parts.append("</g>")


def _finite_range(arrays):
    """``(lowest, highest)`` finite value of all ``arrays``, or None when none has one."""
    lows, highs = [], []
    for values in arrays:
        values = np.asarray(values, dtype=float)
        values = values[np.isfinite(values)]
        if len(values):
            lows.append(float(values.min()))
            highs.append(float(values.max()))
    return (min(lows), max(highs)) if lows else None


def _x_range(panels):
    found = _finite_range([line.x for panel in panels for line in panel.lines])
    return data_range(found, 0.0) if found else (0.0, 1.0)


def _y_axis(panel):
    found = _finite_range([line.y for line in panel.lines])
    lo, hi = data_range(found, 0.04) if found else (-1.0, 1.0)
    return (lo, hi), ticks(lo, hi, 5)


def figure_svg(panels, title, width=WIDTH, plot_height=PLOT_HEIGHT, share_x=True, xlabel=""):
    """An ``<svg>`` element of ``panels`` one under the other.

    Parameters
    ----------
    panels : list of Panel
    title : str
        The figure's accessible name (``<title>``).
    width : float
        Figure width [user units].
    plot_height : float
        Height of each plot area [user units].
    share_x : bool
        One x range for all panels (the union of their lines' x); else each panel its own.
    xlabel : str
        Shown under the last panel when ``share_x`` (a panel's own ``xlabel`` is shown under it).

    Returns
    -------
    str
    """
    for panel in panels:  # lines without a colour take the palette's, in order within the panel
        for index, line in enumerate(panel.lines):
            line.color = line.color or colour(index)
    axes = [_y_axis(panel) for panel in panels]
    tick_width = max(text_width(label, TICK_FONT_SIZE) for _, (values, step) in axes
                     for label in tick_labels(values, step)[0])
    left = 8 + tick_width + 6
    plot_width = width - left - RIGHT_MARGIN
    shared = _x_range(panels) if share_x else None
    parts, top = [], 4.0
    for index, (panel, (y_range, y_ticks)) in enumerate(zip(panels, axes)):
        x_range = shared or _x_range([panel])
        rows = _legend_rows(panel, width - 8)
        _draw_legend(parts, rows, 8, top)
        top += len(rows) * LEGEND_ROW + 4
        frame = _Frame(left, top, plot_width, plot_height, x_range, y_range, panel.invert_y)
        for x0, x1 in panel.spans:
            lo, hi = sorted(frame.px([x0, x1]).tolist())
            parts.append(f'<rect x="{lo:.1f}" y="{top:.1f}" width="{hi - lo:.1f}" height="{plot_height:.1f}" '
                         'fill="#ececec"/>')
        _draw_axes(parts, frame, ticks(x_range[0], x_range[1], max(3, round(plot_width / 90))), y_ticks)
        _draw_lines(parts, frame, panel, int(round(plot_width)))
        top += plot_height + TICK_LABEL_ROW + 6
        label = panel.xlabel or (xlabel if (not share_x or index == len(panels) - 1) else "")
        if label:
            parts.append(f'<text x="{left + plot_width / 2:.1f}" y="{top + 8:.1f}" text-anchor="middle">'
                         f'{_attr(label)}</text>')
            top += 16
        top += PANEL_GAP
    height = math.ceil(top)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" width="{width}" '
            f'height="{height}" role="img" font-family="system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif" '
            f'font-size="{FONT_SIZE}" fill="#222"><title>{_attr(title)}</title>{"".join(parts)}</svg>')
