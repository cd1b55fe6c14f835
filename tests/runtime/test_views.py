"""Issue 20: the overlay stream and tracked-row Path over Zenoh, MCAP recording and replay, the
Foxglove live view, and mcap inputs for edge-detect / edge-eval.

Real parts: the daemon runs as its own process with the shipped model; subscribers are real
Zenoh peer sessions on 127.0.0.1 (no scouting, explicit endpoints); messages are decoded with
rosbags and recordings read back with ``mcap`` / ``mcap-ros2-support``.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.daemon import PY, REPO, Child, clean_env, daemon_args, free_port

from edge import ros_msgs
from edge.config import Config, RecordConfig, SourceConfig
from edge.messages import rows_message
from edge.pipeline import Pipeline
from edge.record import (
    CMD_VEL_TOPIC,
    IMAGE_TOPIC,
    INFO_TOPIC,
    ROWS_TOPIC,
    STEERING_TOPIC,
    Recorder,
    recorded_rows,
    rotated_name,
)
from edge.source import Frame, Intrinsics, open_source

FIXTURES = REPO / "fixtures"
GT = json.loads((FIXTURES / "ground_truth.json").read_text())
INTR = Intrinsics(**GT["intrinsics"])


def _zenoh_session(endpoint: str):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return zenoh.open(c)


def _health(session, prefix: str) -> dict | None:
    for r in session.get(f"{prefix}/health", timeout=3.0):
        if r.ok is not None:
            return json.loads(r.ok.payload.to_bytes())
    return None


def _fixture_frames(n: int) -> list[Frame]:
    out = []
    for i, fr in enumerate(GT["frames"][:n]):
        data = (FIXTURES / fr["file"]).read_bytes()
        bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        out.append(Frame(seq=i, stamp_ns=1_000_000_000 + i * 33_333_333, bgr=bgr, intrinsics=INTR,
                         name=fr["file"], jpeg=data))
    return out


@pytest.fixture(scope="module")
def recording_with_intrinsics(tmp_path_factory) -> Path:
    """An MCAP of 12 fixture frames with their camera intrinsics, written by the Recorder."""
    path = tmp_path_factory.mktemp("rec") / "drive.mcap"
    r = Recorder(RecordConfig(path=path))
    for fr in _fixture_frames(12):
        assert r.frame(fr)
    assert r.close() and r.dropped == 0 and r.error is None
    return path


def _mount_config(tmp_path: Path, extra: str = "") -> Path:
    m = GT["mount"]
    cfg = tmp_path / "view.toml"
    cfg.write_text(f"[steering.mount]\nheight_m = {m['height_m']}\npitch_deg = {m['pitch_deg']}\n"
                   f"[daemon]\nrobot = \"r1\"\nstatus_interval_s = 1.0\n{extra}")
    return cfg


# -- overlay and Path on Zenoh -------------------------------------------------------------------------

@pytest.mark.slow
def test_overlay_and_path_reach_a_zenoh_subscriber_and_decode_with_rosbags(recording_with_intrinsics, tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    args = daemon_args("--config", str(_mount_config(tmp_path)), "--replay", str(recording_with_intrinsics),
                       "--loop", "--listen", ep, "--record", str(tmp_path / "again.mcap"))
    with Child(args, log=tmp_path / "daemon.log") as d, _zenoh_session(ep) as s:
        path_sub = s.declare_subscriber("croprow/r1/path")
        deadline = time.monotonic() + 60
        health = None
        while time.monotonic() < deadline and not (health and health["frames_processed"] >= 3):
            time.sleep(0.3)
            health = _health(s, "croprow/r1")
        assert health is not None, d.log_text()
        # nobody subscribes to the overlay yet: nothing is drawn
        assert health["overlays_sent"] == 0
        overlay_sub = s.declare_subscriber("croprow/r1/overlay")
        img = path = None
        while time.monotonic() < deadline and (img is None or path is None):
            smp = overlay_sub.try_recv()
            if smp is not None and img is None:
                img = ros_msgs.decode(smp.payload.to_bytes(), ros_msgs.COMPRESSED_IMAGE)
            smp = path_sub.try_recv()
            if smp is not None and path is None:
                path = ros_msgs.decode(smp.payload.to_bytes(), ros_msgs.PATH)
            time.sleep(0.02)
        assert img is not None and path is not None, d.log_text()
        overlay_sub.undeclare()
        path_sub.undeclare()
        after = _health(s, "croprow/r1")
    # overlay: a JPEG, at most 640 px wide, stamped with the frame's capture time in the camera frame
    assert img.format == "jpeg" and img.header.frame_id == "camera_color_optical_frame"
    pic = cv2.imdecode(np.frombuffer(bytes(img.data), np.uint8), cv2.IMREAD_COLOR)
    assert pic is not None and pic.shape[1] <= 640 and pic.shape[:2] == (360, 640)
    assert ros_msgs.stamp_ns_of(img.header) >= 1_000_000_000
    assert after["overlays_sent"] >= 1
    # the recording's counters are in health
    assert after["record_file"] == str(tmp_path / "again.mcap") and after["record_written"] > 0
    assert after["record_dropped"] >= 0 and after["record_error"] is None
    # the tracked row on the ground, base_link (x forward, y left), near -> far
    assert path.header.frame_id == "base_link"
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    assert len(xy) >= 2 and np.isfinite(xy).all()
    assert (xy[:, 0] > 0).all() and (np.diff(xy[:, 0]) > 0).all()
    assert np.abs(xy[:, 1]).max() < 2.0   # the followed row is near the robot, not across the field
    assert all(p.header.frame_id == "base_link" for p in path.poses)


def test_overlay_draws_mask_rows_tracked_row_and_status_on_a_fixture(default_model):
    from edge.overlay import TRACKED_BGR, draw_overlay, encode_jpeg, tracked_path

    cfg = Config()
    cfg.model.path = default_model
    fr = _fixture_frames(1)[0]
    res = Pipeline(cfg).process(fr)
    assert res.rows and res.steering.target_rows
    img = draw_overlay(res, latency_ms=61.0)
    assert img.shape == (360, 640, 3)
    # the tracked row is drawn in its own colour; the status line is on a black band at the top
    assert (np.abs(img.astype(int) - TRACKED_BGR).sum(axis=2) < 30).sum() > 200
    assert img[2:8, 2:60].mean() < 120
    assert len(encode_jpeg(img)) < 200_000
    m = cfg.steering.mount.model_copy(update=GT["mount"])
    xy = tracked_path(res.steering, (1280, 720), INTR, m)
    assert xy is not None and (np.diff(xy[:, 0]) > 0).all()
    # the rendered drive follows its centre row: it is under the robot within 0.3 m
    assert abs(xy[0, 1]) < 0.3


# -- recording -----------------------------------------------------------------------------------------

@pytest.mark.slow
def test_daemon_recording_reads_back_with_mcap_and_replays_to_the_same_rows(tmp_path, default_model):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = tmp_path / "field-day.mcap"
    port = free_port()
    # a loaded machine must not turn frames stale here: a stale frame is recorded without rows
    proc = subprocess.run(daemon_args("--replay", str(FIXTURES), "--rate", "4", "--record", str(out),
                                      "--listen", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING"),
                          cwd=REPO, env=clean_env(CROPROW__DAEMON__MAX_FRAME_AGE_MS="5000"), capture_output=True,
                          text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = {c.topic: (summary.schemas[c.schema_id].name, c.message_encoding)
                    for c in summary.channels.values()}
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        print("\nchannels of", out.name)
        for topic, (schema, enc) in sorted(channels.items()):
            print(f"  {topic:40s} {schema:36s} {enc:5s} {counts.get(topic, 0)} messages")
        assert channels[IMAGE_TOPIC] == ("sensor_msgs/msg/CompressedImage", "cdr")
        assert channels[CMD_VEL_TOPIC] == ("geometry_msgs/msg/TwistStamped", "cdr")
        assert channels[STEERING_TOPIC][1] == channels[ROWS_TOPIC][1] == "json"
        assert INFO_TOPIC not in channels   # the image folder has no intrinsics
        images, twists = [], []
        for _s, ch, msg, dec in reader.iter_decoded_messages(topics=[IMAGE_TOPIC, CMD_VEL_TOPIC]):
            if ch.topic == IMAGE_TOPIC:
                images.append((msg.sequence, dec))
            else:
                twists.append(dec)
    assert len(images) >= 8 and twists  # of 40 frames; a busy machine drops some
    seq0, img0 = images[0]
    assert img0.format == "jpeg"
    # the frames are the fixture JPEGs as they were, stamped with their capture times
    assert bytes(img0.data) == (FIXTURES / "frames" / f"{seq0:06d}.jpg").read_bytes()
    assert img0.header.stamp.sec * 10**9 + img0.header.stamp.nanosec == round(seq0 * 1e9 / 4)
    assert all(t.header.frame_id == "base_link" for t in twists)

    # replay through the pipeline: the same rows as recorded, and as the original folder gives
    recorded = recorded_rows(out)
    assert set(recorded) == {s for s, _ in images}
    cfg = Config()
    cfg.model.path = default_model
    pipe = Pipeline(cfg)
    folder = {}
    with open_source(SourceConfig(path=FIXTURES, realtime=False)) as src:
        for fr in src:
            if fr.seq in recorded:
                folder[fr.seq] = _rows_json(pipe, fr)
    replayed = {}
    with open_source(SourceConfig(path=out, realtime=False)) as src:
        for fr in src:
            replayed[fr.seq] = _rows_json(pipe, fr)
    assert replayed.keys() == recorded.keys()
    assert all(replayed[k] == recorded[k]["rows"] for k in recorded)
    assert replayed == folder
    assert sum(len(v) for v in replayed.values()) >= 3 * len(replayed)   # rows were found


def _rows_json(pipe: Pipeline, fr: Frame) -> list:
    r = pipe.process(fr)
    h, w = fr.bgr.shape[:2]
    return json.loads(rows_message(r.rows, (w, h), robot="x", sequence=0, frame=fr,
                                   publish_stamp_ns=0).model_dump_json())["rows"]


def test_mcap_source_gives_frames_intrinsics_and_depth_and_loops(tmp_path):
    path = tmp_path / "d.mcap"
    r = Recorder(RecordConfig(path=path))
    frames = []
    for i in range(3):
        bgr = np.full((96, 128, 3), 40 * i, np.uint8)
        depth = np.full((96, 128), 1000 + i, np.uint16)
        frames.append(Frame(seq=10 + i, stamp_ns=5_000_000_000 + i * 100_000_000, bgr=bgr, depth=depth,
                            intrinsics=Intrinsics(128, 96, 100.0, 100.0, 63.5, 47.5)))
        r.frame(frames[-1])
    assert r.close()
    with open_source(SourceConfig(path=path, realtime=False, loop=True)) as src:
        got = [src.read() for _ in range(5)]
    assert [f.seq for f in got] == [10, 11, 12, 13, 14]
    assert [f.stamp_ns for f in got[:3]] == [f.stamp_ns for f in frames]
    assert got[3].stamp_ns == got[2].stamp_ns + 100_000_000
    assert all(f.intrinsics == Intrinsics(128, 96, 100.0, 100.0, 63.5, 47.5) for f in got)
    assert [int(f.depth[0, 0]) for f in got] == [1000, 1001, 1002, 1000, 1001]
    # encoded at record.jpeg_quality: near the original, not equal
    assert np.abs(got[1].bgr.astype(int) - 40).max() <= 2


def test_recorder_never_blocks_drops_and_counts_when_the_writer_is_behind(tmp_path):
    r = Recorder(RecordConfig(path=tmp_path / "q.mcap", queue=8, jpeg_quality=95))
    big = np.random.default_rng(0).integers(0, 255, (720, 1280, 3), np.uint8)   # slow to encode
    offered = 60
    accepted = sum(r.frame(Frame(seq=i, stamp_ns=i, bgr=big)) for i in range(offered))
    assert r.dropped > 0 and accepted + r.dropped == offered
    assert r.close(timeout=60)
    assert r.written == accepted and r.error is None
    from mcap.reader import make_reader

    with open(tmp_path / "q.mcap", "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == accepted


def test_recorder_rotates_by_size_and_by_time(tmp_path):
    base = tmp_path / "run.mcap"
    r = Recorder(RecordConfig(path=base, max_mb=0.05))
    for fr in _fixture_frames(6):  # ~50-100 kB JPEGs: one file per frame or two
        r.frame(fr)
        time.sleep(0.05)
    assert r.close()
    assert len(r.files) >= 3 and r.files[:2] == [base, rotated_name(base, 1)]
    with open_source(SourceConfig(path=r.files[1], realtime=False)) as src:
        assert len(list(src)) >= 1
    t = [0.0]
    r = Recorder(RecordConfig(path=tmp_path / "t.mcap", max_s=10), clock=lambda: t[0])
    for i, fr in enumerate(_fixture_frames(4)):
        t[0] = 6.0 * i
        r.frame(fr)
        time.sleep(0.1)  # let the writer take it at this clock
    assert r.close()
    assert [p.name for p in r.files] == ["t.mcap", "t_001.mcap"]


def test_record_to_an_unwritable_place_is_one_line_and_exit_73(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = subprocess.run(daemon_args("--replay", str(FIXTURES), "--record", str(blocker / "run.mcap")),
                          cwd=REPO, env=clean_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 73
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("edge-daemon: record error:") and "run.mcap" in lines[-1]
    assert "Traceback" not in proc.stderr


# -- live view -----------------------------------------------------------------------------------------

def test_foxglove_without_the_viz_extra_is_one_line_and_exit_69(tmp_path):
    code = ("import sys; sys.modules['foxglove'] = None\nfrom edge.daemon import main\n"
            f"sys.exit(main(['--replay', {str(FIXTURES)!r}, '--foxglove']))")
    proc = subprocess.run([PY, "-c", code], cwd=REPO, env=clean_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 69
    last = proc.stderr.strip().splitlines()[-1]
    assert "croprow-edge[viz]" in last and "foxglove" in last and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_foxglove_live_view_serves_steering_and_overlay_on_localhost(tmp_path):
    pytest.importorskip("foxglove", reason="the viz extra (foxglove-sdk) is not installed")
    websocket = pytest.importorskip("websocket", reason="websocket-client (dev extra) is not installed")
    port = free_port()
    args = daemon_args("--replay", str(FIXTURES), "--loop", "--foxglove", f"127.0.0.1:{port}",
                       "--listen", f"tcp/127.0.0.1:{free_port()}")
    with Child(args, log=tmp_path / "daemon.log") as d:
        deadline = time.monotonic() + 60
        ws = None
        while ws is None and time.monotonic() < deadline:
            time.sleep(0.3)
            try:
                ws = websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], timeout=5)
            except OSError:
                continue
        assert ws is not None, d.log_text()
        channels: dict[str, int] = {}
        expected = {"/croprow/steering", "/croprow/rows", "/croprow/health", "/croprow/overlay", "/croprow/path",
                    "/cmd_vel"}
        # a client connecting while the channels are still being made gets one advertisement per channel
        while time.monotonic() < deadline and not expected <= channels.keys():
            m = ws.recv()
            if isinstance(m, str) and json.loads(m).get("op") == "advertise":
                channels.update({c["topic"]: c["id"] for c in json.loads(m)["channels"]})
        assert expected <= channels.keys()
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": channels["/croprow/steering"]}, {"id": 2, "channelId": channels["/croprow/overlay"]}]}))
        got: dict[int, bytes] = {}
        # the first frames may go out as stale stops on a loaded machine (the first inference is the
        # slowest): wait for a steering message of a fresh frame
        while time.monotonic() < deadline and len(got) < 2:
            m = ws.recv()
            if isinstance(m, bytes) and m[0] == 1:   # message data: op, subscription id, log time, payload
                sub_id, payload = int.from_bytes(m[1:5], "little"), m[13:]
                if sub_id == 1 and json.loads(payload)["status"] == "stale":
                    continue
                got.setdefault(sub_id, payload)
        ws.close()
        # wait for the daemon's loop (and its signal handler) before stopping it
        while "ready:" not in d.log_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert d.stop() == 0, d.log_text()
    steering = json.loads(got[1])
    assert steering["robot"] == "robot1" and steering["status"] in ("tracking", "degraded")
    img = ros_msgs.decode(got[2], ros_msgs.COMPRESSED_IMAGE)   # overlay drawn for the viewer (no Zenoh subscriber)
    assert img.format == "jpeg" and cv2.imdecode(np.frombuffer(bytes(img.data), np.uint8), 1).shape[1] == 640


# -- mcap inputs for edge-detect and edge-eval ------------------------------------------------------------

def test_edge_detect_and_edge_eval_accept_an_mcap(recording_with_intrinsics, tmp_path, default_model):
    from edge.detect import main as detect
    from lab.evaluate import main as evaluate

    assert detect([str(recording_with_intrinsics), "--out", str(tmp_path / "det"), "--no-progress"]) == 0
    lines = [json.loads(x) for x in (tmp_path / "det" / "rows.jsonl").read_text().splitlines()]
    assert [x["image"] for x in lines] == [f"drive.mcap#{i}" for i in range(12)]
    assert all(x["width"] == 1280 and x["rows"] for x in lines)
    assert (tmp_path / "det" / "drive_000000.png").is_file()
    # edge-eval scores against the rows the recording holds; this one has none: one clear line
    assert evaluate([str(recording_with_intrinsics), "--out", str(tmp_path / "ev"), "--no-progress"]) == 2


@pytest.mark.slow
def test_edge_eval_scores_a_daemon_recording_against_its_recorded_rows(tmp_path, default_model):
    from lab.evaluate import main as evaluate

    out = tmp_path / "r.mcap"
    proc = subprocess.run(daemon_args("--replay", str(FIXTURES), "--rate", "6", "--record", str(out),
                                      "--listen", f"tcp/127.0.0.1:{free_port()}", "--log-level", "WARNING"),
                          cwd=REPO, env=clean_env(), capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert evaluate([str(out), "--out", str(tmp_path / "ev"), "--mode", "tiles", "--no-baseline",
                     "--no-progress"]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    t = m["tables"]["all"]["unet-tiles"]
    # the same model and settings as on the day: it finds the rows it recorded
    assert m["images"] >= 5 and t["row_precision"] > 0.95 and t["row_recall"] > 0.95


# -- overlay cost in edge-bench -----------------------------------------------------------------------------

def test_edge_bench_overlay_subscriber_reports_both_and_the_ratio(tmp_path):
    """edge-bench --overlay-subscriber as a real process: alternate blocks with and without a real
    Zenoh subscriber; the overlays reach it only in the subscribed blocks."""
    from support.daemon import write_frames

    from edge.bench import build_exg_model, save_model

    model = save_model(build_exg_model(256), tmp_path / "exg.onnx")
    frames = write_frames(tmp_path / "frames", n=6, size=(320, 180))
    out = tmp_path / "b.json"
    proc = subprocess.run([PY, "-m", "edge.bench", "--replay", str(frames), "--model", str(model), "--frames", "40",
                           "--warmup", "2", "--overlay-subscriber", "--overlay-block", "10", "--no-progress",
                           "--json", str(out), "--budget-p95-ms", "10000", "--budget-p99-ms", "10000"],
                          cwd=REPO, env=clean_env(CROPROW__OVERLAY__HZ="30"), capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stderr
    o = json.loads(out.read_text())["overlay"]
    assert o["subscribed"]["frames"] == o["unsubscribed"]["frames"] == 20
    assert o["ratio_mean"] == pytest.approx(o["subscribed"]["mean_ms"] / o["unsubscribed"]["mean_ms"])
    # none is drawn while nobody subscribes (the unsubscribed blocks come first)
    assert 1 <= o["overlays_sent"] <= 20 and o["overlays_received"] >= 1
    assert o["draw_encode"]["p50_ms"] > 0
    assert "overlay: end to end mean" in proc.stdout
