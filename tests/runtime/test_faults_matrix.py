"""Issue 7 fault matrix: the faults not covered elsewhere, and measured recovery times.

Covered here (see also test_source_faults.py, test_daemon_faults.py, test_detect.py,
test_bench.py, test_fuzz.py):

* camera: the REAL RealSenseSource reconnect logic (driven by a scripted rs.pipeline double)
  inside an in-process daemon: stall, USB error, unplug -> ``no_camera`` stop at once,
  reconnect with backoff, tracking resumes; no thread left behind after shutdown;
* bad frames in a replay: counted in the daemon's health answer over Zenoh, each file
  named in the log, logging rate-limited while the counter keeps counting;
* model missing / corrupt / wrong input shape and invalid config for edge-detect,
  edge-bench and edge-eval: one stderr line (model) naming the file, exit status 2;
* config: every invalid field and every unknown key named, environment variables too;
* edge-detect output that cannot be written: not a folder, disk full mid-run;
* Zenoh peer lost and back, slow inference: recovery times and drop counts.

Recovery figures are printed as ``RECOVERY {...}`` lines (``pytest -s``).
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.daemon import (
    REPO,
    Child,
    clean_env,
    daemon_args,
    free_port,
    health_via_zenoh,
    subscriber_args,
    tiny_model,
    write_config,
    write_frames,
)
from support.realsense import HAVE_RS, needs_rs

from edge.config import Config, ConfigError, load_config
from edge.daemon import Daemon, DelayedModel
from edge.inference import RowModel
from edge.messages import SteeringMsg
from edge.notify import Notifier
from edge.pipeline import Pipeline

if HAVE_RS:
    from test_source_faults import FakeCamera, FakePipeline


@pytest.fixture(scope="module")
def assets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("matrix")
    return {"model": tiny_model(d / "tiny.onnx"), "frames": write_frames(d / "frames", 8), "dir": d}


def _run(args: list[str], timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(args, env=clean_env(), capture_output=True, text=True, timeout=timeout, cwd=REPO, **kw)


def _report(name: str, **figures) -> None:
    print("RECOVERY", json.dumps({"fault": name, **figures}))


# ================================================================= camera: real reconnect logic in the daemon

class RowCamera(FakePipeline if HAVE_RS else object):
    """The scripted rs.pipeline of test_source_faults, delivering crop-row images at ~30 Hz."""

    images: list[np.ndarray] = []

    def try_wait_for_frames(self, timeout_ms: int):
        if self.cam.present and self.cam.mode == "stream":
            time.sleep(1 / 30)
        ok, fs = super().try_wait_for_frames(timeout_ms)
        if ok:
            fs.frame.img = self.images[fs.frame.number % len(self.images)]
        return ok, fs


def _zenoh_sub(prefix: str, *, connect: str | None = None, listen: str | None = None):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([connect]))
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([listen]))
    session = zenoh.open(c)
    return session, session.declare_subscriber(f"{prefix}/steering")


def _next(sub, pred, timeout: float) -> tuple[SteeringMsg, float] | None:
    """The first steering message satisfying pred within timeout s, and when it arrived (monotonic)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = sub.try_recv()
        if s is None:
            time.sleep(0.002)
            continue
        m = SteeringMsg.model_validate_json(s.payload.to_bytes())
        if pred(m):
            return m, time.monotonic()
    return None


def _camera_daemon(assets, port: int, *, listen: bool = True, backoff=(0.2, 0.8), delay_ms: float = 0):
    from edge.source import RealSenseSource, SourceConfig

    cfg = Config.model_validate({
        "source": {"kind": "realsense", "timeout_ms": 300, "reconnect_backoff_s": backoff, "stall_restart_after": 3},
        "model": {"path": str(assets["model"]), "threads": 1},
        "tiling": {"mode": "squash", "tile_size": 256},
        "rows": {"work_height": 96},
        "zenoh": {("listen" if listen else "connect"): [f"tcp/127.0.0.1:{port}"], "retry_ms": (200, 1000)},
        "daemon": {"robot": "mx"},
    })
    RowCamera.images = [cv2.resize(cv2.imread(str(p)), (128, 96), interpolation=cv2.INTER_AREA)
                        for p in sorted(assets["frames"].iterdir())]
    cam = FakeCamera()
    source = RealSenseSource(SourceConfig(**cfg.source.model_dump()), pipeline_factory=lambda: RowCamera(cam),
                             device_query=cam.serials)
    model = RowModel(assets["model"], threads=1)
    if delay_ms:
        model = DelayedModel(model, delay_ms)
    daemon = Daemon(cfg, Pipeline(cfg, model=model), source, notifier=Notifier({}))
    return daemon, cam, threading.Thread(target=daemon.run, name="daemon-loop", daemon=True)


@needs_rs
def test_camera_faults_through_the_real_source_stop_at_once_and_recover(assets):
    """Stall (3 timeouts -> pipeline restart), USB error, unplug (backoff 0.2 -> 0.8 s) and replug:
    a no_camera stop within timeout_ms, tracking again once frames return, no thread left."""
    threads_before = set(threading.enumerate())
    port = free_port()
    daemon, cam, loop = _camera_daemon(assets, port)
    session, sub = _zenoh_sub("croprow/mx", connect=f"tcp/127.0.0.1:{port}")
    figures: dict[str, float] = {}
    try:
        loop.start()
        assert _next(sub, lambda m: m.status == "tracking", 15), daemon.reason

        for fault in ("stall", "raise", "unplug"):
            n_attempts = len(cam.attempts)
            if fault == "unplug":
                cam.present = False
            else:
                cam.mode = fault
            t0 = time.monotonic()
            got = _next(sub, lambda m: m.status == "no_camera", 3)
            assert got is not None, f"{fault}: no stop published"
            stop, t_stop = got
            assert stop.stop and stop.linear_speed == 0.0 and stop.yaw_rate == 0.0 and stop.frame_seq is None
            # timeout_ms (0.3 s) + the frame in flight + one loop tick
            assert t_stop - t0 < 0.3 + 0.3, (fault, t_stop - t0)
            figures[f"{fault}_to_stop_s"] = round(t_stop - t0, 3)
            time.sleep(2.0 if fault == "unplug" else 0.5)  # unplugged: several reconnect attempts
            assert daemon.status == "no_camera" and loop.is_alive()
            if fault == "unplug":
                cam.present = True
                # retried while unplugged with a doubling, capped delay: 0.2 s after the loss, then 0.4, 0.8
                tries = cam.attempts[n_attempts:]
                assert len(tries) >= 3 and tries[0] - t_stop < 0.2 + 0.35, (t_stop, tries)
                gaps = np.diff(tries)
                np.testing.assert_allclose(gaps[:2], [0.4, 0.8], atol=0.15)
                figures["unplug_reconnect_gaps_s"] = [round(float(g), 2) for g in gaps]
            else:
                cam.mode = "stream"
            t1 = time.monotonic()
            got = _next(sub, lambda m: m.status == "tracking", 5)
            assert got is not None, f"{fault}: tracking did not resume ({daemon.reason})"
            back, t_back = got
            assert not back.stop and back.frame_seq is not None
            # at most the largest reconnect delay (0.8 s) + a first-frame wait (0.3 s) + a frame
            assert t_back - t1 < 0.8 + 0.3 + 0.4, (fault, t_back - t1)
            figures[f"{fault}_back_to_tracking_s"] = round(t_back - t1, 3)
            n = daemon.processed
            time.sleep(0.5)
            assert daemon.processed - n >= 8, (fault, daemon.processed - n)  # streaming again at ~30 Hz
        h = daemon.health()
        assert h.camera_faults >= 3 and h.status == "tracking"
    finally:
        daemon.stop_event.set()
        loop.join(5)
        daemon.shutdown()
        sub.undeclare()
        session.close()
    assert not loop.is_alive() and not daemon.capture.is_alive()
    assert cam.active == 0, "rs pipeline left started"
    deadline = time.monotonic() + 2
    while set(threading.enumerate()) - threads_before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert set(threading.enumerate()) <= threads_before, set(threading.enumerate()) - threads_before
    _report("camera", **figures)


# ================================================================= Zenoh peer lost and back; slow inference

@needs_rs
def test_zenoh_peer_lost_and_back_resumes_publishing(assets):
    """The daemon CONNECTS to a peer that is absent at start, then closes, then returns: the loop
    never stops, and the first message reaches the returning peer within the retry period."""
    port = free_port()
    daemon, cam, loop = _camera_daemon(assets, port, listen=False)
    figures: dict[str, float] = {}
    try:
        loop.start()
        time.sleep(1.5)
        n0 = daemon.processed
        assert n0 > 10 and loop.is_alive(), "the loop did not run with the peer absent"
        for round_ in ("absent_at_start", "returned"):
            t0 = time.monotonic()
            session, sub = _zenoh_sub("croprow/mx", listen=f"tcp/127.0.0.1:{port}")
            try:
                got = _next(sub, lambda m: m.status == "tracking", 10)
                assert got is not None, f"{round_}: nothing received"
                # zenoh retry_ms = (200, 1000): the daemon's next connect attempt, then routing
                assert got[1] - t0 < 1.0 + 1.0, (round_, got[1] - t0)
                figures[f"{round_}_first_message_s"] = round(got[1] - t0, 3)
            finally:
                sub.undeclare()
                session.close()
            n1 = daemon.processed
            time.sleep(1.5)  # peer gone
            assert daemon.processed - n1 > 20, "the loop stalled while the peer was gone"
        assert loop.is_alive()
    finally:
        daemon.stop_event.set()
        loop.join(5)
        daemon.shutdown()
    _report("zenoh_peer", **figures)


@needs_rs
def test_slow_inference_drops_instead_of_queueing(assets):
    """150 ms per inference on a 30 Hz camera: ~80 % of frames dropped and counted, latency
    bounded by about one inference and not growing."""
    port = free_port()
    daemon, cam, loop = _camera_daemon(assets, port, delay_ms=150)
    try:
        loop.start()
        deadline = time.monotonic() + 10
        while daemon.processed < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        h1 = daemon.health()
        lat1 = list(daemon._latency)
        time.sleep(3.0)
        h2 = daemon.health()
        lat2 = list(daemon._latency)[len(lat1):]
    finally:
        daemon.stop_event.set()
        loop.join(5)
        daemon.shutdown()
    done = h2.frames_processed - h1.frames_processed
    dropped = h2.frames_dropped - h1.frames_dropped
    assert 12 <= done <= 22, done                     # 3 s / ~0.16 s
    assert dropped >= 45, dropped                      # 3 s x 30 Hz - processed, minus slack for a busy CPU
    assert lat2 and max(lat2) < 450 and np.median(lat2) >= 150, lat2
    assert np.median(lat2[len(lat2) // 2:]) < np.median(lat2[: len(lat2) // 2]) + 60  # not growing
    _report("slow_inference_150ms", seconds=3.0, processed=done, dropped=dropped,
            drop_share=round(dropped / (dropped + done), 3), latency_p50_ms=round(float(np.median(lat2)), 1),
            latency_max_ms=round(max(lat2), 1))


# ================================================================= bad frames counted by the daemon

def _messy_replay(folder: Path) -> tuple[list[str], list[str]]:
    """Row frames plus broken files; returns (names that must be processed, names that are bad)."""
    write_frames(folder, 6)
    good_img = cv2.imread(str(folder / "0000.png"))
    ok, jpg = cv2.imencode(".jpg", good_img)
    jpg = jpg.tobytes()
    png = (folder / "0001.png").read_bytes()
    bad = {
        "0006_truncated.jpg": jpg[: len(jpg) // 2],
        "0007_corrupt.jpg": b"\xff\xd8\xff\xe0" + np.random.default_rng(3).bytes(3000) + b"\xff\xd9",
        "0008_empty.png": b"",
        "0009_text.jpg": b"a text file with an image extension\n",
        "0010_tiny.png": cv2.imencode(".png", good_img[:32, :48])[1].tobytes(),
        "0011_truncated.png": png[: len(png) // 3],
    }
    for name, data in bad.items():
        (folder / name).write_bytes(data)
    cv2.imwrite(str(folder / "0012_float.tiff"), np.ones((80, 80), np.float32))
    cv2.imwrite(str(folder / "0013_grey.png"), cv2.cvtColor(good_img, cv2.COLOR_BGR2GRAY))
    cv2.imwrite(str(folder / "0014_deep.png"), good_img.astype(np.uint16) * 257)
    cv2.imwrite(str(folder / "0015_big.png"), cv2.resize(good_img, (640, 360)))   # another size
    return ["0013_grey.png", "0014_deep.png", "0015_big.png"], [*bad, "0012_float.tiff"]


def test_daemon_skips_bad_frames_names_them_and_counts_them_in_health(assets, tmp_path):
    odd, bad = _messy_replay(tmp_path / "messy")
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], tmp_path / "messy", robot="bf",
                       listen=[f"tcp/127.0.0.1:{port}"])
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/bf", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("topic") == "steering", 20), daemon.log_text()
        sub.drain(1.0)
        h1 = health_via_zenoh(sub)
        sub.drain(2.0)
        # the status is the last frame's: the grey frame of each pass says no_rows, so sample
        # (bounded) until a colour frame was last; every sample is one of this replay's statuses
        samples = [health_via_zenoh(sub)]
        deadline = time.monotonic() + 15.0
        while samples[-1] and samples[-1]["status"] != "tracking" and time.monotonic() < deadline:
            sub.drain(0.3)
            samples.append(health_via_zenoh(sub))
        h2 = samples[-1]
        assert daemon.proc.poll() is None, daemon.log_text()
    assert h1 and h2
    assert {h["status"] for h in samples if h} <= {"tracking", "no_rows"}, [h["status"] for h in samples if h]
    # counted, and still counting on every loop of the replay
    assert h1["bad_frames"] >= len(bad) and h2["bad_frames"] > h1["bad_frames"], (h1["bad_frames"], h2["bad_frames"])
    assert h2["frames_processed"] > h1["frames_processed"] > 0 and h2["pipeline_faults"] == 0
    assert h2["status"] == "tracking"
    msgs = [SteeringMsg.model_validate(e["json"]) for e in sub.events if e.get("topic") == "steering"]
    sources = {m.source for m in msgs}
    assert set(odd) <= sources, sources                   # grey, 16-bit, other size: processed
    assert not sources & set(bad), sources & set(bad)     # bad files never reach the pipeline
    # colour frames keep tracking; the grey one has no green for the colour model: no rows, not a fault
    assert all(m.status == "tracking" for m in msgs if m.source in odd[1:])
    assert all(m.status == "no_rows" for m in msgs if m.source == odd[0])
    log = daemon.log_text()
    warn = [line for line in log.splitlines() if "bad frame" in line]
    for name in bad:                                       # each bad file named, once per pass at first
        assert sum(name in line for line in warn[: len(bad)]) == 1, (name, warn[: len(bad)])
    # rate-limited: 10 lines, then one per 100, while the counter runs on
    assert len(warn) <= 10 + h2["bad_frames"] // 100 + 1, len(warn)
    assert "Traceback" not in log


# ================================================================= model errors in the offline tools

def _bad_model(tmp_path: Path, kind: str) -> Path:
    path = tmp_path / f"{kind}.onnx"
    if kind == "corrupt":
        path.write_bytes(b"\x08\x07garbage, not a protobuf" * 10)
    elif kind == "wrong_shape":
        tiny_model(path, kind="wrong_shape")
    elif kind == "truncated":
        good = tiny_model(tmp_path / "whole.onnx").read_bytes()
        path.write_bytes(good[: len(good) // 2])
    return path


def _eval_data(folder: Path, frames: Path) -> Path:
    (folder / "image").mkdir(parents=True)
    (folder / "label").mkdir()
    img = cv2.imread(str(frames / "0000.png"))
    cv2.imwrite(str(folder / "image" / "a.jpg"), img)
    cv2.imwrite(str(folder / "label" / "a.png"), np.where(img[:, :, 1] > 120, 255, 0).astype(np.uint8))
    return folder


def _tool_args(tool: str, assets, tmp_path: Path, *extra: str) -> list[str]:
    if tool == "edge-detect":
        return [sys.executable, "-m", "edge.detect", str(assets["frames"]), "--out", str(tmp_path / "out"),
                "--no-progress", *extra]
    if tool == "edge-bench":
        return [sys.executable, "-m", "edge.bench", "--replay", str(assets["frames"]), "--frames", "2",
                "--warmup", "0", "--no-progress", *extra]
    data = _eval_data(tmp_path / "data", assets["frames"])
    return [sys.executable, "-m", "lab.evaluate", str(data), "--out", str(tmp_path / "eval"), "--no-progress",
            "--mode", "squash", "--no-baseline", *extra]


TOOLS = ["edge-detect", "edge-bench", "edge-eval"]


@pytest.mark.parametrize("kind", ["missing", "corrupt", "truncated", "wrong_shape"])
@pytest.mark.parametrize("tool", TOOLS)
def test_offline_tools_name_a_bad_model_in_one_line_and_exit_2(tool, kind, assets, tmp_path):
    model = _bad_model(tmp_path, kind)
    p = _run(_tool_args(tool, assets, tmp_path, "--model", str(model)))
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and str(model) in lines[0], p.stderr
    assert lines[0].startswith(f"{tool}: ") and "Traceback" not in p.stderr
    assert {"missing": "not found", "corrupt": "cannot load", "truncated": "cannot load",
            "wrong_shape": "expected input"}[kind] in lines[0]


# ================================================================= configuration

BAD_TOML = """
unknown_top = 1
[source]
kind = "usb"
fps = 500
timeout_ms = 0
reconnect_backoff_s = [4.0, 1.0]
typo_field = true
[model]
threads = 0
graph_optimization = "max"
threshold = 1.5
[tiling]
tile_size = 128
min_overlap = 200
[rows]
work_height = 10
[steering]
k_heading = -1
[steering.mount]
pitch_deg = 95
height = 1.0
[zenoh]
mode = "router"
connect = ["192.168.1.10:7447"]
retry_ms = [0, 10]
[budgets]
peak_rss_mb = -1
[daemon]
robot = "no spaces"
log_level = "LOUD"
[nonsense]
x = 1
"""
BAD_FIELDS = ["unknown_top", "source.kind", "source.fps", "source.timeout_ms", "source.reconnect_backoff_s",
              "source.typo_field", "model.threads", "model.graph_optimization", "model.threshold",
              "tiling.min_overlap", "rows.work_height", "steering.k_heading", "steering.mount.pitch_deg",
              "steering.mount.height", "zenoh.mode", "zenoh.connect", "zenoh.retry_ms", "budgets.peak_rss_mb",
              "daemon.robot", "daemon.log_level", "nonsense"]


def test_load_config_names_every_invalid_field_and_unknown_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_TOML)
    with pytest.raises(ConfigError) as e:
        load_config(path, environ={})
    msg = str(e.value)
    assert msg.splitlines()[0] == f"{path}: invalid configuration"
    named = {line.split(":")[0].strip() for line in msg.splitlines()[1:]}
    assert named == set(BAD_FIELDS), (named ^ set(BAD_FIELDS))


@pytest.mark.parametrize(("environ", "words"), [
    ({"CROPROW__SOURCE__NOPE": "1"}, "source.nope: Extra inputs"),
    ({"CROPROW__STEERING__MOUNT__PITCH_DEG": "95"}, "steering.mount.pitch_deg"),
    ({"CROPROW__TILING__TILE_SIZE": "64"}, "tiling.min_overlap: Value error, must be smaller than tiling.tile_size"),
    ({"CROPROW__": "1"}, "environment variable CROPROW__: no field name"),
    ({"CROPROW__SOURCE": "1", "CROPROW__SOURCE__PATH": "x"}, "CROPROW__SOURCE__PATH: conflicts"),
    ({"CROPROW__SOURCE__PATH": "x", "CROPROW__SOURCE__PATH__DEEPER": "1"}, "CROPROW__SOURCE__PATH__DEEPER: conflicts"),
])
def test_environment_overrides_name_the_variable_or_field(environ, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        load_config(environ=environ)


def test_tile_overlap_must_be_below_the_tile_side():
    with pytest.raises(ConfigError, match="tiling.min_overlap"):
        load_config(environ={}, overrides={"tiling": {"tile_size": 64}})   # default overlap 64
    assert load_config(environ={}, overrides={"tiling": {"tile_size": 64, "min_overlap": 16}}).tiling.tile_size == 64


@pytest.mark.parametrize("tool", [*TOOLS, "edge-daemon"])
def test_tools_name_every_invalid_config_field(tool, assets, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_TOML)
    if tool == "edge-daemon":
        args = daemon_args("--config", str(path))
    else:
        args = _tool_args(tool, assets, tmp_path, "--config", str(path), "--model", str(assets["model"]))
    p = _run(args)
    assert p.returncode == (78 if tool == "edge-daemon" else 2), p.stderr
    assert str(path) in p.stderr and "Traceback" not in p.stderr
    for field in BAD_FIELDS:
        assert f"  {field}:" in p.stderr, f"{tool}: {field} not named\n{p.stderr}"


def test_daemon_names_a_bad_environment_variable(assets):
    p = subprocess.run(daemon_args("--replay", str(assets["frames"])), capture_output=True, text=True, timeout=60,
                       cwd=REPO, env=clean_env(CROPROW__SOURCE="1", CROPROW__SOURCE__PATH="x"))
    assert p.returncode == 78, p.stderr      # EX_CONFIG: RestartPreventExitStatus, no restart loop
    assert "CROPROW__SOURCE__PATH" in p.stderr and "Traceback" not in p.stderr


# ================================================================= edge-detect output that cannot be written

def _detect(args: list[str], fsize: int | None = None) -> subprocess.CompletedProcess:
    def limit() -> None:  # RLIMIT_FSIZE: writes past the limit fail with EFBIG, as on a full disk
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return _run([sys.executable, "-m", "edge.detect", *args, "--no-progress"],
                preexec_fn=None if fsize is None else limit)


@pytest.mark.parametrize("where", ["a_file", "dev_full", "jsonl_is_a_folder"])
def test_detect_unwritable_output_is_one_line_exit_2(where, assets, tmp_path):
    out = {"a_file": tmp_path / "plain", "dev_full": Path("/dev/full") / "out",
           "jsonl_is_a_folder": tmp_path / "out"}[where]
    if where == "a_file":
        out.write_text("x")
    if where == "jsonl_is_a_folder":
        (out / "rows.jsonl").mkdir(parents=True)
    p = _detect([str(assets["frames"]), "--out", str(out), "--model", str(assets["model"]), "--mode", "squash"])
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and "cannot write output" in lines[0] and str(out) in lines[0], p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize(("fsize", "first_failure"), [(0, "0000.png"), (2000, "rows.jsonl")])
def test_detect_disk_full_mid_run_stops_cleanly(fsize, first_failure, assets, tmp_path):
    """A full disk (simulated with RLIMIT_FSIZE): the failing file is named, the run stops with
    status 2, no truncated mask is left and rows.jsonl holds only complete lines."""
    frames = write_frames(tmp_path / "in", 12, size=(160, 96))  # masks ~1 kB, rows.jsonl +~0.4 kB per image
    out = tmp_path / "out"
    p = _detect([str(frames), "--out", str(out), "--model", str(assets["model"]), "--mode", "squash"], fsize=fsize)
    lines = [x for x in p.stderr.splitlines() if x.strip()]
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and len(lines) == 1, p.stderr
    assert first_failure in lines[0] and "cannot write output" in lines[0] and "stopped after" in lines[0]
    text = (out / "rows.jsonl").read_text()
    records = [json.loads(x) for x in text.splitlines()]   # every line complete JSON
    assert text == "" or text.endswith("\n")
    masks = sorted(x.name for x in out.glob("*.png"))
    assert masks == sorted(r["mask"] for r in records)     # no mask without its line, none cut short
    for name in masks:
        m = cv2.imread(str(out / name), cv2.IMREAD_UNCHANGED)
        assert m is not None and m.shape == (96, 160)
    assert 0 < len(records) < 12 if fsize else records == []


def test_bench_unwritable_json_is_a_clear_error(assets, tmp_path):
    p = _run([sys.executable, "-m", "edge.bench", "--replay", str(assets["frames"]), "--frames", "2", "--warmup", "0",
              "--model", str(assets["model"]), "--mode", "squash", "--no-progress",
              "--json", "/dev/full/report.json", "--budget-p95-ms", "60000", "--budget-p99-ms", "60000",
              "--budget-rss-mb", "100000"])
    assert p.returncode == 2 and "Traceback" not in p.stderr and "/dev/full" in p.stderr, p.stderr


def test_eval_unwritable_out_is_a_clear_error(assets, tmp_path):
    data = _eval_data(tmp_path / "data", assets["frames"])
    p = _run([sys.executable, "-m", "lab.evaluate", str(data), "--out", "/dev/full/eval", "--no-progress",
              "--mode", "squash", "--no-baseline", "--model", str(assets["model"])])
    assert p.returncode == 2 and "Traceback" not in p.stderr and "/dev/full" in p.stderr, p.stderr


# real processes / closed-loop drives / training: seconds to minutes each (deselect with -m "not slow")
pytestmark = pytest.mark.slow
