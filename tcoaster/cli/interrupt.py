"""Ctrl-C for the command line: one line and exit 130, within about a second, always.

Python runs a signal handler only between bytecodes, and a Taichi kernel launch holds the GIL
for the whole kernel, so a ``KeyboardInterrupt`` can wait for seconds (a large sweep kernel).
No Python thread can help (it needs the GIL too). So the CLI starts a tiny **watchdog
process** before anything heavy is imported:

* the interpreter's own C-level SIGINT handler writes the signal number to a wakeup pipe
  (:func:`signal.set_wakeup_fd`) at once, GIL or not, and the watchdog wakes up;
* the handler is installed with ``SA_RESETHAND`` (Linux), so once it has run, SIGINT has its
  default action again;
* if the command has not exited ``GRACE_S`` seconds later (it normally has: the
  ``KeyboardInterrupt`` reaches :func:`tcoaster.cli.main.main`, which cleans up, prints
  ``tcoaster: interrupted`` and returns 130), the watchdog prints that line itself and sends
  SIGINT again, which now ends the process the way an unhandled Ctrl-C does (exit status 130
  in the shell). Before that it removes the temporary files of :mod:`tcoaster.atomic` the
  command announced on a third pipe (each temporary path as it is made): ended from outside,
  the command leaves no partial output behind. When the command ends without Ctrl-C (killed
  from elsewhere, or normally) the watchdog removes whatever announced path still exists.

The watchdog is a grandchild that holds no pipe of the caller except stderr and exits when the
command exits (it watches a lifeline pipe), so callers that read the command's output see end
of file when the command ends. Where ``fork`` or ``sigaction`` are not available the CLI falls
back to Python's plain handling.
"""
from __future__ import annotations

import ctypes
import os
import select
import signal
import sys

#: Seconds the command gets to stop by itself after Ctrl-C.
GRACE_S = 0.8
_PRUNE_AT = 1024  # announced temporary paths before the watchdog forgets the gone ones
_KEEP_NEWEST = 16
_SA_RESETHAND = 0x80000000  # Linux, all architectures glibc supports


class _SigAction(ctypes.Structure):  # glibc's struct sigaction on Linux
    _fields_ = [("sa_handler", ctypes.c_void_p), ("sa_mask", ctypes.c_ulong * 16),
                ("sa_flags", ctypes.c_int), ("sa_restorer", ctypes.c_void_p)]


def _reset_after_first_sigint() -> bool:
    """Add ``SA_RESETHAND`` to the installed SIGINT handler; False where that cannot be done."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        action = _SigAction()
        if libc.sigaction(signal.SIGINT, None, ctypes.byref(action)) != 0:
            return False
        action.sa_flags |= _SA_RESETHAND
        return libc.sigaction(signal.SIGINT, ctypes.byref(action), None) == 0
    except (OSError, AttributeError):
        return False


class _Temps:
    """The temporary paths the command announced (NUL-terminated on the ``temps`` pipe).

    A long PNG sequence announces one per frame; past :data:`_PRUNE_AT` paths the ones already
    renamed or removed are forgotten (the newest :data:`_KEEP_NEWEST` are kept whatever: a
    path is announced just before its file is created)."""

    def __init__(self, fd: int) -> None:
        self.fd, self.paths, self.rest, self.open = fd, set(), b"", True
        self.newest: list[bytes] = []

    def watched(self) -> list[int]:
        """The pipe while its writers may still write (``[]`` at end of file)."""
        return [self.fd] if self.open else []

    def read(self) -> None:
        """Take in what the pipe holds now (without blocking)."""
        while self.open:
            ready, _, _ = select.select([self.fd], [], [], 0)
            if not ready:
                return
            try:
                data = os.read(self.fd, 65536)
            except OSError:
                data = b""
            if not data:
                self.open = False
                return
            *done, self.rest = (self.rest + data).split(b"\0")
            self.paths.update(done)
            self.newest = (self.newest + done)[-_KEEP_NEWEST:]
            if len(self.paths) > _PRUNE_AT:
                self.paths = {p for p in self.paths if os.path.lexists(p)} | set(self.newest)

    def remove(self) -> None:
        """Unlink every announced path that still exists (renamed or removed ones are gone)."""
        self.read()
        for path in self.paths:
            try:
                os.unlink(path)
            except OSError:
                pass
        self.paths.clear()


def _watch(wake: int, lifeline: int, parent: int, temps_fd: int
           ) -> None:  # pragma: no cover (child process)
    """The watchdog's life: wait for SIGINT's byte or the command's end."""
    import time

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal Ctrl-C reaches us too
    temps = _Temps(temps_fd)
    while True:
        ready, _, _ = select.select([wake, lifeline, *temps.watched()], [], [])
        if temps_fd in ready:
            temps.read()
        if lifeline in ready:
            temps.remove()
            return
        if wake in ready and signal.SIGINT in os.read(wake, 64):
            break
    for attempt in range(2):
        deadline = time.monotonic() + GRACE_S
        while (left := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select([lifeline, *temps.watched()], [], [], left)
            if temps_fd in ready:
                temps.read()
            if lifeline in ready:
                temps.remove()
                return
        temps.remove()  # a kernel launch holds the command: nothing is written meanwhile
        if attempt == 0:
            # the command may be inside a progress bar's line (it is in a kernel launch, so
            # it cannot close the bar as tcoaster.cli.main does): start a line of our own,
            # over the bar on a terminal, after it in a pipe or a log
            start = b"\r\x1b[K" if os.isatty(2) else b"\n"
            os.write(2, start + b"tcoaster: interrupted\n")
            os.kill(parent, signal.SIGINT)  # default action by now: exit status 130
        else:
            os.kill(parent, signal.SIGKILL)  # someone re-installed a Python handler


def _announce_temps_to(fd: int) -> None:
    """Have :mod:`tcoaster.atomic` write each temporary path it makes to ``fd``, NUL-ended
    (best effort: a full pipe drops the path, which the next write's stale-file sweep still
    removes)."""
    from .. import atomic

    def tell(path: str) -> None:
        try:
            os.write(fd, os.fsencode(path) + b"\0")
        except OSError:
            pass

    atomic.set_temp_observer(tell)


def install() -> bool:
    """Start the watchdog for this process (the CLI calls this first). True when it runs."""
    if os.name != "posix" or not hasattr(os, "fork") or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return False
    try:
        wake_r, wake_w = os.pipe()
        life_r, life_w = os.pipe()
        temps_r, temps_w = os.pipe()
    except OSError:
        return False
    parent = os.getpid()
    try:
        child = os.fork()
    except OSError:
        for fd in (wake_r, wake_w, life_r, life_w, temps_r, temps_w):
            os.close(fd)
        return False
    if child == 0:  # pragma: no cover (child process)
        code = 0
        try:
            os.setsid()  # out of the terminal's process group
            if os.fork() == 0:
                os.close(wake_w)
                os.close(life_w)
                os.close(temps_w)
                null = os.open(os.devnull, os.O_RDWR)
                os.dup2(null, 0)
                os.dup2(null, 1)
                _watch(wake_r, life_r, parent, temps_r)
        except BaseException:  # noqa: BLE001  (never a traceback from the watchdog)
            code = 0
        os._exit(code)
    os.waitpid(child, 0)
    os.close(wake_r)
    os.close(life_r)
    os.close(temps_r)
    os.set_inheritable(life_w, False)
    os.set_inheritable(wake_w, False)
    os.set_inheritable(temps_w, False)
    os.set_blocking(wake_w, False)
    os.set_blocking(temps_w, False)
    _announce_temps_to(temps_w)
    try:
        signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
    except (ValueError, OSError):
        return False
    _reset_after_first_sigint()
    return True
