"""Frame writers: ``.mp4`` video, a ``%05d.png`` pattern, or a single ``.png`` still.

* ``.mp4``: H.264 (``libx264``, ``yuv420p``, preset ``veryfast``, ``+faststart``) through the
  ffmpeg executable bundled with ``imageio-ffmpeg`` (raw RGB frames piped to its stdin), so
  browsers play it; when ``imageio_ffmpeg`` cannot be imported, OpenCV's ``mp4v`` (MPEG-4 Part
  2) with a one-line notice on stderr. Odd sizes are padded by one black row/column for
  ``yuv420p``.
* A path containing ``%d``-style formatting (e.g. ``frames/%05d.png``): one PNG per frame,
  numbered from 0.
* Any other ``.png``: exactly one frame.

Single files are atomic: the video is written to a temporary file next to the target and
renamed into place on :meth:`close`; :meth:`abort` (or an exception inside ``with``) removes
it and leaves any old file untouched. Every PNG is written atomically too.
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from ..errors import OptionError, TcoasterError
from ..atomic import atomic_write_bytes, temp_path

KINDS = ("mp4", "pattern", "png")
#: libx264's ``-threads`` for ``.mp4`` (None: ffmpeg's default, 1.5 per core plus lookahead
#: threads); ``benchmarks/render.py --pipeline --x264-threads N`` measures other values.
X264_THREADS: int | None = None


def output_kind(path: str) -> str:
    """``"mp4"``, ``"pattern"`` or ``"png"`` for an output path (OptionError otherwise)."""
    p = os.fspath(path)
    low = p.lower()
    if "%" in os.path.basename(p):
        try:
            p % 0
        except (TypeError, ValueError):
            raise OptionError(f"-o: expected a pattern with one integer field like "
                              f"frames/%05d.png, found {p!r}") from None
        if not low.endswith(".png"):
            raise OptionError(f"-o: expected a .png pattern, found {p!r}")
        return "pattern"
    if low.endswith(".mp4"):
        return "mp4"
    if low.endswith(".png"):
        return "png"
    raise OptionError(f"-o: expected OUT.mp4, a PATTERN like frames/%05d.png or OUT.png, "
                      f"found {p!r}")


def ffmpeg_exe() -> str | None:
    """The imageio-ffmpeg bundled ffmpeg executable, or None when not importable."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # noqa: BLE001 - a broken install falls back like a missing one
        return None


def _png_bytes(frame: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(frame[..., ::-1]))
    if not ok:
        raise TcoasterError("could not encode a PNG frame")
    return buf.tobytes()


class _PipeFeeder:
    """Writes byte strings to a pipe from a background thread, so that the caller renders
    the next frame while the encoder reads this one (a frame is ~2.7 MB at 720p, far more than
    the pipe buffer, so a direct write blocks until ffmpeg has taken it). At most ``depth``
    frames wait; the first write error is kept and raised by :meth:`put` / :meth:`finish`."""

    def __init__(self, stream, depth: int = 3) -> None:
        import queue
        import threading

        self._stream = stream
        self._queue: "queue.Queue[bytes | None]" = queue.Queue(maxsize=depth)
        self.error: OSError | None = None
        self._thread = threading.Thread(target=self._run, name="tcoaster-ffmpeg-feeder",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            data = self._queue.get()
            if data is None:
                return
            if self.error is None:  # after an error: keep draining, write nothing
                try:
                    self._stream.write(data)
                except OSError as exc:  # BrokenPipeError: ffmpeg died
                    self.error = exc

    def put(self, data: bytes) -> None:
        if self.error is not None:
            raise self.error
        self._queue.put(data)

    def finish(self) -> None:
        """Wait until everything queued is written (or dropped after an error)."""
        self._queue.put(None)
        self._thread.join()
        if self.error is not None:
            raise self.error


class FrameWriter:
    """Writes RGB ``uint8 [height, width, 3]`` frames to ``path`` (see the module docstring).

    Attributes
    ----------
    kind : {"mp4", "pattern", "png"}
    encoder : str
        ``"libx264"``, ``"mp4v"`` or ``"png"``.
    frames : int
        Frames written so far.
    """

    def __init__(self, path: str, width: int, height: int, fps: float,
                 quiet: bool = False) -> None:
        self.path, self.width, self.height, self.fps = os.fspath(path), int(width), \
            int(height), float(fps)
        self.kind = output_kind(self.path)
        d = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(d):
            raise OptionError(f"-o: the directory {d} does not exist")
        self.frames = 0
        self._proc = self._cv = None
        self._feeder: _PipeFeeder | None = None
        self._tmp: str | None = None
        self.encoder = "png"
        if self.kind == "mp4":
            exe = ffmpeg_exe()
            self._tmp = temp_path(self.path, ".mp4")
            if exe is not None:
                self.encoder = "libx264"
                cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                       "-s", f"{self.width}x{self.height}", "-r", f"{self.fps:g}", "-i", "-",
                       "-an", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
                       "-preset", "veryfast", "-pix_fmt", "yuv420p", "-movflags", "+faststart",
                       "-f", "mp4", self._tmp]
                if X264_THREADS is not None:
                    cmd[-3:-3] = ["-threads", str(int(X264_THREADS))]
                self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE,
                                              stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE)
                self._feeder = _PipeFeeder(self._proc.stdin)
            else:
                import cv2

                self.encoder = "mp4v"
                if not quiet:
                    print("tcoaster: notice: imageio-ffmpeg is not installed; writing MPEG-4 "
                          "Part 2 (mp4v) through OpenCV, which browsers may not play",
                          file=sys.stderr)
                self._cv = cv2.VideoWriter(self._tmp, cv2.VideoWriter_fourcc(*"mp4v"),
                                           self.fps, (self.width, self.height))
                if not self._cv.isOpened():
                    self._remove_tmp()
                    raise TcoasterError(f"{self.path}: OpenCV could not open an mp4v writer")

    def write(self, frame: np.ndarray) -> None:
        """Append one RGB frame."""
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise OptionError(f"frame: expected uint8 {(self.height, self.width, 3)}, found "
                              f"{frame.dtype} {frame.shape}")
        if self.kind == "png" and self.frames >= 1:
            raise OptionError(f"{self.path}: a single .png holds one frame (use --frames 1, "
                              "or a pattern like frames/%05d.png)")
        if self._proc is not None:
            try:  # a copy: the caller reuses its frame buffer while the feeder writes
                self._feeder.put(np.ascontiguousarray(frame).tobytes())
            except OSError:
                self._ffmpeg_failed()
        elif self._cv is not None:
            self._cv.write(np.ascontiguousarray(frame[..., ::-1]))
        elif self.kind == "pattern":
            atomic_write_bytes(self.path % self.frames, _png_bytes(frame))
        else:
            atomic_write_bytes(self.path, _png_bytes(frame))
        self.frames += 1

    def _remove_tmp(self) -> None:
        if self._tmp and os.path.exists(self._tmp):
            os.unlink(self._tmp)

    def _ffmpeg_failed(self) -> None:
        """ffmpeg stopped reading: stop, remove the temporary file, raise its last words."""
        proc = self._proc
        try:
            proc.kill()
        except OSError:
            pass
        err = proc.stderr.read().decode(errors="replace").strip()
        self.abort()
        raise TcoasterError(f"{self.path}: ffmpeg failed: "
                            f"{err.splitlines()[-1] if err else 'broken pipe'}") from None

    def close(self) -> None:
        """Finish the file (video: wait for the encoder, then rename into place)."""
        if self._proc is not None:
            try:
                self._feeder.finish()
            except OSError:
                self._ffmpeg_failed()
            self._feeder = None
            proc, self._proc = self._proc, None
            proc.stdin.close()
            err = proc.stderr.read().decode(errors="replace").strip()
            rc = proc.wait()
            if rc != 0:
                self._remove_tmp()
                raise TcoasterError(f"{self.path}: ffmpeg exited with {rc}: "
                                    f"{err.splitlines()[-1] if err else ''}")
            os.replace(self._tmp, os.path.realpath(self.path))
        elif self._cv is not None:
            cv, self._cv = self._cv, None
            cv.release()
            os.replace(self._tmp, os.path.realpath(self.path))

    def abort(self) -> None:
        """Stop without producing the file (temporary video removed; PNGs written stay)."""
        if self._proc is not None:
            proc, self._proc = self._proc, None
            proc.kill()  # first: a feeder blocked in a write then fails and drains
            if self._feeder is not None:
                feeder, self._feeder = self._feeder, None
                try:
                    feeder.finish()
                except OSError:
                    pass
            try:
                proc.stdin.close()
            except OSError:
                pass
            proc.wait()
        if self._cv is not None:
            self._cv.release()
            self._cv = None
        self._remove_tmp()

    def __enter__(self) -> "FrameWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
