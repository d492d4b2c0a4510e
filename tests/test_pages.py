"""The pages in headless Chromium at 1400 px and 390 px (tests/page_check.py): no sideways scrolling, readable
text, a working viewport tag. Skipped, with the reason, where there is no Chromium (make check-pages installs it)."""

import pytest

from page_check import check_pages, chromium_binary, static_problems
from project_pages import write_project_pages

CHROMIUM = chromium_binary()
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not on PATH (Debian: apt-get install "
                                                              "chromium; make check-pages installs it)")

BROKEN = """<!DOCTYPE html><html><head><meta charset="utf-8"><title>t</title></head><body>
<table><tr><td>null</td><td><a href="missing.csv">x</a></td></tr></table>
<div style="width:600px">a box wider than a phone</div><p style="font-size:7px">tiny</p>
<svg viewBox="0 0 4000 100" width="100%"><text x="0" y="50" font-size="8">shrunk figure text</text></svg>
</body></html>
"""


def test_the_static_checks_find_a_missing_viewport_a_null_cell_and_a_broken_link(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text(BROKEN, encoding="utf-8")
    problems = static_problems(page)
    assert any("viewport" in p for p in problems)
    assert any("raw JSON null" in p for p in problems)
    assert any("missing.csv" in p for p in problems)


@needs_chromium
def test_the_browser_check_finds_overflow_small_text_and_a_page_laid_out_for_a_desktop(tmp_path):
    page = tmp_path / "broken.html"
    page.write_text(BROKEN, encoding="utf-8")
    problems = check_pages([page], CHROMIUM)[str(page)]
    assert any(p.startswith("390 px (phone): laid out 980 px wide") for p in problems), problems
    assert any(p.startswith("1400 px (desktop): text 7.0 px high") for p in problems), problems
    assert any(p.startswith("1400 px (desktop): figure text drawn") for p in problems), problems
    # With a viewport tag the phone lays it out 390 px wide, and the 600 px box makes the page scroll sideways.
    page.write_text(BROKEN.replace("<title>", '<meta name="viewport" content="width=device-width, '
                                              'initial-scale=1"><title>'), encoding="utf-8")
    problems = check_pages([page], CHROMIUM)[str(page)]
    assert "390 px (phone): the page scrolls sideways: 608 px of content in 390 px" in problems, problems
    assert any(p.startswith("390 px (phone): past the right edge: div") for p in problems), problems
    assert not any(p.startswith("1400 px") and "sideways" in p for p in problems), problems


@needs_chromium
def test_run_compare_and_generic_pages_read_well_on_a_desktop_and_a_phone(ssp_dir, tmp_path):
    pages = write_project_pages(tmp_path, ssp_dir, stop_time=4, paper=False, sweep=False)
    assert len(pages) == 5
    found = check_pages(pages, CHROMIUM, screenshots=tmp_path / "screenshots")
    assert found == {str(page): [] for page in pages}
    assert len(list((tmp_path / "screenshots").glob("*.png"))) == 2 * len(pages)
