"""End-of-row state: ``in_row`` -> ``approaching_end`` -> ``end_of_row``, from per-frame field ends.

No odometry is used. Between two frames the robot is taken to have moved the speed it was
commanded (``linear_speed`` of the previous estimate) times the time between the frames' stamps;
the end's distance shrinks by that much. A sighting (``edge.row_ends.FieldEnd``) *agrees* with
the prediction when it lies within ``agree_m + 5 %`` of it.

* ``in_row``: no confirmed end. Sightings build a hypothesis; ``min_frames`` agreeing sightings in
  a row confirm it. A row seen continuing past the hypothesis (``FieldEnd.continues``) for
  ``min_frames`` frames, or as many disagreeing sightings, drops it: a gap that later fills in
  with plants never gets that far, as its far side becomes visible first.
* ``approaching_end``: the end is confirmed; ``distance_m`` is published (m from the point under
  the camera to the last plant, + = ahead). Sightings refine it (weight ``1/n``, at least 0.3);
  without any it is carried by the commanded speed. Sightings that disagree with it build a
  challenger (the same agreement test among themselves); ``min_frames`` of them in a row replace
  the estimate, and the state stays ``approaching_end``: a confirmed end is only dropped by the rows
  seen running on past it, never by a disagreement about where it is (the end was demoted to
  ``in_row`` before, and when the robot was by then too near for ``min_frames`` new sightings it
  drove on into the headland: ``runs/sim/fan4-headland-r30-s1``). When it is nearer than ``blind_max_m`` the
  rows may leave the view: no rows then holds the course (yaw 0) instead of the no-rows stop.
* ``end_of_row``: the robot is past the last plant (distance <= 0) or stops. The stop command is
  issued when the stop point (``stop_past_end_m`` past the last plant) is within one command lead
  (``stop_lead_s``, default the measured frame interval) plus half a frame of travel, and then
  held: the state stays ``end_of_row`` (stop) until rows are seen running on with no end for
  ``min_frames`` frames (the robot was put in a new row) or :meth:`EndOfRow.reset`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from edge.config import EndOfRowConfig
from edge.row_ends import FieldEnd

STATES = ("in_row", "approaching_end", "end_of_row")


def _refined(d: float, d_obs: float, n: int) -> float:
    """An estimate moved toward its n-th agreeing sighting (weight 1/n, at least 0.3), m."""
    return d + max(1.0 / n, 0.3) * (d_obs - d)


@dataclass(frozen=True)
class EndOfRowStatus:
    """The end-of-row part of one steering estimate.

    state: 'in_row' | 'approaching_end' | 'end_of_row'. distance_m: to the last plant, m, + = ahead
    (None in ``in_row``). confidence: 0..1. source: 'image' | 'depth' | 'dead_reckoning' | 'none'.
    stop: command a stop now. hold_course: with no rows in view, keep going straight (the end is near).
    reentry: (x, y, heading_rad) robot frame of the next row's entry, or None.
    """

    state: str = "in_row"
    distance_m: float | None = None
    confidence: float = 0.0
    source: str = "none"
    stop: bool = False
    hold_course: bool = False
    reentry: tuple[float, float, float] | None = None
    reason: str = ""


class EndOfRow:
    """The stateful end-of-row tracker (one per camera stream)."""

    def __init__(self, cfg: EndOfRowConfig | None = None) -> None:
        self.cfg = cfg or EndOfRowConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the end (a new stream, or the robot was put in a new row)."""
        self.state = "in_row"
        self._d: float | None = None        # distance to the end, m, + ahead
        self._n = 0                         # agreeing sightings of the hypothesis
        self._against = 0                   # frames contradicting it
        self._conf = 0.0
        self._src = "none"
        self._last_ns: int | None = None
        self._dt: float | None = None       # EMA of the frame interval, s
        self._v = 0.0                       # speed commanded with the last estimate, m/s
        self._w = 0.0                       # yaw rate commanded with it, rad/s
        self._reentry: tuple[float, float, float] | None = None
        self._stopped = False
        self._new_row = 0
        self._c_d: float | None = None      # approaching_end: a challenger estimate from disagreeing sightings, m
        self._c_n = 0                       # its agreeing sightings in a row

    def commanded(self, speed_m_s: float, yaw_rate: float = 0.0) -> None:
        """The command that went out with this frame's estimate (drives the prediction)."""
        self._v = float(speed_m_s) if math.isfinite(speed_m_s) else 0.0
        self._w = float(yaw_rate) if math.isfinite(yaw_rate) else 0.0

    def _tol(self, d: float) -> float:
        return self.cfg.agree_m + 0.05 * abs(d)

    def update(self, seen: FieldEnd | None, rows_seen: int, stamp_ns: int) -> EndOfRowStatus:
        """Advance one frame: ``seen`` is this frame's field end (None: not looked for), ``rows_seen`` rows."""
        cfg = self.cfg
        if not cfg.enabled:
            return EndOfRowStatus()
        dt = 0.0
        if self._last_ns is not None:
            dt = max(0.0, (stamp_ns - self._last_ns) / 1e9)
            if dt > 0:
                self._dt = dt if self._dt is None else 0.8 * self._dt + 0.2 * dt
        self._last_ns = stamp_ns
        moved = self._v * dt
        if self._d is not None:
            self._d -= moved
        if self._c_d is not None:
            self._c_d -= moved
        self._move_reentry(moved, self._w * dt)
        if seen is not None and seen.reentry is not None:
            self._reentry = seen.reentry
        fresh = False
        if self.state == "end_of_row":
            if rows_seen and seen is not None and seen.continues:
                self._new_row += 1
                if self._new_row >= cfg.min_frames:
                    self.reset()
                    self._last_ns = stamp_ns
                    return EndOfRowStatus(reason="rows run on: a new row")
            else:
                self._new_row = 0
            if not self._stopped and self._due():
                self._stopped = True
            return self._status(stop=self._stopped, src="dead_reckoning")
        if seen is not None and seen.seen and seen.distance_m is not None:
            d_obs = float(seen.distance_m)
            if self._d is None:
                self._d, self._n, self._against = d_obs, 1, 0
                self._conf, self._src, fresh = seen.confidence, seen.source, True
            elif abs(d_obs - self._d) <= self._tol(self._d):
                self._n += 1
                self._d = _refined(self._d, d_obs, self._n)
                self._conf = 0.7 * self._conf + 0.3 * seen.confidence
                self._src, self._against, fresh = seen.source, 0, True
                self._c_d, self._c_n = None, 0
            elif self.state == "approaching_end":
                self._challenge(d_obs, seen)
                fresh = self._c_d is None  # the challenger took over this frame
            else:
                self._against += 1
                if self._against >= cfg.min_frames or self.state == "in_row":
                    self._d, self._n, self._against = d_obs, 1, 0
                    self._conf, self._src, fresh = seen.confidence, seen.source, True
                    self.state = "in_row"
        elif seen is not None and seen.continues and self._d is not None and self._d > cfg.blind_max_m:
            # the rows are seen running on: against the end (unless it is already out of view, below the image)
            self._against += 1
            if self._against >= cfg.min_frames or self.state == "in_row":
                self._forget()
                return EndOfRowStatus(reason="rows run on past the end seen: a gap")
        if self._d is None:
            return EndOfRowStatus()
        if self.state == "in_row":
            if self._n >= cfg.min_frames:
                self.state = "approaching_end"
            else:
                if self._d < -cfg.max_gap_m:  # an unconfirmed hypothesis left behind
                    self._forget()
                return EndOfRowStatus()
        # approaching_end: stop in time for the stop point
        if self._due():
            self.state, self._stopped = "end_of_row", True
            return self._status(stop=True, src=self._src if fresh else "dead_reckoning")
        if self._d <= 0:
            self.state = "end_of_row"
        return self._status(stop=False, src=self._src if fresh else "dead_reckoning")

    def _due(self) -> bool:
        """The stop must be commanded now: the stop point is within one command lead plus half a frame."""
        if self._d is None:
            return False
        to_stop = self._d + self.cfg.stop_past_end_m
        frame_dt = self._dt if self._dt is not None else 0.0
        lead = self.cfg.stop_lead_s if self.cfg.stop_lead_s is not None else frame_dt
        return to_stop <= self._v * (lead + 0.5 * frame_dt) or to_stop <= 0

    def _challenge(self, d_obs: float, seen: FieldEnd) -> None:
        """approaching_end, a sighting that disagrees with the estimate: it builds (or restarts) the
        challenger, which replaces the estimate after ``min_frames`` agreeing sightings in a row."""
        if self._c_d is not None and abs(d_obs - self._c_d) <= self._tol(self._c_d):
            self._c_n += 1
            self._c_d = _refined(self._c_d, d_obs, self._c_n)
        else:
            self._c_d, self._c_n = d_obs, 1
        if self._c_n >= self.cfg.min_frames:
            self._d, self._n, self._against = self._c_d, self._c_n, 0
            self._conf, self._src = seen.confidence, seen.source
            self._c_d, self._c_n = None, 0

    def _forget(self) -> None:
        self._d, self._n, self._against = None, 0, 0
        self._conf, self._src = 0.0, "none"
        self._c_d, self._c_n = None, 0
        self.state = "in_row"

    def _move_reentry(self, moved: float, turned: float) -> None:
        """Carry the re-entry point into the new robot frame (moved m forward, turned rad CCW)."""
        if self._reentry is None or (moved == 0 and turned == 0):
            return
        x, y, h = self._reentry
        x -= moved
        c, s = math.cos(-turned), math.sin(-turned)
        self._reentry = (c * x - s * y, s * x + c * y, h - turned)

    def _status(self, stop: bool, src: str) -> EndOfRowStatus:
        d = self._d
        cfg = self.cfg
        hold = d is not None and d <= cfg.blind_max_m and not stop
        if self.state == "end_of_row":
            reason = (f"end of row: stopped {cfg.stop_past_end_m:g} m past the last plant" if stop
                      else "end of row: past the last plant")
        else:
            reason = f"row ends {d:.2f} m ahead"
        return EndOfRowStatus(state=self.state, distance_m=d, confidence=float(min(max(self._conf, 0.0), 1.0)),
                              source=src, stop=stop, hold_course=hold, reentry=self._reentry, reason=reason)
