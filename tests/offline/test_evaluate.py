"""edge-eval: tables per method and category, report files, on the committed fixtures and a labelled folder."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from edge.config import Config
from lab import evaluate

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"


def test_eval_on_fixtures_gives_method_and_segment_tables(tmp_path, default_model):
    cfg = Config()
    cfg.model.path = default_model
    summary = evaluate.run(FIXTURES, tmp_path, cfg, ["tiles"], True, None, limit=3, progress=False, n_overlays=2)
    tables = summary["tables"]
    assert set(tables["all"]) == {"unet-tiles", "exg-otsu-hough"}
    assert "straight" in tables and "crop:sugar_beet" in tables   # categories from the drive's segments
    agg = tables["all"]["unet-tiles"]
    assert agg["n_images"] == 3 and 0.0 <= agg["crda"] <= 1.0
    # the shipped model finds the followed row in clean rendered frames
    assert agg["centre_hit_rate"] == 1.0
    for name in ("metrics.json", "per_image.jsonl", "report.md", "overlays_worst.png", "overlays_best.png"):
        assert (tmp_path / name).is_file(), name
    assert json.loads((tmp_path / "metrics.json").read_text())["images"] == 3


def test_eval_labelled_folder_with_categories_and_a_bad_file(tmp_path, default_model, capsys):
    data = _folder(tmp_path / "data", *_fixture_frame_and_label(1280), ("a.png", "b.png"))
    (data / "image" / "c.png").write_bytes(b"not an image")
    (data / "label" / "c.png").write_bytes(b"")
    cats = tmp_path / "cats.json"
    cats.write_text(json.dumps({"a.png": ["weeds"], "b.png": ["weeds", "shadows"]}))
    rc = evaluate.main([str(data), "--out", str(tmp_path / "out"), "--categories", str(cats), "--model", str(default_model),
                        "--mode", "tiles", "--no-baseline", "--no-progress"])
    assert rc == 0
    assert "c.png" in capsys.readouterr().err   # named, skipped, the rest evaluated
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["images"] == 2 and [f["image"] for f in m["failed"]] == ["c.png"]
    assert m["tables"]["weeds"]["unet-tiles"]["n_images"] == 2
    assert m["tables"]["shadows"]["unet-tiles"]["n_images"] == 1


def _folder(root: Path, frame: np.ndarray, lab: np.ndarray, names: tuple[str, ...]) -> Path:
    (root / "image").mkdir(parents=True)
    (root / "label").mkdir()
    for name in names:
        cv2.imwrite(str(root / "image" / name), frame)
        cv2.imwrite(str(root / "label" / name), lab)
    return root


def _fixture_frame_and_label(width: int) -> tuple[np.ndarray, np.ndarray]:
    """The first fixture frame and its rows as a label, cropped to ``width`` px about the centre."""
    frame = cv2.imread(str(FIXTURES / "frames" / "000000.jpg"))
    gt = json.loads((FIXTURES / "ground_truth.json").read_text())["frames"][0]
    lab = np.zeros(frame.shape[:2], np.uint8)
    for r in gt["rows"]:
        cv2.polylines(lab, [np.round(np.asarray(r["points"])).astype(np.int32)], False, 255, 10)
    x0 = (frame.shape[1] - width) // 2
    return np.ascontiguousarray(frame[:, x0:x0 + width]), np.ascontiguousarray(lab[:, x0:x0 + width])


def test_aspect_auto_runs_each_image_at_its_own_aspect(tmp_path, default_model, monkeypatch):
    """A 4:3 frame runs at 4:3 (not stretched to CRDLD's 16:9), a square image is restored to 16:9
    (CRDLD's squashed frames), and --aspect 16:9 still forces the restore."""
    from edge.pipeline import Pipeline

    seen: list[tuple[int, int]] = []
    real = Pipeline.process

    def spy(self, frame, *a, **kw):
        seen.append(frame.bgr.shape[:2])
        return real(self, frame, *a, **kw)

    monkeypatch.setattr(Pipeline, "process", spy)
    cfg = Config()
    cfg.model.path = default_model
    frame, lab = _fixture_frame_and_label(960)                      # 960x720: 4:3
    four3 = _folder(tmp_path / "four3", frame, lab, ("a.png",))
    square = _folder(tmp_path / "square", cv2.resize(frame, (512, 512)), cv2.resize(lab, (512, 512)), ("s.png",))
    m = evaluate.run(four3, tmp_path / "o1", cfg, ["tiles"], False, None, progress=False, n_overlays=1)
    assert m["aspect"] == "auto" and m["aspects_run"] == [1.333] and seen[-1] == (512, 683)
    assert "the image's own: 1.333" in (tmp_path / "o1" / "report.md").read_text()
    m = evaluate.run(square, tmp_path / "o2", cfg, ["tiles"], False, None, progress=False, n_overlays=1)
    assert m["aspects_run"] == [1.778] and seen[-1] == (512, 910)
    m = evaluate.run(four3, tmp_path / "o3", cfg, ["tiles"], False, None, aspect=evaluate.parse_aspect("16:9"),
                     progress=False, n_overlays=1)
    assert m["aspects_run"] == [1.778] and seen[-1] == (512, 910)
    m = evaluate.run(four3, tmp_path / "o4", cfg, ["tiles"], False, None, aspect=evaluate.parse_aspect("none"),
                     progress=False, n_overlays=1)
    assert m["aspects_run"] == [None] and seen[-1] == (512, 512)


def test_a_bad_aspect_is_one_line_and_exit_2(tmp_path, capsys):
    for bad in ("16x9", "0:9", "nan:1", "a:b"):
        try:
            evaluate.main([str(tmp_path), "--aspect", bad, "--no-progress"])
        except SystemExit as e:
            assert e.code == 2
        else:
            raise AssertionError(f"--aspect {bad} was accepted")
        err = capsys.readouterr().err.strip().splitlines()
        assert "--aspect" in err[-1] and bad in err[-1] and "Traceback" not in "\n".join(err)


def test_a_label_stored_as_0_1_scores_as_its_0_255_twin(tmp_path, default_model):
    """Many datasets store row masks as 0/1: read as CRDLD's 0/255 threshold they would be empty (no
    rows at all) and every prediction would count as a false row."""
    cfg = Config()
    cfg.model.path = default_model
    frame, lab = _fixture_frame_and_label(1280)
    white = _folder(tmp_path / "white", frame, lab, ("a.png",))
    ones = _folder(tmp_path / "ones", frame, (lab > 127).astype(np.uint8), ("a.png",))
    a = evaluate.run(white, tmp_path / "o1", cfg, ["tiles"], False, None, progress=False, n_overlays=1)
    b = evaluate.run(ones, tmp_path / "o2", cfg, ["tiles"], False, None, progress=False, n_overlays=1)
    ta, tb = a["tables"]["all"]["unet-tiles"], b["tables"]["all"]["unet-tiles"]
    assert ta["row_recall"] > 0.5 and ta["crda"] > 0.3
    for k in ("crda", "row_precision", "row_recall", "centre_hit_rate"):
        assert tb[k] == pytest.approx(ta[k], abs=0.02), k
