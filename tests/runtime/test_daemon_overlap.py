"""The daemon with ``daemon.overlap`` (edge.outbox): rows of frame N beside the inference of N+1,
and every safety rule of the one-frame-at-a-time loop kept (real Pipeline, real Zenoh subscriber)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.daemon import Child, free_port, subscriber_args, tiny_model, write_frames

from edge.config import Config
from edge.daemon import Daemon
from edge.inference import RowModel
from edge.messages import SteeringMsg
from edge.notify import Notifier
from edge.outbox import Outbox
from edge.pipeline import Pipeline
from edge.source import Frame, Source


@pytest.fixture(scope="module")
def assets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("overlap")
    return {"model": tiny_model(d / "tiny.onnx"), "frames": write_frames(d / "frames", 8)}


class Camera(Source):
    """30 Hz frames from a few images (a camera double: read() paces itself)."""

    name = "overlap-camera"

    def __init__(self, images: list[np.ndarray]) -> None:
        super().__init__()
        self.images, self.seq = images, 0

    def _read(self) -> Frame:
        time.sleep(1 / 30)
        self.seq += 1
        return Frame(seq=self.seq, stamp_ns=time.time_ns(), bgr=self.images[self.seq % len(self.images)],
                     name=f"cam:{self.seq}")


class SlowFinish:
    """A real Pipeline whose ``finish`` of the first frame from ``slow_from`` on sleeps ``delay_s`` (a
    hiccup in the rows stage), and whose ``finish`` of the first frame from ``fail_from`` on raises."""

    def __init__(self, pipeline: Pipeline, slow_from: int, delay_s: float, fail_from: int) -> None:
        self._p, self.delay_s = pipeline, delay_s
        self.slow_from, self.fail_from = slow_from, fail_from
        self.slowed: int | None = None
        self.failed: int | None = None
        self.front_threads: set[str] = set()
        self.finish_threads: set[str] = set()

    def front(self, frame):
        self.front_threads.add(threading.current_thread().name)
        return self._p.front(frame)

    def finish(self, front, age_s=None, waited_s=0.0):
        self.finish_threads.add(threading.current_thread().name)
        seq = front.frame.seq
        if self.slowed is None and seq >= self.slow_from:
            self.slowed = seq
            time.sleep(self.delay_s)
        if self.failed is None and seq >= self.fail_from:
            self.failed = seq
            raise RuntimeError(f"rows failed on frame {seq}")
        return self._p.finish(front, age_s, waited_s)

    def process(self, frame, age_s=None, waited_s=0.0):
        return self.finish(self.front(frame), age_s, waited_s)

    def __getattr__(self, name):
        return getattr(self._p, name)


def _daemon(assets, port: int, overlap: bool, slow_from: int, fail_from: int):
    cfg = Config.model_validate({
        "source": {"kind": "realsense", "timeout_ms": 300},
        "model": {"path": str(assets["model"]), "threads": 1},
        "tiling": {"mode": "squash", "tile_size": 256},
        "rows": {"work_height": 128},
        "zenoh": {"listen": [f"tcp/127.0.0.1:{port}"], "retry_ms": (200, 1000)},
        "daemon": {"robot": "ov1", "overlap": overlap, "max_frame_age_ms": 150.0},
    })
    images = [cv2.imread(str(p)) for p in sorted(assets["frames"].iterdir())]
    pipeline = SlowFinish(Pipeline(cfg, model=RowModel(assets["model"], threads=1)), slow_from, 0.4, fail_from)
    return Daemon(cfg, pipeline, Camera(images), notifier=Notifier({})), pipeline


@pytest.mark.parametrize("overlap", [True, False])
def test_messages_keep_their_order_a_late_command_is_a_stale_stop_and_the_final_stop_is_last(
        assets, tmp_path, overlap):
    port = free_port()
    daemon, pipeline = _daemon(assets, port, overlap, slow_from=12, fail_from=30)
    with Child(subscriber_args("croprow/ov1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
               log=tmp_path / "sub.log") as sub:
        thread = threading.Thread(target=daemon.run, daemon=True)
        thread.start()
        try:
            assert sub.wait_for(lambda e: e.get("topic") == "steering"
                                and (SteeringMsg.model_validate(e["json"]).frame_seq or 0) > 45, 30) is not None
        finally:
            daemon.stop_event.set()
            thread.join(5)
            daemon.shutdown("test over")
        sub.drain(1.0)
    assert daemon.overlap is overlap
    if overlap:  # the two halves really ran on two threads
        assert pipeline.front_threads == {thread.name} and pipeline.finish_threads == {"finish"}
    else:
        assert pipeline.front_threads == pipeline.finish_threads == {thread.name}
    msgs = [SteeringMsg.model_validate(e["json"]) for e in sub.events if e.get("topic") == "steering"]
    final = [m for m in msgs if m.status == "shutdown"]
    assert final and len({m.sequence for m in final}) == 1       # the final stop, sent three times
    seqs = [m.sequence for m in msgs if m.status != "shutdown"]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # in order, none twice
    assert final[0].sequence > seqs[-1]
    frames = [m.frame_seq for m in msgs if m.frame_seq is not None]
    assert frames == sorted(frames)                              # in frame order
    # the slowed frame's command was ready 0.4 s after its capture (> max_frame_age_ms): a stale stop
    slow = [m for m in msgs if m.frame_seq == pipeline.slowed]
    assert slow and all(m.status == "stale" and m.stop and m.linear_speed == 0.0 for m in slow), slow
    assert "when its command was ready" in slow[0].reason
    failed = [m for m in msgs if m.frame_seq == pipeline.failed]
    assert failed and failed[0].status == "fault" and failed[0].stop
    assert msgs[-1].status == "shutdown" and msgs[-1].stop                # the final stop is the last word
    assert any(m.status == "tracking" for m in msgs if m.frame_seq and m.frame_seq > pipeline.failed)


def test_a_command_held_up_after_its_frame_was_processed_goes_out_as_a_stale_stop(assets, tmp_path):
    """The age check is made when the message is made: a frame fresh when its steering was ready, then held up
    (here: the send lock held 0.5 s, as a freeze or a slow publisher would) never goes out as a command."""
    port = free_port()
    daemon, _ = _daemon(assets, port, False, slow_from=10**6, fail_from=10**6)
    with Child(subscriber_args("croprow/ov1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
               log=tmp_path / "sub.log") as sub:
        thread = threading.Thread(target=daemon.run, daemon=True)
        thread.start()
        try:
            assert sub.wait_for(lambda e: e.get("topic") == "steering" and e["json"]["status"] == "tracking", 30)
            with daemon._send_lock:
                time.sleep(0.5)
            assert sub.wait_for(lambda e: e.get("topic") == "steering" and e["json"]["status"] == "stale", 10)
            sub.drain(0.5)
        finally:
            daemon.stop_event.set()
            thread.join(5)
            daemon.shutdown("test over")
        sub.drain(1.0)
    msgs = [SteeringMsg.model_validate(e["json"]) for e in sub.events if e.get("topic") == "steering"]
    moving = [m for m in msgs if m.status in ("tracking", "degraded")]
    assert moving and all(m.latency_ms is not None and m.latency_ms <= 150.0 for m in moving), \
        [(m.status, m.latency_ms) for m in msgs if (m.latency_ms or 0) > 150.0]
    stale = [m for m in msgs if m.status == "stale"]
    assert stale and all(m.stop and m.linear_speed == 0.0 for m in stale)
    assert any("when its command was ready" in m.reason for m in stale)


def test_outbox_runs_jobs_in_order_and_survives_a_failing_job():
    box = Outbox("t", depth=1)
    done: list[int] = []

    def job(i: int):
        def run():
            if i == 3:
                raise ValueError("boom")
            time.sleep(0.002 * (i % 3))
            done.append(i)
        return run

    for i in range(10):
        box.submit(job(i))
    assert box.close(timeout=5.0)
    assert done == [0, 1, 2, 4, 5, 6, 7, 8, 9] and box.failed == 1
    with pytest.raises(RuntimeError):
        box.submit(job(11))
