"""The paper's PID tuning rule, shared by both PID designs (components/seavis_design/pid_tuning.py).

The tuned tables themselves are checked bit for bit against the FMUs' in tests/test_gain_tables.py and
against their records in tests/test_pid.py and tests/test_controller_fmus.py; these are the rule's parts.
"""

import math

import pytest

from seavis_design import pid_tuning as pt


def candidate(scale, settling, miss, pitch=0.01):
    return pt.Candidate(miss, scale, {"altitude_scale": scale}, settling, pitch)


def test_the_scan_is_geometric_with_both_ends_exact():
    scales = pt.geometric_scales((0.25, 4.0), 5)
    assert scales == [0.25, 0.5, 1.0, 2.0, 4.0]
    assert len(pt.geometric_scales((0.25, 1.0))) == pt.SCAN_POINTS == 25
    assert pt.geometric_scales((0.25, 1.0))[-1] == 1.0


def test_the_closest_is_kept_and_the_smaller_scale_on_a_tie():
    a, b, c = candidate(0.5, 3.0, 0.2), candidate(0.4, 2.6, 0.2), candidate(0.3, 2.0, 0.8)
    assert pt.closest([a, b, c]) is b
    assert pt.closest([c, a]) is a


def test_the_rule_matches_within_ten_percent_inclusive_and_never_without_settling():
    assert pt.TOLERANCE == 0.10
    assert pt.matches(2.75, 2.5) and pt.matches(2.25, 2.5)  # exactly 10 % (exact doubles)
    assert not pt.matches(2.7500001, 2.5) and not pt.matches(2.2499999, 2.5)
    assert not pt.matches(math.inf, 2.5)


def test_the_experiments_differ_only_by_plant_and_band():
    assert (pt.PHYSICAL.plant, pt.PHYSICAL.band) == ("physical", 0.05)
    assert (pt.REFERENCE.plant, pt.REFERENCE.band) == ("reference", 0.10)
    assert pt.PHYSICAL.description == ("0.5 m altitude-reference step at t = 5.0 s, 5.0 m/s, flat seabed, 0.05 m "
                                       "band, servo model, exact sensors")


def test_the_record_keeps_its_keys_in_order_with_a_designs_own_entries_between():
    best = candidate(0.5, math.inf, math.inf, pitch=0.1)
    tuning = pt.Tuning(pt.REFERENCE, pt.Response(2.0, 0.05, None), [candidate(0.25, 3.1234567, 1.1234567), best],
                       best, (0.25, 0.5))
    record = pt.tuning_record(tuning, "an LQR", "why", after_pitch={"extra": 1}, after_scan={"last": 2})
    assert list(record) == [
        "rule", "plant", "lqr", "experiment", "speed_m_s", "step_m", "band_m", "tolerance", "lqr_settling_time_s",
        "pid_settling_time_s", "matched", "altitude_scale", "bracket", "max_abs_pitch_rad", "pitch_objective_rad",
        "pitch_within_objective", "lqr_max_abs_pitch_rad", "extra", "structure_limited", "reason", "scan",
        "scan_columns", "last"]
    assert record["pid_settling_time_s"] is None and record["matched"] is False and record["structure_limited"]
    assert record["pitch_within_objective"] is False and record["pitch_objective_rad"] == pytest.approx(0.0872665)
    assert record["band_m"] == 0.10 and record["bracket"] == [0.25, 0.5] and record["plant"] == "reference"
    assert record["scan"] == [[0.25, 3.123457, 0.01], [0.5, None, 0.1]]
    assert record["scan_columns"] == ["altitude_scale", "pid_settling_time_s", "max_abs_pitch_rad"]
