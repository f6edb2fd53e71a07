"""Fuzz campaign: mutated track files through the reader and the CLI, bad options, odd paths.

Run the full campaign (the acceptance bar of docs/cli.md, "Hostile input"):

    python benchmarks/fuzz.py --files 10000 --cli 300 --nl2 600 --specs 2000 --seed 1

and a small seeded sample runs in the tests (tests/test_fuzz.py). Every mutated file goes
through ``parse_track``; a file may be rejected only with a ``TrackFormatError`` (file, line,
field), and an accepted one must hold only finite numbers inside the documented ranges. A
subset goes through ``tcoaster info --json``, ``validate --json`` and ``simulate --json``
in this process; each must exit 0, 1 (validate findings) or 2 (bad input) -- never 3 (an
internal error) -- print at most one line on stderr, print strictly valid JSON (no NaN or
Infinity) when it prints any, and let no NumPy ``RuntimeWarning`` through. The option and
path cases run the same checks on fixed command lines.

Two more inputs of the tool get the same treatment. ``--nl2``: mutated NoLimits 2 CSV exports
(rows deleted, duplicated, reordered or cut; fields emptied, swapped for extreme or malformed
numbers, dropped or added; header names, separators and decimal commas changed; zero and
scaled vectors; stray characters) through ``tcoaster import``: exit 0 with a track of finite
numbers in range, or exit 2 with one line naming the CSV. ``--specs``: mutated
``tcoaster optimize`` SPEC files (any value replaced by NaN, infinities, wrong types, nested
tables, huge or negative numbers) through :func:`tcoaster.optimize.load_spec`: a spec that
loads holds only finite numbers, one that does not raises a one-line ``OptionError`` starting
with the spec's path.

The script prints one line per failure and a summary; the exit status is the number of
failures (0: clean).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import random
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEEDS = ["straight", "default", "loop", "shuttle"]
EXTREME = ["1e308", "-1e308", "1e155", "1e-400", "1e-200", "nan", "inf", "-inf", "1e999",
           "0", "-0", "100000.5", "-100000", "1e5", "3600", "3601", "1e7", "1e9", "0x10",
           "1_0", "1,5", "", "+", ".", "-.e1", "1e", "٣", "9" * 400, "2.2250738585072014e-308",
           "5e-324", "1e-9", "1e-12", "0.0001"]
WORDS = ["seg", "bezier", "support", "none", "track", "lift", "brake", "boost", "station",
         "shuttle_station", "closed", "upVector", "initialTrainPosition", "rollerCoasterStyle",
         "rollInterpolation", "smooth", "linear", "#", "\t", "\ufeff", "\x00", "\r", "é"]


def seed_texts() -> dict[str, str]:
    """The bundled tracks' texts, the mutation seeds."""
    return {name: (ROOT / "tracks" / f"{name}.coaster").read_text() for name in SEEDS}


def _mutate_tokens(rng: random.Random, lines: list[str]) -> None:
    i = rng.randrange(len(lines))
    tokens = lines[i].split()
    if not tokens:
        lines[i] = rng.choice(WORDS)
        return
    j = rng.randrange(len(tokens))
    roll = rng.random()
    if roll < 0.55:
        tokens[j] = rng.choice(EXTREME)
    elif roll < 0.7:
        try:
            tokens[j] = repr(float(tokens[j]) * rng.choice([1e-200, 1e-6, -1, 1e3, 1e150]))
        except ValueError:
            tokens[j] = rng.choice(WORDS)
    elif roll < 0.8:
        del tokens[j]
    elif roll < 0.9:
        tokens.insert(j, rng.choice(EXTREME + WORDS))
    else:
        tokens[j] = rng.choice(WORDS)
    lines[i] = " ".join(tokens)


def _mutate_lines(rng: random.Random, lines: list[str]) -> None:
    i = rng.randrange(len(lines))
    roll = rng.random()
    if roll < 0.3:
        del lines[i]
    elif roll < 0.55:
        lines.insert(i, lines[rng.randrange(len(lines))])
    elif roll < 0.75:
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif roll < 0.85:
        lines.insert(i, "#" + "x" * rng.choice([10, 1000, 70_000]))
    else:
        lines[i] = lines[i] + " " + rng.choice(EXTREME + WORDS)


def _near_copies(rng: random.Random, lines: list[str]) -> None:
    """Shrink or blow up one points line: tiny or huge but well-formed segments."""
    idx = [i for i, line in enumerate(lines) if len(line.split()) == 13]
    if not idx:
        return
    i = rng.choice(idx)
    try:
        values = [float(v) for v in lines[i].split()]
    except ValueError:
        return
    scale = rng.choice([1e-200, 1e-12, 1e-4, 1e4, 1e150, 1e300])
    k = rng.randrange(13)
    values[k] *= scale
    lines[i] = " ".join(repr(v) for v in values)


def mutate(rng: random.Random, text: str) -> bytes:
    """One mutated track file (bytes: some mutations are not UTF-8)."""
    lines = text.split("\n")
    for _ in range(rng.choice([1, 1, 1, 2, 3, 5])):
        roll = rng.random()
        if roll < 0.5:
            _mutate_tokens(rng, lines)
        elif roll < 0.75:
            _mutate_lines(rng, lines)
        else:
            _near_copies(rng, lines)
    data = "\n".join(lines).encode("utf-8", "surrogatepass")
    roll = rng.random()
    if roll < 0.05:
        data = data[: rng.randrange(len(data) + 1)]
    elif roll < 0.1:
        pos = rng.randrange(len(data) + 1)
        data = data[:pos] + bytes(rng.randrange(256) for _ in range(rng.randint(1, 8))) + data[pos:]
    elif roll < 0.15:
        data = data.replace(b"\n", b"\r\n")
    elif roll < 0.18:
        data = b"\xef\xbb\xbf" + data
    return data


@dataclass
class Report:
    """Counts and failures of one campaign."""

    files: int = 0
    accepted: int = 0
    cli_runs: int = 0
    nl2: int = 0
    nl2_accepted: int = 0
    specs: int = 0
    specs_accepted: int = 0
    failures: list[str] = field(default_factory=list)
    last_stderr: str = ""  # what the last run_cli printed on stderr

    def fail(self, what: str) -> None:
        self.failures.append(" ".join(what.split())[:400])


def _check_accepted(track, report: Report, label: str) -> None:
    from tcoaster.track.model import MAX_COORDINATE_M

    for i, seg in enumerate(track.segments):
        for p in (seg.start, seg.aux_start, seg.aux_end, seg.end):
            if not all(math.isfinite(c) and abs(c) <= MAX_COORDINATE_M for c in p):
                report.fail(f"{label}: accepted segment {i} with point {p}")
        if not math.isfinite(seg.roll_deg):
            report.fail(f"{label}: accepted roll {seg.roll_deg}")


def _load_or_refuse(load, refusal: type, prefix: str, report: Report, label: str):
    """``load()``, or None when it refuses as it must: with a one-line ``refusal`` whose text
    starts with ``prefix`` (the input's name); anything else is a failure of ``label``."""
    try:
        return load()
    except refusal as err:
        if "\n" in str(err) or not str(err).startswith(prefix):
            report.fail(f"{label}: malformed message {str(err)!r}")
    except Exception as err:  # noqa: BLE001  (what the campaign looks for)
        report.fail(f"{label}: {type(err).__name__}: {err}")
    return None


def fuzz_reader(rng: random.Random, n: int, report: Report) -> list[bytes]:
    """Mutate ``n`` files through ``parse_track``; return the accepted ones."""
    from tcoaster.errors import TrackFormatError
    from tcoaster.track.coaster import read_track_stream

    seeds = list(seed_texts().values())
    accepted = []
    for k in range(n):
        data = mutate(rng, rng.choice(seeds))
        report.files += 1
        track = _load_or_refuse(lambda: read_track_stream(io.BytesIO(data), f"fuzz{k}.coaster"),
                                TrackFormatError, f"fuzz{k}.coaster:", report, f"reader fuzz{k}")
        if track is None:
            continue
        report.accepted += 1
        _check_accepted(track, report, f"reader fuzz{k}")
        accepted.append(data)
    return accepted


def _strict_json(text: str) -> None:
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    json.loads(text, parse_constant=refuse)


def run_cli(argv: list[str], report: Report, label: str, *, codes=(0, 1, 2)) -> int:
    """Run ``tcoaster ARGV`` in this process and check the output contract."""
    from tcoaster.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    report.cli_runs += 1
    with warnings.catch_warnings(record=True) as caught, \
            contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        warnings.simplefilter("always")
        code = main(argv)
    stderr = err.getvalue()
    report.last_stderr = stderr
    lines = [line for line in stderr.replace("\r", "\n").split("\n") if line.strip()
             and not line.lstrip().startswith(("sweep:", "simulate:", "optimize:", "render:"))]
    if code not in codes:
        report.fail(f"{label}: exit {code}: {stderr.strip()[-300:]}")
    if code == 2 and len(lines) != 1:
        report.fail(f"{label}: exit 2 with {len(lines)} stderr lines: {stderr[-300:]!r}")
    if code == 3 or "Traceback" in stderr:
        report.fail(f"{label}: internal error: {stderr.strip()[-300:]}")
    if "--json" in argv and out.getvalue().strip():
        try:
            _strict_json(out.getvalue())
        except ValueError as e:
            report.fail(f"{label}: invalid JSON ({e}): {out.getvalue()[:200]!r}")
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            report.fail(f"{label}: RuntimeWarning reached the user: {w.message}")
    return code


def fuzz_cli(rng: random.Random, files: list[bytes], n: int, report: Report,
             directory: Path) -> None:
    """``info``/``validate``/``simulate`` on ``n`` mutated files (accepted and rejected)."""
    seeds = list(seed_texts().values())
    pool = list(files)
    for k in range(n):
        data = rng.choice(pool) if pool and rng.random() < 0.7 else mutate(rng, rng.choice(seeds))
        path = directory / f"cli{k}.coaster"
        path.write_bytes(data)
        command = ["info", "validate", "simulate"][k % 3]
        argv = [command, str(path), "--json"]
        if command == "simulate":
            argv += ["--duration", "20"]
        run_cli(argv, report, f"cli{k} ({command})")


def option_cases(directory: Path) -> list[list[str]]:
    """Fixed bad or extreme command lines (issue: bounded options, sizes checked first)."""
    out = str(directory / "o.csv")
    return [
        ["simulate", "default", "--cars", "nan"], ["simulate", "default", "--dt", "abc"],
        ["simulate", "default", "--dt", ""], ["simulate", "default", "--dt", "1e-300"],
        ["simulate", "default", "--duration", "1e308"],
        ["simulate", "default", "--trace-every", "1e308", "--trace", out],
        ["simulate", "default", "--trace-every", "3e6", "--trace", out],
        ["simulate", "default", "--initial-speed", "1e308", "--json"],
        ["simulate", "straight", "--initial-speed", "1e9", "--json"],
        ["simulate", "default", "--car-mass", "-1"], ["simulate", "default", "--cars", "1e9"],
        ["sweep", "default", "--vary", "car-mass=300:900:10000000000", "-o", out],
        ["sweep", "default", "--random", "10", "--seed", "-1", "--vary", "car-mass=300:900",
         "-o", out],
        ["info", "nosuchtrack"], ["info", str(directory)], ["info", "default", "--json"],
        ["validate", str(directory / "missing.coaster")],
        ["export", "default", "-o", str(directory / "nodir" / "x.csv")],
        ["export", "default", "-o", str(directory / ("n" * 300))],
        ["export", "default", "-o", str(directory / "a\nb" / "x.csv")],
    ]


# -- NoLimits 2 CSV imports -------------------------------------------------------------------
NL2_VALUES = ["nan", "inf", "-inf", "1e308", "-1e308", "", "1e-320", "0", "-0", "abc", "1,5",
              "0x10", "1e400", "  ", "+", "1.#INF", "٣", "100001", "1.01", "-1.0000001"]


def nl2_seed() -> list[str]:
    """The bundled ``default`` exported as NL2 writes it, every 2 m: the mutation seed."""
    from tcoaster.track.coaster import read_track
    from tcoaster.track.nl2csv import format_nl2csv

    return format_nl2csv(read_track(ROOT / "tracks" / "default.coaster"), 2.0).splitlines()


def _mutate_row(rng: random.Random, lines: list[str], i: int) -> None:
    fields = lines[i].split("\t")
    roll = rng.random()
    if roll < 0.45:
        fields[rng.randrange(len(fields))] = rng.choice(NL2_VALUES)
    elif roll < 0.6 and len(fields) > 1:
        del fields[rng.randrange(len(fields))]
    elif roll < 0.7:
        fields.append("1.0")
    elif roll < 0.8 and len(fields) >= 13:  # a zero Front, Left or Up vector
        k = rng.choice([4, 7, 10])
        fields[k:k + 3] = ["0", "0", "0"]
    elif roll < 0.9 and len(fields) >= 4:  # a position scaled far away, flipped or zeroed
        with contextlib.suppress(ValueError):
            fields[1] = repr(float(fields[1]) * rng.choice([1e3, 1e6, -1.0, 0.0]))
    else:
        pos = rng.randrange(len(lines[i]) + 1)
        lines[i] = lines[i][:pos] + chr(rng.randrange(1, 0x300)) + lines[i][pos:]
        return
    lines[i] = "\t".join(fields)


def mutate_nl2(rng: random.Random, seed: list[str]) -> bytes:
    """One mutated NL2 CSV file."""
    lines = list(seed)
    for _ in range(rng.choice([1, 1, 2, 3])):
        i = rng.randrange(1, len(lines)) if len(lines) > 1 else 0
        roll = rng.random()
        if roll < 0.4:
            _mutate_row(rng, lines, i)
        elif roll < 0.5 and len(lines) > 2:
            del lines[i]
        elif roll < 0.55:
            lines.insert(i, lines[i])
        elif roll < 0.6:
            lines = lines[:rng.randint(0, len(lines))]
        elif roll < 0.65:
            lines = lines[:1] + [lines[min(1, len(lines) - 1)]] * rng.randint(1, 50)
        elif roll < 0.7:
            lines = lines[:1] + lines[1:][::-1]
        elif roll < 0.8:
            lines[0] = lines[0].replace(rng.choice(["PosX", "UpY", "No.", "FrontZ"]),
                                        rng.choice(["PosY", "Pos X", "posx", "", "No"]))
        elif roll < 0.88:
            lines = [line.replace("\t", rng.choice([",", ";", " ", "\t "])) for line in lines]
        elif roll < 0.93:
            lines = [line.replace(".", ",").replace("\t", ";") for line in lines]
        else:
            lines.insert(i, rng.choice(["", "#", "\t", "1"]))
    data = "\n".join(lines).encode("utf-8", "surrogatepass")
    if rng.random() < 0.1:
        data = data.replace(b"\n", b"\r\n")
    if rng.random() < 0.05:
        data = b"\xef\xbb\xbf" + data
    return data


def fuzz_nl2(rng: random.Random, n: int, report: Report, directory: Path) -> None:
    """``tcoaster import`` on ``n`` mutated NL2 CSV files."""
    from tcoaster.track.coaster import read_track

    seed = nl2_seed()
    for k in range(n):
        path, out = directory / f"nl2_{k}.csv", directory / f"nl2_{k}.coaster"
        path.write_bytes(mutate_nl2(rng, seed))
        code = run_cli(["import", str(path), "-o", str(out), "-q"], report,
                       f"nl2_{k} (import)", codes=(0, 2))
        report.nl2 += 1
        if code == 0:
            report.nl2_accepted += 1
            _check_accepted(read_track(out), report, f"nl2_{k} (import)")
        elif out.exists():
            report.fail(f"nl2_{k} (import): exit {code} but {out.name} was written")
        elif code == 2 and path.name not in report.last_stderr:
            report.fail(f"nl2_{k} (import): the error does not name the CSV: "
                        f"{report.last_stderr.strip()[:300]!r}")


# -- optimize SPEC files ----------------------------------------------------------------------
SPEC_TEXT = """track = "default"
seed = 1
population = 8
generations = 2
sigma = 0.3
end_state = "completed"
[simulate]
initial_speed = 1.0
g_filter = 2.0
seat = [[0.5, 1.0]]
dt = 0.001
cars = 5
[[free]]
op = "move-key"
index = 31
axis = "y"
range = [-1.0, 1.0]
[[free]]
op = "move-aux"
index = 31
side = "out"
axis = "x"
range = [-1.0, 1.0]
[[free]]
op = "roll"
index = 41
range = [-5.0, 5.0]
[[goal]]
quantity = "min_g_vert"
segments = [30, 33]
target = 0.0
weight = 1.0
[[goal]]
quantity = "seat_max_abs_g_lat"
max = 1.0
"""
SPEC_VALUES = ["nan", "inf", "-inf", "-1", "0", "1e308", "true", '"x"', "[]", "[1]",
               "[[1, 2, 3]]", "{a = 1}", "1.5", "2147483648", "-0.0", "[nan, 1.0]",
               "[-inf, inf]", "[[nan, 1.0]]", "[[1e308, 1.0]]", '[["a", 1.0]]', "1979-05-27",
               "[5, 3]", "[0, 1e9]", '"completed"', '"roll"', '"element"', "99", "-5"]


def mutate_spec(rng: random.Random) -> str:
    """One mutated SPEC: values replaced, keys dropped, tables duplicated or renamed."""
    lines = SPEC_TEXT.splitlines()
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(lines))
        roll = rng.random()
        if roll < 0.7 and "=" in lines[i]:
            lines[i] = lines[i].split("=")[0] + "= " + rng.choice(SPEC_VALUES)
        elif roll < 0.8:
            del lines[i]
        elif roll < 0.9:
            lines.insert(i, lines[i])
        else:
            lines[i] = lines[i].replace("[[", "[").replace("]]", "]")
    return "\n".join(lines) + "\n"


def fuzz_specs(rng: random.Random, n: int, report: Report, directory: Path) -> None:
    """:func:`tcoaster.optimize.load_spec` on ``n`` mutated SPEC files."""
    from tcoaster.errors import TcoasterError
    from tcoaster.optimize import load_spec

    for k in range(n):
        path = directory / f"spec_{k}.toml"
        path.write_text(mutate_spec(rng), encoding="utf-8")
        report.specs += 1
        spec = _load_or_refuse(lambda: load_spec(path), TcoasterError, str(path), report,
                               f"spec_{k}")
        if spec is None:
            continue
        report.specs_accepted += 1
        numbers = [spec.sigma, spec.params.initial_speed, spec.params.dt,
                   *(g.weight for g in spec.goals),
                   *(x for g in spec.goals for x in (g.target, g.low, g.high) if x is not None),
                   *(x for v in spec.free for x in (v.low, v.high))]
        if not all(math.isfinite(x) for x in numbers):
            report.fail(f"spec_{k}: accepted a non-finite number: {numbers}")


def campaign(n_files: int, n_cli: int, seed: int, *, options: bool = True, n_nl2: int = 0,
             n_specs: int = 0) -> Report:
    """Run the whole campaign; see the module docstring."""
    from tcoaster import runtime

    runtime.init("cpu")
    rng = random.Random(seed)
    report = Report()
    accepted = fuzz_reader(rng, n_files, report)
    with tempfile.TemporaryDirectory(prefix="tcoaster-fuzz-") as tmp:
        directory = Path(tmp)
        fuzz_cli(rng, accepted, n_cli, report, directory)
        if options:
            for k, argv in enumerate(option_cases(directory)):
                run_cli(argv, report, f"option case {k} ({' '.join(argv)})")
        fuzz_nl2(rng, n_nl2, report, directory)
        fuzz_specs(rng, n_specs, report, directory)
    return report


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--files", type=int, default=10_000, help="mutated files through the reader")
    p.add_argument("--cli", type=int, default=300, help="files through info/validate/simulate")
    p.add_argument("--nl2", type=int, default=600, help="mutated NL2 CSV files through import")
    p.add_argument("--specs", type=int, default=2000, help="mutated optimize SPEC files")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    began = time.perf_counter()
    report = campaign(args.files, args.cli, args.seed, n_nl2=args.nl2, n_specs=args.specs)
    for line in report.failures:
        print("FAIL", line)
    print(f"fuzz: {report.files} files ({report.accepted} accepted), {report.cli_runs} CLI runs, "
          f"{report.nl2} NL2 CSV imports ({report.nl2_accepted} accepted), {report.specs} specs "
          f"({report.specs_accepted} accepted), {len(report.failures)} failures, "
          f"{time.perf_counter() - began:.1f} s")
    return min(len(report.failures), 255)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
