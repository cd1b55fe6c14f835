"""edge-bench as a real process (replay -> pipeline -> local Zenoh), budgets, and the ONNX builders."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter

import cv2
import numpy as np
import onnxruntime as ort
import pytest

from edge.bench import STAGES, build_exg_model, check_budgets, count_params, save_model
from edge.camera import d435i_intrinsics, ground_to_pixel
from edge.config import BudgetConfig, CameraMount
from edge.inference import preprocess
from lab.paper_net import build_paper_unet


def field_frame(w: int, h: int, seed: int = 0) -> np.ndarray:
    """BGR soil with three green crop strips along straight ground lines (default mount)."""
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal((60, 85, 115), 12, (h, w, 3)), 0, 255).astype(np.uint8)
    intr, mount = d435i_intrinsics(w, h), CameraMount()
    xs = np.linspace(0.3, 30.0, 200)
    for y0 in (0.75, 0.0, -0.75):
        left = ground_to_pixel(np.stack([xs, np.full_like(xs, y0 + 0.06)], 1), intr, mount)
        right = ground_to_pixel(np.stack([xs, np.full_like(xs, y0 - 0.06)], 1), intr, mount)
        poly = np.concatenate([left, right[::-1]])
        cv2.fillPoly(img, [np.round(poly[np.isfinite(poly).all(1)]).astype(np.int32)], (45, 150, 55))
    return img


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return save_model(build_exg_model(256), tmp_path_factory.mktemp("m") / "exg.onnx")


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    d = tmp_path_factory.mktemp("frames")
    for i in range(4):
        cv2.imwrite(str(d / f"{i:03d}.jpg"), field_frame(1280, 720, seed=i))
    return d


def bench(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "edge.bench", *map(str, args), "--no-progress"],
                          capture_output=True, text=True, timeout=timeout)


def test_report_schema(tmp_path, model, replay):
    cfg = tmp_path / "loose.toml"
    cfg.write_text("[budgets]\nend_to_end_p95_ms = 60000\nend_to_end_p99_ms = 60000\npeak_rss_mb = 4000\n")
    out = tmp_path / "r.json"
    p = bench("--replay", replay, "--frames", 8, "--warmup", 2, "--model", model, "--config", cfg, "--json", out)
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    for k in ("p50_ms", "p95_ms", "p99_ms", "mean_ms"):
        assert r["end_to_end"][k] > 0
    assert r["end_to_end"]["p50_ms"] <= r["end_to_end"]["p95_ms"] <= r["end_to_end"]["p99_ms"]
    assert set(r["stages"]) == set(STAGES)
    for st in r["stages"].values():
        assert set(st) == {"p50_ms", "p95_ms", "p99_ms", "mean_ms"} and st["p50_ms"] >= 0
    # the stages account for the end-to-end time (mean over the same frames)
    assert sum(s["mean_ms"] for s in r["stages"].values()) == pytest.approx(r["end_to_end"]["mean_ms"], rel=0.1)
    assert r["fps"] > 0 and r["peak_rss_mb"] > 50 and 0 < r["cpu_percent"] < 100 * (r["machine"]["cpus"] + 1)
    assert r["frames"] == 8 and r["frame_size"] == [1280, 720] and r["tiling"]["tiles_per_frame"] == 2
    assert r["model"]["name"] == "exg" and len(r["model"]["sha256"]) >= 8
    assert r["machine"]["onnxruntime"] == ort.__version__
    assert r["steering_status"] == {"tracking": 8} and r["rows_per_frame_mean"] == 3
    # the same three rows in every frame: followed between the full searches (rows.track, every 4th)
    assert r["rows_followed_share"] == pytest.approx(0.75)
    assert set(r["rows_by_source"]) == {"search", "track"} and r["rows_by_source"]["track"]["p50_ms"] > 0
    assert "followed the last frame's rows" in p.stdout
    assert r["budget_violations"] == []
    assert "end_to_end" in p.stdout and "infer" in p.stdout          # the human table


def test_broken_budgets_exit_3_and_name_the_metric(tmp_path, model, replay):
    p = bench("--replay", replay, "--frames", 3, "--warmup", 1, "--model", model, "--budget-p95-ms", 0.001)
    assert p.returncode == 3, p.stderr
    assert "budget exceeded: end_to_end p95" in p.stderr
    assert "(budgets.end_to_end_p95_ms, --budget-p95-ms)" in p.stderr  # the setting to change is named
    cfg = tmp_path / "stage.toml"
    cfg.write_text("[budgets]\nend_to_end_p95_ms = 60000\nend_to_end_p99_ms = 60000\npeak_rss_mb = 4000\n"
                   "stage_p95_ms = { infer = 0.001 }\n")
    p = bench("--replay", replay, "--frames", 3, "--warmup", 1, "--model", model, "--config", cfg,
              "--json", tmp_path / "r.json")
    assert p.returncode == 3, p.stderr
    assert "stage infer p95" in p.stderr and "end_to_end" not in p.stderr
    assert "budgets.stage_p95_ms.infer" in p.stderr
    assert json.loads((tmp_path / "r.json").read_text())["budget_violations"][0].startswith("stage infer p95")


def test_usage_errors_exit_2(tmp_path, model, replay):
    p = bench("--replay", tmp_path / "nowhere", "--model", model)
    assert p.returncode == 2 and "nowhere" in p.stderr and "Traceback" not in p.stderr
    p = bench("--replay", replay, "--model", tmp_path / "absent.onnx")
    assert p.returncode == 2 and "absent.onnx" in p.stderr and "Traceback" not in p.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    p = bench("--replay", empty, "--model", model)
    assert p.returncode == 2 and "no image files" in p.stderr


@pytest.mark.slow
def test_compare_paper(tmp_path, model):
    d = tmp_path / "sq"
    d.mkdir()
    cv2.imwrite(str(d / "0.png"), field_frame(512, 512))           # one tile per frame: one paper run
    cfg = tmp_path / "loose.toml"
    cfg.write_text("[budgets]\nend_to_end_p95_ms = 60000\nend_to_end_p99_ms = 60000\npeak_rss_mb = 4000\n")
    out = tmp_path / "r.json"
    p = bench("--replay", d, "--frames", 3, "--warmup", 1, "--model", model, "--config", cfg,
              "--compare", "paper", "--paper-frames", 1, "--json", out, timeout=300)
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    pp = r["paper"]
    assert pp["tiles_per_frame"] == 1 and pp["frames"] == 1 and 30e6 < pp["params"] < 32e6
    assert r["paper_speed_ratio"] == pytest.approx(pp["ms_per_frame_inference"] / r["stages"]["infer"]["p50_ms"])
    assert r["paper_speed_ratio"] > 5          # a 1x1 conv vs a 31 M parameter U-Net
    assert pp["speed_ratio_end_to_end"] > 1
    assert "paper U-Net" in p.stdout


def test_paper_unet_structure_and_small_run():
    m = build_paper_unet(size=64, base=4, levels=5)
    ops = Counter(n.op_type for n in m.graph.node)
    assert ops["Conv"] == 2 * 5 + 2 * 4 + 1 and ops["BatchNormalization"] == 18 and ops["Relu"] == 18
    assert ops["MaxPool"] == 4 and ops["ConvTranspose"] == 4 and ops["Concat"] == 4 and ops["Sigmoid"] == 1
    s = ort.InferenceSession(m.SerializeToString(), providers=["CPUExecutionProvider"])
    y = s.run(None, {"input": np.zeros((2, 3, 64, 64), np.float32)})[0]
    assert y.shape == (2, 1, 64, 64) and np.all((y >= 0) & (y <= 1))
    # the full size: 64 base channels -> the paper's ~31 M parameters
    assert 30e6 < count_params(build_paper_unet(size=512)) < 32e6


def test_exg_model_lights_up_green():
    s = ort.InferenceSession(build_exg_model(256).SerializeToString(), providers=["CPUExecutionProvider"])
    tiles = np.zeros((2, 256, 256, 3), np.uint8)
    tiles[0] = (45, 150, 55)      # BGR green
    tiles[1] = (60, 85, 115)      # BGR soil
    y = s.run(None, {"input": preprocess(tiles, 256)})[0]
    assert y.shape == (2, 1, 256, 256)
    assert y[0].min() > 0.95 and y[1].max() < 0.05


def test_check_budgets_names_each_metric():
    stage = {"p50_ms": 1.0, "p95_ms": 2.0, "p99_ms": 3.0, "mean_ms": 1.0}
    rep = {"end_to_end": {"p50_ms": 50.0, "p95_ms": 120.0, "p99_ms": 160.0, "mean_ms": 60.0},
           "stages": {s: dict(stage) for s in STAGES}, "peak_rss_mb": 500.0}
    out = check_budgets(rep, BudgetConfig(stage_p95_ms={"rows": 1.5, "decode": 5.0, "warp": 1.0}))
    assert len(out) == 5
    assert out[0].startswith("end_to_end p95") and out[1].startswith("end_to_end p99")
    assert out[2].startswith("peak_rss") and out[3].startswith("stage rows p95")
    assert "no such stage" in out[4]
    assert check_budgets(rep, BudgetConfig(end_to_end_p95_ms=200, end_to_end_p99_ms=200, peak_rss_mb=600)) == []
