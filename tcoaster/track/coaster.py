"""The thesis's text track format (``.coaster``, thesis 5.3): parser and canonical writer.

The format is described for users in ``docs/track-format.md``. In short, one item per line::

    NAME
    closed            (or an empty line: open track)
    upVector X Y Z
    initialTrainPosition D
    rollerCoasterStyle STYLE
    rollInterpolation linear|smooth                 (optional; absent = linear)
    seg bezier                                      \\
    SX SY SZ A1X A1Y A1Z EX EY EZ A2X A2Y A2Z ROLL   | once per segment
    DRAW BEHAVIOR [PARAMETERS]                       |
    support none | support T                        /

``#`` starts a comment on every line; comment-only lines are skipped everywhere and blank lines
everywhere after line 2. Every problem raises :class:`~tcoaster.errors.TrackFormatError` with the
file, the 1-based line, the field, what was expected and what was found. The structural rules
(chained key points, closed ends, up vector, parameter ranges, ...) are those of
:mod:`tcoaster.track`: the parser builds the dataclasses and maps their ``TrackError`` to lines.

The parser streams: it reads one line at a time with ``readline(limit)`` and stops at the first
error, so a huge or endless input fails fast without being read to the end.
"""
from __future__ import annotations

import array
import io
import math
import os
import re
from typing import BinaryIO, Iterable, Iterator, NoReturn

from ..errors import TrackError, TrackFormatError
from .model import (BEHAVIOR_PARAMS, CHAIN_TOLERANCE_M, MAX_COORDINATE_M, PARAM_ORDER,
                    ROLL_INTERPOLATIONS,                     Behavior, Segment, Track)
from ..atomic import atomic_write_text

#: Longest line accepted, in bytes, without its line terminator.
MAX_LINE_BYTES = 64 * 1024
#: Most segments one file may hold.
MAX_SEGMENTS = 1_000_000
#: Most lines one file may hold (comments and blank lines included).
MAX_LINES = 20 * MAX_SEGMENTS
#: Most bytes a track file may hold (a million segments with comments fit many times over).
MAX_FILE_BYTES = 1 << 30

# Strict decimal floats: no nan/inf, no underscores, no hex, ASCII digits only.
_NONZERO_DIGIT = re.compile(r"[1-9]")
#: The smallest non-zero magnitude a number in a file may have (a double's normal range;
#: below it a value would underflow to 0, and subnormals are flushed to 0 once Taichi runs).
_SMALLEST = 2.2250738585072014e-308
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
# Control characters that are not whitespace: the mark of binary content.
_BINARY = re.compile(r"[\x00-\x08\x0e-\x1b\x7f]")
_FOUND_MAX = 40

_POINTS_EXPECTED = "13 numbers: start xyz, aux of start xyz, end xyz, aux of end xyz, roll"
_POINT_FIELDS = ("start", "aux_start", "end", "aux_end")  # file order
_BEHAVIOR_LINE_FIELDS = frozenset({"draw", "behavior", "behavior parameters", *PARAM_ORDER})
_SUPPORT_LINE_FIELDS = frozenset({"support"})


def _quote(text: str) -> str:
    """``repr`` of a found value, cut to about 40 characters."""
    if len(text) > _FOUND_MAX:
        return repr(text[:_FOUND_MAX]) + "..."
    return repr(text)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _one_line(text: str) -> str:
    return " ".join(str(text).splitlines())


class _LineReader:
    """Reads, decodes and checks one line at a time from a binary ``readline`` source."""

    def __init__(self, stream, filename: str) -> None:
        self._readline = stream.readline
        self.filename = filename
        self.lineno = 0  # number of the last line read
        self.bytes_read = 0
        self._eof = False

    def fail(self, line: int, field: str, expected: str, found: str) -> NoReturn:
        raise TrackFormatError(self.filename, line, field, expected, found)

    @property
    def eof_line(self) -> int:
        """The line number an item missing at the end of the file would have had."""
        return self.lineno + 1

    def next(self, field: str) -> str | None:
        """The next line without its terminator, or ``None`` at the end of the input.

        ``field`` names the item being looked for, for the error if the line is unreadable.
        """
        if self._eof:
            return None
        if self.lineno >= MAX_LINES:
            self.fail(self.lineno + 1, field, f"at most {MAX_LINES} lines", "more lines")
        raw = self._readline(MAX_LINE_BYTES + 2)
        if isinstance(raw, str):  # a text-mode stream: check it the same way
            raw = raw.encode("utf-8", "surrogatepass")
        if not raw:
            self._eof = True
            return None
        self.lineno += 1
        self.bytes_read += len(raw)
        if self.bytes_read > MAX_FILE_BYTES:
            self.fail(self.lineno, field, f"a file of at most {MAX_FILE_BYTES >> 20} MiB",
                      "more (file too large)")
        if raw.endswith(b"\n"):
            raw = raw[:-1]
        if raw.endswith(b"\r"):
            raw = raw[:-1]
        if len(raw) > MAX_LINE_BYTES:
            self.fail(self.lineno, field, f"a line of at most {MAX_LINE_BYTES} bytes",
                      "a longer line (line too long)")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            self.fail(self.lineno, field, "UTF-8 text",
                      f"invalid UTF-8 byte 0x{raw[err.start]:02x} at column {err.start + 1}")
        if self.lineno == 1 and text.startswith("\ufeff"):
            text = text[1:]  # a byte-order mark written by some Windows editors
        bad = _BINARY.search(text)
        if bad:
            char = bad.group()
            what = "NUL byte" if char == "\x00" else f"control character 0x{ord(char):02x}"
            self.fail(self.lineno, field, "text",
                      f"binary data ({what} at column {bad.start() + 1})")
        return text


class _Parser:
    """One pass over the items of a track file; see the module docstring for the grammar."""

    def __init__(self, lines: _LineReader) -> None:
        self.lines = lines
        self.header_lines: dict[str, int] = {}
        # per-segment line numbers, compact for a million segments
        self.points_lines = array.array("q")
        self.behavior_lines = array.array("q")
        self.support_lines = array.array("q")
        self.header: dict = {}

    # -- helpers ------------------------------------------------------------------------
    def fail(self, line: int, field: str, expected: str, found: str) -> NoReturn:
        self.lines.fail(line, field, expected, found)

    def item(self, field: str) -> tuple[int, list[str]] | None:
        """Line number and tokens of the next line that holds anything but a comment."""
        while True:
            text = self.lines.next(field)
            if text is None:
                return None
            tokens = text.split("#", 1)[0].split()
            if tokens:
                return self.lines.lineno, tokens

    def require(self, field: str, expected: str) -> tuple[int, list[str]]:
        found = self.item(field)
        if found is None:
            self.fail(self.lines.eof_line, field, expected, "end of file")
        return found

    def number(self, token: str, line: int, field: str, what: str = "") -> float:
        if not _NUMBER.fullmatch(token):
            self.fail(line, field, f"a decimal number{what}", _quote(token))
        value = float(token)
        if not math.isfinite(value):
            self.fail(line, field, f"a finite decimal number{what}", _quote(token))
        if abs(value) < _SMALLEST and _NONZERO_DIGIT.search(token.split("e")[0].split("E")[0]):
            # 1e-400 would read as 0 (and subnormals are flushed to 0 once Taichi runs)
            self.fail(line, field, f"0 or a magnitude of at least {_SMALLEST!r}{what}",
                      _quote(token))
        return value

    def from_track_error(self, err: TrackError, lines: dict[str, int] | None = None) -> NoReturn:
        """Re-raise a model error at the line that holds the offending field."""
        field = err.field or "track"
        if lines is None:
            lines = self.header_lines
            if err.segment is not None and 0 <= err.segment < len(self.points_lines):
                lines = self.segment_lines(err.segment)
        if field in lines:
            line = lines[field]
        elif field in _BEHAVIOR_LINE_FIELDS and "behavior" in lines:
            line = lines["behavior"]
        elif field in _SUPPORT_LINE_FIELDS and "support" in lines:
            line = lines["support"]
        else:
            line = lines.get("points", self.lines.lineno or 1)
        expected = _one_line(err.expected or str(err))
        found = _one_line(err.found or "something else")
        raise TrackFormatError(self.lines.filename, line, field, expected, found) from err

    def segment_lines(self, index: int) -> dict[str, int]:
        return {"points": self.points_lines[index], "behavior": self.behavior_lines[index],
                "support": self.support_lines[index]}

    def keyword_line(self, keyword: str, usage: str, n_args: int,
                     pending: tuple[int, list[str]] | None = None) -> tuple[int, list[str]]:
        line, tokens = pending or self.require(keyword, f"'{usage}'")
        if tokens[0] != keyword:
            self.fail(line, keyword, f"'{usage}'", _quote(" ".join(tokens)))
        if len(tokens) - 1 != n_args:
            self.fail(line, keyword, f"{_count(n_args, 'value')} after {keyword} ('{usage}')",
                      str(len(tokens) - 1))
        self.header_lines[keyword] = line
        return line, tokens[1:]

    # -- header -------------------------------------------------------------------------
    def name(self) -> str:
        while True:
            text = self.lines.next("name")
            if text is None:
                self.fail(self.lines.eof_line, "name", "a track name", "end of file")
            content, comment, _ = text.partition("#")
            if content.strip():
                self.header_lines["name"] = self.lines.lineno
                return content.strip()
            if not comment:
                self.fail(self.lines.lineno, "name", "a non-empty track name", "an empty line")

    def closed(self) -> tuple[bool, tuple[int, list[str]] | None]:
        """Item 2; also returns the upVector item when line 2 was left out."""
        expected = "'closed' or an empty line"
        while True:
            text = self.lines.next("closed")
            if text is None:
                self.fail(self.lines.eof_line, "closed", expected, "end of file")
            content, comment, _ = text.partition("#")
            tokens = content.split()
            if not tokens:
                if comment:
                    continue  # a comment-only line is no item
                return False, None
            if tokens == ["closed"]:
                return True, None
            if tokens[0] == "upVector":  # lenient: an open track whose line 2 is missing
                return False, (self.lines.lineno, tokens)
            self.fail(self.lines.lineno, "closed", expected, _quote(content.strip()))

    # -- segments -----------------------------------------------------------------------
    def segment(self, line: int, tokens: list[str], previous: list[Segment]) -> Segment:
        if tokens[0] != "seg":
            self.fail(line, "seg", "'seg bezier' (or the end of the file)",
                      _quote(" ".join(tokens)))
        if len(tokens) != 2:
            self.fail(line, "segment type", "one type after 'seg' ('seg bezier')",
                      _count(len(tokens) - 1, "word"))
        if tokens[1] != "bezier":
            self.fail(line, "segment type", "'bezier' (the only type supported)",
                      _quote(tokens[1]))

        p_line, toks = self.require("points", _POINTS_EXPECTED)
        if len(toks) != 13:
            self.fail(p_line, "points", _POINTS_EXPECTED, _count(len(toks), "value"))
        values = []
        for i, tok in enumerate(toks):
            field = _POINT_FIELDS[i // 3] if i < 12 else "roll"
            what = f" for {field} {'xyz'[i % 3]}" if i < 12 else " for roll (degrees)"
            value = self.number(tok, p_line, field, what)
            if i < 12 and abs(value) > MAX_COORDINATE_M:
                self.fail(p_line, field, f"a coordinate within +-{MAX_COORDINATE_M:g} m{what}",
                          _quote(tok))
            values.append(value)
        start, aux_start, end, aux_end = (tuple(values[i:i + 3]) for i in (0, 3, 6, 9))
        roll = values[12]
        lines = {"points": p_line}
        try:
            # The model's rules for this line now, so that they come before those of later
            # lines; a geometry-only Segment is built where a rule can fail (it is cheap to
            # see where: every number here is finite, so only a degenerate curve, a broken
            # chain or, for the first segment, the up vector can be wrong).
            if not previous or start == aux_start == aux_end == end:
                geometry = Segment(start, aux_start, aux_end, end, roll)
                if not previous:  # the up vector against the first tangent
                    Track(segments=(geometry,), closed=False, **self.header)
            elif math.dist(previous[-1].end, start) > CHAIN_TOLERANCE_M:
                geometry = Segment(start, aux_start, aux_end, end, roll)
                Track(segments=(*previous, geometry), closed=False, **self.header)
        except TrackError as err:
            self.from_track_error(err, None if err.segment is None else lines)

        b_line, toks = self.require("behavior", "'DRAW BEHAVIOR [PARAMETERS]'")
        lines["behavior"] = b_line
        if len(toks) < 2:
            self.fail(b_line, "behavior", "'DRAW BEHAVIOR [PARAMETERS]'", _quote(toks[0]))
        draw, kind, raw = toks[0], toks[1], toks[2:]
        try:
            names = BEHAVIOR_PARAMS.get(kind)
            if names is None:
                Behavior(kind)  # raises: unknown behaviour, with the list of kinds
                raise TrackError("unknown behaviour", field="behavior", found=_quote(kind))
            if len(raw) != len(names):
                Behavior.from_params(kind, raw)  # raises: wrong parameter count
                raise TrackError("wrong parameter count", field="behavior parameters",
                                 expected=str(len(names)), found=str(len(raw)))
            params = [self.number(tok, b_line, name, f" for {name}")
                      for tok, name in zip(raw, names)]
            behavior = Behavior.from_params(kind, params)
        except TrackError as err:
            self.from_track_error(err, lines)

        s_line, toks = self.require("support", "'support none' or 'support T'")
        lines["support"] = s_line
        if toks[0] != "support" or len(toks) != 2:
            self.fail(s_line, "support", "'support none' or 'support T'",
                      _quote(" ".join(toks)))
        support = None if toks[1] == "none" else \
            self.number(toks[1], s_line, "support", " (t in [0, 1]) or 'none'")
        try:
            seg = Segment(start, aux_start, aux_end, end, roll, draw, behavior, support)
        except TrackError as err:
            self.from_track_error(err, lines)
        self.points_lines.append(p_line)
        self.behavior_lines.append(b_line)
        self.support_lines.append(s_line)
        return seg

    def track(self) -> Track:
        name = self.name()
        closed, pending = self.closed()
        _, up = self.keyword_line("upVector", "upVector X Y Z", 3, pending)
        up_line = self.header_lines["upVector"]
        up_vector = tuple(self.number(t, up_line, "upVector", f" for upVector {'xyz'[i]}")
                          for i, t in enumerate(up))
        _, pos = self.keyword_line("initialTrainPosition", "initialTrainPosition D", 1)
        position = self.number(pos[0], self.header_lines["initialTrainPosition"],
                               "initialTrainPosition", " (metres)")
        _, style = self.keyword_line("rollerCoasterStyle", "rollerCoasterStyle NAME", 1)
        self.header = header = dict(name=name, up_vector=up_vector,
                                    initial_train_position=position, style=style[0])

        try:  # the header's own rules now, before any segment is read
            Track(segments=(_probe_segment(up_vector),), closed=False, **header)
        except TrackError as err:
            self.from_track_error(err)

        found = self.item("seg")
        header["roll_interpolation"] = "linear"
        if found is not None and found[1][0] == "rollInterpolation":
            usage = "rollInterpolation linear|smooth"
            line, (mode,) = self.keyword_line("rollInterpolation", usage, 1, found)
            if mode not in ROLL_INTERPOLATIONS:
                self.fail(line, "rollInterpolation", "'linear' or 'smooth'", _quote(mode))
            header["roll_interpolation"] = mode
            found = self.item("seg")
        segments: list[Segment] = []
        while found is not None:
            line, tokens = found
            if len(segments) >= MAX_SEGMENTS:
                self.fail(line, "segments", f"at most {MAX_SEGMENTS} segments", "more")
            seg = self.segment(line, tokens, segments)
            segments.append(seg)
            found = self.item("seg")
        if not segments:
            self.fail(self.lines.eof_line, "seg", "at least one segment ('seg bezier')",
                      "end of file")
        self.header_lines["segments"] = self.lines.eof_line
        try:
            return Track(segments=tuple(segments), closed=closed, **header)
        except TrackError as err:
            self.from_track_error(err)


def _probe_segment(up: tuple[float, float, float]) -> Segment:
    """A straight unit segment perpendicular to ``up`` (along x when ``up`` is about zero).

    Building a one-segment :class:`Track` with it checks the header against the model's rules
    before the first real segment has been read.
    """
    norm = math.sqrt(sum(c * c for c in up))
    direction = (1.0, 0.0, 0.0)
    if norm > 0.0 and math.isfinite(norm):
        u = [c / norm for c in up]
        axis = [0.0, 0.0, 0.0]
        axis[min(range(3), key=lambda i: abs(u[i]))] = 1.0
        d = (u[1] * axis[2] - u[2] * axis[1], u[2] * axis[0] - u[0] * axis[2],
             u[0] * axis[1] - u[1] * axis[0])
        length = math.sqrt(sum(c * c for c in d))
        if length > 0.0:
            direction = tuple(c / length for c in d)
    return Segment((0.0, 0.0, 0.0), tuple(c / 3 for c in direction),
                   tuple(2 * c / 3 for c in direction), direction)


# -- public API ---------------------------------------------------------------------------
def read_track_stream(stream: BinaryIO, filename: str = "<stream>") -> Track:
    """Parse a track from a binary file-like object, one ``readline(limit)`` at a time.

    Parameters
    ----------
    stream : binary file-like
        Anything with ``readline(limit)`` returning bytes (``str`` is accepted too). Reading
        stops at the end of the input or at the first error.
    filename : str
        Name used in error messages.

    Returns
    -------
    Track
        The validated track.

    Raises
    ------
    TrackFormatError
        On the first problem, with file, line, field, expected and found.
    """
    return _Parser(_LineReader(stream, str(filename))).track()


def read_track(path: str | os.PathLike) -> Track:
    """Read a ``.coaster`` track file.

    Parameters
    ----------
    path : str or path-like
        The file; it is streamed, never read whole.

    Returns
    -------
    Track

    Raises
    ------
    TrackFormatError
        When the content is malformed (``OSError`` when the file cannot be opened).
    """
    with open(path, "rb") as stream:
        return read_track_stream(stream, os.fspath(path))


class _IterableStream:
    """``readline(limit)`` over an iterable of lines (``str`` or ``bytes``)."""

    def __init__(self, lines: Iterable[str | bytes]) -> None:
        self._lines: Iterator[str | bytes] = iter(lines)
        self._buffer = b""

    def readline(self, limit: int = -1) -> bytes:
        while b"\n" not in self._buffer and (limit < 0 or len(self._buffer) < limit):
            try:
                piece = next(self._lines)
            except StopIteration:
                break
            if isinstance(piece, str):
                piece = piece.encode("utf-8", "surrogatepass")
            piece = bytes(piece)
            self._buffer += piece if piece.endswith(b"\n") else piece + b"\n"
        cut = self._buffer.find(b"\n") + 1 or len(self._buffer)
        if limit >= 0:
            cut = min(cut, limit)
        line, self._buffer = self._buffer[:cut], self._buffer[cut:]
        return line


def parse_track(source: str | bytes | Iterable[str | bytes],
                filename: str = "<string>") -> Track:
    """Parse a track from its text.

    Parameters
    ----------
    source : str, bytes or iterable of lines
        The whole text (``str`` or UTF-8 ``bytes``), or lines (``str`` or ``bytes``, with or
        without their line terminators), or a binary file-like object.
    filename : str
        Name used in error messages.

    Returns
    -------
    Track

    Raises
    ------
    TrackFormatError
        On the first problem.
    """
    if isinstance(source, str):
        stream = io.BytesIO(source.encode("utf-8", "surrogatepass"))
    elif isinstance(source, (bytes, bytearray, memoryview)):
        stream = io.BytesIO(bytes(source))
    elif hasattr(source, "readline"):
        stream = source
    else:
        stream = _IterableStream(source)
    return read_track_stream(stream, filename)


def _number_text(value: float) -> str:
    """Canonical number: integers without a fraction (``-0.0`` is ``0``), others shortest."""
    value = float(value)
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _numbers_text(values: Iterable[float]) -> str:
    return " ".join(_number_text(v) for v in values)


def format_track(track: Track) -> str:
    """The canonical text of a track.

    The header is written exactly as the grammar (line 2 ``closed`` or empty), one blank line
    precedes each ``seg bezier``, there are no comments, lines end in ``"\\n"`` and the text
    ends with one. Parsing the result gives a track equal to ``track``; formatting that again
    gives the same text.

    Parameters
    ----------
    track : Track

    Returns
    -------
    str
    """
    out = [track.name, "closed" if track.closed else "",
           "upVector " + _numbers_text(track.up_vector),
           "initialTrainPosition " + _number_text(track.initial_train_position),
           "rollerCoasterStyle " + track.style]
    if track.roll_interpolation != "linear":  # thesis files keep their five header lines
        out.append("rollInterpolation " + track.roll_interpolation)
    for seg in track.segments:
        behavior = seg.behavior
        out += ["", "seg bezier",
                _numbers_text((*seg.start, *seg.aux_start, *seg.end, *seg.aux_end,
                               seg.roll_deg)),
                " ".join((seg.draw, behavior.kind, *map(_number_text, behavior.params))),
                "support " + ("none" if seg.support is None else _number_text(seg.support))]
    out.append("")
    return "\n".join(out)


def write_track(track: Track, path: str | os.PathLike) -> None:
    """Write ``track`` to ``path`` in the canonical format, atomically.

    Parameters
    ----------
    track : Track
    path : str or path-like
        Created or replaced; on any failure an existing file keeps its old content.
    """
    atomic_write_text(path, format_track(track))
