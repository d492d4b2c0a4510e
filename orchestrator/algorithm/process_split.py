"""One system stepped by several processes: its instances split among processes forked after initialisation.

pythonfmu FMUs run their Python inside every FMI call, on the GIL of the
process that loaded them, so one process steps them one after another
whatever the number of cores. With ``processes = n``, the master initialises
every instance as usual, steps the first block of base ticks alone while the C
loop times each instance's FMI calls (``NativeTicks._timed_run``: in slices,
each instance's least time a tick), and then forks ``n − 1`` processes.
Each process holds a copy of every instance but steps only its share
(:func:`balance`, the costliest first onto the least loaded process) with the
same C loop (``orchestrator/algorithm/tickloop.c``, ``StepLoop.share``): after every base
tick the processes exchange their outputs through shared memory and wait for
each other, so every tick's inputs are the previous tick's outputs, exactly as
in one process, and every FMU gets the same calls with the same doubles
(``tests/test_process_split.py`` compares results byte for byte).

Process 0 is the master's: it records the rows, runs the observers and the
progress between blocks, and tells the others which block to step next
through a pipe. A failure in any process stops all of them at the same tick;
the process that owns the failing instance sends its message back, so the
error reads as it would from one process. A process that ends unexpectedly
is noticed by the others, which stop instead of waiting. Instances are
terminated and freed by the process that stepped them; the master's stale
copies of the others' instances are only freed.

Only the FMU instances' own memory is forked: an FMU that starts threads or
holds files or sockets when it is initialised must not be split.
"""

import ctypes
import mmap
import os
import pickle
import signal
import struct
import sys
import time
import traceback
from array import array

from ..errors import RunError

try:
    from . import tickloop
except ImportError:  # not compiled: no other stepping process without the C loop
    tickloop = None

#: The most processes that can step one system: ``MAX_PROCESSES`` of ``orchestrator/algorithm/tickloop.c`` (1 without it).
MAX_PROCESSES = tickloop.MAX_PROCESSES if tickloop is not None else 1

#: A block command: first tick and number of ticks (a negative count ends the process).
_COMMAND = struct.Struct("<qq")
_LENGTH = struct.Struct("<I")
_PR_SET_PDEATHSIG = 1
#: Seconds the master waits for the other processes to terminate their instances before killing them.
_CLOSE_TIMEOUT = 30.0


def balance(costs, processes):
    """Which process steps each instance: the costliest first, each onto the least loaded process.

    Parameters
    ----------
    costs : sequence of float
        Time each instance spent in its FMI calls over the same ticks [s].
    processes : int
        Number of processes (>= 1).

    Returns
    -------
    list of int
        The process index of each instance, in instance order. Process 0
        (the master's) gets the first, costliest instance; ties go to the
        lower instance index, so equal costs give the same split every time.

    Examples
    --------
    >>> balance([3.0, 1.0, 2.0, 2.0], 2)
    [0, 0, 1, 1]
    """
    load = [0.0] * processes
    owners = [0] * len(costs)
    for index in sorted(range(len(costs)), key=lambda i: (-costs[i], i)):
        process = min(range(processes), key=lambda p: (load[p], p))
        owners[index] = process
        load[process] += costs[index]
    return owners


def _wait_status_text(status):
    if status is None or status < 0:
        return "ended"
    if os.WIFSIGNALED(status):
        return f"was killed by signal {os.WTERMSIG(status)}"
    return f"exited with status {os.WEXITSTATUS(status)}"


def _write_message(fd, value):
    data = pickle.dumps(value)
    os.write(fd, _LENGTH.pack(len(data)) + data)


def _read_exactly(fd, size):
    chunks = []
    while size:
        chunk = os.read(fd, size)
        if not chunk:
            return None
        chunks.append(chunk)
        size -= len(chunk)
    return b"".join(chunks)


def _read_message(fd):
    header = _read_exactly(fd, _LENGTH.size)
    if header is None:
        return None
    data = _read_exactly(fd, _LENGTH.unpack(header)[0])
    return None if data is None else pickle.loads(data)


class ProcessSplit:
    """The processes that step a system's instances together with the master's (see the module docstring).

    Parameters
    ----------
    loop : orchestrator.algorithm.tickloop.StepLoop
        The master's C loop over all instances, already initialised.
    slaves : list of FmuSlave
        The instances, in the loop's order.
    owners : list of int
        The process of each instance (:func:`balance`); process 0 is this one.
    first_tick : int
        The next base tick to step.
    n_outputs : int
        Number of packed outputs of all instances.
    time_at : callable
        Simulation time of a base tick; the other processes compute their times with their copy of it.
    max_decimation : int
        The largest decimation (the times a block needs beyond its ticks).
    """

    def __init__(self, loop, slaves, owners, first_tick, n_outputs, time_at, max_decimation):
        self.loop = loop
        self.slaves = slaves
        self.owners = list(owners)
        self.processes = max(self.owners) + 1
        self._time_at = time_at
        self._max_decimation = max_decimation
        self._size = tickloop.shared_size(n_outputs)
        self._memory = mmap.mmap(-1, self._size)  # anonymous and shared: the forked processes see its writes
        self._address = ctypes.addressof(ctypes.c_char.from_buffer(self._memory))
        tickloop.init_shared(self._address, first_tick)
        self._children = []  # (pid, command write end, result read end)
        self.broken = None  # why no further block can be stepped, once a block has failed
        master = os.getpid()
        sys.stdout.flush()
        sys.stderr.flush()
        # No signal handler may run between a fork and the child's own handlers (it would run the master's).
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            for process in range(1, self.processes):
                commands, results = os.pipe(), os.pipe()
                pid = os.fork()
                if pid == 0:
                    self._child(process, master, commands, results, blocked)  # never returns
                os.close(commands[0])
                os.close(results[1])
                self._children.append((pid, commands[1], results[0]))
            loop.share(self._address, self._size, 0, self.processes, self.owners,
                       [pid for pid, _, _ in self._children], master)
        except BaseException:
            self._kill()
            raise
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        for index, slave in enumerate(slaves):
            if self.owners[index] != 0:
                slave.stepped_elsewhere = True

    def instances(self):
        """The instance names each process steps, process 0 first."""
        return [[s.name for s, owner in zip(self.slaves, self.owners) if owner == p] for p in range(self.processes)]

    # -- the master's side ----------------------------------------------------
    def run(self, first_tick, ticks, times, rows):
        """Step one block in every process; return the master's loop result and the others' errors.

        Returns
        -------
        (tuple, dict)
            ``(ticks done, failed slave, failed call, status)`` as ``StepLoop.run`` gives it
            (the same in every process), and ``{slave index: (message, instance, variable)}`` from
            the processes whose own instance failed (slave index -1: an exception in one of them).

        Raises
        ------
        RunError
            If an earlier block ended the run (the processes no longer step together).
        BaseException
            What the master's loop raised (e.g. KeyboardInterrupt at a second Ctrl-C while it
            waited): the other processes are then killed, their instances with them.
        """
        if self.broken is not None:
            raise RunError(f"the stepping processes cannot go on: {self.broken}")
        try:
            for _, command_end, _ in self._children:
                try:
                    os.write(command_end, _COMMAND.pack(first_tick, ticks))
                except BrokenPipeError:  # that process has ended: the loop notices it instead of waiting
                    pass
            outcome = self.loop.run(first_tick, ticks, times, rows)
        except BaseException as error:
            self.broken = f"{type(error).__name__} in the master's process"
            self._kill()
            raise
        errors = self._collect()
        done, failed, call, _ = outcome
        if failed >= 0 or call != 0 or errors:
            self.broken = "a block ended with a failure"
        return outcome, errors

    def _collect(self):
        errors = {}
        for pid, _, result_end in self._children:
            message = _read_message(result_end)
            if message is not None and message[1] is not None:
                errors[message[1][0]] = message[1][1:]
        return errors

    def close(self):
        """End the other processes (each terminates and frees its instances first) and wait for them.

        A process that has not ended after :data:`_CLOSE_TIMEOUT` seconds, or when
        waiting is interrupted, is killed.
        """
        try:
            for pid, command_end, result_end in self._children:
                try:
                    os.write(command_end, _COMMAND.pack(0, -1))
                except OSError:  # it has ended already
                    pass
            deadline = time.monotonic() + _CLOSE_TIMEOUT
            for pid, _, _ in self._children:
                while not _reaped(pid) and time.monotonic() < deadline:
                    time.sleep(0.001)
        finally:
            self._kill()

    def _kill(self):
        """Stop every other process at once (they stop waiting, then SIGKILL), reap them, close the pipes."""
        tickloop.abort_shared(self._address)
        for pid, command_end, result_end in self._children:
            if not _reaped(pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                _reaped(pid, block=True)
            os.close(command_end)
            os.close(result_end)
        self._children = []

    # -- another process's side -------------------------------------------------
    def _child(self, me, master, commands, results, blocked):
        """A forked process's whole life: serve blocks, then end (never returns into the master's code)."""
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the master stops every process after the same tick
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            os.close(commands[1])
            os.close(results[0])
            for _, command_end, result_end in self._children:  # the earlier children's pipes are not ours
                os.close(command_end)
                os.close(result_end)
            code = self._serve(me, master, commands[0], results[1])
        except BaseException:  # noqa: BLE001 - reported on stderr; the master notices this process ending
            traceback.print_exc()
        finally:
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except Exception:  # noqa: BLE001 - nothing more can be reported
                    pass
            os._exit(code)

    def _serve(self, me, master, command_end, result_end):
        """Step this process's share of every block the master sends until told to end; return the exit code."""
        prctl = getattr(ctypes.CDLL(None), "prctl", None)  # Linux: end with the master, whatever happens
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != master:
            return 1
        self.loop.share(self._address, self._size, me, self.processes, self.owners, [], master)
        while True:
            command = _read_exactly(command_end, _COMMAND.size)
            if command is None:
                return 1
            first_tick, ticks = _COMMAND.unpack(command)
            if ticks < 0:
                break
            _write_message(result_end, self._step_block(me, first_tick, ticks))
        for slave, owner in zip(self.slaves, self.owners):
            if owner == me:
                slave.close()
        return 0

    def _step_block(self, me, first_tick, ticks):
        """``(ticks done, error)``: error ``(slave index, message, instance, variable)`` if an own instance failed."""
        times = array("d", map(self._time_at, range(first_tick, first_tick + ticks + self._max_decimation + 1)))
        try:
            done, failed, call, status = self.loop.run(first_tick, ticks, times, None)
        except BaseException as error:  # raised inside an FMU's Python code
            return self.loop.ticks_done, (-1, f"{type(error).__name__}: {error}", None, None)
        if failed < 0 or self.owners[failed] != me:
            return done, None
        error = loop_failure(self.slaves[failed], call, status, times[done])
        return done, (failed, str(error), error.instance, getattr(error, "variable", None))


def loop_failure(slave, call, status, step_time):
    """The :class:`RunError` of ``slave`` for a failed ``call`` of the C loop (``orchestrator/algorithm/tickloop.c``:
    an FMI function of ``tickloop.CALL_NAMES``, or ``CALL_NONFINITE``, a non-finite output).

    ``step_time`` is the start of the tick it failed in [s], named for a failed ``fmi2DoStep``.
    """
    try:
        if call == tickloop.CALL_NONFINITE:
            slave.raise_non_finite()
        slave.fail(tickloop.CALL_NAMES[call], status, step_time if call == tickloop.CALL_DO_STEP else None)
    except RunError as error:
        return error
    raise AssertionError(f"the C loop stopped at {slave.name} without a failure to report")  # pragma: no cover


def _reaped(pid, block=False):
    """Whether child ``pid`` has ended (and is reaped now); also True if it cannot be waited for."""
    try:
        return os.waitpid(pid, 0 if block else os.WNOHANG) != (0, 0)
    except ChildProcessError:  # reaped already (the C loop does when it notices a process ending)
        return True


def partner_error(processes, status):
    """The :class:`RunError` for a stepping process that ended while the others waited for it."""
    return RunError(f"one of the {processes} stepping processes {_wait_status_text(status)} during the run; "
                    "the results up to the last complete base step are kept")
