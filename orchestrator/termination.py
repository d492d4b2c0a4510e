"""SIGTERM handled like Ctrl-C, for commands that stop cleanly on :class:`KeyboardInterrupt` (a campaign).

A campaign's engine ends on ``KeyboardInterrupt`` by writing its tables and
``campaign.json`` ("interrupted") and closing its cluster; the default SIGTERM
action would kill the process before any of that (and leave the cluster's
semaphores to the resource tracker's "leaked semaphore" warning).
:class:`TerminateAsInterrupt` raises :class:`Terminated` (a
``KeyboardInterrupt``) in the main thread instead, and remembers that it did,
so that the command can exit with 143 rather than 130.
"""

import signal


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when SIGTERM arrives inside :class:`TerminateAsInterrupt`."""


class TerminateAsInterrupt:
    """``with TerminateAsInterrupt() as stop:`` SIGTERM raises :class:`Terminated`; ``stop.terminated`` says if it came.

    Outside the main thread (where signals cannot be handled) it does nothing.
    """

    def __init__(self):
        self.terminated = False
        self._previous = None

    def _handle(self, signum, frame):
        self.terminated = True
        raise Terminated("terminated (SIGTERM)")

    def __enter__(self):
        try:
            self._previous = signal.signal(signal.SIGTERM, self._handle)
        except ValueError:  # not the main thread
            self._previous = None
        return self

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)
        return False
