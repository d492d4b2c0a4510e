"""The one writer of the controllers' build-time tables (components/seavis_design/gain_tables.py).

Every table the LQR and PID FMUs ship is designed by one function of :data:`DESIGNS` and written by
:func:`write_table`; written again here, each is the same bytes as the FMU's (the matched LQR's
table: tests/test_lqr_matching.py), and the run-time readers accept what it writes.
"""

import json
import zipfile

import pytest

from seavis_core import lqr, paper_lqr, pid, reference_pid
from seavis_core.gain_tables import read_table
from seavis_design.gain_tables import DESIGNS, write_design, write_table

#: The tables of each FMU and the run-time reader of each (all but the matched LQR's, see the module doc).
READERS = {
    ("LQR", "lqr_gains.json"): lqr.load_gain_table,
    ("LQR", "paper_lqr_gains.json"): paper_lqr.load_paper_table,
    ("PID", "pid_gains.json"): pid.load_pid_table,
    ("PID", "pid_gains_reference.json"): pid.load_pid_table,
    ("PID", "pid_gains_reference_script.json"): reference_pid.load_reference_pid_table,
}


def shipped_tables(fmu):
    """``{file name: bytes}`` of the JSON files at the top of ``fmu``'s resources."""
    with zipfile.ZipFile(fmu) as archive:
        return {member.split("/", 1)[1]: archive.read(member) for member in archive.namelist()
                if member.startswith("resources/") and member.count("/") == 1 and member.endswith(".json")}


def test_every_table_the_fmus_ship_has_one_design(fmu_dir):
    shipped = {**shipped_tables(fmu_dir / "LQR.fmu"), **shipped_tables(fmu_dir / "PID.fmu")}
    assert sorted(DESIGNS) == sorted(shipped) == [
        "lqr_gains.json", "lqr_gains_matched.json", "paper_lqr_gains.json", "pid_gains.json",
        "pid_gains_reference.json", "pid_gains_reference_script.json"]
    assert set(shipped_tables(fmu_dir / "LQR.fmu")) == {lqr.TABLE_FILE, lqr.MATCHED_TABLE_FILE, paper_lqr.TABLE_FILE}
    assert set(shipped_tables(fmu_dir / "PID.fmu")) == {*pid.TABLE_FILES.values(), reference_pid.TABLE_FILE}


@pytest.mark.parametrize("fmu, name", list(READERS), ids=[name for _, name in READERS])
def test_written_again_a_table_is_the_fmus_bytes_and_its_reader_takes_it(fmu_dir, tmp_path, fmu, name):
    path = write_design(name, tmp_path)
    assert path == tmp_path / name
    assert path.read_bytes() == shipped_tables(fmu_dir / f"{fmu}.fmu")[name]
    assert READERS[fmu, name](path) == json.loads(path.read_bytes())


def test_write_table_is_json_indented_by_one_space(tmp_path):
    table = {"format": "f/1", "speeds": [0.5, 5.0], "K": [[1.0, -2.5e-07]], "note": "ż", "gap": None}
    path = write_table(str(tmp_path / "t.json"), table)
    assert path == tmp_path / "t.json"
    assert path.read_bytes() == (b'{\n "format": "f/1",\n "speeds": [\n  0.5,\n  5.0\n ],\n "K": [\n  [\n   1.0,\n'
                                 b'   -2.5e-07\n  ]\n ],\n "note": "\\u017c",\n "gap": null\n}')
    assert read_table(path, "f/1") == table


def test_a_table_of_another_format_is_refused_by_name(tmp_path):
    path = write_table(tmp_path / "lqr_gains.json", {"format": "seavis-pid-gains/2"})
    with pytest.raises(ValueError, match=r"^.*lqr_gains\.json: not a seavis-lqr-gains/2 table$"):
        lqr.load_gain_table(path)


def test_an_unknown_table_is_refused_with_the_known_ones(tmp_path):
    with pytest.raises(KeyError, match="no gain table 'pid.json'; the tables are lqr_gains.json, "
                                       "lqr_gains_matched.json, paper_lqr_gains.json, pid_gains.json, "
                                       "pid_gains_reference.json, pid_gains_reference_script.json"):
        write_design("pid.json", tmp_path)
    assert not list(tmp_path.iterdir())
