"""edge-bench's rate figures (issue 19): the row-ends stage with ``--intrinsics``, latency and throughput
reported apart, the share of a frame outside inference, and the definitions of the paper ratios."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import pytest
from test_bench import field_frame

from edge.bench import PAPER_RATIO_DEFINITIONS, build_exg_model, save_model


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return save_model(build_exg_model(256), tmp_path_factory.mktemp("m") / "exg.onnx")


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    d = tmp_path_factory.mktemp("frames")
    for i in range(3):
        cv2.imwrite(str(d / f"{i:03d}.jpg"), field_frame(1280, 720, seed=i))
    return d


def _bench(tmp_path, model, replay, *extra):
    cfg = tmp_path / "loose.toml"
    cfg.write_text("[budgets]\nend_to_end_p95_ms = 60000\nend_to_end_p99_ms = 60000\npeak_rss_mb = 4000\n")
    out = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "edge.bench", "--replay", str(replay), "--frames", "6", "--warmup", "1",
                        "--model", str(model), "--config", str(cfg), "--json", str(out), "--no-progress", *extra],
                       capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text()), p.stdout


def test_row_ends_run_on_a_replay_given_intrinsics_and_latency_and_throughput_are_apart(tmp_path, model, replay):
    with_intr, table = _bench(tmp_path, model, replay, "--intrinsics", "d435i", "--overlap-frames", "4")
    assert with_intr["rows_per_frame_mean"] >= 2
    assert with_intr["stages"]["row_ends"]["p50_ms"] > 0 and "row_ends" in table
    e2e, infer = with_intr["end_to_end"]["p50_ms"], with_intr["stages"]["infer"]["p50_ms"]
    assert with_intr["outside_inference_share"] == pytest.approx((e2e - infer) / e2e)
    assert with_intr["latency"]["end_to_end"] == with_intr["end_to_end"]
    tp = with_intr["throughput"]
    assert tp["serial_fps"] > 0 and tp["overlapped_fps"] > 0 and tp["overlapped_frames"] == 4
    assert tp["overlapped_latency"]["p50_ms"] > 0
    without, _ = _bench(tmp_path, model, replay, "--overlap-frames", "0")
    assert without["stages"]["row_ends"]["p50_ms"] < 0.05   # image replays carry no intrinsics: not looked for
    assert "overlapped_fps" not in without["throughput"]


def test_an_unknown_camera_for_intrinsics_is_a_usage_error(tmp_path, model, replay):
    p = subprocess.run([sys.executable, "-m", "edge.bench", "--replay", str(replay), "--model", str(model),
                        "--intrinsics", "zed2", "--no-progress"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--intrinsics" in p.stderr and "Traceback" not in p.stderr


def test_every_paper_ratio_is_defined():
    assert set(PAPER_RATIO_DEFINITIONS) == {"speed_ratio_inference", "speed_ratio_end_to_end",
                                            "speed_ratio_throughput", "speed_ratio_throughput_paper_overlapped"}
    assert "(ours end_to_end p50 - ours infer p50 + paper infer ms) / ours end_to_end p50" in \
        PAPER_RATIO_DEFINITIONS["speed_ratio_end_to_end"]
