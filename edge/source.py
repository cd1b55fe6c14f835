"""Frame sources: a RealSense D435i, or replay of an image folder, a video file or a recording.

Every source yields :class:`Frame` objects through one interface (:class:`Source`):
``read()`` returns the next frame or raises a :class:`SourceError` subclass; iterating a
source skips :class:`BadFrame` (one log line each) and stops at :class:`EndOfStream`.

Kinds (chosen by :func:`open_source`):

- ``realsense``: a live D435i through pyrealsense2, colour as BGR8 at ``width x height @ fps``,
  optional depth aligned to colour. A stalled camera raises :class:`SourceTimeout` after
  ``timeout_ms``; an unplugged or failed one raises :class:`SourceLost`, and the following
  ``read()`` calls reconnect with exponential backoff between the two
  ``reconnect_backoff_s`` bounds. After ``stall_restart_after`` timeouts in a row the pipeline
  is restarted. No Python thread is started; ``read()`` blocks for at most ``timeout_ms``
  (plus the time one reconnect attempt takes).
- ``replay`` of a librealsense recording (``.db3``; ``.bag`` where the library reads it): played
  with ``set_real_time(False)`` through the same code as the live camera, paced in Python.
- ``replay`` of an image folder: files with an image extension, sorted naturally (``2.png``
  before ``10.png``); other files are ignored (counted in one log line at open).
- ``replay`` of a video file (``cv2.VideoCapture``) or of a single image.

Frame numbers and times (``Frame.seq``, ``Frame.stamp_ns``):

- seq is the source's own frame number (image: index in the sorted file list, from 0; video:
  frame index, from 0; RealSense: the librealsense frame number), kept strictly increasing
  over the life of the source: a loop or a camera restart continues after the last number.
  Gaps mean frames skipped (bad files) or dropped (camera).
- images: ``stamp_ns = seq * 1e9 / (rate_hz or fps)`` -- a fixed-rate clock from 0.
  video: ``CAP_PROP_POS_MSEC`` of the frame. recording: the recorded frame time (ms -> ns).
  live camera: the librealsense timestamp when its domain is global/system time (host
  CLOCK_REALTIME), else the host's CLOCK_REALTIME when the frame was received.
  Looping continues the clock: the first frame of the next pass comes one frame period
  after the last one.

Pacing: with ``rate_hz`` a replay delivers frame k no earlier than ``start + k / rate_hz``
(sleeps relative to the first read, so no drift; images pace by their rate-clock stamps, so a
skipped bad file keeps its slot). Without it, videos and recordings follow their recorded
times when ``realtime`` is true; images (and ``realtime = false``) go as fast as read. Pacing
never changes ``stamp_ns``: a video or recording keeps its recorded times at any rate_hz.
``rate_hz`` is ignored by the live camera. A source is meant to be read from one thread.

Bad input in image replays (raised from ``read()`` as ``BadFrame(name, reason)``, counted in
``Source.bad_frames``): zero-byte files, undecodable or non-image content, a JPEG without its
end-of-image marker (truncated; OpenCV would decode it partially or print libjpeg warnings),
a PNG without its IEND chunk, unsupported pixel types, and images with a side under
``MIN_SIDE`` px. Accepted and normalised (documented behaviour): grey and grey+alpha images
become 3-channel BGR, BGRA drops alpha, 16-bit images are scaled linearly to 8 bits
(``round(v / 257)``, so 65535 -> 255; no per-image gain). Frames may differ in size from
frame to frame (any size with both sides >= ``MIN_SIDE``): every frame carries its own shape.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from edge.camera import d435i_intrinsics
from edge.config import SourceConfig
from edge.types import Frame, Intrinsics

log = logging.getLogger(__name__)

MIN_SIDE = 64
"""Least image width and height accepted from a replay, px."""

IMAGE_EXTENSIONS = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm", ".pnm"})
VIDEO_EXTENSIONS = frozenset({".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v", ".mpg", ".mpeg", ".mjpeg", ".mjpg"})
RECORDING_EXTENSIONS = frozenset({".db3", ".bag"})
MCAP_EXTENSION = ".mcap"

_REALSENSE_HINT = "install the extra: pip install 'croprow-edge[realsense]' (it also needs the system libusb-1.0, Debian package libusb-1.0-0)"


# --------------------------------------------------------------------------- data types


class SourceError(Exception):
    """A frame source problem, worded for the user (file, device or field named)."""


class SourceTimeout(SourceError):
    """No frame arrived within SourceConfig.timeout_ms; the camera is still there."""


class SourceLost(SourceError):
    """The camera is gone (unplugged, failed); later read() calls reconnect with backoff."""


class EndOfStream(SourceError):
    """A replay has no more frames."""


class SourceFatal(SourceError):
    """The source can never yield a usable frame (e.g. a replay whose every file is bad)."""


class BadFrame(SourceError):
    """One unusable frame (corrupt, truncated, too small); the next read() may succeed."""

    def __init__(self, name: str, reason: str):
        super().__init__(f"{name}: {reason}")
        self.name = name
        self.reason = reason


class Source(ABC):
    """A stream of Frames.

    ``read()`` returns the next frame or raises SourceTimeout, SourceLost, BadFrame or
    EndOfStream; iteration yields frames, skips BadFrame (logging one line each) and ends at
    EndOfStream (SourceTimeout/SourceLost propagate). ``bad_frames`` counts BadFrames raised.
    """

    name: str = "source"

    def __init__(self) -> None:
        self.bad_frames = 0
        self._closed = False

    @abstractmethod
    def _read(self) -> Frame: ...

    def _close(self) -> None:  # noqa: B027 - optional hook
        """Release what the source holds (called once)."""

    def read(self) -> Frame:
        if self._closed:
            raise SourceError(f"{self.name}: source is closed")
        try:
            return self._read()
        except BadFrame:
            self.bad_frames += 1
            raise

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[Frame]:
        while True:
            try:
                yield self.read()
            except BadFrame as e:
                log.warning("skipping bad frame %s", e)
            except EndOfStream:
                return


# --------------------------------------------------------------------------- helpers


def natural_key(name: str) -> list[Any]:
    """Sort key for file names that orders embedded numbers by value (2.png before 10.png)."""
    return [(0, int(t), t) if t.isdigit() else (1, t.lower(), t) for t in re.split(r"(\d+)", name) if t]


def backoff_delay(attempt: int, bounds: tuple[float, float]) -> float:
    """Delay before reconnect attempt ``attempt`` (0 = first), s: ``min(hi, lo * 2**attempt)``."""
    lo, hi = bounds
    return min(hi, lo * 2.0 ** min(attempt, 60))


class Pacer:
    """Sleeps so that frames leave a replay at a fixed rate or at their recorded times.

    ``rate_hz``: frame k (counted from the first wait) is released at ``t0 + k / rate_hz``.
    Else with ``follow_stamps``: a frame is released at ``t0 + (stamp - stamp0)``. Else no pacing.
    Targets are relative to the first frame, so sleeping never accumulates drift.
    """

    def __init__(self, rate_hz: float | None, follow_stamps: bool,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep):
        self.rate_hz = rate_hz
        self.follow_stamps = follow_stamps
        self._clock, self._sleep = clock, sleep
        self._t0: float | None = None
        self._stamp0 = 0
        self._k = 0

    def wait(self, stamp_ns: int) -> None:
        if self.rate_hz is None and not self.follow_stamps:
            return
        now = self._clock()
        if self._t0 is None:
            self._t0, self._stamp0, self._k = now, stamp_ns, 1
            return
        if self.rate_hz is not None:
            target = self._t0 + self._k / self.rate_hz
        else:
            target = self._t0 + max(0, stamp_ns - self._stamp0) / 1e9
        self._k += 1
        if target > now:
            self._sleep(target - now)


def _to_bgr8(img: np.ndarray, name: str) -> np.ndarray:
    """Normalise a decoded image to (H, W, 3) uint8 BGR (see the module docstring)."""
    if img.dtype == np.uint16:
        img = np.round(img.astype(np.float32) / 257.0).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise BadFrame(name, f"unsupported pixel type {img.dtype} (need 8- or 16-bit)")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.ndim == 3 and img.shape[2] == 2:  # grey + alpha
        img = cv2.cvtColor(np.ascontiguousarray(img[:, :, 0]), cv2.COLOR_GRAY2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    elif not (img.ndim == 3 and img.shape[2] == 3):
        raise BadFrame(name, f"unsupported image shape {img.shape}")
    h, w = img.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise BadFrame(name, f"image too small ({w}x{h} px; need both sides >= {MIN_SIDE})")
    return np.ascontiguousarray(img)


MAX_PIXELS = 4096 * 4096
"""Largest decoded frame accepted, pixels (a D435i colour frame is at most 1920x1080). Checked
from the file header before decoding for PNG and JPEG, so a small file that claims a huge
image (a decompression bomb) never allocates it."""


def _header_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG or JPEG header without decoding; None for other formats."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24 and data[12:16] == b"IHDR":
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data[:2] != b"\xff\xd8":
        return None
    i, n = 2, len(data)
    while i + 9 < n:
        if data[i] != 0xFF:
            i += 1
            continue
        marker = data[i + 1]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7 or marker == 0xFF:
            i += 1 if marker == 0xFF else 2
            continue
        length = int.from_bytes(data[i + 2:i + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):  # start of frame
            return int.from_bytes(data[i + 7:i + 9], "big"), int.from_bytes(data[i + 5:i + 7], "big")
        i += 2 + length
    return None


#: cv2 flags for decoding a JPEG at 1/k of its size in the DCT (libjpeg scaling: ceil(side / k) px)
_REDUCED_FLAGS = {8: cv2.IMREAD_REDUCED_COLOR_8, 4: cv2.IMREAD_REDUCED_COLOR_4, 2: cv2.IMREAD_REDUCED_COLOR_2}

DecodeNeed = Callable[[int, int], tuple[int, int]]
"""(full width, full height) -> the least (width, height), px, the frame's consumer needs from it."""


def reduction_for(size: tuple[int, int], need: tuple[int, int]) -> int:
    """Largest JPEG reduction k in (8, 4, 2) whose decoded size (ceil(w / k), ceil(h / k)) still
    covers ``need`` (w, h) on both sides; 1 when none does."""
    w, h = size
    for k in (8, 4, 2):
        if -(-w // k) >= need[0] and -(-h // k) >= need[1]:
            return k
    return 1


def decode_image(data: bytes, name: str, max_pixels: int = MAX_PIXELS, need: DecodeNeed | None = None) -> np.ndarray:
    """Decode an encoded image file to (H, W, 3) uint8 BGR; BadFrame(name, reason) when unusable
    (including an image of more than ``max_pixels`` pixels, refused before decoding where the
    format's header tells its size).

    ``need``: for a JPEG, the frame is decoded straight at 1/2, 1/4 or 1/8 of its size
    (``cv2.IMREAD_REDUCED_COLOR_*``, scaled in the DCT: cheaper than a full decode and a resize)
    when that still covers ``need(w, h)``; the result is then the smaller image."""
    if len(data) == 0:
        raise BadFrame(name, "zero-byte file")
    size = _header_size(data)
    if size is not None and size[0] * size[1] > max_pixels:
        raise BadFrame(name, f"image too large ({size[0]}x{size[1]} px; at most {max_pixels} pixels)")
    if data[:2] == b"\xff\xd8" and not data.rstrip(b"\x00\r\n\t ").endswith(b"\xff\xd9"):
        raise BadFrame(name, "truncated JPEG (no end-of-image marker 0xFFD9)")
    if data[:8] == b"\x89PNG\r\n\x1a\n" and b"IEND" not in data[-64:]:
        raise BadFrame(name, "truncated PNG (no IEND chunk)")
    flag = cv2.IMREAD_UNCHANGED
    if need is not None and size is not None and data[:2] == b"\xff\xd8":
        k = reduction_for(size, need(*size))
        if k > 1:
            flag = _REDUCED_FLAGS[k]
    try:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), flag)
    except cv2.error as e:
        raise BadFrame(name, f"cannot decode image: {str(e).strip().splitlines()[-1]}") from None
    if img is None:
        raise BadFrame(name, "not a decodable image (corrupt or not an image file)")
    if img.shape[0] * img.shape[1] > max_pixels:
        raise BadFrame(name, f"image too large ({img.shape[1]}x{img.shape[0]} px; at most {max_pixels} pixels)")
    return _to_bgr8(img, name)


# --------------------------------------------------------------------------- image and video replay


#: subfolders replayed when a folder has no images itself: edge-fixtures output, CRDLD splits
IMAGE_SUBFOLDERS = ("frames", "image")


class ImageFolderSource(Source):
    """Replay of the image files of a folder (natural order), or of a single image file."""

    def __init__(self, cfg: SourceConfig, path: Path, *, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        super().__init__()
        self.path = Path(path)
        self.name = str(self.path)
        if self.path.is_dir():
            # a fixtures folder (frames/) or a labelled split (image/) replays its image subfolder
            top_has_images = any(p.suffix.lower() in IMAGE_EXTENSIONS for p in self.path.iterdir() if p.is_file())
            for sub in () if top_has_images else IMAGE_SUBFOLDERS:
                if (self.path / sub).is_dir():
                    log.info("%s: no images at the top level, replaying %s/", self.path, sub)
                    self.path = self.path / sub
                    break
            entries = [p for p in self.path.iterdir() if p.is_file() and not p.name.startswith(".")]
            self.files = sorted((p for p in entries if p.suffix.lower() in IMAGE_EXTENSIONS),
                                key=lambda p: natural_key(p.name))
            ignored = len(entries) - len(self.files)
            if ignored:
                log.info("%s: ignoring %d file(s) without an image extension", self.path, ignored)
        else:
            self.files = [self.path]
        if not self.files:
            raise SourceError(f"{self.path}: no image files ({', '.join(sorted(IMAGE_EXTENSIONS))})")
        self.loop = cfg.loop
        self.period_ns = round(1e9 / (cfg.rate_hz or cfg.fps))
        # stamps come from the rate clock, so following them paces at rate_hz (skipped bad files included)
        self._pacer = Pacer(None, follow_stamps=cfg.rate_hz is not None, clock=clock, sleep=sleep)
        self._next = 0  # index into the whole (looped) sequence
        self._good = 0  # usable frames so far
        #: set by the consumer (``Pipeline.decode_need``): JPEGs are then decoded reduced where that
        #: still covers what the model needs (frame px are then the decoded image's px)
        self.decode_need: DecodeNeed | None = None

    def __len__(self) -> int:
        return len(self.files)

    def _read(self) -> Frame:
        n = len(self.files)
        if self._next >= n and self._good == 0:
            raise SourceFatal(f"{self.path}: none of the {n} image file(s) is a usable frame")
        if self._next >= n and not self.loop:
            raise EndOfStream(f"{self.path}: end of replay ({n} images)")
        seq = self._next
        self._next += 1
        path = self.files[seq % n]
        stamp = seq * self.period_ns
        try:
            data = path.read_bytes()
        except OSError as e:
            raise BadFrame(path.name, f"cannot read file: {e.strerror or e}") from None
        bgr = decode_image(data, path.name, need=self.decode_need)
        self._good += 1
        self._pacer.wait(stamp)
        full = _header_size(data)
        same = full is None or full == (bgr.shape[1], bgr.shape[0])
        # a reduced decode keeps no bytes: a recording then stores the pixels the pipeline saw
        return Frame(seq=seq, stamp_ns=stamp, bgr=bgr, depth=None, intrinsics=None, name=path.name,
                     jpeg=data if data[:2] == b"\xff\xd8" and same else None, source_size=None if same else full)


class VideoSource(Source):
    """Replay of a video file through cv2.VideoCapture."""

    def __init__(self, cfg: SourceConfig, path: Path, *, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        super().__init__()
        self.path = Path(path)
        self.name = str(self.path)
        self.loop = cfg.loop
        self._cap = self._open()
        fps = self._cap.get(cv2.CAP_PROP_FPS)
        self.fps = fps if fps and math.isfinite(fps) and fps > 0 else float(cfg.fps)
        self.period_ns = round(1e9 / self.fps)
        self._pacer = Pacer(cfg.rate_hz, follow_stamps=cfg.realtime, clock=clock, sleep=sleep)
        self._seq_offset = 0
        self._stamp_offset = 0
        self._last: tuple[int, int] | None = None  # (seq, stamp_ns) of the last frame
        self._pass_frames = 0

    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"{self.path}: cannot open video (unknown format, corrupt, or no decoder)")
        return cap

    def _read(self) -> Frame:
        for _attempt in range(2):
            index = int(self._cap.get(cv2.CAP_PROP_POS_FRAMES))
            ok, img = self._cap.read()
            if ok and img is not None:
                break
            if self._last is None:
                raise SourceFatal(f"{self.path}: the video has no readable frame")
            if not self.loop or self._pass_frames == 0:
                raise EndOfStream(f"{self.path}: end of video")
            self._cap.release()
            self._cap = self._open()
            self._seq_offset = self._last[0] + 1
            self._stamp_offset = self._last[1] + self.period_ns
            self._pass_frames = 0
        else:  # pragma: no cover - reopened video yields nothing
            raise EndOfStream(f"{self.path}: end of video")
        stamp = self._stamp_offset + round(self._cap.get(cv2.CAP_PROP_POS_MSEC) * 1e6)
        seq = self._seq_offset + index
        name = f"{self.path.name}#{seq}"
        self._pass_frames += 1
        self._last = (seq, stamp)
        bgr = _to_bgr8(img, name)
        self._pacer.wait(stamp)
        return Frame(seq=seq, stamp_ns=stamp, bgr=bgr, depth=None, intrinsics=None, name=name)

    def _close(self) -> None:
        self._cap.release()


# --------------------------------------------------------------------------- RealSense


def _import_rs() -> Any:
    try:
        import pyrealsense2 as rs  # optional extra, imported on use
    except ImportError as e:
        raise SourceError(f"RealSense support is not available ({e}); {_REALSENSE_HINT}") from None
    return rs


def _serials(rs: Any, ctx: Any) -> list[str]:
    """The serial numbers of the cameras librealsense context ``ctx`` lists ("?" where one has none)."""
    return [d.get_info(rs.camera_info.serial_number) if d.supports(rs.camera_info.serial_number) else "?"
            for d in ctx.query_devices()]


def connected_cameras() -> list[str]:
    """Serial numbers of the RealSense cameras connected now, listed without opening a stream (a running
    service keeps its camera); SourceError when pyrealsense2 is missing or the cameras cannot be listed."""
    rs = _import_rs()
    try:
        return _serials(rs, rs.context())
    except RuntimeError as e:
        raise SourceError(f"realsense: cannot list cameras: {_rs_message(e)}") from None


def _rs_message(e: BaseException) -> str:
    return str(e).strip() or type(e).__name__


class RealSenseSource(Source):
    """A D435i (live) or a librealsense recording (``file``), read through one rs.pipeline path.

    ``pipeline_factory`` replaces the ``rs.pipeline`` constructor and ``device_query`` the
    list of connected serial numbers (dependency injection for tests; with a factory and no
    query, every device counts as present); ``clock``/``sleep`` replace
    time.monotonic/time.sleep. A live connect attempt first checks that a camera is listed
    (a few ms): ``rs.pipeline.start()`` with no camera blocks for about 15 s before failing.
    """

    def __init__(self, cfg: SourceConfig, file: Path | None = None, *,
                 pipeline_factory: Callable[[], Any] | None = None,
                 device_query: Callable[[], list[str]] | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep):
        super().__init__()
        self.rs = _import_rs()
        self.cfg = cfg
        self.file = Path(file) if file is not None else None
        self._factory = pipeline_factory or self.rs.pipeline
        if device_query is None and pipeline_factory is None:
            device_query = self._connected_serials
        self._device_query = device_query
        self._ctx: Any = None
        self._clock, self._sleep = clock, sleep
        self.name = f"realsense:{self.file}" if self.file else f"realsense:{cfg.serial or 'first device'}"
        if self.file is not None and not self.file.is_file():
            raise SourceError(f"{self.file}: recording not found")
        self._pacer = Pacer(cfg.rate_hz if self.file else None, follow_stamps=bool(self.file) and cfg.realtime,
                            clock=clock, sleep=sleep)
        self._pipe: Any = None
        self._playback: Any = None
        self._device: Any = None
        self._align: Any = None
        self.intrinsics: Intrinsics | None = None
        self.serial: str | None = None
        self._frame_name = self.name
        self._color_format: Any = None
        self._period_ns = round(1e9 / cfg.fps)
        # sequence / clock continuity across restarts and loops
        self._last_seq = -1
        self._last_stamp = -1
        self._seq_offset = 0
        self._stamp_offset = 0
        self._segment = "first"  # first | loop | resume | reconnect
        self._held: Any = None
        # failure bookkeeping
        self.reconnects = 0
        self.timeouts = 0
        self._stalls = 0
        self._attempt = 0
        self._next_attempt = 0.0
        self._lost_reason = ""
        try:
            self._connect()
        except SourceLost as e:  # live camera absent at start: read() keeps trying
            self._lose(str(e), immediate=False)
            log.warning("%s", e)

    # ----------------------------------------------------------------- connection

    def _connect(self) -> None:
        rs = self.rs
        cfg = self.cfg
        rs_cfg = rs.config()
        if self.file is not None:
            rs_cfg.enable_device_from_file(str(self.file), repeat_playback=False)
            rs_cfg.enable_stream(rs.stream.color)
        else:
            if cfg.serial:
                rs_cfg.enable_device(cfg.serial)
            rs_cfg.enable_stream(rs.stream.color, cfg.width, cfg.height, rs.format.bgr8, cfg.fps)
        if cfg.enable_depth:
            if self.file is not None:
                rs_cfg.enable_stream(rs.stream.depth)
            else:
                rs_cfg.enable_stream(rs.stream.depth, cfg.width, cfg.height, rs.format.z16, cfg.fps)
        if self.file is None and self._device_query is not None:
            try:
                serials = self._device_query()
            except RuntimeError as e:
                raise SourceLost(f"{self.name}: cannot list cameras: {_rs_message(e)}") from None
            if not serials:
                raise SourceLost(f"{self.name}: no RealSense camera connected")
            if cfg.serial and cfg.serial not in serials:
                raise SourceLost(f"{self.name}: camera {cfg.serial} not connected (found {', '.join(serials)})")
        try:
            pipe = self._factory()
            if self.file is not None:
                # Switch playback to non-real-time BEFORE streaming starts: start() reuses the
                # device resolved here; set after start(), frames are dropped at random.
                wrapper_pipe = pipe if isinstance(pipe, rs.pipeline) else rs.pipeline()
                resolved = rs_cfg.resolve(rs.pipeline_wrapper(wrapper_pipe))
                resolved.get_device().as_playback().set_real_time(False)
            profile = pipe.start(rs_cfg)
        except RuntimeError as e:
            msg = _rs_message(e)
            if self.file is not None:
                raise SourceError(f"{self.file}: cannot play recording: {msg}") from None
            if "resolve" in msg.lower() and self._last_seq < 0:
                # the camera is there but refuses the stream settings (a config error); after
                # frames have flowed with these settings the same refusal counts as transient
                raise SourceError(f"{self.name}: camera refused {cfg.width}x{cfg.height} @ {cfg.fps} fps"
                                  f"{' with depth' if cfg.enable_depth else ''}: {msg}") from None
            raise SourceLost(f"{self.name}: cannot start camera: {msg}") from None
        try:
            device = profile.get_device()
            vsp = profile.get_stream(rs.stream.color).as_video_stream_profile()
            fmt = vsp.format()
            if fmt not in (rs.format.bgr8, rs.format.rgb8):
                raise SourceError(f"{self.file or self.name}: colour stream format {fmt} not supported (need bgr8 or rgb8)")
            i = vsp.get_intrinsics()
            fps = vsp.fps()
            serial = None
            try:
                if device.supports(rs.camera_info.serial_number):
                    serial = device.get_info(rs.camera_info.serial_number)
            except RuntimeError:
                serial = None
            playback = device.as_playback() if self.file is not None else None
            if playback is not None:
                playback.set_real_time(False)
        except (RuntimeError, SourceError):
            _safe_stop(pipe)
            raise
        self._pipe, self._device, self._playback = pipe, device, playback
        self._color_format = fmt
        if self.file is None:
            self._set_exposure(device, int(i.width), int(i.height))
        self.intrinsics = Intrinsics(int(i.width), int(i.height), float(i.fx), float(i.fy), float(i.ppx), float(i.ppy))
        if fps:
            self._period_ns = round(1e9 / fps)
        self.serial = serial
        self._frame_name = f"realsense:{serial or (self.file.name if self.file else 'camera')}"
        self._align = rs.align(rs.stream.color) if self.cfg.enable_depth else None
        self._stalls = 0
        self._held = None

    def _set_exposure(self, device: Any, width: int, height: int) -> None:
        """Live camera, after each start: auto-exposure priority and metering region of the colour
        sensor (``SourceConfig.auto_exposure_priority``, ``exposure_roi``; the region in colour px).
        A camera or firmware that refuses one is logged (the setting named) and streams on with its
        own: exposure never stops the robot's perception."""
        rs, cfg = self.rs, self.cfg
        try:
            sensor = device.first_color_sensor()
        except RuntimeError as e:
            log.warning("%s: no colour sensor to set exposure on: %s", self.name, _rs_message(e))
            return
        opt = rs.option.auto_exposure_priority
        try:
            if sensor.supports(opt):
                sensor.set_option(opt, 1.0 if cfg.auto_exposure_priority else 0.0)
            else:
                log.warning("%s: the colour sensor has no auto_exposure_priority: left as it is", self.name)
        except RuntimeError as e:
            log.warning("%s: source.auto_exposure_priority not set: %s", self.name, _rs_message(e))
        if cfg.exposure_roi is None:
            return
        x0, y0, x1, y1 = cfg.exposure_roi
        try:
            roi = rs.region_of_interest()
            roi.min_x, roi.max_x = round(x0 * (width - 1)), round(x1 * (width - 1))
            roi.min_y, roi.max_y = round(y0 * (height - 1)), round(y1 * (height - 1))
            sensor.as_roi_sensor().set_region_of_interest(roi)
        except RuntimeError as e:
            log.warning("%s: source.exposure_roi not set (auto exposure meters the whole frame): %s",
                        self.name, _rs_message(e))

    def _connected_serials(self) -> list[str]:
        rs = self.rs
        if self._ctx is None:  # one context for the source's life: making one costs ~0.1 s
            self._ctx = rs.context()
        return _serials(rs, self._ctx)

    def _disconnect(self) -> None:
        pipe, self._pipe = self._pipe, None
        self._device = self._playback = self._align = self._held = None
        if pipe is not None:
            _safe_stop(pipe)

    def _lose(self, reason: str, immediate: bool) -> None:
        """Drop the pipeline; schedule the next connect attempt (now, or after the backoff)."""
        self._disconnect()
        self._lost_reason = reason
        self._segment = "resume" if self.file is not None else "reconnect"
        self._next_attempt = self._clock() + (0.0 if immediate else backoff_delay(self._attempt, self.cfg.reconnect_backoff_s))
        if not immediate:
            self._attempt += 1

    def _reconnect(self, deadline: float) -> None:
        """While lost: wait for the scheduled attempt (up to the deadline) and try it."""
        now = self._clock()
        if now < self._next_attempt:
            self._sleep(max(0.0, min(self._next_attempt, deadline) - now))
            now = self._clock()
            if now < self._next_attempt:
                raise SourceLost(f"{self._lost_reason}; reconnecting in {self._next_attempt - now:.1f} s")
        try:
            self._connect()
        except SourceLost as e:
            delay = backoff_delay(self._attempt, self.cfg.reconnect_backoff_s)
            self._attempt += 1
            self._next_attempt = self._clock() + delay
            self._lost_reason = str(e)
            raise SourceLost(f"{e}; next attempt in {delay:.1f} s") from None
        self.reconnects += 1
        log.info("%s: camera (re)connected", self.name)

    # ----------------------------------------------------------------- reading

    def _wait_frames(self, deadline: float) -> Any:
        """Next frameset before the deadline, or None (timeout). RuntimeError = device failure."""
        if self._held is not None:
            fs, self._held = self._held, None
            return fs
        while True:
            remaining_ms = int((deadline - self._clock()) * 1000)
            if self._playback is None:
                ok, fs = self._pipe.try_wait_for_frames(max(1, remaining_ms))
                return fs if ok else None
            # recording: short waits, and end-of-file as soon as the playback has stopped
            ok, fs = self._pipe.try_wait_for_frames(max(1, min(50, remaining_ms)))
            if ok:
                return fs
            if self._playback.current_status() == self.rs.playback_status.stopped:
                raise EndOfStream(f"{self.file}: end of recording")
            if remaining_ms <= 50:
                return None

    def _depth_matches(self, fs: Any) -> bool:
        d = fs.get_depth_frame()
        c = fs.get_color_frame()
        return bool(d) and abs(d.get_timestamp() - c.get_timestamp()) * 1e6 <= self._period_ns / 2

    def _read(self) -> Frame:
        timeout_s = self.cfg.timeout_ms / 1000.0
        deadline = self._clock() + timeout_s
        while True:
            if self._pipe is None:
                self._reconnect(deadline)
                # a started camera needs a moment for its first frame: a full wait after connecting
                deadline = max(deadline, self._clock() + timeout_s)
            try:
                fs = self._wait_frames(deadline)
                if fs is None:
                    raise self._on_timeout()
                frame = self._to_frame(fs, deadline)
            except EndOfStream:
                if not self.cfg.loop or self._last_seq < 0:
                    self._disconnect()
                    raise
                self._disconnect()
                self._connect()
                self._segment = "loop"
                continue
            except RuntimeError as e:
                self._lose(f"{self.name}: camera failed: {_rs_message(e)}", immediate=False)
                raise SourceLost(f"{self._lost_reason}; reconnecting") from None
            if frame is None:  # duplicate or already-delivered frame: wait for the next
                if self._clock() >= deadline:
                    raise self._on_timeout()
                continue
            self._stalls = 0
            self._attempt = 0
            self._pacer.wait(frame.stamp_ns)
            return frame

    def _on_timeout(self) -> SourceError:
        self.timeouts += 1
        self._stalls += 1
        connected = True
        try:
            connected = bool(self._device.is_connected()) if self._device is not None else False
        except RuntimeError:
            connected = False
        if not connected:
            self._lose(f"{self.name}: camera disconnected", immediate=False)
            return SourceLost(f"{self._lost_reason}; reconnecting")
        msg = f"{self.name}: no frame within {self.cfg.timeout_ms} ms"
        if self._stalls >= self.cfg.stall_restart_after:
            self._lose(f"{self.name}: camera stalled ({self._stalls} timeouts in a row), restarting", immediate=True)
            msg += f"; {self._stalls} timeouts in a row, restarting the camera"
        return SourceTimeout(msg)

    def _to_frame(self, fs: Any, deadline: float) -> Frame | None:
        rs = self.rs
        if self._align is not None and not self._depth_matches(fs):
            # the syncer may pair colour n with depth n-1 first, then with depth n: look ahead once
            remaining_ms = int((deadline - self._clock()) * 1000)
            ok, nxt = self._pipe.try_wait_for_frames(max(1, min(remaining_ms, self._period_ns // 1_000_000 + 1)))
            if ok:
                if nxt.get_color_frame().get_frame_number() == fs.get_color_frame().get_frame_number():
                    fs = nxt
                else:
                    self._held = nxt
        color = fs.get_color_frame()
        if not color:
            return None
        number = int(color.get_frame_number())
        raw_stamp = self._stamp_ns(color)
        if self._segment == "loop":
            self._seq_offset = self._last_seq + 1 - number
            self._stamp_offset = self._last_stamp + self._period_ns - raw_stamp
        elif self._segment == "reconnect" and number + self._seq_offset <= self._last_seq:
            self._seq_offset = self._last_seq + 1 - number
        self._segment = "steady"
        seq = number + self._seq_offset
        if seq <= self._last_seq:  # duplicate pairing, or a frame delivered before a restart
            return None
        depth = None
        if self._align is not None and self._depth_matches(fs):
            aligned = self._align.process(fs)
            color = aligned.get_color_frame() or color
            depth = _depth_mm(aligned.get_depth_frame())
        data = np.asanyarray(color.get_data())
        if data.ndim != 3 or data.shape[2] != 3 or data.dtype != np.uint8:
            raise BadFrame(self._frame_name, f"unexpected colour data {data.shape} {data.dtype}")
        # zero-copy for BGR8: the array views librealsense's frame buffer and keeps that frame alive
        # until the Frame is dropped (the pipeline holds one to three frames: well inside the pool);
        # RGB8 needs one channel swap, done by OpenCV in one pass
        bgr = cv2.cvtColor(data, cv2.COLOR_RGB2BGR) if self._color_format == rs.format.rgb8 else data
        stamp = raw_stamp + self._stamp_offset
        self._last_seq, self._last_stamp = seq, stamp
        return Frame(seq=seq, stamp_ns=stamp, bgr=bgr, depth=depth, intrinsics=self.intrinsics, name=self._frame_name)

    def _stamp_ns(self, color: Any) -> int:
        if self.file is not None:
            return round(color.get_timestamp() * 1e6)
        domain = color.get_frame_timestamp_domain()
        if domain in (self.rs.timestamp_domain.global_time, self.rs.timestamp_domain.system_time):
            return round(color.get_timestamp() * 1e6)
        return time.time_ns()

    def _close(self) -> None:
        self._disconnect()
        self._ctx = None


def _depth_mm(depth_frame: Any) -> np.ndarray | None:
    if not depth_frame:
        return None
    raw = np.asanyarray(depth_frame.get_data())
    units_m = float(depth_frame.get_units())
    if abs(units_m - 0.001) < 1e-7:
        return raw.astype(np.uint16, copy=True)
    return np.clip(np.round(raw.astype(np.float64) * (units_m * 1000.0)), 0, 65535).astype(np.uint16)


def _safe_stop(pipe: Any) -> None:
    with contextlib.suppress(RuntimeError):  # already stopped or never started
        pipe.stop()


# --------------------------------------------------------------------------- recordings


def write_recording(frames_bgr: Sequence[np.ndarray], path: Path | str, fps: int = 30,
                    intrinsics: Intrinsics | None = None, *, depth_mm: Sequence[np.ndarray] | None = None,
                    color_format: str = "bgr8", serial: str = "000000000000",
                    first_stamp_ms: float = 1000.0) -> Path:
    """Write a real librealsense recording (ROS 2 .db3) of ``frames_bgr`` through a software device.

    Frame i gets frame number i and timestamp ``first_stamp_ms + i * 1000 / fps`` ms.
    ``color_format`` "bgr8" stores the pixels as given; "rgb8" stores them channel-swapped (as
    a camera streaming rgb8 would), which playback swaps back. ``depth_mm``: optional (H, W)
    uint16 depth images in mm, written as a z16 stream with identity extrinsics to colour.
    """
    rs = _import_rs()
    path = Path(path)
    if path.suffix != ".db3":
        raise SourceError(f"{path}: librealsense {getattr(rs, '__version__', '')} writes .db3 recordings only")
    if len(frames_bgr) == 0:
        raise SourceError(f"{path}: no frames to record")
    h, w = frames_bgr[0].shape[:2]
    for k, f in enumerate(frames_bgr):
        if f.shape != (h, w, 3) or f.dtype != np.uint8:
            raise SourceError(f"{path}: frame {k} is {f.shape} {f.dtype}, need ({h}, {w}, 3) uint8 like frame 0")
    if depth_mm is not None and (len(depth_mm) != len(frames_bgr)
                                 or any(d.shape != (h, w) or d.dtype != np.uint16 for d in depth_mm)):
        raise SourceError(f"{path}: depth_mm must be one ({h}, {w}) uint16 image per colour frame")
    if color_format not in ("bgr8", "rgb8"):
        raise SourceError(f"color_format must be 'bgr8' or 'rgb8', not {color_format!r}")
    intr = intrinsics or d435i_intrinsics(w, h)
    if (intr.width, intr.height) != (w, h):
        raise SourceError(f"{path}: intrinsics are for {intr.width}x{intr.height}, frames are {w}x{h}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)

    ri = rs.intrinsics()
    ri.width, ri.height, ri.fx, ri.fy, ri.ppx, ri.ppy = w, h, intr.fx, intr.fy, intr.cx, intr.cy
    ri.model = rs.distortion.none
    ri.coeffs = [0.0] * 5

    def stream(kind: Any, uid: int, fmt: Any, bpp: int) -> Any:
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid = kind, 0, uid
        vs.width, vs.height, vs.fps, vs.bpp, vs.fmt = w, h, int(fps), bpp, fmt
        vs.intrinsics = ri
        return vs

    dev = rs.software_device()
    dev.register_info(rs.camera_info.name, "croprow software camera")
    dev.register_info(rs.camera_info.serial_number, serial)
    color_sensor = dev.add_sensor("RGB Camera")
    fmt = rs.format.bgr8 if color_format == "bgr8" else rs.format.rgb8
    color_profile = color_sensor.add_video_stream(stream(rs.stream.color, 0, fmt, 3), True).as_video_stream_profile()
    sensors = [(color_sensor, color_profile)]
    depth_sensor = depth_profile = None
    if depth_mm is not None:
        depth_sensor = dev.add_sensor("Stereo Module")
        depth_sensor.add_read_only_option(rs.option.depth_units, 0.001)
        depth_profile = depth_sensor.add_video_stream(stream(rs.stream.depth, 1, rs.format.z16, 2), True).as_video_stream_profile()
        ext = rs.extrinsics()
        ext.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        ext.translation = [0.0, 0.0, 0.0]
        depth_profile.register_extrinsics_to(color_profile, ext)
        sensors.append((depth_sensor, depth_profile))
    recorder = rs.recorder(str(path), dev)
    queue = rs.frame_queue(len(frames_bgr) * len(sensors) + 1)
    for sensor, profile in sensors:
        sensor.open(profile)
        sensor.start(queue)
    keep = []  # pixel buffers must outlive on_video_frame
    for i, bgr in enumerate(frames_bgr):
        stamp = first_stamp_ms + i * 1000.0 / fps
        pixels = np.ascontiguousarray(bgr if color_format == "bgr8" else bgr[:, :, ::-1])
        planes = [(color_sensor, color_profile, pixels, 3)]
        if depth_mm is not None:
            planes.append((depth_sensor, depth_profile, np.ascontiguousarray(depth_mm[i]), 2))
        for sensor, profile, px, bpp in planes:
            f = rs.software_video_frame()
            f.pixels = px
            f.stride = w * bpp
            f.bpp = bpp
            f.timestamp = stamp
            f.domain = rs.timestamp_domain.hardware_clock
            f.frame_number = i
            f.profile = profile
            if bpp == 2:
                f.depth_units = 0.001
            keep.append(px)
            sensor.on_video_frame(f)
    for sensor, _ in sensors:
        sensor.stop()
        sensor.close()
    del recorder, queue, sensors, color_sensor, depth_sensor, dev
    if not path.is_file() or path.stat().st_size == 0:
        raise SourceError(f"{path}: librealsense wrote no recording")
    return path


# --------------------------------------------------------------------------- factory


def open_source(cfg: SourceConfig) -> Source:
    """Open the source ``cfg`` describes: realsense, or a replay chosen by what ``cfg.path`` is
    (folder -> images, .mcap -> edge.record.McapSource, .db3/.bag -> recording, video extension -> video,
    image extension -> one image)."""
    if cfg.kind == "realsense":
        return RealSenseSource(cfg)
    if cfg.path is None:
        raise SourceError("source.path: a replay needs a path (image folder, video file or .db3 recording)")
    path = Path(cfg.path).expanduser()
    if not path.exists():
        raise SourceError(f"source.path: {path} does not exist")
    if path.is_dir():
        return ImageFolderSource(cfg, path)
    suffix = path.suffix.lower()
    if suffix == MCAP_EXTENSION:
        from edge.record import McapSource  # MCAP recordings made by edge-daemon --record

        return McapSource(cfg, path)
    if suffix in RECORDING_EXTENSIONS:
        return RealSenseSource(cfg, file=path)
    if suffix in VIDEO_EXTENSIONS:
        return VideoSource(cfg, path)
    if suffix in IMAGE_EXTENSIONS:
        return ImageFolderSource(cfg, path)
    raise SourceError(f"source.path: {path}: unknown replay kind {suffix!r} (need a folder, "
                      f"{', '.join(sorted(RECORDING_EXTENSIONS | VIDEO_EXTENSIONS | {MCAP_EXTENSION}))} or an image)")
