"""The run reports (orchestrator/seavis/report.py, orchestrator/report/generic.py): they lead with the answer, from the
run's own files, with every abbreviation explained, links that work, no raw JSON, and no plotting library."""

import json
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from orchestrator.report.display import to_display_angle, to_display_small_length
from orchestrator.report.html import format_number
from orchestrator.report.generic import difference_table, write_report
from orchestrator.results.read import RunData, read_run
from orchestrator.seavis.report import HEADLINE, MEANINGS
from page_check import static_problems
from report_support import headline, hrefs, section, short_run, table_rows

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ledges(ssp_dir, tmp_path_factory):
    """A 4 s run of ssp/ledges.ssp (its report written by the runner)."""
    return short_run(ssp_dir / "ledges.ssp", tmp_path_factory.mktemp("report") / "ledges")


def test_the_headline_shows_the_metrics_json_values_in_display_units(ledges):
    metrics = json.loads((ledges / "metrics.json").read_text())
    page = (ledges / "report.html").read_text(encoding="utf-8")
    rows = headline(page)
    assert len(rows) == len(HEADLINE) >= 6
    for section_name, key, _, unit, convert, _ in HEADLINE:
        (text, si), = rows[f"{section_name}.{key}"]
        value = metrics[section_name][key]
        assert float(si) == value  # the very value of metrics.json (repr round-trips)
        assert text == format_number(convert(value))
    # The conversions are the display module's: cm for the altitude error, degrees for angles.
    assert rows["overall.rms_altitude_error_m"][0][0] == format_number(
        to_display_small_length(metrics["overall"]["rms_altitude_error_m"]))
    assert rows["overall.max_abs_pitch_rad"][0][0] == format_number(
        to_display_angle(metrics["overall"]["max_abs_pitch_rad"]))
    # The headline comes first: before what ran, the files and every figure.
    assert page.index("<h2>Headline") < page.index("<h2>What ran") < page.index("<h2>Result files") < page.index("<svg")


def test_what_ran_names_the_design_fmu_versions_and_end_of_the_run(ledges):
    page = (ledges / "report.html").read_text(encoding="utf-8")
    info = json.loads((ledges / "run.json").read_text())
    rows = {cells[0][0]: cells[1][0] for _, cells in table_rows(section(page, "What ran")) if len(cells) == 2}
    assert rows["controller"] == "LQR: design cascaded, design model physical"
    assert rows["status"] == "completed"
    assert rows["simulated"].startswith("0–4 s (stop time 4 s), 800 base steps of 5 ms")
    for instance, fmu in info["fmus"].items():
        assert f"{instance}: {fmu['model_name']} {fmu['version']}" in rows["FMUs (instance: model version)"]
    assert "controller.design = cascaded" in rows["parameters set"]
    assert rows["run ended"].endswith("UTC (when run.json was written)")
    assert rows["run started"] == info["started_at"] and info["started_at"].endswith("+00:00")
    master = info["master"]
    assert rows["master (version, commit, tick loop)"] == f"{master['version']}, {master['commit']}, {master['step_loop']}"
    assert master["step_loop"] == "native"
    assert "This report was written by the master at commit " in page


def test_the_result_files_are_linked_relative_to_the_report(ledges):
    page = (ledges / "report.html").read_text(encoding="utf-8")
    links = hrefs(section(page, "Result files"))
    assert links == ["results.csv", "run.json", "metrics.json"]
    assert all((ledges / unquote(link)).is_file() for link in links)


def test_every_abbreviation_is_explained_and_no_table_shows_raw_json(ledges):
    page = (ledges / "report.html").read_text(encoding="utf-8")
    glossary = section(page, "Abbreviations and symbols")
    for term in ("TV", "RMS", "PWM", "e", "δ", "u"):
        assert f"<dt>{term}</dt>" in glossary, term
    assert "total variation" in MEANINGS["TV"] and "<abbr title=\"total variation" in page
    assert static_problems(ledges / "report.html") == []  # viewport meta, no null cell, links, nothing external
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    assert not [text for _, cells in table_rows(page) for text, _ in cells if "null" in text.split()]


def test_the_figures_show_every_row_of_the_run_extremes_included(ledges):
    """The altitude-error figure's lowest and highest drawn points are the data's (decimation keeps extremes)."""
    from orchestrator.seavis.metrics import altitude_error
    from orchestrator.seavis.report import figure_altitude_error

    run = read_run(ledges)
    _, svg, _ = figure_altitude_error([run])
    e = to_display_small_length(altitude_error(run.series))
    assert np.isfinite(e).all() and len(e) == 801
    import xml.etree.ElementTree as ET

    root = ET.fromstring(svg)
    lines = [np.array(p.get("points").split(), dtype=float).reshape(-1, 2)
             for p in root.iter("{http://www.w3.org/2000/svg}polyline")]
    # Over time, the first panel: its extremes in pixels are those of e, mapped through the panel's own range.
    frame = [r for r in root.iter("{http://www.w3.org/2000/svg}rect") if r.get("stroke") == "#888"][0]
    top, height = float(frame.get("y")), float(frame.get("height"))
    span = e.max() - e.min()
    lo, hi = e.min() - 0.04 * span, e.max() + 0.04 * span
    drawn = lines[0][:, 1] / 10
    assert drawn.min() == pytest.approx(top + (hi - e.max()) / (hi - lo) * height, abs=0.06)
    assert drawn.max() == pytest.approx(top + (hi - e.min()) / (hi - lo) * height, abs=0.06)


def test_writing_a_run_report_imports_no_plotting_or_dataframe_library(ledges, tmp_path):
    import shutil

    folder = tmp_path / "again"
    shutil.copytree(ledges, folder)
    before = (folder / "metrics.json").read_bytes()
    code = ("import sys\nimport orchestrator.report.generic, orchestrator.seavis.report, orchestrator.report.html\n"
            "assert not {'matplotlib', 'pandas'} & set(sys.modules), 'report modules'\n"
            "from orchestrator.run.runner import write_metrics_and_report\n"
            f"write_metrics_and_report({str(folder)!r})\n"
            "assert 'matplotlib' not in sys.modules, 'write_metrics_and_report'\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (folder / "metrics.json").read_bytes() == before  # the same metrics, byte for byte
    assert "<h2>Headline" in (folder / "report.html").read_text(encoding="utf-8")


def test_a_failed_run_says_so_first_and_shows_no_raw_json(ledges, tmp_path):
    run = read_run(ledges)
    run.folder = ledges
    run.info = {**run.info, "status": "failed", "error": "vehicle: fmi2DoStep returned fmi2Error", "end_time": 2.5,
                "failed_instance": "vehicle", "failed_variable": None}
    from orchestrator.seavis.report import write_report as seavis_report

    page = seavis_report(tmp_path / "report.html", [run]).read_text(encoding="utf-8")
    assert page.index("run failed</b> at t = 2.5 s: vehicle: fmi2DoStep returned fmi2Error") < page.index("<h2>")
    assert static_problems(tmp_path / "report.html") == []  # failed_variable None shows as a dash, not null


# -- the generic report --------------------------------------------------------------------------------------------
def test_the_generic_report_plots_every_instance_and_differences_are_b_minus_a(ledges, tmp_path):
    a = read_run(ledges)
    b = RunData("shifted", {**a.series, "vehicle.z": a.series["vehicle.z"] + 0.25,
                            "vehicle.theta": a.series["vehicle.theta"] - np.where(a.series["time"] >= 3.0, 0.01, 0.0)},
                a.info, {})
    page = write_report(tmp_path / "report.html", [a, b]).read_text(encoding="utf-8")
    for instance in ("environment", "vehicle", "sensors", "controller", "servos"):
        assert f"Outputs of {instance}" in page
    rows = {cells[0][0]: [text for text, _ in cells[1:]] for _, cells in table_rows(difference_table([a, b]))}
    assert rows["vehicle.z"] == ["m", format_number(0.25), "0"]  # everywhere 0.25 m: the first row, t = 0
    assert rows["vehicle.theta"] == ["deg", format_number(to_display_angle(0.01)), "3"]  # in degrees, from t = 3 s
    assert rows["vehicle.x"] == ["m", "0", "–"]  # equal: no time of a largest difference
    assert static_problems(tmp_path / "report.html") == []


def test_the_generic_report_says_when_runs_have_no_common_rows(ledges, tmp_path):
    a = read_run(ledges)
    b = RunData("later", {**a.series, "time": a.series["time"] + 0.001}, a.info, {})
    assert "no row-by-row difference" in difference_table([a, b])
