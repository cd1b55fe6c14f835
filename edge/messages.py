"""Typed messages the daemon publishes: steering and rows (JSON), health (JSON) and a ROS 2
``geometry_msgs/msg/TwistStamped`` (CDR).

Every JSON message carries ``schema_version`` (``SCHEMA_VERSION``); a consumer rejects a
version it does not know. Times are integer nanoseconds: ``capture_stamp_ns`` is the frame's
capture time (CLOCK_REALTIME for a live camera, recording time for a replay),
``publish_stamp_ns`` is CLOCK_REALTIME when the message was sent. Row points are normalised
image coordinates ``(x / W, y / H)`` (x right, y down, origin top-left), near -> far.
Non-finite numbers never leave the daemon: optional values become ``null``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from edge.config import MAX_SPEED_M_S, MAX_YAW_RATE

if TYPE_CHECKING:
    from edge.rows import Row
    from edge.source import Frame
    from edge.steering import SteeringEstimate

SCHEMA_VERSION = 1
TWIST_TYPE = "geometry_msgs/msg/TwistStamped"

Status = Literal["tracking", "degraded", "no_rows", "no_camera", "stale", "fault", "shutdown"]
"""tracking/degraded/no_rows/no_camera come from the steering estimator; ``stale``: the frame
was older than ``daemon.max_frame_age_ms`` when its command would have gone out (a stop);
``fault``: the pipeline failed on a frame; ``shutdown``: the last command of a stopping daemon."""


def bounded_command(speed: float, yaw_rate: float, max_speed: float = MAX_SPEED_M_S,
                    max_yaw_rate: float = MAX_YAW_RATE) -> tuple[float, float, str]:
    """The last line of defence: a command that is finite and inside its limits.

    Parameters
    ----------
    speed : forward speed, m/s. yaw_rate : rad/s, + = turn left.
    max_speed, max_yaw_rate : limits (themselves capped at ``MAX_SPEED_M_S``, ``MAX_YAW_RATE``).

    Returns
    -------
    (speed, yaw_rate, note)
        A non-finite value turns the command into a stop (0, 0); a value outside its limit is
        clipped (a negative speed to 0: the service never reverses). ``note`` says what was
        changed, empty when nothing was.

    Examples
    --------
    >>> bounded_command(1e300, 2.8e307, 1.0, 0.6)[:2]
    (1.0, 0.6)
    >>> bounded_command(float("nan"), 0.1)[:2]
    (0.0, 0.0)
    """
    vmax = min(float(max_speed), MAX_SPEED_M_S) if math.isfinite(max_speed) else 0.0
    wmax = min(float(max_yaw_rate), MAX_YAW_RATE) if math.isfinite(max_yaw_rate) else 0.0
    speed, yaw_rate = float(speed), float(yaw_rate)
    if not (math.isfinite(speed) and math.isfinite(yaw_rate)):
        return 0.0, 0.0, "non-finite command replaced by a stop"
    s, w = min(max(speed, 0.0), max(vmax, 0.0)), min(max(yaw_rate, -wmax), wmax)
    note = "" if (s, w) == (speed, yaw_rate) else f"command clipped to its limits ({speed:g} m/s, {yaw_rate:g} rad/s)"
    return s, w, note


class _Msg(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ModelRef(_Msg):
    name: str
    sha256: str = Field(description="first hex digits of the model file's SHA-256")


RowEndState = Literal["in_row", "approaching_end", "end_of_row"]
"""``edge.end_of_row``: in_row (no end confirmed), approaching_end (``distance_to_row_end_m`` set),
end_of_row (past the last plant; the robot stops ``stop_past_end_m`` past it). See docs/end-of-row.md."""


class ReentryMsg(_Msg):
    """The next row's entry point, robot frame (x forward, y left, metres; heading CCW rad, 0 = robot +x)."""

    side: Literal["left", "right"] = Field(description="which neighbour (steering.end_of_row.reentry_side)")
    x_m: float = Field(description="forward distance of the next row's last plant (its entry from the headland), m")
    y_m: float = Field(description="lateral position of it, m, + = left")
    heading_rad: float = Field(description="direction to drive into that row (its direction turned by pi), rad")


class SteeringMsg(_Msg):
    """One steering output, published on ``<prefix>/steering`` for every frame and every
    no-camera / fault stop."""

    schema_version: Literal[1] = SCHEMA_VERSION
    robot: str
    sequence: int = Field(ge=0, description="message number, +1 per steering message")
    frame_seq: int | None = Field(description="source frame number; None when no frame (no_camera)")
    frame_id: str = Field(description="TF frame of the camera")
    source: str = Field("", description="frame name: file, '<video>#<i>' or 'realsense:<serial>'")
    capture_stamp_ns: int
    publish_stamp_ns: int
    status: Status
    reason: str = ""
    stop: bool = Field(description="True: the command is a stop (linear and yaw rate 0)")
    confidence: float = Field(ge=0, le=1)
    heading_error_deg: float | None = Field(None, description="image; + = target's far end right of its near end")
    lateral_offset_px: float | None = Field(None, description="image; + = target right of the image centre")
    heading_error_rad: float | None = Field(None, description="ground; + = row direction CCW of the heading")
    lateral_offset_m: float | None = Field(None, description="ground; + = row to the robot's left")
    yaw_rate: float = Field(description="commanded yaw rate, rad/s, + = turn left")
    linear_speed: float = Field(description="commanded forward speed, m/s (0 when stopped)")
    tracked: str = "none"
    rows_seen: int = Field(0, ge=0)
    model: ModelRef
    timings_ms: dict[str, float] = Field(default_factory=dict, description="per-stage execution times, ms")
    latency_ms: float | None = Field(None, description="frame received by the daemon -> message sent, ms")
    row_end_state: RowEndState = Field("in_row", description="end-of-row state (docs/end-of-row.md)")
    end_of_row: bool = Field(False, description="True in the end_of_row state: the robot is past the last plant")
    distance_to_row_end_m: float | None = Field(None, description="point under the camera -> last plant of the tracked row, m, + = ahead; null in in_row")
    row_end_confidence: float = Field(0.0, ge=0, le=1)
    row_end_source: Literal["image", "depth", "dead_reckoning", "none"] = Field(
        "none", description="what this frame's distance comes from (dead_reckoning: commanded speed x time)")
    reentry: ReentryMsg | None = Field(None, description="next row's entry point, when it has been seen")


class RowMsg(_Msg):
    points: list[tuple[float, float]] = Field(description="(x/W, y/H) near -> far")
    angle_deg: float = Field(description="from vertical, + = far end to the right")
    x_bottom: float = Field(description="x/W where the row meets the image bottom (extrapolated)")
    confidence: float = Field(ge=0, le=1)
    curved: bool


class RowsMsg(_Msg):
    """The rows of one frame, published on ``<prefix>/rows`` (same ``sequence`` as its steering)."""

    schema_version: Literal[1] = SCHEMA_VERSION
    robot: str
    sequence: int = Field(ge=0)
    frame_seq: int
    capture_stamp_ns: int
    publish_stamp_ns: int
    image_width: int = Field(gt=0, description="W, px")
    image_height: int = Field(gt=0, description="H, px")
    rows: list[RowMsg]
    target_x_bottom: float | None = Field(None, description="x/W of the tracked target at the bottom")
    source: Literal["search", "track"] = Field(
        "search", description="how the rows were found: the full search, or the last frame's rows followed "
        "into this frame and confirmed by its mask (rows.track)")


class Percentiles(_Msg):
    count: int = 0
    p50: float | None = None
    p95: float | None = None
    p99: float | None = None
    max: float | None = None


class HealthMsg(_Msg):
    """The answer of the ``<prefix>/health`` queryable."""

    schema_version: Literal[1] = SCHEMA_VERSION
    robot: str
    status: str = Field(description="'starting', the last steering status, or 'stopping'")
    reason: str = ""
    model: ModelRef
    model_path: str
    source: str = Field(description="source kind and path/serial")
    frames_processed: int = 0
    frames_dropped: int = Field(0, description="frames replaced before the loop took them (latest frame wins)")
    bad_frames: int = 0
    camera_faults: int = Field(0, description="source timeouts and losses")
    pipeline_faults: int = 0
    stale_frames: int = Field(0, description="frames older than daemon.max_frame_age_ms: stops sent instead")
    health_queries_refused: int = Field(0, description="health queries over zenoh.health_max_hz, answered with an error")
    messages_published: int = 0
    publish_errors: int = 0
    zenoh_open: bool = False
    zenoh_peers: int = 0
    zenoh_routers: int = 0
    latency_ms: Percentiles = Field(default_factory=Percentiles, description="frame received -> sent")
    exec_ms: Percentiles = Field(default_factory=Percentiles, description="pipeline total per frame")
    uptime_s: float
    rss_mb: float | None = None
    peak_rss_mb: float | None = None
    pid: int
    version: str
    overlays_sent: int = Field(0, description="overlay images sent (drawn only while someone subscribes)")
    record_file: str | None = Field(None, description="MCAP file being written (--record), else null")
    record_written: int = Field(0, description="items written to the recording")
    record_dropped: int = Field(0, description="items dropped because the recording's writer queue was full")
    record_error: str | None = Field(None, description="why the recording stopped (e.g. disk full)")


def _finite(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def steering_message(est: SteeringEstimate, *, robot: str, sequence: int, frame: Frame | None,
                     frame_id: str, model: ModelRef, publish_stamp_ns: int, capture_stamp_ns: int | None = None,
                     timings_ms: dict[str, float] | None = None, latency_ms: float | None = None,
                     status: Status | None = None, max_speed: float = MAX_SPEED_M_S,
                     max_yaw_rate: float = MAX_YAW_RATE, reentry_side: str = "left") -> SteeringMsg:
    """A SteeringMsg from an estimate, its command bounded (``bounded_command``).

    A non-finite yaw rate or speed turns into a stop; a stop status (``stale``, ``fault``,
    ``shutdown``, ``no_camera``) always carries a zero command.
    """
    stop = bool(est.stop) or status in ("stale", "fault", "shutdown", "no_camera")
    reason = est.reason
    speed, yaw, note = bounded_command(est.linear_speed, est.yaw_rate, max_speed, max_yaw_rate)
    if note:
        reason = "; ".join(x for x in (reason, note) if x)
        stop = stop or (speed, yaw) == (0.0, 0.0)
    if stop:
        yaw, speed = 0.0, 0.0
    conf = _finite(est.confidence) or 0.0
    if capture_stamp_ns is None:
        capture_stamp_ns = frame.stamp_ns if frame is not None else publish_stamp_ns
    return SteeringMsg(
        robot=robot, sequence=sequence, frame_seq=frame.seq if frame is not None else None,
        frame_id=frame_id, source=frame.name if frame is not None else "",
        capture_stamp_ns=int(capture_stamp_ns), publish_stamp_ns=int(publish_stamp_ns),
        status=status or est.status, reason=reason, stop=stop, confidence=min(max(conf, 0.0), 1.0),
        heading_error_deg=_finite(est.heading_error_deg), lateral_offset_px=_finite(est.lateral_offset_px),
        heading_error_rad=_finite(est.heading_error_rad), lateral_offset_m=_finite(est.lateral_offset_m),
        yaw_rate=yaw, linear_speed=speed, tracked=est.tracked, rows_seen=int(est.rows_seen), model=model,
        timings_ms={k: round(float(v), 3) for k, v in (timings_ms or {}).items() if math.isfinite(v)},
        latency_ms=None if latency_ms is None else round(float(latency_ms), 3),
        **_row_end_fields(est, reentry_side),
    )


def _row_end_fields(est: SteeringEstimate, side: str) -> dict[str, Any]:
    """The end-of-row fields of a SteeringMsg from an estimate (non-finite values become null)."""
    state = getattr(est, "row_end_state", "in_row")
    src = getattr(est, "row_end_source", "none")
    re = getattr(est, "reentry", None)
    reentry = None
    if re is not None and all(math.isfinite(float(v)) for v in re):
        reentry = ReentryMsg(side=side, x_m=float(re[0]), y_m=float(re[1]), heading_rad=float(re[2]))
    conf = _finite(getattr(est, "row_end_confidence", 0.0)) or 0.0
    return {"row_end_state": state, "end_of_row": state == "end_of_row",
            "distance_to_row_end_m": _finite(getattr(est, "distance_to_row_end_m", None)),
            "row_end_confidence": min(max(conf, 0.0), 1.0), "row_end_source": src, "reentry": reentry}


def rows_message(rows: list[Row], image_size: tuple[int, int], *, robot: str, sequence: int, frame: Frame,
                 publish_stamp_ns: int, target_x_bottom_px: float | None = None,
                 source: Literal["search", "track"] = "search") -> RowsMsg:
    """Rows in frame px -> a RowsMsg in normalised image coordinates (x/W, y/H)."""
    w, h = int(image_size[0]), int(image_size[1])
    out = []
    for r in rows:
        pts = [(float(x) / w, float(y) / h) for x, y in r.points if math.isfinite(x) and math.isfinite(y)]
        angle, xb = _finite(r.angle_deg), _finite(r.x_bottom)
        if not pts or angle is None or xb is None:
            continue
        conf = _finite(r.confidence) or 0.0
        out.append(RowMsg(points=pts, angle_deg=angle, x_bottom=xb / w, confidence=min(max(conf, 0.0), 1.0),
                          curved=bool(r.curved)))
    tx = _finite(target_x_bottom_px)
    return RowsMsg(robot=robot, sequence=sequence, frame_seq=frame.seq, capture_stamp_ns=int(frame.stamp_ns),
                   publish_stamp_ns=int(publish_stamp_ns), image_width=w, image_height=h, rows=out,
                   target_x_bottom=None if tx is None else tx / w, source=source)


# -- ROS 2 geometry_msgs/msg/TwistStamped (CDR, little endian) --------------------------------

@lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)  # TwistStamped is the same in every ROS 2 release


@dataclass(frozen=True)
class TwistCommand:
    """The fields of a TwistStamped the daemon fills (the others are 0)."""

    stamp_ns: int
    frame_id: str
    linear_x: float    # m/s forward
    angular_z: float   # rad/s, + = turn left


def twist_stamped_cdr(stamp_ns: int, frame_id: str, linear_x: float, angular_z: float) -> bytes:
    """Serialise a TwistStamped (header.stamp from ``stamp_ns``) to CDR bytes.

    The command is bounded once more (``bounded_command`` with the absolute limits): no
    caller can put a non-finite or out-of-range command on the wire.
    """
    linear_x, angular_z, _ = bounded_command(linear_x, angular_z)
    ts = _typestore()
    t = ts.types
    msg = t[TWIST_TYPE](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 1_000_000_000),
                                                   nanosec=int(stamp_ns % 1_000_000_000)),
            frame_id=frame_id),
        twist=t["geometry_msgs/msg/Twist"](
            linear=t["geometry_msgs/msg/Vector3"](x=float(linear_x), y=0.0, z=0.0),
            angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(angular_z))),
    )
    return bytes(ts.serialize_cdr(msg, TWIST_TYPE))


def decode_twist_stamped(data: bytes) -> TwistCommand:
    """CDR bytes -> TwistCommand (raises ValueError on a payload that is not a TwistStamped)."""
    try:
        m = _typestore().deserialize_cdr(bytes(data), TWIST_TYPE)
    except Exception as e:  # rosbags raises struct/index/assertion errors on bad input
        raise ValueError(f"not a {TWIST_TYPE} CDR payload ({len(data)} bytes): {e}") from None
    stamp = m.header.stamp
    return TwistCommand(stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), frame_id=m.header.frame_id,
                        linear_x=float(m.twist.linear.x), angular_z=float(m.twist.angular.z))
