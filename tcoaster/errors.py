"""One exception family for everything tcoaster reports to a user.

The CLI catches :class:`TcoasterError`, prints ``str(error)`` as one line on stderr and exits 2.
"""
from __future__ import annotations


class TcoasterError(Exception):
    """Base class of every error tcoaster raises on purpose (bad input, bad options)."""


class TrackError(TcoasterError):
    """A track that breaks a structural rule (built in Python, not read from a file).

    Parameters
    ----------
    message : str
        What is wrong, in words.
    segment : int or None
        0-based index of the offending segment, when one is to blame.
    field : str
        Name of the offending field (``"start"``, ``"roll"``, ``"support"``, ...).
    expected, found : str
        What the rule wants and what the track has.
    """

    def __init__(self, message: str, *, segment: int | None = None, field: str = "",
                 expected: str = "", found: str = "") -> None:
        super().__init__(message)
        self.segment = segment
        self.field = field
        self.expected = expected
        self.found = found


class TrackFormatError(TcoasterError):
    """A malformed track file.

    The message always reads ``FILE:LINE: FIELD: expected EXPECTED, found FOUND``.
    """

    def __init__(self, file: str, line: int, field: str, expected: str, found: str) -> None:
        self.file = str(file)
        self.line = int(line)
        self.field = field
        self.expected = expected
        self.found = found
        super().__init__(f"{self.file}:{self.line}: {field}: expected {expected}, found {found}")


class OptionError(TcoasterError):
    """A bad option or argument value given to the API or the CLI."""
