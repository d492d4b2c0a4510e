"""Progress of a run or a campaign on standard error: a bar on a terminal, a plain line every few seconds elsewhere.

A reporter has two calls: ``update(done)`` as the work advances (simulated
time in s for a run, cases for a campaign) and ``close(done)`` at the end
(``close()``: the work did not end normally and its caller says why, so
there is no final line).

* :class:`BarProgress` draws a tqdm bar (for a terminal; gone at the end,
  the command's summary line follows).
* :class:`LineProgress` writes one plain line at most every
  :data:`LINE_INTERVAL_S` seconds of wall time, and a final line, for logs
  (CI, ``nohup``, a pipe)::

      ledges: t = 12.5/25 s (50 %), 45x real time, ETA 0.3 s
      ledges: t = 25/25 s (100 %), 45x real time, done in 0.56 s

* :class:`NoProgress` says nothing (``--no-progress``).

What a line says comes from a *meter*: :class:`SimulationMeter` (simulated
time, speed against real time) or :class:`CaseMeter` (cases done, cases per
minute). The wall clock is a parameter (``clock``), so tests check the lines
exactly without sleeping. :func:`reporter` picks the kind for a stream;
:func:`add_progress_option` gives a command ``--progress/--no-progress``.
"""

import sys
import time

#: Least wall time between two plain progress lines [s].
LINE_INTERVAL_S = 5.0


def duration_text(seconds):
    """A duration for people: ``0.3 s``, ``42 s``, ``3 min 05 s``, ``2 h 07 min``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    seconds = round(seconds)
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def _percent(fraction):
    """Whole percent, rounded down: 100 % only when done."""
    return f"{int(max(0.0, min(1.0, fraction)) * 100)} %"


def _times(rate):
    """A speed-up factor: ``45x``, ``3.2x``."""
    return f"{rate:.0f}x" if rate >= 10 else f"{rate:.1f}x"


class SimulationMeter:
    """What a run's line says: simulated time of ``label`` from ``start`` to ``stop`` [s], speed, ETA."""

    unit = "s"

    def __init__(self, label, start, stop):
        self.label, self.start, self.stop = label, float(start), float(stop)
        self.total = self.stop - self.start

    def amount(self, done):
        """How far ``done`` (a simulation time [s]) is from the start: the bar's position."""
        return done - self.start

    def line(self, done, elapsed, final):
        """The text for simulation time ``done`` [s] after ``elapsed`` wall seconds (``final``: the last line)."""
        simulated = done - self.start
        fraction = simulated / self.total if self.total > 0 else 1.0
        text = f"{self.label}: t = {done:g}/{self.stop:g} s ({_percent(fraction)})"
        if elapsed > 0 and simulated > 0:
            text += f", {_times(simulated / elapsed)} real time"
        return text + ", " + _when(simulated, self.total, elapsed, final)


class CaseMeter:
    """What a campaign's line says: cases done of ``total`` (``initial`` of them before this start), rate, ETA.

    ``failed`` (set by the caller) is shown once it is above zero.
    """

    unit = "case"

    def __init__(self, label, total, initial=0):
        self.label, self.total, self.initial = label, total, initial
        self.failed = 0

    def amount(self, done):
        """Cases done: the bar's position."""
        return done

    def line(self, done, elapsed, final):
        """The text for ``done`` cases after ``elapsed`` wall seconds (``final``: the last line)."""
        fraction = done / self.total if self.total else 1.0
        failed = f", {self.failed} failed" if self.failed else ""
        text = f"{self.label}: {done}/{self.total} cases ({_percent(fraction)}{failed})"
        ran = done - self.initial
        if elapsed > 0 and ran > 0:
            per_minute = ran / elapsed * 60
            text += f", {per_minute:.0f} cases/min" if per_minute >= 10 else f", {per_minute:.1f} cases/min"
        return text + ", " + _when(ran, self.total - self.initial, elapsed, final)


def _when(ran, total, elapsed, final):
    """``ETA …`` while running (from the mean rate so far), ``done in …`` or ``stopped after …`` at the end."""
    if final:
        return f"{'done in' if ran >= total else 'stopped after'} {duration_text(elapsed)}"
    if ran <= 0 or elapsed <= 0:
        return "ETA unknown"
    return f"ETA {duration_text((total - ran) * elapsed / ran)}"


class NoProgress:
    """A reporter that says nothing."""

    def update(self, done):
        """Nothing."""

    def close(self, done=None):
        """Nothing."""


class LineProgress:
    """Plain lines: at most one per ``interval`` seconds of wall time, and a final one.

    Parameters
    ----------
    meter : SimulationMeter or CaseMeter
    stream : file, optional
        Default: standard error.
    clock : callable, optional
        Wall time [s] (default :func:`time.monotonic`); the first line comes
        ``interval`` seconds after the reporter was made.
    interval : float
        [s]
    """

    def __init__(self, meter, stream=None, clock=time.monotonic, interval=LINE_INTERVAL_S):
        self.meter, self.stream, self.clock, self.interval = meter, stream, clock, interval
        self.began = self.last_line = clock()

    def update(self, done):
        """Note progress ``done``; write a line if the last one is ``interval`` seconds old."""
        now = self.clock()
        if now - self.last_line >= self.interval:
            self.last_line = now
            self._write(self.meter.line(done, now - self.began, final=False))

    def close(self, done=None):
        """Write the final line at ``done`` (None: no final line, the caller reports how the work ended)."""
        if done is not None:
            self._write(self.meter.line(done, self.clock() - self.began, final=True))

    def _write(self, text):
        stream = self.stream or sys.stderr
        print(text, file=stream, flush=True)


class BarProgress:
    """A tqdm bar on ``stream`` (default standard error), cleared at the end."""

    def __init__(self, meter, stream=None, initial=0):
        from tqdm import tqdm

        self.meter = meter
        if meter.unit == "s":
            fmt = ("{desc}: {percentage:3.0f}%|{bar}| {n:.1f} of {total:.1f} s simulated "
                   "[{elapsed}<{remaining}{postfix}]")
            self.bar = tqdm(total=round(meter.total, 3), unit="s", file=stream or sys.stderr, leave=False,
                            desc=meter.label, bar_format=fmt)
        else:
            self.bar = tqdm(total=meter.total, initial=initial, unit="case", file=stream or sys.stderr, leave=False,
                            desc=meter.label)

    def update(self, done):
        """Move the bar to ``done`` (tqdm redraws at most every 0.1 s)."""
        amount = self.meter.amount(done)
        if self.meter.unit == "s":
            elapsed = self.bar.format_dict["elapsed"]
            if elapsed > 0 and amount > 0:
                self.bar.set_postfix_str(f"{_times(amount / elapsed)} real time", refresh=False)
        self.bar.update(amount - self.bar.n)

    def close(self, done=None):
        """Remove the bar."""
        self.bar.close()


def reporter(meter, enabled=None, stream=None, initial=0):
    """The reporter for ``meter``: none (``enabled`` False), else a bar on a terminal and plain lines otherwise.

    Parameters
    ----------
    meter : SimulationMeter or CaseMeter
    enabled : bool or None
        ``--progress``/``--no-progress``; None (neither given) shows progress too.
    stream : file, optional
        Default: standard error.
    initial : int
        Cases already done (for the bar's start).
    """
    if enabled is False:
        return NoProgress()
    stream = stream or sys.stderr
    if _is_terminal(stream):
        return BarProgress(meter, stream, initial)
    return LineProgress(meter, stream)


def _is_terminal(stream):
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # a closed or foreign stream: no terminal
        return False


def say(text, enabled=None, stream=None):
    """One status line on ``stream`` (standard error) unless ``enabled`` is False: what is happening now."""
    if enabled is not False:
        print(text, file=stream or sys.stderr, flush=True)


#: How :func:`reporter` shows progress, for a command's help.
SHOWN_AS = f"a bar on a terminal, else (e.g. in a CI log) a line every {LINE_INTERVAL_S:g} s and a final line"


def add_progress_option(parser, what, shown_as=SHOWN_AS):
    """Add ``--progress/--no-progress`` to an argparse ``parser``; the help says ``what`` is shown, and how."""
    import argparse

    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help=f"progress on stderr: {what}; {shown_as} (default: on; off with --quiet)")


def progress_wanted(args):
    """Whether to show progress: ``--progress``/``--no-progress`` if given, else not with ``--quiet``."""
    return not args.quiet if args.progress is None else args.progress
