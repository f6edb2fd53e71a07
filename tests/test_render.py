"""Ride rendering: cameras, scene, HUD, video writers and ``tcoaster render`` (small images)."""
from __future__ import annotations

import argparse
import json
import sys

import cv2
import numpy as np
import pytest

from tcoaster.errors import OptionError
from tcoaster.render import cameras as cams
from tcoaster.render.hud import draw_hud, hud_layout
from tcoaster.render.raster import kernels_compiled
from tcoaster.render.ride import parse_size, render_ride, rider_pose
from tcoaster.render.scene import TrackPath, car_frames
from tcoaster.render.video import FrameWriter, output_kind

from conftest import straight

W, H = 160, 90
SMALL = {"size": (W, H), "progress": False, "quiet": True}


def _read(path) -> np.ndarray:
    return cv2.imread(str(path))[..., ::-1]


def _count_frames(path) -> tuple[int, int, int]:
    cap = cv2.VideoCapture(str(path))
    n = 0
    shape = (0, 0)
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        n += 1
        shape = frame.shape[:2]
    cap.release()
    return n, shape[1], shape[0]


# -- video ---------------------------------------------------------------------------------------
def test_mp4_h264_decodes(tmp_path):
    out = tmp_path / "ride.mp4"
    info = render_ride("default", str(out), frames=10, **SMALL)
    assert info["frames"] == 10
    assert info["encoder"] == "libx264"      # imageio-ffmpeg is a dependency
    assert _count_frames(out) == (10, W, H)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temp left


def test_mp4_fallback_mp4v(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)      # import now fails
    out = tmp_path / "ride.mp4"
    info = render_ride("default", str(out), frames=10, size=(W, H), progress=False)
    assert info["encoder"] == "mp4v"
    err = capsys.readouterr().err.strip().splitlines()
    assert len([line for line in err if "notice" in line]) == 1
    assert _count_frames(out) == (10, W, H)


def test_png_pattern_and_still(tmp_path):
    info = render_ride("default", str(tmp_path / "f_%05d.png"), frames=4, **SMALL)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"f_{i:05d}.png" for i in range(4)] and info["frames"] == 4
    still = tmp_path / "still.png"
    render_ride("default", str(still), **SMALL)           # a .png defaults to one frame
    assert _read(still).shape == (H, W, 3)
    with pytest.raises(OptionError):
        render_ride("default", str(still), frames=3, **SMALL)


def test_writer_abort_leaves_no_file(tmp_path):
    out = tmp_path / "x.mp4"
    with pytest.raises(RuntimeError):
        with FrameWriter(str(out), 32, 16, 10, quiet=True) as w:
            w.write(np.zeros((16, 32, 3), np.uint8))
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
    assert output_kind("a/%03d.png") == "pattern"
    with pytest.raises(OptionError):
        output_kind("ride.avi")


def test_writer_ffmpeg_death_is_a_clear_error(tmp_path):
    """Frames go to ffmpeg from a background thread; when ffmpeg dies mid-video, a later
    write (or the close) raises one TcoasterError naming the file, nothing hangs and the
    temporary video is removed."""
    from tcoaster.errors import TcoasterError

    out = tmp_path / "x.mp4"
    frame = np.zeros((720, 1280, 3), np.uint8)   # 2.7 MB, far more than the pipe buffer
    w = FrameWriter(str(out), 1280, 720, 30, quiet=True)
    w.write(frame)
    w._proc.kill()
    with pytest.raises(TcoasterError, match=r"x\.mp4: ffmpeg failed"):
        for _ in range(50):
            w.write(frame)
        w.close()
    assert list(tmp_path.iterdir()) == []


def test_writer_frames_survive_buffer_reuse(tmp_path):
    """The feeder copies each frame: overwriting the caller's buffer right after write()
    must not change what was encoded."""
    out = tmp_path / "y.mp4"
    buf = np.zeros((16, 32, 3), np.uint8)
    with FrameWriter(str(out), 32, 16, 10, quiet=True) as w:
        for v in (0, 255, 0, 255):
            buf[:] = v
            w.write(buf)
            buf[:] = 128     # scribbled before the feeder thread may have written it
    cap = cv2.VideoCapture(str(out))
    means = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        means.append(float(img.mean()))
    cap.release()
    assert len(means) == 4
    assert means[0] < 20 and means[1] > 235 and means[2] < 20 and means[3] > 235


def test_writer_x264_threads(tmp_path, monkeypatch):
    """``video.X264_THREADS`` (the pipeline benchmark's ``--x264-threads``) reaches ffmpeg as
    ``-threads N`` and the video still decodes frame for frame."""
    from tcoaster.render import video

    monkeypatch.setattr(video, "X264_THREADS", 1)
    seen = []
    popen = video.subprocess.Popen
    monkeypatch.setattr(video.subprocess, "Popen",
                        lambda cmd, **kw: seen.append(cmd) or popen(cmd, **kw))
    out = tmp_path / "t.mp4"
    with FrameWriter(str(out), 32, 16, 10, quiet=True) as w:
        for v in (0, 255, 0):
            w.write(np.full((16, 32, 3), v, np.uint8))
    cmd = seen[0]
    assert cmd[cmd.index("-threads") + 1] == "1" and cmd.index("-threads") > cmd.index("-i")
    cap = cv2.VideoCapture(str(out))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 3


# -- scene and cameras -----------------------------------------------------------------------------
def test_onride_track_below_horizon(tmp_path):
    out = tmp_path / "on.png"
    render_ride("default", str(out), world=False, hud=False, **SMALL)
    img = _read(out).astype(int)
    lower, upper = img[H // 2:], img[: H // 2]
    track = lower.sum(axis=2) > 30
    assert track.mean() > 0.05                                  # track pixels below the horizon
    red = (lower[..., 0] > lower[..., 1] + 30) & track          # the default style's red rails
    assert red.sum() > 0.5 * track.sum()
    assert (upper.sum(axis=2) > 30).mean() < track.mean()       # black sky, no world


def test_free_camera_limits():
    eye, yaw, pitch = cams.free_pose((0, 0.5, 0), 30.0, 89.0)
    assert pitch == 80.0 and yaw == 30.0 and eye[1] == pytest.approx(cams.FREE_EYE_HEIGHT)
    assert cams.free_pose((0, 5, 0), 0.0, -120.0)[2] == -80.0
    cam = cams.free_camera((1, -3, 2), 0.0, 89.0, aspect=16 / 9)
    fwd = -cam.view[2, :3]                                      # OpenGL: camera looks down -z
    assert np.degrees(np.arcsin(fwd[1])) == pytest.approx(80.0)
    assert cam.eye[1] == pytest.approx(cams.FREE_EYE_HEIGHT)
    np.testing.assert_allclose(cams.free_direction(90.0, 0.0), [-1, 0, 0], atol=1e-12)
    with pytest.raises(OptionError):
        cams.free_pose((0, np.nan, 0), 0, 0)


@pytest.mark.parametrize("view", cams.ORTHO_VIEWS)
def test_ortho_cameras_zoom(view):
    lo, hi = np.array([-50.0, 0.0, -20.0]), np.array([50.0, 30.0, 20.0])
    c1 = cams.ortho_camera(view, lo, hi, 16 / 9, zoom=1.0)
    c2 = cams.ortho_camera(view, lo, hi, 16 / 9, zoom=2.0)
    assert c1.kind == "orthographic"
    np.testing.assert_allclose(c1.proj[3], [0, 0, 0, 1])       # no perspective divide
    assert c2.proj[0, 0] == pytest.approx(2 * c1.proj[0, 0])    # half the visible extent
    assert c2.proj[1, 1] == pytest.approx(2 * c1.proj[1, 1])
    corners = np.array([[x, y, z, 1] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    ndc = (c1.proj @ c1.view @ corners.T).T
    assert np.all(np.abs(ndc[:, :3]) <= 1.0)                    # zoom 1 frames the box
    ndc2 = (c2.proj @ c2.view @ corners.T).T
    assert np.abs(ndc2[:, :2]).max() > 1.0
    with pytest.raises(OptionError):
        cams.ortho_camera(view, lo, hi, 1.0, zoom=0.0)


def test_ortho_render_zoom_changes_extent(tmp_path):
    boxes = []
    for zoom in (1.0, 2.0):
        out = tmp_path / f"front{zoom}.png"
        render_ride("loop", str(out), camera="front", zoom=zoom, world=False, hud=False,
                    train=False, **SMALL)
        ys, xs = np.nonzero(_read(out).sum(axis=2) > 0)
        boxes.append((xs.min(), xs.max(), ys.min(), ys.max()))
    (x0, x1, y0, y1), (u0, u1, v0, v1) = boxes
    assert 0 < y0 and y1 < H - 1 and 0 < x0 and x1 < W - 1     # zoom 1: the loop fits
    assert (y1 - y0) > 0.8 * H                                   # ... and fills the height
    assert (u0, v0) == (0, 0) and (u1, v1) == (W - 1, H - 1)     # zoom 2: it leaves the frame


def test_camera_path(tmp_path):
    kf = cams.parse_camera_path([{"t": 0, "eye": [0, 10, 0], "target": [0, 0, -10]},
                                 {"t": 2, "eye": [20, 10, 0], "target": [0, 0, -10]}])
    eye, target = cams.path_pose(kf, 1.0)
    np.testing.assert_allclose(eye, [10, 10, 0])
    np.testing.assert_allclose(cams.path_pose(kf, 5.0)[0], [20, 10, 0])     # held
    f = tmp_path / "path.json"
    f.write_text(json.dumps({"keyframes": [{"t": 0, "eye": [0, 30, 80], "target": [0, 5, 0]},
                                           {"t": 0.2, "eye": [40, 30, 80],
                                            "target": [0, 5, 0]}]}))
    dump = tmp_path / "cams.json"
    render_ride("default", str(tmp_path / "p_%02d.png"), camera_path=str(f), frames=3,
                dump_cameras=str(dump), **SMALL)
    entries = json.loads(dump.read_text())
    np.testing.assert_allclose(entries[0]["eye"], [0, 30, 80])
    np.testing.assert_allclose(entries[2]["eye"], [40 * (2 / 30) / 0.2, 30, 80], atol=1e-9)


def test_chord_train_placement():
    from tcoaster.geometry import build_table

    from tcoaster import runtime

    runtime.ensure_init()
    path = TrackPath(build_table(straight(40.0), ds=0.05))
    sf, sb, front, back = car_frames(path, 30.0, 3, 2.4, gap=0.3)
    np.testing.assert_allclose(np.linalg.norm(front - back, axis=1), 2.4, atol=1e-6)
    np.testing.assert_allclose(sf[1:], sb[:-1] - 0.3, atol=1e-9)


def test_chase_shows_the_train(tmp_path):
    def yellow(train):
        out = tmp_path / f"chase{train}.png"
        render_ride("default", str(out), camera="chase", size=(320, 180), train=train,
                    hud=False, progress=False, quiet=True)
        img = _read(out).astype(int)      # the default style's car is yellow (0.95, 0.85, 0.2)
        return int(((img[..., 0] > 120) & (img[..., 1] > 100) & (img[..., 2] < 80)).sum())

    assert yellow(True) > 50 and yellow(False) == 0


def test_dump_cameras_onride(tmp_path):
    from tcoaster.geometry import build_table
    from tcoaster.track.coaster import read_track
    from tcoaster.resources import resolve_track
    from tcoaster.styles import resolve_style

    dump = tmp_path / "cams.json"
    n = 6
    render_ride("default", str(tmp_path / "o_%03d.png"), frames=n, fps=2, dump_cameras=str(dump),
                **SMALL)
    entries = json.loads(dump.read_text())
    assert [e["frame"] for e in entries] == list(range(n))
    path = TrackPath(build_table(read_track(resolve_track("default")), ds=0.05))
    back, offset = rider_pose(resolve_style("default"))
    for e in entries:
        assert (e["width"], e["height"]) == (W, H)
        view, proj = np.array(e["view"]), np.array(e["proj"])
        assert view.shape == proj.shape == (4, 4)
        s = e["s_front"] - back
        ahead = np.append(path.point(s + cams.LOOK_AHEAD), 1.0)     # default style: the
        np.testing.assert_allclose(cams.onride_target(path, s, offset), ahead[:3])  # point
        clip = proj @ view @ ahead
        assert clip[3] > 0
        np.testing.assert_allclose(clip[:2] / clip[3], 0.0, atol=1e-3)   # image centre
        np.testing.assert_allclose(e["eye"], path.point(s) + offset * path.up(s), atol=1e-6)
    assert entries[-1]["s_front"] > entries[0]["s_front"]       # the train moves


# -- HUD -------------------------------------------------------------------------------------------
def test_hud_draws_only_in_its_boxes(tmp_path):
    img = np.full((180, 320, 3), 100, np.uint8)
    draw_hud(img, 85.0, 90.0, 1.5, -0.3, 0.2)
    changed = np.any(img != 100, axis=2)
    mask = np.zeros_like(changed)
    for x0, y0, x1, y1 in hud_layout(320, 180).values():
        mask[max(0, y0):y1, max(0, x0):x1] = True
    assert changed[mask].mean() > 0.5 and not changed[~mask].any()
    a, b = tmp_path / "hud.png", tmp_path / "nohud.png"
    render_ride("default", str(a), **SMALL)
    render_ride("default", str(b), hud=False, **SMALL)
    diff = np.any(_read(a) != _read(b), axis=2)
    assert diff.any()
    mask = np.zeros_like(diff)
    for x0, y0, x1, y1 in hud_layout(W, H).values():
        mask[max(0, y0):y1, max(0, x0):x1] = True
    assert not diff[~mask].any()


def test_no_recompile_across_frames(tmp_path):
    render_ride("default", str(tmp_path / "warm.png"), **SMALL)          # compiles
    before = kernels_compiled()
    render_ride("default", str(tmp_path / "r_%02d.png"), frames=10, **SMALL)
    render_ride("default", str(tmp_path / "c_%02d.png"), frames=3, camera="chase", lod=1,
                **SMALL)
    assert kernels_compiled() == before


# -- CLI -------------------------------------------------------------------------------------------
def _parser():
    from tcoaster.cli.render import register

    parser = argparse.ArgumentParser(prog="tcoaster")
    sub = parser.add_subparsers()
    register(sub, lambda p: p.add_argument("--arch", default="cpu"))
    return parser


def _run(argv):
    args = _parser().parse_args(argv)
    return args.func(args)


def test_cli_render(tmp_path, capsys):
    out = tmp_path / "cli.mp4"
    assert _run(["render", "default", "-o", str(out), "--size", "96x54", "--frames", "3",
                 "--camera", "chase", "--no-train"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert _count_frames(out) == (3, 96, 54)
    assert _run(["render", "default", "-o", str(tmp_path / "f.png"), "--size", "64x36",
                 "--camera", "free", "--eye", "0", "-5", "0", "--yaw", "10", "--pitch", "95",
                 "--no-world", "-q", "--ssaa", "2", "--lod", "2",
                 "--dump-cameras", str(tmp_path / "d.json")]) == 0
    e = json.loads((tmp_path / "d.json").read_text())[0]
    assert e["eye"][1] == pytest.approx(cams.FREE_EYE_HEIGHT)


@pytest.mark.parametrize("argv, text", [
    (["--size", "12x"], "--size"),
    (["--size", "0x10"], "--size"),
    (["--camera", "drone"], "--camera"),
    (["--lod", "7"], "--lod"),
    (["--ssaa", "3"], "--ssaa"),
    (["--fps", "0"], "--fps"),
    (["--dump-cameras", "/nonexistent/dir/c.json"], "--dump-cameras"),
    (["--camera", "free", "--yaw", "10"], "--eye"),
    (["--start", "500"], "--start: 500 s is past the ride's end (completed at 75.8"),
    (["--start", "20", "--end", "10"], "--end: expected a time after --start (20 s)"),
    (["--start", "-1"], "--start"),
    (["--end", "5", "--duration", "2"], "--end"),
    (["--fps", "1e9"], "--fps: expected at most 1000 frames per second"),
    (["--fps", "1000", "--duration", "2000"],
     "--fps: expected at most 1000000 frames in the video, found 2000000"),
    (["--start", "1e9"], "--start: expected a video ending before ride time 1e+07 s"),
    (["--start", "nan"], "--start: expected a finite number, found nan"),
])
def test_cli_errors(tmp_path, argv, text):
    with pytest.raises(OptionError) as err:
        _run(["render", "default", "-o", str(tmp_path / "x.mp4")] + argv)
    assert text in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.parametrize("content, text", [
    ("{not json", "expected JSON"),
    ("[]", "non-empty list"),
    ('[{"t": 0, "eye": [0, 1], "target": [0, 0, 0]}]', "keyframes[0].eye"),
    ('[{"t": 1, "eye": [0, 1, 2], "target": [0, 0, 0]},'
     ' {"t": 1, "eye": [0, 1, 2], "target": [0, 0, 0]}]', "keyframes[1].t"),
    ('[{"eye": [0, 1, 2], "target": [0, 0, 0]}]', "keyframes[0]"),
])
def test_cli_bad_camera_path(tmp_path, content, text):
    f = tmp_path / "path.json"
    f.write_text(content)
    with pytest.raises(OptionError) as err:
        _run(["render", "default", "-o", str(tmp_path / "x.png"), "--camera-path", str(f)])
    assert text in str(err.value) and "\n" not in str(err.value)


def test_parse_size():
    assert parse_size("1280x720") == (1280, 720)
    for bad in ("1280", "ax7", "-5x5", "1x2x3"):
        with pytest.raises(OptionError):
            parse_size(bad)


# -- stills --------------------------------------------------------------------------------------
def test_render_stills_equal_the_rendered_frames(tmp_path):
    """A still at t is pixel for pixel the PNG-sequence frame at that time (same options,
    HUD and train included), whatever order the times come in."""
    from tcoaster.render import render_stills

    render_ride("default", str(tmp_path / "f_%03d.png"), frames=31, fps=10.0, **SMALL)
    stills = render_stills("default", [3.0, 0.0, 1.7], size=(W, H), hud=True)
    assert [s.shape for s in stills] == [(H, W, 3)] * 3
    for still, f in zip(stills, (30, 0, 17)):
        assert still.dtype == np.uint8
        np.testing.assert_array_equal(still, _read(tmp_path / f"f_{f:03d}.png"))
    assert not np.array_equal(stills[0], stills[1])      # the train has moved
    with pytest.raises(OptionError, match="ride times"):
        render_stills("default", [-1.0], size=(W, H))
    with pytest.raises(OptionError, match="unknown option"):
        render_stills("default", [1.0], size=(W, H), fps=3)


def test_render_window_starts_at_start(tmp_path):
    """--start/--end: only the window's frames are drawn, at ride times start + f / fps,
    each the same image as a still at that time (the simulator ran from the station)."""
    from tcoaster.render import render_stills

    dump = tmp_path / "cams.json"
    assert _run(["render", "default", "-o", str(tmp_path / "w_%02d.png"), "--size",
                 f"{W}x{H}", "--fps", "10", "--start", "33", "--end", "33.5", "-q",
                 "--dump-cameras", str(dump)]) == 0
    assert sorted(p.name for p in tmp_path.glob("w_*.png")) == [f"w_{i:02d}.png"
                                                               for i in range(5)]
    entries = json.loads(dump.read_text())
    assert [e["t"] for e in entries] == pytest.approx([33.0, 33.1, 33.2, 33.3, 33.4])
    still = render_stills("default", [33.0 + 4 / 10], size=(W, H), hud=True)[0]
    np.testing.assert_array_equal(still, _read(tmp_path / "w_04.png"))


def test_first_drop_time():
    """The crest of the first drop: the front's highest point before the biggest descent
    (the default track's lift tops out at y = 32 m about 31 s into the ride), not a
    constant."""
    from tcoaster.render.ride import drop_crest_time, first_drop_time

    t = np.linspace(0.0, 10.0, 1001)
    y = np.interp(t, [0, 2, 3, 4, 6, 7, 10], [0, 5, 1, 1, 20, 0, 0])   # a bump, then the drop
    assert drop_crest_time(t, y) == pytest.approx(6.0)
    assert drop_crest_time(t, np.zeros_like(t)) == 0.0
    assert 30.0 < first_drop_time("default") < 32.0
