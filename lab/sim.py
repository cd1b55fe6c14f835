"""Closed-loop row following in a rendered field: ``edge-sim``.

A robot (unicycle kinematics, constant forward speed) drives a field rendered by
``lab.render``; its camera frame at every capture goes through the same pipeline the daemon
runs (``edge.pipeline.Pipeline(cfg).process``), and the yaw-rate command it returns is applied
only after the time the pipeline actually took (or ``--latency-ms``). Frames are captured at
``--fps``; like the daemon, the loop takes the newest frame once it is free again.

Errors are measured against the row the robot starts on (row 0), in the field frame of
``lab.render``: cross-track error = the robot's lateral distance from that row (+ = robot LEFT of
the row), heading error = the row direction minus the robot yaw (+ = row CCW of the robot). The
robot "leaves its row" when |cross-track| exceeds half the row spacing.

``--oracle`` replaces the model by the ground-truth row mask (rendered centrelines, CRDLD label
style) and runs the rest of the pipeline (rows, steering) unchanged: a check of the mechanics and
the controller, NOT of the model. Summaries say which mode produced them.

All times are simulated (frame stamps are sim time) except the measured pipeline latency.

``--scenario NAME`` picks a field (``lab.scenarios``: beet-young, beet-late, maize, lettuce,
dense-weeds, hard-sun, rough). ``--headland`` ends the crop rows after ``--distance`` (a headland
of bare soil and weeds follows; gaps in the rows are at most ``max_gap_m``, 1.5 m) and drives on
until the robot stops or ``HEADLAND_RUN_M`` past the end; the summary's ``end_of_row`` object
scores the end-of-row state (``edge.end_of_row``) against the last plant of row 0, and the
row-following figures cover the rows only. ``--depth`` gives frames the flat-ground depth of the
(shaken) camera, as an aligned D435i depth stream would.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import cv2
import numpy as np

from edge.camera import d435i_intrinsics
from edge.config import CameraMount, Config, ConfigError, load_config
from edge.inference import ModelError
from edge.process import run_command
from edge.row_ends import find_row_ends
from edge.rows import extract_rows
from edge.source import Frame
from edge.steering import SteeringEstimate, SteeringEstimator
from lab.render import (
    CRDLD_MOUNT,
    CROPS,
    Field,
    FieldParams,
    FieldRenderer,
    Pose,
    RenderError,
    _pose_on_field,
    row_mask,
)
from lab.scenarios import SCENARIOS, Shake, ShakenCamera, ground_depth_mm


class SimError(ValueError):
    """Bad simulation input, worded for the user."""


@dataclass
class SimSettings:
    distance_m: float = 10.0
    speed_m_s: float = 1.0
    fps: float = 30.0
    start_offset_m: float = 0.05      # robot starts this far RIGHT of row 0 (row to its left: + lateral)
    start_heading_deg: float = 3.0    # row 0 starts this far CCW of the robot heading
    latency_ms: float | None = None   # None: the pipeline's measured time
    oracle: bool = False
    seed: int = 0
    width: int = 1280
    height: int = 720
    mount: CameraMount = field(default_factory=lambda: CRDLD_MOUNT)
    substep_s: float = 0.005
    max_stop_s: float = 2.0           # a robot stopped this long ends the run
    render_images: bool = True        # oracle mode only: False skips the (unused) camera image
    headland: bool = False            # the rows end after distance_m; drive on into the headland
    scenario: str = "beet-young"
    rough: bool = False               # camera pitch and roll shaken by the ground (lab.scenarios.Shake)
    depth: bool = False               # frames carry the flat-ground depth


HEADLAND_RUN_M = 6.0
"""--headland: the run ends this far past the end of the rows if the robot has not stopped, m."""


@dataclass
class Step:
    t: float
    s_m: float                 # arc length along row 0 at capture, m
    x: float
    y: float
    yaw: float
    cross_track_m: float       # robot lateral position relative to row 0, + = robot left of it
    heading_err_deg: float     # row direction - yaw, + = row CCW of the robot
    status: str
    yaw_rate: float
    stop: bool
    latency_ms: float
    est_heading_deg: float | None
    est_lateral_m: float | None
    rows_seen: int
    row_end_state: str = "in_row"
    distance_to_row_end_m: float | None = None
    true_distance_m: float | None = None   # --headland: last plant of row 0 minus s, m

    def to_json(self) -> dict:
        r = lambda v, n: None if v is None else round(float(v), n)  # noqa: E731
        return {"t": r(self.t, 4), "s_m": r(self.s_m, 4), "x": r(self.x, 4), "y": r(self.y, 4), "yaw": r(self.yaw, 5),
                "cross_track_cm": r(self.cross_track_m * 100, 2), "heading_deg": r(self.heading_err_deg, 3),
                "status": self.status, "yaw_rate": r(self.yaw_rate, 4), "stop": self.stop,
                "latency_ms": r(self.latency_ms, 2), "est_heading_deg": r(self.est_heading_deg, 3),
                "est_lateral_m": r(self.est_lateral_m, 4), "rows_seen": self.rows_seen,
                "row_end_state": self.row_end_state, "distance_to_row_end_m": r(self.distance_to_row_end_m, 3),
                "true_distance_m": r(self.true_distance_m, 3)}


class _OracleStages:
    """Ground-truth row mask -> the pipeline's own rows and steering stages (no model)."""

    def __init__(self, cfg: Config, renderer: FieldRenderer):
        self.cfg = cfg
        self.renderer = renderer
        self.steering = SteeringEstimator(cfg.steering)

    def process(self, frame: Frame, pose: Pose, age_s: float | None = None) -> tuple[SteeringEstimate, float]:
        t0 = time.perf_counter()
        h, w = frame.bgr.shape[:2]
        mask = row_mask(self.renderer.truth(pose)).astype(np.float32) / 255.0
        wh = min(self.cfg.rows.work_height, h)
        ww = max(1, round(w * wh / h))
        work = cv2.resize(mask, (ww, wh), interpolation=cv2.INTER_AREA)
        rows = [r.scaled(w / ww, h / wh) for r in extract_rows(work, self.cfg.rows, threshold=0.5)]
        e = self.cfg.steering.end_of_row
        ends = None
        if e.enabled and rows and frame.intrinsics is not None:
            ends = find_row_ends(work, rows, (w, h), frame.intrinsics, self.cfg.steering.mount, threshold=0.5,
                                 max_gap_m=e.max_gap_m, max_range_m=e.max_range_m, depth=frame.depth)
        est = self.steering.update(rows, (w, h), frame.intrinsics, frame.stamp_ns, row_ends=ends,
                                   age_s=time.perf_counter() - t0 if age_s is None else age_s)
        return est, (time.perf_counter() - t0) * 1e3


def _stats(values: np.ndarray) -> dict[str, float | None]:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "mean_abs": None, "rms": None, "p95": None, "max": None}
    a = np.abs(v)
    return {"mean": round(float(v.mean()), 3), "mean_abs": round(float(a.mean()), 3),
            "rms": round(float(np.sqrt((v**2).mean())), 3), "p95": round(float(np.percentile(a, 95)), 3),
            "max": round(float(a.max()), 3)}


def _errors(fieldm: Field, pose: Pose) -> tuple[float, float, float]:
    """(s along row 0, cross-track m (+ = robot left of row 0), heading error rad) at ``pose``."""
    s, n = fieldm.to_field(np.array([pose.x]), np.array([pose.y]))
    heading = (float(fieldm.direction(float(s[0]))) - pose.yaw + math.pi) % (2 * math.pi) - math.pi
    return float(s[0]), float(n[0]), heading


def simulate(params: FieldParams, cfg: Config, sim: SimSettings, pipeline=None,
             progress: bool = False) -> dict:
    """Run one closed-loop drive; returns the JSON-able summary (with a per-frame ``trace``)."""
    if sim.distance_m <= 0 or sim.speed_m_s <= 0 or sim.fps <= 0:
        raise SimError("distance, speed and fps must be positive")
    intr = d435i_intrinsics(sim.width, sim.height)
    fieldm = Field(params, seed=sim.seed)
    # Curved fields are parameterised by the angle around the circle's centre in (-pi, pi]: the drive
    # is centred on angle 0 (it starts distance/2 before it), so it may cover up to ~1.8 half circles
    # with 10 m of the field still ahead of the camera at the end.
    s_start = -sim.distance_m / 2 if fieldm.curved else 0.0
    if fieldm.curved and sim.distance_m / 2 + 10.0 > 0.95 * math.pi * abs(params.radius_m):
        raise SimError(f"--distance {sim.distance_m} m is too long for rows of radius {abs(params.radius_m)} m "
                       f"(at most {2 * (0.95 * math.pi * abs(params.radius_m) - 10.0):.0f} m)")
    row_end_s = params.row_end_s
    last_plant_s = None
    if sim.headland:
        row_end_s = s_start + sim.distance_m
        params = params.model_copy(update={"row_end_s": row_end_s})
        fieldm = Field(params, seed=sim.seed)
        p0 = fieldm.plants(0, 0, row_end_s - 5.0, row_end_s)
        if len(p0["x"]):
            ps, _ = fieldm.to_field(p0["x"], p0["y"])
            last_plant_s = float(np.max(ps))
    renderer = FieldRenderer(fieldm, intr, sim.mount)
    shaken = ShakenCamera(fieldm, intr, sim.mount) if sim.rough else None
    shake = Shake(seed=sim.seed)
    model_info = None
    if sim.oracle:
        stages = _OracleStages(cfg, renderer)
    else:
        if pipeline is None:
            from edge.pipeline import Pipeline
            pipeline = Pipeline(cfg)
        info = getattr(pipeline.model, "info", None)
        model_info = None if info is None else {"name": info.name, "sha256": info.sha256, "path": str(info.path)}

    pose = _pose_on_field(params, s_start, sim.start_offset_m, math.radians(sim.start_heading_deg))
    v_cmd, w_cmd = sim.speed_m_s, 0.0
    t, travelled, stopped_for = 0.0, 0.0, 0.0
    dt_frame = 1.0 / sim.fps
    steps: list[Step] = []
    max_abs_xte, left_at, left_t = 0.0, None, None
    spacing = params.row_spacing_m
    render_ms: list[float] = []
    seq = 0
    followed = 0  # frames whose rows followed the last frame's (rows.track)
    max_frames = int((sim.distance_m + HEADLAND_RUN_M) / sim.speed_m_s * sim.fps * 2 + 100)

    def advance(pose: Pose, duration: float, v: float, w: float) -> tuple[Pose, float]:
        nonlocal max_abs_xte, left_at, left_t
        n = max(1, int(math.ceil(duration / sim.substep_s)))
        dt = duration / n
        x, y, yaw = pose
        dist = 0.0
        for _ in range(n):
            x += v * math.cos(yaw + 0.5 * w * dt) * dt
            y += v * math.sin(yaw + 0.5 * w * dt) * dt
            yaw += w * dt
            dist += v * dt
            s_, xte, _ = _errors(fieldm, Pose(x, y, yaw))
            if row_end_s is not None and s_ > row_end_s:
                continue  # the headland: no row to follow
            max_abs_xte = max(max_abs_xte, abs(xte))
            if left_at is None and abs(xte) > spacing / 2:
                left_at = travelled + dist
                left_t = t
        return Pose(x, y, yaw), dist

    limit_m = sim.distance_m + (HEADLAND_RUN_M if sim.headland else 0.0)
    while travelled < limit_m and seq < max_frames:
        s_now, xte, herr = _errors(fieldm, pose)
        t_r = time.perf_counter()
        pitch, roll = shake.at(travelled) if sim.rough else (0.0, 0.0)
        if shaken is not None and not sim.oracle:
            bgr = shaken.render(pose, seq, pitch, roll)
        elif sim.render_images or not sim.oracle:
            bgr = renderer.render(pose, frame=seq).bgr
        else:
            bgr = np.zeros((intr.height, intr.width, 3), np.uint8)
        render_ms.append((time.perf_counter() - t_r) * 1e3)
        depth = ground_depth_mm(intr, sim.mount, pitch, roll) if sim.depth else None
        frame = Frame(seq=seq, stamp_ns=int(round(t * 1e9)), bgr=bgr, depth=depth, intrinsics=intr, name=f"sim#{seq}")
        # the steering is told the frame's age at its command: the fixed latency, else its own time
        age_s = None if sim.latency_ms is None else sim.latency_ms / 1e3
        if sim.oracle:
            est, measured = stages.process(frame, pose, age_s)
        else:
            res = pipeline.process(frame, age_s)
            est, measured = res.steering, float(res.timings_ms["total"])
            followed += res.rows_source == "track"
        latency = measured if sim.latency_ms is None else sim.latency_ms
        steps.append(Step(t=t, s_m=s_now - s_start, x=pose.x, y=pose.y, yaw=pose.yaw, cross_track_m=xte,
                          heading_err_deg=math.degrees(herr), status=est.status, yaw_rate=est.yaw_rate,
                          stop=est.stop, latency_ms=latency,
                          est_heading_deg=None if est.heading_error_rad is None else math.degrees(est.heading_error_rad),
                          est_lateral_m=est.lateral_offset_m, rows_seen=est.rows_seen,
                          row_end_state=est.row_end_state, distance_to_row_end_m=est.distance_to_row_end_m,
                          true_distance_m=None if last_plant_s is None else last_plant_s - s_now))
        if progress and seq % 20 == 0:
            print(f"edge-sim: t={t:6.2f} s  s={s_now:6.2f} m  xte={xte * 100:6.1f} cm  heading={math.degrees(herr):6.2f} deg  "
                  f"{est.status}", file=sys.stderr)
        # the old command holds until the pipeline's answer is out
        lat_s = latency / 1e3
        pose, d = advance(pose, lat_s, v_cmd, w_cmd)
        travelled += d
        v_cmd, w_cmd = (0.0, 0.0) if est.stop else (sim.speed_m_s, float(est.yaw_rate))
        t_free = t + lat_s
        t_next = max(t + dt_frame, math.ceil(t_free / dt_frame - 1e-9) * dt_frame)
        pose, d = advance(pose, t_next - t_free, v_cmd, w_cmd)
        travelled += d
        stopped_for = stopped_for + (t_next - t) if v_cmd == 0 else 0.0
        t = t_next
        seq += 1
        if stopped_for >= sim.max_stop_s:
            break

    in_rows = [s for s in steps if row_end_s is None or s.s_m + s_start <= row_end_s]
    xte = np.array([s.cross_track_m for s in in_rows]) * 100
    hd = np.array([s.heading_err_deg for s in in_rows])
    status_counts: dict[str, int] = {}
    for s in steps:
        status_counts[s.status] = status_counts.get(s.status, 0) + 1
    est_h = np.array([np.nan if s.est_heading_deg is None else s.est_heading_deg - s.heading_err_deg for s in in_rows])
    # the estimate's lateral offset is the row's offset from the robot: + = row left = robot right of it
    est_l = np.array([np.nan if s.est_lateral_m is None else (s.est_lateral_m + s.cross_track_m) * 100 for s in in_rows])
    _, final_n, _ = _errors(fieldm, pose)
    lat = np.array([s.latency_ms for s in steps])
    summary = {
        "mode": "oracle (ground-truth row mask, no model)" if sim.oracle else "model",
        "model": model_info,
        "scenario": sim.scenario, "headland": sim.headland, "rough": sim.rough, "depth": sim.depth,
        "end_of_row": _end_of_row_summary(steps, last_plant_s, s_start, cfg, stopped_for >= sim.max_stop_s, pose, fieldm)
        if sim.headland else None,
        "distance_m": round(travelled, 3), "requested_distance_m": sim.distance_m,
        "radius_m": params.radius_m, "speed_m_s": sim.speed_m_s, "seed": sim.seed, "fps": sim.fps,
        "frames": len(steps), "sim_time_s": round(t, 3),
        "start": {"offset_m": sim.start_offset_m, "heading_deg": sim.start_heading_deg, "s_field_m": s_start},
        "latency_ms": {"source": "measured" if sim.latency_ms is None else "fixed",
                       "mean": round(float(lat.mean()), 2), "p95": round(float(np.percentile(lat, 95)), 2),
                       "max": round(float(lat.max()), 2)},
        "render_ms_mean": round(float(np.mean(render_ms)), 1),
        "cross_track_cm": {**_stats(xte), "max_continuous": round(max_abs_xte * 100, 3)},
        "heading_deg": _stats(hd),
        "estimate_error": {"heading_deg": _stats(est_h), "lateral_cm": _stats(est_l)},
        "left_row": left_at is not None,
        "left_row_at_m": None if left_at is None else round(left_at, 3),
        "left_row_at_s": None if left_t is None else round(left_t, 3),
        "final_row": int(round(final_n / spacing)),
        "stopped": stopped_for >= sim.max_stop_s,
        "no_rows_frames": status_counts.get("no_rows", 0),
        "no_rows_at_m": [round(s.s_m, 3) for s in steps if s.status == "no_rows"],
        "status_counts": status_counts,
        "rows_followed_share": None if sim.oracle else followed / max(1, len(steps)),
        "field": params.model_dump(mode="json"),
        "mount": sim.mount.model_dump(mode="json"),
        "intrinsics": {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy, "cx": intr.cx, "cy": intr.cy},
        "controller": cfg.steering.model_dump(mode="json", exclude={"mount"}),
        "trace": [s.to_json() for s in steps],
    }
    return summary


def _end_of_row_summary(steps: list[Step], last_plant_s: float | None, s_start: float, cfg: Config,
                        stopped: bool, pose: Pose, fieldm: Field) -> dict:
    """Scores of the end-of-row state against the last plant of row 0 (field arc length ``last_plant_s``).

    detected: the end_of_row state was raised at or after the last plant minus 0.5 m;
    first_detected_m_before_end: true distance at the first frame of the approaching_end run that led
    there; stop_error_m: where the robot stopped minus last plant + stop_past_end_m (null if it never
    stopped); false_alarms: end_of_row states raised more than 0.5 m before the end (after a reset);
    distance_estimate_error_m: median |estimated - true distance| over frames 2-5 m before the end.
    """
    if last_plant_s is None:
        return {"detected": False, "reason": "no plant on row 0 before the end"}
    target = last_plant_s + cfg.steering.end_of_row.stop_past_end_m
    false_alarms, detected, first = 0, False, None
    prev = "in_row"
    run_start: float | None = None
    for s in steps:
        d_true = s.true_distance_m
        if s.row_end_state != "in_row" and prev == "in_row":
            run_start = d_true
        if s.row_end_state == "end_of_row" and prev != "end_of_row":
            if d_true is not None and d_true > 0.5:
                false_alarms += 1
            elif not detected:
                detected, first = True, run_start
        if s.row_end_state == "in_row":
            run_start = None
        prev = s.row_end_state
    errs = [abs(s.distance_to_row_end_m - s.true_distance_m) for s in steps
            if s.true_distance_m is not None and 2.0 <= s.true_distance_m <= 5.0 and s.distance_to_row_end_m is not None]
    sf, _, _ = _errors(fieldm, pose)
    approach = sum(1 for s in steps if s.true_distance_m is not None and 2.0 <= s.true_distance_m <= 5.0)
    return {
        "detected": detected,
        "first_detected_m_before_end": None if first is None else round(first, 3),
        "stop_error_m": round(sf - target, 3) if stopped else None,
        "stopped": stopped,
        "false_alarms": false_alarms,
        "distance_estimate_error_m": round(float(np.median(errs)), 3) if errs else None,
        "distance_estimate_frames": f"{len(errs)} of {approach}",
        "last_plant_s_m": round(last_plant_s - s_start, 3),
        "stop_target_m": round(target - s_start, 3),
        "stop_past_end_m": cfg.steering.end_of_row.stop_past_end_m,
    }


def plot(summary: dict, path: Path) -> None:
    """Path over the field (field frame) and the errors over distance, as a PNG."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise SimError("--plot needs matplotlib (pip install matplotlib)") from None
    tr = summary["trace"]
    s = np.array([p["s_m"] for p in tr])
    xte = np.array([p["cross_track_cm"] for p in tr])
    hd = np.array([p["heading_deg"] for p in tr])
    no_rows = np.array([p["status"] == "no_rows" for p in tr])
    sp = summary["field"]["row_spacing_m"] * 100
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
    params = FieldParams.model_validate(summary["field"])
    f = Field(params, seed=summary["seed"])
    s0 = float(summary["start"].get("s_field_m", 0.0))   # trace s is measured from the start
    lo, hi = float(min(s.min(), 0)) - 0.5, float(s.max()) + 0.5
    plants = f.plants(-1, 1, lo + s0, hi + s0)
    ps, pn = f.to_field(plants["x"], plants["y"])
    ps = ps - s0
    ax[0].scatter(ps, pn * 100, s=6, c="tab:green", label="plants (rows -1, 0, 1)")
    for k in (-1, 0, 1):
        ax[0].axhline(k * sp, color="tab:green", lw=0.6, alpha=0.5)
    ax[0].axhline(sp / 2, color="tab:red", ls=":", lw=0.8)
    ax[0].axhline(-sp / 2, color="tab:red", ls=":", lw=0.8, label="half spacing (left row)")
    ax[0].plot(s, xte, color="k", lw=1.5, label="robot")
    ax[0].set_ylabel("lateral, cm (+ left)")
    ax[0].legend(loc="upper right", fontsize=8)
    title = (f"edge-sim [{summary['mode']}] R={summary['radius_m']} m, v={summary['speed_m_s']} m/s, seed {summary['seed']}: "
             f"xte p95 {summary['cross_track_cm']['p95']} cm, heading rms {summary['heading_deg']['rms']} deg, "
             f"left_row={summary['left_row']}")
    ax[0].set_title(title, fontsize=9)
    ax[1].plot(s, xte, color="tab:blue")
    ax[1].set_ylabel("cross-track, cm")
    ax[1].axhline(0, color="grey", lw=0.5)
    ax[2].plot(s, hd, color="tab:orange")
    ax[2].set_ylabel("heading error, deg")
    ax[2].axhline(0, color="grey", lw=0.5)
    for a in ax[1:]:
        if no_rows.any():
            a.scatter(s[no_rows], np.zeros(no_rows.sum()), marker="x", color="tab:red", label="no_rows")
    ax[2].set_xlabel("distance along the row, m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("--distance", type=float, default=10.0, help="metres to drive")
    ap.add_argument("--radius", type=float, default=0.0, help="row radius, m (0 = straight; + turns left, - right)")
    ap.add_argument("--speed", type=float, default=1.0, help="forward speed, m/s")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, required=True, help="summary output (JSON)")
    ap.add_argument("--plot", type=Path, help="PNG of the path and the errors")
    ap.add_argument("--oracle", action="store_true", help="ground-truth row mask instead of the model (mechanics check)")
    ap.add_argument("--config", type=Path, help="service config TOML (model, tiling, rows, steering)")
    ap.add_argument("--model", type=Path, help="ONNX model (overrides the config)")
    ap.add_argument("--fps", type=float, default=30.0, help="camera frame rate")
    ap.add_argument("--latency-ms", type=float, help="fixed command latency instead of the measured pipeline time")
    ap.add_argument("--start-offset", type=float, default=0.05, help="start this far right of the row, m")
    ap.add_argument("--start-heading", type=float, default=3.0, help="start with the row this far CCW, deg")
    ap.add_argument("--scenario", default="beet-young", choices=sorted(SCENARIOS), help="field (lab.scenarios)")
    ap.add_argument("--headland", action="store_true", help="the rows end after --distance; a headland follows")
    ap.add_argument("--depth", action="store_true", help="frames carry aligned (flat-ground) depth")
    ap.add_argument("--spacing", type=float, help="row spacing, m (scenario default; beet 0.5)")
    ap.add_argument("--crop", choices=list(CROPS), help="crop (scenario default)")
    ap.add_argument("--plant-scale", type=float, help="plant size multiplier (scenario default; 1)")
    ap.add_argument("--weeds", type=float, help="weeds per m2 (scenario default; 0.5)")
    ap.add_argument("--gaps", type=float, help="chance of a long gap per 3 m of row (default 0.06)")
    ap.add_argument("--shadows", type=int, help="shadow patches per 10 m (scenario default; 0)")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--mount-height", type=float, default=CRDLD_MOUNT.height_m, help="camera height, m")
    ap.add_argument("--mount-pitch", type=float, default=CRDLD_MOUNT.pitch_deg, help="camera pitch below the horizon, deg")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    try:
        mount = CameraMount(height_m=args.mount_height, pitch_deg=args.mount_pitch)
        if not 0 < args.speed <= 2.0:
            raise SimError(f"--speed {args.speed:g}: expected 0 < speed <= 2 m/s")
        fp = dict(SCENARIOS[args.scenario])
        given = {"row_spacing_m": args.spacing, "crop": args.crop, "plant_scale": args.plant_scale,
                 "weeds_per_m2": args.weeds, "gap_prob": args.gaps, "shadows": args.shadows}
        fp.update({k: v for k, v in given.items() if v is not None})
        if args.headland:  # gaps up to max_gap_m: a longer one is by definition an end
            fp.setdefault("gap_length_m", (0.5, 1.5))
        params = FieldParams(radius_m=args.radius, **fp)
        over: dict = {"steering": {"speed_m_s": args.speed, "mount": mount.model_dump()}}
        if args.model is not None:
            over["model"] = {"path": str(args.model)}
        cfg = load_config(args.config, overrides=over)
        sim = SimSettings(distance_m=args.distance, speed_m_s=args.speed, fps=args.fps, start_offset_m=args.start_offset,
                          start_heading_deg=args.start_heading, latency_ms=args.latency_ms, oracle=args.oracle,
                          seed=args.seed, width=args.width, height=args.height, mount=mount,
                          headland=args.headland, scenario=args.scenario, rough=args.scenario == "rough",
                          depth=args.depth)
        summary = simulate(params, cfg, sim, progress=not args.quiet)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=1))
        if args.plot is not None:
            plot(summary, args.plot)
    except (SimError, RenderError, ConfigError, ModelError, ValueError, OSError) as e:
        print(f"edge-sim: {e}", file=sys.stderr)
        return 2
    c, h = summary["cross_track_cm"], summary["heading_deg"]
    print(f"edge-sim [{summary['mode']}]: {summary['distance_m']} m in {summary['frames']} frames; cross-track "
          f"p95 {c['p95']} cm rms {c['rms']} cm; heading rms {h['rms']} deg p95 {h['p95']} deg; "
          f"left_row={summary['left_row']}; no_rows frames {summary['no_rows_frames']}; "
          f"latency mean {summary['latency_ms']['mean']} ms ({summary['latency_ms']['source']})")
    if summary["end_of_row"] is not None:
        print(f"edge-sim end_of_row: {json.dumps(summary['end_of_row'])}")
    return 0


def cli() -> NoReturn:
    """``edge-sim``: :func:`main`, leaving through :func:`edge.process.run_command` (a thread still
    inside OpenCV at exit cannot abort the process; Ctrl-C is one line and status 130)."""
    run_command(main, "edge-sim")


if __name__ == "__main__":
    cli()

