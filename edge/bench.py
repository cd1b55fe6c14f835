"""edge-bench: latency, throughput and memory of the whole pipeline on a replay, against budgets.

Stages timed per frame (``time.perf_counter``, ms): ``decode`` (source read: file read and
image decode), ``quality`` (the image-quality gate), ``tile``, ``infer`` (preprocessing +
onnxruntime), ``stitch``, ``rows``, ``row_ends`` (where the plants stop: only for frames with
intrinsics, a camera's or ``--intrinsics d435i``; ~0 otherwise), ``steering``, ``publish``
(messages built and put on a local Zenoh session: steering JSON, rows JSON, TwistStamped CDR)
and ``end_to_end`` (decode start -> publish end). ``outside_inference_share`` = (end_to_end p50
- infer p50) / end_to_end p50.

Reported: p50/p95/p99/mean per stage and end to end, sustained frames per second (measured
frames / wall time of the measured loop), peak RSS (``VmHWM`` from /proc/self/status, and
``ru_maxrss``), CPU use (process CPU time / wall time; 100 % = one core busy), model and
machine. Peak memory is read BEFORE the optional paper comparison (that model alone is
~125 MB of weights), so it is the pipeline's own.

Latency and throughput are reported separately, so neither hides the other: the stage and
``end_to_end`` figures (also under ``latency``) come from frames run one at a time; then
``--overlap-frames`` frames (default: as many as ``--frames``) run with the capture of frame N+1 and
the rows of frame N beside the inference (``edge.overlap``), and ``throughput`` holds both rates
(``serial_fps``, ``overlapped_fps``) and the overlapped frames' own latency. With JPEG replays the
frames are decoded reduced where the tile plan allows (``source.reduced_decode``): ``frame_size`` is
the files' size, ``decoded_size`` what the pipeline got.

``--profile [DIR]``: one cProfile table per stage of the measured frames (``edge.profiling``), and
with DIR a ``<stage>.pstats`` file per stage (for snakeviz, flameprof or pstats).

Budgets (``[budgets]`` in the config, or ``--budget-*`` flags): a broken budget is named
on stderr and the exit status is 3. Usage, config, model or replay errors exit 2.

``--overlay-subscriber`` measures the overlay's cost (edge.overlay: drawn and sent only while a
subscriber matches, at most ``[overlay] hz``): a second local Zenoh session subscribes to
``<prefix>/overlay`` in alternate blocks of ``--overlay-block`` measured frames (the switch and the
wait for the matching status happen between blocks, outside the timings); ``overlay`` in the
report holds end-to-end percentiles with and without the subscriber, their ratios
(``ratio_mean``, ``ratio_p50``, subscribed / unsubscribed), overlays received and draw+encode ms.

``--compare paper`` builds, in this process and without torch, a paper-sized U-Net
(``lab.paper_net``: de Silva et al. 2022, 64 base channels, 5 levels, fp32, random weights:
timing only; needs the lab package, ``pip install ./lab``), runs it on the same tiles of the
first ``--paper-frames`` frames and reports ``paper_speed_ratio`` = paper ms per frame / our ms
per frame for the inference stage (and, in ``paper``, the same for end to end with the paper
model swapped in, and two throughput ratios against our overlapped frames: every ratio is
defined in ``paper.definitions``, see ``PAPER_RATIO_DEFINITIONS``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from edge.process import run_command
from edge.stats import quantiles, rss_mb

STAGES = ("decode", "quality", "tile", "infer", "stitch", "rows", "row_ends", "steering", "publish")
EXIT_USAGE = 2
EXIT_BUDGET = 3


# ---------------------------------------------------------------------------------------------
# ONNX models built with the onnx helper API (no torch)

def _onnx():
    try:
        import onnx
        from onnx import helper, numpy_helper
    except ImportError as e:  # pragma: no cover - onnx is in the train/dev extras
        raise RuntimeError("building ONNX models needs the 'onnx' package (pip install onnx)") from e
    return onnx, helper, numpy_helper


def build_exg_model(size: int = 256, gain: float = 25.0, exg_threshold: float = 0.1):
    """An 'excess green' row-mask model: 1x1 Conv + Sigmoid on the normalised input.

    p = sigmoid(gain * (2g - r - b - exg_threshold)), with r, g, b in [0, 1] recovered from the
    model input ``(x/255 - MEAN) / STD`` (edge.inference.preprocess). Green plants light up.
    Input ``input`` (N, 3, size, size) float32, output ``probs`` (N, 1, size, size); N dynamic.
    """
    onnx, helper, numpy_helper = _onnx()
    from edge.inference import MEAN, STD

    coef = np.array([-1.0, 2.0, -1.0], np.float64)      # RGB order
    w = (gain * coef * STD).astype(np.float32).reshape(1, 3, 1, 1)
    b = np.array([gain * (float(coef @ MEAN) - exg_threshold)], np.float32)
    nodes = [helper.make_node("Conv", ["input", "w", "b"], ["logit"], kernel_shape=[1, 1]),
             helper.make_node("Sigmoid", ["logit"], ["probs"])]
    graph = helper.make_graph(
        nodes, "exg_rows",
        [helper.make_tensor_value_info("input", onnx.TensorProto.FLOAT, ["N", 3, size, size])],
        [helper.make_tensor_value_info("probs", onnx.TensorProto.FLOAT, ["N", 1, size, size])],
        [numpy_helper.from_array(w, "w"), numpy_helper.from_array(b, "b")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="edge.bench")
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model


def count_params(model) -> int:
    return int(sum(int(np.prod(t.dims)) for t in model.graph.initializer))


def save_model(model, path: Path | str) -> Path:
    onnx, _, _ = _onnx()
    path = Path(path)
    onnx.save_model(model, str(path))
    return path


# ---------------------------------------------------------------------------------------------
# measurement helpers

def percentiles(values: list[float] | np.ndarray) -> dict[str, float]:
    q = quantiles(values)
    if q is None:
        return {"p50_ms": float("nan"), "p95_ms": float("nan"), "p99_ms": float("nan"), "mean_ms": float("nan")}
    return {"p50_ms": q[0], "p95_ms": q[1], "p99_ms": q[2], "mean_ms": float(np.mean(values))}


def peak_rss_mb() -> dict[str, float | None]:
    """Peak resident memory of this process, MB (MiB): VmHWM and ru_maxrss (kB on Linux)."""
    hwm = rss_mb()[1]
    ru = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ru_mb = ru / 1024.0 if sys.platform != "darwin" else ru / 2**20
    return {"vm_hwm_mb": hwm, "ru_maxrss_mb": ru_mb}


def machine_info(threads: int) -> dict[str, Any]:
    import onnxruntime as ort

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        avail = len(os.sched_getaffinity(0))
    except AttributeError:
        avail = os.cpu_count()
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    return {"cpu": cpu, "machine": platform.machine(), "cpus": os.cpu_count(), "cpus_available": avail,
            "load_1min": load, "system": platform.platform(), "python": platform.python_version(),
            "onnxruntime": ort.__version__, "threads": threads}


class _Progress:
    def __init__(self, total: int, enabled: bool, desc: str) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="frame", file=sys.stderr, leave=False)

    def update(self) -> None:
        if self.bar is not None:
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------------------------------
# the benchmark

class BenchError(Exception):
    """A usage, config, model or replay problem (exit status 2), already worded for the user."""


def _bench_publisher(cfg, listen: str = "tcp/127.0.0.1:0"):
    """A publisher on a local Zenoh session (peer, loopback only, no scouting), its views (overlay,
    path; no recording or live view) and a sender."""
    from edge.messages import ModelRef, rows_message, steering_message, twist_stamped_cdr
    from edge.publish import ZenohPublisher
    from edge.views import Views

    local = cfg.model_copy(update={"zenoh": cfg.zenoh.model_copy(update={
        "mode": "peer", "connect": [], "listen": [listen], "multicast_scouting": False}),
        "record": cfg.record.model_copy(update={"path": None}),
        "foxglove": cfg.foxglove.model_copy(update={"enabled": False})})
    pub = ZenohPublisher(local, health=lambda: b"{}")
    if not pub.wait_open(10.0):
        pub.close()
        raise BenchError("could not open a local Zenoh session on tcp/127.0.0.1")
    views = Views(local, pub)
    seq = [0]

    def send(result, model_info) -> None:
        now = time.time_ns()
        ref = ModelRef(name=model_info.name, sha256=model_info.sha256)
        fr = result.frame
        h, w = fr.bgr.shape[:2]
        st = steering_message(result.steering, robot=cfg.daemon.robot, sequence=seq[0], frame=fr,
                              frame_id=cfg.daemon.frame_id, model=ref, publish_stamp_ns=now,
                              timings_ms=result.timings_ms)
        sj = st.model_dump_json().encode()
        pub.publish_steering(sj)
        rm = rows_message(result.rows, (w, h), robot=cfg.daemon.robot, sequence=seq[0], frame=fr,
                          publish_stamp_ns=now, target_x_bottom_px=result.steering.target_x_bottom,
                          source=result.rows_source)
        rj = rm.model_dump_json().encode()
        pub.publish_rows(rj)
        cmd = twist_stamped_cdr(fr.stamp_ns, cfg.daemon.cmd_frame_id, st.linear_speed, st.yaw_rate)
        pub.publish_cmd_vel(cmd)
        views.after_send(sj, st.capture_stamp_ns, rj, cmd, frame=fr, result=result)
        seq[0] += 1

    return pub, send, views


def run_bench(cfg, replay: Path, frames: int, warmup: int, compare_paper: bool = False,
              paper_frames: int = 3, progress: bool = True, overlay_subscriber: bool = False,
              overlay_block: int = 10, overlap_frames: int = 0, profile: dict | None = None,
              intrinsics: str | None = None) -> dict[str, Any]:
    """Run the benchmark; returns the report (see module docstring). Raises BenchError.

    ``overlap_frames`` > 0: after the latency loop, that many frames run overlapped
    (``edge.overlap``) for the throughput figures. ``profile``: a dict that receives one
    ``cProfile.Profile`` per stage of the measured latency loop (``edge.profiling``).
    ``intrinsics="d435i"``: frames without intrinsics (image and video replays) get the nominal
    D435i colour intrinsics of their (undecoded) size, so the row-ends stage runs as with a camera."""
    from edge.inference import ModelError
    from edge.pipeline import Pipeline
    from edge.source import BadFrame, EndOfStream, SourceError, open_source

    src_cfg = cfg.source.model_copy(update={"kind": "replay", "path": Path(replay), "loop": True, "rate_hz": None})
    try:
        pipeline = Pipeline(cfg)
    except ModelError as e:
        raise BenchError(str(e)) from None
    try:
        source = open_source(src_cfg)
    except SourceError as e:
        raise BenchError(str(e)) from None
    if cfg.source.reduced_decode and hasattr(source, "decode_need"):
        source.decode_need = pipeline.decode_need
    if intrinsics is not None:
        _add_intrinsics(source, intrinsics)
    toggle = None
    if overlay_subscriber:
        from edge.overlay import SubscriberToggle

        toggle = SubscriberToggle(cfg)
        pub, send, views = _bench_publisher(cfg, listen=toggle.endpoint)
    else:
        pub, send, views = _bench_publisher(cfg)
    profiler = None
    if profile is not None:
        from edge.profiling import StageProfiler

        profiler = StageProfiler(pipeline, source)
        send = profiler.wrap("publish", send)
    by_sub: dict[bool, list[float]] = {True: [], False: []}
    paused = 0.0
    times: dict[str, list[float]] = {s: [] for s in (*STAGES, "end_to_end")}
    kept_frames: list[Any] = []
    statuses: dict[str, int] = {}
    rows_seen: list[int] = []
    rows_by_source: dict[str, list[float]] = {"search": [], "track": []}
    bad = 0
    bar = _Progress(warmup + frames, progress and (warmup + frames) >= 20, "edge-bench")
    try:
        i = 0
        wall0 = cpu0 = 0.0
        while i < warmup + frames:
            if i == warmup:
                wall0, cpu0 = time.perf_counter(), time.process_time()
                if profiler is not None:
                    profiler.start()
            if toggle is not None and i >= warmup and (i - warmup) % overlay_block == 0:
                tp = time.perf_counter()
                toggle.set(((i - warmup) // overlay_block) % 2 == 1, pub)  # first block unsubscribed
                paused += time.perf_counter() - tp
            t0 = time.perf_counter()
            try:
                frame = source.read()
            except BadFrame:
                bad += 1
                if bad > 10 * (warmup + frames):
                    raise BenchError(f"{replay}: no readable frames") from None
                continue
            except EndOfStream:
                raise BenchError(f"{replay}: no frames to replay") from None
            except SourceError as e:
                raise BenchError(str(e)) from None
            t1 = time.perf_counter()
            result = pipeline.process(frame)
            t2 = time.perf_counter()
            send(result, pipeline.model.info)
            t3 = time.perf_counter()
            if i >= warmup:
                times["decode"].append((t1 - t0) * 1e3)
                for s in ("quality", "tile", "infer", "stitch", "rows", "row_ends", "steering"):
                    times[s].append(result.timings_ms.get(s, 0.0))
                times["publish"].append((t3 - t2) * 1e3)
                times["end_to_end"].append((t3 - t0) * 1e3)
                if toggle is not None:
                    by_sub[toggle.subscribed].append((t3 - t0) * 1e3)
                statuses[result.steering.status] = statuses.get(result.steering.status, 0) + 1
                rows_seen.append(len(result.rows))
                rows_by_source[result.rows_source].append(result.timings_ms.get("rows", 0.0))
                if len(kept_frames) < paper_frames:
                    kept_frames.append(frame)
            bar.update()
            i += 1
        wall = time.perf_counter() - wall0 - paused
        cpu = time.process_time() - cpu0
        if profiler is not None:
            profile.update(profiler.stop())
        mem = peak_rss_mb()  # the latency loop's own peak (before overlapped frames or the paper model)
        overlapped = None
        if overlap_frames > 0:
            overlapped = _run_overlapped(pipeline, source, send, overlap_frames, replay)
    finally:
        if profiler is not None:
            profiler.restore()
        bar.close()
        source.close()
        views.close()
        overlay_report = toggle.report(by_sub, views, percentiles) if toggle is not None else None
        if toggle is not None:
            toggle.close()
        pub.close()
    info = pipeline.model.info
    e2e = percentiles(times["end_to_end"])
    report: dict[str, Any] = {
        "replay": str(replay),
        "frames": frames, "warmup": warmup, "bad_frames": bad,
        "frame_size": (list(kept_frames[0].source_size or kept_frames[0].bgr.shape[1::-1])
                       if kept_frames else None),
        "decoded_size": list(kept_frames[0].bgr.shape[1::-1]) if kept_frames else None,
        "tiling": {"mode": cfg.tiling.mode, "tile_size": cfg.tiling.tile_size,
                   "tiles_per_frame": pipeline.plan(*kept_frames[0].bgr.shape[1::-1]).n if kept_frames else None},
        "end_to_end": e2e,
        "stages": {s: percentiles(times[s]) for s in STAGES},
        "fps": frames / wall if wall > 0 else float("nan"),
        "wall_s": wall,
        "cpu_percent": 100.0 * cpu / wall if wall > 0 else float("nan"),
        "peak_rss_mb": mem["vm_hwm_mb"] if mem["vm_hwm_mb"] is not None else mem["ru_maxrss_mb"],
        "memory": mem,
        "model": {"name": info.name, "sha256": info.sha256, "path": str(info.path), "input_size": info.input_size,
                  "threshold": pipeline.threshold},
        "machine": machine_info(cfg.model.threads),
        "rows_per_frame_mean": float(np.mean(rows_seen)) if rows_seen else 0.0,
        # the row stage per source: the full search, or the last frame's rows followed (rows.track)
        "rows_followed_share": len(rows_by_source["track"]) / max(1, len(rows_seen)),
        "rows_by_source": {k: percentiles(v) if v else None for k, v in rows_by_source.items()},
        "steering_status": statuses,
    }
    report["outside_inference_share"] = ((e2e["p50_ms"] - report["stages"]["infer"]["p50_ms"]) / e2e["p50_ms"]
                                         if e2e["p50_ms"] > 0 else float("nan"))
    report["latency"] = {"end_to_end": e2e, "note": "one frame at a time: read start -> publish end"}
    report["throughput"] = {"serial_fps": report["fps"]}
    if overlapped is not None:
        report["throughput"].update(overlapped)
    if overlay_report is not None:
        report["overlay"] = overlay_report
    if compare_paper:
        report["paper"] = compare_with_paper(cfg, pipeline, kept_frames, report)
        report["paper_speed_ratio"] = report["paper"]["speed_ratio_inference"]
    return report


def _add_intrinsics(source, kind: str) -> None:
    """Frames read without intrinsics get the nominal ``kind`` ('d435i') intrinsics of their full size."""
    import dataclasses

    from edge.camera import d435i_intrinsics

    if kind != "d435i":
        raise BenchError(f"--intrinsics: unknown camera {kind!r} (known: d435i)")
    read = source.read

    def read_with_intrinsics():
        fr = read()
        if fr.intrinsics is not None:
            return fr
        w, h = fr.source_size or fr.bgr.shape[1::-1]
        return dataclasses.replace(fr, intrinsics=d435i_intrinsics(int(w), int(h)))

    source.read = read_with_intrinsics


def _run_overlapped(pipeline, source, send, n: int, replay: Path) -> dict[str, Any]:
    """n frames with capture and rows beside the inference (edge.overlap): fps and latency."""
    from edge.overlap import run_overlapped
    from edge.source import BadFrame

    def read():
        for _ in range(1000):
            try:
                return source.read()
            except BadFrame:
                continue
        raise BenchError(f"{replay}: no readable frames")

    ov = run_overlapped(read, pipeline, lambda r: send(r, pipeline.model.info), n)
    if ov.error is not None:
        raise BenchError(f"overlapped frames: {ov.error}")
    return {"overlapped_frames": len(ov.latency_ms),
            "overlapped_fps": len(ov.latency_ms) / ov.wall_s if ov.wall_s > 0 else float("nan"),
            "overlapped_latency": percentiles(ov.latency_ms),
            "overlapped_peak_rss_mb": peak_rss_mb()["vm_hwm_mb"]}


def compare_with_paper(cfg, pipeline, frames: list, report: dict[str, Any]) -> dict[str, Any]:
    """Time the paper-sized U-Net on the same tiles; ratios = paper time / our time."""
    from edge.inference import RowModel
    from edge.tiling import cut_tiles

    if not frames:
        raise BenchError("no frames kept for the paper comparison")
    t0 = time.perf_counter()
    try:
        from lab.paper_net import build_paper_unet
    except ImportError:
        raise BenchError("--compare paper needs the lab package (pip install ./lab)") from None
    model = build_paper_unet(size=512)
    params = count_params(model)
    with tempfile.TemporaryDirectory(prefix="edge-bench-") as tmp:
        path = save_model(model, Path(tmp) / "paper_unet_64x5_fp32.onnx")
        del model
        paper = RowModel.from_config(cfg.model.model_copy(update={"threshold": None}), path=path)
    build_s = time.perf_counter() - t0
    per_frame = []
    n_tiles = 0
    for fr in frames:
        h, w = fr.bgr.shape[:2]
        tiles = cut_tiles(fr.bgr, pipeline.plan(w, h))
        n_tiles = len(tiles)
        t = time.perf_counter()
        paper.predict(tiles)
        per_frame.append((time.perf_counter() - t) * 1e3)
    paper_ms = float(np.median(per_frame))
    ours_inf = report["stages"]["infer"]["p50_ms"]
    ours_e2e = report["end_to_end"]["p50_ms"]
    paper_e2e = ours_e2e - ours_inf + paper_ms
    out: dict[str, Any] = {
        "model": f"U-Net 64 base channels, 5 levels, conv-BN-ReLU x2, fp32, 512x512 input ({params / 1e6:.1f} M params, random weights)",
        "params": params, "build_s": build_s, "frames": len(per_frame), "tiles_per_frame": n_tiles,
        "ms_per_frame_inference": paper_ms, "ms_per_tile": paper_ms / max(1, n_tiles),
        "ours_ms_per_frame_inference": ours_inf,
        "speed_ratio_inference": paper_ms / ours_inf,
        "end_to_end_ms_estimate": paper_e2e, "ours_end_to_end_ms": ours_e2e,
        "speed_ratio_end_to_end": paper_e2e / ours_e2e,
    }
    fps = report.get("throughput", {}).get("overlapped_fps")
    if fps and fps > 0:
        period = 1e3 / fps
        out.update({
            "ours_ms_per_frame_overlapped": period,
            "speed_ratio_throughput": paper_e2e / period,
            "speed_ratio_throughput_paper_overlapped": paper_ms / period,
        })
    out["definitions"] = PAPER_RATIO_DEFINITIONS
    return out


PAPER_RATIO_DEFINITIONS = {
    "speed_ratio_inference": "paper U-Net inference ms per frame / ours (p50 of the infer stage), same tiles, same run",
    "speed_ratio_end_to_end": "(ours end_to_end p50 - ours infer p50 + paper infer ms) / ours end_to_end p50: the "
                              "paper model swapped into our one-frame-at-a-time pipeline (latency, read start -> "
                              "publish end) vs ours; bounded by 1 + paper infer / (ours e2e) and by how much of a "
                              "frame is inference",
    "speed_ratio_throughput": "end_to_end_ms_estimate (the paper model in our pipeline, one frame at a time) / "
                              "ours_ms_per_frame_overlapped (1000 / throughput.overlapped_fps: ours in steady state, "
                              "capture and rows beside inference); credits the overlap to ours only",
    "speed_ratio_throughput_paper_overlapped": "paper infer ms per frame (the least period of the paper model even "
                                               "if everything else were overlapped) / ours_ms_per_frame_overlapped",
}
"""What each ratio in the ``paper`` section of the bench JSON means (copied into it as ``definitions``)."""


def check_budgets(report: dict[str, Any], budgets) -> list[str]:
    """Broken budgets, each worded with the stage/metric, the value, the limit and the setting that
    holds it (the ``[budgets]`` key and the command-line flag)."""
    out = []
    e2e = report["end_to_end"]
    if e2e["p95_ms"] > budgets.end_to_end_p95_ms:
        out.append(f"end_to_end p95 {e2e['p95_ms']:.3f} ms > budget {budgets.end_to_end_p95_ms:g} ms "
                   "(budgets.end_to_end_p95_ms, --budget-p95-ms)")
    if e2e["p99_ms"] > budgets.end_to_end_p99_ms:
        out.append(f"end_to_end p99 {e2e['p99_ms']:.3f} ms > budget {budgets.end_to_end_p99_ms:g} ms "
                   "(budgets.end_to_end_p99_ms, --budget-p99-ms)")
    if report["peak_rss_mb"] > budgets.peak_rss_mb:
        out.append(f"peak_rss {report['peak_rss_mb']:.1f} MB > budget {budgets.peak_rss_mb:g} MB "
                   "(budgets.peak_rss_mb, --budget-rss-mb)")
    for stage, limit in budgets.stage_p95_ms.items():
        if stage not in report["stages"]:
            out.append(f"stage {stage!r}: no such stage (stages: {', '.join(report['stages'])})")
        elif report["stages"][stage]["p95_ms"] > limit:
            out.append(f"stage {stage} p95 {report['stages'][stage]['p95_ms']:.3f} ms > budget {limit:g} ms "
                       f"(budgets.stage_p95_ms.{stage}, --budget-stage)")
    return out


def format_table(report: dict[str, Any]) -> str:
    lines = [f"edge-bench: {report['frames']} frames of {report['replay']} "
             f"({report['frame_size'][0]}x{report['frame_size'][1]}"
             + (f" decoded at {report['decoded_size'][0]}x{report['decoded_size'][1]}"
                if report.get("decoded_size") not in (None, report["frame_size"]) else "")
             + f", {report['tiling']['mode']}, "
             f"{report['tiling']['tiles_per_frame']} tile(s)), model {report['model']['name']} "
             f"[{report['model']['sha256']}], {report['machine']['threads']} thread(s)",
             f"{'stage':<12}{'p50 ms':>10}{'p95 ms':>10}{'p99 ms':>10}{'mean ms':>10}"]
    for name, st in [*report["stages"].items(), ("end_to_end", report["end_to_end"])]:
        lines.append(f"{name:<12}{st['p50_ms']:>10.2f}{st['p95_ms']:>10.2f}{st['p99_ms']:>10.2f}{st['mean_ms']:>10.2f}")
    lines.append(f"fps {report['fps']:.1f}   cpu {report['cpu_percent']:.0f} %   peak RSS {report['peak_rss_mb']:.0f} MB"
                 f"   rows/frame {report['rows_per_frame_mean']:.2f}   status {report['steering_status']}")
    by = report.get("rows_by_source") or {}
    if by.get("track"):
        srch = by.get("search") or {"p50_ms": float("nan")}
        lines.append(f"rows: {100 * report['rows_followed_share']:.0f} % of frames followed the last frame's rows "
                     f"(rows p50 {by['track']['p50_ms']:.2f} ms), the others searched ({srch['p50_ms']:.2f} ms)")
    tp = report.get("throughput", {})
    if "overlapped_fps" in tp:
        ol = tp["overlapped_latency"]
        lines.append(f"throughput: {tp['serial_fps']:.1f} fps one frame at a time (latency p50 "
                     f"{report['end_to_end']['p50_ms']:.2f} ms), {tp['overlapped_fps']:.1f} fps overlapped "
                     f"(latency p50 {ol['p50_ms']:.2f} ms, p95 {ol['p95_ms']:.2f} ms)")
    if "paper" in report:
        p = report["paper"]
        lines.append(f"paper U-Net: {p['ms_per_frame_inference']:.0f} ms/frame inference ({p['ms_per_tile']:.0f} ms/tile)"
                     f" -> ours is {p['speed_ratio_inference']:.1f}x faster (inference), "
                     f"{p['speed_ratio_end_to_end']:.1f}x end to end"
                     + (f", {p['speed_ratio_throughput']:.1f}x throughput (overlapped; "
                        f"{p['speed_ratio_throughput_paper_overlapped']:.1f}x vs the paper model's inference alone)"
                        if "speed_ratio_throughput" in p else ""))
        lines.append(f"outside inference: (end_to_end p50 - infer p50) / end_to_end p50 = "
                     f"{report['outside_inference_share']:.3f}")
    if "overlay" in report:
        o = report["overlay"]
        lines.append(f"overlay: end to end mean {o['subscribed']['mean_ms']:.2f} ms subscribed vs "
                     f"{o['unsubscribed']['mean_ms']:.2f} ms not (ratio {o['ratio_mean']:.3f}; p50 ratio "
                     f"{o['ratio_p50']:.3f}); {o['overlays_sent']} overlays sent, {o['overlays_received']} received, "
                     f"draw+encode p50 {o['draw_encode']['p50_ms']:.2f} ms")
    return "\n".join(lines)


def _parse_stage_budget(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected STAGE=MS, got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-bench", description=__doc__.split("\n")[0])
    ap.add_argument("--replay", required=True, type=Path, help="image folder, video, .db3 or .mcap recording")
    ap.add_argument("--frames", type=int, default=100, help="measured frames (the replay loops)")
    ap.add_argument("--warmup", type=int, default=5, help="frames run before measuring")
    ap.add_argument("--model", type=Path, help="ONNX model (default: the config's)")
    ap.add_argument("--mode", choices=["tiles", "squash"], help="tiling mode (default: the config's)")
    ap.add_argument("--config", type=Path, help="TOML config file")
    ap.add_argument("--json", type=Path, help="write the report here as JSON")
    ap.add_argument("--compare", choices=["paper"], help="also time the paper-sized U-Net on the same tiles")
    ap.add_argument("--paper-frames", type=int, default=3, help="frames the paper model is timed on")
    ap.add_argument("--budget-p95-ms", type=float, help="end-to-end p95 budget, ms")
    ap.add_argument("--budget-p99-ms", type=float, help="end-to-end p99 budget, ms")
    ap.add_argument("--budget-rss-mb", type=float, help="peak RSS budget, MB")
    ap.add_argument("--budget-stage", type=_parse_stage_budget, action="append", default=[], metavar="STAGE=MS",
                    help="per-stage p95 budget, ms (repeatable)")
    ap.add_argument("--overlay-subscriber", action="store_true",
                    help="measure the overlay's cost: subscribe to it in alternate blocks, report both and the ratio")
    ap.add_argument("--overlay-block", type=int, default=10, help="measured frames per block with --overlay-subscriber")
    ap.add_argument("--overlap-frames", type=int, default=None,
                    help="frames run overlapped (capture and rows beside inference) for the throughput "
                         "figures; default: as many as --frames; 0 = none")
    ap.add_argument("--profile", nargs="?", const="-", metavar="DIR",
                    help="profile each stage of the measured frames (cProfile): a table per stage on stdout; "
                         "with DIR also <stage>.pstats files there (snakeviz, flameprof, pstats)")
    ap.add_argument("--intrinsics", choices=["d435i"],
                    help="give replay frames without intrinsics the nominal D435i ones of their size, so the "
                         "row-ends stage runs as with the camera")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.frames < 1 or args.warmup < 0 or args.paper_frames < 1:
        ap.error("--frames and --paper-frames must be >= 1, --warmup >= 0")

    from edge.config import ConfigError, load_config

    over: dict[str, Any] = {}
    if args.model is not None:
        over.setdefault("model", {})["path"] = str(args.model)
    if args.mode is not None:
        over.setdefault("tiling", {})["mode"] = args.mode
    b: dict[str, Any] = {}
    if args.budget_p95_ms is not None:
        b["end_to_end_p95_ms"] = args.budget_p95_ms
    if args.budget_p99_ms is not None:
        b["end_to_end_p99_ms"] = args.budget_p99_ms
    if args.budget_rss_mb is not None:
        b["peak_rss_mb"] = args.budget_rss_mb
    if args.budget_stage:
        b["stage_p95_ms"] = dict(args.budget_stage)
    if b:
        over["budgets"] = b
    try:
        cfg = load_config(args.config, overrides=over)
        if not args.replay.exists():
            raise BenchError(f"{args.replay}: replay path not found")
        profile: dict | None = {} if args.profile else None
        overlap = args.frames if args.overlap_frames is None else max(0, args.overlap_frames)
        report = run_bench(cfg, args.replay, args.frames, args.warmup, args.compare == "paper",
                           args.paper_frames, progress=not args.no_progress,
                           overlay_subscriber=args.overlay_subscriber, overlay_block=max(1, args.overlay_block),
                           overlap_frames=0 if args.overlay_subscriber else overlap, profile=profile,
                           intrinsics=args.intrinsics)
    except (ConfigError, BenchError) as e:
        print(f"edge-bench: {e}", file=sys.stderr)
        return EXIT_USAGE
    broken = check_budgets(report, cfg.budgets)
    report["budgets"] = cfg.budgets.model_dump()
    report["budget_violations"] = broken
    print(format_table(report))
    if profile is not None:
        from edge.profiling import format_profiles, save_profiles

        print(format_profiles(profile))
        if args.profile != "-":
            try:
                save_profiles(profile, Path(args.profile))
            except OSError as e:
                print(f"edge-bench: {args.profile}: cannot write the profiles: {e.strerror or e}", file=sys.stderr)
                return EXIT_USAGE
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(report, indent=2, default=str) + "\n")
        except OSError as e:
            print(f"edge-bench: {args.json}: cannot write the JSON report: {e.strerror or e}", file=sys.stderr)
            return 2
    if broken:
        for line in broken:
            print(f"edge-bench: budget exceeded: {line}", file=sys.stderr)
        return EXIT_BUDGET
    return 0


def cli() -> NoReturn:
    """``edge-bench``: :func:`main`, leaving through :func:`edge.process.run_command` (a thread still
    inside OpenCV at exit cannot abort the process; Ctrl-C is one line and status 130)."""
    run_command(main, "edge-bench")


if __name__ == "__main__":
    cli()
