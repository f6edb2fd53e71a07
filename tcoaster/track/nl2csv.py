"""NoLimits 2 CSV interchange: NL2's "Export Track Spline" layout (``docs/interchange.md``).

The file is tab separated text with the quoted header :data:`HEADER` and one row per sample of
the centreline: ``No.`` (counting from 1), the position (m) and the unit vectors Front (the
tangent ``t``), Left (the binormal ``b = u x t``, the rider's left) and Up (``u``). Coordinates
are tcoaster's (right-handed, Y up, metres), unchanged.

* :func:`export_nl2csv` / :func:`format_nl2csv` sample a track with
  :func:`tcoaster.geometry.build_table` at a chosen spacing and write the rows.
* :func:`read_nl2csv` / :func:`parse_nl2csv` check a file and return :class:`Nl2Samples`
  (they also read NL2's variants: ``;`` or ``,`` separators, header names in any case and
  order, extra columns, no ``No.`` or ``Left`` columns, CRLF, a BOM, UTF-16);
  any problem is a :class:`~tcoaster.errors.TrackFormatError` naming file, line and field.
* :func:`import_nl2csv` / :func:`fit_samples` fit cubic Bézier segments to the samples within
  a tolerance and recover each segment's roll from the Up vectors (:mod:`tcoaster.track.nl2fit`).
"""
from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from ..errors import OptionError, TrackFormatError
from .model import MAX_COORDINATE_M, Track
from ..atomic import atomic_open

#: Column names of NL2's track spline export, in file order (written quoted).
HEADER: tuple[str, ...] = ("No.", "PosX", "PosY", "PosZ", "FrontX", "FrontY", "FrontZ",
                           "LeftX", "LeftY", "LeftZ", "UpX", "UpY", "UpZ")
#: The header line exactly as written.
HEADER_LINE = "\t".join(f'"{name}"' for name in HEADER)
#: Default sample spacing of an export (m).
DEFAULT_SPACING_M = 0.25
#: Smallest export spacing accepted (m).
MIN_SPACING_M = 1e-3
#: Frame vectors must have unit length and be mutually orthogonal to this tolerance.
FRAME_TOLERANCE = 1e-3
#: Fewest sample rows a file must hold.
MIN_ROWS = 4
#: Consecutive positions closer than this (m) are duplicates.
DUPLICATE_M = 1e-6
#: Decimals written for positions (m) and for the unit vectors.
POSITION_DECIMALS = 6
VECTOR_DECIMALS = 9


@dataclass(frozen=True, eq=False)
class Nl2Samples:
    """The rows of an NL2 track spline file, ``N`` samples along the track.

    Attributes
    ----------
    position : ndarray[N, 3]
        Centreline points (m).
    front, left, up : ndarray[N, 3]
        Unit tangent, binormal (rider's left) and up vector, as stored.
    lines : ndarray[N] int
        Line number in the file of each row (for messages).
    file : str
        File name used in messages.
    """

    position: np.ndarray
    front: np.ndarray
    left: np.ndarray
    up: np.ndarray
    lines: np.ndarray
    file: str = "<csv>"

    @property
    def n_rows(self) -> int:
        """Number of samples ``N``."""
        return int(self.position.shape[0])


# -- export -------------------------------------------------------------------------------
def _check_spacing(spacing: float) -> float:
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float, np.integer,
                                                             np.floating)) \
            or not (math.isfinite(spacing) and spacing >= MIN_SPACING_M):
        raise OptionError(f"--spacing: expected a sample spacing >= {MIN_SPACING_M} m, "
                          f"found {spacing!r}")
    return float(spacing)


def track_rows(track: Track, spacing: float = DEFAULT_SPACING_M) -> np.ndarray:
    """Samples of ``track`` as NL2 rows without the counter: ``[N, 12]`` float64.

    Columns: position (3), Front = tangent (3), Left = binormal (3), Up (3). The samples are
    those of :func:`~tcoaster.geometry.build_table` at spacing ``spacing`` (uniform, ``<=``
    the request, first row at the start and last row exactly at the end; for a closed track
    the last row repeats the first position).
    """
    from ..geometry.table import build_table

    table = build_table(track, ds=_check_spacing(spacing))
    n = int(table.n_samples[0])
    return np.concatenate([table.position[0, :n], table.tangent[0, :n], table.binormal[0, :n],
                           table.up[0, :n]], axis=1)


def _fixed(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    if float(text) == 0.0:  # no "-0.000000"
        text = f"{0.0:.{decimals}f}"
    return text


def format_nl2csv(track: Track, spacing: float = DEFAULT_SPACING_M) -> str:
    """The NL2 CSV text of ``track`` sampled every ``spacing`` m (lines end in ``"\\n"``)."""
    rows = track_rows(track, spacing)
    out = [HEADER_LINE]
    for i, row in enumerate(rows):
        fields = [str(i + 1)]
        fields += [_fixed(v, POSITION_DECIMALS) for v in row[:3]]
        fields += [_fixed(v, VECTOR_DECIMALS) for v in row[3:]]
        out.append("\t".join(fields))
    out.append("")
    return "\n".join(out)


def export_nl2csv(track: Track, path: str | os.PathLike,
                  spacing: float = DEFAULT_SPACING_M) -> int:
    """Write ``track`` as an NL2 track spline CSV, atomically; return the number of rows.

    Parameters
    ----------
    track : Track
    path : str or path-like
        Created or replaced; on any failure an existing file keeps its old content.
    spacing : float
        Sample spacing in metres (default :data:`DEFAULT_SPACING_M`).
    """
    text = format_nl2csv(track, spacing)
    with atomic_open(path, "w", newline="") as handle:
        handle.write(text)
    return text.count("\n") - 1


# -- reading ------------------------------------------------------------------------------
def _clean(field: str) -> str:
    return field.strip().strip('"').strip()


def _vector_check(name: str, vec: np.ndarray, lines: np.ndarray, file: str) -> None:
    norm = np.linalg.norm(vec, axis=1)
    bad = np.nonzero(np.abs(norm - 1.0) > FRAME_TOLERANCE)[0]
    if len(bad):
        i = int(bad[0])
        raise TrackFormatError(file, int(lines[i]), f"{name}X..{name}Z",
                               f"a unit vector (length within {FRAME_TOLERANCE:g} of 1)",
                               f"length {norm[i]:.6g}")


def _frame_checks(s: Nl2Samples) -> None:
    for name, vec in (("Front", s.front), ("Left", s.left), ("Up", s.up)):
        _vector_check(name, vec, s.lines, s.file)
    for (na, a), (nb, b) in ((("Front", s.front), ("Up", s.up)),
                             (("Front", s.front), ("Left", s.left)),
                             (("Left", s.left), ("Up", s.up))):
        dot = np.abs(np.sum(a * b, axis=1))
        bad = np.nonzero(dot > FRAME_TOLERANCE)[0]
        if len(bad):
            i = int(bad[0])
            raise TrackFormatError(s.file, int(s.lines[i]), f"{na}/{nb}",
                                   f"orthogonal vectors (|{na}.{nb}| <= {FRAME_TOLERANCE:g})",
                                   f"|{na}.{nb}| = {dot[i]:.6g}")
    err = np.linalg.norm(np.cross(s.up, s.front) - s.left, axis=1)
    bad = np.nonzero(err > 10 * FRAME_TOLERANCE)[0]
    if len(bad):
        i = int(bad[0])
        raise TrackFormatError(s.file, int(s.lines[i]), "LeftX..LeftZ",
                               "Left = Up x Front (a right-handed frame, Left to the rider's "
                               "left)", f"|Left - Up x Front| = {err[i]:.6g}")


def _geometry_checks(s: Nl2Samples) -> None:
    step = np.diff(s.position, axis=0)
    dist = np.linalg.norm(step, axis=1)
    dup = np.nonzero(dist < DUPLICATE_M)[0]
    if len(dup):
        i = int(dup[0]) + 1
        raise TrackFormatError(s.file, int(s.lines[i]), "PosX..PosZ",
                               f"a point at least {DUPLICATE_M:g} m from the previous row's",
                               f"a duplicate of line {int(s.lines[i - 1])} "
                               f"({dist[i - 1]:.3g} m away)")
    mean_front = s.front[1:] + s.front[:-1]
    cos = np.sum(step * mean_front, axis=1) / (dist * np.maximum(
        np.linalg.norm(mean_front, axis=1), 1e-300))
    back = np.nonzero(cos < 0.5)[0]
    if len(back):
        i = int(back[0]) + 1
        raise TrackFormatError(s.file, int(s.lines[i]), "FrontX..FrontZ",
                               "Front along the direction of travel (within 60 degrees of the "
                               "step from the previous row)",
                               f"{math.degrees(math.acos(max(-1.0, min(1.0, cos[i - 1])))):.1f} "
                               "degrees off")


#: Separators a file may use, in the order they are tried.
SEPARATORS: tuple[str, ...] = ("\t", ";", ",")


def _key(name: str) -> str:
    """A header name reduced for matching: no quotes, spaces, ``_``, ``-`` or ``.``, lower."""
    return "".join(c for c in _clean(name).lstrip("\ufeff").lower() if c not in ' _-."')


#: Reduced names of the counter column (optional).
_COUNTER_KEYS = ("no", "nr", "num", "number", "index", "#", "")
_WANTED = {_key(n): n for n in HEADER[1:]}


def _sniff(line: str) -> str:
    """The separator of a header line: the first of :data:`SEPARATORS` that splits it into
    fields naming every position and frame column."""
    for sep in SEPARATORS:
        keys = {_key(f) for f in next(csv.reader([line], delimiter=sep, quotechar='"'))}
        if all(k in keys for k in _WANTED if not k.startswith("left")):
            return sep
    return "\t"


def _columns(fields: list[str], file: str, line: int) -> tuple[dict[str, int], int | None]:
    """Column index of each wanted name (``LeftX..Z`` may be absent) and of the counter."""
    keys = [_key(f) for f in fields]
    where: dict[str, int] = {}
    for i, k in enumerate(keys):
        if k in _WANTED and _WANTED[k] not in where:
            where[_WANTED[k]] = i
    missing = [n for n in HEADER[1:] if n not in where and not n.startswith("Left")]
    left = [n for n in ("LeftX", "LeftY", "LeftZ") if n in where]
    if left and len(left) < 3:
        missing += [n for n in ("LeftX", "LeftY", "LeftZ") if n not in where]
    if missing:
        found = "missing " + ", ".join(missing) + " in columns " + \
            " ".join(_clean(f) for f in fields)
        raise TrackFormatError(file, line, "header", "the NL2 columns " + " ".join(HEADER),
                               found)
    counter = keys.index(_key("No.")) if _key("No.") in keys else None
    if counter is None and keys and keys[0] in _COUNTER_KEYS and keys[0] not in _WANTED:
        counter = 0
    return where, counter


def _number(text: str, sep: str) -> float:
    text = _clean(text)
    if sep != "," and "," in text and "." not in text:
        text = text.replace(",", ".")  # a decimal comma (files written with ';' or tabs)
    return float(text)


def parse_nl2csv(lines: Iterable[str], file: str = "<csv>") -> Nl2Samples:
    """Parse and check NL2 CSV text given as lines; see :func:`read_nl2csv`.

    The separator (tab, ``;`` or ``,``) is taken from the header line; header names are
    matched without regard to case, quotes, spaces, ``_`` and ``.`` and in any order; other
    columns are ignored; ``No.`` and ``LeftX..Z`` may be missing (Left is then ``Up x
    Front``).
    """
    lines = iter(lines)
    header_line = 0
    for raw in lines:
        header_line += 1
        if raw.strip().lstrip("\ufeff").strip():
            break
    else:
        raise TrackFormatError(file, 1, "header", "the NL2 columns " + " ".join(HEADER),
                               "an empty file")
    raw = raw.lstrip("\ufeff").rstrip("\r\n")
    sep = _sniff(raw)
    header = next(csv.reader([raw], delimiter=sep, quotechar='"'))
    while header and not header[-1].strip():
        header.pop()
    where, counter = _columns(header, file, header_line)
    need = max(list(where.values()) + ([counter] if counter is not None else [])) + 1
    order = ([("No.", counter)] if counter is not None else []) + \
        sorted(where.items(), key=lambda item: item[1])
    reader = csv.reader(lines, delimiter=sep, quotechar='"')
    rows: list[list[float]] = []
    row_lines: list[int] = []
    first_no = None
    for record in reader:
        fields = list(record)
        while fields and not fields[-1].strip():  # trailing separators
            fields.pop()
        if not fields:
            continue
        line = header_line + reader.line_num
        if len(fields) < need:
            name = next(n for n, i in order if i >= len(fields))
            raise TrackFormatError(file, line, name, f"{len(header)} fields separated by "
                                   f"{_SEP_NAMES[sep]}", f"{len(fields)}")
        if len(fields) > len(header):
            raise TrackFormatError(file, line, "row", f"{len(header)} fields separated by "
                                   f"{_SEP_NAMES[sep]}", f"{len(fields)}")
        values = {}
        for name, index in order:
            text = fields[index]
            try:
                value = _number(text, sep)
            except ValueError:
                raise TrackFormatError(file, line, name, "a number",
                                       repr(_clean(text))) from None
            if not math.isfinite(value):
                raise TrackFormatError(file, line, name, "a finite number", repr(_clean(text)))
            if name.startswith("Pos") and abs(value) > MAX_COORDINATE_M:
                raise TrackFormatError(file, line, name,
                                       f"a coordinate within +-{MAX_COORDINATE_M:g} m",
                                       repr(_clean(text)))
            if name[-1] in "XYZ" and not name.startswith("Pos") \
                    and abs(value) > 1.0 + FRAME_TOLERANCE:
                raise TrackFormatError(file, line, name,
                                       "a unit-vector component within +-1", repr(_clean(text)))
            values[name] = value
        if counter is not None:
            if first_no is None:
                first_no = values["No."] if values["No."] in (0.0, 1.0) else 1.0
            if values["No."] != first_no + len(rows):
                raise TrackFormatError(file, line, "No.", f"row number {first_no + len(rows):g}",
                                       _clean(fields[counter]))
        rows.append([values[n] if n in values else 0.0 for n in HEADER[1:]])
        row_lines.append(line)
    if len(rows) < MIN_ROWS:
        raise TrackFormatError(file, row_lines[-1] if row_lines else header_line, "rows",
                               f"at least {MIN_ROWS} sample rows", str(len(rows)))
    data = np.array(rows, dtype=np.float64)
    if "LeftX" not in where:
        data[:, 6:9] = np.cross(data[:, 9:12], data[:, 3:6])
    samples = Nl2Samples(position=data[:, 0:3], front=data[:, 3:6], left=data[:, 6:9],
                         up=data[:, 9:12], lines=np.array(row_lines), file=str(file))
    _frame_checks(samples)
    _geometry_checks(samples)
    return samples


_SEP_NAMES = {"\t": "tabs", ";": "semicolons", ",": "commas"}


def read_nl2csv(path: str | os.PathLike) -> Nl2Samples:
    """Read and check an NL2 track spline CSV (UTF-8, or UTF-16 with a byte-order mark; the
    layout variants of :func:`parse_nl2csv`).

    Raises
    ------
    TrackFormatError
        Wrong or missing header columns, a row with missing fields, a non-numeric or non-finite
        value, a row counter out of order, fewer than :data:`MIN_ROWS` rows, a frame vector that
        is not unit length or not orthogonal to the others (:data:`FRAME_TOLERANCE`), a
        left-handed frame, a duplicate consecutive point or a Front vector pointing backwards.
    """
    name = os.fspath(path)
    raw = Path(path).read_bytes()
    encoding = "utf-16" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "utf-8-sig"
    try:
        text = raw.decode(encoding)
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise TrackFormatError(name, line, "text", "UTF-8 (or UTF-16 with a BOM) text",
                               f"byte 0x{raw[err.start]:02x}") from None
    return parse_nl2csv(io.StringIO(text, newline=None), name)


def fit_samples(samples: Nl2Samples, **kwargs):
    """Fit a track to samples; see :func:`tcoaster.track.nl2fit.fit_samples`."""
    from .nl2fit import fit_samples as _fit

    return _fit(samples, **kwargs)


def import_nl2csv(path: str | os.PathLike, *, tolerance: float = 0.01,
                  angle_tolerance_deg: float = 0.1, name: str | None = None,
                  style: str = "default", closed: bool | None = None, mode: str = "auto",
                  knot_spacing: float | None = None) -> Track:
    """Read an NL2 track spline CSV and fit a :class:`~tcoaster.track.Track` to it.

    Parameters
    ----------
    path : str or path-like
    tolerance : float
        Largest distance (m) from a sample to the fitted curve (default 1 cm).
    angle_tolerance_deg : float
        Largest angle (degrees) between a sample's Front and the fitted tangent, and between
        its Up and the rebuilt up vector.
    name : str, optional
        Track name; default the file name without its extension.
    style : str
        Coaster style of the new track.
    closed : bool, optional
        Force a circuit (True) or an open track (False); default: detect (see
        :func:`tcoaster.track.nl2fit.detect_closed`).
    mode : {"auto", "exact", "noisy"}
        Fit the rows as exact data or as noisy measurements; ``auto`` decides by their
        estimated scatter (:func:`tcoaster.track.nl2fit.fit_samples`).
    knot_spacing : float, optional
        Key-point spacing (m) of a noisy fit (default 1 m).
    """
    samples = read_nl2csv(path)
    if name is None:
        name = default_name(path)
    return fit_samples(samples, tolerance=tolerance, angle_tolerance_deg=angle_tolerance_deg,
                       name=name, style=style, closed=closed, mode=mode,
                       knot_spacing=knot_spacing).track


def default_name(path: str | os.PathLike) -> str:
    """A track name from a file name: the stem, without characters a name cannot hold."""
    stem = Path(path).name
    for suffix in (".csv", ".txt"):
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    stem = "".join(c for c in stem if c.isprintable() and c != "#").strip()
    return stem or "imported"
