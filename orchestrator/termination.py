"""Ctrl-C and SIGTERM for commands that must stop cleanly: a request noted, or raised where that is safe.

A handler that raises :class:`KeyboardInterrupt` wherever the main thread is
can fire inside an FMU's own Python code (pythonfmu FMUs run in this
interpreter), where it becomes an FMU failure (``fmi2GetReal returned
fatal``), or between two writes of a record, which it then tears. The default
SIGTERM action is worse: the process dies before any record says why.

:class:`SignalStop` therefore handles both signals in two ways:

* **noted** (the default): the signal is remembered and every execution
  :meth:`SignalStop.stopping` watches is asked to stop after its current base
  step (``Execution.stop_reason``); the command looks at
  :attr:`SignalStop.reason` when the step, the record or the table it is
  writing is whole;
* **raised** inside :meth:`SignalStop.raising`: :class:`KeyboardInterrupt`
  (:class:`Terminated` for SIGTERM) at once, for code that only waits (for
  Dask, for child processes) or writes what can be thrown away (a report).

A second Ctrl-C raises at once in either way, for a user who does not want
to wait. :func:`forward_to_children` passes a signal on to this process's
child processes (a command that runs its work as children, ``paper``).
"""

import contextlib
import os
import signal


class Terminated(KeyboardInterrupt):
    """Raised in the main thread for SIGTERM where a signal is raised (see :class:`SignalStop`)."""


#: What a record says about a run or campaign stopped by each signal.
REASONS = {signal.SIGTERM: "terminated (SIGTERM)", signal.SIGINT: "interrupted (Ctrl-C)"}


def interruption(signum):
    """The exception a raised ``signum`` becomes: :class:`Terminated` for SIGTERM, else KeyboardInterrupt."""
    return Terminated(REASONS[signal.SIGTERM]) if signum == signal.SIGTERM else KeyboardInterrupt()


class SignalStop:
    """``with SignalStop() as stop:`` SIGINT and SIGTERM noted (or raised), see the module docstring.

    Outside the main thread (where signals cannot be handled) it does nothing.

    Attributes
    ----------
    signum : int or None
        The first signal that came, or None.
    """

    def __init__(self, on_signal=None):
        self.signum = None
        #: How many signals came.
        self.count = 0
        self._previous = {}
        self._watched = []
        self._raise = 0
        self._hold = 0
        self._on_signal = on_signal

    @property
    def reason(self):
        """``"interrupted (Ctrl-C)"`` or ``"terminated (SIGTERM)"`` once a signal came, else None."""
        return None if self.signum is None else REASONS[self.signum]

    @property
    def terminated(self):
        """Whether the signal was SIGTERM."""
        return self.signum == signal.SIGTERM

    def note(self, signum):
        """Remember ``signum`` as if it had come (unless one came before); ask the watched executions to stop."""
        if self.signum is None:
            self.signum = signum
        for execution in self._watched:
            execution.stop_signal = self.signum
            execution.stop_reason = REASONS[self.signum]

    def _handle(self, signum, frame):
        again = self.signum is not None
        self.count += 1
        self.note(signum)
        if self._on_signal is not None:
            self._on_signal(signum)
        if not self._hold and (self._raise or (again and signum == signal.SIGINT)):
            raise interruption(self.signum)

    def check(self):
        """Raise the interruption now if a signal has come (for a loop between two whole steps)."""
        if self.signum is not None:
            raise interruption(self.signum)

    @contextlib.contextmanager
    def raising(self, earlier=True):
        """Inside: a signal raises at once; with ``earlier``, one that came before raises on entry."""
        if earlier:
            self.check()
        self._raise += 1
        try:
            yield self
        finally:
            self._raise -= 1

    @contextlib.contextmanager
    def holding(self):
        """Inside: every signal is only noted, a second Ctrl-C too (a record is being written)."""
        self._hold += 1
        try:
            yield self
        finally:
            self._hold -= 1

    @contextlib.contextmanager
    def stopping(self, execution):
        """Inside: a signal (and one that came before) asks ``execution`` to stop after its current base step."""
        if self.signum is not None:
            execution.stop_signal = self.signum
            execution.stop_reason = self.reason
        self._watched.append(execution)
        try:
            yield execution
        finally:
            self._watched.remove(execution)

    def __enter__(self):
        for signum in REASONS:
            try:
                self._previous[signum] = signal.signal(signum, self._handle)
            except ValueError:  # not the main thread (e.g. a Dask worker): leave signals alone
                pass
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}
        return False


def child_pids(pid=None):
    """The process ids of ``pid``'s (default: this process's) children, from ``/proc`` (Linux); [] elsewhere.

    Read from each thread's ``children`` list where the kernel keeps one, else by the parent id of every
    process in ``/proc``.
    """
    pid = os.getpid() if pid is None else pid
    children, listed = [], False
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return children
    for task in tasks:
        try:
            with open(f"/proc/{pid}/task/{task}/children", encoding="ascii") as handle:
                children += [int(word) for word in handle.read().split()]
            listed = True
        except (OSError, ValueError):
            continue
    return children if listed else children_by_parent(pid)


def children_by_parent(pid):
    """The ids of the processes whose parent is ``pid``, found by reading every ``/proc/N/stat``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 1 and fields[1] == str(pid):  # state, then the parent's id
            found.append(int(entry))
    return found


def forward_to_children(signum):
    """Send ``signum`` to every child process of this one (they stop as their own handlers say)."""
    for child in child_pids():
        try:
            os.kill(child, signum)
        except OSError:  # it ended meanwhile
            pass
