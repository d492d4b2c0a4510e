"""The C float text (orchestrator/observer/shortest_double.h, Schubfach) is Python's ``repr`` of every double.

``csv_text.format_rows`` (orchestrator/observer/csv_text.c) writes results.csv; its values must stay
byte-identical to ``repr(float)``. These tests compare it with ``repr`` on hypothesis' floats, on a million
random bit patterns, on hand-picked edges of the algorithm and of repr's layout, and with the Python text of
whole blocks (special values, strided blocks, whole-number columns), and check the tables the C code computes at
import against exact integers.
"""

import math
import struct
import sys
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from orchestrator.observer import observers
from orchestrator.observer.observers import format_rows, format_rows_c

csv_text = observers.csv_text
pytestmark = pytest.mark.skipif(csv_text is None,
                                reason="orchestrator/observer/csv_text.c is not compiled (pip install -e .)")


def c_text(values):
    """format_rows of a 1 x n block: the C text of each value, in order."""
    block = np.ascontiguousarray(values, dtype=np.float64).reshape(1, -1)
    return format_rows_c(block).decode("ascii")


def repr_text(values):
    return ",".join(map(repr, np.asarray(values, dtype=np.float64).tolist())) + "\n"


def from_bits(bits):
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


@settings(max_examples=2000, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_every_float_is_its_repr(x):
    assert csv_text.double_text(x) == repr(x)
    assert c_text([x]) == repr(x) + "\n"


def test_a_million_random_bit_patterns():
    bits = np.random.default_rng(20240917).integers(0, 2 ** 64, 1_200_000, dtype=np.uint64)
    values = bits.view(np.float64)
    assert c_text(values) == repr_text(values)


def test_every_binary_exponent_with_its_edge_significands():
    rng = np.random.default_rng(5)
    significands = [0, 1, 2, 3, (1 << 52) - 1, (1 << 52) - 2, 1 << 51, (1 << 51) + 1]
    bits = [(sign << 63) | (exponent << 52) | int(m) for sign in (0, 1) for exponent in range(2047)
            for m in significands + list(rng.integers(0, 1 << 52, 20))]
    values = np.array(bits, dtype=np.uint64).view(np.float64)
    assert c_text(values) == repr_text(values)


def test_hand_picked_edges():
    largest_subnormal = from_bits((1 << 52) - 1)
    edges = [0.0, -0.0, 5e-324, -5e-324, largest_subnormal, sys.float_info.min, sys.float_info.max,
             -sys.float_info.max, math.inf, -math.inf, math.nan, -math.nan, 1.0, -1.0, 0.5, 2.5, 0.1, 0.2, 0.3,
             0.1 + 0.2, 1 / 3, 2 / 3, math.pi, math.e, 1e23, 9007199254740993.0, 2.0 ** 53, 2.0 ** 53 - 1,
             2.0 ** 53 + 2, 2.0 ** 63, 2.0 ** 64, 123456789012345680.0, 0.30000000000000004, 1.7976931348623157e308]
    edges += [from_bits(struct.unpack("<Q", struct.pack("<d", 1.0))[0] + d) for d in (-2, -1, 1, 2)]
    edges += [float(f"1e{e}") for e in range(-323, 309)] + [float(f"-1e{e}") for e in range(-320, 309, 7)]
    edges += [2.0 ** e for e in range(-1074, 1024)]
    edges += [float(f"{m}e{e}") for m in (9, 99, 999999999, 9999999999999999, 17976931348623157)
              for e in range(-330, 300, 3)]
    # repr switches from positional to exponent notation at 1e16 and at 1e-4.
    edges += [1e-5, 0.0001, 0.00011, 0.00009999999999999999, 0.000123456789, 9.999999999999999e-05,
              9999999999999998.0, 1e16, 1.2345e16, 1e16 + 2, 1e16 - 2, 1234567890123456.8, 999999999999999.9,
              12345678901234567.0, 1e15, 1e17, 1.5e16, 100.0, 1e-4, -1e-4, -1e-5]
    edges += [float(n) for n in (1, 2, 3, 10, 99, 1000, 10 ** 15, 10 ** 15 + 1, 2 ** 52, 2 ** 52 + 1, 2 ** 53)]
    edges += list(np.arange(1, 10 ** 4) * 5e-324) + [k * 5e-324 for k in (10 ** 5, 10 ** 9, 2 ** 51, 2 ** 52 - 3)]
    # 17 significant digits, and neighbours of short decimals.
    edges += [0.12345678901234568, 1.2345678901234567, 12345678.901234567, 8.41e21, 5.0e-310, 4.35679e-309]
    edges += [np.nextafter(x, d) for x in (0.1, 1e16, 1e-4, 1e22, 1e23, 5e-324, 1.0) for d in (0.0, np.inf)]
    assert c_text(edges) == repr_text(edges)
    assert [csv_text.double_text(x) for x in edges] == [repr(float(x)) for x in edges]


def test_ties_and_exact_halves():
    # c * 2^q with small q: exact decimals ending in 5 where the even digit must win, and 17-digit values.
    rng = np.random.default_rng(11)
    significands = rng.integers(1 << 52, 1 << 53, 12_000).astype(np.float64)
    values = np.concatenate([np.ldexp(significands, q) for q in range(-60, 12)])
    assert c_text(values) == repr_text(values)


def test_positional_and_exponent_layout_at_every_decimal_exponent():
    # Short and long digit strings at every decimal point position, both signs.
    rng = np.random.default_rng(3)
    values = [sign * float(f"{digits}e{e}") for e in range(-325, 309) for digits in
              ("1", "12", "123456", str(rng.integers(10 ** 15, 10 ** 16)), "17976931348623157") for sign in (1, -1)]
    assert c_text(values) == repr_text(values)


def test_format_rows_layout_and_reference_agree():
    rng = np.random.default_rng(9)
    block = np.repeat(rng.standard_normal((60, 5)) * 10.0 ** rng.integers(-20, 20, (60, 5)), 3, axis=0)
    block[::7, 2] = -0.0
    text = csv_text.format_rows(block, *block.shape)
    assert text == csv_text.format_rows_reference(block, *block.shape)
    assert text.decode() == "".join(",".join(map(repr, row)) + "\n" for row in block.tolist())



finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 12), st.integers(1, 9)), elements=finite_or_not))
def test_c_csv_text_is_the_python_csv_text_of_every_block(block):
    assert format_rows_c(block) == format_rows(block).encode("ascii")


def test_c_csv_text_of_special_values_and_strided_blocks():
    block = np.array([[0.0, -0.0, 1e-05, 1e16, 123456789012345680.0, 5e-324, np.nan, -np.inf, 0.1, 2.5]])
    assert format_rows_c(block) == (",".join(map(repr, block[0].tolist())) + "\n").encode()
    assert format_rows_c(block[:, ::2]) == (",".join(map(repr, block[0, ::2].tolist())) + "\n").encode()


def test_whole_number_columns():
    block = np.array([[0.5, 3.0, 1.0, -2.0], [0.25, -7.0, 0.0, 2.0 ** 40]])
    whole = [0, 1, 1, 1]
    assert format_rows_c(block, whole) == b"0.5,3,1,-2\n0.25,-7,0,1099511627776\n"
    assert format_rows_c(block, whole) == format_rows(block, whole).encode("ascii")


# -- the tables sd_init computes, against Python's exact integers ------------------------------------------

def floor_log10(x):
    k = len(str(x.numerator)) - len(str(x.denominator))
    while Fraction(10) ** k > x:
        k -= 1
    while Fraction(10) ** (k + 1) <= x:
        k += 1
    return k


def floor_log2(x):
    k = x.numerator.bit_length() - x.denominator.bit_length()
    while Fraction(2) ** k > x:
        k -= 1
    while Fraction(2) ** (k + 1) <= x:
        k += 1
    return k


@pytest.fixture(scope="module")
def tables():
    found = csv_text.shortest_double_tables()
    if found is None:
        pytest.skip("built without unsigned __int128: format_rows uses PyOS_double_to_string")
    return found


def test_the_g_table_is_the_126_bit_over_approximation_of_every_power_of_ten(tables):
    for index, (high, low) in enumerate(tables["g"]):
        e = tables["e_min"] + index
        assert low < 2 ** 63
        shift = 125 - floor_log2(Fraction(10) ** e)
        assert high * 2 ** 63 + low == math.floor(Fraction(10) ** e * Fraction(2) ** shift) + 1, e


def test_the_floor_log_multipliers_are_exact_over_every_exponent(tables):
    m, b, m2 = tables["log10_2_m"], tables["log10_3_4_b"], tables["log2_10_m"]
    for q in range(-1080, 980):
        assert (q * m) >> 41 == floor_log10(Fraction(2) ** q), q
        assert (q * m - b) >> 41 == floor_log10(Fraction(3, 4) * Fraction(2) ** q), q
    for e in range(-330, 331):
        assert (e * m2) >> 38 == floor_log2(Fraction(10) ** e), e
    k_of = [floor_log10(Fraction(2) ** q) for q in range(-1074, 972)]
    k_of += [floor_log10(Fraction(3, 4) * Fraction(2) ** q) for q in range(-1073, 972)]
    assert tables["e_min"] <= -max(k_of) and -min(k_of) == tables["e_min"] + len(tables["g"]) - 1
