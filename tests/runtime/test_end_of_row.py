"""Row ends (edge.row_ends), the end-of-row state machine (edge.end_of_row), their place in steering,
and the SteeringMsg fields as a subscriber decodes them."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from edge import camera
from edge.camera import d435i_intrinsics
from edge.config import EndOfRowConfig, RowsConfig, SteeringConfig
from edge.end_of_row import EndOfRow
from edge.messages import ModelRef, SteeringMsg, steering_message
from edge.row_ends import FieldEnd, field_end, find_row_end, find_row_ends
from edge.rows import extract_rows
from edge.steering import SteeringEstimator
from edge.types import CameraMount

W, H = 1280, 720
WW, WH = 455, 256          # the pipeline's working mask for 1280x720 (work_height 256)
INTR = d435i_intrinsics(W, H)
MOUNT = CameraMount(height_m=0.6, pitch_deg=25.0)
SPACING = 0.5


def _mask(end_m: float, robot_x: float = 0.0, gaps: dict[int, list[tuple[float, float]]] | None = None,
          mount: CameraMount = MOUNT, rows=(-2, -1, 0, 1, 2), row_end: dict[int, float] | None = None) -> np.ndarray:
    """A working-resolution (WH, WW) float32 row mask of straight rows SPACING apart, plants from the robot
    to ``end_m`` (field x, m) except in ``gaps`` (per row index, field x ranges), seen from field x ``robot_x``."""
    wi = camera.Intrinsics(width=WW, height=WH, fx=INTR.fx * WW / W, fy=INTR.fy * WH / H,
                           cx=(INTR.cx + 0.5) * WW / W - 0.5, cy=(INTR.cy + 0.5) * WH / H - 0.5)
    m = np.zeros((WH, WW), np.float32)
    for k in rows:
        stop = (row_end or {}).get(k, end_m)
        xs = np.arange(max(robot_x, 0.0) - 1.0, stop + 1e-9, 0.02)
        keep = np.ones(xs.shape, bool)
        for a, b in (gaps or {}).get(k, []):
            keep &= ~((xs >= a) & (xs <= b))
        # consecutive kept samples form one stroke
        runs = np.split(np.arange(len(xs)), np.nonzero(np.diff(keep.astype(int)))[0] + 1)
        for run in runs:
            if not keep[run[0]] or len(run) < 2:
                continue
            g = np.stack([xs[run] - robot_x, np.full(len(run), k * SPACING)], axis=1)
            g = g[g[:, 0] > 0.3]
            if len(g) < 2:
                continue
            px = camera.ground_to_pixel(g, wi, mount)
            px = px[np.isfinite(px).all(axis=1)]
            cv2.polylines(m, [np.round(px * 8).astype(np.int32)], False, 1.0, 3, cv2.LINE_8, 3)
    return m


def _rows(work: np.ndarray):
    return [r.scaled(W / WW, H / WH) for r in extract_rows(work, RowsConfig(), threshold=0.5)]


def _own(rows):
    return min(rows, key=lambda r: abs(r.x_bottom - (W - 1) / 2))


def _depth(mount: CameraMount) -> np.ndarray:
    """(H, W) uint16 mm: flat ground seen by a camera at ``mount``, along the optical axis."""
    v = (np.arange(H, dtype=np.float64) - INTR.cy) / INTR.fy
    t = math.radians(mount.pitch_deg)
    down = v * math.cos(t) + math.sin(t)
    z = np.where(down > 1e-6, mount.height_m / np.where(down > 1e-6, down, 1), 0.0)
    return np.repeat(np.rint(z * 1000)[:, None], W, axis=1).astype(np.uint16)


# -- row ends, one frame ----------------------------------------------------------------------------

def test_row_end_found_in_the_image():
    work = _mask(5.0)
    rows = _rows(work)
    assert len(rows) >= 3
    e = find_row_end(work, _own(rows), (W, H), INTR, MOUNT, threshold=0.5)
    assert e is not None and e.end
    assert e.distance_m == pytest.approx(5.0, abs=0.15)
    assert e.near_m < 0.7 and e.confidence > 0.5
    assert e.depth_distance_m is None  # no depth: image only
    assert e.best_m == e.distance_m


def test_rows_running_past_the_view_have_no_end():
    work = _mask(40.0)
    ends = find_row_ends(work, _rows(work), (W, H), INTR, MOUNT, threshold=0.5, max_range_m=9.0)
    assert ends and all(e is not None and not e.end and e.far_m > 7.0 for e in ends)


def test_a_gap_shorter_than_max_gap_is_a_gap_not_an_end():
    work = _mask(40.0, gaps={0: [(3.0, 4.2)]})
    own = _own(_rows(work))
    e = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5, max_gap_m=1.5)
    assert e is not None and not e.end
    assert any(a == pytest.approx(3.0, abs=0.2) and b == pytest.approx(4.2, abs=0.25) for a, b in e.gaps_m), e.gaps_m


def test_a_long_gap_in_the_own_row_is_vetoed_by_neighbours_running_on():
    work = _mask(40.0, gaps={0: [(3.0, 5.2)]})
    rows = _rows(work)
    ends = find_row_ends(work, rows, (W, H), INTR, MOUNT, threshold=0.5)
    own = _own(rows)
    assert ends[rows.index(own)].end  # alone, the own row looks like it ends
    fe = field_end(rows, ends, own, INTR, MOUNT)
    assert not fe.seen and fe.continues


def test_field_end_agrees_over_rows_and_gives_the_reentry_point():
    work = _mask(5.0)
    rows = _rows(work)
    ends = find_row_ends(work, rows, (W, H), INTR, MOUNT, threshold=0.5)
    fe = field_end(rows, ends, _own(rows), INTR, MOUNT, reentry_side="left")
    assert fe.seen and fe.rows_agreeing >= 3 and fe.source == "image"
    assert fe.distance_m == pytest.approx(5.0, abs=0.15)
    x, y, heading = fe.reentry
    assert x == pytest.approx(5.0, abs=0.2) and y == pytest.approx(SPACING, abs=0.08)
    assert abs(abs(heading) - math.pi) < math.radians(5)  # back down the neighbour row


def test_depth_present_corrects_a_pitch_the_ground_model_gets_wrong():
    true = CameraMount(height_m=0.6, pitch_deg=27.0)  # the camera nods 2 deg more than the mount says
    work = _mask(3.0, mount=true)
    rows = _rows(work)
    own = _own(rows)
    no_depth = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5)
    with_depth = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5, depth=_depth(true))
    assert no_depth.depth_distance_m is None
    assert abs(no_depth.distance_m - 3.0) > 0.4                     # the flat-ground image distance is off
    assert with_depth.depth_distance_m == pytest.approx(3.0, abs=0.1)
    assert with_depth.best_m == with_depth.depth_distance_m
    holes = _depth(true)
    holes[:] = 0  # depth present but without data: the image distance stands
    e = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5, depth=holes)
    assert e.depth_distance_m is None and e.best_m == e.distance_m


# -- the state machine on scripted sequences ----------------------------------------------------------

def _seen(d: float, conf: float = 0.8) -> FieldEnd:
    return FieldEnd(seen=True, continues=False, distance_m=d, source="image", confidence=conf, rows_agreeing=3)


RUNNING = FieldEnd(seen=False, continues=True)
NOTHING = FieldEnd(seen=False, continues=False)


def _drive(eor: EndOfRow, script, v: float = 1.0, dt: float = 0.1):
    """Feed (FieldEnd | None, rows_seen) per frame at ``dt`` s, commanding ``v`` until a stop; the statuses."""
    out = []
    for i, (fe, n) in enumerate(script):
        st = eor.update(fe, n, int(round(i * dt * 1e9)))
        eor.commanded(0.0 if st.stop else v)
        out.append(st)
    return out


def test_state_machine_in_row_approaching_end_of_row_and_the_stop():
    cfg = EndOfRowConfig(min_frames=5, stop_past_end_m=0.3, stop_lead_s=0.0)
    eor = EndOfRow(cfg)
    rng = np.random.default_rng(1)
    script = []
    for i in range(80):
        d = 6.0 - 0.1 * i
        if d > 1.5:
            script.append((_seen(d + rng.normal(0, 0.04)), 5))
        else:
            script.append((None if d < 0.6 else NOTHING, 0 if d < 0.6 else 3))  # the end below the image
    st = _drive(eor, script)
    states = [s.state for s in st]
    assert states[:4] == ["in_row"] * 4 and all(s.distance_m is None for s in st[:4])
    assert states[4] == "approaching_end" and st[4].distance_m == pytest.approx(5.6, abs=0.1)
    stop_i = next(i for i, s in enumerate(st) if s.stop)
    d_true = 6.0 - 0.1 * stop_i
    assert states[stop_i] == "end_of_row"
    # it stops when the stop point (0.3 m past the last plant) is within half a frame of travel
    assert -0.3 - 0.06 <= d_true <= -0.3 + 0.06
    assert all(s.stop and s.state == "end_of_row" for s in st[stop_i:])  # the stop holds
    assert all(s.hold_course for s in st if s.distance_m is not None and 0 < s.distance_m < cfg.blind_max_m and not s.stop)


def test_a_briefly_unseen_row_and_a_single_sighting_do_not_trigger():
    eor = EndOfRow(EndOfRowConfig(min_frames=5))
    script = [(RUNNING, 5)] * 10 + [(None, 0)] * 4 + [(_seen(3.0), 5)] + [(RUNNING, 5)] * 30 + [(None, 0)] * 10
    st = _drive(eor, script)
    assert all(s.state == "in_row" and not s.stop for s in st)


def test_a_gap_whose_far_side_comes_into_view_does_not_trigger():
    eor = EndOfRow(EndOfRowConfig(min_frames=5))
    # the own row seems to end 7 m ahead for 3 frames, then the plants past the gap come into view
    script = [(_seen(7.0 - 0.1 * i), 5) for i in range(3)] + [(RUNNING, 5)] * 60
    st = _drive(eor, script)
    assert all(s.state == "in_row" for s in st)


def test_a_confirmed_end_seen_elsewhere_is_moved_not_dropped():
    """The end is confirmed 1.7 m too near (the first sightings of a curved headland), then seen
    where it is for min_frames frames, then no more (the robot is too near): it must still stop at
    the true end. It was demoted to in_row and the robot drove on into the headland
    (runs/sim/fan4-headland-r30-s1)."""
    eor = EndOfRow(EndOfRowConfig(min_frames=5, stop_past_end_m=0.3, stop_lead_s=0.0))
    true = [6.7 - 0.1 * i for i in range(110)]
    script = ([(_seen(true[i] - 1.7), 5) for i in range(5)] + [(_seen(true[i]), 5) for i in range(5, 10)]
              + [(NOTHING, 3)] * 100)  # rows still "seen" (drawn on into the headland), no end in view
    st = _drive(eor, script)
    assert st[4].state == "approaching_end"
    assert all(s.state != "in_row" for s in st[4:])            # never demoted
    assert st[9].distance_m == pytest.approx(true[9], abs=0.05)  # moved to where it is seen
    stop_i = next(i for i, s in enumerate(st) if s.stop)
    assert -0.3 - 0.06 <= true[stop_i] <= -0.3 + 0.06


def test_scattered_disagreeing_sightings_do_not_move_a_confirmed_end():
    """Sightings that disagree with the estimate but not with each other in min_frames frames in a
    row (clutter) leave it where dead reckoning carries it."""
    eor = EndOfRow(EndOfRowConfig(min_frames=5, stop_lead_s=0.0))
    true = [6.0 - 0.1 * i for i in range(30)]
    script = [(_seen(true[i]), 5) for i in range(5)]
    script += [(_seen(true[i] + (1.5 if i % 2 else -1.5)), 5) for i in range(5, 20)]
    st = _drive(eor, script)
    assert all(s.state == "approaching_end" for s in st[4:])
    assert all(s.distance_m == pytest.approx(true[i], abs=0.05) for i, s in enumerate(st) if i >= 4)


def test_a_confirmed_end_the_rows_run_past_is_dropped():
    eor = EndOfRow(EndOfRowConfig(min_frames=5))
    script = [(_seen(7.0 - 0.1 * i), 5) for i in range(6)] + [(RUNNING, 5)] * 60
    st = _drive(eor, script)
    assert st[5].state == "approaching_end"
    assert st[-1].state == "in_row" and st[-1].distance_m is None and not any(s.stop for s in st)


def test_disabled_never_leaves_in_row():
    eor = EndOfRow(EndOfRowConfig(enabled=False))
    st = _drive(eor, [(_seen(5.0 - 0.1 * i), 5) for i in range(60)])
    assert all(s.state == "in_row" and not s.stop and s.distance_m is None for s in st)


def test_rows_running_on_after_the_stop_start_a_new_row():
    eor = EndOfRow(EndOfRowConfig(min_frames=3, stop_lead_s=0.0))
    script = [(_seen(2.0 - 0.1 * i), 5) for i in range(12)] + [(None, 0)] * 10 + [(RUNNING, 5)] * 3
    st = _drive(eor, script)
    assert any(s.stop for s in st)
    assert st[-1].state == "in_row" and not st[-1].stop


# -- in steering, frame by frame ------------------------------------------------------------------------

def _run_steering(cfg: SteeringConfig, end_m: float, frames: int, gaps=None, v: float = 1.0, dt: float = 0.1):
    est = SteeringEstimator(cfg)
    out = []
    x = 0.0
    for i in range(frames):
        work = _mask(end_m, robot_x=x, gaps=gaps)
        rows = _rows(work)
        ends = find_row_ends(work, rows, (W, H), INTR, cfg.mount, threshold=0.5,
                             max_gap_m=cfg.end_of_row.max_gap_m) if rows else None
        e = est.update(rows, (W, H), INTR, int(round(i * dt * 1e9)), row_ends=ends)
        out.append((x, e))
        if not e.stop:
            x += v * dt
    return out


STEER = SteeringConfig(mount=MOUNT, speed_m_s=1.0, end_of_row=EndOfRowConfig(stop_past_end_m=0.3, stop_lead_s=0.0))


def test_steering_stops_past_the_end_and_publishes_the_distance():
    out = _run_steering(STEER, end_m=8.0, frames=95)
    states = [e.row_end_state for _, e in out]
    assert states[0] == "in_row" and "approaching_end" in states and states[-1] == "end_of_row"
    first = next(x for x, e in out if e.row_end_state == "approaching_end")
    assert 8.0 - first >= 2.0                                        # seen at least 2 m before the end
    errs = [abs(e.distance_to_row_end_m - (8.0 - x)) for x, e in out
            if e.distance_to_row_end_m is not None and 2.0 <= 8.0 - x <= 5.0]
    assert errs and float(np.median(errs)) <= 0.25
    x_stop = next(x for x, e in out if e.stop)
    assert x_stop == pytest.approx(8.3, abs=0.2)
    assert all(e.stop and e.linear_speed == 0 and e.yaw_rate == 0 for x, e in out if x >= x_stop)
    # between the rows leaving the view and the stop, the course is held (no no-rows stop)
    assert not any(e.stop for x, e in out if x < x_stop)


def test_steering_with_a_gap_keeps_following_and_never_stops():
    out = _run_steering(STEER, end_m=40.0, frames=60, gaps={0: [(4.0, 5.3)], 1: [(6.0, 7.4)]})
    assert all(e.row_end_state == "in_row" and not e.stop for _, e in out)


def test_no_end_seen_keeps_the_old_behaviour():
    old = SteeringEstimator(SteeringConfig(mount=MOUNT, end_of_row=EndOfRowConfig(enabled=False)))
    new = SteeringEstimator(SteeringConfig(mount=MOUNT))
    work = _mask(40.0)
    rows = _rows(work)
    ends = find_row_ends(work, rows, (W, H), INTR, MOUNT, threshold=0.5)
    for i in range(5):
        a = old.update(rows, (W, H), INTR, i * 100_000_000)
        b = new.update(rows, (W, H), INTR, i * 100_000_000, row_ends=ends)
        assert (a.yaw_rate, a.stop, a.linear_speed, a.status) == (b.yaw_rate, b.stop, b.linear_speed, b.status)
        assert b.row_end_state == "in_row" and b.distance_to_row_end_m is None
    for i in range(5, 15):  # no rows: the no-rows stop after stop_after_s, as before
        a = old.update([], (W, H), INTR, i * 100_000_000)
        b = new.update([], (W, H), INTR, i * 100_000_000)
        assert (a.stop, a.linear_speed, a.status) == (b.stop, b.linear_speed, b.status)
    assert b.stop


# -- the message, as a subscriber sees it ----------------------------------------------------------------

def _end_estimate():
    out = _run_steering(STEER, end_m=6.0, frames=20)
    return next(e for _, e in out if e.row_end_state == "approaching_end")


def test_message_carries_the_end_of_row_fields():
    e = _end_estimate()
    msg = steering_message(e, robot="r", sequence=3, frame=None, frame_id="cam", model=ModelRef(name="m", sha256="ab"),
                           publish_stamp_ns=5, capture_stamp_ns=4, reentry_side="left")
    assert msg.row_end_state == "approaching_end" and not msg.end_of_row
    assert msg.distance_to_row_end_m == pytest.approx(e.distance_to_row_end_m)
    assert msg.row_end_source in ("image", "dead_reckoning")
    assert msg.reentry is not None and msg.reentry.side == "left" and msg.reentry.y_m > 0
    back = SteeringMsg.model_validate_json(msg.model_dump_json())
    assert back == msg
    e.distance_to_row_end_m = float("nan")  # non-finite never leaves the daemon
    m2 = steering_message(e, robot="r", sequence=4, frame=None, frame_id="cam", model=ModelRef(name="m", sha256="ab"),
                          publish_stamp_ns=6, capture_stamp_ns=4)
    assert m2.distance_to_row_end_m is None


def test_old_messages_without_the_fields_still_decode():
    e = _end_estimate()
    msg = steering_message(e, robot="r", sequence=3, frame=None, frame_id="cam", model=ModelRef(name="m", sha256="ab"),
                           publish_stamp_ns=5, capture_stamp_ns=4)
    d = msg.model_dump(mode="json")
    for k in ("row_end_state", "end_of_row", "distance_to_row_end_m", "row_end_confidence", "row_end_source", "reentry"):
        d.pop(k)
    old = SteeringMsg.model_validate(d)
    assert old.row_end_state == "in_row" and old.end_of_row is False and old.distance_to_row_end_m is None


def test_subscriber_decodes_the_end_of_row_fields_over_zenoh(tmp_path):
    import json
    import time

    from support.daemon import Child, free_port, subscriber_args

    from edge.config import Config
    from edge.publish import ZenohPublisher

    e = _end_estimate()
    msg = steering_message(e, robot="t1", sequence=0, frame=None, frame_id="cam", model=ModelRef(name="m", sha256="ab"),
                           publish_stamp_ns=time.time_ns(), capture_stamp_ns=1)
    port = free_port()
    cfg = Config.model_validate({"zenoh": {"mode": "peer", "multicast_scouting": False,
                                           "listen": [f"tcp/127.0.0.1:{port}"], "retry_ms": (200, 1000),
                                           "reopen_backoff_s": (0.2, 0.5)}, "daemon": {"robot": "t1"}})
    with Child(subscriber_args("croprow/t1", connect=f"tcp/127.0.0.1:{port}"), stdin=True,
               log=tmp_path / "sub.log") as sub:
        assert sub.wait_for(lambda ev: ev["ev"] == "ready", 15), sub.log_text()
        with ZenohPublisher(cfg, lambda: b"{}") as pub:
            assert pub.wait_open(5)
            deadline, got = time.monotonic() + 10, None
            while got is None and time.monotonic() < deadline:
                pub.publish_steering(msg.model_dump_json().encode())
                got = sub.wait_for(lambda ev: ev.get("ev") == "sample" and ev["topic"] == "steering", 0.05)
            assert got is not None, sub.log_text()
    decoded = SteeringMsg.model_validate(got["json"])  # what a subscriber does with the payload
    assert decoded.row_end_state == "approaching_end" and decoded.end_of_row is False
    assert decoded.distance_to_row_end_m == pytest.approx(e.distance_to_row_end_m, abs=1e-6)
    assert decoded.reentry == msg.reentry
    assert json.loads(msg.model_dump_json())["distance_to_row_end_m"] == got["json"]["distance_to_row_end_m"]


def test_plant_evidence_ends_a_row_the_mask_carries_on():
    """The model may draw a row on into the headland; the green of the plants ends it."""
    work = _mask(40.0)                      # the row mask runs on
    green = cv2.resize(_mask(5.0), (W, H), interpolation=cv2.INTER_NEAREST) > 0
    bgr = np.full((H, W, 3), (90, 100, 110), np.uint8)   # soil
    bgr[green] = (40, 160, 60)                          # plants only up to 5 m
    from edge.row_ends import plant_map

    plants = plant_map(bgr, (WW, WH))
    assert plants.max() == 1.0 and plants[0, 0] == 0.0
    rows = _rows(work)
    own = _own(rows)
    mask_only = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5)
    with_plants = find_row_end(work, own, (W, H), INTR, MOUNT, threshold=0.5, plants=plants)
    assert not mask_only.end
    assert with_plants.end and with_plants.distance_m == pytest.approx(5.0, abs=0.2)


def test_a_flagged_frame_past_the_end_does_not_hold_the_course():
    est = SteeringEstimator(STEER)
    x, i = 0.0, 0
    while True:  # drive until the end is confirmed and the rows have left the view
        work = _mask(4.0, robot_x=x)
        rows = _rows(work)
        ends = find_row_ends(work, rows, (W, H), INTR, MOUNT, threshold=0.5) if rows else None
        e = est.update(rows, (W, H), INTR, i * 100_000_000, row_ends=ends)
        if not rows:
            break
        x, i = x + 0.1, i + 1
        assert i < 60
    assert e.row_end_state == "approaching_end" and not e.stop and e.linear_speed > 0
    t = (i + 1) * 100_000_000
    for k in range(8):  # the quality gate flags every frame from now on
        e = est.update([], (W, H), INTR, t + k * 100_000_000, note="no image contrast")  # verdict no_rows
    assert e.stop and e.linear_speed == 0.0 and "no image contrast" in e.reason
