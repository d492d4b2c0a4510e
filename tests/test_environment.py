"""Environment core: seabed profiles, tow speed, altitude reference schedule, disturbances."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seavis_core.environment import (
    LEDGES_CSV, EnvironmentModel, EnvironmentParameters, FlatSeabed, SeabedProfile, make_seabed,
    parse_altitude_steps, read_profile_csv,
)
from seavis_core.errors import ParameterError
from seavis_core.units import DEG

LEDGES = np.loadtxt(LEDGES_CSV, delimiter=",", skiprows=1)
LEDGES_SEABED = read_profile_csv(LEDGES_CSV)


def model(**values):
    return EnvironmentModel(EnvironmentParameters(**values))


# -- seabed ----------------------------------------------------------------------------
def test_ledges_profile_matches_the_reference_description():
    seabed = model().seabed
    assert isinstance(seabed, SeabedProfile) and seabed.uniform
    assert seabed.depth(0.0) == 29.84
    assert seabed.depth(5.0) == 29.84                       # the reference vehicle's start
    assert seabed.depth(-10.0) == 29.84                     # clamped before the start
    assert seabed.depth(200.0) == seabed.depth(1e4) == LEDGES[-1, 1]
    # Slope at 3.55 deg from x = 11.7 m rising 1.07 m, then tapering over another 0.41 m.
    slope_start = 11.7
    slope_end = slope_start + 1.07 / math.tan(3.55 * DEG)
    gradient = (seabed.depth(slope_start + 1.0) - seabed.depth(slope_start + 11.0)) / 10.0
    assert math.atan(gradient) / DEG == pytest.approx(3.55, abs=0.02)
    assert 29.84 - seabed.depth(slope_end) == pytest.approx(1.07, abs=0.01)
    plateau = seabed.depth(55.0)
    assert 29.84 - plateau == pytest.approx(1.07 + 0.41, abs=0.02)
    # A 1.02 m downward ledge, a flat, a 1.02 m upward ledge, a final flat at the plateau depth.
    lower = seabed.depth(90.0)
    assert lower - plateau == pytest.approx(1.02, abs=0.01)
    assert lower - seabed.depth(150.0) == pytest.approx(1.02, abs=0.01)
    xs = np.arange(65.0, 80.0, 0.01)
    steepest = max(abs(seabed.depth(b) - seabed.depth(a)) / 0.01 for a, b in zip(xs, xs[1:]))
    assert math.atan(steepest) / DEG == pytest.approx(18.0, abs=0.5)


def test_ledges_interpolation_equals_numpy_interp():
    seabed = model().seabed
    xs = np.concatenate([LEDGES[:, 0], np.linspace(-1.0, 201.0, 5003), LEDGES[:, 0] + 1e-12])
    ours = np.array([seabed.depth(float(x)) for x in xs])
    assert np.max(np.abs(ours - np.interp(xs, LEDGES[:, 0], LEDGES[:, 1]))) < 1e-9
    # At the tabulated points the table value comes back exactly.
    assert [seabed.depth(float(x)) for x in LEDGES[:, 0]] == LEDGES[:, 1].tolist()


@settings(max_examples=200)
@given(st.floats(min_value=-50.0, max_value=250.0))
def test_ledges_lookup_property(x):
    assert LEDGES_SEABED.depth(x) == pytest.approx(float(np.interp(x, LEDGES[:, 0], LEDGES[:, 1])), abs=1e-9)


def test_flat_profile():
    env = model(profile="flat")
    assert isinstance(env.seabed, FlatSeabed)
    assert env.seabed.depth(-3.0) == env.seabed.depth(123.4) == 29.84
    assert model(profile="flat", flat_depth=12.5).outputs(3.0, 77.0)[1] == 12.5


def test_user_csv_profile(tmp_path):
    path = tmp_path / "course.csv"
    path.write_text("x_m,seabed_depth_m\n0,20\n10,22\n15,21\n40,21.5\n")
    env = model(profile=str(path))
    assert not env.seabed.uniform  # bisection path
    for x, depth in [(-1, 20), (0, 20), (5, 21), (10, 22), (12.5, 21.5), (27.5, 21.25), (40, 21.5), (99, 21.5)]:
        assert env.seabed.depth(x) == pytest.approx(depth, abs=1e-12)
    uniform = tmp_path / "uniform.csv"
    uniform.write_text("x_m,seabed_depth_m\n" + "".join(f"{0.5 * i},{10 + 0.1 * i}\n" for i in range(11)))
    seabed = make_seabed(str(uniform), 0.0)
    assert seabed.uniform
    assert seabed.depth(1.25) == pytest.approx(10.25)


def test_csv_without_header_and_with_blank_lines(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("0, 5\n\n2, 7\n")
    assert read_profile_csv(path).depth(1.0) == pytest.approx(6.0)


@pytest.mark.parametrize("content, fragment", [
    ("x_m,seabed_depth_m\n0,20\n10,22,3\n", "expected 2 columns"),
    ("x_m,seabed_depth_m\n0,20\n10,deep\n", "not two numbers"),
    ("x_m,seabed_depth_m\n0,20\n10,22\n10,23\n", "strictly increasing"),
    ("x_m,seabed_depth_m\n0,20\n-1,22\n", "strictly increasing"),
    ("x_m,seabed_depth_m\n0,20\n", "at least two"),
    ("", "at least two"),
    ("x_m,seabed_depth_m\n0,20\n1,inf\n", "finite"),
])
def test_malformed_csv_is_named(tmp_path, content, fragment):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ParameterError) as info:
        model(profile=str(path))
    assert info.value.name == "profile"
    assert str(path) in str(info.value)
    assert fragment in str(info.value)


@pytest.mark.parametrize("profile", ["ledge", "Flat", "", "/no/such/file.csv"])
def test_unknown_profile_is_named(profile):
    with pytest.raises(ParameterError) as info:
        model(profile=profile)
    assert info.value.name == "profile"
    assert "'profile'" in str(info.value)
    if profile:
        assert profile in str(info.value)


def test_unreadable_profile_is_named(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(ParameterError) as info:
        model(profile=str(path))
    assert info.value.name == "profile" and str(path) in str(info.value)


# -- tow speed -------------------------------------------------------------------------
def test_speed_ramp():
    env = model()
    assert [env.speed(t) for t in (0.0, 0.5, 1.0, 2.0, 100.0)] == [0.0, 2.5, 5.0, 5.0, 5.0]
    assert env.speed(0.005) == pytest.approx(0.025)
    slow = model(survey_speed=2.0, ramp_time=4.0)
    assert [slow.speed(t) for t in (0.0, 1.0, 4.0, 9.0)] == [0.0, 0.5, 2.0, 2.0]
    assert model(ramp_time=0.0).speed(0.005) == 5.0


def test_speed_accelerate():
    env = model(speed_mode="accelerate", acceleration=0.1)
    assert [env.speed(t) for t in (0.0, 10.0, 25.0, 50.0, 80.0)] == pytest.approx([0.0, 1.0, 2.5, 5.0, 5.0])
    assert model(speed_mode="accelerate", acceleration=0.5, survey_speed=3.0).speed(100.0) == 3.0


# -- altitude reference ----------------------------------------------------------------
def test_constant_altitude_reference():
    assert model().altitude_reference(123.0) == 1.0
    assert model(altitude_ref_start=2.5).outputs(0.0, 0.0)[2] == 2.5


def test_altitude_step_schedule():
    env = model(altitude_steps=" 10:1.5; 20 : 2.0 ;30:2.5;")
    values = [env.altitude_reference(t) for t in (0.0, 9.99, 10.0, 15.0, 20.0, 29.0, 30.0, 1e3)]
    assert values == [1.0, 1.0, 1.5, 1.5, 2.0, 2.0, 2.5, 2.5]
    # A master time accumulated as 2000 x 0.005 s is "at" 10 s.
    t = 0.0
    for _ in range(2000):
        t += 0.005
    assert env.altitude_reference(t) == 1.5
    assert parse_altitude_steps("") == ([], [])


@pytest.mark.parametrize("text", ["10-1.5", "a:b", "10:1;5:2", "10:1;10:2", "10:-1", "10:0", "10:1:2",
                                  "10:nan", "inf:1", "10:"])
def test_malformed_altitude_steps_are_named(text):
    with pytest.raises(ParameterError) as info:
        model(altitude_steps=text)
    assert info.value.name == "altitude_steps"


# -- disturbances ------------------------------------------------------------------------
def test_disturbances_are_off_by_default():
    env = model()
    assert all(env.disturbance(t, x) == (0.0, 0.0, 0.0) for t in np.arange(0.0, 30.0, 0.37)
               for x in (0.0, 60.0, 100.0, 147.0))


def test_disturbances_only_inside_the_x_window():
    env = model(disturbance_sigma=0.4, seed=11)
    for t in np.arange(0.0, 40.0, 0.5):
        assert env.disturbance(t, 51.99) == (0.0, 0.0, 0.0)
        assert env.disturbance(t, 148.01) == (0.0, 0.0, 0.0)
        assert env.disturbance(t, 0.0) == (0.0, 0.0, 0.0)
        assert all(v != 0.0 for v in env.disturbance(t, 52.0))
        assert all(v != 0.0 for v in env.disturbance(t, 148.0))
        assert env.disturbance(t, 52.0) == env.disturbance(t, 100.0)


def test_disturbances_held_within_each_interval():
    env = model(disturbance_sigma=0.4, seed=2, disturbance_reading="force")
    x = 100.0
    for k in range(10):
        inside = [env.disturbance(2.0 * k + dt, x) for dt in np.arange(0.0, 1.999, 0.005)]
        assert len(set(inside)) == 1
        assert env.disturbance(2.0 * k + 2.0, x) != inside[0]
        xi = env.disturbances.draw(k)
        assert inside[0] == pytest.approx((0.8 * xi[0], 6.0 * xi[1], 2.0 * xi[2]))  # gains [2, 15, 5] * 0.4


def test_disturbance_boundary_with_accumulated_master_time():
    env = model(disturbance_sigma=0.4)
    t = 0.0
    for _ in range(400):
        t += 0.005  # 1.99999999999998..., meant as 2 s
    assert env.disturbances.interval(t) == 1
    assert env.disturbance(t, 100.0) == env.disturbance(2.0, 100.0)


def test_disturbance_sampling_does_not_depend_on_the_step_size():
    fine, coarse = model(disturbance_sigma=0.4, seed=9), model(disturbance_sigma=0.4, seed=9)
    fine_values = {round(k * 0.005, 6): fine.disturbance(k * 0.005, 80.0) for k in range(4001)}
    for k in range(1001):
        assert coarse.disturbance(k * 0.02, 80.0) == fine_values[round(k * 0.02, 6)]


def test_disturbance_statistics():
    env = model(disturbance_sigma=0.4, seed=2024)
    n = 20000
    draws = np.array([env.disturbances.draw(k) for k in range(n)]) * 0.4 * np.array([2.0, 15.0, 5.0])
    # Sample std of a normal has relative standard error 1/sqrt(2n) = 0.5 %.
    assert draws.std(axis=0, ddof=1) == pytest.approx([0.8, 6.0, 2.0], rel=0.03)
    assert np.all(np.abs(draws.mean(axis=0)) < 5.0 * np.array([0.8, 6.0, 2.0]) / math.sqrt(n))
    correlation = np.corrcoef(draws.T)
    assert np.all(np.abs(correlation[np.triu_indices(3, 1)]) < 5.0 / math.sqrt(n))


def test_disturbances_reproducible_by_seed():
    times = np.arange(0.0, 60.0, 0.25)
    a, b, c = (model(profile="flat", disturbance_sigma=0.4, seed=seed) for seed in (5, 5, 6))
    a, b, c = ([env.disturbance(t, 90.0) for t in times] for env in (a, b, c))
    assert a == b
    assert a != c


def test_random_hold_lengths():
    env = model(disturbance_sigma=0.4, disturbance_hold=2.0, disturbance_hold_jitter=1.0, seed=3)
    seq = env.disturbances
    holds = [end - start for start, end in (seq.bounds(k) for k in range(2000))]
    assert 1.0 <= min(holds) and max(holds) <= 3.0
    assert sum(holds) / len(holds) == pytest.approx(2.0, abs=0.05)
    # Held within each random interval; the draws are the same as without jitter.
    start, end = seq.bounds(7)
    assert len({env.disturbance(t, 60.0) for t in np.linspace(start, end - 1e-6, 50)}) == 1
    fixed = model(disturbance_sigma=0.4, seed=3).disturbances
    assert [seq.draw(k) for k in range(50)] == [fixed.draw(k) for k in range(50)]
    # Going back in time finds the right interval again.
    assert seq.interval(start + 1e-3) == 7


def test_outputs_tuple():
    env = model(disturbance_sigma=0.4, profile="flat", flat_depth=20.0)
    U, seabed, ref, F, Mr, Mp, a, alpha_r, alpha_p = env.outputs(0.5, 60.0)
    assert (U, seabed, ref) == (2.5, 20.0, 1.0)
    assert (F, Mr, Mp) == (0.0, 0.0, 0.0)
    assert (a, alpha_r, alpha_p) == env.disturbance(0.5, 60.0)
    force = model(disturbance_sigma=0.4, profile="flat", flat_depth=20.0, disturbance_reading="force")
    assert force.outputs(0.5, 60.0)[3:] == (*force.disturbance(0.5, 60.0), 0.0, 0.0, 0.0)


# -- parameters -----------------------------------------------------------------------
def test_defaults():
    P = EnvironmentParameters()
    assert (P.profile, P.flat_depth, P.speed_mode, P.survey_speed, P.ramp_time) == ("ledges", 29.84, "ramp", 5.0, 1.0)
    assert (P.altitude_ref_start, P.altitude_steps, P.disturbance_sigma) == (1.0, "", 0.0)
    assert (P.disturbance_gain_heave, P.disturbance_gain_roll, P.disturbance_gain_pitch) == (2.0, 15.0, 5.0)
    assert (P.disturbance_hold, P.disturbance_hold_jitter) == (2.0, 0.0)
    assert (P.disturbance_x_start, P.disturbance_x_end, P.seed) == (52.0, 148.0, 0.0)
    assert P.flat_depth == LEDGES[0, 1]


@pytest.mark.parametrize("name, value", [
    ("speed_mode", "fast"), ("survey_speed", -1.0), ("ramp_time", -0.1), ("acceleration", 0.0),
    ("altitude_ref_start", 0.0), ("disturbance_sigma", -0.4), ("disturbance_hold", 0.0),
    ("disturbance_hold_jitter", 2.0), ("disturbance_x_end", 10.0), ("seed", 0.5), ("seed", -3.0),
    ("flat_depth", float("nan")),
])
def test_bad_parameters_are_named(name, value):
    with pytest.raises(ParameterError) as info:
        model(**{name: value})
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)


# -- disturbance reading ---------------------------------------------------------------------
def test_the_reading_is_acceleration_by_default_with_the_papers_scaling():
    env = model(disturbance_sigma=0.4, seed=3)
    assert env.reading == "acceleration"
    for k in range(5):
        xi = env.disturbances.draw(k)
        out = env.outputs(2.0 * k + 0.5, 100.0)
        assert out[3:6] == (0.0, 0.0, 0.0)  # no forces
        assert out[6:] == pytest.approx((2.0 * 0.4 * xi[0], 15.0 * DEG * 0.4 * xi[1], 5.0 * DEG * 0.4 * xi[2]))


def test_both_readings_use_the_same_draws_for_the_same_seed():
    accel = model(disturbance_sigma=0.4, seed=21)
    force = model(disturbance_sigma=0.4, seed=21, disturbance_reading="force")
    for t in np.arange(0.0, 60.0, 0.25):
        a, f = accel.outputs(t, 100.0), force.outputs(t, 100.0)
        assert f[6:] == (0.0, 0.0, 0.0)
        assert a[6] * 2.0 == pytest.approx(f[3] * 2.0)          # both 2·σ·ξ_heave (m/s² and N)
        assert a[7] == pytest.approx(f[4] * DEG)                 # 15 deg/s² against 15 N·m per unit draw
        assert a[8] == pytest.approx(f[5] * DEG)


def test_the_heave_acceleration_has_the_stated_sigma_for_a_fixed_seed():
    """σ of a_heave = disturbance_accel_gain_heave · disturbance_sigma = 0.8 m/s² (acceleration reading).

    Sampled once per hold interval over 2000 intervals of seed 7: the sample σ is within 3 % of the stated
    value (its standard error is 1.6 %), and the recorded value for this seed is fixed.
    """
    env = model(disturbance_sigma=0.4, seed=7)
    samples = np.array([env.outputs(2.0 * k + 1.0, 100.0)[6] for k in range(2000)])
    assert np.std(samples) == pytest.approx(0.8, rel=0.03)
    assert abs(np.mean(samples)) < 0.06
    assert float(np.std(samples)) == pytest.approx(STATED_SIGMA_SEED7, abs=1e-9)
    force = model(disturbance_sigma=0.4, seed=7, disturbance_reading="force")
    forces = np.array([force.outputs(2.0 * k + 1.0, 100.0)[3] for k in range(2000)])
    assert np.std(forces / (29.3 + 87.0)) == pytest.approx(2.0 * 0.4 / 116.3, rel=0.03)  # 0.0069 m/s²


#: The sample σ [m/s²] of a_heave at seed 7 over the first 2000 hold intervals (draws are a fixed function of the seed).
STATED_SIGMA_SEED7 = 0.7857968522095469


@pytest.mark.parametrize("value", ["forces", "", "Acceleration"])
def test_an_unknown_reading_is_named(value):
    with pytest.raises(ParameterError) as info:
        model(disturbance_reading=value)
    assert info.value.name == "disturbance_reading"
