"""Tests of the thesis text track format (tcoaster.track.coaster) and atomic writes (tcoaster.atomic)."""
from __future__ import annotations

import io
import math
import os
import stat
import time

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tcoaster.errors import TcoasterError, TrackError, TrackFormatError
from tcoaster.atomic import atomic_open, atomic_write_bytes, atomic_write_text
from tcoaster.track.coaster import (format_track, parse_track, read_track, read_track_stream,
                                    write_track)
from tcoaster.track import coaster as coaster_module
from tcoaster.track.model import BEHAVIOR_PARAMS, BEHAVIORS, Behavior, Segment, Track

# A two-segment open track; the comments give the line numbers the error tests rely on.
BASE_LINES = [
    "Test",                                   # 1
    "",                                       # 2
    "upVector 0 1 0",                         # 3
    "initialTrainPosition 0",                 # 4
    "rollerCoasterStyle default",             # 5
    "",                                       # 6
    "seg bezier",                             # 7
    "0 0 0 5 0 0 20 0 0 15 0 0 0",            # 8
    "track track",                            # 9
    "support none",                           # 10
    "",                                       # 11
    "seg bezier",                             # 12
    "20 0 0 25 0 0 40 0 0 35 0 0 0",          # 13
    "track brake 0.5 3",                      # 14
    "support 0.5",                            # 15
]
BASE = "\n".join(BASE_LINES) + "\n"

STRAIGHT = """Straight
 
upVector 0 1 0
initialTrainPosition 0
rollerCoasterStyle default

seg bezier
0 0 0 5 0 0 20 0 0 15 0 0 0
track track
support none
"""


def with_lines(changes: dict[int, str | None], base: list[str] = BASE_LINES) -> str:
    """BASE with 1-based lines replaced (None deletes the line)."""
    out = []
    for number, line in enumerate(base, start=1):
        new = changes.get(number, line)
        if new is not None:
            out.append(new)
    return "\n".join(out) + "\n"


def straight_segment(x0: float, length: float = 20.0, **kw) -> Segment:
    return Segment((x0, 0.0, 0.0), (x0 + length / 4, 0.0, 0.0), (x0 + 3 * length / 4, 0.0, 0.0),
                   (x0 + length, 0.0, 0.0), **kw)


def parse_error(text, filename="<string>") -> TrackFormatError:
    with pytest.raises(TrackFormatError) as info:
        parse_track(text, filename)
    return info.value


def assert_error(err: TrackFormatError, line: int, field: str, *words: str,
                 filename: str = "<string>") -> None:
    message = str(err)
    assert err.line == line, message
    assert err.field == field, message
    assert err.file == filename
    assert message.startswith(f"{filename}:{line}: {field}: expected "), message
    assert ", found " in message
    assert "\n" not in message and "\r" not in message
    for word in words:
        assert word in message, (word, message)


# -- reading --------------------------------------------------------------------------------
def test_parse_base_track():
    track = parse_track(BASE)
    assert track.name == "Test"
    assert track.closed is False
    assert track.up_vector == (0.0, 1.0, 0.0)
    assert track.initial_train_position == 0.0
    assert track.style == "default"
    assert track.n_segments == 2
    first, second = track.segments
    # file order is start, aux of start, end, aux of end; the model keeps Bézier order
    assert first.start == (0.0, 0.0, 0.0)
    assert first.aux_start == (5.0, 0.0, 0.0)
    assert first.aux_end == (15.0, 0.0, 0.0)
    assert first.end == (20.0, 0.0, 0.0)
    assert first.behavior == Behavior("track")
    assert first.support is None
    assert second.behavior == Behavior("brake", friction=0.5, max_speed=3.0)
    assert second.support == 0.5
    assert second.draw == "track"


def test_file_order_of_points_line():
    text = with_lines({8: "1 2 3 4 5 6 7 8 9 10 11 12 13", 12: None, 13: None, 14: None, 15: None,
                       11: None})
    seg = parse_track(text).segments[0]
    assert (seg.start, seg.aux_start, seg.end, seg.aux_end, seg.roll_deg) == \
        ((1, 2, 3), (4, 5, 6), (7, 8, 9), (10, 11, 12), 13)


def test_all_behaviours_and_params_in_file_order():
    lines = ["B", "", "upVector 0 1 0", "initialTrainPosition 1.5", "rollerCoasterStyle s"]
    rows = {"track": "", "lift": "2", "brake": "0.1 3", "boost": "5000",
            "station": "0.2 4 1", "shuttle_station": "0.3 5 2 800"}
    for i, (kind, params) in enumerate(rows.items()):
        x = 10.0 * i
        lines += ["seg bezier", f"{x:g} 0 0 {x + 2:g} 0 0 {x + 10:g} 0 0 {x + 8:g} 0 0 0",
                  f"none {kind} {params}".rstrip(), "support none"]
    track = parse_track("\n".join(lines))  # no final newline either
    got = {seg.behavior.kind: seg.behavior for seg in track.segments}
    assert got["track"] == Behavior("track")
    assert got["lift"] == Behavior("lift", min_speed=2.0)
    assert got["brake"] == Behavior("brake", friction=0.1, max_speed=3.0)
    assert got["boost"] == Behavior("boost", force=5000.0)
    assert got["station"] == Behavior("station", friction=0.2, max_speed=4.0, min_speed=1.0)
    assert got["shuttle_station"] == Behavior("shuttle_station", friction=0.3, max_speed=5.0,
                                              min_speed=2.0, force=800.0)
    assert {seg.draw for seg in track.segments} == {"none"}
    assert track.initial_train_position == 1.5


def test_crlf_input_equals_lf_input():
    assert parse_track(BASE.replace("\n", "\r\n")) == parse_track(BASE)
    assert parse_track(BASE.replace("\n", "\r\n").encode()) == parse_track(BASE)


def test_comments_blank_lines_and_tabs():
    text = """# a comment before the name
  My coaster   # names end at '#'
# comment-only lines are no items, not even in place of line 2
closed   # a closed circuit

upVector\t0 1   0   # tabs and runs of spaces separate tokens

  # indented comment
initialTrainPosition 3 # metres

rollerCoasterStyle default
seg bezier # first


0 0 0 10 0 0 10 0 10 10 0 5 0

track lift 2 # climbs
# between a segment's lines
support none
seg bezier
10 0 10 0 0 10 0 0 0 0 0 5 15
track track
support 1
# trailing comment"""
    track = parse_track(text)
    assert track.name == "My coaster"
    assert track.closed is True
    assert track.initial_train_position == 3.0
    assert track.n_segments == 2
    assert track.segments[0].behavior == Behavior("lift", min_speed=2.0)
    assert track.segments[1].roll_deg == 15.0
    assert track.segments[1].support == 1.0


def test_whitespace_only_line_two_is_open():
    track = parse_track(STRAIGHT)
    assert track.closed is False and track.name == "Straight"


def test_missing_line_two_is_lenient_open_track():
    text = with_lines({2: None})
    assert parse_track(text) == parse_track(BASE)
    assert parse_track(text).closed is False


def test_byte_order_mark_is_ignored():
    assert parse_track(b"\xef\xbb\xbf" + BASE.encode()) == parse_track(BASE)


def test_g1_break_is_accepted_and_reported_as_warning():
    # second segment turns 90 degrees at the key point: a continuity warning, not an error
    text = with_lines({13: "20 0 0 20 0 5 20 0 20 20 0 15 0"})
    track = parse_track(text)
    warnings = track.continuity_warnings()
    assert [w.key_index for w in warnings] == [1]
    assert abs(warnings[0].angle_deg - 90.0) < 1e-9


def test_chain_within_tolerance_is_accepted():
    track = parse_track(with_lines({13: "20.0000005 0 0 25 0 0 40 0 0 35 0 0 0"}))
    assert track.segments[1].start == (20.0000005, 0.0, 0.0)


def test_sources_lines_bytes_text_stream_and_binary_stream():
    expected = parse_track(BASE)
    assert parse_track(BASE_LINES) == expected                       # lines without "\n"
    assert parse_track(BASE.splitlines(keepends=True)) == expected   # lines with "\n"
    assert parse_track([line.encode() for line in BASE_LINES]) == expected
    assert parse_track(line for line in BASE_LINES) == expected      # a generator
    assert parse_track(io.StringIO(BASE)) == expected
    assert read_track_stream(io.BytesIO(BASE.encode())) == expected


def test_numbers_accepted():
    text = with_lines({8: "+0 -0.0 .5e1 5. 0 0 2e1 0 0 1.5E+1 0 0 -1e-3"})
    seg = parse_track(text).segments[0]
    assert seg.start == (0.0, 0.0, 5.0)
    assert seg.aux_start == (5.0, 0.0, 0.0)
    assert seg.end == (20.0, 0.0, 0.0)
    assert seg.aux_end == (15.0, 0.0, 0.0)
    assert seg.roll_deg == -0.001


# -- writing --------------------------------------------------------------------------------
def test_format_straight_track_exactly():
    track = Track("Straight", (straight_segment(0.0),))
    assert format_track(track) == STRAIGHT.replace("\n \n", "\n\n")


def test_format_closed_and_behaviours_exactly():
    segs = (Segment((0, 0, 0), (10, 0, 0), (10, 0, 5), (10, 0, 10), roll_deg=-0.0,
                    behavior=Behavior("station", friction=0.25, max_speed=3, min_speed=1)),
            Segment((10, 0, 10), (10, 0, 20), (0, 5, 20), (0, 0, 0), roll_deg=12.5,
                    draw="none", behavior=Behavior("boost", force=1.5e7), support=0.1))
    track = Track("Loop de loop", segs, closed=True, up_vector=(0, 2, -0.0),
                  initial_train_position=1e6 + 0.5, style="wood")
    assert format_track(track) == (
        "Loop de loop\n"
        "closed\n"
        "upVector 0 2 0\n"
        "initialTrainPosition 1000000.5\n"
        "rollerCoasterStyle wood\n"
        "\n"
        "seg bezier\n"
        "0 0 0 10 0 0 10 0 10 10 0 5 0\n"
        "track station 0.25 3 1\n"
        "support none\n"
        "\n"
        "seg bezier\n"
        "10 0 10 10 0 20 0 0 0 0 5 20 12.5\n"
        "none boost 15000000\n"
        "support 0.1\n")
    assert parse_track(format_track(track)) == track


@pytest.mark.parametrize("value, text", [
    (0.0, "0"), (-0.0, "0"), (3.0, "3"), (-7.0, "-7"), (0.1, "0.1"), (1 / 3, repr(1 / 3)),
    (999999999999999.0, "999999999999999"), (1e15, "1000000000000000.0"), (1e16, "1e+16"),
    (-2.5e-7, "-2.5e-07"), (2.2250738585072014e-308, "2.2250738585072014e-308"),
    (1.7976931348623157e308, "1.7976931348623157e+308"),
])
def test_number_format(value, text):
    assert coaster_module._number_text(value) == text
    assert float(text) == value
    assert coaster_module._NUMBER.fullmatch(text)


def test_read_write_read_and_write_read_write(tmp_path):
    src = tmp_path / "in.coaster"
    src.write_text("# hand written\n" + BASE.replace("\n", "\r\n"))
    track = read_track(src)
    out = tmp_path / "out.coaster"
    write_track(track, out)
    again = read_track(out)
    assert again == track
    first_bytes = out.read_bytes()
    write_track(again, out)
    assert out.read_bytes() == first_bytes
    assert first_bytes.decode() == format_track(track)
    assert b"#" not in first_bytes and b"\r" not in first_bytes


def test_read_track_reports_path(tmp_path):
    path = tmp_path / "bad.coaster"
    path.write_bytes(with_lines({3: "upvector 0 1 0"}).encode())
    with pytest.raises(TrackFormatError) as info:
        read_track(path)
    assert_error(info.value, 3, "upVector", "'upvector 0 1 0'", filename=str(path))


def test_package_level_read_and_write(tmp_path):
    import tcoaster
    track = parse_track(BASE)
    tcoaster.write_track(track, tmp_path / "t.coaster")
    assert tcoaster.read_track(tmp_path / "t.coaster") == track


# -- property tests -------------------------------------------------------------------------
# No subnormal numbers: once Taichi is initialized (conftest), the process flushes them to
# zero (FTZ/DAZ), even in float("5e-324").
# Within the documented ranges (docs/track-format.md, "Ranges"): coordinates within +-1e5 m.
_special = st.sampled_from([0.0, -0.0, 1e-300, 2.2250738585072014e-308, 1e5, -1e5,
                            -12345.6789, 0.1, 1 / 3])
coords = st.one_of(st.integers(-1000, 1000).map(float),
                   st.floats(-1e5, 1e5, allow_nan=False, allow_infinity=False,
                             allow_subnormal=False), _special)
vectors = st.tuples(coords, coords, coords)
non_negative = st.one_of(st.integers(0, 100).map(float),
                         st.floats(0.0, 100.0, allow_nan=False, allow_infinity=False,
                                   allow_subnormal=False),
                         st.sampled_from([-0.0, 1e-300, 0.1, 100.0]))
positions = st.one_of(non_negative, st.floats(0.0, 1e7, allow_subnormal=False),
                      st.sampled_from([1e7, 9999999.999999998]))
word_chars = st.characters(blacklist_categories=("Cc", "Cs", "Zs", "Zl", "Zp"),
                           blacklist_characters="#\ufeff")
words = st.text(word_chars, min_size=1, max_size=12).filter(
    lambda s: not any(c.isspace() for c in s))
names = st.text(st.one_of(st.characters(blacklist_categories=("Cc", "Cs"),
                                        blacklist_characters="#\ufeff"), st.just("\t")),
                min_size=1, max_size=30).map(str.strip).filter(bool)


@st.composite
def behaviors(draw):
    kind = draw(st.sampled_from(BEHAVIORS))
    values = [draw(non_negative) for _ in BEHAVIOR_PARAMS[kind]]
    return Behavior.from_params(kind, values)


@st.composite
def tracks(draw, max_segments: int = 6):
    n = draw(st.integers(1, max_segments))
    closed = draw(st.booleans())
    first = point = draw(vectors)
    segments = []
    for i in range(n):
        aux_start, aux_end = draw(vectors), draw(vectors)
        end = first if closed and i == n - 1 else draw(vectors)
        assume(not point == aux_start == aux_end == end)
        assume(math.dist(point, aux_start) + math.dist(aux_start, aux_end)
               + math.dist(aux_end, end) >= 1e-3)
        assume(all(h == 0.0 or h >= 1e-9 for h in (math.dist(point, aux_start),
                                                    math.dist(aux_end, end))))
        segments.append(Segment(point, aux_start, aux_end, end,
                                roll_deg=draw(st.one_of(st.floats(-3600, 3600, allow_subnormal=False),
                                                        st.sampled_from([3600.0, -3600.0, 0.1]))),
                                draw=draw(st.one_of(st.sampled_from(["track", "none"]), words)),
                                behavior=draw(behaviors()),
                                support=draw(st.one_of(st.none(),
                                                       st.floats(0.0, 1.0, allow_subnormal=False),
                                                       st.sampled_from([0.0, 1.0, -0.0])))))
        jitter = draw(st.sampled_from([0.0, 0.0, 4e-7]))  # within the chain tolerance
        point = (end[0] - jitter if end[0] > 0 else end[0] + jitter, end[1], end[2])
    try:
        return Track(draw(names), tuple(segments), closed=closed, up_vector=draw(vectors),
                     initial_train_position=draw(positions), style=draw(words))
    except TrackError:
        assume(False)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tracks())
def test_property_round_trip(track):
    text = format_track(track)
    back = parse_track(text)
    assert back == track
    assert format_track(back) == text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tracks(max_segments=3), st.data())
def test_property_comments_blank_lines_and_crlf_do_not_matter(track, data):
    lines = format_track(track).split("\n")[:-1]
    out = [data.draw(st.sampled_from(["", "# leading comment"]))]
    if not out[0]:
        out = []
    for number, line in enumerate(lines, start=1):
        if number >= 3:
            tokens = line.split()
            indent = data.draw(st.sampled_from(["", " ", "\t"]))
            line = indent + data.draw(st.sampled_from([" ", "  ", "\t", " \t "])).join(tokens)
        if number != 2 or line:
            line += data.draw(st.sampled_from(["", " # note", "\t#", " ## x # y"]))
        out.append(line)
        if number >= 2:
            for _ in range(data.draw(st.integers(0, 2))):
                out.append(data.draw(st.sampled_from(["", "   ", "# between", "\t# c"])))
    newline = data.draw(st.sampled_from(["\n", "\r\n"]))
    assert parse_track(newline.join(out) + newline) == track


# -- errors ---------------------------------------------------------------------------------
ERROR_CASES = [
    # (id, text, line, field, words that must appear)
    ("empty file", "", 1, "name", ["end of file"]),
    ("only comments", "# one\n# two\n", 3, "name", ["end of file"]),
    ("empty name line", "\n" + BASE, 1, "name", ["empty line"]),
    ("name then eof", "Name\n", 2, "closed", ["end of file"]),
    ("close", with_lines({2: "close"}), 2, "closed", ["'close'"]),
    ("Closed", with_lines({2: "Closed"}), 2, "closed", ["'Closed'"]),
    ("closed twice", with_lines({2: "closed closed"}), 2, "closed", ["'closed closed'"]),
    ("upvector", with_lines({3: "upvector 0 1 0"}), 3, "upVector", ["'upvector 0 1 0'"]),
    ("upVector two numbers", with_lines({3: "upVector 0 1"}), 3, "upVector", ["3 values", "2"]),
    ("upVector missing", with_lines({3: None}), 3, "upVector", ["'initialTrainPosition 0'"]),
    ("upVector nan", with_lines({3: "upVector 0 nan 0"}), 3, "upVector", ["'nan'"]),
    ("zero up vector", with_lines({3: "upVector 0 0 0"}), 3, "upVector", ["non-zero"]),
    ("up parallel to tangent", with_lines({3: "upVector -2 0 0"}), 3, "upVector",
     ["parallel"]),
    ("initialTrainPos", with_lines({4: "initialTrainPos 0"}), 4, "initialTrainPosition",
     ["'initialTrainPos 0'"]),
    ("negative position", with_lines({4: "initialTrainPosition -1"}), 4,
     "initialTrainPosition", [">= 0", "-1.0"]),
    ("position garbage", with_lines({4: "initialTrainPosition 1m"}), 4,
     "initialTrainPosition", ["'1m'"]),
    ("missing style", with_lines({5: None}), 6, "rollerCoasterStyle", ["'seg bezier'"]),
    ("style two words", with_lines({5: "rollerCoasterStyle a b"}), 5, "rollerCoasterStyle",
     ["1 value"]),
    ("style missing name", with_lines({5: "rollerCoasterStyle"}), 5, "rollerCoasterStyle",
     ["found 0"]),
    ("header only", "\n".join(BASE_LINES[:5]) + "\n", 6, "seg", ["at least one segment"]),
    ("header only, blank lines", "\n".join(BASE_LINES[:5]) + "\n\n\n# c\n", 9, "seg",
     ["at least one segment"]),
    ("seg line", with_lines({12: "seg line"}), 12, "segment type", ["'line'", "bezier"]),
    ("seg alone", with_lines({12: "seg"}), 12, "segment type", ["0 words"]),
    ("segment keyword", with_lines({12: "segment bezier"}), 12, "seg", ["'segment bezier'"]),
    ("Seg", with_lines({7: "Seg bezier"}), 7, "seg", ["'Seg bezier'"]),
    ("12 numbers", with_lines({13: "20 0 0 25 0 0 40 0 0 35 0 0"}), 13, "points",
     ["13 numbers", "12 values"]),
    ("14 numbers", with_lines({8: "0 0 0 5 0 0 20 0 0 15 0 0 0 0"}), 8, "points",
     ["13 numbers", "14 values"]),
    ("non-numeric start", with_lines({8: "0 zero 0 5 0 0 20 0 0 15 0 0 0"}), 8, "start",
     ["'zero'", "start y"]),
    ("non-numeric end", with_lines({8: "0 0 0 5 0 0 20 0 0,0 15 0 0 0"}), 8, "end",
     ["'0,0'", "end z"]),
    ("comma separated", with_lines({8: "0,0,0,5,0,0,20,0,0,15,0,0,0"}), 8, "points",
     ["13 numbers", "1 value"]),
    ("comma number", with_lines({8: "0 0 0 5 0 0 20 0 0 15 0 0 1,5"}), 8, "roll", ["'1,5'"]),
    ("aux of end garbage", with_lines({8: "0 0 0 5 0 0 20 0 0 15 x 0 0"}), 8, "aux_end",
     ["'x'", "aux_end y"]),
    ("NaN", with_lines({8: "0 0 0 5 0 0 NaN 0 0 15 0 0 0"}), 8, "end", ["'NaN'"]),
    ("inf", with_lines({13: "20 0 0 inf 0 0 40 0 0 35 0 0 0"}), 13, "aux_start", ["'inf'"]),
    ("-Infinity", with_lines({13: "20 0 0 25 0 0 40 0 0 35 0 0 -Infinity"}), 13, "roll",
     ["'-Infinity'"]),
    ("underscore", with_lines({8: "0 0 0 5 0 0 1_000 0 0 15 0 0 0"}), 8, "end", ["'1_000'"]),
    ("hex", with_lines({8: "0 0 0 5 0 0 0x10 0 0 15 0 0 0"}), 8, "end", ["'0x10'"]),
    ("overflow", with_lines({8: "0 0 0 5 0 0 1e999 0 0 15 0 0 0"}), 8, "end",
     ["finite", "'1e999'"]),
    ("unicode digits", with_lines({8: "0 0 0 5 0 0 \u0662\u0660 0 0 15 0 0 0"}), 8, "end",
     ["decimal number"]),
    ("unknown behaviour", with_lines({14: "track brakes 0.5 3"}), 14, "behavior",
     ["'brakes'", "shuttle_station"]),
    ("behaviour uppercase", with_lines({9: "track Track"}), 9, "behavior", ["'Track'"]),
    ("draw only", with_lines({9: "track"}), 9, "behavior", ["DRAW BEHAVIOR"]),
    ("brake one param", with_lines({14: "track brake 0.5"}), 14, "behavior parameters",
     ["2 (friction max_speed)", "found 1"]),
    ("track with param", with_lines({9: "track track 1"}), 9, "behavior parameters",
     ["0 (none)", "found 1"]),
    ("shuttle three params", with_lines({9: "track shuttle_station 0.1 2 1"}), 9,
     "behavior parameters", ["4", "found 3"]),
    ("param garbage", with_lines({14: "track brake 0.5 fast"}), 14, "max_speed", ["'fast'"]),
    ("param nan", with_lines({14: "track brake nan 3"}), 14, "friction", ["'nan'"]),
    ("negative friction", with_lines({14: "track brake -0.5 3"}), 14, "friction", ["-0.5"]),
    ("negative max speed", with_lines({14: "track brake 0.5 -3"}), 14, "max_speed", ["-3.0"]),
    ("negative min speed", with_lines({9: "track lift -1"}), 9, "min_speed", ["-1.0"]),
    ("negative force", with_lines({9: "track boost -1e3"}), 9, "force", ["-1000.0"]),
    ("broken chain", with_lines({13: "20.001 0 0 25 0 0 40 0 0 35 0 0 0"}), 13, "start",
     ["previous end", "(20, 0, 0)", "0.001 m away"]),
    ("broken chain third segment",
     BASE + "seg bezier\n40 1 0 50 1 0 60 1 0 55 1 0 0\ntrack track\nsupport none\n", 17,
     "start", ["previous end"]),
    ("closed, open ends", with_lines({2: "closed"}), 13, "end", ["first start"]),
    ("degenerate", with_lines({13: "20 0 0 20 0 0 20 0 0 20 0 0 0"}), 13, "points",
     ["all points"]),
    ("degenerate first", with_lines({8: "0 0 0 0 0 0 0 0 0 0 0 0 0"}), 8, "points",
     ["all points"]),
    ("support above 1", with_lines({15: "support 1.5"}), 15, "support", ["1.5"]),
    ("support negative", with_lines({15: "support -0.1"}), 15, "support", ["-0.1"]),
    ("support garbage", with_lines({15: "support middle"}), 15, "support", ["'middle'"]),
    ("support None", with_lines({10: "support None"}), 10, "support", ["'None'"]),
    ("support missing value", with_lines({10: "support"}), 10, "support", ["'support'"]),
    ("support extra", with_lines({10: "support none 1"}), 10, "support", ["'support none 1'"]),
    ("supports", with_lines({10: "supports none"}), 10, "support", ["'supports none'"]),
    ("support line missing", with_lines({10: None}), 11, "support", ["'seg bezier'"]),
    ("truncated after seg", with_lines({13: None, 14: None, 15: None}), 13, "points",
     ["end of file"]),
    ("truncated after points", with_lines({14: None, 15: None}), 14, "behavior",
     ["end of file"]),
    ("truncated after behaviour", with_lines({15: None}), 15, "support", ["end of file"]),
    ("truncated, trailing blank lines", with_lines({15: None}) + "\n\n", 17, "support",
     ["end of file"]),
    # ranges (docs/track-format.md, "Ranges")
    ("coordinate 1e155 gap", with_lines({13: "1e155 0 0 25 0 0 40 0 0 35 0 0 0"}), 13, "start",
     ["within +-100000 m", "'1e155'"]),
    ("aux point 1e308", with_lines({13: "20 0 0 1e308 0 0 40 0 0 35 0 0 0"}), 13, "aux_start",
     ["within +-100000 m"]),
    ("coordinate just outside", with_lines({13: "20 0 0 25 0 0 40 0 100000.001 35 0 0 0"}),
     13, "end", ["within +-100000 m"]),
    ("points 1e-200 apart", with_lines({13: "20 0 0 20 0 1e-200 20 0 2e-200 20 0 3e-200 0"}),
     13, "points", ["at least 1 mm"]),
    ("underflow to zero", with_lines({13: "20 0 0 25 0 1e-400 40 0 0 35 0 0 0"}), 13,
     "aux_start", ["'1e-400'", "magnitude of at least"]),
    ("tiny handle", with_lines({13: "20 0 0 20 0 1e-12 40 0 0 35 0 0 0"}), 13, "aux_start",
     ["at least 1e-09 m"]),
    ("roll too large", with_lines({13: "20 0 0 25 0 0 40 0 0 35 0 0 3600.5"}), 13, "roll",
     ["3600"]),
    ("friction too large", with_lines({14: "track brake 101 3"}), 14, "friction",
     ["[0, 100]"]),
    ("speed too large", with_lines({14: "track brake 0.5 1e9"}), 14, "max_speed",
     ["[0, 1000] m/s"]),
    ("force too large", with_lines({14: "track boost 1e12"}), 14, "force", ["1e+08"]),
    ("position too large", with_lines({4: "initialTrainPosition 1e8"}), 4,
     "initialTrainPosition", ["1e+07"]),
    ("up vector too large", with_lines({3: "upVector 0 1e200 0"}), 3, "upVector",
     ["within +-100000 m"]),
]


@pytest.mark.parametrize("value", ["1e5", "-100000", "99999.999"])
def test_coordinates_at_the_range_edge_read(value):
    track = parse_track(with_lines({13: f"20 0 0 25 0 0 40 0 0 35 {value} 0 0"}))
    assert track.segments[1].aux_end[1] == float(value)


def test_smallest_segment_and_handle_read():
    # a 1 mm segment with a 1 nm handle is inside the ranges
    track = parse_track(with_lines({13: "20 0 0 20.000000001 0 0 20.001 0 0 20.0009 0 0 0"}))
    assert track.segments[1].end == (20.001, 0.0, 0.0)


@pytest.mark.parametrize("text, line, field, words",
                         [case[1:] for case in ERROR_CASES], ids=[c[0] for c in ERROR_CASES])
def test_error_cases(text, line, field, words):
    err = parse_error(text)
    assert isinstance(err, TcoasterError)
    assert_error(err, line, field, *words)


def test_error_line_numbers_count_comment_and_blank_lines():
    text = "# c\n# c\n" + with_lines({3: "upVector 0 0 0"}).replace("\n\n", "\n\n\n")
    # two comment lines before the name, one more blank line after line 2
    assert_error(parse_error(text), 6, "upVector", "non-zero")


def test_first_error_wins():
    text = with_lines({8: "0 0 0 0 0 0 0 0 0 0 0 0 0", 10: "support 7", 14: "track lft"})
    assert_error(parse_error(text), 8, "points")
    text = with_lines({4: "initialTrainPosition -2", 10: "support 7"})
    assert_error(parse_error(text), 4, "initialTrainPosition")
    text = with_lines({3: "upVector 1 0 0", 9: "track lft"})  # up parallel to the tangent
    assert_error(parse_error(text), 3, "upVector", "parallel")
    text = with_lines({13: "21 0 0 25 0 0 40 0 0 35 0 0 0", 15: "support 2"})
    assert_error(parse_error(text), 13, "start")


def test_crlf_error_lines():
    text = with_lines({14: "track brake 0.5"}).replace("\n", "\r\n")
    assert_error(parse_error(text), 14, "behavior parameters")


def test_found_value_is_truncated():
    token = "x" * 200
    err = parse_error(with_lines({2: token}))
    assert_error(err, 2, "closed", repr("x" * 40) + "...")
    assert len(str(err)) < 140


def test_non_utf8_bytes():
    data = with_lines({14: "track brake 0.5 3 # caf\xe9"}).encode("latin-1")
    with pytest.raises(TrackFormatError) as info:
        parse_track(data, "latin.coaster")
    assert_error(info.value, 14, "behavior", "UTF-8", "0xe9", filename="latin.coaster")
    data = b"Caf\xe9 coaster\n" + BASE.encode()
    with pytest.raises(TrackFormatError) as info:
        parse_track(data)
    assert_error(info.value, 1, "name", "0xe9", "column 4")


def test_utf8_name_is_fine():
    track = parse_track(with_lines({1: "Café Ωmega 過山車"}).encode())
    assert track.name == "Café Ωmega 過山車"


def test_nul_bytes_and_binary_content():
    data = with_lines({8: "0 0 0 5 0 0 20\x00 0 0 15 0 0 0"}).encode()
    with pytest.raises(TrackFormatError) as info:
        parse_track(data)
    assert_error(info.value, 8, "points", "binary data", "NUL byte", "column 15")
    # a PNG header: binary from the first line
    with pytest.raises(TrackFormatError) as info:
        parse_track(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    assert_error(info.value, 1, "name", "0x89")
    with pytest.raises(TrackFormatError) as info:
        parse_track(b"name\n\x01\x02\x03\n")
    assert_error(info.value, 2, "closed", "control character 0x01")


def test_line_too_long():
    long_line = "# " + "x" * (coaster_module.MAX_LINE_BYTES + 10)
    err = parse_error(with_lines({11: long_line}))
    assert_error(err, 11, "seg", "line too long", str(coaster_module.MAX_LINE_BYTES))
    # exactly at the limit is fine, with "\n" or "\r\n"
    at_limit = "#" * coaster_module.MAX_LINE_BYTES
    assert parse_track(with_lines({11: at_limit})) == parse_track(BASE)
    assert parse_track(with_lines({11: at_limit}).replace("\n", "\r\n")) == parse_track(BASE)


def test_segment_cap(monkeypatch):
    monkeypatch.setattr(coaster_module, "MAX_SEGMENTS", 2)
    assert parse_track(BASE).n_segments == 2
    text = BASE + "seg bezier\n40 0 0 45 0 0 60 0 0 55 0 0 0\ntrack track\nsupport none\n"
    assert_error(parse_error(text), 16, "segments", "at most 2 segments")


def test_default_caps():
    assert coaster_module.MAX_SEGMENTS == 1_000_000
    assert coaster_module.MAX_LINE_BYTES == 64 * 1024


class CountingStream:
    """A binary stream that counts the bytes handed out."""

    def __init__(self, chunks):
        self._chunks = chunks  # a function limit -> bytes
        self.bytes_read = 0

    def readline(self, limit=-1):
        data = self._chunks(limit)
        self.bytes_read += len(data)
        return data


def _timed_error(stream, filename="endless"):
    began = time.perf_counter()
    with pytest.raises(TrackFormatError) as info:
        read_track_stream(stream, filename)
    return info.value, time.perf_counter() - began


def test_endless_single_line_fails_fast():
    stream = CountingStream(lambda limit: b"x" * (limit if limit > 0 else 1 << 30))
    err, seconds = _timed_error(stream)
    assert_error(err, 1, "name", "line too long", filename="endless")
    assert seconds < 1.0
    assert stream.bytes_read < 2 * coaster_module.MAX_LINE_BYTES


def test_endless_garbage_lines_fail_fast():
    stream = CountingStream(lambda limit: b"\xff\xfe garbage \x00\n")
    err, seconds = _timed_error(stream)
    assert_error(err, 1, "name", "UTF-8", filename="endless")
    assert seconds < 1.0 and stream.bytes_read < 100


def test_endless_line_after_header_fails_fast():
    header = iter(line.encode() + b"\n" for line in BASE_LINES[:6])

    def chunks(limit):
        return next(header, None) or (b"seg " * (limit // 4 + 1))[:limit]

    stream = CountingStream(chunks)
    err, seconds = _timed_error(stream)
    assert_error(err, 7, "seg", "line too long", filename="endless")
    assert seconds < 1.0 and stream.bytes_read < 3_000_000


def test_endless_valid_segments_hit_the_cap(monkeypatch):
    monkeypatch.setattr(coaster_module, "MAX_SEGMENTS", 1000)
    header = iter(line.encode() + b"\n" for line in BASE_LINES[:5])
    state = {"i": 0}

    def chunks(limit):
        line = next(header, None)
        if line is not None:
            return line
        i, state["i"] = state["i"], state["i"] + 1
        seg, row = divmod(i, 4)
        x = 20 * seg
        return [b"seg bezier\n", f"{x} 0 0 {x + 5} 0 0 {x + 20} 0 0 {x + 15} 0 0 0\n".encode(),
                b"track track\n", b"support none\n"][row]

    stream = CountingStream(chunks)
    err, seconds = _timed_error(stream)
    assert_error(err, 5 + 4 * 1000 + 1, "segments", "at most 1000 segments", filename="endless")
    assert seconds < 5.0 and stream.bytes_read < 3_000_000


def test_endless_comment_lines_hit_the_line_cap(monkeypatch):
    monkeypatch.setattr(coaster_module, "MAX_LINES", 10_000)
    stream = CountingStream(lambda limit: b"# still nothing\n")
    err, seconds = _timed_error(stream)
    assert_error(err, 10_001, "name", "at most 10000 lines", filename="endless")
    assert seconds < 2.0 and stream.bytes_read < 1_000_000


def test_long_comment_lines_hit_the_size_cap_not_the_line_cap(monkeypatch):
    # 64 KiB comment lines: 20 million of them would be 1.3 TB; the size cap stops far sooner
    monkeypatch.setattr(coaster_module, "MAX_FILE_BYTES", 8 << 20)
    line = b"#" + b"x" * (64 * 1024 - 1) + b"\n"
    stream = CountingStream(lambda limit: line)
    err, seconds = _timed_error(stream)
    assert_error(err, 128, "name", "at most 8 MiB", filename="endless")  # 128 x 65,537 B > 8 MiB
    assert seconds < 2.0 and stream.bytes_read <= (8 << 20) + len(line)


def test_stops_reading_at_first_error():
    rest = b"# lots of content that must never be read\n" * 200_000  # ~8.6 MB
    data = with_lines({3: "upVector 0 1"}).encode() + rest
    stream = io.BytesIO(data)
    with pytest.raises(TrackFormatError) as info:
        read_track_stream(stream, "big")
    assert_error(info.value, 3, "upVector", filename="big")
    assert stream.tell() < 1000


# -- atomic writes --------------------------------------------------------------------------
def _leftovers(directory):
    return sorted(p.name for p in directory.iterdir() if ".tcoaster-tmp." in p.name)


def test_atomic_write_text_and_bytes(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "one\ntwo\n")
    assert path.read_bytes() == b"one\ntwo\n"
    atomic_write_text(str(path), "café\n")
    assert path.read_bytes() == "café\n".encode()
    atomic_write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert _leftovers(tmp_path) == []


def test_atomic_open_text_and_csv(tmp_path):
    import csv
    path = tmp_path / "table.csv"
    with atomic_open(path, "w", newline="") as handle:
        csv.writer(handle).writerows([["a", "b"], [1, 2]])
        assert not path.exists()  # nothing appears before the block ends
    assert path.read_bytes() == b"a,b\r\n1,2\r\n"
    with atomic_open(path, "wb") as handle:
        handle.write(b"bin")
    assert path.read_bytes() == b"bin"


def test_atomic_open_bad_mode(tmp_path):
    with pytest.raises(ValueError):
        with atomic_open(tmp_path / "x", "a"):
            pass
    assert list(tmp_path.iterdir()) == []


def test_atomic_open_failure_midway_keeps_original(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("original\n")
    with pytest.raises(RuntimeError):
        with atomic_open(path) as handle:
            handle.write("half of the new con")
            raise RuntimeError("serializer crashed")
    assert path.read_text() == "original\n"
    assert _leftovers(tmp_path) == []
    with pytest.raises(KeyboardInterrupt):
        with atomic_open(path, "wb") as handle:
            handle.write(b"x" * 10_000)
            raise KeyboardInterrupt
    assert path.read_text() == "original\n"
    assert _leftovers(tmp_path) == []


def test_write_track_replace_failure_keeps_original(tmp_path, monkeypatch):
    path = tmp_path / "t.coaster"
    path.write_text("old content\n")

    def broken_replace(src, dst):
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk on fire"):
        write_track(parse_track(BASE), path)
    assert path.read_text() == "old content\n"
    assert _leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.coaster"]


def test_write_track_fsync_failure_keeps_original(tmp_path, monkeypatch):
    path = tmp_path / "t.coaster"
    path.write_text("old content\n")

    def broken_fsync(fd):
        raise OSError("no space left")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="no space left"):
        write_track(parse_track(BASE), path)
    assert path.read_text() == "old content\n"
    assert _leftovers(tmp_path) == []


def test_write_track_format_failure_touches_nothing(tmp_path, monkeypatch):
    path = tmp_path / "t.coaster"
    path.write_text("old content\n")

    def broken_format(track):
        raise RuntimeError("formatter bug")

    monkeypatch.setattr(coaster_module, "format_track", broken_format)
    with pytest.raises(RuntimeError):
        coaster_module.write_track(parse_track(BASE), path)
    assert path.read_text() == "old content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.coaster"]


def test_atomic_write_keeps_permissions_and_symlinks(tmp_path):
    path = tmp_path / "perm.txt"
    path.write_text("x")
    os.chmod(path, 0o640)
    atomic_write_text(path, "y")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    new = tmp_path / "new.txt"
    umask = os.umask(0o022)
    os.umask(umask)
    atomic_write_text(new, "z")
    assert stat.S_IMODE(os.stat(new).st_mode) == 0o666 & ~umask
    link = tmp_path / "link.txt"
    link.symlink_to(path)
    atomic_write_text(link, "through the link")
    assert link.is_symlink()
    assert path.read_text() == "through the link"


# -- the format reference -------------------------------------------------------------------
def test_examples_in_the_format_reference_parse():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[1] / "docs" / "track-format.md").read_text("utf-8")
    section = doc.split("## A complete example", 1)[1].split("## Grammar", 1)[0]
    blocks = section.split("```")[1::2]
    assert len(blocks) == 2
    plain, commented = (parse_track(block.lstrip("\n")) for block in blocks)
    assert plain == commented
    assert plain == Track("Straight", (Segment((0, 1, 0), (5, 1, 0), (15, 1, 0), (20, 1, 0)),))
    assert format_track(plain) == blocks[0].lstrip("\n").replace("\n \n", "\n\n")
