"""Safe by default: evidence before steering, bounded commands, stale frames, the stop path,
set-up failures, a closed network (issue 16's probes, each held by a test here).

Real parts: the shipped model and the fixtures' frames, real daemon processes, real Zenoh
sessions on 127.0.0.1 (peer or client/router mode, multicast scouting off).
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import zenoh
from support.daemon import (
    REPO,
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
from edge.daemon import EXIT_CONFIG, EXIT_MODEL, EXIT_NOINPUT, EXIT_UNAVAILABLE
from edge.evidence import frame_quality
from edge.messages import bounded_command, decode_twist_stamped, twist_stamped_cdr
from edge.pipeline import Pipeline
from edge.source import BadFrame, Frame, _header_size, decode_image

FIXTURE = REPO / "fixtures" / "frames" / "000000.jpg"


def probe_frames() -> dict[str, np.ndarray]:
    """Frames with nothing to steer by (lens cap, fog, sky, blank, saturated, noise...)."""
    rng = np.random.default_rng(0)
    f = cv2.resize(cv2.imread(str(FIXTURE)), (1280, 720))
    return {
        "grey": np.full((720, 1280, 3), 128, np.uint8),
        "black": np.zeros((720, 1280, 3), np.uint8),
        "white": np.full((720, 1280, 3), 255, np.uint8),
        "noise": rng.integers(0, 256, (720, 1280, 3), dtype=np.uint8),
        "grey_noise": np.clip(128 + rng.normal(0, 20, (720, 1280, 3)), 0, 255).astype(np.uint8),
        "sky": np.tile(np.linspace((235, 200, 170), (190, 150, 120), 720)[:, None, :], (1, 1280, 1)).astype(np.uint8),
        "heavy_blur": cv2.GaussianBlur(f, (0, 0), 25),
        "over_exposed": np.clip(f.astype(np.int32) * 12, 0, 255).astype(np.uint8),
        "under_exposed": (f * 0.05).astype(np.uint8),
    }


@pytest.fixture(scope="module")
def assets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("safety")
    return {"model": tiny_model(d / "tiny.onnx"), "frames": write_frames(d / "frames", 8), "dir": d}


@pytest.fixture(scope="module")
def shipped_pipeline(default_model: Path) -> Pipeline:
    return Pipeline(Config())


# -- evidence before steering -----------------------------------------------------------------------

@pytest.mark.parametrize("name", list(probe_frames()))
def test_featureless_frames_give_no_rows_and_no_steering(shipped_pipeline: Pipeline, name: str):
    bgr = probe_frames()[name]
    shipped_pipeline.steering.reset()
    res = shipped_pipeline.process(Frame(seq=0, stamp_ns=0, bgr=bgr, name=name))
    assert res.rows == [], (name, res.quality)
    st = res.steering
    assert st.status == "no_rows" and st.yaw_rate == 0.0, st
    assert st.reason, "a no_rows frame says why"


def test_the_fixtures_pass_the_quality_gate_and_still_steer(shipped_pipeline: Pipeline):
    for p in sorted((REPO / "fixtures" / "frames").glob("*.jpg"))[:10]:
        q = frame_quality(cv2.imread(str(p)))
        assert q.verdict == "ok", (p.name, q)
    shipped_pipeline.steering.reset()
    res = shipped_pipeline.process(Frame(seq=0, stamp_ns=0, bgr=cv2.imread(str(FIXTURE)), name="f"))
    assert len(res.rows) >= 3 and res.steering.status in ("tracking", "degraded")


def test_mild_blur_and_glare_are_degraded_not_tracking():
    f = cv2.resize(cv2.imread(str(FIXTURE)), (1280, 720))
    assert frame_quality(cv2.GaussianBlur(f, (0, 0), 14)).verdict == "degraded"
    glare = f.copy()
    glare[:, : 1280 * 2 // 5] = 255
    assert frame_quality(glare).verdict == "degraded"


def test_edge_detect_finds_no_rows_in_featureless_frames(tmp_path: Path):
    folder = tmp_path / "probes"
    folder.mkdir()
    for name, bgr in probe_frames().items():
        cv2.imwrite(str(folder / f"{name}.png"), bgr)
    p = subprocess.run([sys.executable, "-m", "edge.detect", str(folder), "--out", str(tmp_path / "out"),
                        "--no-progress"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in (tmp_path / "out" / "rows.jsonl").read_text().splitlines()]
    assert len(lines) == len(probe_frames())
    for rec in lines:
        assert rec["rows"] == [], rec["image"]


def test_daemon_on_a_grey_replay_never_steers(tmp_path: Path):
    frames = tmp_path / "grey"
    frames.mkdir()
    for i in range(4):
        cv2.imwrite(str(frames / f"{i:03d}.png"), np.full((720, 1280, 3), 128, np.uint8))
    port = free_port()
    args = daemon_args("--replay", str(frames), "--loop", "--rate", "10", "--robot", "grey",
                       "--listen", f"tcp/127.0.0.1:{port}")
    with Child(args, log=tmp_path / "d.log") as d, \
            Child(subscriber_args("croprow/grey", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("topic") == "steering", 60), d.log_text()
        sub.drain(2.0)
    steer = [e["json"] for e in sub.events if e.get("topic") == "steering"]
    cmds = [decode_twist_stamped(__import__("base64").b64decode(e["b64"])) for e in sub.events
            if e.get("topic") == "cmd_vel"]
    assert len(steer) >= 5 and cmds
    assert all(m["status"] in ("no_rows", "stale", "shutdown") and m["rows_seen"] == 0 for m in steer), \
        [(m["status"], m["reason"]) for m in steer[:3]]
    assert all(c.angular_z == 0.0 for c in cmds)
    assert all(c.linear_x == 0.0 for c in cmds)  # no rows seen since start: a stop
    assert any("no image contrast" in m["reason"] for m in steer)


# -- bounded commands --------------------------------------------------------------------------------

@pytest.mark.parametrize("env", [{"CROPROW__STEERING__MAX_YAW_RATE": "inf"},
                                 {"CROPROW__STEERING__SPEED_M_S": "1e300"},
                                 {"CROPROW__STEERING__K_HEADING": "1e308"},
                                 {"CROPROW__STEERING__SPEED_M_S": "nan"}])
def test_unbounded_limits_are_exit_78_naming_the_field(tmp_path: Path, env: dict[str, str]):
    p = subprocess.run(daemon_args("--replay", str(REPO / "fixtures")), cwd=REPO, env=clean_env(**env),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_CONFIG, p.stderr
    field = next(iter(env)).split("__")[-1].lower()
    assert f"steering.{field}" in p.stderr and "Traceback" not in p.stderr


def test_commands_are_bounded_at_the_edge():
    assert bounded_command(1e300, 2.8e307, 1.0, 0.6)[:2] == (1.0, 0.6)
    assert bounded_command(1.0, -50.0, 1.0, 0.6)[:2] == (1.0, -0.6)
    assert bounded_command(-2.0, 0.0)[:2] == (0.0, 0.0)
    for bad in (math.inf, -math.inf, math.nan):
        assert bounded_command(bad, 0.1)[:2] == (0.0, 0.0)
        assert bounded_command(0.5, bad)[:2] == (0.0, 0.0)
    cmd = decode_twist_stamped(twist_stamped_cdr(0, "base_link", 1e300, math.nan))
    assert (cmd.linear_x, cmd.angular_z) == (0.0, 0.0)
    cmd = decode_twist_stamped(twist_stamped_cdr(0, "base_link", 99.0, -99.0))
    assert cmd.linear_x == 3.0 and cmd.angular_z == -3.0


# -- set-up failures ----------------------------------------------------------------------------------

def test_a_taken_listen_port_is_an_exit_before_ready(tmp_path: Path, assets: dict[str, Path]):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    notify = NotifyListener()
    try:
        p = subprocess.run(daemon_args("--replay", str(assets["frames"]), "--model", str(assets["model"]),
                                       "--listen", f"tcp/127.0.0.1:{port}"), cwd=REPO,
                           env=clean_env(NOTIFY_SOCKET=notify.name), capture_output=True, text=True, timeout=60)
        assert p.returncode == EXIT_UNAVAILABLE, p.stderr
        ours = [x for x in p.stderr.splitlines() if x.startswith("edge-daemon:")]
        assert len(ours) == 1 and str(port) in ours[0] and "Traceback" not in p.stderr, p.stderr
        assert not notify.times("READY=1")
    finally:
        taken.close()
        notify.close()


@pytest.mark.parametrize("env, words", [
    ({"CROPROW__ZENOH__PREFIX": "croprow/{nope}"}, "zenoh.prefix"),
    ({"CROPROW__ZENOH__PREFIX": "croprow/$x"}, "zenoh.prefix"),
    ({"CROPROW__ZENOH__CMD_VEL_KEY": "''"}, "zenoh.cmd_vel_key"),
    ({"CROPROW__ZENOH__LISTEN": '["tcp/127.0.0.1:99999"]'}, "zenoh.listen"),
])
def test_bad_keys_and_endpoints_are_exit_78_one_line(tmp_path: Path, env: dict[str, str], words: str):
    p = subprocess.run(daemon_args("--replay", str(REPO / "fixtures")), cwd=REPO, env=clean_env(**env),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_CONFIG, p.stderr
    assert words in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_a_model_with_uint8_input_is_refused(tmp_path: Path, assets: dict[str, Path]):
    m = tiny_model(tmp_path / "u8.onnx", kind="uint8_input")
    p = subprocess.run(daemon_args("--replay", str(assets["frames"]), "--model", str(m)), cwd=REPO,
                       env=clean_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_MODEL and "float32 input" in p.stderr and "Traceback" not in p.stderr, p.stderr
    p = subprocess.run([sys.executable, "-m", "edge.detect", str(assets["frames"]), "--out", str(tmp_path / "o"),
                        "--model", str(m)], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "float32 input" in p.stderr and "Traceback" not in p.stderr, p.stderr


# -- smaller defects -----------------------------------------------------------------------------------

def _png_claiming(w: int, h: int) -> bytes:
    """A tiny PNG whose header claims w x h pixels (a decompression bomb's header)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + chunk(b"IEND", b"")


def test_pixel_limit_is_checked_before_decoding():
    ok, png = cv2.imencode(".png", np.zeros((48, 64, 3), np.uint8))
    ok2, jpg = cv2.imencode(".jpg", np.zeros((48, 64, 3), np.uint8))
    assert ok and ok2
    assert _header_size(png.tobytes()) == (64, 48) and _header_size(jpg.tobytes()) == (64, 48)
    with pytest.raises(BadFrame, match="too large"):
        decode_image(_png_claiming(20000, 20000), "bomb.png")
    data = bytearray(jpg.tobytes())
    i = data.find(b"\xff\xc0")
    data[i + 5:i + 9] = (20000).to_bytes(2, "big") + (20000).to_bytes(2, "big")
    with pytest.raises(BadFrame, match="too large"):
        decode_image(bytes(data), "bomb.jpg")


def test_a_replay_loop_of_only_bad_files_exits_66(tmp_path: Path, assets: dict[str, Path]):
    bad = tmp_path / "bad"
    bad.mkdir()
    for i in range(3):
        (bad / f"{i}.jpg").write_bytes(b"\xff\xd8 not really a jpeg \xff\xd9")
    (bad / "bomb.png").write_bytes(_png_claiming(20000, 20000))
    t0 = time.monotonic()
    p = subprocess.run(daemon_args("--replay", str(bad), "--loop", "--model", str(assets["model"])), cwd=REPO,
                       env=clean_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_NOINPUT, p.stderr
    assert "none of the 4 image file(s) is a usable frame" in p.stderr
    assert p.stderr.count("bad frame") <= 12 and time.monotonic() - t0 < 30


# a daemon thread still inside OpenCV when the process ends (the capture decoding the next replay
# frame): the interpreter's finalisation would abort the process (SIGABRT) instead of exiting
_DECODING_AT_EXIT = """
import logging, threading, time
import cv2, numpy as np
from edge.process import leave
buf = cv2.imencode(".png", np.random.default_rng(0).integers(0, 255, (2000, 2000, 3), dtype=np.uint8))[1]
started = threading.Event()
def decode():
    while True:
        started.set()
        cv2.imdecode(buf, cv2.IMREAD_COLOR)
threading.Thread(target=decode, daemon=True).start()
started.wait()
time.sleep(0.2)
logging.getLogger("edge.daemon").warning("last line before the exit")
leave(66)
"""


def test_the_exit_status_survives_a_thread_still_inside_opencv():
    for _ in range(3):  # without leave's immediate exit this aborts (rc -6) nearly every time
        p = subprocess.run([sys.executable, "-c", _DECODING_AT_EXIT], cwd=REPO, env=clean_env(),
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == EXIT_NOINPUT, p.stderr
        assert "last line before the exit" in p.stderr and "terminate called" not in p.stderr


def test_every_runtime_command_leaves_through_run_command():
    from importlib.metadata import entry_points

    for name, module in [("edge-daemon", "edge/daemon.py"), ("edge-bench", "edge/bench.py"),
                         ("edge-detect", "edge/detect.py"), ("edge-eval", "lab/evaluate.py"),
                         ("edge-suite", "lab/suite.py"), ("edge-sim", "lab/sim.py")]:
        (ep,) = entry_points(group="console_scripts", name=name)
        assert ep.value.endswith(":cli"), name
        text = (REPO / module).read_text()
        assert f'run_command(main, "{name}")' in text and text.rstrip().endswith('if __name__ == "__main__":\n    cli()')


def test_a_bench_of_only_bad_files_is_one_line_and_exit_2(tmp_path: Path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for i in range(3):
        (bad / f"{i}.jpg").write_bytes(b"\xff\xd8 not really a jpeg \xff\xd9")
    for _ in range(2):  # seen once as SIGABRT (rc 134, 'FATAL: exception not rethrown') before run_command
        p = subprocess.run([sys.executable, "-m", "edge.bench", "--replay", str(bad),
                            "--frames", "5", "--no-progress"], cwd=REPO, env=clean_env(), capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert p.stderr.strip().splitlines()[-1] == f"edge-bench: {bad}: none of the 3 image file(s) is a usable frame"
        assert "Traceback" not in p.stderr


# -- stale frames never steer ------------------------------------------------------------------------

def test_after_a_freeze_no_old_frame_steers(tmp_path: Path, assets: dict[str, Path]):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="fz",
                       listen=[f"tcp/127.0.0.1:{port}"], rate_hz=20, extra="max_frame_age_ms = 250")
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "d.log") as d, \
            Child(subscriber_args("croprow/fz", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("topic") == "steering" and e["json"]["status"] == "tracking", 60), \
            d.log_text()
        sub.drain(0.5)
        d.proc.send_signal(signal.SIGSTOP)
        time.sleep(3.0)
        resumed = time.time_ns()
        d.proc.send_signal(signal.SIGCONT)
        sub.drain(2.0)
    after = [e["json"] for e in sub.events if e.get("topic") == "steering" and e["t_ns"] > resumed]
    assert after, d.log_text()
    moving = [m for m in after if m["status"] in ("tracking", "degraded")]
    assert all(m["latency_ms"] is not None and m["latency_ms"] <= 250 for m in moving), \
        [(m["status"], m["latency_ms"]) for m in after[:5]]
    assert any(m["status"] == "tracking" for m in after)  # and it steers again on fresh frames
    stale = [m for m in after if m["status"] == "stale"]
    assert all(m["stop"] and m["linear_speed"] == 0.0 for m in stale)


# -- a stop that always arrives ---------------------------------------------------------------------

def _last_cmd(sub: Child) -> tuple[float, float] | None:
    import base64

    cmds = [e for e in sub.events if e.get("topic") == "cmd_vel"]
    if not cmds:
        return None
    c = decode_twist_stamped(base64.b64decode(cmds[-1]["b64"]))
    return c.linear_x, c.angular_z


def _run_and_signal(assets: dict[str, Path], tmp_path: Path, sub: Child, port: int, sig: int, i: int) -> None:
    cfg = write_config(tmp_path / f"c{i}.toml", assets["model"], assets["frames"], robot="stop",
                       connect=[f"tcp/127.0.0.1:{port}"], rate_hz=30)
    n0 = len(sub.events)
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / f"d{i}.log") as d:
        got = sub.wait_for(lambda e: e.get("topic") == "cmd_vel" and sub.events.index(e) >= n0
                           and _last_cmd(sub) not in (None, (0.0, 0.0)), 60)
        assert got, d.log_text()
        sub.drain(0.1)
        d.proc.send_signal(sig)
        assert d.proc.wait(timeout=15) == 0, d.log_text()
    sub.drain(0.5)
    steer = [e["json"] for e in sub.events[n0:] if e.get("topic") == "steering"]
    assert _last_cmd(sub) == (0.0, 0.0), (i, signal.Signals(sig).name, _last_cmd(sub))
    assert steer and steer[-1]["status"] == "shutdown", (i, steer[-1:])


def test_sighup_stops_with_a_zero_cmd_vel(tmp_path: Path, assets: dict[str, Path]):
    port = free_port()
    with Child(subscriber_args("croprow/stop", listen=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("ev") == "ready", 30)
        _run_and_signal(assets, tmp_path, sub, port, signal.SIGHUP, 0)


@pytest.mark.slow
def test_the_final_stop_arrives_50_times_in_50(tmp_path: Path, assets: dict[str, Path]):
    port = free_port()
    sigs = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)
    with Child(subscriber_args("croprow/stop", listen=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("ev") == "ready", 30)
        for i in range(50):
            _run_and_signal(assets, tmp_path, sub, port, sigs[i % 3], i)


# -- a closed network ----------------------------------------------------------------------------------

def _zcfg(mode: str, *, user: str | None = None, password: str | None = None, listen: str | None = None,
          connect: str | None = None, dictionary: Path | None = None, acl: Path | None = None) -> zenoh.Config:
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([listen]))
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([connect]))
    up: dict[str, str] = {}
    if user:
        up.update(user=user, password=password or "")
    if dictionary:
        up["dictionary_file"] = str(dictionary)
    if up:
        c.insert_json5("transport/auth/usrpwd", json.dumps(up))
    if acl:
        c.insert_json5("access_control", acl.read_text())
    return c


def test_in_the_secure_setup_a_rogue_cannot_reach_a_subscriber(tmp_path: Path, assets: dict[str, Path]):
    """Router with user/password auth and the shipped ACL (deploy/zenoh/router-acl.json5); the
    daemon (client, user croprow-daemon, password from a 0600 file), the navigation stack
    (client, user nav). A rogue without credentials cannot connect at all; a rogue with nav's
    credentials connects, but its cmd_vel and steering are denied by the router."""
    secrets = tmp_path / "secrets"
    secrets.mkdir(mode=0o700)
    dictionary = secrets / "users.txt"
    dictionary.write_text("croprow-daemon:d-secret\nnav:n-secret\nrouter:r-secret\n")
    pw = secrets / "daemon-password"
    pw.write_text("d-secret\n")
    for f in (dictionary, pw):
        f.chmod(0o600)
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    acl = REPO / "deploy" / "zenoh" / "router-acl.json5"
    with zenoh.open(_zcfg("router", user="router", password="r-secret", listen=ep, dictionary=dictionary,
                          acl=acl)):
        time.sleep(0.3)
        got: list[tuple[str, bytes]] = []
        lock = threading.Lock()

        def keep(s: zenoh.Sample) -> None:
            with lock:
                got.append((str(s.key_expr), s.payload.to_bytes()))

        with zenoh.open(_zcfg("client", user="nav", password="n-secret", connect=ep)) as nav:
            subs = [nav.declare_subscriber("cmd_vel", keep), nav.declare_subscriber("croprow/sec/steering", keep)]
            cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="sec", connect=[ep],
                               extra="")
            text = cfg.read_text().replace('mode = "peer"', 'mode = "client"')
            text += f'\n[zenoh.auth]\nuser = "croprow-daemon"\npassword_file = "{pw}"\n'
            cfg.write_text(text)
            with pytest.raises(zenoh.ZError):  # no credentials: the router refuses the link
                zenoh.open(_zcfg("client", connect=ep))
            with pytest.raises(zenoh.ZError):  # wrong password
                zenoh.open(_zcfg("client", user="nav", password="guess", connect=ep))
            with Child(daemon_args("--config", str(cfg)), log=tmp_path / "d.log") as d, \
                    zenoh.open(_zcfg("client", user="nav", password="n-secret", connect=ep)) as rogue:
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline and not any(k == "cmd_vel" for k, _ in got):
                    time.sleep(0.05)
                assert any(k == "cmd_vel" for k, _ in got), d.log_text()
                evil = twist_stamped_cdr(time.time_ns(), "base_link", 5.0, 0.0)
                for _ in range(50):
                    rogue.put("cmd_vel", evil)
                    rogue.put("croprow/sec/steering", b'{"rogue": true}')
                    time.sleep(0.01)
                time.sleep(0.5)
            for s in subs:
                s.undeclare()
    with lock:
        cmds = [p for k, p in got if k == "cmd_vel"]
        steer = [p for k, p in got if k.endswith("/steering")]
    assert cmds and steer
    assert all(decode_twist_stamped(p).linear_x <= 1.0 for p in cmds)
    assert not any(b"rogue" in p for p in steer)


def test_secrets_must_not_be_readable_by_others(tmp_path: Path, assets: dict[str, Path]):
    pw = tmp_path / "pw"
    pw.write_text("hunter2-zq\n")
    pw.chmod(0o644)
    env = clean_env(CROPROW__ZENOH__AUTH__USER="croprow-daemon", CROPROW__ZENOH__AUTH__PASSWORD_FILE=str(pw))
    p = subprocess.run(daemon_args("--replay", str(assets["frames"]), "--model", str(assets["model"])), cwd=REPO,
                       env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_CONFIG and "zenoh.auth.password_file" in p.stderr and "chmod 600" in p.stderr
    assert "hunter2-zq" not in p.stderr  # the password itself is never printed


@pytest.mark.skipif(not Path("/usr/bin/openssl").exists(), reason="needs the openssl command to make certificates")
def test_mutual_tls_config_opens_real_links(tmp_path: Path):
    """zenoh.tls fields map to Zenoh's transport/link/tls: two peers with mutual TLS exchange a
    sample; a peer without a certificate cannot connect."""
    from edge.config import ZenohConfig
    from edge.publish import session_config

    def run(*a: str) -> None:
        subprocess.run(["openssl", *a], cwd=tmp_path, check=True, capture_output=True)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
        "-subj", "/CN=croprow-test-ca")
    for name in ("a", "b"):
        run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key", "-out", f"{name}.csr",
            "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1")
        (tmp_path / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        run("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
            "-out", f"{name}.pem", "-days", "2", "-extfile", "ext.cnf")
        (tmp_path / f"{name}.key").chmod(0o600)
    port = free_port()
    ep = f"tls/localhost:{port}"

    def zc(name: str, **kw: object) -> zenoh.Config:
        return session_config(ZenohConfig.model_validate({
            "tls": {"root_ca_certificate": str(tmp_path / "ca.pem"), "certificate": str(tmp_path / f"{name}.pem"),
                    "private_key": str(tmp_path / f"{name}.key"), "mutual": True}, **kw}))

    got: list[bytes] = []
    with zenoh.open(zc("a", listen=[ep])) as a:
        sub = a.declare_subscriber("t/x", lambda s: got.append(s.payload.to_bytes()))
        with zenoh.open(zc("b", connect=[ep])) as b:
            pub = b.declare_publisher("t/x")
            deadline = time.monotonic() + 10
            while not pub.matching_status.matching and time.monotonic() < deadline:
                time.sleep(0.05)
            pub.put(b"over tls")
            deadline = time.monotonic() + 5
            while not got and time.monotonic() < deadline:
                time.sleep(0.05)
            pub.undeclare()
        plain = zenoh.Config()
        plain.insert_json5("mode", '"peer"')
        plain.insert_json5("scouting/multicast/enabled", "false")
        plain.insert_json5("connect/endpoints", json.dumps([ep]))
        plain.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(tmp_path / "ca.pem")))
        with zenoh.open(plain) as c:
            time.sleep(1.0)
            assert len(list(c.info.peers_zid())) == 0  # no client certificate: no link
        sub.undeclare()
    assert got == [b"over tls"]


# -- health queries cannot starve the loop ----------------------------------------------------------

def test_a_burst_of_2000_health_queries_leaves_the_steering_rate(tmp_path: Path, assets: dict[str, Path]):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="hq",
                       listen=[f"tcp/127.0.0.1:{port}"], rate_hz=20)
    counts: list[int] = []
    lock = threading.Lock()

    def on(_s: zenoh.Sample) -> None:
        with lock:
            counts.append(time.monotonic_ns())

    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "d.log") as d, \
            zenoh.open(_zcfg("peer", connect=f"tcp/127.0.0.1:{port}")) as s:
        sub = s.declare_subscriber("croprow/hq/steering", on)
        deadline = time.monotonic() + 60
        while not counts and time.monotonic() < deadline:
            time.sleep(0.05)
        assert counts, d.log_text()
        time.sleep(1.0)

        def rate(seconds: float) -> float:
            with lock:
                n0 = len(counts)
            time.sleep(seconds)
            with lock:
                return (len(counts) - n0) / seconds

        unloaded = rate(3.0)
        replies = {"ok": 0, "err": 0}

        def burst() -> None:
            handlers = [s.get("croprow/hq/health", timeout=5.0) for _ in range(2000)]
            for h in handlers:
                for r in h:
                    replies["ok" if r.ok is not None else "err"] += 1

        t = threading.Thread(target=burst)
        t.start()
        loaded = rate(3.0)
        t.join(30)
        sub.undeclare()
    assert unloaded > 10, unloaded
    assert loaded >= 0.9 * unloaded, (loaded, unloaded)
    assert replies["ok"] >= 1 and replies["err"] >= 1000, replies


# -- soak ---------------------------------------------------------------------------------------------

def _proc_stats(pid: int) -> tuple[float, int, int]:
    rss = threads = 0
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            rss = int(line.split()[1]) / 1024
        elif line.startswith("Threads:"):
            threads = int(line.split()[1])
    return rss, len(os.listdir(f"/proc/{pid}/fd")), threads


@pytest.mark.slow
def test_soak_replay_subscriber_and_health_queries_keep_resources_flat(tmp_path: Path, assets: dict[str, Path]):
    """CROPROW_SOAK_S seconds (default 60; the 10-minute row of docs/safety.md is 600) of a looping
    replay with a subscriber and 5 health queries a second: RSS, open fds and threads flat."""
    seconds = float(os.environ.get("CROPROW_SOAK_S", "60"))
    frames = write_frames(tmp_path / "frames", n=16)
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], frames, robot="soak",
                       listen=[f"tcp/127.0.0.1:{port}"], rate_hz=30)
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "d.log") as d, \
            Child(subscriber_args("croprow/soak", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("topic") == "steering", 60), d.log_text()
        time.sleep(min(10.0, seconds / 6))
        first = _proc_stats(d.proc.pid)
        end = time.monotonic() + seconds
        samples = [first]
        while time.monotonic() < end:
            assert health_via_zenoh(sub) is not None
            sub.events.clear()  # the subscriber's events are this test's memory, not the daemon's
            time.sleep(0.2)
            samples.append(_proc_stats(d.proc.pid))
        last = samples[-1]
    assert d.proc.returncode in (0, None) or d.proc.returncode == 0
    (tmp_path / "soak.json").write_text(json.dumps({"seconds": seconds, "first": first, "last": last}))
    print(f"soak {seconds:.0f} s: rss {first[0]:.1f} -> {last[0]:.1f} MiB, fds {first[1]} -> {last[1]}, "
          f"threads {first[2]} -> {last[2]}, max rss {max(s[0] for s in samples):.1f}")
    assert last[0] - first[0] < 25.0, (first, last)
    assert abs(last[1] - first[1]) <= 2 and abs(last[2] - first[2]) <= 2, (first, last)
