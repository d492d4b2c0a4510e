"""``python -m orchestrator``: see :mod:`orchestrator.cli.main`.

Importing the command line takes a while (numpy, fmpy, lxml). A Ctrl-C or SIGTERM that comes in
that time ends the process as the commands end on a signal before they have done anything: one
line ("interrupted", "terminated (SIGTERM)") and exit status 130 or 143, not a traceback or a
silent kill. Once imported, the commands take the signals themselves.
"""

import os
import signal
import sys

#: What a signal during the start-up prints, and the exit status (128 + the signal number).
STARTING_UP = {signal.SIGINT: (b"interrupted\n", 130), signal.SIGTERM: (b"terminated (SIGTERM)\n", 143)}


def _stop_while_starting(signum, frame):
    text, status = STARTING_UP[signum]
    os.write(2, text)
    os._exit(status)  # nothing has been written yet: no file to finish


_previous = {signum: signal.signal(signum, _stop_while_starting) for signum in STARTING_UP}
from .cli.main import main  # noqa: E402 - the handlers above cover this import

for _signum, _handler in _previous.items():
    signal.signal(_signum, _handler)
sys.exit(main())
