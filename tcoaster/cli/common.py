"""What every subcommand shares: exit codes, the ``--arch`` option, loading a TRACK, the one
``runtime.init`` call, and argparse types for numbers."""
from __future__ import annotations

import argparse
import math

EXIT_OK, EXIT_FINDINGS, EXIT_ERROR = 0, 1, 2


def add_arch(p: argparse.ArgumentParser) -> None:
    """Add the shared ``--arch cpu|gpu`` option to a subparser."""
    p.add_argument("--arch", choices=["cpu", "gpu"], default="cpu",
                   help="where Taichi kernels run (default cpu; gpu falls back to cpu with a "
                        "warning when no GPU is present)")


def load_track(path_or_name: str):
    """Read TRACK: a ``.coaster`` path, or a bundled track's name when no such file exists."""
    from ..resources import resolve_track
    from ..track.coaster import read_track

    return read_track(resolve_track(path_or_name))


def init_runtime(args) -> None:
    """Initialize Taichi on ``args.arch`` (after the inputs were read and checked)."""
    from .. import runtime

    runtime.init(getattr(args, "arch", "cpu") or "cpu")


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, found {text!r}")
    return value


def non_negative(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, found {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, found {text!r}")
    return value


def _json_safe(value):
    """``value`` with every non-finite float (NaN, +-inf) as None, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # NumPy scalars
        return _json_safe(value.item())
    return value


def print_json(obj) -> None:
    """Print ``obj`` as one line of strictly valid JSON: a quantity that is not a finite
    number (NaN, infinite) is ``null``, never ``NaN`` or ``Infinity``."""
    import json

    print(json.dumps(_json_safe(obj), allow_nan=False))


def quote_path(path) -> str:
    """A path for a one-line message: as typed, or quoted (``repr``) when it holds a newline or
    another control character."""
    text = str(path)
    if any(ord(c) < 32 or ord(c) == 127 for c in text):
        return repr(text)
    return text


def os_error_text(err: OSError) -> str:
    """``PATH: reason`` for an ``OSError``, naming the user's path on one line."""
    reason = err.strerror or " ".join(str(err).split()) or type(err).__name__
    if err.filename is None:
        return reason
    return f"{quote_path(err.filename)}: {reason}"


#: Arguments that name files a command reads, and the option that names each.
INPUT_ARGS = {"track": "TRACK", "csv": "CSV", "spec": "SPEC", "style": "--style",
              "camera_path": "--camera-path"}
#: Arguments that name files a command writes, and the option that names each.
OUTPUT_ARGS = {"output": "-o", "trace": "--trace", "log": "--log", "plot": "--plot",
               "report": "--report", "schematic": "--schematic",
               "dump_cameras": "--dump-cameras"}


def _input_files(args) -> list[tuple[str, str]]:
    import os

    found = []
    for name, option in INPUT_ARGS.items():
        value = getattr(args, name, None)
        if not isinstance(value, str) or not value:
            continue
        if name == "track" and not os.path.exists(value):
            from ..resources import bundled_tracks

            bundled = bundled_tracks().get(value.removesuffix(".coaster"))
            if bundled is not None:
                found.append((option, str(bundled)))
            continue
        if os.path.isfile(value):
            found.append((option, value))
    return found


def _same(a: str, b: str) -> bool:
    import os

    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(args) -> None:
    """Refuse, before any work, an output that would overwrite an input of the same command
    (``simulate T --trace T``, ``export T -o T``, ``import a.csv -o a.csv``) or that two
    outputs name the same file. ``--in-place``, where a command has it, is the explicit way to
    replace the input.

    Raises
    ------
    OptionError
        Naming both options and the file.
    """
    from ..errors import OptionError

    outputs = [(option, value) for name, option in OUTPUT_ARGS.items()
               if isinstance(value := getattr(args, name, None), str) and value and value != "-"]
    if not outputs:
        return
    in_place = bool(getattr(args, "in_place", False))
    inputs = _input_files(args)
    for out_option, out in outputs:
        for in_option, path in inputs:
            if not in_place and _same(out, path):
                raise OptionError(f"{out_option} {quote_path(out)} is the input {in_option} "
                                  f"{quote_path(path)}: refusing to overwrite it (write to "
                                  "another file)")
    for i, (option_a, a) in enumerate(outputs):
        for option_b, b in outputs[i + 1:]:
            if _same(a, b):
                raise OptionError(f"{option_a} and {option_b} name the same file "
                                  f"{quote_path(a)}")
