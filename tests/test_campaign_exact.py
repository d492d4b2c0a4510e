"""A campaign's replicate seeds and its resume's cut of a torn table, value by value (issue 25).

The seeds are pinned to the numbers this code gave when the rule was recorded (campaign.json states the rule;
a change of either breaks every campaign's common random numbers). The torn-tail cut is probed with tails
shorter and longer than the 64 KiB block it searches backwards by.
"""

import hashlib
import os

import pytest

from orchestrator.campaign.line_table import cut_torn_tail
from orchestrator.campaign.seeds import SEED_PARAMETER, derive_seed, seed_derivation


@pytest.mark.parametrize("namespace, base, replicate, target, seed", [
    ("seavis", 0, 0, "environment.seed", 2933950670),
    ("seavis", 7, 3, "sensors.seed", 2856752304),
    ("ns", 7, 3, "a.b", 2419060367),
    ("ns", 7.0, 3.0, "a.b", 2419060367),  # whole floats are the same numbers
])
def test_replicate_seeds_are_the_recorded_numbers(namespace, base, replicate, target, seed):
    assert derive_seed(namespace, base, replicate, target) == seed


def test_a_seed_is_the_first_four_bytes_of_the_hash_big_endian():
    digest = hashlib.sha256(b"ns/1/2/x.seed").digest()
    assert derive_seed("ns", 1, 2, "x.seed") == (digest[0] << 24) | (digest[1] << 16) | (digest[2] << 8) | digest[3]


def test_the_rule_as_campaign_json_states_it():
    assert seed_derivation("seavis") == "sha256('seavis/{base_seed}/{seed_index}/{instance.param}')[:4] big-endian"
    assert SEED_PARAMETER == "seed"


@pytest.mark.parametrize("content, kept", [
    (b"", b""),
    (b"a\nb\n", b"a\nb\n"),
    (b"a\nb\ntorn", b"a\nb\n"),
    (b"\ntorn", b"\n"),
    (b"torn", b""),
    (b"t", b""),
    (b"\n", b"\n"),
    (b"y" * 65_537, b""),                                    # one byte left after the first block
    (b"a\n" + b"x" * 70_000, b"a\n"),                        # the tail is longer than one block
    (b"a\n" * 40_000 + b"torn", b"a\n" * 40_000),            # the last newline in the last block
    (b"x" * 65_536 + b"\n" + b"y" * 65_535, b"x" * 65_536 + b"\n"),  # a newline on a block's edge
    (b"y" * 140_000, b""),
])
def test_the_cut_keeps_every_complete_line_and_nothing_after(tmp_path, content, kept):
    path = tmp_path / "cases.jsonl"
    path.write_bytes(content)
    assert cut_torn_tail(path) == len(content) - len(kept)
    assert path.read_bytes() == kept


@pytest.mark.parametrize("content", [b"a\n", b"a\nb\n", b"x" * 70_000 + b"\n"])
def test_a_table_that_ends_in_a_newline_is_not_written(tmp_path, content):
    """Not even truncated to its own size: Linux's ftruncate sets the modification time whatever the size."""
    path = tmp_path / "cases.jsonl"
    path.write_bytes(content)
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    assert cut_torn_tail(path) == 0
    assert path.stat().st_mtime_ns == 1_000_000_000 and path.read_bytes() == content


def test_a_torn_table_is_written(tmp_path):
    path = tmp_path / "cases.jsonl"
    path.write_bytes(b"a\nto")
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    assert cut_torn_tail(path) == 2
    assert path.stat().st_mtime_ns != 1_000_000_000


def test_a_missing_table_is_left_missing(tmp_path):
    assert cut_torn_tail(tmp_path / "cases.jsonl") == 0
    assert not (tmp_path / "cases.jsonl").exists()
