"""Report: self-contained HTML reports of runs (generic; applications add their own).

* :mod:`.generic` -- the report of any system's run;
* :mod:`.run_summary` -- what every report says about the runs it shows;
* :mod:`.html` -- page, sections, figures, tables, numbers;
* :mod:`.svgplot` -- line figures drawn directly as SVG; :mod:`.mplsvg` -- matplotlib figures as SVG;
* :mod:`.display` -- the SI-to-display unit conversions of the reports.
"""
