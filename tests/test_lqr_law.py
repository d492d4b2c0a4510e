"""The cascaded LQR's control law step by step, every state to the bit (issue 25, its mutation run).

A hand-made table whose every gain differs (13 inner columns per flap, 5 outer numbers, two speeds, U between
them) runs a fixed sequence of steps: off before the start time, the depth-rate command and its rate on their
limits, the flaps saturated both ways with either integrator halted, a longer step, a drop below the enable
speed and the restart after it. ``tests/data/lqr_law.json`` holds what this code computed when the test was
written (tests/test_lqr.py shows that law, on the designed table, holds the vehicle); a change of any term of the
law changes some of those numbers. A deliberate change of the law regenerates the file with
``PYTHONPATH=components python tests/test_lqr_law.py`` and says why in its commit.

The states that sequence does not reach are checked on a plainer table (``plain_table``: one set of gains at both
speeds, no state feedback but the ζ column), one first step each, with the values written from the law: which of
the reference rate's two limits binds (and their tie), a rate exactly on its limit and either side, and when a
saturated flap, the depth-rate command's limit or a zero push halts ξ and ζ.
"""

import json
import sys
from pathlib import Path

import pytest

from seavis_core.controller_parameters import LQRParameters
from seavis_core.errors import ParameterError
from seavis_core.lqr import TABLE_FORMAT, LQRController, load_gain_table

PINNED = Path(__file__).resolve().parent / "data" / "lqr_law.json"


def table():
    def K(s): return [[s * (1 + 0.1 * j + 0.01 * c) * (-1) ** (c // 2) for c in range(6)] for j in range(3)]
    def M(s, base): return [[s * base * (1 + 0.2 * j + 0.05 * c) for c in range(3)] for j in range(3)]
    return {"speeds": [0.5, 5.0], "K": [K(2.5), K(3.5)], "K_servo": [M(1.0, 0.1), M(1.5, 0.1)],
            "K_delay": [M(1.0, 0.05), M(2.0, 0.05)], "n_u": [[0.3, 0.35, -0.4], [0.5, 0.45, -0.6]],
            "n_theta": [-0.5, -0.7], "k_p": [0.3, 0.5], "k_i": [0.2, 0.4], "pitch_rate_limit": [0.5, 0.6],
            "pitch_reference_limit": 0.1, "flap_reference_rate": 0.8, "servo_time_constant": 0.4,
            "prefilter_bandwidth": 3.0, "seabed_filter_time": 0.5}


STEPS = [  # time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, deltas
    (0.5, 0.02, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0, (0.0, 0.0, 0.0)),       # before start_time
    (1.0, 0.02, 1.2, 0.05, 0.01, -0.02, 0.03, 0.01, 2.0, 1.0, (0.01, -0.02, 0.03)),
    (1.02, 0.02, 1.25, 0.1, 0.02, -0.01, 0.0, -0.02, 2.0, 1.0, (0.02, 0.0, -0.01)),
    (1.04, 0.02, 0.2, -0.2, 0.05, 0.04, -0.1, 0.05, 2.5, 1.0, (0.1, -0.1, 0.2)),  # far too low: limits
    (1.06, 0.02, 0.1, -0.3, -0.3, 0.3, 0.5, -0.4, 2.5, 1.0, (0.3, -0.3, 0.3)),   # flaps saturate
    (1.08, 0.04, 2.5, 0.4, 0.3, -0.3, -0.5, 0.4, 1.5, 1.0, (-0.3, 0.3, -0.3)),   # other side, another dt
    (1.12, 0.04, 2.6, 0.2, 0.0, 0.0, 0.0, 0.0, 0.3, 1.0, (0.0, 0.0, 0.0)),       # below enable speed
    (1.16, 0.02, 1.1, 0.01, 0.001, 0.002, 0.003, 0.004, 2.0, 1.0, (0.001, 0.002, 0.003)),  # restart
    (1.18, 0.02, 0.95, -0.01, 0.0, 0.001, 0.0, 0.0, 2.0, 1.0, (0.0, 0.001, 0.0)),
    (1.20, 0.02, 2.5, 0.3, 0.3, -0.3, -0.5, 0.4, 2.0, 1.0, (-0.3, 0.3, -0.3)),  # saturated, sinking
    (1.22, 0.02, 0.1, -0.3, -0.3, 0.3, 0.5, -0.4, 2.0, 1.0, (0.3, -0.3, 0.3)),   # saturated, rising
]

STATE = ("command", "unsaturated", "integral", "tracking_integral", "integrating", "tracking_integrating",
         "active", "seabed_rate", "z_dot_command", "z_dot_reference", "z_dot_reference_rate", "pitch_reference")



def run(flap_reference_rate=None, steps=None, **params):
    values = table()
    if flap_reference_rate is not None:
        values["flap_reference_rate"] = flap_reference_rate
    core = LQRController(values, LQRParameters(**{"flap_angle_source": "sensors", **params}))
    states = []
    for time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, deltas in (STEPS if steps is None else steps):
        core.update(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, *deltas)
        states.append([list(v) if isinstance(v, list) else v for v in (getattr(core, name) for name in STATE)])
    return states


#: Active from the first step (no restart before it), the flaps' rate limit binding on the depth-rate
#: reference's rate, and the controller's own servo model for the flap angles.
FROM_THE_START = STEPS[1:]
RUNS = {"design": {}, "ablations": {"seabed_feedforward": False, "flap_angle_feedback": False},
        "from_the_start": {"flap_reference_rate": 0.02, "steps": FROM_THE_START, "flap_angle_source": "model"}}


@pytest.mark.parametrize("variant", sorted(RUNS))
def test_every_state_after_every_step_is_the_pinned_one(variant):
    pinned = json.loads(PINNED.read_text())[variant]
    steps = RUNS[variant].get("steps", STEPS)
    for step, (ours, expected) in enumerate(zip(run(**RUNS[variant]), pinned)):
        assert dict(zip(STATE, ours)) == dict(zip(STATE, expected)), f"step {step}: {steps[step]}"
    assert len(pinned) == len(steps)


def test_a_core_that_has_not_stepped_is_inactive_with_zero_commands():
    core = LQRController(table(), LQRParameters())
    assert core.active is False and core.command == core.unsaturated == [0.0, 0.0, 0.0]
    assert core.flap_model is not None  # flap_angle_source "model": the controller's own servo model
    assert LQRController(table(), LQRParameters(flap_angle_source="sensors")).flap_model is None


def test_without_angle_inputs_the_measured_angles_are_zero():
    given, default = (LQRController(table(), LQRParameters(flap_angle_source="sensors")) for _ in range(2))
    for time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, _ in STEPS[1:4]:
        assert default.update(time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref) == given.update(
            time, dt, altitude, z_dot, phi, theta, p, q, U, altitude_ref, 0.0, 0.0, 0.0)


def test_the_sequence_reaches_every_branch_of_the_law():
    states = [dict(zip(STATE, s)) for s in json.loads(PINNED.read_text())["design"]]
    assert not states[0]["active"] and not states[6]["active"] and states[7]["active"]
    assert any(s["command"] != s["unsaturated"] for s in states)
    assert {max(s["command"]) for s in states} >= {20.0 * 3.141592653589793 / 180.0}
    assert any(not s["integrating"] for s in states) and any(not s["tracking_integrating"] for s in states)


def test_only_the_cascaded_design_runs_here():
    with pytest.raises(ParameterError) as caught:
        LQRController(table(), LQRParameters(design="paper"))
    assert str(caught.value) == "parameter 'design': LQRController is the cascaded design, got 'paper'"


@pytest.mark.parametrize("key, value", [("K", [[[0.0] * 5] * 3] * 2), ("n_u", [[0.0, 0.0], [0.0, 0.0]]),
                                        ("K_servo", [[[0.0] * 3] * 2] * 2)])
def test_a_table_of_the_wrong_shape_is_refused_with_its_text(key, value):
    values = table()
    values[key] = value
    with pytest.raises(ValueError) as caught:
        LQRController(values, LQRParameters(flap_angle_source="sensors"))
    assert str(caught.value) == ("gain table: K must be 3x6, K_servo and K_delay 3x3, n_u 3 long, and n_theta, "
                                 "k_p, k_i, pitch_rate_limit one number per speed")


def test_a_table_file_of_another_format_is_refused(tmp_path):
    path = tmp_path / "lqr_gains.json"
    path.write_text(json.dumps({"format": "seavis-pid-gains/2"}))
    with pytest.raises(ValueError, match=f"not a {TABLE_FORMAT} table"):
        load_gain_table(path)
    path.write_text(json.dumps({"format": TABLE_FORMAT, **table()}))
    assert load_gain_table(path)["k_i"] == [0.2, 0.4]


# -- the two limits of the reference's rate, and a low flap saturation's halt of ξ, by hand ------------------------
PER_SPEED = ("n_u", "n_theta", "k_p", "k_i", "pitch_rate_limit")


def plain_table(zeta_gain=0.0, **changes):
    """One set of gains at both speeds (interpolation returns them exactly): no state feedback but the ζ column
    (``zeta_gain``, 0 by default), each flap fed back its own angle only (K_servo the identity), n_u = (0.3, 0.35,
    −0.4), n_θ = −0.5, k_p = 0.3, k_i = 0.2, θ̇_max = 0.5, θ_max = 0.1, ω_u = 0.8, ω_r = 3; ``changes`` replace
    those (one value, used at both speeds)."""
    values = {"n_u": [0.3, 0.35, -0.4], "n_theta": -0.5, "k_p": 0.3, "k_i": 0.2, "pitch_rate_limit": 0.5,
              "pitch_reference_limit": 0.1, "flap_reference_rate": 0.8, "servo_time_constant": 0.4,
              "prefilter_bandwidth": 3.0, "seabed_filter_time": 0.5, **changes}
    K = [[zeta_gain, 0.0, 0.0, 0.0, 0.0, 0.0] for _ in range(3)]
    identity = [[1.0 if r == c else 0.0 for c in range(3)] for r in range(3)]
    return {"speeds": [0.5, 5.0], "K": [K] * 2, "K_servo": [identity] * 2, "K_delay": [[[0.0] * 3] * 3] * 2,
            **{key: [value] * 2 if key in PER_SPEED else value for key, value in values.items()}}


def first_step(table_values, altitude, deltas=(0.0, 0.0, 0.0), U=2.0, dt=0.02, altitude_ref=1.0, **params):
    """A controller after its first active step at rest (z_dot, angles and rates 0)."""
    core = LQRController(table_values, LQRParameters(flap_angle_source="sensors", **params))
    core.update(1.0, dt, altitude, 0.0, 0.0, 0.0, 0.0, 0.0, U, altitude_ref, *deltas)
    return core


@pytest.mark.parametrize("pitch_rate_limit, flap_reference_rate, limited_rate", [
    (0.01, 0.02, 0.01 * 2.0 / 0.5),   # the pitch rate's limit θ̇_max U/|n_θ| = 0.04 binds; the flaps' would be 0.1
    (0.01, 0.005, 0.005 * 2.0 / 0.4),  # the flaps' limit ω_u U/max|n_u| = 0.025 binds; the pitch rate's is 0.04
])
def test_the_reference_s_rate_is_held_to_the_lower_of_its_two_limits(pitch_rate_limit, flap_reference_rate,
                                                                      limited_rate):
    """ż̈_max = min(θ̇_max U/|n_θ|, ω_u U/max|n_u|). At U = 2 m/s, 1.5 m too high, ż_c is on its limit
    θ_max U/|n_θ| = 0.4 m/s and the prefilter's first rate dt·ω_r²·ż_c = 0.072 m/s² is above both limits."""
    core = first_step(plain_table(pitch_rate_limit=pitch_rate_limit, flap_reference_rate=flap_reference_rate),
                      altitude=2.5)
    assert core.z_dot_command == pytest.approx(0.1 * 2.0 / 0.5, rel=1e-15)
    assert core.z_dot_reference_rate == pytest.approx(limited_rate, rel=1e-15)
    assert core.z_dot_reference == pytest.approx(0.02 * limited_rate, rel=1e-15)
    assert core.pitch_reference == pytest.approx(-0.5 / 2.0 * 0.02 * limited_rate, rel=1e-15)


@pytest.mark.parametrize("port_angle, altitude, halted", [
    (1.0, 1.05, False),   # port saturated low, ξ's push on it +0.003 (away from the limit): ξ integrates
    (1.0, 0.95, True),    # port saturated low, push −0.003 (into the limit): ξ halts
    (-1.0, 1.05, True),   # port saturated high, push +0.003 (into the limit): ξ halts
    (-1.0, 0.95, False),  # port saturated high, push −0.003: ξ integrates
])
def test_a_saturated_flap_halts_the_altitude_integral_only_when_its_push_is_into_the_limit(port_angle, altitude,
                                                                                          halted):
    """The port flap measured 1 rad off its reference saturates (v ≈ −angle, |v| > 20°); the others and ż_c do
    not, and the ζ row of K is 0 (no inner push). ξ's push on port is n_u,port·(−k_i e) = 0.3·(−0.2 e), e = 1 − h:
    ±0.003, small beside 1. ξ halts only when that push drives port further into its limit."""
    core = first_step(plain_table(), altitude, deltas=(port_angle, 0.0, 0.0))
    limit = LQRParameters().flap_limit
    assert core.command[0] == (-limit if port_angle > 0 else limit)
    assert all(abs(v) < limit for v in core.unsaturated[1:]) and abs(core.z_dot_command) < 0.4
    assert core.integrating is not halted and core.tracking_integrating is True
    assert core.integral == (0.0 if halted else (1.0 - altitude) * 0.02)
    # ζ integrates ż − ż_r = −dt·(dt·ω_r²·ż_c), ż_c = −k_p e, ṡ̂ = 0 on the first step: ζ's halt is not ξ's
    assert core.tracking_integral == pytest.approx(-0.02 * 0.02 * 0.02 * 9.0 * 0.3 * (altitude - 1.0), rel=1e-12)


def test_when_the_two_limits_of_the_reference_s_rate_tie_the_pitch_rate_s_is_kept():
    """θ̇_max U/|n_θ| = 4·θ̇_max here, and ω_u U = 4·θ̇_max·max|n_u| in floating point (ω_u chosen so): the tie keeps
    the pitch rate's limit, to the bit (ω_u U/max|n_u| is one ulp below it for this θ̇_max)."""
    pitch_rate_limit = 0.010000004
    flap_reference_rate = pitch_rate_limit * 4.0 * 0.4 / 2.0
    assert flap_reference_rate * 2.0 == pitch_rate_limit * 4.0 * 0.4
    assert flap_reference_rate * 2.0 / 0.4 != pitch_rate_limit * 4.0  # the two quotients differ
    core = first_step(plain_table(pitch_rate_limit=pitch_rate_limit, flap_reference_rate=flap_reference_rate),
                      altitude=2.5)
    assert core.z_dot_reference_rate == pitch_rate_limit * 4.0


# Powers of two: the first rate dt·ω_r²·ż_c = 0.0625·4·(−k_p e) = 0.25·0.5·0.5 is exactly on the limit
# θ̇_max U/|n_θ| = 0.015625·2/0.5, and ż_c = 0.25 inside its limit θ_max U/|n_θ| = 0.5.
ON_THE_RATE_LIMIT = {"k_p": 0.5, "prefilter_bandwidth": 2.0, "pitch_rate_limit": 0.015625,
                     "pitch_reference_limit": 0.125}


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("beyond, halted", [(-2.0 ** -20, False), (0.0, False), (2.0 ** -20, True)])
def test_the_reference_s_rate_on_its_limit_does_not_halt_the_altitude_integral(sign, beyond, halted):
    """ξ halts while the prefilter's rate is cut to ±ż̈_max and ξ's action −k_i e pushes the same way: a rate
    exactly on the limit is not cut (it integrates), one just beyond it is (it halts)."""
    error = -sign * (0.5 + beyond)
    core = first_step(plain_table(**ON_THE_RATE_LIMIT), altitude=1.0 - error, dt=0.0625, seabed_feedforward=False)
    assert abs(core.z_dot_command) < 0.5
    assert core.z_dot_reference_rate == sign * min(0.0625 * 4.0 * 0.5 * (0.5 + beyond), 0.0625)
    assert core.integrating is not halted
    assert core.integral == (0.0 if halted else (1.0 - (1.0 - error)) * 0.0625)


@pytest.mark.parametrize("port_angle", [1.0, -1.0])
def test_a_saturated_flap_at_zero_depth_rate_error_halts_nothing(port_angle):
    """At the altitude reference and at rest, without the seabed estimate, ż_c = ż_r = 0, so ż − ż_r is exactly 0:
    the port flap, saturated by its measured angle, is pushed neither by ζ (gain 1.5) nor by ξ."""
    core = first_step(plain_table(zeta_gain=1.5), altitude=1.0, deltas=(port_angle, 0.0, 0.0),
                      seabed_feedforward=False)
    assert abs(core.command[0]) == LQRParameters().flap_limit and core.z_dot_reference == 0.0
    assert (core.integrating, core.tracking_integrating) == (True, True)
    assert (core.integral, core.tracking_integral) == (0.0, 0.0)


@pytest.mark.parametrize("port_angle", [1.0, -1.0])
def test_a_saturated_flap_that_the_altitude_integral_does_not_act_on_does_not_halt_it(port_angle):
    """n_u,port = 0: ξ's push on the port flap is 0 whatever the error, so its saturation (either way) leaves ξ
    integrating e·dt."""
    core = first_step(plain_table(n_u=[0.0, 0.35, -0.4]), altitude=1.05, deltas=(port_angle, 0.0, 0.0))
    assert abs(core.command[0]) == LQRParameters().flap_limit
    assert all(abs(v) < LQRParameters().flap_limit for v in core.unsaturated[1:])
    assert core.integrating is True and core.integral == (1.0 - 1.05) * 0.02


@pytest.mark.parametrize("altitude", [0.5, 3.5])
def test_without_an_integral_gain_the_limited_depth_rate_command_does_not_halt_the_integral(altitude):
    """k_i = 0: ξ's action −k_i e is 0, so ż_c on its limit (1.5 m off a 2 m reference: |k_p e| = 0.45 > 0.4)
    does not halt ξ, which still integrates e·dt (reported, not used)."""
    core = first_step(plain_table(k_i=0.0), altitude=altitude, altitude_ref=2.0)
    assert abs(core.z_dot_command) == 0.1 * 2.0 / 0.5
    assert core.integrating is True and core.integral == (2.0 - altitude) * 0.02


if __name__ == "__main__":  # regenerate the pinned states (a deliberate change of the law only)
    PINNED.write_text(json.dumps({variant: run(**params) for variant, params in RUNS.items()}, indent=1) + "\n")
    sys.exit(0)
