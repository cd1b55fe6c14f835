"""Dead reckoning from the robot's own commands: latency compensation of the row estimate.

A frame is taken at its stamp; its command reaches the wheels ``horizon`` seconds later (the
pipeline's time plus the actuation delay). Meanwhile the robot keeps moving under the commands it
was sent before, so the row it sees in the frame is no longer where the frame shows it.
:class:`CommandLog` keeps those commands with the time each took effect and integrates the
unicycle motion they imply; :func:`move_line` carries a ground row line (heading, lateral
offset) into the robot frame after such a motion.

Frames: robot frame, x forward, y left, metres; yaw + = counter-clockwise (ROS). A motion
``(dx, dy, dyaw)`` is the robot's pose at the end expressed in its frame at the start. Times are
seconds on the frame-stamp clock.
"""

from __future__ import annotations

import math
from collections import deque

Motion = tuple[float, float, float]
"""(dx m, dy m, dyaw rad): the end pose in the start pose's robot frame."""

IDENTITY: Motion = (0.0, 0.0, 0.0)


def arc(v: float, w: float, dt: float) -> Motion:
    """The unicycle motion at speed ``v`` m/s and yaw rate ``w`` rad/s for ``dt`` s (exact arc)."""
    th = w * dt
    if abs(th) < 1e-9:
        return v * dt, 0.5 * v * dt * th, th
    r = v / w
    return r * math.sin(th), r * (1.0 - math.cos(th)), th


def compose(a: Motion, b: Motion) -> Motion:
    """Motion ``a`` then motion ``b`` (``b`` given in the frame ``a`` ends in)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def move_line(heading_rad: float, lateral_m: float, m: Motion) -> tuple[float, float]:
    """A ground line seen from the robot, after the robot made motion ``m``.

    heading_rad : the line's direction, + = CCW of the robot heading.
    lateral_m : its signed distance from the robot origin, + = to the left (the foot of the
        perpendicular lies along the left normal ``(-sin h, cos h)``).
    Returns (heading_rad, lateral_m) in the robot frame at the end of ``m``.
    """
    dx, dy, dth = m
    lat = lateral_m + math.sin(heading_rad) * dx - math.cos(heading_rad) * dy
    return heading_rad - dth, lat


class CommandLog:
    """The commands sent, each with the time it takes effect (s, stamp clock), newest last.

    Before the first logged command the robot is taken to stand still. ``maxlen`` commands are
    kept (older ones are forgotten: integrate only over recent intervals).
    """

    def __init__(self, maxlen: int = 64) -> None:
        self._cmds: deque[tuple[float, float, float]] = deque(maxlen=maxlen)

    def clear(self) -> None:
        self._cmds.clear()

    def __len__(self) -> int:
        return len(self._cmds)

    def add(self, t_effect_s: float, v: float, w: float) -> None:
        """Log a command (``v`` m/s, ``w`` rad/s) taking effect at ``t_effect_s``. A command
        taking effect before the last one's time replaces the later ones (times stay ordered);
        non-finite values are logged as a stop."""
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        if not math.isfinite(t_effect_s):
            return
        while self._cmds and self._cmds[-1][0] > t_effect_s:
            self._cmds.pop()
        self._cmds.append((float(t_effect_s), float(v), float(w)))

    def motion(self, t0: float, t1: float) -> Motion:
        """The robot's motion from ``t0`` to ``t1`` s under the logged commands (identity if t1 <= t0)."""
        if not (math.isfinite(t0) and math.isfinite(t1)) or t1 <= t0 or not self._cmds:
            return IDENTITY
        m = IDENTITY
        cmds = list(self._cmds)
        for i, (ts, v, w) in enumerate(cmds):
            te = cmds[i + 1][0] if i + 1 < len(cmds) else math.inf
            a, b = max(ts, t0), min(te, t1)
            if b > a:
                m = compose(m, arc(v, w, b - a))
        return m
