"""``edge-daemon``: camera -> pipeline -> Zenoh, one loop, run under systemd (Type=notify).

Threads
    capture: reads the source and keeps only the LATEST frame (a frame not yet taken by
        the loop is replaced and counted as dropped: slow inference never queues frames);
        camera stalls/losses become ``no_camera`` events, the source reconnects itself.
    main loop: take the latest frame, run the pipeline, fill the typed messages (frame
        number, capture time, execution times), send them; ping the systemd watchdog.
    outbox (``daemon.overlap``, off by default): the loop runs only the pipeline's front
        (quality, tiles, inference, stitching) and hands the rest of the frame (rows, row ends,
        steering) and every message to one ordered thread (``edge.outbox``), so the rows of frame
        N run beside the inference of frame N+1; messages keep the loop's order.
    zenoh: opens the session in the background (retrying); the health queryable answers
        from a Zenoh thread.

Replay: an image folder with no ``source.rate_hz`` is paced at ``source.fps`` (a camera's
rate; reading as fast as possible would only burn a core on frames that are dropped).

READY=1 is sent once the first message is out: the model is loaded and the first frame
processed (or, with no camera, the first ``no_camera`` stop sent).

Safety: no rows for ``steering.stop_after_s`` -> the estimator's stop command; no frame
(SourceTimeout/SourceLost, or none for ``source.timeout_ms``) -> ``no_camera`` stop at once,
repeated every ``daemon.republish_s`` until frames return; a frame older than
``daemon.max_frame_age_ms`` (monotonic time since it was read) when it is taken or when its
command would go out -> a ``stale`` stop, never its command (a freeze, a slow disk, a clock
jump); every command is bounded (``edge.messages.bounded_command``) as it leaves.
SIGTERM, SIGINT and SIGHUP all stop the daemon (SIGHUP does not reload: a config change
needs a restart): a last stop (``shutdown``) sent with congestion control BLOCK, three
times, then STOPPING=1, token and session closed.

``--check``: the configuration, the model and the source checked as a start would check them (a replay
opened, the RealSense cameras listed without a stream, each TCP listen endpoint bound and let go), what would
run printed, and the exit status a start would have (0: it would start); no Zenoh session, no camera stream,
no steering. A listen port some process holds is a line, not a failure (the running service holds its own).

Exit statuses (systemd ``RestartPreventExitStatus=`` lists the permanent ones)
    0 stopped by a signal or the replay ended; 64 (EX_USAGE) bad command line;
    65 (EX_DATAERR) model missing, corrupt, of the wrong shape or input type; 66 (EX_NOINPUT)
    replay input missing/unreadable, or a whole replay pass without one usable frame;
    69 (EX_UNAVAILABLE) the Zenoh session cannot be opened as configured (a listen endpoint
    already taken or not bindable), before READY, or ``--foxglove`` without the ``viz`` extra
    or its address cannot be served; 70 (EX_SOFTWARE) unexpected internal error;
    73 (EX_CANTCREAT) the ``--record`` file cannot be created; 78 (EX_CONFIG) invalid
    configuration (every bad field named; out-of-range or non-finite limits, a bad key
    expression or prefix, an unreadable or world-readable secret).

Test hooks (environment; for fault tests only, never set in production):
    ``CROPROW_TEST_INFER_DELAY_MS``: sleep this long in every model call, to simulate slow
    inference; ``CROPROW_TEST_INFER_DELAY_AFTER``: only after this many model calls.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import tempfile
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from edge import __version__
from edge.config import Config, ConfigError, config_origin, load_config
from edge.inference import ModelError, ModelInfo, RowModel
from edge.messages import (
    HealthMsg,
    ModelRef,
    Percentiles,
    Status,
    rows_message,
    steering_message,
    twist_stamped_cdr,
)
from edge.notify import Notifier
from edge.process import leave, run_command
from edge.protocols import FrameSource, RowPipeline
from edge.stats import quantiles, rss_mb

if TYPE_CHECKING:
    from edge.pipeline import Result
    from edge.steering import SteeringEstimate
    from edge.types import Frame

log = logging.getLogger("edge.daemon")

EXIT_OK = 0
EXIT_USAGE = 64
EXIT_MODEL = 65
EXIT_NOINPUT = 66
EXIT_UNAVAILABLE = 69
EXIT_SOFTWARE = 70
EXIT_CANTCREAT = 73
EXIT_CONFIG = 78

TEST_INFER_DELAY_ENV = "CROPROW_TEST_INFER_DELAY_MS"
TEST_INFER_DELAY_AFTER_ENV = "CROPROW_TEST_INFER_DELAY_AFTER"


# -- capture thread: latest frame wins ----------------------------------------------------------

@dataclass
class Captured:
    frame: Frame
    received: float     # time.monotonic() when read() returned it


@dataclass
class CameraEvent:
    kind: str           # 'timeout' | 'lost' | 'eos' | 'fatal'
    reason: str
    at: float           # time.monotonic()


class LatestSlot:
    """One-place mailbox: ``put`` replaces an untaken frame (counted), events are never lost."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: Captured | None = None
        self._event: CameraEvent | None = None
        self.dropped = 0
        self.last_frame_at = time.monotonic()

    def put_frame(self, item: Captured) -> None:
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = item
            self.last_frame_at = item.received
            self._cond.notify()

    def put_event(self, ev: CameraEvent) -> None:
        with self._cond:
            if ev.kind in ("eos", "fatal") or self._event is None or self._event.kind not in ("eos", "fatal"):
                self._event = ev
            self._cond.notify()

    def take(self, timeout: float) -> Captured | CameraEvent | None:
        """The newest frame, else a pending event, else None after ``timeout`` s."""
        with self._cond:
            if self._frame is None and self._event is None:
                self._cond.wait(timeout)
            if self._frame is not None:
                item, self._frame = self._frame, None
                if self._event is not None and self._event.kind not in ("eos", "fatal"):
                    self._event = None  # frames are flowing again: the stall is over
                return item
            ev, self._event = self._event, None
            return ev


class CaptureThread(threading.Thread):
    """Reads the source until told to stop or the replay ends."""

    def __init__(self, source: FrameSource, slot: LatestSlot, retry_s: float) -> None:
        super().__init__(name="capture", daemon=True)
        self.source, self.slot, self.retry_s = source, slot, retry_s
        self.stop = threading.Event()
        self.bad_frames = 0
        self.faults = 0
        self.last_alive = time.monotonic()  # last return from read(), frame or error

    def run(self) -> None:
        from edge.source import BadFrame, EndOfStream, SourceError, SourceFatal, SourceLost, SourceTimeout

        while not self.stop.is_set():
            try:
                frame = self.source.read()
            except SourceFatal as e:  # e.g. a whole replay pass of bad files: stopping beats spinning
                self.slot.put_event(CameraEvent("fatal", str(e), time.monotonic()))
                return
            except BadFrame as e:
                self.bad_frames += 1
                if self.bad_frames <= 10 or self.bad_frames % 100 == 0:
                    log.warning("bad frame (%d so far): %s", self.bad_frames, e)
                continue
            except EndOfStream:
                self.slot.put_event(CameraEvent("eos", "replay ended", time.monotonic()))
                return
            except (SourceTimeout, SourceLost) as e:
                self.faults += 1
                self.last_alive = time.monotonic()
                kind = "timeout" if isinstance(e, SourceTimeout) else "lost"
                self.slot.put_event(CameraEvent(kind, str(e), self.last_alive))
                if kind == "lost":
                    self.stop.wait(self.retry_s)  # the source reconnects on the next read()
                continue
            except SourceError as e:  # any other source failure: report, back off, retry
                self.faults += 1
                self.last_alive = time.monotonic()
                self.slot.put_event(CameraEvent("lost", str(e), self.last_alive))
                self.stop.wait(self.retry_s)
                continue
            except Exception as e:  # a driver bug must not kill the capture thread silently
                self.faults += 1
                self.last_alive = time.monotonic()
                log.error("capture failed: %s: %s", type(e).__name__, e)
                self.slot.put_event(CameraEvent("lost", f"capture failed: {type(e).__name__}: {e}",
                                                self.last_alive))
                self.stop.wait(self.retry_s)
                continue
            self.last_alive = time.monotonic()
            self.slot.put_frame(Captured(frame, self.last_alive))


# -- test hook: slow inference -------------------------------------------------------------------

class DelayedModel:
    """Wraps a RowModel and sleeps in ``predict`` (CROPROW_TEST_INFER_DELAY_MS; test hook)."""

    def __init__(self, model: RowModel, delay_ms: float, after_calls: int = 0) -> None:
        self._model, self.delay_s, self.after_calls, self.calls = model, delay_ms / 1e3, after_calls, 0

    def predict(self, tiles: Any) -> np.ndarray:
        self.calls += 1
        if self.calls > self.after_calls:
            time.sleep(self.delay_s)
        return self._model.predict(tiles)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)


def _test_delay(model: RowModel, environ: dict[str, str] | os._Environ[str]) -> RowModel | DelayedModel:
    raw = environ.get(TEST_INFER_DELAY_ENV)
    if not raw:
        return model
    try:
        delay = float(raw)
        after = int(environ.get(TEST_INFER_DELAY_AFTER_ENV, "0") or 0)
    except ValueError:
        raise ConfigError(f"{TEST_INFER_DELAY_ENV}/{TEST_INFER_DELAY_AFTER_ENV}: not a number ({raw!r})") from None
    log.warning("TEST HOOK %s=%g ms after %d model calls: inference is slowed on purpose", TEST_INFER_DELAY_ENV,
                delay, after)
    return DelayedModel(model, delay, after)


# -- statistics -----------------------------------------------------------------------------------

def _percentiles(values: list[float]) -> Percentiles:
    q = quantiles(values)
    if q is None:
        return Percentiles()
    p50, p95, p99 = q
    return Percentiles(count=len(values), p50=round(p50, 3), p95=round(p95, 3),
                       p99=round(p99, 3), max=round(float(max(values)), 3))


# -- the daemon -------------------------------------------------------------------------------------

class Daemon:
    """Owns the pipeline, the capture thread and the publisher; ``run()`` is the loop."""

    def __init__(self, cfg: Config, pipeline: RowPipeline, source: FrameSource,
                 notifier: Notifier | None = None, open_now: bool = False) -> None:
        from edge.publish import ZenohPublisher

        self.cfg = cfg
        self.pipeline = pipeline
        self.source = source
        self.notifier = notifier or Notifier()
        info = pipeline.model.info
        self.model_ref = ModelRef(name=str(info.name), sha256=str(info.sha256))
        self.model_path = str(info.path)
        self.robot = cfg.daemon.robot
        self.started = time.monotonic()
        self.stop_event = threading.Event()
        self.slot = LatestSlot()
        # the source paces its own reconnects inside read(); this only keeps a source that
        # fails instantly from spinning
        self.capture = CaptureThread(source, self.slot, retry_s=min(0.1, cfg.source.reconnect_backoff_s[0]))
        self.sequence = 0
        self.processed = 0
        self.pipeline_faults = 0
        self.stale_frames = 0
        self.published = 0
        self.status: str = "starting"
        self.reason = ""
        # every send under one lock; after the final stop nothing else goes out (``_closed``)
        self._send_lock = threading.RLock()
        self._closed = False
        self.overlap = bool(cfg.daemon.overlap) and callable(getattr(pipeline, "front", None)) \
            and callable(getattr(pipeline, "finish", None))
        self._outbox = None  # edge.outbox.Outbox while run() runs with overlap
        n = cfg.daemon.latency_window
        self._latency: deque[float] = deque(maxlen=n)
        self._exec: deque[float] = deque(maxlen=n)
        self._stats_lock = threading.Lock()
        self.publisher = ZenohPublisher(cfg, self.health_json, open_now=open_now)  # ZenohUnavailable
        from edge.views import Views  # overlay, Path, live view, recording (edge/views.py)

        try:
            self.views = Views(cfg, self.publisher)
        except Exception:
            self.publisher.close(timeout=1.0)
            raise

    # -- health ------------------------------------------------------------------------------------
    def health(self) -> HealthMsg:
        with self._stats_lock:
            lat, ex = list(self._latency), list(self._exec)
        rss, peak = rss_mb()
        peers, routers = self.publisher.peers()
        src = self.cfg.source
        return HealthMsg(
            robot=self.robot, status=self.status, reason=self.reason, model=self.model_ref,
            model_path=self.model_path,
            source=f"{src.kind}:{src.path if src.kind == 'replay' else (src.serial or 'first device')}",
            frames_processed=self.processed, frames_dropped=self.slot.dropped,
            bad_frames=max(self.capture.bad_frames, int(getattr(self.source, "bad_frames", 0) or 0)),
            camera_faults=self.capture.faults, pipeline_faults=self.pipeline_faults,
            stale_frames=self.stale_frames, health_queries_refused=self.publisher.health_limit.refused,
            messages_published=self.published, publish_errors=self.publisher.errors,
            zenoh_open=self.publisher.is_open, zenoh_peers=peers, zenoh_routers=routers,
            latency_ms=_percentiles(lat), exec_ms=_percentiles(ex),
            uptime_s=round(time.monotonic() - self.started, 3),
            rss_mb=None if rss is None else round(rss, 1), peak_rss_mb=None if peak is None else round(peak, 1),
            pid=os.getpid(), version=__version__, **self.views.health_fields(),
        )

    def health_json(self) -> bytes:
        return self.health().model_dump_json().encode()

    # -- sending ----------------------------------------------------------------------------------
    def _send(self, est: SteeringEstimate, frame: Frame | None = None, result: Result | None = None,
              received: float | None = None, status: Status | None = None, final: bool = False) -> None:
        with self._send_lock:
            if self._closed and not final:  # the final stop is out: it stays the last message
                return
            self._closed = self._closed or final
            self._send_locked(est, frame, result, received, status, final)

    def _send_locked(self, est: SteeringEstimate, frame: Frame | None, result: Result | None,
                     received: float | None, status: Status | None, final: bool) -> None:
        now_ns = time.time_ns()
        latency = None if received is None else (time.monotonic() - received) * 1e3
        if result is not None and latency is not None and latency > self.cfg.daemon.max_frame_age_ms:
            # frozen or slowed while processing, up to this very moment (the lock wait included): out of date
            est, status, result = self._stale_stop(frame, latency / 1e3, "when its command was ready"), "stale", None
        lim = self.cfg.steering
        msg = steering_message(
            est, robot=self.robot, sequence=self.sequence, frame=frame, frame_id=self.cfg.daemon.frame_id,
            model=self.model_ref, publish_stamp_ns=now_ns,
            timings_ms=result.timings_ms if result is not None else None, latency_ms=latency, status=status,
            max_speed=lim.speed_m_s, max_yaw_rate=lim.max_yaw_rate, reentry_side=lim.end_of_row.reentry_side)
        if final:  # the last stop: sent so that it arrives (BLOCK, repeated), then recorded
            steering_json = msg.model_dump_json().encode()
            cmd = twist_stamped_cdr(now_ns, self.cfg.daemon.cmd_frame_id, 0.0, 0.0) \
                if self.cfg.zenoh.publish_cmd_vel else None
            self.publisher.publish_final(steering_json, cmd)
            self.views.after_send(steering_json, msg.capture_stamp_ns, None, cmd, frame=None, result=None,
                                  latency_ms=None)
            self.sequence += 1
            self.status, self.reason = msg.status, msg.reason
            return
        seq = self.sequence
        self.sequence += 1
        steering_json = msg.model_dump_json().encode()
        ok = self.publisher.publish_steering(steering_json)
        rows_json = cmd = None
        if result is not None and self.cfg.zenoh.publish_rows:
            w, h = frame.bgr.shape[1], frame.bgr.shape[0]
            rows = rows_message(result.rows, (w, h), robot=self.robot, sequence=seq, frame=frame,
                                publish_stamp_ns=now_ns,
                                target_x_bottom_px=getattr(est, "target_x_bottom", None),
                                source=result.rows_source)
            rows_json = rows.model_dump_json().encode()
            self.publisher.publish_rows(rows_json)
        if self.cfg.zenoh.publish_cmd_vel:
            cmd = twist_stamped_cdr(now_ns, self.cfg.daemon.cmd_frame_id, msg.linear_speed, msg.yaw_rate)
            self.publisher.publish_cmd_vel(cmd)
        self.views.after_send(steering_json, msg.capture_stamp_ns, rows_json, cmd, frame=frame, result=result,
                              latency_ms=latency)
        self.published += int(ok)
        self.status, self.reason = msg.status, msg.reason
        if latency is not None:
            with self._stats_lock:
                self._latency.append(latency)
                if result is not None and "total" in result.timings_ms:
                    self._exec.append(float(result.timings_ms["total"]))

    def _stop_estimate(self, reason: str) -> SteeringEstimate:
        return self.pipeline.steering.no_camera(time.time_ns(), reason)

    def _stale_stop(self, frame: Frame, age_s: float, when: str) -> SteeringEstimate:
        """The stop for ``frame``, ``age_s`` old ``when`` (too old to steer by), counted and logged."""
        self.stale_frames += 1
        limit = self.cfg.daemon.max_frame_age_ms
        if self.stale_frames <= 10 or self.stale_frames % 100 == 0:
            log.warning("frame %s is %.0f ms old %s (max %g ms): stop (%d stale so far)", frame.seq,
                        age_s * 1e3, when, limit, self.stale_frames)
        return self._stop_estimate(f"stale frame: {age_s * 1e3:.0f} ms old {when} (max {limit:g} ms)")

    def _stale(self, item: Captured, age_s: float, when: str) -> None:
        """A stop for a frame too old to steer by when taken (never its own command)."""
        self._send(self._stale_stop(item.frame, age_s, when), frame=item.frame, received=item.received, status="stale")

    # -- the steps of a frame (on the loop, or on the outbox thread with overlap) -------------------
    def _do(self, job: Any) -> None:
        """Run ``job`` now (no overlap) or after everything handed to the outbox before it."""
        if self._outbox is not None:
            self._outbox.submit(job)
        else:
            job()

    def _fault(self, item: Captured, e: BaseException) -> None:
        """The stop for a frame the pipeline failed on."""
        with self._stats_lock:
            self.pipeline_faults += 1
            n = self.pipeline_faults
        if n <= 10 or n % 100 == 0:
            log.error("frame %s (%s) failed (%d so far): %s: %s", item.frame.seq, item.frame.name,
                      n, type(e).__name__, e)
        self._send(self._stop_estimate(f"pipeline failed on frame {item.frame.seq}: {e}"),
                   frame=item.frame, received=item.received, status="fault")

    def _publish_result(self, item: Captured, result: Result) -> None:
        """A processed frame's command; ``_send_locked`` turns it into a stale stop when the frame is too old by
        the time the message is made."""
        self.processed += 1
        self._send(result.steering, frame=item.frame, result=result, received=item.received)

    def _finish(self, item: Captured, front: Any, waited_s: float) -> None:
        """The outbox half of a frame: rows, row ends, steering, then its message."""
        try:
            result = self.pipeline.finish(front, waited_s=waited_s)
        except Exception as e:  # one failing frame must not stop the daemon
            self._fault(item, e)
        else:
            self._publish_result(item, result)

    def _frame(self, item: Captured) -> None:
        """Process one frame taken from the slot (all of it, or its front with overlap). The steering's
        latency compensation counts the frame's age from when it was read (``waited_s``: read -> now)."""
        waited_s = max(0.0, time.monotonic() - item.received)
        if self._outbox is None:
            try:
                result = self.pipeline.process(item.frame, waited_s=waited_s)
            except Exception as e:  # one failing frame must not stop the daemon
                self._fault(item, e)
            else:
                self._publish_result(item, result)
            return
        try:
            front = self.pipeline.front(item.frame)
        except Exception as e:
            self._outbox.submit(lambda e=e: self._fault(item, e))
        else:
            self._outbox.submit(lambda: self._finish(item, front, waited_s))

    def _camera_stop(self, reason: str) -> None:
        self._do(lambda: self._send(self._stop_estimate(reason)))

    # -- the loop -----------------------------------------------------------------------------------
    def run(self) -> int:
        """The loop (see the module docstring); with ``daemon.overlap`` it also owns the outbox."""
        if self.overlap:
            from edge.outbox import Outbox

            self._outbox = Outbox("finish")
        try:
            return self._run()
        finally:
            if self._outbox is not None:
                # what the loop decided goes out before the final stop (which shutdown() sends)
                box, self._outbox = self._outbox, None
                if not box.close(timeout=max(1.0, 4 * self.cfg.daemon.max_frame_age_ms / 1e3)):
                    log.error("the finishing thread is still busy after the loop ended: the final stop goes "
                              "out anyway, nothing after it")

    def _run(self) -> int:
        cfg = self.cfg
        d = cfg.daemon
        tick = min(0.05, d.republish_s)
        ping_every = self.notifier.watchdog_interval_s or d.watchdog_timeout_s / 2
        stall_s = cfg.source.timeout_ms / 1e3
        # the capture thread may legitimately wait a frame timeout plus a reconnect delay in read()
        capture_stuck_s = d.watchdog_timeout_s + stall_s + cfg.source.reconnect_backoff_s[1]
        self.capture.start()
        last_frame = time.monotonic()
        camera_down: str | None = None
        last_stop_sent = 0.0
        last_ping = 0.0
        last_status = time.monotonic()
        last_live_health = 0.0
        ready = False
        rc = EXIT_OK
        max_age = d.max_frame_age_ms / 1e3
        while not self.stop_event.is_set():
            item = self.slot.take(tick)
            now = time.monotonic()
            if isinstance(item, Captured) and now - item.received > max_age:
                last_frame = now
                age = now - item.received
                self._do(lambda item=item, age=age: self._stale(item, age, "when taken"))
            elif isinstance(item, Captured):
                last_frame = now
                if camera_down:
                    log.info("camera back (frame %s) after: %s", item.frame.seq, camera_down)
                    camera_down = None
                self._frame(item)
            elif isinstance(item, CameraEvent):
                if item.kind == "eos":
                    log.info("replay ended after %d frames processed", self.processed)
                    break
                if item.kind == "fatal":
                    log.error("source unusable: %s", item.reason)
                    print(f"edge-daemon: source error: {item.reason}", file=sys.stderr, flush=True)
                    rc = EXIT_NOINPUT
                    break
                if camera_down is None:
                    log.warning("camera %s: %s; commanding stop", item.kind, item.reason)
                camera_down = f"camera {item.kind}: {item.reason}"
                self._camera_stop(camera_down)
                last_stop_sent = now
            elif now - max(last_frame, self.slot.last_frame_at) > stall_s and camera_down is None:
                camera_down = f"no frame for {now - max(last_frame, self.slot.last_frame_at):.1f} s"
                log.warning("%s; commanding stop", camera_down)
                self._camera_stop(camera_down)
                last_stop_sent = now
            if camera_down and now - last_stop_sent >= d.republish_s:
                self._camera_stop(camera_down)
                last_stop_sent = now
            if not ready and self.sequence > 0:
                ready = True
                self.notifier.ready(f"{self.status}: model {self.model_ref.name} loaded")
                log.info("ready: model %s (%s), first message sent (%s)", self.model_ref.name,
                         self.model_ref.sha256, self.status)
            if now - last_ping >= ping_every:
                if now - self.capture.last_alive <= capture_stuck_s or not self.capture.is_alive():
                    self.notifier.watchdog()
                    last_ping = now
                elif now - last_ping >= capture_stuck_s:
                    log.error("capture thread stuck in read() for %.1f s: watchdog pings withheld",
                              now - self.capture.last_alive)
                    last_ping = now  # log once per period; still no ping
            if self.views.live is not None and now - last_live_health >= 1.0:
                last_live_health = now
                self.views.health(self.health_json(), time.time_ns())
            if now - last_status >= d.status_interval_s:
                last_status = now
                h = self.health()
                line = (f"{h.status}; {h.frames_processed} frames, {h.frames_dropped} dropped, "
                        f"latency p95 {h.latency_ms.p95} ms, zenoh {'open' if h.zenoh_open else 'closed'}")
                self.notifier.status(line)
                log.info("%s", line)
        return rc

    def shutdown(self, reason: str = "daemon stopping", close_timeout: float = 1.0) -> bool:
        """Last stop command, STOPPING=1, token and session gone, capture stopped.

        Returns False when the Zenoh session was still closing after ``close_timeout`` s
        (a slow peer's backlog): the process should then leave with ``os._exit``.
        """
        self.notifier.stopping(reason)
        try:
            self._send(self._stop_estimate(reason), status="shutdown", final=True)
        except Exception as e:  # noqa: BLE001 - best effort on the way out
            log.warning("final stop not sent: %s", e)
        self.status = "stopping"
        self.views.close()
        closed = self.publisher.close(timeout=close_timeout)
        if not closed:
            log.warning("zenoh session still draining to a slow peer after %.1f s; not waiting", close_timeout)
        self.capture.stop.set()
        self.capture.join(timeout=1.0)
        if not self.capture.is_alive():
            try:
                self.source.close()
            except Exception as e:  # noqa: BLE001
                log.warning("closing the source: %s", e)
        self.notifier.close()
        return closed


# -- command line ----------------------------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="edge-daemon", description="Crop-row detection daemon: camera -> rows -> steering over Zenoh.")
    p.add_argument("--config", type=Path, help="TOML config file (default: built-in defaults + CROPROW__* env)")
    p.add_argument("--replay", type=Path, help="replay this image folder / video / .db3 / .mcap recording instead of the camera")
    p.add_argument("--loop", action="store_true", help="replay: start again at the end")
    p.add_argument("--rate", type=float, metavar="HZ", help="replay rate, frames/s")
    p.add_argument("--model", type=Path, help="ONNX model (default: the shipped INT8 model)")
    p.add_argument("--connect", action="append", metavar="ENDPOINT", help="zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", metavar="ENDPOINT", help="zenoh endpoint to listen on (repeatable)")
    p.add_argument("--mode", choices=["peer", "client"], help="zenoh mode")
    p.add_argument("--robot", help="robot name in the key prefix")
    p.add_argument("--log-level", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    p.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the run to MCAP (see docs/operator-view.md)")
    p.add_argument("--foxglove", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT",
                   help="serve a Foxglove live view (extra 'viz'; default 127.0.0.1:8765)")
    p.add_argument("--check", action="store_true",
                   help="check the configuration, model and source, print what would run and exit: 0 when the "
                        "service would start, else its exit status; opens no Zenoh session and no camera stream")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return p


def overrides_from_args(a: argparse.Namespace) -> dict[str, Any]:
    o: dict[str, Any] = {}

    def put(section: str, key: str, value: Any) -> None:
        if value is not None:
            o.setdefault(section, {})[key] = value

    if a.replay is not None:
        put("source", "kind", "replay")
        put("source", "path", str(a.replay))
    if a.loop:
        put("source", "loop", True)
    put("source", "rate_hz", a.rate)
    put("model", "path", None if a.model is None else str(a.model))
    put("zenoh", "connect", a.connect)
    put("zenoh", "listen", a.listen)
    put("zenoh", "mode", a.mode)
    put("daemon", "robot", a.robot)
    put("daemon", "log_level", a.log_level)
    put("record", "path", None if getattr(a, "record", None) is None else str(a.record))
    if getattr(a, "foxglove", None) is not None:
        from edge.live import parse_address

        host, port = parse_address(a.foxglove)
        o["foxglove"] = {"enabled": True, "host": host, "port": port}
    return o


def _setup_logging(level: str) -> None:
    # under systemd the journal stamps each line itself
    fmt = "%(levelname)s %(name)s: %(message)s" if os.environ.get("JOURNAL_STREAM") else \
        "%(asctime)s %(levelname)s %(name)s: %(message)s"
    logging.basicConfig(level=getattr(logging, level), format=fmt, stream=sys.stderr, force=True)


def _fail(code: int, message: str) -> int:
    print(f"edge-daemon: {message}", file=sys.stderr, flush=True)
    return code


def check_report(cfg: Config, info: ModelInfo, origin: str, source_note: str) -> str:
    """``edge-daemon --check``'s summary: what the service would run with ``cfg``, one line a stage.

    ``info`` is the loaded model's, ``origin`` where the config came from (``edge.config.config_origin``),
    ``source_note`` what the check found of the source (replay opened, cameras listed).
    """
    z, st, d = cfg.zenoh, cfg.steering, cfg.daemon
    mount = (f"mount {st.mount.height_m:g} m, pitch {st.mount.pitch_deg:g} deg"
             + ("" if "mount" in st.model_fields_set else " (the default: set [steering.mount] for your robot)"))
    keys = [f"{cfg.key_prefix}/{k}" for k in ("steering", "rows", "health")] + ([z.cmd_vel_key] if z.publish_cmd_vel else [])
    return "\n".join([
        f"edge-daemon --check: {origin}: the service would start",
        f"  source    {source_note}",
        f"  model     {info.name} (sha256 {info.sha256}), {info.path}, {info.input_size} px input, "
        f"threshold {info.threshold:g}, {cfg.model.threads} threads",
        f"  zenoh     {z.mode}, listen {', '.join(z.listen) or '-'}, connect {', '.join(z.connect) or '-'}, multicast "
        f"scouting {'on' if z.multicast_scouting else 'off'}; publishes {', '.join(keys)}",
        f"  steering  {st.track}, yaw rate <= {st.max_yaw_rate:g} rad/s at {st.speed_m_s:g} m/s, stop after "
        f"{st.stop_after_s:g} s without rows, a frame older than {d.max_frame_age_ms:g} ms never steers; {mount}",
    ])


def _tcp_host_port(endpoint: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp/HOST:PORT`` or ``tcp/[V6]:PORT`` endpoint (a ``#`` suffix dropped), else None."""
    proto, _, addr = endpoint.partition("/")
    host, _, port = addr.split("#")[0].rpartition(":")
    if proto != "tcp" or not port.isdigit() or not host:
        return None
    return host.strip("[]"), int(port)


def listen_problem(endpoint: str) -> tuple[bool, str] | None:
    """What binding a ``tcp/HOST:PORT`` (or ``tcp/[V6]:PORT``) listen endpoint here would meet now: None when it
    can be bound; ``(False, why)`` when some process listens on it (a bind with SO_REUSEADDR, as a listener binds,
    fails only against a listening socket, not a closed connection's TIME_WAIT: the running service itself, or
    another process); ``(True, why)`` when it cannot be bound at all (an address not on this host, a privileged
    port), which a start always meets. Other protocols, and endpoints it cannot parse, are None (not tried).

    >>> listen_problem("udp/127.0.0.1:7447"), listen_problem("tcp/not-a-port")
    (None, None)
    >>> listen_problem("tcp/192.0.2.1:7447")  # TEST-NET-1: an address on no host
    (True, 'Cannot assign requested address')
    """
    import errno
    import socket

    parsed = _tcp_host_port(endpoint)
    if parsed is None:
        return None
    host, port = parsed
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as sk:
        sk.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sk.bind((host, port))
        except OSError as e:
            return e.errno != errno.EADDRINUSE, e.strerror or str(e)
    return None


def privileged_port(endpoint: str) -> bool:
    """Whether a ``tcp/HOST:PORT`` endpoint's port is below this host's ``net.ipv4.ip_unprivileged_port_start``
    (1024 where it cannot be read): only root, or a process with CAP_NET_BIND_SERVICE, may listen on it.

    >>> privileged_port("tcp/[::1]:7447"), privileged_port("udp/0.0.0.0:80"), privileged_port("tcp/not-a-port")
    (False, False, False)
    """
    parsed = _tcp_host_port(endpoint)
    if parsed is None:
        return False
    try:
        start = int(Path("/proc/sys/net/ipv4/ip_unprivileged_port_start").read_text())
    except (OSError, ValueError):
        start = 1024
    return parsed[1] < start


def _check(cfg: Config, pipeline: RowPipeline, origin: str) -> int:
    """``--check``: the source as far as it can be tried without taking it from a running service, then
    ``check_report`` on stdout; the daemon's exit status for a source that cannot be opened."""
    from edge.source import SourceError, connected_cameras, open_source

    src = cfg.source
    try:
        if src.kind == "realsense":
            serials = connected_cameras()
            want = src.serial or "the first camera"
            found = (f"connected: {', '.join(serials)}" if serials else
                     "NONE connected now (the service would start, send no_camera stops and keep retrying)")
            if src.serial and serials and src.serial not in serials:
                found = f"{src.serial} NOT connected (found {', '.join(serials)}; the service would keep retrying)"
            note = (f"realsense {src.width}x{src.height} @ {src.fps} fps{', depth' if src.enable_depth else ''}, "
                    f"{want}; {found} (no stream opened)")
        else:
            source = open_source(src)
            source.close()
            note = f"replay {source.name} (opened){', looping' if src.loop else ''}"
    except SourceError as e:
        return _fail(EXIT_NOINPUT, f"source error: {e}")
    report = check_report(cfg, pipeline.model.info, origin, note)
    problems = {e: listen_problem(e) for e in cfg.zenoh.listen}
    for e, problem in problems.items():
        if problem is not None and problem[0]:
            return _fail(EXIT_UNAVAILABLE, f"zenoh: listen {e} cannot be bound on this host ({problem[1]})")
    taken = [e for e, problem in problems.items() if problem is not None]
    low = [e for e, problem in problems.items() if problem is None and privileged_port(e)] if os.geteuid() == 0 else []
    if low:  # root binds them; the shipped unit (DynamicUser, no capabilities) cannot
        report += (f"\n  listen    {', '.join(low)}: a privileged port, bound here as root; under the shipped unit "
                   f"(DynamicUser, no capabilities) a start would exit {EXIT_UNAVAILABLE}")
    if taken:  # a note, not a failure: the check is also run beside the running service, which holds them
        report += (f"\n  listen    {', '.join(taken)} in use now: by this service if it runs, otherwise a start "
                   f"would exit {EXIT_UNAVAILABLE}")
    if cfg.record.path is not None:
        why = _cannot_record(Path(cfg.record.path))
        if why is not None:
            return _fail(EXIT_CANTCREAT, f"record error: {cfg.record.path}: cannot create the recording: {why}")
        report += f"\n  record    {cfg.record.path} (not created by --check)"
    print(report, flush=True)
    return 0


def _cannot_record(path: Path) -> str | None:
    """Why ``edge.record`` could not create ``path`` (it makes missing folders), or None: a file is made and
    removed in the nearest folder that exists, so the answer is this user's, root's included."""
    if path.is_dir():
        return "is a folder"
    base = next(p for p in (path.parent, *path.parent.parents) if p.exists())
    try:
        fd, probe = tempfile.mkstemp(dir=base, prefix=".edge-check-")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        return f"{base}: {e.strerror or e}"
    return None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from edge.live import LiveViewError
    from edge.record import RecordError

    try:
        overrides = overrides_from_args(args)
        cfg = load_config(args.config, overrides=overrides)
    except ConfigError as e:
        return _fail(EXIT_CONFIG, str(e))
    except LiveViewError as e:
        return _fail(EXIT_USAGE, str(e))
    if cfg.source.kind == "replay" and cfg.source.path is None:
        return _fail(EXIT_CONFIG, "source.path: a replay needs a path (set source.path or pass --replay PATH)")
    if cfg.source.kind == "replay" and cfg.source.rate_hz is None and cfg.source.path.is_dir():
        # pace an image folder like the camera it stands in for (source.fps); reading as fast
        # as possible would only burn a core on frames that are dropped anyway
        cfg.source.rate_hz = float(cfg.source.fps)
    _setup_logging(cfg.daemon.log_level)

    try:
        from edge.publish import ZenohConfigError, session_config

        session_config(cfg.zenoh)
    except ZenohConfigError as e:
        return _fail(EXIT_CONFIG, f"{args.config or 'built-in defaults'}: invalid configuration\n  {e}")

    m = cfg.model
    try:
        model = RowModel.from_config(m)
    except ModelError as e:
        return _fail(EXIT_MODEL, f"model error: {e}")
    try:
        model = _test_delay(model, os.environ)
    except ConfigError as e:
        return _fail(EXIT_CONFIG, str(e))

    from edge.pipeline import Pipeline
    from edge.source import SourceError, open_source

    try:
        pipeline = Pipeline(cfg, model=model)
    except ModelError as e:
        return _fail(EXIT_MODEL, f"model error: {e}")
    if args.check:
        return _check(cfg, pipeline, config_origin(args.config, overrides=overrides))
    try:
        # a live camera that is absent at start does not fail here: its read() raises
        # SourceLost (-> no_camera stops) and keeps reconnecting
        source = open_source(cfg.source)
    except SourceError as e:
        return _fail(EXIT_NOINPUT, f"source error: {e}")
    if cfg.source.reduced_decode and cfg.record.path is None and hasattr(source, "decode_need"):
        # JPEG replays decoded straight at the model's size; not while recording: a recording keeps
        # the frames as they were (their very JPEG bytes)
        source.decode_need = pipeline.decode_need

    from edge.publish import ZenohUnavailable

    try:
        # a peer opens its session here, so a listen endpoint that cannot be bound is an exit
        # before READY; a client keeps retrying in the background (its router may come later)
        daemon = Daemon(cfg, pipeline, source, open_now=cfg.zenoh.mode == "peer")
    except ZenohUnavailable as e:
        source.close()
        return _fail(EXIT_UNAVAILABLE, f"zenoh: cannot open the session (listen {cfg.zenoh.listen or '-'}): {e}")
    except RecordError as e:
        source.close()
        return _fail(EXIT_CANTCREAT, f"record error: {e}")
    except LiveViewError as e:
        source.close()
        return _fail(EXIT_UNAVAILABLE, f"live view error: {e}")

    def on_signal(signum: int, _frame: Any) -> None:
        log.info("%s received: stopping", signal.Signals(signum).name)
        daemon.stop_event.set()

    # SIGHUP means stop, as SIGTERM (not reload): whatever hangs up, the robot gets its stop
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, on_signal)
    try:
        rc = daemon.run()
    except Exception:
        log.exception("daemon loop failed")
        rc = EXIT_SOFTWARE
    closed = daemon.shutdown("replay ended" if not daemon.stop_event.is_set() else "daemon stopping")
    log.info("stopped (%d frames processed, %d dropped)", daemon.processed, daemon.slot.dropped)
    if not closed:  # a Zenoh close still in progress would hold an in-process caller's exit (cli() leaves anyway)
        leave(rc)
    return rc


def cli() -> NoReturn:
    """``edge-daemon``: :func:`main`, then :func:`edge.process.leave` (no interpreter finalisation:
    a capture thread still inside an OpenCV decode would abort the process and lose the exit status,
    seen as rc -6 instead of 66 under load). Everything that must reach the robot (the last stop,
    STOPPING=1) was sent by :meth:`Daemon.shutdown` before :func:`main` returned."""
    run_command(main, "edge-daemon")


if __name__ == "__main__":
    cli()
