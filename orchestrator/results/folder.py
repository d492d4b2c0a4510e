"""A results folder: where one command writes its files, and what it guarantees about them.

Every command that writes results (``run``, ``compare``; the campaign and an
application's commands through the same class) writes them through
:class:`ResultsFolder`:

* **It stays where it was asked to be.** A default folder is made from a name
  read from a file (a system's name) by :func:`safe_name`: one path component
  of letters, digits, ``.``, ``_`` and ``-``, never ``.``/``..``, so
  ``../../x`` or ``/etc`` cannot place results elsewhere. Pseudo file systems
  (``/proc``, ``/dev``, ``/sys``) are refused, and so is an ``--out`` that is a
  file or lies under one.
* **One writer at a time.** The folder is locked with ``flock`` on its own
  descriptor while the command writes; a second process gets
  :class:`~orchestrator.errors.InputError` (exit 2) and touches nothing.
* **Never two runs mixed.** A folder that holds files is refused unless
  ``overwrite`` is given; then the files a previous run of the same kind wrote
  (``members``) are removed first. A folder holding anything else is refused
  even then (``--out ~ --overwrite`` removes nothing).
* **The record is written first.** :meth:`ResultsFolder.write_record`
  writes ``run.json`` with status ``"running"`` before any result, with room
  reserved after it, so that the final record (the outcome) can be written in
  place even when the disk has filled up meanwhile.
* **Nothing is left behind after bad input.** The folders it created are
  removed again when the command ends with exit 2 before anything was written
  (:meth:`ResultsFolder.abandon`).

Problems with the place itself (read-only, no space, not a folder) are
:class:`~orchestrator.errors.InputError` naming the path.
"""

import errno
import fcntl
import json
import os
import re
from pathlib import Path

from ..errors import InputError, Problem

#: File systems that are not storage: writing results there is refused.
PSEUDO_ROOTS = ("/proc", "/dev", "/sys")
#: Bytes reserved after the first ``run.json`` for the final one (see :meth:`ResultsFolder.write_record`).
RECORD_RESERVE = 64 * 1024
#: The end of the name of a file :func:`write_file_atomically` is writing (``.NAME.PID.partial``).
PARTIAL_SUFFIX = ".partial"
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(name, fallback="system"):
    """One safe path component made from an untrusted ``name``.

    Parameters
    ----------
    name : str
        E.g. an SSD's system name.
    fallback : str
        Used when nothing of ``name`` is left.

    Returns
    -------
    str
        Runs of other characters become ``_``; dots and ``_`` at either end
        are dropped (no ``..``, no hidden folder); at most 100 characters.
    """
    return _UNSAFE.sub("_", str(name)).strip("._")[:100].strip("._") or fallback


def write_file_atomically(path, data):
    """Write ``data`` (bytes or str, UTF-8) to ``path`` so that a reader sees the old file or the new, whole.

    The bytes go to a temporary file beside ``path`` that is flushed to disk
    (``fsync``) and then renamed over it; the folder is synced too, so that
    the rename survives a crash. A kill or a full disk leaves at most the
    temporary file, never a torn ``path``; an :class:`OSError` is raised after
    the temporary file has been removed.
    """
    path = Path(path)
    data = data.encode("utf-8") if isinstance(data, str) else data
    partial = path.with_name(f".{path.name}.{os.getpid()}{PARTIAL_SUFFIX}")
    try:
        fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            view = memoryview(data)
            while len(view):
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(partial, path)
    except BaseException:
        try:
            partial.unlink(missing_ok=True)
        except OSError:
            pass
        raise
    sync_folder(path.parent)


def is_partial_name(name):
    """Whether ``name`` is that of a temporary file of :func:`write_file_atomically`."""
    return name.startswith(".") and name.endswith(PARTIAL_SUFFIX)


def sync_folder(folder):
    """``fsync`` a folder (a rename in it is then on disk); a file system that cannot is left as it is."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def is_pseudo_path(path):
    """Whether ``path`` (resolved) lies on ``/proc``, ``/dev`` or ``/sys``."""
    real = os.path.realpath(path)
    return any(real == root or real.startswith(root + os.sep) for root in PSEUDO_ROOTS)


def _first_file_above(path):
    """The nearest existing ancestor of ``path`` (or ``path``) that is not a folder, else None."""
    for candidate in [path, *path.parents]:
        if candidate.exists() or candidate.is_symlink():
            return None if candidate.is_dir() else candidate
    return None


def _os_problem(option, path, error, doing):
    reason = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded",
              errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
              errno.EPERM: "permission denied", errno.ENOTDIR: "a part of the path is a file"}.get(
        error.errno, error.strerror or str(error))
    return Problem(option, str(path), f"cannot {doing}: {reason}", "choose a folder you can write to")


class ResultsFolder:
    """The folder one command writes (see the module docstring).

    Parameters
    ----------
    path : str or Path
    members : iterable of str
        The file and folder names this kind of results folder holds (what
        ``overwrite`` removes).
    option : str
        How problems name where the path came from (``--out``).
    overwrite : bool
        Replace the files of an earlier run instead of refusing the folder.
    clean : bool
        With ``overwrite``: remove those files when opening (default). Without
        it the folder is only locked and checked (a campaign that resumes
        manages its own files).
    """

    def __init__(self, path, members, option="--out", overwrite=False, clean=True):
        self.path = Path(path)
        self.members = frozenset(members)
        self.option = option
        self.overwrite = overwrite
        self.clean = clean
        self._fd = None
        self._created = []
        self._record = None
        self._record_size = 0

    # -- before anything is written ------------------------------------------------
    def check(self):
        """Refuse a place results cannot go, without creating anything (:class:`InputError`)."""
        problems = []
        path = self.path
        if is_pseudo_path(path):
            problems.append(Problem(self.option, str(path), "is on a pseudo file system (/proc, /dev, /sys), "
                                    "not storage", "choose a folder on a disk"))
        else:
            blocker = _first_file_above(path)
            if blocker is not None:
                what = "is a file" if blocker == path else f"lies under the file {blocker}"
                problems.append(Problem(self.option, str(path), f"{what}, not a folder", "choose a folder"))
            elif path.is_dir():
                problems.extend(self._busy_problems() or self._contents_problems())
        if problems:
            raise InputError(problems)

    def _busy_problems(self):
        """The problem of a folder another process holds locked (none if this process holds it)."""
        if self._fd is not None:
            return []
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            return []  # reported when the folder is opened
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return [self._busy_problem()]
        finally:
            os.close(fd)  # closing releases the probe's lock
        return []

    def _busy_problem(self):
        return Problem(self.option, str(self.path), f"is being written by another process{self._writer()}",
                       "wait for it to end or choose another folder")

    def _contents_problems(self):
        try:
            names = sorted(entry.name for entry in os.scandir(self.path))
        except OSError as error:
            return [_os_problem(self.option, self.path, error, "read the folder")]
        if not names:
            return []
        # A record's temporary file left by a kill (write_file_atomically) belongs to the run that wrote it.
        foreign = [name for name in names if name not in self.members and not is_partial_name(name)]
        if foreign:
            shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
            return [Problem(self.option, str(self.path), f"is not empty and holds files no run writes ({shown})",
                            "choose a new or empty folder")]
        if not self.overwrite:
            return [Problem(self.option, str(self.path), f"holds the results of an earlier run ({', '.join(names)})",
                            "give --overwrite to replace them, or choose another folder")]
        return []

    def open(self):
        """Create (as needed) and lock the folder, then remove an earlier run's files if ``overwrite``.

        Returns
        -------
        ResultsFolder
            ``self``.

        Raises
        ------
        InputError
            The place cannot be written, another process holds the folder, or
            it holds files (see :meth:`check`); whatever was created is removed.
        """
        self.check()
        try:
            self._make_folders()
            self._fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY)
        except OSError as error:
            self.abandon()
            raise InputError([_os_problem(self.option, self.path, error, "create the folder")]) from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._close_fd()
            self.abandon()
            raise InputError([self._busy_problem()]) from None
        try:
            problems = self._contents_problems()  # again, now that no one else can write it
            if problems:
                raise InputError(problems)
            if self.overwrite and self.clean:
                self._remove_members()
        except BaseException:
            self.close()
            self.abandon()
            raise
        return self

    def _writer(self):
        try:
            pid = json.loads((self.path / "run.json").read_text()).get("pid")
        except (OSError, ValueError, AttributeError):
            return ""
        return f" (pid {pid})" if isinstance(pid, int) else ""

    def _make_folders(self):
        missing = []
        for candidate in [self.path, *self.path.parents]:
            if candidate.is_dir():
                break
            missing.append(candidate)
        for folder in reversed(missing):
            try:
                os.mkdir(folder)
            except FileExistsError:  # another process made it meanwhile: not ours to remove
                continue
            self._created.append(folder)

    def _remove_members(self):
        import shutil

        partials = [entry.name for entry in os.scandir(self.path) if is_partial_name(entry.name)]
        for name in [*self.members, *partials]:
            target = self.path / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()

    # -- while writing --------------------------------------------------------------
    def write_record(self, info, name="run.json"):
        """Write the run's record: the first call reserves room, later calls rewrite it in place.

        In place means no new disk blocks are needed as long as the record fits
        the room reserved, so a run whose results filled the disk still says
        why it stopped. A record too long for its room is written compactly;
        if even that cannot be stored, the :class:`OSError` is raised.

        Parameters
        ----------
        info : dict
        name : str
        """
        text = (json.dumps(info, indent=2, default=str) + "\n").encode("utf-8")
        path = self.path / name
        if self._record != path:
            with open(path, "wb") as handle:
                handle.write(text + b" " * RECORD_RESERVE)  # JSON allows trailing white space
            self._record, self._record_size = path, len(text) + RECORD_RESERVE
            return
        if len(text) > self._record_size:
            text = (json.dumps(info, default=str) + "\n").encode("utf-8")
        fd = os.open(path, os.O_WRONLY)
        try:
            view = memoryview(text)
            offset = 0
            while offset < len(view):
                offset += os.pwrite(fd, view[offset:], offset)
            os.ftruncate(fd, len(text))
        finally:
            os.close(fd)

    # -- the end ------------------------------------------------------------------------
    def close(self):
        """Release the lock."""
        self._close_fd()

    def _close_fd(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def abandon(self):
        """Remove the folders :meth:`open` created, deepest first, if they are empty (after exit 2)."""
        for folder in reversed(self._created):
            try:
                os.rmdir(folder)
            except OSError:
                break
        self._created = []

    def __enter__(self):
        return self.open()

    def __exit__(self, kind, error, traceback):
        self.close()
        if isinstance(error, InputError):
            self.abandon()
        return False
