"""SeaVis metrics (orchestrator/seavis/metrics.py) on hand-made series, exact values (issue 25: the first mutation
run left most of this module's mutants alive; docs/TESTING.md).

Segments: the kind of each stretch (flat, slope or ledge, up or down) and its thresholds, short stretches merged
into a neighbour, names numbered per kind, tracks too short to split. Actuation and the window metrics: maximum
|·|, RMS and total variation of each flap's deflection and command, the rows after the settle time.
"""

import math

import numpy as np
import pytest

from orchestrator.seavis.metrics import (FLAT_SLOPE, LEDGE_SLOPE_DEG, MIN_SEGMENT_LENGTH, actuation,
                                         altitude_error, compute_metrics, feature_shape, find_segments, is_short,
                                         slope_labels)


def profile(*pieces, dx=0.05):
    """x and seabed depth from ``(length [m], slope [m/m])`` pieces, starting at x = 0, depth 50 m."""
    xs, depths, x0, d0 = [0.0], [50.0], 0.0, 50.0
    for length, slope in pieces:
        n = int(round(length / dx))
        for k in range(1, n + 1):
            xs.append(x0 + k * dx)
            depths.append(d0 + slope * k * dx)
        x0, d0 = xs[-1], depths[-1]
    return np.array(xs), np.array(depths)


def kinds(segments):
    return [(s["name"], s["kind"]) for s in segments]


def test_flat_slope_down_ledge_up_and_flat_again_with_their_names():
    x, depth = profile((20, 0.0), (10, 0.05), (10, 0.0), (5, -0.5), (20, 0.0))
    segments = find_segments(x, depth)
    assert kinds(segments) == [("flat 1", "flat"), ("slope down", "slope down"), ("flat 2", "flat"),
                               ("ledge up", "ledge up"), ("flat 3", "flat")]
    assert segments[1]["steepest_deg"] == round(math.degrees(math.atan(0.05)), 2) == 2.86
    assert segments[3]["steepest_deg"] == round(math.degrees(math.atan(0.5)), 2) == 26.57
    assert segments[0]["x_start"] == 0.0 and segments[-1]["x_end"] == x[-1] == 65.0
    assert [s["x_start"] for s in segments] == sorted(s["x_start"] for s in segments)
    assert all(a["x_end"] < b["x_start"] for a, b in zip(segments, segments[1:]))


def test_a_slope_up_and_a_ledge_down():
    x, depth = profile((20, 0.0), (10, -0.05), (10, 0.0), (5, 0.5), (20, 0.0))
    assert [s["kind"] for s in find_segments(x, depth)] == ["flat", "slope up", "flat", "ledge down", "flat"]


def test_two_features_of_one_kind_are_numbered_one_of_a_kind_is_not():
    x, depth = profile((10, 0.0), (5, 0.05), (10, 0.0), (5, 0.05), (10, 0.0))
    assert [s["name"] for s in find_segments(x, depth)] == ["flat 1", "slope down 1", "flat 2", "slope down 2",
                                                          "flat 3"]


@pytest.mark.parametrize("slope, kind", [(FLAT_SLOPE * 0.9, "flat"), (FLAT_SLOPE * 1.1, "slope down"),
                                         (-FLAT_SLOPE * 1.1, "slope up")])
def test_the_flat_slope_threshold(slope, kind):
    x, depth = profile((10, 0.0), (10, slope), (10, 0.0))
    found = [s["kind"] for s in find_segments(x, depth)]
    assert found == (["flat"] if kind == "flat" else ["flat", kind, "flat"])


@pytest.mark.parametrize("degrees, shape", [(LEDGE_SLOPE_DEG - 0.1, "slope"), (LEDGE_SLOPE_DEG + 0.1, "ledge")])
def test_the_ledge_threshold_is_the_steepest_angle(degrees, shape):
    x, depth = profile((10, 0.0), (5, math.tan(math.radians(degrees))), (10, 0.0))
    (feature,) = [s for s in find_segments(x, depth) if s["kind"] != "flat"]
    assert feature["kind"] == f"{shape} down"
    assert feature["steepest_deg"] == pytest.approx(degrees, abs=0.01)


def beside(value):
    """The float below ``value``, ``value`` itself and the float above it."""
    return [math.nextafter(value, -math.inf), value, math.nextafter(value, math.inf)]


def test_a_gradient_of_exactly_the_flat_slope_is_a_slope_and_the_float_below_it_flat():
    below, on, above = beside(FLAT_SLOPE)
    slopes = np.array([below, on, above, -below, -on, -above, 0.0])
    assert slope_labels(slopes).tolist() == [0, 1, 1, 0, -1, -1, 0]
    assert slope_labels(slopes).dtype.kind == "i"


def test_a_steepest_angle_of_exactly_the_ledge_angle_is_a_ledge_and_the_float_below_it_a_slope():
    below, on, above = beside(LEDGE_SLOPE_DEG)
    assert [feature_shape(d) for d in (below, on, above)] == ["slope", "ledge", "ledge"]


def test_a_stretch_of_exactly_a_metre_is_kept_and_the_float_below_it_is_short():
    below, on, above = beside(MIN_SEGMENT_LENGTH)
    assert [is_short(length) for length in (below, on, above)] == [True, False, False]


def test_a_feature_shorter_than_a_metre_joins_the_segment_before_it():
    x, depth = profile((10, 0.0), (0.5, 0.05), (10, 0.0))  # 0.5 m of slope between two flats
    (segment,) = find_segments(x, depth)
    assert segment["kind"] == "flat" and segment["name"] == "flat"
    assert segment["x_start"] == 0.0 and segment["x_end"] == x[-1]
    assert MIN_SEGMENT_LENGTH == 1.0


def test_a_short_first_stretch_joins_the_segment_after_it():
    x, depth = profile((0.5, 0.0), (10, 0.05), (10, 0.0))
    segments = find_segments(x, depth)
    assert [s["kind"] for s in segments] == ["slope down", "flat"]
    assert segments[0]["x_start"] == 0.0


def test_a_feature_of_just_over_a_metre_is_kept():
    x, depth = profile((10, 0.0), (1.3, 0.05), (10, 0.0))
    assert [s["kind"] for s in find_segments(x, depth)] == ["flat", "slope down", "flat"]


@pytest.mark.parametrize("x, depth, start, end", [
    ([], [], 0.0, 0.0), ([3.0], [50.0], 3.0, 3.0), ([1.0, 2.0], [50.0, 60.0], 1.0, 2.0),
    ([5.0, 5.0, 5.0, 5.0], [50.0, 51.0, 52.0, 53.0], 5.0, 5.0),    # not moving
    ([5.0, 4.0, 3.0, 2.0], [50.0, 51.0, 52.0, 53.0], 5.0, 2.0)])   # backwards
def test_a_track_too_short_to_split_is_one_flat_whole_run(x, depth, start, end):
    assert find_segments(np.array(x), np.array(depth)) == [
        {"name": "whole run", "kind": "flat", "x_start": start, "x_end": end, "steepest_deg": 0.0}]


def test_a_track_shorter_than_two_grid_steps_is_one_flat_segment():
    x = np.array([0.0, 0.05, 0.1, 0.15])
    (segment,) = find_segments(x, 50.0 + x)  # a 45 degree seabed, but only 0.15 m of it
    assert segment == {"kind": "flat", "x_start": 0.0, "x_end": 0.15, "steepest_deg": 0.0, "name": "flat"}


# -- actuation and window metrics ---------------------------------------------------------------------------------

def series(n=5):
    t = np.arange(n) * 1.0
    return {"time": t, "vehicle.x": t * 2.0, "environment.seabed_depth": np.full(n, 50.0),
            "environment.altitude_ref": np.full(n, 2.0), "vehicle.z": np.array([48.0, 48.5, 47.0, 48.0, 49.0][:n]),
            "vehicle.phi": np.array([0.0, -0.3, 0.1, 0.0, 0.2][:n]), "vehicle.theta": np.array([0.1, 0.0, -0.4, 0.0,
                                                                                                0.0][:n]),
            "servos.delta_port": np.array([0.0, 0.1, -0.2, 0.1, 0.0][:n]),
            "servos.delta_tail": np.array([0.3, 0.3, 0.3, 0.3, 0.3][:n]),
            "controller.u_port": np.array([0.0, 0.2, -0.2, 0.2, 0.0][:n])}


def test_the_altitude_error_follows_the_icd():
    assert altitude_error(series()).tolist() == [0.0, 0.5, -1.0, 0.0, 1.0]


def test_actuation_of_each_flap_present():
    s = series()
    result = actuation(s, np.ones(5, dtype=bool))
    assert set(result) == {"max_abs_delta_port_rad", "rms_delta_port_rad", "total_variation_delta_port_rad",
                           "max_abs_u_port_rad", "total_variation_u_port_rad", "max_abs_delta_tail_rad",
                           "rms_delta_tail_rad", "total_variation_delta_tail_rad"}  # no stbd column: left out
    assert result["max_abs_delta_port_rad"] == 0.2
    assert result["rms_delta_port_rad"] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.01) / 5))
    assert result["total_variation_delta_port_rad"] == pytest.approx(0.1 + 0.3 + 0.3 + 0.1)
    assert result["max_abs_u_port_rad"] == 0.2
    assert result["total_variation_u_port_rad"] == pytest.approx(0.2 + 0.4 + 0.4 + 0.2)
    assert result["max_abs_delta_tail_rad"] == 0.3 and result["rms_delta_tail_rad"] == pytest.approx(0.3)
    assert result["total_variation_delta_tail_rad"] == 0.0
    assert "max_abs_u_port_rad" not in actuation(s, np.ones(5, dtype=bool), commands=False)


def test_actuation_of_one_row_and_of_none():
    s = series()
    one = actuation(s, np.array([False, False, True, False, False]))
    assert one["max_abs_delta_port_rad"] == 0.2 and one["rms_delta_port_rad"] == pytest.approx(0.2)
    assert one["total_variation_delta_port_rad"] == 0.0
    none = actuation(s, np.zeros(5, dtype=bool))
    assert math.isnan(none["max_abs_delta_port_rad"]) and math.isnan(none["rms_delta_port_rad"])
    assert none["total_variation_delta_port_rad"] == 0.0


def test_compute_metrics_overall_from_the_settle_time_on():
    metrics = compute_metrics(series(), settle_time=1.0)  # rows t = 1, 2, 3, 4 (t = 1 itself kept)
    overall = metrics["overall"]
    assert overall["samples"] == 4
    assert overall["max_abs_altitude_error_m"] == 1.0
    assert overall["rms_altitude_error_m"] == pytest.approx(math.sqrt((0.25 + 1.0 + 0.0 + 1.0) / 4))
    assert overall["max_abs_roll_rad"] == 0.3 and overall["max_abs_pitch_rad"] == 0.4
    assert overall["total_variation_delta_port_rad"] == pytest.approx(0.3 + 0.3 + 0.1)
    assert "max_abs_u_port_rad" not in overall  # commands only in "actuation"
    assert metrics["actuation"]["max_abs_u_port_rad"] == 0.2
    assert metrics["actuation"]["total_variation_u_port_rad"] == pytest.approx(0.4 + 0.4 + 0.2)
    (segment,) = metrics["segments"]  # the kept rows' 6 m of flat seabed: one flat, from their first x
    assert (segment["name"], segment["x_start"], segment["x_end"], segment["samples"]) == ("flat", 2.0, 8.0, 4)
    assert segment["max_abs_altitude_error_m"] == 1.0


# -- survivors of the second mutation run (docs/TESTING.md) ----------------------------------------------------

@pytest.mark.parametrize("x", [[0.0, 5.0, 10.0], [0.0, 0.0, 0.0, 10.0], [0.0, 10.0, 10.0]])
def test_three_rows_that_move_forward_are_split_on_the_grid(x):
    """From 3 rows on, and when the last x is ahead of the first (whatever the rows between), the track is
    resampled: one flat segment named "flat", not the "whole run"."""
    (segment,) = find_segments(np.array(x), np.full(len(x), 50.0))
    assert segment == {"kind": "flat", "x_start": 0.0, "x_end": 10.0, "steepest_deg": 0.0, "name": "flat"}


def test_the_grid_reaches_the_last_row():
    """A slope between the last two rows, 10 m apart, is on the grid: the track ends in a ledge."""
    x = np.concatenate([np.arange(0.0, 10.0, 0.05), [10.0, 20.0]])
    depth = np.where(x <= 10.0, 50.0, 60.0)
    assert [s["kind"] for s in find_segments(x, depth)] == ["flat", "ledge down"]


def test_a_grid_of_three_points_has_slopes():
    """0.25 m of a 45-degree seabed: grid 0, 0.1, 0.2 m, central and one-sided differences, a ledge."""
    x = np.arange(6) * 0.05
    (segment,) = find_segments(x, 50.0 + x)
    assert segment["kind"] == "ledge down" and segment["steepest_deg"] == 45.0


def test_a_three_point_grid_whose_first_point_is_flat_is_one_feature():
    """Flat to 0.1 m, then 45 degrees: labels flat, slope, slope; the flat point (0 m long) joins the feature."""
    x = np.arange(6) * 0.05
    depth = 50.0 + np.clip(x - 0.1, 0.0, None)
    (segment,) = find_segments(x, depth)
    assert segment["kind"] == "ledge down" and segment["x_start"] == 0.0


def test_a_flat_s_steepest_angle_is_its_own():
    """The steepest angle of a segment is over its own grid points, not the next segment's first."""
    x, depth = profile((20, 0.0), (10, 0.05), (10, 0.0))
    flat, slope, flat_after = find_segments(x, depth)
    assert flat["steepest_deg"] < math.degrees(math.atan(FLAT_SLOPE))
    assert flat_after["steepest_deg"] < math.degrees(math.atan(FLAT_SLOPE))
    assert slope["steepest_deg"] == 2.86


def test_a_short_first_stretch_of_two_joins_the_other():
    x, depth = profile((0.5, 0.0), (10, 0.05))
    assert [s["kind"] for s in find_segments(x, depth)] == ["slope down"]


def test_a_short_feature_between_two_others_of_different_kinds_joins_the_one_before():
    x, depth = profile((10, 0.0), (0.5, -0.05), (5, 0.5), (10, 0.0))  # a short rise, then a ledge down
    flat, ledge, flat_after = find_segments(x, depth)
    assert (flat["kind"], ledge["kind"], flat_after["kind"]) == ("flat", "ledge down", "flat")
    assert flat["x_end"] == pytest.approx(10.4, abs=0.1)  # the flat takes the short slope (10 to 10.5 m)


def test_every_short_feature_is_merged_not_only_the_first():
    x, depth = profile((10, 0.0), (0.5, 0.05), (10, 0.0), (0.5, -0.05), (10, 0.0))
    (segment,) = find_segments(x, depth)
    assert segment["kind"] == "flat" and segment["x_end"] == x[-1]


def test_the_total_variation_of_two_rows_is_their_difference():
    s = series()
    result = actuation(s, np.array([True, False, True, False, False]))
    assert result["total_variation_delta_port_rad"] == pytest.approx(0.2)
    assert result["total_variation_u_port_rad"] == pytest.approx(0.2)
