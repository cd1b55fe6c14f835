"""Near a confirmed row end the steering holds its yaw rate (end_of_row.hold_course_m): rows that end
a metre ahead give no heading, and the model draws them on into the headland. Scripted end-of-row
states drive a real estimator on real rows."""

from __future__ import annotations

import math

import pytest
from support.ground import INTR, MOUNT, H, W  # noqa: E402
from support.ground import ground_row as _ground_row  # noqa: E402

from edge.config import EndOfRowConfig, SteeringConfig
from edge.end_of_row import EndOfRowStatus
from edge.rows import Row
from edge.steering import SteeringEstimator

S = 1_000_000_000


def ground_row(y0: float, heading_deg: float) -> Row:
    return _ground_row(y0, math.radians(heading_deg))


def scripted(states: list[EndOfRowStatus], **kw) -> SteeringEstimator:
    """An estimator whose end-of-row tracker replays ``states`` (one per frame)."""
    est = SteeringEstimator(SteeringConfig(mount=MOUNT, smoothing=0.0, **kw))
    it = iter(states)
    est.end_of_row.update = lambda seen, rows_seen, stamp_ns: next(it)
    return est


def approaching(d: float) -> EndOfRowStatus:
    return EndOfRowStatus(state="approaching_end", distance_m=d, confidence=0.8, source="image",
                          hold_course=d < 2.5)


def test_near_the_end_the_yaw_rate_is_held_whatever_the_rows_say():
    states = [EndOfRowStatus()] * 2 + [approaching(d) for d in (3.0, 2.0, 1.4, 1.2, 1.0, 0.2, -0.1)]
    est = scripted(states)
    good, bogus = [ground_row(0.0, 2.0)], [ground_row(0.15, 25.0)]   # the row; then a line into the headland
    out = [est.update(good, (W, H), INTR, i * S // 5) for i in range(4)]
    held = out[-1].yaw_rate                                           # d = 2.0: still following the rows
    assert held == pytest.approx(out[0].yaw_rate, rel=1e-6) and held > 0
    assert all("held" not in e.reason for e in out)
    for i in range(4, 9):                                             # d < 1.5 m (and past the end)
        e = est.update(bogus, (W, H), INTR, i * S // 5)
        assert e.yaw_rate == held and "yaw rate held" in e.reason and not e.stop
    plain = SteeringEstimator(SteeringConfig(mount=MOUNT, smoothing=0.0))
    assert plain.update(bogus, (W, H), INTR, 0).yaw_rate == pytest.approx(0.6)  # what the rows alone would do


def test_the_held_yaw_rate_is_the_median_of_the_last_2_s():
    """The last frames before the hold already see the row shorten: one outlier does not set the hold."""
    states = [EndOfRowStatus()] * 12 + [approaching(1.4)] * 3
    est = scripted(states)
    yaws = []
    for i in range(11):                                               # 2.2 s of a steady row
        yaws.append(est.update([ground_row(0.0, 2.0)], (W, H), INTR, i * S // 5).yaw_rate)
    last = est.update([ground_row(0.1, 15.0)], (W, H), INTR, 11 * S // 5)  # the row shortening
    assert last.yaw_rate > 3 * yaws[0]
    for i in range(12, 15):
        e = est.update([ground_row(0.1, 15.0)], (W, H), INTR, i * S // 5)
        assert e.yaw_rate == pytest.approx(yaws[0], rel=1e-6)          # the median of the 10 frames within 2 s


def test_no_rows_near_the_end_is_still_yaw_zero_and_the_stop_wins():
    stop = EndOfRowStatus(state="end_of_row", distance_m=-0.3, confidence=0.8, source="dead_reckoning", stop=True,
                          hold_course=True)
    est = scripted([EndOfRowStatus(), approaching(1.0), approaching(0.8), stop])
    row = [ground_row(0.0, 3.0)]
    w0 = est.update(row, (W, H), INTR, 0).yaw_rate
    assert est.update(row, (W, H), INTR, S // 5).yaw_rate == w0
    e = est.update([], (W, H), INTR, 2 * S // 5)
    assert e.yaw_rate == 0.0 and not e.stop                          # holding the course, no rows: yaw 0
    e = est.update(row, (W, H), INTR, 3 * S // 5)
    assert e.stop and e.yaw_rate == 0.0 and e.linear_speed == 0.0


def test_hold_off_and_in_row_follow_the_rows():
    est = scripted([approaching(1.0)] * 2, end_of_row=EndOfRowConfig(hold_course_m=0.0))
    a = est.update([ground_row(0.0, 2.0)], (W, H), INTR, 0)
    b = est.update([ground_row(0.1, 20.0)], (W, H), INTR, S // 5)
    assert b.yaw_rate > a.yaw_rate and "held" not in b.reason
    est = scripted([EndOfRowStatus()] * 2)
    a = est.update([ground_row(0.0, 2.0)], (W, H), INTR, 0)
    b = est.update([ground_row(0.1, 20.0)], (W, H), INTR, S // 5)
    assert b.yaw_rate > a.yaw_rate
