"""Overlapped frames: capture of frame N+1 and rows of frame N beside the inference of frame N.

Three threads share the work of ``Pipeline.process``:

- the capture thread reads the next frame (``read``: a source's ``read``) *just in time*: it starts
  when the inference of the current frame is expected to end minus the expected read time (running
  means of both), so a frame does not wait in a queue getting old (no latency is added; a camera's
  read blocks until its next frame anyway);
- the calling thread runs ``Pipeline.front`` (quality, tiles, inference, stitching);
- the finishing thread runs ``Pipeline.finish`` (rows, steering: in frame order) and ``send``: it
  is the daemon's own :class:`edge.outbox.Outbox` (depth 1), so the bench times the machinery the
  daemon runs with ``daemon.overlap`` on.

numpy, OpenCV and onnxruntime release the GIL, so on two cores the stages really run side by side.
Latency of a frame = start of its read -> end of its ``send``, ms (``time.perf_counter``).
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from edge.outbox import Outbox
from edge.pipeline import Pipeline, Result

_CLOSE_S = 60.0  # the finishing thread's last job (rows of one frame) takes milliseconds


@dataclass
class Overlapped:
    """Outcome of ``run_overlapped``: frames done, wall time (s), per-frame latency (ms), results'
    stage times, and the first error raised by a stage (None when all went well)."""

    frames: int = 0
    wall_s: float = 0.0
    latency_ms: list[float] = field(default_factory=list)
    timings_ms: list[dict[str, float]] = field(default_factory=list)
    error: BaseException | None = None


def run_overlapped(read: Callable[[], Any], pipeline: Pipeline, send: Callable[[Result], None], n: int,
                   alpha: float = 0.2) -> Overlapped:
    """Process ``n`` frames from ``read`` with capture and rows overlapping the inference.

    Parameters
    ----------
    read : returns the next Frame (exceptions stop the run and are returned in ``error``).
    pipeline : its ``front`` runs on the calling thread, ``finish`` on one finishing thread.
    send : called with each Result on the finishing thread, in frame order.
    n : frames to process.
    alpha : weight of the newest sample in the running means of read and front times.
    """
    out = Overlapped()
    slot: queue.Queue = queue.Queue(maxsize=1)     # capture -> front
    go = threading.Semaphore(1)                    # one read per frame taken
    read_at = [0.0]                                # perf_counter time the next read may start
    est = {"read": 0.0, "front": 0.0}
    stop = threading.Event()
    failed = threading.Event()

    def capture() -> None:
        for _ in range(n):
            go.acquire()
            if stop.is_set():
                slot.put((None, 0.0))  # wakes a front waiting for a frame
                return
            delay = read_at[0] - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            t0 = time.perf_counter()
            try:
                frame = read()
            except BaseException as e:  # noqa: BLE001 - handed to the caller
                slot.put((e, t0))
                return
            est["read"] += alpha * ((time.perf_counter() - t0) - est["read"])
            slot.put((frame, t0))

    def finish(front: Any, t0: float) -> None:  # an outbox job: one frame's second half, in order
        if failed.is_set():  # a finish already failed: later frames are not finished
            return
        try:
            result = pipeline.finish(front)
            send(result)
        except BaseException as e:  # noqa: BLE001 - handed to the caller
            out.error = out.error or e
            failed.set()
            stop.set()
            return
        out.latency_ms.append((time.perf_counter() - t0) * 1e3)
        out.timings_ms.append(result.timings_ms)

    cap = threading.Thread(target=capture, name="overlap-capture", daemon=True)
    box = Outbox(name="overlap-finish", depth=1)  # front -> finish: one frame waits at most
    wall0 = time.perf_counter()
    cap.start()
    try:
        for _ in range(n):
            if stop.is_set():
                break
            frame, t0 = slot.get()
            if frame is None:  # the capture stopped (a stage failed)
                break
            if isinstance(frame, BaseException):
                out.error = frame
                break
            tf = time.perf_counter()
            # the next read starts so that it ends about when this frame's inference ends
            read_at[0] = tf + max(0.0, est["front"] - est["read"])
            go.release()
            try:
                front = pipeline.front(frame)
            except BaseException as e:  # noqa: BLE001
                out.error = e
                break
            est["front"] += alpha * ((time.perf_counter() - tf) - est["front"])
            box.submit(lambda front=front, t0=t0: finish(front, t0))
            out.frames += 1
    finally:
        stop.set()
        go.release()
        box.close(timeout=_CLOSE_S)
        while cap.is_alive():  # empty the slot so a capture blocked on it can finish
            with contextlib.suppress(queue.Empty):
                slot.get(timeout=0.05)
        out.wall_s = time.perf_counter() - wall0
    return out
