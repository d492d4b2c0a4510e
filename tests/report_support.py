"""Helpers of the report tests: real short runs, and the parts of a report page read back."""

import re
from html import unescape
from html.parser import HTMLParser
from pathlib import Path

from orchestrator.run.runner import RunTimes, run_system
from orchestrator.ssp import read_system


def short_run(ssp, out, stop_time=4.0):
    """Run the system ``ssp`` for ``stop_time`` seconds into ``out`` (report included); the folder."""
    outcome, folder = run_system(read_system(ssp, work_dir=Path(out).parent / f"{Path(out).name}_work"), out,
                                 times=RunTimes(stop_time=stop_time), progress=False)
    assert outcome.ok, outcome.error
    return folder


class _Rows(HTMLParser):
    """Every table row: its attributes and cells as ``(text, attributes)``."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.rows, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append((dict(attrs), []))
        elif tag in ("td", "th") and self.rows:
            self._cell = ([], dict(attrs))

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1][1].append(("".join(self._cell[0]).strip(), self._cell[1]))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[0].append(data)


def table_rows(page):
    """``[(row attributes, [(cell text, cell attributes), ...]), ...]`` of every table row of ``page`` (HTML)."""
    parser = _Rows()
    parser.feed(page)
    return parser.rows


def headline(page):
    """``{"section.key": [(cell text, data-si or None), ...]}``: the value (and difference) cells of the headline
    (between the metric's name and what it answers)."""
    rows = {}
    for attrs, cells in table_rows(page):
        if "data-key" in attrs:
            rows[attrs["data-key"]] = [(text, a.get("data-si")) for text, a in cells[1:-1]]
    return rows


def section(page, heading):
    """The HTML between the ``<h2>`` titled ``heading`` and the next ``<h2>``."""
    found = re.search(rf"<h2[^>]*>{re.escape(heading)}</h2>", page)
    assert found, f"no section {heading!r}"
    start = found.end()
    end = page.find("<h2", start)
    return page[start:end if end >= 0 else len(page)]


def hrefs(html_part):
    """The ``href`` of every link in ``html_part``, unescaped."""
    return [unescape(h) for h in re.findall(r'<a href="([^"]*)"', html_part)]
