"""Latency compensation (edge.motion, SteeringEstimator age_s): known latency + command -> the
predicted row offset and heading; the EMA carried across frames; bounds and no-evidence rules."""

from __future__ import annotations

import math

import pytest
from support.ground import INTR, MOUNT, H, W, ground_row  # noqa: E402

from edge.camera import d435i_intrinsics
from edge.config import CameraMount, SteeringConfig
from edge.motion import IDENTITY, CommandLog, arc, compose, move_line
from edge.rows import Row
from edge.steering import SteeringEstimator

S = 1_000_000_000  # ns per second


def line_row(heading: float, lateral: float) -> Row:
    """The Row of the line with heading ``heading`` rad and signed distance ``lateral`` m (+ left)."""
    return ground_row(lateral / math.cos(heading), heading)


def steer(**kw) -> SteeringEstimator:
    return SteeringEstimator(SteeringConfig(**{"smoothing": 0.0, "mount": MOUNT, **kw}))


# -- edge.motion -------------------------------------------------------------------------------
def test_arc_straight_and_turning():
    assert arc(1.0, 0.0, 0.5) == pytest.approx((0.5, 0.0, 0.0))
    assert arc(1.0, 0.5, math.pi) == pytest.approx((2.0, 2.0, math.pi / 2))  # a quarter circle of radius 2 m, left
    # tiny yaw: the series form matches the exact arc
    assert arc(2.0, 1e-10, 0.2) == pytest.approx((0.4, 4e-12, 2e-11), abs=1e-15)
    # arcs compose: two halves make the whole
    assert compose(arc(1.0, 0.3, 0.1), arc(1.0, 0.3, 0.1)) == pytest.approx(arc(1.0, 0.3, 0.2), abs=1e-12)


def test_move_line_straight_drive_and_turn_in_place():
    # driving straight 0.36 m towards a row heading 0.1 rad CCW: it comes 0.36 sin(0.1) m more to the left
    assert move_line(0.1, 0.05, (0.36, 0.0, 0.0)) == pytest.approx((0.1, 0.05 + 0.36 * math.sin(0.1)))
    # turning left in place by 0.02 rad: the row's heading error drops by as much, its distance stays
    assert move_line(0.1, 0.05, (0.0, 0.0, 0.02)) == pytest.approx((0.08, 0.05))
    # moving 0.1 m to the left, towards a row 0.05 m left of the robot: it ends 0.05 m to the right
    assert move_line(0.0, 0.05, (0.0, 0.1, 0.0)) == pytest.approx((0.0, -0.05))


def test_command_log_integrates_piecewise_commands():
    log = CommandLog()
    assert log.motion(0.0, 1.0) == IDENTITY                  # nothing logged: standing still
    log.add(0.18, 1.0, 0.2)
    log.add(0.38, 1.0, -0.1)
    assert log.motion(0.0, 0.18) == IDENTITY                 # before the first command
    assert log.motion(0.2, 0.2) == IDENTITY and log.motion(0.3, 0.2) == IDENTITY
    want = compose(arc(1.0, 0.2, 0.18), arc(1.0, -0.1, 0.12))
    assert log.motion(0.2, 0.5) == pytest.approx(want, abs=1e-12)
    log.add(0.30, 0.0, 0.0)                                  # an earlier effect time replaces the later command
    assert len(log) == 2
    assert log.motion(0.2, 0.5) == pytest.approx(arc(1.0, 0.2, 0.1), abs=1e-12)
    log.add(0.6, math.nan, 1.0)                              # non-finite: logged as a stop
    assert log.motion(0.6, 1.0) == IDENTITY
    log.add(math.inf, 1.0, 1.0)                              # no time: ignored
    assert len(log) == 3
    assert log.motion(0.0, math.nan) == IDENTITY


# -- the steering --------------------------------------------------------------------------------
def test_known_latency_and_command_give_the_predicted_offset_and_heading():
    cfg = {"k_heading": 1.2, "k_lateral": 1.5, "speed_m_s": 1.0}
    h0, l0 = 0.06, 0.04
    s = steer(**cfg)
    e1 = s.update([line_row(h0, l0)], (W, H), INTR, 0, age_s=0.18)
    # first frame: nothing commanded before it, so nothing to carry the estimate by
    assert e1.horizon_s == pytest.approx(0.18)
    assert e1.yaw_rate == pytest.approx(1.2 * e1.heading_error_rad + 1.5 * e1.lateral_offset_m, rel=1e-9)
    w1 = e1.yaw_rate
    e2 = s.update([line_row(h0, l0)], (W, H), INTR, int(0.2 * S), age_s=0.18)
    # frame 2 (t = 0.2 s): the command of frame 1 (1 m/s, w1) acts from 0.18 s on; by 0.38 s the robot has
    # driven 0.18 s along that arc: the command is for the row as it will be seen then
    h2, l2 = move_line(e2.heading_error_rad, e2.lateral_offset_m, arc(1.0, w1, 0.18))
    assert h2 == pytest.approx(e2.heading_error_rad - w1 * 0.18)
    assert e2.yaw_rate == pytest.approx(1.2 * h2 + 1.5 * l2, rel=1e-6)
    # the reported errors are those at the frame's stamp
    assert e2.heading_error_rad == pytest.approx(h0, abs=2e-3)
    assert e2.lateral_offset_m == pytest.approx(l0, abs=5e-3)
    off = steer(**cfg, latency_compensation=False)
    off.update([line_row(h0, l0)], (W, H), INTR, 0, age_s=0.18)
    e_off = off.update([line_row(h0, l0)], (W, H), INTR, int(0.2 * S), age_s=0.18)
    assert e_off.horizon_s == 0.0
    assert e_off.yaw_rate == pytest.approx(1.2 * e_off.heading_error_rad + 1.5 * e_off.lateral_offset_m, rel=1e-9)
    assert abs(e2.yaw_rate - e_off.yaw_rate) > 0.01


def test_actuation_delay_adds_to_the_age_and_the_horizon_is_clipped():
    s = steer(actuation_delay_s=0.05, max_horizon_s=0.3)
    assert s.update([line_row(0.0, 0.0)], (W, H), INTR, 0, age_s=0.1).horizon_s == pytest.approx(0.15)
    assert s.update([line_row(0.0, 0.0)], (W, H), INTR, S // 5, age_s=10.0).horizon_s == pytest.approx(0.3)
    for bad in (math.nan, math.inf, -1.0, None):
        assert s.update([line_row(0.0, 0.0)], (W, H), INTR, S, age_s=bad).horizon_s == pytest.approx(0.05)


def test_smoothing_carries_the_previous_estimate_along_the_commanded_motion():
    """A row seen exactly where the commanded motion puts it: the carried EMA does not lag it."""
    s = steer(smoothing=0.5, speed_m_s=1.0)
    h0, l0 = 0.08, 0.10
    e1 = s.update([line_row(h0, l0)], (W, H), INTR, 0, age_s=0.0)
    w1 = e1.yaw_rate
    h1, l1 = move_line(e1.heading_error_rad, e1.lateral_offset_m, arc(1.0, w1, 0.2))  # the command acts at once
    e2 = s.update([line_row(h1, l1)], (W, H), INTR, int(0.2 * S), age_s=0.0)
    assert e2.heading_error_rad == pytest.approx(h1, abs=2e-3)
    assert e2.lateral_offset_m == pytest.approx(l1, abs=5e-3)
    plain = steer(smoothing=0.5, speed_m_s=1.0, latency_compensation=False)
    plain.update([line_row(h0, l0)], (W, H), INTR, 0)
    p2 = plain.update([line_row(h1, l1)], (W, H), INTR, int(0.2 * S))
    assert p2.heading_error_rad == pytest.approx(0.5 * (h0 + h1), abs=2e-3)   # the plain EMA lags


def test_speed_scaled_gains():
    row = [line_row(0.02, 0.01)]
    base = steer(speed_m_s=2.0, gain_ref_speed_m_s=0.0).update(row, (W, H), INTR, 0)
    scaled = steer(speed_m_s=2.0, gain_ref_speed_m_s=1.0).update(row, (W, H), INTR, 0)
    assert scaled.yaw_rate == pytest.approx(2.0 * base.yaw_rate, rel=1e-9)
    assert steer(speed_m_s=2.0).update(row, (W, H), INTR, 0).yaw_rate == pytest.approx(scaled.yaw_rate)  # the default
    same = steer(speed_m_s=1.0, gain_ref_speed_m_s=1.0).update(row, (W, H), INTR, 0)
    assert same.yaw_rate == pytest.approx(steer(speed_m_s=1.0, gain_ref_speed_m_s=0.0).update(row, (W, H), INTR, 0).yaw_rate, rel=1e-9)


def test_bounds_and_no_steering_without_evidence():
    s = steer(max_yaw_rate=0.4, k_heading=5.0, k_lateral=5.0, speed_m_s=2.0, gain_ref_speed_m_s=0.5)
    t = 0
    for i in range(10):  # a large error and a long horizon: the command stays bounded and finite
        e = s.update([line_row(0.3 * (-1) ** i, 0.2)], (W, H), INTR, t, age_s=0.5)
        assert math.isfinite(e.yaw_rate) and abs(e.yaw_rate) <= 0.4
        t += S // 5
    e = s.update([], (W, H), INTR, t, age_s=0.5)          # no rows: yaw 0 at once, whatever was predicted
    assert e.status == "no_rows" and e.yaw_rate == 0.0 and e.horizon_s == 0.0
    e = s.update([], (W, H), INTR, t + S, age_s=0.5)
    assert e.stop and e.yaw_rate == 0.0 and e.linear_speed == 0.0
    e = s.update([line_row(0.0, 0.05)], (W, H), INTR, t + S + S // 5, age_s=0.5)
    assert math.isfinite(e.yaw_rate) and abs(e.yaw_rate) <= 0.4
    assert s.no_camera(t + 2 * S, "camera lost").yaw_rate == 0.0


def test_the_wait_before_the_pipeline_counts_in_the_frame_age():
    """The daemon passes how long a frame waited since it was read: the command looks that much further
    ahead (a fixture frame with the D435i intrinsics and the fixtures' 0.6 m / 25 deg mount)."""
    from pathlib import Path

    import cv2

    from edge.config import Config
    from edge.pipeline import Pipeline
    from edge.types import Frame

    cfg = Config()
    cfg.steering.actuation_delay_s = 0.0
    cfg.steering.mount = CameraMount(height_m=0.6, pitch_deg=25.0)
    bgr = cv2.imread(str(Path(__file__).resolve().parents[2] / "fixtures" / "frames" / "000010.jpg"))
    frame = Frame(seq=0, stamp_ns=1, bgr=bgr, intrinsics=d435i_intrinsics(bgr.shape[1], bgr.shape[0]))
    fixed = Pipeline(cfg).process(frame, age_s=0.05)
    assert fixed.rows and fixed.steering.horizon_s == pytest.approx(0.05)  # an explicit age is used as it is
    waited = Pipeline(cfg).process(frame, waited_s=0.2)
    assert waited.steering.horizon_s >= min(0.2, cfg.steering.max_horizon_s)  # the wait plus the pipeline's own time
