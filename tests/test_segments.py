"""Terrain segments and their rows (orchestrator/seavis/metrics.py): every row of a course is in exactly one segment.

The hand-made track: 3,001 rows at x = k/30 m (k = 0 … 3000, 1 m/s so t = x), a
flat seabed at 50 m to x = 30 m, a 0.05 m/m slope down to x = 50 m, flat again to
x = 100 m. On find_segments' 0.1 m grid the slope's central differences start
at the grid point 30.0 and end at 50.0; the flat after it starts at 50.1. Rows
x = 30.0 (k = 900) and x = 50.1 (k = 1503) fall exactly on a segment's start.
"""

import numpy as np
import pytest

from orchestrator.seavis.metrics import compute_metrics, find_segments, row_segments

ROWS = 3001


def track(spike_at=None):
    x = np.linspace(0.0, 100.0, ROWS)
    depth = 50.0 + 0.05 * np.clip(x - 30.0, 0.0, 20.0)
    z = depth - 10.0  # exactly 10 m above the seabed: the altitude error is 0 everywhere
    if spike_at is not None:
        z = z.copy()
        z[spike_at] += 1.0
    zeros = np.zeros(ROWS)
    return {"time": x.copy(), "vehicle.x": x, "environment.seabed_depth": depth,
            "environment.altitude_ref": np.full(ROWS, 10.0), "vehicle.z": z, "vehicle.phi": zeros,
            "vehicle.theta": zeros}


def test_the_hand_made_track_has_three_segments_with_these_bounds():
    series = track()
    segments = find_segments(series["vehicle.x"], series["environment.seabed_depth"])
    assert [s["name"] for s in segments] == ["flat 1", "slope down", "flat 2"]
    assert [s["x_start"] for s in segments] == [0.0, 30.0, pytest.approx(50.1, abs=1e-12)]
    assert [s["x_end"] for s in segments] == [pytest.approx(29.9, abs=1e-12), 50.0, 100.0]
    assert segments[1]["steepest_deg"] == 2.86  # atan(0.05)


def test_every_row_is_in_exactly_one_segment():
    metrics = compute_metrics(track())
    counts = [segment["samples"] for segment in metrics["segments"]]
    # flat 1: k = 0 … 899 (x < 30.0); slope: k = 900 … 1502 (x < 50.1, the next start); flat 2: k = 1503 … 3000
    assert counts == [900, 603, 1498]
    assert sum(counts) == ROWS == metrics["overall"]["samples"]


def test_after_the_settle_time_every_kept_row_is_in_exactly_one_segment():
    metrics = compute_metrics(track(), settle_time=10.0)
    counts = [segment["samples"] for segment in metrics["segments"]]
    # rows from t = 10 s (k = 300) on; the segments are found on the kept rows, so flat 1 starts at 10 m
    assert metrics["segments"][0]["x_start"] == 10.0
    assert counts == [600, 603, 1498]
    assert sum(counts) == ROWS - 300 == metrics["overall"]["samples"]


@pytest.mark.parametrize("row, segment", [(897, "flat 1"), (899, "flat 1"), (900, "slope down"),
                                          (1501, "slope down"), (1502, "slope down"), (1503, "flat 2")])
def test_a_row_between_one_segment_s_end_and_the_next_start_counts_in_the_segment_before(row, segment):
    """Row 899 (x = 29.967 m) lies between flat 1's end (29.9) and the slope's start (30.0); row 1502 (50.067 m)
    between the slope's end (50.0) and flat 2's start (50.1). A 1 m error there shows in its segment only."""
    metrics = compute_metrics(track(spike_at=row))
    errors = {s["name"]: s["max_abs_altitude_error_m"] for s in metrics["segments"]}
    assert errors == {name: (pytest.approx(1.0) if name == segment else 0.0) for name in errors}
    assert metrics["overall"]["max_abs_altitude_error_m"] == pytest.approx(1.0)


SEGMENTS = [{"x_start": 0.0, "x_end": 9.9}, {"x_start": 10.0, "x_end": 19.9}, {"x_start": 20.0, "x_end": 30.0}]


@pytest.mark.parametrize("x, index", [
    (-5.0, 0),  # before the first start (the vehicle backing off): the first segment
    (0.0, 0), (9.9, 0), (9.95, 0), (np.nextafter(10.0, 0.0), 0),
    (10.0, 1),  # on a start: the segment that starts there
    (np.nextafter(10.0, 11.0), 1), (19.95, 1), (20.0, 2), (30.0, 2),
    (31.0, 2)])  # past the last end: the last segment
def test_row_segments_on_and_either_side_of_each_bound(x, index):
    assert row_segments(np.array([x]), SEGMENTS).tolist() == [index]


def test_one_segment_takes_every_row():
    assert row_segments(np.array([-1.0, 0.0, 5.0, 100.0]), [{"x_start": 0.0, "x_end": 1.0}]).tolist() == [0, 0, 0, 0]


def test_a_course_that_goes_back_and_forth_puts_each_row_by_its_own_x():
    x = np.array([5.0, 15.0, 25.0, 15.0, 5.0, -1.0])
    assert row_segments(x, SEGMENTS).tolist() == [0, 1, 2, 1, 0, 0]
