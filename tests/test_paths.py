"""Files and paths: no surprise, no loss (atomic writes onto odd targets, outputs that would
overwrite inputs, one-line errors naming the user's path, Ctrl-C)."""
from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tcoaster.atomic import atomic_write_text
from tcoaster.cli.main import main
from tcoaster.track.coaster import read_track, write_track

STRAIGHT = Path(__file__).resolve().parents[1] / "tracks" / "straight.coaster"
TCOASTER = [sys.executable, "-m", "tcoaster.cli.main"]


def _temps(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if ".tcoaster-tmp." in p.name)


# -- atomic writes onto what is not a plain file ---------------------------------------------
def test_character_device_is_written_through_not_replaced():
    before = os.stat(os.devnull)
    atomic_write_text(os.devnull, "nothing\n")
    after = os.stat(os.devnull)
    assert (after.st_ino, after.st_rdev, after.st_mode) == \
        (before.st_ino, before.st_rdev, before.st_mode)
    assert Path(os.devnull).is_char_device()


def test_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    atomic_write_text(fifo, "through the pipe\n")
    out, _ = reader.communicate(timeout=10)
    assert out == b"through the pipe\n"
    assert fifo.is_fifo()
    assert _temps(tmp_path) == []


def test_symlink_is_followed_and_a_loop_is_an_error(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old\n")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    atomic_write_text(link, "new\n")
    assert link.is_symlink() and real.read_text() == "new\n"
    a, b = tmp_path / "a", tmp_path / "b"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(OSError) as info:
        atomic_write_text(a, "x")
    assert info.value.errno == errno.ELOOP and info.value.filename == str(a)
    assert a.is_symlink() and b.is_symlink()


def test_directory_and_missing_directory_name_the_users_path(tmp_path):
    with pytest.raises(IsADirectoryError) as info:
        atomic_write_text(tmp_path, "x")
    assert info.value.filename == str(tmp_path)
    target = tmp_path / "nodir" / "out.coaster"
    with pytest.raises(FileNotFoundError) as info:
        atomic_write_text(target, "x")
    assert info.value.filename == str(target)  # not the hidden temp file


def test_file_used_as_directory_names_the_users_path(tmp_path):
    (tmp_path / "plain").write_text("x")
    target = tmp_path / "plain" / "out.coaster"
    with pytest.raises(NotADirectoryError) as info:
        atomic_write_text(target, "x")
    assert info.value.filename == str(target)


def test_longest_names_still_write(tmp_path):
    name = "n" * 255  # the longest name the file system takes: the temp name must fit too
    atomic_write_text(tmp_path / name, "long\n")
    assert (tmp_path / name).read_text() == "long\n"
    with pytest.raises(OSError) as info:
        atomic_write_text(tmp_path / ("n" * 300), "x")
    assert info.value.errno == errno.ENAMETOOLONG
    assert info.value.filename == str(tmp_path / ("n" * 300))


def test_stale_temp_files_of_dead_processes_are_removed(tmp_path):
    target = tmp_path / "t.coaster"
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".t.coaster.tcoaster-tmp.{dead.pid}.0123456789ab"
    alive = tmp_path / f".t.coaster.tcoaster-tmp.{os.getppid()}.0123456789ab"
    other = tmp_path / f".u.coaster.tcoaster-tmp.{dead.pid}.0123456789ab"
    for p in (stale, alive, other):
        p.write_text("half")
    atomic_write_text(target, "whole\n")
    assert target.read_text() == "whole\n"
    assert not stale.exists()          # a killed writer's leftover: cleaned
    assert alive.exists()              # a running process's temp: left alone
    assert other.exists()              # another target's: left alone


# -- outputs never overwrite inputs ------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["simulate", "{t}", "--trace", "{t}"],
    ["export", "{t}", "-o", "{t}"],
    ["edit", "{t}", "roll", "0", "5", "-o", "{t}"],
    ["autobank", "{t}", "-o", "{t}"],
    ["sweep", "{t}", "--vary", "car-mass=300:900:2", "-o", "{t}"],
])
def test_output_onto_the_input_is_refused(tmp_path, capsys, argv):
    track = tmp_path / "t.coaster"
    track.write_bytes(STRAIGHT.read_bytes())
    before = track.read_bytes()
    code = main([a.format(t=track) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "refusing to overwrite" in err and str(track) in err
    assert track.read_bytes() == before


def test_import_onto_its_csv_and_two_outputs_on_one_file_are_refused(tmp_path, capsys):
    csv = tmp_path / "a.csv"
    assert main(["export", str(STRAIGHT), "-o", str(csv)]) == 0
    before = csv.read_bytes()
    assert main(["import", str(csv), "-o", str(csv)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert csv.read_bytes() == before
    link = tmp_path / "same.csv"
    link.symlink_to(csv)
    assert main(["import", str(link), "-o", str(csv)]) == 2  # same file by another name
    assert csv.read_bytes() == before


def test_edit_in_place_still_replaces_the_input(tmp_path, capsys):
    track = tmp_path / "t.coaster"
    track.write_bytes(STRAIGHT.read_bytes())
    assert main(["edit", str(track), "roll", "0", "5", "--in-place"]) == 0
    assert read_track(track).segments[0].roll_deg == 5.0


def test_a_bundled_track_file_is_an_input_too(capsys, tmp_path):
    from tcoaster.resources import bundled_tracks

    bundled = Path(bundled_tracks()["straight"])  # the installed file the name resolves to
    before = bundled.read_bytes()
    try:
        assert main(["export", "straight", "-o", str(bundled)]) == 2
        assert bundled.read_bytes() == before
    finally:  # never leave a broken bundled track behind, even when the check fails
        if bundled.read_bytes() != before:
            bundled.write_bytes(before)


def test_a_directory_is_never_a_track(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mytrack").mkdir()
    assert main(["info", "mytrack"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "directory" in err
    (tmp_path / "straight").mkdir()  # not a file: the bundled track of that name is meant
    assert main(["info", "straight", "--json"]) == 0
    capsys.readouterr()
    write_track(read_track(STRAIGHT).replace(name="Mine"), tmp_path / "default")
    assert main(["info", "default", "--json"]) == 0  # a file of that name wins
    assert '"Mine"' in capsys.readouterr().out


def test_names_with_newlines_are_quoted(tmp_path, capsys):
    weird = tmp_path / "a\nb" / "x.coaster"
    assert main(["export", str(STRAIGHT), "-o", str(weird)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a\\nb" in err


# -- Ctrl-C ------------------------------------------------------------------------------------
def _interrupt_after(argv: list[str], delay: float) -> tuple[int, str, float]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([*TCOASTER, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env)
    time.sleep(delay)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err.decode(), time.monotonic() - sent


@pytest.mark.parametrize("delay", [1.0, 2.0])  # past the interpreter's own start-up
def test_ctrl_c_while_starting_is_one_line(delay, tmp_path):
    out = tmp_path / "sweep.csv"
    code, err, took = _interrupt_after(["sweep", "default", "--vary", "car-mass=300:900:40",
                                        "--vary", "rolling=0.01:0.03:40", "-o", str(out)],
                                       delay)
    assert code in (130, -signal.SIGINT)
    assert err.strip().splitlines()[-1] == "tcoaster: interrupted", err
    assert "Traceback" not in err and err.count("tcoaster: interrupted") == 1
    assert took < 2.0
    assert list(tmp_path.iterdir()) == []  # no partial output


def test_ctrl_c_inside_a_long_kernel_stops_within_a_second(tmp_path):
    # 200,000 variants x 600 s rides: one kernel launch far longer than the test waits
    argv = ["sweep", "default", "--vary", "car-mass=300:900:400", "--vary",
            "rolling=0.01:0.03:500", "--duration", "600", "-o", str(tmp_path / "s.csv")]
    code, err, took = _interrupt_after(argv, 6.0)
    assert code in (130, -signal.SIGINT)
    assert err.strip().splitlines()[-1] == "tcoaster: interrupted", err  # a line of its own
    assert "Traceback" not in err and err.count("tcoaster: interrupted") == 1
    assert took < 2.5
    assert not (tmp_path / "s.csv").exists()  # never a partial output
    # ended from outside by the watchdog, which removed the sweep's temporary file first
    assert _temps(tmp_path) == []
    atomic_write_text(tmp_path / "s.csv", "next\n")
    assert _temps(tmp_path) == [] and (tmp_path / "s.csv").read_text() == "next\n"


def test_a_command_killed_from_outside_leaves_no_temporary_file(tmp_path):
    """SIGKILL (the OOM killer, a scheduler's time limit) cannot be caught; the watchdog sees
    the command's end and removes the temporary file of the output it was writing."""
    argv = ["sweep", "default", "--vary", "car-mass=300:900:400", "--vary",
            "rolling=0.01:0.03:500", "--duration", "600", "-o", str(tmp_path / "s.csv")]
    proc = subprocess.Popen([*TCOASTER, *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60.0
    while not _temps(tmp_path) and time.monotonic() < deadline:  # the output is open
        time.sleep(0.1)
    assert _temps(tmp_path), "the sweep never opened its output"
    proc.kill()
    proc.wait(timeout=30)
    deadline = time.monotonic() + 5.0
    while _temps(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _temps(tmp_path) == [] and list(tmp_path.iterdir()) == []


def test_watchdog_forgets_renamed_temporaries_but_removes_the_rest(tmp_path):
    """A PNG sequence announces a temporary path per frame: the watchdog's list stays short
    (gone paths are forgotten past 1,024), and what still exists is removed at the end."""
    from tcoaster.cli import interrupt

    r, w = os.pipe()
    temps = interrupt._Temps(r)
    left = tmp_path / ".a.png.tcoaster-tmp.1.abc"
    left.write_bytes(b"partial")
    os.write(w, os.fsencode(str(left)) + b"\0")
    for i in range(3000):  # renamed into place long ago: no file any more
        os.write(w, os.fsencode(str(tmp_path / f".f{i}.png.tcoaster-tmp.1.x")) + b"\0")
        if i % 500 == 0:
            temps.read()
    temps.read()
    assert len(temps.paths) <= interrupt._PRUNE_AT and os.fsencode(str(left)) in temps.paths
    os.close(w)
    temps.remove()
    assert list(tmp_path.iterdir()) == [] and not temps.open
    os.close(r)
