"""The daemon's ordered outbox: the second half of each frame, and every message, on one thread.

With ``daemon.overlap`` on, the daemon's loop runs ``Pipeline.front`` (quality, tiles, inference,
stitching) of frame N+1 while the outbox thread runs ``Pipeline.finish`` (rows, row ends, steering)
and the publishing of frame N (numpy, OpenCV and onnxruntime release the GIL, so the two really run
side by side; the capture thread reads the next frame beside both).

Everything that touches the steering state or publishes goes through :meth:`Outbox.submit`, in the
order the loop decided it: a frame's result, a stale or fault stop, a camera-loss stop. So messages
leave in the order of their frames, their sequence numbers increase, and a stop decided after a
frame is never overtaken by that frame's command. ``submit`` blocks while ``depth`` jobs wait: the
loop never runs more than ``depth`` frames ahead of what is published (the latest-frame slot drops
frames meanwhile, so nothing queues up getting old).
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable

log = logging.getLogger("edge.outbox")

_END = object()


class Outbox:
    """Jobs (callables without arguments) run one at a time, in submission order, on one thread.

    A job that raises is logged and the next one runs (jobs handle their own failures; this only
    keeps one bug from silencing every later stop command).
    """

    def __init__(self, name: str = "outbox", depth: int = 1) -> None:
        self._q: queue.Queue = queue.Queue(maxsize=max(1, depth))
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._closed = False
        self.done = 0
        self.failed = 0
        self._thread.start()

    def _run(self) -> None:
        while True:
            job = self._q.get()
            if job is _END:
                return
            try:
                job()
            except Exception as e:  # noqa: BLE001 - see the class docstring
                self.failed += 1
                log.error("outbox job failed: %s: %s", type(e).__name__, e)
            self.done += 1

    def submit(self, job: Callable[[], None]) -> None:
        """Run ``job`` after every job submitted before it (blocks while ``depth`` jobs wait)."""
        if self._closed:
            raise RuntimeError("outbox closed")
        self._q.put(job)

    def close(self, timeout: float) -> bool:
        """Run what was submitted, then stop; False when the thread is still busy after ``timeout`` s."""
        if not self._closed:
            self._closed = True
            try:
                self._q.put(_END, timeout=timeout)
            except queue.Full:  # the thread is stuck in a job with more waiting
                return False
        self._thread.join(timeout)
        return not self._thread.is_alive()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()
