"""The SVG line figures of the reports (orchestrator/report/svgplot.py): what they keep of a line, their axes, their SVG."""

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orchestrator.report.svgplot import LINE_SCALE, Line, Panel, decimate, figure_svg, nice_step, tick_labels, ticks

SVG = "{http://www.w3.org/2000/svg}"

values = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
with_gaps = st.one_of(values, st.just(math.nan), st.just(math.inf))


@settings(max_examples=300, deadline=None)
@given(ys=st.lists(values, min_size=1, max_size=400), columns=st.integers(min_value=1, max_value=60),
       seed=st.integers(min_value=0, max_value=2 ** 31))
def test_decimation_keeps_every_extreme_exactly_and_only_original_points_in_order(ys, columns, seed):
    x = np.sort(np.random.default_rng(seed).uniform(0.0, 10.0, len(ys)))
    y = np.array(ys)
    pieces = decimate(x, y, float(x[0]), float(x[-1]), columns)
    kx = np.concatenate([p[0] for p in pieces])
    ky = np.concatenate([p[1] for p in pieces])
    assert ky.min() == y.min() and ky.max() == y.max()  # the extremes, bit for bit
    assert (kx[0], ky[0]) == (x[0], y[0]) and (kx[-1], ky[-1]) == (x[-1], y[-1])
    # Every kept point is a point of the line, in the line's order.
    positions = [int(np.flatnonzero((x == a) & (y == b))[0]) for a, b in zip(kx, ky)]
    assert positions == sorted(positions)
    assert len(kx) <= min(len(x), 4 * columns)
    # And per column, the column's lowest and highest value.
    column = np.clip(np.floor((x - x[0]) / (x[-1] - x[0] or 1) * columns), 0, columns - 1)
    kept_column = np.clip(np.floor((kx - x[0]) / (x[-1] - x[0] or 1) * columns), 0, columns - 1)
    for c in np.unique(column):
        assert ky[kept_column == c].min() == y[column == c].min()
        assert ky[kept_column == c].max() == y[column == c].max()


@settings(max_examples=200, deadline=None)
@given(ys=st.lists(with_gaps, min_size=1, max_size=200), columns=st.integers(min_value=1, max_value=40))
def test_non_finite_values_leave_gaps_and_every_stretch_keeps_its_extremes(ys, columns):
    y = np.array(ys)
    x = np.arange(len(y), dtype=float)
    pieces = decimate(x, y, 0.0, float(len(y)), columns)
    finite = np.isfinite(y)
    stretches = [s for s in np.split(np.arange(len(y)), np.flatnonzero(np.diff(finite.astype(int))) + 1)
                 if finite[s[0]]]
    assert len(pieces) == len(stretches)
    for (px, py), rows in zip(pieces, stretches):
        assert np.all(np.isfinite(py))
        assert px[0] == rows[0] and px[-1] == rows[-1]
        assert py.min() == y[rows].min() and py.max() == y[rows].max()


def test_decimation_reduces_a_long_line_to_at_most_four_points_per_column():
    x = np.linspace(0.0, 25.0, 200_001)
    y = np.sin(x * 40.0)
    y[123_456] = 7.5  # one spike: kept
    (kx, ky), = decimate(x, y, 0.0, 25.0, 700)
    assert len(kx) <= 2800 and ky.max() == 7.5 and ky.min() == y.min()


@pytest.mark.parametrize("lo, hi", [(0.0, 25.0), (-0.72, 0.72), (28.3, 29.7), (-3e-7, 5e-7), (1e5, 3e6), (-90.1, 0.4)])
def test_ticks_are_nice_numbers_inside_the_range(lo, hi):
    values, step = ticks(lo, hi, 5)
    mantissa = step / 10 ** math.floor(math.log10(step))
    assert round(mantissa, 9) in (1.0, 2.0, 5.0)
    assert 3 <= len(values) <= 11
    assert lo - 1e-9 * step <= values[0] and values[-1] <= hi + 1e-9 * step
    assert all(abs(b - a - step) < 1e-9 * step for a, b in zip(values, values[1:]))


def test_tick_labels_have_the_decimals_of_the_step_and_a_power_of_ten_when_needed():
    assert tick_labels([-0.5, 0.0, 0.5], 0.5) == (["\u22120.5", "0.0", "0.5"], "")
    assert tick_labels([0.0, 5.0, 10.0], 5.0) == (["0", "5", "10"], "")
    labels, note = tick_labels([0.0, 2e-7, 4e-7], 2e-7)
    assert labels == ["0", "2", "4"] and note == "×10^\u22127"
    assert nice_step(7.3, 5) == 2.0 and nice_step(100.0, 5) == 20.0


def _polylines(svg):
    root = ET.fromstring(svg)
    return [np.array(p.get("points").split(), dtype=float).reshape(-1, 2) / LINE_SCALE
            for p in root.iter(f"{SVG}polyline")]


def test_a_figure_is_valid_svg_with_labels_escaped_and_its_line_spanning_the_plot():
    x = np.linspace(0.0, 10.0, 5001)
    y = np.sin(x)
    svg = figure_svg([Panel([Line(x, y, "a <b> & c")], "e [cm]"), Panel([Line(x, -y, "d")], "[m]", invert_y=True)],
                     "title & more", xlabel="time [s]")
    root = ET.fromstring(svg)  # well-formed
    texts = [t.text for t in root.iter(f"{SVG}text")]
    assert "a <b> & c" in texts and "e [cm]" in texts and "time [s]" in texts
    assert root.find(f"{SVG}title").text == "title & more"
    first, second = _polylines(svg)
    # The line reaches from the plot's left to its right edge, and its extremes lie on the y range's padding.
    frames = [r for r in root.iter(f"{SVG}rect") if r.get("stroke") == "#888"]
    left, width = float(frames[0].get("x")), float(frames[0].get("width"))
    assert first[:, 0].min() == pytest.approx(left, abs=0.1)
    assert first[:, 0].max() == pytest.approx(left + width, abs=0.1)
    top, height = float(frames[0].get("y")), float(frames[0].get("height"))
    # y range = data range + 4 % each side: the highest value is drawn 4/108 of the height below the top.
    assert first[:, 1].min() == pytest.approx(top + height * 0.04 / 1.08, abs=0.15)
    # Inverted: the second panel's largest value (of -y) is drawn at the bottom.
    top2, height2 = float(frames[1].get("y")), float(frames[1].get("height"))
    assert second[:, 1].max() == pytest.approx(top2 + height2 * 1.04 / 1.08, abs=0.15)
    assert not re.search(r"nan|inf", svg, re.IGNORECASE)


def test_a_line_without_finite_values_draws_nothing_and_a_single_point_draws_a_dot():
    svg = figure_svg([Panel([Line([0.0, 1.0], [math.nan, math.nan], "empty"),
                            Line([0.5], [2.0], "one")], "[m]")], "t")
    lines = _polylines(svg)
    assert len(lines) == 1 and len(lines[0]) == 2 and np.all(lines[0][0] == lines[0][1])
