"""A small seeded sample of the fuzz campaign (benchmarks/fuzz.py runs the full one)."""
from __future__ import annotations

import importlib.util
import random
import sys
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "tcoaster_fuzz", Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz.py")
fuzz = importlib.util.module_from_spec(_spec)
sys.modules["tcoaster_fuzz"] = fuzz  # (dataclasses look their module up there)
_spec.loader.exec_module(fuzz)


def test_mutations_are_deterministic_and_varied():
    a = [fuzz.mutate(random.Random(5), fuzz.seed_texts()["default"]) for _ in range(3)]
    b = [fuzz.mutate(random.Random(5), fuzz.seed_texts()["default"]) for _ in range(3)]
    assert a == b
    many = {fuzz.mutate(random.Random(k), fuzz.seed_texts()["default"]) for k in range(200)}
    assert len(many) > 150


def test_the_checks_catch_what_they_look_for(tmp_path):
    report = fuzz.Report()
    fuzz.run_cli(["simulate", "default", "--no-such-option"], report, "planted")
    assert report.failures == []  # a one-line usage error (exit 2) is fine
    fuzz.run_cli(["info", "default", "--json"], report, "planted", codes=(1,))
    assert len(report.failures) == 1 and "exit 0" in report.failures[0]


def test_fuzz_sample_finds_nothing():
    report = fuzz.campaign(n_files=1500, n_cli=24, seed=20261217, n_nl2=40, n_specs=300)
    assert report.files == 1500 and report.accepted > 100
    assert report.nl2 == 40 and 0 < report.nl2_accepted < 40
    assert report.specs == 300 and 0 < report.specs_accepted < 300
    assert report.failures == []


def test_nl2_and_spec_checks_catch_what_they_look_for(tmp_path, monkeypatch):
    """The CSV and spec campaigns report a planted fault: an import whose error does not name
    the file, and a spec loader that lets an exception other than OptionError out."""
    import tcoaster.optimize as opt
    from tcoaster.errors import OptionError
    from tcoaster.track import nl2csv

    def anonymous(lines, file="<csv>"):
        raise OptionError("somewhere: bad")

    monkeypatch.setattr(nl2csv, "parse_nl2csv", anonymous)
    report = fuzz.Report()
    fuzz.fuzz_nl2(random.Random(1), 3, report, tmp_path)
    assert len(report.failures) == 3 and "does not name the CSV" in report.failures[0]

    def broken(path):
        raise KeyError("planted")

    monkeypatch.setattr(opt, "load_spec", broken)
    report = fuzz.Report()
    fuzz.fuzz_specs(random.Random(1), 2, report, tmp_path)
    assert len(report.failures) == 2 and "KeyError" in report.failures[0]
