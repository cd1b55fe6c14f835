"""Faults around the daemon: the network (peer absent, lost, slow), slow inference, a bad
model or config, no rows, a stalled/lost/stuck camera, and a memory soak."""

from __future__ import annotations

import base64
import json
import signal
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.daemon import (
    Child,
    NotifyListener,
    clean_env,
    daemon_args,
    free_port,
    health_via_zenoh,
    subscriber_args,
    tiny_model,
    write_config,
    write_frames,
)

from edge.config import Config
from edge.daemon import EXIT_CONFIG, EXIT_MODEL, EXIT_NOINPUT, EXIT_USAGE, Daemon
from edge.inference import RowModel
from edge.messages import SteeringMsg, decode_twist_stamped
from edge.notify import Notifier
from edge.pipeline import Pipeline
from edge.source import Frame, Source, SourceLost, SourceTimeout


@pytest.fixture(scope="module")
def assets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("faults")
    return {"model": tiny_model(d / "tiny.onnx"), "frames": write_frames(d / "frames", 8), "dir": d}


def _steering(child: Child) -> list[SteeringMsg]:
    return [SteeringMsg.model_validate(e["json"]) for e in child.events
            if e.get("ev") == "sample" and e["topic"] == "steering"]


def _wait_steering(child: Child, timeout: float, pred=lambda m: True) -> SteeringMsg | None:
    ev = child.wait_for(lambda e: e.get("topic") == "steering" and pred(SteeringMsg.model_validate(e["json"])),
                        timeout)
    return None if ev is None else SteeringMsg.model_validate(ev["json"])


def _run(args: list[str], env: dict[str, str] | None = None, timeout: float = 60) -> tuple[int, str]:
    import subprocess

    p = subprocess.run(args, env=env or clean_env(), capture_output=True, text=True, timeout=timeout,
                       cwd=Path(__file__).resolve().parents[2])
    return p.returncode, p.stderr


# -- the network -------------------------------------------------------------------------------------

def test_peer_absent_at_start_then_lost_and_back(assets, tmp_path):
    """The daemon connects to a peer that is not there yet, then goes away and comes back:
    the pipeline keeps running throughout and publishing resumes each time."""
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="p1",
                       connect=[f"tcp/127.0.0.1:{port}"])
    sub_args = subscriber_args("croprow/p1", listen=f"tcp/127.0.0.1:{port}")
    listener = NotifyListener()
    with Child(daemon_args("--config", str(cfg)), env=clean_env(NOTIFY_SOCKET=listener.name),
               log=tmp_path / "daemon.log") as daemon:
        # the clock starts at READY: on a loaded machine the start-up alone (imports, model) can take seconds
        deadline = time.monotonic() + 60
        while not listener.times("READY=1") and time.monotonic() < deadline and daemon.proc.poll() is None:
            time.sleep(0.05)
        listener.close()
        assert listener.times("READY=1"), daemon.log_text()
        time.sleep(2.0)  # running with nobody to talk to
        assert daemon.proc.poll() is None, daemon.log_text()
        with Child(sub_args, stdin=True, log=tmp_path / "sub1.log") as sub:
            first = _wait_steering(sub, 15)
            assert first is not None, daemon.log_text()
            # 2 s at 30 frames/s is ~60 messages; a loop waiting for the peer would have sent ~0 (generous: busy CI)
            assert first.sequence >= 10, "the loop did not run while the peer was absent"
            sub.drain(0.5)
            before = _steering(sub)[-1].sequence
            sub.stop(signal.SIGKILL)  # the peer dies without saying goodbye
        time.sleep(1.5)
        with Child(sub_args, stdin=True, log=tmp_path / "sub2.log") as sub:
            again = _wait_steering(sub, 15)
            assert again is not None, daemon.log_text()
            # >= 1.5 s without the peer: ~45 frames at 30/s; a loop blocked on the peer would add ~0
            assert again.sequence - before >= 10, "the loop stopped while the peer was gone"
            h = health_via_zenoh(sub)
            assert h is not None and h["frames_processed"] >= again.sequence * 0.9
        assert daemon.proc.poll() is None


def test_client_mode_without_router_at_start(assets, tmp_path):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="c1")
    args = daemon_args("--config", str(cfg), "--mode", "client", "--connect", f"tcp/127.0.0.1:{port}")
    with Child(args, log=tmp_path / "daemon.log") as daemon:
        deadline = time.monotonic() + 60  # start-up alone can take seconds on a loaded machine
        while "zenoh session not open" not in daemon.log_text() and time.monotonic() < deadline:
            assert daemon.proc.poll() is None, daemon.log_text()
            time.sleep(0.1)
        assert "zenoh session not open" in daemon.log_text()
        time.sleep(2.0)  # running, with the session still not open
        assert daemon.proc.poll() is None, daemon.log_text()
        with Child(subscriber_args("croprow/c1", listen=f"tcp/127.0.0.1:{port}"), stdin=True,
                   log=tmp_path / "sub.log") as sub:
            m = _wait_steering(sub, 15)
            assert m is not None, daemon.log_text()
            assert m.sequence >= 10  # processed (and counted) while the session was not open (2 s: ~60 at 30/s)
            h = health_via_zenoh(sub)
            assert h is not None and h["zenoh_open"] and h["status"] == "tracking"


def test_slow_subscriber_does_not_slow_the_loop(assets, tmp_path):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="s1",
                       listen=[f"tcp/127.0.0.1:{port}"])
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/s1", connect=f"tcp/127.0.0.1:{port}", slow_ms=500), stdin=True,
                  log=tmp_path / "slow.log") as slow, \
            Child(subscriber_args("croprow/s1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
                  log=tmp_path / "sub.log") as sub:
        assert _wait_steering(slow, 20) is not None, daemon.log_text()
        assert _wait_steering(sub, 20) is not None
        h1 = health_via_zenoh(sub)
        time.sleep(3.0)
        h2 = health_via_zenoh(sub)
        assert h1 and h2
        rate = (h2["frames_processed"] - h1["frames_processed"]) / (h2["uptime_s"] - h1["uptime_s"])
        # generous bounds for a busy CI machine: a loop held up by the 2 samples/s subscriber would run
        # at ~2 frames/s with latencies of seconds
        assert rate > 12, f"{rate:.1f} frames/s with a slow subscriber (replay at 30)"
        assert h2["latency_ms"]["p95"] < 1000
        sub.drain(0.2)
        slow.drain(0.0)
        assert len(_steering(slow)) < len(_steering(sub)) / 2  # the slow one really lags behind


def test_slow_inference_drops_frames_and_latency_stays_flat(assets, tmp_path):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="i1",
                       listen=[f"tcp/127.0.0.1:{port}"], extra="latency_window = 10")
    env = clean_env(CROPROW_TEST_INFER_DELAY_MS="150")
    with Child(daemon_args("--config", str(cfg)), env=env, log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/i1", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert _wait_steering(sub, 20) is not None, daemon.log_text()
        time.sleep(1.5)
        h1 = health_via_zenoh(sub)
        time.sleep(3.0)
        h2 = health_via_zenoh(sub)
    assert h1 and h2
    assert "TEST HOOK" in daemon.log_text()
    # 30 frames/s in, at most ~6.7/s processed: the rest are dropped, never queued
    assert h2["frames_dropped"] - h1["frames_dropped"] >= 40
    done = h2["frames_processed"] - h1["frames_processed"]
    assert 10 <= done <= 25, done
    # latency = wait for the loop (< one inference) + one inference; a queue would add ~3 s here
    for h in (h1, h2):
        assert h["latency_ms"]["p50"] >= 150 and h["latency_ms"]["p95"] < 1500, h["latency_ms"]
    assert h2["latency_ms"]["p50"] < h1["latency_ms"]["p50"] + 80


# -- model and configuration errors: real process, exit status and stderr ---------------------------

@pytest.mark.parametrize("kind", ["missing", "corrupt", "wrong_shape"])
def test_model_errors_exit_with_one_line_naming_the_file(kind, assets, tmp_path):
    path = tmp_path / f"{kind}.onnx"
    if kind == "corrupt":
        path.write_bytes(b"\x08\x07garbage, not a protobuf" * 10)
    elif kind == "wrong_shape":
        tiny_model(path, kind="wrong_shape")
    rc, err = _run(daemon_args("--model", str(path), "--replay", str(assets["frames"])))
    assert rc == EXIT_MODEL, err
    lines = [x for x in err.splitlines() if x.strip()]
    ours = [x for x in lines if x.startswith("edge-daemon: model error:")]
    assert len(ours) == 1 and str(path) in ours[0], err
    assert "Traceback" not in err


def test_config_errors_name_every_field(assets, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f"""
[source]
kind = "replay"
path = "{assets['frames']}"
fps = 500
[zenoh]
mode = "router"
connect = ["192.168.1.10:7447"]
[daemon]
robot = "no spaces allowed"
[steering]
k_heading = -1
surprise = true
[nonsense]
x = 1
""")
    rc, err = _run(daemon_args("--config", str(bad)))
    assert rc == EXIT_CONFIG, err
    assert str(bad) in err
    for field in ("source.fps", "zenoh.mode", "zenoh.connect", "daemon.robot", "steering.k_heading",
                  "steering.surprise", "nonsense"):
        assert field in err, f"{field} not named:\n{err}"
    assert "Traceback" not in err


@pytest.mark.parametrize(("args", "env", "rc", "needle"), [
    (["--config", "{d}/absent.toml"], {}, EXIT_CONFIG, "config file not found"),
    (["--config", "{d}/syntax.toml"], {}, EXIT_CONFIG, "not valid TOML"),
    (["--replay", "{frames}"], {"CROPROW__MODEL__THREADS": "0"}, EXIT_CONFIG, "model.threads"),
    (["--replay", "{frames}", "--connect", "localhost"], {}, EXIT_CONFIG, "zenoh.connect"),
    (["--replay", "{frames}"], {"CROPROW__ZENOH__OPTIONS": '{"no/such/key" = 1}'}, EXIT_CONFIG,
     "zenoh.options.no/such/key"),
    (["--replay", "{frames}"], {"CROPROW_TEST_INFER_DELAY_MS": "slow"}, EXIT_CONFIG, "CROPROW_TEST_INFER_DELAY_MS"),
    (["--replay", "{d}/no-such-folder"], {}, EXIT_NOINPUT, "does not exist"),
    (["--frobnicate"], {}, EXIT_USAGE, "unrecognized arguments"),
])
def test_start_up_errors_have_distinct_statuses(args, env, rc, needle, assets, tmp_path):
    (tmp_path / "syntax.toml").write_text("[source\nkind = 1\n")
    args = [a.format(d=tmp_path, frames=assets["frames"]) for a in args]
    code, err = _run(daemon_args(*args), env=clean_env(**env))
    assert code == rc, err
    assert needle in err, err
    assert "Traceback" not in err


# -- safety: no rows -> stop after stop_after_s -------------------------------------------------------

def test_no_rows_turns_into_a_stop_after_stop_after_s(assets, tmp_path):
    frames = tmp_path / "frames"
    write_frames(frames, 10, rows=True)
    empty = write_frames(tmp_path / "empty", 30, rows=False)
    for i, f in enumerate(sorted(empty.iterdir())):
        f.rename(frames / f"{10 + i:04d}.png")
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], frames, robot="n1", listen=[f"tcp/127.0.0.1:{port}"])
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/n1", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert _wait_steering(sub, 20) is not None, daemon.log_text()
        sub.drain(3.0)  # > one 40-frame loop at 30 Hz
    msgs = _steering(sub)
    last_rows_ns = None
    saw_hold = saw_stop = False
    for m in msgs:
        if m.status in ("tracking", "degraded"):
            last_rows_ns = m.capture_stamp_ns
            assert not m.stop
        elif m.status == "no_rows" and last_rows_ns is not None:
            gap = (m.capture_stamp_ns - last_rows_ns) / 1e9
            if m.stop:
                saw_stop = True
                assert gap >= 0.5 - 1e-6 and m.linear_speed == 0.0 and m.yaw_rate == 0.0
                assert "no rows for" in m.reason
            else:
                saw_hold = True
                assert gap < 0.5 and "holding course" in m.reason
    assert saw_hold and saw_stop, [(m.status, m.stop) for m in msgs]
    # the TwistStamped of a stop carries zero speed
    stops = {m.publish_stamp_ns for m in msgs if m.stop}
    zero = [decode_twist_stamped(base64.b64decode(e["b64"])) for e in sub.events if e.get("topic") == "cmd_vel"]
    assert any(c.stamp_ns in stops and c.linear_x == 0.0 and c.angular_z == 0.0 for c in zero)


# -- the camera: stalls, losses and a stuck driver (in-process daemon, scripted camera) ---------------

class ScriptedCamera(Source):
    """A camera double driven by ``mode``: 'ok' 30 Hz frames; 'stall' waits ``timeout_s`` then
    raises SourceTimeout (what a stalled RealSense does); 'lost' raises SourceLost; 'stuck'
    blocks inside read() until the mode changes (a hung driver)."""

    name = "scripted"

    def __init__(self, images: list[np.ndarray], timeout_s: float) -> None:
        super().__init__()
        self.images, self.timeout_s = images, timeout_s
        self.mode = "ok"
        self.seq = 0
        self.changed = threading.Event()

    def set(self, mode: str) -> None:
        self.mode = mode
        self.changed.set()

    def _read(self) -> Frame:
        mode = self.mode
        if mode == "stall":
            time.sleep(self.timeout_s)
            raise SourceTimeout(f"no frame for {self.timeout_s * 1e3:.0f} ms")
        if mode == "lost":
            time.sleep(0.05)
            raise SourceLost("camera unplugged")
        if mode == "stuck":
            while self.mode == "stuck":
                self.changed.wait(0.05)
                self.changed.clear()
        time.sleep(1 / 30)
        self.seq += 1
        return Frame(seq=self.seq, stamp_ns=time.time_ns(), bgr=self.images[self.seq % len(self.images)],
                     name="scripted:0")


def _in_process_daemon(assets, port: int, notifier: Notifier | None = None, **daemon_kw):
    cfg = Config.model_validate({
        "source": {"kind": "realsense", "timeout_ms": 300, "reconnect_backoff_s": (0.1, 0.2)},
        "model": {"path": str(assets["model"]), "threads": 1},
        "tiling": {"mode": "squash", "tile_size": 256},
        "rows": {"work_height": 128},
        "zenoh": {"listen": [f"tcp/127.0.0.1:{port}"], "retry_ms": (200, 1000)},
        "daemon": {"robot": "cam1", **daemon_kw},
    })
    images = [cv2.imread(str(p)) for p in sorted(assets["frames"].iterdir())]
    camera = ScriptedCamera(images, timeout_s=0.3)
    pipeline = Pipeline(cfg, model=RowModel(assets["model"], threads=1))
    daemon = Daemon(cfg, pipeline, camera, notifier=notifier or Notifier({}))
    thread = threading.Thread(target=daemon.run, daemon=True)
    return daemon, camera, thread


def test_camera_stall_and_loss_command_a_stop_at_once_and_recover(assets, tmp_path):
    port = free_port()
    daemon, camera, thread = _in_process_daemon(assets, port)
    with Child(subscriber_args("croprow/cam1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
               log=tmp_path / "sub.log") as sub:
        thread.start()
        try:
            assert _wait_steering(sub, 15, lambda m: m.status == "tracking")
            camera.set("stall")
            t_stall = time.time_ns()
            m = _wait_steering(sub, 5, lambda m: m.status == "no_camera")
            assert m is not None and m.stop and m.linear_speed == 0.0 and m.yaw_rate == 0.0
            # the frame in flight plus timeout_ms (0.3 s), no more
            assert (m.publish_stamp_ns - t_stall) / 1e9 < 0.3 + 0.35, (m.publish_stamp_ns - t_stall) / 1e9
            # the camera thread's timeout, or (when the machine is loaded and the loop's own check runs
            # first) the loop's "no frame for ..." : either way a no_camera stop in time
            assert "camera timeout" in m.reason or "no frame for" in m.reason, m.reason
            time.sleep(0.6)
            camera.set("lost")
            assert _wait_steering(sub, 5, lambda m: m.status == "no_camera" and "unplugged" in m.reason)
            time.sleep(0.5)
            camera.set("ok")
            back = _wait_steering(sub, 5, lambda m: m.status == "tracking" and m.publish_stamp_ns > t_stall)
            assert back is not None and not back.stop
            sub.drain(0.3)
            h = health_via_zenoh(sub)
        finally:
            daemon.stop_event.set()
            thread.join(5)
            daemon.shutdown()
    stops = [m for m in _steering(sub) if m.status == "no_camera"]
    assert len(stops) >= 8, len(stops)  # repeated (every republish_s) while the camera was away
    assert all(m.stop and m.frame_seq is None for m in stops)
    assert h and h["camera_faults"] >= 2


def test_stuck_capture_commands_a_stop_and_withholds_watchdog_pings(assets, tmp_path):
    import socket
    import uuid

    name = f"@croprow-test-{uuid.uuid4().hex}"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(b"\0" + name[1:].encode())
    server.settimeout(0.05)
    pings: list[float] = []
    stop = threading.Event()

    def listen() -> None:
        while not stop.is_set():
            try:
                if b"WATCHDOG=1" in server.recv(1024):
                    pings.append(time.monotonic())
            except TimeoutError:
                pass

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()
    notifier = Notifier({"NOTIFY_SOCKET": name, "WATCHDOG_USEC": "200000"})  # ping every 0.1 s
    # capture stuck threshold = watchdog_timeout_s + timeout_ms + largest reconnect delay = 0.4 + 0.3 + 0.2 s
    daemon, camera, thread = _in_process_daemon(assets, free_port(), notifier, watchdog_timeout_s=0.4)
    thread.start()
    try:
        deadline = time.monotonic() + 10
        while daemon.status != "tracking" and time.monotonic() < deadline:
            time.sleep(0.02)
        assert daemon.status == "tracking"
        camera.set("stuck")
        t0 = time.monotonic()
        while daemon.status != "no_camera" and time.monotonic() < t0 + 3:
            time.sleep(0.01)
        assert daemon.status == "no_camera" and "no frame for" in daemon.reason
        assert time.monotonic() - t0 < 0.3 + 0.3
        time.sleep(2.0)
        assert pings and pings[-1] - t0 < 0.9 + 0.3, "pings went on with the capture thread stuck"
        assert daemon.status == "no_camera"  # stops are still being sent
        camera.set("ok")
        t1 = time.monotonic()
        while not (pings and pings[-1] > t1) and time.monotonic() < t1 + 3:
            time.sleep(0.02)
        assert pings[-1] > t1, "pings did not resume"
    finally:
        daemon.stop_event.set()
        thread.join(5)
        daemon.shutdown()
        stop.set()
        listener.join(1)
        server.close()


# -- soak ----------------------------------------------------------------------------------------------

def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


@pytest.mark.slow
def test_soak_memory_is_flat(assets, tmp_path):
    """A looping replay of thousands of small frames: peak RSS of the last quarter within 10%
    of the first quarter's (after start-up). At least 30 s and 1,500 frames (~50 frames/s here; a
    loaded machine gets up to 90 s to reach them)."""
    min_s, max_s, min_frames = 30.0, 90.0, 1500
    model = tiny_model(tmp_path / "tiny128.onnx", size=128)
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", model, assets["frames"], robot="soak", rate_hz=150,
                       listen=[f"tcp/127.0.0.1:{port}"])
    text = cfg.read_text().replace("tile_size = 256", "tile_size = 128").replace("work_height = 128",
                                                                                 "work_height = 64")
    cfg.write_text(text)
    samples: list[tuple[float, int]] = []
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/soak", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert _wait_steering(sub, 20) is not None, daemon.log_text()
        h0 = health_via_zenoh(sub)
        t0 = time.monotonic()
        seen, next_check = 0, min_s
        while (t := time.monotonic() - t0) < max_s and (t < min_s or seen < min_frames):
            samples.append((t, _rss_kb(daemon.proc.pid)))
            sub.events.clear()  # the subscriber's messages are not what is measured
            sub.drain(0.25)
            if t >= next_check:  # past the minimum time: how many frames so far (every 2 s)
                h = health_via_zenoh(sub)
                seen, next_check = (h["frames_processed"] - h0["frames_processed"] if h and h0 else 0), t + 2.0
        duration = time.monotonic() - t0
        h1 = health_via_zenoh(sub)
        sub.events.clear()
    assert h0 and h1
    q = duration / 4
    first = max(kb for t, kb in samples if t < q)
    last = max(kb for t, kb in samples if t >= 3 * q)
    frames = h1["frames_processed"] - h0["frames_processed"]
    growth = (last - first) / first
    summary = {"frames": frames, "seconds": round(duration, 1), "fps": round(frames / duration, 1),
               "rss_first_quarter_peak_mb": round(first / 1024, 1), "rss_last_quarter_peak_mb": round(last / 1024, 1),
               "growth_pct": round(100 * growth, 2), "dropped": h1["frames_dropped"],
               "latency_p95_ms": h1["latency_ms"]["p95"]}
    print("SOAK", json.dumps(summary))
    assert frames >= min_frames, summary
    assert growth < 0.10, summary


# real processes / closed-loop drives / training: seconds to minutes each (deselect with -m "not slow")
pytestmark = pytest.mark.slow
