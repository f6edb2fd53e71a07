"""Atomic file writes: afterwards the target is either untouched or completely replaced.

Every writer in tcoaster goes through here. The data goes to a temporary file in the target's
directory (so the final rename never crosses a file system), is flushed and ``fsync``-ed, and
then ``os.replace`` puts it in place in one step. If anything fails before that step (an
exception in the caller's code, a full disk, Ctrl-C), the temporary file is removed and the
original file, if any, keeps its old content.

A symbolic link as the target is followed: the file it points to is replaced and the link stays;
a link loop is an error. A replaced file keeps its permission bits; a new file gets the usual
``0o666 & ~umask``. What is not a regular file is never replaced: a character device
(``/dev/null``, ``/dev/stdout``) or a FIFO is written through, as ``open`` would; a directory,
a socket or a block device is an error. Every ``OSError`` names the path the caller gave, never
the temporary file.

The temporary file is ``.NAME.tcoaster-tmp.PID.RANDOM`` (NAME shortened so the whole name fits
the usual 255-byte limit). Each temporary path is announced to the observer that
:func:`set_temp_observer` installs (the command line's Ctrl-C watchdog,
:mod:`tcoaster.cli.interrupt`, which removes the ones still there when it has to end the
process from outside). A process killed otherwise in the middle of a write leaves it behind;
the next write to the same target removes such files whose process no longer runs.
"""
from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from typing import IO, Iterator

_TEMP_TAG = ".tcoaster-tmp."
_MAX_NAME_BYTES = 255

_TEXT_MODES = ("w", "wt")
_observer = None  # called with each new temporary path (set_temp_observer)


def set_temp_observer(callback) -> None:
    """Call ``callback(path)`` with every temporary path this module creates or hands out from
    now on (``None``: nobody). The callback must not raise; it is told nothing when a path is
    renamed or removed (a path that is gone is simply not there to remove)."""
    global _observer
    _observer = callback


def _announce(path: str) -> None:
    if _observer is not None:
        _observer(path)

_BINARY_MODES = ("wb",)


def _temp_prefix(base: str) -> str:
    """``.BASE.tcoaster-tmp.`` with BASE cut so that the temp name fits 255 bytes."""
    room = _MAX_NAME_BYTES - len(_TEMP_TAG) - 1 - 24  # '.', pid (<= 10) + '.' + 12 hex + slack
    raw = base.encode("utf-8", "surrogateescape")[:room]
    return "." + raw.decode("utf-8", "ignore") + _TEMP_TAG


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _remove_stale_temps(directory: str, prefix: str) -> None:
    """Remove temp files of this target left by processes that no longer run."""
    try:
        names = os.listdir(directory or ".")
    except OSError:
        return
    for name in names:
        if not name.startswith(prefix):
            continue
        pid_text = name[len(prefix):].split(".", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() \
                and not _process_alive(int(pid_text)):
            _remove_quietly(os.path.join(directory, name))


def _create_temp(target: str) -> tuple[int, str]:
    """Create a new, empty temporary file next to ``target``; return its descriptor and path."""
    directory, base = os.path.split(target)
    prefix = _temp_prefix(base)
    _remove_stale_temps(directory, prefix)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = os.path.join(directory, f"{prefix}{os.getpid()}.{secrets.token_hex(6)}")
        _announce(tmp)  # before it exists: a kill between the two leaves nothing unknown
        try:
            # mode 0o666 lets the umask decide, as for a plain open(); mkstemp would force 0o600
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "could not create a temporary file next to it", target)


def temp_path(target: str | os.PathLike, suffix: str = "") -> str:
    """A fresh temporary path next to ``target`` named as :func:`atomic_open` names its own
    (``.NAME.tcoaster-tmp.PID.RANDOM`` + ``suffix``), for writers that need a path rather than
    a file, such as an encoder; stale ones of dead processes are removed first."""
    directory, base = os.path.split(os.path.realpath(os.fspath(target)))
    prefix = _temp_prefix(base)
    _remove_stale_temps(directory, prefix)
    path = os.path.join(directory, f"{prefix}{os.getpid()}.{secrets.token_hex(6)}{suffix}")
    _announce(path)
    return path


def _target(path: str) -> tuple[str, bool]:
    """The file to write (symlinks followed) and whether to write it through (not replace it).

    Raises ``OSError`` naming ``path`` for a link loop, a directory, a socket or a block device.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as err:  # ELOOP, ENAMETOOLONG, ENOTDIR, EACCES, ...
        raise OSError(err.errno, err.strerror, path) from None
    if info is None:
        try:
            os.lstat(path)  # a dangling link: write the file it points to
        except FileNotFoundError:
            return os.path.abspath(path), False
        except OSError as err:
            raise OSError(err.errno, err.strerror, path) from None
        return os.path.realpath(path), False
    mode = info.st_mode
    if stat.S_ISREG(mode):
        return os.path.realpath(path), False
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return path, True
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "Is a directory", path)
    raise OSError(errno.EINVAL, "not a regular file, a character device or a FIFO", path)


def _remove_quietly(path: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)


def _copy_mode(target: str, tmp: str) -> None:
    """Give ``tmp`` the permission bits of an existing ``target``."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        return
    with contextlib.suppress(OSError):
        os.chmod(tmp, mode)


def _fsync_directory(directory: str) -> None:
    """Make the rename durable (POSIX); silently skipped where directories cannot be opened."""
    if os.name != "posix":
        return
    try:
        fd = os.open(directory or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", *, encoding: str = "utf-8",
                newline: str | None = None) -> Iterator[IO]:
    """Open a file for writing that appears at ``path`` only when the ``with`` block succeeds.

    Parameters
    ----------
    path : str or path-like
        The file to create or replace.
    mode : {"w", "wt", "wb"}
        Text (``"w"``, ``"wt"``) or binary (``"wb"``) writing.
    encoding : str
        Encoding in text mode (default UTF-8); ignored in binary mode.
    newline : str or None
        As for :func:`open` in text mode (pass ``""`` for the :mod:`csv` module).

    Yields
    ------
    file object
        Writable file on a temporary path in the same directory.

    Notes
    -----
    If the block raises, the temporary file is removed, the exception propagates and ``path``
    is left as it was.
    """
    if mode not in _TEXT_MODES + _BINARY_MODES:
        raise ValueError(f"atomic_open: mode must be one of 'w', 'wt', 'wb', not {mode!r}")
    given = os.fspath(path)
    target, through = _target(given)
    if through:  # a device or a FIFO: nothing to replace, write as open() would
        try:
            handle = open(target, mode, **({} if mode in _BINARY_MODES else
                                           {"encoding": encoding, "newline": newline}))
        except OSError as err:
            raise OSError(err.errno, err.strerror, given) from None
        with handle:
            yield handle
        return
    try:
        fd, tmp = _create_temp(target)
    except OSError as err:
        raise OSError(err.errno, err.strerror or " ".join(str(err).split()), given) from None
    try:
        if mode in _BINARY_MODES:
            handle = os.fdopen(fd, "wb")
        else:
            handle = os.fdopen(fd, "w", encoding=encoding, newline=newline)
    except BaseException:
        os.close(fd)
        _remove_quietly(tmp)
        raise
    try:
        try:
            with handle:
                yield handle
                handle.flush()
                os.fsync(handle.fileno())
            _copy_mode(target, tmp)
            os.replace(tmp, target)
        except OSError as err:
            if err.filename in (tmp, target, None):  # the caller's own errors keep their name
                reason = err.strerror or " ".join(str(err).split())
                raise OSError(err.errno, reason, given) from None
            raise
    except BaseException:
        _remove_quietly(tmp)
        raise
    _fsync_directory(os.path.dirname(target))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`).

    Parameters
    ----------
    path : str or path-like
        The file to create or replace.
    data : bytes-like
        The complete new content.
    """
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically, byte for byte (no newline translation).

    Parameters
    ----------
    path : str or path-like
        The file to create or replace.
    text : str
        The complete new content; ``"\\n"`` is written as is on every platform.
    encoding : str
        Text encoding (default UTF-8).
    """
    atomic_write_bytes(path, text.encode(encoding))
