"""`compare` (orchestrator/cli/main.py cmd_compare and the reports): --label, the difference column, the links to
every compared folder's files."""

import json
from pathlib import Path
from urllib.parse import unquote

import pytest

from orchestrator.cli.main import main
from orchestrator.report.display import to_display_angle, to_display_small_length
from orchestrator.report.html import format_difference, format_number
from page_check import static_problems
from report_support import headline, hrefs, section, short_run


@pytest.fixture(scope="module")
def two_runs(ssp_dir, tmp_path_factory):
    """4 s of ssp/ledges.ssp (LQR) and of ssp/ledges_pid.ssp (PID)."""
    root = tmp_path_factory.mktemp("compare")
    return short_run(ssp_dir / "ledges.ssp", root / "lqr"), short_run(ssp_dir / "ledges_pid.ssp", root / "pid")


@pytest.fixture(scope="module")
def labelled(two_runs, tmp_path_factory):
    """``compare LQR_FOLDER PID_FOLDER --label LQR --label PID``: the report's path."""
    out = tmp_path_factory.mktemp("cmp") / "out"
    assert main(["compare", *map(str, two_runs), "--label", "LQR", "--label", "PID", "--out", str(out)]) == 0
    return out / "report.html"


def test_labels_name_the_runs_in_order(labelled):
    page = labelled.read_text(encoding="utf-8")
    assert "<title>SeaVis comparison: LQR vs PID</title>" in page
    assert "<th>LQR</th><th>PID</th>" in page and "PID − LQR</th>" in page
    assert "ledges_pid" in page  # the systems are still named, in what ran


def test_the_difference_column_is_the_second_minus_the_first_in_the_shown_unit(two_runs, labelled):
    lqr, pid = (json.loads((folder / "metrics.json").read_text()) for folder in two_runs)
    rows = headline(labelled.read_text(encoding="utf-8"))
    for key, convert in (("rms_altitude_error_m", to_display_small_length),
                         ("max_abs_pitch_rad", to_display_angle)):
        a, b = lqr["overall"][key], pid["overall"][key]
        (a_text, a_si), (b_text, b_si), (d_text, d_si) = rows[f"overall.{key}"]
        assert (float(a_si), float(b_si)) == (a, b)
        assert float(d_si) == b - a
        assert (a_text, b_text) == (format_number(convert(a)), format_number(convert(b)))
        assert d_text == format_difference(convert(b) - convert(a)) and d_text[0] in "+\u22120"
    tv = "actuation.total_variation_u_tail_rad"
    assert float(rows[tv][2][1]) == pid["actuation"]["total_variation_u_tail_rad"] - \
        lqr["actuation"]["total_variation_u_tail_rad"]


def test_the_report_links_to_every_compared_folders_files(two_runs, labelled):
    page = labelled.read_text(encoding="utf-8")
    links = hrefs(section(page, "Result files"))
    targets = {(labelled.parent / unquote(link)).resolve() for link in links}
    for folder in two_runs:
        for name in ("results.csv", "run.json", "metrics.json", "report.html"):
            assert (folder / name).resolve() in targets, (folder, name)
    assert all(not Path(unquote(link)).is_absolute() for link in links)
    assert static_problems(labelled) == []


@pytest.mark.parametrize("labels, words", [
    (["LQR"], ["--label", "1 given", "there are 2 folders", "one --label per folder"]),
    (["A", "B", "C"], ["--label", "3 given", "there are 2 folders"]),
    (["same", "same"], ["--label", "'same'", "given twice"]),
])
def test_a_label_count_that_does_not_match_is_one_line_exit_2(two_runs, tmp_path, capsys, labels, words):
    out = tmp_path / "out"
    status = main(["compare", *map(str, two_runs), *[a for label in labels for a in ("--label", label)],
                   "--out", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1, lines
    assert all(word in lines[0] for word in words), lines[0]
    assert not out.exists()


def test_without_labels_the_systems_name_the_runs(two_runs, tmp_path):
    out = tmp_path / "out"
    assert main(["compare", *map(str, two_runs), "--out", str(out)]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "<title>SeaVis comparison: ledges vs ledges_pid</title>" in page and "ledges_pid − ledges</th>" in page
