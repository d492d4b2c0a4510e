"""The command line: ``python -m orchestrator COMMAND ...``.

* :mod:`.main` -- the commands and :func:`~.main.main`;
* :mod:`.command_line` -- what every command's options and output share;
* :mod:`.exit_status` -- the exit statuses;
* :mod:`.export` -- ``export``: a system described in Python, written as an ``.ssp``.
"""
