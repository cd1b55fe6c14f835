"""Service configuration: one pydantic model, read from TOML with environment overrides.

Every section is a strict pydantic model (``extra="forbid"``): an unknown key or a bad
value is reported with its dotted field name, never silently ignored.

Environment overrides use ``CROPROW__SECTION__FIELD=value`` (double underscores separate
levels; values are parsed as TOML scalars when possible, e.g. ``CROPROW__ZENOH__MODE=client``
or ``CROPROW__STEERING__MAX_YAW_RATE=0.5``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Literal

import tomllib
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from edge.types import CameraMount

ENV_PREFIX = "CROPROW__"
DEFAULT_MODEL = Path(__file__).parent / "models" / "croprow_unet_int8.onnx"


MAX_SPEED_M_S = 3.0
"""Largest forward speed the service will ever command, m/s (field robots follow rows at
0.5-2 m/s); ``edge.messages.bounded_command`` enforces it on every published command."""
MAX_YAW_RATE = 3.0
"""Largest yaw rate the service will ever command, rad/s (and the cap on ``steering.max_yaw_rate``)."""
MAX_GAIN = 50.0
"""Largest controller gain accepted (any unit): beyond it a gain is a typo, not a tuning."""


class _Strict(BaseModel):
    # NaN and +-inf are never valid settings: every float field is finite
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


class SourceConfig(_Strict):
    """Where frames come from."""

    kind: Literal["realsense", "replay"] = "replay"
    path: Path | None = Field(None, description="replay: image folder, video file or .db3 recording")
    width: int = Field(1280, gt=0, description="realsense colour width, px (1280 or 848)")
    height: int = Field(720, gt=0, description="realsense colour height, px (720 or 480)")
    fps: int = Field(30, gt=0, le=90, description="realsense colour rate, frames/s")
    serial: str | None = Field(None, description="realsense serial number; None = first device")
    rate_hz: float | None = Field(None, gt=0, description="replay rate; None = recorded rate (as fast as possible for images)")
    loop: bool = Field(False, description="replay: start again at the end")
    timeout_ms: int = Field(1000, gt=0, description="frame wait before the camera counts as stalled")
    reconnect_backoff_s: tuple[float, float] = Field((0.5, 8.0), description="first and largest reconnect delay, s")
    enable_depth: bool = False
    realtime: bool = Field(True, description="replay video/.db3 at the recorded rate when rate_hz is None; false = as fast as read")
    stall_restart_after: int = Field(3, ge=1, description="realsense: timeouts in a row before the pipeline is restarted")
    auto_exposure_priority: bool = Field(False, description="realsense colour sensor: let auto exposure lower the frame rate to expose longer in low light (librealsense's default is on); off keeps the camera at fps, exposure capped at the frame time")
    exposure_roi: tuple[float, float, float, float] | None = Field((0.0, 0.4, 1.0, 1.0), description="realsense colour sensor: the region auto exposure meters, (x0, y0, x1, y1) as shares of the frame (x right, y down); default the lower 60 %, the ground near the robot, so that a bright sky does not darken the crop; [0, 0, 1, 1] = the whole frame; None (not settable in TOML) = left as the camera has it")
    reduced_decode: bool = Field(True, description="image replays: decode a JPEG at 1/2, 1/4 or 1/8 size (in the DCT) when that still covers the model's tile plan; frame px are then the decoded image's px; off while recording (a recording keeps the frames as they were)")

    @field_validator("exposure_roi")
    @classmethod
    def _roi_inside(cls, v: tuple[float, float, float, float] | None) -> tuple[float, float, float, float] | None:
        if v is not None:
            x0, y0, x1, y1 = v
            if not (0.0 <= x0 < x1 <= 1.0 and 0.0 <= y0 < y1 <= 1.0):
                raise ValueError(f"need 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1, got {list(v)}")
        return v

    @field_validator("reconnect_backoff_s")
    @classmethod
    def _backoff_bounds(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0 < v[0] <= v[1]:
            raise ValueError(f"need 0 < first <= largest reconnect delay, got {v}")
        return v


class ModelConfig(_Strict):
    """The onnxruntime session."""

    path: Path = DEFAULT_MODEL
    threads: int = Field(2, ge=1, le=64, description="intra-op threads")
    allow_spinning: bool = Field(False, description="let idle onnxruntime threads spin (burns CPU on shared cores)")
    graph_optimization: Literal["disable", "basic", "extended", "all"] = "all"
    providers: list[str] = Field(["CPUExecutionProvider"], min_length=1, description="onnxruntime execution providers, in order of preference (e.g. [\"CUDAExecutionProvider\", \"CPUExecutionProvider\"]); each must be in the installed onnxruntime build, see docs/speed.md")
    thread_affinity: str | None = Field(None, description="onnxruntime session.intra_op_thread_affinities, e.g. \"2\" pins the second intra-op thread to CPU 2 (1-based; one entry per thread after the first, ';'-separated); None = not pinned")
    optimized_cache: Path | None = Field(None, description="writable folder for the graph-optimised model (onnxruntime optimized_model_filepath): written on the first start, loaded without re-optimising on later ones; None = optimise at every start")
    threshold: float | None = Field(None, gt=0, lt=1, description="mask threshold; None = the model card's value")


class TilingConfig(_Strict):
    """Frame -> square tiles -> stitched mask."""

    mode: Literal["tiles", "squash"] = Field("tiles", description="tiles: overlapping squares; squash: whole frame resized")
    tile_size: int = Field(512, ge=64, description="tile side, px, after scaling the frame to this height")
    min_overlap: int = Field(64, ge=0, validate_default=True, description="least overlap between neighbouring tiles, px (tile scale)")
    feather: int = Field(48, ge=0, description="width of the linear blend ramp at tile seams, px (tile scale)")

    @field_validator("min_overlap")
    @classmethod
    def _overlap_below_tile(cls, v: int, info: ValidationInfo) -> int:
        tile = info.data.get("tile_size")
        if tile is not None and v >= tile:
            raise ValueError(f"must be smaller than tiling.tile_size ({tile} px)")
        return v


class RowsConfig(_Strict):
    """Mask -> rows (see edge.rows for the meaning of each threshold)."""

    work_height: int = Field(256, ge=64, description="mask height rows are extracted at, px")
    threshold_share: float = Field(0.8, gt=0, le=1, description="the pipeline finds rows in the mask above this share of the model threshold (the faint flanks of a row help place it); rows must still reach the threshold itself along min_strong_support of their length")
    min_length_frac: float = Field(0.25, gt=0, le=1, description="least covered length of a row as a share of the image height")
    allow_curves: bool = True
    min_support: float = Field(0.25, ge=0, le=1, description="least share of a row's visible length with mask support")
    centres: Literal["runs", "skeleton"] = Field("runs", description="centre points: probability-weighted centre of each mask run along an image row (runs), or the paper's skeleton")
    low_threshold_ratio: float = Field(0.6, gt=0, le=1, description="hysteresis: probability blobs above this share of the threshold count when they touch a pixel above it (1 = off)")
    max_run_frac: float = Field(0.2, gt=0, le=1, description="runs: mask runs along an image row wider than this share of the height give no centre point (merged rows, bands)")
    hough_votes_frac: float = Field(0.06, gt=0, le=1, description="Hough accumulator threshold, share of the working height")
    hough_scale: float = Field(1.0, ge=0.25, le=1, description="runs: the Hough votes are cast on the centre points scaled by this (rho cells of 1 / hough_scale working px, a smaller accumulator; the points and the vote threshold are the same); the fits use the points at full size")
    hough_dir_tol_deg: float = Field(10.0, gt=0, le=90, description="runs: a centre point votes only for lines within this angle of its local direction, degrees")
    max_candidates: int = Field(60, ge=1, description="strongest Hough lines kept for clustering")
    max_angle_deg: float = Field(80.0, gt=0, le=90, description="rows further than this from vertical are ignored, degrees")
    clustering: Literal["leaders", "dbscan"] = Field("leaders", description="candidate lines -> row seeds: leader clustering (strongest first, no chaining) or the paper's DBSCAN (single linkage)")
    cluster_angle_deg: float = Field(4.0, gt=0, description="clustering: candidate lines closer than this in angle may be one row, degrees")
    cluster_gap_frac: float = Field(0.03, gt=0, description="... and closer than this share of the width where both are seen")
    assign_tol_frac: float = Field(0.02, gt=0, description="candidate support and duplicate rows: centre points / rows within this share of the height")
    refine_tol_frac: float = Field(0.08, gt=0, description="first refit round: centre points within this share of the height of a seed line are its row (the band narrows to fit_tol_frac)")
    fit_tol_frac: float = Field(0.05, gt=0, description="last refit round: only centre points this close (share of the height) shape a row")
    refine_iterations: int = Field(3, ge=1, le=10, description="assign centre points -> refit rounds (straight; curves get as many less one, at least 2)")
    dir_tol_deg: float = Field(20.0, gt=0, le=90, description="runs: centre points whose local direction differs more from a row's do not shape it, degrees (90 = off)")
    absorb_share: float = Field(0.8, gt=0, le=1, description="in a refit round a row with this share of its centre points in a stronger row's band, that one line or curve fits as well, joins it (1 = off)")
    curve_gain: float = Field(0.5, gt=0, le=1, description="a quadratic replaces the line when its residual is below this share of the line's")
    curve_min_dev_frac: float = Field(0.02, gt=0, description="... and it departs from the line by more than this share of the height")
    curve_max_dev_frac: float = Field(0.12, gt=0, description="... and by no more than this share of the height (stronger bends are clutter)")
    curve_snr: float = Field(3.0, ge=0, description="... and by more than this many times the RMS scatter of its points around the curve")
    cover_tol_frac: float = Field(0.004, gt=0, description="a 1 px step along a row is covered when mask lies within this share of the height (at least 1 px)")
    claim_tol_frac: float = Field(0.02, gt=0, description="a kept row claims the mask within this share of the height of it")
    min_own_share: float = Field(0.5, ge=0, le=1, description="a row needs this share of its covered length outside the claims of stronger rows (duplicates, bridges)")
    no_cross_top_frac: float = Field(0.35, ge=0, le=1, description="rows may not cross below this share of the height (1 = allow)")
    vanishing_point: bool = Field(True, description="straight rows: fit their common vanishing point and search the fan of lines through it for rows (off = the fitted rows as they are)")
    vp_tol_frac: float = Field(0.05, gt=0, description="vanishing point: a row passing within this share of the height of it is an inlier")
    vp_min_inlier_share: float = Field(0.4, gt=0, le=1, description="... the inliers must hold this share of the rows' support, and be at least 3")
    vp_max_curved_share: float = Field(0.3, ge=0, le=1, description="... and curved rows may hold at most this share of the support (a curved field keeps its fitted rows)")
    vp_max_y_frac: float = Field(0.3, le=1, description="... and it must lie above this share of the height (rows converge ahead)")
    vp_min_y_frac: float = Field(-3.0, lt=0, description="... and below this (further up, the rows are nearly parallel: the fan is not used)")
    fan_top_frac: float = Field(0.3, ge=0, lt=1, description="fan: lines are scored from this share of the height down to the bottom")
    fan_min_score: float = Field(0.3, gt=0, le=2, description="fan: a row's mean mask strength along the line, as a share of the threshold")
    fan_step_px: float = Field(2.0, ge=1, le=8, description="fan: lines are sampled every this many working px of height (2 = every other image row; 4 measured the same accuracy and 0.5 ms cheaper but moves single fan peaks, and in the closed loop it exposed an end-of-row defect since fixed: docs/speed.md)")
    fan_min_sep_frac: float = Field(0.05, gt=0, lt=1, description="fan: rows at least this share of the width apart at three quarters of the height")
    row_prior: bool = Field(True, description="straight rows: apply the regular-spacing prior (edge.rows.prior): drop a weak row halfway between two rows one spacing apart, fill a missed row where the mask shows one at a regular position, centre rows on wide mask bands")
    prior_mid_tol: float = Field(0.2, gt=0, lt=0.5, description="prior: a row within this share of its neighbours' gap of their midpoint lies halfway between them")
    prior_off_tol: float = Field(0.3, gt=0, lt=0.5, description="prior: a row between two rows two spacings apart lies off the regular position halfway between them when more than this share of the spacing from it")
    prior_drop_ratio: float = Field(0.7, gt=0, le=1, description="prior: a row halfway between two rows one spacing apart, or off the regular position between two rows two spacings apart, is dropped when its mean mask strength is below this share of the weaker neighbour's")
    prior_gap_tol: float = Field(0.25, gt=0, lt=0.5, description="prior: a gap is k local spacings (the neighbouring gaps) when within this share of a spacing of k x it")
    prior_fill_search: float = Field(0.15, gt=0, lt=0.5, description="prior: a missed row is searched this share of the spacing either side of its regular position")
    prior_band_frac: float = Field(0.35, gt=0, le=1, description="prior: a row moves to the centre of its mask band when the band (above half its peak strength) is wider than this share of the spacing")
    prior_crest: float = Field(0.8, gt=0, le=1, description="prior: ... and only when the mask along the row is below this share of the band's peak (1 = also rows on a flat band's crest)")
    min_strong_support: float = Field(0.1, ge=0, le=1, description="evidence: a row needs the mask at or above the model threshold itself (not only its threshold_share) along this share of its visible length (0 = off)")
    track: bool = Field(True, description="follow the previous frame's rows into the next frame of the same stream (edge.rows.track) and run the full search only when this frame's mask does not confirm every one of them, or every track_redetect_every frames (off = the full search on every frame)")
    track_redetect_every: int = Field(4, ge=1, le=30, description="track: the full search runs at least on every this-many-th frame (it finds rows coming into view; 1 = every frame)")
    track_max_gap_s: float = Field(0.25, gt=0, le=2, description="track: a frame further than this after the last one (camera stamps), or not a later frame of the stream, starts with the full search, s (frames the loop dropped in between do not matter)")
    track_max_rows: int = Field(16, ge=1, description="track: more rows than this are not followed")
    track_step_px: float = Field(2.0, ge=1, le=8, description="track: rows are sampled every this many working px of height")
    track_search_frac: float = Field(0.08, gt=0, le=0.5, description="track: a row is looked for this share of the height either side of where it was (and at most half-way to its neighbour)")
    track_min_support: float = Field(0.6, ge=0, le=1, description="track: every followed row keeps mask support along at least this share of its support in the last frame (and min_support of its visible length)")
    track_max_shift_frac: float = Field(0.25, gt=0, le=1, description="track: a row that moved by more than this share of the local row spacing (mean over its visible length) is not followed")
    track_band_frac: float = Field(0.3, gt=0, le=0.5, description="track: mask farther than this share of the local spacing from every row is untracked")
    track_max_untracked: float = Field(0.15, ge=0, le=1, description="track: untracked mask between the outermost rows on more than this share of the image rows (a row the set skips, another field, weeds) runs the full search; rows coming into view beside them wait for the next full search")


class QualityConfig(_Strict):
    """Image-quality gate before the mask is trusted (see edge.evidence); grey levels 0..255."""

    enabled: bool = True
    min_contrast: float = Field(4.0, ge=0, le=128, description="grey-level standard deviation below which the frame is featureless -> no_rows")
    dark_level: int = Field(16, ge=0, le=255, description="grey level below which a pixel counts as black")
    dark_degraded_share: float = Field(0.5, gt=0, le=1, description="more black pixels than this share -> under-exposed, degraded")
    dark_no_rows_share: float = Field(0.9, gt=0, le=1, description="more black pixels than this share -> under-exposed, no_rows")
    bright_level: int = Field(250, ge=0, le=255, description="grey level above which a pixel counts as saturated")
    bright_degraded_share: float = Field(0.3, gt=0, le=1, description="more saturated pixels than this share -> over-exposed, degraded")
    bright_no_rows_share: float = Field(0.75, gt=0, le=1, description="more saturated pixels than this share -> over-exposed, no_rows")
    min_detail: float = Field(0.5, ge=0, description="sharpness (Laplacian std / grey-level std) below which the frame has no usable detail (fog, sky, blurred beyond use) -> no_rows")
    min_sharpness: float = Field(1.0, ge=0, description="sharpness below which the frame is blurred -> degraded (CRDLD and rendered frames: 1.46 and up)")


class EndOfRowConfig(_Strict):
    """End of the row and the headland (``[steering.end_of_row]``; see docs/end-of-row.md)."""

    enabled: bool = Field(True, description="look for the end of the rows; False: never leave in_row (the old behaviour)")
    stop_past_end_m: float = Field(0.3, ge=0, le=5, description="stop this far past the last plant of the tracked row, m (robot origin, the point under the camera)")
    max_gap_m: float = Field(1.5, gt=0, le=5, description="an empty stretch of row shorter than this is a gap, never the end, m")
    min_frames: int = Field(5, ge=1, le=100, description="consecutive consistent sightings of the end before approaching_end")
    agree_m: float = Field(0.35, gt=0, description="a sighting agrees with the end predicted from the last one (moved by the commanded speed x time) within this + 5 % of the distance, m")
    max_range_m: float = Field(9.0, gt=1, le=30, description="row ends farther ahead than this are not trusted, m")
    min_confidence: float = Field(0.2, ge=0, le=1, description="row ends below this confidence are ignored")
    blind_max_m: float = Field(2.5, ge=0, le=10, description="once the end is confirmed and nearer than this, rows may vanish from view: the robot holds its course to the stop point instead of the no-rows stop, m")
    hold_course_m: float = Field(1.5, ge=0, le=10, description="once the end is confirmed and nearer than this (or passed), the yaw rate is held at the median command of the 2 s before it instead of following the rows: near their end the rows are too short for a heading and the model draws them on into the headland, m (0: off)")
    stop_lead_s: float | None = Field(None, ge=0, le=2, description="command latency the stop is issued ahead of, s (None: one frame interval, measured)")
    reentry_side: Literal["left", "right"] = Field("left", description="the side of the next row to enter, published as the re-entry point")
    plant_evidence: bool = Field(True, description="a row's plants must also be green in the image (excess green), not only in the row mask: the model draws rows on into the headland")


class SteeringConfig(_Strict):
    """Rows -> heading error, lateral offset, yaw-rate command (see edge.steering)."""

    track: Literal["centre_row", "centre_lane"] = "centre_row"
    k_heading: float = Field(1.2, ge=0, le=MAX_GAIN, description="yaw-rate gain on heading error, 1/s")
    k_lateral: float = Field(1.5, ge=0, le=MAX_GAIN, description="yaw-rate gain on lateral offset, rad/(m s)")
    k_lateral_image: float = Field(0.5, ge=0, le=MAX_GAIN, description="no ground model: yaw-rate gain on the lateral offset as a share of half the image width, rad/s")
    speed_m_s: float = Field(1.0, gt=0, le=MAX_SPEED_M_S, description=f"forward speed commanded while tracking, m/s (at most {MAX_SPEED_M_S:g})")
    max_yaw_rate: float = Field(0.6, gt=0, le=MAX_YAW_RATE, description=f"yaw-rate command limit, rad/s (at most {MAX_YAW_RATE:g})")
    smoothing: float = Field(0.5, ge=0, lt=1, description="exponential smoothing weight on the previous estimate")
    min_confidence: float = Field(0.35, ge=0, le=1, description="below this the status is degraded")
    stop_after_s: float = Field(0.5, ge=0, le=10, description="no rows for this long -> stop command")
    reset_jump_frac: float = Field(0.15, gt=0, le=1, description="target jump (share of image width) that resets the smoothing")
    follow_own_row: bool = Field(True, description="centre_row: keep the row being followed; when it goes unseen, infer it from a neighbour at the measured row spacing")
    row_match_frac: float = Field(0.3, gt=0, lt=0.5, description="own-row tracking: a row within this share of the row spacing of the expected position is that row")
    infer_max_s: float = Field(3.0, ge=0, description="own-row tracking: the longest the own row is inferred from neighbours before the nearest row is taken again, s")
    max_own_offset_frac: float = Field(0.6, ge=0.5, description="own-row tracking: an own row farther than this share of the row spacing from the robot is let go (the robot is nearer another row)")
    gain_ref_speed_m_s: float = Field(1.0, ge=0, le=MAX_SPEED_M_S, description="ground model: > 0 scales k_heading and k_lateral by speed_m_s / this speed (the gains are then those at this speed; the path then converges over the same distance at any speed, as pure pursuit does); 0: the gains as given")
    latency_compensation: bool = Field(True, description="ground model: carry the row estimate forward by the robot's own commands over the time from frame capture to the command taking effect (the frame's age plus actuation_delay_s), and carry the smoothed estimate across frames the same way (edge.motion)")
    actuation_delay_s: float = Field(0.0, ge=0, le=0.5, description="latency compensation: time from the command going out to the wheels acting on it, s (added to the frame's age)")
    max_horizon_s: float = Field(0.5, ge=0, le=2.0, description="latency compensation: the longest the estimate is carried forward, s (a longer age is clipped to it)")
    mount: CameraMount = CameraMount()
    end_of_row: EndOfRowConfig = EndOfRowConfig()


class ZenohTlsConfig(_Strict):
    """TLS on ``tls/`` endpoints (Zenoh ``transport/link/tls``); PEM files."""

    root_ca_certificate: Path | None = Field(None, description="CA certificate that signs the other side's certificate")
    certificate: Path | None = Field(None, description="this node's certificate (served on listen; presented on connect with mutual TLS)")
    private_key: Path | None = Field(None, description="this node's private key (a root-only file or a systemd credential)")
    mutual: bool = Field(False, description="mutual TLS: both sides present a certificate signed by root_ca_certificate")
    verify_name_on_connect: bool = Field(True, description="check the server certificate's name against the endpoint's host")


class ZenohAuthConfig(_Strict):
    """User/password authentication of Zenoh links (Zenoh ``transport/auth/usrpwd``)."""

    user: str | None = Field(None, min_length=1, description="the name this node authenticates as")
    password_file: Path | None = Field(None, description="file holding this node's password (one line); never readable by others. "
                                       "$CREDENTIALS_DIRECTORY is expanded (systemd LoadCredential=)")
    dictionary_file: Path | None = Field(None, description="listening side: 'user:password' lines of the nodes allowed to connect")


class ZenohConfig(_Strict):
    """Zenoh session and key expressions."""

    mode: Literal["peer", "client"] = "peer"
    connect: list[str] = Field(default_factory=list, description="endpoints to connect to, e.g. tcp/192.168.1.10:7447")
    listen: list[str] = Field(default_factory=list, description="endpoints to listen on, e.g. tcp/127.0.0.1:7447 (bind a named interface, never 0.0.0.0 on an open network)")
    multicast_scouting: bool = False
    prefix: str = Field("croprow/{robot}", description="key prefix; {robot} is replaced by daemon.robot")
    cmd_vel_key: str = Field("cmd_vel", description="TwistStamped (CDR) key; what zenoh-bridge-ros2dds maps /cmd_vel to")
    publish_cmd_vel: bool = True
    publish_rows: bool = Field(True, description="publish <prefix>/rows (row polylines)")
    retry_ms: tuple[int, int] = Field((500, 4000), description="zenoh connect retry: first and largest period, ms")
    reopen_backoff_s: tuple[float, float] = Field((0.5, 5.0), description="session open retry (e.g. client with no router): first and largest delay, s")
    tls: ZenohTlsConfig = ZenohTlsConfig()
    auth: ZenohAuthConfig = ZenohAuthConfig()
    access_control_file: Path | None = Field(None, description="JSON5 file holding a Zenoh 'access_control' object, enforced by this node (peer topology; with a router, put it on the router)")
    health_max_hz: float = Field(20.0, gt=0, le=1000, description="health queries answered per second at most (a burst beyond it is refused, so queries cannot starve the loop)")
    options: dict[str, Any] = Field(default_factory=dict, description="extra zenoh config entries, key path -> JSON value (e.g. 'transport/unicast/lowlatency')")

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, v: list[str]) -> list[str]:
        for e in v:
            if not re.fullmatch(r"[a-z0-9\-]+/\S+", e):
                raise ValueError(f"endpoint {e!r} is not <protocol>/<address>, e.g. tcp/192.168.1.10:7447")
            proto, _, addr = e.partition("/")
            if proto in ("tcp", "udp", "tls", "quic", "ws"):
                port = addr.split("#")[0].rpartition(":")[2]
                if not port.isdigit() or not 0 <= int(port) <= 65535:
                    raise ValueError(f"endpoint {e!r}: port {port!r} is not a number 0-65535")
        return v

    @field_validator("cmd_vel_key")
    @classmethod
    def _cmd_vel_key(cls, v: str) -> str:
        _check_key(v)
        return v

    @field_validator("access_control_file")
    @classmethod
    def _acl_file(cls, v: Path | None) -> Path | None:
        if v is not None and not v.is_file():
            raise ValueError(f"{v}: no such file")
        return v

    @field_validator("retry_ms", "reopen_backoff_s")
    @classmethod
    def _backoff(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0 < v[0] <= v[1]:
            raise ValueError(f"need 0 < first <= largest, got {tuple(v)}")
        return v


def _check_key(key: str) -> None:
    """ValueError unless ``key`` is a valid Zenoh key expression (non-empty chunks, no '$'...)."""
    import zenoh

    if not key:
        raise ValueError("empty key expression")
    try:
        zenoh.KeyExpr(key)
    except zenoh.ZError as e:
        raise ValueError(f"{key!r} is not a valid Zenoh key expression: {str(e).split(' at ')[0]}") from None


class BudgetConfig(_Strict):
    """Latency and memory budgets that edge-bench enforces."""

    end_to_end_p95_ms: float = Field(100.0, gt=0)
    end_to_end_p99_ms: float = Field(150.0, gt=0)
    peak_rss_mb: float = Field(400.0, gt=0)
    stage_p95_ms: dict[str, float] = Field(default_factory=dict, description="optional per-stage p95 budgets, ms")


class DaemonConfig(_Strict):
    robot: str = Field("robot1", pattern=r"^[A-Za-z0-9_\-]+$")
    frame_id: str = Field("camera_color_optical_frame", description="TF frame of the camera")
    cmd_frame_id: str = Field("base_link", description="header.frame_id of the TwistStamped")
    watchdog_timeout_s: float = Field(2.0, gt=0, description="watchdog pings go every watchdog_timeout_s/2 when systemd sets no WATCHDOG_USEC; a capture read() stuck longer than this + source.timeout_ms + the largest reconnect delay withholds them")
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    republish_s: float = Field(0.1, gt=0, description="while no frames arrive, the stop command is repeated this often, s")
    status_interval_s: float = Field(5.0, gt=0, description="STATUS= line and log summary interval, s")
    latency_window: int = Field(1000, ge=10, description="recent frames the health latency percentiles cover")
    max_frame_age_ms: float = Field(250.0, gt=0, le=5000, description="a frame older than this (monotonic time since it was read) when its command would go out is stale: a stop, never tracking, ms")
    overlap: bool = Field(False, description="run the rows, row ends and steering of frame N and its publishing on a second thread, beside the inference of frame N+1 (edge.outbox; messages keep their order, the frame-age checks stay). Off by default: on the shared 2-core development machine it gave ~1.1x frames/s but ~1.25x latency (runs/overlap_ab.py, docs/speed.md); turn it on where a core is free for it")


class OverlayConfig(_Strict):
    """The overlay stream ``<prefix>/overlay`` and the tracked-row ``<prefix>/path`` (see edge.overlay)."""

    enabled: bool = Field(True, description="publish the overlay (drawn only while someone subscribes)")
    hz: float = Field(5.0, gt=0, le=30, description="most overlays per second")
    max_width: int = Field(640, ge=64, le=640, description="overlay width limit, px (aspect kept)")
    jpeg_quality: int = Field(75, ge=10, le=100)
    publish_path: bool = Field(True, description="publish the tracked row as nav_msgs/msg/Path in base_link when intrinsics are known")


class RecordConfig(_Strict):
    """MCAP recording (``edge-daemon --record FILE.mcap``; see edge.record)."""

    path: Path | None = Field(None, description="MCAP file; None = no recording")
    max_mb: float | None = Field(None, gt=0, description="start a new file after this many MB")
    max_s: float | None = Field(None, gt=0, description="start a new file after this many seconds")
    queue: int = Field(256, ge=8, description="messages waiting for the writer thread; more are dropped and counted")
    jpeg_quality: int = Field(90, ge=10, le=100, description="camera frames not already JPEG are encoded at this quality")
    depth: bool = Field(True, description="record depth (sensor_msgs/msg/Image 16UC1, mm) when the source has it")


class FoxgloveConfig(_Strict):
    """Live view for Foxglove over WebSocket (``edge-daemon --foxglove [HOST:PORT]``, extra ``viz``)."""

    enabled: bool = False
    host: str = Field("127.0.0.1", description="listen address; 127.0.0.1 = this computer only")
    port: int = Field(8765, ge=0, le=65535)


class Config(_Strict):
    """The whole service configuration."""

    source: SourceConfig = SourceConfig()
    model: ModelConfig = ModelConfig()
    tiling: TilingConfig = TilingConfig()
    quality: QualityConfig = QualityConfig()
    rows: RowsConfig = RowsConfig()
    steering: SteeringConfig = SteeringConfig()
    zenoh: ZenohConfig = ZenohConfig()
    budgets: BudgetConfig = BudgetConfig()
    daemon: DaemonConfig = DaemonConfig()
    overlay: OverlayConfig = OverlayConfig()
    record: RecordConfig = RecordConfig()
    foxglove: FoxgloveConfig = FoxgloveConfig()

    @model_validator(mode="after")
    def _keys(self) -> Config:
        try:
            prefix = self.zenoh.prefix.format(robot=self.daemon.robot)
        except (KeyError, IndexError, ValueError) as e:
            raise ValueError(f"zenoh.prefix {self.zenoh.prefix!r}: only {{robot}} may be substituted ({e})") from None
        try:
            _check_key(prefix.rstrip("/"))
        except ValueError as e:
            raise ValueError(f"zenoh.prefix: {e}") from None
        return self

    @property
    def key_prefix(self) -> str:
        return self.zenoh.prefix.format(robot=self.daemon.robot).rstrip("/")


class ConfigError(Exception):
    """A configuration problem, already worded for the user (file and field names)."""


def _parse_scalar(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _env_overrides(environ: dict[str, str]) -> dict[str, Any]:
    """``CROPROW__A__B=v`` -> ``{"a": {"b": v}}``; ConfigError naming a malformed variable."""
    out: dict[str, Any] = {}
    for key in sorted(environ):
        if not key.startswith(ENV_PREFIX):
            continue
        parts = [p.lower() for p in key[len(ENV_PREFIX):].split("__") if p]
        if not parts:
            raise ConfigError(f"environment variable {key}: no field name after {ENV_PREFIX}")
        node = out
        for i, p in enumerate(parts):
            if not isinstance(node, dict) or (i == len(parts) - 1 and isinstance(node.get(p), dict)):
                raise ConfigError(f"environment variable {key}: conflicts with another {ENV_PREFIX} variable "
                                  f"that sets {'.'.join(parts[:i + 1 if isinstance(node, dict) else i])} itself")
            if i < len(parts) - 1:
                node = node.setdefault(p, {})
        node[parts[-1]] = _parse_scalar(environ[key])
    return out


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for k, v in over.items():
        merged[k] = _merge(merged[k], v) if isinstance(v, dict) and isinstance(merged.get(k), dict) else v
    return merged


def format_validation_error(err: ValidationError, origin: str) -> str:
    lines = [f"{origin}: invalid configuration"]
    for e in err.errors():
        field = ".".join(str(p) for p in e["loc"]) or "(root)"
        lines.append(f"  {field}: {e['msg']}" + (f" (got {e['input']!r})" if "input" in e and not isinstance(e["input"], dict) else ""))
    return "\n".join(lines)


def config_origin(path: Path | str | None = None, environ: dict[str, str] | None = None,
                  overrides: dict[str, Any] | None = None) -> str:
    """Where ``load_config`` takes a config from, as its errors name it: the file (or the built-in
    defaults), then `` + CROPROW__* environment`` and `` + command line`` where those add anything."""
    return _origin(path, bool(_env_overrides(dict(os.environ if environ is None else environ))), bool(overrides))


def _origin(path: Path | str | None, env: bool, overrides: bool) -> str:
    return (("built-in defaults" if path is None else str(Path(path)))
            + (f" + {ENV_PREFIX}* environment" if env else "") + (" + command line" if overrides else ""))


def load_config(path: Path | str | None = None, environ: dict[str, str] | None = None,
                overrides: dict[str, Any] | None = None) -> Config:
    """Read the config: built-in defaults <- TOML file <- environment <- ``overrides``.

    Raises ConfigError with the file and every invalid field named.
    """
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{path}: config file not found") from None
        except (OSError, UnicodeDecodeError) as e:
            raise ConfigError(f"{path}: cannot read config file: {e}") from None
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{path}: not valid TOML: {e}") from None
    env = _env_overrides(dict(os.environ if environ is None else environ))
    origin = _origin(path, bool(env), bool(overrides))
    data = _merge(_merge(data, env), overrides or {})
    try:
        return Config.model_validate(data)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, origin)) from None
