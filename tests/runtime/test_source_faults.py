"""Faults (issue 7): bad files in replays, and a camera that stalls, fails or disappears."""

from __future__ import annotations

import gc
import logging
import os
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from pydantic import ValidationError
from support.realsense import needs_rs, rs

from edge.config import SourceConfig
from edge.source import (
    BadFrame,
    EndOfStream,
    RealSenseSource,
    SourceError,
    SourceLost,
    SourceTimeout,
    decode_image,
    open_source,
    write_recording,
)


def _texture(seed: int, h: int = 96, w: int = 128) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def _jpeg(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", img)
    assert ok
    return buf.tobytes()


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img)
    assert ok
    return buf.tobytes()


# --------------------------------------------------------------------------- bad frames in replays


@pytest.fixture
def messy_folder(tmp_path: Path) -> Path:
    """Good, bad and odd images, generated here; names give the natural order."""
    good = _texture(1)
    jpg = _jpeg(_texture(2))
    grey = np.tile(np.arange(128, dtype=np.uint8), (96, 1))
    deep = np.full((96, 128), 30000, np.uint16)
    deep[:, :64] = 65535
    files = {
        "00_good.png": _png(good),
        "01_truncated.jpg": jpg[: len(jpg) // 2],
        "02_corrupt.jpg": b"\xff\xd8\xff\xe0" + np.random.default_rng(3).bytes(3000) + b"\xff\xd9",
        "03_empty.png": b"",
        "04_text.jpg": b"this is a text file with an image extension\n",
        "05_tiny.png": _png(_texture(4, 32, 48)),
        "06_grey.png": _png(grey),
        "07_deep.png": _png(deep),
        "08_big.jpg": _jpeg(_texture(5, 200, 300)),
        "09_truncated.png": _png(_texture(6))[:900],
        "10_good.jpg": jpg,
        "notes.txt": b"not an image extension: ignored, not a bad frame",
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    return tmp_path


BAD = {
    "01_truncated.jpg": "truncated JPEG",
    "02_corrupt.jpg": "not a decodable image",
    "03_empty.png": "zero-byte",
    "04_text.jpg": "not a decodable image",
    "05_tiny.png": "too small",
    "09_truncated.png": "truncated PNG",
}
GOOD = ["00_good.png", "06_grey.png", "07_deep.png", "08_big.jpg", "10_good.jpg"]


def test_read_raises_badframe_naming_file_and_reason(messy_folder):
    src = open_source(SourceConfig(path=messy_folder))
    seen_good, seen_bad = [], {}
    while True:
        try:
            f = src.read()
        except BadFrame as e:
            seen_bad[e.name] = e.reason
            assert e.name in str(e) and e.reason in str(e)
            continue
        except EndOfStream:
            break
        seen_good.append(f)
    src.close()
    assert [f.name for f in seen_good] == GOOD
    assert set(seen_bad) == set(BAD)
    for name, words in BAD.items():
        assert words in seen_bad[name], (name, seen_bad[name])
    assert src.bad_frames == len(BAD)
    # seq is the index in the sorted file list, so skipped files leave gaps
    assert [f.seq for f in seen_good] == [0, 6, 7, 8, 10]


def test_iteration_skips_bad_frames_with_one_log_line_each(messy_folder, caplog):
    with caplog.at_level(logging.WARNING, logger="edge.source"), open_source(SourceConfig(path=messy_folder)) as src:
        frames = list(src)
    assert [f.name for f in frames] == GOOD
    assert src.bad_frames == len(BAD)
    lines = [r.getMessage() for r in caplog.records if r.name == "edge.source" and r.levelno == logging.WARNING]
    assert len(lines) == len(BAD)
    for name in BAD:
        assert sum(name in line for line in lines) == 1


def test_grey_and_16_bit_images_are_normalised(messy_folder):
    with open_source(SourceConfig(path=messy_folder)) as src:
        frames = {f.name: f for f in src}
    grey = frames["06_grey.png"].bgr
    assert grey.shape == (96, 128, 3) and grey.dtype == np.uint8
    np.testing.assert_array_equal(grey[:, :, 0], grey[:, :, 2])
    np.testing.assert_array_equal(grey[0, :, 1], np.arange(128))
    deep = frames["07_deep.png"].bgr
    assert deep.dtype == np.uint8 and deep.shape == (96, 128, 3)
    assert np.all(deep[:, :64] == 255) and np.all(deep[:, 64:] == 117)  # linear: round(v / 257)
    assert frames["08_big.jpg"].bgr.shape == (200, 300, 3)


def test_truncated_jpeg_is_caught_before_libjpeg_sees_it(capfd):
    data = _jpeg(_texture(9))
    with pytest.raises(BadFrame, match="truncated JPEG") as e:
        decode_image(data[: len(data) - 500], "cut.jpg")
    assert e.value.name == "cut.jpg"
    err = capfd.readouterr().err
    assert "Corrupt JPEG" not in err and "Premature end" not in err
    # trailing zero padding after the end marker is still a whole JPEG
    assert decode_image(data + b"\x00" * 16, "padded.jpg").shape == (96, 128, 3)


def test_unsupported_pixel_types_are_bad_frames(tmp_path):
    f32 = tmp_path / "float.tiff"
    assert cv2.imwrite(str(f32), np.ones((80, 80), np.float32))
    with pytest.raises(BadFrame, match="unsupported pixel type"):
        decode_image(f32.read_bytes(), f32.name)


def test_bad_frame_in_the_middle_of_a_loop_does_not_stop_it(tmp_path):
    (tmp_path / "1.png").write_bytes(_png(_texture(1)))
    (tmp_path / "2.png").write_bytes(b"")
    with open_source(SourceConfig(path=tmp_path, loop=True)) as src:
        got = []
        for f in src:
            got.append(f.seq)
            if len(got) == 3:
                break
    assert got == [0, 2, 4]
    assert src.bad_frames == 2


# --------------------------------------------------------------------------- a scripted fake camera


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        assert dt >= 0
        self.now += dt


class FakeCamera:
    """A camera whose behaviour the test switches: 'stream', 'stall', 'raise', or unplugged.

    Frame numbers restart at 0 on every pipeline start, as a real camera's do.
    Time is the fake clock (stalls advance it by the wait) or real time with clock=None.
    """

    def __init__(self, clock: FakeClock | None = None) -> None:
        self.clock = clock
        self.present = True
        self.mode = "stream"
        self.starts = 0
        self.active = 0
        self.attempts: list[float] = []  # clock at each connect attempt (device listing)
        self.colour = FakeColourSensor()

    def now(self) -> float:
        return self.clock() if self.clock else time.monotonic()

    def wait(self, ms: int) -> None:
        if self.clock:
            self.clock.sleep(ms / 1000)
        else:
            time.sleep(ms / 1000)

    def serials(self) -> list[str]:
        self.attempts.append(self.now())
        return ["8765"] if self.present else []

    def factory(self) -> FakePipeline:
        return FakePipeline(self)


class FakeColourSensor:
    """The colour sensor's option and auto-exposure ROI calls, recorded; ``refuse`` makes them raise."""

    def __init__(self) -> None:
        self.options: list[tuple[object, float]] = []
        self.rois: list[tuple[int, int, int, int]] = []
        self.refuse = False

    def supports(self, opt) -> bool:
        return True

    def set_option(self, opt, value: float) -> None:
        if self.refuse:
            raise RuntimeError("set_xu(ctrl=1) failed! Last Error: Input/output error")
        self.options.append((opt, value))

    def as_roi_sensor(self) -> FakeColourSensor:
        return self

    def set_region_of_interest(self, roi) -> None:
        if self.refuse:
            raise RuntimeError("failed to set auto-exposure ROI")
        self.rois.append((roi.min_x, roi.min_y, roi.max_x, roi.max_y))


class _Frame:
    def __init__(self, number: int, img: np.ndarray) -> None:
        self.number, self.img = number, img

    def __bool__(self) -> bool:
        return True

    def get_data(self) -> np.ndarray:
        return self.img

    def get_frame_number(self) -> int:
        return self.number

    def get_timestamp(self) -> float:
        return time.time() * 1000.0

    def get_frame_timestamp_domain(self):
        return rs.timestamp_domain.global_time


class _Frameset:
    def __init__(self, frame: _Frame) -> None:
        self.frame = frame

    def get_color_frame(self) -> _Frame:
        return self.frame

    def get_depth_frame(self):
        return None


class FakePipeline:
    """Stands in for rs.pipeline: start / try_wait_for_frames / stop, driven by a FakeCamera."""

    def __init__(self, cam: FakeCamera) -> None:
        self.cam = cam
        self.started = False
        self.number = 0

    def start(self, cfg):
        assert isinstance(cfg, rs.config)
        if not self.cam.present:
            raise RuntimeError("No device connected")
        self.cam.starts += 1
        self.cam.active += 1
        self.started = True
        cam = self.cam
        intr = SimpleNamespace(width=128, height=96, fx=100.0, fy=100.0, ppx=63.5, ppy=47.5)
        stream = SimpleNamespace(format=lambda: rs.format.bgr8, get_intrinsics=lambda: intr, fps=lambda: 30)
        stream.as_video_stream_profile = lambda: stream
        device = SimpleNamespace(is_connected=lambda: cam.present, supports=lambda info: True,
                                 get_info=lambda info: "8765", first_color_sensor=lambda: cam.colour)
        return SimpleNamespace(get_device=lambda: device, get_stream=lambda kind: stream)

    def try_wait_for_frames(self, timeout_ms: int):
        assert self.started, "waiting on a pipeline that is not started"
        if not self.cam.present or self.cam.mode == "stall":
            self.cam.wait(timeout_ms)
            return False, None
        if self.cam.mode == "raise":
            raise RuntimeError("USB transfer failed")
        img = np.full((96, 128, 3), self.number % 256, np.uint8)
        fs = _Frameset(_Frame(self.number, img))
        self.number += 1
        return True, fs

    def stop(self) -> None:
        if not self.started:
            raise RuntimeError("stop() cannot be called before start()")
        self.started = False
        self.cam.active -= 1


def _fake_source(cam: FakeCamera, clock: FakeClock | None = None, **cfg) -> RealSenseSource:
    cfg.setdefault("timeout_ms", 100)
    kw = {"clock": clock, "sleep": clock.sleep} if clock else {}
    return RealSenseSource(SourceConfig(kind="realsense", **cfg), pipeline_factory=cam.factory,
                           device_query=cam.serials, **kw)


@needs_rs
def test_stalled_camera_times_out_promptly_restarts_and_resumes():
    cam = FakeCamera()  # real time: promptness is measured on the wall clock
    src = _fake_source(cam, timeout_ms=100, stall_restart_after=3)
    seqs = [src.read().seq for _ in range(3)]
    assert seqs == [0, 1, 2]
    assert src.intrinsics is not None and src.intrinsics.fx == 100.0
    cam.mode = "stall"
    for k in range(3):
        t0 = time.monotonic()
        with pytest.raises(SourceTimeout, match="no frame within 100 ms"):
            src.read()
        assert time.monotonic() - t0 < 0.1 + 0.15, k  # margin for a loaded CPU
    assert cam.active == 0  # third timeout in a row: pipeline stopped for a restart
    cam.mode = "stream"
    f = src.read()
    assert cam.starts == 2 and cam.active == 1
    assert f.seq == 3  # the restarted camera counts from 0 again; seq carries on
    assert f.bgr[0, 0, 0] == 0  # and it is the restarted camera's first frame: none dropped
    assert [src.read().seq for _ in range(2)] == [4, 5]
    assert src.timeouts == 3
    src.close()
    assert cam.active == 0


@needs_rs
def test_camera_error_mid_stream_is_lost_then_reconnects():
    cam = FakeCamera()
    src = _fake_source(cam, timeout_ms=100, reconnect_backoff_s=(0.05, 0.2))
    assert src.read().seq == 0
    cam.mode = "raise"
    t0 = time.monotonic()
    with pytest.raises(SourceLost, match="USB transfer failed"):
        src.read()
    assert time.monotonic() - t0 < 0.1
    assert cam.active == 0  # failed pipeline stopped
    cam.mode = "stream"
    deadline = time.monotonic() + 2.0
    while True:
        try:
            f = src.read()
            break
        except SourceLost:
            assert time.monotonic() < deadline, "no reconnect"
    assert f.seq == 1 and cam.starts == 2 and src.reconnects == 1
    src.close()
    assert cam.active == 0


@needs_rs
def test_unplugged_camera_reconnects_with_capped_exponential_backoff():
    clock = FakeClock()
    cam = FakeCamera(clock)
    src = _fake_source(cam, clock, timeout_ms=100, reconnect_backoff_s=(0.5, 4.0))
    assert src.read().seq == 0
    cam.present = False
    t_loss = clock()
    with pytest.raises(SourceLost, match="disconnected"):
        src.read()
    assert clock() - t_loss == pytest.approx(0.1, abs=0.002)  # within timeout_ms
    cam.attempts.clear()
    t_lost = clock()
    while len(cam.attempts) < 6:
        t0 = clock()
        with pytest.raises(SourceLost):
            src.read()
        assert clock() - t0 <= 0.1 + 1e-9  # every read returns within timeout_ms
    gaps = np.diff([t_lost, *cam.attempts])
    np.testing.assert_allclose(gaps, [0.5, 1.0, 2.0, 4.0, 4.0, 4.0], atol=0.101)
    # plugged back: frames return at the next scheduled attempt, seq carries on
    cam.present = True
    t_back = clock()
    while True:
        try:
            f = src.read()
            break
        except SourceLost:
            assert clock() - t_back <= 4.0 + 0.2
    assert f.seq == 1 and f.bgr.shape == (96, 128, 3)
    # a delivered frame resets the backoff: the next loss retries after the first delay again
    cam.present = False
    with pytest.raises(SourceLost):
        src.read()
    cam.attempts.clear()
    t_lost = clock()
    while not cam.attempts:
        with pytest.raises(SourceLost):
            src.read()
    assert cam.attempts[0] - t_lost == pytest.approx(0.5, abs=0.101)
    src.close()
    assert cam.active == 0


@needs_rs
def test_camera_absent_at_start_is_retried_not_fatal():
    clock = FakeClock()
    cam = FakeCamera(clock)
    cam.present = False
    src = _fake_source(cam, clock, reconnect_backoff_s=(0.2, 1.0))  # constructing does not raise
    with pytest.raises(SourceLost, match="no RealSense camera connected"):
        src.read()
    cam.present = True
    for _ in range(20):
        try:
            assert src.read().seq == 0
            break
        except SourceLost:
            pass
    else:
        pytest.fail("never connected")
    src.close()


@needs_rs
def test_no_real_camera_read_is_prompt_and_lost():
    """The real librealsense path on a machine without a camera: SourceLost, never a 15 s hang."""
    if len(rs.context().query_devices()) > 0:
        pytest.skip("a RealSense camera is connected")
    threads = set(threading.enumerate())
    src = open_source(SourceConfig(kind="realsense", timeout_ms=150, reconnect_backoff_s=(0.05, 0.1)))
    for _ in range(3):
        t0 = time.monotonic()
        with pytest.raises(SourceLost, match="no RealSense camera"):
            src.read()
        assert time.monotonic() - t0 < 0.15 + 0.25
    src.close()
    with pytest.raises(SourceError, match="closed"):
        src.read()
    assert set(threading.enumerate()) == threads


# --------------------------------------------------------------------------- faults on the real playback path


class FlakyPipeline:
    """A real rs.pipeline that raises on its n-th try_wait_for_frames (a camera failing mid-stream)."""

    def __init__(self, fail_at: int | None) -> None:
        self.pipe = rs.pipeline()
        self.fail_at = fail_at
        self.waits = 0

    def start(self, cfg):
        return self.pipe.start(cfg)

    def try_wait_for_frames(self, timeout_ms: int):
        self.waits += 1
        if self.fail_at is not None and self.waits == self.fail_at:
            raise RuntimeError("simulated: device disconnected during streaming")
        return self.pipe.try_wait_for_frames(timeout_ms)

    def stop(self) -> None:
        self.pipe.stop()


@needs_rs
def test_recording_failure_mid_stream_resumes_without_loss_or_repeat(tmp_path):
    frames = [_texture(20 + i, 72, 96) for i in range(10)]
    path = write_recording(frames, tmp_path / "flaky.db3", fps=30)
    made: list[FlakyPipeline] = []

    def factory() -> FlakyPipeline:
        made.append(FlakyPipeline(fail_at=5 if not made else None))
        return made[-1]

    src = RealSenseSource(SourceConfig(path=path, realtime=False, reconnect_backoff_s=(0.02, 0.1)),
                          file=path, pipeline_factory=factory)
    got, lost = [], 0
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            got.append(src.read())
        except SourceLost:
            lost += 1
        except EndOfStream:
            break
    src.close()
    assert lost >= 1 and len(made) == 2
    assert [f.seq for f in got] == list(range(10))  # restarted playback skips what was delivered
    for f, ref in zip(got, frames, strict=True):
        np.testing.assert_array_equal(f.bgr, ref)


def _native_threads() -> int:
    return len(os.listdir("/proc/self/task"))


@needs_rs
def test_close_leaves_no_threads_behind(tmp_path):
    path = write_recording([_texture(i, 72, 96) for i in range(5)], tmp_path / "t.db3", fps=30)
    py_threads = set(threading.enumerate())
    counts = []
    for _ in range(3):
        src = open_source(SourceConfig(path=path, realtime=False))
        assert len(list(src)) == 5
        src.close()
        del src
        gc.collect()
        # librealsense joins its workers shortly after stop(): wait until the count settles
        deadline = time.monotonic() + 2.0
        last, steady = _native_threads(), 0
        while time.monotonic() < deadline and steady < 3 and not (counts and last <= counts[0]):
            time.sleep(0.05)
            n = _native_threads()
            steady = steady + 1 if n == last else 0
            last = n
        counts.append(last)
    assert set(threading.enumerate()) == py_threads  # no Python thread started by the source
    assert counts[1] <= counts[0] and counts[2] <= counts[0], counts  # native threads do not pile up


# --------------------------------------------------------------------------- exposure in the field

@needs_rs
def test_the_live_camera_keeps_its_rate_and_meters_the_ground_after_every_start():
    clock = FakeClock()
    cam = FakeCamera(clock)
    src = _fake_source(cam, clock, reconnect_backoff_s=(0.2, 1.0))
    assert src.read().seq == 0
    # 128 x 96 colour frames: the default region is the lower 60 % (y from 0.4 of the height)
    assert cam.colour.options == [(rs.option.auto_exposure_priority, 0.0)]
    assert cam.colour.rois == [(0, 38, 127, 95)]
    cam.present = False  # unplugged, then back: the settings are made again on the new start
    with pytest.raises(SourceLost):
        src.read()
    cam.present = True
    for _ in range(50):
        try:
            src.read()
            break
        except SourceLost:
            pass
    assert cam.starts == 2 and len(cam.colour.options) == 2 and cam.colour.rois == [(0, 38, 127, 95)] * 2
    src.close()


@needs_rs
def test_exposure_settings_follow_the_config():
    cam = FakeCamera()
    src = _fake_source(cam, auto_exposure_priority=True, exposure_roi=None)
    src.read()
    assert cam.colour.options == [(rs.option.auto_exposure_priority, 1.0)] and cam.colour.rois == []
    src.close()


@needs_rs
def test_a_camera_that_refuses_the_exposure_settings_streams_on(caplog):
    cam = FakeCamera()
    cam.colour.refuse = True
    with caplog.at_level(logging.WARNING, logger="edge.source"):
        src = _fake_source(cam)
        assert [src.read().seq for _ in range(3)] == [0, 1, 2]
    text = caplog.text
    assert "source.auto_exposure_priority not set" in text and "source.exposure_roi not set" in text
    src.close()


@pytest.mark.parametrize("roi", [(0.0, 0.5, 1.0, 0.5), (-0.1, 0.0, 1.0, 1.0), (0.0, 0.0, 1.2, 1.0), (0.6, 0.0, 0.4, 1.0)])
def test_an_exposure_region_outside_the_frame_is_refused_naming_the_field(roi):
    with pytest.raises(ValidationError) as e:
        SourceConfig(kind="realsense", exposure_roi=roi)
    assert "exposure_roi" in str(e.value)
