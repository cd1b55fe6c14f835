"""edge-daemon as a real process: Zenoh messages to a subscriber process, health, liveliness,
SIGTERM, the systemd notify protocol, and the deploy/systemd files."""

from __future__ import annotations

import base64
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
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

from edge.config import load_config
from edge.daemon import build_parser, overrides_from_args
from edge.messages import RowsMsg, SteeringMsg

SYSTEMD = REPO / "deploy" / "systemd"
UNIT = SYSTEMD / "croprow-edge.service"


@pytest.fixture(scope="module")
def assets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("daemon")
    return {"model": tiny_model(d / "tiny.onnx"), "frames": write_frames(d / "frames", 8), "dir": d}


def _samples(child: Child, topic: str) -> list[dict]:
    return [e for e in child.events if e.get("ev") == "sample" and e["topic"] == topic]


def test_daemon_process_publishes_to_a_subscriber_process(assets: dict[str, Path], tmp_path: Path):
    port = free_port()
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="r1",
                       listen=[f"tcp/127.0.0.1:{port}"])
    with Child(daemon_args("--config", str(cfg)), log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/r1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
                  log=tmp_path / "sub.log") as sub:
        assert sub.wait_for(lambda e: e["ev"] == "ready", 15), sub.log_text()
        for topic in ("steering", "rows", "cmd_vel"):
            assert sub.wait_for(lambda e, t=topic: e.get("topic") == t, 20), \
                f"no {topic} message\n{daemon.log_text()}"
        assert sub.wait_for(lambda e: e["ev"] == "alive" and e["kind"] == "SampleKind.PUT", 5)
        sub.drain(1.0)

        steering = [SteeringMsg.model_validate(e["json"]) for e in _samples(sub, "steering")]
        assert len(steering) >= 10  # ~30 Hz replay
        seqs = [m.sequence for m in steering]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
        tracking = [m for m in steering if m.status == "tracking"]
        assert tracking, [(m.status, m.reason) for m in steering[:5]]
        m = tracking[-1]
        assert m.robot == "r1" and m.model.name == "tiny" and len(m.model.sha256) == 12
        assert m.rows_seen == 3 and not m.stop and m.linear_speed == 1.0
        assert m.frame_seq is not None and m.source.endswith(".png")
        assert m.publish_stamp_ns >= m.capture_stamp_ns - 10**12  # replay clock starts at 0
        assert set(m.timings_ms) >= {"tile", "infer", "stitch", "rows", "steering", "total"}
        assert m.latency_ms is not None and m.latency_ms >= m.timings_ms["total"]

        rows = [RowsMsg.model_validate(e["json"]) for e in _samples(sub, "rows")]
        r = next(x for x in reversed(rows) if x.sequence == m.sequence)
        assert (r.image_width, r.image_height, r.frame_seq) == (320, 180, m.frame_seq)
        assert len(r.rows) == 3
        for row in r.rows:
            assert all(0 <= x <= 1 and 0 <= y <= 1 for x, y in row.points)
            assert row.points[0][1] > row.points[-1][1]  # near (bottom) -> far (top)
        assert [round(x.x_bottom, 1) for x in sorted(r.rows, key=lambda q: q.x_bottom)] == [0.2, 0.5, 0.8]
        # the same three rows frame after frame: followed between full searches (rows.track)
        assert {x.source for x in rows} == {"search", "track"}, [x.source for x in rows]

        # the TwistStamped decodes with rosbags and carries the same command as the steering message
        from rosbags.typesys import Stores, get_typestore

        ts = get_typestore(Stores.ROS2_HUMBLE)
        by_stamp = {x.publish_stamp_ns: x for x in steering}
        matched = 0
        for e in _samples(sub, "cmd_vel"):
            tw = ts.deserialize_cdr(base64.b64decode(e["b64"]), "geometry_msgs/msg/TwistStamped")
            stamp = tw.header.stamp.sec * 10**9 + tw.header.stamp.nanosec
            assert tw.header.frame_id == "base_link"
            if stamp in by_stamp:
                matched += 1
                assert tw.twist.linear.x == by_stamp[stamp].linear_speed
                assert tw.twist.angular.z == pytest.approx(by_stamp[stamp].yaw_rate)
        assert matched >= 5

        h = health_via_zenoh(sub)
        assert h is not None, daemon.log_text()
        assert h["robot"] == "r1" and h["model"]["name"] == "tiny" and h["status"] == "tracking"
        assert h["frames_processed"] >= len(tracking) and h["bad_frames"] == 0
        assert h["latency_ms"]["count"] > 0 and h["latency_ms"]["p95"] < 1000
        assert h["uptime_s"] > 0 and h["zenoh_open"] and h["zenoh_peers"] == 1

        t0 = time.monotonic()
        daemon.proc.send_signal(signal.SIGTERM)
        rc = daemon.proc.wait(timeout=5)
        took = time.monotonic() - t0
        assert rc == 0, daemon.log_text()
        assert took < 4.0, f"SIGTERM -> exit took {took:.2f} s"  # generous: busy CI
        assert sub.wait_for(lambda e: e["ev"] == "alive" and e["kind"] == "SampleKind.DELETE", 5), \
            "liveliness token still there"
        sub.send("alive")
        assert sub.wait_for(lambda e: e["ev"] == "alive_get", 5)["keys"] == []
        last = SteeringMsg.model_validate(_samples(sub, "steering")[-1]["json"])
        assert last.status == "shutdown" and last.stop and last.linear_speed == 0.0




def test_notify_ready_watchdog_stopping_and_a_stall_stops_pings(assets: dict[str, Path], tmp_path: Path):
    cfg = write_config(tmp_path / "c.toml", assets["model"], assets["frames"], robot="n1")
    listener = NotifyListener()
    # WATCHDOG_USEC=400 ms -> a ping every 200 ms; after 45 model calls each call takes 2.5 s (test hook)
    env = clean_env(NOTIFY_SOCKET=listener.name, WATCHDOG_USEC="400000",
                    CROPROW_TEST_INFER_DELAY_MS="2500", CROPROW_TEST_INFER_DELAY_AFTER="45")
    try:
        with Child(daemon_args("--config", str(cfg)), env=env, log=tmp_path / "daemon.log") as daemon:
            deadline = time.monotonic() + 30
            while not listener.times("READY=1") and time.monotonic() < deadline:
                time.sleep(0.05)
            assert listener.times("READY=1"), daemon.log_text()
            ready = listener.times("READY=1")[0]
            time.sleep(1.0)  # 30 frames at 30 Hz: still before the stall
            pings = [t for t in listener.times("WATCHDOG=1") if t >= ready]
            assert len(pings) >= 3, listener.messages
            gaps = [b - a for a, b in zip(pings, pings[1:], strict=False)]
            assert max(gaps) < 0.5, gaps
            # the stall: no ping for 2 s while the process is alive
            deadline = time.monotonic() + 10
            stalled = False
            while time.monotonic() < deadline and daemon.proc.poll() is None:
                last = listener.times("WATCHDOG=1")[-1]
                if time.monotonic() - last > 2.0:
                    stalled = True
                    break
                time.sleep(0.05)
            assert stalled, "watchdog pings went on through a stalled pipeline"
            assert not listener.times("STOPPING=1")
            daemon.proc.send_signal(signal.SIGTERM)
            assert daemon.proc.wait(timeout=10) == 0, daemon.log_text()
        assert listener.times("STOPPING=1"), listener.messages
        assert listener.times("STOPPING=1")[0] > listener.times("WATCHDOG=1")[-1] - 0.5
        assert any(m.startswith("STATUS=") or "\nSTATUS=" in m for _, m in listener.messages)
    finally:
        listener.close()


def test_runs_on_builtin_defaults_with_the_shipped_model(default_model: Path, assets: dict[str, Path],
                                                         tmp_path: Path):
    port = free_port()
    args = daemon_args("--replay", str(assets["frames"]), "--loop", "--rate", "15", "--robot", "dflt",
                       "--listen", f"tcp/127.0.0.1:{port}")
    with Child(args, log=tmp_path / "daemon.log") as daemon, \
            Child(subscriber_args("croprow/dflt", connect=f"tcp/127.0.0.1:{port}"), stdin=True) as sub:
        assert sub.wait_for(lambda e: e.get("topic") == "steering", 60), daemon.log_text()
        h = health_via_zenoh(sub)
        assert h is not None and h["frames_processed"] > 0
        assert Path(h["model_path"]).resolve() == default_model.resolve()


def test_cli_overrides_map_to_config_fields(tmp_path: Path):
    a = build_parser().parse_args(["--replay", str(tmp_path), "--loop", "--rate", "12.5", "--connect", "tcp/1.2.3.4:7447",
                                   "--connect", "tcp/5.6.7.8:7447", "--listen", "tcp/0.0.0.0:7447",
                                   "--robot", "rx", "--mode", "client"])
    cfg = load_config(None, environ={}, overrides=overrides_from_args(a))
    assert cfg.source.kind == "replay" and cfg.source.path == tmp_path and cfg.source.loop
    assert cfg.source.rate_hz == 12.5 and cfg.zenoh.mode == "client"
    assert cfg.zenoh.connect == ["tcp/1.2.3.4:7447", "tcp/5.6.7.8:7447"] and cfg.zenoh.listen == ["tcp/0.0.0.0:7447"]
    assert cfg.key_prefix == "croprow/rx"


def test_a_bad_flag_is_named_as_the_command_line_not_the_defaults(tmp_path: Path):
    """``--rate 0`` is reported as the command line's, with the field it sets (not as "built-in defaults")."""
    from edge.config import ConfigError

    toml = tmp_path / "c.toml"
    toml.write_text("[daemon]\nrobot = 'r1'\n")
    for path, origin in ((None, "built-in defaults + command line"), (toml, f"{toml} + command line")):
        a = build_parser().parse_args(["--replay", str(tmp_path), "--rate", "0"])
        with pytest.raises(ConfigError) as e:
            load_config(path, environ={}, overrides=overrides_from_args(a))
        assert str(e.value).splitlines()[0] == f"{origin}: invalid configuration"
        assert "source.rate_hz: Input should be greater than 0" in str(e.value)


def test_check_reports_what_would_run_and_opens_no_session(assets: dict[str, Path], tmp_path: Path):
    """``edge-daemon --check`` (a real process): exit 0 and one line a stage when the service would start, even
    with its listen port held by another process (the check opens no Zenoh session, where a real start is exit
    69: the check notes the port in use, the running service may be what holds it); the daemon's own exit status and one line for a missing replay, a bad model, a bad field."""
    import socket

    port = free_port()
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(("127.0.0.1", port))
        held.listen()
        base = ["--model", str(assets["model"]), "--robot", "chk", "--listen", f"tcp/127.0.0.1:{port}"]
        p = subprocess.run(daemon_args("--check", "--replay", str(assets["frames"]), *base), capture_output=True,
                           text=True, timeout=60, env=clean_env())
        assert p.returncode == 0, p.stderr
        lines = p.stdout.strip().splitlines()
        assert lines[0] == "edge-daemon --check: built-in defaults + command line: the service would start"
        assert [ln.split()[0] for ln in lines[1:]] == ["source", "model", "zenoh", "steering", "listen"]
        assert f"replay {assets['frames']} (opened)" in lines[1] and "tiny" in lines[2]
        assert f"listen tcp/127.0.0.1:{port}" in lines[3] and "croprow/chk/steering" in lines[3]
        assert "set [steering.mount] for your robot" in lines[4]
        assert f"tcp/127.0.0.1:{port} in use now" in lines[5] and "would exit 69" in lines[5]  # a note, still 0
        p = subprocess.run(daemon_args("--check", "--replay", str(assets["frames"]), *base, "--record",
                                       str(tmp_path / "new" / "run.mcap")), capture_output=True, text=True,
                           timeout=60, env=clean_env())
        assert p.returncode == 0 and f"record    {tmp_path / 'new' / 'run.mcap'}" in p.stdout, p.stderr
        assert not (tmp_path / "new").exists()
        started = subprocess.run(daemon_args("--replay", str(assets["frames"]), *base), capture_output=True,
                                 text=True, timeout=60, env=clean_env())
        assert started.returncode == 69, started.stderr  # the port is taken: a real start refuses
    p = subprocess.run(daemon_args("--check", "--replay", str(assets["frames"]), *base), capture_output=True,
                       text=True, timeout=60, env=clean_env())
    assert p.returncode == 0 and "in use" not in p.stdout and len(p.stdout.strip().splitlines()) == 5, p.stdout
    cases = ((["--replay", str(tmp_path / "none")], 66, "does not exist"),
             (["--replay", str(assets["frames"]), "--model", str(tmp_path / "none.onnx")], 65, "none.onnx"),
             (["--replay", str(assets["frames"]), "--rate", "0"], 78, "source.rate_hz"),
             (["--replay", str(assets["frames"]), "--listen", "tcp/192.0.2.1:7447"], 69, "cannot be bound"),
             (["--replay", str(assets["frames"]), "--record", str(tmp_path)], 73, "is a folder"),
             (["--replay", str(assets["frames"]), "--record", "/proc/x/run.mcap"], 73, "/proc"))
    for argv, code, word in cases:
        p = subprocess.run(daemon_args("--check", *argv), capture_output=True, text=True, timeout=60, env=clean_env())
        err = [ln for ln in p.stderr.splitlines() if ln.startswith("edge-daemon:")]
        assert p.returncode == code and p.stdout == "" and len(err) == 1 and word in p.stderr, (argv, p.stderr)


def test_check_names_a_privileged_listen_port_the_unit_could_not_bind(assets: dict[str, Path]):
    """A listen port below ``ip_unprivileged_port_start``: as root --check binds it, where the shipped unit
    (DynamicUser, no capabilities) could not, so it says so (exit 0, a note); as another user it is exit 69."""
    import os

    from edge.daemon import listen_problem, privileged_port

    port = next((p for p in range(1000, 900, -1) if privileged_port(f"tcp/127.0.0.1:{p}")), None)
    if port is None:
        pytest.skip("this host lets every user bind any port (net.ipv4.ip_unprivileged_port_start = 0)")
    if os.geteuid() == 0:  # a port no process listens on now
        port = next(p for p in range(port, 900, -1) if listen_problem(f"tcp/127.0.0.1:{p}") is None)
    args = daemon_args("--check", "--replay", str(assets["frames"]), "--model", str(assets["model"]),
                       "--listen", f"tcp/127.0.0.1:{port}")
    p = subprocess.run(args, capture_output=True, text=True, timeout=60, env=clean_env())
    if os.geteuid() != 0:
        assert p.returncode == 69 and "cannot be bound" in p.stderr, p.stderr
        return
    assert p.returncode == 0, p.stderr
    note = p.stdout.strip().splitlines()[-1]
    assert note.split()[0] == "listen" and f"tcp/127.0.0.1:{port}: a privileged port" in note
    assert "DynamicUser" in note and "would exit 69" in note


def test_check_lists_cameras_without_opening_a_stream(assets: dict[str, Path], tmp_path: Path):
    """A camera config: the connected RealSense cameras are listed (none on a test machine) and no stream
    is opened; the mount line says when [steering.mount] was set."""
    pytest.importorskip("pyrealsense2", reason="the realsense extra is not installed")
    toml = tmp_path / "cam.toml"
    toml.write_text(f"[source]\nkind = 'realsense'\nenable_depth = true\n[model]\npath = '{assets['model']}'\n"
                    "[steering.mount]\nheight_m = 0.6\npitch_deg = 25\n")
    p = subprocess.run(daemon_args("--check", "--config", str(toml)), capture_output=True, text=True, timeout=60,
                       env=clean_env())
    assert p.returncode == 0, p.stderr
    out = p.stdout.splitlines()
    assert out[0] == f"edge-daemon --check: {toml}: the service would start"
    assert "realsense 1280x720 @ 30 fps, depth, the first camera;" in out[1] and "(no stream opened)" in out[1]
    assert "mount 0.6 m, pitch 25 deg" in out[4] and "set [steering.mount]" not in out[4]


# -- deploy/systemd --------------------------------------------------------------------------------

def _unit_copy(tmp_path: Path) -> Path:
    """The unit with ExecStart pointed at an executable that exists here (verify checks it)."""
    exe = shutil.which("edge-daemon") or sys.executable
    text = UNIT.read_text()
    assert "ExecStart=/opt/croprow-edge/venv/bin/edge-daemon " in text
    out = tmp_path / "croprow-edge.service"
    out.write_text(text.replace("ExecStart=/opt/croprow-edge/venv/bin/edge-daemon", f"ExecStart={exe}"))
    return out


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_unit_passes_systemd_analyze_verify(tmp_path: Path):
    p = subprocess.run(["systemd-analyze", "verify", str(_unit_copy(tmp_path))], capture_output=True, text=True,
                       timeout=60)
    assert p.stderr == "" and p.returncode == 0, p.stderr  # verify exits 0 even on bad keys


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_unit_security_exposure_is_low(tmp_path: Path):
    p = subprocess.run(["systemd-analyze", "security", "--offline=yes", str(_unit_copy(tmp_path))],
                       capture_output=True, text=True, timeout=60)
    m = re.search(r"Overall exposure level for \S+: ([0-9.]+)", p.stdout)
    assert m, p.stdout + p.stderr
    score = float(m.group(1))
    print(f"systemd-analyze security --offline=yes: exposure {score}")
    assert score <= 2.0, p.stdout


def test_unit_has_the_required_settings():
    text = UNIT.read_text()
    settings: dict[str, list[str]] = {}
    for line in text.splitlines():
        if "=" in line and not line.lstrip().startswith(("#", ";")):
            k, v = line.split("=", 1)
            settings.setdefault(k.strip(), []).append(v.strip())
    assert settings["Type"] == ["notify"] and settings["Restart"] == ["on-failure"]
    assert settings["WatchdogSec"] and settings["NotifyAccess"] == ["main"]
    from edge import daemon

    prevent = set(settings["RestartPreventExitStatus"][0].split())
    assert {str(daemon.EXIT_CONFIG), str(daemon.EXIT_MODEL), str(daemon.EXIT_NOINPUT), str(daemon.EXIT_USAGE)} == prevent
    assert settings["DevicePolicy"] == ["closed"]
    assert sorted(settings["DeviceAllow"]) == ["char-usb_device rw", "char-video4linux rw"]
    assert "PrivateDevices" not in settings  # would hide the camera
    for k in ("NoNewPrivileges", "ProtectHome", "PrivateTmp", "DynamicUser"):
        assert settings[k] == ["yes"], k
    assert settings["ProtectSystem"] == ["strict"]
    assert settings["RestrictAddressFamilies"] and settings["SystemCallFilter"]


def test_example_config_loads_and_udev_rule_and_install_script_are_sound():
    cfg = load_config(SYSTEMD / "croprow-edge.toml", environ={})
    assert cfg.source.kind == "realsense"
    rules = (SYSTEMD / "99-realsense-libusb.rules").read_text()
    assert 'ATTRS{idVendor}!="8086"' in rules
    for pid in ("0ad3", "0b07", "0b3a", "0b5c"):  # D415, D435, D435i, D455
        assert pid in rules
    assert 'GROUP:="video"' in rules and 'MODE:="0660"' in rules
    unit = UNIT.read_text()
    assert "SupplementaryGroups=video" in unit
    install = SYSTEMD / "install.sh"
    assert subprocess.run(["sh", "-n", str(install)], capture_output=True).returncode == 0
    text = install.read_text()
    for needle in ("/opt/croprow-edge", "systemctl daemon-reload", "udevadm control --reload-rules",
                   "croprow-edge.service", "99-realsense-libusb.rules", "croprow-edge.toml", 'edge-daemon" --check --config'):
        assert needle in text


# real processes / closed-loop drives / training: seconds to minutes each (deselect with -m "not slow")
pytestmark = pytest.mark.slow
